//! Correctly rounded tanh and sigmoid: `cast_Q(f(x))` for a fixed-point `x`, with `f` in real
//! arithmetic. A double-precision evaluation with an error margin settles almost every input;
//! the rest (values within a few ulps of a rounding boundary) are recomputed with big integers.

use super::{Format, cast};
use num_bigint::BigInt;
use num_traits::{One, Signed, ToPrimitive, Zero};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ActKind {
    Tanh,
    Sigmoid,
}

impl ActKind {
    pub fn name(self) -> &'static str {
        match self {
            ActKind::Tanh => "tanh",
            ActKind::Sigmoid => "sigmoid",
        }
    }
    fn eval_f64(self, x: f64) -> f64 {
        match self {
            ActKind::Tanh => x.tanh(),
            ActKind::Sigmoid => {
                if x >= 0.0 {
                    1.0 / (1.0 + (-x).exp())
                } else {
                    let e = x.exp();
                    e / (1.0 + e)
                }
            }
        }
    }
}

use super::round_to_grid as grid_of;

/// Exact parts of a finite double: `(m, f)` with value = m · 2^-f.
fn f64_parts(v: f64) -> (i128, i32) {
    if v == 0.0 {
        return (0, 0);
    }
    let bits = v.to_bits();
    let sign = if bits >> 63 == 1 { -1i128 } else { 1 };
    let exp = ((bits >> 52) & 0x7ff) as i32;
    let man = (bits & ((1u64 << 52) - 1)) as i128;
    let (m, e) = if exp == 0 {
        (man, -1074)
    } else {
        (man | (1i128 << 52), exp - 1075)
    };
    (sign * m, -e)
}

/// `cast_Q(f(raw · 2^-frac))`, correctly rounded.
pub fn exact_act_cast(kind: ActKind, raw: i128, frac: i32, to: &Format) -> i128 {
    if raw == 0 {
        return match kind {
            ActKind::Tanh => cast(0, 0, to),
            ActKind::Sigmoid => cast(1, 1, to),
        };
    }
    // fast path: x exactly representable as a double
    let x_exact = raw.unsigned_abs() < (1u128 << 53) && (-1000..1000).contains(&frac);
    if x_exact {
        let x = raw as f64 * (-(frac as f64)).exp2();
        let t = kind.eval_f64(x);
        let margin = 8.0 * f64::EPSILON * t.abs().max(f64::MIN_POSITIVE);
        let (lm, lf) = f64_parts(t - margin);
        let (hm, hf) = f64_parts(t + margin);
        let ql = grid_of(lm, lf, to);
        let qh = grid_of(hm, hf, to);
        if ql == qh {
            return cast(ql, to.frac(), to);
        }
    }
    let mut p: u32 = (to.frac().max(0) as u32 + 128).max(192);
    loop {
        let (v, err) = big_eval(kind, raw, frac, p);
        // the true value lies strictly inside the function's range: (−1, 1) or (0, 1)
        let one = BigInt::one() << p as usize;
        let floor = match kind {
            ActKind::Tanh => -&one + BigInt::one(),
            ActKind::Sigmoid => BigInt::one(),
        };
        let ceil: BigInt = &one - 1;
        let lo = (&v - &err).max(floor.clone()).min(ceil.clone());
        let hi = (&v + &err).min(ceil).max(floor);
        let ql = grid_of_big(&lo, p, to);
        let qh = grid_of_big(&hi, p, to);
        if ql == qh || p > 8192 {
            return cast(ql, to.frac(), to);
        }
        p *= 2;
    }
}

fn grid_of_big(v: &BigInt, p: u32, to: &Format) -> i128 {
    // v · 2^-p with |v · 2^-p| ≤ 1: drop bits down to something that fits i128 with a sticky bit
    let keep = (to.frac().max(0) as u32) + 4;
    if p > keep {
        let shift = p - keep;
        let fl: BigInt = v >> shift as usize; // floor
        let exact = (&fl << shift as usize) == *v;
        // sticky: append one bit that is 1 when anything nonzero was dropped
        let sticky: BigInt = (fl << 1usize) + if exact { 0 } else { 1 };
        grid_of(sticky.to_i128().expect("bounded"), (keep + 1) as i32, to)
    } else {
        grid_of(v.to_i128().expect("bounded"), p as i32, to)
    }
}

/// f(raw·2^-frac) · 2^p as a big integer and an error bound (in the same units).
fn big_eval(kind: ActKind, raw: i128, frac: i32, p: u32) -> (BigInt, BigInt) {
    let one = BigInt::one() << p as usize;
    let neg = raw < 0;
    let mag = BigInt::from(raw).abs();
    // z = |x| (as mag · 2^-frac); for tanh we need e^{-2|x|}
    let (zn, zf) = match kind {
        ActKind::Tanh => (mag << 1usize, frac),
        ActKind::Sigmoid => (mag, frac),
    };
    let u = exp_neg(&zn, zf, p); // ≈ e^{-z} · 2^p
    let v = match kind {
        ActKind::Tanh => {
            let t = ((&one - &u) << p as usize) / (&one + &u);
            if neg { -t } else { t }
        }
        ActKind::Sigmoid => {
            if neg {
                (&u << p as usize) / (&one + &u)
            } else {
                (&one << p as usize) / (&one + &u)
            }
        }
    };
    (v, BigInt::one() << 24usize)
}

/// e^{-z} · 2^p for z = zn · 2^-zf ≥ 0, accurate to a few thousand units of 2^-p.
fn exp_neg(zn: &BigInt, zf: i32, p: u32) -> BigInt {
    let g = 64u32;
    let wp = (p + g) as usize;
    // z as a real: if z > p (in e-folds) the result is below 2^-p·e^{-p/3}: zero.
    let int_bits = zn.bits() as i64 - zf as i64;
    if int_bits > 40
        || (int_bits > 0 && {
            let zi = if zf >= 0 {
                zn >> zf as usize
            } else {
                zn << (-zf) as usize
            };
            zi > BigInt::from(p)
        })
    {
        return BigInt::zero();
    }
    // halve k times so that w = z / 2^k < 1/2
    let k: u32 = if int_bits >= 0 {
        int_bits as u32 + 1
    } else {
        0
    };
    // w_fix = z · 2^wp / 2^k
    let shift = wp as i64 - zf as i64 - k as i64;
    let w = if shift >= 0 {
        zn << shift as usize
    } else {
        zn >> (-shift) as usize
    };
    let unit = BigInt::one() << wp;
    let mut sum = unit.clone();
    let mut term = unit.clone();
    let mut n = 1u32;
    loop {
        term = ((&term * &w) >> wp) / n;
        if term.is_zero() {
            break;
        }
        if n % 2 == 1 {
            sum -= &term;
        } else {
            sum += &term;
        }
        n += 1;
    }
    for _ in 0..k {
        sum = (&sum * &sum) >> wp;
    }
    sum >> g as usize
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quant::{Overflow, Rounding};

    #[test]
    fn known_values() {
        let q = Format::q(18, 8); // frac 10
        // tanh(1) = 0.76159415595..., ·1024 = 779.87 -> trn 779
        assert_eq!(exact_act_cast(ActKind::Tanh, 1, 0, &q), 779);
        assert_eq!(exact_act_cast(ActKind::Tanh, -1, 0, &q), -780);
        let r = q.with_modes(Rounding::RndConv, Overflow::Sat);
        assert_eq!(exact_act_cast(ActKind::Tanh, 1, 0, &r), 780);
        // sigmoid(0) = 0.5 exactly
        assert_eq!(exact_act_cast(ActKind::Sigmoid, 0, 3, &q), 512);
        // big path agrees with the fast path
        for raw in [-4000i128, -37, 1, 5, 999, 12345] {
            for kind in [ActKind::Tanh, ActKind::Sigmoid] {
                let (v, _) = big_eval(kind, raw, 8, 256);
                let fast = kind.eval_f64(raw as f64 / 256.0);
                let big = v.to_f64().unwrap() / 2f64.powi(256);
                assert!(
                    (fast - big).abs() < 1e-15,
                    "{kind:?} {raw}: {fast} vs {big}"
                );
            }
        }
        // saturation: tanh(30) in Q12.1 with rnd rounds up to 1.0 and saturates
        let q121 = Format::q(12, 1).with_modes(Rounding::Rnd, Overflow::Sat);
        assert_eq!(exact_act_cast(ActKind::Tanh, 30, 0, &q121), 2047);
        let q121w = Format::q(12, 1).with_modes(Rounding::Rnd, Overflow::Wrap);
        assert_eq!(exact_act_cast(ActKind::Tanh, 30, 0, &q121w), -2048);
    }
}
