//! CSV vectors: one vector per line, comma-separated, real values (exact in the format, or rounded
//! with `quantize`) or raw integer codes.

use crate::error::{Error, ErrorKind, Result};
use crate::quant::{Format, big_to_i128_sat, parse_decimal, significant_digits};
use num_bigint::BigInt;

#[derive(Clone, Copy, Debug, Default)]
pub struct CsvOptions {
    /// Values are raw integer codes.
    pub raw: bool,
    /// Round real values to the format (rnd_conv, sat) instead of refusing values off the grid.
    pub quantize: bool,
}

fn verr(msg: String) -> Error {
    Error::new(ErrorKind::Vectors, msg)
}

/// Parses CSV text into vectors of raw codes of `fmt`, each of length `n`.
pub fn parse_csv(
    text: &str,
    source: &str,
    n: usize,
    fmt: &Format,
    opts: CsvOptions,
) -> Result<Vec<Vec<i128>>> {
    let mut out = Vec::new();
    for (ln, line) in text.split('\n').enumerate() {
        let line = line.strip_suffix('\r').unwrap_or(line);
        if line.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != n {
            return Err(verr(format!(
                "{source}: line {}: {} value(s), but the model's input has {n}",
                ln + 1,
                fields.len()
            )));
        }
        let mut v = Vec::with_capacity(n);
        for (col, f) in fields.iter().enumerate() {
            v.push(
                parse_value(f, fmt, opts).map_err(|m| {
                    verr(format!("{source}: line {}, value {}: {m}", ln + 1, col + 1))
                })?,
            );
        }
        out.push(v);
    }
    Ok(out)
}

/// A field as messages show it: whole up to 80 characters, else its start and its length.
fn shown(f: &str) -> std::borrow::Cow<'_, str> {
    if f.len() <= 80 {
        return f.into();
    }
    let head: String = f.chars().take(40).collect();
    format!("{head}… ({} characters)", f.chars().count()).into()
}

/// One CSV field as a raw code of `fmt`.
pub fn parse_value(
    field: &str,
    fmt: &Format,
    opts: CsvOptions,
) -> std::result::Result<i128, String> {
    let (lo, hi) = (fmt.min_raw(), fmt.max_raw());
    let f = &shown(field);
    if opts.raw {
        let b: BigInt = if significant_digits(field) > 60 {
            // beyond every code (and cheap to tell: parsing it grows with the square of its
            // length)
            BigInt::from(i128::MAX) + 1
        } else {
            field
                .parse()
                .map_err(|_| format!("`{f}` is not an integer code (--raw)"))?
        };
        let c = big_to_i128_sat(&b);
        if c < lo || c > hi {
            return Err(format!("code {f} is outside {fmt}'s codes {lo}..{hi}"));
        }
        return Ok(c);
    }
    let d = parse_decimal(field).ok_or_else(|| format!("`{f}` is not a number"))?;
    let fr = fmt.frac();
    if opts.quantize {
        return Ok(big_to_i128_sat(&d.round_conv_raw(fr)).clamp(lo, hi));
    }
    if let Some(r) = d.exact_raw(fr) {
        let r = big_to_i128_sat(&r);
        if r >= lo && r <= hi {
            return Ok(r);
        }
        return Err(format!(
            "{f} is outside the range of {fmt} [{}, {}]; use --quantize-inputs to saturate",
            fmt.decimal(lo),
            fmt.decimal(hi)
        ));
    }
    let (a, b) = d.floor_ceil_raw(fr);
    let (a, b) = (big_to_i128_sat(&a), big_to_i128_sat(&b));
    if b <= lo || a >= hi {
        return Err(format!(
            "{f} is outside the range of {fmt} [{}, {}]; use --quantize-inputs to saturate",
            fmt.decimal(lo),
            fmt.decimal(hi)
        ));
    }
    Err(format!(
        "{f} is not representable in {fmt} (step 2^{}); the nearest values are {} and {}; use --quantize-inputs to round",
        -fr,
        fmt.decimal(a),
        fmt.decimal(b)
    ))
}

/// Formats vectors as CSV: exact decimals, or raw codes.
pub fn format_csv(rows: &[Vec<i128>], fmt: &Format, raw: bool) -> String {
    let mut s = String::new();
    for r in rows {
        let fields: Vec<String> = r
            .iter()
            .map(|&v| if raw { v.to_string() } else { fmt.decimal(v) })
            .collect();
        s.push_str(&fields.join(","));
        s.push('\n');
    }
    s
}
