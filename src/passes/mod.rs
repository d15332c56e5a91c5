//! The compiler's passes, in the order they run. Each is a small named unit with a one-line
//! description; `mlp2rtl passes` lists them.

pub mod schedule;

pub struct PassInfo {
    pub name: &'static str,
    pub description: &'static str,
}

pub const PASSES: &[PassInfo] = &[
    PassInfo {
        name: "validate",
        description: "check the model against format v1 (shapes, formats, names, values on grid) and build the Network",
    },
    PassInfo {
        name: "prune",
        description: "drop zero weights (no hardware at all), turn units without weights into constants, drop inputs nobody reads",
    },
    PassInfo {
        name: "ranges",
        description: "exact interval analysis from the input format through every layer: every adder, accumulator and register as wide as its values need",
    },
    PassInfo {
        name: "schedule",
        description: "per layer, pick the binding and reuse factor that minimise latency (or area) within the device budget",
    },
    PassInfo {
        name: "bind",
        description: "map products to CSD shift-add trees in LUTs or to time-shared DSP48 MACs, activations to ROM lanes (block or distributed)",
    },
    PassInfo {
        name: "pipeline",
        description: "insert registers so no stage exceeds the clock period under the target's delay model",
    },
    PassInfo {
        name: "emit",
        description: "write Verilog-2001, XDC, Vivado TCL and the reports from the Datapath",
    },
];
