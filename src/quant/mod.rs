//! Fixed-point semantics: formats, `cast` with every rounding and overflow mode, exact arithmetic
//! on raw integer codes. Everything in mlp2rtl that computes a value (reference, range analysis,
//! the cycle-accurate interpreter, table generation) goes through this module.
//!
//! A raw code `r` of a format with `f` fractional bits stands for the real value `r * 2^-f`.
//! Codes are held in `i128`, which covers every format of a model file (≤ 64 bits) and the
//! accumulators (≤ 128 bits signed).

mod act;
mod decimal;

pub use act::{ActKind, exact_act_cast};
pub use decimal::{
    DecimalText, big_to_i128_sat, format_decimal, parse_decimal, significant_digits,
};

use std::fmt;

/// Widest value the tools hold internally (accumulators).
pub const MAX_INTERNAL_BITS: u32 = 128;
/// Widest format allowed in a model file.
pub const MAX_MODEL_BITS: u32 = 64;
/// Integer-bit counts are limited to this magnitude (beyond it a format holds nothing useful and
/// shifts stop being meaningful).
pub const MAX_ABS_INTEGER_BITS: i32 = 256;

/// Rounding applied when fractional bits are dropped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Rounding {
    /// toward −∞ (AP_TRN)
    Trn,
    /// toward 0 (AP_TRN_ZERO)
    TrnZero,
    /// half toward +∞ (AP_RND)
    Rnd,
    /// half toward 0 (AP_RND_ZERO)
    RndZero,
    /// half away from 0 (AP_RND_INF)
    RndInf,
    /// half toward −∞ (AP_RND_MIN_INF)
    RndMinInf,
    /// half to even (AP_RND_CONV)
    RndConv,
}

/// Overflow handling applied when integer bits are dropped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Overflow {
    Wrap,
    Sat,
    SatZero,
    SatSym,
}

impl Rounding {
    pub const ALL: [Rounding; 7] = [
        Rounding::Trn,
        Rounding::TrnZero,
        Rounding::Rnd,
        Rounding::RndZero,
        Rounding::RndInf,
        Rounding::RndMinInf,
        Rounding::RndConv,
    ];
    pub fn name(self) -> &'static str {
        match self {
            Rounding::Trn => "trn",
            Rounding::TrnZero => "trn_zero",
            Rounding::Rnd => "rnd",
            Rounding::RndZero => "rnd_zero",
            Rounding::RndInf => "rnd_inf",
            Rounding::RndMinInf => "rnd_min_inf",
            Rounding::RndConv => "rnd_conv",
        }
    }
    /// Accepts `trn`, `AP_TRN`, `TRN` (any case).
    pub fn parse(s: &str) -> Option<Rounding> {
        let l = s.trim().to_ascii_lowercase();
        let l = l.strip_prefix("ap_").unwrap_or(&l);
        Rounding::ALL.into_iter().find(|r| r.name() == l)
    }
}

impl Overflow {
    pub const ALL: [Overflow; 4] = [
        Overflow::Wrap,
        Overflow::Sat,
        Overflow::SatZero,
        Overflow::SatSym,
    ];
    pub fn name(self) -> &'static str {
        match self {
            Overflow::Wrap => "wrap",
            Overflow::Sat => "sat",
            Overflow::SatZero => "sat_zero",
            Overflow::SatSym => "sat_sym",
        }
    }
    pub fn parse(s: &str) -> Option<Overflow> {
        let l = s.trim().to_ascii_lowercase();
        let l = l.strip_prefix("ap_").unwrap_or(&l);
        Overflow::ALL.into_iter().find(|r| r.name() == l)
    }
}

/// A fixed-point format: `bits` total, `int` integer bits (sign included), so `bits - int`
/// fractional bits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Format {
    pub bits: u32,
    pub int: i32,
    pub signed: bool,
    pub rounding: Rounding,
    pub overflow: Overflow,
}

impl Format {
    /// A signed trn/wrap format.
    pub fn q(bits: u32, int: i32) -> Format {
        Format {
            bits,
            int,
            signed: true,
            rounding: Rounding::Trn,
            overflow: Overflow::Wrap,
        }
    }
    /// An unsigned trn/wrap format.
    pub fn uq(bits: u32, int: i32) -> Format {
        Format {
            signed: false,
            ..Format::q(bits, int)
        }
    }
    pub fn with_modes(self, rounding: Rounding, overflow: Overflow) -> Format {
        Format {
            rounding,
            overflow,
            ..self
        }
    }
    /// Number of fractional bits (may be negative).
    pub fn frac(&self) -> i32 {
        self.bits as i32 - self.int
    }
    pub fn min_raw(&self) -> i128 {
        if self.signed {
            min_signed(self.bits)
        } else {
            0
        }
    }
    pub fn max_raw(&self) -> i128 {
        if self.signed {
            max_signed(self.bits)
        } else {
            max_unsigned(self.bits)
        }
    }
    pub fn contains_raw(&self, raw: i128) -> bool {
        raw >= self.min_raw() && raw <= self.max_raw()
    }
    /// The real value of a raw code, approximately (reports and plots only).
    pub fn to_f64(&self, raw: i128) -> f64 {
        raw as f64 * (-(self.frac() as f64)).exp2()
    }
    /// Exact decimal text of a raw code of this format.
    pub fn decimal(&self, raw: i128) -> String {
        format_decimal(raw, self.frac())
    }
    /// Same format with modes reset to trn/wrap (for values that must already be exact).
    pub fn plain(self) -> Format {
        self.with_modes(Rounding::Trn, Overflow::Wrap)
    }
    /// Checks the limits of a model-file format.
    pub fn check_model_limits(&self) -> Result<(), String> {
        if self.bits == 0 {
            return Err("a format needs at least 1 bit".into());
        }
        if self.bits > MAX_MODEL_BITS {
            return Err(format!(
                "{} bits is wider than the supported {} bits",
                self.bits, MAX_MODEL_BITS
            ));
        }
        if self.int.abs() > MAX_ABS_INTEGER_BITS {
            return Err(format!(
                "{} integer bits is outside the supported range ±{}",
                self.int, MAX_ABS_INTEGER_BITS
            ));
        }
        if self.overflow == Overflow::SatSym && self.signed && self.bits < 2 {
            return Err("sat_sym needs a signed format of at least 2 bits".into());
        }
        Ok(())
    }

    /// Parses every spelling of the spec: `Q14.4`, `UQ8.0`, `Q8.-2`, `ap_fixed<12,1,AP_RND_CONV,AP_SAT>`,
    /// `ap_ufixed<8,3>`, `fixed<16,6,RND,SAT>`, `ufixed<8,0>`. Limits are not checked here.
    pub fn parse(text: &str) -> Result<Format, String> {
        let s = text.trim();
        let bad = || {
            format!(
                "`{text}` is not a fixed-point format (expected e.g. \"Q14.4\", \"UQ8.0\", \"ap_fixed<12,1,AP_RND_CONV,AP_SAT>\", \"fixed<16,6,RND,SAT>\")"
            )
        };
        if let Some(rest) = s
            .strip_prefix("UQ")
            .map(|r| (false, r))
            .or_else(|| s.strip_prefix('Q').map(|r| (true, r)))
        {
            let (signed, body) = rest;
            let (m, n) = body.split_once('.').ok_or_else(bad)?;
            let bits: u32 = parse_uint(m).ok_or_else(bad)?;
            let int: i32 = parse_int(n).ok_or_else(bad)?;
            return Ok(Format {
                bits,
                int,
                signed,
                rounding: Rounding::Trn,
                overflow: Overflow::Wrap,
            });
        }
        let lower = s.to_ascii_lowercase();
        let (signed, args) = if let Some(a) = lower.strip_prefix("ap_fixed<") {
            (true, a)
        } else if let Some(a) = lower.strip_prefix("ap_ufixed<") {
            (false, a)
        } else if let Some(a) = lower.strip_prefix("fixed<") {
            (true, a)
        } else if let Some(a) = lower.strip_prefix("ufixed<") {
            (false, a)
        } else {
            return Err(bad());
        };
        let args = args.strip_suffix('>').ok_or_else(bad)?;
        let parts: Vec<&str> = args.split(',').map(str::trim).collect();
        if parts.len() < 2 {
            return Err(bad());
        }
        if parts.len() > 4 {
            return Err(format!(
                "`{text}`: the fifth ap_fixed parameter (saturation bits) is not supported"
            ));
        }
        let bits = parse_uint(parts[0]).ok_or_else(bad)?;
        let int = parse_int(parts[1]).ok_or_else(bad)?;
        let rounding = match parts.get(2) {
            Some(r) => Rounding::parse(r)
                .ok_or_else(|| format!("`{text}`: unknown rounding mode `{r}`"))?,
            None => Rounding::Trn,
        };
        let overflow = match parts.get(3) {
            Some(o) => Overflow::parse(o)
                .ok_or_else(|| format!("`{text}`: unknown overflow mode `{o}`"))?,
            None => Overflow::Wrap,
        };
        Ok(Format {
            bits,
            int,
            signed,
            rounding,
            overflow,
        })
    }
}

fn parse_uint(s: &str) -> Option<u32> {
    let s = s.trim();
    if s.is_empty() || !s.bytes().all(|b| b.is_ascii_digit()) || s.len() > 6 {
        return None;
    }
    s.parse().ok()
}

fn parse_int(s: &str) -> Option<i32> {
    let s = s.trim();
    let (neg, digits) = match s.strip_prefix('-') {
        Some(d) => (true, d),
        None => (false, s),
    };
    let v = parse_uint(digits)? as i32;
    Some(if neg { -v } else { v })
}

impl fmt::Display for Format {
    /// Canonical spelling: `Q14.4` / `UQ8.0` for trn/wrap, the ap_fixed spelling otherwise.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.rounding == Rounding::Trn && self.overflow == Overflow::Wrap {
            write!(
                f,
                "{}Q{}.{}",
                if self.signed { "" } else { "U" },
                self.bits,
                self.int
            )
        } else {
            f.write_str(&self.ap())
        }
    }
}

impl Format {
    /// `ap_fixed<W,I,AP_R,AP_O>` / `ap_ufixed<...>` with the modes always written out.
    pub fn ap(&self) -> String {
        format!(
            "ap_{}fixed<{},{},AP_{},AP_{}>",
            if self.signed { "" } else { "u" },
            self.bits,
            self.int,
            self.rounding.name().to_ascii_uppercase(),
            self.overflow.name().to_ascii_uppercase()
        )
    }
}

pub fn min_signed(bits: u32) -> i128 {
    debug_assert!((1..=128).contains(&bits));
    if bits >= 128 {
        i128::MIN
    } else {
        -(1i128 << (bits - 1))
    }
}
pub fn max_signed(bits: u32) -> i128 {
    debug_assert!((1..=128).contains(&bits));
    if bits >= 128 {
        i128::MAX
    } else {
        (1i128 << (bits - 1)) - 1
    }
}
pub fn max_unsigned(bits: u32) -> i128 {
    debug_assert!((1..=127).contains(&bits));
    if bits >= 127 {
        i128::MAX
    } else {
        (1i128 << bits) - 1
    }
}

/// The low `bits` bits set (all 128 from 128 bits on).
pub fn mask(bits: u32) -> u128 {
    if bits >= 128 {
        u128::MAX
    } else {
        (1u128 << bits) - 1
    }
}

/// Two's-complement wrap of `v` into `bits` bits (signed or unsigned interpretation).
pub fn wrap_bits(v: i128, bits: u32, signed: bool) -> i128 {
    if bits >= 128 {
        return v;
    }
    let m = mask(bits);
    let low = (v as u128) & m;
    if signed && (low >> (bits - 1)) & 1 == 1 {
        (low | !m) as i128
    } else {
        low as i128
    }
}

/// Rounds `raw · 2^-d` (d > 0) to an integer with the given rounding mode.
fn round_shift(raw: i128, d: u32, mode: Rounding) -> i128 {
    debug_assert!(d > 0);
    if d >= 128 {
        // |raw| ≤ 2^127 ≤ 2^(d-1): the value lies in [-1/2, 1/2), the tie only at raw = -2^127, d = 128.
        if raw == 0 {
            return 0;
        }
        let tie = d == 128 && raw == i128::MIN;
        return match mode {
            Rounding::Trn => {
                if raw < 0 {
                    -1
                } else {
                    0
                }
            }
            Rounding::TrnZero => 0,
            Rounding::Rnd | Rounding::RndZero | Rounding::RndConv => 0,
            Rounding::RndInf | Rounding::RndMinInf => {
                if tie {
                    -1
                } else {
                    0
                }
            }
        };
    }
    let fl = raw >> d; // floor
    let mask = if d == 128 {
        u128::MAX
    } else {
        (1u128 << d) - 1
    };
    let rem = (raw as u128) & mask; // raw - fl·2^d, in [0, 2^d)
    if rem == 0 {
        return fl;
    }
    let half = 1u128 << (d - 1);
    let up = fl + 1; // cannot overflow: fl ≤ (2^127-1) >> 1
    match mode {
        Rounding::Trn => fl,
        Rounding::TrnZero => {
            if raw < 0 {
                up
            } else {
                fl
            }
        }
        _ if rem > half => up,
        _ if rem < half => fl,
        // exact tie between fl and up
        Rounding::Rnd => up,
        Rounding::RndZero => {
            if raw < 0 {
                up
            } else {
                fl
            }
        }
        Rounding::RndInf => {
            if raw < 0 {
                fl
            } else {
                up
            }
        }
        Rounding::RndMinInf => fl,
        Rounding::RndConv => {
            if fl & 1 == 0 {
                fl
            } else {
                up
            }
        }
    }
}

/// `cast_F(v)` of the spec: round `raw · 2^-from_frac` to `to`'s step with its rounding mode,
/// then fit it into `to`'s range with its overflow mode. Exactly ap_fixed's assignment.
pub fn cast(raw: i128, from_frac: i32, to: &Format) -> i128 {
    let d = from_frac as i64 - to.frac() as i64;
    let lo = to.min_raw();
    let hi = to.max_raw();
    // q: the rounded value on `to`'s grid, if it is representable in i128; `low`: its value
    // modulo 2^128 (enough for wrap, since formats are at most 128 bits).
    let (q, low): (Option<i128>, i128) = if d > 0 {
        let r = round_shift(raw, d.min(200) as u32, to.rounding);
        (Some(r), r)
    } else {
        let s = (-d) as u32;
        if raw == 0 {
            (Some(0), 0)
        } else if s <= 127 && (raw << s) >> s == raw {
            (Some(raw << s), raw << s)
        } else {
            (None, if s < 128 { raw.wrapping_shl(s) } else { 0 })
        }
    };
    let in_range = matches!(q, Some(v) if v >= lo && v <= hi);
    let sym = to.signed && to.bits >= 2;
    if in_range {
        let v = q.unwrap();
        if to.overflow == Overflow::SatSym && sym && v == lo {
            return -hi;
        }
        return v;
    }
    let negative = raw < 0;
    match to.overflow {
        Overflow::Wrap => wrap_bits(low, to.bits, to.signed),
        Overflow::Sat => {
            if negative {
                lo
            } else {
                hi
            }
        }
        Overflow::SatZero => 0,
        Overflow::SatSym => {
            if negative {
                if sym { -hi } else { lo }
            } else {
                hi
            }
        }
    }
}

/// `cast_F` of a binary32 value: its exact value cast (ap_fixed's assignment from a float);
/// +∞ casts as 2^128 does and −∞ as −2^128 (saturating modes give the extremes, `wrap` and
/// `sat_zero` give 0), as ap_fixed treats them. NaN is not a value and casts to 0.
pub fn cast_f32(v: f32, to: &Format) -> i128 {
    if v.is_nan() {
        return 0;
    }
    if v.is_infinite() {
        return cast(if v > 0.0 { 1 } else { -1 }, -128, to);
    }
    if v == 0.0 {
        return cast(0, 0, to);
    }
    let bits = v.to_bits();
    let exp = ((bits >> 23) & 0xff) as i32;
    let man = (bits & 0x7f_ffff) as i128;
    let (m, e) = if exp == 0 {
        (man, -149)
    } else {
        (man | (1 << 23), exp - 150)
    };
    cast(if bits >> 31 == 1 { -m } else { m }, -e, to)
}

/// Rounds `raw · 2^-from_frac` onto `to`'s grid with its rounding mode, without any overflow
/// handling (the result may lie outside `to`'s range).
pub fn round_to_grid(raw: i128, from_frac: i32, to: &Format) -> i128 {
    let wide = Format {
        bits: 128,
        int: 128 - to.frac(),
        signed: true,
        rounding: to.rounding,
        overflow: Overflow::Sat,
    };
    cast(raw, from_frac, &wide)
}

/// The interval of `cast_fmt(v)` for every v in `[lo, hi]` (raw codes at `from_frac`).
pub fn cast_interval(lo: i128, hi: i128, from_frac: i32, fmt: &Format) -> (i128, i128) {
    let (ql, qh) = (
        round_to_grid(lo, from_frac, fmt),
        round_to_grid(hi, from_frac, fmt),
    );
    let (mn, mx) = (fmt.min_raw(), fmt.max_raw());
    if ql >= mn && qh <= mx {
        return (cast(lo, from_frac, fmt), cast(hi, from_frac, fmt));
    }
    match fmt.overflow {
        Overflow::Wrap => (mn, mx),
        Overflow::Sat | Overflow::SatSym => (cast(lo, from_frac, fmt), cast(hi, from_frac, fmt)),
        Overflow::SatZero => (ql.clamp(mn, mx).min(0), qh.clamp(mn, mx).max(0)),
    }
}

/// Aligns a raw code from `from_frac` to `to_frac ≥ from_frac` exactly (a left shift).
/// Returns None when the result does not fit in i128.
/// The layer-wide format of per-element formats: the narrowest plain format on the finest
/// element grid that holds every element's range exactly (0-bit elements, constant 0, add
/// nothing). Err when every element is 0 bits or the format would be wider than 64 bits.
pub fn common_format(elems: &[Format]) -> Result<Format, String> {
    let live: Vec<&Format> = elems.iter().filter(|f| f.bits > 0).collect();
    let Some(frac) = live.iter().map(|f| f.frac()).max() else {
        return Err(
            "every element is 0 bits (a vector needs at least one element of more than 0 bits)"
                .into(),
        );
    };
    let signed = live.iter().any(|f| f.signed);
    let (mut lo, mut hi) = (0i128, 0i128);
    for f in &live {
        let s = (frac - f.frac()) as u32;
        if s + f.bits > MAX_MODEL_BITS {
            return Err(format!(
                "the elements' formats together need more than {MAX_MODEL_BITS} bits ({f} on a grid of 2^-{frac})"
            ));
        }
        lo = lo.min(f.min_raw() << s);
        hi = hi.max(f.max_raw() << s);
    }
    let bits = if signed {
        signed_width(lo, hi)
    } else {
        (128 - hi.leading_zeros()).max(1)
    };
    if bits > MAX_MODEL_BITS {
        return Err(format!(
            "the elements' formats together need {bits} bits; at most {MAX_MODEL_BITS}"
        ));
    }
    let f = Format::q(bits, bits as i32 - frac);
    Ok(if signed {
        f
    } else {
        Format { signed: false, ..f }
    })
}

/// An element's code in its own format `e` as a code of the layer-wide format `common`.
pub fn elem_to_common(code: i128, e: &Format, common: &Format) -> i128 {
    if e.bits == 0 {
        0
    } else {
        code << (common.frac() - e.frac())
    }
}

/// A code of the layer-wide format `common` (a value of `e`) as a code of `e`.
pub fn common_to_elem(code: i128, e: &Format, common: &Format) -> i128 {
    if e.bits == 0 {
        0
    } else {
        code >> (common.frac() - e.frac())
    }
}

pub fn align(raw: i128, from_frac: i32, to_frac: i32) -> Option<i128> {
    let s = to_frac - from_frac;
    debug_assert!(s >= 0);
    if raw == 0 {
        return Some(0);
    }
    if s > 126 {
        return None;
    }
    let v = raw << s;
    if v >> s == raw { Some(v) } else { None }
}

/// The hls4ml table index: `clamp(trunc_toward_zero(raw · 2^shift) + size/2, 0, size − 1)`.
pub fn table_index(raw: i128, shift: i32, size: usize) -> usize {
    let half = (size / 2) as i128;
    let t: i128 = if shift >= 0 {
        let s = shift as u32;
        if s >= 100 || (raw != 0 && raw.unsigned_abs() >= (1u128 << (126 - s))) {
            raw.signum() << 100
        } else {
            raw << s
        }
    } else {
        let d = (-shift) as u32;
        if d >= 127 {
            0
        } else {
            let q = (raw.unsigned_abs() >> d) as i128;
            if raw < 0 { -q } else { q }
        }
    };
    t.saturating_add(half).clamp(0, size as i128 - 1) as usize
}

/// Smallest signed width holding every integer of `[lo, hi]` (at least 1).
pub fn signed_width(lo: i128, hi: i128) -> u32 {
    fn w(v: i128) -> u32 {
        if v >= 0 {
            129 - v.leading_zeros()
        } else {
            129 - (!v).leading_zeros()
        }
    }
    w(lo).max(w(hi)).max(1)
}

/// Smallest unsigned width holding every integer of `[0, hi]` (at least 1).
pub fn unsigned_width(hi: i128) -> u32 {
    debug_assert!(hi >= 0);
    (128 - hi.leading_zeros()).max(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_spellings() {
        assert_eq!(Format::parse("Q14.4").unwrap(), Format::q(14, 4));
        assert_eq!(Format::parse("UQ8.0").unwrap(), Format::uq(8, 0));
        assert_eq!(Format::parse("Q8.-2").unwrap(), Format::q(8, -2));
        let f = Format::parse("ap_fixed<12,1,AP_RND_CONV,AP_SAT>").unwrap();
        assert_eq!(
            f,
            Format::q(12, 1).with_modes(Rounding::RndConv, Overflow::Sat)
        );
        assert_eq!(
            Format::parse("fixed<16,6,RND,SAT>").unwrap(),
            Format::q(16, 6).with_modes(Rounding::Rnd, Overflow::Sat)
        );
        assert_eq!(Format::parse("ufixed<8,0>").unwrap(), Format::uq(8, 0));
        assert_eq!(Format::parse("ap_ufixed<8,3>").unwrap(), Format::uq(8, 3));
        assert!(
            Format::parse("ap_fixed<8,3,AP_RND,AP_SAT,2>")
                .unwrap_err()
                .contains("saturation bits")
        );
        assert!(Format::parse("Q14").is_err());
        assert_eq!(
            Format::parse("ap_fixed<12,1,AP_RND_CONV,AP_SAT>")
                .unwrap()
                .to_string(),
            "ap_fixed<12,1,AP_RND_CONV,AP_SAT>"
        );
    }

    #[test]
    fn cast_by_hand() {
        // 0.75 in Q8.4 (raw 12, frac 4) to Q4.2 (frac 2) trn: 0.75 -> raw 3
        assert_eq!(cast(12, 4, &Format::q(4, 2)), 3);
        // -0.625 (raw -10 at frac 4) to frac 2: -2.5 steps
        let f = Format::q(8, 6);
        assert_eq!(
            cast(-10, 4, &f.with_modes(Rounding::Trn, Overflow::Wrap)),
            -3
        );
        assert_eq!(
            cast(-10, 4, &f.with_modes(Rounding::TrnZero, Overflow::Wrap)),
            -2
        );
        assert_eq!(
            cast(-10, 4, &f.with_modes(Rounding::Rnd, Overflow::Wrap)),
            -2
        );
        assert_eq!(
            cast(-10, 4, &f.with_modes(Rounding::RndZero, Overflow::Wrap)),
            -2
        );
        assert_eq!(
            cast(-10, 4, &f.with_modes(Rounding::RndInf, Overflow::Wrap)),
            -3
        );
        assert_eq!(
            cast(-10, 4, &f.with_modes(Rounding::RndMinInf, Overflow::Wrap)),
            -3
        );
        assert_eq!(
            cast(-10, 4, &f.with_modes(Rounding::RndConv, Overflow::Wrap)),
            -2
        );
        // overflow: 200 into Q8.8 (range -128..127)
        let g = Format::q(8, 8);
        assert_eq!(cast(200, 0, &g), -56);
        assert_eq!(
            cast(200, 0, &g.with_modes(Rounding::Trn, Overflow::Sat)),
            127
        );
        assert_eq!(
            cast(200, 0, &g.with_modes(Rounding::Trn, Overflow::SatZero)),
            0
        );
        assert_eq!(
            cast(-200, 0, &g.with_modes(Rounding::Trn, Overflow::SatSym)),
            -127
        );
        assert_eq!(
            cast(-128, 0, &g.with_modes(Rounding::Trn, Overflow::SatSym)),
            -127
        );
        // unsigned
        assert_eq!(cast(-1, 0, &Format::uq(4, 4)), 15);
        assert_eq!(
            cast(
                -1,
                0,
                &Format::uq(4, 4).with_modes(Rounding::Trn, Overflow::Sat)
            ),
            0
        );
    }

    #[test]
    fn widths() {
        assert_eq!(signed_width(-128, 127), 8);
        assert_eq!(signed_width(0, 0), 1);
        assert_eq!(signed_width(-1, 0), 1);
        assert_eq!(signed_width(0, 1), 2);
        assert_eq!(unsigned_width(255), 8);
        assert_eq!(wrap_bits(200, 8, true), -56);
        assert_eq!(wrap_bits(-1, 4, false), 15);
    }
}
