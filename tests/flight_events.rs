//! Events of the closed-form flight that its coarse samples alone would
//! miss: a landing that only grazes the ground between two samples is
//! found, at the time an independent scan of the motion finds it.
//!
//! With no torque the pendulum turns at a constant rate `ω` and the hoop
//! centre's height is, exactly, the centre of mass's parabola plus
//! `k cos θ`: `y(t) = y_c0 + v t − g t²/2 + k cos(θ0 + ω t)`. The start is
//! chosen so that at `t*` the hoop's lowest point touches the ground
//! (`y' = 0`, `y'' > 0`) and goes `ε` below it, for less than a quarter of
//! the arc's coarse sample spacing (0.25 rad of the turn). Where the
//! coarse samples fall depends on where each arc began (at each apex,
//! here), so the launch speed `v` and `t*` are varied to move the touch
//! across the spacing: most cases put it between coarse samples.

use std::f64::consts::PI;
use wheelbot::control::ControlMode;
use wheelbot::physics::Params;
use wheelbot::sim::{Config, EventKind, InitialState, Inputs, Stepper};

fn first_crossing(y: impl Fn(f64) -> f64, t_end: f64) -> f64 {
    // A scan at 1 µs, then bisection.
    let dt = 1e-6;
    let mut t = 0.0;
    while y(t + dt) > 0.0 {
        t += dt;
        assert!(t < t_end, "no crossing");
    }
    let (mut a, mut b) = (t, t + dt);
    while b - a > 1e-14 {
        let c = 0.5 * (a + b);
        if y(c) > 0.0 {
            a = c
        } else {
            b = c
        }
    }
    b
}

#[test]
fn a_landing_that_grazes_the_ground_between_samples_is_found() {
    let p = Params::default();
    let k = p.m_p * p.l_p / p.m();
    let g = p.g;
    let cases = (0..12)
        .map(|j| (200.0, 3e-6, 0.03 * j as f64, 0.14 + 0.0007 * j as f64))
        .chain([(150.0, 3e-6, 0.1, 0.17), (-180.0, 3e-6, 0.2, 0.15)]);
    let mut depth_checked = 0;
    for (omega, eps, v, t_star) in cases {
        // At t*, y' = v − g t* − k ω sin θ = 0 on the branch where y'' =
        // −g − k ω² cos θ > 0 (a lowest point).
        let s = (v - g * t_star) / (k * omega);
        let theta_star = PI - s.asin();
        assert!(-g - k * omega * omega * theta_star.cos() > 0.0);
        let theta0 = theta_star - omega * t_star;
        let y_c_star = -eps - k * theta_star.cos();
        let y_c0 = y_c_star - v * t_star + 0.5 * g * t_star * t_star;
        let y = |t: f64| y_c0 + v * t - 0.5 * g * t * t + k * (theta0 + omega * t).cos();
        let want = first_crossing(y, 1.0);
        // The first crossing is the graze at t* (it is below ground for
        // about 2 sqrt(2 ε / y''(t*)), some 0.05 rad of the turn).
        assert!(
            (want - t_star).abs() < 1e-3,
            "the graze lands: {want} vs {t_star}"
        );
        assert!(y(t_star) < 0.0 && y(t_star) > -1.01 * eps);
        depth_checked += 1;
        let cfg = Config {
            control: ControlMode::Torque,
            ..Config::default()
        };
        let (sin0, cos0) = theta0.sin_cos();
        let init = InitialState {
            theta: theta0,
            y: y_c0 + k * cos0,
            theta_dot: omega,
            // The centre of mass moving up at `v`, not sideways.
            x_dot: k * cos0 * omega,
            y_dot: v - k * sin0 * omega,
            ..InitialState::default()
        };
        let mut st = Stepper::with_initial(cfg, Inputs::default(), init).unwrap();
        let landing = st
            .run_until(0.3, 1e-3)
            .unwrap()
            .into_iter()
            .find(|e| e.kind == EventKind::Landing)
            .expect("it lands")
            .outputs
            .time;
        eprintln!(
            "omega {omega}, v {v}: landing {landing}, scan {want}, diff {:e}",
            landing - want
        );
        assert!(
            (landing - want).abs() < 1e-9,
            "omega {omega}, v {v}: landing {landing} vs {want}"
        );
    }
    assert_eq!(depth_checked, 14);
}
