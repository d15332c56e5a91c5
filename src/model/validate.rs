//! Validation: turns the parsed document into a `Network`, or refuses it with an error that names
//! the file, the layer (index and name), the field and what was expected.

use super::json::{self, LayerDoc, ModelDoc};
use super::names::check_name;
use super::*;
use crate::error::{Error, Result};
use crate::quant::{
    self, Format, Overflow, Rounding, big_to_i128_sat, exact_act_cast, parse_decimal,
};
use num_bigint::BigInt;
use num_traits::ToPrimitive;
use serde_json::Value;
use sha2::{Digest, Sha256};
use std::collections::HashSet;
use std::path::Path;

#[derive(Debug, Clone, Default)]
pub struct LoadOptions {
    /// Round weights and biases that are off their grid or out of range (rnd_conv, sat) instead of
    /// refusing them.
    pub quantize_weights: bool,
}

pub const FORMAT_TAG: &str = "mlp2rtl.model/1";

/// The fields of a softmax layer (for the message on an unknown one).
const SOFTMAX_FIELDS: &str = "type, name, quant, implementation, table_size, exp_table_size, inv_table_size, exp_table_quant, inv_table_quant, accum_quant, inv_inp_quant, inp_norm_quant, exp_scale";

/// Ports of the generated module (the RTL contract); the module itself carries the model's name.
const PORTS: &[&str] = &[
    "clk",
    "rst",
    "in_valid",
    "in_ready",
    "in_data",
    "out_valid",
    "out_data",
];

/// Reads and validates a model file.
pub fn load_file(path: &Path, opts: &LoadOptions) -> Result<Network> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let text = String::from_utf8(bytes)
        .map_err(|_| Error::model(format!("{}: the file is not UTF-8 text", path.display())))?;
    load_str(&text, &path.display().to_string(), opts)
}

/// Validates the text of a model file; `source` names it in messages.
pub fn load_str(text: &str, source: &str, opts: &LoadOptions) -> Result<Network> {
    let doc = json::parse(text)
        .map_err(|e| Error::model(format!("{source}: {}", describe_parse_error(text, &e))))?;
    let mut v = Validator {
        src: source.to_string(),
        opts: opts.clone(),
        warnings: vec![],
        max_change: None,
    };
    let mut net = v.network(doc)?;
    let digest = Sha256::digest(text.as_bytes());
    net.hash = digest.iter().take(8).map(|b| format!("{b:02x}")).collect();
    net.warnings = v.warnings;
    net.quantize_report = v
        .max_change
        .map(|(d, w)| format!("largest change made by --quantize-weights: {d} at {w}"));
    Ok(net)
}

/// Names the layer (index and name) when a schema error sits inside one.
fn describe_parse_error(text: &str, e: &json::ParseError) -> String {
    if e.syntax {
        if let Some(m) = non_finite_literal(text) {
            return m;
        }
        return format!("invalid JSON: {}", e.message);
    }
    if let Ok(v) = serde_json::from_str::<Value>(text)
        && !v.is_object()
    {
        let what = match v {
            Value::Array(_) => "an array",
            Value::String(_) => "a string",
            Value::Number(_) => "a number",
            Value::Bool(_) => "a boolean",
            _ => "null",
        };
        return format!(
            "the top level of the file is {what}; a model file is a JSON object with the fields `format` (\"{}\"), `name`, `input` and `layers` (see docs/model-format.md)",
            FORMAT_TAG
        );
    }
    let layer = e
        .path
        .strip_prefix("layers[")
        .and_then(|r| r.split_once(']'))
        .and_then(|(i, rest)| Some((i.parse::<usize>().ok()?, rest)));
    if let Some((i, rest)) = layer {
        let loose: Option<Value> = serde_json::from_str(text).ok();
        let l = loose
            .as_ref()
            .and_then(|v| v.get("layers"))
            .and_then(|v| v.get(i));
        let name = l
            .and_then(|l| l.get("name"))
            .and_then(|n| n.as_str())
            .unwrap_or("unnamed")
            .escape_debug()
            .to_string();
        let kind = l
            .and_then(|l| l.get("type"))
            .and_then(|n| n.as_str())
            .unwrap_or("");
        let field = rest.trim_start_matches('.');
        let msg = if e.message.starts_with("unknown field") {
            let bad = e.message.split('`').nth(1).unwrap_or(field);
            let fields = match kind {
                "dense" => {
                    "type, name, units, weight_quant, bias_quant, accum_quant, result_quant, kernel, kernel_raw, bias, bias_raw, use_bias"
                }
                "tanh" | "sigmoid" => "type, name, quant, table",
                "softmax" => SOFTMAX_FIELDS,
                "argmax" => "type, name, with_max",
                _ => "type, name, quant",
            };
            let at = e
                .message
                .rfind(" at line ")
                .map(|p| &e.message[p..])
                .unwrap_or("");
            format!(
                "unknown field `{bad}` (a {} layer has: {fields}){at}",
                if kind.is_empty() { "model" } else { kind }
            )
        } else {
            e.message.clone()
        };
        let f = if field.is_empty() || e.message.starts_with("unknown field") {
            e.message.split('`').nth(1).unwrap_or(field)
        } else {
            field
        };
        return format!("layer {i} (`{name}`), field `{f}`: {msg}");
    }
    if e.path.is_empty() || e.path == "." {
        e.message.clone()
    } else {
        format!("field `{}`: {}", e.path, e.message)
    }
}

/// The bare literals Python's `json.dump` writes for numpy's NaN and infinities, which are not
/// JSON.
const NON_FINITE: [&str; 3] = ["NaN", "-Infinity", "Infinity"];

/// When the file holds a bare `NaN` / `Infinity` / `-Infinity` (outside strings), the message
/// naming the first one: its line and column, and where it can be told, the layer, the field and
/// the row and column of the kernel (or the element of the bias) it sits in.
fn non_finite_literal(text: &str) -> Option<String> {
    let bytes = text.as_bytes();
    let (mut in_str, mut esc) = (false, false);
    let mut found: Option<(usize, &str)> = None;
    let mut marked = String::with_capacity(text.len());
    let mut copied = 0;
    let mut i = 0;
    while i < bytes.len() {
        let c = bytes[i];
        if in_str {
            if esc {
                esc = false;
            } else if c == b'\\' {
                esc = true;
            } else if c == b'"' {
                in_str = false;
            }
        } else if c == b'"' {
            in_str = true;
        } else if let Some(lit) = NON_FINITE
            .iter()
            .find(|l| bytes[i..].starts_with(l.as_bytes()))
        {
            found.get_or_insert((i, lit));
            // a string no model holds stands in for it, so the rest of the file can be read
            marked.push_str(&text[copied..i]);
            marked.push_str("\"\\u0000non-finite\"");
            i += lit.len();
            copied = i;
            continue;
        }
        i += 1;
    }
    marked.push_str(&text[copied..]);
    let (pos, lit) = found?;
    let line = text[..pos].matches('\n').count() + 1;
    let col = pos - text[..pos].rfind('\n').map(|p| p + 1).unwrap_or(0) + 1;
    let mut msg = format!("`{lit}` at line {line} column {col} is not a JSON number");
    if let Ok(v) = serde_json::from_str::<Value>(&marked)
        && let Some(path) = find_marker(&v)
    {
        msg = format!("{}: {msg}", describe_path(&v, &path));
    }
    Some(format!(
        "{msg} (Python's json.dump writes numpy's NaN and infinities so); every weight and bias must be a finite number on its format's grid: check the trained network for NaN or inf before exporting it"
    ))
}

/// The path (object keys and array indices) of the first stand-in string of `non_finite_literal`.
fn find_marker(v: &Value) -> Option<Vec<String>> {
    match v {
        Value::String(s) if s == "\u{0}non-finite" => Some(vec![]),
        Value::Array(a) => a.iter().enumerate().find_map(|(i, x)| {
            let mut p = find_marker(x)?;
            p.insert(0, i.to_string());
            Some(p)
        }),
        Value::Object(o) => o.iter().find_map(|(k, x)| {
            let mut p = find_marker(x)?;
            p.insert(0, k.clone());
            Some(p)
        }),
        _ => None,
    }
}

/// `layer 2 (`fc2`), field `kernel`, row 3, column 5` for a path into a layer, else the path.
fn describe_path(v: &Value, path: &[String]) -> String {
    if path.len() >= 3
        && path[0] == "layers"
        && let Ok(i) = path[1].parse::<usize>()
    {
        let name = v["layers"][i]["name"].as_str().unwrap_or("unnamed");
        let mut s = format!("layer {i} (`{}`), field `{}`", name.escape_debug(), path[2]);
        match &path[3..] {
            [r, c] => s.push_str(&format!(", row {r}, column {c}")),
            [e] => s.push_str(&format!(", element {e}")),
            _ => {}
        }
        return s;
    }
    format!("field `{}`", path.join("."))
}

struct Validator {
    src: String,
    opts: LoadOptions,
    warnings: Vec<String>,
    /// (largest |change|, where)
    max_change: Option<(quant::DecimalText, String)>,
}

/// Where a message points.
#[derive(Clone)]
struct At {
    layer: Option<(usize, String)>,
    field: String,
}

impl At {
    fn top(field: &str) -> At {
        At {
            layer: None,
            field: field.to_string(),
        }
    }
    fn describe(&self) -> String {
        match &self.layer {
            Some((i, n)) => format!("layer {i} (`{n}`), field `{}`", self.field),
            None => format!("field `{}`", self.field),
        }
    }
    fn sub(&self, field: &str) -> At {
        At {
            layer: self.layer.clone(),
            field: field.to_string(),
        }
    }
}

impl Validator {
    fn err(&self, at: &At, msg: impl std::fmt::Display) -> Error {
        Error::model(format!("{}: {}: {}", self.src, at.describe(), msg))
    }

    fn network(&mut self, doc: ModelDoc) -> Result<Network> {
        if doc.format != FORMAT_TAG {
            return Err(self.err(
                &At::top("format"),
                format!(
                    "unknown format \"{}\"; this mlp2rtl reads \"{FORMAT_TAG}\"",
                    doc.format.escape_debug()
                ),
            ));
        }
        check_name(&doc.name).map_err(|m| self.err(&At::top("name"), m))?;
        let reserved = doc.name.starts_with("n_")
            || (doc.name.starts_with('n')
                && doc.name[1..].starts_with(|c: char| c.is_ascii_digit()));
        if reserved {
            return Err(self.err(
                &At::top("name"),
                format!("\"{}\" starts with `n_` or `n` and a digit, the prefixes of the generated module's internal signals; the model name becomes the module name, so choose another", doc.name),
            ));
        }
        if PORTS.contains(&doc.name.as_str()) {
            return Err(self.err(
                &At::top("name"),
                format!("\"{}\" is the name of a port of the generated module ({}); the model name becomes the module name, so choose another", doc.name, PORTS.join(", ")),
            ));
        }

        let size = self.positive_int(&doc.input.size, &At::top("input.size"))?;
        let (in_fmt, in_elems) = self.formats(&doc.input.quant, size, &At::top("input.quant"))?;
        let input_names = match doc.input.names {
            Some(names) => {
                self.name_list(&names, size, &At::top("input.names"))?;
                names
            }
            None => (0..size).map(|i| format!("in{i}")).collect(),
        };
        if doc.layers.is_empty() {
            return Err(self.err(
                &At::top("layers"),
                "the layer list is empty; a model needs at least one layer",
            ));
        }
        let mut layers: Vec<Layer> = Vec::new();
        let mut seen: std::collections::HashMap<String, (usize, String)> = Default::default();
        let mut cur_fmt = in_fmt.plain();
        let mut cur_elems = in_elems.clone();
        let mut cur_n = size;
        // the names a quantize layer made for per-element formats must not take
        let file_names: HashSet<String> = doc
            .layers
            .iter()
            .filter_map(|l| l.name.as_ref().map(|n| n.to_ascii_lowercase()))
            .collect();
        for (index, ld) in doc.layers.into_iter().enumerate() {
            let name = match &ld.name {
                Some(n) => {
                    let at = At {
                        layer: Some((index, n.escape_debug().to_string())),
                        field: "name".into(),
                    };
                    check_name(n).map_err(|m| self.err(&at, m))?;
                    n.clone()
                }
                None => format!(
                    "{}{}",
                    ld.kind.replace(|c: char| !c.is_ascii_alphanumeric(), "_"),
                    index
                ),
            };
            let at = At {
                layer: Some((index, name.clone())),
                field: "name".into(),
            };
            if let Some((i, other)) = seen.get(&name.to_ascii_lowercase()) {
                return Err(self.err(
                    &at,
                    format!("the name \"{name}\" is already used by layer {i} (`{other}`); layer names are unique ignoring case"),
                ));
            }
            seen.insert(name.to_ascii_lowercase(), (index, name.clone()));
            let mut layer = self.layer(ld, index, name, cur_fmt, cur_elems.clone(), cur_n)?;
            layer.index = layers.len();
            // per-element formats on a dense result or a table's output: the layer in one
            // format, then a quantize layer with the per-element formats
            let split = match (&layer.out_elems, &mut layer.kind) {
                (Some(_), LayerKind::Dense(d)) => Some(d.result),
                (Some(_), LayerKind::Act(a)) if a.elems.is_none() => Some(a.out),
                _ => None,
            };
            let extra = split.map(|one| {
                let elems = layer.out_elems.take();
                let q = layer.out_fmt;
                layer.out_fmt = one;
                let mut qname = format!("{}_q", layer.name);
                let mut k = 2;
                while file_names.contains(&qname.to_ascii_lowercase())
                    || seen.contains_key(&qname.to_ascii_lowercase())
                {
                    qname = format!("{}_q{k}", layer.name);
                    k += 1;
                }
                seen.insert(qname.to_ascii_lowercase(), (index, qname.clone()));
                Layer {
                    name: qname,
                    index: layers.len() + 1,
                    n_in: layer.n_out,
                    n_out: layer.n_out,
                    in_fmt: one,
                    out_fmt: q,
                    in_elems: None,
                    out_elems: elems.clone(),
                    kind: LayerKind::Act(Activation {
                        func: ActFunc::Linear,
                        out: q,
                        elems,
                    }),
                }
            });
            layers.push(layer);
            layers.extend(extra);
            let last = layers.last().expect("a layer was pushed");
            cur_fmt = last.out_fmt;
            cur_elems = last.out_elems.clone();
            cur_n = last.n_out;
        }
        if let Some(last) = layers.last()
            && last
                .out_elems
                .as_ref()
                .is_some_and(|v| v.iter().all(|f| f.bits == 0))
        {
            return Err(self.err(
                &At::top("layers"),
                "every element of the network output is 0 bits",
            ));
        }
        let output_names = match doc.output.and_then(|o| o.names) {
            Some(names) => {
                self.name_list(&names, cur_n, &At::top("output.names"))?;
                names
            }
            None => (0..cur_n).map(|i| format!("out{i}")).collect(),
        };
        Ok(Network {
            name: doc.name,
            source: self.src.clone(),
            hash: String::new(),
            input: InputSpec {
                size,
                fmt: in_fmt,
                elems: in_elems,
                names: input_names,
            },
            layers,
            output_names,
            warnings: vec![],
            quantize_report: None,
        })
    }

    fn name_list(&self, names: &[String], n: usize, at: &At) -> Result<()> {
        if names.len() != n {
            return Err(self.err(
                at,
                format!("has {} names but there are {} values", names.len(), n),
            ));
        }
        let mut seen = HashSet::new();
        for (i, name) in names.iter().enumerate() {
            let a = at.sub(&format!("{}[{i}]", at.field));
            check_name(name).map_err(|m| self.err(&a, m))?;
            if !seen.insert(name.to_ascii_lowercase()) {
                return Err(self.err(
                    &a,
                    format!("\"{name}\" appears twice (names are unique ignoring case)"),
                ));
            }
        }
        Ok(())
    }

    fn positive_int(&self, v: &Value, at: &At) -> Result<usize> {
        let text = match v {
            Value::Number(n) => n.to_string(),
            other => {
                return Err(self.err(
                    at,
                    format!("expected a positive integer, got {}", short(other)),
                ));
            }
        };
        match text.parse::<i64>() {
            Ok(n) if (1..=1 << 20).contains(&n) => Ok(n as usize),
            Ok(n) if n < 1 => Err(self.err(at, format!("expected a positive integer, got {n}"))),
            Ok(n) => Err(self.err(at, format!("{n} is larger than the supported 1048576"))),
            Err(_) => Err(self.err(at, format!("expected a positive integer, got {text}"))),
        }
    }

    fn format(&self, v: &Value, at: &At) -> Result<Format> {
        self.format_inner(v, at, false)
    }

    /// A format, or (model format: per-element formats) an array of `n` of them: returns the
    /// layer-wide format and the per-element formats when they are not all one.
    fn formats(&self, v: &Value, n: usize, at: &At) -> Result<(Format, Option<Vec<Format>>)> {
        let Value::Array(items) = v else {
            return Ok((self.format(v, at)?, None));
        };
        if items.len() != n {
            return Err(self.err(
                at,
                format!(
                    "has {} per-element formats but there are {n} elements",
                    items.len()
                ),
            ));
        }
        let fs = items
            .iter()
            .enumerate()
            .map(|(e, item)| self.format_inner(item, &at.sub(&format!("{}[{e}]", at.field)), true))
            .collect::<Result<Vec<Format>>>()?;
        if fs.iter().all(|f| *f == fs[0]) && fs[0].bits > 0 {
            return Ok((fs[0], None));
        }
        let common = quant::common_format(&fs).map_err(|m| self.err(at, m))?;
        Ok((common, Some(fs)))
    }

    fn format_inner(&self, v: &Value, at: &At, zero_ok: bool) -> Result<Format> {
        let f = match v {
            Value::String(s) => Format::parse(s).map_err(|m| self.err(at, m))?,
            Value::Object(map) => {
                for k in map.keys() {
                    if !["bits", "integer", "signed", "rounding", "overflow"].contains(&k.as_str())
                    {
                        return Err(self.err(at, format!("unknown field `{k}` in a format object (expected bits, integer, signed, rounding, overflow)")));
                    }
                }
                let num = |k: &str| -> Result<i64> {
                    match map.get(k) {
                        Some(Value::Number(n)) => n
                            .to_string()
                            .parse::<i64>()
                            .ok()
                            .filter(|v| v.abs() < 1 << 20)
                            .ok_or_else(|| {
                                self.err(at, format!("`{k}` must be an integer, got {n}"))
                            }),
                        Some(o) => {
                            Err(self.err(at, format!("`{k}` must be an integer, got {}", short(o))))
                        }
                        None => Err(self.err(at, format!("a format object needs `{k}`"))),
                    }
                };
                let bits = num("bits")?;
                let int = num("integer")?;
                if bits < 0 {
                    return Err(self.err(at, format!("`bits` must be at least 1, got {bits}")));
                }
                let signed = match map.get("signed") {
                    None => true,
                    Some(Value::Bool(b)) => *b,
                    Some(o) => {
                        return Err(self.err(
                            at,
                            format!("`signed` must be true or false, got {}", short(o)),
                        ));
                    }
                };
                let mode = |k: &str| -> Result<Option<String>> {
                    match map.get(k) {
                        None => Ok(None),
                        Some(Value::String(s)) => Ok(Some(s.clone())),
                        Some(o) => {
                            Err(self.err(at, format!("`{k}` must be a string, got {}", short(o))))
                        }
                    }
                };
                let rounding = match mode("rounding")? {
                    None => Rounding::Trn,
                    Some(s) => Rounding::parse(&s).ok_or_else(|| {
                        self.err(at, format!("unknown rounding mode \"{}\" (expected trn, trn_zero, rnd, rnd_zero, rnd_inf, rnd_min_inf, rnd_conv)", s.escape_debug()))
                    })?,
                };
                let overflow = match mode("overflow")? {
                    None => Overflow::Wrap,
                    Some(s) => Overflow::parse(&s).ok_or_else(|| {
                        self.err(at, format!("unknown overflow mode \"{}\" (expected wrap, sat, sat_zero, sat_sym)", s.escape_debug()))
                    })?,
                };
                Format {
                    bits: bits as u32,
                    int: int as i32,
                    signed,
                    rounding,
                    overflow,
                }
            }
            other => {
                return Err(self.err(
                    at,
                    format!("expected a format such as \"Q14.4\", got {}", short(other)),
                ));
            }
        };
        if zero_ok && f.bits == 0 {
            // a 0-bit element: the constant 0 (its integer bits and modes do not matter)
            return Ok(Format::q(0, 0));
        }
        f.check_model_limits().map_err(|m| {
            let m = if f.bits == 0 {
                format!("{m}; 0 bits (a constant-zero element) only in a per-element array")
            } else {
                m
            };
            self.err(at, format!("{m} (in {f})"))
        })?;
        Ok(f)
    }

    fn layer(
        &mut self,
        ld: LayerDoc,
        index: usize,
        name: String,
        in_fmt: Format,
        in_elems: Option<Vec<Format>>,
        n_in: usize,
    ) -> Result<Layer> {
        let base = At {
            layer: Some((index, name.clone())),
            field: "type".into(),
        };
        let allowed: &[&str] = match ld.kind.as_str() {
            "dense" => &["units", "weight_quant", "bias_quant", "accum_quant", "result_quant", "kernel", "kernel_raw", "bias", "bias_raw", "use_bias"],
            "tanh" | "sigmoid" => &["quant", "table"],
            "relu" | "hard_tanh" | "linear" | "quantize" => &["quant"],
            "argmax" => &["with_max"],
            "softmax" => &["quant", "implementation", "table_size", "exp_table_size", "inv_table_size", "exp_table_quant", "inv_table_quant", "accum_quant", "inv_inp_quant", "inp_norm_quant", "exp_scale"],
            other => {
                return Err(self.err(&base, format!(
                    "unknown layer type \"{}\" (expected dense, tanh, sigmoid, relu, hard_tanh, linear, quantize, argmax or softmax)",
                    other.escape_debug()
                )))
            }
        };
        for f in ld.present_fields() {
            if !allowed.contains(&f) {
                return Err(self.err(
                    &base.sub(f),
                    if allowed.is_empty() {
                        format!(
                            "a {} layer has no field `{f}` (it has none besides type and name)",
                            ld.kind
                        )
                    } else {
                        format!(
                            "a {} layer has no field `{f}` (its fields: {})",
                            ld.kind,
                            allowed.join(", ")
                        )
                    },
                ));
            }
        }
        if ld.kind == "dense" {
            return self.dense(ld, index, name, in_fmt, in_elems, n_in);
        }
        if ld.kind == "softmax" {
            return self.softmax(ld, index, name, in_fmt, in_elems, n_in);
        }
        if ld.kind == "argmax" {
            // the index as an unsigned integer of ⌈log2 n⌉ bits (at least 1); with `with_max`,
            // the maximum as a second element in the input's format (per-element formats)
            let bits = (usize::BITS - (n_in - 1).leading_zeros()).max(1);
            let idx_fmt = Format::uq(bits, bits as i32);
            let with_max = match &ld.with_max {
                None | Some(Value::Bool(false)) => false,
                Some(Value::Bool(true)) => true,
                Some(o) => {
                    return Err(self.err(
                        &base.sub("with_max"),
                        format!("expected true or false, got {}", short(o)),
                    ));
                }
            };
            if with_max && in_elems.is_some() {
                return Err(self.err(
                    &base.sub("with_max"),
                    "the maximum of an input with per-element formats has no one format; add a `quantize` layer with one format before the argmax",
                ));
            }
            let (out_fmt, out_elems) = if with_max {
                let elems = vec![idx_fmt, in_fmt.plain()];
                let common = quant::common_format(&elems).map_err(|m| {
                    self.err(
                        &base.sub("with_max"),
                        format!("the index and the maximum: {m}"),
                    )
                })?;
                (common, Some(elems))
            } else {
                (idx_fmt, None)
            };
            return Ok(Layer {
                name,
                index,
                n_in,
                n_out: 1 + usize::from(with_max),
                in_fmt,
                out_fmt,
                in_elems,
                out_elems,
                kind: LayerKind::ArgMax,
            });
        }
        let q_at = base.sub("quant");
        let (out, elems) = match &ld.quant {
            Some(q) => self.formats(q, n_in, &q_at)?,
            None if matches!(ld.kind.as_str(), "relu" | "linear" | "quantize") => (
                in_fmt.plain(),
                in_elems
                    .as_ref()
                    .map(|v| v.iter().map(|f| f.plain()).collect()),
            ),
            None => {
                return Err(self.err(
                    &q_at,
                    format!("a {} layer needs `quant` (its output format)", ld.kind),
                ));
            }
        };
        if elems.is_some() && matches!(ld.kind.as_str(), "tanh" | "sigmoid") && ld.table.is_none() {
            return Err(self.err(
                &q_at,
                format!("per-element formats on an exact {} are not supported; give a table (`\"table\": \"hls4ml\"`) or one format", ld.kind),
            ));
        }
        // a table with per-element output formats: the table in its own format T (its entries
        // are exact in T), then a quantize layer (cast_Q_e(table[k]) either way)
        let table_fmt = |t: &Table| t.fmt;
        // the layer, with `out`/`elems` for its output and (func, a_out, a_elems) computing it
        let act_layer = |func, a_out, a_elems| Layer {
            name: name.clone(),
            index,
            n_in,
            n_out: n_in,
            in_fmt,
            out_fmt: out,
            in_elems: in_elems.clone(),
            out_elems: elems.clone(),
            kind: LayerKind::Act(Activation {
                func,
                out: a_out,
                elems: a_elems,
            }),
        };
        let func = match ld.kind.as_str() {
            "relu" => ActFunc::Relu,
            "hard_tanh" => ActFunc::HardTanh,
            "linear" | "quantize" => ActFunc::Linear,
            k => {
                let kind = if k == "tanh" {
                    ActKind::Tanh
                } else {
                    ActKind::Sigmoid
                };
                match &ld.table {
                    None => {
                        if out.frac() > 120 {
                            return Err(self.err(
                                &q_at,
                                format!(
                                    "{out} has {} fractional bits; exact {k} supports at most 120",
                                    out.frac()
                                ),
                            ));
                        }
                        ActFunc::Exact(kind)
                    }
                    Some(t) if elems.is_some() => {
                        // a first pass learns T, a second makes the table with output T
                        let nw = self.warnings.len();
                        let t0 = self.table(t, kind, &out, &base.sub("table"))?;
                        self.warnings.truncate(nw);
                        let tf = table_fmt(&t0).plain();
                        let t1 = self.table(t, kind, &tf, &base.sub("table"))?;
                        // the table keeps one format; the network loop adds the quantize layer
                        return Ok(act_layer(ActFunc::Table(t1), tf, None));
                    }
                    Some(t) => ActFunc::Table(self.table(t, kind, &out, &base.sub("table"))?),
                }
            }
        };
        Ok(act_layer(func, out, elems.clone()))
    }

    /// A softmax layer (model format: softmax): hls4ml's `latency` or `stable` arithmetic, its
    /// two tables computed here as hls4ml's C simulation computes them (binary32).
    fn softmax(
        &mut self,
        ld: LayerDoc,
        index: usize,
        name: String,
        in_fmt: Format,
        in_elems: Option<Vec<Format>>,
        n_in: usize,
    ) -> Result<Layer> {
        let base = At {
            layer: Some((index, name.clone())),
            field: "type".into(),
        };
        if in_elems.is_some() {
            return Err(self.err(
                &base,
                "a softmax needs one input format; its input has per-element formats (add a `quantize` layer with one format before it)",
            ));
        }
        let q_at = base.sub("quant");
        let out = match &ld.quant {
            Some(Value::Array(_)) => {
                return Err(self.err(
                    &q_at,
                    "a softmax has one output format (per-element formats are not supported here)",
                ));
            }
            Some(q) => self.format(q, &q_at)?,
            None => {
                return Err(self.err(
                    &q_at,
                    "a softmax layer needs `quant` (its output format; hls4ml's default is ap_fixed<16,6>)",
                ));
            }
        };
        let stable = match &ld.implementation {
            None => true,
            Some(Value::String(s)) if s == "stable" => true,
            Some(Value::String(s)) if s == "latency" => false,
            Some(Value::String(s)) if s == "legacy" || s == "argmax" => {
                return Err(self.err(
                    &base.sub("implementation"),
                    format!(
                        "hls4ml's `{s}` softmax is not supported (see the model format's softmax section): use \"stable\" or \"latency\"{}",
                        if s == "argmax" { ", or an `argmax` layer for the index of the largest input" } else { "" }
                    ),
                ));
            }
            Some(o) => {
                return Err(self.err(
                    &base.sub("implementation"),
                    format!("expected \"stable\" or \"latency\", got {}", short(o)),
                ));
            }
        };
        let hls_default = Format::q(18, 8).with_modes(Rounding::Rnd, Overflow::Sat);
        let fmt_or = |v: &Option<Value>, field: &str| -> Result<Format> {
            match v {
                None => Ok(hls_default),
                Some(Value::Array(_)) => Err(self.err(
                    &base.sub(field),
                    "expected one format (softmax formats are one per layer)",
                )),
                Some(q) => self.format(q, &base.sub(field)),
            }
        };
        let exp_fmt = fmt_or(&ld.exp_table_quant, "exp_table_quant")?;
        let inv_fmt = fmt_or(&ld.inv_table_quant, "inv_table_quant")?;
        let acc = match &ld.accum_quant {
            Some(Value::String(s)) if s == "auto" => {
                return Err(self.err(
                    &base.sub("accum_quant"),
                    "a softmax's accumulator has no `auto` format: give one (hls4ml's default is ap_fixed<18,8,AP_RND,AP_SAT>)",
                ));
            }
            v => fmt_or(v, "accum_quant")?,
        };
        let inv_inp = fmt_or(&ld.inv_inp_quant, "inv_inp_quant")?;
        let s = u32::from(in_fmt.signed);
        let norm = match (&ld.inp_norm_quant, stable) {
            (Some(_), false) => {
                return Err(self.err(
                    &base.sub("inp_norm_quant"),
                    "`inp_norm_quant` is the format of the distances to the maximum of the `stable` implementation; this softmax is `latency`",
                ));
            }
            (Some(Value::Array(_)), true) => {
                return Err(self.err(&base.sub("inp_norm_quant"), "expected one format"));
            }
            (Some(q), true) => self.format(q, &base.sub("inp_norm_quant"))?,
            (None, true) if in_fmt.bits > s => Format::uq(in_fmt.bits - s, in_fmt.int - s as i32),
            (None, true) => {
                return Err(self.err(
                    &base.sub("inp_norm_quant"),
                    format!("the input format {in_fmt} leaves no bits for hls4ml's default distance format ap_ufixed<W-1,I-1>; give `inp_norm_quant`"),
                ));
            }
            (None, false) => in_fmt,
        };
        let size_of = |v: &Option<Value>, field: &str| -> Result<Option<usize>> {
            let Some(v) = v else { return Ok(None) };
            let n = self.positive_int(v, &base.sub(field))?;
            if !n.is_power_of_two() || !(2..=65536).contains(&n) {
                return Err(self.err(
                    &base.sub(field),
                    format!("is {n}; it must be a power of two from 2 to 65536"),
                ));
            }
            Ok(Some(n))
        };
        let table_size = size_of(&ld.table_size, "table_size")?;
        // each table's index is the top bits of its index format: at most its width
        let size = |own: Option<usize>, field: &str, idx: &Format, what: &str| -> Result<usize> {
            let cap = 1usize << idx.bits.min(16);
            match own.or(table_size) {
                Some(n) if n > cap => Err(self.err(
                    &base.sub(if own.is_some() { field } else { "table_size" }),
                    format!(
                        "is {n}, but {what} {idx} has {} bits, which index at most {cap} entries",
                        idx.bits
                    ),
                )),
                Some(n) => Ok(n),
                None => Ok(1024.min(cap).max(2)),
            }
        };
        let exp_size = size_of(&ld.exp_table_size, "exp_table_size")?;
        let inv_size = size_of(&ld.inv_table_size, "inv_table_size")?;
        let what = if stable {
            "the distance format"
        } else {
            "the input format"
        };
        let n_e = size(exp_size, "exp_table_size", &norm, what)?;
        let n_v = size(inv_size, "inv_table_size", &inv_inp, "inv_inp_quant")?;
        if acc.bits + inv_fmt.bits > 126 {
            return Err(self.err(
                &base.sub("accum_quant"),
                format!(
                    "{acc} times {inv_fmt} (the inverse table) is wider than the supported 126 bits"
                ),
            ));
        }
        let scale_text = match &ld.exp_scale {
            None => "1.0".to_string(),
            Some(Value::Number(n)) => n.to_string(),
            Some(o) => {
                return Err(self.err(
                    &base.sub("exp_scale"),
                    format!("expected a number, got {}", short(o)),
                ));
            }
        };
        // a C++ `float` constant: the decimal read as a binary64, then rounded to binary32
        let scale = scale_text
            .parse::<f64>()
            .map(|v| v as f32)
            .unwrap_or(f32::NAN);
        if !scale.is_finite() || scale == 0.0 {
            return Err(self.err(
                &base.sub("exp_scale"),
                format!("{scale_text} is not a finite, non-zero binary32 number"),
            ));
        }
        let (exp_bits, inv_bits) = (n_e.trailing_zeros(), n_v.trailing_zeros());
        let exp_entries: Vec<i128> = (0..n_e)
            .map(|j| {
                let x = val_of_top(j, &norm, exp_bits) * scale;
                quant::cast_f32(if stable { -x } else { x }.exp(), &exp_fmt)
            })
            .collect();
        let exp_a = exp_entries
            .iter()
            .map(|&e| quant::cast(e, exp_fmt.frac(), &acc))
            .collect();
        let inv = (0..n_v)
            .map(|j| quant::cast_f32(1.0 / val_of_top(j, &inv_inp, inv_bits), &inv_fmt))
            .collect();
        Ok(Layer {
            name,
            index,
            n_in,
            n_out: n_in,
            in_fmt,
            out_fmt: out,
            in_elems: None,
            out_elems: None,
            kind: LayerKind::Softmax(Softmax {
                stable,
                exp_fmt,
                inv_fmt,
                acc,
                inv_inp,
                norm,
                exp_scale: scale_text,
                exp_bits,
                inv_bits,
                exp_entries,
                exp_a,
                inv,
            }),
        })
    }

    fn table(&mut self, v: &Value, kind: ActKind, out: &Format, at: &At) -> Result<Table> {
        let default_range = match kind {
            ActKind::Tanh => 4.0,
            ActKind::Sigmoid => 8.0,
        };
        let (mut size, mut range_text, mut fmt) =
            (1024usize, format!("{default_range}"), Format::q(18, 8));
        match v {
            Value::String(s) if s == "hls4ml" => {}
            Value::Object(map) => {
                for (k, val) in map {
                    match k.as_str() {
                        "size" => {
                            let n = self.positive_int(val, &at.sub("table.size"))?;
                            if !n.is_power_of_two() || !(2..=65536).contains(&n) {
                                return Err(self.err(
                                    &at.sub("table.size"),
                                    format!("is {n}; it must be a power of two from 2 to 65536"),
                                ));
                            }
                            size = n;
                        }
                        "range" => match val {
                            Value::Number(n) => range_text = n.to_string(),
                            o => {
                                return Err(self.err(
                                    &at.sub("table.range"),
                                    format!(
                                        "expected a power of two such as 4.0, got {}",
                                        short(o)
                                    ),
                                ));
                            }
                        },
                        "quant" => fmt = self.format(val, &at.sub("table.quant"))?,
                        other => return Err(self.err(
                            at,
                            format!(
                                "unknown field `{other}` in a table (expected size, range, quant)"
                            ),
                        )),
                    }
                }
            }
            o => {
                return Err(self.err(
                    at,
                    format!(
                        "expected \"hls4ml\" or an object {{size, range, quant}}, got {}",
                        short(o)
                    ),
                ));
            }
        }
        let range_log2 = parse_decimal(&range_text)
            .and_then(|d| {
                // a power of two 2^r: d·2^-r == 1 for some r in a sane span
                (-64..=64).find(|r| {
                    d.exact_raw(-*r)
                        .map(|v| v == BigInt::from(1))
                        .unwrap_or(false)
                })
            })
            .ok_or_else(|| {
                self.err(
                    &at.sub("table.range"),
                    format!("{range_text} is not a power of two"),
                )
            })?;
        let log2n = size.trailing_zeros() as i32;
        let arg_frac = log2n - 1 - range_log2;
        if fmt.frac() > 120 {
            return Err(self.err(
                &at.sub("table.quant"),
                format!("{fmt} has more than 120 fractional bits"),
            ));
        }
        let entries: Vec<i128> = (0..size)
            .map(|k| exact_act_cast(kind, k as i128 - (size / 2) as i128, arg_frac, &fmt))
            .collect();
        let out_entries = entries
            .iter()
            .map(|&e| quant::cast(e, fmt.frac(), out))
            .collect();
        if fmt.frac() > 15 {
            self.warnings.push(format!(
                "{}: {}: the table format {fmt} has {} fractional bits; hls4ml computes its entries in single precision and agrees with this table only up to 15",
                self.src, at.describe(), fmt.frac()
            ));
        }
        Ok(Table {
            kind,
            size,
            range_log2,
            fmt,
            entries,
            out_entries,
        })
    }

    fn dense(
        &mut self,
        ld: LayerDoc,
        index: usize,
        name: String,
        in_fmt: Format,
        in_elems: Option<Vec<Format>>,
        n_in: usize,
    ) -> Result<Layer> {
        let at = At {
            layer: Some((index, name.clone())),
            field: "units".into(),
        };
        let units = match &ld.units {
            Some(u) => self.positive_int(u, &at)?,
            None => return Err(self.err(&at, "a dense layer needs `units` (a positive integer)")),
        };
        let w_fmt = match &ld.weight_quant {
            Some(q) => self.format(q, &at.sub("weight_quant"))?,
            None => {
                return Err(self.err(
                    &at.sub("weight_quant"),
                    "a dense layer needs `weight_quant`",
                ));
            }
        };
        let w = match (&ld.kernel, &ld.kernel_raw) {
            (Some(_), Some(_)) => {
                return Err(self.err(
                    &at.sub("kernel_raw"),
                    "give `kernel` or `kernel_raw`, not both",
                ));
            }
            (None, None) => {
                return Err(self.err(
                    &at.sub("kernel"),
                    "a dense layer needs `kernel` (or `kernel_raw`)",
                ));
            }
            (Some(k), None) => self.matrix(k, n_in, units, &w_fmt, false, &at.sub("kernel"))?,
            (None, Some(k)) => self.matrix(k, n_in, units, &w_fmt, true, &at.sub("kernel_raw"))?,
        };
        // a weight fed by a 0-bit (constant-zero) element multiplies 0: it is a zero
        let mut w = w;
        if let Some(es) = &in_elems {
            for (row, e) in w.iter_mut().zip(es) {
                if e.bits == 0 {
                    row.iter_mut().for_each(|v| *v = 0);
                }
            }
        }
        if ld.use_bias == Some(false) && (ld.bias.is_some() || ld.bias_raw.is_some()) {
            return Err(self.err(&at.sub("use_bias"), "is false but the layer gives a bias"));
        }
        let (bias, b_fmt) = match (&ld.bias, &ld.bias_raw) {
            (Some(_), Some(_)) => {
                return Err(self.err(&at.sub("bias_raw"), "give `bias` or `bias_raw`, not both"));
            }
            (None, None) => (None, w_fmt),
            (b, braw) => {
                let b_fmt = match &ld.bias_quant {
                    Some(q) => self.format(q, &at.sub("bias_quant"))?,
                    None => {
                        return Err(self.err(
                            &at.sub("bias_quant"),
                            "a layer with a bias needs `bias_quant`",
                        ));
                    }
                };
                let (v, raw, field) = match (b, braw) {
                    (Some(v), _) => (v, false, "bias"),
                    (_, Some(v)) => (v, true, "bias_raw"),
                    _ => unreachable!(),
                };
                let m = self.matrix(v, 1, units, &b_fmt, raw, &at.sub(field))?;
                (Some(m.into_iter().next().unwrap()), b_fmt)
            }
        };
        let auto = match &ld.accum_quant {
            None => true,
            Some(Value::String(s)) => s == "auto",
            Some(_) => false,
        };
        let (acc, acc_auto) = match ld.accum_quant.as_ref().filter(|_| !auto) {
            None => (
                self.auto_acc(
                    &w,
                    &bias,
                    &in_fmt,
                    in_elems.as_deref(),
                    &w_fmt,
                    &b_fmt,
                    &at.sub("accum_quant"),
                )?,
                true,
            ),
            Some(v) => {
                let a = self.format(v, &at.sub("accum_quant"))?;
                if a.rounding != Rounding::Trn || a.overflow != Overflow::Wrap {
                    return Err(self.err(
                        &at.sub("accum_quant"),
                        format!("{a}: an accumulator is always trn/wrap (saturation would make the order of summation matter); write {}", a.plain()),
                    ));
                }
                (a, false)
            }
        };
        let (result, result_elems) = match &ld.result_quant {
            Some(q) => {
                let (r, es) = self.formats(q, units, &at.sub("result_quant"))?;
                if es.is_some() && acc.bits > quant::MAX_MODEL_BITS {
                    return Err(self.err(
                        &at.sub("result_quant"),
                        format!("per-element result formats need the accumulator ({acc}, {} bits) as the layer's output before them; at most 64 bits: give a narrower `accum_quant`", acc.bits),
                    ));
                }
                (r, es)
            }
            None => {
                if acc.bits > quant::MAX_MODEL_BITS {
                    return Err(self.err(
                        &at.sub("result_quant"),
                        format!("is not given, so the output would be the {}-bit accumulator {acc}; a layer output is at most 64 bits: give `result_quant`", acc.bits),
                    ));
                }
                (acc, None)
            }
        };
        Ok(Layer {
            name,
            index,
            n_in,
            n_out: units,
            in_fmt,
            out_fmt: result,
            in_elems,
            // the network loop splits per-element results into a quantize layer after the
            // dense layer, whose result is then the accumulator
            kind: LayerKind::Dense(Dense {
                w,
                w_fmt,
                bias,
                b_fmt,
                acc,
                acc_auto,
                result: if result_elems.is_some() { acc } else { result },
            }),
            out_elems: result_elems,
        })
    }

    /// The exact accumulator of the spec's `auto`.
    #[allow(clippy::too_many_arguments)]
    fn auto_acc(
        &self,
        w: &[Vec<i128>],
        bias: &Option<Vec<i128>>,
        x: &Format,
        x_elems: Option<&[Format]>,
        wf: &Format,
        bf: &Format,
        at: &At,
    ) -> Result<Format> {
        let pf = x.frac() + wf.frac();
        let f = if bias.is_some() {
            pf.max(bf.frac())
        } else {
            pf
        };
        let too_wide = || {
            self.err(at, "the exact (`auto`) accumulator would be wider than 128 bits; give a narrower `accum_quant`")
        };
        let units = w.first().map(|r| r.len()).unwrap_or(0);
        // each input element's range, as codes of the layer-wide format x
        let xr: Vec<(i128, i128)> = (0..w.len())
            .map(|i| match x_elems {
                Some(es) => {
                    let e = &es[i];
                    let c = |v| quant::elem_to_common(v, e, x);
                    (c(e.min_raw()), c(e.max_raw()))
                }
                None => (x.min_raw(), x.max_raw()),
            })
            .collect();
        let mut lo_all: i128 = 0;
        let mut hi_all: i128 = 0;
        for j in 0..units {
            let mut lo: i128 = 0;
            let mut hi: i128 = 0;
            for (row, &(xmin, xmax)) in w.iter().zip(&xr) {
                let wv = row[j];
                if wv == 0 {
                    continue;
                }
                let a = wv.checked_mul(xmin).ok_or_else(too_wide)?;
                let b = wv.checked_mul(xmax).ok_or_else(too_wide)?;
                let a = quant::align(a, pf, f).ok_or_else(too_wide)?;
                let b = quant::align(b, pf, f).ok_or_else(too_wide)?;
                lo = lo.checked_add(a.min(b)).ok_or_else(too_wide)?;
                hi = hi.checked_add(a.max(b)).ok_or_else(too_wide)?;
            }
            if let Some(b) = bias {
                let bv = quant::align(b[j], bf.frac(), f).ok_or_else(too_wide)?;
                lo = lo.checked_add(bv).ok_or_else(too_wide)?;
                hi = hi.checked_add(bv).ok_or_else(too_wide)?;
            }
            if j == 0 {
                lo_all = lo;
                hi_all = hi;
            } else {
                lo_all = lo_all.min(lo);
                hi_all = hi_all.max(hi);
            }
        }
        let bits = quant::signed_width(lo_all, hi_all);
        if bits > quant::MAX_INTERNAL_BITS {
            return Err(too_wide());
        }
        Ok(Format::q(bits, bits as i32 - f))
    }

    /// A `[rows][cols]` matrix of values on `fmt`'s grid (or raw codes when `raw`).
    fn matrix(
        &mut self,
        v: &Value,
        rows: usize,
        cols: usize,
        fmt: &Format,
        raw: bool,
        at: &At,
    ) -> Result<Vec<Vec<i128>>> {
        let what = if rows == 1 && (at.field == "bias" || at.field == "bias_raw") {
            "bias"
        } else {
            "kernel"
        };
        let outer = match v {
            Value::Array(a) => a,
            o => return Err(self.err(at, format!("expected an array, got {}", short(o)))),
        };
        if what == "kernel" && outer.len() != rows {
            let hint = if outer.len() == cols
                && outer
                    .first()
                    .map(|r| r.as_array().map(|x| x.len()) == Some(rows))
                    .unwrap_or(false)
            {
                " (it looks transposed: the layout is [inputs][units], as Keras)"
            } else {
                ""
            };
            return Err(self.err(at, format!("has {} row(s) but the layer has {rows} inputs; expected shape [{rows}][{cols}] (inputs × units){hint}", outer.len())));
        }
        let mut m = Vec::with_capacity(rows);
        for i in 0..rows {
            let row: &Vec<Value> = if what == "bias" {
                outer
            } else {
                match &outer[i] {
                    Value::Array(r) => r,
                    o => {
                        return Err(self.err(
                            at,
                            format!(
                                "row {i}: expected an array of {cols} numbers, got {}",
                                short(o)
                            ),
                        ));
                    }
                }
            };
            if row.len() != cols {
                return Err(if what == "bias" {
                    self.err(
                        at,
                        format!("has {} values but the layer has {cols} units", row.len()),
                    )
                } else {
                    self.err(at, format!("row {i} has {} values but the layer has {cols} units; expected shape [{rows}][{cols}] (inputs × units)", row.len()))
                });
            }
            let mut out = Vec::with_capacity(cols);
            for (j, val) in row.iter().enumerate() {
                let pos = if what == "bias" {
                    format!("element {j}")
                } else {
                    format!("row {i}, column {j}")
                };
                out.push(self.value(val, fmt, raw, at, &pos)?);
            }
            m.push(out);
        }
        Ok(m)
    }

    fn value(&mut self, val: &Value, fmt: &Format, raw: bool, at: &At, pos: &str) -> Result<i128> {
        let full = match val {
            Value::Number(n) => n.to_string(),
            Value::String(s)
                if ["nan", "inf", "-inf", "+inf", "infinity", "-infinity"]
                    .contains(&s.to_ascii_lowercase().as_str()) =>
            {
                return Err(self.err(at, format!("{pos}: {s} is not a finite number")));
            }
            o => return Err(self.err(at, format!("{pos}: expected a number, got {}", short(o)))),
        };
        // messages show a number of thousands of digits by its start and length
        let text = if full.len() > 80 {
            let head: String = full.chars().take(40).collect();
            format!("{head}… ({} characters)", full.len())
        } else {
            full.clone()
        };
        if raw {
            let code: Option<BigInt> = if quant::significant_digits(&full) > 60 {
                // beyond every code (and cheap to tell: parsing it grows with the square of
                // its length)
                Some(BigInt::from(i128::MAX) + 1)
            } else {
                full.parse().ok()
            };
            let code =
                code.ok_or_else(|| self.err(at, format!("{pos}: {text} is not an integer code")))?;
            return match code.to_i128().filter(|c| fmt.contains_raw(*c)) {
                Some(c) => Ok(c),
                None => Err(self.err(
                    at,
                    format!(
                        "{pos}: code {text} is outside {fmt}'s codes {}..{}",
                        fmt.min_raw(),
                        fmt.max_raw()
                    ),
                )),
            };
        }
        let d = parse_decimal(&full)
            .ok_or_else(|| self.err(at, format!("{pos}: {text} is not a finite number")))?;
        let f = fmt.frac();
        if let Some(r) = d
            .exact_raw(f)
            .and_then(|r| r.to_i128())
            .filter(|r| fmt.contains_raw(*r))
        {
            return Ok(r);
        }
        let lo = fmt.min_raw();
        let hi = fmt.max_raw();
        let clampb = |b: BigInt| big_to_i128_sat(&b).clamp(lo, hi);
        if self.opts.quantize_weights {
            let q = clampb(d.round_conv_raw(f));
            let change = d.abs_diff(q, f);
            let better = match &self.max_change {
                None => true,
                Some((c, _)) => change.cmp_abs(c) == std::cmp::Ordering::Greater,
            };
            if better {
                self.max_change = Some((
                    change,
                    format!("{}: {pos} ({text} → {})", at.describe(), fmt.decimal(q)),
                ));
            }
            return Ok(q);
        }
        let (fl, ce) = d.floor_ceil_raw(f);
        let (fl, ce) = (big_to_i128_sat(&fl), big_to_i128_sat(&ce));
        let out_of_range = fl == ce || fl >= hi || ce <= lo;
        let (fl, ce) = (fl.clamp(lo, hi), ce.clamp(lo, hi));
        let msg = if out_of_range {
            format!(
                "{pos}: {text} is outside the range of {fmt} [{}, {}] (nearest representable: {}); use --quantize-weights to saturate",
                fmt.decimal(lo),
                fmt.decimal(hi),
                if d.is_negative() {
                    fmt.decimal(lo)
                } else {
                    fmt.decimal(hi)
                }
            )
        } else {
            format!(
                "{pos}: {text} is not on the grid of {fmt} (step 2^{}); the nearest representable values are {} and {}; use --quantize-weights to round",
                -f,
                fmt.decimal(fl),
                fmt.decimal(ce)
            )
        };
        Err(self.err(at, msg))
    }
}

fn short(v: &Value) -> String {
    let s = v.to_string();
    if s.len() > 40 {
        format!(
            "{}…",
            &s[..s
                .char_indices()
                .take_while(|(i, _)| *i < 40)
                .last()
                .map(|(i, _)| i)
                .unwrap_or(0)]
        )
    } else {
        s
    }
}

/// `val_k(j, F)` of the softmax contract as a binary32 (exact: j has at most 16 bits): the value
/// of `fmt` whose code has `j` in its top `k` bits and zeros below.
fn val_of_top(j: usize, fmt: &Format, k: u32) -> f32 {
    let code = (j as i128) << (fmt.bits - k);
    let code = quant::wrap_bits(code, fmt.bits, fmt.signed);
    (code as f64 * (-(fmt.frac() as f64)).exp2()) as f32
}
