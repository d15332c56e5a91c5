//! Two dense layers and the activation between them on one pool of DSP48 MAC units.
//!
//! Every DSP runs one program: first its share of the first layer's products, then, on the same
//! multiplier and accumulator, its share of the second layer's. The activation does not wait
//! for the whole first layer: each unit's result goes through one of a few table read ports (or,
//! for a logic activation such as relu, its own clamp and cast) as soon as its last product is
//! in, and the second layer's programs read each input only once its activation is out (inputs
//! ordered by the time they are ready, an idle phase where none is). The layers overlap, and the
//! DSPs are busy from the first layer's first product to the second layer's last.

use super::*;

/// One phase of a DSP program: (layer of the pair (0 or 1), unit, input, weight).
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
    let (Some(l1), Some(la), Some(l2)) = (
        net.layers.get(k),
        net.layers.get(k + 1),
        net.layers.get(k + 2),
    ) else {
        return false;
    };
    let (LayerKind::Dense(d1), LayerKind::Act(_), LayerKind::Dense(d2)) =
        (&l1.kind, &la.kind, &l2.kind)
    else {
        return false;
    };
    d1.acc_auto && d2.acc_auto && unit_arith(l1, d1).prod_shift == unit_arith(l2, d2).prod_shift
}

/// The programs of a chain (dense, table activation, dense on one DSP pool): which DSP does
/// which product at which phase (phase p at tap o + p), which read port looks up which first-
/// layer result when, and when every result is ready. Plain data, decided from the weights
/// and the liveness alone (`chain_plan`); `dense_chain` builds it.
#[derive(Debug, Clone)]
struct ChainPlan {
    /// Every needed unit's non-zero products, per layer of the pair.
    ops: [Vec<Vec<(usize, i128)>>; 2],
    /// The DSP programs (DSPs without a product dropped), all `nph` phases long.
    progs: Vec<Vec<Option<Slot>>>,
    /// The runs of every unit of each layer of the pair.
    segs: [Vec<Vec<Seg>>; 2],
    /// When each first-layer result is ready.
    #[cfg_attr(not(test), allow(dead_code))]
    ready1: Vec<u32>,
    /// The activation's elements somebody reads.
    #[cfg_attr(not(test), allow(dead_code))]
    live_a: Vec<usize>,
    /// Read ports.
    q: usize,
    /// Per read port: (element, read tap), in time order.
    port_elems: Vec<Vec<(usize, u32)>>,
    /// When each activation value is ready for the second layer.
    #[cfg_attr(not(test), allow(dead_code))]
    ready2: Vec<u32>,
    /// Phases per vector (every program's length).
    nph: u32,
    spans: ChainSpans,
}

/// The cycles the reports give the chain's three layers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct ChainSpans {
    /// The first layer's last result, the activation's, the second layer's.
    end1: u32,
    enda: u32,
    end2: u32,
    /// The first and the last table read.
    first_read: u32,
    last_read: u32,
    /// The second layer's first product.
    first2: u32,
    /// DSPs with a product.
    used: u32,
}

/// The chain's plan for dense layers `ds` with `needs` = (the first layer's outputs, the
/// activation's, the second layer's), an activation of `n_act` elements, at most `dsps` DSPs
/// and `ports` table read ports whose reads come out `shift` cycles later than the next
/// (`Builder::port_shift`), starting at cycle `o`.
fn chain_plan(
    ds: [&Dense; 2],
    needs: [&[bool]; 3],
    n_act: usize,
    dsps: usize,
    ports: usize,
    o: u32,
    shift: u32,
) -> ChainPlan {
    let [d1, d2] = ds;
    let [need1, need_a, need2] = needs;
    // every unit's non-zero products
    let ops_of = |d: &Dense, need: &[bool]| -> Vec<Vec<(usize, i128)>> {
        (0..d.units())
            .map(|j| if need[j] { d.unit_weights(j) } else { vec![] })
            .collect()
    };
    let ops1 = ops_of(d1, need1);
    let ops2 = ops_of(d2, need2);
    let nz1: usize = ops1.iter().map(|v| v.len()).sum();
    let nz2: usize = ops2.iter().map(|v| v.len()).sum();
    let working = ops1.iter().chain(&ops2).filter(|v| !v.is_empty()).count();
    let p = dsps.clamp(1, (nz1 + nz2).max(1)).min(working.max(1) * 4);

    // ---- the first layer: equal shares, units longest first, split where a share ends ----
    let mut progs: Vec<Vec<Option<Slot>>> = vec![vec![]; p];
    let mut segs: [Vec<Vec<Seg>>; 2] = [vec![vec![]; d1.units()], vec![vec![]; d2.units()]];
    let mut order1: Vec<usize> = (0..d1.units()).filter(|&j| !ops1[j].is_empty()).collect();
    order1.sort_by_key(|&j| (std::cmp::Reverse(ops1[j].len()), j));
    let share1 = nz1.div_ceil(p).max(1);
    {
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
    let ready1: Vec<u32> = (0..d1.units()).map(|j| ready_of(o, &segs[0][j])).collect();

    // ---- the activation: each result through the first free read port once it is ready ----
    let live_a: Vec<usize> = (0..n_act).filter(|&e| need_a[e]).collect();
    let q = ports.clamp(1, live_a.len().max(1));
    let mut by_ready = live_a.clone();
    by_ready.sort_by_key(|&e| (ready1[e], e));
    let mut port_free = vec![0u32; q];
    // per port: (element, read tap) in time order
    let mut port_elems: Vec<Vec<(usize, u32)>> = vec![vec![]; q];
    for &e in &by_ready {
        let (pq, s) = (0..q)
            .map(|pq| (pq, port_free[pq].max(ready1[e])))
            .min_by_key(|&(pq, s)| (s, pq))
            .unwrap();
        port_free[pq] = s + 1;
        port_elems[pq].push((e, s));
    }
    let mut ready2 = vec![o; n_act];
    for pe in &port_elems {
        for (n, &(e, s)) in pe.iter().enumerate() {
            ready2[e] = shift + if n + 1 == pe.len() { s + 1 } else { s + 2 };
        }
    }

    // ---- the second layer: on the DSP that is free first, the unit that waits least ----
    // Tried twice: as the first layer left the DSPs, and with every DSP starting the second
    // layer no earlier than the first layer's share (a DSP left with less of the first layer
    // starts early, its inputs are not ready yet, and it takes more than its share); the
    // shorter program is kept.
    let (progs, segs2) = {
        let mut padded = progs.clone();
        for pr in &mut padded {
            if pr.len() < share1 {
                pr.resize(share1, None);
            }
        }
        let a = schedule_second(progs, &ops2, &ready2, o, p);
        let b = schedule_second(padded, &ops2, &ready2, o, p);
        let len = |x: &(Vec<Vec<Option<Slot>>>, Vec<Vec<Seg>>)| {
            x.0.iter().map(|pr| pr.len()).max().unwrap_or(0)
        };
        if len(&b) < len(&a) { b } else { a }
    };
    segs[1] = segs2;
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
    let mut progs: Vec<Vec<Option<Slot>>> = keep.iter().map(|&k| progs[k].clone()).collect();
    let nph = progs.iter().map(|p| p.len()).max().unwrap_or(1).max(1) as u32;
    for pr in &mut progs {
        pr.resize(nph as usize, None);
    }

    let end1 = (0..d1.units())
        .filter(|&j| !segs[0][j].is_empty())
        .map(|j| ready1[j])
        .max()
        .unwrap_or(o);
    let enda = live_a
        .iter()
        .map(|&e| ready2[e])
        .max()
        .unwrap_or(end1)
        .max(end1);
    let end2 = (0..d2.units())
        .filter(|&j| !segs[1][j].is_empty())
        .map(|j| ready_of(o, &segs[1][j]))
        .max()
        .unwrap_or(enda)
        .max(enda);
    let first_read = port_elems
        .iter()
        .filter_map(|pe| pe.first().map(|e| e.1))
        .min()
        .unwrap_or(end1);
    let last_read = port_elems
        .iter()
        .filter_map(|pe| pe.last().map(|e| e.1))
        .max()
        .unwrap_or(end1);
    let first2 = segs[1]
        .iter()
        .flatten()
        .map(|s| o + s.first)
        .min()
        .unwrap_or(o);
    let used = progs
        .iter()
        .filter(|pr| pr.iter().any(|s| s.is_some()))
        .count() as u32;
    ChainPlan {
        ops: [ops1, ops2],
        progs,
        segs,
        ready1,
        live_a,
        q,
        port_elems,
        ready2,
        nph,
        spans: ChainSpans {
            end1,
            enda,
            end2,
            first_read,
            last_read,
            first2,
            used,
        },
    }
}

#[allow(clippy::too_many_arguments)]
pub(super) fn dense_chain(
    b: &mut Builder,
    net: &Network,
    k: usize,
    x: &[NodeId],
    o: u32,
    dsps: usize,
    ports: usize,
    block: bool,
    needed: &[Vec<bool>],
) -> Result<Vec<(Vec<NodeId>, LayerPlan)>> {
    if !chainable(net, k) {
        return Err(Error::new(
            ErrorKind::Hardware,
            format!("internal: layers {k}..{} cannot share DSPs", k + 2),
        ));
    }
    let (l1, la, l2) = (&net.layers[k], &net.layers[k + 1], &net.layers[k + 2]);
    let (LayerKind::Dense(d1), LayerKind::Act(act), LayerKind::Dense(d2)) =
        (&l1.kind, &la.kind, &l2.kind)
    else {
        unreachable!()
    };
    let (need1, need2) = (&needed[k + 1], &needed[k + 3]);
    let ds = [d1, d2];
    let ls = [l1, l2];
    let uas = [unit_arith(l1, d1), unit_arith(l2, d2)];
    let prod_shift = uas[0].prod_shift;
    let (li1, lia, li2) = (l1.index, la.index, l2.index);
    // the read ports' registers, from the reads a port makes at most and the widest result
    // (an exact function's ROM covers at most the results' codes)
    let size = match &act.func {
        crate::model::ActFunc::Table(t) => Some(t.size),
        crate::model::ActFunc::Exact(_) => Some(1usize << d1.result.bits.min(16)),
        _ => None,
    };
    let shift = size.map_or(0, |size| {
        let live = needed[k + 2].iter().filter(|n| **n).count().max(1);
        let reads = live.div_ceil(ports.clamp(1, live));
        let w = d1.result.bits + u32::from(!d1.result.signed);
        b.port_shift(reads, w, size, block)
    });
    let plan = chain_plan(
        [d1, d2],
        [need1, &needed[k + 2], need2],
        la.n_in,
        dsps,
        ports,
        o,
        shift,
    );
    let [ops1, ops2] = &plan.ops;
    let (progs, segs, port_elems) = (&plan.progs, &plan.segs, &plan.port_elems);
    let (p, q, nph) = (progs.len(), plan.q, plan.nph);

    // ---- intervals ----
    let x1iv = |b: &Builder, i: usize| b.ivl(x[i]);
    let table = act_rom_iv(act);
    let xiv_all = {
        let mut lo = 0i128;
        let mut hi = 0i128;
        for pr in progs {
            for s in pr.iter().flatten() {
                let v = if s.0 == 0 { x1iv(b, s.2) } else { table };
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
            let v = if li == 0 { x1iv(b, i) } else { table };
            let (p0, p1) = ((w * v.0) << prod_shift, (w * v.1) << prod_shift);
            lo += p0.min(p1);
            hi += p0.max(p1);
        }
        (lo, hi)
    };
    let all_ops = [&ops1, &ops2];

    // ---- the DSPs ----
    let phase = b.add(
        Op::Phase { base: o, n: nph },
        (0, nph as i128 - 1),
        false,
        Some(li1),
        o,
        format!("{}_phase", l1.name),
    );
    let mut xms = Vec::with_capacity(p);
    let mut accs = Vec::with_capacity(p);
    let mut casts = Vec::with_capacity(p);
    for (dk, prog) in progs.iter().enumerate() {
        let label = format!("{}_{}_d{dk}", l1.name, l2.name);
        let mut xcases: Vec<(Taps, NodeId)> = Vec::new();
        for (ph, s) in prog.iter().enumerate() {
            if let Some((0, _, i, _)) = s {
                add_case(&mut xcases, o + ph as u32, x[*i]);
            }
        }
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
        let prod = dsp_product(b, phase, wdata, xr, xiv_all, li1, o, &label);
        // the accumulator holds every run's partial sum and every split unit's full sum
        let (mut lo, mut hi) = (0i128, 0i128);
        for li in 0..2 {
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
        for li in 0..2 {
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
        let c1 = b.cast(acc, uas[0].f, d1.result, li1, format!("{label}_r1"));
        let c2 = b.cast(acc, uas[1].f, d2.result, li2, format!("{label}_r2"));
        xms.push(xm);
        accs.push(acc);
        casts.push([c1, c2]);
    }

    // ---- each layer's results, registered when their last product is in ----
    let results = |b: &mut Builder, li: usize| -> Vec<NodeId> {
        let (l, d) = (ls[li], ds[li]);
        let need = if li == 0 { need1 } else { need2 };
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
    let y1 = results(b, 0);

    // ---- the activation: through its table's read ports, or each element's own logic ----
    let rom = act_rom(b, la, act, &y1, &needed[k + 2])?;
    let logic = rom.is_none();
    let out = act.out;
    let mut ya: Vec<Option<NodeId>> = vec![None; la.n_in];
    if let Some((data, index)) = rom {
        let oiv = data
            .iter()
            .fold((i128::MAX, i128::MIN), |a, &v| (a.0.min(v), a.1.max(v)));
        for (pq, pe) in port_elems.iter().enumerate() {
            if pe.is_empty() {
                continue;
            }
            let reads: Vec<(NodeId, u32)> = pe.iter().map(|&(e, s)| (y1[e], s)).collect();
            let rom = table_port(
                b, &reads, &index, &data, oiv, out, block, pq, lia, &la.name, shift,
            );
            for (n, &(e, s)) in pe.iter().enumerate() {
                let last = n + 1 == pe.len();
                ya[e] = Some(b.stage(rom, last, s + 1 + shift, format!("{}_y{e}", la.name)));
            }
        }
        b.rom_groups += rules::bram_groups(q);
        if oiv.0 < table.0 || oiv.1 > table.1 {
            return Err(Error::new(
                ErrorKind::Hardware,
                format!("internal: {} table outside its format", la.name),
            ));
        }
    } else {
        // registered at the tap a read port would have read it (one cycle, as a table's)
        for pe in port_elems {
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

    // ---- the second layer's operands join each DSP's input multiplexer ----
    for (dk, prog) in progs.iter().enumerate() {
        let xm = xms[dk];
        let mut add: Vec<(Taps, NodeId)> = Vec::new();
        for (ph, s) in prog.iter().enumerate() {
            if let Some((1, _, i, _)) = s {
                add_case(&mut add, o + ph as u32, ya[*i]);
            }
        }
        for (_, src) in &add {
            b.g.add_edge(*src, xm, ());
        }
        if let Op::Mux { cases, .. } = &mut b.g[xm].op {
            cases.extend(add);
        }
    }
    let y2 = results(b, 1);

    // ---- reports ----
    let sp = plan.spans;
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
    let first_read = sp.first_read.min(sp.enda);
    Ok(vec![
        (
            y1,
            mk(
                l1,
                Binding::DspMac,
                nph,
                used,
                used,
                o,
                sp.end1,
                d1.result.bits,
            ),
        ),
        (
            ya,
            mk(
                la,
                if logic {
                    Binding::Logic
                } else {
                    Binding::rom(block)
                },
                sp.last_read + 1 - first_read.min(sp.last_read),
                q as u32,
                0,
                sp.end1.min(first_read),
                sp.enda,
                out.bits,
            ),
        ),
        (
            y2,
            mk(
                l2,
                Binding::DspMac,
                nph,
                used,
                used,
                sp.first2.min(sp.end2),
                sp.end2,
                d2.result.bits,
            ),
        ),
    ])
}

/// The second layer's runs appended to the DSP programs `progs` (list scheduling: the DSP whose
/// program is shortest takes the unit that waits least for its inputs, up to an equal share of
/// what is left; inputs in the order they are ready, idle phases until they are). Returns the
/// programs and every unit's runs.
fn schedule_second(
    mut progs: Vec<Vec<Option<Slot>>>,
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
        // phases needed to place the first `n` products of unit j from phase t0
        let place = |j: usize, n: usize| -> u32 {
            let mut t = t0;
            for &(i, _) in &rem[j][..n] {
                t = t.max(ready2[i].saturating_sub(o));
                t += 1;
            }
            t - t0
        };
        let pick = left
            .iter()
            .copied()
            .min_by_key(|&j| {
                let n = if room == 0 {
                    rem[j].len()
                } else {
                    rem[j].len().min(room)
                };
                let idle = place(j, n) - n as u32;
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
            progs[dsp].push(Some((1, pick, i, w)));
        }
        segs[pick].push(Seg {
            dsp,
            first,
            last: progs[dsp].len() as u32 - 1,
            bias: !started[pick],
        });
        started[pick] = true;
        rem[pick].drain(..n);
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
    #[allow(clippy::too_many_arguments)]
    fn check_chain_plan(
        d1: &Dense,
        d2: &Dense,
        needs: [&[bool]; 3],
        dsps: usize,
        ports: usize,
        o: u32,
        pl: &ChainPlan,
    ) {
        let ds = [d1, d2];
        let [need1, need_a, need2] = needs;
        // every needed non-zero product of both layers exactly once, with its weight
        for (li, (d, need)) in ds.iter().zip([need1, need2]).enumerate() {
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
            // the first layer's share first, then the second layer's
            let l1_last = pr.iter().rposition(|s| matches!(s, Some((0, ..))));
            let l2_first = pr.iter().position(|s| matches!(s, Some((1, ..))));
            if let (Some(a), Some(b)) = (l1_last, l2_first) {
                assert!(a < b);
            }
        }
        assert_eq!(pl.spans.used as usize, pl.progs.len());
        // runs: their slots are the unit's, they do not overlap on a DSP, one starts the sum
        let mut by_dsp: Vec<Vec<(u32, u32)>> = vec![vec![]; pl.progs.len()];
        for li in 0..2 {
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
        // the table: every live element read once, once its result is ready, one read per port
        // and cycle, on at most `ports` ports
        assert!(pl.q <= ports.max(1) && pl.port_elems.len() == pl.q);
        let mut reads = vec![0; need_a.len()];
        for pe in &pl.port_elems {
            assert!(pe.windows(2).all(|w| w[0].1 < w[1].1));
            for &(e, t) in pe {
                reads[e] += 1;
                assert!(t >= pl.ready1[e], "element {e} read before its result");
                assert!(pl.ready2[e] > t);
            }
        }
        for (e, &n) in reads.iter().enumerate() {
            assert_eq!(n, need_a[e] as usize, "element {e}");
        }
        assert_eq!(
            pl.live_a,
            (0..need_a.len()).filter(|&e| need_a[e]).collect::<Vec<_>>()
        );
        // the second layer reads each input once its table value is out
        for pr in &pl.progs {
            for (ph, s) in pr.iter().enumerate() {
                if let Some((1, _, i, _)) = s {
                    assert!(pl.ready2[*i] <= o + ph as u32, "input {i} at phase {ph}");
                }
            }
        }
        // the first layer's results are ready after their runs
        for (j, ss) in pl.segs[0].iter().enumerate() {
            if let Some(last) = ss.iter().map(|s| s.last).max() {
                assert!(pl.ready1[j] > o + last + 2);
                assert!(pl.spans.end1 >= pl.ready1[j]);
            }
        }
        assert!(pl.spans.end1 <= pl.spans.enda && pl.spans.enda <= pl.spans.end2);
    }

    #[test]
    fn chain_plan_schedules_every_product_once_in_time() {
        let mut r = Lcg(99);
        for case in 0..40 {
            let n_in = 1 + r.next(6) as usize;
            let hidden = 1 + r.next(8) as usize;
            let n_out = 1 + r.next(5) as usize;
            let z1 = r.next(5);
            let d1 = dense(random_matrix(&mut r, n_in, hidden, z1));
            let z2 = r.next(5);
            let d2 = dense(random_matrix(&mut r, hidden, n_out, z2));
            // the activation's element e is needed when some needed output reads it
            let need2: Vec<bool> = (0..n_out).map(|j| case % 3 != 0 || j != 0).collect();
            let need_a: Vec<bool> = (0..hidden)
                .map(|e| (0..n_out).any(|j| need2[j] && d2.w[e][j] != 0))
                .collect();
            let dsps = 1 + r.next(6) as usize;
            let ports = 1 + r.next(4) as usize;
            let o = r.next(4) as u32;
            let shift = r.next(3) as u32;
            let pl = chain_plan(
                [&d1, &d2],
                [&need_a, &need_a, &need2],
                hidden,
                dsps,
                ports,
                o,
                shift,
            );
            check_chain_plan(&d1, &d2, [&need_a, &need_a, &need2], dsps, ports, o, &pl);
        }
    }

    #[test]
    fn chain_plan_overlaps_the_layers() {
        // 4 → 4 → 1 on 2 DSPs and 2 ports: the second layer starts before the first one's
        // last result, and the DSPs are never both idle for long
        let d1 = dense(vec![vec![1, 2, 3, 4]; 4]);
        let d2 = dense(vec![vec![1]; 4]);
        let need = [true; 4];
        let pl = chain_plan([&d1, &d2], [&need, &need, &[true]], 4, 2, 2, 1, 0);
        check_chain_plan(&d1, &d2, [&need, &need, &[true]], 2, 2, 1, &pl);
        assert_eq!(pl.progs.len(), 2);
        // 16 first-layer products on 2 DSPs: 8 phases each
        assert!(
            pl.progs
                .iter()
                .all(|p| p[..8].iter().all(|s| matches!(s, Some((0, ..)))))
        );
        // units 0 and 2 are done at o + 3 + 3, read at once on the two ports; units 1 and 3 at
        // o + 7 + 3
        assert_eq!(pl.ready1, vec![7, 11, 7, 11]);
        assert_eq!(pl.spans.first_read, 7);
        assert_eq!(pl.spans.end1, 11);
        // the second layer's first products (inputs 0 and 2, out at 9) start before the first
        // layer's last result, on both DSPs
        assert_eq!(pl.ready2, vec![9, 12, 9, 12]);
        assert_eq!(pl.spans.first2, 9);
        assert_eq!(pl.segs[1][0].len(), 2);
    }
}
