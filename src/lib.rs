//! mlp2rtl: compile trained, quantized multilayer perceptrons into bit-exact FPGA hardware.
//!
//! ```no_run
//! use mlp2rtl::passes::schedule::{Budget, Objective};
//! use mlp2rtl::{CompileOptions, compile, model, output, target};
//!
//! let net = model::load_file("models/cartpole.json".as_ref(), &Default::default())?;
//! let dev = target::find("zynq7020").unwrap();
//! let mut opts = CompileOptions::new(dev); // the command line's defaults
//! opts.budget = Budget::parse(Some("lut=13300,dsp=20,bram=15"), dev)?;
//! opts.objective = Objective::Latency;
//! let art = compile(&net, &opts)?; // every file, the report, the Datapath
//! println!("{} cycles", art.sched.dp.latency);
//! output::write_dir("rtl-out/cartpole_nc".as_ref(), &art.files, false)?;
//! # Ok::<(), mlp2rtl::error::Error>(())
//! ```
//!
//! (The same example is in the README.) The command line (src/cli, the `mlp2rtl` binary) is a
//! user of this library; nothing here depends on it.
pub mod closed_loop;
pub mod compile;
pub mod emit;
pub mod error;
pub mod estimate;
pub mod explore;
pub mod export_hls4ml;
pub mod hw;
pub mod interrupt;
pub mod model;
pub mod output;
pub mod passes;
pub mod plant;
pub mod progress;
pub mod quant;
pub mod reference;
pub mod sim;
pub mod target;
pub mod timing;
pub mod vector_csv;
pub mod verif;
pub mod zynq;

pub use compile::{Artifacts, Backend, CompileOptions, VERSION, compile, default_out_dir};
