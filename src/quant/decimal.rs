//! Exact decimal text: model files and CSV vectors are judged on the number as written,
//! and outputs are printed as exact decimals.

use num_bigint::BigInt;
use num_integer::Integer;
use num_traits::{One, Signed, ToPrimitive, Zero};

/// A decimal number exactly as written: `mant · 10^exp10`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DecimalText {
    pub mant: BigInt,
    pub exp10: i64,
}

/// Largest decimal exponent accepted (keeps pathological texts such as `1e999999999` cheap).
const MAX_EXP10: i64 = 2000;

/// The digits of an integer spelt `[-+]digits`, leading zeros not counted (0 for any other
/// text): a cheap test for codes too long to be any format's.
pub fn significant_digits(text: &str) -> usize {
    let t = text.strip_prefix(['-', '+']).unwrap_or(text);
    if t.is_empty() || !t.bytes().all(|b| b.is_ascii_digit()) {
        return 0;
    }
    t.trim_start_matches('0').len()
}

/// Parses `[-+]digits[.digits][(e|E)[-+]digits]` (also `.5`, `5.`). NaN/inf are not numbers here.
pub fn parse_decimal(text: &str) -> Option<DecimalText> {
    let s = text.trim();
    let (neg, s) = match s.as_bytes().first()? {
        b'-' => (true, &s[1..]),
        b'+' => (false, &s[1..]),
        _ => (false, s),
    };
    let (num, exp) = match s.find(['e', 'E']) {
        Some(i) => (&s[..i], Some(&s[i + 1..])),
        None => (s, None),
    };
    let (ip, fp) = match num.split_once('.') {
        Some((a, b)) => (a, b),
        None => (num, ""),
    };
    if ip.is_empty() && fp.is_empty() {
        return None;
    }
    if !ip.bytes().all(|b| b.is_ascii_digit()) || !fp.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let mut e: i64 = match exp {
        Some(x) => {
            let (eneg, digits) = match x.as_bytes().first()? {
                b'-' => (true, &x[1..]),
                b'+' => (false, &x[1..]),
                _ => (false, x),
            };
            if digits.is_empty() || digits.len() > 18 || !digits.bytes().all(|b| b.is_ascii_digit())
            {
                return None;
            }
            let v: i64 = digits.parse().ok()?;
            if eneg { -v } else { v }
        }
        None => 0,
    };
    let digits = format!("{ip}{fp}");
    e -= fp.len() as i64;
    if digits.bytes().all(|b| b == b'0') {
        return Some(DecimalText {
            mant: BigInt::zero(),
            exp10: 0,
        });
    }
    // a spelling this long is refused before any arithmetic on it (which grows with the square
    // of its length)
    if digits.len() as i64 > MAX_EXP10 {
        return None;
    }
    let mut mant: BigInt = digits.parse().ok()?;
    // normalise trailing zeros so the exponent check is about the value, not the spelling
    let ten = BigInt::from(10);
    while (&mant % &ten).is_zero() {
        mant /= &ten;
        e += 1;
    }
    // a value beyond 10^±MAX_EXP10 is outside (or far below the step of) every supported format;
    // clamping the exponent keeps that true and the arithmetic small
    e = e.clamp(-MAX_EXP10, MAX_EXP10);
    if neg {
        mant = -mant;
    }
    Some(DecimalText { mant, exp10: e })
}

impl DecimalText {
    /// (numerator, denominator) of `value · 2^frac`.
    fn scaled(&self, frac: i32) -> (BigInt, BigInt) {
        let mut n = self.mant.clone();
        let mut d = BigInt::one();
        if frac >= 0 {
            n <<= frac as usize;
        } else {
            d <<= (-frac) as usize;
        }
        let p10 = num_traits::pow(BigInt::from(10), self.exp10.unsigned_abs() as usize);
        if self.exp10 >= 0 {
            n *= p10;
        } else {
            d *= p10;
        }
        (n, d)
    }
    /// `value · 2^frac` if it is an integer (the value lies on the grid of step 2^-frac).
    pub fn exact_raw(&self, frac: i32) -> Option<BigInt> {
        let (n, d) = self.scaled(frac);
        let (q, r) = n.div_rem(&d);
        if r.is_zero() { Some(q) } else { None }
    }
    /// floor and ceil of `value · 2^frac`.
    pub fn floor_ceil_raw(&self, frac: i32) -> (BigInt, BigInt) {
        let (n, d) = self.scaled(frac);
        let f = n.div_floor(&d);
        let c = if (&f * &d) == n { f.clone() } else { &f + 1 };
        (f, c)
    }
    /// Rounds `value · 2^frac` to the nearest integer, ties to even (rnd_conv).
    pub fn round_conv_raw(&self, frac: i32) -> BigInt {
        let (n, d) = self.scaled(frac);
        let f = n.div_floor(&d);
        let rem2 = (&n - &f * &d) * 2;
        if rem2 > d || (rem2 == d && f.is_odd()) {
            f + 1
        } else {
            f
        }
    }
    pub fn is_negative(&self) -> bool {
        self.mant.is_negative()
    }
}

impl DecimalText {
    /// |self − raw·2^-frac| as an exact decimal.
    pub fn abs_diff(&self, raw: i128, frac: i32) -> DecimalText {
        // both as integers at a common power of ten: v = m·10^e, g = raw·5^f·10^-f (f ≥ 0)
        let (gm, ge) = if frac >= 0 {
            (
                BigInt::from(raw) * num_traits::pow(BigInt::from(5), frac as usize),
                -(frac as i64),
            )
        } else {
            (BigInt::from(raw) << ((-frac) as usize), 0)
        };
        let e = self.exp10.min(ge);
        let a = &self.mant * num_traits::pow(BigInt::from(10), (self.exp10 - e) as usize);
        let b = gm * num_traits::pow(BigInt::from(10), (ge - e) as usize);
        DecimalText {
            mant: (a - b).abs(),
            exp10: e,
        }
    }
    /// Compares magnitudes exactly.
    pub fn cmp_abs(&self, o: &DecimalText) -> std::cmp::Ordering {
        let e = self.exp10.min(o.exp10);
        let a = self.mant.abs() * num_traits::pow(BigInt::from(10), (self.exp10 - e) as usize);
        let b = o.mant.abs() * num_traits::pow(BigInt::from(10), (o.exp10 - e) as usize);
        a.cmp(&b)
    }
}

impl std::fmt::Display for DecimalText {
    /// Exact decimal, no exponent.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.mant.is_zero() {
            return f.write_str("0.0");
        }
        let neg = self.mant.is_negative();
        let digits = self.mant.abs().to_string();
        let s = if self.exp10 >= 0 {
            format!("{}{}.0", digits, "0".repeat(self.exp10 as usize))
        } else {
            let k = (-self.exp10) as usize;
            let (ip, fp) = if digits.len() > k {
                (
                    digits[..digits.len() - k].to_string(),
                    digits[digits.len() - k..].to_string(),
                )
            } else {
                (
                    "0".to_string(),
                    format!("{}{}", "0".repeat(k - digits.len()), digits),
                )
            };
            let fp = fp.trim_end_matches('0');
            format!("{ip}.{}", if fp.is_empty() { "0" } else { fp })
        };
        write!(f, "{}{s}", if neg { "-" } else { "" })
    }
}

/// Clamps a big integer into i128 (saturating), for codes that are then range-checked.
pub fn big_to_i128_sat(v: &BigInt) -> i128 {
    v.to_i128().unwrap_or(if v.is_negative() {
        i128::MIN
    } else {
        i128::MAX
    })
}

/// Exact decimal of `raw · 2^-frac`: no exponent, at least one digit after the point,
/// no trailing zeros beyond that, `0.0` for zero.
pub fn format_decimal(raw: i128, frac: i32) -> String {
    if raw == 0 {
        return "0.0".to_string();
    }
    let neg = raw < 0;
    let mag = BigInt::from(raw).abs();
    let s = if frac <= 0 {
        format!("{}.0", mag << ((-frac) as usize))
    } else {
        // raw / 2^f = raw · 5^f / 10^f
        let f = frac as usize;
        let digits = (mag * num_traits::pow(BigInt::from(5), f)).to_string();
        let (ip, fp) = if digits.len() > f {
            (
                digits[..digits.len() - f].to_string(),
                digits[digits.len() - f..].to_string(),
            )
        } else {
            (
                "0".to_string(),
                format!("{}{}", "0".repeat(f - digits.len()), digits),
            )
        };
        let fp = fp.trim_end_matches('0');
        format!("{}.{}", ip, if fp.is_empty() { "0" } else { fp })
    };
    if neg { format!("-{s}") } else { s }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_and_grid() {
        let d = parse_decimal("0.125").unwrap();
        assert_eq!(d.exact_raw(3).unwrap(), BigInt::from(1));
        assert!(d.exact_raw(2).is_none());
        assert!(
            parse_decimal("0.12500000000000000001")
                .unwrap()
                .exact_raw(10)
                .is_none()
        );
        assert_eq!(
            parse_decimal("-0.0").unwrap().exact_raw(4).unwrap(),
            BigInt::from(0)
        );
        assert_eq!(
            parse_decimal("1.25e1").unwrap().exact_raw(1).unwrap(),
            BigInt::from(25)
        );
        assert_eq!(
            parse_decimal("-3E-1").unwrap().floor_ceil_raw(2),
            (BigInt::from(-2), BigInt::from(-1))
        );
        assert!(parse_decimal("nan").is_none());
        // huge exponents are kept (clamped): far outside every format, never on a grid of a tiny one
        assert!(
            parse_decimal("1e99999999").unwrap().exact_raw(0).unwrap() > BigInt::from(i128::MAX)
        );
        assert!(parse_decimal("1.2.3").is_none());
        assert!(parse_decimal("").is_none());
        assert_eq!(
            parse_decimal("2.5").unwrap().round_conv_raw(0),
            BigInt::from(2)
        );
        assert_eq!(
            parse_decimal("3.5").unwrap().round_conv_raw(0),
            BigInt::from(4)
        );
        assert_eq!(
            parse_decimal("-2.5").unwrap().round_conv_raw(0),
            BigInt::from(-2)
        );
    }

    #[test]
    fn print() {
        assert_eq!(format_decimal(0, 5), "0.0");
        assert_eq!(format_decimal(1, 3), "0.125");
        assert_eq!(format_decimal(-12, 3), "-1.5");
        assert_eq!(format_decimal(16, 3), "2.0");
        assert_eq!(format_decimal(3, -2), "12.0");
        assert_eq!(format_decimal(1, 10), "0.0009765625");
    }
}
