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
    /// Delay model (ns): one LUT level + local routing, carry per 4 bits, register overhead
    /// (clock-to-out + setup), DSP multiply-accumulate, block-RAM read.
    pub t_lut: f64,
    pub t_carry4: f64,
    pub t_reg: f64,
    pub t_dsp: f64,
    pub t_bram: f64,
    /// Three-operand adders on one carry chain (7-series: a LUT6_2 per bit computes the 3:2
    /// compression and the propagate signal, a CARRY4 chain adds), at the cost of a two-operand
    /// adder.
    pub ternary: bool,
}

impl Device {
    pub fn bram18(&self) -> u64 {
        self.bram36 * 2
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
        t_carry4: 0.12,
        t_reg: 0.75,
        t_dsp: 3.6,
        t_bram: 2.5,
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
        t_carry4: 0.12,
        t_reg: 0.75,
        t_dsp: 3.6,
        t_bram: 2.5,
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
        t_carry4: 0.12,
        t_reg: 0.75,
        t_dsp: 3.6,
        t_bram: 2.5,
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
        t_reg: 0.45,
        t_dsp: 2.4,
        t_bram: 1.6,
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
