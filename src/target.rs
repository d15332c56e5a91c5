//! Targets are data: device capacities, part names for TCL, and the cost/delay model used by the
//! estimator and the scheduler.

#[derive(Debug, Clone, PartialEq)]
pub struct Device {
    /// Short name used with `--target`.
    pub name: &'static str,
    pub aliases: &'static [&'static str],
    /// Full part name for Vivado.
    pub part: &'static str,
    pub family: &'static str,
    pub lut: u64,
    pub ff: u64,
    pub dsp: u64,
    /// BRAM36 blocks (each is two BRAM18).
    pub bram36: u64,
    /// LUTs usable as distributed RAM (SLICEM).
    pub lutram: u64,
    /// Multiplier size of one DSP slice (signed A × B).
    pub dsp_a: u32,
    pub dsp_b: u32,
    /// Delay model (ns), the scheduler's (docs/timing.md holds it against the netlist): one LUT
    /// level with the net into it, each CARRY4 after a chain's first, entering and leaving a
    /// carry chain (S → CO and CI → O), register overhead (clock to Q, the net into the next
    /// register and its setup), a register's clock to Q alone, each further sink of a net (up
    /// to 32), DSP multiply-accumulate, block-RAM clock to data out (no output register).
    pub t_lut: f64,
    pub t_carry4: f64,
    pub t_carry_io: f64,
    pub t_reg: f64,
    pub t_clk_q: f64,
    pub t_fanout: f64,
    pub t_dsp: f64,
    pub t_bram: f64,
    /// Setup of a block RAM's address inputs (ns).
    pub t_bram_addr: f64,
    /// MUXF7 and MUXF8 after a LUT6 (a 16:1 mux in one slice; ns).
    pub t_muxf: f64,
    /// Three-operand adders on one carry chain (7-series: a LUT6_2 per bit computes the 3:2
    /// compression and the propagate signal, a CARRY4 chain adds), at the cost of a two-operand
    /// adder.
    pub ternary: bool,
}

impl Device {
    pub fn bram18(&self) -> u64 {
        self.bram36 * 2
    }
    /// The part of a clock period of `period` ns the scheduler fills: the margin the netlist
    /// analysis leaves for placement and routing (`timing::MARGIN`) stays free.
    pub fn usable(&self, period: f64) -> f64 {
        period * (1.0 - crate::timing::MARGIN)
    }
    /// What the scheduler's delay model assumes at a clock of `period` ns, in one line for the
    /// reports (docs/timing.md holds it against the netlist analysis).
    pub fn delay_summary(&self, period: f64) -> String {
        format!(
            "{:.2} ns of logic a cycle ({:.3} ns less the {:.0}% margin and {:.2} ns of register overhead): LUT level {:.2}, carry chain {:.2} + {:.2} per further CARRY4, +{:.3} per further sink of a net, DSP {:.2}, block RAM {:.2} to data and {:.2} address setup; `mlp2rtl timing` checks the netlist",
            (self.usable(period) - self.t_reg).max(0.0),
            period,
            crate::timing::MARGIN * 100.0,
            self.t_reg,
            self.t_lut,
            self.t_lut + self.t_carry_io,
            self.t_carry4,
            self.t_fanout,
            self.t_dsp,
            self.t_bram,
            self.t_bram_addr
        )
    }
    /// The delay a net adds for driving `sinks` inputs beyond its first (ns).
    pub fn fanout(&self, sinks: usize) -> f64 {
        self.t_fanout * (sinks.clamp(1, 32) - 1) as f64
    }
}

pub const DEVICES: &[Device] = &[
    Device {
        name: "zynq7020",
        aliases: &["xc7z020", "xc7z020clg400-1", "xc7z020-clg400-1"],
        part: "xc7z020clg400-1",
        family: "Zynq-7000 (7-series fabric)",
        lut: 53_200,
        ff: 106_400,
        dsp: 220,
        bram36: 140,
        lutram: 17_400,
        dsp_a: 25,
        dsp_b: 18,
        t_lut: 0.55,
        t_carry4: 0.11,
        t_carry_io: 0.65,
        t_reg: 0.55,
        t_clk_q: 0.3,
        t_fanout: 0.02,
        t_dsp: 3.6,
        t_bram: 2.45,
        t_bram_addr: 0.57,
        t_muxf: 0.33,
        ternary: true,
    },
    Device {
        name: "zynq7010",
        aliases: &["xc7z010", "xc7z010clg400-1"],
        part: "xc7z010clg400-1",
        family: "Zynq-7000 (7-series fabric)",
        lut: 17_600,
        ff: 35_200,
        dsp: 80,
        bram36: 60,
        lutram: 6_000,
        dsp_a: 25,
        dsp_b: 18,
        t_lut: 0.55,
        t_carry4: 0.11,
        t_carry_io: 0.65,
        t_reg: 0.55,
        t_clk_q: 0.3,
        t_fanout: 0.02,
        t_dsp: 3.6,
        t_bram: 2.45,
        t_bram_addr: 0.57,
        t_muxf: 0.33,
        ternary: true,
    },
    Device {
        name: "artix7-35t",
        aliases: &["xc7a35t", "xc7a35tcpg236-1", "arty-a7-35"],
        part: "xc7a35tcpg236-1",
        family: "Artix-7",
        lut: 20_800,
        ff: 41_600,
        dsp: 90,
        bram36: 50,
        lutram: 9_600,
        dsp_a: 25,
        dsp_b: 18,
        t_lut: 0.55,
        t_carry4: 0.11,
        t_carry_io: 0.65,
        t_reg: 0.55,
        t_clk_q: 0.3,
        t_fanout: 0.02,
        t_dsp: 3.6,
        t_bram: 2.45,
        t_bram_addr: 0.57,
        t_muxf: 0.33,
        ternary: true,
    },
    Device {
        name: "zu3eg",
        aliases: &["xczu3eg", "xczu3eg-sbva484-1-e", "ultra96"],
        part: "xczu3eg-sbva484-1-e",
        family: "Zynq UltraScale+ MPSoC",
        lut: 70_560,
        ff: 141_120,
        dsp: 360,
        bram36: 216,
        lutram: 28_800,
        dsp_a: 27,
        dsp_b: 18,
        t_lut: 0.35,
        t_carry4: 0.06,
        t_carry_io: 0.3,
        t_reg: 0.45,
        t_clk_q: 0.2,
        t_fanout: 0.015,
        t_dsp: 2.4,
        t_bram: 1.6,
        t_bram_addr: 0.4,
        t_muxf: 0.2,
        ternary: false,
    },
];

/// Finds a device by name, alias or part (case-insensitive).
pub fn find(name: &str) -> Option<&'static Device> {
    let l = name.to_ascii_lowercase();
    DEVICES
        .iter()
        .find(|d| d.name == l || d.part == l || d.aliases.contains(&l.as_str()))
}

pub fn names() -> String {
    DEVICES
        .iter()
        .map(|d| d.name)
        .collect::<Vec<_>>()
        .join(", ")
}
