//! Static timing of a synthesized 7-series netlist: the longest register-to-register path of a
//! Yosys `synth_xilinx` netlist (read from `write_json`), so a design's clock has evidence beside
//! the scheduler's own delay model. Not placed and routed: routing is the stated net model below.
//!
//! # The delay model (one place)
//!
//! Cell delays are those of the 7-series -1 speed grade (Artix-7 fabric, the same as the Zynq-7000
//! programmable logic) that Yosys ships in the `specify` blocks of its Xilinx cell models
//! (`techlibs/xilinx/cells_sim.v`, Yosys 0.23), which take them from Project X-Ray's timing
//! database (`prjxray-db`, `artix7/timings/*.sdf`). All figures are in picoseconds:
//!
//! - LUT1–LUT6, per input pin (the I0 input is the slowest): [`LUT_PS`]; LUT6_2's O6 as LUT6,
//!   its O5 as LUT5 on I0–I4.
//! - MUXF7 I0/I1/S → O 217/223/296, MUXF8 104/94/273; INV 127.
//! - CARRY4: every arc CYINIT/DI/S/CI → O/CO of the model ([`CARRY4_PS`]).
//! - Flip-flops (FDRE, FDSE, FDCE, FDPE): clock to Q 303; setup of D 0 (the database's −46
//!   taken as 0), of CE 109, of R/S/CLR/PRE 404.
//! - SRL16E/SRLC32E: clock to Q 1472 (Q31 1114), setup of D 173, address → Q as a LUT.
//! - DSP48E1: setup of A/B/C/D and clock to P/PCOUT from the model's functions of the register
//!   parameters (AREG, BREG, CREG, DREG, MREG, PREG, USE_MULT, USE_DPORT): e.g. A 254 with AREG,
//!   1416 into MREG, 2739 into PREG; P 329 with PREG. Paths inside the DSP between its own
//!   registers are taken from the same functions (see `dsp_internal`). Control pins (OPMODE,
//!   ALUMODE, CARRYIN, INMODE, CE*, RST*) are given the setup of the C input into PREG, 1244 —
//!   an assumption, the model gives none.
//! - RAMB18E1/RAMB36E1: setup of addresses 566, write enables 532, data 737, output register
//!   controls 360/342, enables 566 (assumed equal to the address); clock to DO 2454 without the
//!   output register, 882 with it (DOA_REG/DOB_REG = 1).
//!
//! Nets: each net from a cell output to a cell input costs [`NET_PS`] plus [`NET_FANOUT_PS`] per
//! further sink (up to [`NET_FANOUT_CAP`] sinks), except the slice's dedicated routes, which cost
//! nothing: CARRY4 CO[3] → the next CARRY4's CI, a LUT of one sink into a CARRY4's S or DI input,
//! a LUT into MUXF7, MUXF7 into MUXF8, and the DSP cascades (ACIN/BCIN/PCIN). This is an
//! assumption for local routing. The X-Ray LUT figures (127–642 ps by pin) are well above the
//! LUT arc Vivado itself reports for the -1 grade (0.124 ns from any pin), so they evidently
//! carry part of the route into the pin; the net figure adds the rest. A placed design with
//! long routes can be slower, so a clock is "met" here when the estimated period leaves
//! [`MARGIN`] of the clock period free.
//!
//! Top-level inputs start at 0 (driven by a register outside), top-level outputs end at the
//! clock edge with no setup. Clock pins are not data: a clock net is never a path.

use crate::error::{Error, ErrorKind, Result};
use serde_json::Value;
use std::collections::HashMap;

/// LUTk input pin → O delay (ps), for k = 1..6, pin I0 first.
pub const LUT_PS: [&[u32]; 6] = [
    &[127],
    &[238, 127],
    &[407, 238, 127],
    &[472, 407, 238, 127],
    &[631, 472, 407, 238, 127],
    &[642, 631, 472, 407, 238, 127],
];

/// CARRY4 arcs (input pin, bit, output pin, bit, ps).
pub const CARRY4_PS: &[(&str, usize, &str, usize, u32)] = &[
    ("CYINIT", 0, "O", 0, 482),
    ("S", 0, "O", 0, 223),
    ("CI", 0, "O", 0, 222),
    ("CYINIT", 0, "O", 1, 598),
    ("DI", 0, "O", 1, 407),
    ("S", 0, "O", 1, 400),
    ("S", 1, "O", 1, 205),
    ("CI", 0, "O", 1, 334),
    ("CYINIT", 0, "O", 2, 584),
    ("DI", 0, "O", 2, 556),
    ("DI", 1, "O", 2, 537),
    ("S", 0, "O", 2, 523),
    ("S", 1, "O", 2, 558),
    ("S", 2, "O", 2, 226),
    ("CI", 0, "O", 2, 239),
    ("CYINIT", 0, "O", 3, 642),
    ("DI", 0, "O", 3, 615),
    ("DI", 1, "O", 3, 596),
    ("DI", 2, "O", 3, 438),
    ("S", 0, "O", 3, 582),
    ("S", 1, "O", 3, 618),
    ("S", 2, "O", 3, 330),
    ("S", 3, "O", 3, 227),
    ("CI", 0, "O", 3, 313),
    ("CYINIT", 0, "CO", 0, 536),
    ("DI", 0, "CO", 0, 379),
    ("S", 0, "CO", 0, 340),
    ("CI", 0, "CO", 0, 271),
    ("CYINIT", 0, "CO", 1, 494),
    ("DI", 0, "CO", 1, 465),
    ("DI", 1, "CO", 1, 445),
    ("S", 0, "CO", 1, 433),
    ("S", 1, "CO", 1, 469),
    ("CI", 0, "CO", 1, 157),
    ("CYINIT", 0, "CO", 2, 592),
    ("DI", 0, "CO", 2, 540),
    ("DI", 1, "CO", 2, 520),
    ("DI", 2, "CO", 2, 356),
    ("S", 0, "CO", 2, 512),
    ("S", 1, "CO", 2, 548),
    ("S", 2, "CO", 2, 292),
    ("CI", 0, "CO", 2, 228),
    ("CYINIT", 0, "CO", 3, 580),
    ("DI", 0, "CO", 3, 526),
    ("DI", 1, "CO", 3, 507),
    ("DI", 2, "CO", 3, 398),
    ("DI", 3, "CO", 3, 385),
    ("S", 0, "CO", 3, 508),
    ("S", 1, "CO", 3, 528),
    ("S", 2, "CO", 3, 378),
    ("S", 3, "CO", 3, 380),
    ("CI", 0, "CO", 3, 114),
];

/// A net between two cells (ps), before fanout.
pub const NET_PS: u32 = 200;
/// Each further sink of a net (ps).
pub const NET_FANOUT_PS: u32 = 20;
/// Sinks beyond this many add nothing more (a high-fanout net is replicated or buffered).
pub const NET_FANOUT_CAP: u32 = 32;
/// Part of the clock period left for what this analysis does not see (placement, long routes,
/// clock skew and jitter).
pub const MARGIN: f64 = 0.15;

const FF_CLK_Q: u32 = 303;

/// One step of a path: the pin reached and the time it is reached (ps from the clock edge).
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// `cell name (type).pin[bit]`, or `port name[bit]`.
    pub at: String,
    pub ps: u32,
}

/// The analysis of one netlist.
#[derive(Debug, Clone, PartialEq)]
pub struct Timing {
    pub top: String,
    /// The longest path's delay including setup (ps): the shortest clock period it allows.
    pub period_ps: u32,
    /// From its start point (a clock edge or an input) to its end point, pin by pin.
    pub path: Vec<Step>,
    /// What ends the path: `register`, `output port`, `DSP48E1 internal`, ...
    pub kind: String,
    pub cells: usize,
}

impl Timing {
    /// 1000 / period in ns, in MHz.
    pub fn fmax_mhz(&self) -> f64 {
        1e6 / self.period_ps.max(1) as f64
    }
    /// Whether `clock_mhz` is met with the stated margin.
    pub fn meets(&self, clock_mhz: f64) -> bool {
        self.period_ps as f64 <= (1e6 / clock_mhz) * (1.0 - MARGIN)
    }
    /// Slack against `clock_mhz` (ns; negative when the path is longer than the period).
    pub fn slack_ns(&self, clock_mhz: f64) -> f64 {
        (1e6 / clock_mhz - self.period_ps as f64) / 1000.0
    }
}

fn err(msg: String) -> Error {
    Error::new(ErrorKind::Tool, msg)
}

/// A net bit of the netlist: a number, or a constant ("0", "1", "x", "z").
fn bit(v: &Value) -> Option<u64> {
    v.as_u64()
}

/// An integer parameter as Yosys writes it (a binary string, or a number).
fn param_int(params: &Value, name: &str) -> i64 {
    match params.get(name) {
        Some(Value::Number(n)) => n.as_i64().unwrap_or(0),
        Some(Value::String(s)) => {
            if !s.is_empty() && s.chars().all(|c| c == '0' || c == '1') {
                i64::from_str_radix(&s[s.len().saturating_sub(62)..], 2).unwrap_or(0)
            } else {
                s.trim().parse().unwrap_or(0)
            }
        }
        _ => 0,
    }
}

/// A bit-vector parameter (Yosys writes it as a binary string, most significant bit first):
/// bit i of the value at index i.
fn param_bits(params: &Value, name: &str) -> Option<Vec<bool>> {
    let s = params.get(name)?.as_str()?;
    if s.is_empty() || !s.chars().all(|c| matches!(c, '0' | '1' | 'x' | 'z')) {
        return None;
    }
    Some(s.chars().rev().map(|c| c == '1').collect())
}

fn param_str<'a>(params: &'a Value, name: &str) -> &'a str {
    params.get(name).and_then(Value::as_str).unwrap_or("")
}

/// What a cell pin is to the analysis.
enum PinRole {
    /// A clock: not data.
    Clock,
    /// An input that ends paths at a register with this setup (ps).
    Setup(u32),
    /// An output that starts paths this long after the clock (ps).
    Launch(u32),
    /// Part of combinational arcs (see `arcs`).
    Comb,
}

/// The DSP48E1 delays for one configuration.
#[derive(Clone, Copy)]
struct Dsp {
    mult: bool,
    dport: bool,
    areg: bool,
    breg: bool,
    creg: bool,
    dreg: bool,
    mreg: bool,
    preg: bool,
}

impl Dsp {
    fn new(p: &Value) -> Dsp {
        Dsp {
            mult: param_str(p, "USE_MULT") != "NONE",
            dport: param_str(p, "USE_DPORT") == "TRUE",
            areg: param_int(p, "AREG") != 0,
            breg: param_int(p, "BREG") != 0,
            creg: param_int(p, "CREG") != 0,
            dreg: param_int(p, "DREG") != 0,
            mreg: param_int(p, "MREG") != 0,
            preg: param_int(p, "PREG") != 0,
        }
    }
    /// Setup of input `x` (A, B, C, D) into the first register after it; None if none.
    fn required(&self, x: &str) -> Option<u32> {
        let m = self.mult && self.mreg && x != "C";
        match x {
            "A" if self.areg => Some(254),
            "B" if self.breg => Some(324),
            "C" if self.creg => Some(168),
            "D" if self.dreg => Some(248),
            "A" if m => Some(if self.dport { 2400 } else { 1416 }),
            "B" | "D" if m => Some(if x == "B" { 1285 } else { 2310 }),
            "A" if self.preg => Some(match (self.mult, self.dport) {
                (true, false) => 2739,
                (true, true) => 3723,
                _ => 1441,
            }),
            "B" if self.preg => Some(if self.mult { 2608 } else { 1428 }),
            "C" if self.preg => Some(1244),
            "D" if self.preg => Some(3635),
            _ => None,
        }
    }
    /// Clock to P (or PCOUT) from the last register before it; None if there is none.
    fn arrival(&self, cascade: bool) -> Option<u32> {
        let c = if cascade { 148 } else { 0 }; // PCOUT is later than P by the model
        if self.preg {
            return Some(329 + if cascade { 106 } else { 0 });
        }
        if self.creg {
            return Some(1687 + c);
        }
        if self.mreg && self.mult {
            return Some(1671 + c);
        }
        if self.areg {
            return Some(
                match (self.mult, self.dport) {
                    (true, false) => 2952,
                    (true, true) => 3935,
                    _ => 1632,
                } + c,
            );
        }
        if self.breg {
            return Some(if self.mult { 2813 } else { 1616 } + c);
        }
        None
    }
    /// Input `x` straight to P with no register between (ps).
    fn comb(&self, x: &str) -> u32 {
        match (x, self.mult, self.dport) {
            ("A", true, false) => 2823,
            ("A", true, true) => 3806,
            ("A", false, _) => 1523,
            ("B", true, _) => 2690,
            ("B", false, _) => 1509,
            ("D", _, _) => 3717,
            _ => 1325,
        }
    }
    /// The longest path between two of the DSP's own registers (ps), from the same functions:
    /// an input register into MREG or PREG is the setup into that register less the setup into
    /// the input register; MREG into PREG is the clock-to-P from MREG less that from PREG; a
    /// P feedback (accumulation) is C's path into PREG.
    fn internal(&self) -> u32 {
        let mut worst = 0;
        let into_m = self.mult && self.mreg;
        for (x, r, setup) in [
            ("A", self.areg, 254),
            ("B", self.breg, 324),
            ("D", self.dreg, 248),
        ] {
            if !r || (x == "D" && !self.dport) {
                continue;
            }
            let next = Dsp {
                areg: false,
                breg: false,
                dreg: false,
                ..*self
            };
            if let Some(req) = next.required(x) {
                worst = worst.max(req.saturating_sub(setup));
            }
        }
        if into_m && self.preg {
            worst = worst.max(1671 - 329);
        }
        if self.creg && self.preg {
            worst = worst.max(1244 - 168);
        }
        if self.preg {
            worst = worst.max(1244);
        }
        worst
    }
}

/// The role of `pin` (bit `b`) on a cell of type `ty` with parameters `p`, or None for a type
/// the analysis does not know.
fn role(ty: &str, p: &Value, pin: &str, _b: usize) -> Option<PinRole> {
    use PinRole::*;
    Some(match ty {
        "FDRE" | "FDSE" | "FDCE" | "FDPE" | "FDRE_1" | "FDSE_1" | "FDCE_1" | "FDPE_1" => {
            match pin {
                "C" => Clock,
                "Q" => Launch(FF_CLK_Q),
                "D" => Setup(0),
                "CE" => Setup(109),
                _ => Setup(404),
            }
        }
        "SRL16E" | "SRLC16E" | "SRLC32E" | "SRL16" | "SRLC16" => match pin {
            "CLK" => Clock,
            "Q31" | "Q15" => Launch(1114),
            "D" => Setup(173),
            "CE" => Setup(109),
            "Q" => Launch(1472), // and address → Q arcs, see `arcs`
            _ => Comb,
        },
        "DSP48E1" => {
            let d = Dsp::new(p);
            match pin {
                "CLK" => Clock,
                "A" | "B" | "C" | "D" => match d.required(pin) {
                    Some(s) => Setup(s),
                    None => Comb,
                },
                "ACIN" | "BCIN" | "PCIN" => match d.required(match pin {
                    "ACIN" => "A",
                    "BCIN" => "B",
                    _ => "C",
                }) {
                    Some(s) => Setup(s),
                    None => Comb,
                },
                "P" | "PCOUT" | "ACOUT" | "BCOUT" | "CARRYOUT" | "CARRYCASCOUT" | "MULTSIGNOUT"
                | "PATTERNDETECT" | "PATTERNBDETECT" | "OVERFLOW" | "UNDERFLOW" => {
                    match d.arrival(pin != "P") {
                        Some(a) => Launch(a),
                        None => Comb,
                    }
                }
                _ => Setup(1244),
            }
        }
        "RAMB18E1" | "RAMB36E1" => match pin {
            "CLKARDCLK" | "CLKBWRCLK" => Clock,
            "DOADO" | "DOPADOP" => Launch(if param_int(p, "DOA_REG") != 0 {
                882
            } else {
                2454
            }),
            "DOBDO" | "DOPBDOP" => Launch(if param_int(p, "DOB_REG") != 0 {
                882
            } else {
                2454
            }),
            "WEA" | "WEBWE" => Setup(532),
            "DIADI" | "DIBDI" | "DIPADIP" | "DIPBDIP" => Setup(737),
            "REGCEAREGCE" | "REGCEB" => Setup(360),
            "RSTREGARSTREG" | "RSTREGB" | "RSTRAMARSTRAM" | "RSTRAMB" => Setup(342),
            _ if pin.starts_with("CASCADE") => Setup(0),
            _ => Setup(566),
        },
        "BUFG" | "BUFGCTRL" => Clock,
        "LUT1" | "LUT2" | "LUT3" | "LUT4" | "LUT5" | "LUT6" | "LUT6_2" | "MUXF7" | "MUXF8"
        | "CARRY4" | "INV" => Comb,
        _ => return None,
    })
}

/// The combinational arcs of a cell: (input pin, bit, output pin, bit, ps).
fn arcs(
    ty: &str,
    p: &Value,
    conns: &HashMap<String, Vec<Value>>,
) -> Vec<(String, usize, String, usize, u32)> {
    let mut v = Vec::new();
    // a LUT input is an arc only if the function depends on it (INIT differs somewhere when
    // the input flips): the three-operand adder's O5 ignores the carry input its O6 uses
    let init = param_bits(p, "INIT");
    let lut = |k: usize, out: &str, v: &mut Vec<(String, usize, String, usize, u32)>| {
        let size = 1usize << k;
        for (i, &d) in LUT_PS[k - 1].iter().enumerate() {
            let matters = match &init {
                Some(bits) => (0..size).any(|x| {
                    let y = x ^ (1 << i);
                    bits.get(x).copied().unwrap_or(false) != bits.get(y).copied().unwrap_or(false)
                }),
                None => true,
            };
            if matters {
                v.push((format!("I{i}"), 0, out.to_string(), 0, d));
            }
        }
    };
    match ty {
        "LUT1" | "LUT2" | "LUT3" | "LUT4" | "LUT5" | "LUT6" => {
            lut(ty[3..].parse().unwrap_or(6), "O", &mut v)
        }
        "LUT6_2" => {
            lut(6, "O6", &mut v);
            lut(5, "O5", &mut v);
        }
        "INV" => v.push(("I".into(), 0, "O".into(), 0, 127)),
        "MUXF7" | "MUXF8" => {
            let (a, b, s) = if ty == "MUXF7" {
                (217, 223, 296)
            } else {
                (104, 94, 273)
            };
            v.push(("I0".into(), 0, "O".into(), 0, a));
            v.push(("I1".into(), 0, "O".into(), 0, b));
            v.push(("S".into(), 0, "O".into(), 0, s));
        }
        "CARRY4" => {
            for &(i, ib, o, ob, d) in CARRY4_PS {
                v.push((i.into(), ib, o.into(), ob, d));
            }
        }
        "SRL16E" | "SRLC16E" | "SRL16" | "SRLC16" => {
            for (i, d) in [631, 472, 407, 238].into_iter().enumerate() {
                v.push((format!("A{i}"), 0, "Q".into(), 0, d));
            }
        }
        "SRLC32E" => {
            for (i, d) in [642, 631, 472, 407, 238].into_iter().enumerate() {
                v.push(("A".into(), i, "Q".into(), 0, d));
            }
        }
        "DSP48E1" => {
            let d = Dsp::new(p);
            let outs: Vec<String> = conns
                .keys()
                .filter(|k| ["P", "PCOUT"].contains(&k.as_str()))
                .cloned()
                .collect();
            for x in ["A", "B", "C", "D", "PCIN"] {
                let key = if x == "PCIN" { "C" } else { x };
                if d.required(key).is_some() || !conns.contains_key(x) {
                    continue;
                }
                for o in &outs {
                    if d.arrival(false).is_some() {
                        continue;
                    }
                    let extra = if o == "PCOUT" { 148 } else { 0 };
                    for ib in 0..conns[x].len() {
                        for ob in 0..conns[o].len() {
                            v.push((x.into(), ib, o.clone(), ob, d.comb(key) + extra));
                        }
                    }
                }
            }
        }
        _ => {}
    }
    v
}

/// Whether the route from `driver` (type, pin) to `sink` (type, pin) is a slice's or a DSP
/// column's dedicated wire (no net delay). `fanout`: sinks of the driving net.
fn dedicated(dty: &str, dpin: &str, sty: &str, spin: &str, fanout: usize) -> bool {
    let lut = dty.starts_with("LUT");
    (dty == "CARRY4" && dpin == "CO" && sty == "CARRY4" && spin == "CI")
        || (lut && fanout == 1 && sty == "CARRY4" && (spin == "S" || spin == "DI"))
        || (lut && sty == "MUXF7" && spin != "S")
        || (dty == "MUXF7" && sty == "MUXF8" && spin != "S")
        || (dty == "DSP48E1" && sty == "DSP48E1" && ["ACIN", "BCIN", "PCIN"].contains(&spin))
}

fn net_ps(fanout: usize) -> u32 {
    NET_PS + NET_FANOUT_PS * (fanout.clamp(1, NET_FANOUT_CAP as usize) as u32 - 1)
}

/// Analyses module `top` of a Yosys JSON netlist (flattened: cells are 7-series primitives).
pub fn analyze(json: &str, top: &str) -> Result<Timing> {
    let v: Value = serde_json::from_str(json)
        .map_err(|e| err(format!("the netlist is not Yosys JSON: {e}")))?;
    let m = v
        .get("modules")
        .and_then(|m| m.get(top))
        .ok_or_else(|| err(format!("the netlist has no module `{top}`")))?;
    let empty = serde_json::Map::new();
    let cells = m.get("cells").and_then(Value::as_object).unwrap_or(&empty);
    let ports = m.get("ports").and_then(Value::as_object).unwrap_or(&empty);

    // the cells in name order (the netlist's own order is kept by serde_json's preserve_order,
    // but name order makes ties deterministic whatever wrote the file)
    let mut names: Vec<&String> = cells.keys().collect();
    names.sort();
    struct Cell<'a> {
        name: &'a str,
        ty: &'a str,
        params: &'a Value,
        conns: HashMap<String, Vec<Value>>,
        dirs: HashMap<String, String>,
    }
    let null = Value::Null;
    let mut cs: Vec<Cell> = Vec::new();
    let mut unknown: Vec<String> = Vec::new();
    for n in &names {
        let c = &cells[*n];
        let ty = c.get("type").and_then(Value::as_str).unwrap_or("");
        let conns: HashMap<String, Vec<Value>> = c
            .get("connections")
            .and_then(Value::as_object)
            .map(|o| {
                o.iter()
                    .map(|(k, v)| (k.clone(), v.as_array().cloned().unwrap_or_default()))
                    .collect()
            })
            .unwrap_or_default();
        let dirs: HashMap<String, String> = c
            .get("port_directions")
            .and_then(Value::as_object)
            .map(|o| {
                o.iter()
                    .map(|(k, v)| (k.clone(), v.as_str().unwrap_or("").to_string()))
                    .collect()
            })
            .unwrap_or_default();
        let params = c.get("parameters").unwrap_or(&null);
        if role(ty, params, "", 0).is_none() && !["GND", "VCC"].contains(&ty) {
            if !unknown.iter().any(|u| u == ty) {
                unknown.push(ty.to_string());
            }
            continue;
        }
        cs.push(Cell {
            name: n.as_str(),
            ty,
            params,
            conns,
            dirs,
        });
    }
    if !unknown.is_empty() {
        return Err(err(format!(
            "the netlist of `{top}` holds cells the timing model does not know: {} (synthesize with `synth_xilinx -family xc7 -flatten` and flatten every module)",
            unknown.join(", ")
        )));
    }

    // drivers and sinks of every net bit
    #[derive(Clone, Copy)]
    struct PinRef {
        cell: usize, // usize::MAX: a top-level port
        pin: u32,    // index into `pins`
        bit: usize,
    }
    let mut pins: Vec<String> = Vec::new();
    let mut pin_id: HashMap<String, u32> = HashMap::new();
    let mut intern = |s: &str, pins: &mut Vec<String>| -> u32 {
        if let Some(&i) = pin_id.get(s) {
            return i;
        }
        pins.push(s.to_string());
        pin_id.insert(s.to_string(), pins.len() as u32 - 1);
        pins.len() as u32 - 1
    };
    let mut driver: HashMap<u64, PinRef> = HashMap::new();
    let mut sinks: HashMap<u64, Vec<PinRef>> = HashMap::new();
    let mut port_names: Vec<String> = Vec::new();
    for (pname, p) in ports {
        let dir = p.get("direction").and_then(Value::as_str).unwrap_or("");
        let bits = p
            .get("bits")
            .and_then(Value::as_array)
            .cloned()
            .unwrap_or_default();
        port_names.push(pname.clone());
        let pi = intern(pname, &mut pins);
        for (b, x) in bits.iter().enumerate() {
            if let Some(n) = bit(x) {
                let r = PinRef {
                    cell: usize::MAX,
                    pin: pi,
                    bit: b,
                };
                if dir == "input" {
                    driver.insert(n, r);
                } else {
                    sinks.entry(n).or_default().push(r);
                }
            }
        }
    }
    for (ci, c) in cs.iter().enumerate() {
        let mut keys: Vec<&String> = c.conns.keys().collect();
        keys.sort();
        for k in keys {
            let pi = intern(k, &mut pins);
            let out = c.dirs.get(k).map(|d| d == "output").unwrap_or(false);
            for (b, x) in c.conns[k].iter().enumerate() {
                if let Some(n) = bit(x) {
                    let r = PinRef {
                        cell: ci,
                        pin: pi,
                        bit: b,
                    };
                    if out {
                        driver.insert(n, r);
                    } else {
                        sinks.entry(n).or_default().push(r);
                    }
                }
            }
        }
    }
    let clock_net = |n: u64| -> bool {
        sinks.get(&n).is_some_and(|s| {
            s.iter().all(|r| {
                r.cell != usize::MAX
                    && matches!(
                        role(
                            cs[r.cell].ty,
                            cs[r.cell].params,
                            &pins[r.pin as usize],
                            r.bit
                        ),
                        Some(PinRole::Clock)
                    )
            })
        })
    };

    // nodes: output pins of cells and input ports (by net bit); arcs through cells
    // arrival[n] = time the net's driver switches; pred[n] = (input net, cell, in pin, in bit)
    let mut arrival: HashMap<u64, u32> = HashMap::new();
    let mut pred: HashMap<u64, (u64, usize, u32, usize)> = HashMap::new();
    // per cell: comb arcs as (in net, out net, delay, in pin, in bit)
    type Arc = (u64, u32, usize, u32, usize);
    let mut fanin: HashMap<u64, Vec<Arc>> = HashMap::new();
    let mut indeg: HashMap<u64, usize> = HashMap::new();
    let mut succ: HashMap<u64, Vec<u64>> = HashMap::new();
    for (ci, c) in cs.iter().enumerate() {
        for (ip, ib, op, ob, d) in arcs(c.ty, c.params, &c.conns) {
            let (Some(i), Some(o)) = (
                c.conns.get(&ip).and_then(|v| v.get(ib)).and_then(bit),
                c.conns.get(&op).and_then(|v| v.get(ob)).and_then(bit),
            ) else {
                continue;
            };
            if clock_net(i) {
                continue;
            }
            // the net delay of the input's net to this pin
            let fo = sinks.get(&i).map_or(1, Vec::len);
            let net = match driver.get(&i) {
                Some(r) if r.cell != usize::MAX => {
                    let dc = &cs[r.cell];
                    if dedicated(dc.ty, &pins[r.pin as usize], c.ty, &ip, fo) {
                        0
                    } else {
                        net_ps(fo)
                    }
                }
                _ => net_ps(fo),
            };
            fanin
                .entry(o)
                .or_default()
                .push((i, net + d, ci, pin_id[&ip], ib));
            *indeg.entry(o).or_default() += 1;
            succ.entry(i).or_default().push(o);
        }
    }
    // start points: launching outputs and input ports
    for (&n, r) in &driver {
        let t = if r.cell == usize::MAX {
            Some(0)
        } else {
            let c = &cs[r.cell];
            match role(c.ty, c.params, &pins[r.pin as usize], r.bit) {
                Some(PinRole::Launch(t)) => Some(t),
                _ => None,
            }
        };
        if let Some(t) = t {
            arrival.insert(n, t);
        }
    }
    // longest paths in topological order (Kahn), nets with no driver start at 0
    let mut queue: Vec<u64> = driver
        .keys()
        .copied()
        .chain(sinks.keys().copied())
        .filter(|n| indeg.get(n).copied().unwrap_or(0) == 0)
        .collect();
    queue.sort_unstable();
    queue.dedup();
    let mut left = indeg.clone();
    let mut done = 0usize;
    while let Some(n) = queue.pop() {
        done += 1;
        if let Some(ins) = fanin.get(&n) {
            let mut best: Option<(u32, (u64, usize, u32, usize))> = None;
            for &(i, d, ci, ip, ib) in ins {
                if let Some(&a) = arrival.get(&i) {
                    let t = a + d;
                    if best.is_none_or(|b| t > b.0) {
                        best = Some((t, (i, ci, ip, ib)));
                    }
                }
            }
            if let Some((t, p)) = best {
                let own = arrival.get(&n).copied().unwrap_or(0);
                if t >= own {
                    arrival.insert(n, t);
                    pred.insert(n, p);
                }
            }
        }
        if let Some(ss) = succ.get(&n) {
            for &s in ss {
                let e = left.get_mut(&s).expect("counted");
                *e -= 1;
                if *e == 0 {
                    queue.push(s);
                }
            }
        }
    }
    if left.values().any(|&d| d > 0) {
        let mut stuck: Vec<&str> = fanin
            .iter()
            .filter(|(n, _)| left.get(n).copied().unwrap_or(0) > 0)
            .flat_map(|(_, v)| v.iter().map(|a| cs[a.2].name))
            .collect();
        stuck.sort_unstable();
        stuck.dedup();
        stuck.truncate(8);
        return Err(err(format!(
            "the netlist of `{top}` has a combinational loop through {}",
            stuck.join(", ")
        )));
    }
    let _ = done;

    // end points
    let name_of = |r: &PinRef| -> String {
        if r.cell == usize::MAX {
            format!("port {}[{}]", pins[r.pin as usize], r.bit)
        } else {
            let c = &cs[r.cell];
            format!("{} ({}).{}[{}]", c.name, c.ty, pins[r.pin as usize], r.bit)
        }
    };
    let mut best: Option<(u32, u64, PinRef, u32, String)> = None; // (total, net, sink, setup, kind)
    let mut sink_nets: Vec<&u64> = sinks.keys().collect();
    sink_nets.sort_unstable();
    for &n in sink_nets {
        let Some(&a) = arrival.get(&n) else { continue };
        let fo = sinks[&n].len();
        for r in &sinks[&n] {
            let (setup, kind) = if r.cell == usize::MAX {
                (0, "output port".to_string())
            } else {
                let c = &cs[r.cell];
                match role(c.ty, c.params, &pins[r.pin as usize], r.bit) {
                    Some(PinRole::Setup(s)) => (s, format!("{} input", c.ty)),
                    _ => continue,
                }
            };
            let net = match driver.get(&n) {
                Some(d) if d.cell != usize::MAX && r.cell != usize::MAX => {
                    if dedicated(
                        cs[d.cell].ty,
                        &pins[d.pin as usize],
                        cs[r.cell].ty,
                        &pins[r.pin as usize],
                        fo,
                    ) {
                        0
                    } else {
                        net_ps(fo)
                    }
                }
                _ => net_ps(fo),
            };
            let total = a + net + setup;
            if best.as_ref().is_none_or(|b| total > b.0) {
                best = Some((total, n, *r, setup, kind));
            }
        }
    }
    // the DSPs' own register-to-register paths
    let mut dsp_worst: Option<(u32, usize)> = None;
    for (ci, c) in cs.iter().enumerate() {
        if c.ty == "DSP48E1" {
            let t = Dsp::new(c.params).internal();
            if dsp_worst.is_none_or(|w| t > w.0) {
                dsp_worst = Some((t, ci));
            }
        }
    }
    let mut path = Vec::new();
    let (period, kind) = match best {
        Some((total, n, r, setup, kind)) if dsp_worst.is_none_or(|w| total >= w.0) => {
            path.push(Step {
                at: format!("{} (setup {setup} ps)", name_of(&r)),
                ps: total,
            });
            let mut cur = n;
            loop {
                let at = arrival.get(&cur).copied().unwrap_or(0);
                let d = &driver.get(&cur);
                let here = match d {
                    Some(d) => name_of(d),
                    None => format!("net {cur}"),
                };
                path.push(Step { at: here, ps: at });
                match pred.get(&cur) {
                    Some(&(i, _, _, _)) => cur = i,
                    None => break,
                }
            }
            path.reverse();
            (total, kind)
        }
        _ => match dsp_worst {
            Some((t, ci)) => {
                path.push(Step {
                    at: format!("{} (DSP48E1) between its own registers", cs[ci].name),
                    ps: t,
                });
                (t, "DSP48E1 internal".to_string())
            }
            None => (0, "no path".to_string()),
        },
    };
    Ok(Timing {
        top: top.to_string(),
        period_ps: period,
        path,
        kind,
        cells: cs.len(),
    })
}

/// The Yosys script that makes the netlist this analysis reads: the README's synthesis
/// (`synth_xilinx -family xc7 -flatten -noiopad`), then every kept module (the adders keep their
/// hierarchy for synthesis) flattened in, written as JSON.
pub fn yosys_script(files: &[std::path::PathBuf], top: &str, json: &std::path::Path) -> String {
    let list: Vec<String> = files
        .iter()
        .map(|f| format!("\"{}\"", f.display()))
        .collect();
    format!(
        "read_verilog {}; synth_xilinx -family xc7 -top {top} -flatten -noiopad; setattr -mod -unset keep_hierarchy; flatten; opt_clean; write_json \"{}\"",
        list.join(" "),
        json.display()
    )
}

/// A generated folder's top module and clock (from its report.json) and its Verilog files.
pub fn read_folder(dir: &std::path::Path) -> Result<(String, f64, Vec<std::path::PathBuf>)> {
    let rp = dir.join("report.json");
    let text = std::fs::read_to_string(&rp).map_err(|e| {
        Error::new(
            ErrorKind::Io,
            format!(
                "{}: {e}; give a folder that mlp2rtl generated (it holds report.json and the .v files) or a Yosys JSON netlist",
                rp.display()
            ),
        )
    })?;
    let r: Value = serde_json::from_str(&text)
        .map_err(|e| Error::new(ErrorKind::Io, format!("{}: {e}", rp.display())))?;
    let top = r
        .get("model")
        .and_then(Value::as_str)
        .ok_or_else(|| Error::new(ErrorKind::Io, format!("{}: no `model` field", rp.display())))?
        .to_string();
    let clock = r.get("clock_mhz").and_then(Value::as_f64).unwrap_or(200.0);
    let mut files: Vec<std::path::PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "v"))
        .collect();
    files.sort();
    Ok((top, clock, files))
}

/// Synthesizes the Verilog `files` with Yosys (`$YOSYS` or `yosys` on PATH) and analyses the
/// netlist of `top`.
pub fn synthesize_and_analyze(files: &[std::path::PathBuf], top: &str) -> Result<Timing> {
    let yosys = crate::verif::rtl::find_tool("yosys", "YOSYS").ok_or_else(|| {
        err("Yosys not found on PATH (nor in $YOSYS): install it with `apt-get install yosys`, or give a netlist written by Yosys' write_json".into())
    })?;
    let dir = std::env::temp_dir().join(crate::verif::rtl::unique_name("mlp2rtl-timing"));
    let _unfinished = crate::interrupt::temp(&dir);
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    let json = dir.join("netlist.json");
    let mut cmd = std::process::Command::new(yosys);
    cmd.args(["-q", "-p", &yosys_script(files, top, &json)])
        .stdin(std::process::Stdio::null());
    let r =
        crate::verif::rtl::run_capture(&mut cmd, "Yosys synthesis (synth_xilinx) of the design")
            .and_then(|_| std::fs::read_to_string(&json).map_err(|e| Error::io(&json, e)))
            .and_then(|t| analyze(&t, top));
    let _ = std::fs::remove_dir_all(&dir);
    r
}

/// The analysis as text: the period and Fmax, the slack at `clock_mhz`, and the path.
pub fn describe(t: &Timing, clock_mhz: f64) -> String {
    let mut s = format!(
        "timing {}: longest path {:.3} ns, estimated Fmax {:.1} MHz ({} cells; cell delays of the 7-series -1 grade, {} ps a net + {} ps a further sink; not placed and routed)\n",
        t.top,
        t.period_ps as f64 / 1000.0,
        t.fmax_mhz(),
        t.cells,
        NET_PS,
        NET_FANOUT_PS
    );
    s.push_str(&format!(
        "  at {clock_mhz} MHz ({:.3} ns): slack {:+.3} ns; {} with the {:.0}% margin left for placement and routing\n",
        1000.0 / clock_mhz,
        t.slack_ns(clock_mhz),
        if t.meets(clock_mhz) { "met" } else { "NOT met" },
        MARGIN * 100.0
    ));
    s.push_str(&format!("  the path (ends at: {}):\n", t.kind));
    for st in &t.path {
        s.push_str(&format!(
            "    {:>8.3} ns  {}\n",
            st.ps as f64 / 1000.0,
            st.at
        ));
    }
    s
}
