//! Every emitted design passes `verilator --lint-only -Wall` (no waivers), has no latches and
//! synthesizes with Yosys `synth_xilinx`; the interpreter equals the reference on random models;
//! nasty legal names never break the generated text. Random models with edge formats under
//! every binding, and both paper models at the area objective, also run under Icarus against
//! the reference (the emission rules these check are in docs/rtl.md).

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
    // Verilator, Yosys and Icarus read it: paper_models_at_the_area_objective_pass_every_tool
}

/// Both paper models at the area objective (cartpole time-shared, f1tenth about 1 600 cycles
/// on two DSPs) through Verilator lint, Yosys synthesis and Icarus against the reference.
#[test]
fn paper_models_at_the_area_objective_pass_every_tool() {
    for m in ["cartpole", "f1tenth"] {
        let net = load_file(
            Path::new(&format!("models/{m}.json")),
            &LoadOptions::default(),
        )
        .unwrap();
        let a = mlp2rtl::compile(&net, &edge_options(None, true)).unwrap();
        let tmp = tempfile::tempdir().unwrap();
        let (ran, secs) = all_tools(
            &net,
            &a,
            tmp.path(),
            24,
            ICARUS_CYCLES,
            &format!("{m} area"),
        );
        common::report(&format!(
            "{m} area: LATENCY {} II {}; lint {:.1} s, synthesis {:.1} s, Icarus {:.1} s ({})\n",
            a.sched.dp.latency,
            a.sched.dp.ii,
            secs[0],
            secs[1],
            secs[2],
            if ran { "co-simulation" } else { "4 vectors" }
        ));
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

/// Unsigned activations (`ap_ufixed` relu) feeding shift-add adders of the same width: no port
/// connection is a `$signed()` (Yosys 0.23's Verilog front end aborts on `$signed()` of a bare
/// unsigned register there); the adder operands are bare names, part-selects and concatenations
/// (docs/rtl.md), and the design synthesizes.
#[test]
fn unsigned_operands_of_adder_modules_synthesize() {
    let net = load_file(
        Path::new("tests/fixtures/unsigned_relu_8_16_8_3.json"),
        &LoadOptions::default(),
    )
    .unwrap();
    let a = mlp2rtl::compile(&net, &hw(None)).unwrap();
    let instances: Vec<&str> = a
        .files
        .iter()
        .flat_map(|(_, t)| t.lines())
        .filter(|l| l.contains(" u_"))
        .collect();
    assert!(
        instances.len() > 100,
        "adder instances: {}",
        instances.len()
    );
    for l in &instances {
        assert!(!l.contains("$signed"), "a $signed() port connection: {l}");
    }
    // the case that once aborted Yosys: an unsigned register as a whole adder operand
    let unsigned_regs: Vec<String> = a
        .files
        .iter()
        .flat_map(|(_, t)| t.lines())
        .filter_map(|l| l.trim().strip_prefix("reg [")?.split_once("] "))
        .map(|(_, n)| n.trim_end_matches(';').to_string())
        .collect();
    assert!(
        instances.iter().any(|l| unsigned_regs
            .iter()
            .any(|r| l.contains(&format!(".a({r})")) || l.contains(&format!(".b({r})")))),
        "no unsigned register is a bare adder operand: the fixture no longer covers the case"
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

/// The bindings and objectives every edge-case model goes through: the default, no DSPs, a
/// small LUT budget, a DSP budget that time-shares (few LUTs, two DSPs), and the area
/// objective. A binding whose design equals one already checked for the model is not run again.
const EDGE_BINDINGS: [(&str, Option<&str>, bool); 5] = [
    ("default", None, false),
    ("dsp0", Some("dsp=0"), false),
    ("lut1pc", Some("lut=1%"), false),
    ("dsp2", Some("lut=300,dsp=2"), false),
    ("area", None, true),
];

/// Icarus runs a design's co-simulation when its stream is at most this many cycles (the
/// vector set of a small input space is exhaustive, so a long-II design could take minutes).
const ICARUS_CYCLES: u64 = 40_000;

fn edge_options(budget: Option<&str>, area: bool) -> CompileOptions {
    let mut o = hw(budget);
    if area {
        o.objective = mlp2rtl::passes::schedule::Objective::Area;
    }
    o
}

/// Verilator lint, Yosys synthesis (no latch, no crash) and an Icarus co-simulation of
/// `vectors` vectors (0 mismatches) of one compiled design; `what` names it in failures.
/// Returns whether Icarus ran the design, and the seconds of lint, synthesis and Icarus.
fn all_tools(
    net: &mlp2rtl::model::Network,
    a: &mlp2rtl::Artifacts,
    dir: &Path,
    vectors: usize,
    cycle_cap: u64,
    what: &str,
) -> (bool, [f64; 3]) {
    let mut secs = [0.0; 3];
    let t = std::time::Instant::now();
    mlp2rtl::output::write_dir(dir, &a.files, true).unwrap();
    for (name, text) in &a.files {
        let longest = text.lines().map(str::len).max().unwrap_or(0);
        assert!(
            longest <= 2000,
            "{what}: {name} has a line of {longest} characters"
        );
    }
    let files = common::verilog_files(dir);
    if tool("verilator") {
        let out = Command::new("verilator")
            .args(["--lint-only", "-Wall", "--top-module", &net.name])
            .args(&files)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{what}: verilator -Wall:\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    secs[0] = t.elapsed().as_secs_f64();
    let t = std::time::Instant::now();
    if tool("yosys") {
        let script = format!(
            "read_verilog {}; synth_xilinx -family xc7 -top {} -flatten -noiopad; select -assert-none t:$dlatch t:LDCE t:LDPE",
            files.join(" "),
            net.name
        );
        let out = Command::new("yosys")
            .args(["-q", "-p", &script])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{what}: yosys synth_xilinx:\n{}\n{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
    }
    secs[1] = t.elapsed().as_secs_f64();
    let t = std::time::Instant::now();
    if !tool("iverilog") {
        return (false, secs);
    }
    let dp = &a.sched.dp;
    let set =
        mlp2rtl::verif::stimulus::VectorSet::new(net.input.size, net.input.fmt, vectors, 5, vec![])
            .with_elems(net.input.elems.as_deref());
    let cycles = set.len() as u64 * dp.ii.max(1) as u64 + dp.latency as u64;
    if cycles > cycle_cap {
        // a few vectors through a plain testbench instead
        icarus_few(net, a, dir, &few_vectors(net, 4, 3), what);
        secs[2] = t.elapsed().as_secs_f64();
        return (false, secs);
    }
    let o = mlp2rtl::verif::VerifyOptions {
        vectors,
        seed: 5,
        extra: vec![],
        quiet: true,
        cache_dir: dir.join(".verify"),
        simulator: mlp2rtl::verif::Simulator::Icarus,
    };
    match mlp2rtl::verif::verify(net, dp, &a.verilog, &o) {
        Ok(s) => assert_eq!(s.mismatches, 0, "{what}"),
        Err(e) => panic!("{what}: Icarus co-simulation: {e}"),
    }
    secs[2] = t.elapsed().as_secs_f64();
    (true, secs)
}

/// Bits `w` wide of each code, element 0 lowest, as hex digits (for a testbench literal).
fn pack_hex(codes: &[i128], w: u32) -> String {
    let mut bits: Vec<bool> = Vec::new();
    for &c in codes {
        bits.extend((0..w).map(|b| (c >> b) & 1 == 1));
    }
    while !bits.len().is_multiple_of(4) {
        bits.push(false);
    }
    bits.chunks(4)
        .rev()
        .map(|d| {
            let v = d
                .iter()
                .enumerate()
                .fold(0u32, |a, (i, &b)| a | (b as u32) << i);
            char::from_digit(v, 16).unwrap()
        })
        .collect()
}

/// The `n` codes `w` bits wide (two's complement when `signed`) of a hex value, element 0 lowest.
fn unpack_hex(hex: &str, n: usize, w: u32, signed: bool) -> Vec<i128> {
    let bits: Vec<bool> = hex
        .chars()
        .rev()
        .flat_map(|c| {
            let v = c
                .to_digit(16)
                .unwrap_or_else(|| panic!("not a hex digit: {hex}"));
            (0..4).map(move |b| (v >> b) & 1 == 1)
        })
        .collect();
    (0..n)
        .map(|e| {
            let mut v: i128 = 0;
            for b in 0..w as usize {
                if bits.get(e * w as usize + b).copied().unwrap_or(false) {
                    v |= 1 << b;
                }
            }
            if signed && w > 0 && (v >> (w - 1)) & 1 == 1 {
                v -= 1 << w;
            }
            v
        })
        .collect()
}

/// The design of `a` under Icarus (iverilog -g2005, vvp) with a plain testbench: the vectors
/// `xs` back to back, each as soon as `in_ready` takes it; every result must come LATENCY
/// cycles after its vector was taken and equal the reference. For designs whose stream is too
/// long for the library's co-simulation (its vector set has every edge vector of the input).
fn icarus_few(
    net: &mlp2rtl::model::Network,
    a: &mlp2rtl::Artifacts,
    dir: &Path,
    xs: &[Vec<i128>],
    what: &str,
) {
    let dp = &a.sched.dp;
    let (wi, wo) = (dp.in_fmt.bits, dp.out_fmt.bits);
    let (ni, no) = (dp.n_in as u32, dp.n_out as u32);
    let mut tb = format!(
        "`timescale 1ns/1ps\nmodule tb;\n  reg clk = 0, rst = 1, in_valid = 0, taken = 0;\n  reg [{}:0] in_data = 0;\n  wire in_ready, out_valid;\n  wire [{}:0] out_data;\n  integer cyc = 0;\n  {} dut (.clk(clk), .rst(rst), .in_valid(in_valid), .in_ready(in_ready), .in_data(in_data), .out_valid(out_valid), .out_data(out_data));\n  always #5 clk = ~clk;\n  always @(posedge clk) begin\n    if (!rst && in_valid && in_ready) begin taken = 1; $display(\"in %0d\", cyc); end\n    if (out_valid) $display(\"out %0d %h\", cyc, out_data);\n    cyc = cyc + 1;\n  end\n  initial begin\n    repeat (4) @(negedge clk);\n    rst = 0;\n",
        ni * wi - 1,
        no * wo - 1,
        net.name
    );
    for x in xs {
        tb += &format!(
            "    in_data = {}'h{}; in_valid = 1; taken = 0;\n    @(negedge clk); while (!taken) @(negedge clk);\n",
            ni * wi,
            pack_hex(x, wi)
        );
    }
    tb += &format!(
        "    in_valid = 0;\n    repeat ({}) @(negedge clk);\n    $finish;\n  end\nendmodule\n",
        dp.latency + dp.ii + 8
    );
    std::fs::write(dir.join("tb_few.v"), tb).unwrap();
    let mut files = common::verilog_files(dir);
    files.retain(|f| !f.ends_with("tb_few.v"));
    let out = Command::new("iverilog")
        .args(["-g2005", "-o"])
        .arg(dir.join("few.vvp"))
        .arg(dir.join("tb_few.v"))
        .args(&files)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{what}: iverilog:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = Command::new("vvp")
        .arg(dir.join("few.vvp"))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let ins: Vec<u64> = text
        .lines()
        .filter_map(|l| l.strip_prefix("in "))
        .map(|c| c.trim().parse().unwrap())
        .collect();
    let outs: Vec<(u64, Vec<i128>)> = text
        .lines()
        .filter_map(|l| l.strip_prefix("out "))
        .map(|l| {
            let (c, h) = l.split_once(' ').unwrap();
            (
                c.parse().unwrap(),
                unpack_hex(h.trim(), no as usize, wo, dp.out_fmt.signed),
            )
        })
        .collect();
    assert_eq!(
        ins.len(),
        xs.len(),
        "{what}: vectors taken under Icarus:\n{text}"
    );
    assert_eq!(
        outs.len(),
        xs.len(),
        "{what}: results under Icarus:\n{text}"
    );
    let r = mlp2rtl::reference::Reference::new(net);
    for (k, x) in xs.iter().enumerate() {
        assert_eq!(
            outs[k].0,
            ins[k] + dp.latency as u64,
            "{what}: vector {k}: the result's cycle"
        );
        assert_eq!(
            outs[k].1,
            r.eval(x),
            "{what}: vector {k}: Icarus against the reference"
        );
    }
}

/// `n` random input vectors of `net` (raw codes), the first two its lowest and highest codes.
fn few_vectors(net: &mlp2rtl::model::Network, n: usize, seed: u64) -> Vec<Vec<i128>> {
    if let Some(v) = common::elem_vectors(net, n, seed) {
        return v;
    }
    let f = net.input.fmt;
    let mut rng = common::Rng(seed);
    (0..n)
        .map(|k| {
            (0..net.input.size)
                .map(|_| match k {
                    0 => f.min_raw(),
                    1 => f.max_raw(),
                    _ => f.min_raw() + rng.below((f.max_raw() - f.min_raw() + 1) as u64) as i128,
                })
                .collect()
        })
        .collect()
}

/// Random models with every edge format the model format allows (1-bit formats, no fractional
/// bits, negative integer bits, `ap_ufixed` inputs, weights, results and activations through
/// `quantize` and `relu`, every rounding and overflow mode) under every binding and objective,
/// through Verilator lint, Yosys synthesis and an Icarus co-simulation against the reference.
/// `MLP2RTL_EDGE_SEEDS` sets the number of seeds (tools/test-heavy runs more).
#[test]
fn edge_models_pass_every_tool_under_every_binding() {
    let seeds: u64 = std::env::var("MLP2RTL_EDGE_SEEDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(10);
    every_tool_under_every_binding("edge models", &common::Gen::all(10, 8), seeds);
}

/// The same with per-element formats (mixed widths, signedness and modes, 0-bit elements) on
/// the input, the dense results and the activations. `MLP2RTL_ELEM_SEEDS` sets the number of
/// seeds (tools/test-heavy runs more).
#[test]
fn per_element_models_pass_every_tool_under_every_binding() {
    let seeds: u64 = std::env::var("MLP2RTL_ELEM_SEEDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(4);
    let g = common::Gen {
        per_element: true,
        argmax: true,
        softmax: true,
        ..common::Gen::all(10, 8)
    };
    every_tool_under_every_binding("per-element models", &g, seeds);
}

/// The same with softmax heads (half of the seeds end in one: either implementation, drawn
/// tables, formats and modes, some followed by an argmax). `MLP2RTL_SOFTMAX_SEEDS` sets the
/// number of seeds (tools/test-heavy runs more).
#[test]
fn softmax_models_pass_every_tool_under_every_binding() {
    let seeds: u64 = std::env::var("MLP2RTL_SOFTMAX_SEEDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(4);
    let g = common::Gen {
        softmax: true,
        argmax: true,
        ..common::Gen::classic(10, 10)
    };
    every_tool_under_every_binding("softmax models", &g, seeds);
}

fn every_tool_under_every_binding(family: &str, g: &common::Gen, seeds: u64) {
    let mut nets = Vec::new();
    let mut refused = 0;
    for seed in 1..=seeds {
        let text = common::random_model_with(seed, g);
        match load_str(
            &text,
            &format!("{family} (seed {seed})"),
            &LoadOptions::default(),
        ) {
            Ok(n) => nets.push((seed, text, n)),
            // some draws are illegal (e.g. an auto accumulator wider than 128 bits)
            Err(e) => {
                assert!(!e.message.contains("panicked"), "seed {seed}: {e}");
                refused += 1;
            }
        }
    }
    let jobs: Vec<(usize, usize)> = (0..nets.len())
        .flat_map(|m| (0..EDGE_BINDINGS.len()).map(move |b| (m, b)))
        .collect();
    let tmp = tempfile::tempdir().unwrap();
    let next = std::sync::atomic::AtomicUsize::new(0);
    // (designs, co-simulated, seconds of lint / synthesis / Icarus, repeated designs)
    let tally = std::sync::Mutex::new((0usize, 0usize, [0.0f64; 3], 0usize));
    let seen = std::sync::Mutex::new(std::collections::HashSet::new());
    let failures = std::sync::Mutex::new(Vec::<String>::new());
    // two workers: the tools are single-threaded, Yosys' start-up (its cell libraries) dominates
    std::thread::scope(|sc| {
        for _ in 0..2 {
            sc.spawn(|| {
                loop {
                    let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some(&(m, b)) = jobs.get(k) else { break };
                    let (seed, text, net) = &nets[m];
                    let (tag, budget, area) = EDGE_BINDINGS[b];
                    let what = format!("seed {seed} {tag}");
                    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                        let a = match mlp2rtl::compile(net, &edge_options(budget, area)) {
                            Ok(a) => a,
                            Err(e) => {
                                assert!(
                                    e.message.contains("smallest design")
                                        || e.message.contains("does not fit the budget")
                                        || e.message.contains("ROM of"),
                                    "{what}: {e}"
                                );
                                return None;
                            }
                        };
                        let mut h = std::collections::hash_map::DefaultHasher::new();
                        for f in &a.verilog {
                            std::hash::Hash::hash(&f.text, &mut h);
                        }
                        let key = (*seed, std::hash::Hasher::finish(&h));
                        if !seen.lock().unwrap().insert(key) {
                            return Some(None);
                        }
                        let dir = tmp.path().join(format!("s{seed}-{tag}"));
                        Some(Some(all_tools(net, &a, &dir, 24, ICARUS_CYCLES, &what)))
                    }));
                    match r {
                        Ok(Some(Some((ran, secs)))) => {
                            let mut t = tally.lock().unwrap();
                            t.0 += 1;
                            t.1 += ran as usize;
                            for (sum, x) in t.2.iter_mut().zip(secs) {
                                *sum += x;
                            }
                        }
                        Ok(Some(None)) => tally.lock().unwrap().3 += 1,
                        Ok(None) => {}
                        Err(p) => {
                            let msg = p
                                .downcast_ref::<String>()
                                .cloned()
                                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                                .unwrap_or_default();
                            failures
                                .lock()
                                .unwrap()
                                .push(format!("{what}: {msg}\nmodel {text}"));
                        }
                    }
                }
            });
        }
    });
    let (designs, icarus, time, same) = *tally.lock().unwrap();
    common::report(&format!(
        "{family}: {seeds} seeds ({refused} refused by the loader), {designs} designs (and {same} repeated under another binding), {icarus} co-simulated under Icarus; lint {:.1} s, synthesis {:.1} s, Icarus {:.1} s\n",
        time[0], time[1], time[2]
    ));
    let failures = failures.into_inner().unwrap();
    assert!(
        failures.is_empty(),
        "{} of the designs failed:\n{}",
        failures.len(),
        failures.join("\n\n")
    );
}

#[test]
#[ignore]
fn dump_random_model() {
    let seed: u64 = std::env::var("SEED").unwrap().parse().unwrap();
    if std::env::var("EDGES").is_ok() {
        println!(
            "{}",
            common::random_model_with(seed, &common::Gen::all(10, 8))
        );
    } else {
        println!("{}", common::random_model(seed, 12, 8));
    }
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
    // (the default design builds fc2 from ternary adders to fit its LUT budget)
    let a = mlp2rtl::compile(&net, &hw(None)).unwrap();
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
