//! The reference evaluator: the network computed with `quant` exactly as the spec's formulas say,
//! with no notion of time. It is the executable form of the model format's arithmetic.

use crate::model::{ActFunc, Dense, Layer, LayerKind, Network, Softmax, reduce};
use crate::quant::{Format, Overflow, Rounding, cast, elem_to_common, exact_act_cast, wrap_bits};

/// A network prepared for fast evaluation (sparse weights, precomputed shifts).
pub struct Reference<'a> {
    net: &'a Network,
    layers: Vec<Prepared>,
}

enum Prepared {
    /// Exact (`auto`) accumulator that fits 64 bits with 64-bit products: wrapping i64 arithmetic
    /// is exact modulo 2^64 and the true sum fits, so the result is exact.
    Auto64 {
        /// weights pre-shifted to the accumulator's grid
        units: Vec<(i64, Vec<u32>, Vec<i64>)>,
        acc_frac: i32,
        result: Format,
    },
    /// Exact accumulator in i128.
    Auto128 {
        units: Vec<(i128, Vec<(usize, i128)>)>,
        prod_shift: u32,
        acc_frac: i32,
        result: Format,
    },
    /// Explicit accumulator A: every term cast to A (trn, wrap), the sum wraps in A.
    Narrow {
        units: Vec<(i128, Vec<(usize, i128)>)>,
        in_frac: i32,
        w_frac: i32,
        acc: Format,
        result: Format,
    },
    Act,
}

/// Prepared per-unit data of a dense layer: (aligned bias, nonzero (input, weight) pairs).
fn sparse_units(d: &Dense) -> Vec<Vec<(usize, i128)>> {
    (0..d.units()).map(|j| d.unit_weights(j)).collect()
}

impl<'a> Reference<'a> {
    pub fn new(net: &'a Network) -> Reference<'a> {
        let layers = net.layers.iter().map(prepare).collect();
        Reference { net, layers }
    }

    /// Evaluates one vector of raw input codes; returns raw output codes.
    pub fn eval(&self, x: &[i128]) -> Vec<i128> {
        let mut cur = x.to_vec();
        for (l, p) in self.net.layers.iter().zip(&self.layers) {
            cur = eval_layer(l, p, &cur);
        }
        cur
    }

    /// Evaluates one vector and returns the output of every layer (index k = layer k).
    pub fn trace(&self, x: &[i128]) -> Vec<Vec<i128>> {
        let mut out = Vec::with_capacity(self.layers.len());
        let mut cur = x.to_vec();
        for (l, p) in self.net.layers.iter().zip(&self.layers) {
            cur = eval_layer(l, p, &cur);
            out.push(cur.clone());
        }
        out
    }
}

fn prepare(l: &Layer) -> Prepared {
    let LayerKind::Dense(d) = &l.kind else {
        return Prepared::Act;
    };
    let sparse = sparse_units(d);
    if d.acc_auto {
        let f = d.acc.frac();
        let prod_shift = d.product_shift(l.in_fmt.frac());
        let bias: Vec<i128> = (0..d.units()).map(|j| d.acc_bias(j)).collect();
        if d.acc.bits <= 64 && l.in_fmt.bits + d.w_fmt.bits <= 64 && prod_shift < 64 {
            // (x·w) << s ≡ x·(w << s) modulo 2^64, and the exact sum fits: fold the shift into
            // the weights
            let units = sparse
                .into_iter()
                .zip(bias)
                .map(|(ws, b)| {
                    (
                        b as i64,
                        ws.iter().map(|&(i, _)| i as u32).collect(),
                        ws.iter()
                            .map(|&(_, w)| (w as i64).wrapping_shl(prod_shift))
                            .collect(),
                    )
                })
                .collect();
            return Prepared::Auto64 {
                units,
                acc_frac: f,
                result: d.result,
            };
        }
        return Prepared::Auto128 {
            units: bias.into_iter().zip(sparse).collect(),
            prod_shift,
            acc_frac: f,
            result: d.result,
        };
    }
    let bias: Vec<i128> = (0..d.units()).map(|j| d.acc_bias(j)).collect();
    Prepared::Narrow {
        units: bias.into_iter().zip(sparse).collect(),
        in_frac: l.in_fmt.frac(),
        w_frac: d.w_fmt.frac(),
        acc: d.acc,
        result: d.result,
    }
}

fn eval_layer(l: &Layer, p: &Prepared, x: &[i128]) -> Vec<i128> {
    match p {
        Prepared::Auto64 {
            units,
            acc_frac,
            result,
        } => {
            // the inputs fit 64 bits (validated formats); read them once as i64
            let x64: Vec<i64> = x.iter().map(|&v| v as i64).collect();
            let drop = *acc_frac - result.frac();
            let trn_wrap = result.rounding == Rounding::Trn
                && result.overflow == Overflow::Wrap
                && (0..63).contains(&drop);
            units
                .iter()
                .map(|(b, idx, ws)| {
                    let mut acc = *b;
                    for (&i, &w) in idx.iter().zip(ws) {
                        acc = acc.wrapping_add(x64[i as usize].wrapping_mul(w));
                    }
                    if trn_wrap {
                        // the common trn/wrap result: a shift and a wrap (what `cast` computes, faster)
                        wrap_bits((acc >> drop) as i128, result.bits, result.signed)
                    } else {
                        cast(acc as i128, *acc_frac, result)
                    }
                })
                .collect()
        }
        Prepared::Auto128 {
            units,
            prod_shift,
            acc_frac,
            result,
        } => units
            .iter()
            .map(|(b, ws)| {
                let mut acc = *b;
                for &(i, w) in ws {
                    acc = acc.wrapping_add(x[i].wrapping_mul(w).wrapping_shl(*prod_shift));
                }
                cast(acc, *acc_frac, result)
            })
            .collect(),
        Prepared::Narrow {
            units,
            in_frac,
            w_frac,
            acc,
            result,
        } => units
            .iter()
            .map(|(b, ws)| {
                let mut s = *b;
                for &(i, w) in ws {
                    s = s.wrapping_add(cast(x[i] * w, in_frac + w_frac, acc));
                }
                cast(wrap_bits(s, acc.bits, acc.signed), acc.frac(), result)
            })
            .collect(),
        Prepared::Act if matches!(l.kind, LayerKind::ArgMax) => {
            // the first index of the largest value (the codes of one format compare as values)
            let mut best = 0;
            for (i, &v) in x.iter().enumerate() {
                if v > x[best] {
                    best = i;
                }
            }
            match &l.out_elems {
                // with the maximum: both in the layer-wide format
                Some(es) => vec![
                    elem_to_common(best as i128, &es[0], &l.out_fmt),
                    elem_to_common(x[best], &es[1], &l.out_fmt),
                ],
                None => vec![best as i128],
            }
        }
        Prepared::Act if matches!(l.kind, LayerKind::Softmax(_)) => {
            let LayerKind::Softmax(sm) = &l.kind else {
                unreachable!()
            };
            softmax(sm, x, &l.in_fmt, &l.out_fmt)
        }
        Prepared::Act => {
            let LayerKind::Act(a) = &l.kind else {
                unreachable!()
            };
            let fx = l.in_fmt.frac();
            match &a.elems {
                None => x
                    .iter()
                    .map(|&v| act_scalar(&a.func, v, fx, &a.out))
                    .collect(),
                // per-element formats: each element cast to its own, held in the layer-wide one
                Some(es) => x
                    .iter()
                    .zip(es)
                    .map(|(&v, e)| {
                        if e.bits == 0 {
                            0
                        } else {
                            elem_to_common(act_scalar(&a.func, v, fx, e), e, &a.out)
                        }
                    })
                    .collect(),
            }
        }
    }
}

/// The softmax of the model format: the exp table read at each element's index, the sum in the
/// pairing of `nnet::reduce` (each partial sum cast to A), the inverse table read at the sum's
/// index, and each product cast to the output format `out`.
pub fn softmax(sm: &Softmax, x: &[i128], xf: &Format, out: &Format) -> Vec<i128> {
    let m = x.iter().copied().max().unwrap_or(0);
    let e: Vec<i128> = x
        .iter()
        .map(|&v| sm.exp_a[sm.exp_index(v, m, xf)])
        .collect();
    let sum = reduce(&e, &mut |a, b| sm.add(a, b));
    let r = sm.inv[sm.inv_index(sum)];
    e.iter()
        .map(|&v| cast(v * r, sm.product_frac(), out))
        .collect()
}

/// One element of an activation layer: input raw code `v` at `frac` fractional bits.
pub fn act_scalar(func: &ActFunc, v: i128, frac: i32, out: &Format) -> i128 {
    match func {
        ActFunc::Table(t) => t.out_entries[t.index(v, frac)],
        ActFunc::Exact(kind) => exact_act_cast(*kind, v, frac, out),
        ActFunc::Relu => cast(v.max(0), frac, out),
        ActFunc::Linear => cast(v, frac, out),
        ActFunc::HardTanh => {
            let (v, f) = hard_tanh_clamp(v, frac);
            cast(v, f, out)
        }
    }
}

/// clamp(x, −1, 1) on a grid fine enough to hold ±1: returns (raw, frac).
pub fn hard_tanh_clamp(v: i128, frac: i32) -> (i128, i32) {
    let f = frac.max(0);
    let one = 1i128 << f.min(126);
    let x = if frac < 0 {
        // |x| ≥ 2 whenever x ≠ 0 on this grid: only its sign matters
        v.signum() * one * 2
    } else {
        v
    };
    (x.clamp(-one, one), f)
}
