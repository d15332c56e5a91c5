//! Lowering rules that more than one reader of the IR needs: the builder, the estimator, the
//! Verilog emitter and the interpreter must agree on them, so each is written once, here.

use super::{Datapath, NodeId, Op, RomStyle};
use crate::quant::signed_width;

impl Datapath {
    /// Highest valid-pipe tap any node reads (enables, mux selects, phase counters).
    pub fn used_tap(&self) -> u32 {
        self.graph
            .node_weights()
            .flat_map(|n| n.op.taps())
            .max()
            .unwrap_or(0)
    }
    /// Largest tap the design can observe: the taps nodes read and the output's (the latency).
    /// The interpreter keeps this many taps.
    pub fn max_tap(&self) -> u32 {
        self.used_tap().max(self.latency)
    }
    /// Flip-flops of the top-level control the RTL builds (`hw::control`): the valid pipe's
    /// flip-flop runs and the window counters of unread stretches and of in_ready. (With short
    /// latencies this is the valid shift register `vp[1..=vp_len]`.)
    pub fn vp_len(&self) -> u32 {
        self.control().top_ffs()
    }
}

/// Whether a product of `wa`- and `wb`-bit operands, `w` bits wide, is left to LUTs (as Yosys
/// does with narrow products) rather than taking a DSP slice.
pub fn product_in_luts(wa: u32, wb: u32, w: u32) -> bool {
    wa.min(wb) < 2 || w < 9
}

/// Width of the signed comparisons of `Op::Clamp`: the source (`src_bits` bits, one more for an
/// unsigned source's zero sign bit), the bounds and the result (`w`) all fit.
pub fn clamp_cmp_width(src_bits: u32, lo: Option<i128>, hi: Option<i128>, w: u32) -> u32 {
    let bounds = [lo, hi]
        .iter()
        .filter_map(|v| v.map(|v| signed_width(v, v)))
        .max()
        .unwrap_or(1);
    (src_bits + 1).max(bounds).max(w)
}

/// Widths of `Op::TableIndex` over a signed source of `src_bits` bits: `(tw, cw)`, the width
/// of `t = trunc_toward_zero(x · 2^shift)` and of the comparisons against ±size/2 (one bit
/// more than t or the index needs). A right shift by at least the source's width leaves t = 0
/// (two bits).
pub fn table_index_widths(src_bits: u32, shift: i32, size: usize) -> (u32, u32) {
    let log2n = size.trailing_zeros();
    let tw = if shift >= 0 {
        src_bits + shift as u32
    } else {
        let d = (-shift) as u32;
        if d >= src_bits { 2 } else { src_bits - d + 1 }
    };
    (tw, tw.max(log2n + 2) + 1)
}

/// Width of the comparisons and the subtraction of `Op::RangeIndex` over a source of
/// `src_bits` bits: the source, the range's bounds and the address `hi − lo` fit, plus one.
pub fn range_index_width(src_bits: u32, lo: i128, hi: i128) -> u32 {
    (src_bits + 1)
        .max(signed_width(lo, hi))
        .max(signed_width(0, hi - lo))
        + 1
}

/// Enables and one-hot selects of more than this many taps (more than one LUT6 of ORs) are
/// registered a cycle early (`early_enable`, `select_taps`); a block ROM's enable from two taps
/// on.
pub const EARLY_ENABLE_TAPS: usize = 6;

/// An OR of the taps `t` of at least `min` taps, all from tap 1 on, is a flip-flop loaded with
/// the OR of the taps one cycle earlier: the taps it loads from (sorted), else None.
fn early(t: &[u32], min: usize) -> Option<Vec<u32>> {
    if t.len() < min || t.contains(&0) {
        return None;
    }
    let mut v: Vec<u32> = t.iter().map(|&x| x - 1).collect();
    v.sort_unstable();
    v.dedup();
    Some(v)
}

/// The taps an enable register loads from, when the enable of ROM or register `op` is one: an
/// enable of more than one tap (all from tap 1 on) is a flip-flop loaded with the OR of the taps
/// one cycle earlier. A block RAM's enable sets up late (566 ps, as its address), so any OR of
/// taps before it is a register; a register's or a LUT ROM's enable is one when the OR of its
/// taps takes more than one LUT level (an OR of 170 taps through LUT6/MUXF7/MUXF8 levels into a
/// read port's register was a 4.61 ns path). None: the enable is the OR of its taps itself.
pub fn early_enable(op: &Op) -> Option<Vec<u32>> {
    match op {
        Op::Rom {
            en: Some(t),
            style: RomStyle::Block,
            ..
        } => early(t, 2),
        Op::Rom { en: Some(t), .. } | Op::Reg { en: Some(t), .. } => {
            early(t, EARLY_ENABLE_TAPS + 1)
        }
        _ => None,
    }
}

/// The taps whose OR the enable of ROM or register `op` reads, and whether that OR loads an
/// enable register (`early_enable`: the taps a cycle early); None without an enable.
pub fn enable_taps(op: &Op) -> Option<(Vec<u32>, bool)> {
    match op {
        Op::Rom { en: Some(t), .. } | Op::Reg { en: Some(t), .. } => Some(match early_enable(op) {
            Some(e) => (e, true),
            None => (t.clone(), false),
        }),
        _ => None,
    }
}

/// The taps whose OR a one-hot mux's select of the taps `t` reads (a case's, or all of them for
/// the default), and whether it is a register loaded a cycle early, as an enable of more than
/// `EARLY_ENABLE_TAPS` taps is (an OR of 192 taps through three LUT6/MUXF7/MUXF8 levels
/// selected a DSP's operand in a 6.28 ns path).
pub fn select_taps(t: &[u32]) -> (Vec<u32>, bool) {
    match early(t, EARLY_ENABLE_TAPS + 1) {
        Some(e) => (e, true),
        None => (t.to_vec(), false),
    }
}

/// Whether register `reg` is cleared by the reset: a register whose value goes on into logic
/// is. A run of plain registers (a delay, or the low bits a pipelined adder tree passes through)
/// becomes a shift-register LUT in synthesis, whose clock to out (1.47 ns, SRL16E) the logic
/// after it cannot afford; a reset keeps the run's last stage a flip-flop (FDRE, 0.30 ns). Its
/// value is never read before the vector that loads it, so nothing else changes.
pub fn reg_cleared(dp: &Datapath, reg: NodeId) -> bool {
    dp.graph
        .neighbors_directed(reg, petgraph::Direction::Outgoing)
        .any(|s| !matches!(dp.graph[s].op, Op::Reg { .. }))
}

/// A relu folded into the register after it: register `reg` loads `clamp(x, 0, ∞)` of a signed
/// `x`, through casts that neither shift nor lose a value the clamp passes. The register is then
/// cleared when x is negative (the flip-flop's synchronous reset, with the reset and the
/// enable: one LUT) and otherwise loads x's own bits, where the clamp before an enabled register
/// is a LUT a bit (Yosys 0.23 on a 16-bit relu into an enabled register: 19 LUTs, folded 1).
/// Returns x and the nodes from the register's source down to the clamp.
pub fn relu_fold(dp: &Datapath, reg: NodeId) -> Option<(NodeId, Vec<NodeId>)> {
    let g = &dp.graph;
    let Op::Reg { src, .. } = &g[reg].op else {
        return None;
    };
    let mut chain = Vec::new();
    let mut n = *src;
    loop {
        chain.push(n);
        match &g[n].op {
            Op::Cast {
                src,
                from_frac,
                fmt,
            } if *from_frac == fmt.frac() && chain.len() < 8 => n = *src,
            Op::Clamp {
                src: x,
                lo: Some(0),
                hi: None,
            } => {
                let xn = &g[*x];
                if !xn.signed || xn.width < 2 || matches!(xn.op, Op::Const { .. }) {
                    return None;
                }
                // every value of x from 0 on: k bits
                let k = xn.width - 1;
                let holds = |signed: bool, w: u32| if signed { w > k } else { w >= k };
                let casts_hold = chain.iter().all(|&c| {
                    let node = &g[c];
                    holds(node.signed, node.width)
                        && match &node.op {
                            Op::Cast { fmt, .. } => holds(fmt.signed, fmt.bits),
                            _ => true,
                        }
                });
                return (casts_hold && holds(g[reg].signed, g[reg].width)).then_some((*x, chain));
            }
            _ => return None,
        }
    }
}

/// Read ports of one block RAM.
pub const BRAM_READ_PORTS: usize = 2;

/// The block-RAM group (`Op::Rom::group`) of read port `port` of a ROM whose ports take the
/// groups from `base` on: ports 2g and 2g + 1 share one block RAM.
pub fn bram_group(base: u32, port: usize) -> u32 {
    base + (port / BRAM_READ_PORTS) as u32
}

/// Block-RAM groups taken by a ROM with `ports` read ports.
pub fn bram_groups(ports: usize) -> u32 {
    ports.div_ceil(BRAM_READ_PORTS) as u32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wide_ors_of_taps_are_registered_a_cycle_early() {
        use crate::hw::NodeId;
        let rom = |en: Vec<u32>, style| Op::Rom {
            addr: NodeId::new(0),
            data: vec![1, 2],
            en: Some(en),
            style,
            group: None,
        };
        let reg = |en: Vec<u32>| Op::Reg {
            src: NodeId::new(0),
            en: Some(en),
        };
        // a block RAM's enable from two taps on, a register's from seven
        assert_eq!(
            early_enable(&rom(vec![5, 9], RomStyle::Block)),
            Some(vec![4, 8])
        );
        assert_eq!(early_enable(&rom(vec![5], RomStyle::Block)), None);
        assert_eq!(early_enable(&rom(vec![5, 9], RomStyle::Distributed)), None);
        assert_eq!(early_enable(&reg((1..=6).collect())), None);
        assert_eq!(
            early_enable(&reg((1..=7).collect())),
            Some((0..=6).collect())
        );
        // tap 0 (the accept) has no tap before it
        assert_eq!(early_enable(&rom(vec![0, 3], RomStyle::Block)), None);
        assert_eq!(
            enable_taps(&reg(vec![2, 3])),
            Some((vec![2, 3], false)),
            "a narrow enable stays the OR of its own taps"
        );
        assert_eq!(
            enable_taps(&Op::Reg {
                src: NodeId::new(0),
                en: None
            }),
            None
        );
        // a default's select gathers the cases' taps unordered: the register's are sorted
        let (t, early) = select_taps(&[30, 10, 11, 12, 40, 41, 13]);
        assert!(early);
        assert_eq!(t, vec![9, 10, 11, 12, 29, 39, 40]);
        assert_eq!(select_taps(&[4, 5]), (vec![4, 5], false));
    }

    #[test]
    fn bram_ports_pair_up() {
        let groups: Vec<u32> = (0..5).map(|p| bram_group(3, p)).collect();
        assert_eq!(groups, vec![3, 3, 4, 4, 5]);
        assert_eq!(bram_groups(5), 3);
        assert_eq!(bram_groups(4), 2);
        assert_eq!(bram_groups(1), 1);
    }

    #[test]
    fn comparison_widths_hold_their_operands() {
        // an 8-bit source against 0: the source plus a sign bit
        assert_eq!(clamp_cmp_width(8, Some(0), None, 8), 9);
        // a bound wider than the source decides
        assert_eq!(clamp_cmp_width(4, Some(-1000), Some(1000), 4), 11);
        // a 10-bit source read for a 1024-entry table, no shift: t 10 bits, index 12 + 1
        assert_eq!(table_index_widths(10, 0, 1024), (10, 13));
        // a right shift past the source: t is zero
        assert_eq!(table_index_widths(6, -6, 16).0, 2);
        assert_eq!(table_index_widths(6, -2, 16), (5, 7));
        assert_eq!(range_index_width(8, -100, 100), 10);
    }
}

/// The runs of consecutive numbers in a tap set, `(first, last)` in ascending order (the set
/// sorted and without repeats). The dump and the Verilog writer both print tap sets by runs.
pub fn tap_runs(taps: &[u32]) -> Vec<(u32, u32)> {
    let mut v = taps.to_vec();
    v.sort_unstable();
    v.dedup();
    let mut runs: Vec<(u32, u32)> = Vec::new();
    for t in v {
        match runs.last_mut() {
            Some(r) if r.1 + 1 == t => r.1 = t,
            _ => runs.push((t, t)),
        }
    }
    runs
}

#[cfg(test)]
mod tap_run_tests {
    use super::tap_runs;

    #[test]
    fn runs_of_consecutive_taps() {
        assert_eq!(
            tap_runs(&[5, 1, 2, 3, 9, 10, 2]),
            vec![(1, 3), (5, 5), (9, 10)]
        );
        assert!(tap_runs(&[]).is_empty());
        assert_eq!(tap_runs(&[0]), vec![(0, 0)]);
    }
}

/// Width of the signed comparison of `Op::Gt`: both operands sign- or zero-extended (one bit
/// more for an unsigned one) to one width.
pub fn gt_width(a: &super::Node, b: &super::Node) -> u32 {
    let w = |n: &super::Node| n.width + u32::from(!n.signed);
    w(a).max(w(b)).max(1)
}
