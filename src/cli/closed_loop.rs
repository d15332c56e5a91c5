//! `mlp2rtl closed-loop`: the command line of closed-loop simulation (the library's
//! `closed_loop`).

use super::{HwArgs, LoadArgs};
use clap::Args;
use mlp2rtl::closed_loop::report::{self, RunInfo};
use mlp2rtl::closed_loop::scenario::Scenario;
use mlp2rtl::closed_loop::starts::{RANDOM_START_DURATION, random_starts};
use mlp2rtl::closed_loop::{Controller, FloatNet, Kind, Metrics, Timing, metrics, simulate};
use mlp2rtl::error::{Error, ErrorKind, Result};
use mlp2rtl::plant::cartpole::{self, Params};
use mlp2rtl::{Backend, CompileOptions};
use std::fmt::Write as _;
use std::path::PathBuf;

const EXAMPLES: &str = "\
Examples:
  mlp2rtl closed-loop models/cartpole.json --target zynq7020
  mlp2rtl closed-loop models/cartpole.json --target zynq7020 --rate-hz 50 \\
      --float-weights models/upstream/cartpole-7-32-32-1/float-weights.json
  mlp2rtl closed-loop models/cartpole.json --no-rtl --scenario models/scenarios/cartpole-down-up.json
  mlp2rtl closed-loop models/cartpole.json --target zynq7020 --random-starts 32 --check
  mlp2rtl closed-loop models/f1tenth.json --plant f1tenth --target zynq7020 --speed-factor 1.1 \
      --float-weights models/upstream/f1tenth-64-64-64-2/float-weights.json --check
  mlp2rtl closed-loop models/f1tenth.json --no-rtl --speed-factor 1.0,1.1,1.2

Exit status: 0 on success (with --check: and every threshold met), 2 for bad input, 1 when the RTL
differs from the reference at a control step, a tool fails, or (--check) a threshold is missed.";

#[derive(Args, Debug)]
#[command(after_help = EXAMPLES)]
pub struct ClosedLoopArgs {
    /// Model file (model.json v1) of the controller: for the cartpole, 7 inputs [angleD,
    /// angle_cos, angle_sin, position, positionD, target_equilibrium, target_position] and 1
    /// output Q; for the f1tenth car, 64 inputs [WYPT_REL_X_00, ..., steering_angle] and 2
    /// outputs [cs_a_0, cs_t_0].
    pub model: PathBuf,
    /// The plant: `cartpole` (the bundled controller's cart and pole) or `f1tenth` (the car on
    /// a race track); see docs/closed-loop.md. Default: f1tenth for a model with 64 inputs and
    /// 2 outputs, else cartpole.
    #[arg(long)]
    pub plant: Option<String>,
    /// f1tenth: the track, RCA2 or RCA1 (bundled in models/upstream/f1tenth-64-64-64-2/track
    /// beside the model) or a race-line file NAME_wp.csv with NAME.yaml and its image beside it.
    #[arg(long, default_value = "RCA2")]
    pub track: String,
    /// f1tenth: the speed factor F (the race line's speeds × F), or a comma-separated sweep
    /// (1.0,1.1,1.2).
    #[arg(long, default_value = "1.1")]
    pub speed_factor: String,
    /// f1tenth: laps to drive.
    #[arg(long, default_value_t = 10)]
    pub laps: usize,
    /// f1tenth: the normalisation statistics (min and max rows per column; default
    /// NI_2024-02-07_15-33-41.csv in models/upstream/f1tenth-64-64-64-2 beside the model).
    #[arg(long)]
    pub normalization: Option<PathBuf>,
    /// Control rate in Hz: the network runs every 1/rate seconds and Q is held in between.
    #[arg(long, default_value_t = 1000.0)]
    pub rate_hz: f64,
    /// Length of the run in seconds (default: the scenario's, 25 s for the default scenario).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Scenario file (JSON: initial state, targets over time; see docs/closed-loop.md). Default:
    /// start hanging, keep up, target 0 → +0.1 m at 10 s → −0.1 m at 15 s → 0 at 20 s.
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// The network's float weights (float-weights.json: layers of kernel, bias, activation) to
    /// run the float controller beside the fixed-point ones.
    #[arg(long)]
    pub float_weights: Option<PathBuf>,
    /// Integration step in ms (default: the largest divisor of the control period up to 2 ms).
    #[arg(long)]
    pub dt_ms: Option<f64>,
    /// Leave the RTL out (no Verilator): only the reference (and float) controllers.
    #[arg(long)]
    pub no_rtl: bool,
    /// Also run this many random initial states (seeded by --seed) for 10 s each, keeping the
    /// pole up at x = 0, with the reference (and float) controllers; report how many are up
    /// within 6 s. f1tenth: random starts on the race line, --laps each, with the reference (and
    /// float), the RTL on the first one.
    #[arg(long, default_value_t = 0)]
    pub random_starts: usize,
    /// Seed of --random-starts.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Exit with status 1 when the RTL (or, with --no-rtl, the reference) misses a pass
    /// threshold: up within 6 s, RMS angle < 0.2° and |position error| < 1 cm at every hold, no
    /// bounce, max |x| < 0.19 m (and every random start up within 6 s). f1tenth, at the first
    /// speed factor: the laps without a crash, mean lap time within 10% of the paper's 17.51 s,
    /// d_mean <= 0.10 m, d_max <= 0.45 m (and every random start completes the laps).
    #[arg(long)]
    pub check: bool,
    /// Output folder for metrics.txt, trace.csv and plot.svg (f1tenth: and metrics.json; default
    /// rtl-out/<name>-closed-loop, beside the compile output rtl-out/<name>).
    #[arg(long, short = 'o')]
    pub out: Option<PathBuf>,
    /// Overwrite an output folder that holds files mlp2rtl did not generate.
    #[arg(long)]
    pub force: bool,
    /// Target device of the RTL (see `mlp2rtl targets`); required unless --no-rtl.
    #[arg(long, short = 't')]
    pub target: Option<String>,
    /// Resource budget (as for compile).
    #[arg(long)]
    pub budget: Option<String>,
    /// Clock in MHz (as for compile); the latency in µs is at this clock.
    #[arg(long, default_value_t = 200.0)]
    pub clock_mhz: f64,
    /// latency or area (as for compile).
    #[arg(long, default_value = "latency")]
    pub objective: String,
    /// With --objective area: the largest latency allowed, in ns.
    #[arg(long)]
    pub max_latency_ns: Option<f64>,
    #[command(flatten)]
    pub load: LoadArgs,
}

pub fn run(a: &ClosedLoopArgs) -> Result<()> {
    let net = super::load(&a.model, &a.load)?;
    let plant = match a.plant.as_deref() {
        Some(p) => p,
        None if net.input.size == 64 && net.output_size() == 2 => "f1tenth",
        None => "cartpole",
    };
    match plant {
        "cartpole" => {}
        "f1tenth" => return run_f1tenth(a, &net),
        p => {
            return Err(Error::new(
                ErrorKind::Usage,
                format!("--plant `{p}`: expected cartpole or f1tenth"),
            ));
        }
    }
    for w in mlp2rtl::closed_loop::check_cartpole_model(&net)? {
        eprintln!("warning: {w}");
    }
    let params = Params::default();
    let mut scen = match &a.scenario {
        Some(p) => Scenario::load(p, &params)?,
        None => Scenario::default_cartpole(),
    };
    if let Some(d) = a.duration {
        scen.duration = d;
    }
    let dt = a.dt_ms.map(|d| d * 1e-3);
    let timing = Timing::new(a.rate_hz, scen.duration, dt)?;
    let float = match &a.float_weights {
        Some(p) => Some(FloatNet::load(p, 7, &cartpole::INPUT_SCALE)?),
        None => None,
    };
    let hw = HwArgs {
        target: a.target.clone(),
        budget: a.budget.clone(),
        clock_mhz: a.clock_mhz,
        objective: a.objective.clone(),
        max_latency_ns: a.max_latency_ns,
        load: a.load.clone(),
        ..Default::default()
    };
    let mut ctrls: Vec<Controller> = Vec::new();
    if let Some(f) = &float {
        ctrls.push(Controller::Float(f.clone()));
    }
    ctrls.push(Controller::reference(&net));
    let mut target = None;
    if !a.no_rtl {
        if a.target.is_none() {
            return Err(Error::new(
                ErrorKind::Usage,
                format!(
                    "--target is required for the RTL in the loop (one of: {}), or pass --no-rtl",
                    mlp2rtl::target::names()
                ),
            ));
        }
        let mut opts = CompileOptions::try_from(&hw)?;
        opts.backend = Backend::Verilog;
        let art = mlp2rtl::compile(&net, &opts)?;
        let cache = mlp2rtl::output::cache_dir();
        ctrls.push(Controller::rtl(&net, &art.sched.dp, &art.verilog, &cache)?);
        target = Some((art.dev.name, a.clock_mhz));
    }
    let traces = simulate(&params, &timing, &scen, &mut ctrls)?;
    drop(ctrls);
    let ms: Vec<Metrics> = traces
        .iter()
        .map(|t| Metrics::of(t, &scen, timing.dt))
        .collect();
    let info = RunInfo {
        model: &net.name,
        model_hash: &net.hash,
        plant: "cartpole",
        timing: &timing,
        scenario: &scen,
        target,
        float_source: float.as_ref().map(|f| f.source.as_str()),
    };
    let mut text = report::metrics_text(&info, &traces, &ms);
    let mut starts_ok = true;
    if a.random_starts > 0 {
        let sums = random_starts(&params, a.rate_hz, dt, a.random_starts, a.seed, || {
            let mut v = Vec::new();
            if let Some(f) = &float {
                v.push(Controller::Float(f.clone()));
            }
            v.push(Controller::reference(&net));
            v
        })?;
        text.push_str(&format!(
            "\nrandom starts ({}, seed {}; θ uniform, |θ̇| ≤ 1 rad/s, |x| ≤ 0.1 m, |ẋ| ≤ 0.2 m/s; {} s keeping up at x = 0):\n",
            a.random_starts, a.seed, RANDOM_START_DURATION
        ));
        for s in &sums {
            text.push_str(&s.line());
            text.push('\n');
        }
        starts_ok = sums
            .iter()
            .filter(|s| s.kind == Kind::Reference)
            .all(|s| s.up_within(metrics::MAX_SWING_UP) == s.times.len());
    }
    let csv = report::trace_csv(&timing, &scen, &traces);
    let svg = report::plot_svg(&info, &traces)
        .map_err(|e| Error::new(ErrorKind::Io, format!("drawing the plot: {e}")))?;
    let dir = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("rtl-out").join(format!("{}-closed-loop", net.name)));
    let files = vec![
        ("metrics.txt".to_string(), text.clone()),
        ("trace.csv".to_string(), csv),
        ("plot.svg".to_string(), svg),
    ];
    mlp2rtl::output::write_dir(&dir, &files, a.force)?;
    print!("{text}");
    println!(
        "wrote metrics.txt, trace.csv, plot.svg to {}",
        dir.display()
    );
    if a.check {
        let pick = traces
            .iter()
            .position(|t| t.kind == Kind::Rtl)
            .or_else(|| traces.iter().position(|t| t.kind == Kind::Reference))
            .unwrap_or(0);
        let mut f = ms[pick].failures();
        if !starts_ok {
            f.push("a random start is not up within 6 s".into());
        }
        if !f.is_empty() {
            return Err(Error::new(
                ErrorKind::Mismatch,
                format!(
                    "closed loop of `{}`: the {} controller misses the thresholds: {}",
                    net.name,
                    traces[pick].kind.label(),
                    f.join("; ")
                ),
            ));
        }
    }
    Ok(())
}

/// The bundled upstream folder of the f1tenth network beside the model file.
fn f1tenth_upstream(model: &std::path::Path) -> PathBuf {
    model
        .parent()
        .unwrap_or(std::path::Path::new("."))
        .join("upstream/f1tenth-64-64-64-2")
}

fn parse_speed_factors(s: &str) -> Result<Vec<f64>> {
    let mut v = Vec::new();
    for p in s.split(',') {
        match p.trim().parse::<f64>() {
            Ok(f) if f.is_finite() && f > 0.0 && f <= 3.0 => v.push(f),
            _ => {
                return Err(Error::new(
                    ErrorKind::Usage,
                    format!(
                        "--speed-factor `{s}`: `{}` is not a speed factor (a number above 0, at most 3)",
                        p.trim()
                    ),
                ));
            }
        }
    }
    Ok(v)
}

/// `closed-loop --plant f1tenth`.
fn run_f1tenth(a: &ClosedLoopArgs, net: &mlp2rtl::model::Network) -> Result<()> {
    use mlp2rtl::closed_loop::car::{
        self, CarController, CarMetrics, DEFAULT_START, FloatMlp, Setup,
    };
    use mlp2rtl::closed_loop::car_report::{self, CarInfo};
    use mlp2rtl::plant::f1tenth::State;
    use mlp2rtl::plant::track::Track;
    let usage = |m: String| Error::new(ErrorKind::Usage, m);
    if a.scenario.is_some() || a.duration.is_some() || a.dt_ms.is_some() || a.rate_hz != 1000.0 {
        return Err(usage(
            "--scenario, --duration, --dt-ms and --rate-hz are cartpole options; the f1tenth plant runs at 50 Hz with a 10 ms physics step for --laps laps".into(),
        ));
    }
    for w in car::check_model(net)? {
        eprintln!("warning: {w}");
    }
    if a.laps == 0 || a.laps > 100 {
        return Err(usage(format!("--laps {}: expected 1 to 100", a.laps)));
    }
    if a.random_starts > 64 {
        return Err(usage(format!(
            "--random-starts {}: at most 64 for the f1tenth plant",
            a.random_starts
        )));
    }
    let factors = parse_speed_factors(&a.speed_factor)?;
    let up = f1tenth_upstream(&a.model);
    let track = Track::load(&a.track, &up.join("track"))?;
    let ni = a
        .normalization
        .clone()
        .unwrap_or_else(|| up.join("NI_2024-02-07_15-33-41.csv"));
    let (norm_in, norm_out) = Setup::normalization(&ni)?;
    let float = match &a.float_weights {
        Some(p) => Some(FloatMlp::load(p, &car::input_names(), &car::OUTPUT_NAMES)?),
        None => None,
    };
    let hw = HwArgs {
        target: a.target.clone(),
        budget: a.budget.clone(),
        clock_mhz: a.clock_mhz,
        objective: a.objective.clone(),
        max_latency_ns: a.max_latency_ns,
        load: a.load.clone(),
        ..Default::default()
    };
    let mut rtl = None;
    let mut target = None;
    if !a.no_rtl {
        if a.target.is_none() {
            return Err(usage(format!(
                "--target is required for the RTL in the loop (one of: {}), or pass --no-rtl",
                mlp2rtl::target::names()
            )));
        }
        let mut opts = CompileOptions::try_from(&hw)?;
        opts.backend = Backend::Verilog;
        let art = mlp2rtl::compile(net, &opts)?;
        let cache = mlp2rtl::output::cache_dir();
        rtl = Some(CarController::rtl(
            net,
            &art.sched.dp,
            &art.verilog,
            &cache,
        )?);
        target = Some((art.dev.name, a.clock_mhz));
    }
    // the paper's start on RCA2; elsewhere the first waypoint, heading along the line
    let start = if track.name == "RCA2" {
        State::at(DEFAULT_START.0, DEFAULT_START.1, DEFAULT_START.2)
    } else {
        let w = mlp2rtl::plant::track::controller_waypoints(&track.rows, 1.0)[0];
        State::at(w.x, w.y, w.psi)
    };
    let ni_name = ni.display().to_string();
    let mut text = String::new();
    let mut jsons = Vec::new();
    let mut first: Option<(String, String)> = None;
    let mut sweep_lines = Vec::new();
    let mut check_failures: Vec<String> = Vec::new();
    for (fi, &f) in factors.iter().enumerate() {
        let setup = Setup::new(track.clone(), f, a.laps, norm_in.clone(), norm_out.clone());
        let mut ctrls: Vec<CarController> = Vec::new();
        if let Some(fl) = &float {
            ctrls.push(CarController::Float(fl.clone()));
        }
        ctrls.push(CarController::reference(net));
        if let Some(r) = rtl.take() {
            ctrls.push(r);
        }
        let traces = car::simulate(&setup, start, &mut ctrls)?;
        // keep the harness for the next speed factor
        if ctrls.last().map(|c| c.kind()) == Some(Kind::Rtl) {
            rtl = ctrls.pop();
        }
        let ms: Vec<CarMetrics> = traces.iter().map(CarMetrics::of).collect();
        let info = CarInfo {
            model: &net.name,
            model_hash: &net.hash,
            setup: &setup,
            start,
            target,
            float_source: float.as_ref().map(|f| f.source.as_str()),
            normalization: &ni_name,
            checked: fi == 0,
        };
        if fi > 0 {
            text.push('\n');
        }
        text.push_str(&car_report::metrics_text(&info, &traces, &ms));
        let mut js = car_report::metrics_json(&info, &traces, &ms);
        let p = car_report::pick(&traces);
        if fi == 0 {
            check_failures = ms[p].failures(a.laps);
        }
        sweep_lines.push(format!(
            "F = {f}: {}",
            traces
                .iter()
                .zip(&ms)
                .map(|(t, m)| format!(
                    "{} {}",
                    t.kind.label(),
                    if m.laps_completed >= a.laps && m.crashed.is_none() {
                        format!(
                            "completes {} laps (mean {:.2} s)",
                            a.laps,
                            m.lap_time_mean.unwrap_or(0.0)
                        )
                    } else if let Some(t) = m.crashed {
                        format!("crashes at {t:.2} s after {} laps", m.laps_completed)
                    } else {
                        format!("{} of {} laps", m.laps_completed, a.laps)
                    }
                ))
                .collect::<Vec<_>>()
                .join("; ")
        ));
        // random starts at the first speed factor
        if fi == 0 && a.random_starts > 0 {
            let starts = car::random_starts(&setup.waypoints, a.random_starts, a.seed);
            let _ = writeln!(
                text,
                "\nrandom starts ({}, seed {}; a random waypoint, x and y + U(0, 0.2) m, ψ + U(0, 0.1) rad; {} laps at F = {f}; the RTL on the first):",
                a.random_starts, a.seed, a.laps
            );
            let mut rs_json = Vec::new();
            for (k, s0) in starts.iter().enumerate() {
                let mut ctrls: Vec<CarController> = Vec::new();
                if let Some(fl) = &float {
                    ctrls.push(CarController::Float(fl.clone()));
                }
                ctrls.push(CarController::reference(net));
                if k == 0
                    && let Some(r) = rtl.take()
                {
                    ctrls.push(r);
                }
                let tr = car::simulate(&setup, *s0, &mut ctrls)?;
                if ctrls.last().map(|c| c.kind()) == Some(Kind::Rtl) {
                    rtl = ctrls.pop();
                }
                let m: Vec<CarMetrics> = tr.iter().map(CarMetrics::of).collect();
                let _ = write!(
                    text,
                    "  start {k}: x = {:.4}, y = {:.4}, ψ = {:.4}:",
                    s0.x, s0.y, s0.psi
                );
                let mut o = serde_json::Map::new();
                o.insert(
                    "start".into(),
                    serde_json::json!({"x": s0.x, "y": s0.y, "psi": s0.psi}),
                );
                for (t, mm) in tr.iter().zip(&m) {
                    let _ = write!(
                        text,
                        " {} {} laps{}, mean {}, d_mean {:.4}, d_max {:.4};",
                        t.kind.label(),
                        mm.laps_completed,
                        mm.crashed
                            .map(|c| format!(" (crashed at {c:.2} s)"))
                            .unwrap_or_default(),
                        mm.lap_time_mean
                            .map(|v| format!("{v:.2} s"))
                            .unwrap_or_else(|| "-".into()),
                        mm.d_mean,
                        mm.d_max
                    );
                    o.insert(
                        t.kind.label().to_ascii_lowercase(),
                        car_report::run_json(mm),
                    );
                }
                if let Some(eq) = car_report::rtl_equals_reference(&tr) {
                    o.insert("rtl_equals_reference".into(), serde_json::json!(eq));
                }
                text.push('\n');
                let p = car_report::pick(&tr);
                if m[p].crashed.is_some() || m[p].laps_completed < a.laps {
                    check_failures.push(format!(
                        "random start {k}: the {} controller {}",
                        tr[p].kind.label(),
                        m[p].failures(a.laps).join("; ")
                    ));
                }
                rs_json.push(serde_json::Value::Object(o));
            }
            if let serde_json::Value::Object(m) = &mut js {
                m.insert(
                    "random_starts".into(),
                    serde_json::json!({"seed": a.seed, "runs": rs_json}),
                );
            }
        }
        jsons.push(js);
        if fi == 0 {
            let csv = car_report::trace_csv(&traces);
            let svg = car_report::plot_svg(&info, &traces, &ms)
                .map_err(|e| Error::new(ErrorKind::Io, format!("drawing the plot: {e}")))?;
            first = Some((csv, svg));
        }
    }
    drop(rtl);
    if factors.len() > 1 {
        text.push_str("\nspeed-factor sweep:\n");
        for l in &sweep_lines {
            text.push_str(l);
            text.push('\n');
        }
    }
    let json = if factors.len() == 1 {
        jsons.pop().expect("one speed factor")
    } else {
        serde_json::json!({ "track": track.name, "sweep": jsons })
    };
    let mut json_text = serde_json::to_string_pretty(&json)
        .map_err(|e| Error::new(ErrorKind::Io, format!("writing metrics.json: {e}")))?;
    json_text.push('\n');
    let (csv, svg) = first.expect("at least one speed factor");
    let dir = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("rtl-out").join(format!("{}-closed-loop", net.name)));
    let files = vec![
        ("metrics.txt".to_string(), text.clone()),
        ("metrics.json".to_string(), json_text),
        ("trace.csv".to_string(), csv),
        ("plot.svg".to_string(), svg),
    ];
    mlp2rtl::output::write_dir(&dir, &files, a.force)?;
    print!("{text}");
    println!(
        "wrote metrics.txt, metrics.json, trace.csv, plot.svg to {}",
        dir.display()
    );
    if a.check && !check_failures.is_empty() {
        return Err(Error::new(
            ErrorKind::Mismatch,
            format!(
                "closed loop of `{}` at speed factor {}: misses the thresholds: {}",
                net.name,
                factors[0],
                check_failures.join("; ")
            ),
        ));
    }
    Ok(())
}
