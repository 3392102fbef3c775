//! The body model driven by a prescribed relative motion (`ControlMode::
//! Relative`, what the HIL plant does with the driver's measurements) in
//! the full contact model: fed the relative acceleration of a simulated
//! run, step by step, it slips, flies and lands like that run, and its
//! losses only grow.

mod common;
use common::*;
use wheelbot::control::{ControlMode, Profile, Reference};
use wheelbot::sim::{Config, Inputs, Stepper};

#[test]
fn a_prescribed_relative_motion_reproduces_the_run_and_its_losses_only_grow() {
    let h = 1e-3;
    let cfg = full(Profile::VerticalJump, 1e-10);
    let mut src = Stepper::new(cfg.clone()).unwrap();
    let body_cfg = Config {
        control: ControlMode::Relative,
        reference: Reference::Input,
        ..cfg
    };
    let mut body = Stepper::new(body_cfg).unwrap();
    let (mut last_f, mut last_i) = (0.0, 0.0);
    let mut worst_liftoff = None;
    for k in 1..=5600u32 {
        let before = src.outputs().psi_dot;
        src.advance(k as f64 * h - src.time()).unwrap();
        let after = src.outputs().psi_dot;
        // The constant psi'' over the step that takes psi' where the run went.
        body.set_inputs(Inputs {
            psi_ddot: (after - before) / h,
            ..Inputs::default()
        })
        .unwrap();
        body.advance(k as f64 * h - body.time()).unwrap();
        let o = body.outputs();
        assert!(
            o.friction_loss >= last_f && o.impact_loss >= last_i,
            "t = {}: friction loss {} -> {}, impact loss {} -> {}",
            o.time,
            last_f,
            o.friction_loss,
            last_i,
            o.impact_loss
        );
        (last_f, last_i) = (o.friction_loss, o.impact_loss);
        if worst_liftoff.is_none() && o.jumps > 0 {
            worst_liftoff = Some(o.time);
        }
    }
    let lift = worst_liftoff.expect("the driven bodies lift off");
    assert!((lift - 5.2874).abs() < 2e-3, "lift-off at {lift}");
}
