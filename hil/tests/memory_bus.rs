//! Host driver and HIL plant against the emulator over an in-memory bus
//! (no kernel CAN needed): the protocol, the paper's vertical jump at
//! 1 kHz against the simulation of the driver's loop (`control_mode = 2`),
//! and every fault path ending with the driver in IDLE.

mod common;

use common::{
    emulator, lenient, paced, paper_options, serial, stalled_or_panic, vertical_jump, TICK,
};
use std::time::{Duration, Instant};
use wheelbot::cli::compare;
use wheelbot::control::tinymovr_loop::TICKS_PER_RAD;
use wheelbot::control::{ControlMode, Reference};
use wheelbot::physics::Params;
use wheelbot::sim::{Config, Inputs, Plant, Stepper};
use wheelbot_hil::driver::{HilError, Tinymovr};
use wheelbot_hil::emulator::{Faults, IdleCause};
use wheelbot_hil::plant::HilPlant;
use wheelbot_hil::tinymovr::spec::{STATE_CL_CONTROL, STATE_IDLE, SYSTEM_ERROR_UNDERVOLTAGE};

/// The simulation of what the HIL run does: the driver's velocity loop
/// (`control_mode = 2`) with the limits the host writes.
fn driver_sim() -> Config {
    let mut cfg = Config {
        control: ControlMode::Velocity,
        ..vertical_jump()
    };
    cfg.params.vel_limit = paper_options().velocity_limit * TICKS_PER_RAD;
    cfg.params.iq_limit = paper_options().current_limit;
    cfg
}

/// `||T||₁` of the closed loop from the velocity set-point to `psi_dot`
/// (the peak-to-peak gain: no set-point error `δr` can move `psi_dot` by
/// more than `||T||₁ max|δr|`), as the total variation of its response to
/// a small step, per unit of step (the step response's derivative is the
/// impulse response). Linearised at rest: small steps.
fn setpoint_gain_l1() -> f64 {
    let step = 0.5;
    let cfg = Config {
        reference: Reference::Input,
        ..driver_sim()
    };
    let inputs = Inputs {
        psi_dot_ref: step,
        ..Inputs::default()
    };
    let mut s = Stepper::with_inputs(cfg, inputs).unwrap();
    let (mut tv, mut last) = (0.0, 0.0);
    while s.time() < 2.0 {
        s.advance(1e-4).unwrap();
        let v = s.outputs().psi_dot;
        tv += (v - last).abs();
        last = v;
    }
    tv / step
}

#[test]
fn hil_vertical_jump_at_1_khz_follows_the_driver_loop_simulation() {
    let _one_at_a_time = serial();
    let h = 1e-3;
    let (hil_lift, worst_psi_dot, max_psi_ddot, csv, stats, hil_end, e) =
        paced("HIL vertical jump", || {
            let (bus, emu) = emulator(Faults::default());
            let driver = Tinymovr::connect(Box::new(bus), paper_options(), None).unwrap();
            let mut hil = HilPlant::with_options(driver, driver_sim(), lenient()).unwrap();
            let mut sim = Stepper::new(driver_sim()).unwrap();
            let mut hil_lift = None;
            let (mut worst_psi_dot, mut max_psi_ddot, mut last_psi_dot) = (0.0f64, 0.0f64, 0.0);
            // The run as `hil-run --csv` writes it, for `wheelbot compare`.
            let mut csv =
                String::from("time,x,y,phi,psi,psi_dot,psi_dot_target,I_q,tau,lambda_2,phase\n");
            while !hil.terminated() && hil.time() < 6.0 {
                if let Err(e) = hil.advance(h) {
                    let t = hil.time();
                    drop(hil);
                    let emu = emu.finish();
                    let context = format!(
                        "at t = {t}: emulator t = {}, trips {}, state {}",
                        emu.time, emu.watchdog_trips, emu.state
                    );
                    return Err(stalled_or_panic(e, &context));
                }
                if !sim.terminated() {
                    sim.advance(h).unwrap();
                }
                let (a, b) = (hil.outputs(), sim.outputs());
                csv.push_str(&format!(
                    "{},{},{},{},{},{},{},{},{},{},{}\n",
                    a.time,
                    a.x,
                    a.y,
                    a.phi,
                    a.psi,
                    a.psi_dot,
                    a.psi_dot_target,
                    a.i_q,
                    a.tau,
                    a.lambda_2,
                    a.phase as i32
                ));
                if hil_lift.is_none() && a.jumps > 0 {
                    hil_lift = Some(a.time);
                }
                if a.time < 5.0 {
                    worst_psi_dot = worst_psi_dot.max((a.psi_dot - b.psi_dot).abs());
                    max_psi_ddot = max_psi_ddot.max((b.psi_dot - last_psi_dot).abs() / h);
                }
                last_psi_dot = b.psi_dot;
            }
            let stats = hil.stats.clone();
            let hil_end = hil.time();
            drop(hil);
            Ok((
                hil_lift,
                worst_psi_dot,
                max_psi_ddot,
                csv,
                stats,
                hil_end,
                emu.finish(),
            ))
        });
    let sim_lift = Stepper::new(driver_sim())
        .unwrap()
        .run_until(f64::INFINITY, h)
        .unwrap()
        .iter()
        .find(|e| e.kind == wheelbot::sim::EventKind::Liftoff)
        .unwrap()
        .outputs
        .time;
    let lift = hil_lift.expect("the HIL run lifts off");
    // The bound (docs/src/hil.md). The emulated driver runs the same
    // loop on the same model; what differs is timing and what is read:
    // - set-point: the host samples the reference at i h and holds it
    //   for the step; it reaches the driver's loop after the step's start
    //   lateness j and up to one emulator tick; the simulation's loop
    //   samples it every 50 µs. Before 5 s the reference is −2t, so the
    //   set-point is off by at most 2 rad/s² · (h + tick + j), and
    //   psi_dot by at most ||T||₁ times that;
    // - reading: the HIL run reports the driver's observer estimate, the
    //   simulation the exact rate. The estimate is the rate through
    //   bw²/(s + bw)²: its error is psi'' through (s + 2bw)/(s + bw)²,
    //   whose impulse response e^{−bw t}(1 + bw t) integrates to 2/bw;
    //   and it is read up to one emulator tick and the lateness late:
    //   max|psi''| · (2/bw + tick + j);
    // - f32 on the wire: 2^-24 of the rate, under 1e-5 rad/s here.
    let p = Params::default();
    let tick = TICK.as_secs_f64();
    let late = stats
        .start_lateness()
        .max
        .as_secs_f64()
        .max(stats.lateness().max.as_secs_f64());
    let t_l1 = setpoint_gain_l1();
    let bound =
        t_l1 * 2.0 * (h + tick + late) + max_psi_ddot * (2.0 / p.observer_bw + tick + late) + 1e-5;
    eprintln!(
        "HIL lift-off {lift}, landing {hil_end}; simulation {sim_lift}; psi_dot diff before 5 s \
         {worst_psi_dot} rad/s (bound {bound}: ||T||1 {t_l1}, max psi'' {max_psi_ddot}, late {late})"
    );
    assert!(
        worst_psi_dot < bound,
        "psi_dot differs by {worst_psi_dot} rad/s before 5 s (bound {bound})"
    );
    // Lift-off: the step to 200 rad/s reaches the driver up to
    // h + tick + j late; the HIL run sees its lift-off on the body model,
    // driven by the estimated rate (2/bw behind) and checked once per step
    // (h).
    let lift_bound = 2.0 * h + tick + late + 2.0 / p.observer_bw;
    assert!(
        (lift - sim_lift).abs() < lift_bound,
        "HIL lift-off {lift} vs simulation {sim_lift} (bound {lift_bound})"
    );
    // The run ended at the landing and the driver was sent to IDLE.
    assert_eq!(e.state, STATE_IDLE);
    assert_eq!(e.watchdog_trips, 0);
    eprintln!("HIL on memory bus: {stats}");
    // `wheelbot compare` on the same run sees the same: its lift-offs are
    // the ones found here, and its largest psi_dot difference (over the
    // whole run, the jump included) is at least the one before 5 s.
    let table = compare::read_hil_csv(&csv).unwrap();
    // Its psi_dot_target is the simulation's at every row (the reference
    // at the row's time), as compare checks.
    compare::check_set_points(&driver_sim(), &table.set_points).unwrap();
    let rows = table.rows;
    let c = compare::compare(driver_sim(), &rows).unwrap();
    eprintln!("wheelbot compare: {}", serde_json::to_string(&c).unwrap());
    assert_eq!(c.hil_liftoff_time, Some(lift));
    assert_eq!(c.sim_liftoff_time, Some(sim_lift));
    assert!(c.max_abs_psi_dot >= worst_psi_dot);
    assert!(c.rows > 5000);
}

#[test]
fn a_silent_driver_is_detected_and_commanded_idle_within_the_timeout() {
    let _one_at_a_time = serial();
    let (bus, emu) = emulator(Faults {
        silent_after: Some(0.3),
        ..Faults::default()
    });
    let opts = paper_options();
    let bound = opts.reply_timeout * (opts.max_missed + 1);
    let driver = Tinymovr::connect(Box::new(bus), opts, None).unwrap();
    let mut hil = HilPlant::with_options(driver, vertical_jump(), lenient()).unwrap();
    let err = loop {
        let t = Instant::now();
        match hil.advance(1e-3) {
            Ok(_) => continue,
            Err(e) => break (e, t.elapsed()),
        };
    };
    assert!(err.0.to_string().contains("no reply"), "{}", err.0);
    assert!(
        err.1 < bound + Duration::from_millis(5),
        "detected after {:?}",
        err.1
    );
    assert!(hil.driver().is_closed());
    assert!(hil.advance(1e-3).is_err(), "nothing runs after a fault");
    // Longer than the watchdog (100 ms).
    std::thread::sleep(Duration::from_millis(200));
    let e = emu.finish();
    // It stopped answering, so its own watchdog is what drops it.
    assert_eq!(e.state, STATE_IDLE);
}

#[test]
fn a_silent_host_is_dropped_to_idle_by_the_watchdog() {
    let _one_at_a_time = serial();
    let (bus, emu) = emulator(Faults::default());
    let mut driver = Tinymovr::connect(Box::new(bus), paper_options(), None).unwrap();
    driver.measure().unwrap();
    // The host goes quiet for twice the watchdog (100 ms) without closing.
    std::thread::sleep(Duration::from_millis(250));
    let err = driver.measure().unwrap_err();
    assert!(
        matches!(
            err.cause(),
            HilError::LeftClosedLoop {
                state: STATE_IDLE,
                ..
            }
        ),
        "{err}"
    );
    // Named as the watchdog: our frames paused longer than its timeout.
    assert!(
        err.to_string().contains("its watchdog: our frames paused"),
        "{err}"
    );
    std::mem::forget(driver); // keep the bus open: no IDLE from the host
    let e = emu.finish();
    assert_eq!((e.state, e.watchdog_trips, e.errors), (STATE_IDLE, 1, 0));
    assert_eq!(e.idle_events.last().unwrap().cause, IdleCause::Watchdog);
}

#[test]
fn an_unknown_protocol_hash_is_refused_before_anything_is_sent() {
    let _one_at_a_time = serial();
    let (bus, emu) = emulator(Faults {
        hash: Some(0x1234_5678),
        ..Faults::default()
    });
    let err = Tinymovr::connect(Box::new(bus), paper_options(), None)
        .err()
        .unwrap();
    assert_eq!(err.cause(), &HilError::UnknownFirmware(0x1234_5678));
    assert!(!err.to_string().contains("sent to IDLE"), "{err}");
    let received = emu.received.lock().unwrap().clone();
    let e = emu.finish();
    assert!(!e.watchdog_enabled && e.state == STATE_IDLE && e.vel_limit == 300_000.0);
    // Nothing but the hash read (wildcard hash field) reached it.
    assert!(!received.is_empty());
    assert!(
        received.iter().all(|f| f.rtr && f.id == 0x0020_0000),
        "{received:?}"
    );
}

#[test]
fn an_error_bit_stops_the_run() {
    let _one_at_a_time = serial();
    let (bus, emu) = emulator(Faults {
        error_at: Some((0.2, SYSTEM_ERROR_UNDERVOLTAGE)),
        ..Faults::default()
    });
    let driver = Tinymovr::connect(Box::new(bus), paper_options(), None).unwrap();
    let mut hil = HilPlant::with_options(driver, vertical_jump(), lenient()).unwrap();
    let err = loop {
        if let Err(e) = hil.advance(1e-3) {
            break e;
        }
        assert!(hil.time() < 1.0, "the error was not seen");
    };
    assert!(err.to_string().contains("errors UNDERVOLTAGE"), "{err}");
    assert!(err.to_string().contains("sent to IDLE"), "{err}");
    assert!(hil.driver().is_closed());
    let e = emu.finish();
    assert_eq!(e.state, STATE_IDLE);
    assert_ne!(e.state, STATE_CL_CONTROL);
}
