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
use std::path::PathBuf;

const EXAMPLES: &str = "\
Examples:
  mlp2rtl closed-loop models/cartpole.json --target zynq7020
  mlp2rtl closed-loop models/cartpole.json --target zynq7020 --rate-hz 50 \\
      --float-weights models/upstream/cartpole-7-32-32-1/float-weights.json
  mlp2rtl closed-loop models/cartpole.json --no-rtl --scenario models/scenarios/cartpole-down-up.json
  mlp2rtl closed-loop models/cartpole.json --target zynq7020 --random-starts 32 --check

Exit status: 0 on success (with --check: and every threshold met), 2 for bad input, 1 when the RTL
differs from the reference at a control step, a tool fails, or (--check) a threshold is missed.";

#[derive(Args, Debug)]
#[command(after_help = EXAMPLES)]
pub struct ClosedLoopArgs {
    /// Model file (model.json v1) of the controller: for the cartpole, 7 inputs [angleD,
    /// angle_cos, angle_sin, position, positionD, target_equilibrium, target_position] and 1
    /// output Q.
    pub model: PathBuf,
    /// The plant (only `cartpole`: the bundled controller's cart and pole, see
    /// docs/closed-loop.md).
    #[arg(long, default_value = "cartpole")]
    pub plant: String,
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
    /// within 6 s.
    #[arg(long, default_value_t = 0)]
    pub random_starts: usize,
    /// Seed of --random-starts.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Exit with status 1 when the RTL (or, with --no-rtl, the reference) misses a pass
    /// threshold: up within 6 s, RMS angle < 0.2° and |position error| < 1 cm at every hold, no
    /// bounce, max |x| < 0.19 m (and every random start up within 6 s).
    #[arg(long)]
    pub check: bool,
    /// Output folder for metrics.txt, trace.csv and plot.svg (default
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
    if a.plant != "cartpole" {
        return Err(Error::new(
            ErrorKind::Usage,
            format!("--plant `{}`: the only plant is cartpole", a.plant),
        ));
    }
    let net = super::load(&a.model, &a.load)?;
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
