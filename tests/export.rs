//! The exporters: `mlp2rtl-export` (tools/mlp2rtl_export) regenerates the bundled models
//! byte-identically from the upstream float files (the plain-JSON dump with any python3, the
//! original `.keras` archives in the peer venv, which has h5py), its unit tests pass, and
//! `mlp2rtl export-hls4ml` writes a deterministic folder, names what hls4ml cannot express,
//! and runs end to end (its build_hls4ml.py through hls4ml's C simulation = `mlp2rtl sim`).

mod common;

use common::{in_ci, peer_python, report, root, upstream_nets};
use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_mlp2rtl");

fn python3() -> Option<String> {
    let py = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
    match Command::new(&py).arg("--version").output() {
        Ok(o) if o.status.success() => Some(py),
        _ if in_ci() => panic!("{py} is not available under CI=true"),
        _ => {
            report(&format!("export: SKIPPED ({py} is not available)\n"));
            None
        }
    }
}

fn nets() -> Option<PathBuf> {
    let n = upstream_nets();
    if n.join("cartpole-7-32-32-1/float-weights.json").exists() {
        return Some(n);
    }
    if in_ci() {
        panic!("{} is missing", n.display());
    }
    report(&format!("export: SKIPPED ({} is missing)\n", n.display()));
    None
}

#[test]
fn export_upstream_regenerates_the_models_byte_identically() {
    let (Some(py), Some(nets)) = (python3(), nets()) else {
        return;
    };
    let out = tempfile::tempdir().unwrap();
    let o = Command::new("sh")
        .arg(root().join("tools/export-upstream"))
        .arg(&nets)
        .env("MODELS_OUT", out.path())
        .env("PYTHON", &py)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "tools/export-upstream failed:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    for m in ["cartpole.json", "f1tenth.json"] {
        let want = std::fs::read(root().join("models").join(m)).unwrap();
        let got = std::fs::read(out.path().join(m)).unwrap();
        assert!(
            want == got,
            "{m}: tools/export-upstream no longer gives the committed file"
        );
    }
}

/// The upstream names, comma-separated, from the JSON dump (the .keras files have none).
fn names(dump: &Path, key: &str) -> String {
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dump).unwrap()).unwrap();
    v[key]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_str().unwrap().to_string())
        .collect::<Vec<_>>()
        .join(",")
}

#[test]
fn keras_archives_regenerate_the_models_byte_identically() {
    let (Some(py), Some(nets)) = (peer_python(), nets()) else {
        return;
    };
    let out = tempfile::tempdir().unwrap();
    let cases = [
        (
            "cartpole.json",
            "cartpole-7-32-32-1",
            "Dense-7IN-32H1-32H2-1OUT-0.keras",
            &[
                "--name",
                "cartpole_nc",
                "--input-quant",
                "Q12.2",
                "--weight-quant",
                "Q14.4",
                "--result-quant",
                "Q18.6",
                "--last-result-quant",
                "Q12.2",
                "--act-quant",
                "ap_fixed<12,1,AP_RND_CONV,AP_SAT>",
            ][..],
        ),
        (
            "f1tenth.json",
            "f1tenth-64-64-64-2",
            "Dense-64IN-64H1-64H2-2OUT-0-0.keras",
            &[
                "--name",
                "f1tenth_nc",
                "--input-quant",
                "Q16.4",
                "--weight-quant",
                "Q16.4",
                "--result-quant",
                "Q16.4",
                "--act-quant",
                "Q16.4",
            ][..],
        ),
    ];
    for (model, folder, keras, args) in cases {
        let dump = nets.join(folder).join("float-weights.json");
        let dst = out.path().join(model);
        let o = Command::new(&py)
            .arg("-m")
            .arg("mlp2rtl_export")
            .arg(nets.join(folder).join(keras))
            .args(args)
            .args(["--table", "hls4ml"])
            .arg("--input-names")
            .arg(names(&dump, "inputs"))
            .arg("--output-names")
            .arg(names(&dump, "outputs"))
            .arg("-o")
            .arg(&dst)
            .env("PYTHONPATH", root().join("tools/mlp2rtl_export"))
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{keras}: mlp2rtl-export failed:\n{}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(
            std::fs::read(&dst).unwrap()
                == std::fs::read(root().join("models").join(model)).unwrap(),
            "{keras}: the export differs from models/{model}"
        );
    }
}

#[test]
fn exporter_unit_tests_pass() {
    let Some(py) = peer_python() else { return };
    let o = Command::new(&py)
        .args(["-m", "unittest", "discover", "-s"])
        .arg(root().join("tools/mlp2rtl_export/tests"))
        .env("KERAS_BACKEND", "jax")
        .env("MLP2RTL_BIN", BIN)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        o.status.success(),
        "unit tests of mlp2rtl-export failed:\n{err}"
    );
    assert!(
        err.contains("OK") && !err.contains("skipped"),
        "every unit test must run in the peer venv:\n{err}"
    );
}

/// HGQ2 models (per-element formats, 0-bit elements; tools/mlp2rtl_export/tests/fixtures/hgq2,
/// saved by hgq2 0.2.0) go export → compile → verify: `mlp2rtl sim` equals HGQ2's own
/// `model.predict` outputs bit for bit, and the RTL equals the reference (Verilator) on those
/// inputs and on the verifier's own vectors.
#[test]
fn hgq2_models_export_compile_and_verify() {
    let Some(py) = peer_python() else { return };
    let fix = root().join("tools/mlp2rtl_export/tests/fixtures/hgq2");
    let out = tempfile::tempdir().unwrap();
    for name in ["jet", "small"] {
        let model = out.path().join(format!("{name}.json"));
        let o = Command::new(&py)
            .arg("-m")
            .arg("mlp2rtl_export")
            .arg(fix.join(format!("{name}.keras")))
            .args(["--name", &format!("hgq2_{name}"), "-o"])
            .arg(&model)
            .env("PYTHONPATH", root().join("tools/mlp2rtl_export"))
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{name}: mlp2rtl-export failed:\n{}",
            String::from_utf8_lossy(&o.stderr)
        );
        let text = std::fs::read_to_string(&model).unwrap();
        assert!(text.contains("\"UQ0.0\""), "{name}: no 0-bit element");
        let inputs = fix.join(format!("{name}.inputs.csv"));
        let o = Command::new(BIN)
            .arg("sim")
            .arg(&model)
            .arg("--input")
            .arg(&inputs)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{name}: sim: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        // the same values as HGQ2's outputs (exact decimals, compared as numbers)
        let want = std::fs::read_to_string(fix.join(format!("{name}.outputs.csv"))).unwrap();
        let parse = |t: &str| -> Vec<Vec<f64>> {
            t.lines()
                .filter(|l| !l.trim().is_empty())
                .map(|l| l.split(',').map(|v| v.trim().parse().unwrap()).collect())
                .collect()
        };
        let got = String::from_utf8_lossy(&o.stdout).to_string();
        assert_eq!(
            parse(&got),
            parse(&want),
            "{name}: sim against model.predict"
        );
        let line = verify_ok(
            &model,
            &["--vectors", "2000", "--input", inputs.to_str().unwrap()],
            out.path(),
        );
        report(&format!("hgq2 {name}: sim = model.predict; {line}"));
    }
}

/// The jet-tagging-shaped QKeras classifier (16-64-32-32-5, 6-bit weights and relus, ending in
/// `Activation('softmax')`; tools/mlp2rtl_export/tests/fixtures/qkeras_v3/jet_softmax.keras,
/// saved by qkeras-v3) goes export → compile → verify with 0 mismatches (10 000 vectors), and its
/// softmax outputs equal hls4ml 1.3.0's C simulation bit for bit on 10 000 vectors; exported
/// with `--softmax-as-argmax` it verifies as well.
#[test]
fn qkeras_classifier_with_softmax_verifies_and_matches_hls4ml() {
    let Some(py) = peer_python() else { return };
    let fix = root().join("tools/mlp2rtl_export/tests/fixtures/qkeras_v3/jet_softmax.keras");
    let out = tempfile::tempdir().unwrap();
    let export = |name: &str, extra: &[&str]| -> PathBuf {
        let model = out.path().join(format!("{name}.json"));
        let o = Command::new(&py)
            .arg("-m")
            .arg("mlp2rtl_export")
            .arg(&fix)
            .args(["--name", name, "--last-result-quant", "ap_fixed<16,6>"])
            .args(extra)
            .arg("-o")
            .arg(&model)
            .env("PYTHONPATH", root().join("tools/mlp2rtl_export"))
            .env("KERAS_BACKEND", "jax")
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{name}: mlp2rtl-export failed:\n{}",
            String::from_utf8_lossy(&o.stderr)
        );
        model
    };
    let verify = |model: &Path| verify_ok(model, &["--vectors", "10000"], out.path());
    let cls = export("jet_cls", &[]);
    let text = std::fs::read_to_string(&cls).unwrap();
    assert!(
        text.contains("\"type\": \"softmax\""),
        "no softmax in {text}"
    );
    let line = verify(&cls);
    // 10 000 input codes of ap_fixed<12,6>: one in five anywhere in the range, the rest near 0
    let mut rng = common::Rng(0x1E7);
    let rows: Vec<String> = (0..10_000)
        .map(|_| {
            (0..16)
                .map(|_| {
                    let wide = rng.below(5) == 0;
                    let v = if wide {
                        rng.range(-2048, 2047)
                    } else {
                        rng.range(-200, 200)
                    };
                    v.to_string()
                })
                .collect::<Vec<_>>()
                .join(",")
        })
        .collect();
    let x = out.path().join("x.csv");
    std::fs::write(&x, rows.join("\n") + "\n").unwrap();
    let reference = out.path().join("ref.csv");
    let o = Command::new(BIN)
        .arg("sim")
        .arg(&cls)
        .args(["--raw", "--input"])
        .arg(&x)
        .arg("-o")
        .arg(&reference)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "sim: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let o = Command::new(&py)
        .arg(root().join("tools/hls4ml_peer/peer.py"))
        .arg(&cls)
        .arg(&x)
        .arg(out.path().join("hls4ml.csv"))
        .arg("--reference")
        .arg(&reference)
        .arg("--mlp2rtl")
        .arg(BIN)
        .arg("--workdir")
        .arg(out.path().join("prj"))
        .env("KERAS_BACKEND", "jax")
        .output()
        .unwrap();
    let log = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(
        o.status.success() && log.contains("0 of 10000 vectors differ"),
        "hls4ml peer:\n{log}"
    );
    let arg = export("jet_arg", &["--softmax-as-argmax"]);
    let text = std::fs::read_to_string(&arg).unwrap();
    assert!(
        text.contains("\"type\": \"argmax\"") && !text.contains("softmax\","),
        "no argmax in {text}"
    );
    let line_arg = verify(&arg);
    report(&format!(
        "qkeras jet classifier: softmax: {line}; hls4ml csim: 0 of 10000 vectors differ\n  argmax: {line_arg}\n"
    ));
}

/// `mlp2rtl verify MODEL --target zynq7020 ARGS` in `dir`: exit 0 with 0 mismatches; its last line.
fn verify_ok(model: &Path, args: &[&str], dir: &Path) -> String {
    let o = Command::new(BIN)
        .arg("verify")
        .arg(model)
        .args(["--target", "zynq7020"])
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap();
    let msg = String::from_utf8_lossy(&o.stdout).to_string() + &String::from_utf8_lossy(&o.stderr);
    assert!(
        o.status.success() && msg.contains(" 0 mismatches"),
        "{}: verify: {msg}",
        model.display()
    );
    msg.lines().last().unwrap_or("").to_string()
}

fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let name = e.file_name();
        if name == "__pycache__" || name == "build" {
            continue;
        }
        if e.file_type().unwrap().is_dir() {
            copy_tree(&e.path(), &to.join(&name));
        } else {
            std::fs::copy(e.path(), to.join(&name)).unwrap();
        }
    }
}

#[test]
fn pip_installs_the_package_with_its_console_script() {
    let Some(py) = peer_python() else { return };
    let venv = tempfile::tempdir().unwrap();
    // a venv that sees the peer venv's packages (h5py, numpy); pip fetches only setuptools to
    // build the package
    let o = Command::new(&py)
        .args(["-m", "venv", "--system-site-packages"])
        .arg(venv.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let vpy = venv.path().join("bin/python");
    // pip builds in the source folder (build/, *.egg-info): install from a copy
    let src = venv.path().join("src");
    copy_tree(&root().join("tools/mlp2rtl_export"), &src);
    let o = Command::new(&vpy)
        .args(["-m", "pip", "install", "--quiet", "--no-deps"])
        .arg(&src)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "pip install tools/mlp2rtl_export failed:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let o = Command::new(venv.path().join("bin/mlp2rtl-export"))
        .arg("--help")
        .output()
        .unwrap();
    let help = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success() && help.contains("QDense"), "{help}");
}

#[test]
fn export_hls4ml_is_deterministic_and_says_what_hls4ml_cannot_express() {
    let d = tempfile::tempdir().unwrap();
    let run = |model: &str, out: &Path| {
        Command::new(BIN)
            .arg("export-hls4ml")
            .arg(root().join(model))
            .arg("-o")
            .arg(out)
            .output()
            .unwrap()
    };
    let a = d.path().join("a");
    let b = d.path().join("b");
    for dir in [&a, &b] {
        let o = run("models/f1tenth.json", dir);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(String::from_utf8_lossy(&o.stdout).contains("bit-exact in hls4ml 1.3.0"));
        assert!(
            o.stderr.is_empty(),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    for f in [
        "model.json",
        "keras_model.json",
        "weights.json",
        "hls4ml_config.json",
        "build_hls4ml.py",
        "README.txt",
    ] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f} differs between two runs"
        );
    }
    assert_eq!(
        std::fs::read(a.join("model.json")).unwrap(),
        std::fs::read(root().join("models/f1tenth.json")).unwrap()
    );
    let cfg: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("hls4ml_config.json")).unwrap())
            .unwrap();
    // types a reader can check by hand: f1tenth is Q16.4 throughout
    let fc1 = &cfg["hls_config"]["LayerName"]["fc1"]["Precision"];
    assert_eq!(fc1["weight"], "ap_fixed<16,4,AP_TRN,AP_WRAP>");
    assert_eq!(fc1["result"], "ap_fixed<16,4,AP_TRN,AP_WRAP>");
    let tanh = &cfg["hls_config"]["LayerName"]["fc1_tanh"];
    assert_eq!(tanh["table_size"], 1024);
    assert_eq!(tanh["table_t"], "ap_fixed<18,8,AP_TRN,AP_WRAP>");
    assert_eq!(cfg["bit_exact"], true);

    for (model, what) in [
        ("models/small/sparse_4_8_2.json", "hard_tanh"),
        ("models/small/tiny_sigmoid_exact.json", "exact sigmoid"),
    ] {
        let dir = d.path().join(model.replace('/', "_"));
        let o = run(model, &dir);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains("warning: hls4ml cannot express") && err.contains(what),
            "{model}: {err}"
        );
        assert!(String::from_utf8_lossy(&o.stdout).contains("NOT bit-exact"));
        let readme = std::fs::read_to_string(dir.join("README.txt")).unwrap();
        assert!(readme.contains("NOT bit-exact") && readme.contains(what));
    }

    // a bad model: exit 2, nothing written
    let bad = d.path().join("bad.json");
    std::fs::write(&bad, "{\"format\": \"mlp2rtl.model/1\"}").unwrap();
    let out = d.path().join("bad-out");
    let o = Command::new(BIN)
        .arg("export-hls4ml")
        .arg(&bad)
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(!out.exists());
}

#[test]
fn export_hls4ml_folder_runs_in_hls4ml() {
    let Some(py) = peer_python() else { return };
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("tiny");
    let model = root().join("models/small/tiny_tanh.json");
    let o = Command::new(BIN)
        .arg("export-hls4ml")
        .arg(&model)
        .arg("-o")
        .arg(&dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // every input code of the model's input format
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&model).unwrap()).unwrap();
    let n_in = doc["input"]["size"].as_u64().unwrap() as u32;
    let cfg: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("hls4ml_config.json")).unwrap())
            .unwrap();
    let fmt = cfg["input"]["format"].as_str().unwrap();
    let bits: u32 = fmt[fmt.find('<').unwrap() + 1..fmt.find(',').unwrap()]
        .parse()
        .unwrap();
    assert!(
        n_in * bits <= 16,
        "tiny_tanh is small enough to run exhaustively"
    );
    let mut rows = String::new();
    let half = 1i64 << (bits - 1);
    for k in 0..(1u64 << (n_in * bits)) {
        let v: Vec<String> = (0..n_in)
            .map(|i| {
                let c = ((k >> (i * bits)) & ((1 << bits) - 1)) as i64;
                (if c >= half { c - 2 * half } else { c }).to_string()
            })
            .collect();
        rows.push_str(&v.join(","));
        rows.push('\n');
    }
    let x = d.path().join("x.csv");
    std::fs::write(&x, rows).unwrap();
    let want = d.path().join("want.csv");
    let o = Command::new(BIN)
        .args(["sim"])
        .arg(&model)
        .arg("--input")
        .arg(&x)
        .arg("--raw")
        .arg("-o")
        .arg(&want)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let got = d.path().join("got.csv");
    let o = Command::new(&py)
        .arg(dir.join("build_hls4ml.py"))
        .arg("--predict")
        .arg(&x)
        .arg(&got)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "build_hls4ml.py failed:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(dir.join("model.keras").exists() && dir.join("model.h5").exists());
    let (w, g) = (
        std::fs::read_to_string(&want).unwrap(),
        std::fs::read_to_string(&got).unwrap(),
    );
    let n = w.lines().count();
    let bad = w.lines().zip(g.lines()).filter(|(a, b)| a != b).count();
    report(&format!(
        "export-hls4ml: tiny_tanh: {bad} of {n} vectors differ between hls4ml and mlp2rtl sim\n"
    ));
    assert_eq!(g.lines().count(), n);
    assert_eq!(bad, 0);
}
