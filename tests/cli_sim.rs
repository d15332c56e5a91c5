//! The command line: `sim` (real and raw vectors, `--output`), `targets`, `--help`, and the
//! compile form `mlp2rtl MODEL --target T` being accepted by the argument parser.

use std::path::PathBuf;
use std::process::{Command, Output};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn model(rel: &str) -> String {
    root().join(rel).to_str().unwrap().to_string()
}

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mlp2rtl"))
        .env_remove("RUST_BACKTRACE")
        .args(args)
        .output()
        .expect("the mlp2rtl binary runs")
}

fn out(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn err(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Every output value is an exact decimal: digits, one point, at least one digit after it, no
/// exponent, no `-0.0`, no trailing zero beyond the first digit after the point.
fn assert_exact_decimals(text: &str) {
    for line in text.lines() {
        for v in line.split(',') {
            let body = v.strip_prefix('-').unwrap_or(v);
            let (ip, fp) = body
                .split_once('.')
                .unwrap_or_else(|| panic!("`{v}` has no decimal point"));
            assert!(
                !ip.is_empty() && ip.bytes().all(|b| b.is_ascii_digit()),
                "`{v}`"
            );
            assert!(
                !fp.is_empty() && fp.bytes().all(|b| b.is_ascii_digit()),
                "`{v}`"
            );
            assert!(fp == "0" || !fp.ends_with('0'), "`{v}` has trailing zeros");
            assert!(
                !(ip.len() > 1 && ip.starts_with('0')),
                "`{v}` has leading zeros"
            );
            assert_ne!(v, "-0.0", "zero is written 0.0");
        }
    }
}

// tiny_2_2_1 (models/small): inputs a, b in Q8.4;
//   fc1 = (0.5a + 0.25b + 0.125, −1.25a + b − 0.5), exact (auto accumulator)
//   relu to ap_ufixed<8,4,AP_TRN,AP_SAT>: floor to 1/16, saturate at 15.9375
//   fc2 = 0.75·r0 − 0.5·r1 + 0.25, to Q10.5 (trn): floor to 1/32
//
// (7.9375, −8):  fc1 = (2.09375, −18.421875) → (2.0625, 0) → 1.796875 → 1.78125
// (−8, 7.9375):  fc1 = (−1.890625, 17.4375) → (0, 15.9375) → −7.71875
// (1, 2):        fc1 = (1.125, 0.25) → 0.84375 − 0.125 + 0.25 = 0.96875
// (−2, −1.5):    fc1 = (−1 − 0.375 + 0.125, 2.5 − 1.5 − 0.5) = (−1.25, 0.5) → (0, 0.5)
//                → −0.25 + 0.25 = 0 → 0.0
// (0, 0):        fc1 = (0.125, −0.5) → (0.125, 0) → 0.09375 + 0.25 = 0.34375
// (1.75, 0):     fc1 = (0.875 + 0.125, −2.1875 − 0.5) = (1.0, −2.6875) → (1, 0) → 1.0
// (−2, −1.4375): fc1 = (−1.234375, 2.5 − 1.4375 − 0.5 = 0.5625) → (0, 0.5625)
//                → −0.28125 + 0.25 = −0.03125
const REAL_CSV: &str =
    "7.9375,-8\r\n\r\n  -8 , 7.9375  \r\n1,2\r\n   \r\n-2, -1.5\n0.0,-0.0\n1.75,0\n-2,-1.4375\n\n";
const REAL_OUT: &str = "1.78125\n-7.71875\n0.96875\n0.0\n0.34375\n1.0\n-0.03125\n";
// the same vectors as raw codes (value · 16), and the outputs as codes (value · 32)
const RAW_CSV: &str =
    "127,-128\r\n\r\n  -128 , 127  \r\n16,32\r\n   \r\n-32, -24\n0,0\n28,0\n-32,-23\n\n";
const RAW_OUT: &str = "57\n-247\n31\n0\n11\n32\n-1\n";

#[test]
fn sim_real_vectors_to_stdout() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("x.csv");
    std::fs::write(&csv, REAL_CSV).unwrap();
    let o = run(&[
        "sim",
        &model("models/small/tiny_2_2_1.json"),
        "--input",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", err(&o));
    assert_eq!(out(&o), REAL_OUT);
    assert_exact_decimals(&out(&o));
}

#[test]
fn sim_raw_vectors_to_stdout() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("x.csv");
    std::fs::write(&csv, RAW_CSV).unwrap();
    let o = run(&[
        "sim",
        &model("models/small/tiny_2_2_1.json"),
        "--raw",
        "--input",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", err(&o));
    assert_eq!(out(&o), RAW_OUT);
}

#[test]
fn sim_output_file() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("x.csv");
    std::fs::write(&csv, REAL_CSV).unwrap();
    let dest = dir.path().join("y.csv");
    let o = run(&[
        "sim",
        &model("models/small/tiny_2_2_1.json"),
        "-i",
        csv.to_str().unwrap(),
        "--output",
        dest.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", err(&o));
    assert!(
        out(&o).is_empty(),
        "with --output nothing goes to stdout: {}",
        out(&o)
    );
    assert_eq!(std::fs::read_to_string(&dest).unwrap(), REAL_OUT);
    // an existing output file is replaced; raw codes this time
    let raw = dir.path().join("r.csv");
    std::fs::write(&raw, RAW_CSV).unwrap();
    let o = run(&[
        "sim",
        &model("models/small/tiny_2_2_1.json"),
        "--raw",
        "-i",
        raw.to_str().unwrap(),
        "-o",
        dest.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", err(&o));
    assert_eq!(std::fs::read_to_string(&dest).unwrap(), RAW_OUT);
    // only the files written here remain (no temporary left beside the output)
    let mut names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, vec!["r.csv", "x.csv", "y.csv"]);
}

#[test]
fn sim_output_into_a_missing_directory_fails_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("x.csv");
    std::fs::write(&csv, "1,2\n").unwrap();
    let dest = dir.path().join("no/such/dir/y.csv");
    let o = run(&[
        "sim",
        &model("models/small/tiny_2_2_1.json"),
        "-i",
        csv.to_str().unwrap(),
        "-o",
        dest.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", err(&o));
    assert!(err(&o).contains("y.csv"), "{}", err(&o));
    assert!(!err(&o).contains("panicked"), "{}", err(&o));
    assert!(!dest.exists());
}

#[test]
fn sim_multi_output_model_and_fixture() {
    // sparse_4_8_2 (models/small), x = (1.75, −0.5, 1.0, 1.5) → (1.6875, −1.4375) and
    // x = 0 → (0.125, −0.125), as derived in models/small/README.md and tests/reference_hand.rs
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("x.csv");
    std::fs::write(&csv, "1.75, -0.5, 1.0, 1.5\n0,0,0,0\n").unwrap();
    let o = run(&[
        "sim",
        &model("models/small/sparse_4_8_2.json"),
        "-i",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", err(&o));
    assert_eq!(out(&o), "1.6875,-1.4375\n0.125,-0.125\n");
    assert_exact_decimals(&out(&o));

    // tests/fixtures/hand_tanh16.json: 5 inputs straight into a 16-entry tanh table
    // (0.6875, −0.1875, −0.3125, 7.9375, −8) → (0.4375, 0.0, −0.25, 0.9375, −0.96875)
    std::fs::write(&csv, "0.6875,-0.1875,-0.3125,7.9375,-8\n").unwrap();
    let o = run(&[
        "sim",
        &model("tests/fixtures/hand_tanh16.json"),
        "-i",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", err(&o));
    assert_eq!(out(&o), "0.4375,0.0,-0.25,0.9375,-0.96875\n");
}

#[test]
fn sim_prints_wide_fractions_exactly() {
    // A linear layer to Q40.2 (38 fractional bits): the smallest positive value is 2^-38, whose
    // exact decimal has 38 digits after the point. Input Q40.2 raw code 1 → 2^-38, code −3 → −3·2^-38.
    // 2^-38 = 5^38 / 10^38 = 363797880709171295166015625 · 10^-38 (27 digits after 11 zeros).
    let text = r#"{"format": "mlp2rtl.model/1", "name": "wide", "input": {"size": 2, "quant": "Q40.2"},
                   "layers": [{"type": "linear", "name": "id", "quant": "Q40.2"}]}"#;
    let dir = tempfile::tempdir().unwrap();
    let m = dir.path().join("wide.json");
    std::fs::write(&m, text).unwrap();
    let csv = dir.path().join("x.csv");
    std::fs::write(&csv, "1,-3\n").unwrap();
    let o = run(&[
        "sim",
        m.to_str().unwrap(),
        "--raw",
        "-i",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", err(&o));
    assert_eq!(out(&o), "1,-3\n");
    // real inputs: the exact decimals, the first with a trailing zero that the output drops
    std::fs::write(
        &csv,
        "0.000000000003637978807091712951660156250,-0.00000000001091393642127513885498046875\n",
    )
    .unwrap();
    let o = run(&["sim", m.to_str().unwrap(), "-i", csv.to_str().unwrap()]);
    assert!(o.status.success(), "{}", err(&o));
    assert_eq!(
        out(&o),
        "0.00000000000363797880709171295166015625,-0.00000000001091393642127513885498046875\n"
    );
    assert_exact_decimals(&out(&o));
}

#[test]
fn targets_lists_the_zynq7020() {
    let o = run(&["targets"]);
    assert!(o.status.success(), "{}", err(&o));
    let text = out(&o);
    let row = text
        .lines()
        .find(|l| l.contains("xc7z020clg400-1"))
        .unwrap_or_else(|| panic!("xc7z020clg400-1 is listed:\n{text}"));
    let words: Vec<&str> = row.split_whitespace().collect();
    for n in ["53200", "106400", "220", "140"] {
        assert!(
            words.contains(&n),
            "the xc7z020clg400-1 row shows {n}: {row}"
        );
    }
    assert!(
        words.contains(&"zynq7020"),
        "the short name is on the row: {row}"
    );
}

#[test]
fn help_mentions_the_subcommands() {
    let o = run(&["--help"]);
    assert!(o.status.success(), "{}", err(&o));
    let text = out(&o);
    for c in ["check", "sim", "targets", "estimate", "--target"] {
        assert!(text.contains(c), "--help mentions `{c}`:\n{text}");
    }
    // each subcommand has its own help
    let o = run(&["sim", "--help"]);
    assert!(o.status.success(), "{}", err(&o));
    for f in [
        "--input",
        "--raw",
        "--quantize-inputs",
        "--output",
        "--quantize-weights",
    ] {
        assert!(
            out(&o).contains(f),
            "sim --help mentions `{f}`:\n{}",
            out(&o)
        );
    }
}

#[test]
fn usage_errors_are_clap_errors_with_status_2() {
    // the counterpart of the next test: what an unaccepted argument looks like
    let o = run(&["sim", "--no-such-flag"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(err(&o).contains("unexpected argument"), "{}", err(&o));
}

#[test]
fn compile_form_is_accepted_by_the_parser() {
    let dir = tempfile::tempdir().unwrap();
    let dest = dir.path().join("rtl");
    let o = run(&[
        &model("models/cartpole.json"),
        "--target",
        "zynq7020",
        "-o",
        dest.to_str().unwrap(),
    ]);
    let e = err(&o);
    for clap in [
        "unexpected argument",
        "For more information, try '--help'",
        "invalid value",
    ] {
        assert!(!e.contains(clap), "not an argument error ({clap}): {e}");
    }
    assert!(!e.contains("panicked"), "{e}");
    if o.status.success() {
        // hardware generation is there: it wrote something into the output folder
        let n = std::fs::read_dir(&dest)
            .unwrap_or_else(|e| panic!("{}: {e}", dest.display()))
            .count();
        assert!(n > 0, "the output folder {} is empty", dest.display());
    } else {
        // not there yet: a one-paragraph refusal that names the model
        assert!(e.starts_with("error: "), "{e}");
        assert!(e.contains("cartpole.json"), "{e}");
    }
}

/// A reader that goes away (`mlp2rtl ... | head -1`) ends the program quietly: no panic, no
/// message, ended by SIGPIPE as other command-line tools are.
#[cfg(unix)]
#[test]
fn a_closed_pipe_ends_quietly() {
    use std::os::unix::process::ExitStatusExt;
    use std::process::Stdio;
    for args in [
        vec!["check", "models/f1tenth.json"],
        vec![
            "estimate",
            "models/small/tiny_tanh.json",
            "--target",
            "zynq7020",
        ],
        vec!["targets"],
    ] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_mlp2rtl"))
            .current_dir(root())
            .args(&args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // close the reading end before the program writes its first line
        drop(child.stdout.take());
        let o = child.wait_with_output().unwrap();
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(
            !e.contains("panicked") && !e.contains("Broken pipe"),
            "{args:?}: {e}"
        );
        assert!(
            o.status.success() || o.status.signal() == Some(SIGPIPE),
            "{args:?}: {:?} {e}",
            o.status
        );
    }
}

/// The signal number of SIGPIPE on Linux and the BSDs.
#[cfg(unix)]
const SIGPIPE: i32 = 13;
