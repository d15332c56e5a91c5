//! Bad inputs are refused cleanly: exit status 2, one message on stderr that names the file, the
//! layer (index and name) where there is one, the field, and what was expected; no panic; and no
//! output file left behind.
//!
//! Every model here is a small valid model (`BASE`) with one textual mutation, so each test
//! exercises exactly one kind of error.

use std::collections::BTreeSet;
use std::path::Path;
use std::process::{Command, Output};

/// A valid 2-3-1 model: dense (auto accumulator) → tanh table → dense.
const BASE: &str = r#"{
  "format": "mlp2rtl.model/1",
  "name": "base",
  "input": {"size": 2, "quant": "Q8.4", "names": ["a", "b"]},
  "layers": [
    {"type": "dense", "name": "fc1", "units": 3,
     "weight_quant": "Q8.4", "bias_quant": "Q8.4", "accum_quant": "auto",
     "kernel": [[0.5, -1.25, 0.0625], [0.25, 1.0, -2.0]],
     "bias": [0.125, -0.5, 0.0]},
    {"type": "tanh", "name": "fc1_tanh", "quant": "ap_fixed<8,1,AP_RND_CONV,AP_SAT>",
     "table": {"size": 64, "range": 4.0, "quant": "Q10.2"}},
    {"type": "dense", "name": "fc2", "units": 1,
     "weight_quant": "Q8.4", "bias_quant": "Q8.4", "result_quant": "Q10.5",
     "kernel": [[0.75], [-0.5], [1.0]], "bias": [0.25]}
  ],
  "output": {"names": ["y"]}
}
"#;

/// One valid input vector for `BASE` (2 × Q8.4).
const GOOD_CSV: &str = "1.0,2.0\n";

/// `BASE` with `from` (which must occur exactly once) replaced by `to`.
fn mutate(from: &str, to: &str) -> String {
    mutate_text(BASE, from, to)
}

fn mutate_text(text: &str, from: &str, to: &str) -> String {
    assert_eq!(
        text.matches(from).count(),
        1,
        "test bug: `{from}` must occur exactly once in the model text"
    );
    text.replacen(from, to, 1)
}

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_mlp2rtl"));
    c.env_remove("RUST_BACKTRACE");
    c
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("the mlp2rtl binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn files_in(dir: &Path) -> BTreeSet<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect()
}

fn assert_clean_refusal(o: &Output, what: &str, needles: &[&str]) -> String {
    let err = stderr(o);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{what}: expected exit status 2, got {:?}; stderr:\n{err}",
        o.status
    );
    assert!(
        !err.contains("panicked") && !err.contains("RUST_BACKTRACE"),
        "{what}: the refusal must not be a panic; stderr:\n{err}"
    );
    assert!(
        err.starts_with("error: "),
        "{what}: the message should start with `error: `; stderr:\n{err}"
    );
    for n in needles {
        assert!(
            err.contains(n),
            "{what}: stderr should contain `{n}`; stderr:\n{err}"
        );
    }
    err
}

/// Writes `text` as `file` in a fresh directory and runs both `check FILE` and
/// `sim FILE --input in.csv --output out.csv` on it. Both must refuse the model with exit status 2
/// and a message that contains the file name and every one of `needles`; neither may leave a file
/// behind (in particular `out.csv` must not exist). Returns the message of `check`.
fn refused(file: &str, text: &str, needles: &[&str]) -> String {
    refused_with(file, text, &[], needles)
}

fn refused_with(file: &str, text: &str, flags: &[&str], needles: &[&str]) -> String {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join(file);
    std::fs::write(&model, text).unwrap();
    let csv = dir.path().join("in.csv");
    std::fs::write(&csv, GOOD_CSV).unwrap();
    let out = dir.path().join("out.csv");
    let model_s = model.to_str().unwrap();

    let mut all: Vec<&str> = vec![file];
    all.extend_from_slice(needles);

    let mut args = vec!["check"];
    args.extend_from_slice(flags);
    args.push(model_s);
    let o = run(&args);
    let err = assert_clean_refusal(&o, &format!("check {file}"), &all);
    assert!(
        stdout(&o).is_empty(),
        "check {file}: nothing should be printed on stdout for a refused model, got:\n{}",
        stdout(&o)
    );

    let mut args = vec!["sim"];
    args.extend_from_slice(flags);
    args.extend_from_slice(&[
        model_s,
        "--input",
        csv.to_str().unwrap(),
        "--output",
        out.to_str().unwrap(),
    ]);
    let o = run(&args);
    assert_clean_refusal(&o, &format!("sim {file}"), &all);
    assert!(
        !out.exists(),
        "sim {file}: {} must not exist after a failure",
        out.display()
    );
    assert_eq!(
        files_in(dir.path()),
        [file.to_string(), "in.csv".to_string()]
            .into_iter()
            .collect(),
        "{file}: a refused model must leave no file behind"
    );
    err
}

/// Runs `sim` on `BASE` with the given CSV text; the refusal must name the CSV file and contain
/// every one of `needles`, and `--output` must not be created.
fn csv_refused(csv_name: &str, csv_text: &str, needles: &[&str]) -> String {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("model.json");
    std::fs::write(&model, BASE).unwrap();
    let csv = dir.path().join(csv_name);
    std::fs::write(&csv, csv_text).unwrap();
    let out = dir.path().join("out.csv");
    let o = run(&[
        "sim",
        model.to_str().unwrap(),
        "--input",
        csv.to_str().unwrap(),
        "--output",
        out.to_str().unwrap(),
    ]);
    let mut all: Vec<&str> = vec![csv_name];
    all.extend_from_slice(needles);
    let err = assert_clean_refusal(&o, &format!("sim on {csv_name}"), &all);
    assert!(
        !out.exists(),
        "{} must not exist after a failure",
        out.display()
    );
    assert_eq!(
        files_in(dir.path()),
        ["model.json".to_string(), csv_name.to_string()]
            .into_iter()
            .collect(),
        "{csv_name}: a refused vector file must leave no file behind"
    );
    err
}

// ---------------------------------------------------------------------------------------------
// the base model itself

#[test]
fn base_model_is_valid() {
    // Guards every other test: each one fails only because of its own mutation.
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("base.json");
    std::fs::write(&model, BASE).unwrap();
    let o = run(&["check", model.to_str().unwrap()]);
    assert!(o.status.success(), "BASE must be valid: {}", stderr(&o));
    let out = stdout(&o);
    for n in ["fc1", "fc1_tanh", "fc2"] {
        assert!(out.contains(n), "check lists layer {n}:\n{out}");
    }
}

// ---------------------------------------------------------------------------------------------
// document level

#[test]
fn invalid_json_names_line_and_column() {
    let text = mutate(r#""units": 3,"#, r#""units": 3,,"#);
    // the stray comma: line and 1-based column of the second ','
    let (line_no, line) = text
        .lines()
        .enumerate()
        .find(|(_, l)| l.contains(",,"))
        .unwrap();
    let col = line.find(",,").unwrap() + 2;
    let err = refused(
        "syntax.json",
        &text,
        &[
            "JSON",
            &format!("line {}", line_no + 1),
            &format!("column {col}"),
        ],
    );
    assert!(
        err.contains(&format!("line {} column {col}", line_no + 1)),
        "{err}"
    );
}

#[test]
fn text_that_is_not_json_with_wide_characters_is_refused() {
    // a Markdown file with a minus sign (3 bytes in UTF-8) once made the search for bare NaN
    // literals slice the text inside a character; the literal is named where it sits
    refused(
        "notes.json",
        "# Models\n\nweights in \u{2212}1..1, NaN never\n",
        &["`NaN` at line 3 column 21"],
    );
}

#[test]
fn bare_nan_is_invalid_json() {
    // NaN without quotes is not JSON at all
    let text = mutate("0.0625", "NaN");
    refused("bare_nan.json", &text, &["JSON", "line 8", "column"]);
}

#[test]
fn bare_non_finite_literals_are_named_where_they_sit() {
    // what Python's json.dump writes for numpy NaN / inf, in a kernel and in a bias
    let text = mutate("-1.25", "NaN");
    refused(
        "nan_kernel.json",
        &text,
        &[
            "`NaN`",
            "layer 0 (`fc1`)",
            "field `kernel`",
            "row 0, column 1",
            "line 8",
            "finite",
        ],
    );
    let text = mutate("[0.125, -0.5, 0.0]", "[0.125, -Infinity, 0.0]");
    refused(
        "inf_bias.json",
        &text,
        &[
            "`-Infinity`",
            "layer 0 (`fc1`)",
            "field `bias`",
            "element 1",
        ],
    );
    // inside a string it is just text: a model named NaN is fine
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("nan_name.json");
    std::fs::write(&p, mutate("\"name\": \"base\"", "\"name\": \"NaN\"")).unwrap();
    let o = bin().args(["check", p.to_str().unwrap()]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn a_top_level_that_is_not_an_object_is_named() {
    for (file, text, what) in [
        ("array.json", "[1, 2, 3]", "an array"),
        ("number.json", "42", "a number"),
        ("string.json", "\"model\"", "a string"),
    ] {
        refused(
            file,
            text,
            &[
                what,
                "JSON object",
                "`format`",
                "`name`",
                "`input`",
                "`layers`",
            ],
        );
    }
}

#[test]
fn unknown_format_version() {
    let text = mutate("mlp2rtl.model/1", "mlp2rtl.model/2");
    refused(
        "version.json",
        &text,
        &["format", "mlp2rtl.model/2", "mlp2rtl.model/1"],
    );
}

#[test]
fn unknown_layer_type() {
    let text = mutate(r#""type": "tanh""#, r#""type": "tanhh""#);
    refused(
        "type.json",
        &text,
        &[
            "layer 1", "fc1_tanh", "type", "tanhh", "dense", "sigmoid", "relu",
        ],
    );
}

#[test]
fn unknown_field_on_a_layer() {
    // a field no layer type has
    let text = mutate(r#""units": 3,"#, r#""units": 3, "unitz": 1,"#);
    refused("unknown_field.json", &text, &["layer 0", "fc1", "unitz"]);
}

#[test]
fn field_of_another_layer_type() {
    // `units` exists, but not on a tanh layer
    let text = mutate(
        r#""name": "fc1_tanh","#,
        r#""name": "fc1_tanh", "units": 3,"#,
    );
    refused(
        "wrong_field.json",
        &text,
        &["layer 1", "fc1_tanh", "units", "tanh", "quant", "table"],
    );
}

#[test]
fn missing_input() {
    let text = mutate(
        r#"  "input": {"size": 2, "quant": "Q8.4", "names": ["a", "b"]},
"#,
        "",
    );
    refused("no_input.json", &text, &["missing", "`input`"]);
}

#[test]
fn empty_layer_list() {
    let start = BASE.find(r#""layers": ["#).unwrap() + r#""layers": ["#.len();
    let end = BASE
        .find(
            r#"  ],
  "output""#,
        )
        .unwrap();
    let text = format!("{}{}", &BASE[..start], &BASE[end..]);
    assert!(text.contains(r#""layers": [  ]"#), "{text}");
    let text = mutate_text(&text, r#""output": {"names": ["y"]}"#, r#""output": {}"#);
    refused("empty_layers.json", &text, &["layers", "empty"]);
}

// ---------------------------------------------------------------------------------------------
// shapes

const KERNEL1: &str = "[[0.5, -1.25, 0.0625], [0.25, 1.0, -2.0]]";

#[test]
fn kernel_with_too_few_rows() {
    let text = mutate(KERNEL1, "[[0.5, -1.25, 0.0625]]");
    let err = refused(
        "rows.json",
        &text,
        &["layer 0", "fc1", "kernel", "2 inputs", "[2][3]"],
    );
    assert!(
        !err.contains("transposed"),
        "not a transposed kernel: {err}"
    );
}

#[test]
fn kernel_row_with_too_few_columns() {
    let text = mutate(KERNEL1, "[[0.5, -1.25, 0.0625], [0.25, 1.0]]");
    refused(
        "columns.json",
        &text,
        &["layer 0", "fc1", "kernel", "row 1", "3 units", "[2][3]"],
    );
}

#[test]
fn transposed_kernel_is_recognised() {
    // [units][inputs] instead of Keras' [inputs][units]
    let text = mutate(KERNEL1, "[[0.5, 0.25], [-1.25, 1.0], [0.0625, -2.0]]");
    refused(
        "transposed.json",
        &text,
        &[
            "layer 0",
            "fc1",
            "kernel",
            "[2][3]",
            "transposed",
            "[inputs][units]",
        ],
    );
}

#[test]
fn bias_of_wrong_length() {
    let text = mutate("[0.125, -0.5, 0.0]", "[0.125, -0.5]");
    refused(
        "bias_len.json",
        &text,
        &["layer 0", "fc1", "bias", "2 values", "3 units"],
    );
}

#[test]
fn units_zero() {
    let text = mutate(r#""units": 3,"#, r#""units": 0,"#);
    refused(
        "units0.json",
        &text,
        &["layer 0", "fc1", "units", "positive integer", "0"],
    );
}

#[test]
fn units_negative() {
    let text = mutate(r#""units": 3,"#, r#""units": -3,"#);
    refused(
        "units_neg.json",
        &text,
        &["layer 0", "fc1", "units", "positive integer", "-3"],
    );
}

#[test]
fn input_size_zero() {
    let text = mutate(r#""size": 2,"#, r#""size": 0,"#);
    refused("size0.json", &text, &["input.size", "positive integer"]);
}

// ---------------------------------------------------------------------------------------------
// values

#[test]
fn weight_off_the_grid_shows_the_two_nearest_values() {
    // 0.3 · 16 = 4.8: between 4/16 = 0.25 and 5/16 = 0.3125
    let text = mutate("0.0625", "0.3");
    refused(
        "off_grid.json",
        &text,
        &[
            "layer 0",
            "fc1",
            "kernel",
            "row 0, column 2",
            "0.3",
            "Q8.4",
            "0.25",
            "0.3125",
            "--quantize-weights",
        ],
    );
}

#[test]
fn weight_off_the_grid_by_one_part_in_10_to_25() {
    // a double would round this to 0.0625; the decimal text is what counts
    let text = mutate("0.0625", "0.0625000000000000000000001");
    refused(
        "nearly.json",
        &text,
        &["layer 0", "fc1", "row 0, column 2", "0.0625", "0.125"],
    );
}

#[test]
fn weight_out_of_range_names_the_range() {
    // Q8.4 holds [-8, 7.9375]
    let text = mutate("-2.0]", "9.0]");
    refused(
        "out_of_range.json",
        &text,
        &[
            "layer 0",
            "fc1",
            "kernel",
            "row 1, column 2",
            "9.0",
            "range",
            "Q8.4",
            "-8.0",
            "7.9375",
        ],
    );
}

#[test]
fn bias_out_of_range() {
    let text = mutate("[0.25]", "[-8.5]");
    refused(
        "bias_range.json",
        &text,
        &["layer 2", "fc2", "bias", "-8.5", "range", "-8.0", "7.9375"],
    );
}

#[test]
fn nan_given_as_a_string() {
    let text = mutate("0.0625", r#""NaN""#);
    refused(
        "nan.json",
        &text,
        &[
            "layer 0",
            "fc1",
            "kernel",
            "row 0, column 2",
            "NaN",
            "finite",
        ],
    );
}

#[test]
fn infinities_given_as_strings() {
    for (i, inf) in ["inf", "-Infinity", "+inf"].iter().enumerate() {
        let text = mutate("0.0625", &format!("\"{inf}\""));
        refused(
            &format!("inf{i}.json"),
            &text,
            &["layer 0", "fc1", "row 0, column 2", inf, "finite"],
        );
    }
}

#[test]
fn huge_exponent_is_out_of_range() {
    // 1e400 is beyond any double, but it is a finite number: too large for Q8.4
    let text = mutate("0.0625", "1e400");
    let err = refused(
        "huge.json",
        &text,
        &["layer 0", "fc1", "row 0, column 2", "range", "7.9375"],
    );
    assert!(
        err.contains("1e400") || err.contains("1e+400"),
        "names the value: {err}"
    );
}

#[test]
fn exponent_beyond_2000_is_still_a_finite_number() {
    // 1e3000 is finite; it is out of Q8.4's range, and --quantize-weights saturates it
    let text = mutate("0.0625", "1e3000");
    let err = refused(
        "huger.json",
        &text,
        &["layer 0", "fc1", "row 0, column 2", "range"],
    );
    assert!(
        !err.contains("not a finite number"),
        "1e3000 is finite: {err}"
    );
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("huger.json");
    std::fs::write(&model, &text).unwrap();
    let o = run(&["check", "--quantize-weights", model.to_str().unwrap()]);
    assert!(
        o.status.success(),
        "--quantize-weights saturates 1e3000 to 7.9375: {}",
        stderr(&o)
    );
    assert!(stderr(&o).contains("7.9375"), "{}", stderr(&o));
}

#[test]
fn tiny_exponent_is_off_the_grid() {
    // 1e-400 lies strictly between the codes 0 and 1 of Q8.4
    let text = mutate("0.0625", "1e-400");
    refused(
        "tiny.json",
        &text,
        &["layer 0", "fc1", "row 0, column 2", "0.0", "0.0625"],
    );
}

#[test]
fn quantize_weights_accepts_the_same_file_and_reports_the_change() {
    // 0.3 → 0.3125 (0.3 · 16 = 4.8 rounds to 5): the change is exactly 0.0125
    let text = mutate("0.0625", "0.3");
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("q.json");
    std::fs::write(&model, &text).unwrap();
    let o = run(&["check", "--quantize-weights", model.to_str().unwrap()]);
    let err = stderr(&o);
    assert!(
        o.status.success(),
        "accepted with --quantize-weights: {err}"
    );
    assert!(stdout(&o).contains("fc1"), "{}", stdout(&o));
    for n in [
        "largest change",
        "layer 0",
        "fc1",
        "row 0, column 2",
        "0.3",
        "0.3125",
    ] {
        assert!(err.contains(n), "stderr should contain `{n}`: {err}");
    }

    // sim uses the rounded weight: x = (4, 0)
    // fc1: u0 = 0.5·4 + 0.125 = 2.125, u1 = −1.25·4 − 0.5 = −5.5, u2 = 0.3125·4 = 1.25
    // (with the other neighbour 0.25, u2 would be 1.0: a different table entry).
    // table N = 64, R = 4: index = trunc(8x) + 32 → (17+32, clamp(−44+32) = 0, 10+32) = (49, 0, 42)
    // entries floor(256·tanh((k−32)/8))/256: tanh(2.125) = 0.97187 → 248.80 → 248;
    //   tanh(−4) = −0.99933 → −255.83 → −256; tanh(1.25) = 0.84828 → 217.16 → 217
    // to ap_fixed<8,1,AP_RND_CONV,AP_SAT> (step 1/128): 124 → 0.96875; −128 → −1.0;
    //   108.5 → tie to even 108 → 0.84375
    // fc2 = 0.75·0.96875 − 0.5·(−1) + 1·0.84375 + 0.25 = 2.3203125 → Q10.5 trn: 74.25 → 74 → 2.3125
    let csv = dir.path().join("x.csv");
    std::fs::write(&csv, "4,0\n").unwrap();
    let o = run(&[
        "sim",
        "--quantize-weights",
        model.to_str().unwrap(),
        "--input",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(stdout(&o), "2.3125\n");

    // the change as an exact decimal (it is 0.0125 exactly, not a binary approximation)
    assert!(
        err.contains("0.0125"),
        "the change 0.3125 − 0.3 = 0.0125: {err}"
    );
}

#[test]
fn quantize_weights_reports_the_largest_of_several_changes() {
    // changes: 0.3 → 0.3125 (0.0125), 0.51 → 0.5 (0.01), 9.0 → 7.9375 (saturated, 1.0625)
    let text = mutate(KERNEL1, "[[0.5, -1.25, 0.3], [0.25, 0.51, 9.0]]");
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("q3.json");
    std::fs::write(&model, &text).unwrap();
    let o = run(&["check", "--quantize-weights", model.to_str().unwrap()]);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    for n in [
        "largest change",
        "row 1, column 2",
        "9.0",
        "7.9375",
        "1.0625",
    ] {
        assert!(err.contains(n), "stderr should contain `{n}`: {err}");
    }
    // without the flag the first bad value is refused
    refused("q3.json", &text, &["row 0, column 2", "0.3"]);
}

// ---------------------------------------------------------------------------------------------
// formats

const WQ: &str = r#""weight_quant": "Q8.4", "bias_quant": "Q8.4", "accum_quant""#;

fn with_weight_quant(q: &str) -> String {
    mutate(
        WQ,
        &format!(r#""weight_quant": {q}, "bias_quant": "Q8.4", "accum_quant""#),
    )
}

#[test]
fn format_of_zero_bits() {
    refused(
        "q0.json",
        &with_weight_quant(r#""Q0.0""#),
        &["layer 0", "fc1", "weight_quant", "1 bit"],
    );
    refused(
        "q0obj.json",
        &with_weight_quant(r#"{"bits": 0, "integer": 0}"#),
        &["layer 0", "fc1", "weight_quant", "1 bit"],
    );
}

#[test]
fn format_of_65_bits() {
    refused(
        "q65.json",
        &with_weight_quant(r#""Q65.4""#),
        &["layer 0", "fc1", "weight_quant", "65", "64"],
    );
    refused(
        "ap65.json",
        &with_weight_quant(r#""ap_fixed<65,4>""#),
        &["layer 0", "fc1", "weight_quant", "65", "64"],
    );
}

#[test]
fn five_parameter_ap_fixed() {
    refused(
        "ap5.json",
        &with_weight_quant(r#""ap_fixed<8,4,AP_RND,AP_SAT,2>""#),
        &[
            "layer 0",
            "fc1",
            "weight_quant",
            "ap_fixed<8,4,AP_RND,AP_SAT,2>",
            "saturation bits",
            "not supported",
        ],
    );
}

#[test]
fn unparsable_format() {
    refused(
        "q14.json",
        &with_weight_quant(r#""Q14""#),
        &["layer 0", "fc1", "weight_quant", "Q14", "Q14.4"],
    );
}

#[test]
fn missing_weight_quant() {
    let text = mutate(WQ, r#""bias_quant": "Q8.4", "accum_quant""#);
    refused("no_wq.json", &text, &["layer 0", "fc1", "weight_quant"]);
}

#[test]
fn missing_bias_quant_with_a_bias() {
    let text = mutate(WQ, r#""weight_quant": "Q8.4", "accum_quant""#);
    refused(
        "no_bq.json",
        &text,
        &["layer 0", "fc1", "bias_quant", "bias"],
    );
}

#[test]
fn bias_given_with_use_bias_false() {
    let text = mutate(
        r#""accum_quant": "auto""#,
        r#""accum_quant": "auto", "use_bias": false"#,
    );
    refused(
        "use_bias.json",
        &text,
        &["layer 0", "fc1", "use_bias", "false", "bias"],
    );
}

#[test]
fn saturating_accumulator_is_refused() {
    let text = mutate(
        r#""accum_quant": "auto""#,
        r#""accum_quant": "ap_fixed<16,8,AP_TRN,AP_SAT>""#,
    );
    refused(
        "acc_sat.json",
        &text,
        &["layer 0", "fc1", "accum_quant", "trn", "wrap", "Q16.8"],
    );
    let text = mutate(
        r#""accum_quant": "auto""#,
        r#""accum_quant": {"bits": 16, "integer": 8, "overflow": "sat"}"#,
    );
    refused(
        "acc_sat_obj.json",
        &text,
        &["layer 0", "fc1", "accum_quant", "wrap"],
    );
}

#[test]
fn tanh_without_quant() {
    let text = mutate(r#""quant": "ap_fixed<8,1,AP_RND_CONV,AP_SAT>","#, "");
    refused(
        "tanh_quant.json",
        &text,
        &["layer 1", "fc1_tanh", "quant", "tanh"],
    );
}

#[test]
fn table_size_not_a_power_of_two() {
    let text = mutate(r#""size": 64"#, r#""size": 48"#);
    refused(
        "table_size.json",
        &text,
        &["layer 1", "fc1_tanh", "table.size", "48", "power of two"],
    );
}

#[test]
fn table_range_not_a_power_of_two() {
    let text = mutate(r#""range": 4.0"#, r#""range": 3.0"#);
    refused(
        "table_range.json",
        &text,
        &["layer 1", "fc1_tanh", "table.range", "3.0", "power of two"],
    );
}

// ---------------------------------------------------------------------------------------------
// names

/// Renames layer 2 (`fc2`) and checks the refusal names layer 2, the field and the name.
fn bad_layer_name(file: &str, name_json: &str, shown: &str, words: &[&str]) {
    let text = mutate(r#""name": "fc2""#, &format!(r#""name": {name_json}"#));
    let mut needles = vec!["layer 2", "name", shown];
    needles.extend_from_slice(words);
    refused(file, &text, &needles);
}

#[test]
fn duplicate_layer_names_ignoring_case() {
    bad_layer_name(
        "dup.json",
        r#""FC1""#,
        "FC1",
        &["already used by layer 0 (`fc1`)", "case"],
    );
    bad_layer_name(
        "dup2.json",
        r#""Fc1_Tanh""#,
        "Fc1_Tanh",
        &["already used by layer 1 (`fc1_tanh`)", "case"],
    );
}

#[test]
fn name_with_a_space() {
    bad_layer_name(
        "space.json",
        r#""fc 2""#,
        "fc 2",
        &["[A-Za-z][A-Za-z0-9_]*"],
    );
}

#[test]
fn name_starting_with_a_digit() {
    bad_layer_name("digit.json", r#""2fc""#, "2fc", &["start with a letter"]);
}

#[test]
fn verilog_keyword_module() {
    bad_layer_name("module.json", r#""module""#, "module", &["keyword"]);
}

#[test]
fn c_keyword_int() {
    bad_layer_name("int.json", r#""int""#, "int", &["keyword"]);
}

#[test]
fn systemverilog_keyword_logic() {
    bad_layer_name("logic.json", r#""logic""#, "logic", &["keyword"]);
}

#[test]
fn tcl_command_substitution() {
    bad_layer_name(
        "tcl.json",
        r#""[exec rm -rf /]""#,
        "[exec rm -rf /]",
        &["[A-Za-z]"],
    );
}

#[test]
fn name_of_65_characters() {
    let long = format!("a{}", "b".repeat(64));
    assert_eq!(long.len(), 65);
    bad_layer_name(
        "long.json",
        &format!("\"{long}\""),
        &long[..64],
        &["64 characters"],
    );
    // 64 characters are fine
    let ok = mutate(r#""name": "fc2""#, &format!(r#""name": "{}""#, &long[..64]));
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("ok64.json");
    std::fs::write(&p, ok).unwrap();
    let o = run(&["check", p.to_str().unwrap()]);
    assert!(
        o.status.success(),
        "a 64-character name is legal: {}",
        stderr(&o)
    );
}

#[test]
fn unicode_name() {
    bad_layer_name(
        "unicode.json",
        r#""fcé""#,
        "fcé",
        &["é", "[A-Za-z][A-Za-z0-9_]*"],
    );
    bad_layer_name(
        "cyrillic.json",
        r#""fс2""#,
        "fс2",
        &["[A-Za-z][A-Za-z0-9_]*"],
    );
}

#[test]
fn illegal_model_name() {
    let text = mutate(r#""name": "base""#, r#""name": "endmodule""#);
    refused("model_name.json", &text, &["name", "endmodule", "keyword"]);
}

#[test]
fn duplicate_input_names() {
    let text = mutate(r#"["a", "b"]"#, r#"["a", "A"]"#);
    refused(
        "dup_in.json",
        &text,
        &["input.names", "\"A\"", "twice", "case"],
    );
}

#[test]
fn illegal_input_name() {
    let text = mutate(r#"["a", "b"]"#, r#"["a", "reg"]"#);
    refused("in_name.json", &text, &["input.names", "reg", "keyword"]);
}

#[test]
fn input_names_of_wrong_count() {
    let text = mutate(r#"["a", "b"]"#, r#"["a"]"#);
    refused(
        "in_count.json",
        &text,
        &["input.names", "1 names", "2 values"],
    );
}

// ---------------------------------------------------------------------------------------------
// CSV vectors

#[test]
fn csv_vector_of_wrong_length_names_the_line() {
    // line 2 is blank; line 3 has one value
    csv_refused(
        "short.csv",
        "1.0, 2.0\r\n\r\n0.5\r\n1.0,1.0\r\n",
        &["line 3", "1 value(s)", "2"],
    );
    csv_refused("long.csv", "1.0,2.0,3.0\n", &["line 1", "3 value(s)", "2"]);
}

#[test]
fn csv_value_not_representable_shows_the_nearest_values() {
    csv_refused(
        "inexact.csv",
        "1.0, 2.0\r\n\r\n 0.3 , 1\r\n",
        &[
            "line 3",
            "0.3",
            "Q8.4",
            "0.25",
            "0.3125",
            "--quantize-inputs",
        ],
    );
}

#[test]
fn csv_value_out_of_range() {
    csv_refused(
        "range.csv",
        "9.0,0\n",
        &["line 1", "9.0", "range", "-8.0", "7.9375"],
    );
}

#[test]
fn csv_value_not_a_number() {
    csv_refused("nan.csv", "1.0,abc\n", &["line 1", "abc"]);
}

#[test]
fn csv_raw_code_out_of_range() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("model.json");
    std::fs::write(&model, BASE).unwrap();
    let csv = dir.path().join("raw.csv");
    std::fs::write(&csv, "0,0\n128,0\n").unwrap();
    let out = dir.path().join("out.csv");
    let o = run(&[
        "sim",
        "--raw",
        model.to_str().unwrap(),
        "--input",
        csv.to_str().unwrap(),
        "--output",
        out.to_str().unwrap(),
    ]);
    assert_clean_refusal(&o, "raw 128", &["raw.csv", "line 2", "128", "-128", "127"]);
    assert!(!out.exists());
}

#[test]
fn quantize_inputs_accepts_inexact_values() {
    // 0.3 → rnd_conv → 0.3125 (0.3 · 16 = 4.8 → 5); 9.0 → saturates to 7.9375
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("tiny.json");
    let tiny = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/small/tiny_2_2_1.json");
    std::fs::copy(&tiny, &model).unwrap();
    let csv = dir.path().join("inexact.csv");
    std::fs::write(&csv, "1.0, 2.0\r\n\r\n 0.3 , 1\r\n").unwrap();
    let o = run(&[
        "sim",
        "--quantize-inputs",
        model.to_str().unwrap(),
        "--input",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // tiny_2_2_1: fc1 = (0.5a + 0.25b + 0.125, −1.25a + b − 0.5), relu → UQ8.4 trn sat,
    // fc2 = 0.75·r0 − 0.5·r1 + 0.25 → Q10.5 trn.
    // (1, 2): fc1 = (1.125, 0.25) → fc2 = 0.84375 − 0.125 + 0.25 = 0.96875
    // (0.3125, 1): fc1 = (0.53125, 0.109375) → relu trn: (8.5 → 8, 1.75 → 1)/16 = (0.5, 0.0625)
    //   → fc2 = 0.375 − 0.03125 + 0.25 = 0.59375 (= 19/32, exact in Q10.5)
    assert_eq!(stdout(&o), "0.96875\n0.59375\n");

    // the same file without the flag is refused
    let o = run(&[
        "sim",
        model.to_str().unwrap(),
        "--input",
        csv.to_str().unwrap(),
    ]);
    assert_clean_refusal(
        &o,
        "without --quantize-inputs",
        &["inexact.csv", "line 3", "0.3"],
    );

    // saturation: 9.0 → 7.9375, −9 → −8: the README's (7.9375, −8) example gives 1.78125
    std::fs::write(&csv, "9.0,-9\n").unwrap();
    let o = run(&[
        "sim",
        "--quantize-inputs",
        model.to_str().unwrap(),
        "--input",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(stdout(&o), "1.78125\n");
}

#[test]
fn missing_model_file() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("does_not_exist.json");
    let o = run(&["check", p.to_str().unwrap()]);
    assert_clean_refusal(&o, "missing file", &["does_not_exist.json"]);
}

/// A network far beyond the device is refused before any design is built: exit 2, naming the
/// LUTs its weights need, the budget, and that no listed device is big enough.
#[test]
fn a_model_far_too_big_is_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("huge.json");
    // 256 inputs, 1024 units of 8-bit weights, every weight non-zero and varying
    let mut rng = 0x2545f4914f6cdd1du64;
    let mut next = || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        (rng % 255) as i64 - 127
    };
    let kernel: Vec<Vec<i64>> = (0..256)
        .map(|_| {
            (0..1024)
                .map(|_| match next() {
                    0 => 1,
                    v => v,
                })
                .collect()
        })
        .collect();
    let doc = serde_json::json!({
        "format": "mlp2rtl.model/1",
        "name": "huge",
        "input": {"size": 256, "quant": "Q16.6"},
        "layers": [{"type": "dense", "name": "fc1", "units": 1024, "weight_quant": "Q8.1",
            "bias_quant": "Q8.1", "accum_quant": "auto", "result_quant": "Q16.6",
            "kernel_raw": kernel, "bias_raw": vec![0; 1024]}]
    });
    std::fs::write(&p, doc.to_string()).unwrap();
    let o = bin()
        .args(["estimate", p.to_str().unwrap(), "--target", "zynq7020"])
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{e}");
    for needle in [
        "huge.json",
        "does not fit",
        "LUTs",
        "lut=26600",
        "262144 non-zero weights",
    ] {
        assert!(e.contains(needle), "`{needle}` missing: {e}");
    }
    // the lower bound's message, not the search's: refused before any design was priced
    assert!(!e.contains("smallest design found"), "{e}");
    // on a budget of the whole device it is still too big, and the zu3eg is named or none is
    let o = bin()
        .args(["estimate", p.to_str().unwrap(), "--target", "zynq7010"])
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("zu3eg") || e.contains("no device"), "{e}");
}

// ---------------------------------------------------------------------------------------------
// per-element formats (docs/model-format.md)

#[test]
fn per_element_array_of_the_wrong_length_is_named() {
    let t = mutate(
        r#""quant": "Q8.4", "names""#,
        r#""quant": ["Q8.4", "Q6.2", "Q4.1"], "names""#,
    );
    refused(
        "len.json",
        &t,
        &["input.quant", "3 per-element formats", "2 elements"],
    );
}

#[test]
fn per_element_bad_format_names_its_index() {
    let t = mutate(
        r#""quant": "Q8.4", "names""#,
        r#""quant": ["Q8.4", "Q99.1"], "names""#,
    );
    refused("idx.json", &t, &["input.quant[1]", "Q99.1"]);
}

#[test]
fn zero_bits_only_inside_an_array() {
    let t = mutate(r#""quant": "Q8.4", "names""#, r#""quant": "Q0.0", "names""#);
    refused(
        "zero.json",
        &t,
        &["input.quant", "0 bits", "per-element array"],
    );
}

#[test]
fn every_element_zero_bits_is_refused() {
    let t = mutate(
        r#""quant": "Q8.4", "names""#,
        r#""quant": ["Q0.0", "UQ0.0"], "names""#,
    );
    refused(
        "allzero.json",
        &t,
        &["input.quant", "every element is 0 bits"],
    );
}

#[test]
fn per_element_exact_tanh_is_refused_with_the_way_out() {
    let t = mutate(
        r#""quant": "ap_fixed<8,1,AP_RND_CONV,AP_SAT>",
     "table": {"size": 64, "range": 4.0, "quant": "Q10.2"}"#,
        r#""quant": ["Q8.1", "Q6.1", "Q4.1"]"#,
    );
    refused(
        "exact.json",
        &t,
        &["fc1_tanh", "quant", "exact tanh", "table"],
    );
}

#[test]
fn per_element_formats_too_wide_together_are_refused() {
    let t = mutate(
        r#""quant": "Q8.4", "names""#,
        r#""quant": ["Q64.64", "Q64.0"], "names""#,
    );
    refused("wide.json", &t, &["input.quant", "more than 64 bits"]);
}

#[test]
fn per_element_inputs_are_checked_in_their_own_format() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("m.json");
    let t = mutate(
        r#""quant": "Q8.4", "names""#,
        r#""quant": ["Q8.4", ["Q0.0"][0]], "names""#,
    );
    let t = t.replace(r#"["Q8.4", ["Q0.0"][0]]"#, r#"["Q8.4", "UQ4.1"]"#);
    std::fs::write(&model, &t).unwrap();
    let m = model.to_str().unwrap();
    let csv = dir.path().join("x.csv");
    // 2.5 is a value of Q8.4 (the layer-wide format) but not of UQ4.1 ([0, 1.875])
    std::fs::write(&csv, "1.0,2.5\n").unwrap();
    let o = run(&["sim", m, "--input", csv.to_str().unwrap()]);
    assert_clean_refusal(&o, "sim", &["x.csv", "value 2", "UQ4.1"]);
    // a raw code of the layer-wide format that is off the element's grid
    std::fs::write(&csv, "16,1\n").unwrap();
    let o = run(&["sim", m, "--input", csv.to_str().unwrap(), "--raw"]);
    assert_clean_refusal(
        &o,
        "sim --raw",
        &["x.csv", "value 2", "not a value", "UQ4.1"],
    );
    // and a good vector runs: 1.0 and 1.5 (raw 16 and 24 of the layer-wide Q8.4)
    std::fs::write(&csv, "1.0,1.5\n").unwrap();
    let a = run(&["sim", m, "--input", csv.to_str().unwrap()]);
    std::fs::write(&csv, "16,24\n").unwrap();
    let b = run(&["sim", m, "--input", csv.to_str().unwrap(), "--raw"]);
    assert!(
        a.status.success() && b.status.success(),
        "{}{}",
        stderr(&a),
        stderr(&b)
    );
    // the same vector: -0.0625 is code -2 of the output Q10.5
    assert_eq!((stdout(&a).trim(), stdout(&b).trim()), ("-0.0625", "-2"));
}

#[test]
fn argmax_takes_no_format() {
    let t = mutate(
        r#"{"type": "dense", "name": "fc2", "units": 1,"#,
        r#"{"type": "argmax", "name": "cls", "quant": "Q8.0"}, {"type": "dense", "name": "fc2", "units": 1,"#,
    );
    refused(
        "am.json",
        &t,
        &["cls", "argmax", "`quant`", "none besides type and name"],
    );
}

/// A softmax's fields are checked: each bad one named with the layer and what is allowed.
#[test]
fn softmax_fields_are_checked() {
    let at = r#"{"type": "dense", "name": "fc2", "units": 1,"#;
    let cases: &[(&str, &[&str])] = &[
        (r#""name": "sm""#, &["sm", "`quant`", "needs `quant`"]),
        (
            r#""name": "sm", "quant": "Q16.6", "implementation": "legacy""#,
            &["sm", "implementation", "legacy", "not supported"],
        ),
        (
            r#""name": "sm", "quant": "Q16.6", "implementation": "fast""#,
            &["implementation", "\"stable\" or \"latency\""],
        ),
        (
            r#""name": "sm", "quant": "Q16.6", "table_size": 1000"#,
            &["table_size", "power of two"],
        ),
        // the input ap_fixed<8,1> gives distances of ap_ufixed<7,0>: at most 128 entries
        (
            r#""name": "sm", "quant": "Q16.6", "exp_table_size": 512"#,
            &["exp_table_size", "512", "128"],
        ),
        (
            r#""name": "sm", "quant": "Q16.6", "exp_scale": 0"#,
            &["exp_scale", "non-zero"],
        ),
        (
            r#""name": "sm", "quant": "Q16.6", "accum_quant": "auto""#,
            &["accum_quant", "auto"],
        ),
        (
            r#""name": "sm", "quant": "Q16.6", "implementation": "latency", "inp_norm_quant": "UQ8.2""#,
            &["inp_norm_quant", "latency"],
        ),
        (
            r#""name": "sm", "quant": "Q16.6", "table": "hls4ml""#,
            &["sm", "`table`", "exp_table_size"],
        ),
        (
            r#""name": "sm", "quant": ["Q16.6", "Q16.6", "Q16.6"]"#,
            &["sm", "`quant`", "one output format"],
        ),
    ];
    for (i, (fields, needles)) in cases.iter().enumerate() {
        let t = mutate(at, &format!(r#"{{"type": "softmax", {fields}}}, {at}"#));
        refused(&format!("sm{i}.json"), &t, needles);
    }
    // and the same layer with valid fields loads
    let ok = mutate(
        at,
        &format!(
            r#"{{"type": "softmax", "name": "sm", "quant": "Q16.6", "table_size": 64}}, {at}"#
        ),
    );
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("ok.json");
    std::fs::write(&p, ok).unwrap();
    let o = run(&["check", p.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
}
