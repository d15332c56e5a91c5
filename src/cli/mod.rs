//! The command line: clap derive, one module per subcommand, each a thin call into the library
//! (`mlp2rtl::compile` and friends). The library never sees clap: `options` turns the arguments
//! into typed `CompileOptions`.

mod check;
mod closed_loop;
mod compile;
mod explore;
mod export_hls4ml;
mod options;
mod sim;
mod targets;
mod timing;
mod verify;

use clap::{Args, Parser, Subcommand};
use mlp2rtl::error::{Error, ErrorKind, Result};
use mlp2rtl::model::{self, LoadOptions, Network};
use std::path::PathBuf;

const ABOUT: &str = "Compile a trained, quantized multilayer perceptron (model.json v1) into bit-exact, pipelined FPGA hardware.";

const LONG_ABOUT: &str = "\
Compile a trained, quantized multilayer perceptron (model.json v1) into bit-exact, pipelined FPGA hardware:
synthesizable Verilog-2001, Vivado TCL and XDC, and resource/latency reports.

Typical use:
  mlp2rtl check models/cartpole.json                 validate a model and summarise it
  mlp2rtl sim models/cartpole.json --input x.csv     evaluate it exactly (reference arithmetic)
  mlp2rtl models/cartpole.json --target zynq7020     generate rtl-out/<name>/
  mlp2rtl models/cartpole.json --target zynq7020 --backend hls
                                                     the same design as a Vitis HLS C++ project
  mlp2rtl estimate models/cartpole.json --target zynq7020
  mlp2rtl explore models/cartpole.json --target zynq7020   the latency-LUT-DSP Pareto front
  mlp2rtl verify models/cartpole.json --target zynq7020
  mlp2rtl closed-loop models/cartpole.json --target zynq7020   the RTL balancing the cartpole
  mlp2rtl export-hls4ml models/cartpole.json         the same model for hls4ml (Keras + config)

Exit status:
  0    success
  1    a verification found a mismatch, or an external tool (Verilator, make, g++, Icarus) failed
  2    the input was refused (model, vectors, scenario, options), or a file could not be read or
       written (the message names it: not writable, disk full, ...)
  130  interrupted by Ctrl-C (SIGINT); 143 by SIGTERM, 129 by SIGHUP. Unfinished output folders and
       builds are removed, the programs started are stopped; earlier output stays as it was.
Two runs writing the same output folder take turns; runs share the Verilator build cache
(rtl-out/.cache), whose entries are checked before use and rebuilt when damaged.";

#[derive(Parser, Debug)]
#[command(name = "mlp2rtl", version, about = ABOUT, long_about = LONG_ABOUT, args_conflicts_with_subcommands = true)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
    /// Model file to compile to hardware (when no subcommand is given).
    pub model: Option<PathBuf>,
    #[command(flatten)]
    pub hw: HwArgs,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Validate a model and print a summary: layers, shapes, formats, non-zero weights, accumulators.
    Check {
        model: PathBuf,
        #[command(flatten)]
        load: LoadArgs,
    },
    /// Evaluate a model on CSV vectors with the reference arithmetic (exactly as the spec says).
    Sim(SimArgs),
    /// List the target devices and their capacities.
    Targets,
    /// Estimate the clock a generated design reaches: synthesize the folder with Yosys
    /// (synth_xilinx, as the README's QoR figures) and find the longest register-to-register
    /// path with 7-series -1 cell delays and a stated net model (docs/timing.md). Or analyse a
    /// Yosys JSON netlist (write_json) given with --top. Not placed and routed.
    Timing {
        /// A folder mlp2rtl generated (rtl-out/<name>), or a Yosys JSON netlist.
        path: PathBuf,
        /// The module to analyse (default: the folder's model).
        #[arg(long)]
        top: Option<String>,
        /// The clock to hold the path against (default: the one the design was scheduled for).
        #[arg(long)]
        clock_mhz: Option<f64>,
        /// Exit 1 unless the path leaves the stated margin at the clock.
        #[arg(long)]
        check: bool,
    },
    /// List the compiler's passes in the order they run.
    Passes,
    /// Compile, then prove the hardware: Verilator (or Icarus) on the emitted RTL = the
    /// cycle-accurate interpreter = the reference, bit for bit and cycle for cycle, over random,
    /// edge and given vectors (exhaustive when the input space has at most 2^20 points), streamed
    /// back to back with random gaps and a reset in mid-stream. Exit 0 only when all agree.
    /// With --interface axi-lite|axi-stream: the wrapper and the C driver instead, through
    /// bus-functional models with random delays and back-pressure, against the reference.
    Verify(VerifyArgs),
    /// Run the model in closed loop with a plant (cartpole): the float network (with
    /// --float-weights), the fixed-point reference and the Verilated generated RTL, side by side
    /// from the same start; the RTL must equal the reference at every control step. Prints a
    /// metrics table and writes metrics.txt, trace.csv and plot.svg (see docs/closed-loop.md).
    ClosedLoop(closed_loop::ClosedLoopArgs),
    /// Write the Keras model, weights and hls4ml 1.3.0 config under which hls4ml computes exactly
    /// this model's arithmetic, plus build_hls4ml.py (builds model.keras / model.h5, converts,
    /// runs hls4ml's C simulation on raw codes). Where hls4ml cannot express the model (exact
    /// tanh/sigmoid, other table ranges, hard_tanh, ...) it still writes the folder and prints one
    /// warning per reason. See docs/export.md.
    #[command(name = "export-hls4ml")]
    ExportHls4ml {
        /// The model file (model.json v1).
        model: PathBuf,
        /// Output folder (default hls4ml-out/<name>).
        #[arg(long, short = 'o')]
        out: Option<PathBuf>,
        /// Overwrite an output folder that holds files mlp2rtl did not generate.
        #[arg(long)]
        force: bool,
        #[command(flatten)]
        load: LoadArgs,
    },
    /// Sweep budgets (DSP and LUT shares of the device) and both objectives, and print the
    /// latency–LUT–DSP Pareto front the compiler reaches (estimates; pick a point and compile
    /// it with the budget and objective shown). `--svg F` also plots it.
    Explore {
        model: PathBuf,
        /// Target device.
        #[arg(long, short = 't')]
        target: Option<String>,
        /// Clock frequency in MHz.
        #[arg(long, default_value_t = 200.0)]
        clock_mhz: f64,
        /// Write an SVG plot of the front (latency against LUTs) to this file.
        #[arg(long)]
        svg: Option<PathBuf>,
        /// Print the front (and every point of the sweep) as JSON.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        load: LoadArgs,
    },
    /// Print the resource and latency report without writing RTL.
    Estimate {
        model: PathBuf,
        #[command(flatten)]
        hw: HwArgs,
        /// Print the report as JSON.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Args, Debug, Clone, Default)]
pub struct LoadArgs {
    /// Round weights and biases that are off their grid or out of range (rnd_conv, sat) instead of
    /// refusing the model; reports the largest change.
    #[arg(long)]
    pub quantize_weights: bool,
}

#[derive(Args, Debug, Clone, Default)]
pub struct HwArgs {
    /// Target device (see `mlp2rtl targets`), e.g. zynq7020.
    #[arg(long, short = 't')]
    pub target: Option<String>,
    /// Resource budget, percent of the device or absolute counts (bram in BRAM18 blocks).
    /// Default lut=50%,ff=50%,dsp=20%,bram=10%: the rest of the chip stays for the system.
    #[arg(long)]
    pub budget: Option<String>,
    /// Clock frequency the design is scheduled for, in MHz.
    #[arg(long, default_value_t = 200.0)]
    pub clock_mhz: f64,
    /// What to minimise: latency (default) or area (under the latency bound --max-latency-ns).
    #[arg(long, default_value = "latency")]
    pub objective: String,
    /// Output folder (default rtl-out/<name>, or rtl-out/<name>-hls with --backend hls).
    #[arg(long, short = 'o')]
    pub out: Option<PathBuf>,
    /// What to write: verilog (default: RTL, Vivado TCL, XDC) or hls (a Vitis HLS C++ project
    /// of the same schedule: top function, testbench, vectors, hls.tcl; see docs/hls.md).
    #[arg(long, default_value = "verilog")]
    pub backend: String,
    /// With --objective area: the largest latency allowed, in ns.
    #[arg(long)]
    pub max_latency_ns: Option<f64>,
    /// Overwrite an output folder that holds files mlp2rtl did not generate.
    #[arg(long)]
    pub force: bool,
    /// Bus interface for a processor: none (the bare core, default), axi-lite (registers, C
    /// driver, round trip in the report) or axi-stream (for a DMA). With an interface the folder
    /// also gets the wrapper, <name>.h/.c, package_ip.tcl, board.tcl (Zynq-7000) and <name>.core;
    /// `verify --interface` tests the wrapper and the C driver against the reference.
    #[arg(long, default_value = "none")]
    pub interface: String,
    #[command(flatten)]
    pub load: LoadArgs,
}

#[derive(Args, Debug)]
pub struct VerifyArgs {
    pub model: PathBuf,
    #[command(flatten)]
    pub hw: HwArgs,
    /// Random vectors to run (at least; edges, given vectors and exhaustive sets come on top).
    #[arg(long, default_value_t = 10_000)]
    pub vectors: usize,
    /// Seed of the random vectors and the stream's gaps.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Extra vectors (CSV of real values, or raw codes with --raw), run first.
    #[arg(long, short = 'i')]
    pub input: Option<PathBuf>,
    /// The --input CSV holds raw codes.
    #[arg(long)]
    pub raw: bool,
    /// RTL simulator: verilator (default) or icarus.
    #[arg(long, default_value = "verilator")]
    pub simulator: String,
    /// No progress bars, only the summary line (or the error).
    #[arg(long, short = 'q')]
    pub quiet: bool,
}

#[derive(Args, Debug)]
pub struct SimArgs {
    pub model: PathBuf,
    /// CSV file of input vectors (one per line).
    #[arg(long, short = 'i')]
    pub input: PathBuf,
    /// Inputs and outputs are raw integer codes rather than real values.
    #[arg(long)]
    pub raw: bool,
    /// Round real inputs to the input format (rnd_conv, sat) instead of refusing inexact values.
    #[arg(long)]
    pub quantize_inputs: bool,
    /// Write the outputs here instead of standard output.
    #[arg(long, short = 'o')]
    pub output: Option<PathBuf>,
    /// Run the cycle-accurate interpreter of the generated hardware instead of the reference:
    /// vectors go in back to back at II, and each output line starts with the cycle out_valid
    /// was high. Needs --target (and takes the compile options).
    #[arg(long)]
    pub cycle: bool,
    /// With --cycle: write a VCD trace of the ports and of every layer's output registers.
    #[arg(long)]
    pub trace: Option<PathBuf>,
    /// With --cycle: target device.
    #[arg(long, short = 't')]
    pub target: Option<String>,
    /// With --cycle: resource budget (as for compile).
    #[arg(long)]
    pub budget: Option<String>,
    /// With --cycle: clock in MHz (as for compile).
    #[arg(long, default_value_t = 200.0)]
    pub clock_mhz: f64,
    /// With --cycle: latency or area (as for compile).
    #[arg(long, default_value = "latency")]
    pub objective: String,
    #[command(flatten)]
    pub load: LoadArgs,
}

pub fn load(path: &std::path::Path, args: &LoadArgs) -> Result<Network> {
    let net = model::load_file(
        path,
        &LoadOptions {
            quantize_weights: args.quantize_weights,
        },
    )?;
    for w in &net.warnings {
        eprintln!("warning: {w}");
    }
    if let Some(r) = &net.quantize_report {
        eprintln!("{r}");
    }
    Ok(net)
}

pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Some(Command::Check { model, load: l }) => check::run(&load(&model, &l)?),
        Some(Command::Sim(a)) => sim::run(&a),
        Some(Command::Targets) => targets::run(),
        Some(Command::Timing {
            path,
            top,
            clock_mhz,
            check,
        }) => timing::run(&path, top.as_deref(), clock_mhz, check),
        Some(Command::Passes) => targets::passes(),
        Some(Command::Verify(a)) => verify::run(&a),
        Some(Command::ClosedLoop(a)) => closed_loop::run(&a),
        Some(Command::ExportHls4ml {
            model,
            out,
            force,
            load: l,
        }) => export_hls4ml::run(&model, &load(&model, &l)?, out, force),
        Some(Command::Explore {
            model,
            target,
            clock_mhz,
            svg,
            json,
            load: l,
        }) => explore::run(&load(&model, &l)?, target, clock_mhz, svg, json),
        Some(Command::Estimate { model, hw, json }) => {
            let net = load(&model, &hw.load)?;
            compile::estimate(&net, &hw, json)
        }
        None => match cli.model {
            Some(model) => {
                let net = load(&model, &cli.hw.load)?;
                compile::compile(&net, &cli.hw)
            }
            None => Err(Error::new(
                ErrorKind::Usage,
                "no model given. Usage: mlp2rtl MODEL --target T (compile), or a subcommand: check, sim, estimate, explore, verify, closed-loop, export-hls4ml, targets, passes; see mlp2rtl --help",
            )),
        },
    }
}
