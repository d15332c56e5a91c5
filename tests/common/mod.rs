//! Shared test helpers: a seeded generator and random models of format v1.
#![allow(dead_code)]

pub struct Rng(pub u64);
impl Rng {
    pub fn next(&mut self) -> u64 {
        // splitmix64
        self.0 = self.0.wrapping_add(0x9e3779b97f4a7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58476d1ce4e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d049bb133111eb);
        z ^ (z >> 31)
    }
    pub fn below(&mut self, n: u64) -> u64 {
        self.next() % n.max(1)
    }
    pub fn range(&mut self, lo: i64, hi: i64) -> i64 {
        lo + self.below((hi - lo + 1) as u64) as i64
    }
    pub fn pick<'a, T>(&mut self, v: &'a [T]) -> &'a T {
        &v[self.below(v.len() as u64) as usize]
    }
}

/// The spec's rounding modes and overflow modes, as ap_fixed spells them.
pub const ROUND: &[&str] = &[
    "TRN",
    "TRN_ZERO",
    "RND",
    "RND_ZERO",
    "RND_INF",
    "RND_MIN_INF",
    "RND_CONV",
];
pub const OVF: &[&str] = &["WRAP", "SAT", "SAT_ZERO", "SAT_SYM"];

fn fmt(
    rng: &mut Rng,
    bits: (i64, i64),
    int: (i64, i64),
    modes: bool,
    unsigned_ok: bool,
) -> (String, i64, i64, bool) {
    let b = rng.range(bits.0, bits.1);
    let i = rng.range(int.0, int.1);
    let unsigned = unsigned_ok && rng.below(5) == 0;
    let name = if unsigned { "ap_ufixed" } else { "ap_fixed" };
    let s = if modes {
        let mut o = *rng.pick(OVF);
        if o == "SAT_SYM" && b < 2 {
            o = "SAT";
        }
        format!("{name}<{b},{i},AP_{},AP_{}>", rng.pick(ROUND), o)
    } else {
        format!("{name}<{b},{i}>")
    };
    (s, b, i, unsigned)
}

/// What `random_model_with` draws beyond the classic family of `random_model`.
#[derive(Clone, Copy, Debug)]
pub struct Gen {
    pub max_width: i64,
    pub max_in_bits: i64,
    /// Edge formats everywhere (inputs, weights, biases, results, activations): 1-bit
    /// formats (`ap_fixed<1,1>`, `ap_ufixed<1,0>`, 1-bit weights), no fractional bits
    /// (`ap_fixed<b,b>`), negative integer bits, more integer than total bits; unsigned
    /// (`ap_ufixed`) inputs, weights, biases and results more often.
    pub edges: bool,
    /// Unsigned activations: `quantize` and `relu` layers with an `ap_ufixed` quant, beside
    /// the classic activations.
    pub unsigned_acts: bool,
    /// At most this many dense layers (3 in both families; more for long DSP chains).
    pub max_dense: i64,
    /// Per-element formats (docs/model-format.md): the input's, the dense results' and the
    /// activations' formats are, one time in two, an array of formats drawn alike, with 0-bit
    /// (constant-zero) elements among them.
    pub per_element: bool,
    /// One time in two, an `argmax` layer at the end (a classifier head); without per-element
    /// formats one time in three of those with the maximum as a second output.
    pub argmax: bool,
    /// One time in two, a `softmax` after the last dense layer or activation (before any
    /// argmax): either implementation, drawn table sizes and formats, hls4ml's defaults for
    /// the fields left out.
    pub softmax: bool,
}

impl Gen {
    /// `random_model(seed, max_width, max_in_bits)`'s family.
    pub fn classic(max_width: i64, max_in_bits: i64) -> Gen {
        Gen {
            max_width,
            max_in_bits,
            edges: false,
            unsigned_acts: false,
            max_dense: 3,
            per_element: false,
            argmax: false,
            softmax: false,
        }
    }
    /// Everything this generator can draw.
    pub fn all(max_width: i64, max_in_bits: i64) -> Gen {
        Gen {
            max_width,
            max_in_bits,
            edges: true,
            unsigned_acts: true,
            max_dense: 3,
            per_element: false,
            argmax: false,
            softmax: false,
        }
    }
}

/// An edge-case format (see `Gen::edges`): bits in `bits`, integer bits anywhere from
/// below zero to above the width, unsigned one time in three when `unsigned_ok`.
fn edge_fmt(
    rng: &mut Rng,
    bits: (i64, i64),
    modes: bool,
    unsigned_ok: bool,
) -> (String, i64, i64, bool) {
    let unsigned = unsigned_ok && rng.below(3) == 0;
    let (b, i) = match rng.below(6) {
        // one bit: ap_fixed<1,1> (codes -1, 0), ap_ufixed<1,0> (0, 0.5), or elsewhere
        0 => (1, *rng.pick(&[1, 0, 2, -1])),
        // no fractional bits
        1 => {
            let b = rng.range(bits.0, bits.1);
            (b, b)
        }
        // negative integer bits: only small values
        2 => (rng.range(bits.0, bits.1), rng.range(-3, -1)),
        // more integer bits than bits: only coarse values
        3 => {
            let b = rng.range(bits.0, bits.1);
            (b, b + rng.range(1, 3))
        }
        _ => (rng.range(bits.0, bits.1), rng.range(0, 5)),
    };
    let name = if unsigned { "ap_ufixed" } else { "ap_fixed" };
    let s = if modes {
        let mut o = *rng.pick(OVF);
        if o == "SAT_SYM" && (b < 2 || unsigned) {
            o = "SAT";
        }
        format!("{name}<{b},{i},AP_{},AP_{}>", rng.pick(ROUND), o)
    } else {
        format!("{name}<{b},{i}>")
    };
    (s, b, i, unsigned)
}

/// The JSON of a format field: `draw`'s format, or (when `per_element`, one time in two) an
/// array of `n` formats drawn by `draw`, about one in five of them 0 bits (never all).
fn fmt_field(
    rng: &mut Rng,
    per_element: bool,
    n: i64,
    mut draw: impl FnMut(&mut Rng) -> String,
) -> String {
    if !per_element || rng.below(2) == 0 {
        return format!("\"{}\"", draw(rng));
    }
    let mut v: Vec<String> = (0..n)
        .map(|_| {
            if rng.below(5) == 0 {
                "\"Q0.0\"".to_string()
            } else {
                format!("\"{}\"", draw(rng))
            }
        })
        .collect();
    if v.iter().all(|f| f == "\"Q0.0\"") {
        v[0] = format!("\"{}\"", draw(rng));
    }
    format!("[{}]", v.join(","))
}

/// A random code of a `b`-bit format.
fn code(rng: &mut Rng, b: i64, unsigned: bool) -> i64 {
    if unsigned {
        rng.range(0, (1i64 << b) - 1)
    } else {
        rng.range(-(1i64 << (b - 1)), (1i64 << (b - 1)) - 1)
    }
}

/// A random model: shapes up to `max_width` wide, 1–3 dense layers (`Gen::max_dense`) with
/// relu/tanh/linear/hard_tanh/sigmoid between them, random formats and modes, sparsity 0–95%,
/// sometimes an explicit narrow accumulator that wraps. Weights are given as raw codes.
pub fn random_model(seed: u64, max_width: i64, max_in_bits: i64) -> String {
    random_model_with(seed, &Gen::classic(max_width, max_in_bits))
}

/// A random model of the family `g` (`Gen::classic` is `random_model`'s, draw for draw).
pub fn random_model_with(seed: u64, g: &Gen) -> String {
    let (max_width, max_in_bits) = (g.max_width, g.max_in_bits);
    let mut rng = Rng(seed);
    let n_in = rng.range(1, max_width);
    let in_q = fmt_field(&mut rng, g.per_element, n_in, |rng| {
        if g.edges {
            edge_fmt(rng, (1, max_in_bits), false, true).0
        } else {
            fmt(rng, (2, max_in_bits), (-1, 5), false, true).0
        }
    });
    let mut layers = Vec::new();
    let dense_count = rng.range(1, g.max_dense);
    let mut width = n_in;
    for k in 0..dense_count {
        let units = if k + 1 == dense_count {
            rng.range(1, 4.min(max_width))
        } else {
            rng.range(1, max_width)
        };
        let (wq, wb, _, wu) = if g.edges {
            edge_fmt(&mut rng, (1, 10), false, true)
        } else {
            fmt(&mut rng, (2, 10), (-2, 4), false, false)
        };
        let (bq, bb, _, bu) = if g.edges {
            edge_fmt(&mut rng, (1, 12), false, true)
        } else {
            fmt(&mut rng, (2, 12), (-2, 6), false, false)
        };
        let sparsity = rng.below(96);
        let mut kernel = Vec::new();
        for _ in 0..width {
            let row: Vec<String> = (0..units)
                .map(|_| {
                    if (rng.below(100)) < sparsity {
                        "0".to_string()
                    } else {
                        let lo = if wu { 0 } else { -(1i64 << (wb - 1)) };
                        let hi = if wu {
                            (1i64 << wb) - 1
                        } else {
                            (1i64 << (wb - 1)) - 1
                        };
                        rng.range(lo, hi).to_string()
                    }
                })
                .collect();
            kernel.push(format!("[{}]", row.join(",")));
        }
        let use_bias = rng.below(4) != 0;
        let bias: Vec<String> = (0..units)
            .map(|_| code(&mut rng, bb, bu).to_string())
            .collect();
        let acc = if rng.below(4) == 0 {
            let (a, _, _, _) = fmt(&mut rng, (4, 14), (1, 8), false, false);
            format!("\"{a}\"")
        } else {
            "\"auto\"".to_string()
        };
        let rq = fmt_field(&mut rng, g.per_element, units, |rng| {
            if g.edges && rng.below(2) == 0 {
                edge_fmt(rng, (1, 16), true, true).0
            } else {
                fmt(rng, (3, 16), (1, 8), true, false).0
            }
        });
        let mut l = format!(
            "{{\"type\":\"dense\",\"name\":\"d{k}\",\"units\":{units},\"weight_quant\":\"{wq}\",\"accum_quant\":{acc},\"result_quant\":{rq},\"kernel_raw\":[{}]",
            kernel.join(",")
        );
        if use_bias {
            l.push_str(&format!(
                ",\"bias_quant\":\"{bq}\",\"bias_raw\":[{}]",
                bias.join(",")
            ));
        }
        l.push('}');
        layers.push(l);
        width = units;
        if k + 1 < dense_count || rng.below(3) == 0 {
            let classic = [
                "relu",
                "tanh",
                "linear",
                "hard_tanh",
                "sigmoid",
                "tanh_exact",
            ];
            let act = if g.unsigned_acts && rng.below(2) == 0 {
                *rng.pick(&["quantize_u", "relu_u"])
            } else {
                *rng.pick(&classic)
            };
            let draw = |rng: &mut Rng| {
                if act.ends_with("_u") {
                    // an unsigned activation: ap_ufixed, edge shapes too when asked
                    let s = if g.edges && rng.below(2) == 0 {
                        edge_fmt(rng, (1, 12), true, false).0
                    } else {
                        fmt(rng, (1, 12), (0, 4), true, false).0
                    };
                    s.replacen("ap_fixed", "ap_ufixed", 1)
                } else if g.edges && rng.below(3) == 0 {
                    edge_fmt(rng, (1, 12), true, act == "relu" || act == "sigmoid").0
                } else {
                    fmt(
                        rng,
                        (3, 12),
                        (1, 4),
                        true,
                        act == "relu" || act == "sigmoid",
                    )
                    .0
                }
            };
            // (an exact tanh takes one format: per-element ones need a table)
            let q = fmt_field(&mut rng, g.per_element && act != "tanh_exact", width, draw);
            let l = match act {
                "tanh" => format!(
                    "{{\"type\":\"tanh\",\"name\":\"a{k}\",\"quant\":{q},\"table\":{{\"size\":{},\"range\":{}}}}}",
                    1 << rng.range(3, 8),
                    *rng.pick(&["2.0", "4.0", "1.0"])
                ),
                "tanh_exact" => {
                    format!("{{\"type\":\"tanh\",\"name\":\"a{k}\",\"quant\":{q}}}")
                }
                "relu" if rng.below(2) == 0 => format!("{{\"type\":\"relu\",\"name\":\"a{k}\"}}"),
                "quantize_u" => {
                    format!("{{\"type\":\"quantize\",\"name\":\"a{k}\",\"quant\":{q}}}")
                }
                "relu_u" => format!("{{\"type\":\"relu\",\"name\":\"a{k}\",\"quant\":{q}}}"),
                _ => format!("{{\"type\":\"{act}\",\"name\":\"a{k}\",\"quant\":{q}}}"),
            };
            layers.push(l);
        }
    }
    if g.softmax && rng.below(2) == 0 {
        if g.per_element {
            // a softmax reads one format
            let (q, ..) = fmt(&mut rng, (3, 16), (1, 8), true, false);
            layers.push(format!(
                "{{\"type\":\"quantize\",\"name\":\"smq\",\"quant\":\"{q}\"}}"
            ));
        }
        layers.push(random_softmax(&mut rng, g));
    }
    if g.argmax && rng.below(2) == 0 {
        // (one time in three with the maximum as a second output, where the input has one format)
        if !g.per_element && rng.below(3) == 0 {
            layers.push("{\"type\":\"argmax\",\"name\":\"cls\",\"with_max\":true}".to_string());
        } else {
            layers.push("{\"type\":\"argmax\",\"name\":\"cls\"}".to_string());
        }
    }
    format!(
        "{{\"format\":\"mlp2rtl.model/1\",\"name\":\"rnd{seed}\",\"input\":{{\"size\":{n_in},\"quant\":{in_q}}},\"layers\":[{}]}}",
        layers.join(",")
    )
}

/// A softmax layer of random implementation, formats and table sizes (each field given one time
/// in two, hls4ml's default otherwise; the index formats given whenever a size is).
fn random_softmax(rng: &mut Rng, g: &Gen) -> String {
    let stable = rng.below(2) == 0;
    let (q, ..) = fmt(rng, (3, 18), (0, 7), true, true);
    let mut f = format!(
        "\"type\":\"softmax\",\"name\":\"prob\",\"quant\":\"{q}\",\"implementation\":\"{}\"",
        if stable { "stable" } else { "latency" }
    );
    for key in ["exp_table_quant", "inv_table_quant", "accum_quant"] {
        if rng.below(2) == 0 {
            let (t, ..) = fmt(rng, (4, 20), (1, 9), true, false);
            f.push_str(&format!(",\"{key}\":\"{t}\""));
        }
    }
    if rng.below(2) == 0 {
        let (v, vb, ..) = fmt(rng, (3, 20), (1, 9), true, true);
        let size = 1i64 << rng.range(1, vb.min(10));
        f.push_str(&format!(
            ",\"inv_inp_quant\":\"{v}\",\"inv_table_size\":{size}"
        ));
    }
    // a 1-bit signed input leaves no bits for the default distance format: edges give one
    if stable && (g.edges || rng.below(2) == 0) {
        let (d, db, ..) = fmt(rng, (2, 16), (0, 7), false, true);
        let size = 1i64 << rng.range(1, db.min(10));
        f.push_str(&format!(
            ",\"inp_norm_quant\":\"{d}\",\"exp_table_size\":{size}"
        ));
    }
    format!("{{{f}}}")
}

/// `n` input vectors of a model with per-element input formats (codes of the layer-wide
/// format that are values of each element's own): the verifier's edges, then random ones,
/// spread over its set; None when the input has one format.
pub fn elem_vectors(net: &mlp2rtl::model::Network, n: usize, seed: u64) -> Option<Vec<Vec<i128>>> {
    let es = net.input.elems.as_ref()?;
    let set =
        mlp2rtl::verif::stimulus::VectorSet::new(net.input.size, net.input.fmt, n, seed, vec![])
            .with_elems(Some(es));
    Some((0..n).map(|k| set.get(k * set.len() / n)).collect())
}

// ---------------------------------------------------------------------------------------------
// the Python venv of the hls4ml peer (tools/hls4ml_peer/setup.sh)

use std::io::Write;
use std::path::PathBuf;
use std::process::Command;
use std::sync::OnceLock;
use std::time::Instant;

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn in_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| !v.is_empty() && v != "false" && v != "0")
}

/// True when every `(tool, version flag)` runs. A missing one fails the test in CI and is a
/// skipping note elsewhere (`what`: the check that needs it).
pub fn tools_present(tools: &[(&str, &str)], what: &str) -> bool {
    for (tool, arg) in tools {
        let ok = std::process::Command::new(tool)
            .arg(arg)
            .output()
            .map(|o| o.status.success())
            .unwrap_or(false);
        if !ok {
            assert!(!in_ci(), "{tool} is not installed; CI needs it for {what}");
            eprintln!("note: {tool} not found, skipping {what} (install it with apt-get)");
            return false;
        }
    }
    true
}

/// `tools_present` for one tool, with the argument that makes it print its version and exit 0.
pub fn tool(name: &str) -> bool {
    let arg = match name {
        "iverilog" => "-V",
        "tclsh" => "/dev/null",
        _ => "--version",
    };
    tools_present(&[(name, arg)], "this check")
}

/// The `.v` files of a folder, sorted.
pub fn verilog_files(dir: &std::path::Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.path().display().to_string())
        .filter(|p| p.ends_with(".v"))
        .collect();
    v.sort();
    v
}

/// `verilator --lint-only -Wall` on `files` with top `top` must pass.
pub fn verilator_lint(files: &[String], top: &str) {
    let out = std::process::Command::new("verilator")
        .args(["--lint-only", "-Wall", "--top-module", top])
        .args(files)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "verilator -Wall on {top}:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Yosys `synth_xilinx -family xc7 -top TOP -flatten FLAGS` on `files` must pass with no latch
/// and the `extra` selections holding; returns Yosys' `stat` output.
pub fn yosys_synth(files: &[String], top: &str, flags: &str, extra: &str) -> String {
    let script = format!(
        "read_verilog {}; synth_xilinx -family xc7 -top {top} -flatten {flags}; select -assert-none t:$dlatch t:LDCE t:LDPE; {extra}stat",
        files.join(" ")
    );
    let out = std::process::Command::new("yosys")
        .args(["-q", "-p", &script])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "yosys on {top}:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).to_string()
}

/// Written to the real stderr (not captured by the test harness), so the figures show in logs.
pub fn report(text: &str) {
    let mut e = std::io::stderr().lock();
    let _ = e.write_all(text.as_bytes());
    let _ = e.flush();
}

/// The venv's python, made once per test process; None (after a message) when the peer cannot
/// run here and we are not in CI.
pub fn peer_python() -> Option<PathBuf> {
    static PY: OnceLock<Result<PathBuf, String>> = OnceLock::new();
    let r = PY.get_or_init(|| {
        let py = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
        match Command::new(&py).arg("--version").output() {
            Ok(o) if o.status.success() => {}
            _ => return Err(format!("{py} is not available")),
        }
        match Command::new("g++").arg("--version").output() {
            Ok(o) if o.status.success() => {}
            _ => return Err("g++ is not available (hls4ml's C simulation needs it)".into()),
        }
        let t = Instant::now();
        let o = Command::new("bash")
            .arg(root().join("tools/hls4ml_peer/setup.sh"))
            .output()
            .map_err(|e| format!("cannot run setup.sh: {e}"))?;
        if !o.status.success() {
            return Err(format!(
                "tools/hls4ml_peer/setup.sh failed ({}):\n{}",
                o.status,
                String::from_utf8_lossy(&o.stderr)
            ));
        }
        let out = String::from_utf8_lossy(&o.stdout);
        let path = out.lines().last().unwrap_or("").trim().to_string();
        report(&format!(
            "hls4ml peer: venv {path} ready in {:.1} s\n",
            t.elapsed().as_secs_f64()
        ));
        Ok(PathBuf::from(path))
    });
    match r {
        Ok(p) => Some(p.clone()),
        Err(e) if in_ci() => panic!("hls4ml peer cannot run under CI=true: {e}"),
        Err(e) => {
            report(&format!("hls4ml peer: SKIPPED ({e})\n"));
            None
        }
    }
}

/// The upstream float networks (bundled in models/upstream, or $UPSTREAM_NETS).
pub fn upstream_nets() -> PathBuf {
    std::env::var("UPSTREAM_NETS")
        .map(PathBuf::from)
        .unwrap_or_else(|_| root().join("models/upstream"))
}

/// The compile options of the command line's defaults on `target`, with `budget` (the
/// `--budget` spelling) when given.
pub fn compile_options(target: &str, budget: Option<&str>) -> mlp2rtl::CompileOptions {
    let dev = mlp2rtl::target::find(target).unwrap();
    let mut o = mlp2rtl::CompileOptions::new(dev);
    o.budget = mlp2rtl::passes::schedule::Budget::parse(budget, dev).unwrap();
    o
}

/// A model of the shape `tools/gen-model` writes: `widths` (inputs, then each dense layer's
/// units), Q16.6 inputs and results, `wbits`-bit weights in [-2, 2) (a share `zeros` of them
/// zero), a 1024-entry tanh table or a relu between dense layers, automatic accumulators: every
/// dense layer can join a DSP chain.
pub fn uniform_model(seed: u64, widths: &[usize], tanh: bool, zeros: f64, wbits: i64) -> String {
    let mut rng = Rng(seed);
    let mut layers = Vec::new();
    let half = 1i64 << (wbits - 1);
    for (k, w) in widths.windows(2).enumerate() {
        let (n_in, units) = (w[0], w[1]);
        let kernel: Vec<Vec<i64>> = (0..n_in)
            .map(|_| {
                (0..units)
                    .map(|_| {
                        if (rng.below(1000) as f64) < zeros * 1000.0 {
                            0
                        } else {
                            let c = rng.range(-half, half - 2);
                            if c >= 0 { c + 1 } else { c }
                        }
                    })
                    .collect()
            })
            .collect();
        let bias: Vec<i64> = (0..units).map(|_| rng.range(-half, half - 1)).collect();
        layers.push(serde_json::json!({
            "type": "dense", "name": format!("fc{}", k + 1), "units": units,
            "weight_quant": format!("Q{wbits}.1"), "bias_quant": format!("Q{wbits}.1"),
            "accum_quant": "auto", "result_quant": "Q16.6",
            "kernel_raw": kernel, "bias_raw": bias,
        }));
        if k + 2 < widths.len() {
            let q = "ap_fixed<16,6,AP_RND_CONV,AP_SAT>";
            layers.push(if tanh {
                serde_json::json!({"type": "tanh", "name": format!("fc{}_tanh", k + 1), "quant": q,
                    "table": {"size": 1024, "range": 8.0, "quant": "Q18.8"}})
            } else {
                serde_json::json!({"type": "relu", "name": format!("fc{}_relu", k + 1), "quant": q})
            });
        }
    }
    serde_json::json!({
        "format": "mlp2rtl.model/1",
        "name": format!("uni{seed}"),
        "input": {"size": widths[0], "quant": "Q16.6"},
        "layers": layers,
    })
    .to_string()
}
