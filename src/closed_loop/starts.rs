//! Random initial states: many short runs with fresh controllers, summarised per controller.

use super::scenario::Scenario;
use super::{Controller, Kind, Metrics, Timing, metrics, random_states, simulate};
use crate::error::Result;
use crate::plant::cartpole::Params;

/// Duration of each random start [s].
pub const RANDOM_START_DURATION: f64 = 10.0;

/// Summary of the random starts of one controller.
pub struct StartsSummary {
    pub kind: Kind,
    /// Swing-up time per start (None: not up by the end).
    pub times: Vec<Option<f64>>,
    pub bounces: usize,
}

impl StartsSummary {
    pub fn up_within(&self, limit: f64) -> usize {
        self.times
            .iter()
            .filter(|t| t.map(|t| t <= limit).unwrap_or(false))
            .count()
    }
    pub fn line(&self) -> String {
        let mut up: Vec<f64> = self.times.iter().flatten().copied().collect();
        up.sort_by(f64::total_cmp);
        let med = if up.is_empty() {
            "-".into()
        } else {
            format!("{:.2}", up[up.len() / 2])
        };
        let max = if up.len() == self.times.len() && !up.is_empty() {
            format!("{:.2}", up[up.len() - 1])
        } else {
            "never".into()
        };
        format!(
            "{:<10} {}/{} up within {} s (median {} s, max {} s), {} bounce(s)",
            self.kind.label(),
            self.up_within(metrics::MAX_SWING_UP),
            self.times.len(),
            metrics::MAX_SWING_UP,
            med,
            max,
            self.bounces
        )
    }
}

/// Runs `n` random starts (seeded) with fresh controllers made by `make`.
pub fn random_starts<'a>(
    params: &Params,
    rate_hz: f64,
    dt: Option<f64>,
    n: usize,
    seed: u64,
    mut make: impl FnMut() -> Vec<Controller<'a>>,
) -> Result<Vec<StartsSummary>> {
    let timing = Timing::new(rate_hz, RANDOM_START_DURATION, dt)?;
    let mut out: Vec<StartsSummary> = Vec::new();
    for s in random_states(n, seed) {
        let scen = Scenario::keep_up(s, RANDOM_START_DURATION);
        let mut ctrls = make();
        let traces = simulate(params, &timing, &scen, &mut ctrls)?;
        if out.is_empty() {
            out = traces
                .iter()
                .map(|t| StartsSummary {
                    kind: t.kind,
                    times: vec![],
                    bounces: 0,
                })
                .collect();
        }
        for (o, t) in out.iter_mut().zip(&traces) {
            let m = Metrics::of(t, &scen, timing.dt);
            o.times.push(m.swing_up);
            o.bounces += m.bounces;
        }
    }
    Ok(out)
}
