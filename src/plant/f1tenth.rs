//! The F1TENTH car of the IROS 2024 neural controller's simulator (docs/closed-loop.md, after the
//! plant specification): a single-track model (kinematic below 1 m/s, dynamic above), driven
//! through a P speed controller and a bang-bang steering servo, with the commands delayed by
//! 80 ms (a FIFO of 8 physics steps).
//!
//! State in the simulator's order: x, y (map frame, m), δ (front steering angle, rad), v
//! (longitudinal speed, m/s), ψ (yaw, wrapped to [−π, π] after every step), ψ̇ (yaw rate, rad/s),
//! β (slip angle at the centre of gravity, rad; frozen while |v| < 1 m/s). Physics step 10 ms,
//! explicit Euler; the controller runs every 20 ms (two physics steps).

use std::collections::VecDeque;
use std::f64::consts::PI;

/// Physics step [s].
pub const DT: f64 = 0.01;
/// Control period [s] (50 Hz).
pub const CONTROL_PERIOD: f64 = 0.02;
/// Physics steps per control step.
pub const STEPS_PER_CONTROL: usize = 2;
/// Command delay in physics steps (80 ms).
pub const DELAY_STEPS: usize = 8;
/// What the delay FIFO holds at the start: (steering angle, speed).
pub const FIFO_FILL: Command = Command {
    steer: 0.0,
    speed: 0.1,
};
/// Below this |v| the kinematic model is used [m/s].
pub const KINEMATIC_BELOW: f64 = 1.0;
/// Dead band of the steering servo [rad].
pub const SERVO_DEAD_BAND: f64 = 1e-4;

/// Parameters of the car (the simulator's car parameter file).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Params {
    pub mu: f64,
    pub c_sf: f64,
    pub c_sr: f64,
    pub lf: f64,
    pub lr: f64,
    pub h: f64,
    pub m: f64,
    pub i: f64,
    pub s_min: f64,
    pub s_max: f64,
    pub sv_min: f64,
    pub sv_max: f64,
    pub a_max: f64,
    pub v_min: f64,
    pub v_max: f64,
    pub v_switch: f64,
    pub width: f64,
    pub length: f64,
    pub g: f64,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            mu: 0.9,
            c_sf: 4.718,
            c_sr: 5.4562,
            lf: 0.15875,
            lr: 0.17145,
            h: 0.074,
            m: 4.20,
            i: 0.04712,
            s_min: -0.4189,
            s_max: 0.4189,
            sv_min: -3.2,
            sv_max: 3.2,
            a_max: 9.51,
            v_min: -5.0,
            v_max: 20.0,
            v_switch: 7.319,
            width: 0.31,
            length: 0.58,
            g: 9.81,
        }
    }
}

/// The car's state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct State {
    pub x: f64,
    pub y: f64,
    pub delta: f64,
    pub v: f64,
    pub psi: f64,
    pub psi_dot: f64,
    pub beta: f64,
}

impl State {
    /// At rest at (x, y) heading ψ.
    pub fn at(x: f64, y: f64, psi: f64) -> State {
        State {
            x,
            y,
            psi,
            ..Default::default()
        }
    }

    fn as_array(&self) -> [f64; 7] {
        [
            self.x,
            self.y,
            self.delta,
            self.v,
            self.psi,
            self.psi_dot,
            self.beta,
        ]
    }

    fn from_array(a: [f64; 7]) -> State {
        State {
            x: a[0],
            y: a[1],
            delta: a[2],
            v: a[3],
            psi: a[4],
            psi_dot: a[5],
            beta: a[6],
        }
    }
}

/// A command of the controller: desired steering angle [rad] and speed [m/s].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Command {
    pub steer: f64,
    pub speed: f64,
}

/// ψ wrapped the simulator's way: fmod by 2π, then ±2π into [−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let mut a = a % (2.0 * PI);
    if a > PI {
        a -= 2.0 * PI;
    }
    if a < -PI {
        a += 2.0 * PI;
    }
    a
}

impl Params {
    /// The steering rate after the steering limits: 0 when δ is at a limit and sv pushes further,
    /// else clamped to [sv_min, sv_max].
    pub fn steering_constraint(&self, delta: f64, sv: f64) -> f64 {
        if (delta <= self.s_min && sv <= 0.0) || (delta >= self.s_max && sv >= 0.0) {
            0.0
        } else {
            sv.clamp(self.sv_min, self.sv_max)
        }
    }

    /// The acceleration after the limits: 0 at a speed limit pushing further, at least −a_max,
    /// at most a_max (a_max·v_switch/v above v_switch).
    pub fn accl_constraints(&self, v: f64, a: f64) -> f64 {
        let pos_limit = if v > self.v_switch {
            self.a_max * self.v_switch / v
        } else {
            self.a_max
        };
        if (v <= self.v_min && a <= 0.0) || (v >= self.v_max && a >= 0.0) {
            0.0
        } else if a <= -self.a_max {
            -self.a_max
        } else if a >= pos_limit {
            pos_limit
        } else {
            a
        }
    }

    /// The actuators: (steering rate, acceleration) for a command at the current δ and v (before
    /// the limits): a bang-bang servo at sv_max outside a 1e-4 rad dead band, and a P speed
    /// controller whose gain depends on the sign of v and of the speed error.
    pub fn actuators(&self, cmd: Command, delta: f64, v: f64) -> (f64, f64) {
        let d = cmd.steer - delta;
        let sv = if d.abs() > SERVO_DEAD_BAND {
            d.signum() * self.sv_max
        } else {
            0.0
        };
        let dv = cmd.speed - v;
        let kp = if v > 0.0 {
            if dv > 0.0 {
                10.0 * self.a_max / self.v_max
            } else {
                10.0 * self.a_max / -self.v_min
            }
        } else if dv > 0.0 {
            2.0 * self.a_max / self.v_max
        } else {
            2.0 * self.a_max / -self.v_min
        };
        (sv, kp * dv)
    }

    /// The state's time derivative for steering rate `sv` and acceleration `a` (both already
    /// constrained).
    pub fn derivatives(&self, s: &State, sv: f64, a: f64) -> State {
        let lwb = self.lf + self.lr;
        if s.v.abs() < KINEMATIC_BELOW {
            State {
                x: s.v * s.psi.cos(),
                y: s.v * s.psi.sin(),
                delta: sv,
                v: a,
                psi: s.v / lwb * s.delta.tan(),
                psi_dot: a / lwb * s.delta.tan() + s.v / (lwb * s.delta.cos().powi(2)) * sv,
                beta: 0.0,
            }
        } else {
            let (mu, m, i, lf, lr) = (self.mu, self.m, self.i, self.lf, self.lr);
            let (csf, csr) = (self.c_sf, self.c_sr);
            let gf = self.g * lr - a * self.h;
            let gr = self.g * lf + a * self.h;
            let v = s.v;
            let psi_dd =
                -mu * m / (v * i * lwb) * (lf * lf * csf * gf + lr * lr * csr * gr) * s.psi_dot
                    + mu * m / (i * lwb) * (lr * csr * gr - lf * csf * gf) * s.beta
                    + mu * m / (i * lwb) * lf * csf * gf * s.delta;
            let beta_d = (mu / (v * v * lwb) * (csr * gr * lr - csf * gf * lf) - 1.0) * s.psi_dot
                - mu / (v * lwb) * (csr * gr + csf * gf) * s.beta
                + mu / (v * lwb) * csf * gf * s.delta;
            State {
                x: v * (s.beta + s.psi).cos(),
                y: v * (s.beta + s.psi).sin(),
                delta: sv,
                v: a,
                psi: s.psi_dot,
                psi_dot: psi_dd,
                beta: beta_d,
            }
        }
    }

    /// One explicit Euler step of `dt` with the constrained (sv, a); ψ wrapped after it.
    pub fn euler(&self, s: &State, sv: f64, a: f64, dt: f64) -> State {
        let sv = self.steering_constraint(s.delta, sv);
        let a = self.accl_constraints(s.v, a);
        let f = self.derivatives(s, sv, a).as_array();
        let mut x = s.as_array();
        for (xi, fi) in x.iter_mut().zip(f) {
            *xi += fi * dt;
        }
        let mut n = State::from_array(x);
        n.psi = wrap_angle(n.psi);
        n
    }
}

/// The car with its actuators and the command delay.
#[derive(Debug, Clone)]
pub struct Car {
    pub params: Params,
    pub state: State,
    /// Commands waiting to be applied, oldest first (DELAY_STEPS entries between steps).
    pub fifo: VecDeque<Command>,
}

impl Car {
    pub fn new(params: Params, state: State) -> Car {
        Car {
            params,
            state,
            fifo: std::iter::repeat_n(FIFO_FILL, DELAY_STEPS).collect(),
        }
    }

    /// One physics step with the controller's current command: push it into the delay FIFO,
    /// take the oldest out, turn it into (sv, a) at the current state, integrate 10 ms. Returns
    /// the command applied.
    pub fn step(&mut self, cmd: Command) -> Command {
        self.fifo.push_back(cmd);
        let applied = self.fifo.pop_front().expect("the FIFO is never empty");
        let (sv, a) = self
            .params
            .actuators(applied, self.state.delta, self.state.v);
        self.state = self.params.euler(&self.state, sv, a, DT);
        applied
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, what: &str) {
        assert!(
            (a - b).abs() <= 1e-12 * (1.0 + b.abs()),
            "{what}: {a} != {b}"
        );
    }

    #[test]
    fn kinematic_step_by_hand() {
        let p = Params::default();
        let s = State {
            x: 1.0,
            y: 2.0,
            delta: 0.1,
            v: 0.5,
            psi: 0.3,
            psi_dot: 0.2,
            beta: 0.05,
        };
        // sv = 1.0 and a = 2.0 are inside the limits
        let n = p.euler(&s, 1.0, 2.0, DT);
        let lwb = 0.15875 + 0.17145;
        close(n.x, 1.0 + 0.5 * 0.3f64.cos() * 0.01, "x");
        close(n.y, 2.0 + 0.5 * 0.3f64.sin() * 0.01, "y");
        close(n.delta, 0.1 + 0.01, "delta");
        close(n.v, 0.5 + 0.02, "v");
        close(n.psi, 0.3 + 0.5 / lwb * 0.1f64.tan() * 0.01, "psi");
        let pdd = 2.0 / lwb * 0.1f64.tan() + 0.5 / (lwb * 0.1f64.cos().powi(2)) * 1.0;
        close(n.psi_dot, 0.2 + pdd * 0.01, "psi_dot");
        // β is frozen, not reset
        assert_eq!(n.beta, 0.05);
    }

    #[test]
    fn dynamic_step_by_hand() {
        let p = Params::default();
        let s = State {
            x: 0.0,
            y: 0.0,
            delta: 0.05,
            v: 3.0,
            psi: 1.0,
            psi_dot: 0.4,
            beta: 0.02,
        };
        let n = p.euler(&s, -0.5, 1.5, DT);
        let (mu, m, i, lf, lr, csf, csr, h, g) = (
            0.9, 4.2, 0.04712, 0.15875, 0.17145, 4.718, 5.4562, 0.074, 9.81,
        );
        let lwb = lf + lr;
        let gf = g * lr - 1.5 * h;
        let gr = g * lf + 1.5 * h;
        let pdd = -mu * m / (3.0 * i * lwb) * (lf * lf * csf * gf + lr * lr * csr * gr) * 0.4
            + mu * m / (i * lwb) * (lr * csr * gr - lf * csf * gf) * 0.02
            + mu * m / (i * lwb) * lf * csf * gf * 0.05;
        let bd = (mu / (9.0 * lwb) * (csr * gr * lr - csf * gf * lf) - 1.0) * 0.4
            - mu / (3.0 * lwb) * (csr * gr + csf * gf) * 0.02
            + mu / (3.0 * lwb) * csf * gf * 0.05;
        close(n.x, 3.0 * 1.02f64.cos() * 0.01, "x");
        close(n.y, 3.0 * 1.02f64.sin() * 0.01, "y");
        close(n.delta, 0.05 - 0.005, "delta");
        close(n.v, 3.0 + 0.015, "v");
        close(n.psi, 1.0 + 0.4 * 0.01, "psi");
        close(n.psi_dot, 0.4 + pdd * 0.01, "psi_dot");
        close(n.beta, 0.02 + bd * 0.01, "beta");
        // the switch is hard: exactly 1 m/s is dynamic
        let s1 = State { v: 1.0, ..s };
        let d = p.derivatives(&s1, 0.0, 0.0);
        close(d.psi, 0.4, "dynamic at v = 1");
        let s0 = State { v: 1.0 - 1e-9, ..s };
        assert_eq!(p.derivatives(&s0, 0.0, 0.0).beta, 0.0, "kinematic below 1");
    }

    #[test]
    fn steering_limits() {
        let p = Params::default();
        assert_eq!(p.steering_constraint(0.0, 5.0), 3.2);
        assert_eq!(p.steering_constraint(0.0, -5.0), -3.2);
        assert_eq!(p.steering_constraint(0.4189, 1.0), 0.0);
        assert_eq!(p.steering_constraint(0.5, 0.0), 0.0);
        assert_eq!(p.steering_constraint(0.4189, -1.0), -1.0);
        assert_eq!(p.steering_constraint(-0.4189, -1.0), 0.0);
        assert_eq!(p.steering_constraint(-0.4189, 2.0), 2.0);
        // at the limit the servo stops the wheel
        let s = State {
            delta: 0.4189,
            ..Default::default()
        };
        let n = p.euler(&s, 3.2, 0.0, DT);
        assert_eq!(n.delta, 0.4189);
    }

    #[test]
    fn acceleration_limits() {
        let p = Params::default();
        assert_eq!(p.accl_constraints(2.0, 20.0), 9.51);
        assert_eq!(p.accl_constraints(2.0, -20.0), -9.51);
        assert_eq!(p.accl_constraints(2.0, 3.0), 3.0);
        // above v_switch the positive limit falls as 1/v
        close(
            p.accl_constraints(10.0, 20.0),
            9.51 * 7.319 / 10.0,
            "pos limit",
        );
        assert_eq!(p.accl_constraints(10.0, -20.0), -9.51);
        assert_eq!(p.accl_constraints(20.0, 1.0), 0.0);
        assert_eq!(p.accl_constraints(-5.0, -1.0), 0.0);
        assert_eq!(p.accl_constraints(-5.0, 1.0), 1.0);
    }

    #[test]
    fn actuators_by_hand() {
        let p = Params::default();
        // bang-bang servo with a dead band
        let c = |steer, speed| Command { steer, speed };
        assert_eq!(p.actuators(c(0.1, 0.0), 0.0, 0.0).0, 3.2);
        assert_eq!(p.actuators(c(-0.1, 0.0), 0.0, 0.0).0, -3.2);
        assert_eq!(p.actuators(c(0.2 + 0.9e-4, 0.0), 0.2, 0.0).0, 0.0);
        assert_eq!(p.actuators(c(0.2 - 0.9e-4, 0.0), 0.2, 0.0).0, 0.0);
        assert_eq!(p.actuators(c(0.2 + 1.1e-4, 0.0), 0.2, 0.0).0, 3.2);
        // P speed controller: four gains
        close(
            p.actuators(c(0.0, 5.0), 0.0, 2.0).1,
            4.755 * 3.0,
            "v>0, faster",
        );
        close(p.actuators(c(0.0, 1.0), 0.0, 2.0).1, -19.02, "v>0, slower");
        close(
            p.actuators(c(0.0, 1.0), 0.0, 0.0).1,
            0.951 * 1.0,
            "v=0, faster",
        );
        close(p.actuators(c(0.0, -1.0), 0.0, 0.0).1, -3.804, "v=0, slower");
    }

    #[test]
    fn fifo_delays_by_eight_physics_steps() {
        let p = Params::default();
        let mut car = Car::new(p, State::default());
        let first = Command {
            steer: 0.2,
            speed: 3.0,
        };
        let mut applied = Vec::new();
        for k in 0..12 {
            let cmd = if k < 2 {
                first
            } else {
                Command {
                    steer: -0.1,
                    speed: 1.0,
                }
            };
            applied.push(car.step(cmd));
        }
        for (k, a) in applied.iter().enumerate() {
            let want = match k {
                0..8 => FIFO_FILL,
                8 | 9 => first,
                _ => Command {
                    steer: -0.1,
                    speed: 1.0,
                },
            };
            assert_eq!(*a, want, "physics step {k}");
        }
        // during the fill, (0, 0.1) from rest: a = 0.951·0.1 for the first step
        let mut car = Car::new(p, State::default());
        car.step(first);
        close(car.state.v, 0.0951 * DT, "v after one step");
        assert_eq!(car.state.delta, 0.0);
    }

    #[test]
    fn psi_wraps() {
        close(wrap_angle(PI + 0.1), -PI + 0.1, "past +π");
        close(wrap_angle(-PI - 0.1), PI - 0.1, "past −π");
        close(wrap_angle(7.0), 7.0 - 2.0 * PI, "past 2π");
        close(wrap_angle(-7.0), -7.0 + 2.0 * PI, "past −2π");
        assert_eq!(wrap_angle(0.5), 0.5);
        assert_eq!(wrap_angle(PI), PI);
        // a step across +π
        let p = Params::default();
        let s = State {
            v: 0.5,
            psi: PI - 1e-4,
            delta: 0.3,
            ..Default::default()
        };
        let n = p.euler(&s, 0.0, 0.0, DT);
        assert!(n.psi < 0.0 && n.psi > -PI, "{}", n.psi);
    }
}
