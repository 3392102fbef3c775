//! Torque mode end to end: the driver in current mode, the host sending
//! `I_q = tau / K_t`, against the emulator, as velocity mode is tested.

mod common;

use common::{emulator, lenient, paced, paper_options, serial, stalled_or_panic};
use wheelbot::control::{ControlMode, Profile, Reference};
use wheelbot::physics::Params;
use wheelbot::sim::{Config, ContactModel, EventKind, Inputs, Plant, Stepper};
use wheelbot_hil::driver::{ConnectOptions, Tinymovr};
use wheelbot_hil::emulator::{Faults, IdleCause};
use wheelbot_hil::plant::HilPlant;
use wheelbot_hil::tinymovr::spec::{MODE_CURRENT, STATE_IDLE};

#[test]
fn the_paper_s_law_on_the_host_with_the_driver_in_current_mode_jumps_as_simulated() {
    let _one = serial();
    let p = Params::default();
    let reference = Reference::Profile(Profile::VerticalJump);
    let h = 1e-3;
    let (lift, steps, late, e) = paced("torque-mode HIL run", || {
        let (bus, emu) = emulator(Faults::default());
        let opts = ConnectOptions {
            current_mode: true,
            ..paper_options()
        };
        let driver = Tinymovr::connect(Box::new(bus), opts.clone(), None).unwrap();
        let cfg = Config {
            reference: reference.clone(),
            control: ControlMode::Torque,
            contact: ContactModel::Paper,
            ..Config::default()
        };
        let mut hil = HilPlant::with_options(driver, cfg, lenient()).unwrap();
        let (mut lift, mut steps) = (None, 0u32);
        while !hil.terminated() && hil.time() < 6.0 {
            let o = hil.outputs();
            // The paper's proportional law, on the measured rate, at 1 kHz.
            let tau = p.k_p * (reference.value(o.time, 0.0) - o.psi_dot);
            hil.set_inputs(Inputs {
                tau_cmd: tau,
                ..Inputs::default()
            })
            .unwrap();
            if let Err(e) = hil.advance(h) {
                drop(hil);
                emu.finish();
                return Err(stalled_or_panic(e, &format!("step {steps}")));
            }
            steps += 1;
            // The emulator's current loop is ideal: the Iq it measures is the
            // set-point sent, tau / K_t as an f32, clamped to the torque limit
            // (which is the current limit K_t times).
            let want = f64::from((tau.clamp(-p.tau_max, p.tau_max) / p.k_t) as f32);
            let iq = hil.outputs().i_q;
            assert_eq!(
                iq, want,
                "step {steps}: the measured Iq is the set-point sent"
            );
            if lift.is_none() && hil.outputs().jumps > 0 {
                lift = Some(hil.time());
            }
        }
        let late = hil.stats.start_lateness().max.as_secs_f64();
        drop(hil);
        Ok((lift, steps, late, emu.finish()))
    });
    assert_eq!(e.mode, MODE_CURRENT);
    assert_eq!(e.state, STATE_IDLE);
    assert_eq!(e.idle_events.last().unwrap().cause, IdleCause::Host);
    // The simulation of the paper's controller (continuous, same gain and
    // limit): the host's law acts on a rate one step old and holds the
    // torque for a step, so lift-off comes within a few steps of it.
    let mut sim = Stepper::new(Config {
        reference,
        contact: ContactModel::Paper,
        ..Config::default()
    })
    .unwrap();
    let sim_lift = sim
        .run_until(f64::INFINITY, h)
        .unwrap()
        .iter()
        .find(|e| e.kind == EventKind::Liftoff)
        .unwrap()
        .outputs
        .time;
    let lift = lift.expect("the HIL run lifts off");
    // The bound: a few steps of the held torque; the driver's velocity
    // estimate, whose PLL observer lags by 2 / bw, twice (the host's law
    // acts on it, and the body model is driven by the estimated motion);
    // and the worst lateness of a step (a late step holds its torque that
    // much longer).
    let bound = 0.01 + 2.0 * (2.0 / p.observer_bw) + late;
    eprintln!(
        "torque mode: HIL lift-off {lift} after {steps} steps; simulation {sim_lift}; bound {bound}"
    );
    assert!(
        (lift - sim_lift).abs() < bound,
        "HIL lift-off {lift} vs simulation {sim_lift} (bound {bound} s)"
    );
}
