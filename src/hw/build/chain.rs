//! Dense layers and the activations between them (dense, act, dense, act, …, dense: any number
//! of dense layers from two) on one pool of DSP48 MAC units.
//!
//! Every DSP runs one program: first its share of the first layer's products, then, on the same
//! multiplier and accumulator, its share of the second layer's, then the third's, and so on. An
//! activation does not wait for the whole layer before it: each unit's result goes through one
//! of a few table read ports (or, for a logic activation such as relu, its own clamp and cast)
//! as soon as its last product is in, and the next layer's programs read each input only once
//! its activation is out (inputs ordered by the time they are ready, an idle phase where none
//! is). The layers overlap, and the DSPs are busy from the first layer's first product to the
//! last layer's last.

use super::*;

/// One phase of a DSP program: (layer of the chain (0 for its first dense layer, 1 for the
/// next, ...), unit, input, weight).
type Slot = (usize, usize, usize, i128);

/// A run of one unit's products on one DSP.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Seg {
    dsp: usize,
    first: u32,
    last: u32,
    /// the run that starts the unit's sum (its accumulator starts at the bias)
    bias: bool,
}

/// The cycle at which a unit's result is valid (from then on, until the next vector's) given
/// its runs: one run is registered after its last product; split units add their partial sums.
fn ready_of(o: u32, segs: &[Seg]) -> u32 {
    let t = segs.iter().map(|s| o + s.last + 3).max().unwrap_or(o);
    if segs.len() > 1 { t + 1 } else { t }
}

/// Whether layers k, k+1, k+2 of `net` can share one DSP pool: dense, activation (a table or
/// logic), dense, with automatic accumulators whose products are aligned alike.
pub fn chainable(net: &Network, k: usize) -> bool {
    chainable_over(net, k, 2)
}

/// Whether the `dense` dense layers from layer k of `net` (layers k .. k + 2·dense − 1: dense,
/// activation, dense, ..., dense) can share one DSP pool: every activation between a table or
/// logic, every dense layer's accumulator automatic, all their products aligned alike (one
/// accumulator adds them).
pub fn chainable_over(net: &Network, k: usize, dense: usize) -> bool {
    if dense < 2 {
        return false;
    }
    let mut shift = None;
    for i in 0..2 * dense - 1 {
        let Some(l) = net.layers.get(k + i) else {
            return false;
        };
        match (&l.kind, i % 2) {
            (LayerKind::Dense(d), 0) => {
                let s = unit_arith(l, d).prod_shift;
                if !d.acc_auto || shift.is_some_and(|t| t != s) {
                    return false;
                }
                shift = Some(s);
            }
            (LayerKind::Act(_), 1) => {}
            _ => return false,
        }
    }
    true
}

/// One activation of a chain: which read port looks up which result of the dense layer before
/// it when, and when each of its values is ready for the dense layer after it.
#[derive(Debug, Clone)]
struct ActPlan {
    /// The activation's elements somebody reads.
    #[cfg_attr(not(test), allow(dead_code))]
    live: Vec<usize>,
    /// Read ports.
    q: usize,
    /// Per read port: (element, read tap), in time order.
    port_elems: Vec<Vec<(usize, u32)>>,
    /// When each activation value is ready for the next layer.
    ready: Vec<u32>,
}

/// The programs of a chain (dense, activation, dense, ... on one DSP pool): which DSP does which
/// product at which phase (phase p at tap o + p), which read port looks up which result when,
/// and when every result is ready. Plain data, decided from the weights and the liveness alone
/// (`chain_plan`); `dense_chain` builds it.
#[derive(Debug, Clone)]
struct ChainPlan {
    /// Every needed unit's non-zero products, per dense layer of the chain.
    ops: Vec<Vec<Vec<(usize, i128)>>>,
    /// The DSP programs (DSPs without a product dropped), all `nph` phases long.
    progs: Vec<Vec<Option<Slot>>>,
    /// The runs of every unit of each dense layer.
    segs: Vec<Vec<Vec<Seg>>>,
    /// When each dense layer's results are ready.
    #[cfg_attr(not(test), allow(dead_code))]
    ready: Vec<Vec<u32>>,
    /// The activations, between dense layers i and i + 1.
    acts: Vec<ActPlan>,
    /// Phases per vector (every program's length).
    nph: u32,
    spans: ChainSpans,
    /// The input rings of the dense layers, when the DSPs read their operands from rings
    /// (`Ring`, `ring_best`) instead of one multiplexer over all inputs each.
    rings: Option<Vec<Ring>>,
}

/// A dense layer's inputs on a rotating ring of `n` registers: element i enters the ring at
/// the position where its virtual slot i is then, and the ring rotates by `step` positions at
/// every edge (position p takes position p + step's value), so at phase ph element i is at
/// position (i − step·ph) mod n. DSP d reads the `window` positions from `start[d]` through a
/// small multiplexer: it sees each element for about window ÷ step cycles of every
/// n ÷ step, and picks its products from what passes, zero weights skipped.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Ring {
    n: usize,
    step: usize,
    window: usize,
    start: Vec<usize>,
}

impl Ring {
    fn new(n: usize, step: usize, dsps: usize) -> Ring {
        let n = n.max(1);
        let step = step.clamp(1, n);
        Ring {
            n,
            step,
            window: (4 * step).min(32).max(step).min(n),
            start: (0..dsps).map(|d| d * n / dsps.max(1)).collect(),
        }
    }
    /// The ring position of element i at phase ph.
    fn pos(&self, i: usize, ph: u32) -> usize {
        let sh = (self.step as u64 * ph as u64 % self.n as u64) as usize;
        (i % self.n + self.n - sh) % self.n
    }
    /// How far into DSP d's window element i is at phase ph (visible when below `window`).
    fn offset(&self, d: usize, i: usize, ph: u32) -> usize {
        (self.pos(i, ph) + self.n - self.start[d]) % self.n
    }
}

/// The phases at which DSP d takes the products `elems` (inputs of its ring, each in the ring
/// from phase `from[input]`) from phase t0 on: at every phase, of the inputs in its window, the
/// one that leaves the window first (earliest deadline first, which places unit jobs with
/// release times and deadlines optimally within one pass; an input missed comes round again).
fn ring_edf(ring: &Ring, d: usize, t0: u32, elems: &[(usize, i128)], from: &[u32]) -> Vec<u32> {
    // the first phase from `ph` at which input i is in the window: its offset falls by a
    // step a phase (modulo n), and the window is at least a step wide, so it enters the window
    // the first time the offset is below the window's end
    // (`Ring::offset` with one division: i and the window's start are below n)
    let (n, start) = (ring.n, ring.start[d]);
    let offset = |i: usize, ph: u32| -> usize {
        let sh = (ring.step as u64 * ph as u64 % n as u64) as usize;
        let a = i % n + n - start;
        let a = if a >= n { a - n } else { a };
        let u = a + n - sh;
        let u = if u >= n { u - n } else { u };
        debug_assert_eq!(u, ring.offset(d, i, ph));
        u
    };
    let next_in = |i: usize, ph: u32| -> u32 {
        let u = offset(i, ph);
        if u < ring.window {
            ph
        } else {
            ph + (u + 1 - ring.window).div_ceil(ring.step) as u32
        }
    };
    // the last phase of the pass through the window that input i is in at phase ph (at most
    // window − 1 phases on)
    let deadline = |i: usize, ph: u32| ph + (offset(i, ph) / ring.step) as u32;
    // bucket queues: the inputs waiting for their window, by the phase they enter it (from t0
    // on; every phase is visited once, in order), and those in it, by deadline (modulo OPEN,
    // more than a window's span)
    const OPEN: usize = 64;
    debug_assert!(ring.window < OPEN);
    let mut waiting: Vec<Vec<(usize, usize)>> = Vec::new();
    let wait = |waiting: &mut Vec<Vec<(usize, usize)>>, q: u32, i: usize, e: usize| {
        let k = (q - t0) as usize;
        if k >= waiting.len() {
            waiting.resize_with((k + 1).max(2 * waiting.len()), Vec::new);
        }
        waiting[k].push((i, e));
    };
    for (e, &(i, _)) in elems.iter().enumerate() {
        wait(&mut waiting, next_in(i, t0.max(from[i])), i, e);
    }
    let mut open: Vec<Vec<(usize, usize)>> = vec![Vec::new(); OPEN];
    let mut n_open = 0usize;
    let mut at = vec![0u32; elems.len()];
    let (mut ph, mut left) = (t0, elems.len());
    // an input whose pass is over (or that waited up to now): into the window now, or it
    // waits for its next pass (which may be now: a small ring)
    let place = |waiting: &mut Vec<Vec<(usize, usize)>>,
                 open: &mut Vec<Vec<(usize, usize)>>,
                 n_open: &mut usize,
                 ph: u32,
                 i: usize,
                 e: usize| {
        match next_in(i, ph) {
            q if q == ph => {
                open[deadline(i, ph) as usize % OPEN].push((i, e));
                *n_open += 1;
            }
            q => wait(waiting, q, i, e),
        }
    };
    while left > 0 {
        // inputs that come into the window now
        let k = (ph - t0) as usize;
        if k < waiting.len() {
            for (i, e) in std::mem::take(&mut waiting[k]) {
                place(&mut waiting, &mut open, &mut n_open, ph, i, e);
            }
        }
        // inputs whose pass ended at the phase before (every deadline in the window is at
        // least that)
        if ph > t0 {
            let b = (ph - 1) as usize % OPEN;
            let gone = std::mem::take(&mut open[b]);
            n_open -= gone.len();
            for (i, e) in gone {
                place(&mut waiting, &mut open, &mut n_open, ph, i, e);
            }
        }
        if n_open > 0 {
            // earliest deadline first (then the lowest input, then the first product)
            let b = (0..OPEN)
                .map(|s| (ph as usize + s) % OPEN)
                .find(|&b| !open[b].is_empty())
                .expect("an open input");
            let q = (0..open[b].len()).min_by_key(|&q| open[b][q]).unwrap();
            let (_, e) = open[b].swap_remove(q);
            n_open -= 1;
            at[e] = ph;
            left -= 1;
        } else {
            // nothing in the window: on to the next input that comes
            let next = (k + 1..waiting.len()).find(|&k| !waiting[k].is_empty());
            if let Some(n) = next {
                ph = t0 + n as u32;
                continue;
            }
        }
        ph += 1;
    }
    at
}

/// Layer `li`'s runs on DSPs whose programs are `lens` phases long when its inputs are on
/// `ring`, each input in the ring from phase `from[input]`: every unit in chunks of at most an
/// equal share of the layer's products (contiguous inputs; a split unit adds its partial sums at
/// the end), longest first, each on the DSP that is free first. Returns the programs' new
/// lengths, the products placed (DSP, phase, slot) and every unit's runs.
fn ring_layer(
    mut lens: Vec<usize>,
    li: usize,
    ops: &[Vec<(usize, i128)>],
    from: &[u32],
    ring: &Ring,
    p: usize,
) -> RingPlaced {
    let nz: usize = ops.iter().map(Vec::len).sum();
    let share = nz.div_ceil(p.max(1)).max(1);
    let mut chunks: Vec<(usize, usize, usize)> = Vec::new();
    for (j, v) in ops.iter().enumerate() {
        if v.is_empty() {
            continue;
        }
        let c = v.len().div_ceil(share);
        let (base, extra) = (v.len() / c, v.len() % c);
        let mut at = 0;
        for q in 0..c {
            let len = base + usize::from(q < extra);
            chunks.push((j, at, len));
            at += len;
        }
    }
    chunks.sort_by_key(|&(j, at, len)| (std::cmp::Reverse(len), j, at));
    let mut segs: Vec<Vec<Seg>> = vec![vec![]; ops.len()];
    let mut placed: Vec<(usize, u32, Slot)> = Vec::with_capacity(nz);
    for (j, at, len) in chunks {
        let d = (0..p).min_by_key(|&d| (lens[d], d)).unwrap();
        let t0 = lens[d] as u32;
        let elems = &ops[j][at..at + len];
        let phases = ring_edf(ring, d, t0, elems, from);
        let (first, last) = (*phases.iter().min().unwrap(), *phases.iter().max().unwrap());
        lens[d] = last as usize + 1;
        for (&(i, w), &ph) in elems.iter().zip(&phases) {
            placed.push((d, ph, (li, j, i, w)));
        }
        segs[j].push(Seg {
            dsp: d,
            first,
            last,
            bias: at == 0,
        });
    }
    RingPlaced {
        lens,
        placed,
        segs,
        ring: ring.clone(),
    }
}

/// A layer placed on a ring: the programs' lengths after it, its products (DSP, phase, slot),
/// its units' runs and the ring.
struct RingPlaced {
    lens: Vec<usize>,
    placed: Vec<(usize, u32, Slot)>,
    segs: Vec<Vec<Seg>>,
    ring: Ring,
}

/// Layer `li` on a ring (`ring_layer`) at the best of a few rotations: about two inputs with
/// a product passing a DSP per cycle, and half and one and a half times that. Appends the
/// layer's products to `progs` and returns its units' runs and the ring.
fn ring_best(
    progs: &mut [Vec<Option<Slot>>],
    li: usize,
    ops: &[Vec<(usize, i128)>],
    from: &[u32],
    n: usize,
    p: usize,
) -> (Vec<Vec<Seg>>, Ring) {
    let nz: usize = ops.iter().map(Vec::len).sum();
    let units = ops.iter().filter(|v| !v.is_empty()).count().max(1);
    let per = nz as f64 / units as f64;
    let s0 = ((2.0 * n as f64 / per.max(1.0)).round() as usize).clamp(1, n.max(1));
    let mut steps = vec![s0, (s0 / 2).max(1), (s0 + s0 / 2).min(n.max(1))];
    steps.sort_unstable();
    steps.dedup();
    let lens: Vec<usize> = progs.iter().map(Vec::len).collect();
    let key = RingKey {
        li,
        n,
        p,
        lens,
        from: from.to_vec(),
        ops: ops.to_vec(),
    };
    let best = ring_memo(&key, || {
        let mut best: Option<RingPlaced> = None;
        for s in steps {
            let ring = Ring::new(n, s, p);
            let r = ring_layer(key.lens.clone(), li, ops, from, &ring, p);
            let len = r.lens.iter().copied().max().unwrap_or(0);
            if best
                .as_ref()
                .is_none_or(|b| len < b.lens.iter().copied().max().unwrap_or(0))
            {
                best = Some(r);
            }
        }
        best.unwrap()
    });
    for (pr, &l) in progs.iter_mut().zip(&best.lens) {
        pr.resize(l.max(pr.len()), None);
    }
    for &(d, ph, slot) in &best.placed {
        progs[d][ph as usize] = Some(slot);
    }
    (best.segs.clone(), best.ring.clone())
}

/// What places a layer on a ring (`ring_best`): the same for many options the scheduler
/// prices (the first layer of a chain is placed alike whatever the table ports, ROMs and start).
#[derive(PartialEq, Eq, Hash)]
struct RingKey {
    li: usize,
    n: usize,
    p: usize,
    lens: Vec<usize>,
    from: Vec<u32>,
    ops: Vec<Vec<(usize, i128)>>,
}

/// `place(key)`, remembered for the process (up to `RING_MEMO_PRODUCTS` products placed; the
/// memo starts again when full).
fn ring_memo(key: &RingKey, place: impl FnOnce() -> RingPlaced) -> std::sync::Arc<RingPlaced> {
    use std::sync::{Arc, LazyLock, Mutex};
    const RING_MEMO_PRODUCTS: usize = 1 << 20;
    type Memo = (std::collections::HashMap<RingKey, Arc<RingPlaced>>, usize);
    static MEMO: LazyLock<Mutex<Memo>> = LazyLock::new(Default::default);
    let memo = || MEMO.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(r) = memo().0.get(key) {
        return r.clone();
    }
    let r = Arc::new(place());
    let mut m = memo();
    if m.1 + r.placed.len() > RING_MEMO_PRODUCTS {
        m.0.clear();
        m.1 = 0;
    }
    m.1 += r.placed.len();
    m.0.insert(
        RingKey {
            li: key.li,
            n: key.n,
            p: key.p,
            lens: key.lens.clone(),
            from: key.from.clone(),
            ops: key.ops.clone(),
        },
        r.clone(),
    );
    r
}

/// The cycles the reports give the chain's layers.
#[derive(Debug, Clone, PartialEq, Eq)]
struct ChainSpans {
    /// Every layer's last result, in the order of the layers (dense, activation, dense, ...).
    ends: Vec<u32>,
    /// Per activation, the first and the last table read.
    first_read: Vec<u32>,
    last_read: Vec<u32>,
    /// Per dense layer, its first product.
    first: Vec<u32>,
    /// DSPs with a product.
    used: u32,
}

/// The chain's plan for dense layers `ds` with `needs` = the outputs of the chain's layers that
/// are needed (the first dense layer's, the first activation's, the second dense layer's, ...),
/// activations of `n_acts` elements read through at most `ports` read ports each whose reads
/// come out `shifts` cycles later than the next (`Builder::port_shift`), each port's last read
/// registered like the others where `stage_last` (a block RAM's late data), at most `dsps`
/// DSPs, starting at cycle `o`; with `ring`, every dense layer's inputs on a ring (`Ring`).
#[allow(clippy::too_many_arguments)]
fn chain_plan(
    ds: &[&Dense],
    needs: &[&[bool]],
    n_acts: &[usize],
    ports: &[usize],
    shifts: &[u32],
    stage_last: &[bool],
    dsps: usize,
    o: u32,
    ring: bool,
) -> ChainPlan {
    let m = ds.len();
    assert!(m >= 2 && needs.len() == 2 * m - 1 && n_acts.len() == m - 1 && ports.len() == m - 1);
    assert_eq!(shifts.len(), m - 1);
    assert_eq!(stage_last.len(), m - 1);
    // every unit's non-zero products
    let ops_of = |d: &Dense, need: &[bool]| -> Vec<Vec<(usize, i128)>> {
        (0..d.units())
            .map(|j| if need[j] { d.unit_weights(j) } else { vec![] })
            .collect()
    };
    let ops: Vec<Vec<Vec<(usize, i128)>>> =
        (0..m).map(|li| ops_of(ds[li], needs[2 * li])).collect();
    let nz: Vec<usize> = ops
        .iter()
        .map(|l| l.iter().map(|v| v.len()).sum())
        .collect();
    let working = ops.iter().flatten().filter(|v| !v.is_empty()).count();
    let total: usize = nz.iter().sum();
    let p = dsps.clamp(1, total.max(1)).min(working.max(1) * 4);

    // ---- the first layer: equal shares, units longest first, split where a share ends ----
    let ops1 = &ops[0];
    let mut progs: Vec<Vec<Option<Slot>>> = vec![vec![]; p];
    let mut segs: Vec<Vec<Vec<Seg>>> = ds.iter().map(|d| vec![vec![]; d.units()]).collect();
    let mut order1: Vec<usize> = (0..ds[0].units())
        .filter(|&j| !ops1[j].is_empty())
        .collect();
    order1.sort_by_key(|&j| (std::cmp::Reverse(ops1[j].len()), j));
    let share1 = nz[0].div_ceil(p).max(1);
    let mut rings: Vec<Ring> = Vec::new();
    if ring {
        // the first layer's inputs are all in the ring from phase 1 (loaded at tap o)
        let n = ds[0].w.len();
        let (sg, r) = ring_best(&mut progs, 0, ops1, &vec![1; n], n, p);
        segs[0] = sg;
        rings.push(r);
    } else {
        let mut dsp = 0usize;
        for &j in &order1 {
            let mut at = 0;
            while at < ops1[j].len() {
                if progs[dsp].len() >= share1 && dsp + 1 < p {
                    dsp += 1;
                }
                let room = share1.saturating_sub(progs[dsp].len()).max(1);
                let n = (ops1[j].len() - at).min(if dsp + 1 == p { usize::MAX } else { room });
                let first = progs[dsp].len() as u32;
                for &(i, w) in &ops1[j][at..at + n] {
                    progs[dsp].push(Some((0, j, i, w)));
                }
                segs[0][j].push(Seg {
                    dsp,
                    first,
                    last: progs[dsp].len() as u32 - 1,
                    bias: at == 0,
                });
                at += n;
            }
        }
    }
    let mut ready: Vec<Vec<u32>> = vec![
        (0..ds[0].units())
            .map(|j| ready_of(o, &segs[0][j]))
            .collect(),
    ];
    let mut acts: Vec<ActPlan> = Vec::with_capacity(m - 1);

    for li in 1..m {
        // ---- the activation before layer li: each result through the first free read port
        // once it is ready ----
        let (n_act, need_a) = (n_acts[li - 1], needs[2 * li - 1]);
        let prev = &ready[li - 1];
        let live: Vec<usize> = (0..n_act).filter(|&e| need_a[e]).collect();
        let q = ports[li - 1].clamp(1, live.len().max(1));
        let mut by_ready = live.clone();
        by_ready.sort_by_key(|&e| (prev[e], e));
        let mut port_free = vec![0u32; q];
        let mut port_elems: Vec<Vec<(usize, u32)>> = vec![vec![]; q];
        for &e in &by_ready {
            let (pq, s) = (0..q)
                .map(|pq| (pq, port_free[pq].max(prev[e])))
                .min_by_key(|&(pq, s)| (s, pq))
                .unwrap();
            port_free[pq] = s + 1;
            port_elems[pq].push((e, s));
        }
        let mut ready_a = vec![o; n_act];
        for pe in &port_elems {
            for (n, &(e, s)) in pe.iter().enumerate() {
                let direct = n + 1 == pe.len() && !stage_last[li - 1];
                ready_a[e] = shifts[li - 1] + if direct { s + 1 } else { s + 2 };
            }
        }

        // ---- layer li: on the DSP that is free first, the unit that waits least ----
        // Tried twice: as the layers before left the DSPs, and with every DSP starting this
        // layer no earlier than an equal share of what is placed (a DSP left with less starts
        // early, its inputs are not ready yet, and it takes more than its share); the shorter
        // program is kept.
        let placed: usize = progs.iter().map(|pr| pr.len()).sum();
        let share = placed.div_ceil(p).max(1);
        let (next, segs_li) = if ring {
            // each input in the ring from the phase after it is ready (loaded then)
            let from: Vec<u32> = ready_a.iter().map(|&r| (r + 1).saturating_sub(o)).collect();
            let n = ds[li].w.len();
            let (sg, r) = ring_best(&mut progs, li, &ops[li], &from, n, p);
            rings.push(r);
            (std::mem::take(&mut progs), sg)
        } else {
            let mut padded = progs.clone();
            for pr in &mut padded {
                if pr.len() < share {
                    pr.resize(share, None);
                }
            }
            let a = schedule_next(progs, li, &ops[li], &ready_a, o, p);
            let b = schedule_next(padded, li, &ops[li], &ready_a, o, p);
            let len = |x: &(Vec<Vec<Option<Slot>>>, Vec<Vec<Seg>>)| {
                x.0.iter().map(|pr| pr.len()).max().unwrap_or(0)
            };
            if len(&b) < len(&a) { b } else { a }
        };
        progs = next;
        segs[li] = segs_li;
        ready.push(
            (0..ds[li].units())
                .map(|j| ready_of(o, &segs[li][j]))
                .collect(),
        );
        acts.push(ActPlan {
            live,
            q,
            port_elems,
            ready: ready_a,
        });
    }

    // DSPs left without a product get no hardware
    let keep: Vec<usize> = (0..progs.len())
        .filter(|&k| progs[k].iter().any(|s| s.is_some()))
        .collect();
    let mut new_index = vec![usize::MAX; progs.len()];
    for (n, &k) in keep.iter().enumerate() {
        new_index[k] = n;
    }
    for s in segs.iter_mut().flatten().flatten() {
        s.dsp = new_index[s.dsp];
    }
    for r in &mut rings {
        r.start = keep.iter().map(|&k| r.start[k]).collect();
    }
    let mut progs: Vec<Vec<Option<Slot>>> = keep.iter().map(|&k| progs[k].clone()).collect();
    let nph = progs.iter().map(|p| p.len()).max().unwrap_or(1).max(1) as u32;
    for pr in &mut progs {
        pr.resize(nph as usize, None);
    }

    // ---- the reports' cycles ----
    let dense_end = |li: usize, none: u32| -> u32 {
        (0..ds[li].units())
            .filter(|&j| !segs[li][j].is_empty())
            .map(|j| ready[li][j])
            .max()
            .unwrap_or(none)
            .max(none)
    };
    let mut ends = vec![dense_end(0, o)];
    let (mut first_read, mut last_read) = (vec![], vec![]);
    for (ai, a) in acts.iter().enumerate() {
        let end_d = ends[2 * ai];
        let enda = a
            .live
            .iter()
            .map(|&e| a.ready[e])
            .max()
            .unwrap_or(end_d)
            .max(end_d);
        ends.push(enda);
        ends.push(dense_end(ai + 1, enda));
        first_read.push(
            a.port_elems
                .iter()
                .filter_map(|pe| pe.first().map(|e| e.1))
                .min()
                .unwrap_or(end_d),
        );
        last_read.push(
            a.port_elems
                .iter()
                .filter_map(|pe| pe.last().map(|e| e.1))
                .max()
                .unwrap_or(end_d),
        );
    }
    let first: Vec<u32> = (0..m)
        .map(|li| {
            segs[li]
                .iter()
                .flatten()
                .map(|s| o + s.first)
                .min()
                .unwrap_or(o)
        })
        .collect();
    let used = progs
        .iter()
        .filter(|pr| pr.iter().any(|s| s.is_some()))
        .count() as u32;
    ChainPlan {
        ops,
        progs,
        segs,
        ready,
        acts,
        nph,
        spans: ChainSpans {
            ends,
            first_read,
            last_read,
            first,
            used,
        },
        rings: ring.then_some(rings),
    }
}

/// Builds the chain of `dense` dense layers from layer k (layers k .. k + 2·dense − 1) on one
/// pool of at most `dsps` DSPs, each table activation through at most `ports` read ports (block
/// RAM when `block`), from the inputs `x` at cycle `o`.
#[allow(clippy::too_many_arguments)]
pub(super) fn dense_chain(
    b: &mut Builder,
    net: &Network,
    k: usize,
    dense: usize,
    x: &[NodeId],
    o: u32,
    dsps: usize,
    ports: usize,
    block: bool,
    ring: bool,
    wbram: bool,
    needed: &[Vec<bool>],
) -> Result<Vec<(Vec<NodeId>, LayerPlan)>> {
    if !chainable_over(net, k, dense) {
        return Err(Error::new(
            ErrorKind::Hardware,
            format!(
                "internal: layers {k}..{} cannot share DSPs",
                k + 2 * dense - 2
            ),
        ));
    }
    // the weights in block ROMs are addressed two cycles before the chain starts
    let o = if wbram { o.max(2) } else { o };
    let m = dense;
    // the dense layers (chain layer li is net layer k + 2·li) and the activations (between
    // dense layers ai and ai + 1: net layer k + 2·ai + 1)
    let ls: Vec<&Layer> = (0..m).map(|li| &net.layers[k + 2 * li]).collect();
    let ds: Vec<&Dense> = ls
        .iter()
        .map(|l| match &l.kind {
            LayerKind::Dense(d) => d,
            _ => unreachable!(),
        })
        .collect();
    let las: Vec<&Layer> = (0..m - 1).map(|ai| &net.layers[k + 2 * ai + 1]).collect();
    let acts: Vec<&crate::model::Activation> = las
        .iter()
        .map(|l| match &l.kind {
            LayerKind::Act(a) => a,
            _ => unreachable!(),
        })
        .collect();
    let uas: Vec<UnitArith> = (0..m).map(|li| unit_arith(ls[li], ds[li])).collect();
    let prod_shift = uas[0].prod_shift;
    let (l1, li1) = (ls[0], ls[0].index);
    let needs: Vec<&[bool]> = (0..2 * m - 1).map(|i| &needed[k + 1 + i][..]).collect();
    let n_acts: Vec<usize> = las.iter().map(|l| l.n_in).collect();
    // a logic activation has each element's own logic, as soon as it is ready
    let act_ports: Vec<usize> = las
        .iter()
        .zip(&acts)
        .map(|(l, a)| {
            if matches!(a.func, ActFunc::Table(_) | ActFunc::Exact(_)) {
                ports
            } else {
                l.n_in.max(1)
            }
        })
        .collect();
    // the read ports' registers, from the reads a port makes at most and the widest result
    // before it (an exact function's ROM covers at most the results' codes)
    let shifts: Vec<u32> = (0..m - 1)
        .map(|ai| {
            let r = ds[ai].result;
            let size = match &acts[ai].func {
                ActFunc::Table(t) => t.size,
                ActFunc::Exact(_) => 1usize << r.bits.min(16),
                _ => return 0,
            };
            let live = needs[2 * ai + 1].iter().filter(|n| **n).count().max(1);
            let reads = live.div_ceil(ports.clamp(1, live));
            b.port_shift(reads, r.bits + u32::from(!r.signed), size, block)
        })
        .collect();
    // a block RAM's data come late in their cycle: the DSPs' operand muxes read them from a
    // register, the last read of each port too
    let stage_last: Vec<bool> = shifts.iter().map(|_| block && b.bram_late()).collect();
    let plan = chain_plan(
        &ds,
        &needs,
        &n_acts,
        &act_ports,
        &shifts,
        &stage_last,
        dsps,
        o,
        ring,
    );
    let (progs, segs) = (&plan.progs, &plan.segs);
    let (p, nph) = (progs.len(), plan.nph);

    // ---- intervals ----
    let x1iv = |b: &Builder, i: usize| b.ivl(x[i]);
    let tables: Vec<Iv> = acts.iter().map(|a| act_rom_iv(a)).collect();
    let xiv_all = {
        let mut lo = 0i128;
        let mut hi = 0i128;
        for pr in progs {
            for s in pr.iter().flatten() {
                let v = if s.0 == 0 {
                    x1iv(b, s.2)
                } else {
                    tables[s.0 - 1]
                };
                lo = lo.min(v.0);
                hi = hi.max(v.1);
            }
        }
        (lo, hi)
    };
    let bias_of = |li: usize, j: usize| -> i128 { ds[li].acc_bias(j) };
    // exact interval of a run of products (plus the bias)
    let run_iv = |b: &Builder, li: usize, j: usize, ops: &[(usize, i128)], bias: bool| -> Iv {
        let bv = if bias { bias_of(li, j) } else { 0 };
        let (mut lo, mut hi) = (bv, bv);
        for &(i, w) in ops {
            let v = if li == 0 { x1iv(b, i) } else { tables[li - 1] };
            let (p0, p1) = ((w * v.0) << prod_shift, (w * v.1) << prod_shift);
            lo += p0.min(p1);
            hi += p0.max(p1);
        }
        (lo, hi)
    };
    let all_ops = &plan.ops;

    // ---- the DSPs ----
    // (no phase counter when no DSP has a product: nothing would read it, yet its tap would
    // count as read)
    let phase = (p > 0).then(|| {
        b.add(
            Op::Phase { base: o, n: nph },
            (0, nph as i128 - 1),
            false,
            Some(li1),
            o,
            format!("{}_phase", l1.name),
        )
    });
    let mut xms = Vec::with_capacity(p);
    let mut wrs: Vec<(NodeId, Vec<i128>)> = Vec::with_capacity(p);
    let mut accs = Vec::with_capacity(p);
    let mut casts: Vec<Vec<NodeId>> = Vec::with_capacity(p);
    // the first layer's ring, loaded at tap o with the inputs some DSP reads
    let ring0 = plan.rings.as_ref().map(|rs| {
        let read = reads_of(progs, 0, x.len());
        let load: Vec<Option<u32>> = read.iter().map(|&r| r.then_some(o)).collect();
        ring_regs(b, &rs[0], x, &load, o, li1, &format!("{}_ring", l1.name))
    });
    for (dk, prog) in progs.iter().enumerate() {
        let label = format!("{}_{}_d{dk}", l1.name, ls[m - 1].name);
        let xcases = group_cases(prog.iter().enumerate().filter_map(|(ph, s)| match s {
            Some((0, _, i, _)) => {
                let src = match (&ring0, &plan.rings) {
                    (Some(regs), Some(rs)) => regs[rs[0].pos(*i, ph as u32)],
                    _ => x[*i],
                };
                Some((o + ph as u32, src))
            }
            _ => None,
        }));
        let xw = signed_width(xiv_all.0, xiv_all.1);
        let xm = b.add_unique(
            Op::Mux {
                cases: xcases,
                default: None,
            },
            xiv_all,
            xw,
            true,
            Some(li1),
            o,
            format!("{label}_xm"),
        );
        let xr = b.reg(xm, None, o + 1, format!("{label}_xr"));
        let wdata: Vec<i128> = prog.iter().map(|s| s.map(|s| s.3).unwrap_or(0)).collect();
        let phase = phase.expect("a DSP has a phase counter");
        let prod = dsp_product(b, phase, wdata.clone(), xr, xiv_all, li1, o, &label, !wbram);
        if let Op::Mul { b: wr, .. } = b.g[prod].op {
            wrs.push((wr, wdata));
        }
        // the accumulator holds every run's partial sum and every split unit's full sum
        let (mut lo, mut hi) = (0i128, 0i128);
        for li in 0..m {
            for (j, ss) in segs[li].iter().enumerate() {
                for s in ss.iter().filter(|s| s.dsp == dk) {
                    let r = run_iv(b, li, j, &run_ops(li, j, progs, s), s.bias);
                    lo = lo.min(r.0);
                    hi = hi.max(r.1);
                    if ss.len() > 1 {
                        let f = run_iv(b, li, j, &all_ops[li][j], true);
                        lo = lo.min(f.0);
                        hi = hi.max(f.1);
                    }
                }
            }
        }
        let acc_w = signed_width(lo, hi);
        let acc_iv = (quant::min_signed(acc_w), quant::max_signed(acc_w));
        // feedback: the bias (or zero) at a run's first phase, else the running sum
        let mut bcases: Vec<(Taps, NodeId)> = Vec::new();
        for li in 0..m {
            for (j, ss) in segs[li].iter().enumerate() {
                for s in ss.iter().filter(|s| s.dsp == dk) {
                    let bv = if s.bias { bias_of(li, j) } else { 0 };
                    let c = b.konst(bv, Some(ls[li].index), format!("{label}_b{li}_{j}"));
                    add_case(&mut bcases, o + s.first + 1, c);
                }
            }
        }
        let addend = Term {
            src: prod,
            shift: prod_shift,
            neg: false,
        };
        let acc = dsp_accumulator(b, addend, bcases, acc_iv, acc_w, li1, o, &label);
        let cs: Vec<NodeId> = (0..m)
            .map(|li| {
                b.cast(
                    acc,
                    uas[li].f,
                    ds[li].result,
                    ls[li].index,
                    format!("{label}_r{}", li + 1),
                )
            })
            .collect();
        xms.push(xm);
        accs.push(acc);
        casts.push(cs);
    }

    // ---- each layer's results, registered when their last product is in ----
    let results = |b: &mut Builder, li: usize| -> Vec<NodeId> {
        let (l, d) = (ls[li], ds[li]);
        let need = needs[2 * li];
        (0..d.units())
            .map(|j| {
                let ss = &segs[li][j];
                let name = format!("{}_y{j}", l.name);
                if ss.is_empty() {
                    if !need[j] {
                        return unused(b, l.index, name);
                    }
                    return bias_output(b, d, j, l.index, o, &name);
                }
                if ss.len() == 1 {
                    let s = ss[0];
                    return b.reg(
                        casts[s.dsp][li],
                        Some(vec![o + s.last + 2]),
                        o + s.last + 3,
                        name,
                    );
                }
                let t = ss.iter().map(|s| o + s.last + 3).max().unwrap();
                let terms: Vec<Term> = ss
                    .iter()
                    .enumerate()
                    .map(|(n, s)| Term {
                        src: b.reg(
                            accs[s.dsp],
                            Some(vec![o + s.last + 2]),
                            o + s.last + 3,
                            format!("{}_u{j}_ps{n}", l.name),
                        ),
                        shift: 0,
                        neg: false,
                    })
                    .collect();
                let iv = run_iv(b, li, j, &all_ops[li][j], true);
                let sum = b.add(
                    Op::Add { terms },
                    iv,
                    true,
                    Some(l.index),
                    t,
                    format!("{}_u{j}_sum", l.name),
                );
                let c = b.cast(
                    sum,
                    uas[li].f,
                    d.result,
                    l.index,
                    format!("{}_u{j}_r", l.name),
                );
                b.reg(c, Some(vec![t]), t + 1, name)
            })
            .collect()
    };
    let mut ys: Vec<Vec<NodeId>> = vec![results(b, 0)];
    let mut yas: Vec<Vec<NodeId>> = Vec::with_capacity(m - 1);
    let mut logics: Vec<bool> = Vec::with_capacity(m - 1);
    for ai in 0..m - 1 {
        // ---- the activation: through its table's read ports, or each element's own logic ----
        let (la, act, ap) = (las[ai], acts[ai], &plan.acts[ai]);
        let (lia, table) = (la.index, tables[ai]);
        let y1 = &ys[ai];
        let rom = act_rom(b, la, act, y1, needs[2 * ai + 1])?;
        logics.push(rom.is_none());
        let out = act.out;
        let mut ya: Vec<Option<NodeId>> = vec![None; la.n_in];
        if let Some((data, index)) = rom {
            let oiv = data
                .iter()
                .fold((i128::MAX, i128::MIN), |a, &v| (a.0.min(v), a.1.max(v)));
            for (pq, pe) in ap.port_elems.iter().enumerate() {
                if pe.is_empty() {
                    continue;
                }
                let reads: Vec<(NodeId, u32)> = pe.iter().map(|&(e, s)| (y1[e], s)).collect();
                let sh = shifts[ai];
                let rom = table_port(
                    b, &reads, &index, &data, oiv, out, block, pq, lia, &la.name, sh,
                );
                for (n, &(e, s)) in pe.iter().enumerate() {
                    let last = n + 1 == pe.len() && !stage_last[ai];
                    ya[e] = Some(b.stage(rom, last, s + 1 + sh, format!("{}_y{e}", la.name)));
                }
            }
            b.rom_groups += rules::bram_groups(ap.q);
            if oiv.0 < table.0 || oiv.1 > table.1 {
                return Err(Error::new(
                    ErrorKind::Hardware,
                    format!("internal: {} table outside its format", la.name),
                ));
            }
        } else {
            // registered at the tap a read port would have read it (one cycle, as a table's)
            for pe in &ap.port_elems {
                for &(e, s) in pe {
                    let v = logic_elem(b, la, act, y1[e], s, e);
                    ya[e] = Some(b.reg(v, Some(vec![s]), s + 1, format!("{}_y{e}", la.name)));
                }
            }
        }
        let ya: Vec<NodeId> = ya
            .into_iter()
            .enumerate()
            .map(|(e, n)| n.unwrap_or_else(|| unused(b, lia, format!("{}_y{e}", la.name))))
            .collect();

        // ---- the next layer's operands join each DSP's input multiplexer (from the layer's
        // ring, each value loaded when it is ready) ----
        let li = ai + 1;
        let ring_li = plan.rings.as_ref().map(|rs| {
            let read = reads_of(progs, li, ya.len());
            let load: Vec<Option<u32>> = (0..ya.len())
                .map(|e| read[e].then_some(ap.ready[e]))
                .collect();
            let name = format!("{}_ring", ls[li].name);
            ring_regs(b, &rs[li], &ya, &load, o, ls[li].index, &name)
        });
        for (dk, prog) in progs.iter().enumerate() {
            let xm = xms[dk];
            let add = group_cases(prog.iter().enumerate().filter_map(|(ph, s)| match s {
                Some((l, _, i, _)) if *l == li => {
                    let src = match (&ring_li, &plan.rings) {
                        (Some(regs), Some(rs)) => regs[rs[li].pos(*i, ph as u32)],
                        _ => ya[*i],
                    };
                    Some((o + ph as u32, src))
                }
                _ => None,
            }));
            for (_, src) in &add {
                b.g.add_edge(*src, xm, ());
            }
            if let Op::Mux { cases, .. } = &mut b.g[xm].op {
                cases.extend(add);
            }
        }
        yas.push(ya);
        ys.push(results(b, li));
    }
    let wb = wbram && wrs.len() == xms.len();
    if plan.rings.is_some() || wb {
        for (dk, &xm) in xms.iter().enumerate() {
            let label = format!("{}_{}_d{dk}", l1.name, ls[m - 1].name);
            let wr = wb.then(|| (wrs[dk].0, &wrs[dk].1[..]));
            ring_select(b, xm, wr, plan.rings.is_some(), nph, o, li1, &label);
        }
    }

    // ---- reports ----
    let sp = &plan.spans;
    let used = sp.used;
    let mk = |l: &Layer, binding: Binding, reuse, par, mults, start: u32, end: u32, w| LayerPlan {
        index: l.index,
        name: l.name.clone(),
        kind: l.type_name().into(),
        binding,
        reuse,
        parallel: par,
        multipliers: mults,
        adders: mults,
        start_cycle: start,
        latency: end.max(start) - start,
        stages: 2,
        out_width: w,
        reason: String::new(),
    };
    let mut out = Vec::with_capacity(2 * m - 1);
    let mut ys = ys.into_iter();
    let mut yas = yas.into_iter();
    for li in 0..m {
        let start = if li == 0 {
            o
        } else {
            sp.first[li].min(sp.ends[2 * li])
        };
        out.push((
            ys.next().unwrap(),
            mk(
                ls[li],
                Binding::DspMac,
                nph,
                used,
                used,
                start,
                sp.ends[2 * li],
                ds[li].result.bits,
            ),
        ));
        if li + 1 == m {
            break;
        }
        let ai = li;
        let enda = sp.ends[2 * ai + 1];
        let first_read = sp.first_read[ai].min(enda);
        let last_read = sp.last_read[ai];
        out.push((
            yas.next().unwrap(),
            mk(
                las[ai],
                if logics[ai] {
                    Binding::Logic
                } else {
                    Binding::rom(block)
                },
                last_read + 1 - first_read.min(last_read),
                plan.acts[ai].q as u32,
                0,
                sp.ends[2 * ai].min(first_read),
                enda,
                acts[ai].out.bits,
            ),
        ));
    }
    Ok(out)
}

/// A ring DSP's operand multiplexer `xm` (a one-hot `Mux` over ring registers, by taps from
/// o + 1 on) made to pass on a tree of 2:1 selects under a binary code from a small ROM addressed
/// by the chain's phase (`phase`, counting from tap o), read a cycle ahead: a multiplexer over
/// the few window positions a DSP reads, where selects made of taps would decode every phase.
/// The tree is left out without `tree` (a chain without rings: its multiplexer stays one-hot),
/// with fewer than three sources, or when the chain starts at cycle 0.
///
/// With `wr` (the DSP's weight ROM, read at tap o + ph for phase ph), the weights move to a
/// block ROM, and the codes with them where that takes no more block RAMs than the weights
/// alone (else they keep their LUT ROM): addressed by a phase counter from tap o − 2, its word
/// of phase ph (the weight in the low bits, the code above) comes out at tap o + ph − 1 and is
/// registered (a block RAM's data come late in their cycle), the code selects at tap o + ph and
/// the weight, registered once more, reaches the DSP at tap o + ph + 1 as the LUT ROM's did.
#[allow(clippy::too_many_arguments)]
fn ring_select(
    b: &mut Builder,
    xm: NodeId,
    wr: Option<(NodeId, &[i128])>,
    tree: bool,
    nph: u32,
    o: u32,
    li: usize,
    label: &str,
) {
    let Op::Mux {
        cases,
        default: None,
    } = b.g[xm].op.clone()
    else {
        return;
    };
    let tree = tree && cases.len() >= 3 && o != 0;
    let wr = wr.filter(|_| o >= 2);
    if !tree && wr.is_none() {
        return;
    }
    let srcs: Vec<NodeId> = cases.iter().map(|c| c.1).collect();
    // the code of phase ph (phase 0 reads nothing from a ring)
    let mut code = vec![0i128; nph as usize + 1];
    if tree {
        for (k, (ts, _)) in cases.iter().enumerate() {
            for &t in ts {
                let ph = (t - o) as usize;
                debug_assert!(ph >= 1, "a ring read at phase 0");
                code[ph] = k as i128;
            }
        }
    }
    let bits = if tree {
        (usize::BITS - (srcs.len() - 1).leading_zeros()).max(1)
    } else {
        0
    };
    // the codes share the weights' block ROM where that takes no more block RAMs than the
    // weights alone (else they get their LUT ROM)
    let in_word = wr.is_some_and(|(wr, _)| {
        let ww = b.g[wr].width;
        bits == 0
            || crate::estimate::bram18_for(nph as usize, ww + bits)
                <= crate::estimate::bram18_for(nph as usize, ww)
    });
    let word = wr.map(|(wr, wdata)| {
        let (wiv, ww) = (b.ivl(wr), b.g[wr].width);
        let wmask = (1i128 << ww) - 1;
        let data: Vec<i128> = (0..nph as usize)
            .map(|p| (wdata[p] & wmask) | if in_word { code[p] << ww } else { 0 })
            .collect();
        let hi = data.iter().copied().max().unwrap_or(0);
        let rom = phase_rom(
            b,
            (o - 2, nph),
            o - 2,
            data,
            RomStyle::Block,
            hi,
            li,
            label,
            "w",
        );
        let word = b.reg(rom, None, o, format!("{label}_wsr"));
        let w = b.cast(word, 0, Format::q(ww, ww as i32), li, format!("{label}_w"));
        // the weight register reads the block ROM's word: its own ROM is gone (unless DSPs of
        // the same weights share it, and an earlier one took it over)
        b.iv[w.index()] = wiv;
        while matches!(b.g[wr].op, Op::Rom { .. })
            && let Some(e) =
                b.g.edges_directed(wr, petgraph::Direction::Incoming)
                    .next()
                    .map(|e| petgraph::visit::EdgeRef::id(&e))
        {
            b.g.remove_edge(e);
        }
        if matches!(b.g[wr].op, Op::Rom { .. }) {
            b.g[wr].op = Op::Reg { src: w, en: None };
            b.g.add_edge(w, wr, ());
        }
        (word, ww)
    });
    let sel: Vec<NodeId> = match word {
        Some((word, ww)) if in_word => (0..bits)
            .map(|k| {
                b.cast(
                    word,
                    (ww + k) as i32,
                    Format::uq(1, 1),
                    li,
                    format!("{label}_sel{k}"),
                )
            })
            .collect(),
        _ if !tree => vec![],
        _ => {
            // the code ROM, read at tap o + ph − 1: the chain's counter, whose value at tap
            // o + p the ROM registers for tap o + p + 1
            let data: Vec<i128> = (0..nph as usize).map(|p| code[p + 1]).collect();
            let hi = srcs.len() as i128 - 1;
            let style = RomStyle::Distributed;
            let rom = phase_rom(b, (o, nph), o - 1, data, style, hi, li, label, "sel");
            (0..bits)
                .map(|k| {
                    b.cast(
                        rom,
                        k as i32,
                        Format::uq(1, 1),
                        li,
                        format!("{label}_sel{k}"),
                    )
                })
                .collect()
        }
    };
    if !tree {
        return;
    }
    let (iv, w) = (b.ivl(xm), b.g[xm].width);
    // level k pairs the nodes of level k − 1 by code bit k − 1; an odd one passes up (every
    // select is built after those it reads, the root too, so that the estimate sees the tree
    // from its leaves up)
    let mut level = srcs;
    let mut k = 0usize;
    while level.len() > 1 {
        level = level
            .chunks(2)
            .enumerate()
            .map(|(q, c)| match *c {
                [f, t] => b.add_w(
                    Op::Sel { c: sel[k], t, f },
                    iv,
                    w,
                    true,
                    Some(li),
                    o,
                    format!("{label}_s{k}_{q}"),
                ),
                _ => c[0],
            })
            .collect();
        k += 1;
    }
    // the multiplexer node passes the root on (its readers keep reading it)
    let root = level[0];
    while let Some(e) =
        b.g.edges_directed(xm, petgraph::Direction::Incoming)
            .next()
            .map(|e| petgraph::visit::EdgeRef::id(&e))
    {
        b.g.remove_edge(e);
    }
    b.g[xm].op = Op::Mux {
        cases: vec![],
        default: Some(root),
    };
    b.g.add_edge(root, xm, ());
}

/// A ROM of `data` (codes 0..=hi) read at every edge at the address of the phase counter
/// (base, n) (`Op::Phase`: p at tap base + p), the counter's node at cycle `at` and the ROM's at
/// at + 1, so that the word read at tap t comes out at tap t + 1; nodes `{label}_{what}ph` and
/// `{label}_{what}` (`{label}_wsel` for `w`).
#[allow(clippy::too_many_arguments)]
fn phase_rom(
    b: &mut Builder,
    (base, n): (u32, u32),
    at: u32,
    data: Vec<i128>,
    style: RomStyle,
    hi: i128,
    li: usize,
    label: &str,
    what: &str,
) -> NodeId {
    let ph = b.add(
        Op::Phase { base, n },
        (0, n as i128 - 1),
        false,
        Some(li),
        at,
        format!("{label}_{what}ph"),
    );
    let name = if what == "w" { "wsel" } else { what };
    if style == RomStyle::Distributed {
        return super::phase_lut_rom(
            b,
            ph,
            data,
            (0, hi),
            false,
            li,
            format!("{label}_{name}"),
            true,
        );
    }
    b.add(
        Op::Rom {
            addr: ph,
            data,
            en: None,
            style,
            group: None,
        },
        (0, hi),
        false,
        Some(li),
        at + 1,
        format!("{label}_{name}"),
    )
}

/// Which of the `n` inputs of chain layer `li` some DSP reads.
fn reads_of(progs: &[Vec<Option<Slot>>], li: usize, n: usize) -> Vec<bool> {
    let mut read = vec![false; n];
    for s in progs.iter().flatten().flatten() {
        if s.0 == li {
            read[s.2] = true;
        }
    }
    read
}

/// `ring`'s registers: input e of `src` (where `load[e]`) loaded at that tap into the position
/// where its virtual slot is at the next edge, every position taking the value `step`
/// positions on at every edge where it does not load.
fn ring_regs(
    b: &mut Builder,
    ring: &Ring,
    src: &[NodeId],
    load: &[Option<u32>],
    o: u32,
    li: usize,
    name: &str,
) -> Vec<NodeId> {
    let n = ring.n;
    let mut loads: Vec<Vec<(Taps, NodeId)>> = vec![vec![]; n];
    let (mut lo, mut hi) = (0i128, 0i128);
    for (e, t) in load.iter().enumerate() {
        let Some(t) = *t else { continue };
        let v = src[e];
        let iv = b.ivl(v);
        (lo, hi) = (lo.min(iv.0), hi.max(iv.1));
        // a constant (a stand-in for a value nobody reads, or a unit without weights) enters
        // the ring as a constant of its own
        let v = own_const(b, v, li, format!("{name}{e}_k"));
        add_case(&mut loads[ring.pos(e, t + 1 - o)], t, v);
    }
    let riv = (lo, hi);
    let rw = signed_width(lo, hi);
    // the registers hold one vector's values after another: they count as valid from cycle o
    // (each case's source is checked at its own tap, and the DSPs read a value only once it is
    // in), so that the operand select (`ring_select`) is of the DSP's first cycle
    let first = o.saturating_sub(1);
    let muxes: Vec<NodeId> = loads
        .into_iter()
        .enumerate()
        .map(|(p, cases)| {
            b.add_unique(
                Op::Mux {
                    cases,
                    default: None,
                },
                riv,
                rw,
                true,
                Some(li),
                first,
                format!("{name}{p}_m"),
            )
        })
        .collect();
    let regs: Vec<NodeId> = (0..n)
        .map(|p| {
            b.add_unique(
                Op::Reg {
                    src: muxes[p],
                    en: None,
                },
                riv,
                rw,
                true,
                Some(li),
                first + 1,
                format!("{name}{p}"),
            )
        })
        .collect();
    for p in 0..n {
        let nx = regs[(p + ring.step) % n];
        if let Op::Mux { default, .. } = &mut b.g[muxes[p]].op {
            *default = Some(nx);
        }
        b.g.add_edge(nx, muxes[p], ());
    }
    regs
}

/// Layer `li`'s runs appended to the DSP programs `progs` (list scheduling: the DSP whose
/// program is shortest takes the unit that waits least for its inputs, up to an equal share of
/// what is left; inputs in the order they are ready, idle phases until they are). Returns the
/// programs and every unit's runs.
fn schedule_next(
    mut progs: Vec<Vec<Option<Slot>>>,
    li: usize,
    ops2: &[Vec<(usize, i128)>],
    ready2: &[u32],
    o: u32,
    p: usize,
) -> (Vec<Vec<Option<Slot>>>, Vec<Vec<Seg>>) {
    let units = ops2.len();
    let mut segs: Vec<Vec<Seg>> = vec![vec![]; units];
    let mut rem: Vec<Vec<(usize, i128)>> = ops2
        .iter()
        .map(|v| {
            let mut v = v.clone();
            v.sort_by_key(|&(i, _)| (ready2[i], i));
            v
        })
        .collect();
    let mut started = vec![false; units];
    // per unit, max over k ≤ m of (r_k − k), r_k the phase product k of what is left is ready
    // at: placing its first n products from phase t0 leaves max(0, pm[n − 1] − t0) phases idle
    let prefix_max = |v: &[(usize, i128)]| -> Vec<i64> {
        let mut m = i64::MIN;
        v.iter()
            .enumerate()
            .map(|(k, &(i, _))| {
                m = m.max(ready2[i].saturating_sub(o) as i64 - k as i64);
                m
            })
            .collect()
    };
    let mut pm: Vec<Vec<i64>> = rem.iter().map(|v| prefix_max(v)).collect();
    loop {
        let left: Vec<usize> = (0..units).filter(|&j| !rem[j].is_empty()).collect();
        if left.is_empty() {
            break;
        }
        let dsp = (0..p).min_by_key(|&d| (progs[d].len(), d)).unwrap();
        let t0 = progs[dsp].len() as u32;
        // an equal end for every DSP: the phases placed so far (idle ones included) and the
        // products left, shared out
        let left_ops: usize = left.iter().map(|&j| rem[j].len()).sum();
        let placed: usize = progs.iter().map(|pr| pr.len()).sum();
        let share = (placed + left_ops).div_ceil(p).max(1);
        let room = share.saturating_sub(progs[dsp].len());
        let pick = left
            .iter()
            .copied()
            .min_by_key(|&j| {
                let n = if room == 0 {
                    rem[j].len()
                } else {
                    rem[j].len().min(room)
                };
                // the phases left idle placing its first n products from phase t0
                let idle = (pm[j][n - 1] - t0 as i64).max(0);
                (idle, std::cmp::Reverse(rem[j].len()), j)
            })
            .unwrap();
        let n = if room == 0 {
            rem[pick].len()
        } else {
            rem[pick].len().min(room)
        };
        let first = {
            let (i, _) = rem[pick][0];
            let t = t0.max(ready2[i].saturating_sub(o));
            while (progs[dsp].len() as u32) < t {
                progs[dsp].push(None);
            }
            t
        };
        for &(i, w) in &rem[pick][..n] {
            let t = (progs[dsp].len() as u32).max(ready2[i].saturating_sub(o));
            while (progs[dsp].len() as u32) < t {
                progs[dsp].push(None);
            }
            progs[dsp].push(Some((li, pick, i, w)));
        }
        segs[pick].push(Seg {
            dsp,
            first,
            last: progs[dsp].len() as u32 - 1,
            bias: !started[pick],
        });
        started[pick] = true;
        rem[pick].drain(..n);
        pm[pick] = prefix_max(&rem[pick]);
    }
    (progs, segs)
}

/// The products of run `s` of unit j (its slots in the DSP program, in order).
fn run_ops(li: usize, j: usize, progs: &[Vec<Option<Slot>>], s: &Seg) -> Vec<(usize, i128)> {
    progs[s.dsp][s.first as usize..=s.last as usize]
        .iter()
        .flatten()
        .filter(|x| x.0 == li && x.1 == j)
        .map(|x| (x.2, x.3))
        .collect()
}

/// The interval of a table activation's results: its output format's codes.
fn act_rom_iv(a: &crate::model::Activation) -> Iv {
    (a.out.min_raw(), a.out.max_raw())
}

#[cfg(test)]
mod tests {
    use super::super::tests::{Lcg, dense, random_matrix};
    use super::*;

    /// The properties every chain plan has (derived from its definition, not its code).
    fn check_chain_plan(
        ds: &[&Dense],
        needs: &[&[bool]],
        ports: &[usize],
        dsps: usize,
        o: u32,
        pl: &ChainPlan,
    ) {
        let m = ds.len();
        // every needed non-zero product of every layer exactly once, with its weight
        for (li, d) in ds.iter().enumerate() {
            let need = needs[2 * li];
            for j in 0..d.units() {
                for (i, row) in d.w.iter().enumerate() {
                    let n = pl
                        .progs
                        .iter()
                        .flatten()
                        .flatten()
                        .filter(|s| (s.0, s.1, s.2) == (li, j, i))
                        .inspect(|s| assert_eq!(s.3, row[j]))
                        .count();
                    assert_eq!(n, (need[j] && row[j] != 0) as usize, "({li}, {j}, {i})");
                }
            }
        }
        // at most `dsps` DSPs, all busy, all programs nph phases
        assert!(pl.progs.len() <= dsps.max(1));
        let any = pl.ops.iter().flatten().any(|v| !v.is_empty());
        assert_eq!(pl.progs.is_empty(), !any);
        for pr in &pl.progs {
            assert_eq!(pr.len() as u32, pl.nph);
            assert!(pr.iter().any(|s| s.is_some()));
            // each layer's share after the layer before's
            for li in 1..m {
                let before = pr
                    .iter()
                    .rposition(|s| matches!(s, Some((l, ..)) if *l < li));
                let this = pr
                    .iter()
                    .position(|s| matches!(s, Some((l, ..)) if *l == li));
                if let (Some(a), Some(b)) = (before, this) {
                    assert!(a < b);
                }
            }
        }
        assert_eq!(pl.spans.used as usize, pl.progs.len());
        // runs: their slots are the unit's, they do not overlap on a DSP, one starts the sum
        let mut by_dsp: Vec<Vec<(u32, u32)>> = vec![vec![]; pl.progs.len()];
        for li in 0..m {
            for (j, ss) in pl.segs[li].iter().enumerate() {
                for s in ss {
                    let pr = &pl.progs[s.dsp];
                    assert!(s.first <= s.last);
                    for ph in [s.first, s.last] {
                        assert!(matches!(pr[ph as usize], Some((l, u, ..)) if l == li && u == j));
                    }
                    for slot in pr[s.first as usize..=s.last as usize].iter().flatten() {
                        assert_eq!((slot.0, slot.1), (li, j));
                    }
                    by_dsp[s.dsp].push((s.first, s.last));
                }
                let products: usize = ss.iter().map(|s| run_ops(li, j, &pl.progs, s).len()).sum();
                assert_eq!(products, pl.ops[li][j].len());
                if !ss.is_empty() {
                    assert_eq!(
                        ss.iter().filter(|s| s.bias).count(),
                        1,
                        "bias of ({li}, {j})"
                    );
                }
            }
        }
        for runs in &mut by_dsp {
            runs.sort_unstable();
            assert!(runs.windows(2).all(|w| w[0].1 < w[1].0), "overlapping runs");
        }
        assert_eq!(pl.acts.len(), m - 1);
        for (ai, a) in pl.acts.iter().enumerate() {
            let need_a = needs[2 * ai + 1];
            // every live element read once, once its result is ready, one read per port and
            // cycle, on at most `ports` ports
            assert!(a.q <= ports[ai].max(1) && a.port_elems.len() == a.q);
            let mut reads = vec![0; need_a.len()];
            for pe in &a.port_elems {
                assert!(pe.windows(2).all(|w| w[0].1 < w[1].1));
                for &(e, t) in pe {
                    reads[e] += 1;
                    assert!(t >= pl.ready[ai][e], "element {e} read before its result");
                    assert!(a.ready[e] > t);
                }
            }
            for (e, &n) in reads.iter().enumerate() {
                assert_eq!(n, need_a[e] as usize, "element {e}");
            }
            assert_eq!(
                a.live,
                (0..need_a.len()).filter(|&e| need_a[e]).collect::<Vec<_>>()
            );
            // the next layer reads each input once its activation value is out
            for pr in &pl.progs {
                for (ph, s) in pr.iter().enumerate() {
                    if let Some((l, _, i, _)) = s
                        && *l == ai + 1
                    {
                        assert!(a.ready[*i] <= o + ph as u32, "input {i} at phase {ph}");
                    }
                }
            }
        }
        // every layer's results are ready after their runs
        for li in 0..m {
            for (j, ss) in pl.segs[li].iter().enumerate() {
                if let Some(last) = ss.iter().map(|s| s.last).max() {
                    assert!(pl.ready[li][j] > o + last + 2);
                    assert!(pl.spans.ends[2 * li] >= pl.ready[li][j]);
                }
            }
        }
        assert_eq!(pl.spans.ends.len(), 2 * m - 1);
        assert!(pl.spans.ends.windows(2).all(|w| w[0] <= w[1]));
    }

    /// A random chain of `m` dense layers: its matrices and the liveness of every layer's
    /// outputs (an activation's element is needed when some needed unit reads it).
    fn random_chain(r: &mut Lcg, m: usize, case: usize) -> (Vec<Dense>, Vec<Vec<bool>>) {
        let mut widths = vec![1 + r.next(6) as usize];
        for _ in 0..m - 1 {
            widths.push(1 + r.next(8) as usize);
        }
        widths.push(1 + r.next(5) as usize);
        let ds: Vec<Dense> = (0..m)
            .map(|li| {
                let z = r.next(5);
                dense(random_matrix(r, widths[li], widths[li + 1], z))
            })
            .collect();
        let mut needs = vec![vec![]; 2 * m - 1];
        needs[2 * m - 2] = (0..widths[m])
            .map(|j| !case.is_multiple_of(3) || j != 0)
            .collect();
        for li in (1..m).rev() {
            let need_a: Vec<bool> = (0..widths[li])
                .map(|e| (0..widths[li + 1]).any(|j| needs[2 * li][j] && ds[li].w[e][j] != 0))
                .collect();
            needs[2 * li - 1] = need_a.clone();
            needs[2 * li - 2] = need_a;
        }
        (ds, needs)
    }

    #[test]
    fn chain_plan_schedules_every_product_once_in_time() {
        let mut r = Lcg(99);
        for case in 0..40 {
            let (ds, needs) = random_chain(&mut r, 2, case);
            let dsps = 1 + r.next(6) as usize;
            let ports = 1 + r.next(4) as usize;
            let o = r.next(4) as u32;
            let ds: Vec<&Dense> = ds.iter().collect();
            let needs: Vec<&[bool]> = needs.iter().map(|v| &v[..]).collect();
            let n_acts = [needs[1].len()];
            let shift = r.next(3) as u32;
            let late = r.next(2) == 1;
            let pl = chain_plan(
                &ds,
                &needs,
                &n_acts,
                &[ports],
                &[shift],
                &[late],
                dsps,
                o,
                false,
            );
            check_chain_plan(&ds, &needs, &[ports], dsps, o, &pl);
        }
    }

    #[test]
    fn chain_plan_schedules_longer_chains() {
        let mut r = Lcg(7);
        for case in 0..60 {
            let m = 3 + case % 3;
            let (ds, needs) = random_chain(&mut r, m, case);
            let dsps = 1 + r.next(8) as usize;
            let ports: Vec<usize> = (0..m - 1).map(|_| 1 + r.next(4) as usize).collect();
            let o = r.next(4) as u32;
            let ds: Vec<&Dense> = ds.iter().collect();
            let needs: Vec<&[bool]> = needs.iter().map(|v| &v[..]).collect();
            let n_acts: Vec<usize> = (0..m - 1).map(|ai| needs[2 * ai + 1].len()).collect();
            let shifts: Vec<u32> = ports.iter().map(|_| r.next(3) as u32).collect();
            let late: Vec<bool> = ports.iter().map(|_| r.next(2) == 1).collect();
            let pl = chain_plan(&ds, &needs, &n_acts, &ports, &shifts, &late, dsps, o, false);
            check_chain_plan(&ds, &needs, &ports, dsps, o, &pl);
        }
    }

    /// The ring properties of a ring plan: every product read where the ring has its input,
    /// inside the DSP's window, once the input is in the ring.
    fn check_rings(ds: &[&Dense], o: u32, pl: &ChainPlan) {
        let rings = pl.rings.as_ref().expect("a ring plan has rings");
        assert_eq!(rings.len(), ds.len());
        for (li, r) in rings.iter().enumerate() {
            assert_eq!(r.n, ds[li].w.len().max(1));
            assert!(r.step >= 1 && r.window >= r.step && r.window <= r.n);
            assert_eq!(r.start.len(), pl.progs.len());
        }
        for (dk, pr) in pl.progs.iter().enumerate() {
            for (ph, s) in pr.iter().enumerate() {
                let Some((li, _, i, _)) = *s else { continue };
                let r = &rings[li];
                let ph = ph as u32;
                // the position of element i, from the rotation's definition
                let pos = (i as i64 - (r.step as i64) * ph as i64).rem_euclid(r.n as i64) as usize;
                assert_eq!(r.pos(i, ph), pos);
                let off = (pos + r.n - r.start[dk]) % r.n;
                assert!(
                    off < r.window,
                    "layer {li} input {i} outside DSP {dk}'s window"
                );
                // in the ring: the first layer's from phase 1, the others' after their value
                let from = if li == 0 {
                    o + 1
                } else {
                    pl.acts[li - 1].ready[i] + 1
                };
                assert!(o + ph >= from, "layer {li} input {i} read at phase {ph}");
            }
        }
    }

    #[test]
    fn ring_plans_schedule_every_product_once_in_its_window() {
        let mut r = Lcg(31);
        for case in 0..80 {
            let m = 2 + case % 3;
            let (ds, needs) = random_chain(&mut r, m, case);
            let dsps = 1 + r.next(8) as usize;
            let ports: Vec<usize> = (0..m - 1).map(|_| 1 + r.next(4) as usize).collect();
            let o = 1 + r.next(4) as u32;
            let ds: Vec<&Dense> = ds.iter().collect();
            let needs: Vec<&[bool]> = needs.iter().map(|v| &v[..]).collect();
            let n_acts: Vec<usize> = (0..m - 1).map(|ai| needs[2 * ai + 1].len()).collect();
            let shifts: Vec<u32> = ports.iter().map(|_| r.next(3) as u32).collect();
            let late: Vec<bool> = ports.iter().map(|_| r.next(2) == 1).collect();
            let pl = chain_plan(&ds, &needs, &n_acts, &ports, &shifts, &late, dsps, o, true);
            check_chain_plan(&ds, &needs, &ports, dsps, o, &pl);
            check_rings(&ds, o, &pl);
        }
    }

    #[test]
    fn ring_plan_skips_zero_weights() {
        // 64 → 32 → 8 with half the weights zero on 8 DSPs: the products (1 024 + 128) come
        // within a third of the equal share, where a ring that takes every input in turn
        // (zero weights included) needs 2 304 ÷ 8 = 288 phases
        let mut r = Lcg(5);
        let d1 = dense(random_matrix(&mut r, 64, 32, 5));
        let d2 = dense(random_matrix(&mut r, 32, 8, 5));
        let n1 = [true; 32];
        let n2 = [true; 8];
        let needs: [&[bool]; 3] = [&n1, &n1, &n2];
        let pl = chain_plan(
            &[&d1, &d2],
            &needs,
            &[32],
            &[32],
            &[0],
            &[false],
            8,
            1,
            true,
        );
        check_chain_plan(&[&d1, &d2], &needs, &[32], 8, 1, &pl);
        check_rings(&[&d1, &d2], 1, &pl);
        let products: usize = pl.ops.iter().flatten().map(Vec::len).sum();
        let share = products.div_ceil(8) as u32;
        assert!(
            pl.nph * 3 <= share * 4 + 3 * 24,
            "{} phases for {products} products",
            pl.nph
        );
    }

    #[test]
    fn chain_plan_overlaps_the_layers() {
        // 4 → 4 → 1 on 2 DSPs and 2 ports: the second layer starts before the first one's
        // last result, and the DSPs are never both idle for long
        let d1 = dense(vec![vec![1, 2, 3, 4]; 4]);
        let d2 = dense(vec![vec![1]; 4]);
        let need = [true; 4];
        let needs: [&[bool]; 3] = [&need, &need, &[true]];
        let pl = chain_plan(&[&d1, &d2], &needs, &[4], &[2], &[0], &[false], 2, 1, false);
        check_chain_plan(&[&d1, &d2], &needs, &[2], 2, 1, &pl);
        assert_eq!(pl.progs.len(), 2);
        // 16 first-layer products on 2 DSPs: 8 phases each
        assert!(
            pl.progs
                .iter()
                .all(|p| p[..8].iter().all(|s| matches!(s, Some((0, ..)))))
        );
        // units 0 and 2 are done at o + 3 + 3, read at once on the two ports; units 1 and 3 at
        // o + 7 + 3
        assert_eq!(pl.ready[0], vec![7, 11, 7, 11]);
        assert_eq!(pl.spans.first_read[0], 7);
        assert_eq!(pl.spans.ends[0], 11);
        // the second layer's first products (inputs 0 and 2, out at 9) start before the first
        // layer's last result, on both DSPs
        assert_eq!(pl.acts[0].ready, vec![9, 12, 9, 12]);
        assert_eq!(pl.spans.first[1], 9);
        assert_eq!(pl.segs[1][0].len(), 2);
    }

    #[test]
    fn chain_plan_overlaps_three_layers() {
        // 4 → 4 → 4 → 1 on 2 DSPs: the third layer starts before the second one's last result
        let d1 = dense(vec![vec![1, 2, 3, 4]; 4]);
        let d2 = dense(vec![vec![1, 1, 1, 1]; 4]);
        let d3 = dense(vec![vec![1]; 4]);
        let need = [true; 4];
        let needs: [&[bool]; 5] = [&need, &need, &need, &need, &[true]];
        let pl = chain_plan(
            &[&d1, &d2, &d3],
            &needs,
            &[4, 4],
            &[2, 2],
            &[0, 0],
            &[false, false],
            2,
            1,
            false,
        );
        check_chain_plan(&[&d1, &d2, &d3], &needs, &[2, 2], 2, 1, &pl);
        assert_eq!(pl.progs.len(), 2);
        assert!(pl.spans.first[2] < pl.spans.ends[2]);
        // 36 products on 2 DSPs: within a few idle phases of 18 per DSP
        assert!(pl.nph <= 18 + 8, "{} phases", pl.nph);
    }
}
