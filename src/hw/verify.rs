//! Structural checks of a `Datapath` against the IR's rules (see the timing model in `hw`):
//! what the estimator, the emitter and the interpreter take for granted.
//!
//! - every source and output node exists, and the graph's edges are exactly the ops' sources;
//! - widths are 1..=128 bits, constants fit their node's width, ROMs have words;
//! - timing: a combinational node is valid no earlier than its sources; a mux case's source is
//!   valid by the case's first tap; a register or ROM is valid one cycle after its source
//!   (free-running) or after its first enable tap, which its source has reached; constants are
//!   valid at every cycle; the outputs are valid by the latency;
//! - a mux selects at most one case per tap, a phase counter has phases;
//! - the combinational graph (registers and ROMs cut it) has no cycle.
//!
//! It runs at the end of every `build` (about 2% of a compile: the scheduler builds hundreds of
//! candidate datapaths), so it stays linear and allocates little.

use super::{Datapath, NodeId, Op};
use std::fmt;

/// What is wrong with a datapath, at which node.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct VerifyError {
    /// The node (None: the datapath as a whole).
    pub node: Option<usize>,
    pub what: String,
}

impl fmt::Display for VerifyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.node {
            Some(n) => write!(f, "datapath node {n}: {}", self.what),
            None => write!(f, "datapath: {}", self.what),
        }
    }
}

impl std::error::Error for VerifyError {}

fn err<T>(node: Option<usize>, what: String) -> Result<T, VerifyError> {
    Err(VerifyError { node, what })
}

/// Whether `v` is a code of a `w`-bit node of that signedness.
fn fits(v: i128, w: u32, signed: bool) -> bool {
    if w >= 128 {
        return signed || v >= 0;
    }
    if signed {
        let h = 1i128 << (w - 1);
        (-h..h).contains(&v)
    } else {
        v >= 0 && v >> w == 0
    }
}

/// A mixing of a node index, summed (wrapping) over a node's sources and over its incoming
/// edges: the sums agree when the two are the same multiset (and almost never otherwise),
/// without sorting either.
fn mix(s: NodeId) -> u64 {
    (s.index() as u64 + 1)
        .wrapping_mul(0x9e37_79b9_7f4a_7c15)
        .rotate_left(29)
}

/// Checks `dp` (see the module documentation). Linear in the nodes and edges.
pub fn verify(dp: &Datapath) -> Result<(), VerifyError> {
    let g = &dp.graph;
    let n = g.node_count();
    let exists = |s: NodeId| s.index() < n;
    // (count, mixed sum) of every node's incoming edges
    let mut into = vec![(0u32, 0u64); n];
    for e in g.raw_edges() {
        let t = &mut into[e.target().index()];
        t.0 += 1;
        t.1 = t.1.wrapping_add(mix(e.source()));
    }
    // a combinational edge against the order the nodes were added in (the builder adds sources
    // first, and closes loops only through registers): then the full cycle search runs
    let mut backward = false;
    let mut taps: Vec<u32> = Vec::new();
    for id in g.node_indices() {
        let i = Some(id.index());
        let node = &g[id];
        if !(1..=128).contains(&node.width) {
            return err(i, format!("width {} outside 1..=128", node.width));
        }
        let (mut count, mut sum, mut missing) = (0u32, 0u64, None);
        let comb = !node.op.is_sequential();
        node.op.for_each_source(|s| {
            count += 1;
            sum = sum.wrapping_add(mix(s));
            if !exists(s) {
                missing = Some(s);
            } else if comb && s >= id && !g[s].op.is_sequential() {
                backward = true;
            }
        });
        if let Some(s) = missing {
            return err(i, format!("source {} does not exist", s.index()));
        }
        // the edges into the node are its sources (the interpreter and dump follow the ops,
        // petgraph algorithms the edges)
        if into[id.index()] != (count, sum) {
            return err(i, "the graph's edges are not the op's sources".into());
        }
        // a source's cycle, constants valid at any
        let at = |s: NodeId| match g[s].op {
            Op::Const { .. } => None,
            _ => Some(g[s].cycle),
        };
        match &node.op {
            Op::Const { value } => {
                if !fits(*value, node.width, node.signed) {
                    return err(
                        i,
                        format!("constant {value} does not fit {} bits", node.width),
                    );
                }
            }
            Op::Input { elem } => {
                if *elem >= dp.n_in {
                    return err(i, format!("input {elem} of {}", dp.n_in));
                }
            }
            Op::Phase { n: np, .. } => {
                if *np == 0 {
                    return err(i, "a phase counter without phases".into());
                }
            }
            Op::Mux { cases, .. } => {
                taps.clear();
                for (ts, s) in cases {
                    let Some(&first) = ts.iter().min() else {
                        return err(i, "a mux case without taps".into());
                    };
                    if let Some(c) = at(*s).filter(|&c| c > first) {
                        return err(
                            i,
                            format!(
                                "case source {} valid at cycle {c}, selected at tap {first}",
                                s.index()
                            ),
                        );
                    }
                    taps.extend(ts);
                }
                taps.sort_unstable();
                if let Some(w) = taps.windows(2).find(|w| w[0] == w[1]) {
                    return err(i, format!("tap {} selects two cases", w[0]));
                }
            }
            Op::Reg { src, en } | Op::Rom { addr: src, en, .. } => {
                if matches!(&node.op, Op::Rom { data, .. } if data.is_empty()) {
                    return err(i, "an empty ROM".into());
                }
                let load = match en {
                    None => at(*src),
                    Some(t) => match t.iter().min() {
                        Some(&m) => {
                            if let Some(c) = at(*src).filter(|&c| c > m) {
                                return err(
                                    i,
                                    format!("source valid at cycle {c}, loaded at tap {m}"),
                                );
                            }
                            Some(m)
                        }
                        None => return err(i, "an enable without taps".into()),
                    },
                };
                if let Some(l) = load.filter(|&l| node.cycle != l + 1) {
                    return err(
                        i,
                        format!("register valid at cycle {}, loaded at {l}", node.cycle),
                    );
                }
            }
            // a select whose false side is a register built after it closes a feedback loop
            // (a DSP's accumulator): it reads the register's value of the cycle before, as a
            // mux's default does
            Op::Sel { c, t, f } if *f > id && g[*f].op.is_sequential() => {
                for s in [*c, *t] {
                    if let Some(c) = at(s).filter(|&c| c > node.cycle) {
                        return err(
                            i,
                            format!(
                                "valid at cycle {}, before its source {} (cycle {c})",
                                node.cycle,
                                s.index()
                            ),
                        );
                    }
                }
            }
            Op::Add { .. }
            | Op::Mul { .. }
            | Op::Gt { .. }
            | Op::Sel { .. }
            | Op::Cast { .. }
            | Op::Clamp { .. }
            | Op::TableIndex { .. }
            | Op::RangeIndex { .. } => {
                let mut late = None;
                node.op.for_each_source(|s| {
                    if let Some(c) = at(s).filter(|&c| c > node.cycle) {
                        late.get_or_insert((s, c));
                    }
                });
                if let Some((s, c)) = late {
                    return err(
                        i,
                        format!(
                            "valid at cycle {}, before its source {} (cycle {c})",
                            node.cycle,
                            s.index()
                        ),
                    );
                }
            }
        }
    }
    if dp.outputs.len() != dp.n_out {
        return err(
            None,
            format!("{} outputs for {} elements", dp.outputs.len(), dp.n_out),
        );
    }
    for &o in &dp.outputs {
        if !exists(o) {
            return err(None, format!("output node {} does not exist", o.index()));
        }
        if g[o].cycle > dp.latency && !matches!(g[o].op, Op::Const { .. }) {
            return err(
                Some(o.index()),
                format!(
                    "output valid at cycle {}, after the latency {}",
                    g[o].cycle, dp.latency
                ),
            );
        }
    }
    if dp.layer_outputs.len() != dp.layers.len() || dp.layer_live.len() != dp.layers.len() {
        return err(None, "layer outputs do not match the layers".into());
    }
    for (k, (outs, live)) in dp.layer_outputs.iter().zip(&dp.layer_live).enumerate() {
        if outs.len() != live.len() {
            return err(
                None,
                format!("layer {k}: outputs and liveness differ in length"),
            );
        }
        if let Some(o) = outs.iter().find(|o| !exists(**o)) {
            return err(
                None,
                format!("layer {k}: output node {} does not exist", o.index()),
            );
        }
    }
    if backward { comb_acyclic(dp) } else { Ok(()) }
}

/// Kahn's algorithm over the combinational edges.
fn comb_acyclic(dp: &Datapath) -> Result<(), VerifyError> {
    let g = &dp.graph;
    let n = g.node_count();
    let mut indeg = vec![0u32; n];
    let comb_edge = |s: NodeId, u: NodeId| !g[s].op.is_sequential() && !g[u].op.is_sequential();
    for e in g.raw_edges() {
        if comb_edge(e.source(), e.target()) {
            indeg[e.target().index()] += 1;
        }
    }
    let mut ready: Vec<NodeId> = g.node_indices().filter(|i| indeg[i.index()] == 0).collect();
    let mut seen = 0usize;
    while let Some(i) = ready.pop() {
        seen += 1;
        for u in g.neighbors_directed(i, petgraph::Direction::Outgoing) {
            if comb_edge(i, u) {
                indeg[u.index()] -= 1;
                if indeg[u.index()] == 0 {
                    ready.push(u);
                }
            }
        }
    }
    if seen < n {
        let on = (0..n).find(|&i| indeg[i] > 0);
        return err(on, "on a combinational cycle".into());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hw::{Node, Term};
    use crate::quant::Format;
    use petgraph::graph::DiGraph;

    fn node(op: Op, width: u32, cycle: u32) -> Node {
        Node {
            op,
            width,
            signed: true,
            layer: None,
            cycle,
            label: "t".into(),
        }
    }

    fn add(g: &mut DiGraph<Node, ()>, nd: Node) -> NodeId {
        let srcs = nd.op.sources();
        let id = g.add_node(nd);
        for s in srcs {
            g.add_edge(s, id, ());
        }
        id
    }

    /// in0 → reg (tap 0, cycle 1) → x + x (cycle 1) → output reg (tap 1, cycle 2)
    fn small() -> (Datapath, [NodeId; 4]) {
        let mut g = DiGraph::new();
        let i = add(&mut g, node(Op::Input { elem: 0 }, 8, 0));
        let r = add(
            &mut g,
            node(
                Op::Reg {
                    src: i,
                    en: Some(vec![0]),
                },
                8,
                1,
            ),
        );
        let t = |src, shift| Term {
            src,
            shift,
            neg: false,
        };
        let a = add(
            &mut g,
            node(
                Op::Add {
                    terms: vec![t(r, 0), t(r, 1)],
                },
                10,
                1,
            ),
        );
        let y = add(
            &mut g,
            node(
                Op::Reg {
                    src: a,
                    en: Some(vec![1]),
                },
                10,
                2,
            ),
        );
        let fmt = Format::parse("fixed<8,4>").unwrap();
        let dp = Datapath {
            name: "t".into(),
            graph: g,
            in_fmt: fmt,
            out_fmt: fmt,
            n_in: 1,
            n_out: 1,
            outputs: vec![y],
            layer_outputs: vec![],
            layer_live: vec![],
            latency: 2,
            ii: 1,
            layers: vec![],
            clock_mhz: 100.0,
            input_facts: vec![],
            in_elems: vec![],
            out_elems: vec![],
        };
        (dp, [i, r, a, y])
    }

    #[test]
    fn accepts_a_consistent_datapath() {
        assert_eq!(verify(&small().0), Ok(()));
    }

    #[test]
    fn rejects_a_wrong_width() {
        let (mut dp, [_, _, a, _]) = small();
        dp.graph[a].width = 0;
        assert_eq!(verify(&dp).unwrap_err().node, Some(a.index()));
        dp.graph[a].width = 129;
        assert!(verify(&dp).unwrap_err().what.contains("width 129"));
    }

    #[test]
    fn rejects_a_constant_wider_than_its_node() {
        let (mut dp, _) = small();
        let c = add(&mut dp.graph, node(Op::Const { value: 8 }, 4, 0));
        assert_eq!(verify(&dp).unwrap_err().node, Some(c.index()));
    }

    #[test]
    fn rejects_a_dangling_source() {
        let (mut dp, [_, r, a, _]) = small();
        if let Op::Add { terms } = &mut dp.graph[a].op {
            terms[1].src = NodeId::new(99);
        }
        let e = verify(&dp).unwrap_err();
        assert_eq!(e.node, Some(a.index()));
        assert!(e.what.contains("99"), "{e}");
        // a missing output
        let (mut dp, _) = small();
        dp.outputs = vec![NodeId::new(42)];
        assert!(verify(&dp).unwrap_err().what.contains("42"));
        // an op source without its edge
        let (mut dp, _) = small();
        while let Some(e) = dp.graph.find_edge(r, a) {
            dp.graph.remove_edge(e);
        }
        assert!(verify(&dp).unwrap_err().what.contains("edges"));
    }

    #[test]
    fn rejects_cycle_violations() {
        // an adder valid before its source
        let (mut dp, [_, _, a, _]) = small();
        dp.graph[a].cycle = 0;
        assert!(verify(&dp).unwrap_err().what.contains("before its source"));
        // a register valid two cycles after its load
        let (mut dp, [_, r, _, _]) = small();
        dp.graph[r].cycle = 2;
        assert_eq!(verify(&dp).unwrap_err().node, Some(r.index()));
        // a register loaded before its source is valid
        let (mut dp, [_, _, _, y]) = small();
        if let Op::Reg { en, .. } = &mut dp.graph[y].op {
            *en = Some(vec![0]);
        }
        dp.graph[y].cycle = 1;
        assert!(verify(&dp).unwrap_err().what.contains("loaded at tap 0"));
        // the output after the latency
        let (mut dp, _) = small();
        dp.latency = 1;
        assert!(verify(&dp).unwrap_err().what.contains("after the latency"));
    }

    #[test]
    fn rejects_a_mux_selecting_two_cases_at_one_tap() {
        let (mut dp, [_, r, a, _]) = small();
        let m = add(
            &mut dp.graph,
            node(
                Op::Mux {
                    cases: vec![(vec![1, 2], r), (vec![2], a)],
                    default: None,
                },
                10,
                1,
            ),
        );
        let e = verify(&dp).unwrap_err();
        assert_eq!(e.node, Some(m.index()));
        assert!(e.what.contains("tap 2"), "{e}");
    }

    #[test]
    fn rejects_a_combinational_cycle() {
        let (mut dp, [_, r, a, _]) = small();
        // a second adder reading the first, and the first reading it back
        let b = add(
            &mut dp.graph,
            node(
                Op::Add {
                    terms: vec![Term {
                        src: a,
                        shift: 0,
                        neg: false,
                    }],
                },
                10,
                1,
            ),
        );
        if let Op::Add { terms } = &mut dp.graph[a].op {
            terms[0].src = b;
        }
        let e = dp.graph.find_edge(r, a).unwrap();
        dp.graph.remove_edge(e);
        dp.graph.add_edge(b, a, ());
        assert!(
            verify(&dp)
                .unwrap_err()
                .what
                .contains("combinational cycle")
        );
    }

    #[test]
    fn accepts_feedback_through_a_register() {
        // an accumulator: y ← (tap 1 ? r : y) + r, the loop closed by the mux default
        let (mut dp, [_, r, a, y]) = small();
        let m = add(
            &mut dp.graph,
            node(
                Op::Mux {
                    cases: vec![(vec![1], r)],
                    default: Some(y),
                },
                10,
                1,
            ),
        );
        if let Op::Add { terms } = &mut dp.graph[a].op {
            terms[0].src = m;
        }
        let e = dp.graph.find_edge(r, a).unwrap();
        dp.graph.remove_edge(e);
        dp.graph.add_edge(m, a, ());
        assert_eq!(verify(&dp), Ok(()));
    }
}
