//! The cartpole the bundled controller was trained on (docs/closed-loop.md, after the plant
//! specification): a cart on a finite track with a pole on a frictional hinge, driven by a force
//! u = u_max · Q with Q ∈ [−1, 1].
//!
//! Conventions: θ = 0 is upright, counter-clockwise positive, +x to the right; a positive force
//! on an upright pole gives θ̈ > 0. L is the HALF pole length. θ is wrapped to [−π, π) after
//! every step.
//!
//! Integration is Euler–Cromer: the velocities are advanced with the accelerations computed at
//! the end of the previous step, then the positions with the new velocities. One step is:
//! integrate → bounce at the track edges → wrap θ; the caller then runs the controller (when it
//! is due) and sets the force, which computes the accelerations for the next step.

use nalgebra::Vector4;
use std::f64::consts::PI;

/// Physical constants of the plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Params {
    /// Cart mass M [kg].
    pub cart_mass: f64,
    /// Pole mass m [kg].
    pub pole_mass: f64,
    /// Half the pole length L [m].
    pub half_length: f64,
    /// Moment of inertia factor k (J = k·m·L² about the pole's centre; 1/3 for a uniform rod).
    pub k: f64,
    /// Gravity g [m/s²].
    pub g: f64,
    /// Force at Q = 1 [N].
    pub u_max: f64,
    /// Cart friction coefficient M_fric [N·s/m].
    pub cart_friction: f64,
    /// Pole (hinge) friction coefficient J_fric [N·m·s/rad].
    pub pole_friction: f64,
    /// Usable half-length of the track [m]: the cart bounces when |x| reaches it.
    pub track_half_length: f64,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            cart_mass: 0.230,
            pole_mass: 0.087,
            half_length: 0.395 / 2.0,
            k: 1.0 / 3.0,
            g: 9.81,
            u_max: 1.77,
            cart_friction: 3.22,
            pole_friction: 5e-5,
            track_half_length: (0.44 - 0.044) / 2.0,
        }
    }
}

impl Params {
    /// The same plant with both frictions set to zero (its energy is conserved when u = 0).
    pub fn frictionless(self) -> Params {
        Params {
            cart_friction: 0.0,
            pole_friction: 0.0,
            ..self
        }
    }
}

/// The plant's state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct State {
    /// Pole angle θ [rad], 0 upright, in [−π, π).
    pub theta: f64,
    /// Angular velocity θ̇ [rad/s].
    pub theta_d: f64,
    /// Cart position x [m].
    pub x: f64,
    /// Cart velocity ẋ [m/s].
    pub x_d: f64,
}

impl State {
    /// (θ, θ̇, x, ẋ) as a vector.
    pub fn vector(&self) -> Vector4<f64> {
        Vector4::new(self.theta, self.theta_d, self.x, self.x_d)
    }
}

/// Names of the network's inputs, in order.
pub const INPUT_NAMES: [&str; 7] = [
    "angleD",
    "angle_cos",
    "angle_sin",
    "position",
    "positionD",
    "target_equilibrium",
    "target_position",
];

/// Input normalization x_net = a · x_raw (b = 0) for the inputs
/// [θ̇, cos θ, sin θ, x, ẋ, target_equilibrium, target_position].
pub const INPUT_SCALE: [f64; 7] = [
    1.0 / 18.38072,
    1.0,
    1.0,
    1.0 / 0.198,
    1.0 / 1.12528,
    1.0,
    1.0 / 0.198,
];

/// The network's (normalized) inputs for a state and targets.
pub fn network_inputs(s: &State, target_equilibrium: f64, target_position: f64) -> [f64; 7] {
    let raw = [
        s.theta_d,
        s.theta.cos(),
        s.theta.sin(),
        s.x,
        s.x_d,
        target_equilibrium,
        target_position,
    ];
    let mut v = [0.0; 7];
    for i in 0..7 {
        v[i] = INPUT_SCALE[i] * raw[i];
    }
    v
}

/// θ wrapped to [−π, π).
pub fn wrap_angle(theta: f64) -> f64 {
    (theta + PI).rem_euclid(2.0 * PI) - PI
}

/// Q clipped to [−1, 1] (NaN becomes 0).
pub fn clip_q(q: f64) -> f64 {
    if q.is_nan() { 0.0 } else { q.clamp(-1.0, 1.0) }
}

/// (θ̈, ẍ) for a state and a force u [N].
pub fn accelerations(p: &Params, s: &State, u: f64) -> (f64, f64) {
    let (sin, cos) = s.theta.sin_cos();
    let (m, l, k1) = (p.pole_mass, p.half_length, p.k + 1.0);
    let a = k1 * (p.cart_mass + m) - m * cos * cos;
    let x_dd = (m * p.g * sin * cos - p.pole_friction * s.theta_d * cos / l
        + k1 * (-m * l * s.theta_d * s.theta_d * sin - p.cart_friction * s.x_d + u))
        / a;
    let theta_dd = (p.g * sin + x_dd * cos - p.pole_friction * s.theta_d / (m * l)) / (k1 * l);
    (theta_dd, x_dd)
}

/// Total mechanical energy [J] (kinetic energy of cart and pole, potential energy of the pole's
/// centre above the hinge). Conserved by the equations when friction and force are zero.
pub fn energy(p: &Params, s: &State) -> f64 {
    let (m, l) = (p.pole_mass, p.half_length);
    0.5 * (p.cart_mass + m) * s.x_d * s.x_d - m * l * s.x_d * s.theta_d * s.theta.cos()
        + 0.5 * (1.0 + p.k) * m * l * l * s.theta_d * s.theta_d
        + m * p.g * l * s.theta.cos()
}

/// A running simulation: state, the force being applied and its accelerations.
#[derive(Debug, Clone)]
pub struct Cartpole {
    pub params: Params,
    pub state: State,
    /// Integration step [s].
    pub dt: f64,
    /// Force currently applied [N].
    pub u: f64,
    /// Accelerations (θ̈, ẍ) of the current state under `u`.
    pub acc: (f64, f64),
    /// Number of steps where the cart hit a track edge.
    pub bounces: usize,
}

impl Cartpole {
    /// A plant at `state` (θ is wrapped) with no force applied yet.
    pub fn new(params: Params, state: State, dt: f64) -> Cartpole {
        let mut state = state;
        state.theta = wrap_angle(state.theta);
        let acc = accelerations(&params, &state, 0.0);
        Cartpole {
            params,
            state,
            dt,
            u: 0.0,
            acc,
            bounces: 0,
        }
    }

    /// Applies the controller output Q (clipped to [−1, 1]): u = u_max · Q, and computes the
    /// accelerations for the next step.
    pub fn set_q(&mut self, q: f64) {
        self.set_force(self.params.u_max * clip_q(q));
    }

    /// Applies a force u [N] as is (no clipping).
    pub fn set_force(&mut self, u: f64) {
        self.u = u;
        self.acc = accelerations(&self.params, &self.state, u);
    }

    /// One integration step (Euler–Cromer → bounce → wrap). Returns whether the cart bounced.
    /// The accelerations stay those of the state before the step until `set_q`/`set_force`.
    pub fn step(&mut self) -> bool {
        let dt = self.dt;
        let s = &mut self.state;
        s.theta_d += self.acc.0 * dt;
        s.x_d += self.acc.1 * dt;
        s.theta += s.theta_d * dt;
        s.x += s.x_d * dt;
        let bounced = bounce(&self.params, s, dt);
        if bounced {
            self.bounces += 1;
        }
        s.theta = wrap_angle(s.theta);
        bounced
    }
}

/// The elastic bounce at the track edges: when |x| ≥ the usable half-length, θ̇ −= 2ẋ·cosθ/L,
/// then θ += θ̇·dt; ẋ = −ẋ, then x += ẋ·dt. Returns whether it happened.
pub fn bounce(p: &Params, s: &mut State, dt: f64) -> bool {
    if s.x.abs() < p.track_half_length {
        return false;
    }
    s.theta_d -= 2.0 * s.x_d * s.theta.cos() / p.half_length;
    s.theta += s.theta_d * dt;
    s.x_d = -s.x_d;
    s.x += s.x_d * dt;
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap() {
        assert_eq!(wrap_angle(0.5), 0.5);
        assert!((wrap_angle(PI + 0.25) - (-PI + 0.25)).abs() < 1e-12);
        assert!((wrap_angle(-PI - 0.25) - (PI - 0.25)).abs() < 1e-12);
        assert!((wrap_angle(7.0 * PI + 0.5) - (-PI + 0.5)).abs() < 1e-9);
        let w = wrap_angle(PI);
        assert!((-PI..PI).contains(&w));
    }

    #[test]
    fn upright_force_sign() {
        // a positive force on an upright pole: the cart accelerates right, θ̈ > 0
        let p = Params::default();
        let (tdd, xdd) = accelerations(&p, &State::default(), 1.0);
        assert!(xdd > 0.0 && tdd > 0.0, "{tdd} {xdd}");
        // gravity tips a pole leaning counter-clockwise further counter-clockwise
        let s = State {
            theta: 0.1,
            ..Default::default()
        };
        assert!(accelerations(&p, &s, 0.0).0 > 0.0);
    }

    #[test]
    fn inputs_order_and_scale() {
        let s = State {
            theta: 0.3,
            theta_d: 18.38072,
            x: 0.099,
            x_d: -1.12528,
        };
        let v = network_inputs(&s, -1.0, 0.198);
        let want = [1.0, 0.3f64.cos(), 0.3f64.sin(), 0.5, -1.0, -1.0, 1.0];
        for (g, w) in v.iter().zip(want) {
            assert!((g - w).abs() < 1e-12, "{v:?}");
        }
    }
}
