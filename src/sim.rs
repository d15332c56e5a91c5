//! The cycle-accurate interpreter: steps a `Datapath` one clock at a time — registers, ROM
//! reads, the muxes of time-shared units, the valid pipe, in_ready/II and reset — and so predicts
//! every output bit and the cycle at which out_valid rises.

use crate::hw::{Datapath, NodeId, Op};
use crate::quant::{cast, table_index, wrap_bits};

/// What drives the module in one cycle.
#[derive(Clone, Debug, Default)]
pub struct Drive {
    pub rst: bool,
    pub in_valid: bool,
    pub in_data: Vec<i128>,
}

/// What the module shows in one cycle (before the clock edge).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Observe {
    pub in_ready: bool,
    pub out_valid: bool,
    pub out_data: Vec<i128>,
}

pub struct Sim<'a> {
    dp: &'a Datapath,
    order: Vec<NodeId>,
    seq: Vec<NodeId>,
    val: Vec<i128>,
    /// vp[k] for k = 1..=max_tap (index 0 unused: tap 0 is the accept of this cycle)
    vp: Vec<bool>,
    pub cycle: u64,
    /// event-driven evaluation: a combinational node is recomputed only when something it reads
    /// changed (its value is then the same as a full evaluation would give)
    dirty: Vec<bool>,
    /// combinational readers of each node
    users: Vec<Vec<u32>>,
    /// combinational nodes that read tap k (muxes, phase encoders)
    tap_users: Vec<Vec<u32>>,
    prev_taps: Vec<bool>,
    prev_in: Vec<i128>,
    inputs: Vec<u32>,
}

impl<'a> Sim<'a> {
    pub fn new(dp: &'a Datapath) -> Sim<'a> {
        let order: Vec<NodeId> = dp
            .comb_order()
            .into_iter()
            .filter(|&n| !dp.graph[n].op.is_sequential())
            .collect();
        let seq: Vec<NodeId> = dp
            .graph
            .node_indices()
            .filter(|&n| dp.graph[n].op.is_sequential())
            .collect();
        let taps = dp.max_tap() as usize;
        let n = dp.graph.node_count();
        let mut users = vec![Vec::new(); n];
        let mut tap_users = vec![Vec::new(); taps + 1];
        for id in dp.graph.node_indices() {
            let op = &dp.graph[id].op;
            if op.is_sequential() {
                continue;
            }
            for s in op.sources() {
                users[s.index()].push(id.index() as u32);
            }
            for t in op.taps() {
                tap_users[t as usize].push(id.index() as u32);
            }
        }
        Sim {
            dp,
            order,
            seq,
            val: vec![0; n],
            vp: vec![false; taps + 1],
            cycle: 0,
            dirty: vec![true; n],
            users,
            tap_users,
            prev_taps: vec![false; taps + 1],
            prev_in: Vec::new(),
            inputs: dp
                .graph
                .node_indices()
                .filter(|&i| matches!(dp.graph[i].op, Op::Input { .. }))
                .map(|i| i.index() as u32)
                .collect(),
        }
    }

    fn tap(&self, t: u32, accept: bool) -> bool {
        if t == 0 { accept } else { self.vp[t as usize] }
    }

    fn any(&self, taps: &[u32], accept: bool) -> bool {
        taps.iter().any(|&t| self.tap(t, accept))
    }

    pub fn in_ready(&self) -> bool {
        (1..self.dp.ii).all(|k| !self.vp[k as usize])
    }

    /// Current value of a node (registers: their state; combinational nodes: as of the last step).
    pub fn value(&self, n: NodeId) -> i128 {
        self.val[n.index()]
    }

    /// One clock cycle: evaluate the combinational logic under `d`, report what the ports show,
    /// then apply the clock edge.
    pub fn step(&mut self, d: &Drive) -> Observe {
        let in_ready = self.in_ready() && !d.rst;
        let accept = d.in_valid && in_ready && !d.rst;
        let dp = self.dp;
        // what changed since the last cycle: the inputs and the taps
        if d.in_data != self.prev_in {
            for &i in &self.inputs {
                self.dirty[i as usize] = true;
            }
            self.prev_in.clone_from(&d.in_data);
        }
        for t in 0..self.prev_taps.len() {
            let now = self.tap(t as u32, accept);
            if now != self.prev_taps[t] {
                self.prev_taps[t] = now;
                for &u in &self.tap_users[t] {
                    self.dirty[u as usize] = true;
                }
            }
        }
        for i in 0..self.order.len() {
            let n = self.order[i];
            if !std::mem::replace(&mut self.dirty[n.index()], false) {
                continue;
            }
            let node = &dp.graph[n];
            let v = match &node.op {
                Op::Input { elem } => d.in_data.get(*elem).copied().unwrap_or(0),
                Op::Const { value } => *value,
                Op::Add { terms } => {
                    let mut s: i128 = 0;
                    for t in terms {
                        let x = self.val[t.src.index()].wrapping_shl(t.shift);
                        s = if t.neg {
                            s.wrapping_sub(x)
                        } else {
                            s.wrapping_add(x)
                        };
                    }
                    wrap_bits(s, node.width, node.signed)
                }
                Op::Mul { a, b } => wrap_bits(
                    self.val[a.index()].wrapping_mul(self.val[b.index()]),
                    node.width,
                    node.signed,
                ),
                Op::Cast {
                    src,
                    from_frac,
                    fmt,
                } => cast(self.val[src.index()], *from_frac, fmt),
                Op::Clamp { src, lo, hi } => {
                    let mut v = self.val[src.index()];
                    if let Some(l) = lo {
                        v = v.max(*l);
                    }
                    if let Some(h) = hi {
                        v = v.min(*h);
                    }
                    v
                }
                Op::TableIndex { src, shift, size } => {
                    table_index(self.val[src.index()], *shift, *size) as i128
                }
                Op::RangeIndex { src, lo, hi } => self.val[src.index()].clamp(*lo, *hi) - lo,
                Op::Phase { base, n } => {
                    (0..*n).find(|p| self.tap(base + p, accept)).unwrap_or(0) as i128
                }
                Op::Mux { cases, default } => {
                    let hit = cases.iter().find(|c| self.any(&c.0, accept));
                    match (hit, default) {
                        (Some(c), _) => self.val[c.1.index()],
                        (None, Some(dflt)) => self.val[dflt.index()],
                        (None, None) => 0,
                    }
                }
                Op::Rom { .. } | Op::Reg { .. } => unreachable!(),
            };
            if self.val[n.index()] != v {
                self.val[n.index()] = v;
                for &u in &self.users[n.index()] {
                    self.dirty[u as usize] = true;
                }
            }
        }
        let out_valid = self.vp[dp.latency as usize];
        let obs = Observe {
            in_ready,
            out_valid,
            out_data: dp.outputs.iter().map(|&o| self.val[o.index()]).collect(),
        };
        // clock edge
        let mut next: Vec<(usize, i128)> = Vec::with_capacity(self.seq.len());
        for &n in &self.seq {
            match &dp.graph[n].op {
                Op::Reg { src, en } => {
                    if en.as_ref().map(|t| self.any(t, accept)).unwrap_or(true) {
                        next.push((n.index(), self.val[src.index()]));
                    }
                }
                Op::Rom { addr, data, en, .. } => {
                    if en.as_ref().map(|t| self.any(t, accept)).unwrap_or(true) {
                        let a = self.val[addr.index()];
                        let v = usize::try_from(a)
                            .ok()
                            .and_then(|a| data.get(a))
                            .copied()
                            .unwrap_or(0);
                        next.push((n.index(), v));
                    }
                }
                _ => unreachable!(),
            }
        }
        for (i, v) in next {
            if self.val[i] != v {
                self.val[i] = v;
                for &u in &self.users[i] {
                    self.dirty[u as usize] = true;
                }
            }
        }
        if d.rst {
            self.vp.iter_mut().for_each(|b| *b = false);
        } else {
            for k in (2..self.vp.len()).rev() {
                self.vp[k] = self.vp[k - 1];
            }
            if self.vp.len() > 1 {
                self.vp[1] = accept;
            }
        }
        self.cycle += 1;
        obs
    }
}

/// An input stream event: a vector offered at a cycle (held until accepted), or a reset.
#[derive(Clone, Debug)]
pub enum Event {
    /// Offer this vector after `gap` idle cycles; it stays offered until in_ready takes it.
    Vector { gap: u32, data: Vec<i128> },
    /// Assert reset for one cycle after `gap` idle cycles.
    Reset { gap: u32 },
}

/// One result as the module produced it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Output {
    pub cycle: u64,
    pub data: Vec<i128>,
}

/// Runs a stream; returns (accept cycle of each vector that was taken, outputs in order).
/// Vectors taken before a reset whose results had not appeared are dropped, as the hardware does.
pub fn run_stream(
    dp: &Datapath,
    events: &[Event],
    mut on_accept: impl FnMut(usize, u64),
) -> Vec<Output> {
    let mut sim = Sim::new(dp);
    // one reset cycle first, as a testbench does
    sim.step(&Drive {
        rst: true,
        ..Default::default()
    });
    let mut outs = Vec::new();
    let idle = Drive {
        rst: false,
        in_valid: false,
        in_data: vec![0; dp.n_in],
    };
    let mut vec_index = 0usize;
    let record = |o: Observe, cyc: u64, outs: &mut Vec<Output>| {
        if o.out_valid {
            outs.push(Output {
                cycle: cyc,
                data: o.out_data,
            });
        }
    };
    for ev in events {
        match ev {
            Event::Vector { gap, data } => {
                for _ in 0..*gap {
                    let c = sim.cycle;
                    let o = sim.step(&idle);
                    record(o, c, &mut outs);
                }
                let d = Drive {
                    rst: false,
                    in_valid: true,
                    in_data: data.clone(),
                };
                loop {
                    let c = sim.cycle;
                    let ready = sim.in_ready();
                    let o = sim.step(&d);
                    record(o, c, &mut outs);
                    if ready {
                        on_accept(vec_index, c);
                        break;
                    }
                }
                vec_index += 1;
            }
            Event::Reset { gap } => {
                for _ in 0..*gap {
                    let c = sim.cycle;
                    let o = sim.step(&idle);
                    record(o, c, &mut outs);
                }
                let c = sim.cycle;
                let o = sim.step(&Drive {
                    rst: true,
                    ..idle.clone()
                });
                record(o, c, &mut outs);
            }
        }
    }
    for _ in 0..dp.latency + 2 {
        let c = sim.cycle;
        let o = sim.step(&idle);
        record(o, c, &mut outs);
    }
    outs
}

/// Streams `xs` back to back (in_valid held high) after one reset cycle; returns the outputs and,
/// when asked, a VCD of the ports and every layer's output registers.
pub fn run_traced(dp: &Datapath, xs: &[Vec<i128>], vcd: bool) -> (Vec<Output>, Option<String>) {
    let mut sim = Sim::new(dp);
    let mut outs = Vec::new();
    let mut trace = vcd.then(|| Vcd::new(dp));
    let mut k = 0usize;
    let total_cycles = 1 + xs.len() as u64 * dp.ii as u64 + dp.latency as u64 + 2;
    for c in 0..total_cycles {
        let d = if c == 0 {
            Drive {
                rst: true,
                in_valid: false,
                in_data: vec![0; dp.n_in],
            }
        } else if k < xs.len() {
            Drive {
                rst: false,
                in_valid: true,
                in_data: xs[k].clone(),
            }
        } else {
            Drive {
                rst: false,
                in_valid: false,
                in_data: vec![0; dp.n_in],
            }
        };
        let o = sim.step(&d);
        if let Some(t) = trace.as_mut() {
            t.sample(&sim, &d, &o, c);
        }
        if d.in_valid && o.in_ready {
            k += 1;
        }
        if o.out_valid {
            outs.push(Output {
                cycle: c,
                data: o.out_data,
            });
        }
    }
    (outs, trace.map(|t| t.text))
}

struct Vcd {
    text: String,
    /// (identifier, width, node) for the layer registers
    regs: Vec<(String, u32, NodeId)>,
    n_out: usize,
    w_out: u32,
}

fn vcd_id(k: usize) -> String {
    let mut k = k;
    let mut s = String::new();
    loop {
        s.push((b'!' + (k % 90) as u8) as char);
        k /= 90;
        if k == 0 {
            break;
        }
    }
    s
}

fn bin(v: i128, w: u32) -> String {
    (0..w)
        .rev()
        .map(|b| if (v >> b) & 1 == 1 { '1' } else { '0' })
        .collect()
}

impl Vcd {
    fn new(dp: &Datapath) -> Vcd {
        let mut text = String::from("$timescale 1ns $end\n");
        text.push_str(&format!("$scope module {} $end\n", dp.name));
        for (i, (n, w)) in [
            ("rst", 1),
            ("in_valid", 1),
            ("in_ready", 1),
            ("out_valid", 1),
        ]
        .iter()
        .enumerate()
        {
            text.push_str(&format!("$var wire {w} {} {n} $end\n", vcd_id(i)));
        }
        let mut next = 4;
        for e in 0..dp.n_out {
            text.push_str(&format!(
                "$var wire {} {} out_data_{e} $end\n",
                dp.out_fmt.bits,
                vcd_id(next)
            ));
            next += 1;
        }
        let mut regs = Vec::new();
        for (k, layer) in dp.layer_outputs.iter().enumerate() {
            for (e, &n) in layer.iter().enumerate() {
                if !dp.layer_live[k][e] {
                    continue;
                }
                let node = &dp.graph[n];
                let id = vcd_id(next);
                next += 1;
                text.push_str(&format!(
                    "$var reg {} {id} {}_y{e} $end\n",
                    node.width, dp.layers[k].name
                ));
                regs.push((id, node.width, n));
            }
        }
        text.push_str("$upscope $end\n$enddefinitions $end\n");
        Vcd {
            text,
            regs,
            n_out: dp.n_out,
            w_out: dp.out_fmt.bits,
        }
    }
    fn sample(&mut self, sim: &Sim, d: &Drive, o: &Observe, cycle: u64) {
        use std::fmt::Write;
        let _ = writeln!(self.text, "#{}", cycle * 10);
        for (i, v) in [d.rst, d.in_valid, o.in_ready, o.out_valid]
            .iter()
            .enumerate()
        {
            let _ = writeln!(self.text, "{}{}", *v as u8, vcd_id(i));
        }
        for e in 0..self.n_out {
            let _ = writeln!(
                self.text,
                "b{} {}",
                bin(o.out_data[e], self.w_out),
                vcd_id(4 + e)
            );
        }
        for (id, w, n) in &self.regs {
            let _ = writeln!(self.text, "b{} {id}", bin(sim.value(*n), *w));
        }
    }
}
