//! Resource and latency estimate, read off the Datapath with a model of what Yosys
//! `synth_xilinx -family xc7` makes of the emitted Verilog (calibrated against Yosys 0.23; the
//! rules, their measurements and the comparison per model are in docs/estimates.md).
//!
//! Three analyses run first, each a single pass over the graph:
//! * which bits of every node somebody reads (from the outputs backwards): logic and registers
//!   nobody reads are removed by synthesis, and so are register bits nobody reads;
//! * which nodes are constant, how many low bits are structurally zero and how many top bits are
//!   copies of the bit below them (sign extension): constant registers vanish and identical
//!   register bits are merged;
//! * which adders Yosys' `alumacc` merges into one multi-operand sum (an adder read by exactly
//!   one other adder): those are built as one carry-save tree, costed per bit column.
//!
//! Then every node is costed on its own (LUTs, flip-flops, DSP48 slices, block RAM).

use crate::hw::{Datapath, Op, RomStyle, control, rules};
use crate::quant::{self, Format, Overflow, Rounding, mask};
use crate::target::Device;
use serde::Serialize;

#[derive(Debug, Clone, Copy, Default, Serialize, PartialEq)]
pub struct Resources {
    pub lut: u64,
    pub ff: u64,
    pub dsp: u64,
    pub bram18: u64,
    pub lutram: u64,
}

impl Resources {
    pub fn add(&mut self, o: &Resources) {
        self.lut += o.lut;
        self.ff += o.ff;
        self.dsp += o.dsp;
        self.bram18 += o.bram18;
        self.lutram += o.lutram;
    }
}

/// BRAM18 blocks for a ROM of `n` entries × `w` bits (aspect ratios 16K×1 … 512×36).
pub fn bram18_for(n: usize, w: u32) -> u64 {
    if w == 0 || n == 0 {
        return 0;
    }
    let shapes: [(usize, u32); 6] = [
        (16384, 1),
        (8192, 2),
        (4096, 4),
        (2048, 9),
        (1024, 18),
        (512, 36),
    ];
    shapes
        .iter()
        .map(|&(d, bw)| (n.div_ceil(d) as u64) * (w.div_ceil(bw) as u64))
        .min()
        .unwrap_or(1)
}

/// LUTs of a ROM built from logic with `w` data bits that all vary at random: one LUT6 per
/// 64 entries and bit (MUXF7/MUXF8 join four of them for free), then a LUT per 4:1 beyond.
pub fn rom_luts(n: usize, w: u32) -> u64 {
    let blocks = n.div_ceil(64) as u64;
    let groups = blocks.div_ceil(4);
    (blocks + (groups.saturating_sub(1)).div_ceil(3)) * w as u64
}

// ---- cost-model coefficients (fitted on Yosys runs, docs/estimates.md) ----------------------

/// LUTs per full-adder bit (three variable inputs) of a carry-save tree (`maccmap`), including
/// the share of the final carry-chain adder that ABC merges into it.
const CSA_FA: f64 = 1.55;
/// LUTs per half-adder bit (two variable inputs, or a constant one) of a carry-save tree.
const CSA_HA: f64 = 0.85;
/// LUTs per bit of the final two-row carry-chain adder of a carry-save tree.
const CSA_ALU: f64 = 0.35;

/// Factor on the LUTs of a logic ROM of more than 64 entries whose address comes straight from
/// logic (a table index) rather than a register: ABC maps the index and the ROM's multiplexer
/// tree as one cone (measured 1.4–2.0 up to 512 entries, 2.1–3.9 for 1024).
fn rom_comb_addr(entries: usize) -> f64 {
    if entries > 512 { 3.3 } else { 1.8 }
}

/// Whether a ROM's address is a table index (`Op::TableIndex`, `Op::RangeIndex`, through
/// truncating, wrapping casts, which are wiring), the logic ABC maps together with the ROM's
/// multiplexer tree (`rom_comb_addr`). A register, the phase, an input, a constant or their bits
/// are a direct address; so is a subtraction (a softmax's distance), measured at the direct cost.
fn rom_addr_indexed(e: &Est, mut a: usize) -> bool {
    loop {
        match e.op(a) {
            Op::TableIndex { .. } | Op::RangeIndex { .. } => return true,
            Op::Cast { src, fmt, .. }
                if fmt.rounding == quant::Rounding::Trn
                    && fmt.overflow == quant::Overflow::Wrap =>
            {
                a = src.index()
            }
            _ => return false,
        }
    }
}

/// ABC's LUT count for a wide AND-OR (a one-hot multiplexer bit) relative to the LUT6 lower
/// bound (measured 1.1–2.0 for 2 to 64 sources, 1.6 on average).
const MUX_ABC: f64 = 1.6;

/// LUT6s for an OR (or any symmetric function) of `k` signals: each LUT6 folds in five more.
fn or_luts(k: u64) -> u64 {
    if k <= 1 { 0 } else { (k - 1).div_ceil(5) }
}

/// Two's-complement wrap of `v` to `w` bits (none at 0 bits).
fn wrap(v: i128, w: u32) -> i128 {
    if w == 0 {
        v
    } else {
        quant::wrap_bits(v, w, true)
    }
}

/// The bits of a `sw`-bit source that `ext(src, w)` reads to produce the bits `m`: the bits
/// themselves, and the sign bit for any bit above the source.
fn map_ext(m: u128, sw: u32, signed: bool) -> u128 {
    if sw == 0 {
        return 0;
    }
    let low = m & mask(sw);
    if signed && m & !mask(sw) != 0 {
        low | 1u128 << (sw - 1)
    } else {
        low
    }
}

/// What is structurally known about a node's bits.
#[derive(Debug, Clone, Copy)]
struct Facts {
    konst: Option<i128>,
    /// bits [0, lz) are constant zero
    lz: u32,
    /// bits [sig, width) are copies of bit sig−1, or zero when `hz` (always for unsigned nodes)
    sig: u32,
    hz: bool,
}

/// One operand of a multi-operand sum (a leaf of a merged adder tree).
#[derive(Debug, Clone, Copy)]
struct Port {
    src: usize,
    shift: u32,
    neg: bool,
}

struct Est<'a> {
    dp: &'a Datapath,
    facts: Vec<Facts>,
    need: Vec<u128>,
    /// number of readers (connections) of each node, the outputs counting as one
    users: Vec<u32>,
    /// a single reader of each node (the last one seen)
    reader: Vec<u32>,
    /// ROM reads at a constant address (no hardware, but not constant for what reads them)
    late_const: Vec<bool>,
}

impl<'a> Est<'a> {
    fn w(&self, i: usize) -> u32 {
        self.dp.graph[petgraph::graph::NodeIndex::new(i)].width
    }
    fn signed(&self, i: usize) -> bool {
        self.dp.graph[petgraph::graph::NodeIndex::new(i)].signed
    }
    fn op(&self, i: usize) -> &'a Op {
        &self.dp.graph[petgraph::graph::NodeIndex::new(i)].op
    }
    fn live(&self, i: usize) -> bool {
        self.need[i] != 0
    }

    /// Width of a source as Yosys sees it in a signed operand (after `wreduce` drops the copies
    /// of the sign bit; an unsigned source keeps a zero sign bit).
    fn port_bits(&self, i: usize) -> u32 {
        let f = self.facts[i];
        let s = f.sig.min(self.w(i)).max(1);
        if self.zero_top(i) { s + 1 } else { s }
    }
    /// The range of values node i can take as far as its structure shows (what Yosys can fold).
    fn struct_range(&self, i: usize) -> (i128, i128) {
        let f = self.facts[i];
        if let Some(v) = f.konst {
            return (v, v);
        }
        let sig = f.sig.min(self.w(i)).clamp(1, 120);
        if self.zero_top(i) {
            (0, ((1i128 << sig) - 1) & !((1i128 << f.lz.min(sig)) - 1))
        } else {
            (-(1i128 << (sig - 1)), (1i128 << (sig - 1)) - 1)
        }
    }
    /// Whether the bits above `sig` are zero (rather than copies of the sign).
    fn zero_top(&self, i: usize) -> bool {
        self.facts[i].hz || !self.signed(i)
    }

    /// Distinct, non-constant bits among the bits `m` of node i (what a register of it keeps).
    fn distinct_bits(&self, i: usize, m: u128) -> u64 {
        let f = self.facts[i];
        if f.konst.is_some() {
            return 0;
        }
        let w = self.w(i);
        let sig = f.sig.min(w).max(1);
        let lz = f.lz.min(sig);
        let m = m & mask(w);
        let low = m & mask(sig) & !mask(lz);
        let mut n = low.count_ones() as u64;
        if !self.zero_top(i) && m & !mask(sig) != 0 && low >> (sig - 1) & 1 == 0 && sig > lz {
            n += 1;
        }
        n
    }
}

/// Yosys `alumacc`'s test whether a sum of unsigned operands of these widths may need more than
/// `width` bits (then an adder is not merged into the adder that reads it).
fn macc_may_overflow(sizes: &mut [u32], width: u32) -> bool {
    sizes.sort_unstable();
    let (mut acc_sum, mut acc_shift): (u64, u32) = (0, 0);
    for &sz in sizes.iter() {
        while sz as i64 - acc_shift as i64 > 20 {
            if acc_sum & 1 == 1 {
                acc_sum += 1;
            }
            acc_sum >>= 1;
            acc_shift += 1;
        }
        acc_sum += (1u64 << (sz - acc_shift)) - 1;
    }
    while acc_sum != 0 {
        acc_sum >>= 1;
        acc_shift += 1;
    }
    acc_shift > width
}

/// The estimate per layer (index = model layer; the last entry is the top level: input capture,
/// valid pipe).
pub fn estimate(dp: &Datapath, dev: &Device) -> (Resources, Vec<Resources>) {
    let (total, per, _) = estimate_with_facts(dp, dev, &[]);
    (total, per)
}

/// `estimate`, and what it knows of the bits of `nodes`.
pub fn estimate_with_facts(
    dp: &Datapath,
    dev: &Device,
    nodes: &[crate::hw::NodeId],
) -> (Resources, Vec<Resources>, Vec<crate::hw::BitFacts>) {
    let n = dp.graph.node_count();
    let nl = dp.layers.len();
    let mut e = Est {
        dp,
        facts: Vec::with_capacity(n),
        need: vec![0; n],
        users: vec![0; n],
        reader: vec![u32::MAX; n],
        late_const: vec![false; n],
    };
    // one edge per source reference (an adder reading a node twice has two)
    for ed in dp.graph.raw_edges() {
        let (s, t) = (ed.source().index(), ed.target().index());
        e.users[s] += 1;
        e.reader[s] = t as u32;
    }
    for &o in &dp.outputs {
        e.users[o.index()] += 1;
        e.reader[o.index()] = u32::MAX;
    }
    forward_facts(&mut e);
    backward_need(&mut e);
    // relus folded into the register after them (`rules::relu_fold`): the register's clear is
    // a LUT, and the clamp and casts it alone reads are not built
    let mut folded = vec![false; n];
    let mut fold_reg = vec![false; n];
    for (i, fr) in fold_reg.iter_mut().enumerate() {
        let id = petgraph::graph::NodeIndex::new(i);
        if matches!(e.op(i), Op::Reg { .. })
            && let Some((_, chain)) = rules::relu_fold(dp, id)
        {
            *fr = true;
            for c in chain {
                if e.users[c.index()] != 1 {
                    break;
                }
                folded[c.index()] = true;
            }
        }
    }
    let mut per = vec![Resources::default(); nl + 1];
    let layer_of = |i: usize| {
        dp.graph[petgraph::graph::NodeIndex::new(i)]
            .layer
            .unwrap_or(nl)
            .min(nl)
    };

    // ---- adders: merged trees (alumacc) ----
    let mut merged = vec![false; n];
    let mut ports: Vec<Option<(Vec<Port>, i128)>> = vec![None; n];
    let mut absorbed = vec![false; n]; // registers and adders a DSP48 slice takes in
    for i in 0..n {
        if matches!(e.op(i), Op::Mul { .. }) && e.live(i) && mul_kind(&e, i, e.w(i)) == MulKind::Dsp
        {
            dsp_absorb(&e, i, &mut absorbed);
        }
    }
    // adder-module instances: one carry-chain adder each, never merged with another
    let mut split = vec![false; n];
    for i in 0..n {
        if !e.live(i) || e.facts[i].konst.is_some() || absorbed[i] {
            continue;
        }
        if let Some(sa) = dp.split_add(petgraph::graph::NodeIndex::new(i)) {
            split[i] = true;
            per[layer_of(i)].lut += sa.adder_width(e.w(i)) as u64;
        }
    }
    for i in 0..n {
        let Op::Add { terms } = e.op(i) else { continue };
        if !e.live(i) || e.facts[i].konst.is_some() || absorbed[i] || split[i] {
            continue;
        }
        let w = e.w(i);
        let mut ps = Vec::with_capacity(terms.len());
        let mut k: i128 = 0;
        for t in terms {
            if t.shift >= w {
                continue;
            }
            let s = t.src.index();
            if let Some(v) = e.facts[s].konst {
                let v = wrap(v, w).wrapping_shl(t.shift);
                k = if t.neg {
                    k.wrapping_sub(v)
                } else {
                    k.wrapping_add(v)
                };
                continue;
            }
            if t.shift == 0
                && !split[s]
                && merges_into(&e, s, w, ports[s].as_ref())
                && let Some((sub, sk)) = ports[s].take()
            {
                merged[s] = true;
                for p in sub {
                    ps.push(Port {
                        neg: p.neg ^ t.neg,
                        ..p
                    });
                }
                k = if t.neg {
                    k.wrapping_sub(sk)
                } else {
                    k.wrapping_add(sk)
                };
                continue;
            }
            ps.push(Port {
                src: s,
                shift: t.shift,
                neg: t.neg,
            });
        }
        ports[i] = Some((ps, wrap(k, w)));
    }
    for (i, p) in ports.iter().enumerate() {
        let Some((ps, k)) = p else { continue };
        if merged[i] {
            continue;
        }
        let l = macc_luts(&e, ps, *k, e.w(i));
        per[layer_of(i)].lut += l.round() as u64;
    }

    // ---- everything else, node by node ----
    let mut seen_groups = std::collections::HashSet::new();
    let mut tapsets: std::collections::HashSet<Vec<u32>> = std::collections::HashSet::new();
    let mut early_en: std::collections::HashSet<Vec<u32>> = std::collections::HashSet::new();
    let mut rom_cache: Vec<(&[i128], u32, RomCols)> = Vec::new();
    let mut lut_f = vec![0f64; nl + 1];
    // 2:1 multiplexers priced as part of a 4:1 one (the Sel arm below)
    let mut sel_merged = vec![false; absorbed.len()];
    // binary phase windows already counted
    let mut windows: std::collections::BTreeSet<(u32, u32)> = Default::default();
    for (i, &taken) in absorbed.iter().enumerate() {
        if !e.live(i) {
            continue;
        }
        let node = &dp.graph[petgraph::graph::NodeIndex::new(i)];
        let li = layer_of(i);
        let f = e.facts[i];
        let w = node.width;
        let mut add_taps = |ts: &[u32], li: usize, lut_f: &mut Vec<f64>| {
            if ts.len() > 1 {
                let mut v = ts.to_vec();
                v.sort_unstable();
                v.dedup();
                if v.len() > 1 && tapsets.insert(v.clone()) {
                    lut_f[li] += or_luts(v.len() as u64) as f64;
                }
            }
        };
        match &node.op {
            Op::Input { .. } | Op::Const { .. } | Op::Add { .. } => {}
            // a comparison: a LUT a bit for the carry chain's propagate signals
            Op::Gt { a, b } => {
                if f.konst.is_none() {
                    let cw = e.port_bits(a.index()).max(e.port_bits(b.index())) + 1;
                    lut_f[li] += cw as f64;
                }
            }
            // a 2:1 multiplexer: a LUT3 a bit that is read; over two 2:1 multiplexers of one
            // select that only it reads (a level of a binary multiplexer tree), the three are a
            // 4:1 multiplexer, a LUT6 a bit
            Op::Sel { c, t, f: fs } => {
                if f.konst.is_none() {
                    let bits = |n: usize| (128 - e.need[n].leading_zeros()).min(e.w(n)) as f64;
                    let pair = |n: usize| match &dp.graph[petgraph::graph::NodeIndex::new(n)].op {
                        Op::Sel { c: cc, .. }
                            if e.users[n] == 1 && !sel_merged[n] && e.facts[n].konst.is_none() =>
                        {
                            Some(*cc)
                        }
                        _ => None,
                    };
                    let (pt, pf) = (pair(t.index()), pair(fs.index()));
                    let mut v = bits(i);
                    if let (Some(a), Some(b)) = (pt, pf)
                        && a == b
                        && a != *c
                    {
                        sel_merged[i] = true;
                        v -= bits(t.index()) + bits(fs.index());
                    }
                    lut_f[li] += v;
                }
            }
            Op::Mul { a, b } => {
                let (wa, wb) = (e.port_bits(a.index()), e.port_bits(b.index()));
                match mul_kind(&e, i, w) {
                    MulKind::Wiring => {}
                    MulKind::Soft => {
                        // Yosys keeps small products out of DSPs: an array of LUTs
                        per[li].lut += (wa * wb) as u64;
                    }
                    MulKind::Dsp => per[li].dsp += dsp_count(wa, wb, dev),
                }
            }
            Op::Cast {
                src,
                from_frac,
                fmt,
            } => {
                if f.konst.is_none() && !folded[i] {
                    let v = cast_luts(&e, src.index(), *from_frac, fmt, e.need[i]);
                    lut_f[li] += v;
                }
            }
            Op::Clamp { src, lo, hi } => {
                if f.konst.is_none() && !folded[i] {
                    let s = src.index();
                    let cw = rules::clamp_cmp_width(e.w(s), *lo, *hi, w);
                    let used = (128 - e.need[i].leading_zeros()).min(w) as f64;
                    // bounds the source's structure cannot reach need no comparison
                    let (smin, smax) = e.struct_range(s);
                    let lo_c = lo.filter(|&l| smin < l);
                    let hi_c = hi.filter(|&h| smax > h);
                    let v = match (lo_c, hi_c) {
                        (None, None) => 0.0,
                        // relu: a test of the sign bit, folded into the cast that follows
                        (Some(0), None) => (used / 6.0).ceil(),
                        _ => {
                            let cmps = lo_c.is_some() as u32 + hi_c.is_some() as u32;
                            (cmps * cw.div_ceil(5)) as f64 + (used / 4.0).ceil()
                        }
                    };
                    lut_f[li] += v;
                }
            }
            Op::TableIndex { src, shift, size } => {
                if f.konst.is_none() {
                    let s = src.index();
                    // the bits of the source that are not copies of its sign
                    let sw = e.port_bits(s);
                    let (_, cw) = rules::table_index_widths(sw, *shift, *size);
                    // rounding toward zero: the sign added into the bits shifted out, a LUT a
                    // bit on the carry chain
                    let d = shift.unsigned_abs();
                    let round = if *shift < 0 && d < sw { d as u64 } else { 0 };
                    // no clamping logic when the source's structure keeps it inside the table
                    let (smin, smax) = e.struct_range(s);
                    let scale = |v: i128| {
                        if *shift >= 0 {
                            v.saturating_mul(1i128 << (*shift).min(100))
                        } else {
                            v >> (-*shift).min(127)
                        }
                    };
                    let half = (*size / 2) as i128;
                    let clamps = (scale(smin) < -half) as u32 + (scale(smax) > half - 1) as u32;
                    let v = index_luts(w, cw, clamps) + round as f64;
                    lut_f[li] += v;
                }
            }
            Op::RangeIndex { src, lo, hi } => {
                if f.konst.is_none() {
                    let s = src.index();
                    let cw = rules::range_index_width(e.port_bits(s), *lo, *hi);
                    let (smin, smax) = e.struct_range(s);
                    let clamps = (smin < *lo) as u32 + (smax > *hi) as u32;
                    // x − lo: a constant add (inverters at the one bits of −lo above the
                    // source's zero bits)
                    let lz = e.facts[s].lz.min(w);
                    let sub = (wrap(-*lo, cw) as u128 & mask(w) & !mask(lz)).count_ones() as f64;
                    let v = index_luts(w, cw, clamps) + 0.75 * sub;
                    lut_f[li] += v;
                }
            }
            Op::Phase { base, n: np } => {
                if f.konst.is_some() {
                    continue;
                }
                if dp.phase_counted(*np) {
                    // a window counter (hw::control), once per window
                    if windows.insert((*base, *np)) {
                        let bits = control::counter_bits(*np);
                        per[li].ff += bits as u64;
                        lut_f[li] += counter_luts(bits);
                    }
                } else {
                    lut_f[li] += phase_luts(*np, e.need[i] & mask(w));
                }
            }
            Op::Mux { cases, .. }
                if dp.mux_window(petgraph::graph::NodeIndex::new(i)).is_some() =>
            {
                if f.konst.is_some() {
                    continue;
                }
                let (base, np) = dp.mux_window(petgraph::graph::NodeIndex::new(i)).unwrap();
                // the binary phase, a window counter (hw::control), once per window
                if windows.insert((base, np)) {
                    let bits = control::counter_bits(np);
                    lut_f[li] += counter_luts(bits);
                    per[li].ff += bits as u64;
                }
                lut_f[li] += window_mux_luts(&e, i, cases, base, np);
            }
            Op::Mux { cases, default } => {
                // (no case: the default, wiring)
                if f.konst.is_some() || cases.is_empty() {
                    continue;
                }
                // large case selects are computed once (smaller ones are part of each bit),
                // the largest into a register (`rules::select_taps`)
                let all: Vec<u32> = cases.iter().flat_map(|c| c.0.iter().copied()).collect();
                let dflt = default.is_some().then_some(&all[..]);
                for ts in cases.iter().map(|c| &c.0[..]).chain(dflt) {
                    if ts.len() >= SHARED_SELECT {
                        let (t, early) = crate::hw::rules::select_taps(ts);
                        if early && early_en.insert(t.clone()) {
                            per[li].ff += 1;
                        }
                        add_taps(&t, li, &mut lut_f);
                    }
                }
                let v = mux_luts(&e, i, cases, *default);
                lut_f[li] += v;
            }
            Op::Rom {
                addr,
                data,
                style,
                group,
                ..
            } => {
                if f.konst.is_some() || e.late_const[i] {
                    continue;
                }
                if let Some(t) = enable_ffs(&node.op, &mut early_en, &mut per[li].ff) {
                    add_taps(&t, li, &mut lut_f);
                }
                let key: &[i128] = data;
                let cols = match rom_cache.iter().find(|c| c.0 == key && c.1 == w) {
                    Some(c) => c.2.clone(),
                    None => {
                        let c = rom_cols_memo(data, w);
                        rom_cache.push((key, w, c.clone()));
                        c
                    }
                };
                let r = &mut per[li];
                match style {
                    RomStyle::Block => {
                        // constant bit lanes are dropped; the output register is the BRAM's
                        let second_port = group.is_some_and(|g| !seen_groups.insert(g));
                        if !second_port {
                            r.bram18 += bram18_for(data.len(), cols.varying);
                        }
                    }
                    RomStyle::Distributed => {
                        // a LUT function of the address per distinct varying bit, registered
                        let mut luts = cols.luts as f64;
                        // ABC maps a ROM of more than 64 entries together with the logic that
                        // computes its address (a table index) into a much larger cone
                        if data.len() > 64 && rom_addr_indexed(&e, addr.index()) {
                            luts *= rom_comb_addr(data.len());
                        }
                        r.lut += luts.round() as u64;
                        r.ff += cols.distinct_regs(e.need[i]);
                    }
                }
            }
            Op::Reg { src, en } => {
                if f.konst.is_some() || taken {
                    continue;
                }
                // a folded relu's clear: the reset, the enable and the sign in one LUT (the
                // sign alone is the flip-flop's reset pin)
                if fold_reg[i]
                    && (en.is_some() || rules::reg_cleared(dp, petgraph::graph::NodeIndex::new(i)))
                {
                    lut_f[li] += 1.0;
                }
                if let Some(t) = enable_ffs(&node.op, &mut early_en, &mut per[li].ff) {
                    add_taps(&t, li, &mut lut_f);
                }
                let s = src.index();
                let m = map_ext(e.need[i], e.w(s), e.signed(s));
                per[li].ff += e.distinct_bits(s, m);
            }
        }
    }
    for (r, x) in per.iter_mut().zip(&lut_f) {
        r.lut += x.round() as u64;
    }
    // the top-level control (hw::control): the valid pipe's flip-flops, the counters of unread
    // stretches and of in_ready, out_valid; the accept and in_ready
    let ctl = dp.control();
    let top = &mut per[nl];
    top.ff += ctl.top_ffs() as u64 + 1;
    top.lut += if ctl.ready_counter {
        2
    } else {
        1 + or_luts(dp.ii as u64 + 1)
    };
    let counted: f64 = ctl
        .top_counters
        .iter()
        .map(|w| counter_luts(control::counter_bits(w.1)))
        .sum();
    top.lut += counted.round() as u64;
    let mut total = Resources::default();
    for r in &per {
        total.add(r);
    }
    let facts = nodes
        .iter()
        .map(|n| {
            let f = e.facts[n.index()];
            crate::hw::BitFacts {
                lz: f.lz,
                sig: f.sig,
                hz: f.hz,
            }
        })
        .collect();
    (total, per, facts)
}

/// Whether adder `s` (read by one adder of width `w` through an unshifted term) is merged into
/// it by `alumacc`: `s` has no other reader, and its sum (of the operands merged into it so far)
/// cannot overflow its width.
fn merges_into(e: &Est, s: usize, w: u32, sub: Option<&(Vec<Port>, i128)>) -> bool {
    let ws = e.w(s);
    if e.users[s] != 1 || ws > w || e.facts[s].konst.is_some() {
        return false;
    }
    if ws == w {
        return true;
    }
    let Some((ps, k)) = sub else { return false };
    let mut sizes: Vec<u32> = ps
        .iter()
        .map(|p| (p.shift + e.port_bits(p.src)).min(ws))
        .collect();
    if *k != 0 {
        sizes.push(quant::signed_width(*k, *k).min(ws));
    }
    !macc_may_overflow(&mut sizes, ws)
}

/// Marks what the DSP48 of product `m` absorbs: input registers read only by products (AREG/BREG),
/// and an unshifted post-adder with its output register (PREG).
fn dsp_absorb(e: &Est, m: usize, absorbed: &mut [bool]) {
    let Op::Mul { a, b } = e.op(m) else { return };
    for s in [a.index(), b.index()] {
        if let Op::Reg { .. } = e.op(s) {
            // every reader of the register is a product: each DSP takes its own copy
            let all_mul = e.users[s] >= 1
                && e.dp
                    .graph
                    .neighbors_directed(
                        petgraph::graph::NodeIndex::new(s),
                        petgraph::Direction::Outgoing,
                    )
                    .all(|u| matches!(e.dp.graph[u].op, Op::Mul { .. }))
                && !e.dp.outputs.iter().any(|o| o.index() == s);
            if all_mul {
                absorbed[s] = true;
            }
        }
    }
    if e.users[m] != 1 || e.reader[m] == u32::MAX {
        return;
    }
    let add = e.reader[m] as usize;
    let Op::Add { terms } = e.op(add) else { return };
    let direct = terms.len() == 2
        && terms
            .iter()
            .any(|t| t.src.index() == m && t.shift == 0 && !t.neg)
        && e.w(add) <= 48;
    if !direct {
        return;
    }
    absorbed[add] = true;
    if e.users[add] == 1 && e.reader[add] != u32::MAX {
        let r = e.reader[add] as usize;
        if matches!(e.op(r), Op::Reg { .. }) {
            absorbed[r] = true;
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum MulKind {
    /// constant, or a power of two: wiring
    Wiring,
    /// too small for a DSP48 (`mul2dsp`: operands under 2 bits, products under 9): LUTs
    Soft,
    Dsp,
}

fn mul_kind(e: &Est, i: usize, w: u32) -> MulKind {
    let Op::Mul { a, b } = e.op(i) else {
        return MulKind::Wiring;
    };
    let (fa, fb) = (e.facts[a.index()], e.facts[b.index()]);
    let pow2 = |c: Option<i128>| c.is_some_and(|c| c == 0 || c.unsigned_abs().is_power_of_two());
    if e.facts[i].konst.is_some() || pow2(fa.konst) || pow2(fb.konst) {
        return MulKind::Wiring;
    }
    let (wa, wb) = (e.port_bits(a.index()), e.port_bits(b.index()));
    if rules::product_in_luts(wa, wb, w) {
        MulKind::Soft
    } else {
        MulKind::Dsp
    }
}

/// DSP48 slices for a signed `wa` × `wb` product (Yosys `mul2dsp`: 25×18 per slice, wider
/// products split into 18-bit partial products).
fn dsp_count(wa: u32, wb: u32, dev: &Device) -> u64 {
    let (big, small) = (wa.max(wb), wa.min(wb));
    if big <= dev.dsp_a && small <= dev.dsp_b {
        1
    } else {
        (big.div_ceil(dev.dsp_a) * small.div_ceil(dev.dsp_b)) as u64
    }
}

/// LUTs of one multi-operand sum (a root adder with the leaves of every adder merged into it)
/// plus the constant `k`, `w` bits wide.
fn macc_luts(e: &Est, ps: &[Port], k: i128, w: u32) -> f64 {
    let kz = wrap(k, w) != 0;
    // where a leaf has bits: [lo, top) distinct, [top, hi) copies of its sign
    let span = |p: &Port| {
        let f = e.facts[p.src];
        let sig = f.sig.min(e.w(p.src)).max(1);
        let lo = (p.shift + f.lz.min(sig)).min(w);
        let top = (p.shift + sig).min(w);
        let hi = if e.zero_top(p.src) { top } else { w };
        (lo, top, hi)
    };
    match (ps.len(), kz) {
        (0, _) => 0.0,
        (1, false) => {
            // a wire, or a negation (an inverter per bit on the carry chain)
            let (lo, top, _) = span(&ps[0]);
            if ps[0].neg {
                top.saturating_sub(lo) as f64
            } else {
                0.0
            }
        }
        (1, true) => {
            // x ± constant on the carry chain: an inverter where the constant bit makes one
            let p = &ps[0];
            let (lo, top, hi) = span(p);
            let kb = wrap(k, w) as u128 & mask(w);
            let mut luts = 0u32;
            for c in lo..top {
                let one = kb >> c & 1 == 1;
                if one != p.neg {
                    luts += 1;
                }
            }
            // the sign region shares the inverter of the top bit, else needs its own
            if hi > top && top > 0 {
                let above = (kb >> top) & mask(hi - top);
                let top_inv = (kb >> (top - 1) & 1 == 1) != p.neg;
                let any_inv = if p.neg {
                    above != mask(hi - top)
                } else {
                    above != 0
                };
                if any_inv && !top_inv {
                    luts += 1;
                }
            }
            luts as f64
        }
        (2, false) if !(ps[0].neg && ps[1].neg) => {
            // a two-operand carry-chain adder: one LUT per bit where both operands have bits;
            // a subtrahend also costs an inverter where only one of them has bits
            let (a, b) = (span(&ps[0]), span(&ps[1]));
            let max_top = a.1.max(b.1);
            if ps[0].neg || ps[1].neg {
                max_top.saturating_sub(a.0.min(b.0)) as f64
            } else {
                let lo = a.0.max(b.0);
                let hi = a.2.min(b.2).min(max_top);
                hi.saturating_sub(lo) as f64
            }
        }
        _ => csa_luts(e, ps, k, w),
    }
}

/// Yosys `maccmap`: every operand bit goes into its column (two equal bits of a column make one
/// bit of the next), constants are summed into one row; rows are reduced three to two by
/// full adders until two are left, which a carry-chain adder sums.
fn csa_luts(e: &Est, ps: &[Port], k: i128, w: u32) -> f64 {
    let w = w.min(127);
    let wm = mask(w);
    let wu = w as usize;
    // per column: the count of distinct operand bits (they never coincide: one source's bits
    // sit at different columns in each shifted copy), and the sign bits, which can coincide:
    // equal bits of a column make one bit of the next, so the sign bits of one source (and
    // polarity) sum like a binary number of their runs
    let mut plain = [0i32; 129];
    let mut signs: [u32; 128] = [0; 128];
    let mut runs: Vec<(u64, u128)> = Vec::with_capacity(ps.len());
    let mut kk = wrap(k, w) as u128 & wm;
    for p in ps {
        let f = e.facts[p.src];
        let sig = f.sig.min(e.w(p.src)).max(1);
        let lz = f.lz.min(sig);
        let zt = e.zero_top(p.src);
        let lo = (p.shift + lz).min(w);
        let top = (p.shift + sig - 1).min(w); // the sign bit's column
        if lo < top {
            plain[lo as usize] += 1;
            plain[top as usize] -= 1;
        }
        let hi = if zt { (top + 1).min(w) } else { w };
        let id = (p.src as u64) << 1 | p.neg as u64;
        runs.push((id, mask(hi) & !mask(top)));
        if p.neg {
            // −x = ~x + 1: the zero bits of x become ones
            let zeros = (mask(lo) | (wm & !mask(hi))) & wm;
            kk = kk.wrapping_add(zeros).wrapping_add(1) & wm;
        }
    }
    runs.sort_unstable_by_key(|r| r.0);
    let mut j = 0;
    while j < runs.len() {
        let mut sum: u128 = 0;
        let id = runs[j].0;
        while j < runs.len() && runs[j].0 == id {
            sum = sum.wrapping_add(runs[j].1);
            j += 1;
        }
        sum &= wm;
        for (c, sc) in signs.iter_mut().enumerate().take(wu) {
            *sc += (sum >> c & 1) as u32;
        }
    }
    let mut acc = 0i32;
    for c in plain.iter_mut().take(wu) {
        acc += *c;
        *c = acc;
    }
    // the constant ones form the last bit of their columns
    let height = |c: usize| plain[c] as usize + signs[c] as usize + (kk >> c & 1) as usize;
    let hmax = (0..wu).map(height).max().unwrap_or(0);
    // rows: row r holds column c when the column has more than r bits; constant bits are
    // tracked so that a full adder with a constant input counts as a half adder
    let mut rows: Vec<(u128, u128)> = vec![(0, 0); hmax];
    for c in 0..wu {
        let h = height(c);
        for row in rows.iter_mut().take(h) {
            row.0 |= 1u128 << c;
        }
        if kk >> c & 1 == 1 {
            rows[h - 1].1 |= 1u128 << c;
        }
    }
    let (mut fa, mut ha) = (0u32, 0u32);
    while rows.len() > 2 {
        let mut next = Vec::with_capacity(rows.len() * 2 / 3 + 2);
        let mut i = 0;
        while i < rows.len() {
            if i + 2 < rows.len() {
                let (a, b, c) = (rows[i], rows[i + 1], rows[i + 2]);
                let v = (a.0 & !a.1, b.0 & !b.1, c.0 & !c.1); // variable bits
                let any = a.0 | b.0 | c.0;
                let var = v.0 | v.1 | v.2;
                let n3 = v.0 & v.1 & v.2;
                let two = (a.0 & b.0) | (a.0 & c.0) | (b.0 & c.0);
                fa += n3.count_ones();
                ha += (two & !n3 & var).count_ones();
                // columns without a variable bit stay constant
                next.push((any, any & !var));
                let carry = (two << 1) & wm;
                next.push((carry, carry & !(var << 1)));
                i += 3;
            } else {
                next.push(rows[i]);
                i += 1;
            }
        }
        rows = next;
    }
    let alu = if rows.len() == 2 {
        (rows[0].0 & rows[1].0 & !(rows[0].1 & rows[1].1)).count_ones()
    } else {
        0
    };
    CSA_FA * fa as f64 + CSA_HA * ha as f64 + CSA_ALU * alu as f64
}

/// LUTs of a cast: the rounding increment (on the carry chain: one LUT for its first bit and the
/// OR of the dropped bits) and the saturation (an overflow test of the top bits, then a LUT per
/// output bit choosing the bound or the value). No saturation logic when the input's structure
/// rules overflow out.
fn cast_luts(e: &Est, s: usize, from_frac: i32, fmt: &Format, need: u128) -> f64 {
    let fs = e.facts[s];
    let zt = e.zero_top(s);
    let sw = e.w(s);
    let dsh = from_frac - fmt.frac();
    let b = fmt.bits;
    let sig_s = fs.sig.min(sw).max(1) + zt as u32;
    let mut luts = 0u64;
    let sigq = if dsh <= 0 {
        sig_s + (-dsh) as u32
    } else {
        let dd = dsh as u32;
        let inputs = match fmt.rounding {
            Rounding::Trn => 0,
            Rounding::Rnd => 2,
            Rounding::RndMinInf => dd + 1,
            _ => dd + 2,
        };
        if inputs > 0 && dd < sig_s + 1 {
            luts += or_luts(inputs as u64).max(1);
            sig_s.saturating_sub(dd) + 1
        } else {
            sig_s.saturating_sub(dd).max(1)
        }
    };
    let (_, muxed) = cast_facts(e, s, fs, zt, from_frac, fmt);
    if muxed {
        let used = (need & mask(b)).count_ones() as u64;
        let k = if fmt.signed {
            sigq.saturating_sub(b) + 1
        } else {
            sigq.saturating_sub(b).max(1)
        };
        luts += used + (k.saturating_sub(3) as u64).div_ceil(5);
    } else if fmt.overflow == Overflow::SatSym && fmt.signed {
        let used = (need & mask(b)).count_ones() as u64;
        luts += used + or_luts(b as u64);
    }
    luts as f64
}

/// The taps whose OR the enable of ROM or register `op` reads (None without an enable), and its
/// enable register (`rules::early_enable`) in `ff`: one flip-flop per distinct tap set, as the
/// emitter builds them (`seen`: the tap sets already counted).
fn enable_ffs(
    op: &Op,
    seen: &mut std::collections::HashSet<Vec<u32>>,
    ff: &mut u64,
) -> Option<Vec<u32>> {
    let (t, early) = rules::enable_taps(op)?;
    if early && seen.insert(t.clone()) {
        *ff += 1;
    }
    Some(t)
}

/// LUTs of a table or range index, `cw` bits wide with `w` index bits: each comparison against
/// a constant the source's structure does not rule out costs about half a LUT per bit above the
/// index bits (a carry chain), and with any comparison a LUT per index bit chooses 0, the last
/// entry or the offset value.
fn index_luts(w: u32, cw: u32, clamps: u32) -> f64 {
    if clamps == 0 {
        0.0
    } else {
        w as f64 + (cw.saturating_sub(w) * clamps) as f64 / 2.0
    }
}

/// LUTs per tap of a phase counter's OR trees when ABC shares them between the bits (measured
/// 0.43–0.54 for 26 to 784 phases).
const PHASE_TAP: f64 = 0.45;

/// A case select that is an OR of this many taps or more is computed once and shared by every
/// bit; smaller ORs are merged by ABC into each bit's logic.
const SHARED_SELECT: usize = 6;

/// Inputs a case select adds to each bit's function: a tap, or an OR of taps that ABC splits
/// between the bits (about two inputs each), or a shared OR computed once.
fn select_inputs(taps: usize) -> u64 {
    match taps {
        0 | 1 => taps as u64,
        t if t < SHARED_SELECT => 2,
        _ => 1,
    }
}

/// LUTs of a window counter of `bits` bits (`hw::control`): the incrementer with its load of 1
/// (a LUT per bit, on the carry chain) and the comparisons with 0 and with its last phase,
/// which also clear it (the end of a counted stretch reads the latter).
fn counter_luts(bits: u32) -> f64 {
    (bits + 2 * bits.div_ceil(6) + 1) as f64
}

/// LUTs of a binary phase over `np` taps, the bits in `need`: bit b is the OR of the taps
/// whose phase has bit b set; for many phases ABC shares partial ORs between the bits (about
/// 0.45 LUT per tap).
fn phase_luts(np: u32, need: u128) -> f64 {
    let mut per_bit = 0u64;
    for b in 0..(128 - need.leading_zeros()) {
        if need >> b & 1 == 1 && b < 32 {
            let p = 1u64 << b;
            let np = np as u64;
            // phases 0..np with bit b set
            let k = (np / (2 * p)) * p + (np % (2 * p)).saturating_sub(p);
            per_bit += or_luts(k);
        }
    }
    let shared = (PHASE_TAP * np as f64).ceil() + need.count_ones() as f64;
    (per_bit as f64).min(shared)
}

/// LUTs of a mux read from a table by a binary phase (`Datapath::mux_window`): per output bit,
/// four LUT6 (with two MUXF7 and a MUXF8) for each group of 16 entries with a varying or one
/// bit there, and the choice between the groups: one LUT6 for two to four, a second 16:1 mux
/// (four) for more.
fn window_mux_luts(
    e: &Est,
    i: usize,
    cases: &[(Vec<u32>, crate::hw::NodeId)],
    base: u32,
    np: u32,
) -> f64 {
    let w = e.w(i);
    let need = e.need[i] & mask(w);
    let ng = np.div_ceil(16) as usize;
    // the group of each case's taps
    let mut luts = 0.0;
    for bit in 0..w {
        if need >> bit & 1 == 0 {
            continue;
        }
        let mut on = vec![false; ng];
        for (ts, s) in cases {
            let f = e.facts[s.index()];
            let set = match f.konst {
                Some(v) => (wrap(v, w) >> bit.min(127)) & 1 == 1,
                None => {
                    let sig = f.sig.min(e.w(s.index())).max(1);
                    !(bit < f.lz || (e.zero_top(s.index()) && bit >= sig))
                }
            };
            if set {
                for &t in ts {
                    on[((t - base) / 16) as usize] = true;
                }
            }
        }
        luts += 4.0 * on.iter().filter(|&&x| x).count() as f64;
        // the groups' outputs: a LUT per bit for up to four, a second 16:1 mux above
        luts += match ng {
            0 | 1 => 0.0,
            2..=4 => 1.0,
            _ => 4.0,
        };
    }
    luts
}

/// LUTs of a one-hot multiplexer: per distinct output bit, a function of the case selects and
/// the data bits that vary (constant one bits add their select, constant zero bits nothing),
/// which ABC maps at about 1.6 times the LUT6 lower bound `(inputs − 1)/5`. The top bits where
/// every source is a copy of its sign are one function.
fn mux_luts(
    e: &Est,
    i: usize,
    cases: &[(Vec<u32>, crate::hw::NodeId)],
    default: Option<crate::hw::NodeId>,
) -> f64 {
    let w = e.w(i);
    let need = e.need[i] & mask(w);
    let all_taps: usize = cases.iter().map(|c| c.0.len()).sum();
    let srcs: Vec<(usize, u64)> = cases
        .iter()
        .map(|c| (c.1.index(), select_inputs(c.0.len())))
        .chain(default.map(|d| (d.index(), select_inputs(all_taps))))
        .collect();
    let top = srcs
        .iter()
        .map(|&(s, _)| {
            let f = e.facts[s];
            match f.konst {
                Some(v) => quant::signed_width(v, v),
                None => f.sig.min(e.w(s)).max(1),
            }
        })
        .max()
        .unwrap_or(1)
        .min(w);
    let mut luts = 0.0;
    for bit in 0..w {
        if need >> bit & 1 == 0 || bit > top {
            continue;
        }
        let mut inputs = 0u64;
        for &(s, sel) in &srcs {
            let f = e.facts[s];
            match f.konst {
                Some(v) => {
                    if (wrap(v, w) >> bit.min(127)) & 1 == 1 {
                        inputs += sel;
                    }
                }
                None => {
                    let sig = f.sig.min(e.w(s)).max(1);
                    let zero = bit < f.lz || (e.zero_top(s) && bit >= sig);
                    if !zero {
                        inputs += sel + 1;
                    }
                }
            }
        }
        if inputs >= 2 {
            luts += (MUX_ABC * (inputs - 1) as f64 / 5.0).max(1.0);
        }
    }
    luts
}

/// The bit lanes of a ROM: which vary, which are distinct, and the LUTs of a logic ROM.
#[derive(Debug, Clone)]
struct RomCols {
    /// lanes that are not constant
    varying: u32,
    /// for each lane: Some(index of the first identical lane) or None when constant
    first: Vec<Option<u32>>,
    /// LUTs when built from logic
    luts: u64,
}

impl RomCols {
    /// Register bits of the read: one per distinct varying lane that is read.
    fn distinct_regs(&self, need: u128) -> u64 {
        let mut seen = 0u128;
        for (b, f) in self.first.iter().enumerate() {
            if need >> b & 1 == 1
                && let Some(x) = f
            {
                seen |= 1u128 << x;
            }
        }
        seen.count_ones() as u64
    }
}

/// `rom_cols`, remembered for the process: the scheduler estimates the same tables (an
/// activation's, in every option of its layer) hundreds of times. The memo holds at most
/// `ROM_MEMO_ENTRIES` ROM entries (it starts again when full): the weight ROMs of DSP options
/// are each their own, and would keep a large model's every option in memory.
fn rom_cols_memo(data: &[i128], w: u32) -> RomCols {
    use std::hash::{Hash, Hasher};
    const ROM_MEMO_ENTRIES: usize = 1 << 20;
    type Memo = (
        std::collections::HashMap<u64, Vec<(Vec<i128>, u32, RomCols)>>,
        usize,
    );
    static MEMO: std::sync::LazyLock<std::sync::Mutex<Memo>> =
        std::sync::LazyLock::new(Default::default);
    let mut h = std::collections::hash_map::DefaultHasher::new();
    (data, w).hash(&mut h);
    let key = h.finish();
    let found = MEMO
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .0
        .get(&key)
        .and_then(|v| {
            v.iter()
                .find(|c| c.0 == data && c.1 == w)
                .map(|c| c.2.clone())
        });
    if let Some(c) = found {
        return c;
    }
    let c = rom_cols(data, w);
    let mut memo = MEMO.lock().unwrap_or_else(|e| e.into_inner());
    if memo.1 + data.len() > ROM_MEMO_ENTRIES {
        memo.0.clear();
        memo.1 = 0;
    }
    memo.1 += data.len();
    memo.0
        .entry(key)
        .or_default()
        .push((data.to_vec(), w, c.clone()));
    c
}

fn rom_cols(data: &[i128], w: u32) -> RomCols {
    let n = data.len();
    let words = n.div_ceil(64);
    let w = w.min(128);
    let mut lanes: Vec<Vec<u64>> = Vec::with_capacity(w as usize);
    for b in 0..w {
        let mut v = vec![0u64; words];
        for (j, &d) in data.iter().enumerate() {
            if (d >> b.min(127)) & 1 == 1 {
                v[j / 64] |= 1u64 << (j % 64);
            }
        }
        lanes.push(v);
    }
    let full = |j: usize| {
        let len = (n - j * 64).min(64);
        if len == 64 {
            u64::MAX
        } else {
            (1u64 << len) - 1
        }
    };
    let is_const = |v: &Vec<u64>| {
        v.iter().all(|&x| x == 0) || v.iter().enumerate().all(|(j, &x)| x == full(j))
    };
    let mut first = Vec::with_capacity(w as usize);
    let mut varying = 0;
    let mut luts = 0u64;
    for b in 0..w as usize {
        if is_const(&lanes[b]) {
            first.push(None);
            continue;
        }
        varying += 1;
        match (0..b).find(|&c| first[c].is_some() && lanes[c] == lanes[b]) {
            Some(c) => first.push(first[c]),
            None => {
                first.push(Some(b as u32));
                luts += lane_luts(&lanes[b], n, &full);
            }
        }
    }
    RomCols {
        varying,
        first,
        luts,
    }
}

/// LUTs of one ROM bit lane from logic: a LUT6 per 64-entry block that is not constant, one
/// more per group of four blocks (joined by MUXF7/MUXF8) that mixes in constant blocks, and a
/// LUT per 4:1 of the groups beyond.
fn lane_luts(lane: &[u64], n: usize, full: &dyn Fn(usize) -> u64) -> u64 {
    if n <= 64 {
        return 1;
    }
    let blocks = lane.len();
    let mut luts = 0u64;
    let mut live_groups = 0u64;
    let mut g = 0;
    while g < blocks {
        let end = (g + 4).min(blocks);
        let mut var = 0;
        let mut consts = Vec::new();
        for (j, &x) in lane.iter().enumerate().take(end).skip(g) {
            if x == 0 || x == full(j) {
                consts.push(x != 0);
            } else {
                var += 1;
            }
        }
        let uniform = var == 0 && consts.iter().all(|&c| c == consts[0]);
        if !uniform {
            live_groups += 1;
            luts += var + (!consts.is_empty()) as u64;
        }
        g = end;
    }
    if live_groups > 1 {
        luts += (live_groups - 1).div_ceil(3);
    }
    luts.max(1)
}

/// Facts in index order (the builder creates sources first; the one back edge, an accumulator
/// read by its feedback mux, sees the default: variable, full width).
fn forward_facts(e: &mut Est) {
    let n = e.dp.graph.node_count();
    for i in 0..n {
        let w = e.w(i);
        e.facts.push(Facts {
            konst: None,
            lz: 0,
            sig: w,
            hz: !e.signed(i),
        });
    }
    for i in 0..n {
        let w = e.w(i);
        let get = |e: &Est, s: usize| {
            if s < i {
                e.facts[s]
            } else {
                Facts {
                    konst: None,
                    lz: 0,
                    sig: e.w(s),
                    hz: !e.signed(s),
                }
            }
        };
        // zero_top of a source as seen from here
        let zt = |e: &Est, s: usize| get(e, s).hz || !e.signed(s);
        let dflt = Facts {
            konst: None,
            lz: 0,
            sig: w,
            hz: !e.signed(i),
        };
        let kf = |v: i128| Facts {
            konst: Some(v),
            ..dflt
        };
        let f = match e.op(i) {
            Op::Input { elem } => match e.dp.input_facts.get(*elem) {
                Some(Some(f)) => Facts {
                    konst: None,
                    lz: f.lz,
                    sig: f.sig,
                    hz: f.hz,
                },
                _ => dflt,
            },
            Op::Const { value } => kf(*value),
            Op::Phase { n, .. } => {
                if *n <= 1 {
                    kf(0)
                } else {
                    dflt
                }
            }
            Op::Add { terms } => {
                let mut k: i128 = 0;
                let mut vars = Vec::new();
                let mut lz = w;
                for t in terms {
                    if t.shift >= w {
                        continue;
                    }
                    let fs = get(e, t.src.index());
                    match fs.konst {
                        Some(v) => {
                            let v = v.wrapping_shl(t.shift);
                            k = if t.neg {
                                k.wrapping_sub(v)
                            } else {
                                k.wrapping_add(v)
                            };
                        }
                        None => {
                            vars.push(t);
                            lz = lz.min(fs.lz + t.shift);
                        }
                    }
                }
                let k = wrap(k, w);
                if k != 0 {
                    lz = lz.min((k as u128).trailing_zeros());
                }
                match (vars.len(), k) {
                    (0, _) => kf(k),
                    (1, 0) if !vars[0].neg => {
                        // a shifted copy of one source
                        let s = vars[0].src.index();
                        let fs = get(e, s);
                        Facts {
                            konst: None,
                            lz: lz.min(w),
                            sig: (fs.sig.min(e.w(s)) + vars[0].shift).min(w).max(1),
                            hz: zt(e, s),
                        }
                    }
                    _ => Facts {
                        lz: lz.min(w),
                        ..dflt
                    },
                }
            }
            Op::Mul { a, b } => {
                let (fa, fb) = (get(e, a.index()), get(e, b.index()));
                match (fa.konst, fb.konst) {
                    (Some(x), Some(y)) => kf(wrap(x.wrapping_mul(y), w)),
                    (Some(0), _) | (_, Some(0)) => kf(0),
                    _ => Facts {
                        lz: (fa.lz + fb.lz).min(w),
                        ..dflt
                    },
                }
            }
            Op::Cast {
                src,
                from_frac,
                fmt,
            } => {
                let s = src.index();
                let fs = get(e, s);
                match fs.konst {
                    Some(v) => kf(quant::cast(v, *from_frac, fmt)),
                    None => cast_facts(e, s, fs, zt(e, s), *from_frac, fmt).0,
                }
            }
            Op::Clamp { src, lo, hi } => {
                let fs = get(e, src.index());
                match fs.konst {
                    Some(v) => {
                        let v = lo.map_or(v, |l| v.max(l));
                        kf(hi.map_or(v, |h| v.min(h)))
                    }
                    None => dflt,
                }
            }
            Op::TableIndex { src, shift, size } => match get(e, src.index()).konst {
                Some(v) => kf(quant::table_index(v, *shift, *size) as i128),
                None => dflt,
            },
            Op::RangeIndex { src, lo, hi } => match get(e, src.index()).konst {
                Some(v) => kf(v.clamp(*lo, *hi) - lo),
                None => dflt,
            },
            Op::Gt { a, b } => match (get(e, a.index()).konst, get(e, b.index()).konst) {
                (Some(x), Some(y)) => kf((y > x) as i128),
                _ => dflt,
            },
            Op::Sel { c, t, f } => match get(e, c.index()).konst {
                Some(k) => get(e, if k != 0 { t.index() } else { f.index() }),
                None => dflt,
            },
            Op::Mux { cases, default } => {
                let srcs: Vec<usize> = cases
                    .iter()
                    .map(|c| c.1.index())
                    .chain(default.map(|d| d.index()))
                    .collect();
                let fs: Vec<(Facts, bool)> = srcs.iter().map(|&s| (get(e, s), zt(e, s))).collect();
                let konst = if fs.iter().all(|f| f.0.konst.is_some()) {
                    let v = fs.first().and_then(|f| f.0.konst).unwrap_or(0);
                    let same = fs.iter().all(|f| f.0.konst == Some(v));
                    if same && (default.is_some() || v == 0) {
                        Some(v)
                    } else {
                        None
                    }
                } else {
                    None
                };
                let lz = fs
                    .iter()
                    .map(|(f, _)| match f.konst {
                        Some(0) => w,
                        Some(v) => (v as u128).trailing_zeros().min(w),
                        None => f.lz,
                    })
                    .min()
                    .unwrap_or(0)
                    .min(w);
                let all_hz = fs.iter().all(|(f, z)| f.konst.map_or(*z, |v| v >= 0));
                let sig = srcs
                    .iter()
                    .zip(&fs)
                    .map(|(&s, (f, z))| match f.konst {
                        Some(v) => quant::signed_width(v, v),
                        None => f.sig.min(e.w(s)) + (*z && !all_hz) as u32,
                    })
                    .max()
                    .unwrap_or(w)
                    .min(w);
                match konst {
                    Some(v) => kf(v),
                    None => Facts {
                        konst: None,
                        lz,
                        sig: sig.max(1),
                        hz: all_hz || !e.signed(i),
                    },
                }
            }
            Op::Rom { addr, data, .. } => match get(e, addr.index()).konst {
                // a read at a constant address: Yosys finds the constant only when it maps the
                // memory, after the logic reading it has been built, so it stays variable
                // downstream (the ROM itself and its register vanish)
                Some(_) => {
                    e.late_const[i] = true;
                    dflt
                }
                None => {
                    let lz = (0..w)
                        .take_while(|&b| data.iter().all(|&d| (d >> b.min(127)) & 1 == 0))
                        .count() as u32;
                    Facts { lz, ..dflt }
                }
            },
            Op::Reg { src, .. } => {
                let s = src.index();
                let fs = get(e, s);
                Facts {
                    konst: fs.konst,
                    lz: fs.lz.min(w),
                    sig: fs.sig.min(e.w(s)).min(w).max(1),
                    hz: zt(e, s),
                }
            }
        };
        e.facts[i] = f;
    }
}

/// Facts of a cast's result, and whether it has a saturation multiplexer (an overflow Yosys
/// cannot rule out from the structure of its input).
fn cast_facts(
    e: &Est,
    s: usize,
    fs: Facts,
    zt: bool,
    from_frac: i32,
    fmt: &Format,
) -> (Facts, bool) {
    let sw = e.w(s);
    let wx = sw + (!e.signed(s)) as u32;
    let dsh = from_frac - fmt.frac();
    let b = fmt.bits;
    let sig_s = fs.sig.min(sw).max(1) + zt as u32; // significant bits of the signed view
    let (wq, lzq, sigq) = if dsh <= 0 {
        let sh = (-dsh) as u32;
        (wx + sh, fs.lz + sh, sig_s + sh)
    } else {
        let dd = dsh as u32;
        let wfl = wx.max(dd + 1) - dd;
        if fmt.rounding == Rounding::Trn {
            (
                wfl,
                fs.lz.saturating_sub(dd),
                sig_s.saturating_sub(dd).max(1),
            )
        } else {
            (wfl + 1, 0, (sig_s.saturating_sub(dd) + 1).max(1))
        }
    };
    let sigq = sigq.min(wq);
    // overflow is possible when the value has significant bits beyond the format (a negative
    // value always overflows an unsigned format unless its sign is structurally zero)
    let can_neg = !(zt && sigq < wq);
    let over = if fmt.signed {
        sigq > b
    } else {
        sigq > b + zt as u32 || can_neg
    };
    let muxed = fmt.overflow != Overflow::Wrap && over;
    let dflt_hz = !fmt.signed;
    if muxed {
        (
            Facts {
                konst: None,
                lz: 0,
                sig: b,
                hz: dflt_hz,
            },
            true,
        )
    } else {
        (
            Facts {
                konst: None,
                lz: lzq.min(b),
                sig: (if zt { sigq.saturating_sub(1) } else { sigq })
                    .min(b)
                    .max(1),
                hz: zt || dflt_hz,
            },
            false,
        )
    }
}

/// Which bits of every node are read, from the outputs backwards (a worklist: the accumulator
/// loops of DSP units are revisited until nothing changes).
fn backward_need(e: &mut Est) {
    let dp = e.dp;
    let mut stack: Vec<usize> = Vec::new();
    for &o in &dp.outputs {
        let i = o.index();
        let m = mask(dp.out_fmt.bits.min(e.w(i)));
        if m & !e.need[i] != 0 {
            e.need[i] |= m;
            stack.push(i);
        }
    }
    let mut reads: Vec<(usize, u128)> = Vec::new();
    while let Some(i) = stack.pop() {
        let m = e.need[i];
        reads.clear();
        let w = e.w(i);
        match e.op(i) {
            Op::Input { .. } | Op::Const { .. } | Op::Phase { .. } => {}
            Op::Add { terms } => {
                let h = 127 - m.leading_zeros();
                for t in terms {
                    if t.shift >= w || h < t.shift {
                        continue;
                    }
                    let s = t.src.index();
                    let k = h - t.shift;
                    reads.push((s, map_ext(mask(k + 1), e.w(s), e.signed(s))));
                }
            }
            Op::Mul { a, b } | Op::Gt { a, b } => {
                reads.push((a.index(), mask(e.w(a.index()))));
                reads.push((b.index(), mask(e.w(b.index()))));
            }
            Op::Sel { c, t, f } => {
                reads.push((c.index(), 1));
                for s in [t.index(), f.index()] {
                    reads.push((s, map_ext(m, e.w(s), e.signed(s))));
                }
            }
            Op::Cast {
                src,
                from_frac,
                fmt,
            } => {
                let s = src.index();
                let sw = e.w(s);
                let dsh = from_frac - fmt.frac();
                let wrapf = fmt.overflow == Overflow::Wrap;
                let r = if dsh <= 0 {
                    let sh = (-dsh) as u32;
                    if wrapf {
                        mask(fmt.bits.saturating_sub(sh).min(sw).max(1))
                    } else {
                        mask(sw)
                    }
                } else {
                    let dd = dsh as u32;
                    let lo = match fmt.rounding {
                        Rounding::Trn => dd,
                        Rounding::Rnd => dd - 1,
                        _ => 0,
                    }
                    .min(sw - 1);
                    let hi = if wrapf { (dd + fmt.bits).min(sw) } else { sw };
                    mask(hi.max(lo + 1)) & !mask(lo) | if hi <= lo { 1u128 << (sw - 1) } else { 0 }
                };
                reads.push((s, r));
            }
            Op::Clamp { src, .. } | Op::TableIndex { src, .. } | Op::RangeIndex { src, .. } => {
                reads.push((src.index(), mask(e.w(src.index()))));
            }
            Op::Mux { cases, default } => {
                for s in cases.iter().map(|c| c.1).chain(*default) {
                    let s = s.index();
                    reads.push((s, map_ext(m, e.w(s), e.signed(s))));
                }
            }
            Op::Rom { addr, .. } => reads.push((addr.index(), mask(e.w(addr.index())))),
            Op::Reg { src, .. } => {
                let s = src.index();
                reads.push((s, map_ext(m, e.w(s), e.signed(s))));
            }
        }
        for &(s, r) in &reads {
            if r & !e.need[s] != 0 {
                e.need[s] |= r;
                stack.push(s);
            }
        }
    }
}

/// Percent of the device.
pub fn utilization(r: &Resources, dev: &Device) -> Resources {
    let p = |v: u64, cap: u64| if cap == 0 { 0 } else { (v * 100).div_ceil(cap) };
    Resources {
        lut: p(r.lut, dev.lut),
        ff: p(r.ff, dev.ff),
        dsp: p(r.dsp, dev.dsp),
        bram18: p(r.bram18, dev.bram18()),
        lutram: p(r.lutram, dev.lutram),
    }
}

pub fn pct(v: u64, cap: u64) -> f64 {
    if cap == 0 {
        0.0
    } else {
        v as f64 * 100.0 / cap as f64
    }
}
