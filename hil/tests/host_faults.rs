//! The host that cannot lie: each way a driver or a bus can misbehave,
//! injected in the emulator on an in-memory wire, ends with the driver in
//! IDLE (or untouched, for a firmware we do not know) and a message that
//! names the cause. Each test prints its row of the fault table
//! (`FAULT-TABLE | fault | what the host said | time to IDLE`).

mod common;

use common::{
    emulator, emulator_with, fault_row, lenient, paper_options, serial, vertical_jump,
    CountingRequests, Numbering,
};
use std::collections::VecDeque;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;
use wheelbot::sim::Plant;
use wheelbot_hil::driver::{rad_to_ticks, HilError, IdleOutcome, Tinymovr};
use wheelbot_hil::emulator::{Emulator, Faults, IdleCause};
use wheelbot_hil::frame::Frame;
use wheelbot_hil::plant::{HilOptions, HilPlant};
use wheelbot_hil::tinymovr::frame_id;
use wheelbot_hil::tinymovr::spec::{Ep, FIRMWARES, SENSOR_ERROR_READING_UNSTABLE, STATE_IDLE};
use wheelbot_hil::transport::{Bus, BusEvent};

/// Time from the injected fault to the end of closed loop, on the
/// emulator's clock.
fn to_idle(e: &Emulator) -> Option<f64> {
    let t = e.fault_at?;
    e.idle_events
        .iter()
        .find(|i| i.time >= t)
        .map(|i| i.time - t)
}

/// Runs the vertical jump at 1 kHz until an error (or `limit` s).
fn run_until_error(hil: &mut HilPlant, limit: f64) -> Option<String> {
    while hil.time() < limit {
        if let Err(e) = hil.advance(1e-3) {
            return Some(e.to_string());
        }
    }
    None
}

#[test]
fn a_late_reply_and_its_duplicate_never_make_the_measurements_old() {
    let _one = serial();
    let fw = &FIRMWARES[0];
    let pos_id = frame_id(1, fw.hash8(), fw.id(Ep::PosEstimate));
    let (count, sent) = (Arc::new(AtomicU64::new(0)), Arc::new(AtomicU64::new(0)));
    let c = count.clone();
    // One stall of 30 ms, longer than the 20 ms reply timeout: the host
    // asks again, and both answers come.
    let (bus, emu) = emulator_with(
        fw,
        Faults {
            late_once: Some((0.1, 0.03)),
            ..Faults::default()
        },
        move |b| Box::new(Numbering::new(b, pos_id, c)),
    );
    let bus = CountingRequests {
        inner: bus,
        id: pos_id,
        sent: sent.clone(),
    };
    let mut driver = Tinymovr::connect(Box::new(bus), paper_options(), None).unwrap();
    let (mut behind, mut rounds) = (Vec::new(), 0);
    let t0 = std::time::Instant::now();
    while t0.elapsed() < Duration::from_millis(400) {
        let m = driver.measure().unwrap();
        // The position reads the number of the request it answers; the
        // host's own count says how many it has sent.
        let answered = rad_to_ticks(m.psi).round() as u64;
        let asked = sent.load(Ordering::SeqCst);
        if answered != asked {
            behind.push((rounds, asked - answered));
        }
        rounds += 1;
        std::thread::sleep(Duration::from_millis(1));
    }
    let stale = driver.stats().stale_replies;
    drop(driver);
    let e = emu.finish();
    assert!(e.fault_at.is_some(), "the late reply was injected");
    assert_eq!(count.load(Ordering::SeqCst), sent.load(Ordering::SeqCst));
    // Only the round of the stall itself may take the first answer (to the
    // first request) while the re-request is out; no round after it.
    assert!(
        behind.len() <= 1 && behind.iter().all(|&(_, d)| d == 1),
        "measurements answered older requests in {} of {rounds} rounds: {behind:?}",
        behind.len()
    );
    assert!(stale >= 1, "the duplicate was dropped as stale");
    fault_row(
        "answers late once (30 ms stall, 20 ms timeout)",
        &format!("re-requested; {stale} stale duplicates dropped; run goes on"),
        None,
    );
}

fn bad_velocity(value: f32, expect: &str) {
    let _one = serial();
    let (bus, emu) = emulator(Faults {
        bad_velocity: Some((0.2, value)),
        ..Faults::default()
    });
    let driver = Tinymovr::connect(Box::new(bus), paper_options(), None).unwrap();
    let mut hil = HilPlant::with_options(driver, vertical_jump(), lenient()).unwrap();
    let err = run_until_error(&mut hil, 1.0).expect("the bad estimate ends the run");
    assert!(
        err.contains("sensors.user_frame.velocity_estimate") && err.contains(expect),
        "{err}"
    );
    assert!(err.contains("the driver was sent to IDLE"), "{err}");
    assert!(
        hil.outputs().psi_dot.is_finite(),
        "no bad value is reported as measured"
    );
    drop(hil);
    let e = emu.finish();
    assert_eq!(e.state, STATE_IDLE);
    assert_eq!(e.idle_events.last().unwrap().cause, IdleCause::Host);
    fault_row(&format!("velocity estimate {value}"), &err, to_idle(&e));
}

#[test]
fn a_nan_estimate_is_a_fault() {
    bad_velocity(f32::NAN, "not a finite number");
}

#[test]
fn an_infinite_estimate_is_a_fault() {
    bad_velocity(f32::INFINITY, "not a finite number");
}

#[test]
fn an_absurd_estimate_is_a_fault() {
    // 1e9 ticks/s: 770 000 rad/s, far beyond twice the velocity limit.
    bad_velocity(1e9, "more than twice the velocity limit");
}

#[test]
fn a_short_reply_is_a_fault() {
    let _one = serial();
    let (bus, emu) = emulator(Faults {
        short_reply_at: Some(0.2),
        ..Faults::default()
    });
    let driver = Tinymovr::connect(Box::new(bus), paper_options(), None).unwrap();
    let mut hil = HilPlant::with_options(driver, vertical_jump(), lenient()).unwrap();
    let err = run_until_error(&mut hil, 1.0).expect("the short reply ends the run");
    assert!(
        err.contains("malformed reply") && err.contains("takes 4 bytes, got 3"),
        "{err}"
    );
    assert!(err.contains("the driver was sent to IDLE"), "{err}");
    drop(hil);
    let e = emu.finish();
    assert_eq!(e.state, STATE_IDLE, "{err}; {}", e.report());
    fault_row("a reply one byte short", &err, to_idle(&e));
}

/// The device's end of the wire: after its `after`-th reply on `id`, the
/// same reply again, one byte short (a driver, or a second node on our
/// id, that sends a frame no request of the round is waiting for).
struct ShortEcho<B: Bus> {
    inner: B,
    id: u32,
    after: u64,
    seen: u64,
}

impl<B: Bus> Bus for ShortEcho<B> {
    fn send(&mut self, f: &Frame) -> std::io::Result<()> {
        self.inner.send(f)?;
        if f.id == self.id && !f.rtr {
            self.seen += 1;
            if self.seen == self.after {
                let short = &f.payload()[..f.payload().len() - 1];
                self.inner.send(&Frame::data(f.id, short))?;
            }
        }
        Ok(())
    }
    fn recv(&mut self, timeout: Duration) -> std::io::Result<Option<BusEvent>> {
        self.inner.recv(timeout)
    }
}

#[test]
fn a_short_frame_that_answers_no_request_is_a_fault_too() {
    // Found in UML on a starved host: the one short reply came after the
    // host had asked again (a second answer, or one to a request taken
    // as lost), was skipped unread, and the run completed as if the
    // driver were sound. A malformed frame on an id we read is a fault
    // whatever request it answers.
    let _one = serial();
    let fw = &FIRMWARES[0];
    let vel_id = frame_id(1, fw.hash8(), fw.id(Ep::VelEstimate));
    let (bus, emu) = emulator_with(fw, Faults::default(), move |b| {
        Box::new(ShortEcho {
            inner: b,
            id: vel_id,
            after: 50,
            seen: 0,
        })
    });
    let driver = Tinymovr::connect(Box::new(bus), paper_options(), None).unwrap();
    let mut hil = HilPlant::with_options(driver, vertical_jump(), lenient()).unwrap();
    let err = run_until_error(&mut hil, 1.0).expect("the short frame ends the run");
    assert!(
        err.contains("malformed reply")
            && err.contains("sensors.user_frame.velocity_estimate")
            && err.contains("takes 4 bytes, got 3"),
        "{err}"
    );
    assert!(err.contains("the driver was sent to IDLE"), "{err}");
    drop(hil);
    let e = emu.finish();
    assert_eq!(e.state, STATE_IDLE, "{err}; {}", e.report());
}

/// The device's end of the wire: its `nth` reply on `id` is lost.
struct LoseOne<B: Bus> {
    inner: B,
    id: u32,
    nth: u64,
    seen: u64,
}

impl<B: Bus> Bus for LoseOne<B> {
    fn send(&mut self, f: &Frame) -> std::io::Result<()> {
        if f.id == self.id && !f.rtr {
            self.seen += 1;
            if self.seen == self.nth {
                return Ok(());
            }
        }
        self.inner.send(f)
    }
    fn recv(&mut self, timeout: Duration) -> std::io::Result<Option<BusEvent>> {
        self.inner.recv(timeout)
    }
}

#[test]
fn one_lost_reply_costs_one_re_request_not_every_round() {
    // The red team's (stop 16): with replies paired in order, one lost
    // reply left a request that was never answered, every later reply
    // paired with the request before its own, was dropped as stale, and
    // every round waited a whole reply timeout to ask again, until the
    // loop fell behind (and the message blamed the timing).
    let _one = serial();
    let fw = &FIRMWARES[0];
    let vel_id = frame_id(1, fw.hash8(), fw.id(Ep::VelEstimate));
    let sent = Arc::new(AtomicU64::new(0));
    let (bus, emu) = emulator_with(fw, Faults::default(), move |b| {
        Box::new(LoseOne {
            inner: b,
            id: vel_id,
            nth: 100,
            seen: 0,
        })
    });
    let bus = CountingRequests {
        inner: bus,
        id: vel_id,
        sent: sent.clone(),
    };
    let driver = Tinymovr::connect(Box::new(bus), paper_options(), None).unwrap();
    let mut hil = HilPlant::with_options(driver, vertical_jump(), lenient()).unwrap();
    let before = sent.load(Ordering::SeqCst);
    let mut steps = 0u64;
    while hil.time() < 0.6 {
        if let Err(e) = hil.advance(1e-3) {
            panic!("after {steps} steps: {e}");
        }
        steps += 1;
    }
    let asked = sent.load(Ordering::SeqCst) - before;
    let dropped = hil.driver().stats().stale_replies;
    drop(hil);
    let e = emu.finish();
    assert_eq!(e.state, STATE_IDLE);
    // One read per step, and one more for the lost reply.
    assert!(
        asked <= steps + 2,
        "{asked} velocity reads in {steps} steps ({dropped} replies dropped)"
    );
    assert!(dropped <= 1, "{dropped} replies dropped");
}

/// The device's end of the wire: `delay` after its `nth` reply on `id`,
/// a frame on `id` with `payload` that answers no request (another node,
/// or a duplicate that the bus delivers late).
struct ExtraLater<B: Bus> {
    inner: B,
    id: u32,
    nth: u64,
    seen: u64,
    delay: Duration,
    payload: Vec<u8>,
    due: Option<std::time::Instant>,
}

impl<B: Bus> Bus for ExtraLater<B> {
    fn send(&mut self, f: &Frame) -> std::io::Result<()> {
        if f.id == self.id && !f.rtr {
            self.seen += 1;
            if self.seen == self.nth {
                self.due = Some(std::time::Instant::now() + self.delay);
            }
        }
        self.inner.send(f)
    }
    fn recv(&mut self, timeout: Duration) -> std::io::Result<Option<BusEvent>> {
        if self.due.is_some_and(|t| std::time::Instant::now() >= t) {
            self.due = None;
            self.inner.send(&Frame::data(self.id, &self.payload))?;
        }
        self.inner.recv(timeout)
    }
}

#[test]
fn a_frame_that_came_between_rounds_is_not_the_next_answer() {
    // The red team's (stop 16): a NaN velocity frame arriving 5 ms after a
    // round's reply, with no request waiting, stayed in the socket and
    // was taken as the answer to the next round's request (read only
    // after it went out): "the driver's velocity_estimate reads NaN", for
    // a value the driver never sent. Rounds now first drain what came.
    let _one = serial();
    let fw = &FIRMWARES[0];
    let vel_id = frame_id(1, fw.hash8(), fw.id(Ep::VelEstimate));
    let (bus, emu) = emulator_with(fw, Faults::default(), move |b| {
        Box::new(ExtraLater {
            inner: b,
            id: vel_id,
            nth: 20,
            seen: 0,
            delay: Duration::from_millis(5),
            payload: f32::NAN.to_le_bytes().to_vec(),
            due: None,
        })
    });
    let driver = Tinymovr::connect(Box::new(bus), paper_options(), None).unwrap();
    let mut hil = HilPlant::with_options(driver, vertical_jump(), lenient()).unwrap();
    // 50 Hz: 20 ms between rounds, the frame lands in the gap.
    while hil.time() < 1.0 {
        if let Err(e) = hil.advance(0.02) {
            panic!("at t = {:.3}: {e}", hil.time());
        }
        assert!(hil.outputs().psi_dot.is_finite());
    }
    let dropped = hil.driver().stats().stale_replies;
    drop(hil);
    let e = emu.finish();
    assert_eq!(e.state, STATE_IDLE);
    assert_eq!(dropped, 1, "the extra frame was dropped");
}

/// The device's end of the wire: its `nth` reply on `id` carries
/// `payload` instead.
struct Rewrite<B: Bus> {
    inner: B,
    id: u32,
    nth: u64,
    seen: u64,
    payload: Vec<u8>,
}

impl<B: Bus> Bus for Rewrite<B> {
    fn send(&mut self, f: &Frame) -> std::io::Result<()> {
        if f.id == self.id && !f.rtr {
            self.seen += 1;
            if self.seen == self.nth {
                return self.inner.send(&Frame::data(f.id, &self.payload));
            }
        }
        self.inner.send(f)
    }
    fn recv(&mut self, timeout: Duration) -> std::io::Result<Option<BusEvent>> {
        self.inner.recv(timeout)
    }
}

#[test]
fn a_state_the_firmware_does_not_have_is_a_malformed_reply() {
    // The red team's (stop 16): state 7 read as "the driver left closed
    // loop (state 7) ... another host, a reset or a power loss".
    let _one = serial();
    let fw = &FIRMWARES[0];
    let state_id = frame_id(1, fw.hash8(), fw.id(Ep::State));
    let (bus, emu) = emulator_with(fw, Faults::default(), move |b| {
        Box::new(Rewrite {
            inner: b,
            id: state_id,
            nth: 60,
            seen: 0,
            payload: vec![7],
        })
    });
    let driver = Tinymovr::connect(Box::new(bus), paper_options(), None).unwrap();
    let mut hil = HilPlant::with_options(driver, vertical_jump(), lenient()).unwrap();
    let err = run_until_error(&mut hil, 1.0).expect("state 7 ends the run");
    assert!(
        err.contains("malformed reply to `controller.state`")
            && err.contains("state 7 is none of IDLE 0, CALIBRATE 1, CL_CONTROL 2")
            && err.contains("the driver was sent to IDLE"),
        "{err}"
    );
    drop(hil);
    assert_eq!(emu.finish().state, STATE_IDLE);
}

#[test]
fn every_setting_that_the_driver_ignores_is_refused_at_connect() {
    let _one = serial();
    for (ep, name) in [
        (Ep::VelLimit, "controller.velocity.limit"),
        (Ep::IqLimit, "controller.current.Iq_limit"),
        (Ep::WatchdogTimeout, "watchdog.timeout"),
        (Ep::WatchdogEnabled, "watchdog.enabled"),
    ] {
        let (bus, emu) = emulator(Faults {
            ignore_write: Some(ep),
            ..Faults::default()
        });
        let err = Tinymovr::connect(Box::new(bus), paper_options(), None)
            .err()
            .expect("refused");
        assert!(
            matches!(err.cause(), HilError::SettingRefused { endpoint, .. } if *endpoint == name),
            "{name}: {err}"
        );
        assert_eq!(err.idle(), Some(&IdleOutcome::Sent), "{err}");
        let e = emu.finish();
        // Closed loop was never entered.
        assert_eq!(e.state, STATE_IDLE);
        assert!(e.idle_events.is_empty());
        fault_row(&format!("ignores `{name}`"), &err.to_string(), Some(0.0));
    }
}

#[test]
fn a_sensor_error_is_reported_by_name_not_as_a_lost_link() {
    let _one = serial();
    let (bus, emu) = emulator(Faults {
        sensor_error_at: Some((0.2, SENSOR_ERROR_READING_UNSTABLE)),
        ..Faults::default()
    });
    let driver = Tinymovr::connect(Box::new(bus), paper_options(), None).unwrap();
    let mut hil = HilPlant::with_options(driver, vertical_jump(), lenient()).unwrap();
    let err = run_until_error(&mut hil, 1.0).expect("the sensor error ends the run");
    assert!(
        err.contains("sensors.setup.onboard.errors READING_UNSTABLE"),
        "{err}"
    );
    assert!(
        !err.contains("watchdog") && !err.contains("lost link"),
        "{err}"
    );
    drop(hil);
    let e = emu.finish();
    // The driver itself left closed loop on its error.
    assert_eq!(e.idle_events.last().unwrap().cause, IdleCause::Error);
    fault_row("sensor error (onboard READING_UNSTABLE)", &err, to_idle(&e));
}

#[test]
fn a_driver_that_does_not_answer_the_hash_read_gets_nothing_else() {
    let _one = serial();
    let (bus, emu) = emulator(Faults {
        silent_after: Some(0.0),
        ..Faults::default()
    });
    let err = Tinymovr::connect(Box::new(bus), paper_options(), None)
        .err()
        .expect("no reply");
    assert!(
        matches!(
            err.cause(),
            HilError::NoReply {
                endpoint: "protocol_hash",
                ..
            }
        ),
        "{err}"
    );
    assert_eq!(err.idle(), Some(&IdleOutcome::NotSent));
    assert!(!err.to_string().contains("sent to IDLE"), "{err}");
    let received = emu.received.lock().unwrap().clone();
    emu.finish();
    // Only hash reads (asked again after each timeout), not even IDLE.
    assert!(!received.is_empty());
    assert!(
        received.iter().all(|f| f.rtr && f.id == 0x0020_0000),
        "{received:?}"
    );
    fault_row("no reply to the hash read", &err.to_string(), None);
}

/// The device's end of the wire: every reply on `id` goes out twice (a
/// second device on the same node id answers too).
struct Twice<B: Bus> {
    inner: B,
    id: u32,
    /// Replies on `id` before the second device appears.
    from: u64,
    seen: u64,
}

impl<B: Bus> Bus for Twice<B> {
    fn send(&mut self, f: &Frame) -> std::io::Result<()> {
        if f.id == self.id && !f.rtr {
            self.seen += 1;
            if self.seen > self.from {
                self.inner.send(f)?;
            }
        }
        self.inner.send(f)
    }
    fn recv(&mut self, timeout: Duration) -> std::io::Result<Option<BusEvent>> {
        self.inner.recv(timeout)
    }
}

#[test]
fn two_devices_on_one_node_id_are_refused_before_anything_is_sent() {
    // The red team's (stop 16): two emulators on node 1; the run failed
    // later with "left closed loop ... another host, a reset or a power
    // loss", and one driver was back in closed loop after the host's IDLE
    // (each one's state replies read as writes to the other).
    let _one = serial();
    let fw = &FIRMWARES[0];
    let (bus, emu) = emulator_with(fw, Faults::default(), |b| {
        Box::new(Twice {
            inner: b,
            id: 0x0020_0000,
            from: 0,
            seen: 0,
        })
    });
    let err = Tinymovr::connect(Box::new(bus), paper_options(), None)
        .err()
        .expect("refused");
    assert!(
        matches!(err.cause(), HilError::TwoDevices { node: 1 }),
        "{err}"
    );
    assert!(
        err.to_string().contains("two devices answer on node 1"),
        "{err}"
    );
    assert_eq!(err.idle(), Some(&IdleOutcome::NotSent));
    let received = emu.received.lock().unwrap().clone();
    emu.finish();
    assert!(
        received.iter().all(|f| f.rtr && f.id == 0x0020_0000),
        "nothing but the hash read: {received:?}"
    );
    fault_row("two devices on one node id", &err.to_string(), None);
}

#[test]
fn a_second_device_that_appears_mid_run_ends_the_run() {
    // The red team's (stop 16, re-test): a second emulator started during
    // the run; every read was answered twice, the copies were dropped,
    // and the run "completed" (rc 0, 1118 replies dropped) with both
    // drivers in closed loop after the host's IDLE.
    let _one = serial();
    let fw = &FIRMWARES[0];
    let vel_id = frame_id(1, fw.hash8(), fw.id(Ep::VelEstimate));
    let (bus, emu) = emulator_with(fw, Faults::default(), move |b| {
        Box::new(Twice {
            inner: b,
            id: vel_id,
            from: 100,
            seen: 0,
        })
    });
    let driver = Tinymovr::connect(Box::new(bus), paper_options(), None).unwrap();
    let mut hil = HilPlant::with_options(driver, vertical_jump(), lenient()).unwrap();
    let err = run_until_error(&mut hil, 1.0).expect("a second device ends the run");
    assert!(
        err.contains("two devices answer on node 1") && err.contains("sent to IDLE"),
        "{err}"
    );
    drop(hil);
    emu.finish();
}

#[test]
fn a_late_hash_reply_after_a_re_request_is_not_a_second_device() {
    // The check must not refuse one slow driver: its late answer and the
    // answer to the re-request are two replies to two requests.
    let _one = serial();
    let fw = &FIRMWARES[0];
    let sent = Arc::new(AtomicU64::new(0));
    let (bus, emu) = emulator_with(fw, Faults::default(), |b| {
        Box::new(LateFirst {
            inner: b,
            id: 0x0020_0000,
            delay: Duration::from_millis(30),
            held: VecDeque::new(),
            done: false,
        })
    });
    let bus = CountingRequests {
        inner: bus,
        id: 0x0020_0000,
        sent: sent.clone(),
    };
    let r = Tinymovr::connect(Box::new(bus), paper_options(), None);
    assert!(sent.load(Ordering::SeqCst) >= 2, "the host asked again");
    drop(r.expect("one driver, late once"));
    emu.finish();
}

/// The device's end of the wire: its first reply on `id` goes out
/// `delay` late, and the later ones on `id` after it (in order).
struct LateFirst<B: Bus> {
    inner: B,
    id: u32,
    delay: Duration,
    held: VecDeque<(std::time::Instant, Frame)>,
    done: bool,
}

impl<B: Bus> Bus for LateFirst<B> {
    fn send(&mut self, f: &Frame) -> std::io::Result<()> {
        if f.id == self.id && !f.rtr && (!self.done || !self.held.is_empty()) {
            let now = std::time::Instant::now();
            let due = if self.done { now } else { now + self.delay };
            self.done = true;
            let due = self.held.back().map_or(due, |&(t, _)| due.max(t));
            self.held.push_back((due, *f));
            return Ok(());
        }
        self.inner.send(f)
    }
    fn recv(&mut self, timeout: Duration) -> std::io::Result<Option<BusEvent>> {
        while self
            .held
            .front()
            .is_some_and(|&(t, _)| std::time::Instant::now() >= t)
        {
            let (_, f) = self.held.pop_front().expect("front");
            self.inner.send(&f)?;
        }
        self.inner.recv(timeout)
    }
}

#[test]
fn an_idle_that_could_not_be_sent_is_not_claimed() {
    let _one = serial();
    let (bus, emu) = emulator(Faults::default());
    let mut driver = Tinymovr::connect(Box::new(bus), paper_options(), None).unwrap();
    driver.measure().unwrap();
    // The wire is cut: the device's end is gone.
    emu.finish();
    let err = driver.command(-1.0, 0.0).unwrap_err();
    assert!(
        matches!(err.idle(), Some(IdleOutcome::SendFailed(_))),
        "{err}"
    );
    let msg = err.to_string();
    assert!(
        !msg.contains("sent to IDLE") && msg.contains("sending IDLE failed"),
        "{msg}"
    );
    assert!(driver.is_closed());
}

#[test]
fn set_points_are_clamped_to_the_limits_read_back() {
    let _one = serial();
    // Velocity mode.
    let (bus, emu) = emulator(Faults::default());
    let mut driver = Tinymovr::connect(Box::new(bus), paper_options(), None).unwrap();
    let limit = driver.limits().velocity;
    driver.command(1e6, 0.0).unwrap();
    driver.measure().unwrap();
    drop(driver);
    let e = emu.finish();
    assert_eq!(e.vel_setpoint, limit);
    assert_eq!(limit, rad_to_ticks(paper_options().velocity_limit) as f32);
    // Current mode.
    let (bus, emu) = emulator(Faults::default());
    let opts = wheelbot_hil::driver::ConnectOptions {
        current_mode: true,
        ..paper_options()
    };
    let mut driver = Tinymovr::connect(Box::new(bus), opts.clone(), None).unwrap();
    driver.command(0.0, -1e3).unwrap();
    driver.measure().unwrap();
    assert_eq!(driver.stats().clamped, 1);
    drop(driver);
    let e = emu.finish();
    assert_eq!(e.iq_setpoint, -(opts.current_limit as f32));
}

#[test]
fn a_non_finite_set_point_is_refused_and_nothing_is_sent() {
    let _one = serial();
    let (bus, emu) = emulator(Faults::default());
    let mut driver = Tinymovr::connect(Box::new(bus), paper_options(), None).unwrap();
    driver.command(-2.0, 0.0).unwrap();
    let before = driver.stats().frames;
    let err = driver.command(f64::NAN, 0.0).unwrap_err();
    assert!(matches!(err, HilError::BadSetpoint(_)), "{err}");
    assert_eq!(driver.stats().frames, before, "nothing sent");
    assert!(!driver.is_closed(), "bad input changes nothing");
    driver.measure().unwrap();
    drop(driver);
    let e = emu.finish();
    assert_eq!(e.vel_setpoint, rad_to_ticks(-2.0) as f32);
}

#[test]
fn a_loop_that_falls_behind_stops_with_idle_and_says_so() {
    let _one = serial();
    let (bus, emu) = emulator(Faults::default());
    let driver = Tinymovr::connect(Box::new(bus), paper_options(), None).unwrap();
    let opts = HilOptions {
        max_lateness: Some(Duration::from_millis(20)),
        ..HilOptions::default()
    };
    let mut hil = HilPlant::with_options(driver, vertical_jump(), opts).unwrap();
    for _ in 0..50 {
        hil.advance(1e-3).unwrap();
    }
    // The caller stalls for 40 ms (the watchdog is 100 ms: it stays in
    // closed loop).
    std::thread::sleep(Duration::from_millis(40));
    let err = hil.advance(1e-3).unwrap_err().to_string();
    assert!(
        err.contains("fell behind") && err.contains("bound 20.0 ms"),
        "{err}"
    );
    assert!(err.contains("the driver was sent to IDLE"), "{err}");
    assert!(hil.driver().is_closed());
    // The loop figures include the step that ended the run.
    assert!(hil.stats.lateness().max > Duration::from_millis(20));
    drop(hil);
    let e = emu.finish();
    assert_eq!(e.idle_events.last().unwrap().cause, IdleCause::Host);
    assert_eq!(e.watchdog_trips, 0);
    fault_row("the loop falls 40 ms behind (bound 20 ms)", &err, None);
}

#[test]
fn the_reference_switches_on_the_step_at_5_0_and_5_2_seconds() {
    let _one = serial();
    // At 200 Hz, 5 ms summed a thousand times falls short of 5 s: a summed
    // clock would hold the ramp one step longer.
    let (bus, emu) = emulator(Faults::default());
    let opts = wheelbot_hil::driver::ConnectOptions {
        watchdog: Duration::from_millis(500),
        ..paper_options()
    };
    let driver = Tinymovr::connect(Box::new(bus), opts, None).unwrap();
    // What is checked is the set-point of each step, not its timing: the
    // bound is just under this run's longer watchdog, so a stall of the
    // shared machine does not end it.
    let patient = HilOptions {
        max_lateness: Some(Duration::from_millis(450)),
        ..lenient()
    };
    let mut hil = HilPlant::with_options(driver, vertical_jump(), patient).unwrap();
    let h = 5e-3;
    let mut held = Vec::new();
    for i in 0..1045u32 {
        // The set-point step i sends and holds: the reference at its start
        // i h, which is what the outputs there report as psi_dot_target.
        held.push((i, hil.outputs().psi_dot_target));
        if let Err(e) = hil.advance(h) {
            panic!("step {i}: {e}");
        }
    }
    drop(hil);
    emu.finish();
    let at = |i: usize| held[i].1;
    assert_eq!(at(999), -2.0 * 999.0 * h, "the ramp until 5 s");
    assert_eq!(at(1000), -40.0, "the step beginning at 5.0 s holds -40");
    assert_eq!(at(1039), -40.0);
    assert_eq!(at(1040), 200.0, "the step beginning at 5.2 s holds 200");
}

#[test]
fn a_run_does_not_start_on_a_robot_that_is_not_at_rest() {
    let _one = serial();
    let (bus, emu) = emulator(Faults::default());
    let mut driver = Tinymovr::connect(Box::new(bus), paper_options(), None).unwrap();
    // Someone left the pendulum turning (a previous run, a push).
    driver.command(-20.0, 0.0).unwrap();
    std::thread::sleep(Duration::from_millis(60));
    let err = HilPlant::with_options(driver, vertical_jump(), lenient())
        .err()
        .expect("refused");
    let msg = err.to_string();
    assert!(
        msg.contains("must be at rest") && msg.contains("the driver was sent to IDLE"),
        "{msg}"
    );
    let e = emu.finish();
    assert_eq!(e.state, STATE_IDLE);
}
