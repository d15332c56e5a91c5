//! Figures of a closed-loop run (definitions in docs/closed-loop.md).

use super::Trace;
use super::scenario::Scenario;
use crate::plant::cartpole::wrap_angle;

/// The pole is at its equilibrium when its angle is within this band of it [deg].
pub const ANGLE_BAND_DEG: f64 = 10.0;
/// The cart has settled at a hold when within this distance of the target [m].
pub const POSITION_BAND: f64 = 0.01;
/// The position error of a hold is the mean over its last second (at most its last half).
pub const ERROR_WINDOW: f64 = 1.0;

/// Pass thresholds (the plant specification's): up within 6 s, RMS angle < 0.2° at the holds,
/// |position error| < 1 cm at the holds, no bounce, max |x| < 0.19 m.
pub const MAX_SWING_UP: f64 = 6.0;
pub const MAX_RMS_DEG: f64 = 0.2;
pub const MAX_POSITION_ERROR: f64 = 0.01;
pub const MAX_ABS_X: f64 = 0.19;

/// One stretch of constant targets.
#[derive(Debug, Clone, PartialEq)]
pub struct Hold {
    pub start: f64,
    pub end: f64,
    pub equilibrium: f64,
    pub position: f64,
    /// Time from the hold's start after which the pole stays within ANGLE_BAND_DEG of its
    /// equilibrium to the end of the hold (None: it does not).
    pub reached: Option<f64>,
    /// Time from the hold's start after which, in addition, |x − target| ≤ POSITION_BAND.
    pub settle: Option<f64>,
    /// Mean x − target over the last ERROR_WINDOW [m].
    pub position_error: f64,
    /// RMS angle from the equilibrium over the hold's second half, from `reached` on [deg].
    pub rms_deg: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Metrics {
    /// Time after which the pole stays up to the end of the first keep-up stretch (None: it
    /// does not, or the run starts with a hold down).
    pub swing_up: Option<f64>,
    pub holds: Vec<Hold>,
    pub max_abs_x: f64,
    pub bounces: usize,
    /// Hardware cycles per control step (min, max), RTL only.
    pub cycles: Option<(u64, u64)>,
}

/// Angle from the equilibrium (+1 up: θ; −1 down: θ − π), wrapped.
fn deviation(theta: f64, equilibrium: f64) -> f64 {
    if equilibrium > 0.0 {
        theta
    } else {
        wrap_angle(theta - std::f64::consts::PI)
    }
}

/// The first index in `lo..hi` from which `ok` holds up to `hi` (None if not even at hi − 1).
fn stays_from(lo: usize, hi: usize, ok: impl Fn(usize) -> bool) -> Option<usize> {
    let mut s = hi;
    while s > lo && ok(s - 1) {
        s -= 1;
    }
    (s < hi).then_some(s)
}

impl Metrics {
    pub fn of(trace: &Trace, scen: &Scenario, dt: f64) -> Metrics {
        let st = &trace.states;
        let n = st.len();
        let band = ANGLE_BAND_DEG.to_radians();
        let starts: Vec<usize> = scen
            .changes
            .iter()
            .map(|c| Scenario::change_step(c.t, dt))
            .filter(|&s| s < n)
            .collect();
        let mut holds = Vec::new();
        for (i, &a) in starts.iter().enumerate() {
            let b = starts.get(i + 1).copied().unwrap_or(n);
            if b <= a {
                continue;
            }
            let c = &scen.changes[i];
            let up_ok = |k: usize| deviation(st[k].theta, c.equilibrium).abs() < band;
            let reached = stays_from(a, b, up_ok);
            let settle = stays_from(a, b, |k| {
                up_ok(k) && (st[k].x - c.position).abs() <= POSITION_BAND
            });
            let w = ((ERROR_WINDOW / dt).round() as usize).clamp(1, (b - a).div_ceil(2));
            let err: f64 = st[b - w..b].iter().map(|s| s.x - c.position).sum::<f64>() / w as f64;
            let from = (a + (b - a) / 2).max(reached.unwrap_or(a)).min(b - 1);
            let ms: f64 = st[from..b]
                .iter()
                .map(|s| deviation(s.theta, c.equilibrium).powi(2))
                .sum::<f64>()
                / (b - from) as f64;
            holds.push(Hold {
                start: a as f64 * dt,
                // the next hold's start, or the last sample's time
                end: if b == n {
                    (n - 1) as f64 * dt
                } else {
                    b as f64 * dt
                },
                equilibrium: c.equilibrium,
                position: c.position,
                reached: reached.map(|s| (s - a) as f64 * dt),
                settle: settle.map(|s| (s - a) as f64 * dt),
                position_error: err,
                rms_deg: ms.sqrt().to_degrees(),
            });
        }
        // the first keep-up stretch: consecutive holds up from t = 0
        let swing_up = match scen.changes.first() {
            Some(c) if c.equilibrium > 0.0 => {
                let end = scen
                    .changes
                    .iter()
                    .find(|c| c.equilibrium < 0.0)
                    .map(|c| Scenario::change_step(c.t, dt).min(n))
                    .unwrap_or(n);
                stays_from(0, end, |k| st[k].theta.abs() < band).map(|s| s as f64 * dt)
            }
            _ => None,
        };
        Metrics {
            swing_up,
            holds,
            max_abs_x: st.iter().map(|s| s.x.abs()).fold(0.0, f64::max),
            bounces: trace.bounces,
            cycles: trace.cycles,
        }
    }

    /// Largest RMS angle over the holds [deg].
    pub fn worst_rms_deg(&self) -> f64 {
        self.holds.iter().map(|h| h.rms_deg).fold(0.0, f64::max)
    }

    /// Largest |position error| over the holds [m].
    pub fn worst_position_error(&self) -> f64 {
        self.holds
            .iter()
            .map(|h| h.position_error.abs())
            .fold(0.0, f64::max)
    }

    /// The thresholds this run misses (empty: all met).
    pub fn failures(&self) -> Vec<String> {
        let mut f = Vec::new();
        match self.swing_up {
            Some(t) if t <= MAX_SWING_UP => {}
            Some(t) => f.push(format!("swing-up took {t:.3} s (limit {MAX_SWING_UP} s)")),
            None => f.push("the pole does not stay up".into()),
        }
        for h in &self.holds {
            if h.rms_deg >= MAX_RMS_DEG {
                f.push(format!(
                    "hold at {:.1} s: RMS angle {:.3}° (limit {MAX_RMS_DEG}°)",
                    h.start, h.rms_deg
                ));
            }
            if h.position_error.abs() >= MAX_POSITION_ERROR {
                f.push(format!(
                    "hold at {:.1} s: position error {:.1} mm (limit {} mm)",
                    h.start,
                    h.position_error * 1e3,
                    MAX_POSITION_ERROR * 1e3
                ));
            }
        }
        if self.bounces > 0 {
            f.push(format!("{} bounce(s) at the track edges", self.bounces));
        }
        if self.max_abs_x >= MAX_ABS_X {
            f.push(format!(
                "max |x| {:.4} m (limit {MAX_ABS_X} m)",
                self.max_abs_x
            ));
        }
        f
    }
}
