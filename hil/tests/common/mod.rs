//! What the in-memory HIL tests share: an emulated driver on its own
//! thread at wall-clock pace, taps on its end of the wire, and the paper's
//! settings.
#![allow(dead_code)] // each test binary uses a part

use std::collections::VecDeque;
use std::io;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;
use wheelbot::control::{Profile, Reference};
use wheelbot::physics::Params;
use wheelbot::sim::{Config, ContactModel};
use wheelbot_hil::driver::ConnectOptions;
use wheelbot_hil::emulator::{Emulator, Faults};
use wheelbot_hil::frame::Frame;
use wheelbot_hil::tinymovr::spec::{Firmware, FIRMWARES};
use wheelbot_hil::transport::memory::{pair, MemoryBus};
use wheelbot_hil::transport::{Bus, BusEvent};

/// The tests of a binary run one at a time: they keep wall-clock pace.
static SERIAL: Mutex<()> = Mutex::new(());

pub fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

pub struct Running {
    stop: Arc<AtomicBool>,
    thread: JoinHandle<Emulator>,
    /// Every frame the emulator received, in order.
    pub received: Arc<Mutex<Vec<Frame>>>,
}

impl Running {
    pub fn finish(self) -> Emulator {
        self.stop.store(true, Ordering::Relaxed);
        self.thread.join().unwrap()
    }
}

/// The device's end of the wire, recording what it receives.
struct Tap<B: Bus> {
    inner: B,
    received: Arc<Mutex<Vec<Frame>>>,
}

impl<B: Bus> Bus for Tap<B> {
    fn send(&mut self, f: &Frame) -> io::Result<()> {
        self.inner.send(f)
    }
    fn recv(&mut self, timeout: Duration) -> io::Result<Option<BusEvent>> {
        let e = self.inner.recv(timeout)?;
        if let Some(BusEvent::Frame(f)) = &e {
            self.received.lock().unwrap().push(*f);
        }
        Ok(e)
    }
}

/// The device's end of the wire, where every reply on `id` carries, in
/// place of its value, the number of the request it answers (1, 2, ...):
/// what the host then reads tells which request its reply answered.
pub struct Numbering<B: Bus> {
    pub inner: B,
    pub id: u32,
    /// Requests on `id` received so far.
    pub count: Arc<AtomicU64>,
    waiting: VecDeque<u64>,
}

impl<B: Bus> Numbering<B> {
    pub fn new(inner: B, id: u32, count: Arc<AtomicU64>) -> Self {
        Numbering {
            inner,
            id,
            count,
            waiting: VecDeque::new(),
        }
    }
}

impl<B: Bus> Bus for Numbering<B> {
    fn send(&mut self, f: &Frame) -> io::Result<()> {
        if f.id == self.id && !f.rtr && f.len == 4 {
            // The device answers the requests on one id in order.
            let n = self.waiting.pop_front().expect("a reply answers a request");
            return self
                .inner
                .send(&Frame::data(f.id, &(n as f32).to_le_bytes()));
        }
        self.inner.send(f)
    }
    fn recv(&mut self, timeout: Duration) -> io::Result<Option<BusEvent>> {
        let e = self.inner.recv(timeout)?;
        if let Some(BusEvent::Frame(f)) = &e {
            if f.id == self.id && f.rtr {
                let n = self.count.fetch_add(1, Ordering::SeqCst) + 1;
                self.waiting.push_back(n);
            }
        }
        Ok(e)
    }
}

pub const TICK: Duration = Duration::from_micros(250);

/// An emulated driver (firmware `fw`) on a thread, on the device end of
/// an in-memory wire, its end wrapped by `wrap`.
pub fn emulator_with(
    fw: &'static Firmware,
    faults: Faults,
    wrap: impl FnOnce(MemoryBus) -> Box<dyn Bus> + Send + 'static,
) -> (MemoryBus, Running) {
    let (host, dev) = pair();
    let stop = Arc::new(AtomicBool::new(false));
    let received = Arc::new(Mutex::new(Vec::new()));
    let (s, r) = (stop.clone(), received.clone());
    let thread = std::thread::spawn(move || {
        let mut emu = Emulator::new(fw, 1, Params::default(), faults);
        let mut dev = Tap {
            inner: wrap(dev),
            received: r,
        };
        let _ = wheelbot_hil::emulator_runner::run(&mut emu, &mut dev, TICK, &s, None);
        emu
    });
    (
        host,
        Running {
            stop,
            thread,
            received,
        },
    )
}

pub fn emulator(faults: Faults) -> (MemoryBus, Running) {
    emulator_with(&FIRMWARES[0], faults, |b| Box::new(b))
}

pub fn paper_options() -> ConnectOptions {
    let p = Params::default();
    ConnectOptions {
        // The paper's torque limit, as the driver's current limit.
        current_limit: p.tau_max / p.k_t,
        ..ConnectOptions::default()
    }
}

/// The paper's vertical jump in the paper's model (the run ends at the
/// first landing).
pub fn vertical_jump() -> Config {
    Config {
        reference: Reference::Profile(Profile::VerticalJump),
        contact: ContactModel::Paper,
        ..Config::default()
    }
}

/// One row of the fault table: printed, collected from the test output.
pub fn fault_row(fault: &str, host: &str, to_idle: Option<f64>) {
    eprintln!(
        "FAULT-TABLE | {fault} | {host} | {}",
        to_idle.map_or("n/a".to_string(), |t| format!("{:.1} ms", t * 1e3))
    );
}

/// Loop settings for tests about something else than lateness: this
/// shared machine stalls now and then for tens of ms, so the bound is just
/// under the driver's watchdog (100 ms), which would end the run anyway.
pub fn lenient() -> wheelbot_hil::plant::HilOptions {
    wheelbot_hil::plant::HilOptions {
        max_lateness: Some(Duration::from_millis(90)),
        ..Default::default()
    }
}

/// A wall-clock run that ended because the loop fell behind its schedule
/// (the driver was sent to IDLE, as it should be).
#[derive(Debug)]
pub struct Stalled(pub String);

/// `Err(Stalled)` when `e` is the loop falling behind the wall clock; any
/// other error is a failure of what the test checks and panics at once.
pub fn stalled_or_panic(e: wheelbot::sim::PlantError, context: &str) -> Stalled {
    let m = e.to_string();
    if m.contains("fell behind the wall clock") {
        Stalled(m)
    } else {
        panic!("{context}: {m}")
    }
}

/// Runs a wall-clock test up to three times while it ends with `Stalled`.
/// This shared machine (and CI's) now and then stalls a thread for over
/// 100 ms; the loop then does what it must (IDLE, an error naming the
/// lateness), which says nothing about the physics a long run checks. A
/// loop that is slow for a reason of ours stalls every attempt and fails.
pub fn paced<R>(what: &str, mut attempt: impl FnMut() -> Result<R, Stalled>) -> R {
    const ATTEMPTS: u32 = 3;
    for n in 1..=ATTEMPTS {
        match attempt() {
            Ok(r) => return r,
            Err(Stalled(m)) if n < ATTEMPTS => {
                eprintln!("{what}: attempt {n} stalled ({m}); running it again")
            }
            Err(Stalled(m)) => panic!("{what}: all {ATTEMPTS} attempts stalled; last: {m}"),
        }
    }
    unreachable!()
}

/// The host's end of the wire, counting the requests it sends on `id`.
pub struct CountingRequests<B: Bus> {
    pub inner: B,
    pub id: u32,
    pub sent: Arc<AtomicU64>,
}

impl<B: Bus> Bus for CountingRequests<B> {
    fn send(&mut self, f: &Frame) -> io::Result<()> {
        if f.id == self.id && f.rtr {
            self.sent.fetch_add(1, Ordering::SeqCst);
        }
        self.inner.send(f)
    }
    fn recv(&mut self, timeout: Duration) -> io::Result<Option<BusEvent>> {
        self.inner.recv(timeout)
    }
}
