//! The HLS back end: the scheduled design as a Vitis HLS C++ project. The arithmetic is the
//! spec's, written with `ap_fixed` wherever its assignment is exactly `cast_F` and with explicit
//! integer code where it is not (table indices, ROM addresses, and the one cast ap_fixed cannot
//! do); the pragmas ask the HLS tool for the binding the scheduler chose (initiation interval,
//! multiplier count, DSP or fabric multipliers, block or distributed ROM). docs/hls.md has the
//! mapping.

use crate::hw::build::{LayerChoice, Plan};
use crate::hw::{Datapath, Op};
use crate::model::{ActFunc, Dense, Layer, LayerKind, Network, Softmax, Table};
use crate::quant::{self, Format, Overflow, Rounding};
use crate::reference::Reference;
use crate::verif::stimulus::VectorSet;
use serde::Serialize;
use std::fmt::Write;

/// Vectors written into the project for the testbench (csim and cosim).
pub const TB_VECTORS: usize = 1000;

/// What the HLS tool is asked to do for one layer (the report shows it beside the estimates).
#[derive(Debug, Clone, Serialize)]
pub struct LayerDirective {
    pub index: usize,
    pub name: String,
    /// The C++ function of the layer.
    pub function: String,
    /// `#pragma HLS PIPELINE II=…` of the layer function.
    pub ii: u32,
    /// Non-zero products the layer computes (dense layers).
    pub products: usize,
    /// `#pragma HLS ALLOCATION operation instances=mul limit=…` (None: no limit).
    pub mul_limit: Option<u32>,
    /// `#pragma HLS BIND_OP … op=mul impl=…`: "dsp" or "fabric" (dense layers).
    pub mul_impl: Option<&'static str>,
    /// `#pragma HLS BIND_STORAGE … impl=…` of the table: "bram" or "lutram" (tables).
    pub rom_impl: Option<&'static str>,
    /// Entries of the table (tables).
    pub rom_entries: Option<usize>,
}

/// The whole request to the HLS tool.
#[derive(Debug, Clone, Serialize)]
pub struct Directives {
    pub top: String,
    pub part: &'static str,
    pub clock_mhz: f64,
    pub period_ns: f64,
    /// `#pragma HLS PIPELINE II=…` of the top function.
    pub ii: u32,
    /// Multipliers on DSP slices (sum of the DSP-bound layers' ALLOCATION limits).
    pub dsp_multipliers: u32,
    /// Constant products left to the fabric (shift-add).
    pub fabric_products: usize,
    pub layers: Vec<LayerDirective>,
}

/// Names the generated C++ cannot take as its top function, beyond the C/C++ keywords the model
/// format already refuses.
pub fn check_top_name(name: &str) -> Result<(), String> {
    let l = name.to_ascii_lowercase();
    // the testbench's and the C library's global names, and macros of the ap_types headers
    let reserved = [
        "main",
        "std",
        "exit",
        "abort",
        "stdin",
        "stdout",
        "stderr",
        "errno",
        "assert",
        "EOF",
        "NULL",
        "BUFSIZ",
        "FILE",
        "INLINE",
        "BIAS",
        "CTOR",
        "MAX_MODE",
        "BIT_WIDTH_UPPER_LIMIT",
        "CHAR_IS_SIGNED",
        "DOUBLE_MAN",
        "DOUBLE_EXP",
        "DOUBLE_BIAS",
        "FLOAT_MAN",
        "FLOAT_EXP",
        "FLOAT_BIAS",
        "HALF_MAN",
        "HALF_EXP",
        "HALF_BIAS",
    ];
    let macro_like = name.len() > 3
        && name
            .bytes()
            .all(|b| b.is_ascii_uppercase() || b.is_ascii_digit() || b == b'_')
        && [
            "OP_", "AF_", "ALL_", "ASSIGN_", "CONCAT_", "DEF_", "DOUBLE_", "REF_", "CTOR_",
        ]
        .iter()
        .any(|p| name.starts_with(p));
    if reserved.contains(&name)
        || macro_like
        || l.starts_with("ap_")
        || l.starts_with("hls_")
        || l.starts_with("n_")
        || l.starts_with("ssdm")
        || l.starts_with("apfx_")
    {
        return Err(format!(
            "the model name `{name}` becomes the HLS top function and would collide with the C++ testbench, the C library, the ap_types headers or the generated internal names (main, std, exit, stdout, errno, assert, EOF, NULL, INLINE, ... and names starting with ap_, hls_, ssdm, apfx_ or n_ are taken); rename the model"
        ));
    }
    Ok(())
}

/// The C++ type of a format.
pub fn ty(f: &Format) -> String {
    let base = if f.signed { "ap_fixed" } else { "ap_ufixed" };
    if f.rounding == Rounding::Trn && f.overflow == Overflow::Wrap {
        format!("{base}<{},{}>", f.bits, f.int)
    } else {
        format!(
            "{base}<{},{},AP_{},AP_{}>",
            f.bits,
            f.int,
            f.rounding.name().to_ascii_uppercase(),
            f.overflow.name().to_ascii_uppercase()
        )
    }
}

/// `cast_dst(v)` as a C++ expression, where `v` holds a value of format `src` (its modes do not
/// matter). ap_fixed's assignment is the spec's cast except in one case: with a rounding mode
/// other than truncation it reads the bit just below the destination's LSB, which lies above the
/// source's MSB when the value sits entirely more than one place below that LSB (the C model
/// then aborts). There the value is in (−1/2, 1/2) of the destination's step and not a tie, so
/// every such rounding mode gives 0.
pub fn cast_expr(v: &str, src: &Format, dst: &Format, dst_ty: &str) -> String {
    let sh = src.frac() as i64 - dst.frac() as i64;
    let truncating =
        dst.rounding == Rounding::Trn || (dst.rounding == Rounding::TrnZero && !src.signed);
    if !truncating && sh > src.bits as i64 {
        return format!("{dst_ty}(0) /* {v}: below half an LSB, rounds to 0 */");
    }
    format!("{dst_ty}({v})")
}

/// A C++ integer literal for a value of at most 64 bits (signed or unsigned).
fn int_lit(v: i128) -> String {
    if v >= i32::MIN as i128 && v <= i32::MAX as i128 {
        v.to_string()
    } else if v == i64::MIN as i128 {
        "(-9223372036854775807LL - 1)".into()
    } else if v >= i64::MIN as i128 && v <= i64::MAX as i128 {
        format!("{v}LL")
    } else {
        format!("{v}ULL")
    }
}

/// True when the value raw·2^-frac is a double and its exact decimal text parses back to it.
fn double_exact(raw: i128, frac: i32) -> bool {
    if raw == 0 {
        return true;
    }
    let odd = raw.unsigned_abs() >> raw.trailing_zeros();
    let e = raw.unsigned_abs().ilog2() as i64 - frac as i64;
    odd < (1u128 << 53) && (-1000..1000).contains(&e) && (-1070..1070).contains(&(frac as i64))
}

/// The initializer list of a constant array of format `f` holding raw codes `raws`: exact decimal
/// literals when every value is a double, else raw codes put in by `n_from_raw`.
fn const_array(name: &str, t: &str, f: &Format, raws: &[i128]) -> String {
    let mut s = String::new();
    let exact = raws.iter().all(|&r| double_exact(r, f.frac()));
    let _ = write!(s, "static const {t} {name}[{}] = {{", raws.len());
    for (k, &r) in raws.iter().enumerate() {
        if k % 8 == 0 {
            s.push_str("\n    ");
        } else {
            s.push(' ');
        }
        if exact {
            s.push_str(&quant::format_decimal(r, f.frac()));
        } else {
            let _ = write!(s, "n_from_raw<{t}>({})", int_lit(r));
        }
        s.push(',');
    }
    s.push_str("\n};\n");
    s
}

/// The smallest C integer type holding every code of `f` (at most 64 bits).
fn code_ty(f: &Format) -> &'static str {
    match (f.signed, f.bits) {
        (true, 0..=8) => "signed char",
        (true, 9..=16) => "short",
        (true, 17..=32) => "int",
        (true, _) => "long long",
        (false, 0..=8) => "unsigned char",
        (false, 9..=16) => "unsigned short",
        (false, 17..=32) => "unsigned int",
        (false, _) => "unsigned long long",
    }
}

/// A table as raw codes of `f` (integers compile fast and are the ROM's contents as they are).
fn code_array(name: &str, f: &Format, raws: &[i128]) -> String {
    let mut s = format!(
        "// raw codes of {}: entry k stands for code * 2^-{}\nstatic const {} {name}[{}] = {{",
        ty(f),
        f.frac(),
        code_ty(f),
        raws.len()
    );
    for (k, &r) in raws.iter().enumerate() {
        if k % 16 == 0 {
            s.push_str("\n    ");
        } else {
            s.push(' ');
        }
        let _ = write!(s, "{},", int_lit(r));
    }
    s.push_str("\n};\n");
    s
}

fn index_ty(n: usize) -> &'static str {
    if n <= 65536 {
        "unsigned short"
    } else {
        "unsigned int"
    }
}

fn list(name: &str, t: &str, v: &[usize]) -> String {
    let mut s = format!("static const {t} {name}[{}] = {{", v.len());
    for (k, x) in v.iter().enumerate() {
        if k % 16 == 0 {
            s.push_str("\n    ");
        } else {
            s.push(' ');
        }
        let _ = write!(s, "{x},");
    }
    s.push_str("\n};\n");
    s
}

/// The raw code of `v` (a value of format `f`) as an integer of `f.bits + 1` bits, signed.
fn raw_decl(var: &str, v: &str, f: &Format) -> String {
    let w = f.bits;
    let k = if f.signed { "ap_int" } else { "ap_uint" };
    format!(
        "    {k}<{w}> {var}_code = {v}.range({w} - 1, 0);\n    ap_int<{}> {var} = {var}_code;\n",
        w + 1
    )
}

/// The function computing a table's index from one input value (integer code: the spec's
/// clamp(trunc_toward_zero(x·N/(2R)) + N/2, 0, N−1)).
fn table_index_fn(fname: &str, in_t: &str, in_fmt: &Format, t: &Table) -> String {
    let n = t.size;
    let s = t.shift(in_fmt.frac());
    let idx = |r: i128| quant::table_index(r, s, n);
    let (mn, mx) = (in_fmt.min_raw(), in_fmt.max_raw());
    let mut c = format!(
        "// index = clamp(trunc_toward_zero(x * {n} / (2 * 2^{})) + {}, 0, {}) on the raw code of x\nstatic int {fname}(const {in_t} v) {{\n",
        t.range_log2,
        n / 2,
        n - 1
    );
    if idx(mn) == idx(mx) {
        let _ = write!(
            c,
            "    (void)v; // every input of this format gives the same entry\n    return {};\n}}\n",
            idx(mn)
        );
        return c;
    }
    // clamp the code to where the index still changes (the index is monotone in the code)
    let (mut a, mut b) = (mn, mx); // largest code with index 0
    let c_lo = if idx(mn) != 0 {
        mn
    } else {
        while a < b {
            let m = a + (b - a + 1) / 2;
            if idx(m) == 0 { a = m } else { b = m - 1 }
        }
        a
    };
    let (mut a, mut b) = (mn, mx); // smallest code with index n−1
    let c_hi = if idx(mx) != n - 1 {
        mx
    } else {
        while a < b {
            let m = a + (b - a) / 2;
            if idx(m) == n - 1 { b = m } else { a = m + 1 }
        }
        a
    };
    c.push_str(&raw_decl("r", "v", in_fmt));
    let _ = writeln!(c, "    if (r < {}) r = {};", int_lit(c_lo), int_lit(c_lo));
    let _ = writeln!(c, "    if (r > {}) r = {};", int_lit(c_hi), int_lit(c_hi));
    let w = in_fmt.bits + 2;
    if s >= 0 {
        // beyond log2(N)+1 a larger shift saturates the same codes
        let s2 = s.min(n.trailing_zeros() as i32 + 1);
        let _ = writeln!(
            c,
            "    ap_int<{}> t = ap_int<{}>(r) << {s2};",
            w as i32 + s2,
            w as i32 + s2
        );
    } else {
        let d = -s;
        let _ = writeln!(
            c,
            "    ap_int<{w}> m = r < 0 ? ap_int<{w}>(-r) : ap_int<{w}>(r);\n    ap_int<{w}> q = m >> {d};\n    ap_int<{w}> t = r < 0 ? ap_int<{w}>(-q) : q;"
        );
    }
    let _ = write!(
        c,
        "    int i = t.to_int() + {};\n    if (i < 0) i = 0;\n    if (i > {}) i = {};\n    return i;\n}}\n",
        n / 2,
        n - 1,
        n - 1
    );
    c
}

/// The ROM of an exact tanh/sigmoid, as the hardware builder made it: (lo, hi, entries).
fn exact_rom(dp: &Datapath, li: usize) -> Option<(i128, i128, Vec<i128>)> {
    let g = &dp.graph;
    for id in g.node_indices() {
        if let Op::Rom { addr, data, .. } = &g[id].op {
            if g[id].layer != Some(li) {
                continue;
            }
            // (the address may be registered before the ROM: `Builder::port_shift`)
            let mut a = *addr;
            while let Op::Reg { src, .. } = &g[a].op {
                a = *src;
            }
            if let Op::RangeIndex { lo, hi, .. } = &g[a].op {
                return Some((*lo, *hi, data.clone()));
            }
        }
    }
    None
}

struct Gen<'a> {
    net: &'a Network,
    dp: &'a Datapath,
    plan: &'a Plan,
    cpp: String,
    dirs: Vec<LayerDirective>,
    rom_data: Option<Vec<i128>>,
}

impl Gen<'_> {
    fn in_ty(&self, k: usize) -> String {
        if k == 0 {
            format!("{}_in_t", self.net.name)
        } else {
            format!("n_{}_out_t", k - 1)
        }
    }

    fn dense(&mut self, k: usize, l: &Layer, d: &Dense) {
        let in_t = self.in_ty(k);
        let f = format!("n_{k}_{}", l.name);
        let lp = &self.dp.layers[k];
        let (ii, limit, imp) = match self.plan.layers[k] {
            LayerChoice::Dsp { .. } | LayerChoice::Chain { .. } | LayerChoice::Chained => {
                (lp.reuse.max(1), Some(lp.multipliers.max(1)), "dsp")
            }
            _ => (1, None, "fabric"),
        };
        let pf = Format {
            bits: l.in_fmt.bits + d.w_fmt.bits,
            int: l.in_fmt.int + d.w_fmt.int,
            signed: l.in_fmt.signed || d.w_fmt.signed,
            rounding: Rounding::Trn,
            overflow: Overflow::Wrap,
        };
        // the non-zero weights, unit by unit
        let (mut w, mut src, mut dst) = (vec![], vec![], vec![]);
        for j in 0..d.units() {
            for (i, row) in d.w.iter().enumerate() {
                if row[j] != 0 {
                    w.push(row[j]);
                    src.push(i);
                    dst.push(j);
                }
            }
        }
        let nnz = w.len();
        let units = d.units();
        let c = &mut self.cpp;
        let _ = writeln!(
            c,
            "// layer {k} ({}): dense {} -> {units}, {nnz} non-zero weights of {} ({}); accumulator {} ({})",
            l.name,
            l.n_in,
            l.n_in * units,
            match limit {
                Some(m) => format!("{m} DSP multiplier(s), II={ii}"),
                None => "constant products in the fabric, II=1".into(),
            },
            d.acc,
            if d.acc_auto {
                "exact"
            } else {
                "explicit: every product cast to it, the sum wraps"
            }
        );
        let _ = writeln!(c, "typedef {} n_{k}_w_t;", ty(&d.w_fmt.plain()));
        if d.bias.is_some() {
            let _ = writeln!(c, "typedef {} n_{k}_b_t;", ty(&d.b_fmt.plain()));
        }
        let _ = writeln!(c, "typedef {} n_{k}_acc_t;", ty(&d.acc.plain()));
        let _ = writeln!(c, "typedef {} n_{k}_p_t;", ty(&pf));
        let _ = writeln!(
            c,
            "\nstatic void {f}(const {in_t} x[{}], n_{k}_out_t y[{units}]) {{",
            l.n_in
        );
        let _ = writeln!(c, "#pragma HLS INLINE off");
        let _ = writeln!(c, "#pragma HLS PIPELINE II={ii}");
        if let Some(m) = limit {
            let _ = writeln!(
                c,
                "#pragma HLS ALLOCATION operation instances=mul limit={m}"
            );
        }
        if nnz > 0 {
            c.push_str(&indent(&const_array(
                &format!("n_{k}_w"),
                &format!("n_{k}_w_t"),
                &d.w_fmt,
                &w,
            )));
            c.push_str(&indent(&list(
                &format!("n_{k}_src"),
                index_ty(l.n_in),
                &src,
            )));
            c.push_str(&indent(&list(&format!("n_{k}_dst"), index_ty(units), &dst)));
        }
        if let Some(b) = &d.bias {
            c.push_str(&indent(&const_array(
                &format!("n_{k}_b"),
                &format!("n_{k}_b_t"),
                &d.b_fmt,
                b,
            )));
        }
        let _ = writeln!(
            c,
            "    n_{k}_acc_t acc[{units}];\n#pragma HLS ARRAY_PARTITION variable=acc complete\n    for (int j = 0; j < {units}; j++) {{\n#pragma HLS UNROLL"
        );
        if d.bias.is_some() {
            let _ = writeln!(
                c,
                "        acc[j] = {};",
                cast_expr("n_{k}_b[j]", &d.b_fmt, &d.acc, &format!("n_{k}_acc_t"))
                    .replace("{k}", &k.to_string())
            );
        } else {
            let _ = writeln!(c, "        acc[j] = 0;");
        }
        c.push_str("    }\n");
        if nnz > 0 {
            let add = if d.acc_auto {
                // exact: the accumulator holds every product and partial sum modulo its width
                "p".to_string()
            } else {
                cast_expr("p", &pf, &d.acc, &format!("n_{k}_acc_t"))
            };
            let _ = writeln!(
                c,
                "    for (int k = 0; k < {nnz}; k++) {{\n#pragma HLS UNROLL\n        n_{k}_p_t p = x[n_{k}_src[k]] * n_{k}_w[k];\n#pragma HLS BIND_OP variable=p op=mul impl={imp}\n        acc[n_{k}_dst[k]] += {add};\n    }}"
            );
        }
        let _ = writeln!(
            c,
            "    for (int j = 0; j < {units}; j++) {{\n#pragma HLS UNROLL\n        y[j] = {};\n    }}\n}}\n",
            cast_expr("acc[j]", &d.acc, &d.result, &format!("n_{k}_out_t"))
        );
        self.dirs.push(LayerDirective {
            index: k,
            name: l.name.clone(),
            function: f,
            ii,
            products: nnz,
            mul_limit: limit,
            mul_impl: Some(imp),
            rom_impl: None,
            rom_entries: None,
        });
    }

    /// An argmax: the first index of the largest input, as the layer's unsigned output type.
    fn argmax(&mut self, k: usize, l: &Layer) {
        let in_t = self.in_ty(k);
        let f = format!("n_{k}_{}", l.name);
        let n = l.n_in;
        let c = &mut self.cpp;
        let _ = writeln!(
            c,
            "// layer {k} ({}): argmax of {n} values -> {} (ties: the lowest index){}\nstatic void {f}(const {in_t} x[{n}], n_{k}_out_t y[{}]) {{\n#pragma HLS INLINE off\n#pragma HLS PIPELINE II=1\n    int best = 0;\n    for (int e = 1; e < {n}; e++) {{\n#pragma HLS UNROLL\n        if (x[e] > x[best]) best = e;\n    }}\n    y[0] = best;{}\n}}\n",
            l.name,
            l.out_fmt,
            if l.n_out == 2 {
                "; then the maximum"
            } else {
                ""
            },
            l.n_out,
            if l.n_out == 2 {
                "\n    y[1] = x[best];"
            } else {
                ""
            }
        );
        self.dirs.push(LayerDirective {
            index: k,
            name: l.name.clone(),
            function: f,
            ii: 1,
            products: 0,
            mul_limit: None,
            mul_impl: None,
            rom_impl: None,
            rom_entries: None,
        });
    }

    /// A softmax (model format: softmax): the two tables as ROMs of raw codes (the exp table
    /// stored cast to A), the sum written out in `nnet::reduce`'s pairing, one product a value.
    fn softmax(&mut self, k: usize, l: &Layer, sm: &Softmax) {
        let in_t = self.in_ty(k);
        let f = format!("n_{k}_{}", l.name);
        let n = l.n_in;
        let (block, dsp) = match self.plan.layers[k] {
            LayerChoice::Act { block, lanes } => (block, lanes > 0),
            _ => (false, true),
        };
        let imp = if block { "bram" } else { "lutram" };
        let mul = if dsp { "dsp" } else { "fabric" };
        // the exact product (a bit wider than needed, signed)
        let pf = Format::q(
            sm.acc.bits + sm.inv_fmt.bits + 1,
            sm.acc.int + sm.inv_fmt.int + 1,
        );
        let xf = &l.in_fmt;
        let c = &mut self.cpp;
        let _ = writeln!(
            c,
            "// layer {k} ({}): softmax ({}) of {n} values -> {}; exp table of {} entries in {} (stored cast to A = {}), inverse table of {} entries in {}, sums in A, indexed by the top bits of {}",
            l.name,
            if sm.stable { "stable" } else { "latency" },
            l.out_fmt,
            sm.exp_a.len(),
            sm.exp_fmt,
            sm.acc,
            sm.inv.len(),
            sm.inv_fmt,
            sm.inv_inp
        );
        let _ = writeln!(
            c,
            "typedef {} n_{k}_acc_t;\ntypedef {} n_{k}_inv_inp_t;\ntypedef {} n_{k}_norm_t;",
            ty(&sm.acc),
            ty(&sm.inv_inp),
            ty(&sm.norm)
        );
        let _ = writeln!(
            c,
            "\nstatic void {f}(const {in_t} x[{n}], n_{k}_out_t y[{n}]) {{\n#pragma HLS INLINE off\n#pragma HLS PIPELINE II=1"
        );
        c.push_str(&indent(&code_array(
            &format!("n_{k}_exp"),
            &sm.acc,
            &sm.exp_a,
        )));
        c.push_str(&indent(&code_array(
            &format!("n_{k}_inv"),
            &sm.inv_fmt,
            &sm.inv,
        )));
        for t in ["exp", "inv"] {
            let _ = writeln!(
                c,
                "#pragma HLS BIND_STORAGE variable=n_{k}_{t} type=rom_2p impl={imp}"
            );
        }
        let _ = writeln!(
            c,
            "    n_{k}_acc_t e[{n}];\n#pragma HLS ARRAY_PARTITION variable=e complete"
        );
        let (iw, nb) = (sm.norm.bits, sm.exp_bits);
        if sm.stable {
            let _ = writeln!(
                c,
                "    {in_t} m = x[0];\n    for (int i = 1; i < {n}; i++) {{\n#pragma HLS UNROLL\n        if (x[i] > m) m = x[i];\n    }}\n    for (int i = 0; i < {n}; i++) {{\n#pragma HLS UNROLL\n        n_{k}_norm_t d = m - x[i];\n        e[i] = n_from_raw<n_{k}_acc_t>(n_{k}_exp[d.range({}, {}).to_uint()]);\n    }}",
                iw - 1,
                iw - nb
            );
        } else {
            let _ = writeln!(
                c,
                "    for (int i = 0; i < {n}; i++) {{\n#pragma HLS UNROLL\n        e[i] = n_from_raw<n_{k}_acc_t>(n_{k}_exp[x[i].range({}, {}).to_uint()]);\n    }}",
                xf.bits - 1,
                xf.bits - nb
            );
        }
        // the sum: one statement per partial sum, in nnet::reduce's pairing
        let leaves: Vec<String> = (0..n).map(|i| format!("e[{i}]")).collect();
        let mut next = 0;
        let root = crate::model::reduce(&leaves, &mut |a, b| {
            let t = format!("s{next}");
            next += 1;
            let _ = writeln!(c, "    n_{k}_acc_t {t} = {a} + {b};");
            t
        });
        let (vw, vb) = (sm.inv_inp.bits, sm.inv_bits);
        let _ = writeln!(
            c,
            "    n_{k}_inv_inp_t v = {root};\n    {} r = n_from_raw<{}>(n_{k}_inv[v.range({}, {}).to_uint()]);\n    for (int i = 0; i < {n}; i++) {{\n#pragma HLS UNROLL\n        {} p = e[i] * r;\n#pragma HLS BIND_OP variable=p op=mul impl={mul}\n        y[i] = p;\n    }}\n}}\n",
            ty(&sm.inv_fmt),
            ty(&sm.inv_fmt),
            vw - 1,
            vw - vb,
            ty(&pf)
        );
        self.dirs.push(LayerDirective {
            index: k,
            name: l.name.clone(),
            function: f,
            ii: 1,
            products: n,
            mul_limit: dsp.then_some(n as u32),
            mul_impl: Some(mul),
            rom_impl: Some(imp),
            rom_entries: Some(sm.exp_a.len().max(sm.inv.len())),
        });
    }

    fn act(&mut self, k: usize, l: &Layer) {
        let LayerKind::Act(a) = &l.kind else {
            unreachable!()
        };
        let in_t = self.in_ty(k);
        let f = format!("n_{k}_{}", l.name);
        let lp = &self.dp.layers[k];
        let (ii, block) = match self.plan.layers[k] {
            LayerChoice::Act { block, .. } => (lp.reuse.max(1), block),
            LayerChoice::Chained => (lp.reuse.max(1), lp.binding == crate::hw::Binding::RomBlock),
            _ => (1, false),
        };
        let n = l.n_in;
        let out_t = format!("n_{k}_out_t");
        let fx = &l.in_fmt;
        let mut rom: Option<(usize, &'static str)> = None;
        let c = &mut self.cpp;
        let _ = writeln!(
            c,
            "// layer {k} ({}): {} of {n} values -> {}",
            l.name,
            l.type_name(),
            a.out
        );
        // the body for one element e, and anything that goes before the function
        let body = match &a.func {
            ActFunc::Table(t) => {
                let _ = writeln!(
                    c,
                    "// table: {} entries over [-{r}, {r}) in {}, stored as cast to the output format",
                    t.size,
                    t.fmt,
                    r = format_args!("2^{}", t.range_log2)
                );
                c.push_str(&table_index_fn(&format!("n_{k}_index"), &in_t, fx, t));
                rom = Some((t.size, if block { "bram" } else { "lutram" }));
                format!("y[e] = n_from_raw<{out_t}>(n_{k}_table[n_{k}_index(x[e])]);")
            }
            ActFunc::Exact(kind) => {
                let (lo, hi, data) = exact_rom(self.dp, k).unwrap_or_else(|| {
                    // no ROM in the hardware: every element is unused; a 1-entry table stands in
                    (
                        0,
                        0,
                        vec![quant::exact_act_cast(*kind, 0, fx.frac(), &a.out)],
                    )
                });
                let _ = writeln!(
                    c,
                    "// exact {}: a ROM of cast_Q({}(x)) for the codes {lo}..{hi} that can reach it (constant beyond)",
                    kind.name(),
                    kind.name()
                );
                let _ = writeln!(c, "static int n_{k}_index(const {in_t} v) {{");
                c.push_str(&raw_decl("r", "v", fx));
                let _ = writeln!(
                    c,
                    "    if (r < {lo_l}) r = {lo_l};\n    if (r > {hi_l}) r = {hi_l};\n    return (r - ap_int<{w}>({lo_l})).to_int();\n}}",
                    lo_l = int_lit(lo),
                    hi_l = int_lit(hi),
                    w = fx.bits + 2
                );
                rom = Some((data.len(), if block { "bram" } else { "lutram" }));
                self.rom_data = Some(data);
                format!("y[e] = n_from_raw<{out_t}>(n_{k}_table[n_{k}_index(x[e])]);")
            }
            ActFunc::Relu | ActFunc::Linear | ActFunc::HardTanh => {
                let tf = Format::q(fx.frac().max(0) as u32 + 2, 2);
                if matches!(a.func, ActFunc::HardTanh) {
                    let _ = writeln!(
                        c,
                        "typedef {} n_{k}_t_t; // holds [-1, 1] and x there",
                        ty(&tf)
                    );
                }
                // the element-wise logic before the cast, and the value it casts
                let (pre, val, src) = match &a.func {
                    ActFunc::Relu => (
                        format!("{in_t} v = x[e];\n        if (v < 0) v = 0;\n        "),
                        "v",
                        fx,
                    ),
                    ActFunc::Linear => (String::new(), "x[e]", fx),
                    _ => (
                        format!(
                            "n_{k}_t_t t;\n        if (x[e] < -1) t = -1;\n        else if (x[e] > 1) t = 1;\n        else t = x[e];\n        "
                        ),
                        "t",
                        &tf,
                    ),
                };
                match &a.elems {
                    None => format!("{pre}y[e] = {};", cast_expr(val, src, &a.out, &out_t)),
                    // per-element formats: each element cast to its own type, then held in the
                    // layer's (exact); a 0-bit element is 0
                    Some(es) => {
                        let mut b = String::new();
                        for (e, ef) in es.iter().enumerate() {
                            let one = if ef.bits == 0 {
                                format!("y[e] = {out_t}(0);")
                            } else {
                                let t = ty(ef);
                                format!("{pre}y[e] = {out_t}({});", cast_expr(val, src, ef, &t))
                            };
                            let sep = if e > 0 { "\n    " } else { "" };
                            let _ =
                                write!(b, "{sep}{{ {} }}", one.replace("[e]", &format!("[{e}]")));
                        }
                        b
                    }
                }
            }
        };
        let _ = writeln!(
            c,
            "\nstatic void {f}(const {in_t} x[{n}], {out_t} y[{n}]) {{\n#pragma HLS INLINE off\n#pragma HLS PIPELINE II={ii}"
        );
        if let Some((entries, imp)) = rom {
            let data = match &a.func {
                ActFunc::Table(t) => t.out_entries.clone(),
                _ => self.rom_data.take().unwrap_or_default(),
            };
            debug_assert_eq!(data.len(), entries);
            c.push_str(&indent(&code_array(&format!("n_{k}_table"), &a.out, &data)));
            let _ = writeln!(
                c,
                "#pragma HLS BIND_STORAGE variable=n_{k}_table type=rom_2p impl={imp}"
            );
        }
        if a.elems.is_some() {
            // one statement per element (each its own format)
            let _ = writeln!(c, "    {body}\n}}\n");
        } else {
            let _ = writeln!(
                c,
                "    for (int e = 0; e < {n}; e++) {{\n#pragma HLS UNROLL\n        {body}\n    }}\n}}\n"
            );
        }
        self.dirs.push(LayerDirective {
            index: k,
            name: l.name.clone(),
            function: f,
            ii,
            products: 0,
            mul_limit: None,
            mul_impl: None,
            rom_impl: rom.map(|r| r.1),
            rom_entries: rom.map(|r| r.0),
        });
    }
}

fn indent(s: &str) -> String {
    s.lines()
        .map(|l| {
            if l.is_empty() || l.starts_with('#') {
                format!("{l}\n")
            } else {
                format!("    {l}\n")
            }
        })
        .collect()
}

/// The project's files, in memory.
pub struct HlsProject {
    pub files: Vec<(String, String)>,
    pub directives: Directives,
}

/// Generates the HLS project of a scheduled design.
pub fn emit(
    net: &Network,
    dp: &Datapath,
    plan: &Plan,
    part: &'static str,
    clock_mhz: f64,
    banner: &str,
) -> HlsProject {
    let name = &net.name;
    let upper = name.to_ascii_uppercase();
    let in_fmt = net.input.fmt;
    let out_fmt = net.output_fmt();
    let (n_in, n_out) = (net.input.size, net.output_size());
    let mut g = Gen {
        net,
        dp,
        plan,
        cpp: String::new(),
        dirs: vec![],
        rom_data: None,
    };
    for (k, l) in net.layers.iter().enumerate() {
        // the output type of every layer first: a layer function names its successor's input type
        let _ = writeln!(
            g.cpp,
            "typedef {} n_{k}_out_t; // layer {k} ({}) output",
            if k + 1 == net.layers.len() {
                format!("{name}_out_t")
            } else {
                ty(&l.out_fmt)
            },
            l.name
        );
    }
    g.cpp.push('\n');
    for (k, l) in net.layers.iter().enumerate() {
        match &l.kind {
            LayerKind::Dense(d) => g.dense(k, l, d),
            LayerKind::Act(_) => g.act(k, l),
            LayerKind::ArgMax => g.argmax(k, l),
            LayerKind::Softmax(sm) => g.softmax(k, l, sm),
        }
    }
    let period = 1000.0 / clock_mhz;
    let ii = dp.ii.max(1);
    // the top function
    let mut top = String::new();
    let _ = writeln!(
        top,
        "void {name}(const {name}_in_t x[{upper}_N_IN], {name}_out_t y[{upper}_N_OUT]) {{\n#pragma HLS INTERFACE ap_ctrl_hs port=return\n#pragma HLS ARRAY_PARTITION variable=x complete\n#pragma HLS ARRAY_PARTITION variable=y complete\n#pragma HLS PIPELINE II={ii}"
    );
    let nl = net.layers.len();
    if nl == 0 {
        let _ = writeln!(
            top,
            "    for (int e = 0; e < {upper}_N_IN; e++) {{\n#pragma HLS UNROLL\n        y[e] = x[e];\n    }}"
        );
    }
    for (k, l) in net.layers.iter().enumerate() {
        let src = if k == 0 {
            "x".to_string()
        } else {
            format!("v{}", k - 1)
        };
        let dst = if k + 1 == nl {
            "y".to_string()
        } else {
            let _ = writeln!(
                top,
                "    n_{k}_out_t v{k}[{}];\n#pragma HLS ARRAY_PARTITION variable=v{k} complete",
                l.n_out
            );
            format!("v{k}")
        };
        let _ = writeln!(top, "    n_{k}_{}({src}, {dst});", l.name);
    }
    top.push_str("}\n");

    let fabric_products = g
        .dirs
        .iter()
        .filter(|d| d.mul_impl == Some("fabric"))
        .map(|d| d.products)
        .sum();
    let dsp_multipliers = g.dirs.iter().filter_map(|d| d.mul_limit).sum();
    let directives = Directives {
        top: name.clone(),
        part,
        clock_mhz,
        period_ns: (period * 1000.0).round() / 1000.0,
        ii,
        dsp_multipliers,
        fabric_products,
        layers: g.dirs.clone(),
    };

    let header = format!(
        "// {banner}\n// HLS top function of {name}: x in, y out, as the model's formats give them.\n#ifndef {upper}_H\n#define {upper}_H\n\n#include <ap_fixed.h>\n#include <ap_int.h>\n\n#define {upper}_N_IN {n_in}\n#define {upper}_N_OUT {n_out}\n/* the initiation interval the schedule asks for (cycles per vector) */\n#define {upper}_II {ii}\n\ntypedef {} {name}_in_t;\ntypedef {} {name}_out_t;\n\nvoid {name}(const {name}_in_t x[{upper}_N_IN], {name}_out_t y[{upper}_N_OUT]);\n\n#endif\n",
        ty(&in_fmt.plain()),
        ty(&out_fmt)
    );
    let cpp = format!(
        "// {banner}\n// The network {name} in Vitis HLS C++: the spec's arithmetic (ap_fixed casts, integer table indices)\n// and the pragmas of the schedule mlp2rtl chose (see report.txt).\n#include \"{name}.h\"\n\n// a value from its raw code (tables, and constants a double cannot hold exactly)\ntemplate <class T>\nstatic T n_from_raw(long long code) {{\n    T v;\n    v.range(T::width - 1, 0) = ap_int<64>(code).range(T::width - 1, 0);\n    return v;\n}}\n\n{}{top}",
        g.cpp
    );
    let tb = testbench(name, &upper, &in_fmt, &out_fmt, banner);

    // vectors and the reference's outputs for csim/cosim
    let set =
        VectorSet::new(n_in, in_fmt, TB_VECTORS, 1, vec![]).with_elems(net.input.elems.as_deref());
    let total = set.len();
    let pick: Vec<usize> = if total <= TB_VECTORS {
        (0..total).collect()
    } else {
        (0..TB_VECTORS)
            .map(|i| (i as u128 * total as u128 / TB_VECTORS as u128) as usize)
            .collect()
    };
    let r = Reference::new(net);
    let (mut xin, mut yexp) = (String::new(), String::new());
    for &k in &pick {
        let x = set.get(k);
        let y = r.eval(&x);
        xin.push_str(&join(&x));
        yexp.push_str(&join(&y));
    }
    let tcl = hls_tcl(name, part, period, banner);
    let files = vec![
        (format!("{name}.h"), header),
        (format!("{name}.cpp"), cpp),
        (format!("{name}_tb.cpp"), tb),
        ("tb_input.csv".into(), xin),
        ("tb_expected.csv".into(), yexp),
        ("hls.tcl".into(), tcl),
    ];
    HlsProject { files, directives }
}

fn join(v: &[i128]) -> String {
    let s: Vec<String> = v.iter().map(|x| x.to_string()).collect();
    s.join(",") + "\n"
}

fn testbench(name: &str, upper: &str, inf: &Format, outf: &Format, banner: &str) -> String {
    let (iw, ow) = (inf.bits, outf.bits);
    let (imin, imax) = (inf.min_raw(), inf.max_raw());
    let set_raw = if inf.signed {
        format!("ap_int<{iw}> c = (long long)code;")
    } else {
        format!("ap_uint<{iw}> c = (unsigned long long)code;")
    };
    let get_raw = if outf.signed {
        format!(
            "ap_int<{ow}> c = v.range({ow} - 1, 0);\n    std::snprintf(buf, sizeof buf, \"%lld\", (long long)c.to_int64());"
        )
    } else {
        format!(
            "ap_uint<{ow}> c = v.range({ow} - 1, 0);\n    std::snprintf(buf, sizeof buf, \"%llu\", (unsigned long long)c.to_uint64());"
        )
    };
    format!(
        r#"// {banner}
// C testbench of {name} (csim and cosim): reads input vectors as raw integer codes, one vector a line
// (the CSV of `mlp2rtl sim --raw`), writes the outputs the same way and compares them with the
// expected outputs when given.
//   {name}_tb [INPUT.csv [EXPECTED.csv [OUTPUT.csv]]]   (defaults tb_input.csv tb_expected.csv tb_output.csv;
//                                                     EXPECTED "-" compares nothing)
// Exit status 0 when every output equals the expected one, 1 on a mismatch, 2 on bad input.
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>
#include "{name}.h"

// splits one CSV line into raw codes (spaces around values, CRLF and blank lines accepted)
static bool n_parse_line(const std::string &line, std::vector<__int128> &out, std::string &err) {{
    out.clear();
    std::string s = line;
    if (!s.empty() && s[s.size() - 1] == '\r') s.erase(s.size() - 1);
    size_t a = 0;
    bool blank = s.find_first_not_of(" \t") == std::string::npos;
    if (blank) return true;
    while (true) {{
        size_t b = s.find(',', a);
        std::string f = s.substr(a, b == std::string::npos ? std::string::npos : b - a);
        size_t i = f.find_first_not_of(" \t"), j = f.find_last_not_of(" \t");
        if (i == std::string::npos) {{ err = "an empty field"; return false; }}
        f = f.substr(i, j - i + 1);
        const char *p = f.c_str();
        bool neg = *p == '-';
        if (*p == '-' || *p == '+') p++;
        if (!*p) {{ err = "`" + f + "` is not an integer code"; return false; }}
        unsigned __int128 m = 0;
        for (; *p; p++) {{
            if (*p < '0' || *p > '9') {{ err = "`" + f + "` is not an integer code"; return false; }}
            m = m * 10 + (unsigned)(*p - '0');
            if (m > ((unsigned __int128)1 << 100)) {{ err = "`" + f + "` is out of range"; return false; }}
        }}
        out.push_back(neg ? -(__int128)m : (__int128)m);
        if (b == std::string::npos) break;
        a = b + 1;
    }}
    return true;
}}

static bool n_read(const char *path, int width, std::vector<std::vector<__int128> > &rows) {{
    std::ifstream in(path);
    if (!in) {{ std::fprintf(stderr, "error: cannot read %s\n", path); return false; }}
    std::string line, err;
    std::vector<__int128> v;
    int no = 0;
    while (std::getline(in, line)) {{
        no++;
        if (!n_parse_line(line, v, err)) {{
            std::fprintf(stderr, "error: %s:%d: %s\n", path, no, err.c_str());
            return false;
        }}
        if (v.empty()) continue;
        if ((int)v.size() != width) {{
            std::fprintf(stderr, "error: %s:%d: %d values, expected %d\n", path, no, (int)v.size(), width);
            return false;
        }}
        rows.push_back(v);
    }}
    return true;
}}

static void n_set({name}_in_t &v, __int128 code) {{
    {set_raw}
    v.range({iw} - 1, 0) = c.range({iw} - 1, 0);
}}

static std::string n_get(const {name}_out_t &v) {{
    char buf[32];
    {get_raw}
    return buf;
}}

int main(int argc, char **argv) {{
    const char *in_path = argc > 1 ? argv[1] : "tb_input.csv";
    const char *exp_path = argc > 2 ? argv[2] : "tb_expected.csv";
    const char *out_path = argc > 3 ? argv[3] : "tb_output.csv";
    std::vector<std::vector<__int128> > xs, want;
    if (!n_read(in_path, {upper}_N_IN, xs)) return 2;
    bool compare = std::strcmp(exp_path, "-") != 0;
    if (compare && !n_read(exp_path, {upper}_N_OUT, want)) return 2;
    if (compare && want.size() != xs.size()) {{
        std::fprintf(stderr, "error: %s has %d vectors, %s has %d\n", in_path, (int)xs.size(), exp_path, (int)want.size());
        return 2;
    }}
    std::FILE *out = std::fopen(out_path, "w");
    if (!out) {{ std::fprintf(stderr, "error: cannot write %s\n", out_path); return 2; }}
    long mismatches = 0;
    for (size_t n = 0; n < xs.size(); n++) {{
        {name}_in_t x[{upper}_N_IN];
        {name}_out_t y[{upper}_N_OUT];
        for (int i = 0; i < {upper}_N_IN; i++) {{
            __int128 c = xs[n][i];
            if (c < (__int128){imin_l} || c > (__int128){imax_l}) {{
                std::fprintf(stderr, "error: %s: vector %d, value %d is outside the input format {inf}\n", in_path, (int)n + 1, i + 1);
                std::fclose(out);
                return 2;
            }}
            n_set(x[i], c);
        }}
        ::{name}(x, y);
        for (int o = 0; o < {upper}_N_OUT; o++) {{
            std::string s = n_get(y[o]);
            std::fprintf(out, "%s%s", o ? "," : "", s.c_str());
            if (compare) {{
                __int128 g = 0;
                std::vector<__int128> one;
                std::string err;
                n_parse_line(s, one, err);
                g = one[0];
                if (g != want[n][o]) {{
                    if (mismatches < 10)
                        std::fprintf(stderr, "mismatch: vector %d, output %d: got %s\n", (int)n + 1, o + 1, s.c_str());
                    mismatches++;
                }}
            }}
        }}
        std::fprintf(out, "\n");
    }}
    std::fclose(out);
    std::printf("{name} csim: %d vectors, %ld mismatches%s\n", (int)xs.size(), mismatches, compare ? "" : " (nothing compared)");
    return mismatches ? 1 : 0;
}}
"#,
        imin_l = int_lit(imin),
        imax_l = int_lit(imax),
    )
}

fn hls_tcl(name: &str, part: &str, period: f64, banner: &str) -> String {
    format!(
        r#"# {banner}
# Vitis HLS project of {name} for {part}, clock period {period:.3} ns:
#   vitis_hls -f hls.tcl
# runs C simulation (the testbench compares with tb_expected.csv), synthesis, C/RTL co-simulation
# and exports the IP (ip_catalog). Set the environment variable MLP2RTL_HLS_STEPS to a subset of
# "csim csynth cosim export" to run fewer steps.
set mlp2rtl_dir [file dirname [file normalize [info script]]]
set mlp2rtl_steps {{csim csynth cosim export}}
if {{[info exists ::env(MLP2RTL_HLS_STEPS)]}} {{ set mlp2rtl_steps $::env(MLP2RTL_HLS_STEPS) }}

open_project -reset {name}_prj
set_top {name}
add_files [file join $mlp2rtl_dir {name}.cpp] -cflags "-std=c++14"
add_files [file join $mlp2rtl_dir {name}.h]
add_files -tb [file join $mlp2rtl_dir {name}_tb.cpp] -cflags "-std=c++14"
add_files -tb [file join $mlp2rtl_dir tb_input.csv]
add_files -tb [file join $mlp2rtl_dir tb_expected.csv]
open_solution -reset solution1
set_part {{{part}}}
create_clock -period {period:.3} -name default
config_compile -pipeline_loops 0
config_export -format ip_catalog -rtl verilog

if {{[lsearch -exact $mlp2rtl_steps csim] >= 0}} {{ csim_design }}
if {{[lsearch -exact $mlp2rtl_steps csynth] >= 0}} {{ csynth_design }}
if {{[lsearch -exact $mlp2rtl_steps cosim] >= 0}} {{ cosim_design }}
if {{[lsearch -exact $mlp2rtl_steps export] >= 0}} {{ export_design -format ip_catalog }}
exit
"#
    )
}
