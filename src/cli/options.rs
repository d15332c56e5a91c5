//! The command line's compile arguments as the library's typed `CompileOptions`. Every spelling
//! of an option (objective, backend, interface, budget, target) is read here and nowhere else.

use super::HwArgs;
use mlp2rtl::error::{Error, ErrorKind, Result};
use mlp2rtl::passes::schedule::{Budget, Objective};
use mlp2rtl::target::{self, Device};
use mlp2rtl::zynq::Interface;
use mlp2rtl::{Backend, CompileOptions};

/// `--target`: required, one of `mlp2rtl targets`.
pub fn device(name: Option<&str>) -> Result<&'static Device> {
    let t = name.ok_or_else(|| {
        Error::new(
            ErrorKind::Usage,
            format!("--target is required (one of: {})", target::names()),
        )
    })?;
    target::find(t).ok_or_else(|| {
        Error::new(
            ErrorKind::Usage,
            format!(
                "unknown target `{t}`; known targets: {} (see mlp2rtl targets)",
                target::names()
            ),
        )
    })
}

/// `--objective latency|area`.
pub fn objective(text: &str) -> Result<Objective> {
    match text {
        "latency" => Ok(Objective::Latency),
        "area" => Ok(Objective::Area),
        o => Err(Error::new(
            ErrorKind::Usage,
            format!("--objective `{o}`: expected latency or area"),
        )),
    }
}

/// `--backend verilog|hls`.
pub fn backend(text: &str) -> Result<Backend> {
    match text.to_ascii_lowercase().as_str() {
        "" | "verilog" | "rtl" => Ok(Backend::Verilog),
        "hls" => Ok(Backend::Hls),
        b => Err(Error::new(
            ErrorKind::Usage,
            format!("--backend `{b}`: expected verilog or hls"),
        )),
    }
}

/// `--interface none|axi-lite|axi-stream`.
pub fn interface(text: &str) -> Result<Interface> {
    match text {
        "" | "none" => Ok(Interface::None),
        "axi-lite" | "axi4-lite" | "axil" => Ok(Interface::AxiLite),
        "axi-stream" | "axi4-stream" | "axis" => Ok(Interface::AxiStream),
        o => Err(Error::new(
            ErrorKind::Usage,
            format!("--interface `{o}`: expected none, axi-lite or axi-stream"),
        )),
    }
}

impl TryFrom<&HwArgs> for CompileOptions {
    type Error = Error;
    fn try_from(hw: &HwArgs) -> Result<CompileOptions> {
        let backend = backend(&hw.backend)?;
        let device = device(hw.target.as_deref())?;
        let mut o = CompileOptions::new(device);
        o.clock_mhz = hw.clock_mhz;
        o.check_clock()?;
        o.objective = objective(&hw.objective)?;
        o.budget = Budget::parse(hw.budget.as_deref(), device)?;
        o.max_latency_ns = hw.max_latency_ns;
        o.interface = interface(&hw.interface)?;
        o.backend = backend;
        Ok(o)
    }
}
