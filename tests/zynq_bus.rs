//! `--interface axi-lite|axi-stream`: generation for both paper models, the wrappers clean under
//! Verilator -Wall and synthesizable without latches, the C driver clean under gcc -std=c99
//! -Wall -Wextra -Werror, its float→code conversion equal to `mlp2rtl sim --quantize-inputs`,
//! the Vivado TCL run against stub commands, and the bus co-simulation: the C driver drives the
//! Verilated wrappers through bus-functional models with random delays and back-pressure, and
//! every result equals the reference; broken wrappers and a broken driver are caught.
//!
//! Without Verilator / gcc / yosys / tclsh the tests print a note and pass, except under CI
//! (CI=true), where a missing tool is a failure.

mod common;
use mlp2rtl::error::ErrorKind;
use mlp2rtl::model::{LoadOptions, Network, load_file, load_str};
use mlp2rtl::output::write_dir;
use mlp2rtl::zynq::Interface;
use mlp2rtl::zynq::bus_verify::{BusOptions, conversion_values, exact_decimal, verify_bus};
use mlp2rtl::{Artifacts, CompileOptions, compile as build_artifacts};
use std::path::{Path, PathBuf};
use std::process::Command;

use common::{tool, verilog_files};

fn hw(iface: &str) -> CompileOptions {
    let interface = match iface {
        "none" => Interface::None,
        "axi-lite" => Interface::AxiLite,
        "axi-stream" => Interface::AxiStream,
        o => panic!("interface {o}"),
    };
    CompileOptions {
        interface,
        ..common::compile_options("zynq7020", None)
    }
}

fn load(p: &str) -> Network {
    load_file(Path::new(p), &LoadOptions::default()).unwrap()
}

/// 3 inputs of 20 bits (2 bus words), 3 outputs of 24 bits (3 bus words): exercises the word
/// indexing of both wrappers, which the paper models (one output word) do not.
const WIDE: &str = r#"{"format":"mlp2rtl.model/1","name":"wide_3_3",
 "input":{"size":3,"quant":"Q20.8","names":["a","b","c"]},
 "layers":[
  {"type":"dense","name":"d0","units":3,"weight_quant":"Q8.3","bias_quant":"Q12.6",
   "kernel":[[1.5,-0.25,0.0],[0.125,2.0,-3.0],[-1.0,0.5,0.75]],"bias":[0.5,-1.25,2.0],
   "result_quant":"Q24.14"},
  {"type":"relu","name":"r0"}],
 "output":{"names":["x","y","z"]}}"#;

fn wide() -> Network {
    load_str(WIDE, "wide_3_3.json", &LoadOptions::default()).unwrap()
}

fn file<'a>(a: &'a Artifacts, name: &str) -> &'a str {
    &a.files
        .iter()
        .find(|f| f.0 == name)
        .unwrap_or_else(|| panic!("{name} not generated"))
        .1
}

fn bus_opts(vectors: usize) -> BusOptions {
    BusOptions {
        vectors,
        extra: vec![],
        seed: 7,
        cache_dir: PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("zynq-bus"),
    }
}

/// Bus words of a vector of `n` elements of `w` bits, derived here from the packing rule.
fn words(n: usize, w: u32) -> u64 {
    (n as u64 * w as u64).div_ceil(32)
}

#[test]
fn interface_none_leaves_the_output_unchanged() {
    for m in ["models/cartpole.json", "models/small/tiny_2_2_1.json"] {
        let net = load(m);
        let base = build_artifacts(&net, &common::compile_options("zynq7020", None)).unwrap();
        let none = build_artifacts(&net, &hw("none")).unwrap();
        assert_eq!(base.files, none.files, "{m}");
        assert!(!none.report_json.contains("\"interface\""));
        assert!(
            !none
                .files
                .iter()
                .any(|f| f.0.ends_with(".h") || f.0.ends_with(".core"))
        );
        // the interface adds files; the core's files stay byte-identical
        let lite = build_artifacts(&net, &hw("axi-lite")).unwrap();
        for (n, t) in &none.files {
            if n.starts_with("report") {
                continue;
            }
            let o = lite.files.iter().find(|f| &f.0 == n).unwrap();
            assert_eq!(&o.1, t, "{m}: {n} changed with --interface axi-lite");
        }
    }
    // an unknown interface is a usage error of the command line
    let out = Command::new(env!("CARGO_BIN_EXE_mlp2rtl"))
        .args([
            "estimate",
            "models/small/tiny_2_2_1.json",
            "--target",
            "zynq7020",
        ])
        .args(["--interface", "pcie"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--interface `pcie`"), "{err}");
}

#[test]
fn both_paper_models_generate_everything() {
    let have_tcl = tool("tclsh");
    let tmp = tempfile::tempdir().unwrap();
    for m in ["cartpole", "f1tenth"] {
        let net = load(&format!("models/{m}.json"));
        for (iface, sfx) in [("axi-lite", "axil"), ("axi-stream", "axis")] {
            let a = build_artifacts(&net, &hw(iface)).unwrap();
            let dp = &a.sched.dp;
            let top = format!("{}_{sfx}", net.name);
            for f in [
                format!("{top}.v"),
                format!("{top}.xdc"),
                format!("{}.h", net.name),
                format!("{}.c", net.name),
                format!("{}.core", net.name),
                "package_ip.tcl".into(),
                "board.tcl".into(),
            ] {
                assert!(a.files.iter().any(|x| x.0 == f), "{m} {iface}: no {f}");
            }
            let iw = words(dp.n_in, dp.in_fmt.bits);
            let ow = words(dp.n_out, dp.out_fmt.bits);
            let l = dp.latency as u64;
            let json: serde_json::Value = serde_json::from_str(&a.report_json).unwrap();
            let r = &json["interface"];
            assert_eq!(r["top"], top.as_str());
            assert_eq!(r["in_words"].as_u64(), Some(iw));
            if iface == "axi-lite" {
                // writes (2 cycles each), polls every 2 cycles from the cycle after the last
                // write's response until DONE (LATENCY + 1 cycles after the start), reads
                let polls = l.div_ceil(2) + 1;
                let cycles = 2 * iw + 2 * polls + 2 * ow;
                assert_eq!(r["axil_round_trip_cycles"].as_u64(), Some(cycles), "{m}");
                let us = r["axil_round_trip_us"].as_f64().unwrap();
                assert!((us - cycles as f64 / 200.0).abs() < 1e-3, "{m}: {us} µs");
                assert!(
                    a.report_txt
                        .contains(&format!("round trip   {cycles} bus cycles")),
                    "{}",
                    a.report_txt
                );
            } else {
                assert_eq!(
                    r["axis_first_in_to_last_out_cycles"].as_u64(),
                    Some(iw + 1 + l + ow)
                );
            }
            // the header's constants and the register map the wrapper decodes
            let h = file(&a, &format!("{}.h", net.name));
            let up = net.name.to_ascii_uppercase();
            assert!(h.contains(&format!("#define {up}_LATENCY {}u", dp.latency)));
            assert!(h.contains(&format!("#define {up}_IN_WORDS {iw}\n")));
            assert!(h.contains(&format!("#define {up}_HASH \"{}\"", net.hash)));
            for (k, n) in net.input.names.iter().enumerate() {
                assert!(h.contains(&format!(
                    "#define {up}_INPUT_{} {k}\n",
                    n.to_ascii_uppercase()
                )));
            }
            // FuseSoC: every Verilog file of the folder, the wrapper as the top level
            let core = file(&a, &format!("{}.core", net.name));
            assert!(core.starts_with("CAPI=2:\n"));
            assert!(core.contains(&format!("toplevel: {top}\n")));
            assert!(core.contains(&format!("part: {}\n", a.dev.part)));
            for f in a.files.iter().filter(|f| f.0.ends_with(".v")) {
                assert!(
                    core.contains(&format!("      - {}\n", f.0)),
                    "{m}: {} not in .core",
                    f.0
                );
            }
            // the TCL runs under tclsh against Vivado stand-ins that check files and the part
            if have_tcl {
                let dir = tmp.path().join(format!("{m}-{sfx}"));
                write_dir(&dir, &a.files, true).unwrap();
                for script in ["package_ip.tcl", "board.tcl"] {
                    let out = Command::new("tclsh")
                        .arg(
                            Path::new(env!("CARGO_MANIFEST_DIR"))
                                .join("tests/fixtures/vivado_stub.tcl"),
                        )
                        .arg(dir.join(script))
                        .arg(a.dev.part)
                        .output()
                        .unwrap();
                    let text = String::from_utf8_lossy(&out.stdout);
                    assert!(
                        out.status.success() && text.ends_with("OK\n"),
                        "{m} {iface} {script}:\n{}\n{}",
                        text,
                        String::from_utf8_lossy(&out.stderr)
                    );
                    if script == "board.tcl" {
                        assert!(text.contains(&format!("-vlnv mlp2rtl.org:user:{top}:1.0")));
                        assert!(text.contains("CONFIG.PCW_FPGA0_PERIPHERAL_FREQMHZ 200"));
                        let lite = iface == "axi-lite";
                        assert_eq!(text.contains("axi_dma"), !lite);
                        assert_eq!(text.contains(&format!("{top}_0/irq")), lite);
                    } else {
                        assert!(text.contains(&format!("set_property name {top} core0")));
                    }
                }
            }
        }
    }
    // board.tcl only where there is a Zynq-7000 processing system
    let a = build_artifacts(
        &load("models/small/tiny_2_2_1.json"),
        &CompileOptions {
            interface: Interface::AxiLite,
            ..common::compile_options("artix7-35t", None)
        },
    )
    .unwrap();
    assert!(!a.files.iter().any(|f| f.0 == "board.tcl"));
    assert!(a.files.iter().any(|f| f.0 == "package_ip.tcl"));
}

#[test]
fn wrappers_lint_clean_and_synthesize_without_latches() {
    let (have_v, have_y) = (tool("verilator"), tool("yosys"));
    let tmp = tempfile::tempdir().unwrap();
    // the wrappers do not depend on the layers inside the core: small models, the wide one and
    // cartpole cover every shape of the templates (f1tenth is generated in the test above)
    let mut nets: Vec<Network> = [
        "small/tiny_2_2_1",
        "small/tiny_wrap",
        "small/sparse_4_8_2",
        "cartpole",
    ]
    .iter()
    .map(|m| load(&format!("models/{m}.json")))
    .collect();
    nets.push(wide());
    for net in &nets {
        for (iface, sfx) in [("axi-lite", "axil"), ("axi-stream", "axis")] {
            let a = build_artifacts(net, &hw(iface)).unwrap();
            let dir = tmp.path().join(format!("{}-{sfx}", net.name));
            write_dir(&dir, &a.files, true).unwrap();
            let top = format!("{}_{sfx}", net.name);
            let files = verilog_files(&dir);
            if have_v {
                common::verilator_lint(&files, &top);
            }
            // synth_xilinx costs seconds even on a tiny design: the wide model has every
            // multi-word path of both templates
            if have_y && net.name == "wide_3_3" {
                common::yosys_synth(&files, &top, "", "select -assert-any t:FDRE; ");
            }
        }
    }
}

fn gcc(args: &[&str], what: &str) {
    let out = Command::new("gcc").args(args).output().unwrap();
    assert!(
        out.status.success(),
        "gcc {what}:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn c_driver_compiles_under_gcc_c99_werror_and_as_cpp() {
    if !tool("gcc") {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let mut nets: Vec<Network> = [
        "cartpole",
        "f1tenth",
        "small/tiny_wrap",
        "small/sparse_4_8_2",
    ]
    .iter()
    .map(|m| load(&format!("models/{m}.json")))
    .collect();
    nets.push(wide());
    for net in &nets {
        for iface in ["axi-lite", "axi-stream"] {
            let a = build_artifacts(net, &hw(iface)).unwrap();
            let dir = tmp.path().join(format!("{}-{iface}", net.name));
            write_dir(&dir, &a.files, true).unwrap();
            let c = dir.join(format!("{}.c", net.name)).display().to_string();
            let o = dir.join("d.o").display().to_string();
            // the default register access (volatile pointers), as on the board
            gcc(
                &[
                    "-std=c99",
                    "-Wall",
                    "-Wextra",
                    "-Werror",
                    "-pedantic",
                    "-O2",
                    "-c",
                    &c,
                    "-o",
                    &o,
                ],
                &format!("{} {iface}", net.name),
            );
            // the header from C++ (extern "C")
            let cpp = dir.join("use.cpp");
            std::fs::write(
                &cpp,
                format!(
                    "#include \"{}.h\"\nint main() {{ return (int){}_in_from_double(0.0); }}\n",
                    net.name, net.name
                ),
            )
            .unwrap();
            let out = Command::new("g++")
                .args(["-Wall", "-Wextra", "-Werror", "-c"])
                .arg(&cpp)
                .arg("-o")
                .arg(dir.join("use.o"))
                .output()
                .unwrap();
            assert!(
                out.status.success(),
                "g++: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
    }
}

/// A model that outputs its input: `mlp2rtl sim --quantize-inputs` then prints the quantized
/// input values, which is the Rust conversion the C driver must match.
fn identity(fmt: &str) -> String {
    format!(
        r#"{{"format":"mlp2rtl.model/1","name":"ident","input":{{"size":1,"quant":"{fmt}"}},"layers":[{{"type":"linear","name":"id","quant":"{fmt}"}}]}}"#
    )
}

#[test]
fn c_conversion_equals_sim_quantize_inputs() {
    if !tool("gcc") {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let main = r#"#include "ident.h"
#include <stdio.h>
#include <stdlib.h>
int main(int argc, char **argv) {
    char line[4096];
    FILE *f = fopen(argv[1], "r");
    (void)argc;
    if (!f) return 2;
    while (fgets(line, sizeof line, f)) printf("%.17g\n", ident_in_to_double(ident_in_from_double(strtod(line, NULL))));
    return 0;
}
"#;
    let formats = [
        "Q12.2", "Q16.4", "UQ8.0", "Q8.-2", "Q4.6", "Q1.1", "Q32.16", "UQ10.3", "Q48.8", "Q24.30",
    ];
    for (k, fmt) in formats.iter().enumerate() {
        let dir = tmp.path().join(format!("f{k}"));
        std::fs::create_dir_all(&dir).unwrap();
        let model = dir.join("ident.json");
        std::fs::write(&model, identity(fmt)).unwrap();
        let net = load_file(&model, &LoadOptions::default()).unwrap();
        let a = build_artifacts(&net, &hw("axi-stream")).unwrap();
        let out_dir = dir.join("out");
        write_dir(&out_dir, &a.files, true).unwrap();
        let vals = conversion_values(&net.input.fmt, k as u64);
        let csv: String = vals.iter().map(|&v| exact_decimal(v) + "\n").collect();
        let csvp = dir.join("x.csv");
        std::fs::write(&csvp, &csv).unwrap();
        // the Rust side, through the command line
        let sim = Command::new(env!("CARGO_BIN_EXE_mlp2rtl"))
            .arg("sim")
            .arg(&model)
            .arg("--input")
            .arg(&csvp)
            .arg("--quantize-inputs")
            .output()
            .unwrap();
        assert!(
            sim.status.success(),
            "{}",
            String::from_utf8_lossy(&sim.stderr)
        );
        let want: Vec<f64> = String::from_utf8_lossy(&sim.stdout)
            .lines()
            .map(|l| l.parse::<f64>().unwrap())
            .collect();
        assert_eq!(want.len(), vals.len());
        let run = |c_text: &str, tag: &str| -> Vec<f64> {
            let c = dir.join(format!("{tag}.c"));
            std::fs::write(&c, c_text).unwrap();
            let m = dir.join("main.c");
            std::fs::write(&m, main).unwrap();
            let exe = dir.join(tag);
            let inc = format!("-I{}", out_dir.display());
            gcc(
                &[
                    "-std=c99",
                    "-Wall",
                    "-Wextra",
                    "-Werror",
                    "-pedantic",
                    "-O2",
                    &inc,
                    &m.display().to_string(),
                    &c.display().to_string(),
                    "-o",
                    &exe.display().to_string(),
                    "-lm",
                ],
                fmt,
            );
            let o = Command::new(&exe).arg(&csvp).output().unwrap();
            assert!(o.status.success());
            String::from_utf8_lossy(&o.stdout)
                .lines()
                .map(|l| l.parse::<f64>().unwrap())
                .collect()
        };
        let c_text = file(&a, "ident.c").to_string();
        let got = run(&c_text, "good");
        // formats up to 53 bits: the code's value is exact in a double, so equal values are
        // equal codes
        for ((v, w), g) in vals.iter().zip(&want).zip(&got) {
            assert_eq!(
                w.to_bits(),
                g.to_bits(),
                "{fmt}: {} → sim --quantize-inputs {w}, C driver {g}",
                exact_decimal(*v)
            );
        }
        // the comparison has teeth: a driver that rounds ties up is caught
        let tie = "(d == 0.5 && fmod(f, 2.0) != 0.0)";
        assert!(c_text.contains(tie));
        let bad = run(&c_text.replace(tie, "(d == 0.5)"), "bad");
        assert_ne!(bad, want, "{fmt}: a ties-up driver was not caught");
    }
}

fn bus(
    net: &Network,
    iface: &str,
    vectors: usize,
) -> Option<mlp2rtl::zynq::bus_verify::BusSummary> {
    if !tool("verilator") || !tool("gcc") {
        return None;
    }
    let a = build_artifacts(net, &hw(iface)).unwrap();
    Some(
        verify_bus(net, &a, &bus_opts(vectors))
            .unwrap_or_else(|e| panic!("{} {iface}: {e}", net.name)),
    )
}

#[test]
fn axi_lite_c_driver_through_the_bus_equals_the_reference() {
    for (net, n) in [(wide(), 1500), (load("models/cartpole.json"), 1500)] {
        let Some(s) = bus(&net, "axi-lite", n) else {
            return;
        };
        let a = build_artifacts(&net, &hw("axi-lite")).unwrap();
        let dp = &a.sched.dp;
        let (iw, ow) = (
            words(dp.n_in, dp.in_fmt.bits),
            words(dp.n_out, dp.out_fmt.bits),
        );
        let polls = (dp.latency as u64).div_ceil(2) + 1;
        assert_eq!(
            s.round_trip_cycles,
            Some(2 * iw + 2 * polls + 2 * ow),
            "{}",
            net.name
        );
        assert_eq!(s.vectors, n);
        assert!(s.float_vectors >= 100 && s.conversions > 300, "{s:?}");
        eprintln!("{}: {s:?}", net.name);
    }
}

/// Per-element input formats (models/small/elems_4_5_3_2.json: Q8.3, UQ4.1, a 0-bit element,
/// Q6.2 held as Q8.3): the driver rounds each value into its own element's format
/// (`in_elem_from_double`, equal to `--quantize-inputs` on each element's edges and ties), the
/// float API and both buses equal the reference.
#[test]
fn per_element_inputs_through_the_c_driver_and_both_buses() {
    let net = load("models/small/elems_4_5_3_2.json");
    for iface in ["axi-lite", "axi-stream"] {
        let Some(s) = bus(&net, iface, 400) else {
            return;
        };
        assert_eq!(s.vectors, 400);
        // the conversions of every element beside the layer-wide ones
        assert!(s.conversions > 4 * 300, "{s:?}");
        if iface == "axi-lite" {
            assert!(s.float_vectors >= 100, "{s:?}");
        }
    }
    let a = build_artifacts(&net, &hw("axi-lite")).unwrap();
    let c = file(&a, "elems_4_5_3_2.c");
    assert!(
        c.contains("elems_4_5_3_2_in_elem_from_double(e, in[e])"),
        "{c}"
    );
    // the words pack each element in its own bits (8 + 4 + 0 + 6 input bits, outputs of 10
    // and 9), where the core's ports hold every element in the layer-wide format
    let g = mlp2rtl::zynq::Geometry::new(&a.sched.dp);
    assert_eq!((g.in_bits, g.in_words, g.out_bits), (18, 1, 19), "{g:?}");
    assert!(g.n_in as u32 * g.w_in > g.in_bits, "{g:?}");
    let w = file(&a, "elems_4_5_3_2_axil.v");
    assert!(
        w.contains("core_in = {") && w.contains("core_pk = {"),
        "{w}"
    );
    assert!(c.contains("elems_4_5_3_2_in_pos[e]"), "{c}");
}

#[test]
fn axi_stream_loses_nothing_under_back_pressure() {
    for (net, n) in [(wide(), 3000), (load("models/cartpole.json"), 1500)] {
        let Some(s) = bus(&net, "axi-stream", n) else {
            return;
        };
        let a = build_artifacts(&net, &hw("axi-stream")).unwrap();
        let dp = &a.sched.dp;
        let (iw, ow) = (
            words(dp.n_in, dp.in_fmt.bits),
            words(dp.n_out, dp.out_fmt.bits),
        );
        assert_eq!(
            s.stream_cycles,
            Some(iw + 1 + dp.latency as u64 + ow),
            "{}",
            net.name
        );
        // back to back the stream is limited by II or by the beats of a vector
        let period = (dp.ii as u64).max(iw).max(ow) as f64;
        let p = s.stream_period.unwrap();
        assert!(
            (p - period).abs() < 0.01,
            "{}: {p} cycles per vector, expected {period}",
            net.name
        );
        eprintln!("{}: {s:?}", net.name);
    }
}

#[test]
fn broken_wrappers_are_caught() {
    if !tool("verilator") || !tool("gcc") {
        return;
    }
    let net = wide();
    let cases = [
        // the stream takes vectors without room for their results: some are overwritten
        (
            "axi-stream",
            "wide_3_3_axis.v",
            "wire        room = held != ",
            "wire        room = 1'b1 | held != ",
            "",
        ),
        // TLAST never set
        (
            "axi-stream",
            "wide_3_3_axis.v",
            "assign m_axis_tlast = last_out;",
            "assign m_axis_tlast = 1'b0 & last_out;",
            "TLAST",
        ),
        // one output bit flipped in the AXI-Lite output register
        (
            "axi-lite",
            "wide_3_3_axil.v",
            "if (core_valid) out_q <= core_out;",
            "if (core_valid) out_q <= core_out ^ 72'd4;",
            "differ",
        ),
    ];
    for (iface, f, from, to, says) in cases {
        let mut a = build_artifacts(&net, &hw(iface)).unwrap();
        let e = a.files.iter_mut().find(|x| x.0 == f).unwrap();
        assert!(e.1.contains(from), "{f}: `{from}` not found");
        e.1 = e.1.replace(from, to);
        let err = verify_bus(&net, &a, &bus_opts(1500))
            .err()
            .unwrap_or_else(|| panic!("{f}: `{to}` not caught"));
        assert_eq!(err.kind, ErrorKind::Mismatch, "{}", err.message);
        assert!(err.message.contains(says), "{f}: {}", err.message);
    }
}

/// Random models with per-element input and output formats (mixed widths, signedness and
/// rounding and overflow modes, 0-bit elements) through the C driver, the bus and the wrapper:
/// every result equals the reference, and the words hold each element in its own bits.
#[test]
fn random_per_element_models_through_both_buses() {
    let g = common::Gen {
        per_element: true,
        ..common::Gen::all(8, 10)
    };
    let mut done = 0;
    for seed in 1..=200u64 {
        if done == 4 {
            break;
        }
        let text = common::random_model_with(seed, &g);
        let Ok(net) = load_str(&text, "random", &LoadOptions::default()) else {
            continue;
        };
        if net.input.elems.is_none() || net.output_elems().is_none() {
            continue;
        }
        let iface = if done % 2 == 0 {
            "axi-lite"
        } else {
            "axi-stream"
        };
        let Some(s) = bus(&net, iface, 150) else {
            return;
        };
        assert_eq!(s.vectors, 150, "seed {seed}");
        let a = build_artifacts(&net, &hw(iface)).unwrap();
        let geo = mlp2rtl::zynq::Geometry::new(&a.sched.dp);
        let own = |f: &[mlp2rtl::quant::Format]| f.iter().map(|f| f.bits).sum::<u32>();
        assert_eq!(
            geo.in_bits,
            own(net.input.elems.as_ref().unwrap()),
            "seed {seed}"
        );
        assert_eq!(
            geo.out_bits,
            own(net.output_elems().unwrap()),
            "seed {seed}"
        );
        done += 1;
    }
    assert_eq!(
        done, 4,
        "four random models with per-element inputs and outputs"
    );
}
