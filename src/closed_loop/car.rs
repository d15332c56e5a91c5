//! Closed loop of the F1TENTH car on a race track (docs/closed-loop.md, "F1TENTH"): the float
//! network, the fixed-point reference and the Verilated RTL side by side, each driving its own car
//! from the same start, at 50 Hz with the 10 ms physics step.
//!
//! Per control step: the car's true state → the 64 raw inputs (race line relative to the car,
//! speeds, ψ̇, v, β, δ) → min-max normalisation (training statistics) → for the fixed-point
//! controllers, rounded to nearest (ties to even) and saturated to the model's input format → the
//! network → outputs de-normalised to (steering angle, speed); during the first 5 control steps
//! the command is overridden with (0, 10 m/s) (the network is still evaluated). The command goes
//! through the 80 ms FIFO and the actuators for two physics steps, each followed by the crash
//! check. The RTL is compared with the reference on the same input codes at every control step;
//! the run stops at the first difference.

use super::{FloatAct, FloatLayer, Kind, quantize_inputs};
use crate::emit::verilog::VerilogFile;
use crate::error::{Error, ErrorKind, Result};
use crate::hw::Datapath;
use crate::model::Network;
use crate::plant::f1tenth::{self, Car, Command, Params, State};
use crate::plant::track::{self, LapTimer, MinMax, Track, Waypoint};
use crate::reference::Reference;
use crate::verif::stepper::Stepper;
use nalgebra::DVector;
use std::path::Path;

/// Control steps at the start with the command overridden.
pub const ACCELERATION_STEPS: usize = 5;
/// The override: straight ahead at this speed [m/s].
pub const ACCELERATION_SPEED: f64 = 10.0;
/// The start of the paper's neural-controller run on RCA2 (x, y, ψ).
pub const DEFAULT_START: (f64, f64, f64) = (-14.3666, 3.8386, 1.3648);
/// A run gives up after this many seconds per lap asked for.
pub const SECONDS_PER_LAP_LIMIT: f64 = 30.0;
/// The paper's neural controller at F = 1.1 on RCA2: mean lap time [s].
pub const PAPER_LAP_TIME: f64 = 17.51;
/// Pass thresholds (`--check`): mean lap time within 10 % of the paper's, d_mean, d_max.
pub const LAP_TIME_TOLERANCE: f64 = 0.10;
pub const MAX_D_MEAN: f64 = 0.10;
pub const MAX_D_MAX: f64 = 0.45;

/// The names of the network's inputs, in order.
pub fn input_names() -> Vec<String> {
    let mut v = Vec::new();
    for what in ["X", "Y"] {
        for j in 0..track::LOOK_AHEAD {
            v.push(format!("WYPT_REL_{what}_{j:02}"));
        }
    }
    for j in 0..track::LOOK_AHEAD {
        v.push(format!("WYPT_VX_{j:02}"));
    }
    for n in [
        "angular_vel_z",
        "linear_vel_x",
        "slip_angle",
        "steering_angle",
    ] {
        v.push(n.into());
    }
    v
}

/// The names of the outputs: steering angle [rad], speed [m/s].
pub const OUTPUT_NAMES: [&str; 2] = ["cs_a_0", "cs_t_0"];

/// A float network with any number of outputs (no normalisation inside).
#[derive(Debug, Clone)]
pub struct FloatMlp {
    layers: Vec<FloatLayer>,
    pub source: String,
}

#[derive(serde::Deserialize)]
struct MlpFile {
    layers: Vec<super::FloatFileLayer>,
    #[serde(default)]
    inputs: Option<Vec<String>>,
    #[serde(default)]
    outputs: Option<Vec<String>>,
}

impl FloatMlp {
    /// Reads a float-weights file (`layers` of `kernel[input][unit]`, `bias`, `activation`;
    /// optional `inputs`/`outputs` names, which must then be `inputs`/`outputs`).
    pub fn load(path: &Path, inputs: &[String], outputs: &[&str]) -> Result<FloatMlp> {
        let src = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let de = &mut serde_json::Deserializer::from_str(&text);
        let f: MlpFile = serde_path_to_error::deserialize(de).map_err(|e| {
            Error::new(
                ErrorKind::Usage,
                format!(
                    "{src}: not a float-weights file: {} (at `{}`)",
                    e.inner(),
                    e.path()
                ),
            )
        })?;
        let bad = |m: String| Error::new(ErrorKind::Usage, format!("{src}: {m}"));
        if let Some(n) = &f.inputs
            && n.as_slice() != inputs
        {
            return Err(bad(format!(
                "`inputs` are not the plant's {} inputs [{}, ...]",
                inputs.len(),
                inputs[0]
            )));
        }
        if let Some(n) = &f.outputs
            && n.iter().map(String::as_str).ne(outputs.iter().copied())
        {
            return Err(bad(format!(
                "`outputs` are {n:?}; the plant takes [{}]",
                outputs.join(", ")
            )));
        }
        if f.layers.is_empty() {
            return Err(bad("`layers` is empty".into()));
        }
        let (layers, width) = super::float_layers(&f.layers, inputs.len(), &bad)?;
        if width != outputs.len() {
            return Err(bad(format!(
                "the network has {width} outputs; the plant takes {} [{}]",
                outputs.len(),
                outputs.join(", ")
            )));
        }
        Ok(FloatMlp {
            layers,
            source: src,
        })
    }

    pub fn eval(&self, x: &[f64]) -> Vec<f64> {
        let mut v = DVector::from_column_slice(x);
        for l in &self.layers {
            v = &l.w * v + &l.b;
            v.apply(|y| {
                *y = match l.act {
                    FloatAct::Tanh => y.tanh(),
                    FloatAct::Sigmoid => 1.0 / (1.0 + (-*y).exp()),
                    FloatAct::Relu => y.max(0.0),
                    FloatAct::Linear => *y,
                }
            });
        }
        v.iter().copied().collect()
    }
}

/// A controller of the car.
pub enum CarController<'a> {
    Float(FloatMlp),
    Reference(&'a Network, Reference<'a>),
    /// The Verilated RTL, checked against the reference at every step.
    Rtl(&'a Network, Reference<'a>, Box<Stepper>),
}

impl<'a> CarController<'a> {
    pub fn reference(net: &'a Network) -> CarController<'a> {
        CarController::Reference(net, Reference::new(net))
    }

    pub fn rtl(
        net: &'a Network,
        dp: &Datapath,
        files: &[VerilogFile],
        cache_dir: &Path,
    ) -> Result<CarController<'a>> {
        let s = Stepper::start(dp, files, cache_dir)?;
        Ok(CarController::Rtl(net, Reference::new(net), Box::new(s)))
    }

    pub fn kind(&self) -> Kind {
        match self {
            CarController::Float(_) => Kind::Float,
            CarController::Reference(..) => Kind::Reference,
            CarController::Rtl(..) => Kind::Rtl,
        }
    }

    /// The normalised outputs for normalised inputs, and the hardware's cycles (RTL only).
    pub fn eval(&mut self, x: &[f64], step: usize) -> Result<(Vec<f64>, Option<u64>)> {
        match self {
            CarController::Float(f) => Ok((f.eval(x), None)),
            CarController::Reference(net, r) => {
                let codes = quantize_inputs(net, x);
                let f = net.output_fmt();
                Ok((r.eval(&codes).iter().map(|&c| f.to_f64(c)).collect(), None))
            }
            CarController::Rtl(net, r, s) => {
                let codes = quantize_inputs(net, x);
                let (ys, cycles) = s.eval(&codes)?;
                let want = r.eval(&codes);
                let f = net.output_fmt();
                if ys != want {
                    let show = |v: &[i128]| {
                        v.iter()
                            .map(|c| format!("{c} ({})", f.decimal(*c)))
                            .collect::<Vec<_>>()
                            .join(", ")
                    };
                    return Err(Error::new(
                        ErrorKind::Mismatch,
                        format!(
                            "closed loop of `{}`: the RTL and the reference differ at control step {step} (t = {:.2} s): input codes [{}] ({}), RTL output {}, reference {}",
                            net.name,
                            step as f64 * f1tenth::CONTROL_PERIOD,
                            codes
                                .iter()
                                .map(|c| c.to_string())
                                .collect::<Vec<_>>()
                                .join(", "),
                            net.input.fmt,
                            show(&ys),
                            show(&want)
                        ),
                    ));
                }
                Ok((ys.iter().map(|&c| f.to_f64(c)).collect(), Some(cycles)))
            }
        }
    }
}

/// Everything a run needs besides the controllers.
#[derive(Debug, Clone)]
pub struct Setup {
    pub track: Track,
    pub params: Params,
    pub speed_factor: f64,
    pub waypoints: Vec<Waypoint>,
    /// The race line of the distance metric.
    pub line: Vec<(f64, f64)>,
    pub norm_in: MinMax,
    pub norm_out: MinMax,
    /// Laps to drive.
    pub laps: usize,
}

impl Setup {
    pub fn new(
        track: Track,
        speed_factor: f64,
        laps: usize,
        norm_in: MinMax,
        norm_out: MinMax,
    ) -> Setup {
        let waypoints = track::controller_waypoints(&track.rows, speed_factor);
        let line = track::metric_line(&track.rows);
        Setup {
            track,
            params: Params::default(),
            speed_factor,
            waypoints,
            line,
            norm_in,
            norm_out,
            laps,
        }
    }

    /// The normalisation of the network's inputs and outputs from a statistics CSV (its `min`
    /// and `max` rows).
    pub fn normalization(path: &Path) -> Result<(MinMax, MinMax)> {
        let outs: Vec<String> = OUTPUT_NAMES.iter().map(|s| s.to_string()).collect();
        Ok((
            MinMax::load(path, &input_names())?,
            MinMax::load(path, &outs)?,
        ))
    }

    /// Control steps before a run gives up.
    pub fn max_steps(&self) -> usize {
        (self.laps as f64 * SECONDS_PER_LAP_LIMIT / f1tenth::CONTROL_PERIOD).round() as usize
    }
}

/// One 50 Hz sample of a run: the state read at the control step, the command computed from it,
/// and the distance to the race line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    pub state: State,
    pub cmd: Command,
    pub d: f64,
}

/// The recorded run of one controller.
#[derive(Debug, Clone, PartialEq)]
pub struct CarTrace {
    pub kind: Kind,
    /// One per control step, from t = 0, up to the completion of the last lap or the crash.
    pub samples: Vec<Sample>,
    /// Time of the physics step after which the car was on an occupied pixel.
    pub crashed: Option<f64>,
    /// Lap completion times [s].
    pub completions: Vec<f64>,
    /// Smallest and largest cycle count of the hardware (RTL only).
    pub cycles: Option<(u64, u64)>,
}

/// Seeded random starts: a uniformly random waypoint, x and y plus U(0, 0.2) m, ψ = the line's
/// heading there plus U(0, 0.1) rad.
pub fn random_starts(wps: &[Waypoint], n: usize, seed: u64) -> Vec<State> {
    let mut z = seed;
    let mut next = move || {
        // splitmix64 → [0, 1)
        z = z.wrapping_add(0x9e3779b97f4a7c15);
        let mut v = z;
        v = (v ^ (v >> 30)).wrapping_mul(0xbf58476d1ce4e5b9);
        v = (v ^ (v >> 27)).wrapping_mul(0x94d049bb133111eb);
        v ^= v >> 31;
        (v >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| {
            let i = ((next() * wps.len() as f64) as usize).min(wps.len() - 1);
            let w = wps[i];
            let x = w.x + 0.2 * next();
            let y = w.y + 0.2 * next();
            let psi = w.psi + 0.1 * next();
            State::at(x, y, psi)
        })
        .collect()
}

/// Runs every controller on its own car from `start` until it has driven the laps, crashed, or
/// the time limit. Stops at the first error (for the RTL: at the first control step where it
/// differs from the reference).
pub fn simulate(setup: &Setup, start: State, ctrls: &mut [CarController]) -> Result<Vec<CarTrace>> {
    let mut cars: Vec<Car> = ctrls
        .iter()
        .map(|_| Car::new(setup.params, start))
        .collect();
    let mut timers: Vec<LapTimer> = ctrls.iter().map(|_| LapTimer::new()).collect();
    let mut traces: Vec<CarTrace> = ctrls
        .iter()
        .map(|c| CarTrace {
            kind: c.kind(),
            samples: vec![],
            crashed: None,
            completions: vec![],
            cycles: None,
        })
        .collect();
    let mut done = vec![false; ctrls.len()];
    for k in 0..setup.max_steps() {
        if done.iter().all(|d| *d) {
            break;
        }
        let t = k as f64 * f1tenth::CONTROL_PERIOD;
        for i in 0..ctrls.len() {
            if done[i] {
                continue;
            }
            let (car, tr) = (&mut cars[i], &mut traces[i]);
            let s = car.state;
            let d = track::distance_to_line(&setup.line, s.x, s.y);
            let lap = timers[i].sample(t, s.x, s.y);
            let raw = track::network_inputs(&setup.waypoints, &s);
            let x = setup.norm_in.normalize(&raw);
            let (y, cyc) = ctrls[i].eval(&x, k)?;
            if let Some(c) = cyc {
                tr.cycles = Some(match tr.cycles {
                    None => (c, c),
                    Some((a, b)) => (a.min(c), b.max(c)),
                });
            }
            let out = setup.norm_out.denormalize(&y);
            let cmd = if k < ACCELERATION_STEPS {
                Command {
                    steer: 0.0,
                    speed: ACCELERATION_SPEED,
                }
            } else {
                Command {
                    steer: out[0],
                    speed: out[1],
                }
            };
            tr.samples.push(Sample { state: s, cmd, d });
            if lap {
                tr.completions.push(t);
                if tr.completions.len() >= setup.laps {
                    done[i] = true;
                    continue;
                }
            }
            for j in 0..f1tenth::STEPS_PER_CONTROL {
                car.step(cmd);
                if setup.track.map.crashed(&setup.params, &car.state) {
                    tr.crashed = Some(t + (j + 1) as f64 * f1tenth::DT);
                    done[i] = true;
                    break;
                }
            }
        }
    }
    Ok(traces)
}

/// The figures of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct CarMetrics {
    pub laps_completed: usize,
    pub crashed: Option<f64>,
    pub lap_times: Vec<f64>,
    pub lap_time_mean: Option<f64>,
    /// Distance of the car's centre to the race line over the samples up to the last completed
    /// lap (all samples when no lap completed) [m].
    pub d_mean: f64,
    pub d_max: f64,
    pub cycles: Option<(u64, u64)>,
}

impl CarMetrics {
    pub fn of(tr: &CarTrace) -> CarMetrics {
        let mut prev = 0.0;
        let lap_times: Vec<f64> = tr
            .completions
            .iter()
            .map(|&c| {
                let d = c - prev;
                prev = c;
                d
            })
            .collect();
        let upto = match tr.completions.last() {
            Some(&c) => ((c / f1tenth::CONTROL_PERIOD).round() as usize + 1).min(tr.samples.len()),
            None => tr.samples.len(),
        };
        let ds = &tr.samples[..upto];
        let d_mean = if ds.is_empty() {
            0.0
        } else {
            ds.iter().map(|s| s.d).sum::<f64>() / ds.len() as f64
        };
        CarMetrics {
            laps_completed: tr.completions.len(),
            crashed: tr.crashed,
            lap_time_mean: (!lap_times.is_empty())
                .then(|| lap_times.iter().sum::<f64>() / lap_times.len() as f64),
            lap_times,
            d_mean,
            d_max: ds.iter().map(|s| s.d).fold(0.0, f64::max),
            cycles: tr.cycles,
        }
    }

    /// The pass thresholds this run misses for `laps` laps (empty: all met).
    pub fn failures(&self, laps: usize) -> Vec<String> {
        let mut f = Vec::new();
        if let Some(t) = self.crashed {
            f.push(format!("crashed at t = {t:.2} s"));
        }
        if self.laps_completed < laps {
            f.push(format!("{} of {laps} laps completed", self.laps_completed));
        }
        match self.lap_time_mean {
            Some(m) if (m - PAPER_LAP_TIME).abs() <= LAP_TIME_TOLERANCE * PAPER_LAP_TIME => {}
            Some(m) => f.push(format!(
                "mean lap time {m:.2} s is not within {}% of {PAPER_LAP_TIME} s",
                LAP_TIME_TOLERANCE * 100.0
            )),
            None => f.push("no lap time".into()),
        }
        if self.d_mean > MAX_D_MEAN {
            f.push(format!(
                "d_mean {:.4} m (limit {MAX_D_MEAN} m)",
                self.d_mean
            ));
        }
        if self.d_max > MAX_D_MAX {
            f.push(format!("d_max {:.4} m (limit {MAX_D_MAX} m)", self.d_max));
        }
        f
    }
}

/// Checks that a model can drive the car: 64 inputs, 2 outputs. Returns warnings (names that
/// differ from the plant's).
pub fn check_model(net: &Network) -> Result<Vec<String>> {
    let names = input_names();
    if net.input.size != 64 || net.output_size() != 2 {
        return Err(Error::new(
            ErrorKind::Usage,
            format!(
                "model `{}` ({}) has {} inputs and {} outputs; the f1tenth plant needs 64 inputs [{}, ..., {}] and 2 outputs [{}]",
                net.name,
                net.source,
                net.input.size,
                net.output_size(),
                names[0],
                names[63],
                OUTPUT_NAMES.join(", ")
            ),
        ));
    }
    let mut w = Vec::new();
    for (i, (got, want)) in net.input.names.iter().zip(&names).enumerate() {
        if got != want {
            w.push(format!(
                "input {i} of model `{}` is named `{got}`; the f1tenth plant feeds it `{want}`",
                net.name
            ));
        }
    }
    Ok(w)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trace(ds: &[f64], completions: &[f64], crashed: Option<f64>) -> CarTrace {
        CarTrace {
            kind: Kind::Reference,
            samples: ds
                .iter()
                .map(|&d| Sample {
                    state: State::default(),
                    cmd: Command::default(),
                    d,
                })
                .collect(),
            crashed,
            completions: completions.to_vec(),
            cycles: None,
        }
    }

    #[test]
    fn metrics_by_hand() {
        // 5 samples, one lap completing at the sample of t = 0.06 s (index 3): the distance
        // statistics stop there
        let m = CarMetrics::of(&trace(&[0.1, 0.2, 0.3, 0.2, 0.9], &[0.06], None));
        assert_eq!(m.laps_completed, 1);
        assert_eq!(m.lap_times, vec![0.06]);
        assert!((m.d_mean - 0.2).abs() < 1e-12, "{}", m.d_mean);
        assert_eq!(m.d_max, 0.3);
        // no lap: all samples
        let m = CarMetrics::of(&trace(&[0.1, 0.3], &[], Some(0.03)));
        assert_eq!(m.lap_time_mean, None);
        assert!((m.d_mean - 0.2).abs() < 1e-12);
        let f = m.failures(10);
        assert_eq!(f.len(), 4, "{f:?}");
        assert!(f[0].contains("crashed at t = 0.03 s"), "{f:?}");
        // laps 17.0 and 17.5 s: within 10 % of 17.51 s
        let mut t = trace(&[0.05; 1800], &[17.0, 34.5], None);
        t.samples[100].d = 0.44;
        let m = CarMetrics::of(&t);
        assert_eq!(m.lap_times.len(), 2);
        assert!((m.lap_times[1] - 17.5).abs() < 1e-9);
        assert!(m.failures(2).is_empty(), "{:?}", m.failures(2));
        assert_eq!(m.failures(3), vec!["2 of 3 laps completed".to_string()]);
        t.samples[100].d = 0.46;
        assert_eq!(CarMetrics::of(&t).failures(2).len(), 1);
        let slow = CarMetrics::of(&trace(&[0.05; 2000], &[19.5, 39.0], None));
        assert!(slow.failures(2)[0].contains("mean lap time 19.50 s"));
    }

    #[test]
    fn random_starts_are_seeded_and_near_the_line() {
        let wps: Vec<Waypoint> = (0..10)
            .map(|i| Waypoint {
                x: i as f64,
                y: 0.0,
                psi: 0.5,
                vx: 1.0,
            })
            .collect();
        let a = random_starts(&wps, 20, 7);
        assert_eq!(a, random_starts(&wps, 20, 7));
        assert_ne!(a, random_starts(&wps, 20, 8));
        for s in &a {
            let k = track::nearest(&wps, s.x, s.y);
            let (dx, dy) = (s.x - wps[k].x, s.y - wps[k].y);
            assert!((0.0..0.2).contains(&dy), "{s:?}");
            assert!((-0.5..0.2).contains(&dx), "{s:?}");
            assert!((0.5..0.6).contains(&s.psi), "{s:?}");
            assert_eq!((s.v, s.delta, s.psi_dot, s.beta), (0.0, 0.0, 0.0, 0.0));
        }
    }

    #[test]
    fn input_names_are_the_networks() {
        let n = input_names();
        assert_eq!(n.len(), 64);
        assert_eq!(n[0], "WYPT_REL_X_00");
        assert_eq!(n[39], "WYPT_REL_Y_19");
        assert_eq!(n[40], "WYPT_VX_00");
        assert_eq!(
            &n[60..],
            [
                "angular_vel_z",
                "linear_vel_x",
                "slip_angle",
                "steering_angle"
            ]
        );
    }
}
