//! Every emitted design passes `verilator --lint-only -Wall` (no waivers), has no latches and
//! synthesizes with Yosys `synth_xilinx`; the interpreter equals the reference on random models;
//! nasty legal names never break the generated text.

mod common;
use mlp2rtl::CompileOptions;
use mlp2rtl::model::{LoadOptions, load_file, load_str};
use std::path::Path;
use std::process::Command;

use common::tool;

fn hw(budget: Option<&str>) -> CompileOptions {
    common::compile_options("zynq7020", budget)
}

fn lint(dir: &Path, top: &str) {
    common::verilator_lint(&common::verilog_files(dir), top);
}

fn synth(dir: &Path, top: &str) -> String {
    common::yosys_synth(&common::verilog_files(dir), top, "-noiopad", "")
}

#[test]
fn models_lint_clean_under_all_bindings() {
    if !tool("verilator") {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let mut paths: Vec<String> = std::fs::read_dir("models/small")
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.path().display().to_string())
        .filter(|p| p.ends_with(".json"))
        .collect();
    paths.sort();
    paths.push("models/cartpole.json".into());
    paths.push("models/f1tenth.json".into());
    for p in paths {
        let net = load_file(Path::new(&p), &LoadOptions::default()).unwrap();
        // the last one puts f1tenth on a DSP chain with binary-phase operand muxes
        for budget in [
            None,
            Some("dsp=0"),
            Some("lut=5%,bram=0"),
            Some("lut=17000,dsp=26,bram=22"),
        ] {
            let dir = tmp.path().join(format!(
                "{}-{}",
                net.name,
                budget.unwrap_or("default").replace(['=', '%', ','], "_")
            ));
            match mlp2rtl::compile(&net, &hw(budget)) {
                Ok(a) => {
                    mlp2rtl::output::write_dir(&dir, &a.files, true).unwrap();
                    lint(&dir, &net.name);
                }
                // a budget the model cannot meet must say so, naming the smallest that fits
                Err(e) => assert!(
                    e.message.contains("smallest design")
                        || e.message.contains("does not fit the budget"),
                    "{p} {budget:?}: {e}"
                ),
            }
        }
    }
}

/// A long time-shared design (f1tenth at the area objective: about 1 600 cycles on two DSPs)
/// has tap sets of hundreds of valid-pipe taps and one-hot muxes of hundreds of cases. They are
/// written as runs and over several lines, so no line comes near what tools read (Verilator
/// 5.006 stops at 40 000 preprocessor tokens on a line; the design once had a 98 718-character
/// line), and the design lints clean.
#[test]
fn long_designs_keep_their_lines_short() {
    let net = load_file(Path::new("models/f1tenth.json"), &LoadOptions::default()).unwrap();
    let mut opts = hw(None);
    opts.objective = mlp2rtl::passes::schedule::Objective::Area;
    let a = mlp2rtl::compile(&net, &opts).unwrap();
    assert!(
        a.sched.dp.latency > 1000,
        "the area design is long: {}",
        a.sched.dp.latency
    );
    for (name, text) in &a.files {
        let longest = text.lines().map(str::len).max().unwrap_or(0);
        assert!(longest <= 2000, "{name}: a line of {longest} characters");
    }
    if tool("verilator") {
        let tmp = tempfile::tempdir().unwrap();
        mlp2rtl::output::write_dir(tmp.path(), &a.files, true).unwrap();
        lint(tmp.path(), &net.name);
    }
}

#[test]
fn random_models_lint_and_match_the_reference() {
    let lint_ok = tool("verilator");
    let tmp = tempfile::tempdir().unwrap();
    for seed in 1..=24u64 {
        let text = common::random_model(seed, 12, 8);
        let net = match load_str(
            &text,
            &format!("random model (seed {seed})"),
            &LoadOptions::default(),
        ) {
            Ok(n) => n,
            // some random draws are illegal (e.g. an auto accumulator result wider than 64 bits)
            Err(e) => {
                assert!(!e.message.contains("panicked"), "seed {seed}: {e}");
                continue;
            }
        };
        for budget in [None, Some("dsp=0"), Some("lut=1%")] {
            let a = match mlp2rtl::compile(&net, &hw(budget)) {
                Ok(a) => a,
                Err(e) => {
                    assert!(
                        e.message.contains("smallest design") || e.message.contains("ROM of"),
                        "seed {seed} {budget:?}: {e}"
                    );
                    continue;
                }
            };
            // interpreter = reference on random vectors, with gaps
            let dp = &a.sched.dp;
            let r = mlp2rtl::reference::Reference::new(&net);
            let mut rng = common::Rng(seed * 77 + 1);
            let f = net.input.fmt;
            let xs: Vec<Vec<i128>> = (0..60)
                .map(|_| {
                    (0..net.input.size)
                        .map(|_| {
                            f.min_raw() + rng.below((f.max_raw() - f.min_raw() + 1) as u64) as i128
                        })
                        .collect()
                })
                .collect();
            let ev: Vec<_> = xs
                .iter()
                .map(|x| mlp2rtl::sim::Event::Vector {
                    gap: rng.below(3) as u32,
                    data: x.clone(),
                })
                .collect();
            let outs = mlp2rtl::sim::run_stream(dp, &ev, |_, _| {});
            assert_eq!(outs.len(), xs.len(), "seed {seed} {budget:?}");
            for (k, o) in outs.iter().enumerate() {
                assert_eq!(
                    o.data,
                    r.eval(&xs[k]),
                    "seed {seed} {budget:?} vector {k}: model {text}"
                );
            }
            if lint_ok {
                let dir = tmp.path().join(format!(
                    "s{seed}-{}",
                    budget.unwrap_or("d").replace(['=', '%', ','], "_")
                ));
                mlp2rtl::output::write_dir(&dir, &a.files, true).unwrap();
                lint(&dir, &net.name);
            }
        }
    }
}

/// Unsigned activations (`ap_ufixed` relu) feeding shift-add adders of the same width: the
/// adder operands are never `$signed()` of a bare register in a port connection, which makes
/// Yosys 0.23's Verilog front end abort; the design synthesizes and matches the reference.
#[test]
fn unsigned_operands_of_adder_modules_synthesize() {
    let net = load_file(
        Path::new("tests/fixtures/unsigned_relu_8_16_8_3.json"),
        &LoadOptions::default(),
    )
    .unwrap();
    let a = mlp2rtl::compile(&net, &hw(None)).unwrap();
    let pattern = |t: &str| {
        t.match_indices("($signed(").any(|(i, _)| {
            let rest = &t[i + 9..];
            let end = rest.find(')').unwrap_or(0);
            end > 0
                && rest[..end]
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_')
                && t[..i].ends_with(['a', 'b', 'c'])
                && t[..i - 1].ends_with('.')
        })
    };
    assert!(
        !a.files.iter().any(|(_, t)| pattern(t)),
        "a bare $signed() port connection"
    );
    // the pattern is there to be caught: the adder operand wires hold it
    assert!(
        a.files
            .iter()
            .any(|(_, t)| t.contains("_pa = $signed(n") || t.contains("_pb = $signed(n"))
    );
    if !tool("yosys") {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    mlp2rtl::output::write_dir(tmp.path(), &a.files, true).unwrap();
    // Yosys runs to its end (the helper asserts it, and that there are no latches)
    synth(tmp.path(), &net.name);
}

#[test]
fn small_models_synthesize_without_latches() {
    if !tool("yosys") {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    for m in [
        "tiny_2_2_1",
        "tiny_tanh",
        "tiny_wrap",
        "sparse_4_8_2",
        "tiny_sigmoid_exact",
    ] {
        let net = load_file(
            Path::new(&format!("models/small/{m}.json")),
            &LoadOptions::default(),
        )
        .unwrap();
        for budget in [None, Some("dsp=0"), Some("lut=1%")] {
            let Ok(a) = mlp2rtl::compile(&net, &hw(budget)) else {
                continue;
            };
            let dir = tmp.path().join(format!(
                "{m}-{}",
                budget.unwrap_or("d").replace(['=', '%', ','], "_")
            ));
            mlp2rtl::output::write_dir(&dir, &a.files, true).unwrap();
            let stat = synth(&dir, &net.name);
            assert!(
                stat.contains("Number of cells") || stat.is_empty() || stat.contains("cells"),
                "{m}: {stat}"
            );
        }
    }
}

#[test]
fn nasty_legal_names_stay_inside_identifiers() {
    // legal per the spec, but close to ports, TCL and C: they must come out as plain identifiers
    let refused = load_str(r#"{"format":"mlp2rtl.model/1","name":"clk","input":{"size":1,"quant":"Q4.2"},"layers":[{"type":"linear"}]}"#, "clk.json", &LoadOptions::default()).unwrap_err();
    assert!(
        refused.message.contains("port of the generated module"),
        "{refused}"
    );
    let text = r#"{"format":"mlp2rtl.model/1","name":"accept","input":{"size":2,"quant":"Q6.3","names":["rst","in_data"]},
      "layers":[{"type":"dense","name":"out_valid","units":2,"weight_quant":"Q6.3","kernel":[[0.5,-1],[0.25,0]]},
                {"type":"relu","name":"accept"},
                {"type":"dense","name":"vp","units":1,"weight_quant":"Q6.3","kernel":[[1],[-0.5]]}],
      "output":{"names":["puts"]}}"#;
    let net = load_str(text, "names.json", &LoadOptions::default()).unwrap();
    let a = mlp2rtl::compile(&net, &hw(None)).unwrap();
    for (name, body) in &a.files {
        for bad in ["$(", "`rm", "exec ", "puts puts"] {
            assert!(!body.contains(bad), "{name} contains {bad}");
        }
    }
    if tool("verilator") {
        let tmp = tempfile::tempdir().unwrap();
        mlp2rtl::output::write_dir(tmp.path(), &a.files, true).unwrap();
        lint(tmp.path(), "accept");
    }
}

#[test]
fn output_is_byte_identical_and_atomic() {
    let net = load_file(
        Path::new("models/small/tiny_tanh.json"),
        &LoadOptions::default(),
    )
    .unwrap();
    let a = mlp2rtl::compile(&net, &hw(None)).unwrap();
    let b = mlp2rtl::compile(&net, &hw(None)).unwrap();
    assert_eq!(a.files, b.files);
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("out");
    mlp2rtl::output::write_dir(&dir, &a.files, false).unwrap();
    // a rerun replaces our own folder
    mlp2rtl::output::write_dir(&dir, &a.files, false).unwrap();
    // a folder with a foreign file is kept unless forced
    std::fs::write(dir.join("notes.txt"), "mine").unwrap();
    let e = mlp2rtl::output::write_dir(&dir, &a.files, false).unwrap_err();
    assert!(
        e.message.contains("notes.txt") && e.message.contains("--force"),
        "{e}"
    );
    assert!(dir.join("notes.txt").exists());
    mlp2rtl::output::write_dir(&dir, &a.files, true).unwrap();
    assert!(!dir.join("notes.txt").exists());
    // nothing temporary is left beside it
    let left: Vec<_> = std::fs::read_dir(tmp.path())
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name())
        .collect();
    assert_eq!(left.len(), 1, "{left:?}");
}

#[test]
#[ignore]
fn dump_random_model() {
    let seed: u64 = std::env::var("SEED").unwrap().parse().unwrap();
    println!("{}", common::random_model(seed, 12, 8));
}

/// Runs the ternary adder module of `text` as synthesis sees it (SYNTHESIS defined: LUT6_2 and
/// CARRY4 primitives, simulated with Yosys' 7-series cell models) against `a + b ± c`:
/// exhaustively at 3 and 4 bits, on 5 000 random operands at 13 and 31 bits. Returns the
/// number of wrong sums.
fn ternary_mismatches(dir: &Path, module: &str, text: &str) -> u64 {
    std::fs::write(dir.join("add3.v"), text).unwrap();
    let mut tb = String::from("module tb;\n  integer i, bad;\n");
    let widths = [3u32, 4, 13, 31];
    for w in widths {
        for sub in [0, 1] {
            tb += &format!(
                "  reg [{m}:0] a{w}_{sub}, b{w}_{sub}, c{w}_{sub}; wire [{m}:0] s{w}_{sub};\n  {module} #(.W({w}), .SUB({sub})) u{w}_{sub} (.a(a{w}_{sub}), .b(b{w}_{sub}), .c(c{w}_{sub}), .s(s{w}_{sub}));\n",
                m = w - 1
            );
        }
    }
    tb += "  initial begin\n    bad = 0;\n";
    for w in widths {
        for sub in [0, 1] {
            let op = if sub == 1 { "-" } else { "+" };
            let (set, n) = if w <= 4 {
                (
                    format!("{{a{w}_{sub}, b{w}_{sub}, c{w}_{sub}}} = i;"),
                    1u64 << (3 * w),
                )
            } else {
                (
                    format!("a{w}_{sub} = $random; b{w}_{sub} = $random; c{w}_{sub} = $random;"),
                    5_000,
                )
            };
            tb += &format!(
                "    for (i = 0; i < {n}; i = i + 1) begin\n      {set} #1;\n      if (s{w}_{sub} !== a{w}_{sub} + b{w}_{sub} {op} c{w}_{sub}) bad = bad + 1;\n    end\n"
            );
        }
    }
    tb += "    $display(\"bad=%0d\", bad);\n    $finish;\n  end\nendmodule\n";
    primitive_bad(dir, "add3.v", &tb)
}

#[test]
fn ternary_adder_primitives_equal_the_expression() {
    if !tool("iverilog") || !tool("yosys") {
        return;
    }
    let net = load_file(Path::new("models/cartpole.json"), &LoadOptions::default()).unwrap();
    let a = mlp2rtl::compile(&net, &hw(Some("dsp=0,lut=100%"))).unwrap();
    let module = format!("{}_add3", net.name);
    let f = a
        .files
        .iter()
        .find(|f| f.0 == format!("{module}.v"))
        .expect("a LUT-bound layer on a 7-series target uses ternary adders");
    let text = f.1.clone();
    let tmp = tempfile::tempdir().unwrap();
    assert_eq!(ternary_mismatches(tmp.path(), &module, &text), 0);
    // the check can fail: one wrong bit of the LUT function is caught
    let broken = text.replace("64'h69966996_E8E8E8E8", "64'h69966996_E8E8E8EA");
    assert_ne!(broken, text, "the LUT function moved; update this test");
    assert!(ternary_mismatches(tmp.path(), &module, &broken) > 0);
}

/// Runs the 16:1 mux module of `text` as synthesis sees it (SYNTHESIS defined: LUT6, MUXF7 and
/// MUXF8 primitives, simulated with Yosys' 7-series cell models) against `d[s * W +: W]` on
/// 4 000 random tables at 1, 5 and 16 bits, every select. Returns the number of wrong reads.
fn mux16_mismatches(dir: &Path, module: &str, text: &str) -> u64 {
    std::fs::write(dir.join("mux16.v"), text).unwrap();
    let widths = [1u32, 5, 16];
    let mut tb = String::from("module tb;\n  integer i, k, bad;\n  reg [3:0] s;\n");
    for w in widths {
        tb += &format!(
            "  reg [{m}:0] d{w}; wire [{y}:0] y{w};\n  {module} #(.W({w})) u{w} (.s(s), .d(d{w}), .y(y{w}));\n",
            m = 16 * w - 1,
            y = w - 1
        );
    }
    tb += "  initial begin\n    bad = 0;\n    for (i = 0; i < 4000; i = i + 1) begin\n";
    for w in widths {
        tb += &format!(
            "      for (k = 0; k < {}; k = k + 1) d{w}[32 * k +: 32] = $random;\n",
            (16 * w).div_ceil(32)
        );
    }
    tb += "      s = i;\n      #1;\n";
    for w in widths {
        tb += &format!("      if (y{w} !== d{w}[s * {w} +: {w}]) bad = bad + 1;\n");
    }
    tb += "    end\n    $display(\"bad=%0d\", bad);\n    $finish;\n  end\nendmodule\n";
    primitive_bad(dir, "mux16.v", &tb)
}

#[test]
fn mux16_primitives_equal_the_expression() {
    if !tool("iverilog") || !tool("yosys") {
        return;
    }
    // the f1tenth DSP chain reads its operands through binary-phase muxes
    let net = load_file(Path::new("models/f1tenth.json"), &LoadOptions::default()).unwrap();
    let a = mlp2rtl::compile(&net, &hw(Some("lut=17000,dsp=26,bram=22"))).unwrap();
    let module = format!("{}_mux16", net.name);
    let f = a
        .files
        .iter()
        .find(|f| f.0 == format!("{module}.v"))
        .expect("the DSP chain's operand muxes use the 16:1 mux module");
    let text = f.1.clone();
    let tmp = tempfile::tempdir().unwrap();
    assert_eq!(mux16_mismatches(tmp.path(), &module, &text), 0);
    // the check can fail: one wrong bit of the LUT function is caught
    let broken = text.replace("64'hFF00F0F0CCCCAAAA", "64'hFF00F0F0CCCCAAAB");
    assert_ne!(broken, text, "the LUT function moved; update this test");
    assert!(mux16_mismatches(tmp.path(), &module, &broken) > 0);
}

/// Runs testbench `tb` (which counts wrong results in `bad` and prints `bad=N`) on `dir/file`
/// as synthesis sees it (SYNTHESIS defined), with Yosys' 7-series cell models under Icarus;
/// returns N.
fn primitive_bad(dir: &Path, file: &str, tb: &str) -> u64 {
    let cells = Path::new("/usr/share/yosys/xilinx/cells_sim.v");
    assert!(cells.exists(), "Yosys' 7-series cell models are missing");
    std::fs::write(dir.join("tb.v"), tb).unwrap();
    let out = Command::new("iverilog")
        .args(["-DSYNTHESIS", "-o"])
        .arg(dir.join("sim"))
        .arg(dir.join("tb.v"))
        .arg(dir.join(file))
        .arg(cells)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "iverilog:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = Command::new("vvp").arg(dir.join("sim")).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let bad = text
        .lines()
        .find_map(|l| l.strip_prefix("bad="))
        .unwrap_or_else(|| panic!("no result from the testbench:\n{text}"));
    bad.trim().parse().unwrap()
}
