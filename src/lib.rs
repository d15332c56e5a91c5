//! mlp2rtl: compile trained, quantized multilayer perceptrons into bit-exact FPGA hardware.
pub mod cli;
pub mod cmd;
pub mod emit;
pub mod error;
pub mod estimate;
pub mod explore;
pub mod hw;
pub mod model;
pub mod passes;
pub mod quant;
pub mod reference;
pub mod sim;
pub mod target;
pub mod vectors;
pub mod verif;
