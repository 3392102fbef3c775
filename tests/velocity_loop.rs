//! The driver's velocity loop (`control::tinymovr_loop`) against
//! independent checks: the continuous PI on a pure inertia (analytic), the
//! fixed points of its anti-windup leak under a clamp, and the model's
//! `control_mode = 2` (a jump, and a state that continues bit for bit).

use wheelbot::control::tinymovr_loop::{Gains, LoopState, LEAK, TICKS_PER_RAD, TS};
use wheelbot::control::{ControlMode, Profile, Reference};
use wheelbot::physics::Params;
use wheelbot::sim::{Config, ContactModel, EventKind, Inputs, Stepper};

/// The loop with its limits out of reach, no ramp, the exact velocity.
fn bare(kv: f64, ki: f64) -> Gains {
    Gains {
        kv,
        ki,
        vel_limit: 1e15,
        iq_limit: 1e15,
        increment: 0.0,
        observer_bw: 0.0,
    }
}

/// Impulse response of `s / (s² + b s + c)` (underdamped), the closed
/// loop from a torque disturbance (per unit of `a`) to the velocity.
fn g_impulse(b: f64, c: f64, t: f64) -> f64 {
    let sigma = b / 2.0;
    let wd = (c - sigma * sigma).sqrt();
    (-sigma * t).exp() * ((wd * t).cos() - sigma / wd * (wd * t).sin())
}

#[test]
fn pi_on_a_pure_inertia_follows_the_continuous_step_response_within_the_sampling_bound() {
    // A pure inertia J (the pendulum's m_p l_p²) driven by K_t Iq; in
    // ticks: ω' = a Iq with a = K_t · ticks/rad / J.
    let p = Params::default();
    let j = p.m_p * p.l_p * p.l_p;
    let a = p.k_t * TICKS_PER_RAD / j;
    let (kv, ki) = (1.5e-3, 0.1);
    let g = bare(kv, ki);
    let r = 10_000.0; // ticks/s step at t = 0
                      // Continuous PI + inertia: ω'' + a Kv ω' + a Ki ω = a Ki r, ω(0) = 0,
                      // ω'(0) = a Kv r (the P part acts at once on the step).
    let (b, c) = (a * kv, a * ki);
    assert!(b * b < 4.0 * c, "the chosen gains give an underdamped loop");
    let sigma = b / 2.0;
    let wd = (c - sigma * sigma).sqrt();
    // ω = r (1 − e^{−σt}(cos ωd t + A sin ωd t)), A from ω'(0) = b r:
    // r (σ − A ωd) = b r.
    let amp = (sigma - b) / wd;
    let omega_c = |t: f64| r * (1.0 - (-sigma * t).exp() * ((wd * t).cos() + amp * (wd * t).sin()));

    // The discrete loop: the current of period k is held over it; the
    // inertia integrates it exactly (ω is piecewise linear).
    let mut s = LoopState::default();
    let mut w = 0.0;
    let n = (0.2 / TS) as usize; // 0.2 s: many time constants 1/σ
    let (mut worst, mut max_dw, mut max_e) = (0.0f64, 0.0f64, 0.0f64);
    for k in 0..n {
        let iq = s.period(&g, r, 0.0, w).iq;
        max_dw = max_dw.max((a * iq).abs());
        max_e = max_e.max((r - w).abs());
        w += a * iq * TS;
        worst = worst.max((w - omega_c((k + 1) as f64 * TS)).abs());
    }
    // The bound. The discrete trajectory obeys the continuous closed loop
    // driven by the torque error a Δu, Δu = u_k − u_c(t) over each period:
    // the P part is off by Kv |ω(t) − ω(t_k)| <= Kv Ts max|ω'|; the
    // integrator (left Riemann sum, output before its update) by at most
    // 2 Ki Ts max|e|. The velocity error is that disturbance through
    // G(s) = s / (s² + b s + c): |δ| <= ||g||₁ a max|Δu|.
    let dt = 1e-6;
    let g_l1: f64 = (0..(0.2 / dt) as usize)
        .map(|i| g_impulse(b, c, (i as f64 + 0.5) * dt).abs() * dt)
        .sum();
    let du = TS * (kv * max_dw + 2.0 * ki * max_e);
    let bound = g_l1 * a * du;
    eprintln!("PI step: worst {worst:.3} ticks/s, bound {bound:.3} (step {r})");
    assert!(worst <= bound, "{worst} > {bound}");
    // And the bound is a sampling effect, small next to the step.
    assert!(bound < 0.02 * r, "{bound}");
}

#[test]
fn the_current_limit_holds_and_the_integrator_leaks_to_its_fixed_point() {
    let g = Gains {
        iq_limit: 2.0,
        ..bare(1e-4, 2e-3)
    };
    // The motor is held (velocity 0) against a set-point whose P part
    // alone exceeds the limit: the clamp acts every period.
    let e = 50_000.0;
    assert!(g.kv * e > g.iq_limit);
    let mut s = LoopState::default();
    for _ in 0..5000 {
        let p = s.period(&g, e, 0.0, 0.0);
        assert_eq!(p.iq, g.iq_limit);
        assert!(p.current_limited && !p.velocity_limited);
    }
    // I ← LEAK (I + Ki Ts e) has the fixed point LEAK Ki Ts e / (1 − LEAK),
    // reached with the factor LEAK per period (5000 periods: 0.995^5000
    // ≈ 1e-11); without the leak it would have grown to Ki Ts e · 5000.
    let fixed = LEAK * g.ki * TS * e / (1.0 - LEAK);
    assert!(
        (s.integrator - fixed).abs() < 1e-9 * fixed,
        "{} vs {fixed}",
        s.integrator
    );
    assert!(s.integrator < 0.1 * g.ki * TS * e * 5000.0);
}

#[test]
fn past_the_velocity_limit_the_current_opposes_and_the_integrator_leaks() {
    let g = Gains {
        vel_limit: 100_000.0,
        iq_limit: 1e3,
        ..bare(1e-4, 2e-3)
    };
    let v = 120_000.0; // turning 20 % past the limit
    let sp = 150_000.0;
    let mut s = LoopState::default();
    let mut last = None;
    for _ in 0..5000 {
        let p = s.period(&g, sp, 0.0, v);
        assert!(p.velocity_limited && !p.current_limited);
        // The firmware's clamp: at most (v_lim − v̂) Kv, negative here.
        assert_eq!(p.iq, (g.vel_limit - v) * g.kv);
        last = Some(p.iq);
    }
    assert!(last.unwrap() < 0.0);
    let e = sp - v;
    let fixed = LEAK * g.ki * TS * e / (1.0 - LEAK);
    assert!((s.integrator - fixed).abs() < 1e-9 * fixed);
}

fn vertical(control: ControlMode, contact: ContactModel) -> Config {
    Config {
        reference: Reference::Profile(Profile::VerticalJump),
        control,
        contact,
        ..Config::default()
    }
}

#[test]
fn the_driver_loop_makes_the_robot_jump_on_the_papers_reference() {
    let mut s = Stepper::new(vertical(ControlMode::Velocity, ContactModel::Paper)).unwrap();
    let events = s.run_until(8.0, 1e-3).unwrap();
    let lift = events
        .iter()
        .find(|e| e.kind == EventKind::Liftoff)
        .expect("it lifts off");
    let t = lift.outputs.time;
    // After the step to 200 rad/s at 5.2 s, and before the ramp (1534
    // rad/s²) and the torque-limited swing could take the pendulum to
    // its set-point: the spin (m_p l_p psi'² against m g) lifts it.
    assert!((5.2..5.5).contains(&t), "lift-off at {t}");
    assert!(lift.outputs.i_q.abs() <= Params::default().iq_limit * (1.0 + 1e-12));
}

#[test]
fn the_integrator_removes_the_p_loops_tracking_error_on_the_slow_ramp() {
    // Before 5 s the reference is −2t: the paper's P law leaves an error
    // of (gravity + inertia torque) / k_p; the PI integrates it away.
    let err_at = |control| {
        let mut s = Stepper::new(vertical(control, ContactModel::Paper)).unwrap();
        s.run_until(4.9, 1e-3).unwrap();
        let o = s.outputs();
        (o.psi_dot - o.psi_dot_target).abs()
    };
    let (p, pi) = (
        err_at(ControlMode::Proportional),
        err_at(ControlMode::Velocity),
    );
    eprintln!("tracking error at 4.9 s: P {p}, PI {pi}");
    assert!(pi < 0.5 * p, "PI {pi} vs P {p}");
}

#[test]
fn a_clone_and_a_saved_state_continue_bit_for_bit_in_velocity_mode() {
    let mut a = Stepper::new(vertical(ControlMode::Velocity, ContactModel::Full)).unwrap();
    // Stop inside a period (0.00033 s is not a multiple of 50 µs).
    a.run_until(5.19033, 1e-3).unwrap();
    let mut b = a.clone();
    // Saved as the FMU saves its state (postcard: floats as their bytes).
    let bytes = postcard::to_allocvec(&a).unwrap();
    let mut c: Stepper = postcard::from_bytes(&bytes).unwrap();
    for s in [&mut a, &mut b, &mut c] {
        s.run_until(5.5, 1e-3).unwrap();
    }
    assert_eq!(a.outputs(), b.outputs());
    assert_eq!(a.outputs(), c.outputs());
}

#[test]
fn an_input_set_on_a_period_boundary_takes_part_in_that_period() {
    // A set-point step given at t = 1 ms (a period boundary) acts from
    // that period whether the integrator had stopped there or not: two
    // communication grids give the same current after it.
    let cfg = Config {
        control: ControlMode::Velocity,
        contact: ContactModel::Paper,
        ..Config::default()
    };
    let run = |h: f64| {
        let mut s = Stepper::new(cfg.clone()).unwrap();
        s.run_until(1e-3, h).unwrap();
        s.set_inputs(Inputs {
            psi_dot_ref: 10.0,
            ..Inputs::default()
        })
        .unwrap();
        s.run_until(1e-3 + TS, TS).unwrap();
        s.outputs().i_q
    };
    let (x, y) = (run(1e-3), run(TS));
    // P only in the first period (the ramp's first increment): the
    // current is Kv times one increment.
    let p = Params::default();
    let expect = p.vel_p_gain * p.vel_increment;
    assert!((x - expect).abs() < 1e-9 * expect, "{x} vs {expect}");
    assert!((x - y).abs() < 1e-9 * expect, "{x} vs {y}");
}
