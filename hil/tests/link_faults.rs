//! The red team's faults of the link and the start (issue 10): a host
//! that no longer hears the driver, a driver that another host drives or
//! that is already turning, and a velocity reading the position does not
//! follow. Each prints its row of the fault table.

mod common;

use common::{emulator, emulator_with, fault_row, lenient, paper_options, serial, vertical_jump};
use std::io;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use wheelbot::sim::Plant;
use wheelbot_hil::driver::{rad_to_ticks, ConnectOptions, Tinymovr};
use wheelbot_hil::emulator::{Faults, IdleCause};
use wheelbot_hil::frame::Frame;
use wheelbot_hil::plant::HilPlant;
use wheelbot_hil::tinymovr::frame_id;
use wheelbot_hil::tinymovr::spec::{Ep, FIRMWARES, STATE_CL_CONTROL, STATE_IDLE};
use wheelbot_hil::transport::memory::MemoryBus;
use wheelbot_hil::transport::{Bus, BusEvent};

/// The host's end of the wire whose receive path breaks at `deaf_at`:
/// the driver still gets every frame (and its watchdog every kick), the
/// host gets nothing. Records when the host sent IDLE.
struct Deaf {
    inner: MemoryBus,
    deaf_at: Arc<Mutex<Option<Instant>>>,
    idle_id: u32,
    idle_sent: Arc<Mutex<Option<Instant>>>,
}

impl Bus for Deaf {
    fn send(&mut self, f: &Frame) -> io::Result<()> {
        if f.rtr && f.id == self.idle_id {
            self.idle_sent.lock().unwrap().get_or_insert(Instant::now());
        }
        self.inner.send(f)
    }
    fn recv(&mut self, timeout: Duration) -> io::Result<Option<BusEvent>> {
        let deaf = self
            .deaf_at
            .lock()
            .unwrap()
            .is_some_and(|t| Instant::now() >= t);
        if deaf {
            std::thread::sleep(timeout);
            while let Ok(Some(_)) = self.inner.recv(Duration::ZERO) {}
            return Ok(None);
        }
        self.inner.recv(timeout)
    }
}

#[test]
fn options_that_would_hold_a_blind_driver_in_closed_loop_are_refused() {
    // The red team's `--reply-timeout 1 --max-missed 100`: 100 s of
    // requests, each kicking a 0.1 s watchdog.
    let opts = ConnectOptions {
        reply_timeout: Duration::from_secs(1),
        max_missed: 100,
        ..paper_options()
    };
    let err = opts.validate().expect_err("refused");
    assert!(
        err.to_string().contains("exceeds the watchdog timeout"),
        "{err}"
    );
    // As many missed reads as fit in the watchdog are fine: four of 20 ms
    // in the 0.1 s one, which the firmware counts as 98.3 ms (red team:
    // five, 100 ms, were accepted against the requested 0.1 s).
    let opts = ConnectOptions {
        reply_timeout: Duration::from_millis(20),
        max_missed: 4,
        ..paper_options()
    };
    opts.validate().unwrap();
    let five = ConnectOptions {
        max_missed: 5,
        ..opts
    };
    let err = five.validate().expect_err("100 ms > 98.3 ms");
    assert!(
        err.to_string().contains("as the firmware counts it"),
        "{err}"
    );
}

#[test]
fn a_host_that_hears_nothing_stops_sending_within_the_watchdog() {
    let _one = serial();
    let fw = &FIRMWARES[0];
    let (deaf_at, idle_sent) = (Arc::new(Mutex::new(None)), Arc::new(Mutex::new(None)));
    let (bus, emu) = emulator(Faults::default());
    let bus = Deaf {
        inner: bus,
        deaf_at: deaf_at.clone(),
        idle_id: frame_id(1, fw.hash8(), fw.id(Ep::Idle)),
        idle_sent: idle_sent.clone(),
    };
    // Four missed reads of 24 ms fit the 100 ms watchdog (98.3 ms as the
    // firmware counts it); the steps in between (a set-point each) would
    // take the blind time beyond it.
    let opts = ConnectOptions {
        reply_timeout: Duration::from_millis(24),
        max_missed: 4,
        ..paper_options()
    };
    let driver = Tinymovr::connect(Box::new(bus), opts, None).unwrap();
    let mut hil = HilPlant::with_options(driver, vertical_jump(), lenient()).unwrap();
    for _ in 0..100 {
        hil.advance(1e-3).unwrap();
    }
    let t0 = Instant::now();
    *deaf_at.lock().unwrap() = Some(t0);
    let err = loop {
        if let Err(e) = hil.advance(1e-3) {
            break e.to_string();
        }
        assert!(t0.elapsed() < Duration::from_secs(2), "no end");
    };
    let blind = idle_sent.lock().unwrap().expect("IDLE sent") - t0;
    // Whichever comes first, the watchdog's time without a reply or the
    // reads missed in a row, ends the run in IDLE.
    assert!(
        (err.contains("no valid reply from the driver") || err.contains("missed in a row"))
            && err.contains("the driver was sent to IDLE"),
        "{err}"
    );
    // The last reply came before t0: IDLE within the watchdog (and a
    // little for the thread to wake) of it.
    assert!(
        blind <= Duration::from_millis(103),
        "the host kept the driver in closed loop blind for {blind:?}"
    );
    drop(hil);
    let e = emu.finish();
    assert_eq!(e.state, STATE_IDLE);
    assert_eq!(e.idle_events.last().unwrap().cause, IdleCause::Host);
    fault_row(
        "the host's receive path breaks (the driver still hears it)",
        &err,
        Some(blind.as_secs_f64()),
    );
}

/// One host end of the wire shared by several sessions, one at a time.
#[derive(Clone)]
struct Shared(Arc<Mutex<MemoryBus>>);

impl Bus for Shared {
    fn send(&mut self, f: &Frame) -> io::Result<()> {
        self.0.lock().unwrap().send(f)
    }
    fn recv(&mut self, timeout: Duration) -> io::Result<Option<BusEvent>> {
        self.0.lock().unwrap().recv(timeout)
    }
}

/// No frame of `frames` changes anything on the driver: no write (data
/// frame), no state or mode call.
fn only_reads(frames: &[Frame]) -> bool {
    let fw = &FIRMWARES[0];
    let calls = [Ep::Idle, Ep::VelocityMode, Ep::CurrentMode, Ep::Reset]
        .map(|ep| frame_id(1, fw.hash8(), fw.id(ep)));
    frames.iter().all(|f| f.rtr && !calls.contains(&f.id))
}

#[test]
fn connect_reads_before_it_writes_and_leaves_a_busy_or_turning_driver_alone() {
    let _one = serial();
    let (bus, emu) = emulator_with(&FIRMWARES[0], Faults::default(), |b| Box::new(b));
    let wire = Shared(Arc::new(Mutex::new(bus)));
    // Host A drives the pendulum.
    let mut a = Tinymovr::connect(Box::new(wire.clone()), paper_options(), None).unwrap();
    a.command(-20.0, 0.0).unwrap();
    std::thread::sleep(Duration::from_millis(60));
    a.measure().unwrap();
    // Host B, started while A runs, must not touch A's settings.
    let before = emu.received.lock().unwrap().len();
    let err = Tinymovr::connect(Box::new(wire.clone()), paper_options(), None)
        .err()
        .expect("refused: another host drives it");
    let b_sent = emu.received.lock().unwrap()[before..].to_vec();
    let msg = err.to_string();
    assert!(
        msg.contains("already in closed loop")
            && msg.contains("nothing but reads")
            && !msg.contains("sent to IDLE"),
        "{msg}"
    );
    assert!(
        only_reads(&b_sent),
        "host B sent more than reads: {b_sent:?}"
    );
    // A is still in control.
    a.measure().unwrap();
    fault_row(
        "a second host connects while one drives the driver",
        &msg,
        None,
    );
    // A ends: IDLE, and the pendulum coasts on.
    drop(a);
    // (A's IDLE reaches the emulator's record first.)
    std::thread::sleep(Duration::from_millis(10));
    let before = emu.received.lock().unwrap().len();
    let err = Tinymovr::connect(Box::new(wire.clone()), paper_options(), None)
        .err()
        .expect("refused: the pendulum turns");
    let c_sent = emu.received.lock().unwrap()[before..].to_vec();
    let msg = err.to_string();
    assert!(
        msg.contains("must be at rest")
            && msg.contains("nothing but reads")
            && !msg.contains("sent to IDLE"),
        "{msg}"
    );
    assert!(
        only_reads(&c_sent),
        "host C sent more than reads: {c_sent:?}"
    );
    let e = emu.finish();
    assert_eq!(e.state, STATE_IDLE);
    assert_ne!(e.state, STATE_CL_CONTROL);
    // Only A's IDLE ended closed loop.
    assert_eq!(e.idle_events.len(), 1);
    fault_row("the pendulum turns when a run starts", &msg, None);
}

#[test]
fn a_velocity_that_the_position_does_not_follow_is_a_fault() {
    // At 1 kHz and at 100 Hz (the red team's step; a longer step gives
    // the check a longer time to allow).
    velocity_the_position_does_not_follow(1e-3);
    velocity_the_position_does_not_follow(1e-2);
}

fn velocity_the_position_does_not_follow(h: f64) {
    let _one = serial();
    // The red team's reading: 767 rad/s, under twice the 400 rad/s limit,
    // from rest in one step, the position standing still.
    let (bus, emu) = emulator(Faults {
        bad_velocity: Some((0.2, rad_to_ticks(767.0) as f32)),
        ..Faults::default()
    });
    let driver = Tinymovr::connect(Box::new(bus), paper_options(), None).unwrap();
    let mut hil = HilPlant::with_options(driver, vertical_jump(), lenient()).unwrap();
    let mut err = None;
    while hil.time() < 1.0 {
        if let Err(e) = hil.advance(h) {
            err = Some(e.to_string());
            break;
        }
    }
    let err = err.expect("the impossible reading ends the run");
    assert!(
        err.contains("sensors.user_frame.velocity_estimate") && err.contains("inconsistent"),
        "{err}"
    );
    assert!(err.contains("the driver was sent to IDLE"), "{err}");
    assert_eq!(hil.outputs().jumps, 0, "no false lift-off");
    drop(hil);
    let e = emu.finish();
    assert_eq!(e.state, STATE_IDLE);
    assert_eq!(e.idle_events.last().unwrap().cause, IdleCause::Host);
    let to_idle = e.fault_at.and_then(|t| {
        e.idle_events
            .iter()
            .find(|i| i.time >= t)
            .map(|i| i.time - t)
    });
    fault_row(
        &format!("velocity 767 rad/s from rest in one step of {h} s, the position still"),
        &err,
        to_idle,
    );
}
