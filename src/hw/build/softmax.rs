//! A softmax layer (model format: softmax) as a pipeline, one step a cycle: the maximum
//! (`stable`: a comparison tree) and each element's distance to it, the exp table read by the
//! top bits of each index, the sum as a tree of saturating adders in the pairing of
//! `nnet::reduce`, the inverse table read by the top bits of the sum, and one product per
//! element cast to the output format.

use super::*;
use crate::model::Softmax;

/// `v` (valid at cycle `from`) carried by registers to cycle `to`.
fn delay(b: &mut Builder, mut v: NodeId, from: u32, to: u32, label: &str) -> NodeId {
    for c in from..to {
        v = b.reg(v, Some(vec![c]), c + 1, format!("{label}_d{}", c + 1));
    }
    v
}

/// The unsigned number of the top `k` bits of `src`, a code of `fmt` (wiring), read at cycle `c`.
fn top_bits(
    b: &mut Builder,
    src: NodeId,
    fmt: &Format,
    k: u32,
    c: u32,
    li: usize,
    label: String,
) -> NodeId {
    b.add_w(
        Op::Cast {
            src,
            from_frac: (fmt.bits - k) as i32,
            fmt: Format::uq(k, k as i32),
        },
        (0, (1i128 << k) - 1),
        k,
        false,
        Some(li),
        c,
        label,
    )
}

fn hull(b: &Builder, v: &[NodeId]) -> Iv {
    v.iter().fold((i128::MAX, i128::MIN), |a, &n| {
        let i = b.ivl(n);
        (a.0.min(i.0), a.1.max(i.1))
    })
}

/// The adder tree of the sum: `nnet::reduce`'s pairing, each partial sum cast to A and
/// registered; a shallower operand waits in registers for the deeper one.
fn sum_tree(
    b: &mut Builder,
    sm: &Softmax,
    e: &[NodeId],
    li: usize,
    label: &str,
    adders: &mut u32,
) -> NodeId {
    let pair = |b: &mut Builder, x: NodeId, y: NodeId, adders: &mut u32| -> NodeId {
        let c = b.cycle(x).max(b.cycle(y));
        let (cx, cy) = (b.cycle(x), b.cycle(y));
        let x = delay(b, x, cx, c, &format!("{label}_s{}", x.index()));
        let y = delay(b, y, cy, c, &format!("{label}_s{}", y.index()));
        let (ix, iy) = (b.ivl(x), b.ivl(y));
        let add = b.add(
            Op::Add {
                terms: vec![
                    Term {
                        src: x,
                        shift: 0,
                        neg: false,
                    },
                    Term {
                        src: y,
                        shift: 0,
                        neg: false,
                    },
                ],
            },
            (ix.0 + iy.0, ix.1 + iy.1),
            true,
            Some(li),
            c,
            format!("{label}_sum{}", *adders),
        );
        let s = b.cast(
            add,
            sm.acc.frac(),
            sm.acc,
            li,
            format!("{label}_sum{}_a", *adders),
        );
        *adders += 1;
        b.reg(
            s,
            Some(vec![c]),
            c + 1,
            format!("{label}_sum{}_q", *adders - 1),
        )
    };
    crate::model::reduce(e, &mut |x, y| pair(b, x, y, adders))
}

/// A read of a softmax table at `addr` (valid at its cycle): registered, and in block RAM a
/// fabric register more for the late data.
#[allow(clippy::too_many_arguments)]
fn table_read(
    b: &mut Builder,
    addr: NodeId,
    data: &[i128],
    fmt: &Format,
    group: Option<u32>,
    li: usize,
    label: String,
) -> NodeId {
    let c = b.cycle(addr);
    let iv = data
        .iter()
        .fold((i128::MAX, i128::MIN), |a, &v| (a.0.min(v), a.1.max(v)));
    let rom = b.add_unique(
        Op::Rom {
            addr,
            data: data.to_vec(),
            en: Some(vec![c]),
            style: if group.is_some() {
                RomStyle::Block
            } else {
                RomStyle::Distributed
            },
            group,
        },
        iv,
        fmt.bits,
        fmt.signed,
        Some(li),
        c + 1,
        format!("{label}_rom"),
    );
    if group.is_some() {
        b.reg(rom, None, c + 2, format!("{label}_q"))
    } else {
        rom
    }
}

/// The product `a · r` as logic: for each bit k of r the partial product `a` or 0 (a 2:1
/// multiplexer a bit), weighted 2^k (−2^k for a signed r's top bit), summed by `adder_tree`,
/// registered where the delay model says and at the end. `sinks`: the operand nets' readers.
fn lut_product(
    b: &mut Builder,
    a: NodeId,
    r: NodeId,
    sinks: usize,
    li: usize,
    label: &str,
    adders: &mut u32,
) -> NodeId {
    let c = b.cycle(a).max(b.cycle(r));
    let (wr, signed) = (b.g[r].width, b.g[r].signed);
    let aiv = b.ivl(a);
    let zero = b.konst(0, Some(li), format!("{label}_zero"));
    let arr = b.dev.t_lut + b.dev.fanout(sinks.max(wr as usize));
    let leaves: Vec<(Term, f64)> = (0..wr)
        .map(|k| {
            let bit = b.add_w(
                Op::Cast {
                    src: r,
                    from_frac: k as i32,
                    fmt: Format::uq(1, 1),
                },
                (0, 1),
                1,
                false,
                Some(li),
                c,
                format!("{label}_r{k}"),
            );
            let pp = b.add(
                Op::Sel {
                    c: bit,
                    t: a,
                    f: zero,
                },
                (aiv.0.min(0), aiv.1.max(0)),
                true,
                Some(li),
                c,
                format!("{label}_pp{k}"),
            );
            let t = Term {
                src: pp,
                shift: k,
                neg: signed && k + 1 == wr,
            };
            (t, arr)
        })
        .collect();
    let (p, _, _) = adder_tree(b, leaves, li, label, None, adders);
    let cp = b.cycle(p);
    b.reg(p, None, cp + 1, format!("{label}_q"))
}

/// `dsp_products`: the products e_i · r on DSP slices (a `Mul` each), or else as shift-add
/// logic (one partial product a bit of r, summed by an adder tree pipelined by the delay model).
#[allow(clippy::too_many_arguments)]
pub(super) fn softmax(
    b: &mut Builder,
    l: &Layer,
    sm: &Softmax,
    x: &[NodeId],
    o: u32,
    block: bool,
    dsp_products: bool,
    need: &[bool],
) -> Result<(Vec<NodeId>, LayerPlan)> {
    let (li, n, name) = (l.index, l.n_in, l.name.as_str());
    let xf = l.in_fmt;
    let mut plan = logic_plan(l, n as u32, 0, o, 0, 0, l.out_fmt.bits);
    plan.binding = Binding::rom(block);
    if !need.iter().any(|&v| v) {
        let outs = (0..n)
            .map(|e| unused(b, li, format!("{name}_y{e}")))
            .collect();
        return Ok((outs, plan));
    }
    let mut adders = 0u32;
    // the exp table's index of each element, and the cycle it is valid
    let idx: Vec<NodeId> = if sm.stable {
        // the maximum: a tree of comparisons, one level a cycle
        let mut level: Vec<NodeId> = x.to_vec();
        let (mut c, mut depth) = (o, 0u32);
        while level.len() > 1 {
            let mut next = Vec::with_capacity(level.len().div_ceil(2));
            for (k, pair) in level.chunks(2).enumerate() {
                let v = match pair {
                    [a, bb] => {
                        let gt = b.add_w(
                            Op::Gt { a: *a, b: *bb },
                            (0, 1),
                            1,
                            false,
                            Some(li),
                            c,
                            format!("{name}_m{depth}_{k}_gt"),
                        );
                        adders += 1;
                        let iv = hull(b, &[*a, *bb]);
                        b.add(
                            Op::Sel {
                                c: gt,
                                t: *bb,
                                f: *a,
                            },
                            iv,
                            xf.signed,
                            Some(li),
                            c,
                            format!("{name}_m{depth}_{k}"),
                        )
                    }
                    [a] => *a,
                    _ => unreachable!("chunks of two"),
                };
                next.push(b.reg(v, Some(vec![c]), c + 1, format!("{name}_m{depth}_{k}_q")));
            }
            level = next;
            c += 1;
            depth += 1;
        }
        let m = level[0];
        let miv = b.ivl(m);
        let xiv = hull(b, x);
        (0..n)
            .map(|e| {
                let xe = delay(b, x[e], o, c, &format!("{name}_x{e}"));
                let d = b.add(
                    Op::Add {
                        terms: vec![
                            Term {
                                src: m,
                                shift: 0,
                                neg: false,
                            },
                            Term {
                                src: xe,
                                shift: 0,
                                neg: true,
                            },
                        ],
                    },
                    (0, (miv.1 - xiv.0).max(0)),
                    true,
                    Some(li),
                    c,
                    format!("{name}_d{e}"),
                );
                adders += 1;
                let dn = b.cast(d, xf.frac(), sm.norm, li, format!("{name}_d{e}_n"));
                let ix = top_bits(
                    b,
                    dn,
                    &sm.norm,
                    sm.exp_bits,
                    c,
                    li,
                    format!("{name}_d{e}_ix"),
                );
                // the subtraction and the ROM's address decoding in one cycle when they fit
                let t =
                    b.t_add(b.g[d].width) + b.dev.fanout(n) + b.t_rom_addr(sm.exp_a.len(), block);
                if t <= b.avail {
                    ix
                } else {
                    b.reg(ix, Some(vec![c]), c + 1, format!("{name}_d{e}_ixq"))
                }
            })
            .collect()
    } else {
        (0..n)
            // (every input is valid at the layer's start, some from earlier)
            .map(|e| top_bits(b, x[e], &xf, sm.exp_bits, o, li, format!("{name}_x{e}_ix")))
            .collect()
    };
    let base = b.rom_groups;
    let e: Vec<NodeId> = idx
        .iter()
        .enumerate()
        .map(|(i, &a)| {
            let group = block.then(|| rules::bram_group(base, i));
            table_read(b, a, &sm.exp_a, &sm.acc, group, li, format!("{name}_e{i}"))
        })
        .collect();
    if block {
        b.rom_groups += rules::bram_groups(n);
    }
    let ce = b.cycle(e[0]);
    let s = sum_tree(b, sm, &e, li, name, &mut adders);
    let cs = b.cycle(s);
    let v = b.cast(s, sm.acc.frac(), sm.inv_inp, li, format!("{name}_v"));
    let vi = top_bits(
        b,
        v,
        &sm.inv_inp,
        sm.inv_bits,
        cs,
        li,
        format!("{name}_v_ix"),
    );
    // the cast to V and the inverse table's address decoding in one cycle when they fit (when
    // A and V have the same grid the cast saturates at most)
    let t = b.t_cast(b.g[s].width, sm.acc.frac(), &sm.inv_inp) + b.t_rom_addr(sm.inv.len(), block);
    let vq = if t <= b.avail {
        vi
    } else {
        b.reg(vi, Some(vec![cs]), cs + 1, format!("{name}_v_ixq"))
    };
    let group = block.then(|| {
        b.rom_groups += 1;
        b.rom_groups - 1
    });
    let r = table_read(b, vq, &sm.inv, &sm.inv_fmt, group, li, format!("{name}_r"));
    let cr = b.cycle(r);
    let riv = b.ivl(r);
    let mut prods: Vec<NodeId> = (0..n)
        .map(|i| {
            let ei = delay(b, e[i], ce, cr, &format!("{name}_e{i}"));
            if dsp_products {
                let eiv = b.ivl(ei);
                let c4 = [eiv.0 * riv.0, eiv.0 * riv.1, eiv.1 * riv.0, eiv.1 * riv.1];
                let piv = (*c4.iter().min().unwrap(), *c4.iter().max().unwrap());
                let p = b.add(
                    Op::Mul { a: ei, b: r },
                    piv,
                    true,
                    Some(li),
                    cr,
                    format!("{name}_p{i}"),
                );
                b.reg(p, Some(vec![cr]), cr + 1, format!("{name}_p{i}_q"))
            } else {
                lut_product(b, ei, r, n, li, &format!("{name}_p{i}"), &mut adders)
            }
        })
        .collect();
    // every product registered at one cycle, then cast and registered
    let cp = prods.iter().map(|&p| b.cycle(p)).max().unwrap_or(cr);
    for (i, p) in prods.iter_mut().enumerate() {
        let c = b.cycle(*p);
        *p = delay(b, *p, c, cp, &format!("{name}_p{i}"));
    }
    let outs = prods
        .iter()
        .enumerate()
        .map(|(i, &pq)| {
            let y = b.cast(
                pq,
                sm.product_frac(),
                l.out_fmt,
                li,
                format!("{name}_y{i}_c"),
            );
            b.reg(y, Some(vec![cp]), cp + 1, format!("{name}_y{i}"))
        })
        .collect();
    plan.multipliers = if dsp_products { n as u32 } else { 0 };
    plan.adders = adders;
    plan.latency = cp + 1 - o;
    plan.stages = plan.latency;
    Ok((outs, plan))
}
