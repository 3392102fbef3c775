//! Host driver and HIL plant against the emulator over an in-memory bus
//! (no kernel CAN needed): the protocol, the paper's vertical jump at
//! 1 kHz, and every fault path ending with the driver in IDLE.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use wheelbot::control::{Profile, Reference};
use wheelbot::physics::Params;
use wheelbot::sim::{Config, Plant, Stepper};
use wheelbot_hil::driver::{ConnectOptions, HilError, Tinymovr};
use wheelbot_hil::emulator::{Emulator, Faults};
use wheelbot_hil::plant::HilPlant;
use wheelbot_hil::tinymovr::spec::{
    FIRMWARES, STATE_CL_CONTROL, STATE_IDLE, SYSTEM_ERROR_UNDERVOLTAGE,
};
use wheelbot_hil::transport::memory::{pair, MemoryBus};

/// The tests here run one at a time: they keep wall-clock pace.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

struct Running {
    stop: Arc<AtomicBool>,
    thread: JoinHandle<Emulator>,
}

impl Running {
    fn finish(self) -> Emulator {
        self.stop.store(true, Ordering::Relaxed);
        self.thread.join().unwrap()
    }
}

fn emulator(faults: Faults) -> (MemoryBus, Running) {
    let (host, mut dev) = pair();
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    let thread = std::thread::spawn(move || {
        let mut emu = Emulator::new(&FIRMWARES[0], 1, Params::default(), faults);
        let _ = wheelbot_hil::emulator_runner::run(
            &mut emu,
            &mut dev,
            Duration::from_micros(250),
            &s,
            None,
        );
        emu
    });
    (host, Running { stop, thread })
}

fn paper_options() -> ConnectOptions {
    let p = Params::default();
    ConnectOptions {
        // The paper's torque limit, as the driver's current limit.
        current_limit: p.tau_max / p.k_t,
        ..ConnectOptions::default()
    }
}

fn vertical_jump() -> Config {
    Config {
        reference: Reference::Profile(Profile::VerticalJump),
        ..Config::default()
    }
}

#[test]
fn hil_vertical_jump_at_1_khz_follows_the_simulation() {
    let _one_at_a_time = serial();
    let (bus, emu) = emulator(Faults::default());
    let driver = Tinymovr::connect(Box::new(bus), paper_options(), None).unwrap();
    let mut hil = HilPlant::new(driver, vertical_jump()).unwrap();
    let mut sim = Stepper::new(vertical_jump()).unwrap();
    let h = 1e-3;
    let mut hil_lift = None;
    let mut worst_psi_dot = 0.0f64;
    while !hil.terminated() && hil.time() < 6.0 {
        if let Err(e) = hil.advance(h) {
            let t = hil.time();
            let emu = emu.finish();
            panic!(
                "at t = {t}: {e}; emulator t = {}, trips {}, state {}",
                emu.time, emu.watchdog_trips, emu.state
            );
        }
        if !sim.terminated() {
            sim.advance(h).unwrap();
        }
        let (a, b) = (hil.outputs(), sim.outputs());
        if hil_lift.is_none() && a.jumps > 0 {
            hil_lift = Some(a.time);
        }
        if a.time < 5.0 {
            worst_psi_dot = worst_psi_dot.max((a.psi_dot - b.psi_dot).abs());
        }
    }
    let stats = hil.stats.clone();
    let hil_end = hil.time();
    drop(hil);
    let e = emu.finish();
    while !sim.terminated() {
        sim.advance(h).unwrap();
    }
    let sim_lift = sim
        .events()
        .iter()
        .find(|e| e.kind == wheelbot::sim::EventKind::Liftoff)
        .unwrap()
        .outputs
        .time;
    let lift = hil_lift.expect("the HIL run lifts off");
    eprintln!("HIL lift-off {lift}, landing {hil_end}; simulation {sim_lift}; psi_dot diff before 5 s {worst_psi_dot}");
    // The driver's velocity loop is the paper's controller (same gain, the
    // torque limit as current limit) updated at 4 kHz on set-points held
    // for 1 ms: the relative rate follows the simulation closely while the
    // ramp is slow, and the robot lifts off within a few steps of it.
    // Before 5 s the reference is the ramp -2t: a step that starts late by
    // `j` lets the emulated driver run on the older set-point, off by up to
    // 2 j rad/s; add the P loop's lag (2 rad/s² times its 6.5 ms).
    let bound = 0.02 + 2.0 * 2.0 * stats.max_jitter.as_secs_f64();
    assert!(
        worst_psi_dot < bound,
        "psi_dot differs by {worst_psi_dot} rad/s before 5 s (bound {bound})"
    );
    assert!(
        (lift - sim_lift).abs() < 0.01,
        "HIL lift-off {lift} vs simulation {sim_lift}"
    );
    // The run ended at the landing and the driver was sent to IDLE.
    assert_eq!(e.state, STATE_IDLE);
    assert_eq!(e.watchdog_trips, 0);
    eprintln!(
        "HIL on memory bus: {} steps, {} missed deadlines, max jitter {:?}, mean {:?}",
        stats.steps,
        stats.missed_deadlines,
        stats.max_jitter,
        stats.sum_jitter / stats.steps.max(1) as u32
    );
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
    let mut hil = HilPlant::new(driver, vertical_jump()).unwrap();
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
        matches!(err, HilError::LeftClosedLoop { state: STATE_IDLE }),
        "{err}"
    );
    std::mem::forget(driver); // keep the bus open: no IDLE from the host
    let e = emu.finish();
    assert_eq!((e.state, e.watchdog_trips, e.errors), (STATE_IDLE, 1, 0));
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
    assert_eq!(err, HilError::UnknownFirmware(0x1234_5678));
    let e = emu.finish();
    assert!(!e.watchdog_enabled && e.state == STATE_IDLE && e.vel_limit == 300_000.0);
}

#[test]
fn an_error_bit_stops_the_run() {
    let _one_at_a_time = serial();
    let (bus, emu) = emulator(Faults {
        error_at: Some((0.2, SYSTEM_ERROR_UNDERVOLTAGE)),
        ..Faults::default()
    });
    let driver = Tinymovr::connect(Box::new(bus), paper_options(), None).unwrap();
    let mut hil = HilPlant::new(driver, vertical_jump()).unwrap();
    let err = loop {
        if let Err(e) = hil.advance(1e-3) {
            break e;
        }
        assert!(hil.time() < 1.0, "the error was not seen");
    };
    assert!(err.to_string().contains("system 0x01"), "{err}");
    assert!(hil.driver().is_closed());
    let e = emu.finish();
    assert_eq!(e.state, STATE_IDLE);
    assert_ne!(e.state, STATE_CL_CONTROL);
}
