//! hls4ml 1.3.0 as an independent peer of the reference arithmetic (docs/hls4ml.md).
//!
//! For the two paper models and for seeded random models inside the domain where hls4ml and the
//! spec agree (tanh/sigmoid with hls4ml's table ranges and table formats whose entries hls4ml
//! computes exactly, relu, linear, every rounding/overflow mode, auto and narrow accumulators),
//! 10 000 seeded random vectors go through `mlp2rtl sim --raw` and through hls4ml's
//! bit-accurate C simulation (`tools/hls4ml_peer/peer.py`, which converts the folder written by
//! `mlp2rtl export-hls4ml` and checks every type against its own derivation); the raw output
//! codes must be identical. For the paper models the quantized outputs are also compared with the float
//! networks in models/upstream (max and RMS error, written to the test's stderr).
//!
//! Needs python3 with pip (the venv is made once by `tools/hls4ml_peer/setup.sh`, ~700 MB from
//! PyPI the first time) and g++. Without them the tests are skipped with a message, except under
//! CI=true, where that is a failure. The paper models and two random models run in the everyday
//! suite; the larger random family and the cast probe are in tools/test-heavy.

mod common;

use common::{OVF, ROUND, Rng, in_ci, peer_python, report, root, upstream_nets};
use std::path::Path;
use std::process::Command;
use std::time::Instant;

const BIN: &str = env!("CARGO_BIN_EXE_mlp2rtl");
const VECTORS: usize = 10_000;

// ---------------------------------------------------------------------------------------------
// formats and vectors

#[derive(Clone, Copy, Debug)]
struct Fmt {
    bits: i64,
    int: i64,
    signed: bool,
}

impl Fmt {
    fn min_code(self) -> i64 {
        if self.signed {
            -(1 << (self.bits - 1))
        } else {
            0
        }
    }
    fn max_code(self) -> i64 {
        if self.signed {
            (1 << (self.bits - 1)) - 1
        } else {
            (1 << self.bits) - 1
        }
    }
    fn frac(self) -> i64 {
        self.bits - self.int
    }
    fn ap(self, modes: Option<(&str, &str)>) -> String {
        let kind = if self.signed { "ap_fixed" } else { "ap_ufixed" };
        match modes {
            Some((r, o)) => format!("{kind}<{},{},AP_{r},AP_{o}>", self.bits, self.int),
            None => format!("{kind}<{},{}>", self.bits, self.int),
        }
    }
    /// `QM.N` / `UQM.N` as the paper models spell their input.
    fn parse_q(s: &str) -> Fmt {
        let (signed, rest) = match s.strip_prefix('U') {
            Some(r) => (false, r),
            None => (true, s),
        };
        let rest = rest
            .strip_prefix('Q')
            .unwrap_or_else(|| panic!("not a QM.N format: {s}"));
        let (m, n) = rest.split_once('.').unwrap();
        Fmt {
            bits: m.parse().unwrap(),
            int: n.parse().unwrap(),
            signed,
        }
    }
}

/// Seeded vectors: the first `typical` ones with every value in [-1, 1] (the networks' inputs
/// are normalized), the rest uniform over the whole code range.
fn vectors(seed: u64, n_in: usize, f: Fmt, count: usize, typical: usize) -> Vec<Vec<i64>> {
    let mut rng = Rng(seed);
    let one = if f.frac() >= 0 {
        1i64 << f.frac().min(62)
    } else {
        0
    };
    (0..count)
        .map(|k| {
            (0..n_in)
                .map(|_| {
                    if k < typical {
                        rng.range((-one).max(f.min_code()), one.min(f.max_code()))
                    } else {
                        rng.range(f.min_code(), f.max_code())
                    }
                })
                .collect()
        })
        .collect()
}

fn write_csv(path: &Path, rows: &[Vec<i64>]) {
    let mut s = String::with_capacity(rows.len() * 16);
    for r in rows {
        let line: Vec<String> = r.iter().map(|v| v.to_string()).collect();
        s.push_str(&line.join(","));
        s.push('\n');
    }
    std::fs::write(path, s).unwrap();
}

fn read_csv(path: &Path) -> Vec<Vec<i64>> {
    std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            l.split(',')
                .map(|v| v.trim().parse::<i64>().unwrap())
                .collect()
        })
        .collect()
}

// ---------------------------------------------------------------------------------------------
// one comparison

struct Outcome {
    mismatches: usize,
    seconds: f64,
    peer_log: String,
}

/// `mlp2rtl sim --raw` against hls4ml on `rows`; prints the first mismatch in detail.
fn compare(py: &Path, name: &str, model: &Path, rows: &[Vec<i64>], dir: &Path) -> Outcome {
    let vec_csv = dir.join(format!("{name}.in.csv"));
    let ref_csv = dir.join(format!("{name}.mlp2rtl.csv"));
    let peer_csv = dir.join(format!("{name}.hls4ml.csv"));
    write_csv(&vec_csv, rows);
    let o = Command::new(BIN)
        .arg("sim")
        .arg(model)
        .arg("--input")
        .arg(&vec_csv)
        .arg("--raw")
        .arg("-o")
        .arg(&ref_csv)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{name}: mlp2rtl sim failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let t = Instant::now();
    let o = Command::new(py)
        .arg(root().join("tools/hls4ml_peer/peer.py"))
        .arg(model)
        .arg(&vec_csv)
        .arg(&peer_csv)
        .arg("--reference")
        .arg(&ref_csv)
        .arg("--mlp2rtl")
        .arg(BIN)
        .arg("--workdir")
        .arg(dir.join(format!("{name}-hls4ml-prj")))
        .env("KERAS_BACKEND", "jax")
        .output()
        .unwrap();
    let seconds = t.elapsed().as_secs_f64();
    let log = String::from_utf8_lossy(&o.stderr).to_string();
    let code = o.status.code();
    assert!(
        code == Some(0) || code == Some(1),
        "{name}: peer.py failed ({:?}):\n{log}",
        o.status
    );
    let want = read_csv(&ref_csv);
    let got = read_csv(&peer_csv);
    assert_eq!(
        want.len(),
        rows.len(),
        "{name}: mlp2rtl gave {} rows",
        want.len()
    );
    assert_eq!(
        got.len(),
        rows.len(),
        "{name}: hls4ml gave {} rows\n{log}",
        got.len()
    );
    let bad: Vec<usize> = (0..rows.len()).filter(|&i| want[i] != got[i]).collect();
    if let Some(&i) = bad.first() {
        let detail: String = log
            .lines()
            .skip_while(|l| !l.starts_with("first mismatch"))
            .map(|l| format!("{l}\n"))
            .collect();
        report(&format!(
            "hls4ml peer: {name}: {} of {} vectors differ; first: vector {i}\n  input codes {:?}\n  mlp2rtl {:?}\n  hls4ml  {:?}\n{detail}",
            bad.len(),
            rows.len(),
            rows[i],
            want[i],
            got[i]
        ));
    }
    assert_eq!(
        code == Some(1),
        !bad.is_empty(),
        "{name}: peer.py's own comparison disagrees\n{log}"
    );
    Outcome {
        mismatches: bad.len(),
        seconds,
        peer_log: log,
    }
}

/// peer.py's accumulators (its own computation of `auto`) against `mlp2rtl check`'s column.
fn assert_same_accumulators(name: &str, model: &Path, peer_log: &str) {
    let o = Command::new(BIN).arg("check").arg(model).output().unwrap();
    assert!(o.status.success());
    let check = String::from_utf8_lossy(&o.stdout);
    for line in peer_log
        .lines()
        .filter_map(|l| l.strip_prefix("peer.py: accumulator "))
    {
        let mut it = line.split_whitespace();
        let (layer, acc) = (it.next().unwrap(), it.next().unwrap());
        let row = check
            .lines()
            .find(|l| l.split_whitespace().nth(1) == Some(layer))
            .unwrap_or_else(|| panic!("{name}: layer {layer} not in `mlp2rtl check`:\n{check}"));
        assert!(
            row.split_whitespace().any(|w| w == acc),
            "{name}: layer {layer}: peer.py uses accumulator {acc}, mlp2rtl check says:\n{row}"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// the paper models

fn paper_model(file: &str, upstream: &str, seed: u64) {
    let Some(py) = peer_python() else { return };
    let model = root().join("models").join(file);
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&model).unwrap()).unwrap();
    let n_in = doc["input"]["size"].as_u64().unwrap() as usize;
    let f = Fmt::parse_q(doc["input"]["quant"].as_str().unwrap());
    let typical = VECTORS / 2;
    let rows = vectors(seed, n_in, f, VECTORS, typical);
    let dir = tempfile::tempdir().unwrap();
    let name = file.trim_end_matches(".json");
    let out = compare(&py, name, &model, &rows, dir.path());
    assert_same_accumulators(name, &model, &out.peer_log);
    report(&format!(
        "hls4ml peer: {name}: {} of {VECTORS} vectors differ ({:.1} s for hls4ml: convert, g++, predict)\n",
        out.mismatches, out.seconds
    ));

    // float network vs the quantized model, over the same vectors
    let nets = upstream_nets();
    let weights = nets.join(upstream).join("float-weights.json");
    if weights.exists() {
        let o = Command::new(&py)
            .arg(root().join("tools/hls4ml_peer/float_vs_fixed.py"))
            .arg(&weights)
            .arg(&model)
            .arg(dir.path().join(format!("{name}.in.csv")))
            .arg(dir.path().join(format!("{name}.mlp2rtl.csv")))
            .arg("--subset")
            .arg(format!("typical:0:{typical}"))
            .arg("--subset")
            .arg(format!("full:{typical}:{}", VECTORS - typical))
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "float_vs_fixed.py failed: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        report(&format!(
            "{}  (typical: inputs uniform in [-1, 1]; full: uniform over all input codes)\n",
            String::from_utf8_lossy(&o.stdout)
        ));
    } else if in_ci() {
        panic!("{} is missing", weights.display());
    } else {
        report(&format!(
            "hls4ml peer: float-vs-fixed skipped: {} is missing\n",
            weights.display()
        ));
    }
    assert_eq!(
        out.mismatches, 0,
        "{name}: hls4ml and mlp2rtl differ (details above)"
    );
}

#[test]
fn cartpole_matches_hls4ml() {
    paper_model("cartpole.json", "cartpole-7-32-32-1", 0xCA27_9013);
}

#[test]
fn f1tenth_matches_hls4ml() {
    paper_model("f1tenth.json", "f1tenth-64-64-64-2", 0xF1_7E27);
}

// ---------------------------------------------------------------------------------------------
// random models inside the domain where hls4ml and the spec agree

/// The largest number of fractional bits of a table format for which every entry of hls4ml's
/// table (computed with tanhf / expf) equals the spec's, per table size N = 2^1 .. 2^12 (rows)
/// and rounding mode (columns, in the order of ROUND); from
/// `tools/hls4ml_peer/table_agreement.py` (24 = no disagreement up to 24 bits).
const TANH_SAFE_FRAC: [[i64; 7]; 12] = [
    [24, 21, 24, 24, 20, 20, 20], // N = 2
    [23, 21, 22, 24, 20, 20, 20], // N = 4
    [22, 21, 21, 24, 20, 20, 20], // N = 8
    [21, 21, 20, 21, 20, 20, 20], // N = 16
    [21, 21, 20, 21, 20, 20, 20], // N = 32
    [17, 17, 16, 19, 16, 16, 19], // N = 64
    [17, 17, 16, 17, 16, 16, 18], // N = 128
    [16, 16, 15, 17, 15, 15, 15], // N = 256
    [15, 16, 14, 14, 15, 14, 14], // N = 512
    [15, 15, 14, 14, 14, 14, 14], // N = 1024
    [13, 13, 12, 12, 12, 12, 12], // N = 2048
    [13, 13, 12, 12, 12, 12, 12], // N = 4096
];
const SIGMOID_SAFE_FRAC: [[i64; 7]; 12] = [
    [24, 24, 24, 24, 24, 24, 24], // N = 2
    [24, 24, 24, 22, 24, 22, 22], // N = 4
    [23, 23, 22, 21, 22, 21, 21], // N = 8
    [20, 20, 19, 21, 19, 21, 20], // N = 16
    [20, 20, 19, 21, 19, 21, 20], // N = 32
    [18, 18, 17, 19, 17, 19, 20], // N = 64
    [15, 15, 14, 18, 14, 18, 15], // N = 128
    [15, 15, 14, 16, 14, 16, 15], // N = 256
    [15, 15, 14, 15, 14, 15, 15], // N = 512
    [15, 15, 14, 14, 14, 14, 14], // N = 1024
    [14, 14, 13, 13, 13, 13, 13], // N = 2048
    [9, 9, 8, 8, 8, 8, 13],       // N = 4096
];

fn rand_fmt(rng: &mut Rng, bits: (i64, i64), int: (i64, i64), unsigned_ok: bool) -> Fmt {
    let bits = rng.range(bits.0, bits.1);
    Fmt {
        bits,
        int: rng.range(int.0, int.1),
        signed: !(unsigned_ok && rng.below(4) == 0),
    }
}

fn rand_modes(rng: &mut Rng, f: Fmt) -> (&'static str, &'static str) {
    let r = *rng.pick(ROUND);
    let mut o = *rng.pick(OVF);
    if o == "SAT_SYM" && f.signed && f.bits < 2 {
        o = "SAT";
    }
    (r, o)
}

/// A random model: 1–3 dense layers up to 16 wide, tanh (hls4ml table: range 4, 2..4096
/// entries, a table format inside the agreement domain above, any modes), sigmoid (range 8),
/// relu or linear between them, random formats with every rounding/overflow mode, auto or
/// explicit (narrow, wrapping) accumulators, sparse kernels, weights as raw codes; ending in a
/// softmax when `softmax` (its implementation by the seed's parity: stable when odd).
fn random_model_with(seed: u64, softmax: bool) -> (String, usize, Fmt) {
    let mut rng = Rng(seed);
    let n_in = rng.range(1, 16) as usize;
    let in_f = rand_fmt(&mut rng, (3, 12), (1, 6), true);
    let mut layers = Vec::new();
    let dense_count = rng.range(1, 3);
    let mut width = n_in as i64;
    let mut frac = in_f.frac(); // fractional bits of the current layer's output
    let mut bits = Some(in_f.bits); // and its width, when known
    for k in 0..dense_count {
        let last = k + 1 == dense_count;
        let units = if last {
            rng.range(1, 4)
        } else {
            rng.range(1, 16)
        };
        let wf = rand_fmt(&mut rng, (2, 10), (-1, 4), false);
        let bf = rand_fmt(&mut rng, (2, 12), (-1, 6), false);
        let sparsity = rng.below(90);
        let kernel: Vec<String> = (0..width)
            .map(|_| {
                let row: Vec<String> = (0..units)
                    .map(|_| {
                        if rng.below(100) < sparsity {
                            "0".into()
                        } else {
                            rng.range(wf.min_code(), wf.max_code()).to_string()
                        }
                    })
                    .collect();
                format!("[{}]", row.join(","))
            })
            .collect();
        let mut l = format!(
            "{{\"type\":\"dense\",\"name\":\"d{k}\",\"units\":{units},\"weight_quant\":\"{}\",\"kernel_raw\":[{}]",
            wf.ap(None),
            kernel.join(",")
        );
        let mut acc_frac = frac + wf.frac();
        if rng.below(4) != 0 {
            acc_frac = acc_frac.max(bf.frac());
            let bias: Vec<String> = (0..units)
                .map(|_| rng.range(bf.min_code(), bf.max_code()).to_string())
                .collect();
            l.push_str(&format!(
                ",\"bias_quant\":\"{}\",\"bias_raw\":[{}]",
                bf.ap(None),
                bias.join(",")
            ));
        }
        if rng.below(4) == 0 {
            let a = rand_fmt(&mut rng, (4, 16), (1, 8), false);
            l.push_str(&format!(",\"accum_quant\":\"{}\"", a.ap(None)));
            acc_frac = a.frac();
        }
        frac = acc_frac;
        bits = None;
        // (a softmax's table size depends on its input's width: give the last result's)
        if rng.below(6) != 0 || (softmax && last) {
            let r = rand_fmt(&mut rng, (3, 16), (1, 8), true);
            let m = rand_modes(&mut rng, r);
            l.push_str(&format!(",\"result_quant\":\"{}\"", r.ap(Some(m))));
            frac = r.frac();
            bits = Some(r.bits);
        }
        l.push('}');
        layers.push(l);
        width = units;
        if !last || rng.below(2) == 0 {
            let act = *rng.pick(&["tanh", "tanh", "sigmoid", "relu", "linear"]);
            let q = rand_fmt(&mut rng, (3, 14), (1, 5), act == "relu" || act == "sigmoid");
            let m = rand_modes(&mut rng, q);
            let mut a = format!(
                "{{\"type\":\"{act}\",\"name\":\"a{k}\",\"quant\":\"{}\"",
                q.ap(Some(m))
            );
            if act == "tanh" || act == "sigmoid" {
                // a table inside the domain where hls4ml's float32 entries equal the exact
                // ones (tools/hls4ml_peer/table_agreement.py)
                // hls4ml truncates x·N/(2R) to the input's grid: with fewer than 0
                // fractional bits that differs from the spec unless N/(2R) is an integer
                let min_lg = if frac >= 0 {
                    1
                } else if act == "tanh" {
                    3
                } else {
                    4
                };
                let lg = rng.range(min_lg, 12);
                let mode = rng.below(ROUND.len() as u64) as usize;
                let safe = if act == "tanh" {
                    TANH_SAFE_FRAC
                } else {
                    SIGMOID_SAFE_FRAC
                };
                let tfrac = rng.range(2, safe[lg as usize - 1][mode].min(20));
                let ti = rng.range(1, 4);
                let tf = Fmt {
                    bits: tfrac + ti,
                    int: ti,
                    signed: true,
                };
                let ovf = if rng.below(2) == 0 {
                    "SAT"
                } else {
                    *rng.pick(OVF)
                };
                let range = if act == "tanh" { "4.0" } else { "8.0" };
                a.push_str(&format!(
                    ",\"table\":{{\"size\":{},\"range\":{range},\"quant\":\"{}\"}}",
                    1u64 << lg,
                    tf.ap(Some((ROUND[mode], ovf)))
                ));
            }
            a.push('}');
            layers.push(a);
            frac = q.frac();
            bits = Some(q.bits);
        }
    }
    if softmax {
        layers.push(random_softmax(
            &mut rng,
            seed % 2 == 1,
            bits.expect("known width"),
        ));
    }
    let text = format!(
        "{{\"format\":\"mlp2rtl.model/1\",\"name\":\"rnd{seed}\",\"input\":{{\"size\":{n_in},\"quant\":\"{}\"}},\"layers\":[{}]}}",
        in_f.ap(None),
        layers.join(",")
    );
    (text, n_in, in_f)
}

/// A softmax of hls4ml's config (implementation, TableSize, its four types, the result type)
/// over an input of `in_bits` bits: a table size hls4ml keeps (at most 2^min(input width,
/// inverse table width), and the inverse-input width), types drawn with every mode.
fn random_softmax(rng: &mut Rng, stable: bool, in_bits: i64) -> String {
    let t = |rng: &mut Rng| {
        let f = rand_fmt(rng, (5, 20), (1, 9), false);
        let m = if rng.below(2) == 0 {
            ("RND", "SAT")
        } else {
            rand_modes(rng, f)
        };
        (f, m)
    };
    let (ef, em) = t(rng);
    let (inf, im) = t(rng);
    let (af, am) = t(rng);
    let (vf, vm) = t(rng);
    let q = rand_fmt(rng, (4, 18), (0, 6), true);
    let qm = rand_modes(rng, q);
    let top = (in_bits - i64::from(stable))
        .min(inf.bits)
        .min(vf.bits)
        .min(11);
    let size = 1u64 << rng.range(1, top.max(1));
    format!(
        "{{\"type\":\"softmax\",\"name\":\"prob\",\"implementation\":\"{}\",\"quant\":\"{}\",\"table_size\":{size},\"exp_table_quant\":\"{}\",\"inv_table_quant\":\"{}\",\"accum_quant\":\"{}\",\"inv_inp_quant\":\"{}\"}}",
        if stable { "stable" } else { "latency" },
        q.ap(Some(qm)),
        ef.ap(Some(em)),
        inf.ap(Some(im)),
        af.ap(Some(am)),
        vf.ap(Some(vm))
    )
}

/// Two seeded random models in the everyday suite.
#[test]
fn random_models_match_hls4ml() {
    random_models(&[11, 12]);
}

/// The larger family (tools/test-heavy); MLP2RTL_PEER_SEEDS=a,b,... picks other seeds.
#[test]
#[ignore = "about 40 s per model; run by tools/test-heavy"]
fn random_model_family_matches_hls4ml() {
    let seeds: Vec<u64> = match std::env::var("MLP2RTL_PEER_SEEDS") {
        Ok(s) => s.split(',').map(|v| v.trim().parse().unwrap()).collect(),
        Err(_) => (13..=14).chain(200..=215).collect(),
    };
    random_models(&seeds);
}

/// Two random classifiers ending in a softmax (one `stable`, one `latency`) in the everyday
/// suite: random table sizes, table, sum and result types with every rounding and overflow mode.
#[test]
fn random_softmax_classifiers_match_hls4ml() {
    random_models_with(&[21, 22], true);
}

/// The larger softmax family (tools/test-heavy); MLP2RTL_PEER_SOFTMAX_SEEDS=a,b,... picks others.
#[test]
#[ignore = "about 20 s per model; run by tools/test-heavy"]
fn random_softmax_family_matches_hls4ml() {
    let seeds: Vec<u64> = match std::env::var("MLP2RTL_PEER_SOFTMAX_SEEDS") {
        Ok(s) => s.split(',').map(|v| v.trim().parse().unwrap()).collect(),
        Err(_) => (300..=315).collect(),
    };
    random_models_with(&seeds, true);
}

fn random_models(seeds: &[u64]) {
    random_models_with(seeds, false)
}

fn random_models_with(seeds: &[u64], softmax: bool) {
    let Some(py) = peer_python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let seeds = seeds.to_vec();
    let mut failures = Vec::new();
    for seed in seeds {
        // redraw (a few times at most) until peer.py says the model lies where hls4ml and the
        // spec agree: the generator's limits leave a few corner cases to this check (casts
        // that abort ap_fixed, e.g. a 1-bit accumulator of an all-zero layer into a coarse
        // rounded result)
        let mut drawn = None;
        for attempt in 0..20u64 {
            let key = seed + attempt * 1_000_003;
            // (an even attempt keeps the seed's parity: the softmax's implementation)
            let key = if softmax {
                seed + attempt * 2_000_006
            } else {
                key
            };
            let (text, n_in, in_f) = random_model_with(key, softmax);
            let model = dir.path().join(format!("rnd{key}.json"));
            std::fs::write(&model, &text).unwrap();
            let o = Command::new(&py)
                .arg(root().join("tools/hls4ml_peer/peer.py"))
                .arg(&model)
                .arg("--check-domain")
                .output()
                .unwrap();
            match o.status.code() {
                Some(0) => {
                    drawn = Some((key, text, n_in, in_f, model));
                    break;
                }
                Some(3) => report(&format!(
                    "hls4ml peer: rnd{key} redrawn: {}",
                    String::from_utf8_lossy(&o.stderr)
                )),
                _ => panic!(
                    "peer.py --check-domain failed on rnd{key}:\n{}\n{text}",
                    String::from_utf8_lossy(&o.stderr)
                ),
            }
        }
        let (key, text, n_in, in_f, model) =
            drawn.unwrap_or_else(|| panic!("seed {seed}: no model inside the domain in 20 draws"));
        let o = Command::new(BIN).arg("check").arg(&model).output().unwrap();
        assert!(
            o.status.success(),
            "random model {key} is invalid:\n{}\n{text}",
            String::from_utf8_lossy(&o.stderr)
        );
        let rows = vectors(key ^ 0x5EED, n_in, in_f, VECTORS, 0);
        let name = format!("rnd{key}");
        let out = compare(&py, &name, &model, &rows, dir.path());
        assert_same_accumulators(&name, &model, &out.peer_log);
        report(&format!(
            "hls4ml peer: {name}: {} of {VECTORS} vectors differ ({:.1} s)\n{}",
            out.mismatches,
            out.seconds,
            String::from_utf8_lossy(&o.stdout)
        ));
        if out.mismatches > 0 {
            failures.push(format!(
                "{name}: {} mismatches; model:\n{text}",
                out.mismatches
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "hls4ml and mlp2rtl differ:\n{}",
        failures.join("\n")
    );
}

// ---------------------------------------------------------------------------------------------
// every cast against the ap_fixed headers hls4ml ships

#[test]
#[ignore = "400 format pairs through g++; run by tools/test-heavy"]
fn casts_match_hls4ml_ap_fixed() {
    let Some(py) = peer_python() else { return };
    let t = Instant::now();
    let o = Command::new(&py)
        .arg(root().join("tools/hls4ml_peer/cast_probe.py"))
        .arg("--mlp2rtl")
        .arg(BIN)
        .arg("--pairs")
        .arg("400")
        .arg("--seed")
        .arg("1")
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    let summary = out.lines().next().unwrap_or("").to_string();
    report(&format!(
        "hls4ml peer: {summary} ({:.1} s; aborts are casts hls4ml cannot express: every source bit below the destination's LSB with a rounding mode other than TRN)\n",
        t.elapsed().as_secs_f64()
    ));
    assert!(
        o.status.success(),
        "casts differ from ap_fixed (or abort unexpectedly):\n{out}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
}
