//! Runs the cycle-accurate interpreter on the stream (group by group, on worker threads: the
//! chunks of a group share their control bits, so they run as the lanes of one `sim::Lanes`;
//! chunk by chunk when the datapath needs the 128-bit path) and the reference evaluator on every
//! vector that gives a result.

use super::schedule::{CTL_ACCEPT, CTL_INDEX, CTL_RST, CTL_VALID, Schedule};
use super::stimulus::VectorSet;
use crate::hw::Datapath;
use crate::model::Network;
use crate::reference::Reference;
use crate::sim::{Drive, LANES, Lanes, Sim};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};

/// Results in stream order: one row of `n_out` raw codes per output.
#[derive(Default)]
pub struct Outputs {
    pub cycles: Vec<u64>,
    pub data: Vec<i128>,
}

impl Outputs {
    pub fn len(&self) -> usize {
        self.cycles.len()
    }
    pub fn is_empty(&self) -> bool {
        self.cycles.is_empty()
    }
    pub fn row(&self, i: usize, n_out: usize) -> &[i128] {
        &self.data[i * n_out..(i + 1) * n_out]
    }
}

/// What the interpreter and the reference produced for the whole stream.
pub struct InterpRun {
    pub outputs: Outputs,
    /// Cycles where in_valid was high and in_ready differed from the schedule: (cycle, in_ready).
    pub ready_errors: Vec<(u64, bool)>,
    /// Reference outputs of the expected instances, in order (n_out codes each).
    pub reference: Vec<i128>,
}

struct ChunkResult {
    outputs: Outputs,
    ready_errors: Vec<(u64, bool)>,
    reference: Vec<i128>,
}

#[allow(clippy::too_many_arguments)]
/// Runs every chunk on `threads` threads (only one while `building` is true); `progress` counts
/// simulated cycles.
pub fn run(
    net: &Network,
    dp: &Datapath,
    set: &VectorSet,
    sched: &Schedule,
    threads: usize,
    progress: &AtomicU64,
    abort: &AtomicBool,
    building: &AtomicBool,
) -> InterpRun {
    let n = sched.chunks.len();
    let results: Vec<Mutex<Option<ChunkResult>>> = (0..n).map(|_| Mutex::new(None)).collect();
    let groups = sched.groups.len();
    let next = AtomicUsize::new(0);
    std::thread::scope(|s| {
        for t in 0..threads.max(1).min(groups.max(1)) {
            let next = &next;
            let results = &results;
            s.spawn(move || {
                let reference = Reference::new(net);
                // all but the first thread wait while `building` holds
                while t > 0 && building.load(Ordering::Relaxed) && !abort.load(Ordering::Relaxed) {
                    std::thread::sleep(std::time::Duration::from_millis(20));
                }
                loop {
                    let g = next.fetch_add(1, Ordering::Relaxed);
                    if g >= groups || abort.load(Ordering::Relaxed) {
                        break;
                    }
                    let range = sched.groups[g].clone();
                    if range.len() > 1
                        && let Some(lanes) = Lanes::new(dp)
                    {
                        let rs = run_group(
                            lanes,
                            dp,
                            &reference,
                            set,
                            sched,
                            range.clone(),
                            progress,
                            abort,
                        );
                        for (c, r) in range.zip(rs) {
                            *results[c].lock().unwrap() = Some(r);
                        }
                    } else {
                        for c in range {
                            let r = run_chunk(dp, &reference, set, sched, c, progress, abort);
                            *results[c].lock().unwrap() = Some(r);
                        }
                    }
                }
            });
        }
    });
    let mut all = InterpRun {
        outputs: Outputs::default(),
        ready_errors: vec![],
        reference: vec![],
    };
    for r in results {
        // chunks are missing only when the run was abandoned
        let Some(r) = r.into_inner().unwrap() else {
            continue;
        };
        all.outputs.cycles.extend(r.outputs.cycles);
        all.outputs.data.extend(r.outputs.data);
        all.ready_errors.extend(r.ready_errors);
        all.reference.extend(r.reference);
    }
    all
}

/// The reference outputs of a chunk's vectors that give a result, in order.
fn chunk_reference(
    dp: &Datapath,
    reference: &Reference,
    set: &VectorSet,
    sched: &Schedule,
    c: usize,
) -> Vec<i128> {
    let mut refs = Vec::new();
    let mut x = vec![0i128; dp.n_in];
    for inst in &sched.instances[sched.chunks[c].instances.clone()] {
        if inst.due.is_some() {
            set.fill(inst.vec, &mut x);
            refs.extend(reference.eval(&x));
        }
    }
    refs
}

/// Runs the chunks `range` of one group (at most LANES, same control bits in every cycle) as the
/// lanes of one simulation; lane j replays chunk range.start + j with its own vectors.
#[allow(clippy::too_many_arguments)]
fn run_group(
    mut sim: Lanes,
    dp: &Datapath,
    reference: &Reference,
    set: &VectorSet,
    sched: &Schedule,
    range: std::ops::Range<usize>,
    progress: &AtomicU64,
    abort: &AtomicBool,
) -> Vec<ChunkResult> {
    let w = range.len();
    debug_assert!(w <= LANES);
    let chunks = &sched.chunks[range.clone()];
    let len = chunks[0].cycles.end - chunks[0].cycles.start;
    let zeros = vec![0i128; dp.n_in];
    let mut x = vec![0i128; dp.n_in];
    let mut cur: Option<u32> = None;
    let mut res: Vec<ChunkResult> = (0..w)
        .map(|_| ChunkResult {
            outputs: Outputs::default(),
            ready_errors: vec![],
            reference: vec![],
        })
        .collect();
    let mut pending = 0u64;
    for k in 0..len {
        // the control bits are lane 0's (the same in every lane); the vector index is each lane's
        let w0 = sched.ctl[(chunks[0].cycles.start + k) as usize];
        let rst = w0 & CTL_RST != 0;
        let valid = w0 & CTL_VALID != 0;
        let want = valid.then_some(w0 & CTL_INDEX);
        if want != cur {
            for lane in 0..LANES {
                // lanes past the group's chunks repeat its last chunk (their results are dropped)
                let c = &chunks[lane.min(w - 1)];
                let wl = sched.ctl[(c.cycles.start + k) as usize];
                if valid {
                    set.fill((wl & CTL_INDEX) as usize, &mut x);
                    sim.set_input(lane, &x);
                } else {
                    sim.set_input(lane, &zeros);
                }
            }
            cur = want;
        }
        let (in_ready, out_valid) = sim.step_ports(rst, valid);
        for (j, c) in chunks.iter().enumerate() {
            let cyc = c.cycles.start + k;
            if out_valid {
                res[j].outputs.cycles.push(cyc);
                res[j].outputs.data.extend(sim.out_data(j));
            }
            if valid && in_ready != (w0 & CTL_ACCEPT != 0) {
                res[j].ready_errors.push((cyc, in_ready));
            }
        }
        pending += w as u64;
        if pending >= 4096 {
            progress.fetch_add(pending, Ordering::Relaxed);
            pending = 0;
            if abort.load(Ordering::Relaxed) {
                break;
            }
        }
    }
    progress.fetch_add(pending, Ordering::Relaxed);
    for (j, r) in res.iter_mut().enumerate() {
        r.reference = chunk_reference(dp, reference, set, sched, range.start + j);
    }
    res
}

fn run_chunk(
    dp: &Datapath,
    reference: &Reference,
    set: &VectorSet,
    sched: &Schedule,
    c: usize,
    progress: &AtomicU64,
    abort: &AtomicBool,
) -> ChunkResult {
    let chunk = &sched.chunks[c];
    let mut sim = Sim::new(dp);
    let mut drive = Drive {
        rst: false,
        in_valid: false,
        in_data: vec![0; dp.n_in],
    };
    let zeros = vec![0i128; dp.n_in];
    let mut cur: Option<usize> = None;
    let mut outputs = Outputs::default();
    let mut ready_errors = Vec::new();
    let mut pending = 0u64;
    for cyc in chunk.cycles.clone() {
        let w = sched.ctl[cyc as usize];
        drive.rst = w & CTL_RST != 0;
        drive.in_valid = w & CTL_VALID != 0;
        let want = if drive.in_valid {
            Some((w & CTL_INDEX) as usize)
        } else {
            None
        };
        if want != cur {
            match want {
                Some(k) => set.fill(k, &mut drive.in_data),
                None => drive.in_data.copy_from_slice(&zeros),
            }
            cur = want;
        }
        let (in_ready, out_valid) = sim.step_ports(&drive);
        if out_valid {
            outputs.cycles.push(cyc);
            outputs.data.extend(sim.out_data());
        }
        if drive.in_valid && in_ready != (w & CTL_ACCEPT != 0) {
            ready_errors.push((cyc, in_ready));
        }
        pending += 1;
        if pending == 4096 {
            progress.fetch_add(pending, Ordering::Relaxed);
            pending = 0;
            if abort.load(Ordering::Relaxed) {
                break;
            }
        }
    }
    progress.fetch_add(pending, Ordering::Relaxed);
    let refs = chunk_reference(dp, reference, set, sched, c);
    ChunkResult {
        outputs,
        ready_errors,
        reference: refs,
    }
}

/// The interpreter on one vector alone (reset, accept at cycle 1): the value of every layer's
/// output registers at the cycle the layer's result is valid, and the outputs at 1 + LATENCY.
pub fn trace_alone(dp: &Datapath, x: &[i128]) -> (Vec<Vec<i128>>, Vec<i128>) {
    let probes = layer_probes(dp, 1);
    let last = probes
        .iter()
        .map(|p| p.cycle + 1)
        .chain([1 + dp.latency as u64 + 1])
        .max()
        .unwrap_or(2);
    let mut sim = Sim::new(dp);
    let mut layers: Vec<Vec<i128>> = dp.layer_outputs.iter().map(|l| vec![0; l.len()]).collect();
    let idle = Drive {
        rst: false,
        in_valid: false,
        in_data: vec![0; dp.n_in],
    };
    let mut outs = vec![];
    for cyc in 0..=last {
        // registers: their state during `cyc` is the state before this step
        for p in probes.iter().filter(|p| p.cycle == cyc && p.sequential) {
            layers[p.layer][p.elem] = sim.value(p.node);
        }
        let d = match cyc {
            0 => Drive {
                rst: true,
                ..idle.clone()
            },
            1 => Drive {
                rst: false,
                in_valid: true,
                in_data: x.to_vec(),
            },
            _ => idle.clone(),
        };
        let o = sim.step(&d);
        for p in probes.iter().filter(|p| p.cycle == cyc && !p.sequential) {
            layers[p.layer][p.elem] = sim.value(p.node);
        }
        if cyc == 1 + dp.latency as u64 {
            outs = o.out_data;
        }
    }
    (layers, outs)
}

/// Where and when each layer output can be read for a vector accepted at `accept`.
pub struct Probe {
    pub layer: usize,
    pub elem: usize,
    pub node: crate::hw::NodeId,
    pub cycle: u64,
    pub sequential: bool,
}

pub fn layer_probes(dp: &Datapath, accept: u64) -> Vec<Probe> {
    let mut v = Vec::new();
    for (k, nodes) in dp.layer_outputs.iter().enumerate() {
        let Some(lp) = dp.layers.get(k) else { continue };
        let cycle = accept + lp.start_cycle as u64 + lp.latency as u64;
        for (j, &node) in nodes.iter().enumerate() {
            v.push(Probe {
                layer: k,
                elem: j,
                node,
                cycle,
                sequential: dp.graph[node].op.is_sequential(),
            });
        }
    }
    v
}
