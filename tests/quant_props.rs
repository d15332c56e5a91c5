//! Property tests of `mlp2rtl::quant` against an independent exact oracle.
//!
//! The oracle represents every value as a `BigRational`, rounds it with explicit
//! floor / ceil / compare-to-one-half logic per rounding mode, and applies the overflow mode
//! with modular arithmetic on `BigInt`. It shares no code with `src/quant`.
//!
//! For the activations the oracle encloses tanh / sigmoid in a rational interval (analytic
//! bounds far out in the tails, alternating Taylor series with rigorous error brackets near
//! zero) and only decides a case when no rounding boundary lies inside the interval.

use std::cmp::Ordering;

use mlp2rtl::quant::{
    ActKind, Format, Overflow, Rounding, cast, exact_act_cast, format_decimal, parse_decimal,
    signed_width, unsigned_width, wrap_bits,
};
use num_bigint::BigInt;
use num_integer::Integer;
use num_rational::BigRational;
use num_traits::{One, Signed, ToPrimitive, Zero};
use proptest::prelude::*;
use proptest::test_runner::Config;

// ---------------------------------------------------------------------------------------------
// configuration

fn config(cases: u32) -> Config {
    Config {
        cases,
        failure_persistence: None,
        max_shrink_iters: 4096,
        ..Config::default()
    }
}

// ---------------------------------------------------------------------------------------------
// exact oracle

fn big(v: i128) -> BigInt {
    BigInt::from(v)
}

fn pow2(e: u32) -> BigInt {
    BigInt::one() << (e as usize)
}

/// 2^e as a rational, for any sign of e.
fn pow2_rat(e: i64) -> BigRational {
    if e >= 0 {
        BigRational::from_integer(pow2(e as u32))
    } else {
        BigRational::new(BigInt::one(), pow2((-e) as u32))
    }
}

fn rat_int(v: BigInt) -> BigRational {
    BigRational::from_integer(v)
}

fn half() -> BigRational {
    BigRational::new(BigInt::one(), BigInt::from(2))
}

/// The real value `raw · 2^-frac`.
fn value_of(raw: i128, frac: i32) -> BigRational {
    rat_int(big(raw)) * pow2_rat(-(frac as i64))
}

/// Code range of a format, computed from the definition (not from the crate).
fn range_of(f: &Format) -> (BigInt, BigInt) {
    if f.signed {
        (-pow2(f.bits - 1), pow2(f.bits - 1) - 1)
    } else {
        (BigInt::zero(), pow2(f.bits) - 1)
    }
}

/// Rounds a rational to an integer with the given mode.
fn round_rat(y: &BigRational, mode: Rounding) -> BigInt {
    let (n, d) = (y.numer(), y.denom()); // d > 0
    let (fl, rem) = n.div_mod_floor(d); // y = fl + rem/d, 0 ≤ rem < d
    if rem.is_zero() {
        return fl; // already an integer
    }
    let ce: BigInt = &fl + 1u32;
    let neg = n.is_negative();
    let toward_zero = if neg { ce.clone() } else { fl.clone() };
    let away_from_zero = if neg { fl.clone() } else { ce.clone() };
    match mode {
        Rounding::Trn => fl,
        Rounding::TrnZero => toward_zero,
        // compare the fractional part rem/d with 1/2
        _ => match (rem * 2u32).cmp(d) {
            Ordering::Less => fl,
            Ordering::Greater => ce,
            Ordering::Equal => match mode {
                Rounding::Rnd => ce,
                Rounding::RndZero => toward_zero,
                Rounding::RndInf => away_from_zero,
                Rounding::RndMinInf => fl,
                Rounding::RndConv => {
                    if fl.is_even() {
                        fl
                    } else {
                        ce
                    }
                }
                Rounding::Trn | Rounding::TrnZero => unreachable!(),
            },
        },
    }
}

/// Fits an integer code into the format's range with its overflow mode.
fn fit(k: BigInt, f: &Format) -> BigInt {
    let (lo, hi) = range_of(f);
    let sym = f.signed && f.bits >= 2;
    if k >= lo && k <= hi {
        if f.overflow == Overflow::SatSym && sym && k == lo {
            return -hi;
        }
        return k;
    }
    match f.overflow {
        Overflow::Wrap => wrap_oracle(&k, f.bits, f.signed),
        Overflow::Sat => {
            if k < lo {
                lo
            } else {
                hi
            }
        }
        Overflow::SatZero => BigInt::zero(),
        Overflow::SatSym => {
            if k < lo {
                if sym { -hi } else { lo }
            } else {
                hi
            }
        }
    }
}

fn wrap_oracle(k: &BigInt, bits: u32, signed: bool) -> BigInt {
    let m = pow2(bits);
    let r = k.mod_floor(&m); // in [0, 2^bits)
    if signed && r >= pow2(bits - 1) {
        r - m
    } else {
        r
    }
}

/// cast_F(v) for a rational v: round to F's step, then fit F's range.
fn oracle_cast_value(v: &BigRational, f: &Format) -> BigInt {
    let scaled = v * pow2_rat(f.frac() as i64);
    fit(round_rat(&scaled, f.rounding), f)
}

fn oracle_cast(raw: i128, from_frac: i32, f: &Format) -> BigInt {
    // the value raw·2^-from_frac in units of F's step 2^-frac, as one rational
    let e = f.frac() as i64 - from_frac as i64;
    let scaled = if e >= 0 {
        rat_int(big(raw) << (e as usize))
    } else {
        // not reduced: round_rat only needs a positive denominator
        BigRational::new_raw(big(raw), pow2((-e) as u32))
    };
    fit(round_rat(&scaled, f.rounding), f)
}

/// Signed 1-bit sat_sym is outside the spec ("it needs a signed format of at least 2 bits").
fn supported(f: &Format) -> bool {
    !(f.overflow == Overflow::SatSym && f.signed && f.bits < 2)
}

// ---------------------------------------------------------------------------------------------
// strategies

fn rounding() -> impl Strategy<Value = Rounding> {
    prop::sample::select(Rounding::ALL.to_vec())
}

fn overflow() -> impl Strategy<Value = Overflow> {
    prop::sample::select(Overflow::ALL.to_vec())
}

/// Targets: widths 1..=128 (unsigned at most 127, the widest unsigned code an i128 holds),
/// integer bits negative, zero, inside and beyond the width, and extreme.
fn target_format() -> impl Strategy<Value = Format> {
    let bits = prop_oneof![
        5 => 1u32..=64,
        2 => 65u32..=128,
        2 => prop::sample::select(vec![1u32, 2, 3, 63, 64, 65, 126, 127, 128]),
    ];
    (bits, any::<bool>(), rounding(), overflow())
        .prop_flat_map(|(bits, signed, r, o)| {
            let b = bits as i32;
            let int = prop_oneof![
                3 => -8i32..=8,
                3 => (b - 6)..=(b + 8),
                1 => -256i32..=256,
                1 => prop::sample::select(vec![-256i32, -130, -129, -128, -2, -1, 0, 1, 2, 129, 256]),
            ];
            (Just((bits, signed, r, o)), int)
        })
        .prop_map(|((bits, signed, r, o), int)| {
            let bits = if !signed && bits == 128 { 127 } else { bits };
            let f = Format { bits, int, signed, rounding: r, overflow: o };
            if supported(&f) { f } else { f.with_modes(r, Overflow::Sat) }
        })
}

fn clamp_i128(v: BigInt) -> i128 {
    v.to_i128().unwrap_or(if v.is_negative() {
        i128::MIN
    } else {
        i128::MAX
    })
}

/// A source code and its fractional bits, aimed at the interesting parts of `f`:
/// arbitrary codes, ties, codes that land next to the range limits, extremes.
fn source_for(f: Format) -> impl Strategy<Value = (i128, i32)> {
    let d = prop_oneof![
        4 => -70i32..=70,
        2 => -140i32..=140,
        1 => prop::sample::select(vec![
            -400i32, -300, -200, -130, -129, -128, -127, -126, -65, -64, -63, -1, 0, 1, 2, 63, 64, 65,
            126, 127, 128, 129, 130, 200, 300, 400,
        ]),
    ];
    (d, 0u8..6, any::<i128>(), any::<u64>(), -4i64..=4, 0u32..128).prop_map(
        move |(d, kind, r, u, small, sh)| {
            let from_frac = f.frac() + d;
            let raw: i128 = match kind {
                // arbitrary code of arbitrary magnitude
                0 => r >> sh,
                // small code
                1 => r % 5000,
                // exact tie between two codes of the target: odd multiple of 2^(d-1)
                2 => {
                    if (1..=127).contains(&d) {
                        let cap = 127 - d as u32; // t in [-2^cap, 2^cap)
                        let t_full = r >> (d as u32);
                        let t = if u & 1 == 0 {
                            let s = r % 1000;
                            s.clamp(-(1i128 << cap), (1i128 << cap) - 1)
                        } else {
                            t_full
                        };
                        (2 * t + 1) << (d as u32 - 1)
                    } else if d == 128 {
                        i128::MIN // -1/2 of a target step: the only tie at this distance
                    } else {
                        r >> sh
                    }
                }
                // next to a range limit (or zero) of the target, after rounding
                3 | 4 => {
                    let (lo, hi) = range_of(&f);
                    let c = match u % 9 {
                        0 => lo.clone() - 1,
                        1 => lo.clone(),
                        2 => lo + 1,
                        3 => hi.clone() - 1,
                        4 => hi.clone(),
                        5 => hi + 1,
                        6 => BigInt::zero(),
                        7 => BigInt::from(-1),
                        _ => BigInt::from(1),
                    };
                    if d > 0 {
                        let step = pow2(d as u32);
                        let off = match (u >> 8) % 4 {
                            0 => pow2(d as u32 - 1),
                            1 => -pow2(d as u32 - 1),
                            2 => BigInt::from(small),
                            _ => (BigInt::from(r).mod_floor(&(step.clone() * 2))) - &step,
                        };
                        clamp_i128(c * step + off)
                    } else {
                        // a coarser source: raw·2^-d is the target code, so only multiples of
                        // 2^-d are reachable; take the nearest ones
                        clamp_i128(c.div_floor(&pow2((-d) as u32)) + small)
                    }
                }
                // extremes
                _ => [
                    i128::MIN,
                    i128::MIN + 1,
                    i128::MAX,
                    i128::MAX - 1,
                    -1,
                    1,
                    0,
                    i128::MIN / 2,
                ][(u % 8) as usize],
            };
            (raw, from_frac)
        },
    )
}

fn cast_case() -> impl Strategy<Value = (Format, i128, i32)> {
    target_format()
        .prop_flat_map(|f| (Just(f), source_for(f)))
        .prop_map(|(f, (r, ff))| (f, r, ff))
}

// ---------------------------------------------------------------------------------------------
// cast

fn check_cast(raw: i128, from_frac: i32, f: &Format) -> Result<(), TestCaseError> {
    let got = cast(raw, from_frac, f);
    let want = oracle_cast(raw, from_frac, f);
    prop_assert_eq!(
        big(got),
        want,
        "cast({}, {}, {}) [bits {} int {} signed {}]",
        raw,
        from_frac,
        f,
        f.bits,
        f.int,
        f.signed
    );
    prop_assert!(got >= f.min_raw() && got <= f.max_raw());
    if f.overflow == Overflow::SatSym && f.signed {
        prop_assert_ne!(got, f.min_raw(), "sat_sym produced the most negative code");
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(5000))]

    /// Every rounding × overflow mode, signed and unsigned, widths 1..=128, any integer bits,
    /// shifts in both directions (including ≥ 128), ties, range limits and extreme codes.
    #[test]
    fn cast_matches_exact_oracle((f, raw, from_frac) in cast_case()) {
        check_cast(raw, from_frac, &f)?;
    }

    /// Casting an in-range code to its own format is the identity, except that sat_sym maps the
    /// most negative code of a signed format (≥ 2 bits) to −max.
    #[test]
    fn cast_in_range_code_is_identity(f in target_format(), r in any::<i128>(), sh in 0u32..128) {
        let (lo, hi) = (f.min_raw(), f.max_raw());
        let span = big(hi) - big(lo) + 1;
        let c = clamp_i128(big(lo) + (big(r >> sh)).mod_floor(&span));
        let got = cast(c, f.frac(), &f);
        let want = if f.overflow == Overflow::SatSym && f.signed && f.bits >= 2 && c == lo { -hi } else { c };
        prop_assert_eq!(got, want, "cast({}, {}, {})", c, f.frac(), f);
        // and then casting again changes nothing
        prop_assert_eq!(cast(got, f.frac(), &f), got);
    }

    /// cast is idempotent and, with a saturating overflow mode, monotone.
    #[test]
    fn cast_idempotent_and_monotone_when_saturating(
        (f, a, from_frac) in cast_case(),
        delta in prop_oneof![0i128..=3, any::<i128>()],
    ) {
        let ca = cast(a, from_frac, &f);
        prop_assert_eq!(cast(ca, f.frac(), &f), ca, "not idempotent at cast({}, {}, {})", a, from_frac, f);
        let b = a.saturating_add(delta.saturating_abs());
        let cb = cast(b, from_frac, &f);
        if matches!(f.overflow, Overflow::Sat | Overflow::SatSym) {
            prop_assert!(ca <= cb, "not monotone: cast({a})={ca} > cast({b})={cb} at from_frac {from_frac}, {f}");
        }
    }

    /// The rounding step alone, through a format too wide to overflow: only the rounding rule.
    #[test]
    fn rounding_of_ties_and_near_ties(
        r in rounding(),
        d in 1u32..=126,
        t in -100_000i128..=100_000,
        eps in -1i128..=1,
    ) {
        // keep |2t+1|·2^(d-1) ≤ 2^126
        let cap = 1i128 << (126 - d).min(20);
        let t = t.clamp(-cap, cap - 1);
        // value (2t+1)/2 + eps·2^-d of a step: an exact tie when eps = 0
        let raw = ((2 * t + 1) << (d - 1)) + eps;
        let f = Format::q(128, 128).with_modes(r, Overflow::Wrap); // frac 0
        let got = cast(raw, d as i32, &f);
        let want = round_rat(&value_of(raw, d as i32), r);
        prop_assert_eq!(big(got), want.clone());
        // spelled out for the exact tie
        if eps == 0 {
            let (lo, hi) = (t, t + 1);
            let expect = match r {
                Rounding::Trn => lo,
                Rounding::TrnZero => if t < 0 { hi } else { lo },
                Rounding::Rnd => hi,
                Rounding::RndZero => if t < 0 { hi } else { lo },
                Rounding::RndInf => if t < 0 { lo } else { hi },
                Rounding::RndMinInf => lo,
                Rounding::RndConv => if lo % 2 == 0 { lo } else { hi },
            };
            prop_assert_eq!(got, expect);
        }
    }
}

/// Hand-picked corners, exhaustively over all modes: 1-bit formats, the most negative code,
/// 128-bit targets, i128 extremes, shifts of exactly 126/127/128 bits and beyond.
#[test]
fn cast_corners_exhaustive() {
    let mut formats = Vec::new();
    for &(bits, int) in &[
        (1u32, 1i32),
        (1, 0),
        (1, -3),
        (1, 5),
        (2, 1),
        (2, 2),
        (3, -1),
        (4, 6),
        (8, -2),
        (8, 8),
        (16, 4),
        (63, 1),
        (64, 64),
        (64, 0),
        (65, 70),
        (127, 127),
        (127, 0),
        (128, 128),
        (128, 1),
        (128, 0),
        (128, -1),
    ] {
        for signed in [true, false] {
            let bits = if !signed && bits == 128 { 127 } else { bits };
            formats.push(Format {
                bits,
                int,
                signed,
                rounding: Rounding::Trn,
                overflow: Overflow::Wrap,
            });
        }
    }
    let raws: Vec<i128> = vec![
        0,
        1,
        -1,
        2,
        -2,
        3,
        -3,
        i128::MIN,
        i128::MIN + 1,
        i128::MAX,
        i128::MAX - 1,
        1 << 126,
        -(1 << 126),
        (1 << 126) + (1 << 125),
        -(1 << 126) - (1 << 125),
        1 << 63,
        -(1i128 << 63),
        (1 << 64) - 1,
    ];
    let ds: Vec<i32> = vec![
        -300, -129, -128, -127, -126, -125, -64, -1, 0, 1, 2, 63, 64, 125, 126, 127, 128, 129, 300,
    ];
    let mut failures = Vec::new();
    let mut checked = 0u32;
    for base in &formats {
        for &raw in &raws {
            for &d in &ds {
                let from_frac = base.frac() + d;
                // the exact value in units of the target step, rounded once per mode
                let scaled = rat_int(big(raw)) * pow2_rat(-(d as i64));
                for r in Rounding::ALL {
                    let k = round_rat(&scaled, r);
                    for o in Overflow::ALL {
                        let f = base.with_modes(r, o);
                        if !supported(&f) {
                            continue;
                        }
                        let got = cast(raw, from_frac, &f);
                        let want = fit(k.clone(), &f);
                        checked += 1;
                        if big(got) != want {
                            failures.push(format!(
                                "cast({raw}, {from_frac}, {f} [bits {} int {} signed {}]) = {got}, expected {want}",
                                f.bits, f.int, f.signed
                            ));
                        }
                    }
                }
            }
        }
    }
    let shown: Vec<&str> = failures.iter().take(20).map(String::as_str).collect();
    assert!(checked > 100_000);
    assert!(
        failures.is_empty(),
        "{} mismatches, first ones:\n{}",
        failures.len(),
        shown.join("\n")
    );
}

/// 1-bit formats and sat_sym, spelled out.
#[test]
fn one_bit_formats_and_sat_sym_by_hand() {
    let s1 = Format::q(1, 1); // holds {-1, 0}
    let u1 = Format::uq(1, 1); // holds {0, 1}
    assert_eq!((s1.min_raw(), s1.max_raw()), (-1, 0));
    assert_eq!((u1.min_raw(), u1.max_raw()), (0, 1));
    assert_eq!(cast(1, 0, &s1), -1); // wrap
    assert_eq!(cast(1, 0, &s1.with_modes(Rounding::Trn, Overflow::Sat)), 0);
    assert_eq!(
        cast(-2, 0, &s1.with_modes(Rounding::Trn, Overflow::Sat)),
        -1
    );
    assert_eq!(
        cast(-2, 0, &s1.with_modes(Rounding::Trn, Overflow::SatZero)),
        0
    );
    assert_eq!(cast(-1, 0, &s1), -1);
    assert_eq!(cast(2, 0, &u1), 0);
    assert_eq!(cast(-1, 0, &u1), 1);
    assert_eq!(cast(-1, 0, &u1.with_modes(Rounding::Trn, Overflow::Sat)), 0);
    assert_eq!(
        cast(-1, 0, &u1.with_modes(Rounding::Trn, Overflow::SatSym)),
        0
    );
    assert_eq!(
        cast(5, 0, &u1.with_modes(Rounding::Trn, Overflow::SatSym)),
        1
    );
    // sat_sym: the in-range most negative code becomes -max
    let q = Format::q(8, 8).with_modes(Rounding::Trn, Overflow::SatSym);
    assert_eq!(cast(-128, 0, &q), -127);
    assert_eq!(cast(-129, 0, &q), -127);
    assert_eq!(cast(-127, 0, &q), -127);
    assert_eq!(cast(128, 0, &q), 127);
    // also when reached by rounding: -127.5 rounds (trn) to -128, then becomes -127
    assert_eq!(cast(-255, 1, &q), -127);
    // unsigned sat_sym is sat
    let u = Format::uq(8, 8).with_modes(Rounding::Trn, Overflow::SatSym);
    assert_eq!(cast(0, 0, &u), 0);
    assert_eq!(cast(-5, 0, &u), 0);
    assert_eq!(cast(300, 0, &u), 255);
    // Q4.6: step 4; Q8.-2: step 2^-10, range [-1/8, 1/8)
    assert_eq!(
        cast(
            6,
            0,
            &Format::q(4, 6).with_modes(Rounding::Rnd, Overflow::Wrap)
        ),
        2
    ); // 6/4 = 1.5 -> 2
    assert_eq!(
        cast(
            1,
            3,
            &Format::q(8, -2).with_modes(Rounding::Trn, Overflow::Sat)
        ),
        127
    );
    assert_eq!(
        cast(
            -1,
            3,
            &Format::q(8, -2).with_modes(Rounding::Trn, Overflow::Sat)
        ),
        -128
    );
    assert_eq!(
        cast(
            -1,
            3,
            &Format::q(8, -2).with_modes(Rounding::Trn, Overflow::SatSym)
        ),
        -127
    );
}

/// A 128-bit signed target whose most negative code is exactly `-1 · 2^127` of the source:
/// the value is in range, so no overflow mode may change it (sat_sym turns it into −max).
#[test]
fn most_negative_128_bit_code_reached_by_a_127_bit_left_shift() {
    let base = Format::q(128, 1); // frac 127, range [-1, 1)
    for r in Rounding::ALL {
        for o in Overflow::ALL {
            let f = base.with_modes(r, o);
            let want = if o == Overflow::SatSym {
                -i128::MAX
            } else {
                i128::MIN
            };
            assert_eq!(cast(-1, 0, &f), want, "cast(-1, 0, {f})");
            assert_eq!(big(want), oracle_cast(-1, 0, &f));
        }
    }
}

// ---------------------------------------------------------------------------------------------
// wrap_bits, signed_width, unsigned_width

fn signed_width_oracle(lo: i128, hi: i128) -> u32 {
    (1u32..=128)
        .find(|&w| big(lo) >= -pow2(w - 1) && big(hi) < pow2(w - 1))
        .expect("128 bits hold every i128")
}

fn unsigned_width_oracle(hi: i128) -> u32 {
    (1u32..=127)
        .find(|&w| big(hi) < pow2(w))
        .expect("127 bits hold every non-negative i128")
}

fn spread_i128() -> impl Strategy<Value = i128> {
    prop_oneof![
        (any::<i128>(), 0u32..128).prop_map(|(r, s)| r >> s),
        prop::sample::select(vec![
            0i128,
            1,
            -1,
            2,
            -2,
            i128::MIN,
            i128::MAX,
            i128::MIN + 1,
            i128::MAX - 1
        ]),
        (0u32..127, -1i128..=1, any::<bool>()).prop_map(|(k, e, n)| {
            let p = 1i128 << k;
            if n { -p + e } else { p + e }
        }),
    ]
}

proptest! {
    #![proptest_config(config(5000))]

    #[test]
    fn wrap_bits_matches_modular_oracle(v in spread_i128(), bits in 1u32..=128, signed in any::<bool>()) {
        let bits = if !signed && bits == 128 { 127 } else { bits };
        let got = wrap_bits(v, bits, signed);
        prop_assert_eq!(big(got), wrap_oracle(&big(v), bits, signed), "wrap_bits({}, {}, {})", v, bits, signed);
    }

    #[test]
    fn signed_width_matches_oracle(a in spread_i128(), b in spread_i128()) {
        let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
        let w = signed_width(lo, hi);
        prop_assert_eq!(w, signed_width_oracle(lo, hi), "signed_width({}, {})", lo, hi);
        // the width is tight and sufficient, as a format
        let f = Format::q(w, w as i32);
        prop_assert!(f.min_raw() <= lo && hi <= f.max_raw());
    }

    #[test]
    fn unsigned_width_matches_oracle(a in spread_i128()) {
        let hi = if a < 0 { !a } else { a };
        prop_assert_eq!(unsigned_width(hi), unsigned_width_oracle(hi), "unsigned_width({})", hi);
    }
}

// ---------------------------------------------------------------------------------------------
// decimal text

/// Independent reading of the canonical text: checks the spelling rules and returns the value.
fn read_canonical(s: &str) -> Result<BigRational, String> {
    if s.contains(['e', 'E', '+']) {
        return Err("exponent or plus sign".into());
    }
    if s == "-0.0" {
        return Err("negative zero".into());
    }
    let (neg, body) = match s.strip_prefix('-') {
        Some(b) => (true, b),
        None => (false, s),
    };
    let (ip, fp) = body.split_once('.').ok_or("no decimal point")?;
    if ip.is_empty() || !ip.bytes().all(|b| b.is_ascii_digit()) {
        return Err("bad integer part".into());
    }
    if ip.len() > 1 && ip.starts_with('0') {
        return Err("leading zero".into());
    }
    if fp.is_empty() || !fp.bytes().all(|b| b.is_ascii_digit()) {
        return Err("no digit after the point".into());
    }
    if fp.len() > 1 && fp.ends_with('0') {
        return Err("trailing zeros beyond one".into());
    }
    let ten_n = num_traits::pow(BigInt::from(10), fp.len());
    let n: BigInt = format!("{ip}{fp}").parse().map_err(|_| "digits")?;
    let v = BigRational::new(n, ten_n);
    Ok(if neg { -v } else { v })
}

fn decimal_frac() -> impl Strategy<Value = i32> {
    prop_oneof![4 => -70i32..=140, 1 => -1000i32..=1000, 1 => prop::sample::select(vec![-1000i32, -128, -1, 0, 1, 127, 128, 320, 1000])]
}

proptest! {
    #![proptest_config(config(3000))]

    #[test]
    fn format_decimal_is_canonical_and_round_trips(raw in spread_i128(), frac in decimal_frac()) {
        let s = format_decimal(raw, frac);
        let v = read_canonical(&s).map_err(|e| TestCaseError::fail(format!("`{s}`: {e}")))?;
        prop_assert_eq!(&v, &value_of(raw, frac), "`{}` is not the value of {} at frac {}", s, raw, frac);
        if raw == 0 {
            prop_assert_eq!(s.as_str(), "0.0");
        }
        let d = parse_decimal(&s);
        prop_assert!(d.is_some(), "parse_decimal rejected `{}`", s);
        let d = d.unwrap();
        prop_assert_eq!(d.exact_raw(frac), Some(big(raw)), "round trip of `{}` at frac {}", s, frac);
        prop_assert_eq!(d.is_negative(), raw < 0);
        // one more fractional bit is still exact; one fewer only if raw is even
        prop_assert_eq!(d.exact_raw(frac + 1), Some(big(raw) * 2));
        let coarser = d.exact_raw(frac - 1);
        if raw % 2 == 0 {
            prop_assert_eq!(coarser, Some(big(raw / 2)));
        } else {
            prop_assert_eq!(coarser, None);
        }
    }

    /// Other spellings of a decimal (exponents, signs, leading/trailing zeros, `.5`, `5.`):
    /// grid membership, floor/ceil and rnd_conv rounding against the rational value.
    #[test]
    fn parse_decimal_spellings_against_rationals(
        neg in any::<bool>(),
        plus in any::<bool>(),
        ip in "[0-9]{0,25}",
        fp in "[0-9]{0,25}",
        exp in prop::option::of(-40i32..=40),
        upper in any::<bool>(),
        frac in -20i32..=80,
    ) {
        prop_assume!(!(ip.is_empty() && fp.is_empty()));
        let mut s = String::new();
        if neg { s.push('-') } else if plus { s.push('+') }
        s.push_str(&ip);
        if !fp.is_empty() || ip.is_empty() || plus { s.push('.'); s.push_str(&fp); }
        if let Some(e) = exp { s.push(if upper { 'E' } else { 'e' }); s.push_str(&e.to_string()); }

        let digits: BigInt = format!("0{ip}{fp}").parse().unwrap();
        let mut v = rat_int(digits) / rat_int(num_traits::pow(BigInt::from(10), fp.len()));
        if let Some(e) = exp {
            let p = rat_int(num_traits::pow(BigInt::from(10), e.unsigned_abs() as usize));
            v = if e >= 0 { v * p } else { v / p };
        }
        if neg { v = -v; }

        let d = parse_decimal(&s);
        prop_assert!(d.is_some(), "rejected `{}`", s);
        let d = d.unwrap();
        let scaled = &v * pow2_rat(frac as i64);
        let want_exact = if scaled.is_integer() { Some(scaled.to_integer()) } else { None };
        prop_assert_eq!(d.exact_raw(frac), want_exact, "`{}` at frac {}", s, frac);
        prop_assert_eq!(d.floor_ceil_raw(frac), (scaled.floor().to_integer(), scaled.ceil().to_integer()));
        prop_assert_eq!(d.round_conv_raw(frac), round_rat(&scaled, Rounding::RndConv));
    }
}

// ---------------------------------------------------------------------------------------------
// Format::parse / Display

proptest! {
    #![proptest_config(config(3000))]

    #[test]
    fn format_display_parse_round_trip(
        bits in prop_oneof![1u32..=128, 1u32..=999_999],
        int in prop_oneof![-300i32..=300, -999_999i32..=999_999],
        signed in any::<bool>(),
        r in rounding(),
        o in overflow(),
    ) {
        let f = Format { bits, int, signed, rounding: r, overflow: o };
        let text = f.to_string();
        prop_assert_eq!(Format::parse(&text), Ok(f), "`{}`", text);
        // canonical spelling: QM.N / UQM.N exactly for trn/wrap
        let short = format!("{}Q{}.{}", if signed { "" } else { "U" }, bits, int);
        prop_assert_eq!(text == short, r == Rounding::Trn && o == Overflow::Wrap, "`{}`", text);
        // other spellings of the same format
        let u = if signed { "" } else { "u" };
        let long = format!("ap_{u}fixed<{bits},{int},AP_{},AP_{}>", r.name().to_uppercase(), o.name().to_uppercase());
        prop_assert_eq!(Format::parse(&long), Ok(f), "`{}`", long);
        let bare = format!("{u}fixed< {bits} , {int} , {} , {} >", r.name(), o.name().to_uppercase());
        prop_assert_eq!(Format::parse(&bare), Ok(f), "`{}`", bare);
        if r == Rounding::Trn && o == Overflow::Wrap {
            prop_assert_eq!(Format::parse(&format!("ap_{u}fixed<{bits},{int}>")), Ok(f));
        }
        prop_assert_eq!(f.frac(), bits as i32 - int);
    }
}

// ---------------------------------------------------------------------------------------------
// activations

/// An enclosure of f(x): either its exact value or an open interval (lo, hi) holding it.
enum Encl {
    Exact(BigRational),
    Open(BigRational, BigRational),
}

/// An interval [lo, hi]·2^-w of non-negative fixed-point numbers.
#[derive(Clone)]
struct Iv {
    lo: BigInt,
    hi: BigInt,
}

/// [lo, hi] ∋ e^{-r}·2^w for a rational 0 ≤ r ≤ 1 whose denominator divides 2^w.
///
/// Taylor terms c_k = ⌊c_{k-1}·r/k⌋ (c_0 = 2^w) undershoot the exact t_k·2^w by less than k
/// units each (induction: e_k < e_{k-1}·r/k + 1); the series alternates with non-increasing
/// terms, so once c_n = 0 the tail is below t_n·2^w < n units. Total error < n² + n units.
fn exp_neg_unit(r: &BigRational, w: u32) -> Iv {
    let scale = pow2(w);
    let rr = r * rat_int(scale.clone());
    assert!(rr.is_integer(), "r must lie on the 2^-w grid");
    let rr = rr.to_integer();
    let mut sum = scale.clone();
    let mut term = scale;
    let mut n = 0u32;
    loop {
        n += 1;
        term = ((&term * &rr) >> (w as usize)) / BigInt::from(n);
        if term.is_zero() {
            break;
        }
        if n % 2 == 1 {
            sum -= &term;
        } else {
            sum += &term;
        }
    }
    let err = BigInt::from((n as u64 + 1) * (n as u64 + 1));
    Iv {
        lo: &sum - &err,
        hi: sum + err,
    }
}

/// Interval product of non-negative intervals at scale 2^w, rounded outward.
fn mul_iv(a: &Iv, b: &Iv, w: u32) -> Iv {
    let lo = (&a.lo * &b.lo) >> (w as usize); // floor
    let hi_exact = &a.hi * &b.hi;
    let hi = (&hi_exact >> (w as usize)) + 1; // ≥ ceil
    Iv {
        lo: lo.max(BigInt::zero()),
        hi,
    }
}

/// [lo, hi]·2^-w ∋ e^{-b} for a rational b ≥ 0 on the 2^-w grid: e^{-⌊b⌋} by square-and-multiply
/// of an enclosure of e^{-1}, times e^{-(b-⌊b⌋)}.
fn exp_neg(b: &BigRational, w: u32) -> Iv {
    let m = b.floor().to_integer().to_u64().expect("moderate argument");
    let r = b - b.floor();
    let mut acc = exp_neg_unit(&r, w);
    let mut base = exp_neg_unit(&BigRational::one(), w);
    let mut e = m;
    while e > 0 {
        if e & 1 == 1 {
            acc = mul_iv(&acc, &base, w);
        }
        e >>= 1;
        if e > 0 {
            base = mul_iv(&base, &base, w);
        }
    }
    acc
}

/// Encloses tanh(x) or sigmoid(x) for x = raw·2^-frac. `p = None` asks for the analytic tail
/// bounds only (tightened to 2^-cap at most); `Some(w)` computes with w-bit fixed point.
fn act_enclosure(kind: ActKind, raw: i128, frac: i32, p: Option<u32>, cap: u64) -> Option<Encl> {
    let x = value_of(raw, frac);
    if raw == 0 {
        return Some(Encl::Exact(match kind {
            ActKind::Tanh => BigRational::zero(),
            ActKind::Sigmoid => half(),
        }));
    }
    let neg = raw < 0;
    let a = x.abs();
    // b: the argument of the exponential, e^{-b}
    let b = match kind {
        ActKind::Tanh => &a * rat_int(BigInt::from(2)),
        ActKind::Sigmoid => a.clone(),
    };
    let one = BigRational::one();
    let (lo, hi) = match p {
        None => {
            // e^{-b} < 2^{-b} ≤ 2^{-⌊b⌋} ≤ 2^{-fb} =: v (e > 2). Then
            //   tanh(a) = (1-u)/(1+u) ∈ (1 - 2v, 1),  σ(a) = 1/(1+u) ∈ (1 - v, 1),
            //   σ(-a) = u/(1+u) ∈ (0, v).
            let fb = b.floor().to_integer().to_u64().unwrap_or(u64::MAX).min(cap);
            if fb < 2 {
                return None;
            }
            let v = pow2_rat(-(fb as i64));
            match (kind, neg) {
                (ActKind::Tanh, _) => (&one - &v * rat_int(BigInt::from(2)), one.clone()),
                (ActKind::Sigmoid, false) => (&one - &v, one.clone()),
                (ActKind::Sigmoid, true) => (BigRational::zero(), v),
            }
        }
        Some(w) => {
            if b > rat_int(BigInt::from(200)) {
                return None;
            }
            // u = U/S with S = 2^w; the rationals are left unreduced
            let Iv { lo: ul, hi: uh } = exp_neg(&b, w);
            let s = pow2(w);
            let q = |n: BigInt, d: BigInt| BigRational::new_raw(n, d);
            match (kind, neg) {
                // (1-u)/(1+u) = (S-U)/(S+U) is decreasing in u
                (ActKind::Tanh, _) => (q(&s - &uh, &s + &uh), q(&s - &ul, &s + &ul)),
                // 1/(1+u) = S/(S+U) decreasing, u/(1+u) = U/(S+U) increasing
                (ActKind::Sigmoid, false) => (q(s.clone(), &s + &uh), q(s.clone(), &s + &ul)),
                (ActKind::Sigmoid, true) => (q(ul.clone(), &s + &ul), q(uh.clone(), &s + &uh)),
            }
        }
    };
    Some(match (kind, neg) {
        (ActKind::Tanh, true) => Encl::Open(-hi, -lo),
        _ => Encl::Open(lo, hi),
    })
}

fn is_nearest(r: Rounding) -> bool {
    !matches!(r, Rounding::Trn | Rounding::TrnZero)
}

/// (n·2^e) / d as an integer pair with a positive denominator (no reduction).
fn scale_frac(v: &BigRational, e: i32) -> (BigInt, BigInt) {
    let (n, d) = (v.numer().clone(), v.denom().clone());
    let (n, d) = if d.is_negative() { (-n, -d) } else { (n, d) };
    if e >= 0 {
        (n << (e as usize), d)
    } else {
        (n, d << ((-e) as usize))
    }
}

/// cast_F of every value in the open interval (lo, hi), if they all give the same code.
/// tanh and sigmoid are irrational at rational x ≠ 0, so the true value is never an endpoint.
///
/// In units of F's step, with A = lo·2^frac and B = hi·2^frac: for directed modes the
/// boundaries are the integers; none lies strictly inside iff ⌊A⌋ + 1 ≥ B, and then every
/// point of the interval lies in (⌊A⌋, ⌊A⌋ + 1). For round-to-nearest modes the boundaries are
/// the half-integers: with k = ⌊A - 1/2⌋, none inside iff k + 3/2 ≥ B, and then the nearest
/// integer is k + 1 (never a tie).
fn decide(lo: &BigRational, hi: &BigRational, f: &Format) -> Option<BigInt> {
    let (an, ad) = scale_frac(lo, f.frac());
    let (bn, bd) = scale_frac(hi, f.frac());
    let k = if is_nearest(f.rounding) {
        // ⌊A - 1/2⌋ = ⌊(2an - ad) / (2ad)⌋; need (k + 3/2)·bd ≥ bn, i.e. (2k + 3)·bd ≥ 2·bn
        let k = (&an * 2u32 - &ad).div_floor(&(&ad * 2u32));
        if (&k * 2u32 + 3u32) * &bd < &bn * 2u32 {
            return None;
        }
        k + 1u32
    } else {
        let k = an.div_floor(&ad);
        if (&k + 1u32) * &bd < bn {
            return None;
        }
        match f.rounding {
            Rounding::Trn => k,
            // the points are in (k, k+1): toward zero is k+1 when k+1 ≤ 0
            Rounding::TrnZero => {
                if k.is_negative() {
                    k + 1u32
                } else {
                    k
                }
            }
            _ => unreachable!(),
        }
    };
    Some(fit(k, f))
}

/// The correctly rounded cast_F(f(x)), or None when the oracle cannot settle it.
fn act_oracle(kind: ActKind, raw: i128, frac: i32, f: &Format) -> Option<BigInt> {
    // the tail bounds only need to be tighter than a quarter step
    let cap = (f.frac().max(0) as u64) + 8;
    // fixed point fine enough for the input grid (b has at most frac fractional bits)
    let w0 = (frac.max(0) as u32) + 192;
    for p in [None, Some(w0), Some(w0 + 512)] {
        match act_enclosure(kind, raw, frac, p, cap) {
            Some(Encl::Exact(v)) => return Some(oracle_cast_value(&v, f)),
            Some(Encl::Open(lo, hi)) => {
                if let Some(k) = decide(&lo, &hi, f) {
                    return Some(k);
                }
            }
            None => {}
        }
    }
    None
}

/// A double-precision check, used only where the double is far from every rounding boundary.
fn act_f64_check(kind: ActKind, raw: i128, frac: i32, f: &Format) -> Option<BigInt> {
    let x = raw as f64 * (-(frac as f64)).exp2(); // exact: |raw| ≤ 2^20, small frac
    let t = match kind {
        ActKind::Tanh => x.tanh(),
        ActKind::Sigmoid => 1.0 / (1.0 + (-x).exp()),
    };
    let y = t * (f.frac() as f64).exp2(); // exact scaling
    // generous error bound of libm tanh/exp and the arithmetic above, in units of the step,
    // plus the required 1e-9 of a step
    let tol = 1e-9 + 64.0 * f64::EPSILON * y.abs();
    let fl = y.floor();
    let dist = if is_nearest(f.rounding) {
        (y - (fl + 0.5)).abs()
    } else {
        (y - fl).min(fl + 1.0 - y)
    };
    if dist <= tol || dist.is_nan() {
        return None;
    }
    let k = match f.rounding {
        Rounding::Trn => fl,
        Rounding::TrnZero => y.trunc(),
        _ => (y + 0.5).floor(), // not a tie
    };
    Some(fit(BigInt::from(k as i64), f))
}

fn act_kind() -> impl Strategy<Value = ActKind> {
    prop::sample::select(vec![ActKind::Tanh, ActKind::Sigmoid])
}

/// Inputs: raw in ±2^20, frac 0..=16 (mostly the whole range, sometimes near zero).
fn act_input() -> impl Strategy<Value = (i128, i32)> {
    let raw = prop_oneof![
        3 => -(1i128 << 20)..=(1i128 << 20),
        1 => -2000i128..=2000,
        1 => prop::sample::select(vec![0i128, 1, -1, 1 << 20, -(1 << 20)]),
    ];
    (raw, 0i32..=16)
}

fn act_format() -> impl Strategy<Value = Format> {
    (2u32..=24, -2i32..=4, any::<bool>(), rounding(), overflow()).prop_map(
        |(bits, int, signed, r, o)| Format {
            bits,
            int,
            signed,
            rounding: r,
            overflow: o,
        },
    )
}

fn check_act(kind: ActKind, raw: i128, frac: i32, f: &Format) -> Result<i128, TestCaseError> {
    let got = exact_act_cast(kind, raw, frac, f);
    let exact = act_oracle(kind, raw, frac, f);
    let approx = act_f64_check(kind, raw, frac, f);
    // the two references must agree wherever the double is conclusive
    if let (Some(e), Some(a)) = (&exact, &approx) {
        prop_assert_eq!(
            e,
            a,
            "oracle and f64 disagree on {:?}({}·2^-{}) in {}",
            kind,
            raw,
            frac,
            f
        );
    }
    // the enclosure is rigorous and tight: only a value within ~2^-190 of a rounding boundary
    // could leave it undecided
    prop_assert!(
        exact.is_some(),
        "oracle could not settle {:?}({}·2^-{}) in {}",
        kind,
        raw,
        frac,
        f
    );
    if let Some(want) = exact {
        prop_assert_eq!(
            big(got),
            want,
            "exact_act_cast({:?}, {}, {}, {}) [bits {} int {} signed {}]",
            kind,
            raw,
            frac,
            f,
            f.bits,
            f.int,
            f.signed
        );
    }
    if let Some(want) = approx {
        prop_assert_eq!(
            big(got),
            want,
            "f64 check: exact_act_cast({:?}, {}, {}, {})",
            kind,
            raw,
            frac,
            f
        );
    }
    Ok(got)
}

proptest! {
    #![proptest_config(config(2000))]

    #[test]
    fn act_matches_high_precision_oracle(kind in act_kind(), (raw, frac) in act_input(), f in act_format()) {
        let got = check_act(kind, raw, frac, &f)?;
        prop_assert!(got >= f.min_raw() && got <= f.max_raw());
    }
}

// Each of these evaluates the activation twice per case, and inputs far out in the tails take
// the crate's slow path: fewer cases keep the file fast in debug builds.
proptest! {
    #![proptest_config(config(1000))]

    /// Non-decreasing in x for saturating formats.
    #[test]
    fn act_monotone_for_sat(
        kind in act_kind(),
        (raw, frac) in act_input(),
        delta in prop_oneof![1i128..=3, 0i128..=(1 << 21)],
        f in act_format(),
        sym in any::<bool>(),
    ) {
        let f = f.with_modes(f.rounding, if sym { Overflow::SatSym } else { Overflow::Sat });
        let lo = exact_act_cast(kind, raw, frac, &f);
        let hi = exact_act_cast(kind, raw + delta, frac, &f);
        prop_assert!(lo <= hi, "{:?} in {}: f({}·2^-{}) = {} > f({}·2^-{}) = {}", kind, f, raw, frac, lo, raw + delta, frac, hi);
    }

    /// tanh(-x) = -tanh(x) exactly for the rounding modes symmetric about zero, with sat_sym
    /// (always) and sat (unless the negative side reached the most negative code, in which
    /// case the positive side must sit at max).
    #[test]
    fn tanh_odd_symmetry(
        (raw, frac) in act_input(),
        bits in 2u32..=24,
        int in -2i32..=4,
        r in prop::sample::select(vec![Rounding::TrnZero, Rounding::RndZero, Rounding::RndInf, Rounding::RndConv]),
        o in prop::sample::select(vec![Overflow::Sat, Overflow::SatSym]),
    ) {
        let f = Format::q(bits, int).with_modes(r, o);
        let p = exact_act_cast(ActKind::Tanh, raw, frac, &f);
        let n = exact_act_cast(ActKind::Tanh, -raw, frac, &f);
        if o == Overflow::Sat && (n == f.min_raw() || p == f.min_raw()) {
            let other = if n == f.min_raw() { p } else { n };
            prop_assert_eq!(other, f.max_raw(), "tanh(±{}·2^-{}) in {}", raw, frac, f);
        } else {
            prop_assert_eq!(n, -p, "tanh({}·2^-{}) = {} but tanh(-x) = {} in {}", raw, frac, p, n, f);
        }
    }

    /// σ(-x) = 1 - σ(x): in a format holding [0, 1] (no overflow), the two codes add up to
    /// the code of 1.0 for round-to-nearest modes, and to one less for directed modes
    /// (σ(x) is never on the grid for x ≠ 0).
    #[test]
    fn sigmoid_complement(
        (raw, frac) in act_input(),
        bits in 3u32..=24,
        signed in any::<bool>(),
        r in rounding(),
        o in overflow(),
        int_pick in 0i32..=3,
    ) {
        prop_assume!(raw != 0);
        let int = if signed { 2 + int_pick } else { 1 + int_pick };
        let int = int.min(bits as i32);
        prop_assume!(if signed { int >= 2 } else { int >= 1 });
        let f = Format { bits, int, signed, rounding: r, overflow: o };
        let one = 1i128 << f.frac();
        let a = exact_act_cast(ActKind::Sigmoid, raw, frac, &f);
        let b = exact_act_cast(ActKind::Sigmoid, -raw, frac, &f);
        let want = match r {
            Rounding::Trn => one - 1,
            Rounding::TrnZero => one - 1,
            _ => one,
        };
        prop_assert_eq!(a + b, want, "σ({}·2^-{}) = {}, σ(-x) = {} in {}", raw, frac, a, b, f);
    }
}

#[test]
fn act_oracle_sanity() {
    // the oracle itself on known values
    let q = Format::q(18, 8); // frac 10
    assert_eq!(act_oracle(ActKind::Tanh, 1, 0, &q), Some(BigInt::from(779))); // 0.76159·1024 = 779.87
    assert_eq!(
        act_oracle(ActKind::Tanh, -1, 0, &q),
        Some(BigInt::from(-780))
    );
    assert_eq!(
        act_oracle(ActKind::Sigmoid, 0, 0, &q),
        Some(BigInt::from(512))
    );
    // sigmoid(1) = 0.7310585786..., ·1024 = 748.6
    let r = q.with_modes(Rounding::RndConv, Overflow::Sat);
    assert_eq!(
        act_oracle(ActKind::Sigmoid, 1, 0, &r),
        Some(BigInt::from(749))
    );
    assert_eq!(
        act_oracle(ActKind::Sigmoid, 1, 0, &q),
        Some(BigInt::from(748))
    );
    // tails: tanh(-2^20) is just above -1, sigmoid(-2^20) just above 0
    assert_eq!(
        act_oracle(ActKind::Tanh, -(1 << 20), 0, &q),
        Some(BigInt::from(-1024))
    );
    assert_eq!(
        act_oracle(ActKind::Sigmoid, -(1 << 20), 0, &q),
        Some(BigInt::from(0))
    );
    let z = q.with_modes(Rounding::TrnZero, Overflow::Wrap);
    assert_eq!(
        act_oracle(ActKind::Tanh, -(1 << 20), 0, &z),
        Some(BigInt::from(-1023))
    );
    assert_eq!(
        act_oracle(ActKind::Tanh, 1 << 20, 0, &z),
        Some(BigInt::from(1023))
    );
}

/// The high-precision oracle, the double-precision check and the crate agree on a dense grid
/// around zero, where every rounding mode matters; the double is conclusive almost everywhere.
#[test]
fn act_grid_near_zero_agrees_with_f64() {
    let mut conclusive = 0u32;
    let mut total = 0u32;
    for kind in [ActKind::Tanh, ActKind::Sigmoid] {
        for r in Rounding::ALL {
            let f = Format::q(16, 4).with_modes(r, Overflow::Sat); // step 2^-12
            for raw in (-600i128..=600).step_by(7) {
                let frac = 6;
                let got = big(exact_act_cast(kind, raw, frac, &f));
                let exact = act_oracle(kind, raw, frac, &f).expect("settled");
                assert_eq!(got, exact, "{kind:?}({raw}·2^-{frac}) in {f}");
                if let Some(a) = act_f64_check(kind, raw, frac, &f) {
                    assert_eq!(a, exact, "f64 check of {kind:?}({raw}·2^-{frac}) in {f}");
                    conclusive += 1;
                }
                total += 1;
            }
        }
    }
    assert!(
        conclusive * 10 >= total * 9,
        "f64 conclusive on {conclusive} of {total}"
    );
}

/// Far in the negative tails tanh(x) lies in (-1, -1 + 2^-8000) and sigmoid(x) in (0, 2^-8000):
/// truncating modes must give -1 (trn), -1 + step (trn_zero) and 0 (trn).
#[test]
fn act_negative_tails_with_truncating_modes() {
    let f = Format::q(16, 4); // frac 12: -1.0 is code -4096
    let z = f.with_modes(Rounding::TrnZero, Overflow::Wrap);
    let mut bad = Vec::new();
    for raw in [-19i128, -100, -4000, -4250, -4251, -8192, -8501, -(1 << 20)] {
        let cases = [
            (ActKind::Tanh, f, -4096i128),
            (ActKind::Tanh, z, -4095),
            (ActKind::Sigmoid, f, 0),
            (ActKind::Sigmoid, z, 0),
        ];
        for (kind, fmt, want) in cases {
            assert_eq!(act_oracle(kind, raw, 0, &fmt), Some(big(want)));
            let got = exact_act_cast(kind, raw, 0, &fmt);
            if got != want {
                bad.push(format!(
                    "exact_act_cast({kind:?}, {raw}, 0, {fmt}) = {got}, expected {want}"
                ));
            }
        }
        // and the positive tails, for comparison
        assert_eq!(exact_act_cast(ActKind::Tanh, -raw, 0, &f), 4095);
        assert_eq!(exact_act_cast(ActKind::Tanh, -raw, 0, &z), 4095);
        assert_eq!(exact_act_cast(ActKind::Sigmoid, -raw, 0, &f), 4095);
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}
