//! The emulated driver and the model's `control_mode = 2` run one velocity
//! loop: fed the same encoder readings, they give the same currents.

use wheelbot::control::tinymovr_loop::{TICKS_PER_RAD, TS};
use wheelbot::control::ControlMode;
use wheelbot::physics::Params;
use wheelbot::sim::{Config, ContactModel, Inputs, Stepper};
use wheelbot_hil::emulator::{Emulator, Faults};
use wheelbot_hil::frame::Frame;
use wheelbot_hil::tinymovr::spec::{Ep, FIRMWARES, STATE_CL_CONTROL};
use wheelbot_hil::tinymovr::Value;

#[test]
fn the_emulator_and_the_model_give_the_same_currents_for_the_same_readings() {
    let mut emu = Emulator::new(&FIRMWARES[0], 1, Params::default(), Faults::default());
    emu.handle(&Frame::remote(emu.id(Ep::VelocityMode), 0));
    assert_eq!(emu.state, STATE_CL_CONTROL);
    // A set-point (ticks/s) that is the same number in f32 on the wire and
    // as rad/s in the model (x / k · k == x for this integer).
    let sp = (30_000..)
        .map(f64::from)
        .find(|x| (x / TICKS_PER_RAD) * TICKS_PER_RAD == *x)
        .unwrap();
    let id = emu.id(Ep::VelSetpoint);
    emu.handle(&Frame::data(id, &Value::F32(sp as f32).encode()));
    // The model with the emulator's settings exactly (its endpoints are
    // f32): the same gains, limits, ramp and observer.
    let g = emu.gains();
    let params = Params {
        vel_p_gain: g.kv,
        vel_i_gain: g.ki,
        vel_limit: g.vel_limit,
        iq_limit: g.iq_limit,
        vel_increment: g.increment,
        observer_bw: g.observer_bw,
        ..Params::default()
    };
    let cfg = Config {
        params,
        control: ControlMode::Velocity,
        contact: ContactModel::Full,
        ..Config::default()
    };
    let inputs = Inputs {
        psi_dot_ref: sp / TICKS_PER_RAD,
        ..Inputs::default()
    };
    let mut model = Stepper::with_inputs(cfg, inputs).unwrap();
    // 0.3 s: through the ramp, the current limit (the P part of a
    // 30 000 ticks/s error is 46 A > 10 A) and its leak, and back.
    let n = 6000;
    let mut limited = 0;
    for k in 0..n {
        // The encoder reading at the period's start, as the model's loop
        // takes it; the model's current over the period shows at its end.
        let o = model.outputs();
        let (pos, vel) = (o.psi * TICKS_PER_RAD, o.psi_dot * TICKS_PER_RAD);
        let t1 = (k + 1) as f64 * TS;
        model.advance(t1 - model.time()).unwrap();
        let iq_model = model.outputs().i_q;
        let iq_emu = emu.control_period(pos, vel);
        // Equal up to the round trip of the output's I_q = (K_t I_q) / K_t.
        assert!(
            (iq_model - iq_emu).abs() <= 4.0 * f64::EPSILON * iq_emu.abs().max(1.0),
            "period {k}: model {iq_model} A, emulator {iq_emu} A"
        );
        if iq_emu.abs() == g.iq_limit {
            limited += 1;
        }
    }
    assert!(
        limited > 10,
        "the current limit was reached ({limited} periods)"
    );
}

/// An emulator in closed loop on a set-point of `sp` ticks/s.
fn running(sp: f32) -> Emulator {
    let mut emu = Emulator::new(&FIRMWARES[0], 1, Params::default(), Faults::default());
    emu.handle(&Frame::remote(emu.id(Ep::VelocityMode), 0));
    let id = emu.id(Ep::VelSetpoint);
    emu.handle(&Frame::data(id, &Value::F32(sp).encode()));
    emu
}

#[test]
fn at_a_period_boundary_the_emulator_reports_the_period_that_ends_there() {
    // The model's convention (red team, issue 10; README, "The driver's
    // velocity loop"): the update at t = k · TS takes effect just after t,
    // as the firmware's interrupt computes it after the period starts. An
    // emulator whose clock ends a tick on a boundary (within rounding: its
    // clock is summed) reports the current of the period that ended there,
    // the same as midway through it; ticks of any size agree at their
    // common times. (It reported the next period's, computed at the tick's
    // end.)
    let mut halves = running(20_000.0);
    for k in 1..=2000 {
        halves.tick(TS / 2.0);
        let inside = halves.iq_estimate();
        halves.tick(TS / 2.0);
        assert_eq!(halves.iq_estimate(), inside, "period {k}");
    }
    let per_ms = |dt: f64| {
        let mut e = running(20_000.0);
        let n = (1e-3 / dt).round() as usize;
        (0..100)
            .map(|_| {
                for _ in 0..n {
                    e.tick(dt);
                }
                e.iq_estimate()
            })
            .collect::<Vec<_>>()
    };
    let a = per_ms(TS);
    for dt in [2.5e-4, 5e-4, 1e-3] {
        assert_eq!(per_ms(dt), a, "ticks of {dt} s");
    }
}
