//! The hardware IR — THE hub. A `Datapath` is a petgraph graph of operations (input ports,
//! constants, shift-add adders, casts, multipliers, ROMs, registers and the muxes of time-shared
//! units), each with its bit width, signedness, layer and the cycle at which its value is valid.
//! The estimator, the Verilog emitter and the cycle-accurate interpreter all read it; none of them
//! re-derives a schedule.
//!
//! Timing model: tap k (tap 0 = the accept itself) of a vector accepted at cycle t is high at
//! cycle t + k. Every enable and every mux select of the design is an OR of taps, so every
//! action happens at a fixed offset from the vector's acceptance. Vectors are at least II cycles
//! apart, so at most one of any II consecutive taps is high, and the taps of one unit's phases
//! are one-hot. The interpreter keeps every tap (a valid shift register); the RTL makes only the
//! taps it reads, from flip-flops and counters (`control`).

pub mod build;
pub mod control;
pub mod csd;
pub mod dump;
pub mod rules;
pub mod verify;

use crate::quant::Format;
use petgraph::graph::{DiGraph, NodeIndex};

pub type NodeId = NodeIndex<u32>;

/// A set of valid-pipe taps; the signal is their OR.
pub type Taps = Vec<u32>;

/// One addend of an `Add`: `±(src << shift)`.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Term {
    pub src: NodeId,
    pub shift: u32,
    pub neg: bool,
}

#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum Op {
    /// Element `elem` of `in_data` (combinational, valid at the accept cycle).
    Input { elem: usize },
    /// A constant raw code.
    Const { value: i128 },
    /// Σ ±(src << shift), wrapped to the node's width (two's complement).
    Add { terms: Vec<Term> },
    /// Signed product `a · b` (bound to a DSP slice).
    Mul { a: NodeId, b: NodeId },
    /// `cast_fmt` of the source read as a code with `from_frac` fractional bits.
    Cast {
        src: NodeId,
        from_frac: i32,
        fmt: Format,
    },
    /// clamp(src, lo, hi) on raw codes (None: unbounded on that side).
    Clamp {
        src: NodeId,
        lo: Option<i128>,
        hi: Option<i128>,
    },
    /// The hls4ml table index: clamp(trunc_toward_zero(src · 2^shift) + size/2, 0, size − 1).
    TableIndex {
        src: NodeId,
        shift: i32,
        size: usize,
    },
    /// addr = clamp(src, lo, hi) − lo (index of a function ROM over [lo, hi]).
    RangeIndex { src: NodeId, lo: i128, hi: i128 },
    /// The phase of a time-shared unit as a binary number: p when tap `base + p` is high
    /// (0 ≤ p < n), else 0.
    Phase { base: u32, n: u32 },
    /// 1 when the value of `b` is greater than the value of `a` (their codes compared as
    /// integers, each by its own signedness), else 0 (a 1-bit unsigned node).
    Gt { a: NodeId, b: NodeId },
    /// `t` when `c` is 1, else `f` (a 2:1 multiplexer on data).
    Sel { c: NodeId, t: NodeId, f: NodeId },
    /// One-hot mux: the source whose taps are high, else `default` (or 0 when None).
    Mux {
        cases: Vec<(Taps, NodeId)>,
        default: Option<NodeId>,
    },
    /// Registered ROM read: q ← data[addr] at each clock edge where `en` (None: every edge).
    /// ROMs with the same `group` are the two read ports of one block RAM.
    Rom {
        addr: NodeId,
        data: Vec<i128>,
        en: Option<Taps>,
        style: RomStyle,
        group: Option<u32>,
    },
    /// D flip-flop: q ← src at each clock edge where `en` (None: every edge).
    Reg { src: NodeId, en: Option<Taps> },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RomStyle {
    Block,
    Distributed,
}

impl Op {
    /// The nodes this one reads, in the order `sources` lists them, without allocating.
    pub fn for_each_source(&self, mut f: impl FnMut(NodeId)) {
        match self {
            Op::Input { .. } | Op::Const { .. } | Op::Phase { .. } => {}
            Op::Add { terms } => terms.iter().for_each(|t| f(t.src)),
            Op::Mul { a, b } | Op::Gt { a, b } => {
                f(*a);
                f(*b);
            }
            Op::Sel { c, t, f: e } => {
                f(*c);
                f(*t);
                f(*e);
            }
            Op::Cast { src, .. }
            | Op::Clamp { src, .. }
            | Op::TableIndex { src, .. }
            | Op::RangeIndex { src, .. }
            | Op::Rom { addr: src, .. }
            | Op::Reg { src, .. } => f(*src),
            Op::Mux { cases, default } => {
                cases.iter().for_each(|c| f(c.1));
                default.iter().for_each(|&d| f(d));
            }
        }
    }
    /// The nodes this one reads.
    pub fn sources(&self) -> Vec<NodeId> {
        let mut v = Vec::new();
        self.for_each_source(|s| v.push(s));
        v
    }
    pub fn is_sequential(&self) -> bool {
        matches!(self, Op::Rom { .. } | Op::Reg { .. })
    }
    /// Taps this node uses (enables and selects).
    pub fn taps(&self) -> Vec<u32> {
        match self {
            Op::Mux { cases, .. } => cases.iter().flat_map(|c| c.0.iter().copied()).collect(),
            Op::Phase { base, n } => (*base..*base + *n).collect(),
            Op::Rom { en: Some(t), .. } | Op::Reg { en: Some(t), .. } => t.clone(),
            _ => vec![],
        }
    }
}

#[derive(Debug, Clone)]
pub struct Node {
    pub op: Op,
    pub width: u32,
    pub signed: bool,
    /// Index of the model layer this node belongs to (None: input capture / top level).
    pub layer: Option<usize>,
    /// Cycle offset (from acceptance) at which this node carries its vector's value.
    pub cycle: u32,
    /// What the node is, for readable Verilog names and diagnostics ("fc1_u3_acc").
    pub label: String,
}

/// The hardware a layer was bound to. Reports (report.json, report.txt, the dump) show it by
/// the names below.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
pub enum Binding {
    /// Constant shift-add adder trees in LUTs.
    #[serde(rename = "lut-shift-add")]
    LutShiftAdd,
    /// Time-shared DSP multiply-accumulate units.
    #[serde(rename = "dsp-mac")]
    DspMac,
    /// Table ROMs in block RAM.
    #[serde(rename = "rom-block")]
    RomBlock,
    /// Table ROMs in LUTs.
    #[serde(rename = "rom-distributed")]
    RomDistributed,
    /// Element-wise logic (clamp and cast).
    #[serde(rename = "logic")]
    Logic,
}

impl Binding {
    pub fn name(self) -> &'static str {
        match self {
            Binding::LutShiftAdd => "lut-shift-add",
            Binding::DspMac => "dsp-mac",
            Binding::RomBlock => "rom-block",
            Binding::RomDistributed => "rom-distributed",
            Binding::Logic => "logic",
        }
    }
    /// The table ROM binding in block RAM (`block`) or in LUTs.
    pub fn rom(block: bool) -> Binding {
        if block {
            Binding::RomBlock
        } else {
            Binding::RomDistributed
        }
    }
}

impl std::fmt::Display for Binding {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // pad, so that width and alignment in format strings apply as to a &str
        f.pad(self.name())
    }
}

/// How one layer was bound, for reports.
#[derive(Debug, Clone, serde::Serialize)]
pub struct LayerPlan {
    pub index: usize,
    pub name: String,
    pub kind: String,
    pub binding: Binding,
    /// Cycles the layer's hardware is busy per vector (its reuse factor).
    pub reuse: u32,
    /// Parallel units: DSP slices, ROM lanes, ...
    pub parallel: u32,
    pub multipliers: u32,
    pub adders: u32,
    pub start_cycle: u32,
    pub latency: u32,
    /// Pipeline registers inside the layer (adder-tree stages).
    pub stages: u32,
    pub out_width: u32,
    pub reason: String,
}

impl LayerPlan {
    /// The plan of a layer that was not built (`build::build_part`): no hardware.
    pub fn empty(l: &crate::model::Layer) -> Self {
        LayerPlan {
            index: l.index,
            name: l.name.clone(),
            kind: String::new(),
            binding: Binding::Logic,
            reuse: 1,
            parallel: 0,
            multipliers: 0,
            adders: 0,
            start_cycle: 0,
            latency: 0,
            stages: 0,
            out_width: 0,
            reason: String::new(),
        }
    }
}

/// What is known of a value's bits beyond its width: bits [0, lz) are zero, bits [sig, width)
/// copies of bit sig − 1 (or zero when `hz`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BitFacts {
    pub lz: u32,
    pub sig: u32,
    pub hz: bool,
}

#[derive(Debug, Clone)]
pub struct Datapath {
    pub name: String,
    pub graph: DiGraph<Node, ()>,
    pub in_fmt: Format,
    pub out_fmt: Format,
    pub n_in: usize,
    pub n_out: usize,
    /// The registers holding the outputs (element order).
    pub outputs: Vec<NodeId>,
    /// The registers holding every layer's output vector (k = layer k), for diagnostics.
    pub layer_outputs: Vec<Vec<NodeId>>,
    /// `layer_live[k][e]`: element e of layer k's output reaches an output (pruned ones are
    /// constant stand-ins and carry no value).
    pub layer_live: Vec<Vec<bool>>,
    pub latency: u32,
    pub ii: u32,
    pub layers: Vec<LayerPlan>,
    pub clock_mhz: f64,
    /// What is known of each input's bits (empty: nothing beyond its format; a partial build's
    /// inputs stand in for the values of the layers before).
    pub input_facts: Vec<Option<BitFacts>>,
    /// Each input element's own format, with per-element formats (empty: every element is
    /// `in_fmt`). The bus wrappers and the C driver pack each element in its own bits.
    pub in_elems: Vec<Format>,
    /// Each output element's own format, likewise (empty: every element is `out_fmt`).
    pub out_elems: Vec<Format>,
}

impl Datapath {
    pub fn node(&self, id: NodeId) -> &Node {
        &self.graph[id]
    }
    /// Combinational nodes in an order where every source comes first (registers and ROMs are
    /// sources of the combinational graph; their own inputs are read at the clock edge).
    pub fn comb_order(&self) -> Vec<NodeId> {
        let n = self.graph.node_count();
        let mut indeg = vec![0usize; n];
        let mut users: Vec<Vec<usize>> = vec![vec![]; n];
        for id in self.graph.node_indices() {
            let node = &self.graph[id];
            if node.op.is_sequential() {
                continue;
            }
            for s in node.op.sources() {
                if !self.graph[s].op.is_sequential() {
                    indeg[id.index()] += 1;
                    users[s.index()].push(id.index());
                }
            }
        }
        let mut ready: std::collections::VecDeque<usize> =
            (0..n).filter(|&i| indeg[i] == 0).collect();
        let mut order = Vec::with_capacity(n);
        while let Some(i) = ready.pop_front() {
            order.push(NodeIndex::new(i));
            for &u in &users[i] {
                indeg[u] -= 1;
                if indeg[u] == 0 {
                    ready.push_back(u);
                }
            }
        }
        assert_eq!(order.len(), n, "combinational loop in the datapath");
        order
    }
}

/// Muxes with at least this many select taps are candidates for a binary phase select.
pub const MUX_BINARY_MIN: usize = 8;

impl Datapath {
    /// The phase window `(base, n)` of a one-hot mux the RTL selects by a binary phase instead
    /// of one AND-OR per case: the number p of the high tap `base + p` (0 ≤ p < n) indexes a
    /// table of the sources (zero where the mux has no case). Index 0 is the tap before the
    /// mux's first one, so "no tap high" and "tap base high" both give 0 and need no gating.
    /// This holds when at most one tap of [base + 1, base + n) is high at a time, i.e. the
    /// window is no longer than II (vectors are at least II cycles apart; the tap `base` of one
    /// vector may be high together with the last tap of the one before, whose number wins
    /// because p = 0 has no bits). Only muxes without a default, with at least
    /// `MUX_BINARY_MIN` taps filling at least a quarter of a window of at most 256 taps.
    pub fn mux_window(&self, n: NodeId) -> Option<(u32, u32)> {
        let Op::Mux {
            cases,
            default: None,
        } = &self.graph[n].op
        else {
            return None;
        };
        let taps = cases.iter().map(|c| c.0.len()).sum::<usize>();
        let lo = cases.iter().flat_map(|c| c.0.iter()).min().copied()?;
        let hi = cases.iter().flat_map(|c| c.0.iter()).max().copied()?;
        if taps < MUX_BINARY_MIN
            || lo == 0
            || hi - lo + 1 > self.ii
            || hi - lo + 2 > 256
            || 4 * taps < (hi - lo + 2) as usize
        {
            return None;
        }
        Some((lo - 1, hi - lo + 2))
    }
}

/// A two- or three-operand adder the emitter writes as an instance of the design's adder module
/// (kept as its own hierarchy so synthesis builds it on one carry chain instead of merging adder
/// trees into carry-save sums): `s = (a + b) mod 2^w`, `(a − b)`, `(a + b + c)` or
/// `(a + b − c)`, with the subtracted operand last. The `low` bits below the other operands'
/// lowest bit need no adder: they are `a`'s bits (or zeros).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SplitAdd {
    pub a: Term,
    pub b: Term,
    /// The third operand of a ternary adder (subtracted when `sub`).
    pub c: Option<Term>,
    pub sub: bool,
    pub low: u32,
}

impl SplitAdd {
    /// Width of the carry-chain adder.
    pub fn adder_width(&self, w: u32) -> u32 {
        w - self.low
    }
}

impl Datapath {
    /// The two-operand shift-add adders built as adder-module instances (see `SplitAdd`).
    /// Adders reading a product or a feedback mux (the DSP48 post-adder) and adders with a
    /// constant operand stay in the expression they belong to.
    pub fn split_add(&self, n: NodeId) -> Option<SplitAdd> {
        let node = &self.graph[n];
        let Op::Add { terms } = &node.op else {
            return None;
        };
        if terms.len() != 2 && terms.len() != 3 {
            return None;
        }
        let w = node.width;
        for t in terms {
            if t.shift >= w {
                return None;
            }
            match &self.graph[t.src].op {
                Op::Const { .. } | Op::Mul { .. } | Op::Mux { .. } => return None,
                Op::Cast { src, .. } if matches!(self.graph[*src].op, Op::Mul { .. }) => {
                    return None;
                }
                _ => {}
            }
        }
        if terms.iter().filter(|t| t.neg).count() > 1 {
            return None;
        }
        // the positive operands by shift (the lowest first), then the subtracted one
        let mut pos: Vec<Term> = terms.iter().filter(|t| !t.neg).cloned().collect();
        pos.sort_by_key(|t| t.shift);
        let neg = terms.iter().find(|t| t.neg).cloned();
        let sub = neg.is_some();
        let mut ops = pos;
        ops.extend(neg);
        let a = ops[0].clone();
        // below the other operands' lowest bit only `a` has bits (when it is added)
        let others = ops[1..].iter().map(|t| t.shift).min().unwrap_or(0);
        let low = if a.shift <= others {
            others
        } else {
            a.shift.min(others)
        };
        if low >= w {
            return None;
        }
        Some(SplitAdd {
            a,
            b: ops[1].clone(),
            c: ops.get(2).cloned(),
            sub,
            low,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::Binding;

    #[test]
    fn binding_names_are_the_report_strings() {
        let all = [
            (Binding::LutShiftAdd, "lut-shift-add"),
            (Binding::DspMac, "dsp-mac"),
            (Binding::RomBlock, "rom-block"),
            (Binding::RomDistributed, "rom-distributed"),
            (Binding::Logic, "logic"),
        ];
        for (b, s) in all {
            assert_eq!(serde_json::to_string(&b).unwrap(), format!("\"{s}\""));
            assert_eq!(b.to_string(), s);
            // padded like a &str in the text report's columns
            assert_eq!(format!("{b:<16}|"), format!("{s:<16}|"));
        }
        assert_eq!(Binding::rom(true), Binding::RomBlock);
        assert_eq!(Binding::rom(false), Binding::RomDistributed);
    }
}
