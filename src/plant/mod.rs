//! Plants for closed-loop simulation of generated controllers. Each plant follows its written
//! specification exactly (equations, constants, integration, the controller's inputs).

pub mod cartpole;
pub mod f1tenth;
pub mod track;
