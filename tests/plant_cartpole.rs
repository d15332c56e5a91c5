//! The cartpole plant against facts derived independently of its code: energy conservation
//! without friction, the small-swing period about the hanging position (from the linearized
//! equations, and the 0.917 s of the plant specification), the bounce rule step by hand, the
//! angle wrap, and the timing of the integration.

use mlp2rtl::closed_loop::Timing;
use mlp2rtl::plant::cartpole::{Cartpole, Params, State, energy, wrap_angle};
use std::f64::consts::PI;

/// Largest |E − E0| over a free swing (no force, no friction) of `secs` seconds at step `dt`.
fn energy_drift(start: State, dt: f64, secs: f64) -> (f64, f64) {
    let p = Params::default().frictionless();
    let mut c = Cartpole::new(p, start, dt);
    let e0 = energy(&p, &c.state);
    let mut worst: f64 = 0.0;
    let n = (secs / dt).round() as usize;
    for _ in 0..n {
        c.step();
        c.set_force(0.0);
        worst = worst.max((energy(&p, &c.state) - e0).abs());
    }
    assert_eq!(c.bounces, 0, "the free swing must stay off the track edges");
    (worst, e0)
}

/// A start with zero total momentum ((M+m)·ẋ = m·L·θ̇·cosθ), so that the free cart does not
/// drift into a track edge.
fn still(theta: f64, theta_d: f64) -> State {
    let p = Params::default();
    State {
        theta,
        theta_d,
        x: 0.0,
        x_d: p.pole_mass * p.half_length * theta_d * theta.cos() / (p.cart_mass + p.pole_mass),
    }
}

#[test]
fn energy_is_conserved_without_friction() {
    let p = Params::default();
    // scale of the energies involved: the pole's potential energy swing m·g·L
    let scale = p.pole_mass * p.g * p.half_length;
    // Euler–Cromer on this coupled (non-separable) system is first order in energy: the error
    // must shrink in proportion to the step, towards exact conservation
    for start in [still(1.0, 0.0), still(PI - 0.3, 2.0), still(0.05, 0.0)] {
        let (d1, e0) = energy_drift(start, 0.001, 10.0);
        let (d2, _) = energy_drift(start, 0.0005, 10.0);
        let (d3, _) = energy_drift(start, 0.0001, 10.0);
        eprintln!(
            "E0 {e0:.6} J: max |E − E0| over 10 s {d1:.3e} J at 1 ms, {d2:.3e} J at 0.5 ms, {d3:.3e} J at 0.1 ms"
        );
        assert!(d1 < 0.05 * scale, "error {d1} J at 1 ms (scale {scale} J)");
        assert!(
            d2 < 0.6 * d1,
            "halving the step must about halve the error: {d1} → {d2}"
        );
        assert!(
            d3 < 0.15 * d1,
            "a tenth of the step, a tenth of the error: {d1} → {d3}"
        );
    }
    // with friction the energy only goes down (u = 0)
    let mut c = Cartpole::new(
        p,
        State {
            theta: 1.0,
            ..Default::default()
        },
        0.001,
    );
    let e0 = energy(&p, &c.state);
    for _ in 0..5000 {
        c.step();
        c.set_force(0.0);
    }
    assert!(energy(&p, &c.state) < e0 - 0.1 * scale);
}

/// Mean period of a swing from upward zero crossings of the deviation from hanging.
fn swing_period(p: Params, amplitude: f64, dt: f64, secs: f64) -> f64 {
    let mut c = Cartpole::new(
        p,
        State {
            theta: PI - amplitude,
            ..Default::default()
        },
        dt,
    );
    let dev = |s: &State| wrap_angle(s.theta - PI);
    let mut crossings = Vec::new();
    let mut prev = dev(&c.state);
    let n = (secs / dt).round() as usize;
    for k in 1..=n {
        c.step();
        c.set_force(0.0);
        let d = dev(&c.state);
        if prev < 0.0 && d >= 0.0 {
            // linear interpolation inside the step
            crossings.push((k as f64 - 1.0 + prev / (prev - d)) * dt);
        }
        prev = d;
    }
    assert!(crossings.len() >= 5, "{} crossings", crossings.len());
    (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64
}

#[test]
fn small_swing_period() {
    let p = Params::default().frictionless();
    // linearized about θ = π with a free cart: A = (k+1)(M+m) − m, ω² = g(1 + m/A)/((k+1)L)
    let a = (p.k + 1.0) * (p.cart_mass + p.pole_mass) - p.pole_mass;
    let w2 = p.g * (1.0 + p.pole_mass / a) / ((p.k + 1.0) * p.half_length);
    let t_lin = 2.0 * PI / w2.sqrt();
    assert!((t_lin - 0.917).abs() < 0.0005, "linearized period {t_lin}");
    for dt in [0.001, 0.002] {
        let t = swing_period(p, 0.02, dt, 12.0);
        eprintln!("small-swing period at dt = {dt}: {t:.5} s (linearized {t_lin:.5} s)");
        assert!((t - 0.917).abs() < 0.002, "period {t} s at dt {dt}");
    }
    // a wide swing is slower than a small one (pendulum), friction off
    assert!(swing_period(p, 1.5, 0.001, 12.0) > t_lin + 0.05);
}

#[test]
fn bounce_rule_by_hand() {
    let p = Params::default();
    let dt = 0.001;
    let s0 = State {
        theta: 0.3,
        theta_d: 0.1,
        x: 0.1978,
        x_d: 0.5,
    };
    let mut c = Cartpole::new(p, s0, dt);
    c.acc = (0.0, 0.0); // no acceleration this step: the numbers below are by hand
    assert!(c.step(), "x reaches 0.1983 ≥ 0.198: the cart must bounce");
    // Euler–Cromer: θ = 0.3 + 0.1·dt, x = 0.1978 + 0.5·dt = 0.1983
    let theta1 = 0.3 + 0.1 * dt;
    // bounce: θ̇ −= 2ẋ·cosθ/L, θ += θ̇·dt; ẋ = −ẋ, x += ẋ·dt
    let theta_d2 = 0.1 - 2.0 * 0.5 * theta1.cos() / 0.1975;
    let want = State {
        theta: theta1 + theta_d2 * dt,
        theta_d: theta_d2,
        x: 0.1983 - 0.5 * dt,
        x_d: -0.5,
    };
    let g = c.state;
    for (a, b, what) in [
        (g.theta, want.theta, "θ"),
        (g.theta_d, want.theta_d, "θ̇"),
        (g.x, want.x, "x"),
        (g.x_d, want.x_d, "ẋ"),
    ] {
        assert!((a - b).abs() < 1e-12, "{what}: {a} != {b}");
    }
    assert_eq!(c.bounces, 1);
    // the left edge too, and no bounce inside the track
    let mut c = Cartpole::new(
        p,
        State {
            x: -0.1979,
            x_d: -0.4,
            ..Default::default()
        },
        dt,
    );
    c.acc = (0.0, 0.0);
    assert!(c.step());
    assert_eq!(c.state.x_d, 0.4);
    assert!((c.state.x - (-0.1979 - 0.4 * dt + 0.4 * dt)).abs() < 1e-12);
    let mut c = Cartpole::new(
        p,
        State {
            x: 0.1970,
            x_d: 0.5,
            ..Default::default()
        },
        dt,
    );
    c.acc = (0.0, 0.0);
    assert!(!c.step(), "0.1975 < 0.198: no bounce");
    assert_eq!(c.state.x_d, 0.5);
}

#[test]
fn angle_wraps_after_every_step() {
    let p = Params::default().frictionless();
    // a fast spin: θ̇ = 20 rad/s crosses ±π many times
    let mut c = Cartpole::new(
        p,
        State {
            theta: 3.0,
            theta_d: 20.0,
            ..Default::default()
        },
        0.001,
    );
    for _ in 0..3000 {
        c.step();
        c.set_force(0.0);
        assert!((-PI..PI).contains(&c.state.theta), "θ = {}", c.state.theta);
    }
}

#[test]
fn timing_steps() {
    let t = Timing::new(1000.0, 25.0, None).unwrap();
    assert_eq!((t.steps_per_control, t.steps), (1, 25_000));
    assert!((t.dt - 0.001).abs() < 1e-15);
    let t = Timing::new(50.0, 25.0, None).unwrap();
    assert_eq!((t.steps_per_control, t.steps), (10, 12_500));
    assert!((t.dt - 0.002).abs() < 1e-15);
    let t = Timing::new(50.0, 1.0, Some(0.001)).unwrap();
    assert_eq!(t.steps_per_control, 20);
    let e = Timing::new(50.0, 1.0, Some(0.003)).unwrap_err();
    assert!(e.message.contains("whole number"), "{}", e.message);
    assert!(Timing::new(0.0, 1.0, None).is_err());
    assert!(Timing::new(50.0, -1.0, None).is_err());
}
