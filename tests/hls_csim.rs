//! The HLS back end (`--backend hls`, docs/hls.md): the generated C++ compiled with g++ against
//! Xilinx's ap_types headers (fetched by tools/fetch-ap-types from PyPI, never committed) must
//! give exactly the outputs of `mlp2rtl sim` — on both paper models (10 000 vectors each), on
//! every model of models/small, on a
//! family of random models covering every rounding and overflow mode, every activation and narrow
//! wrapping accumulators, and, cast by cast, for random format pairs against `quant::cast`.
//! hls.tcl is sourced by tclsh with the HLS commands stubbed: every file it adds exists, the part
//! is the target's, the clock is the schedule's, every step is asked for.
//!
//! Needs g++ and (once) PyPI; without them the tests print SKIPPED and pass, except under CI=true.

mod common;

use common::{Rng, random_model};
use mlp2rtl::emit::hls::{cast_expr, ty};
use mlp2rtl::model::{ActFunc, LayerKind, LoadOptions, load_str};
use mlp2rtl::quant::{Format, Overflow, Rounding, cast};
use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;
use std::time::Instant;

const BIN: &str = env!("CARGO_BIN_EXE_mlp2rtl");

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn in_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| !v.is_empty() && v != "false" && v != "0")
}

fn report(text: &str) {
    let mut e = std::io::stderr().lock();
    let _ = e.write_all(text.as_bytes());
    let _ = e.flush();
}

struct Toolchain {
    ap: PathBuf,
    /// folder holding pch.h and its precompiled form (shared by every compile of this process)
    pch: PathBuf,
    _keep: tempfile::TempDir,
}

const CXXFLAGS: &[&str] = &["-std=c++14", "-O1", "-w"];

/// g++ and the ap_types headers, with a precompiled header of ap_fixed (compiles are ~2x faster).
fn toolchain() -> Option<&'static Toolchain> {
    static T: OnceLock<Result<Toolchain, String>> = OnceLock::new();
    let r = T.get_or_init(|| {
        match Command::new("g++").arg("--version").output() {
            Ok(o) if o.status.success() => {}
            _ => return Err("g++ is not available".into()),
        }
        let o = Command::new("bash")
            .arg(root().join("tools/fetch-ap-types"))
            .output()
            .map_err(|e| format!("cannot run tools/fetch-ap-types: {e}"))?;
        if !o.status.success() {
            return Err(format!(
                "tools/fetch-ap-types failed: {}",
                String::from_utf8_lossy(&o.stderr)
            ));
        }
        let ap = PathBuf::from(
            String::from_utf8_lossy(&o.stdout)
                .lines()
                .last()
                .unwrap_or("")
                .trim(),
        );
        if !ap.join("ap_fixed.h").exists() {
            return Err(format!("{}: no ap_fixed.h", ap.display()));
        }
        let keep = tempfile::tempdir().map_err(|e| e.to_string())?;
        let pch = keep.path().to_path_buf();
        std::fs::write(
            pch.join("pch.h"),
            "#include <ap_fixed.h>\n#include <ap_int.h>\n#include <cstdio>\n#include <cstdlib>\n#include <cstring>\n#include <fstream>\n#include <string>\n#include <vector>\n",
        )
        .map_err(|e| e.to_string())?;
        let t = Instant::now();
        let o = Command::new("g++")
            .args(CXXFLAGS)
            .arg(format!("-I{}", ap.display()))
            .args(["-x", "c++-header"])
            .arg(pch.join("pch.h"))
            .arg("-o")
            .arg(pch.join("pch.h.gch"))
            .output()
            .map_err(|e| e.to_string())?;
        if !o.status.success() {
            return Err(format!(
                "g++ cannot compile the ap_types headers: {}",
                String::from_utf8_lossy(&o.stderr)
            ));
        }
        report(&format!(
            "hls csim: ap_types at {}, precompiled header in {:.1} s\n",
            ap.display(),
            t.elapsed().as_secs_f64()
        ));
        Ok(Toolchain {
            ap,
            pch,
            _keep: keep,
        })
    });
    match r {
        Ok(t) => Some(t),
        Err(e) if in_ci() => panic!("the HLS C simulation cannot run under CI=true: {e}"),
        Err(e) => {
            report(&format!("hls csim: SKIPPED ({e})\n"));
            None
        }
    }
}

/// Compiles C++ sources into `exe`; panics with g++'s message on failure.
fn gxx(t: &Toolchain, sources: &[PathBuf], exe: &Path) -> f64 {
    gxx_with(t, sources, exe, true)
}

fn gxx_with(t: &Toolchain, sources: &[PathBuf], exe: &Path, pch: bool) -> f64 {
    let start = Instant::now();
    let mut c = Command::new("g++");
    if pch {
        c.args(CXXFLAGS).arg("-include").arg(t.pch.join("pch.h"));
    } else {
        // the cast probe: hundreds of template instantiations, no optimisation needed
        c.args(["-std=c++14", "-O0", "-w"]);
    }
    let o = c
        .arg(format!("-I{}", t.ap.display()))
        .args(sources)
        .arg("-o")
        .arg(exe)
        .output()
        .expect("run g++");
    assert!(
        o.status.success(),
        "g++ failed on {sources:?}:\n{}",
        String::from_utf8_lossy(&o.stderr)
            .lines()
            .take(40)
            .collect::<Vec<_>>()
            .join("\n")
    );
    start.elapsed().as_secs_f64()
}

fn run(args: &[&str], cwd: &Path) -> std::process::Output {
    Command::new(BIN)
        .args(args)
        .current_dir(cwd)
        .output()
        .expect("run mlp2rtl")
}

/// Writes the HLS project of `model` into `dir` (compile options `extra`).
fn hls_project(model: &Path, dir: &Path, extra: &[&str]) -> std::process::Output {
    let mut a = vec![
        model.to_str().unwrap(),
        "--target",
        "zynq7020",
        "--backend",
        "hls",
        "-o",
        dir.to_str().unwrap(),
    ];
    a.extend_from_slice(extra);
    run(&a, dir.parent().unwrap())
}

/// `mlp2rtl sim --raw` of the vectors in `x`.
fn reference(model: &Path, x: &Path) -> String {
    let o = run(
        &[
            "sim",
            model.to_str().unwrap(),
            "--input",
            x.to_str().unwrap(),
            "--raw",
        ],
        Path::new("."),
    );
    assert!(
        o.status.success(),
        "sim failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).unwrap()
}

/// Raw input vectors: the edges of the format, then `n` random ones (half uniform over all
/// codes, half with values in [-1, 1]).
fn vectors(n_in: usize, f: &Format, n: usize, seed: u64) -> String {
    let (mn, mx) = (f.min_raw(), f.max_raw());
    let mut rows: Vec<Vec<i128>> = vec![vec![mn; n_in], vec![mx; n_in], vec![0; n_in]];
    rows.push(
        (0..n_in)
            .map(|i| if i % 2 == 0 { mn } else { mx })
            .collect(),
    );
    let mut r = Rng(seed);
    let one = if f.frac() >= 0 && f.frac() < 100 {
        1i128 << f.frac()
    } else {
        1
    };
    while rows.len() < n {
        let typical = rows.len().is_multiple_of(2);
        rows.push(
            (0..n_in)
                .map(|_| {
                    let (lo, hi) = if typical {
                        ((-one).max(mn), one.min(mx))
                    } else {
                        (mn, mx)
                    };
                    let span = (hi - lo + 1) as u128;
                    let v = ((r.next() as u128) << 64 | r.next() as u128) % span;
                    lo + v as i128
                })
                .collect(),
        );
    }
    rows.iter()
        .map(|v| {
            v.iter()
                .map(|c| c.to_string())
                .collect::<Vec<_>>()
                .join(",")
                + "\n"
        })
        .collect()
}

/// Generates, compiles and runs one model's HLS project on `n` vectors; returns the vector
/// count and a line for the log.
fn check_model(t: &Toolchain, model: &Path, n: usize, seed: u64, extra: &[&str]) -> String {
    let net = mlp2rtl::model::load_file(model, &LoadOptions::default()).expect("model loads");
    let work = tempfile::tempdir().unwrap();
    let dir = work.path().join("prj");
    let o = hls_project(model, &dir, extra);
    assert!(
        o.status.success(),
        "{}: --backend hls failed: {}",
        model.display(),
        String::from_utf8_lossy(&o.stderr)
    );
    let name = &net.name;
    let exe = work.path().join("tb");
    let secs = gxx(
        t,
        &[
            dir.join(format!("{name}.cpp")),
            dir.join(format!("{name}_tb.cpp")),
        ],
        &exe,
    );
    // the project's own vectors: the testbench compares with the expected outputs written beside
    let o = Command::new(&exe).current_dir(&dir).output().unwrap();
    assert!(
        o.status.success(),
        "{}: the testbench fails on the project's own vectors:\n{}{}",
        model.display(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    // and on fresh vectors against `mlp2rtl sim --raw`
    let x = work.path().join("x.csv");
    // (per-element formats: values of each element's own format)
    let text = match common::elem_vectors(&net, n, seed) {
        None => vectors(net.input.size, &net.input.fmt, n, seed),
        Some(v) => v
            .iter()
            .map(|x| {
                x.iter()
                    .map(|c| c.to_string())
                    .collect::<Vec<_>>()
                    .join(",")
                    + "\n"
            })
            .collect(),
    };
    std::fs::write(&x, text).unwrap();
    let want = reference(model, &x);
    let expf = work.path().join("want.csv");
    std::fs::write(&expf, &want).unwrap();
    let outf = work.path().join("got.csv");
    let start = Instant::now();
    let o = Command::new(&exe)
        .args([&x, &expf, &outf])
        .current_dir(&dir)
        .output()
        .unwrap();
    let got = std::fs::read_to_string(&outf).unwrap_or_default();
    let rows = want.lines().count();
    if got != want {
        let first = got
            .lines()
            .zip(want.lines())
            .enumerate()
            .find(|(_, (g, w))| g != w)
            .map(|(k, (g, w))| format!("vector {}: C++ {g}, sim {w}", k + 1))
            .unwrap_or_else(|| "different line counts".into());
        panic!(
            "{}: the HLS C simulation differs from mlp2rtl sim ({first}); testbench said:\n{}{}",
            model.display(),
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        );
    }
    assert!(
        o.status.success(),
        "testbench exit status {} with equal outputs",
        o.status
    );
    let summary = String::from_utf8_lossy(&o.stdout);
    assert!(
        summary.contains(&format!("{rows} vectors, 0 mismatches")),
        "{summary}"
    );
    format!(
        "{name}: {rows} vectors, 0 mismatches (g++ {secs:.1} s, run {:.2} s)",
        start.elapsed().as_secs_f64()
    )
}

#[test]
fn cartpole_csim_equals_sim() {
    let Some(t) = toolchain() else { return };
    let line = check_model(t, &root().join("models/cartpole.json"), 10_000, 7, &[]);
    report(&format!("hls csim: {line}\n"));
}

#[test]
fn f1tenth_csim_equals_sim() {
    let Some(t) = toolchain() else { return };
    let line = check_model(t, &root().join("models/f1tenth.json"), 10_000, 8, &[]);
    report(&format!("hls csim: {line}\n"));
}

#[test]
fn small_models_csim_equal_sim() {
    let Some(t) = toolchain() else { return };
    let mut names: Vec<PathBuf> = std::fs::read_dir(root().join("models/small"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    names.sort();
    assert!(names.len() >= 5);
    for (k, m) in names.iter().enumerate() {
        let line = check_model(t, m, 3000, 20 + k as u64, &[]);
        report(&format!("hls csim: {line}\n"));
    }
}

/// What a family of random models exercises.
#[derive(Default)]
struct Coverage {
    rounding: BTreeSet<&'static str>,
    overflow: BTreeSet<&'static str>,
    acts: BTreeSet<&'static str>,
    narrow: usize,
    auto: usize,
    unsigned: usize,
}

impl Coverage {
    fn add(&mut self, text: &str) {
        let net = load_str(text, "random", &LoadOptions::default()).unwrap();
        if !net.input.fmt.signed {
            self.unsigned += 1;
        }
        let mut fm = |f: &Format| {
            self.rounding.insert(f.rounding.name());
            self.overflow.insert(f.overflow.name());
            if !f.signed {
                self.unsigned += 1;
            }
        };
        for l in &net.layers {
            match &l.kind {
                LayerKind::Dense(d) => {
                    fm(&d.result);
                    if d.acc_auto {
                        self.auto += 1
                    } else {
                        self.narrow += 1
                    }
                }
                LayerKind::ArgMax => {
                    self.acts.insert("argmax");
                }
                LayerKind::Softmax(_) => {
                    fm(&l.out_fmt);
                    self.acts.insert("softmax");
                }
                LayerKind::Act(a) => {
                    fm(&a.out);
                    self.acts.insert(match &a.func {
                        ActFunc::Table(_) => "table",
                        ActFunc::Exact(_) => "exact",
                        ActFunc::Relu => "relu",
                        ActFunc::HardTanh => "hard_tanh",
                        ActFunc::Linear => "linear",
                    });
                }
            }
        }
    }
    fn complete(&self) -> bool {
        self.rounding.len() == Rounding::ALL.len()
            && self.overflow.len() == Overflow::ALL.len()
            && self.acts.len() == 5
            && self.narrow >= 2
            && self.auto >= 2
            && self.unsigned >= 1
    }
}

#[test]
fn random_models_csim_equal_sim() {
    let Some(t) = toolchain() else { return };
    let work = tempfile::tempdir().unwrap();
    let mut cov = Coverage::default();
    let mut done = 0;
    let mut lines = Vec::new();
    let start = Instant::now();
    // seeds in order until the family covers every mode and activation (and at least 8 models);
    // every fourth model is compiled with a small DSP budget so DSP-bound layers appear too
    // MLP2RTL_HLS_RANDOM_MODELS=N runs at least N models (tools/test-heavy)
    let least: usize = std::env::var("MLP2RTL_HLS_RANDOM_MODELS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(8);
    for seed in 900u64..900 + 60.max(least as u64 * 2) {
        if done >= least && cov.complete() {
            break;
        }
        let text = random_model(seed, 8, 12);
        let model = work.path().join(format!("rnd{seed}.json"));
        std::fs::write(&model, &text).unwrap();
        let extra: &[&str] = if seed % 4 == 0 {
            &["--budget", "lut=2%,dsp=4"]
        } else {
            &[]
        };
        // a model the hardware compiler refuses (e.g. a budget that cannot fit) is not HLS's test
        if !hls_estimates(&model, extra, work.path()) {
            continue;
        }
        lines.push(check_model(t, &model, 2000, seed, extra));
        cov.add(&text);
        done += 1;
    }
    report(&format!(
        "hls csim: {done} random models in {:.1} s:\n  {}\n  rounding {:?}, overflow {:?}, activations {:?}, {} narrow / {} exact accumulators, {} unsigned formats\n",
        start.elapsed().as_secs_f64(),
        lines.join("\n  "),
        cov.rounding,
        cov.overflow,
        cov.acts,
        cov.narrow,
        cov.auto,
        cov.unsigned
    ));
    assert!(
        cov.complete(),
        "the random family does not cover every mode and activation"
    );
}

/// Whether `mlp2rtl estimate --backend hls` (with `extra` options) accepts the model.
fn hls_estimates(model: &Path, extra: &[&str], cwd: &Path) -> bool {
    let mut a = vec![
        "estimate",
        model.to_str().unwrap(),
        "--target",
        "zynq7020",
        "--backend",
        "hls",
    ];
    a.extend_from_slice(extra);
    run(&a, cwd).status.success()
}

/// Random models with per-element formats (mixed widths, signedness and modes, 0-bit
/// elements), some ending in an argmax: the HLS C simulation equals `mlp2rtl sim` on values of
/// each element's format.
/// `MLP2RTL_HLS_ELEM_MODELS=N` runs N models (default 4).
#[test]
fn per_element_models_csim_equal_sim() {
    let Some(t) = toolchain() else { return };
    let work = tempfile::tempdir().unwrap();
    let want: usize = std::env::var("MLP2RTL_HLS_ELEM_MODELS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(4);
    let g = common::Gen {
        per_element: true,
        argmax: true,
        softmax: true,
        ..common::Gen::all(8, 8)
    };
    let (mut done, mut lines, mut elems, mut heads) = (0, Vec::new(), 0, 0);
    for seed in 1u64..200 {
        if done >= want {
            break;
        }
        let text = common::random_model_with(seed, &g);
        let Ok(net) = load_str(&text, "random", &LoadOptions::default()) else {
            continue;
        };
        if !net.has_elem_formats() {
            continue;
        }
        elems += net.layers.iter().filter(|l| l.out_elems.is_some()).count()
            + usize::from(net.input.elems.is_some());
        heads += net
            .layers
            .iter()
            .filter(|l| matches!(l.kind, LayerKind::ArgMax))
            .count();
        let model = work.path().join(format!("rnd{seed}.json"));
        std::fs::write(&model, &text).unwrap();
        if !hls_estimates(&model, &[], work.path()) {
            continue;
        }
        lines.push(check_model(t, &model, 1000, seed, &[]));
        done += 1;
    }
    report(&format!(
        "hls csim: {done} random per-element models ({elems} per-element vectors, {heads} argmax heads):\n  {}\n",
        lines.join("\n  ")
    ));
    assert_eq!(done, want, "too few per-element models compiled");
    assert!(heads >= 1, "no argmax head among the models");
}

/// Random models ending in a softmax (both implementations, drawn tables and formats): the
/// generated HLS C++ under csim equals `mlp2rtl sim`.
#[test]
fn softmax_models_csim_equal_sim() {
    let Some(t) = toolchain() else { return };
    let work = tempfile::tempdir().unwrap();
    let g = common::Gen {
        softmax: true,
        argmax: true,
        ..common::Gen::classic(10, 10)
    };
    let (mut lines, mut stable, mut latency, mut with_max) = (Vec::new(), 0, 0, 0);
    for seed in 1u64..400 {
        if stable >= 2 && latency >= 2 && with_max >= 1 {
            break;
        }
        let text = common::random_model_with(seed, &g);
        if !text.contains("\"softmax\"") {
            continue;
        }
        let net = load_str(&text, "random", &LoadOptions::default()).unwrap();
        let st = net
            .layers
            .iter()
            .any(|l| matches!(&l.kind, LayerKind::Softmax(sm) if sm.stable));
        // an argmax with the maximum as a second output
        let wm = net
            .layers
            .iter()
            .any(|l| matches!(l.kind, LayerKind::ArgMax) && l.n_out == 2);
        if !(wm && with_max == 0) && ((st && stable >= 2) || (!st && latency >= 2)) {
            continue;
        }
        with_max += usize::from(wm);
        let model = work.path().join(format!("rnd{seed}.json"));
        std::fs::write(&model, &text).unwrap();
        // every other model without DSPs: the softmax's products in logic
        let extra: &[&str] = if lines.len() % 2 == 1 {
            &["--budget", "dsp=0"]
        } else {
            &[]
        };
        if !hls_estimates(&model, extra, work.path()) {
            continue;
        }
        lines.push(check_model(t, &model, 1000, seed, extra));
        if st { stable += 1 } else { latency += 1 }
    }
    report(&format!(
        "hls csim: {} random softmax models ({stable} stable, {latency} latency, {with_max} then an argmax with the maximum):\n  {}\n",
        lines.len(),
        lines.join("\n  ")
    ));
    assert!(
        stable >= 2 && latency >= 2,
        "{stable} stable, {latency} latency"
    );
}

fn rand_format(r: &mut Rng, bits: (i64, i64), modes: bool) -> Format {
    let b = r.range(bits.0, bits.1) as u32;
    let i = r.range(-10, 24) as i32;
    let signed = r.below(4) != 0;
    let mut f = Format {
        bits: b,
        int: i,
        signed,
        rounding: Rounding::Trn,
        overflow: Overflow::Wrap,
    };
    if modes {
        f.rounding = *r.pick(&Rounding::ALL);
        f.overflow = *r.pick(&Overflow::ALL);
        if f.overflow == Overflow::SatSym && f.signed && f.bits < 2 {
            f.overflow = Overflow::Sat;
        }
    }
    f
}

/// Every cast the generated C++ writes (`cast_expr`), for random (source, destination) pairs and
/// every source code (or edges, ties and random codes of wide sources), against `quant::cast`.
#[test]
fn casts_equal_quant_cast() {
    let Some(t) = toolchain() else { return };
    let mut r = Rng(4242);
    let mut cpp = String::from(
        "#include <ap_fixed.h>\n#include <ap_int.h>\n#include <cstdio>\n#include <string>\n\n",
    );
    let mut expect = String::new();
    let mut labels: Vec<String> = Vec::new();
    let mut calls = String::new();
    // MLP2RTL_HLS_CAST_PAIRS=N probes more pairs (tools/test-heavy)
    let pairs: usize = std::env::var("MLP2RTL_HLS_CAST_PAIRS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(96);
    let mut below = 0;
    for p in 0..pairs {
        let src = match p % 8 {
            // wide sources, as accumulators are
            0 => rand_format(&mut r, (30, 128), false),
            _ => rand_format(&mut r, (1, 16), false),
        };
        let mut dst = rand_format(&mut r, (1, 20), true);
        if p % 5 == 0 {
            // every source bit below the destination's LSB (by one place or more)
            let sh = src.bits as i32 + r.range(0, 3) as i32;
            dst.int = dst.bits as i32 - (src.frac() - sh);
        }
        if src.frac() - dst.frac() > src.bits as i32 {
            below += 1;
        }
        // codes
        let (mn, mx) = (src.min_raw(), src.max_raw());
        let mut codes: Vec<i128> = if src.bits <= 9 {
            (mn..=mx).collect()
        } else {
            let mut v = vec![mn, mn + 1, -1, 0, 1, mx - 1, mx];
            let sh = src.frac() - dst.frac();
            if sh > 0 && (sh as u32) < src.bits - 1 {
                // ties and their neighbours
                for k in [-3i128, -2, -1, 0, 1, 2, 5] {
                    let c = (k << sh) + (1i128 << (sh - 1));
                    v.extend([c - 1, c, c + 1]);
                }
            }
            for _ in 0..40 {
                let span = (mx - mn) as u128 + 1;
                let x = ((r.next() as u128) << 64 | r.next() as u128) % span;
                v.push(mn + x as i128);
            }
            v.retain(|c| *c >= mn && *c <= mx);
            v
        };
        codes.dedup();
        let st = ty(&src);
        let dt = ty(&dst);
        let (sk, dk) = (
            if src.signed { "ap_int" } else { "ap_uint" },
            if dst.signed { "ap_int" } else { "ap_uint" },
        );
        let _ = writeln!(
            cpp,
            "// {src} -> {dst}\nstatic void p{p}() {{\n    static const char *const codes[{}] = {{{}}};\n    for (unsigned i = 0; i < {}; i++) {{\n        {sk}<{}> c(codes[i], 10);\n        {st} v;\n        v.range({} - 1, 0) = c.range({} - 1, 0);\n        {dt} y = {};\n        {dk}<{}> o = y.range({} - 1, 0);\n        std::printf(\"%s\\n\", o.to_string(10).c_str());\n    }}\n}}",
            codes.len(),
            codes
                .iter()
                .map(|c| format!("\"{c}\""))
                .collect::<Vec<_>>()
                .join(","),
            codes.len(),
            src.bits,
            src.bits,
            src.bits,
            cast_expr("v", &src, &dst, &dt),
            dst.bits,
            dst.bits
        );
        let _ = writeln!(calls, "    p{p}();");
        for &c in &codes {
            let _ = writeln!(expect, "{}", cast(c, src.frac(), &dst));
            labels.push(format!(
                "code {c} of {src} to {dst} ({})",
                cast_expr("v", &src, &dst, &dt)
            ));
        }
    }
    let _ = write!(cpp, "\nint main() {{\n{calls}    return 0;\n}}\n");
    let work = tempfile::tempdir().unwrap();
    let f = work.path().join("casts.cpp");
    std::fs::write(&f, &cpp).unwrap();
    let exe = work.path().join("casts");
    let secs = gxx_with(t, std::slice::from_ref(&f), &exe, false);
    let o = Command::new(&exe).output().unwrap();
    assert!(
        o.status.success(),
        "the cast probe aborted: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let got = String::from_utf8(o.stdout).unwrap();
    let n = expect.lines().count();
    for (k, (g, w)) in got.lines().zip(expect.lines()).enumerate() {
        assert_eq!(g, w, "{}: ap_fixed gives {g}, quant::cast {w}", labels[k]);
    }
    assert_eq!(got.lines().count(), n);
    report(&format!(
        "hls csim: {pairs} cast pairs ({below} entirely below the LSB), {n} codes equal quant::cast (g++ {secs:.1} s)\n"
    ));
}

/// hls.tcl under tclsh with every HLS command stubbed.
#[test]
fn hls_tcl_sources_with_stubbed_commands() {
    let tclsh = match Command::new("tclsh").arg("/dev/null").output() {
        Ok(o) if o.status.success() => "tclsh",
        _ if in_ci() => panic!("tclsh is missing under CI=true"),
        _ => {
            report("hls tcl: SKIPPED (no tclsh)\n");
            return;
        }
    };
    let work = tempfile::tempdir().unwrap();
    for (model, target, part) in [
        ("models/cartpole.json", "zynq7020", "xc7z020clg400-1"),
        ("models/f1tenth.json", "zu3eg", "xczu3eg-sbva484-1-e"),
    ] {
        let dir = work.path().join(target);
        let o = run(
            &[
                root().join(model).to_str().unwrap(),
                "--target",
                target,
                "--backend",
                "hls",
                "--clock-mhz",
                "150",
                "-o",
                dir.to_str().unwrap(),
            ],
            work.path(),
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let driver = work.path().join(format!("{target}.tcl"));
        std::fs::write(
            &driver,
            r#"set calls {}
foreach c {open_project set_top add_files open_solution set_part create_clock config_compile config_export config_interface csim_design csynth_design cosim_design export_design} {
    proc $c {args} "lappend ::calls \[list $c {*}\$args\]"
}
rename exit n_real_exit
proc exit {args} { lappend ::calls exit }
source [lindex $argv 0]
foreach c $calls { puts $c }
"#,
        )
        .unwrap();
        let o = Command::new(tclsh)
            .arg(&driver)
            .arg(dir.join("hls.tcl"))
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "tclsh: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let calls: Vec<String> = String::from_utf8_lossy(&o.stdout)
            .lines()
            .map(String::from)
            .collect();
        let has = |p: &str| calls.iter().any(|c| c.starts_with(p));
        let name = if target == "zynq7020" {
            "cartpole_nc"
        } else {
            "f1tenth_nc"
        };
        assert!(has(&format!("open_project -reset {name}_prj")), "{calls:?}");
        assert!(has(&format!("set_top {name}")), "{calls:?}");
        assert!(calls.contains(&format!("set_part {part}")), "{calls:?}");
        assert!(
            calls.contains(&"create_clock -period 6.667 -name default".to_string()),
            "{calls:?}"
        );
        for step in ["csim_design", "csynth_design", "cosim_design"] {
            assert!(calls.contains(&step.to_string()), "{step}: {calls:?}");
        }
        assert!(calls.contains(&"export_design -format ip_catalog".to_string()));
        assert_eq!(calls.last().map(String::as_str), Some("exit"));
        // every file added exists in the project folder, and every source file is added
        let mut added = Vec::new();
        for c in calls.iter().filter(|c| c.starts_with("add_files")) {
            let f = c
                .split_whitespace()
                .find(|w| w.starts_with('/'))
                .unwrap_or_else(|| panic!("add_files without a path: {c}"));
            let p = PathBuf::from(f);
            assert!(p.exists(), "{c}: no such file");
            assert_eq!(p.parent().unwrap(), dir.canonicalize().unwrap());
            added.push(p.file_name().unwrap().to_string_lossy().to_string());
        }
        for f in [
            format!("{name}.cpp"),
            format!("{name}.h"),
            format!("{name}_tb.cpp"),
            "tb_input.csv".into(),
            "tb_expected.csv".into(),
        ] {
            assert!(added.contains(&f), "{f} is not added: {added:?}");
        }
    }
}

/// The project is deterministic, written atomically, and bad requests leave nothing behind.
#[test]
fn hls_output_is_deterministic_and_atomic() {
    let work = tempfile::tempdir().unwrap();
    let model = root().join("models/small/tiny_tanh.json");
    let (a, b) = (work.path().join("a"), work.path().join("b"));
    assert!(hls_project(&model, &a, &[]).status.success());
    assert!(hls_project(&model, &b, &[]).status.success());
    let mut names: Vec<_> = std::fs::read_dir(&a)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    names.sort();
    for n in &names {
        assert_eq!(
            std::fs::read(a.join(n)).unwrap(),
            std::fs::read(b.join(n)).unwrap(),
            "{n:?} differs between two runs"
        );
    }
    let listed: Vec<String> = names
        .iter()
        .map(|n| n.to_string_lossy().to_string())
        .collect();
    for f in [
        "tiny_tanh.cpp",
        "tiny_tanh.h",
        "tiny_tanh_tb.cpp",
        "hls.tcl",
        "tb_input.csv",
        "tb_expected.csv",
        "report.txt",
        "report.json",
    ] {
        assert!(listed.iter().any(|n| n == f), "{f} missing: {listed:?}");
    }
    let rep = std::fs::read_to_string(a.join("report.txt")).unwrap();
    assert!(rep.contains("HLS directives") && rep.contains("PIPELINE II="));
    let js: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("report.json")).unwrap()).unwrap();
    assert!(js["hls"]["ii"].as_u64().unwrap() >= 1);
    // default folder: rtl-out/<name>-hls
    let o = run(
        &[
            model.to_str().unwrap(),
            "--target",
            "zynq7020",
            "--backend",
            "hls",
        ],
        work.path(),
    );
    assert!(o.status.success());
    assert!(
        work.path()
            .join("rtl-out/tiny_tanh-hls/tiny_tanh.cpp")
            .exists()
    );
    // an unknown back end and a name that cannot be the top function: usage / model errors,
    // nothing written
    let c = work.path().join("c");
    let o = run(
        &[
            model.to_str().unwrap(),
            "--target",
            "zynq7020",
            "--backend",
            "vhdl",
            "-o",
            c.to_str().unwrap(),
        ],
        work.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--backend `vhdl`"));
    assert!(!c.exists());
    let text = std::fs::read_to_string(&model)
        .unwrap()
        .replace("\"tiny_tanh\"", "\"main\"");
    let m = work.path().join("main.json");
    std::fs::write(&m, text).unwrap();
    let o = hls_project(&m, &c, &[]);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("HLS top function"));
    assert!(!c.exists());
}
