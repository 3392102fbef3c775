//! The HIL plant in the full contact model: the bodies driven by the
//! measured motor motion slip, lift off, land with an impact and jump
//! again, and the run goes on to its end time instead of stopping at the
//! first landing (in memory, against the emulator, at 1 kHz).

mod common;

use common::{emulator, lenient, paced, paper_options, serial, stalled_or_panic};
use wheelbot::control::{Profile, Reference};
use wheelbot::sim::{Config, ContactModel, Plant};
use wheelbot_hil::driver::Tinymovr;
use wheelbot_hil::emulator::Faults;
use wheelbot_hil::plant::HilPlant;
use wheelbot_hil::tinymovr::spec::STATE_IDLE;

#[test]
fn hil_bodies_land_slip_and_jump_again() {
    let _one_at_a_time = serial();
    let (o, phases, e) = paced("full contact HIL run", || {
        let (bus, emu) = emulator(Faults::default());
        let driver = Tinymovr::connect(Box::new(bus), paper_options(), None).unwrap();
        let cfg = Config {
            reference: Reference::Profile(Profile::VerticalJump),
            contact: ContactModel::Full,
            ..Config::default()
        };
        let mut hil = HilPlant::with_options(driver, cfg, lenient()).unwrap();
        let h = 1e-3;
        let mut phases = [false; 3];
        let mut steps = 0u32;
        let mut last_f = 0.0;
        while steps < 6500 {
            if let Err(e) = hil.advance(h) {
                let t = hil.time();
                drop(hil);
                let state = emu.finish().state;
                return Err(stalled_or_panic(
                    e,
                    &format!("at t = {t} (emulator {state})"),
                ));
            }
            steps += 1;
            let o = hil.outputs();
            // The friction loss never falls: the slip direction always agrees
            // with the contact point's motion (a measured, noisy psi'' once
            // turned a slip back the instant it began, unseen, and the loss
            // fell through the whole slip). It is integrated, so it may dip
            // by the integrator's error: at most a few steps' tolerance,
            // rtol (1 + F) each (seen: 1e-10 J, where a slip ends).
            let rtol = Config::default().rtol;
            assert!(
                o.friction_loss >= last_f - 10.0 * rtol * (1.0 + last_f),
                "t = {}: friction loss {} -> {}",
                o.time,
                last_f,
                o.friction_loss
            );
            last_f = o.friction_loss;
            phases[o.phase as usize] = true;
            assert!(o.reals().iter().all(|x| x.is_finite()), "t = {}", o.time);
        }
        let o = hil.outputs();
        assert!(
            !hil.terminated(),
            "the full model does not end at a landing"
        );
        assert_eq!(hil.time(), 6.5);
        drop(hil);
        Ok((o, phases, emu.finish()))
    });
    eprintln!(
        "HIL full model to 6.5 s: {} flights, {} landings, impact loss {:.3} J, friction loss {:.4} J",
        o.jumps, o.landings, o.impact_loss, o.friction_loss
    );
    assert!(
        phases.iter().all(|p| *p),
        "rolled, slipped and flew: {phases:?}"
    );
    assert!(
        o.landings >= 2 && o.jumps >= 2,
        "{} landings, {} flights",
        o.landings,
        o.jumps
    );
    assert!(o.impact_loss > 0.0 && o.friction_loss > 0.0);
    // The run ended at its end time and the driver was sent to IDLE.
    assert_eq!(e.state, STATE_IDLE);
    assert_eq!(e.watchdog_trips, 0);
}
