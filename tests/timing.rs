//! The netlist timing analysis (`mlp2rtl::timing`, `mlp2rtl timing`) on netlists whose longest
//! path is known: each expected figure is summed by hand from the delay table of
//! docs/timing.md (cell delays in ps, 200 ps a net, 20 ps a further sink, dedicated slice routes
//! free).

mod common;

/// A cell: name, type, parameters, pins (name, direction, bits).
type Cell = (&'static str, &'static str, Value, Vec<Pin>);
type Pin = (&'static str, &'static str, Vec<Value>);

use mlp2rtl::timing::analyze;
use serde_json::{Value, json};

/// A netlist with one module `top`: `cells` as (name, type, parameters, [(pin, direction, bits)]),
/// `ports` as (name, direction, bits).
fn netlist(cells: &[Cell], ports: &[(&str, &str, Vec<u64>)]) -> String {
    let mut cs = serde_json::Map::new();
    for (name, ty, params, pins) in cells {
        let mut dirs = serde_json::Map::new();
        let mut conns = serde_json::Map::new();
        for (pin, dir, bits) in pins {
            dirs.insert(pin.to_string(), json!(dir));
            conns.insert(pin.to_string(), Value::Array(bits.clone()));
        }
        cs.insert(
            name.to_string(),
            json!({"type": ty, "parameters": params, "port_directions": dirs, "connections": conns}),
        );
    }
    let mut ps = serde_json::Map::new();
    for (name, dir, bits) in ports {
        ps.insert(name.to_string(), json!({"direction": dir, "bits": bits}));
    }
    json!({"modules": {"top": {"ports": ps, "cells": cs}}}).to_string()
}

fn n(b: u64) -> Value {
    json!(b)
}

/// A flip-flop from net `d` to net `q` on clock net 1.
fn ff(name: &'static str, d: Value, q: u64) -> Cell {
    (
        name,
        "FDRE",
        json!({}),
        vec![
            ("C", "input", vec![n(1)]),
            ("CE", "input", vec![json!("1")]),
            ("R", "input", vec![json!("0")]),
            ("D", "input", vec![d]),
            ("Q", "output", vec![n(q)]),
        ],
    )
}

/// INIT of a k-input XOR (depends on every input), as Yosys writes it (MSB first).
fn xor_init(k: u32) -> String {
    (0..1u32 << k)
        .rev()
        .map(|x| if x.count_ones() % 2 == 1 { '1' } else { '0' })
        .collect()
}

fn lut(name: &'static str, k: u32, init: String, ins: Vec<Value>, out: u64) -> Cell {
    let ty: &'static str = ["LUT1", "LUT2", "LUT3", "LUT4", "LUT5", "LUT6"][k as usize - 1];
    const PINS: [&str; 6] = ["I0", "I1", "I2", "I3", "I4", "I5"];
    let mut pins: Vec<Pin> = ins
        .into_iter()
        .enumerate()
        .map(|(i, b)| (PINS[i], "input", vec![b]))
        .collect();
    pins.push(("O", "output", vec![n(out)]));
    (name, ty, json!({ "INIT": init }), pins)
}

const CLK: (&str, &str, Vec<u64>) = ("clk", "input", Vec::new());

fn ports() -> Vec<(&'static str, &'static str, Vec<u64>)> {
    let mut c = CLK;
    c.2 = vec![1];
    vec![c]
}

#[test]
fn lut_levels_between_registers() {
    // FF q=10 → LUT2 (I0) → LUT6 (I0) → FF d; the LUT6's other inputs from a second FF
    let nl = netlist(
        &[
            ff("a", n(20), 10),
            ff("b", n(20), 12),
            lut("l1", 2, xor_init(2), vec![n(10), n(12)], 11),
            lut(
                "l2",
                6,
                xor_init(6),
                vec![n(11), n(12), n(12), n(12), n(12), n(12)],
                13,
            ),
            ff("z", n(13), 20),
        ],
        &ports(),
    );
    let t = analyze(&nl, "top").unwrap();
    // 303 clock→Q, 200 net, 238 LUT2 I0, 200 net, 642 LUT6 I0, 200 net (one sink: the FF z),
    // setup 0; the paths from b through the fast pins are shorter
    assert_eq!(t.period_ps, 303 + 200 + 238 + 200 + 642 + 200, "{t:?}");
    assert_eq!(t.kind, "FDRE input");
    assert!(
        t.path.first().unwrap().at.starts_with("a (FDRE).Q"),
        "{:?}",
        t.path
    );
    assert!(
        t.path.last().unwrap().at.starts_with("z (FDRE).D"),
        "{:?}",
        t.path
    );
}

#[test]
fn an_input_the_function_ignores_is_no_arc() {
    // LUT2 with INIT = I1 (0b1100): the slow I0 pin does not reach O
    let nl = netlist(
        &[
            ff("a", n(20), 10),
            ff("b", n(20), 12),
            lut("l", 2, "1100".into(), vec![n(10), n(12)], 11),
            ff("z", n(11), 20),
        ],
        &ports(),
    );
    let t = analyze(&nl, "top").unwrap();
    assert_eq!(t.period_ps, 303 + 200 + 127 + 200);
    assert!(t.path[0].at.starts_with("b (FDRE)"), "{:?}", t.path);
}

#[test]
fn carry_chains_use_their_dedicated_routes() {
    // FF → LUT1 (one sink) → CARRY4 S[0] → CO[3] → next CARRY4 CI → O[3] → FF
    let c4 = |name: &'static str, ci: Value, s0: Value, co3: u64, o3: u64, base: u64| {
        (
            name,
            "CARRY4",
            json!({}),
            vec![
                ("CI", "input", vec![ci]),
                ("CYINIT", "input", vec![json!("0")]),
                (
                    "DI",
                    "input",
                    vec![json!("0"), json!("0"), json!("0"), json!("0")],
                ),
                ("S", "input", vec![s0, json!("0"), json!("0"), json!("0")]),
                (
                    "O",
                    "output",
                    vec![n(base), n(base + 1), n(base + 2), n(o3)],
                ),
                (
                    "CO",
                    "output",
                    vec![n(base + 3), n(base + 4), n(base + 5), n(co3)],
                ),
            ],
        )
    };
    let nl = netlist(
        &[
            ff("a", n(20), 10),
            lut("l", 1, "01".into(), vec![n(10)], 11),
            c4("c0", json!("0"), n(11), 12, 13, 100),
            c4("c1", n(12), json!("0"), 14, 15, 200),
            ff("z", n(15), 20),
        ],
        &ports(),
    );
    let t = analyze(&nl, "top").unwrap();
    // 303 + 200 + 127 (LUT1) + 0 + 508 (S0→CO3) + 0 + 313 (CI→O3) + 200
    assert_eq!(
        t.period_ps,
        303 + 200 + 127 + 508 + 313 + 200,
        "{:?}",
        t.path
    );
}

#[test]
fn fanout_ports_and_block_ram_outputs() {
    // a net with five sinks costs 200 + 4 × 20
    let mut cells = vec![ff("a", n(20), 10)];
    for (i, name) in ["l0", "l1", "l2", "l3", "l4"].into_iter().enumerate() {
        cells.push(lut(name, 1, "01".into(), vec![n(10)], 30 + i as u64));
    }
    cells.push(ff("z", n(30), 20));
    let t = analyze(&netlist(&cells, &ports()), "top").unwrap();
    assert_eq!(t.period_ps, 303 + 280 + 127 + 200);
    // input port → LUT1 → output port
    let mut p = ports();
    p.push(("x", "input", vec![40]));
    p.push(("y", "output", vec![41]));
    let t = analyze(
        &netlist(&[lut("l", 1, "01".into(), vec![n(40)], 41)], &p),
        "top",
    )
    .unwrap();
    assert_eq!(t.period_ps, 200 + 127 + 200);
    assert_eq!(t.kind, "output port");
    // a block RAM read without and with its output register, into a flip-flop
    for (reg, clk_to_do) in [("0", 2454), ("1", 882)] {
        let ram = (
            "m",
            "RAMB18E1",
            json!({ "DOB_REG": reg }),
            vec![
                ("CLKBWRCLK", "input", vec![n(1)]),
                ("ADDRBWRADDR", "input", vec![n(10)]),
                ("DOBDO", "output", vec![n(50)]),
            ],
        );
        let t = analyze(
            &netlist(&[ff("a", n(20), 10), ram, ff("z", n(50), 20)], &ports()),
            "top",
        )
        .unwrap();
        assert_eq!(t.period_ps, clk_to_do + 200, "DOB_REG={reg}");
    }
}

#[test]
fn dsp_registers_and_their_inner_paths() {
    // AREG = 1, no MREG, PREG = 1: A's setup 254, P 329 after the clock; inside, AREG → PREG
    // through the multiplier: 2739 (A into PREG) − 254 = 2485
    let dsp = (
        "d",
        "DSP48E1",
        json!({"AREG": "00000000000000000000000000000001", "BREG": "00000000000000000000000000000000",
               "MREG": "00000000000000000000000000000000", "PREG": "1", "CREG": "0",
               "USE_MULT": "MULTIPLY", "USE_DPORT": "FALSE"}),
        vec![
            ("CLK", "input", vec![n(1)]),
            ("A", "input", vec![n(10)]),
            ("P", "output", vec![n(60)]),
        ],
    );
    let t = analyze(
        &netlist(&[ff("a", n(20), 10), dsp, ff("z", n(60), 20)], &ports()),
        "top",
    )
    .unwrap();
    assert_eq!(t.period_ps, 2485);
    assert_eq!(t.kind, "DSP48E1 internal");
}

#[test]
fn loops_and_unknown_cells_are_refused() {
    let nl = netlist(
        &[
            lut("p", 2, xor_init(2), vec![n(10), n(11)], 11),
            lut("q", 1, "01".into(), vec![n(11)], 10),
        ],
        &ports(),
    );
    let e = analyze(&nl, "top").unwrap_err();
    assert!(e.message.contains("combinational loop"), "{e}");
    let nl = netlist(&[("w", "$_XOR_", json!({}), vec![])], &ports());
    let e = analyze(&nl, "top").unwrap_err();
    assert!(e.message.contains("$_XOR_"), "{e}");
    assert!(
        analyze("{}", "top")
            .unwrap_err()
            .message
            .contains("no module")
    );
}

/// Through Yosys: instantiated primitives keep their structure, and the flow of `mlp2rtl
/// timing` (synth_xilinx, flatten, write_json) gives the hand-summed path.
#[test]
fn yosys_netlist_of_known_primitives() {
    if !common::tool("yosys") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let v = dir.path().join("chain.v");
    let init = format!("64'h{:016x}", 0x6996966996696996u64);
    std::fs::write(
        &v,
        format!(
            "module chain(input wire clk, input wire [5:0] x, output wire y);
  wire q0, l1, l2, l3;
  FDRE r0 (.C(clk), .CE(1'b1), .R(1'b0), .D(x[0]), .Q(q0));
  LUT6 #(.INIT({init})) u1 (.I0(q0), .I1(x[1]), .I2(x[2]), .I3(x[3]), .I4(x[4]), .I5(x[5]), .O(l1));
  LUT6 #(.INIT({init})) u2 (.I0(l1), .I1(x[1]), .I2(x[2]), .I3(x[3]), .I4(x[4]), .I5(x[5]), .O(l2));
  LUT6 #(.INIT({init})) u3 (.I0(l2), .I1(x[1]), .I2(x[2]), .I3(x[3]), .I4(x[4]), .I5(x[5]), .O(l3));
  FDRE r1 (.C(clk), .CE(1'b1), .R(1'b0), .D(l3), .Q(y));
endmodule
"
        ),
    )
    .unwrap();
    let t = mlp2rtl::timing::synthesize_and_analyze(&[v], "chain").unwrap();
    // 303 + 3 × (200 + 642) + 200; the inputs x fan out to three LUTs each, but their paths
    // start at 0 and are shorter
    assert_eq!(t.period_ps, 303 + 3 * (200 + 642) + 200, "{:?}", t.path);
}

/// `mlp2rtl timing` on a generated folder: the figure and the path, the same twice.
#[test]
fn timing_command_on_a_generated_design() {
    if !common::tool("yosys") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let bin = env!("CARGO_BIN_EXE_mlp2rtl");
    let o = std::process::Command::new(bin)
        .current_dir(common::root())
        .args(["models/small/tiny_tanh.json", "--target", "zynq7020", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success());
    let run = || {
        let o = std::process::Command::new(bin)
            .arg("timing")
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8(o.stdout).unwrap()
    };
    let a = run();
    assert_eq!(a, run(), "deterministic");
    assert!(a.starts_with("timing tiny_tanh: longest path "), "{a}");
    assert!(a.contains("estimated Fmax"), "{a}");
    assert!(a.contains("at 200 MHz (5.000 ns): slack"), "{a}");
    common::report(&a);
    // a netlist without --top is a usage error
    let o = std::process::Command::new(bin)
        .args(["timing", "Cargo.toml"])
        .current_dir(common::root())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}
