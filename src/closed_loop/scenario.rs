//! Scenarios: the initial state and the targets over time (JSON, see docs/closed-loop.md).
//!
//! ```json
//! {
//!   "description": "start hanging, keep up; 0 → +0.1 m at 10 s → −0.1 m at 15 s → 0 at 20 s",
//!   "duration": 25,
//!   "initial": { "theta": 3.141592653589793, "theta_d": 0, "x": 0, "x_d": 0 },
//!   "targets": [
//!     { "t": 0, "equilibrium": 1, "position": 0 },
//!     { "t": 10, "position": 0.1 },
//!     { "t": 15, "position": -0.1 },
//!     { "t": 20, "position": 0 }
//!   ]
//! }
//! ```

use crate::error::{Error, ErrorKind, Result};
use crate::plant::cartpole::{Params, State};
use serde::Deserialize;
use std::path::Path;

/// One change of targets: from time `t` on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Change {
    pub t: f64,
    /// +1: keep the pole up; −1: bring it down and hold it hanging.
    pub equilibrium: f64,
    /// Cart position target [m].
    pub position: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    pub name: String,
    pub description: String,
    pub duration: f64,
    pub initial: State,
    /// Sorted by time; the first is at t = 0.
    pub changes: Vec<Change>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    #[serde(default)]
    description: String,
    duration: Option<f64>,
    initial: Initial,
    targets: Vec<Target>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Initial {
    theta: f64,
    #[serde(default)]
    theta_d: f64,
    #[serde(default)]
    x: f64,
    #[serde(default)]
    x_d: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Target {
    t: f64,
    equilibrium: Option<f64>,
    position: Option<f64>,
}

/// Default duration when a scenario file gives none [s].
pub const DEFAULT_DURATION: f64 = 25.0;

impl Scenario {
    /// Start hanging (θ = π) at rest in the middle, keep the pole up; target 0 → +0.1 m at
    /// 10 s → −0.1 m at 15 s → 0 at 20 s; 25 s.
    pub fn default_cartpole() -> Scenario {
        let c = |t: f64, position: f64| Change {
            t,
            equilibrium: 1.0,
            position,
        };
        Scenario {
            name: "default".into(),
            description:
                "start hanging, keep up; target 0 → +0.1 m at 10 s → −0.1 m at 15 s → 0 at 20 s"
                    .into(),
            duration: DEFAULT_DURATION,
            initial: State {
                theta: std::f64::consts::PI,
                ..Default::default()
            },
            changes: vec![c(0.0, 0.0), c(10.0, 0.1), c(15.0, -0.1), c(20.0, 0.0)],
        }
    }

    /// Keep the pole up at x = 0 from `initial`, for `duration` seconds.
    pub fn keep_up(initial: State, duration: f64) -> Scenario {
        Scenario {
            name: "keep-up".into(),
            description: "keep the pole up at x = 0".into(),
            duration,
            initial,
            changes: vec![Change {
                t: 0.0,
                equilibrium: 1.0,
                position: 0.0,
            }],
        }
    }

    /// Reads a scenario file.
    pub fn load(path: &Path, params: &Params) -> Result<Scenario> {
        let src = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let bad = |m: String| Error::new(ErrorKind::Usage, format!("scenario {src}: {m}"));
        let de = &mut serde_json::Deserializer::from_str(&text);
        let f: File = serde_path_to_error::deserialize(de)
            .map_err(|e| bad(format!("{} (at `{}`)", e.inner(), e.path())))?;
        let duration = f.duration.unwrap_or(DEFAULT_DURATION);
        if !(duration.is_finite() && duration > 0.0) {
            return Err(bad(format!(
                "duration {duration}: expected a positive number of seconds"
            )));
        }
        let i = &f.initial;
        if ![i.theta, i.theta_d, i.x, i.x_d]
            .iter()
            .all(|v| v.is_finite())
        {
            return Err(bad("initial: every value must be a finite number".into()));
        }
        if i.x.abs() >= params.track_half_length {
            return Err(bad(format!(
                "initial.x = {} m is not inside the track (|x| < {} m)",
                i.x, params.track_half_length
            )));
        }
        if f.targets.is_empty() {
            return Err(bad("`targets` is empty: give at least { \"t\": 0, \"equilibrium\": 1, \"position\": 0 }".into()));
        }
        let mut changes: Vec<Change> = Vec::new();
        for (k, t) in f.targets.iter().enumerate() {
            let at = format!("targets[{k}]");
            if !t.t.is_finite() || t.t < 0.0 {
                return Err(bad(format!("{at}.t = {}: expected a time ≥ 0 s", t.t)));
            }
            let prev = changes.last().copied();
            match prev {
                None if t.t != 0.0 => {
                    return Err(bad(format!(
                        "{at}: the first target must be at t = 0 (it is at {} s)",
                        t.t
                    )));
                }
                Some(p) if t.t <= p.t => {
                    return Err(bad(format!(
                        "{at}.t = {}: the targets must be in increasing time order (the previous one is at {} s)",
                        t.t, p.t
                    )));
                }
                _ => {}
            }
            let equilibrium = match (t.equilibrium, prev) {
                (Some(e), _) => e,
                (None, Some(p)) => p.equilibrium,
                (None, None) => {
                    return Err(bad(format!(
                        "{at}: the first target needs `equilibrium` (1 = up, -1 = down)"
                    )));
                }
            };
            if equilibrium != 1.0 && equilibrium != -1.0 {
                return Err(bad(format!(
                    "{at}.equilibrium = {equilibrium}: expected 1 (keep the pole up) or -1 (hold it hanging)"
                )));
            }
            let position = match (t.position, prev) {
                (Some(v), _) => v,
                (None, Some(p)) => p.position,
                (None, None) => {
                    return Err(bad(format!("{at}: the first target needs `position` (m)")));
                }
            };
            if !position.is_finite() || position.abs() > params.track_half_length {
                return Err(bad(format!(
                    "{at}.position = {position}: expected a position on the track, within ±{} m",
                    params.track_half_length
                )));
            }
            changes.push(Change {
                t: t.t,
                equilibrium,
                position,
            });
        }
        Ok(Scenario {
            name: path
                .file_stem()
                .map(|s| s.to_string_lossy().to_string())
                .unwrap_or_else(|| src.clone()),
            description: f.description,
            duration,
            initial: State {
                theta: i.theta,
                theta_d: i.theta_d,
                x: i.x,
                x_d: i.x_d,
            },
            changes,
        })
    }

    /// The plant step at which a change takes effect (the first step at or after its time).
    pub fn change_step(t: f64, dt: f64) -> usize {
        (t / dt - 1e-9).ceil().max(0.0) as usize
    }

    /// (equilibrium, position) at every plant step 0..=n.
    pub fn step_targets(&self, dt: f64, n: usize) -> Vec<(f64, f64)> {
        let mut v = Vec::with_capacity(n + 1);
        let mut i = 0;
        for k in 0..=n {
            while i + 1 < self.changes.len() && Self::change_step(self.changes[i + 1].t, dt) <= k {
                i += 1;
            }
            let c = &self.changes[i];
            v.push((c.equilibrium, c.position));
        }
        v
    }
}
