//! Closed loop: the generated RTL of models/cartpole.json (zynq7020, default options), Verilated
//! and stepped cycle by cycle, balances the cartpole — swing-up from hanging within 6 s, RMS
//! angle < 0.2° and |position error| < 1 cm at every hold, no bounce, max |x| < 0.19 m — at
//! 1 kHz and at 50 Hz over the default 25 s scenario; its loop is identical to the fixed-point
//! reference's at every step, and a reference that differs from the RTL stops the run at the
//! first step where they differ. 32 seeded random starts are all up within 6 s: those run with
//! the fixed-point reference, which the RTL runs here prove equal to the hardware at every step.
//!
//! The RTL of models/f1tenth.json drives one lap of RCA2 at speed factor 1.1 from the paper's start,
//! equal to the reference at every control step; the car's command line is checked without the RTL.
//!
//! Without Verilator the RTL tests print a note and pass, except under CI (CI=true).

use mlp2rtl::CompileOptions;
use mlp2rtl::closed_loop::scenario::Scenario;
use mlp2rtl::closed_loop::starts::random_starts;
use mlp2rtl::closed_loop::{
    Controller, FloatNet, Kind, Metrics, Timing, metrics, quantize_inputs, simulate,
};
use mlp2rtl::error::ErrorKind;
use mlp2rtl::model::{LayerKind, LoadOptions, Network, load_file};
use mlp2rtl::plant::cartpole::{self, Params};
use mlp2rtl::reference::Reference;
use mlp2rtl::verif::find_verilator;
use mlp2rtl::verif::stepper::Stepper;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

fn in_ci() -> bool {
    std::env::var("CI")
        .map(|v| !v.is_empty() && v != "0" && !v.eq_ignore_ascii_case("false"))
        .unwrap_or(false)
}

fn cartpole() -> Network {
    load_file(Path::new("models/cartpole.json"), &LoadOptions::default()).unwrap()
}

/// The upstream float weights (bundled in models/upstream).
fn float_net() -> Option<FloatNet> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let p = root.join("models/upstream/cartpole-7-32-32-1/float-weights.json");
    Some(FloatNet::load(&p, 7, &cartpole::INPUT_SCALE).unwrap())
}

fn hw() -> CompileOptions {
    CompileOptions::new(mlp2rtl::target::find("zynq7020").unwrap())
}

fn cache() -> PathBuf {
    PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("closed-loop")
}

fn assert_meets(m: &Metrics, what: &str) {
    eprintln!(
        "{what}: swing-up {:?} s, worst RMS {:.4}°, worst |position error| {:.2} mm, max |x| {:.4} m, {} bounce(s), holds {:?}",
        m.swing_up,
        m.worst_rms_deg(),
        m.worst_position_error() * 1e3,
        m.max_abs_x,
        m.bounces,
        m.holds
            .iter()
            .map(|h| (h.position, h.settle, h.position_error, h.rms_deg))
            .collect::<Vec<_>>()
    );
    let up = m.swing_up.expect("the pole must come up and stay up");
    assert!(up <= 6.0, "{what}: swing-up took {up} s");
    assert_eq!(m.holds.len(), 4, "{what}: the default scenario has 4 holds");
    for h in &m.holds {
        assert!(
            h.rms_deg < 0.2,
            "{what}: hold at {} s: RMS {}°",
            h.start,
            h.rms_deg
        );
        assert!(
            h.position_error.abs() < 0.01,
            "{what}: hold at {} s: position error {} m",
            h.start,
            h.position_error
        );
    }
    assert_eq!(m.bounces, 0, "{what}: bounces");
    assert!(m.max_abs_x < 0.19, "{what}: max |x| {}", m.max_abs_x);
    assert!(m.failures().is_empty(), "{what}: {:?}", m.failures());
}

#[test]
fn rtl_in_the_loop_balances_the_cartpole() {
    if let Err(e) = find_verilator() {
        assert_eq!(e.kind, ErrorKind::Tool);
        if in_ci() {
            panic!("CI=true but Verilator is missing: {e}");
        }
        eprintln!("note: skipping: {e}");
        return;
    }
    let t0 = Instant::now();
    let net = cartpole();
    let art = mlp2rtl::compile(&net, &hw()).unwrap();
    let dp = &art.sched.dp;
    let float = float_net();
    let mut ctrls: Vec<Controller> = Vec::new();
    if let Some(f) = &float {
        ctrls.push(Controller::Float(f.clone()));
    }
    ctrls.push(Controller::reference(&net));
    ctrls.push(Controller::rtl(&net, dp, &art.verilog, &cache()).unwrap());
    eprintln!(
        "compile + Verilator harness: {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    let params = Params::default();
    let scen = Scenario::default_cartpole();
    for (rate, controls) in [(1000.0, 25_001), (50.0, 1_251)] {
        let t = Instant::now();
        let timing = Timing::new(rate, 25.0, None).unwrap();
        let traces = simulate(&params, &timing, &scen, &mut ctrls).unwrap();
        eprintln!("{rate} Hz: {:.1} s", t.elapsed().as_secs_f64());
        let by = |k: Kind| traces.iter().find(|t| t.kind == k).unwrap();
        let (r, h) = (by(Kind::Reference), by(Kind::Rtl));
        assert_eq!(
            h.q_raw.len(),
            controls,
            "one RTL evaluation per control step"
        );
        // the hardware's loop is the reference's loop, step for step
        assert_eq!(
            h.q_raw, r.q_raw,
            "{rate} Hz: RTL Q differs from the reference"
        );
        assert_eq!(h.states, r.states, "{rate} Hz: the RTL's plant differs");
        assert_eq!(h.cycles, Some((dp.latency as u64, dp.latency as u64)));
        let m = Metrics::of(h, &scen, timing.dt);
        assert_meets(&m, &format!("RTL at {rate} Hz"));
        if let Some(f) = traces.iter().find(|t| t.kind == Kind::Float) {
            assert_meets(
                &Metrics::of(f, &scen, timing.dt),
                &format!("float at {rate} Hz"),
            );
            assert_ne!(
                f.states, r.states,
                "the float loop is not the fixed-point loop"
            );
        }
    }
    drop(ctrls);

    // A reference that differs from the hardware (one first-layer weight of the position input
    // moved by 2^-4): the run must stop at the first control step where the two outputs differ,
    // found here independently along the reference's own trajectory (identical to the RTL's up
    // to that step).
    let mut other = net.clone();
    let LayerKind::Dense(d) = &mut other.layers[0].kind else {
        panic!("layer 0 is dense")
    };
    d.w[3][0] += 64;
    let timing = Timing::new(50.0, 25.0, None).unwrap();
    let traces = simulate(&params, &timing, &scen, &mut [Controller::reference(&net)]).unwrap();
    let targets = scen.step_targets(timing.dt, timing.steps);
    let (ra, rb) = (Reference::new(&net), Reference::new(&other));
    let first = (0..traces[0].q_raw.len())
        .find(|&k| {
            let i = k * timing.steps_per_control;
            let x = cartpole::network_inputs(&traces[0].states[i], targets[i].0, targets[i].1);
            let c = quantize_inputs(&net, &x);
            ra.eval(&c) != rb.eval(&c)
        })
        .expect("the changed weight must matter at some step");
    assert!(
        first > 0,
        "x = 0 at the start: the change cannot show at step 0"
    );
    let stepper = Stepper::start(dp, &art.verilog, &cache()).unwrap();
    let mut bad = [Controller::Rtl(
        &other,
        Reference::new(&other),
        Box::new(stepper),
    )];
    let e = simulate(&params, &timing, &scen, &mut bad).unwrap_err();
    eprintln!("{}", e.message);
    assert_eq!(e.kind, ErrorKind::Mismatch);
    assert!(
        e.message
            .contains(&format!("differ at control step {first} (")),
        "expected the first difference at control step {first}: {}",
        e.message
    );
    eprintln!("total {:.1} s", t0.elapsed().as_secs_f64());
}

#[test]
fn bundled_default_scenario_is_the_built_in_one() {
    let params = Params::default();
    let mut f =
        Scenario::load(Path::new("models/scenarios/cartpole-default.json"), &params).unwrap();
    let d = Scenario::default_cartpole();
    assert_eq!(f.name, "cartpole-default");
    f.name = d.name.clone();
    assert_eq!(f, d);
    let du = Scenario::load(Path::new("models/scenarios/cartpole-down-up.json"), &params).unwrap();
    assert_eq!(du.changes.len(), 3);
    assert_eq!(
        (du.changes[1].equilibrium, du.changes[1].position),
        (-1.0, 0.0)
    );
    assert_eq!(
        (du.changes[2].equilibrium, du.changes[2].position),
        (1.0, 0.05)
    );
}

#[test]
fn random_starts_are_up_within_6_s() {
    let net = cartpole();
    let float = float_net();
    let params = Params::default();
    for rate in [1000.0, 50.0] {
        let t = Instant::now();
        let sums = random_starts(&params, rate, None, 32, 2026, || {
            let mut v = vec![];
            if let Some(f) = &float {
                v.push(Controller::Float(f.clone()));
            }
            v.push(Controller::reference(&net));
            v
        })
        .unwrap();
        for s in &sums {
            eprintln!(
                "{rate} Hz: {} ({:.1} s)",
                s.line(),
                t.elapsed().as_secs_f64()
            );
        }
        let r = sums.iter().find(|s| s.kind == Kind::Reference).unwrap();
        assert_eq!(r.times.len(), 32);
        assert_eq!(
            r.up_within(metrics::MAX_SWING_UP),
            32,
            "{rate} Hz: swing-up times {:?}",
            r.times
        );
    }
}

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_mlp2rtl"))
}

#[test]
fn command_line_outputs_and_errors() {
    let dir = tempfile::tempdir().unwrap();
    let scen = dir.path().join("short.json");
    std::fs::write(
        &scen,
        r#"{ "description": "up from hanging, then a step", "duration": 6,
             "initial": { "theta": 3.141592653589793 },
             "targets": [ { "t": 0, "equilibrium": 1, "position": 0 }, { "t": 5, "position": 0.05 } ] }"#,
    )
    .unwrap();
    let run = |out: &Path| {
        let o = bin()
            .args([
                "closed-loop",
                "models/cartpole.json",
                "--no-rtl",
                "--rate-hz",
                "50",
            ])
            .arg("--scenario")
            .arg(&scen)
            .arg("-o")
            .arg(out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8(o.stdout).unwrap()
    };
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let text = run(&a);
    run(&b);
    assert!(text.contains("swing-up time [s]"), "{text}");
    assert!(text.contains("hold 5.0–6.0 s: up, x* = +0.050 m"), "{text}");
    for f in ["metrics.txt", "trace.csv", "plot.svg"] {
        let (x, y) = (
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
        );
        assert_eq!(x, y, "{f} is not byte-identical across runs");
    }
    let csv = std::fs::read_to_string(a.join("trace.csv")).unwrap();
    // 6 s at 2 ms steps, from t = 0, plus the header
    assert_eq!(csv.lines().count(), 3001 + 1);
    assert!(csv.starts_with("t,target_equilibrium,target_position,reference_theta,"));
    assert!(
        std::fs::read_to_string(a.join("plot.svg"))
            .unwrap()
            .starts_with("<svg")
    );

    // errors: exit 2, message names the field; nothing written
    let bad = dir.path().join("bad.json");
    std::fs::write(
        &bad,
        r#"{ "initial": { "theta": 0 }, "targets": [ { "t": 0, "equilibrium": 0.5, "position": 0 } ] }"#,
    )
    .unwrap();
    let out = dir.path().join("never");
    let o = bin()
        .args([
            "closed-loop",
            "models/cartpole.json",
            "--no-rtl",
            "--scenario",
        ])
        .arg(&bad)
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("targets[0].equilibrium = 0.5"), "{err}");
    assert!(!out.exists());
    let o = bin()
        .args(["closed-loop", "models/cartpole.json"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("--target is required"), "{err}");
    let o = bin()
        .args(["closed-loop", "models/small/tiny_2_2_1.json", "--no-rtl"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("the cartpole plant needs 7 inputs"), "{err}");
}

#[test]
fn metrics_on_a_hand_made_trace() {
    use mlp2rtl::closed_loop::Trace;
    use mlp2rtl::closed_loop::scenario::Change;
    use mlp2rtl::plant::cartpole::State;
    // 10 s at dt = 10 ms; target 0 until 5 s, then +0.1 m
    let dt = 0.01;
    let scen = Scenario {
        name: "hand".into(),
        description: String::new(),
        duration: 10.0,
        initial: State::default(),
        changes: vec![
            Change {
                t: 0.0,
                equilibrium: 1.0,
                position: 0.0,
            },
            Change {
                t: 5.0,
                equilibrium: 1.0,
                position: 0.1,
            },
        ],
    };
    let states: Vec<State> = (0..=1000)
        .map(|k| {
            // hanging until 1.2 s, one pass through upright at 0.5 s, up from 1.2 s with an
            // alternating ±0.001 rad wobble; x: 0 then a step reaching 0.1 + 2 mm at 6.5 s
            let theta = if k == 50 {
                0.0
            } else if k < 120 {
                3.0
            } else if k % 2 == 0 {
                0.001
            } else {
                -0.001
            };
            let x = if k < 500 {
                0.004
            } else if k < 650 {
                0.05
            } else {
                0.102
            };
            State {
                theta,
                theta_d: 0.0,
                x,
                x_d: 0.0,
            }
        })
        .collect();
    let n = states.len();
    let tr = Trace {
        kind: Kind::Reference,
        states,
        q: vec![0.0; n],
        q_raw: vec![],
        bounces: 0,
        cycles: None,
    };
    let m = Metrics::of(&tr, &scen, dt);
    let close = |a: f64, b: f64| (a - b).abs() < 1e-9;
    assert!(close(m.swing_up.unwrap(), 1.2), "{:?}", m.swing_up);
    assert_eq!(m.holds.len(), 2);
    let (h0, h1) = (&m.holds[0], &m.holds[1]);
    assert!(close(h0.start, 0.0) && close(h0.end, 5.0) && close(h1.start, 5.0));
    assert!(
        close(h1.end, 10.0),
        "the last hold ends at the last sample: {}",
        h1.end
    );
    assert!(close(h0.reached.unwrap(), 1.2));
    // x = 4 mm from the target: within 1 cm from the start, so it settles when the pole is up
    assert!(close(h0.settle.unwrap(), 1.2));
    assert!(close(h0.position_error, 0.004));
    // second hold: x reaches the 1 cm band at 6.5 s, 1.5 s after the hold's start
    assert!(close(h1.settle.unwrap(), 1.5), "{:?}", h1.settle);
    assert!(close(h1.reached.unwrap(), 0.0));
    assert!(close(h1.position_error, 0.002));
    // the wobble: RMS 0.001 rad over the second halves
    for h in [h0, h1] {
        assert!(
            (h.rms_deg - 0.001f64.to_degrees()).abs() < 1e-9,
            "{}",
            h.rms_deg
        );
    }
    assert!(close(m.max_abs_x, 0.102));
    assert!(m.failures().is_empty(), "{:?}", m.failures());
}

// ---- the F1TENTH car ----

fn f1tenth_setup(laps: usize) -> mlp2rtl::closed_loop::car::Setup {
    use mlp2rtl::closed_loop::car::Setup;
    use mlp2rtl::plant::track::Track;
    let up = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/upstream/f1tenth-64-64-64-2");
    let track = Track::load("RCA2", &up.join("track")).unwrap();
    let (ni, no) = Setup::normalization(&up.join("NI_2024-02-07_15-33-41.csv")).unwrap();
    Setup::new(track, 1.1, laps, ni, no)
}

/// One lap of RCA2 at F = 1.1 from the paper's start with the RTL of models/f1tenth.json
/// (zynq7020, default options) in the loop: equal to the reference at every control step, no
/// crash, the lap near the float network's.
#[test]
fn rtl_in_the_loop_drives_one_lap_of_rca2() {
    use mlp2rtl::closed_loop::car::{self, CarController, CarMetrics, DEFAULT_START, FloatMlp};
    use mlp2rtl::plant::f1tenth::State;
    if let Err(e) = find_verilator() {
        assert_eq!(e.kind, ErrorKind::Tool);
        if in_ci() {
            panic!("CI=true but Verilator is missing: {e}");
        }
        eprintln!("note: skipping: {e}");
        return;
    }
    let t0 = Instant::now();
    let net = load_file(Path::new("models/f1tenth.json"), &LoadOptions::default()).unwrap();
    assert!(car::check_model(&net).unwrap().is_empty());
    let art = mlp2rtl::compile(&net, &hw()).unwrap();
    let dp = &art.sched.dp;
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let float = FloatMlp::load(
        &root.join("models/upstream/f1tenth-64-64-64-2/float-weights.json"),
        &car::input_names(),
        &car::OUTPUT_NAMES,
    )
    .unwrap();
    let mut ctrls = vec![
        CarController::Float(float),
        CarController::reference(&net),
        CarController::rtl(&net, dp, &art.verilog, &cache()).unwrap(),
    ];
    eprintln!(
        "compile + Verilator harness: {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    let t = Instant::now();
    let setup = f1tenth_setup(1);
    let start = State::at(DEFAULT_START.0, DEFAULT_START.1, DEFAULT_START.2);
    let traces = car::simulate(&setup, start, &mut ctrls).unwrap();
    eprintln!("one lap: {:.1} s", t.elapsed().as_secs_f64());
    let (f, r, h) = (&traces[0], &traces[1], &traces[2]);
    assert_eq!(
        (f.kind, r.kind, h.kind),
        (Kind::Float, Kind::Reference, Kind::Rtl)
    );
    // the hardware's loop is the reference's loop, step for step
    assert_eq!(
        h.samples, r.samples,
        "the RTL's run differs from the reference's"
    );
    assert_eq!(h.cycles, Some((dp.latency as u64, dp.latency as u64)));
    // one RTL evaluation per control step, up to the lap's completion
    assert_eq!(
        h.samples.len(),
        (h.completions[0] / 0.02).round() as usize + 1
    );
    for tr in [f, h] {
        let m = CarMetrics::of(tr);
        eprintln!("{:?}: {m:?}", tr.kind);
        assert_eq!(m.crashed, None, "{:?}", tr.kind);
        assert_eq!(m.laps_completed, 1, "{:?}", tr.kind);
        let lap = m.lap_times[0];
        assert!((15.0..18.0).contains(&lap), "{:?}: lap {lap} s", tr.kind);
        assert!(m.d_mean <= 0.10 && m.d_max <= 0.45, "{:?}: {m:?}", tr.kind);
    }
    // the fixed-point and the float network drive nearly the same lap
    let (mf, mh) = (CarMetrics::of(f), CarMetrics::of(h));
    assert!((mf.lap_times[0] - mh.lap_times[0]).abs() < 0.3);
}

/// The car's command line without the RTL: byte-identical outputs, the JSON's fields, `--check`,
/// the sweep, and errors naming the file and field (exit 2).
#[test]
fn f1tenth_command_line() {
    let dir = tempfile::tempdir().unwrap();
    let run = |out: &Path, extra: &[&str]| {
        bin()
            .args([
                "closed-loop",
                "models/f1tenth.json",
                "--no-rtl",
                "--laps",
                "2",
                "--float-weights",
                "models/upstream/f1tenth-64-64-64-2/float-weights.json",
            ])
            .args(extra)
            .arg("-o")
            .arg(out)
            .output()
            .unwrap()
    };
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let o = run(&a, &["--check"]);
    let txt = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{txt}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(txt.contains("checks (reference): PASS"), "{txt}");
    assert!(run(&b, &[]).status.success());
    for f in ["metrics.txt", "metrics.json", "trace.csv", "plot.svg"] {
        let (x, y) = (
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
        );
        assert!(x == y, "{f} differs between two runs");
    }
    let js: serde_json::Value =
        serde_json::from_slice(&std::fs::read(a.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(js["track"], "RCA2");
    assert_eq!(js["speed_factor"], 1.1);
    assert_eq!(js["rtl_equals_reference"], serde_json::Value::Null);
    for k in ["float", "reference"] {
        let r = &js[k];
        assert_eq!(r["laps_completed"], 2, "{k}");
        assert_eq!(r["crashed"], false, "{k}");
        assert_eq!(r["lap_times_s"].as_array().unwrap().len(), 2, "{k}");
        for f in ["lap_time_mean_s", "d_mean_m", "d_max_m"] {
            assert!(r[f].as_f64().is_some(), "{k}.{f}");
        }
    }
    let csv = std::fs::read_to_string(a.join("trace.csv")).unwrap();
    assert!(
        csv.starts_with("t,float_x,float_y,float_psi,"),
        "{}",
        &csv[..80]
    );
    // a sweep: F = 1.3 crashes within the first lap; --check on it fails with status 1
    let c = dir.path().join("c");
    let o = run(&c, &["--speed-factor", "1.3,1.1", "--check"]);
    let txt = String::from_utf8_lossy(&o.stdout);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{txt}{err}");
    assert!(txt.contains("F = 1.3: float crashes"), "{txt}");
    assert!(txt.contains("F = 1.1: float completes 2 laps"), "{txt}");
    assert!(err.contains("misses the thresholds"), "{err}");
    let js: serde_json::Value =
        serde_json::from_slice(&std::fs::read(c.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(js["sweep"].as_array().unwrap().len(), 2);
    assert_eq!(js["sweep"][0]["reference"]["crashed"], true);
    // errors
    let bad = dir.path().join("bad_wp.csv");
    std::fs::write(
        &bad,
        "#s_m,x_m,y_m,psi_rad,kappa_radpm,vx_mps,ax_mps2\n0,1,2,x,0,1,0\n",
    )
    .unwrap();
    let never = dir.path().join("never");
    let o = run(&never, &["--track", bad.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("bad_wp.csv") && err.contains("psi_rad"),
        "{err}"
    );
    let o = run(&never, &["--speed-factor", "1.1,fast"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("`fast`"), "{err}");
    let o = run(&never, &["--track", "nowhere.txt"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(!never.exists());
    // a cartpole model on the car
    let o = bin()
        .args([
            "closed-loop",
            "models/cartpole.json",
            "--plant",
            "f1tenth",
            "--no-rtl",
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("the f1tenth plant needs 64 inputs"), "{err}");
}
