//! The co-simulation contract of `Stepper::advance`: bad input changes
//! nothing, the trajectory does not depend on the communication grid, a
//! clone continues bit for bit, input changes take effect at the
//! communication point, and a torque step can lift the robot off at once.

mod common;
use common::*;
use wheelbot::control::{ControlMode, Profile};
use wheelbot::sim::{Config, EventKind, Inputs, Phase, StepError, Stepper};

fn vj() -> Stepper {
    Stepper::new(paper(Profile::VerticalJump, 1e-9)).unwrap()
}

#[test]
fn bad_steps_and_inputs_are_refused_and_change_nothing() {
    let mut st = vj();
    st.advance(0.5).unwrap();
    let before = st.clone();
    for h in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
        assert!(matches!(st.advance(h), Err(StepError::BadStepSize(_))));
    }
    assert!(matches!(
        st.set_inputs(Inputs {
            psi_dot_ref: f64::NAN,
            tau_cmd: 0.0,
            ..Inputs::default()
        }),
        Err(StepError::BadInput("psi_dot_ref", _))
    ));
    assert!(st
        .set_inputs(Inputs {
            psi_dot_ref: 0.0,
            tau_cmd: f64::INFINITY,
            ..Inputs::default()
        })
        .is_err());
    assert_eq!(st, before);
}

#[test]
fn run_ends_at_the_first_landing_and_refuses_to_go_on() {
    let mut st = vj();
    let mut last = None;
    let mut kinds = Vec::new();
    for _ in 0..10_000 {
        let a = st.advance(1e-2).unwrap();
        kinds.extend(st.new_events().iter().map(|e| e.kind));
        if a.terminated {
            last = Some(a.time);
            break;
        }
    }
    let t_land = last.expect("lands");
    assert_eq!(st.time(), t_land);
    assert!(st.terminated());
    let o = st.outputs();
    assert_eq!(o.time, t_land);
    assert!(o.y.abs() < 1e-9 && o.y_dot < 0.0);
    assert_eq!(kinds.last(), Some(&EventKind::Landing));
    assert!(matches!(st.advance(1e-3), Err(StepError::Terminated(_))));
}

/// With inputs unchanged, integration runs through communication points, so
/// any grid gives the same events, to the bit.
#[test]
fn communication_grid_does_not_change_the_trajectory() {
    let times = |h: f64| {
        let mut st = vj();
        let ev = st.run_until(f64::INFINITY, h).unwrap();
        ev.iter().map(|e| e.outputs.time).collect::<Vec<f64>>()
    };
    let a = times(1e-4);
    assert_eq!(a.len(), 4, "lift-off, two apexes, landing: {a:?}");
    assert_eq!(a, times(1e-3));
    assert_eq!(a, times(1.7e-3));
    assert_eq!(a, times(0.25));
}

#[test]
fn a_clone_continues_bit_for_bit() {
    let mut a = vj();
    a.advance(5.1).unwrap();
    let mut b = a.clone();
    for _ in 0..300 {
        let ra = a.advance(1e-3);
        let rb = b.advance(1e-3);
        assert_eq!(ra, rb);
        assert_eq!(a.outputs(), b.outputs());
        if ra.map(|r| r.terminated).unwrap_or(true) {
            break;
        }
    }
}

/// An input set between communication points acts from the point on, not
/// from wherever the integrator had got to: the run equals one that was
/// stopped exactly at that point.
#[test]
fn input_changes_take_effect_at_the_communication_point() {
    let cfg = Config::default(); // psi_dot_ref from the input, proportional
    let mut a = Stepper::new(cfg.clone()).unwrap();
    a.set_inputs(Inputs {
        psi_dot_ref: -5.0,
        tau_cmd: 0.0,
        ..Inputs::default()
    })
    .unwrap();
    a.advance(0.7).unwrap();
    a.set_inputs(Inputs {
        psi_dot_ref: 8.0,
        tau_cmd: 0.0,
        ..Inputs::default()
    })
    .unwrap();
    a.advance(0.3).unwrap();
    // Same, but the first interval is taken in many small pieces.
    let mut b = Stepper::new(cfg).unwrap();
    b.set_inputs(Inputs {
        psi_dot_ref: -5.0,
        tau_cmd: 0.0,
        ..Inputs::default()
    })
    .unwrap();
    for _ in 0..70 {
        b.advance(0.01).unwrap();
    }
    b.set_inputs(Inputs {
        psi_dot_ref: 8.0,
        tau_cmd: 0.0,
        ..Inputs::default()
    })
    .unwrap();
    b.advance(0.3).unwrap();
    let (oa, ob) = (a.outputs(), b.outputs());
    assert!((oa.time - ob.time).abs() < 1e-12);
    for (x, y) in oa.reals().iter().zip(ob.reals()) {
        assert!((x - y).abs() < 1e-7 * (1.0 + x.abs()), "{x} vs {y}");
    }
    // The controller really followed the new reference.
    assert!(oa.psi_dot > 0.0 && oa.psi_dot_target == 8.0);
}

/// λ₂ depends on the torque: a torque step while the pendulum is near
/// horizontal and swinging up can make it negative at once. The lift-off is
/// then at exactly that communication point, not a step later.
#[test]
fn a_torque_step_lifts_off_at_the_instant_of_the_step() {
    let cfg = Config {
        control: ControlMode::Torque,
        ..Config::default()
    };
    let p = cfg.params;
    let mut st = Stepper::new(cfg).unwrap();
    // Swing the pendulum up gently (a fast swing's θ'² cos θ term would
    // keep it pressed down) until it is near horizontal.
    st.set_inputs(Inputs {
        tau_cmd: 0.1,
        psi_dot_ref: 0.0,
        ..Inputs::default()
    })
    .unwrap();
    let mut t_swing = None;
    for _ in 0..5000 {
        st.advance(1e-4).unwrap();
        let o = st.outputs();
        assert_eq!(o.phase, Phase::Rolling);
        if o.theta > 1.3 {
            t_swing = Some(o.time);
            break;
        }
    }
    let t_step = t_swing.expect("the pendulum swings up");
    let o = st.outputs();
    // Reverse the torque: θ'' < 0 with sin θ > 0 pulls λ₂ below zero.
    st.set_inputs(Inputs {
        tau_cmd: -p.tau_max,
        psi_dot_ref: 0.0,
        ..Inputs::default()
    })
    .unwrap();
    st.advance(1e-4).unwrap();
    let lo = st
        .new_events()
        .iter()
        .find(|e| e.kind == EventKind::Liftoff)
        .expect("lift-off");
    assert!(
        o.lambda_2 > 0.0,
        "still pressed on the ground before the step"
    );
    assert_eq!(
        lo.outputs.time, t_step,
        "lift-off exactly at the torque step"
    );
    assert_eq!(st.outputs().phase, Phase::Flight);
}

/// `advance_to(t)` lands on `t` itself, where `advance(t - time())` lands
/// on `time() + (t - time())`, which need not round back to `t` (here
/// 0.001 + (0.01 - 0.001) = 0.010000000000000002): a run that leaves out
/// the communication points the integrator has passed stays on its grid.
/// An advance up to `integrated_time()` takes no step.
#[test]
fn advance_to_lands_on_its_time_and_passed_points_take_no_step() {
    let mut a = vj();
    let mut b = vj();
    a.advance_to(0.001).unwrap();
    b.advance(0.001).unwrap();
    a.advance_to(0.01).unwrap();
    b.advance(0.01 - b.time()).unwrap();
    assert_eq!(a.time(), 0.01);
    assert_ne!(b.time(), 0.01, "the example no longer rounds");
    for bad in [0.01, 0.005, f64::NAN, f64::INFINITY] {
        assert!(matches!(a.advance_to(bad), Err(StepError::BadStepSize(_))));
    }
    // Ahead of the communication time, inside the last step.
    let mut st = vj();
    st.advance(0.5).unwrap();
    let ahead = st.integrated_time();
    assert!(ahead > st.time(), "{ahead} vs {}", st.time());
    let stats = st.stats();
    st.advance_to(0.5 + 0.5 * (ahead - 0.5)).unwrap();
    st.advance_to(ahead).unwrap();
    assert_eq!(st.stats(), stats);
    st.advance_to(ahead + 1e-3).unwrap();
    assert!(st.stats().accepted > stats.accepted);
}
