//! Builds the `Datapath` for a network under a binding plan: one choice per layer, made by the
//! scheduler. Widths come from exact interval analysis of every node (the `ranges` pass is the
//! interval bookkeeping here); zero weights produce no hardware.
//!
//! Each layer builder first decides, then builds: a plan function computes plain data from the
//! layer alone, without the graph (`lut_plan`, `dsp_plan`, `lane_plan` / `logic_act`, and
//! `chain::chain_plan`), and the builder turns it into nodes (widths from the intervals of the
//! nodes it reads). The plans are unit-tested on their own.

use super::csd::csd;
use super::*;
use crate::error::{Error, ErrorKind, Result};
use crate::model::{ActFunc, Dense, Layer, LayerKind, Network};
use crate::quant::{self, Format, signed_width, unsigned_width};
use crate::reference::hard_tanh_clamp;
use crate::target::Device;

mod chain;
mod share;
mod softmax;
pub use chain::{chainable, chainable_over};
use share::{FxMap, share_pairs};

/// How one layer is bound to hardware.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum LayerChoice {
    /// Dense layer as fully parallel constant shift-add adder trees in LUTs (II = 1); with
    /// `ternary`, the trees add three operands per adder where the target allows.
    Lut { ternary: bool },
    /// Dense layer on `dsps` time-shared DSP multiply-accumulate units.
    /// Time-shared DSP MACs; `ring`: their inputs from a rotating ring of registers even when
    /// the matrix is sparse (every unit then goes over all inputs, zero weights included,
    /// instead of a multiplexer per DSP picking its inputs).
    Dsp { dsps: usize, ring: bool },
    /// Element-wise layer through `lanes` parallel lanes (ROMs for tables), `block` = BRAM.
    /// A softmax: its tables in block RAM when `block`, its products on DSP slices when `lanes`
    /// is not 0, else as logic.
    Act { lanes: usize, block: bool },
    /// This dense layer and the next `dense` − 1 dense layers with the activations between
    /// (dense, activation, dense, ...: 2·`dense` − 1 layers) on one pool of `dsps` DSP MAC
    /// units, each table activation through `ports` table read ports (block RAM when `block`),
    /// the layers overlapping (see `chain`); `ring`: each DSP picks its operands from a small
    /// window of a rotating ring of each layer's inputs instead of one multiplexer over all of
    /// them (zero weights skipped all the same); `wbram` (with `ring`): each DSP's weights and
    /// operand select codes in a block ROM instead of LUT ROMs.
    Chain {
        dsps: usize,
        ports: usize,
        block: bool,
        dense: usize,
        ring: bool,
        wbram: bool,
    },
    /// Built with the `Chain` of an earlier layer.
    Chained,
}

#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Plan {
    pub layers: Vec<LayerChoice>,
}

/// Exact interval of a node's values.
type Iv = (i128, i128);

struct Builder<'a> {
    g: DiGraph<Node, ()>,
    /// identical pure nodes are built once (e.g. the input mux every DSP of a layer shares)
    memo: FxMap<(Op, u32, bool, u32), NodeId>,
    /// next free block-RAM group number
    rom_groups: u32,
    iv: Vec<Iv>,
    dev: &'a Device,
    /// Combinational time available per cycle (ns).
    avail: f64,
    /// The layer being built uses ternary adders in its trees.
    ternary: bool,
    /// The layer being built: registers it adds are its own, whichever layer they read.
    layer: Option<usize>,
}

/// Width and signedness of a node holding values in `iv`.
fn width_of(iv: Iv, signed: bool) -> u32 {
    if signed {
        signed_width(iv.0, iv.1)
    } else {
        unsigned_width(iv.1.max(0))
    }
}

impl<'a> Builder<'a> {
    fn add(
        &mut self,
        op: Op,
        iv: Iv,
        signed: bool,
        layer: Option<usize>,
        cycle: u32,
        label: String,
    ) -> NodeId {
        let width = width_of(iv, signed);
        self.add_w(op, iv, width, signed, layer, cycle, label)
    }
    #[allow(clippy::too_many_arguments)]
    fn add_w(
        &mut self,
        op: Op,
        iv: Iv,
        width: u32,
        signed: bool,
        layer: Option<usize>,
        cycle: u32,
        label: String,
    ) -> NodeId {
        let key = (op, width, signed, cycle);
        if let Some(&id) = self.memo.get(&key) {
            return id;
        }
        let id = self.add_unique(key.0.clone(), iv, width, signed, layer, cycle, label);
        self.memo.insert(key, id);
        id
    }
    /// Adds a node that must not be shared with an identical one (it is patched after creation).
    #[allow(clippy::too_many_arguments)]
    fn add_unique(
        &mut self,
        op: Op,
        iv: Iv,
        width: u32,
        signed: bool,
        layer: Option<usize>,
        cycle: u32,
        label: String,
    ) -> NodeId {
        let srcs = op.sources();
        let id = self.g.add_node(Node {
            op,
            width,
            signed,
            layer,
            cycle,
            label,
        });
        for s in srcs {
            self.g.add_edge(s, id, ());
        }
        self.iv.push(iv);
        debug_assert_eq!(self.iv.len(), self.g.node_count());
        id
    }
    fn ivl(&self, n: NodeId) -> Iv {
        self.iv[n.index()]
    }
    fn cycle(&self, n: NodeId) -> u32 {
        self.g[n].cycle
    }
    fn konst(&mut self, v: i128, layer: Option<usize>, label: String) -> NodeId {
        self.add(Op::Const { value: v }, (v, v), true, layer, 0, label)
    }
    fn reg(&mut self, src: NodeId, en: Option<Taps>, cycle: u32, label: String) -> NodeId {
        let (iv, w, s, layer) = (
            self.ivl(src),
            self.g[src].width,
            self.g[src].signed,
            self.g[src].layer.max(self.layer),
        );
        self.add_w(Op::Reg { src, en }, iv, w, s, layer, cycle, label)
    }
    /// A time-shared unit's result `src`, kept from tap `at` on: registered there (valid from
    /// at + 1), unless it is the unit's last result of the vector (`last`), which stays valid
    /// until the next vector's.
    fn stage(&mut self, src: NodeId, last: bool, at: u32, label: String) -> NodeId {
        if last {
            src
        } else {
            self.reg(src, Some(vec![at]), at + 1, label)
        }
    }
    /// Delay of an adder of width w (ns): its LUT level, into the carry chain and out of it,
    /// and the CARRY4s after the first.
    fn t_add(&self, w: u32) -> f64 {
        self.dev.t_lut + self.dev.t_carry_io + self.dev.t_carry4 * (w.div_ceil(4) - 1) as f64
    }
    /// Whether a block-RAM read (no output register) leaves too little of its cycle for what
    /// usually follows it: a net to a few tens of adders and one 16-bit adder.
    pub(super) fn bram_late(&self) -> bool {
        self.dev.t_bram - self.dev.t_clk_q + self.dev.fanout(32) + self.t_add(16) > self.avail
    }
    /// When the value of `n` is there after the clock edge that launches it (ns beyond a
    /// register's clock to Q): a block-RAM read without the output register comes late.
    fn launch(&self, n: NodeId) -> f64 {
        match self.g[n].op {
            Op::Rom {
                style: RomStyle::Block,
                ..
            } => (self.dev.t_bram - self.dev.t_clk_q).max(0.0),
            _ => 0.0,
        }
    }
    /// Delay of a table index (`Op::TableIndex`, `Op::RangeIndex`) over a source of `w` bits:
    /// the LUT before the carry chain (the rounding increment's condition), the chain, beside
    /// which the clamps compare, and the LUT level that selects.
    fn t_index(&self, w: u32) -> f64 {
        self.t_add(w) + 2.0 * self.dev.t_lut
    }
    /// Delay from a ROM's address to its data register: a block RAM's address setup, or a LUT
    /// ROM's tree (a LUT6 per 64 entries, MUXF7/MUXF8 up to 256, a LUT level per further ×4).
    fn t_rom_addr(&self, size: usize, block: bool) -> f64 {
        if block {
            // (the setup, and the net that reaches it)
            return self.dev.t_bram_addr + crate::timing::NET_PS as f64 / 1000.0;
        }
        let bits = size.max(2).next_power_of_two().trailing_zeros();
        let f78 = if bits > 6 { self.dev.t_muxf } else { 0.0 };
        self.dev.t_lut + f78 + self.dev.t_lut * bits.saturating_sub(8).div_ceil(2) as f64
    }
    /// Delay of the mux of a read port over `n` sources: one-hot AND-ORs (three cases a LUT6
    /// level), or from `MUX_BINARY_MIN` cases on a binary phase through 16:1 muxes (LUT6,
    /// MUXF7, MUXF8) and a LUT level per further ×4.
    fn t_mux(&self, n: usize) -> f64 {
        let t = self.dev.t_lut;
        if n <= 1 {
            0.0
        } else if n < crate::hw::MUX_BINARY_MIN {
            t * (n as f64).log(3.0).ceil()
        } else {
            let groups = n.div_ceil(16) as f64;
            t + self.dev.t_muxf + t * groups.log(4.0).ceil()
        }
    }
    /// The registers a table read port over `reads` sources of `w` bits into a ROM of `size`
    /// entries puts before its ROM so that each cycle's logic fits (each one cycle later): 0;
    /// 1, after the mux (or after the index when there is no mux); 2, after both.
    pub(super) fn port_shift(&self, reads: usize, w: u32, size: usize, block: bool) -> u32 {
        let (m, i, r) = (
            self.t_mux(reads),
            self.t_index(w),
            self.t_rom_addr(size, block),
        );
        if m + i + r <= self.avail {
            0
        } else if reads > 1 && i + r > self.avail {
            2
        } else {
            1
        }
    }
    /// Delay of an adder of `n` operands: a ternary adder computes its compressor carry in one
    /// LUT and routes it to the next bit's LUT before the carry chain.
    fn t_addn(&self, n: usize, w: u32) -> f64 {
        self.t_add(w) + if n >= 3 { self.dev.t_lut } else { 0.0 }
    }
    /// Delay of a cast of a `w`-bit value with `from_frac` fraction bits to `fmt`: the rounding
    /// increment (a carry chain) when it rounds away dropped bits, and when it saturates a LUT
    /// level for the overflow test and one for the select. A truncating, wrapping cast is wiring.
    fn t_cast(&self, w: u32, from_frac: i32, fmt: &Format) -> f64 {
        let round = from_frac > fmt.frac() && fmt.rounding != quant::Rounding::Trn;
        let sat = fmt.overflow != quant::Overflow::Wrap;
        (if round { self.t_add(w) } else { 0.0 }) + if sat { 2.0 * self.dev.t_lut } else { 0.0 }
    }
    fn cast(
        &mut self,
        src: NodeId,
        from_frac: i32,
        fmt: Format,
        layer: usize,
        label: String,
    ) -> NodeId {
        let (lo, hi) = self.ivl(src);
        let iv = quant::cast_interval(lo, hi, from_frac, &fmt);
        let c = self.cycle(src);
        // the node holds raw codes of fmt: its width is the format's, its interval possibly narrower
        self.add_w(
            Op::Cast {
                src,
                from_frac,
                fmt,
            },
            iv,
            fmt.bits,
            fmt.signed,
            Some(layer),
            c,
            label,
        )
    }
}

fn term_iv(iv: Iv, shift: u32, neg: bool) -> Iv {
    let (a, b) = (iv.0 << shift, iv.1 << shift);
    if neg { (-b, -a) } else { (a, b) }
}

/// A one-hot mux's cases from (tap, source) pairs: one case per source, in the order the
/// sources first come (`add_case` for each pair, without its search through the cases).
fn group_cases(pairs: impl Iterator<Item = (u32, NodeId)>) -> Vec<(Taps, NodeId)> {
    let mut cases: Vec<(Taps, NodeId)> = Vec::new();
    let mut at: std::collections::HashMap<NodeId, usize> = Default::default();
    for (t, src) in pairs {
        match at.entry(src) {
            std::collections::hash_map::Entry::Occupied(e) => cases[*e.get()].0.push(t),
            std::collections::hash_map::Entry::Vacant(e) => {
                e.insert(cases.len());
                cases.push((vec![t], src));
            }
        }
    }
    cases
}

/// Adds tap `t` to the case of `src` in a one-hot mux's cases (one case per source).
fn add_case(cases: &mut Vec<(Taps, NodeId)>, t: u32, src: NodeId) {
    match cases.iter_mut().find(|c| c.1 == src) {
        Some(c) => c.0.push(t),
        None => cases.push((vec![t], src)),
    }
}

/// Builds the datapath of `net` under `plan`.
pub fn build(net: &Network, plan: &Plan, dev: &Device, clock_mhz: f64) -> Result<Datapath> {
    if plan.layers.len() != net.layers.len() {
        return Err(Error::new(
            ErrorKind::Hardware,
            "internal: plan does not match the network",
        ));
    }
    let mut b = Builder::new(dev, clock_mhz);
    // prune: which values anybody needs, from the outputs back to the inputs
    let needed = needed_values(net);
    let cur = input_capture(&mut b, net, &needed[0]);
    let mut built = Built::default();
    let cur = build_layers(
        &mut b,
        net,
        plan,
        0..net.layers.len(),
        cur,
        1,
        &needed,
        &mut built,
    )?;
    let dp = datapath(net, b.g, cur, built, net.output_fmt(), &needed, clock_mhz);
    // the IR's invariants (linear; about 2% of a compile, see `verify`)
    super::verify::verify(&dp).map_err(|e| {
        // (the node's label says which layer built it)
        let at = e
            .node
            .map(|n| format!(" [{}]", dp.graph[NodeId::new(n)].label))
            .unwrap_or_default();
        Error::new(ErrorKind::Hardware, format!("internal: {e}{at}"))
    })?;
    Ok(dp)
}

/// The values entering a layer, as a build of the layers before it leaves them: the cycle the
/// layer starts, and per element its interval, width, signedness and the cycle it is valid
/// from (None: nobody reads it).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Entry {
    pub start: u32,
    pub elems: Vec<Option<EntryValue>>,
}

/// One value entering a layer (`Entry`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EntryValue {
    pub iv: (i128, i128),
    pub width: u32,
    pub signed: bool,
    pub cycle: u32,
    /// A constant (its interval's one value).
    pub konst: bool,
    /// What the estimate of the layers before knows of its bits.
    pub facts: Option<BitFacts>,
}

/// A build of some layers of a network alone (`build_part`).
pub struct Part {
    /// The layers built; the others have empty plans and no nodes.
    pub dp: Datapath,
    /// What each layer built hands on to the next (index: layer − the range's start).
    pub exits: Vec<Entry>,
}

/// Builds the layers `range` of `net` under `plan` alone, their input standing in for the layers
/// before (`entry`: as they leave it; None for the network's inputs), their output the design's.
/// What the scheduler prices an option of a layer with: the cost of the layers' hardware does
/// not depend on how the layers around them are built, only on the values they read.
pub fn build_part(
    net: &Network,
    plan: &Plan,
    dev: &Device,
    clock_mhz: f64,
    range: std::ops::Range<usize>,
    entry: Option<&Entry>,
) -> Result<Part> {
    let nl = net.layers.len();
    if plan.layers.len() != nl
        || range.start >= range.end
        || range.end > nl
        || (range.start > 0 && entry.is_none())
    {
        return Err(Error::new(
            ErrorKind::Hardware,
            "internal: plan or range does not match the network",
        ));
    }
    let mut b = Builder::new(dev, clock_mhz);
    let needed = needed_values(net);
    let (cur, start) = match entry {
        None => (input_capture(&mut b, net, &needed[0]), 1),
        Some(en) => {
            let cur = en
                .elems
                .iter()
                .enumerate()
                .map(|(e, v)| match v {
                    // a constant stands in as that constant
                    Some(v) if needed[range.start].get(e) == Some(&true) && v.konst => b.add_w(
                        Op::Const { value: v.iv.0 },
                        v.iv,
                        v.width,
                        v.signed,
                        None,
                        v.cycle,
                        format!("x{e}_const"),
                    ),
                    Some(v) if needed[range.start].get(e) == Some(&true) => {
                        let i = b.add_w(
                            Op::Input { elem: e },
                            v.iv,
                            v.width,
                            v.signed,
                            None,
                            0,
                            format!("x{e}"),
                        );
                        let c = v.cycle.max(1);
                        b.reg(i, Some(vec![c - 1]), c, format!("x{e}_q"))
                    }
                    _ => b.konst(0, None, format!("x{e}_unused")),
                })
                .collect();
            (cur, en.start)
        }
    };
    let mut built = Built::default();
    let end = range.end;
    let cur = build_layers(&mut b, net, plan, range, cur, start, &needed, &mut built)?;
    let exits = built
        .plans
        .iter()
        .zip(&built.outputs)
        .map(|(p, out)| Entry {
            start: p.start_cycle + p.latency,
            elems: out
                .iter()
                .zip(&needed[p.index + 1])
                .map(|(&n, &live)| {
                    live.then(|| EntryValue {
                        iv: b.ivl(n),
                        width: b.g[n].width,
                        signed: b.g[n].signed,
                        cycle: b.g[n].cycle,
                        konst: matches!(b.g[n].op, Op::Const { .. }),
                        facts: None,
                    })
                })
                .collect(),
        })
        .collect();
    let out_fmt = net.layers[end - 1].out_fmt;
    let mut dp = datapath(net, b.g, cur, built, out_fmt, &needed, clock_mhz);
    dp.n_in = entry.map_or(net.input.size, |e| e.elems.len());
    if let Some(en) = entry {
        dp.input_facts = en.elems.iter().map(|v| v.and_then(|v| v.facts)).collect();
    }
    dp.n_out = dp.outputs.len();
    // (a part of the network has no bus)
    dp.in_elems.clear();
    dp.out_elems.clear();
    // the layers not built: empty plans, so the per-layer estimate keeps the model's indices
    let mut layers: Vec<LayerPlan> = Vec::with_capacity(nl);
    let mut it = std::mem::take(&mut dp.layers).into_iter().peekable();
    for (k, l) in net.layers.iter().enumerate() {
        match it.peek() {
            Some(p) if p.index == k => layers.push(it.next().expect("peeked")),
            _ => layers.push(LayerPlan::empty(l)),
        }
    }
    dp.layers = layers;
    Ok(Part { dp, exits })
}

/// The layer plans and output vectors of the layers built so far.
#[derive(Default)]
struct Built {
    plans: Vec<LayerPlan>,
    outputs: Vec<Vec<NodeId>>,
}

impl<'a> Builder<'a> {
    fn new(dev: &'a Device, clock_mhz: f64) -> Self {
        let period = 1000.0 / clock_mhz;
        Builder {
            g: DiGraph::new(),
            memo: Default::default(),
            rom_groups: 0,
            iv: vec![],
            dev,
            avail: (dev.usable(period) - dev.t_reg).max(0.2),
            ternary: false,
            layer: None,
        }
    }
}

/// Input capture: one register per used input, enabled by the accept (tap 0).
fn input_capture(b: &mut Builder, net: &Network, used: &[bool]) -> Vec<NodeId> {
    let fmt = net.input.fmt;
    let mut cur: Vec<NodeId> = Vec::with_capacity(net.input.size);
    for (e, &read) in used.iter().enumerate().take(net.input.size) {
        let ef = net.input.elem(e);
        if read && ef.bits == 0 {
            // a 0-bit element is the constant 0 (it has no bits in in_data)
            cur.push(b.konst(0, None, format!("in{e}_zero")));
        } else if read {
            // the element's range, as codes of the input's layer-wide format (the port holds
            // the element's own code; the RTL aligns it)
            let iv = (
                quant::elem_to_common(ef.min_raw(), &ef, &fmt),
                quant::elem_to_common(ef.max_raw(), &ef, &fmt),
            );
            let i = b.add_w(
                Op::Input { elem: e },
                iv,
                fmt.bits,
                fmt.signed,
                None,
                0,
                format!("in{e}"),
            );
            cur.push(b.reg(i, Some(vec![0]), 1, format!("in{e}_q")));
        } else {
            // an input nobody reads: a constant stands in for it (it is never used)
            cur.push(b.konst(0, None, format!("in{e}_unused")));
        }
    }
    cur
}

/// The datapath of what `b` built.
fn datapath(
    net: &Network,
    graph: DiGraph<Node, ()>,
    outputs: Vec<NodeId>,
    built: Built,
    out_fmt: Format,
    needed: &[Vec<bool>],
    clock_mhz: f64,
) -> Datapath {
    let latency = built.plans.last().map_or(1, |p| p.start_cycle + p.latency);
    let ii = built
        .plans
        .iter()
        .map(|p| p.reuse)
        .max()
        .unwrap_or(1)
        .max(1);
    Datapath {
        name: net.name.clone(),
        graph,
        in_fmt: net.input.fmt,
        out_fmt,
        n_in: net.input.size,
        n_out: net.output_size(),
        outputs,
        layer_outputs: built.outputs,
        layer_live: needed[1..].to_vec(),
        latency,
        ii,
        layers: built.plans,
        clock_mhz,
        // per-element inputs: only the bits of each element's own format can be set
        input_facts: match &net.input.elems {
            Some(es) => es
                .iter()
                .map(|ef| {
                    let sh = (net.input.fmt.frac() - ef.frac()).max(0) as u32;
                    (ef.bits > 0).then_some(BitFacts {
                        lz: sh,
                        sig: sh + ef.bits,
                        hz: !ef.signed,
                    })
                })
                .collect(),
            None => Vec::new(),
        },
        in_elems: net.input.elems.clone().unwrap_or_default(),
        out_elems: net.output_elems().cloned().unwrap_or_default(),
    }
}

/// Builds the layers `range` from their input `cur` (starting at cycle `start`) and returns
/// the last one's output.
#[allow(clippy::too_many_arguments)]
fn build_layers(
    b: &mut Builder,
    net: &Network,
    plan: &Plan,
    range: std::ops::Range<usize>,
    mut cur: Vec<NodeId>,
    mut start: u32,
    needed: &[Vec<bool>],
    built: &mut Built,
) -> Result<Vec<NodeId>> {
    let first = range.start;
    for k in range {
        let (l, choice) = (&net.layers[k], &plan.layers[k]);
        let need = &needed[k + 1];
        b.layer = Some(k);
        if let LayerChoice::Chain {
            dsps,
            ports,
            block,
            dense,
            ring,
            wbram,
        } = *choice
        {
            let span = (2 * dense).max(2) - 1;
            if !plan
                .layers
                .get(k + 1..k + span)
                .is_some_and(|c| dense >= 2 && c.iter().all(|c| *c == LayerChoice::Chained))
            {
                return Err(Error::new(
                    ErrorKind::Hardware,
                    "internal: a DSP chain must be followed by its layers",
                ));
            }
            let chain = chain::dense_chain(
                b, net, k, dense, &cur, start, dsps, ports, block, ring, wbram, needed,
            )?;
            for (out, lp) in chain {
                start = lp.start_cycle + lp.latency;
                built.plans.push(lp);
                built.outputs.push(out.clone());
                cur = out;
            }
            continue;
        }
        if *choice == LayerChoice::Chained {
            if first + built.plans.len() > k {
                continue;
            }
            return Err(Error::new(
                ErrorKind::Hardware,
                format!("internal: {} is chained to no DSP chain", l.label()),
            ));
        }
        let (out, lp) = match (&l.kind, choice) {
            (LayerKind::Dense(d), LayerChoice::Lut { ternary }) => {
                b.ternary = *ternary && b.dev.ternary;
                let r = dense_lut(b, l, d, &cur, start, need);
                b.ternary = false;
                r?
            }
            (LayerKind::Dense(d), LayerChoice::Dsp { dsps, ring }) => {
                dense_dsp(b, l, d, &cur, start, *dsps, *ring, need)?
            }
            (LayerKind::Act(_), LayerChoice::Act { lanes, block }) => {
                act(b, l, &cur, start, *lanes, *block, need)?
            }
            // (an argmax has the one choice `Act { lanes: 1, .. }`: its comparison tree)
            (LayerKind::ArgMax, LayerChoice::Act { .. }) => argmax(b, l, &cur, start, need),
            // (`lanes`: 0 for the products in logic, else on DSP slices)
            (LayerKind::Softmax(sm), LayerChoice::Act { lanes, block }) => {
                softmax::softmax(b, l, sm, &cur, start, *block, *lanes > 0, need)?
            }
            _ => {
                return Err(Error::new(
                    ErrorKind::Hardware,
                    format!("internal: choice {choice:?} does not fit {}", l.label()),
                ));
            }
        };
        start = lp.start_cycle + lp.latency;
        built.plans.push(lp);
        built.outputs.push(out.clone());
        cur = out;
    }
    Ok(cur)
}

/// `needed[k][e]`: whether element e of layer k's input (k = layers: the network output) is read
/// by anything that reaches an output. A dense unit nobody reads and the activations feeding only
/// zero weights produce no hardware.
pub fn needed_values(net: &Network) -> Vec<Vec<bool>> {
    let nl = net.layers.len();
    let mut needed = vec![Vec::new(); nl + 1];
    needed[nl] = vec![true; net.output_size()];
    for k in (0..nl).rev() {
        let l = &net.layers[k];
        needed[k] = match &l.kind {
            LayerKind::Dense(d) => {
                d.w.iter()
                    .map(|row| row.iter().zip(&needed[k + 1]).any(|(&w, &n)| n && w != 0))
                    .collect()
            }
            LayerKind::Act(_) => needed[k + 1].clone(),
            // every input takes part in the comparison
            LayerKind::ArgMax => vec![needed[k + 1].iter().any(|&n| n); l.n_in],
            // every input takes part in the sum (and the maximum)
            LayerKind::Softmax(_) => vec![needed[k + 1].iter().any(|&n| n); l.n_in],
        };
    }
    needed
}

/// An argmax layer: a tree of comparisons, one level a cycle. Each node of the tree takes two
/// (value, index) pairs, the left one of lower indices, and keeps the right one only when its
/// value is strictly greater (ties: the lowest index); the root's index is the output (an
/// unsigned integer of the layer's output width).
fn argmax(
    b: &mut Builder,
    l: &Layer,
    x: &[NodeId],
    o: u32,
    need: &[bool],
) -> (Vec<NodeId>, LayerPlan) {
    let li = l.index;
    let bits = l.out_fmt.bits;
    let mut level: Vec<(NodeId, NodeId)> = x
        .iter()
        .enumerate()
        .map(|(e, &v)| {
            let i = b.add_w(
                Op::Const { value: e as i128 },
                (e as i128, e as i128),
                bits,
                false,
                Some(li),
                0,
                format!("{}_i{e}", l.name),
            );
            (v, i)
        })
        .collect();
    let (mut c, mut depth, mut cmps) = (o, 0u32, 0u32);
    if !need.iter().any(|&n| n) {
        let y = unused(b, li, format!("{}_y", l.name));
        level = vec![(y, y)];
    }
    loop {
        let mut next = Vec::with_capacity(level.len().div_ceil(2));
        for (n, pair) in level.chunks(2).enumerate() {
            let (v, i) = match pair {
                [(va, ia), (vb, ib)] => {
                    let gt = b.add_w(
                        Op::Gt { a: *va, b: *vb },
                        (0, 1),
                        1,
                        false,
                        Some(li),
                        c,
                        format!("{}_l{depth}_{n}_gt", l.name),
                    );
                    let (ia_, ib_) = (b.ivl(*va), b.ivl(*vb));
                    let viv = (ia_.0.min(ib_.0), ia_.1.max(ib_.1));
                    let v = b.add(
                        Op::Sel {
                            c: gt,
                            t: *vb,
                            f: *va,
                        },
                        viv,
                        true,
                        Some(li),
                        c,
                        format!("{}_l{depth}_{n}_v", l.name),
                    );
                    let (ja, jb) = (b.ivl(*ia), b.ivl(*ib));
                    let i = b.add_w(
                        Op::Sel {
                            c: gt,
                            t: *ib,
                            f: *ia,
                        },
                        (ja.0.min(jb.0), ja.1.max(jb.1)),
                        bits,
                        false,
                        Some(li),
                        c,
                        format!("{}_l{depth}_{n}_i", l.name),
                    );
                    cmps += 1;
                    (v, i)
                }
                [(v, i)] => (*v, *i),
                _ => unreachable!("chunks of two"),
            };
            let last = level.len() <= 2 && l.out_elems.is_none();
            // the root keeps only its index (and its value, when that is an output)
            let vr = if last {
                v
            } else {
                b.reg(
                    v,
                    Some(vec![c]),
                    c + 1,
                    format!("{}_l{depth}_{n}_vq", l.name),
                )
            };
            let ir = b.reg(
                i,
                Some(vec![c]),
                c + 1,
                format!("{}_l{depth}_{n}_iq", l.name),
            );
            next.push((vr, ir));
        }
        level = next;
        c += 1;
        depth += 1;
        if level.len() == 1 {
            break;
        }
    }
    let (v, y) = level[0];
    let outs = match &l.out_elems {
        // with the maximum: the index and the value, each placed in the layer-wide format
        Some(es) => {
            let iq = b.cast(y, es[0].frac(), l.out_fmt, li, format!("{}_yi", l.name));
            let vq = b.cast(v, es[1].frac(), l.out_fmt, li, format!("{}_yv", l.name));
            vec![iq, vq]
        }
        None => vec![y],
    };
    (outs, logic_plan(l, cmps, cmps, o, depth, depth, bits))
}

/// The plan of a layer of logic (II 1) started at cycle `o`.
fn logic_plan(
    l: &Layer,
    parallel: u32,
    adders: u32,
    o: u32,
    latency: u32,
    stages: u32,
    out_width: u32,
) -> LayerPlan {
    LayerPlan {
        index: l.index,
        name: l.name.clone(),
        kind: l.type_name().into(),
        binding: Binding::Logic,
        reuse: 1,
        parallel,
        multipliers: 0,
        adders,
        start_cycle: o,
        latency,
        stages,
        out_width,
        reason: String::new(),
    }
}

/// The stand-in for a value nobody reads (no hardware; named so lint knows it is unused).
fn unused(b: &mut Builder, layer: usize, label: String) -> NodeId {
    b.konst(0, Some(layer), format!("{label}_unused"))
}

/// For unit j: the accumulator frac F, the shift applied to products, the aligned bias.
struct UnitArith {
    f: i32,
    prod_shift: u32,
}

fn unit_arith(l: &Layer, d: &Dense) -> UnitArith {
    UnitArith {
        f: d.acc.frac(),
        prod_shift: d.product_shift(l.in_fmt.frac()),
    }
}

/// Level-synchronous balanced adder tree over `terms`, registering a whole level when its
/// arrival time would exceed the clock. Returns (sum node, registers inserted, arrival ns).
/// `wrap` forces every adder to that width (explicit narrow accumulators). Without `wrap`, a
/// pair's common shift and a common minus sign are taken out of its adder and carried up as
/// the term of the sum, so every adder is as narrow as its operands allow.
fn adder_tree(
    b: &mut Builder,
    mut level: Vec<(Term, f64)>,
    layer: usize,
    label: &str,
    wrap: Option<u32>,
    adders: &mut u32,
) -> (NodeId, u32, f64) {
    let mut regs = 0u32;
    let mut depth = 0;
    loop {
        if level.len() == 1 {
            let (t, arr) = level[0].clone();
            if !t.neg && t.shift == 0 {
                return (t.src, regs, arr);
            }
        }
        // pair neighbours: (adder terms, arrival, interval, shift and sign carried up)
        let mut planned: Vec<(Vec<Term>, f64, Iv, u32, bool)> = Vec::new();
        let mut i = 0;
        // operands per adder: three where the target has ternary adders (a wrapping tree adds
        // two at a time)
        let arity = if b.ternary && wrap.is_none() { 3 } else { 2 };
        while i < level.len() {
            let mut n = arity.min(level.len() - i);
            // a constant goes into a two-operand adder (x + k is one LUT a bit; a ternary
            // adder with a constant operand is not an adder-module instance)
            if n == 3
                && level[i..i + 3]
                    .iter()
                    .any(|t| matches!(b.g[t.0.src].op, Op::Const { .. }))
            {
                n = 2;
            }
            let mut ts: Vec<Term> = level[i..i + n].iter().map(|t| t.0.clone()).collect();
            let arr = level[i..i + n].iter().map(|t| t.1).fold(0.0, f64::max);
            let (mut up_shift, mut up_neg) = (0u32, false);
            if wrap.is_none() && n >= 2 {
                up_shift = ts.iter().map(|t| t.shift).min().unwrap_or(0);
                // at most one subtracted operand per adder: when most are negative, all signs
                // flip and the minus is carried up
                up_neg = ts.iter().filter(|t| t.neg).count() >= 2;
                for t in ts.iter_mut() {
                    t.shift -= up_shift;
                    t.neg ^= up_neg;
                }
            }
            let iv = ts.iter().fold((0i128, 0i128), |acc, t| {
                let ti = term_iv(b.ivl(t.src), t.shift, t.neg);
                (acc.0 + ti.0, acc.1 + ti.1)
            });
            planned.push((ts, arr, iv, up_shift, up_neg));
            i += n;
        }
        // would this level be too slow? then register the current level's sources first
        let fresh = level.iter().all(|t| t.1 == 0.0);
        let slow = !fresh
            && planned.iter().any(|(ts, arr, iv, _, _)| {
                // (a lone term left with a minus at the root is a negation: a carry chain too)
                (ts.len() > 1 || (level.len() == 1 && ts[0].neg))
                    && arr + b.t_addn(ts.len(), wrap.unwrap_or_else(|| signed_width(iv.0, iv.1)))
                        > b.avail
            });
        if slow {
            for (t, arr) in level.iter_mut() {
                let c = b.cycle(t.src) + 1;
                t.src = b.reg(t.src, None, c, format!("{label}_p{depth}"));
                *arr = 0.0;
            }
            regs += 1;
            continue;
        }
        let mut next: Vec<(Term, f64)> = Vec::new();
        for (ts, arr, iv, up_shift, up_neg) in planned {
            if ts.len() == 1 && !ts[0].neg && ts[0].shift == 0 {
                next.push((
                    Term {
                        src: ts[0].src,
                        shift: up_shift,
                        neg: up_neg,
                    },
                    arr,
                ));
                continue;
            }
            if ts.len() == 1 && level.len() > 1 {
                // an odd one out keeps its shift and sign for the next level
                next.push((ts[0].clone(), arr));
                continue;
            }
            let c = b.cycle(ts[0].src);
            let (iv, w) = match wrap {
                Some(w) => ((quant::min_signed(w), quant::max_signed(w)), w),
                None => (iv, signed_width(iv.0, iv.1)),
            };
            let t = b.t_addn(ts.len(), w);
            *adders += (ts.len() > 1) as u32;
            let n = b.add_w(
                Op::Add { terms: ts },
                iv,
                w,
                true,
                Some(layer),
                c,
                format!("{label}_a{depth}"),
            );
            next.push((
                Term {
                    src: n,
                    shift: up_shift,
                    neg: up_neg,
                },
                arr + t,
            ));
        }
        level = next;
        depth += 1;
    }
}

/// A unit's label and the terms of its sum, each with its arrival time (ns).
type UnitTerms = (String, Vec<(Term, f64)>);

/// One unit of a dense layer as constant shift-add terms: each non-zero product as its input
/// and the canonical signed digits of its weight (`±2^k`), and the bias constant the sum
/// starts from (None when it is zero and the sum has other terms).
#[derive(Debug, Clone, PartialEq, Eq)]
struct LutUnit {
    products: Vec<(usize, Vec<(u32, bool)>)>,
    bias: Option<i128>,
}

/// The shift-add terms of every unit somebody reads (None for the others).
fn lut_plan(d: &Dense, need: &[bool]) -> Vec<Option<LutUnit>> {
    (0..d.units())
        .map(|j| {
            need[j].then(|| {
                let products: Vec<(usize, Vec<(u32, bool)>)> = d
                    .unit_weights(j)
                    .into_iter()
                    .map(|(i, w)| (i, csd(w)))
                    .collect();
                let bv = d.acc_bias(j);
                let bias = (bv != 0 || products.is_empty()).then_some(bv);
                LutUnit { products, bias }
            })
        })
        .collect()
}

fn dense_lut(
    b: &mut Builder,
    l: &Layer,
    d: &Dense,
    x: &[NodeId],
    start: u32,
    need: &[bool],
) -> Result<(Vec<NodeId>, LayerPlan)> {
    let ua = unit_arith(l, d);
    let li = l.index;
    let mut sums: Vec<(NodeId, u32, f64)> = Vec::new();
    let mut adders = 0u32;
    let mut mults = 0u32;
    let mut pending: Vec<Option<UnitTerms>> = Vec::new();
    let plan = lut_plan(d, need);
    for (j, unit) in plan.iter().enumerate() {
        let label = format!("{}_u{j}", l.name);
        let Some(unit) = unit else {
            let u = unused(b, li, label);
            sums.push((u, u32::MAX, 0.0));
            pending.push(None);
            continue;
        };
        mults += unit.products.len() as u32;
        let digit = |src: NodeId, &(k, neg): &(u32, bool), shift: u32| {
            (
                Term {
                    src,
                    shift: k + shift,
                    neg,
                },
                0.0,
            )
        };
        let mut leaves: Vec<(Term, f64)> = Vec::new();
        for (i, digits) in &unit.products {
            if d.acc_auto {
                leaves.extend(digits.iter().map(|dg| digit(x[*i], dg, ua.prod_shift)));
            } else {
                // explicit accumulator A: every product is cast to A (trn, wrap) on its own
                let pf = l.in_fmt.frac() + d.w_fmt.frac();
                let digits = digits.iter().map(|dg| digit(x[*i], dg, 0)).collect();
                let (p, _, arr) =
                    adder_tree(b, digits, li, &format!("{label}_m{i}"), None, &mut adders);
                let c = b.cast(p, pf, d.acc, li, format!("{label}_m{i}_a"));
                leaves.push((
                    Term {
                        src: c,
                        shift: 0,
                        neg: false,
                    },
                    arr + b.dev.t_lut,
                ));
            }
        }
        if let Some(bv) = unit.bias {
            let c = b.konst(bv, Some(li), format!("{label}_bias"));
            leaves.push((
                Term {
                    src: c,
                    shift: 0,
                    neg: false,
                },
                0.0,
            ));
        }
        // constant leaves carry no cycle; give them the input's cycle
        for (t, _) in &leaves {
            if matches!(b.g[t.src].op, Op::Const { .. }) {
                b.g[t.src].cycle = start;
            }
        }
        pending.push(Some((label, leaves)));
        sums.push((NodeId::new(0), 0, 0.0));
    }
    // every leaf starts when its source's value is there and its net has reached all the
    // layer's adders that read it
    let mut sinks: FxMap<NodeId, usize> = Default::default();
    for (_, leaves) in pending.iter().flatten() {
        for (t, _) in leaves {
            *sinks.entry(t.src).or_default() += 1;
        }
    }
    for (_, leaves) in pending.iter_mut().flatten() {
        for (t, arr) in leaves.iter_mut() {
            if !matches!(b.g[t.src].op, Op::Const { .. }) {
                *arr = arr.max(b.launch(t.src) + b.dev.fanout(sinks[&t.src]));
            }
        }
    }
    // common subexpressions across the layer's whole constant matrix (exact sums only: a
    // narrow wrapping accumulator casts every product on its own)
    if d.acc_auto {
        share_pairs(b, &mut pending, li, &format!("{}_cs", l.name), &mut adders);
    }
    let wrap = if d.acc_auto { None } else { Some(d.acc.bits) };
    for (j, p) in pending.into_iter().enumerate() {
        let Some((label, mut leaves)) = p else {
            continue;
        };
        // the latest operands last: the tree pairs operands of similar arrival
        // by shift, so each adder pairs terms of about the same weight: the low bits below the
        // higher operand bypass it and its width stays near its operands' (arrival times are
        // balanced by the level-synchronous tree)
        leaves.sort_by_key(|t| t.0.shift);
        let (sum, _, arr) = align_tree(b, leaves, li, &label, wrap, &mut adders);
        sums[j] = (sum, 0, arr);
    }
    // cast to R, registering first when the cast would not fit the cycle
    let mut casts: Vec<Option<NodeId>> = Vec::new();
    for (j, (s, tag, arr)) in sums.iter().enumerate() {
        if *tag == u32::MAX {
            casts.push(None);
            continue;
        }
        let mut s = *s;
        let w = b.g[s].width;
        if *arr + b.t_cast(w, ua.f, &d.result) > b.avail {
            let c = b.cycle(s) + 1;
            s = b.reg(s, None, c, format!("{}_u{j}_pc", l.name));
        }
        casts.push(Some(b.cast(
            s,
            ua.f,
            d.result,
            li,
            format!("{}_u{j}_r", l.name),
        )));
    }
    let done = casts
        .iter()
        .flatten()
        .map(|&c| b.cycle(c))
        .max()
        .unwrap_or(start)
        .max(start);
    let mut outs = Vec::new();
    for (j, c) in casts.into_iter().enumerate() {
        let Some(mut c) = c else {
            outs.push(sums[j].0);
            continue;
        };
        while b.cycle(c) < done {
            let cy = b.cycle(c) + 1;
            c = b.reg(c, None, cy, format!("{}_u{j}_d", l.name));
        }
        outs.push(b.reg(c, Some(vec![done]), done + 1, format!("{}_y{j}", l.name)));
    }
    let latency = done + 1 - start;
    Ok((
        outs,
        LayerPlan {
            index: li,
            name: l.name.clone(),
            kind: "dense".into(),
            binding: Binding::LutShiftAdd,
            reuse: 1,
            parallel: d.units() as u32,
            multipliers: mults,
            adders,
            start_cycle: start,
            latency,
            stages: done - start,
            out_width: d.result.bits,
            reason: String::new(),
        },
    ))
}

/// An adder tree whose leaves may sit at different cycles (products registered inside their own
/// trees): delays the early ones first so every adder reads values of one cycle.
fn align_tree(
    b: &mut Builder,
    mut leaves: Vec<(Term, f64)>,
    layer: usize,
    label: &str,
    wrap: Option<u32>,
    adders: &mut u32,
) -> (NodeId, u32, f64) {
    let top = leaves
        .iter()
        .map(|(t, _)| b.cycle(t.src))
        .max()
        .unwrap_or(0);
    for (i, (t, arr)) in leaves.iter_mut().enumerate() {
        while b.cycle(t.src) < top {
            if matches!(b.g[t.src].op, Op::Const { .. }) {
                b.g[t.src].cycle = top;
                break;
            }
            let c = b.cycle(t.src) + 1;
            t.src = b.reg(t.src, None, c, format!("{label}_l{i}d"));
            *arr = 0.0;
        }
    }
    adder_tree(b, leaves, layer, label, wrap, adders)
}

/// The blocks of a LUT ROM that `phase_lut_rom` pipelines: the 256 entries of a LUT6 with MUXF7
/// and MUXF8.
const PHASE_ROM_BLOCK: usize = 256;
/// Entries of a LUT ROM at a phase counter's address beyond which `phase_lut_rom` pipelines it:
/// up to 1 024, a LUT level of 4:1 joins the blocks after MUXF8; 1 130 entries took two, and
/// the path was the longest of its design.
const PHASE_ROM_PIPELINED: usize = 1024;

/// `data[p]` of the phase `ph` (`Op::Phase`, p at cycle c = the node's), out at c + 1 as a
/// registered LUT ROM's read. Up to `PHASE_ROM_PIPELINED` entries it is that ROM. Beyond, it is
/// blocks of 256 entries read a cycle ahead, at the address of the phase one tap earlier
/// modulo 256, then 2:1 multiplexers on the phase's bits from 8 up, then a register: a LUT ROM
/// of 1 130 entries read at a phase counter that 29 DSPs share was a 5.14 ns path in the
/// netlist (four LUT levels on nets of high fanout); each stage of this one has at most two.
/// `pipe` false: the one ROM (a DSP chain that moves the weights into a block ROM replaces it).
#[allow(clippy::too_many_arguments)]
fn phase_lut_rom(
    b: &mut Builder,
    ph: NodeId,
    data: Vec<i128>,
    iv: Iv,
    signed: bool,
    li: usize,
    label: String,
    pipe: bool,
) -> NodeId {
    let at = b.cycle(ph);
    let rom = |addr, data| Op::Rom {
        addr,
        data,
        en: None,
        style: RomStyle::Distributed,
        group: None,
    };
    let Op::Phase { base, n } = b.g[ph].op else {
        unreachable!("phase_lut_rom reads a phase")
    };
    if !pipe || data.len() <= PHASE_ROM_PIPELINED || base == 0 || at == 0 {
        return b.add(rom(ph, data), iv, signed, Some(li), at + 1, label);
    }
    let ahead = b.add(
        Op::Phase { base: base - 1, n },
        (0, n as i128 - 1),
        false,
        Some(li),
        at - 1,
        format!("{label}_pa"),
    );
    let mut level: Vec<(NodeId, Iv)> = data
        .chunks(PHASE_ROM_BLOCK)
        .enumerate()
        .map(|(k, d)| {
            let biv = d
                .iter()
                .fold((i128::MAX, i128::MIN), |a, &v| (a.0.min(v), a.1.max(v)));
            // the address bits of the block's entries (a last block may be shorter)
            let ab = (usize::BITS - (d.len().max(2) - 1).leading_zeros()).max(1);
            let low = b.cast(
                ahead,
                0,
                Format::uq(ab, ab as i32),
                li,
                format!("{label}_pl{ab}"),
            );
            let r = b.add(
                rom(low, d.to_vec()),
                biv,
                signed,
                Some(li),
                at,
                format!("{label}_b{k}"),
            );
            (r, biv)
        })
        .collect();
    let mut bit = PHASE_ROM_BLOCK.trailing_zeros();
    while level.len() > 1 {
        let c = b.cast(
            ph,
            bit as i32,
            Format::uq(1, 1),
            li,
            format!("{label}_p{bit}"),
        );
        level = level
            .chunks(2)
            .enumerate()
            .map(|(j, pair)| match pair {
                [(f, fi), (t, ti)] => {
                    let uiv = (fi.0.min(ti.0), fi.1.max(ti.1));
                    let m = b.add(
                        Op::Sel { c, t: *t, f: *f },
                        uiv,
                        signed,
                        Some(li),
                        at,
                        format!("{label}_s{bit}_{j}"),
                    );
                    (m, uiv)
                }
                _ => pair[0],
            })
            .collect();
        bit += 1;
    }
    b.reg(level[0].0, None, at + 1, label)
}

/// A DSP's product `x · w`: the weights from a small ROM addressed by the phase (one LUT per
/// bit up to 64 phases), `xr` the registered operand with values in `xiv`. Valid from o + 1.
#[allow(clippy::too_many_arguments)]
fn dsp_product(
    b: &mut Builder,
    phase: NodeId,
    wdata: Vec<i128>,
    xr: NodeId,
    xiv: Iv,
    li: usize,
    o: u32,
    label: &str,
    pipe: bool,
) -> NodeId {
    let wiv = wdata
        .iter()
        .fold((0i128, 0i128), |a, &v| (a.0.min(v), a.1.max(v)));
    debug_assert_eq!(b.cycle(phase), o);
    let wr = phase_lut_rom(b, phase, wdata, wiv, true, li, format!("{label}_wr"), pipe);
    let piv = {
        let c = [xiv.0 * wiv.0, xiv.0 * wiv.1, xiv.1 * wiv.0, xiv.1 * wiv.1];
        (*c.iter().min().unwrap(), *c.iter().max().unwrap())
    };
    b.add(
        Op::Mul { a: xr, b: wr },
        piv,
        true,
        Some(li),
        o + 1,
        format!("{label}_m"),
    )
}

/// A DSP's accumulator: `acc ← addend + fb` every cycle, where the feedback `fb` is the case
/// constant (a bias, or zero) at the taps of `bcases` (a run's first product) and the
/// accumulator itself otherwise. Returns the accumulator register (valid from cycle o + 2).
///
/// The selection is made one cycle early and registered, so that one LUT level (a 2:1 mux a
/// bit) is left in front of the DSP48E1's C port: a start flag, the OR of the cases' taps less
/// one, and the bias, the one-hot mux of the constants at those taps (the constant itself when
/// there is one case). DSPs whose runs start at the same taps share the flag.
#[allow(clippy::too_many_arguments)]
fn dsp_accumulator(
    b: &mut Builder,
    addend: Term,
    bcases: Vec<(Taps, NodeId)>,
    acc_iv: Iv,
    acc_w: u32,
    li: usize,
    o: u32,
    label: &str,
) -> NodeId {
    let early = |ts: &Taps| -> Taps { ts.iter().map(|t| t - 1).collect() };
    let mut starts: Taps = bcases.iter().flat_map(|c| early(&c.0)).collect();
    starts.sort_unstable();
    let one = b.add(
        Op::Const { value: 1 },
        (1, 1),
        false,
        Some(li),
        0,
        format!("{label}_one"),
    );
    let sm = b.add(
        Op::Mux {
            cases: vec![(starts, one)],
            default: None,
        },
        (0, 1),
        false,
        Some(li),
        o,
        format!("{label}_startm"),
    );
    let start = b.reg(sm, None, o + 1, format!("{label}_start"));
    let bias = if bcases.len() == 1 {
        bcases[0].1
    } else {
        let biv = bcases.iter().fold((0i128, 0i128), |a, c| {
            let v = b.ivl(c.1);
            (a.0.min(v.0), a.1.max(v.1))
        });
        let cases = bcases.iter().map(|(ts, c)| (early(ts), *c)).collect();
        let bm = b.add(
            Op::Mux {
                cases,
                default: None,
            },
            biv,
            true,
            Some(li),
            o,
            format!("{label}_biasm"),
        );
        b.reg(bm, None, o + 1, format!("{label}_bias"))
    };
    // the accumulator is patched in below (it reads this node's sum)
    let fb = b.add_unique(
        Op::Sel {
            c: start,
            t: bias,
            f: start,
        },
        acc_iv,
        acc_w,
        true,
        Some(li),
        o + 1,
        format!("{label}_fb"),
    );
    let sum = b.add_unique(
        Op::Add {
            terms: vec![
                addend,
                Term {
                    src: fb,
                    shift: 0,
                    neg: false,
                },
            ],
        },
        acc_iv,
        acc_w,
        true,
        Some(li),
        o + 1,
        format!("{label}_s"),
    );
    let acc = b.add_unique(
        Op::Reg { src: sum, en: None },
        acc_iv,
        acc_w,
        true,
        Some(li),
        o + 2,
        format!("{label}_acc"),
    );
    // close the loop: the select's other side is the accumulator register
    if let Op::Sel { f, .. } = &mut b.g[fb].op {
        *f = acc;
    }
    let e = b.g.find_edge(start, fb).expect("the select reads its flag");
    b.g.remove_edge(e);
    b.g.add_edge(acc, fb, ());
    acc
}

/// A dense layer's program on time-shared DSP MAC units: which DSP does which product at which
/// phase (phase p runs at tap o + p of the layer's first cycle o). Plain data, decided from the
/// weights alone (`dsp_plan`); `dense_dsp` builds it.
#[derive(Debug, Clone, PartialEq, Eq)]
struct DspPlan {
    /// Every unit's products as (input, weight), in the order the DSPs take them (a ring: all
    /// inputs, zero weights included).
    ops: Vec<Vec<(usize, i128)>>,
    /// The inputs come from a rotating ring of registers instead of one multiplexer per DSP.
    ring: bool,
    /// The programs of the DSPs that do something.
    dsps: Vec<DspProgram>,
    /// Runs of each unit (a unit split over several DSPs adds its partial sums at the end).
    segs_of: Vec<usize>,
    /// Phases per vector (the reuse factor): the longest program.
    r: u32,
}

#[derive(Debug, Clone, PartialEq, Eq)]
struct DspProgram {
    /// The DSP's number among all shares (its label).
    k: usize,
    /// (unit, input, weight) per phase.
    prog: Vec<(usize, usize, i128)>,
    /// Runs: (unit, first op of the unit, op count).
    runs: Vec<(usize, usize, usize)>,
    /// Per run: (unit, first phase, carries the bias).
    first: Vec<(usize, u32, bool)>,
    /// Per run: (unit, last phase).
    last: Vec<(usize, u32)>,
    /// The ring position this DSP reads, when every phase's input follows the rotation.
    ring_pos: Option<usize>,
}

/// The DSP program of dense layer `d` on at most `dsps` DSPs (units with `need[j]` only).
/// `sparse_ring`: the inputs are on a ring (three DSPs or more) however many weights are zero.
fn dsp_plan(d: &Dense, need: &[bool], dsps: usize, sparse_ring: bool) -> DspPlan {
    let units = d.units();
    // the work: every unit's non-zero products. The DSPs get equal shares (R = ⌈ops / DSPs⌉);
    // a unit that does not fit the rest of a DSP's share continues on the next one, and its
    // partial sums are added when all DSPs are done.
    let mut ops: Vec<Vec<(usize, i128)>> = (0..units).map(|j| d.unit_weights(j)).collect();
    let mut order: Vec<usize> = (0..units)
        .filter(|&j| need[j] && !ops[j].is_empty())
        .collect();
    order.sort_by_key(|&j| (std::cmp::Reverse(ops[j].len()), j));
    let nz_ops: usize = order.iter().map(|&j| ops[j].len()).sum();
    let p = dsps.clamp(1, (4 * order.len()).min(nz_ops).max(1));
    // a (nearly) dense matrix on several DSPs reads its inputs from a rotating ring of registers
    // instead of one multiplexer per DSP: every unit goes over all inputs in order (zero weights
    // included), so the DSP that starts at input i reads ring position i at every phase
    let n_in = d.w.len();
    let ring = p >= 3 && n_in >= 2 && (sparse_ring || nz_ops * 10 >= 9 * order.len() * n_in);
    if ring {
        for &j in &order {
            ops[j] = (0..n_in).map(|i| (i, d.w[i][j])).collect();
        }
    }
    let total: usize = order.iter().map(|&j| ops[j].len()).sum();
    let share = total.div_ceil(p).max(1);
    // segments per DSP: (unit, first op, op count)
    let mut bins: Vec<Vec<(usize, usize, usize)>> = vec![vec![]];
    let mut room = share;
    for &j in &order {
        let mut at = 0;
        while at < ops[j].len() {
            if room == 0 {
                bins.push(vec![]);
                room = share;
            }
            let n = (ops[j].len() - at).min(room);
            bins.last_mut().unwrap().push((j, at, n));
            at += n;
            room -= n;
        }
    }
    let mut segs_of: Vec<usize> = vec![0; units];
    for bin in &bins {
        for &(j, _, _) in bin {
            segs_of[j] += 1;
        }
    }
    let r = bins
        .iter()
        .map(|b| b.iter().map(|s| s.2).sum::<usize>())
        .max()
        .unwrap_or(0)
        .max(1) as u32;
    let mut programs = Vec::new();
    for (k, bin) in bins.into_iter().enumerate() {
        if bin.is_empty() {
            continue;
        }
        // the phase program: (unit, input, weight) in order
        let mut prog: Vec<(usize, usize, i128)> = Vec::new();
        let mut first: Vec<(usize, u32, bool)> = Vec::new();
        let mut last: Vec<(usize, u32)> = Vec::new();
        for &(j, from, n) in &bin {
            first.push((j, prog.len() as u32, from == 0));
            for &(i, w) in &ops[j][from..from + n] {
                prog.push((j, i, w));
            }
            last.push((j, prog.len() as u32 - 1));
        }
        let ring_pos = prog.first().map(|f| f.1).filter(|&i0| {
            ring && prog
                .iter()
                .enumerate()
                .all(|(ph, q)| q.1 == (i0 + ph) % n_in)
        });
        // past its program a DSP must add nothing: a ring keeps rotating, so a short program
        // runs on with zero weights until the common capture
        if let Some(i0) = ring_pos {
            while (prog.len() as u32) < r {
                let (j, _, _) = *prog.last().unwrap();
                prog.push((j, (i0 + prog.len()) % n_in, 0));
            }
        }
        programs.push(DspProgram {
            k,
            prog,
            runs: bin,
            first,
            last,
            ring_pos,
        });
    }
    DspPlan {
        ops,
        ring,
        dsps: programs,
        segs_of,
        r,
    }
}

/// A unit's constant result when it has no product: cast_R of its bias (valid at `cycle`).
fn bias_output(b: &mut Builder, d: &Dense, j: usize, li: usize, cycle: u32, name: &str) -> NodeId {
    let v = d.bias_result(j);
    b.add_w(
        Op::Const { value: v },
        (v, v),
        d.result.bits,
        d.result.signed,
        Some(li),
        cycle,
        format!("{name}_const"),
    )
}

/// `v`, or when it is a constant, a constant of its own in layer `li` (a ring reads it).
fn own_const(b: &mut Builder, v: NodeId, li: usize, label: String) -> NodeId {
    match b.g[v].op {
        Op::Const { value } => b.add_unique(
            Op::Const { value },
            (value, value),
            b.g[v].width,
            b.g[v].signed,
            Some(li),
            0,
            label,
        ),
        _ => v,
    }
}

/// The inputs `x` of a DSP layer in a ring of registers: loaded at cycle o, rotated by one
/// position at every other edge, so position e holds input (e + t) mod n at cycle o + 1 + t.
fn input_ring(b: &mut Builder, x: &[NodeId], o: u32, li: usize, name: &str) -> Vec<NodeId> {
    let n_in = x.len();
    let riv = x.iter().fold((0i128, 0i128), |a, &v| {
        let t = b.ivl(v);
        (a.0.min(t.0), a.1.max(t.1))
    });
    let rw = signed_width(riv.0, riv.1);
    // load at the layer's first cycle, rotate by one position at every other edge
    // a constant input (a stand-in for one nobody reads, or a unit without weights) enters the
    // ring as a constant of its own: the ring reads it
    let x: Vec<NodeId> = x
        .iter()
        .enumerate()
        .map(|(e, &v)| own_const(b, v, li, format!("{name}_ring{e}_k")))
        .collect();
    let muxes: Vec<NodeId> = (0..n_in)
        .map(|e| {
            b.add_unique(
                Op::Mux {
                    cases: vec![(vec![o], x[e])],
                    default: None,
                },
                riv,
                rw,
                true,
                Some(li),
                o,
                format!("{name}_ring{e}_m"),
            )
        })
        .collect();
    let regs: Vec<NodeId> = (0..n_in)
        .map(|e| {
            b.add_unique(
                Op::Reg {
                    src: muxes[e],
                    en: None,
                },
                riv,
                rw,
                true,
                Some(li),
                o + 1,
                format!("{name}_ring{e}"),
            )
        })
        .collect();
    for e in 0..n_in {
        let nx = regs[(e + 1) % n_in];
        if let Op::Mux { default, .. } = &mut b.g[muxes[e]].op {
            *default = Some(nx);
        }
        b.g.add_edge(nx, muxes[e], ());
    }
    regs
}

#[allow(clippy::too_many_arguments)]
fn dense_dsp(
    b: &mut Builder,
    l: &Layer,
    d: &Dense,
    x: &[NodeId],
    o: u32,
    dsps: usize,
    ring: bool,
    need: &[bool],
) -> Result<(Vec<NodeId>, LayerPlan)> {
    let ua = unit_arith(l, d);
    let li = l.index;
    let pf = l.in_fmt.frac() + d.w_fmt.frac();
    let units = d.units();
    let DspPlan {
        ops,
        ring,
        dsps: programs,
        segs_of,
        r,
    } = dsp_plan(d, need, dsps, ring);
    let ring_regs = if ring {
        input_ring(b, x, o, li, &l.name)
    } else {
        vec![]
    };
    let mut outs: Vec<Option<NodeId>> = vec![None; units];
    let cap = o + r + 1; // the tap at which every unit's result is copied into its hold register
    // exact interval of unit j's full sum, and of a segment's partial sum
    let seg_iv = |b: &Builder, j: usize, from: usize, n: usize, with_bias: bool| -> Iv {
        let bv = if with_bias { d.acc_bias(j) } else { 0 };
        let (mut lo, mut hi) = (bv, bv);
        for &(i, w) in &ops[j][from..from + n] {
            let v = b.ivl(x[i]);
            let (p0, p1) = ((w * v.0) << ua.prod_shift, (w * v.1) << ua.prod_shift);
            lo += p0.min(p1);
            hi += p0.max(p1);
        }
        (lo, hi)
    };
    let mut partials: Vec<Vec<NodeId>> = vec![vec![]; units];
    let mut used_dsps = 0u32;
    for pr in &programs {
        let (k, bin, prog, first, last) = (pr.k, &pr.runs, &pr.prog, &pr.first, &pr.last);
        used_dsps += 1;
        let label = format!("{}_d{k}", l.name);
        let (xr, xiv) = match pr.ring_pos {
            Some(i0) => {
                let r = ring_regs[i0];
                let v = b.ivl(r);
                (r, (v.0.min(0), v.1.max(0)))
            }
            None => dsp_input_mux(b, x, prog.iter().map(|p| p.1), o, li, &label),
        };
        // the weights come from a small ROM addressed by the phase (one LUT per bit up to 64 phases)
        let phase = b.add(
            Op::Phase {
                base: o,
                n: prog.len() as u32,
            },
            (0, prog.len() as i128 - 1),
            false,
            Some(li),
            o,
            format!("{}_phase", l.name),
        );
        let wdata: Vec<i128> = prog.iter().map(|p| p.2).collect();
        let prod = dsp_product(b, phase, wdata, xr, xiv, li, o, &label, true);
        // accumulator: width from the exact intervals of its units (the sum wraps, so partial
        // sums may exceed it while the final value is exact)
        let (acc_iv, acc_w, addend) = if d.acc_auto {
            let mut lo = 0i128;
            let mut hi = 0i128;
            for &(j, from, n) in bin {
                // the partial sum itself, and (for a split unit) the full sum the partials make
                let (a, c) = seg_iv(b, j, from, n, from == 0);
                lo = lo.min(a);
                hi = hi.max(c);
                if segs_of[j] > 1 {
                    let (a, c) = seg_iv(b, j, 0, ops[j].len(), true);
                    lo = lo.min(a);
                    hi = hi.max(c);
                }
            }
            let w = signed_width(lo, hi);
            (
                (quant::min_signed(w), quant::max_signed(w)),
                w,
                Term {
                    src: prod,
                    shift: ua.prod_shift,
                    neg: false,
                },
            )
        } else {
            let pc = b.cast(prod, pf, d.acc, li, format!("{label}_mc"));
            let w = d.acc.bits;
            (
                (quant::min_signed(w), quant::max_signed(w)),
                w,
                Term {
                    src: pc,
                    shift: 0,
                    neg: false,
                },
            )
        };
        // feedback: the bias at a unit's first phase, else the running sum
        let mut bcases: Vec<(Taps, NodeId)> = Vec::new();
        for &(j, ph, with_bias) in first {
            let bv = if with_bias { d.acc_bias(j) } else { 0 };
            let c = b.konst(bv, Some(li), format!("{label}_b{j}"));
            add_case(&mut bcases, o + ph + 1, c);
        }
        let acc = dsp_accumulator(b, addend, bcases, acc_iv, acc_w, li, o, &label);
        let cast = b.cast(acc, ua.f, d.result, li, format!("{label}_r"));
        for &(j, ph) in last {
            let is_last = ph + 1 == prog.len() as u32;
            if segs_of[j] > 1 {
                // a partial sum: raw, added to the unit's other partials at the end
                let src = b.stage(acc, is_last, o + ph + 2, format!("{}_u{j}_ps", l.name));
                partials[j].push(src);
                continue;
            }
            let src = b.stage(cast, is_last, o + ph + 2, format!("{}_u{j}_st", l.name));
            outs[j] = Some(b.reg(src, Some(vec![cap]), cap + 1, format!("{}_y{j}", l.name)));
        }
    }
    // split units: the partial sums add up to the exact sum
    for j in 0..units {
        if partials[j].len() > 1 {
            let iv = seg_iv(b, j, 0, ops[j].len(), true);
            let label = format!("{}_u{j}", l.name);
            let c = split_unit_sum(b, d, &partials[j], iv, ua.f, li, cap, &label);
            outs[j] = Some(b.reg(c, Some(vec![cap]), cap + 1, format!("{}_y{j}", l.name)));
        }
    }
    // units nobody reads, and units without weights: constant cast_R(bias)
    for j in 0..units {
        if outs[j].is_none() && !need[j] {
            outs[j] = Some(unused(b, li, format!("{}_y{j}", l.name)));
        }
        if outs[j].is_none() {
            outs[j] = Some(bias_output(
                b,
                d,
                j,
                li,
                cap + 1,
                &format!("{}_y{j}", l.name),
            ));
        }
    }
    let outs: Vec<NodeId> = outs.into_iter().map(|o| o.unwrap()).collect();
    Ok((
        outs,
        LayerPlan {
            index: li,
            name: l.name.clone(),
            kind: "dense".into(),
            binding: Binding::DspMac,
            reuse: r,
            parallel: used_dsps,
            multipliers: used_dsps,
            adders: used_dsps,
            start_cycle: o,
            latency: r + 2,
            stages: 2,
            out_width: d.result.bits,
            reason: String::new(),
        },
    ))
}

/// A DSP's input operand when it is not fed by the input ring: a mux over the inputs the
/// program reads in its phases (`inputs`, one per phase from tap `o`), cases grouped by source,
/// registered. Returns the register and the operand's interval (zero included: the mux gives 0
/// between vectors).
fn dsp_input_mux(
    b: &mut Builder,
    x: &[NodeId],
    inputs: impl Iterator<Item = usize>,
    o: u32,
    li: usize,
    label: &str,
) -> (NodeId, Iv) {
    let xcases = group_cases(inputs.enumerate().map(|(ph, i)| (o + ph as u32, x[i])));
    let xiv = xcases.iter().fold((i128::MAX, i128::MIN), |a, c| {
        let v = b.ivl(c.1);
        (a.0.min(v.0), a.1.max(v.1))
    });
    let xiv = (xiv.0.min(0), xiv.1.max(0));
    let xm = b.add(
        Op::Mux {
            cases: xcases,
            default: None,
        },
        xiv,
        true,
        Some(li),
        o,
        format!("{label}_xm"),
    );
    let xr = b.reg(xm, None, o + 1, format!("{label}_xr"));
    (xr, xiv)
}

/// The exact sum of a split unit's partial sums (`iv`: the full sum's interval; an explicit
/// accumulator's width and wrap-around otherwise), cast to the layer's result.
#[allow(clippy::too_many_arguments)]
fn split_unit_sum(
    b: &mut Builder,
    d: &Dense,
    partials: &[NodeId],
    iv: Iv,
    acc_frac: i32,
    li: usize,
    cap: u32,
    label: &str,
) -> NodeId {
    let (w, iv) = if d.acc_auto {
        (signed_width(iv.0, iv.1), iv)
    } else {
        let w = d.acc.bits;
        (w, (quant::min_signed(w), quant::max_signed(w)))
    };
    let terms = partials
        .iter()
        .map(|&s| Term {
            src: s,
            shift: 0,
            neg: false,
        })
        .collect();
    let sum = b.add_w(
        Op::Add { terms },
        iv,
        w,
        true,
        Some(li),
        cap,
        format!("{label}_sum"),
    );
    b.cast(sum, acc_frac, d.result, li, format!("{label}_r"))
}

/// Element-wise logic of an activation over inputs with `fx` fractional bits: the input
/// shifted left by `shift` (onto a grid that holds the bounds), clamped to [lo, hi], read with
/// `frac` fractional bits; then cast to the output format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct LogicAct {
    shift: u32,
    lo: Option<i128>,
    hi: Option<i128>,
    frac: i32,
}

/// The clamp of relu and hard_tanh; None for the identity (the cast alone).
fn logic_act(func: &ActFunc, fx: i32) -> Option<LogicAct> {
    match func {
        ActFunc::Relu => Some(LogicAct {
            shift: 0,
            lo: Some(0),
            hi: None,
            frac: fx,
        }),
        ActFunc::HardTanh => {
            // x is a multiple of 2 here when the grid must grow to hold ±1
            let (_, f) = hard_tanh_clamp(0, fx);
            let one = 1i128 << f;
            Some(LogicAct {
                shift: (f - fx) as u32,
                lo: Some(-one),
                hi: Some(one),
                frac: f,
            })
        }
        _ => None,
    }
}

/// An element-wise ROM layer's lanes: the elements somebody reads dealt round-robin to at most
/// `lanes` ROMs, lane l looking up its p-th element at tap o + p.
#[derive(Debug, Clone, PartialEq, Eq)]
struct LanePlan {
    /// The elements of each lane, in read order.
    lanes: Vec<Vec<usize>>,
    /// Phases per lane (the reuse factor).
    m: u32,
    /// Cycles from the layer's first to its outputs: the ROM's register, and with more than
    /// one phase the common copy into the hold registers at o + m.
    latency: u32,
}

fn lane_plan(need: &[bool], lanes: usize) -> LanePlan {
    let live: Vec<usize> = (0..need.len()).filter(|&e| need[e]).collect();
    let lanes = lanes.clamp(1, live.len().max(1));
    let m = live.len().div_ceil(lanes).max(1) as u32;
    LanePlan {
        lanes: (0..lanes)
            .map(|lane| live.iter().copied().skip(lane).step_by(lanes).collect())
            .collect(),
        m,
        latency: if m == 1 { 1 } else { m + 1 },
    }
}

/// The ROM of a table (or exact-function) activation over the inputs `x` that can occur, and
/// how its address is formed from an input; None for element-wise logic.
#[allow(clippy::type_complexity)]
fn act_rom(
    b: &mut Builder,
    l: &Layer,
    a: &crate::model::Activation,
    x: &[NodeId],
    need: &[bool],
) -> Result<Option<(Vec<i128>, IndexFn)>> {
    let li = l.index;
    let fx = l.in_fmt.frac();
    let out = a.out;
    // element-wise logic (relu, hard_tanh, linear): clamp + cast, one register
    Ok(match &a.func {
        ActFunc::Table(t) => {
            let log2n = t.size.trailing_zeros() as i32;
            let shift = log2n - 1 - t.range_log2 - fx;
            let size = t.size;
            let lname = l.name.clone();
            Some((
                t.out_entries.clone(),
                Box::new(move |b: &mut Builder, src: NodeId, c: u32| {
                    b.add(
                        Op::TableIndex { src, shift, size },
                        (0, size as i128 - 1),
                        false,
                        Some(li),
                        c,
                        format!("{lname}_ix"),
                    )
                }),
            ))
        }
        ActFunc::Exact(kind) => {
            // a function ROM over the inputs that can occur, clipped where the result is constant
            let (ilo, ihi) = x.iter().zip(need).filter(|(_, n)| **n).fold(
                (i128::MAX, i128::MIN),
                |acc, (&e, _)| {
                    let v = b.ivl(e);
                    (acc.0.min(v.0), acc.1.max(v.1))
                },
            );
            let (ilo, ihi) = if ilo > ihi { (0, 0) } else { (ilo, ihi) };
            let fo = out.frac().max(0) as f64;
            let xsat = match kind {
                quant::ActKind::Tanh => ((fo + 6.0) * std::f64::consts::LN_2) / 2.0 + 1.0,
                quant::ActKind::Sigmoid => (fo + 6.0) * std::f64::consts::LN_2 + 1.0,
            };
            let lim = if (0..100).contains(&fx) {
                (xsat * (fx as f64).exp2()).ceil() as i128
            } else {
                i128::MAX / 4
            };
            let lo = ilo.max(-lim);
            let hi = ihi.min(lim).max(lo);
            if hi - lo + 1 > 65536 {
                return Err(Error::new(
                    ErrorKind::Hardware,
                    format!(
                        "{}: {}: an exact {} over inputs of {} needs a ROM of {} entries (more than 65536); use a table (\"table\": \"hls4ml\") or a narrower input format",
                        "model",
                        l.label(),
                        kind.name(),
                        l.in_fmt,
                        hi - lo + 1
                    ),
                ));
            }
            let data: Vec<i128> = (lo..=hi)
                .map(|v| quant::exact_act_cast(*kind, v, fx, &out))
                .collect();
            let lname = l.name.clone();
            Some((
                data,
                Box::new(move |b: &mut Builder, src: NodeId, c: u32| {
                    b.add(
                        Op::RangeIndex { src, lo, hi },
                        (0, hi - lo),
                        false,
                        Some(li),
                        c,
                        format!("{lname}_ix"),
                    )
                }),
            ))
        }
        _ => None,
    })
}

/// Builds the ROM address of an activation from its input (cycle given).
type IndexFn = Box<dyn Fn(&mut Builder, NodeId, u32) -> NodeId>;

/// One table read port of an element-wise ROM layer: looks up `reads` = (source, tap) in tap
/// order, through a one-hot mux of the sources when there is more than one, into a ROM of
/// `data` (values in `oiv`, `out`'s codes) registered at each read tap, in block RAM when
/// `block` (port `port` of the layer's groups), with the `shift` registers of
/// `Builder::port_shift` before it. Returns the ROM (valid from the first tap + 1 + shift).
#[allow(clippy::too_many_arguments)]
fn table_port(
    b: &mut Builder,
    reads: &[(NodeId, u32)],
    index: &IndexFn,
    data: &[i128],
    oiv: Iv,
    out: Format,
    block: bool,
    port: usize,
    li: usize,
    label: &str,
    shift: u32,
) -> NodeId {
    let s0 = reads[0].1;
    let mut src = if reads.len() == 1 {
        reads[0].0
    } else {
        let cases: Vec<(Taps, NodeId)> = reads.iter().map(|&(x, t)| (vec![t], x)).collect();
        let iv = reads.iter().fold((i128::MAX, i128::MIN), |acc, &(x, _)| {
            let v = b.ivl(x);
            (acc.0.min(v.0), acc.1.max(v.1))
        });
        b.add(
            Op::Mux {
                cases,
                default: None,
            },
            (iv.0.min(0), iv.1.max(0)),
            true,
            Some(li),
            s0,
            format!("{label}_l{port}_xm"),
        )
    };
    // the registers of `shift` (`Builder::port_shift`)
    // (each loads at the read taps, as late as the registers before it)
    let taps = |d: u32| -> Taps { reads.iter().map(|r| r.1 + d).collect() };
    let mut c = s0;
    if shift == 2 || (shift == 1 && reads.len() > 1) {
        src = b.reg(
            src,
            Some(taps(c - s0)),
            c + 1,
            format!("{label}_l{port}_xr"),
        );
        c += 1;
    }
    let mut addr = index(b, src, c);
    if shift == 2 || (shift == 1 && reads.len() == 1) {
        addr = b.reg(
            addr,
            Some(taps(c - s0)),
            c + 1,
            format!("{label}_l{port}_ar"),
        );
        c += 1;
    }
    let style = if block {
        RomStyle::Block
    } else {
        RomStyle::Distributed
    };
    // (each port reads its own address: nothing to share, and not worth hashing the table)
    b.add_unique(
        Op::Rom {
            addr,
            data: data.to_vec(),
            en: Some(reads.iter().map(|r| r.1 + shift).collect()),
            style,
            group: block.then(|| rules::bram_group(b.rom_groups, port)),
        },
        oiv,
        out.bits,
        out.signed,
        Some(li),
        c + 1,
        format!("{label}_l{port}_rom"),
    )
}

/// Element `e` of a logic activation `a` (layer `l`) of the value `s`, computed at cycle `o`:
/// the clamp of `logic_act` (on a grid that holds its bounds) and the cast to the output format.
fn logic_elem(
    b: &mut Builder,
    l: &Layer,
    a: &crate::model::Activation,
    s: NodeId,
    o: u32,
    e: usize,
) -> NodeId {
    let li = l.index;
    let fx = l.in_fmt.frac();
    let logic = logic_act(&a.func, fx);
    let (v, f) = match &logic {
        Some(g) => {
            let s2 = if g.shift > 0 {
                // bring x onto a grid that holds the bounds
                let iv = b.ivl(s);
                let sh = g.shift;
                b.add(
                    Op::Add {
                        terms: vec![Term {
                            src: s,
                            shift: sh,
                            neg: false,
                        }],
                    },
                    (iv.0 << sh, iv.1 << sh),
                    true,
                    Some(li),
                    o,
                    format!("{}_e{e}_al", l.name),
                )
            } else {
                s
            };
            let iv = b.ivl(s2);
            let (lo, hi) = (g.lo.unwrap_or(i128::MIN), g.hi.unwrap_or(i128::MAX));
            let c = b.add(
                Op::Clamp {
                    src: s2,
                    lo: g.lo,
                    hi: g.hi,
                },
                (iv.0.clamp(lo, hi), iv.1.clamp(lo, hi)),
                true,
                Some(li),
                o,
                format!("{}_e{e}_c", l.name),
            );
            (c, g.frac)
        }
        None => (s, fx),
    };
    match a.elems.as_ref().map(|es| es[e]) {
        None => b.cast(v, f, a.out, li, format!("{}_e{e}_q", l.name)),
        // per-element formats: a 0-bit element is 0; any other is cast to its own format,
        // then held in the layer-wide one (an exact shift: wiring)
        Some(ef) if ef.bits == 0 => {
            // (held as the layer-wide format, as wide as the other elements)
            let z = b.konst(0, Some(li), format!("{}_e{e}_zero", l.name));
            b.cast(z, a.out.frac(), a.out, li, format!("{}_e{e}_qa", l.name))
        }
        Some(ef) => {
            let c = b.cast(v, f, ef, li, format!("{}_e{e}_q", l.name));
            b.cast(c, ef.frac(), a.out, li, format!("{}_e{e}_qa", l.name))
        }
    }
}

fn act(
    b: &mut Builder,
    l: &Layer,
    x: &[NodeId],
    o: u32,
    lanes: usize,
    block: bool,
    need: &[bool],
) -> Result<(Vec<NodeId>, LayerPlan)> {
    let LayerKind::Act(a) = &l.kind else {
        unreachable!()
    };
    let li = l.index;
    let n = l.n_in;
    let out = a.out;
    let rom_data = act_rom(b, l, a, x, need)?;
    let Some((data, index)) = rom_data else {
        let mut outs = Vec::new();
        for (e, &s) in x.iter().enumerate() {
            if !need[e] {
                outs.push(unused(b, li, format!("{}_y{e}", l.name)));
                continue;
            }
            let c = logic_elem(b, l, a, s, o, e);
            outs.push(b.reg(c, Some(vec![o]), o + 1, format!("{}_y{e}", l.name)));
        }
        return Ok((outs, logic_plan(l, n as u32, 0, o, 1, 0, out.bits)));
    };
    let plan = lane_plan(need, lanes);
    let (lanes, m) = (plan.lanes.len(), plan.m);
    // one read per lane goes straight on, unless the block RAM's data come too late for the
    // logic after it: then a register takes them (one cycle more)
    let late = block && m == 1 && b.bram_late();
    let w = (0..n)
        .filter(|&e| need[e])
        .map(|e| b.g[x[e]].width + u32::from(!b.g[x[e]].signed))
        .max()
        .unwrap_or(1);
    let shift = b.port_shift(m as usize, w, data.len(), block);
    let oiv = data
        .iter()
        .fold((i128::MAX, i128::MIN), |a, &v| (a.0.min(v), a.1.max(v)));
    let mut outs: Vec<Option<NodeId>> = vec![None; n];
    let cap = o + m + shift; // common copy into the hold registers
    for (lane, elems) in plan.lanes.iter().enumerate() {
        if elems.is_empty() {
            continue;
        }
        let reads: Vec<(NodeId, u32)> = (elems.iter().enumerate())
            .map(|(p, &e)| (x[e], o + p as u32))
            .collect();
        let rom = table_port(
            b, &reads, &index, &data, oiv, out, block, lane, li, &l.name, shift,
        );
        if m == 1 {
            outs[elems[0]] = Some(if late {
                let c = b.cycle(rom) + 1;
                b.reg(rom, None, c, format!("{}_y{}", l.name, elems[0]))
            } else {
                rom
            });
            continue;
        }
        for (p, &e) in elems.iter().enumerate() {
            let p = p as u32;
            let last = p + 1 == elems.len() as u32;
            let s = b.stage(rom, last, o + p + 1 + shift, format!("{}_e{e}_st", l.name));
            outs[e] = Some(b.reg(s, Some(vec![cap]), cap + 1, format!("{}_y{e}", l.name)));
        }
    }
    b.rom_groups += rules::bram_groups(lanes);
    let latency = plan.latency + shift + late as u32;
    Ok((
        outs.into_iter()
            .enumerate()
            .map(|(e, o)| o.unwrap_or_else(|| unused(b, li, format!("{}_y{e}", l.name))))
            .collect(),
        LayerPlan {
            index: li,
            name: l.name.clone(),
            kind: l.type_name().into(),
            binding: Binding::rom(block),
            reuse: m,
            parallel: lanes as u32,
            multipliers: 0,
            adders: 0,
            start_cycle: o,
            latency,
            stages: 0,
            out_width: out.bits,
            reason: String::new(),
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A dense layer with weights `w[i][j]` (the formats do not matter to the plans).
    pub(super) fn dense(w: Vec<Vec<i128>>) -> Dense {
        let f = Format::q(8, 4);
        Dense {
            w,
            w_fmt: f,
            bias: None,
            b_fmt: f,
            acc: Format::q(24, 12),
            acc_auto: true,
            result: f,
        }
    }

    /// A small deterministic generator (64-bit LCG, high bits).
    pub(super) struct Lcg(pub u64);
    impl Lcg {
        pub fn next(&mut self, n: u64) -> u64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 33) % n
        }
    }

    /// A matrix of `n_in` × `units` with about `zeros` in 10 weights zero.
    pub(super) fn random_matrix(
        r: &mut Lcg,
        n_in: usize,
        units: usize,
        zeros: u64,
    ) -> Vec<Vec<i128>> {
        (0..n_in)
            .map(|_| {
                (0..units)
                    .map(|_| {
                        if r.next(10) < zeros {
                            0
                        } else {
                            r.next(15) as i128 - 7
                        }
                    })
                    .collect()
            })
            .collect()
    }

    /// The properties every DSP plan has (derived from its definition, not its code).
    fn check_dsp_plan(d: &Dense, need: &[bool], dsps: usize, plan: &DspPlan) {
        let n_in = d.w.len();
        // every needed non-zero product exactly once; zero weights only as ring padding
        let mut seen = vec![vec![0u32; d.units()]; n_in];
        for pr in &plan.dsps {
            let end = pr.last.last().map(|l| l.1 as usize + 1).unwrap_or(0);
            for (ph, &(j, i, w)) in pr.prog.iter().enumerate() {
                assert!(need[j], "unit {j} is not needed");
                if ph >= end {
                    // past the runs: a ring's rotation, adding nothing
                    assert!(plan.ring && w == 0, "phase {ph} past the program");
                    continue;
                }
                assert_eq!(w, d.w[i][j], "the weight of product ({i}, {j})");
                if w != 0 {
                    seen[i][j] += 1;
                } else {
                    assert!(plan.ring, "a zero weight outside a ring");
                }
            }
        }
        for (i, row) in d.w.iter().enumerate() {
            for (j, &w) in row.iter().enumerate() {
                let want = (need[j] && w != 0) as u32;
                assert_eq!(
                    seen[i][j], want,
                    "product ({i}, {j}) scheduled {} times",
                    seen[i][j]
                );
            }
        }
        // at most `dsps` DSPs, each one product a phase, R phases at most
        assert!(plan.dsps.len() <= dsps.max(1));
        let longest = plan.dsps.iter().map(|p| p.prog.len()).max().unwrap_or(0);
        assert_eq!(plan.r, longest.max(1) as u32);
        let mut runs_of = vec![0usize; d.units()];
        let mut bias_runs = vec![0usize; d.units()];
        let mut covered: Vec<Vec<(usize, i128)>> = vec![vec![]; d.units()];
        for pr in &plan.dsps {
            assert_eq!(pr.first.len(), pr.runs.len());
            assert_eq!(pr.last.len(), pr.runs.len());
            // the runs follow each other from phase 0, one unit each
            let mut next = 0u32;
            for (n, &(j, from, cnt)) in pr.runs.iter().enumerate() {
                let (fj, f, bias) = pr.first[n];
                let (lj, last) = pr.last[n];
                assert_eq!((fj, lj), (j, j));
                assert_eq!(f, next);
                assert_eq!(last + 1 - f, cnt as u32);
                assert_eq!(bias, from == 0);
                bias_runs[j] += bias as usize;
                assert!(pr.prog[f as usize..=last as usize].iter().all(|s| s.0 == j));
                // the result is in the accumulator two cycles after the last product, by the
                // common capture at o + R + 1
                assert!(last + 2 <= plan.r + 1);
                covered[j].extend(&plan.ops[j][from..from + cnt]);
                runs_of[j] += 1;
                next = last + 1;
            }
            assert!(
                pr.runs.windows(2).all(|w| w[0].0 != w[1].0),
                "a unit twice on one DSP"
            );
            if let Some(i0) = pr.ring_pos {
                assert_eq!(
                    pr.prog.len() as u32,
                    plan.r,
                    "a ring program runs all R phases"
                );
                for (ph, s) in pr.prog.iter().enumerate() {
                    assert_eq!(s.1, (i0 + ph) % n_in, "ring position at phase {ph}");
                }
            }
        }
        for j in 0..d.units() {
            assert_eq!(plan.segs_of[j], runs_of[j]);
            // a unit's runs, in DSP order, are its products in order
            if runs_of[j] > 0 {
                assert_eq!(covered[j], plan.ops[j]);
                assert_eq!(bias_runs[j], 1, "unit {j} starts from its bias once");
            }
        }
    }

    #[test]
    fn dsp_plan_schedules_every_product_once() {
        let mut r = Lcg(7);
        for case in 0..60 {
            let n_in = 1 + r.next(9) as usize;
            let units = 1 + r.next(9) as usize;
            let zeros = r.next(6);
            let d = dense(random_matrix(&mut r, n_in, units, zeros));
            let need: Vec<bool> = (0..units).map(|j| case % 4 != 0 || j % 3 != 1).collect();
            let dsps = 1 + r.next(8) as usize;
            for sparse_ring in [false, true] {
                let plan = dsp_plan(&d, &need, dsps, sparse_ring);
                check_dsp_plan(&d, &need, dsps, &plan);
                // asked for, on three DSPs or more: every DSP follows the rotation
                if sparse_ring && plan.ring {
                    assert!(plan.dsps.iter().all(|p| p.ring_pos.is_some()));
                }
            }
        }
    }

    #[test]
    fn dsp_plan_equal_shares() {
        // 4 units of 3 products on 2 DSPs: 6 phases each, two whole units per DSP (units
        // longest first, equal ones by index)
        let d = dense(vec![vec![1; 4], vec![2; 4], vec![3; 4]]);
        let plan = dsp_plan(&d, &[true; 4], 2, false);
        assert_eq!(plan.r, 6);
        assert_eq!(plan.dsps.len(), 2);
        let units: Vec<Vec<usize>> = plan
            .dsps
            .iter()
            .map(|p| p.runs.iter().map(|r| r.0).collect())
            .collect();
        assert_eq!(units, vec![vec![0, 1], vec![2, 3]]);
        // on 3 DSPs: 4 phases each, units 1 and 2 split
        let plan = dsp_plan(&d, &[true; 4], 3, false);
        assert_eq!(plan.r, 4);
        assert_eq!(plan.segs_of, vec![1, 2, 2, 1]);
        check_dsp_plan(&d, &[true; 4], 3, &plan);
    }

    #[test]
    fn dsp_plan_ring_for_a_dense_matrix() {
        let d = dense(vec![
            vec![1, 2, 3],
            vec![4, 5, 6],
            vec![7, 8, 9],
            vec![1, 1, 1],
        ]);
        let plan = dsp_plan(&d, &[true; 3], 3, false);
        assert!(plan.ring);
        assert!(plan.dsps.iter().all(|p| p.ring_pos.is_some()));
        check_dsp_plan(&d, &[true; 3], 3, &plan);
        // a sparse matrix: a ring only when asked for, every product (zeros too) once
        let d = dense(vec![
            vec![1, 0, 0],
            vec![0, 5, 0],
            vec![0, 0, 9],
            vec![1, 0, 0],
        ]);
        assert!(!dsp_plan(&d, &[true; 3], 3, false).ring);
        let plan = dsp_plan(&d, &[true; 3], 3, true);
        assert!(plan.ring);
        assert!(plan.dsps.iter().all(|p| p.ring_pos.is_some()));
        check_dsp_plan(&d, &[true; 3], 3, &plan);
        // a unit without weights and an unneeded one take no DSP time; the two products left
        // go on two DSPs (at most one DSP per product)
        let d = dense(vec![vec![1, 0, 3], vec![4, 0, 6]]);
        let plan = dsp_plan(&d, &[true, true, false], 4, false);
        assert_eq!(plan.segs_of, vec![2, 0, 0]);
        assert_eq!(plan.r, 1);
        check_dsp_plan(&d, &[true, true, false], 4, &plan);
    }

    #[test]
    fn lane_plan_reads_every_live_element_once() {
        for n in 0..12 {
            for lanes in 1..6 {
                let need: Vec<bool> = (0..n).map(|e| e % 4 != 3).collect();
                let live = need.iter().filter(|&&x| x).count();
                let plan = lane_plan(&need, lanes);
                assert!(!plan.lanes.is_empty() && plan.lanes.len() <= lanes);
                let mut seen = vec![0; n];
                for elems in &plan.lanes {
                    // one lookup per phase, at most m phases
                    assert!(elems.len() as u32 <= plan.m);
                    elems.iter().for_each(|&e| seen[e] += 1);
                }
                for e in 0..n {
                    assert_eq!(seen[e], need[e] as usize, "n {n} lanes {lanes} element {e}");
                }
                assert_eq!(plan.m as usize, live.div_ceil(plan.lanes.len()).max(1));
                assert_eq!(plan.latency, if plan.m == 1 { 1 } else { plan.m + 1 });
                // no lane left empty while another has two elements
                if plan.lanes.iter().any(|l| l.len() > 1) {
                    assert!(plan.lanes.iter().all(|l| !l.is_empty()));
                }
            }
        }
    }

    #[test]
    fn lut_plan_digits_make_the_weights() {
        let mut r = Lcg(3);
        for case in 0..30 {
            let n_in = 1 + r.next(6) as usize;
            let units = 1 + r.next(6) as usize;
            let zeros = r.next(8);
            let mut d = dense(random_matrix(&mut r, n_in, units, zeros));
            d.bias = Some((0..units).map(|j| [0, 3, -5][(j + case) % 3]).collect());
            let need: Vec<bool> = (0..units).map(|j| (j + case) % 5 != 2).collect();
            let plan = lut_plan(&d, &need);
            assert_eq!(plan.len(), units);
            for (j, u) in plan.iter().enumerate() {
                let Some(u) = u else {
                    assert!(!need[j]);
                    continue;
                };
                assert!(need[j]);
                // the non-zero weights, inputs in order
                let inputs: Vec<usize> = u.products.iter().map(|p| p.0).collect();
                let want: Vec<usize> = (0..n_in).filter(|&i| d.w[i][j] != 0).collect();
                assert_eq!(inputs, want);
                for (i, digits) in &u.products {
                    let v: i128 = digits
                        .iter()
                        .map(|&(k, neg)| if neg { -(1i128 << k) } else { 1i128 << k })
                        .sum();
                    assert_eq!(v, d.w[*i][j]);
                    // canonical: no two digits at neighbouring positions
                    let mut ks: Vec<u32> = digits.iter().map(|dg| dg.0).collect();
                    ks.sort_unstable();
                    assert!(ks.windows(2).all(|w| w[1] > w[0] + 1), "{digits:?}");
                }
                // the bias when it is not zero, or when it is all the sum has
                let bv = d.acc_bias(j);
                let want = (bv != 0 || u.products.is_empty()).then_some(bv);
                assert_eq!(u.bias, want);
            }
        }
    }

    #[test]
    fn logic_act_clamps() {
        assert_eq!(
            logic_act(&ActFunc::Relu, 3),
            Some(LogicAct {
                shift: 0,
                lo: Some(0),
                hi: None,
                frac: 3
            })
        );
        assert_eq!(logic_act(&ActFunc::Linear, 3), None);
        // hard_tanh clamps to ±1 on a grid that holds it
        for fx in [-2, 0, 4] {
            let g = logic_act(&ActFunc::HardTanh, fx).unwrap();
            assert_eq!(g.frac, fx + g.shift as i32);
            assert!(g.frac >= 0);
            assert_eq!((g.lo, g.hi), (Some(-(1 << g.frac)), Some(1 << g.frac)));
        }
    }
}
