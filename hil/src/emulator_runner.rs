//! Runs an [`Emulator`] on a bus in real time: frames are answered as they
//! come, the driver and the wheel advance every `tick` of the wall clock.

use crate::candump::CanLog;
use crate::emulator::Emulator;
use crate::frame::Frame;
use crate::transport::{Bus, BusEvent};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Sends `f`; a host that has gone (the other end of an in-memory wire
/// dropped) does not stop the driver, which still handles what it got.
fn send(bus: &mut dyn Bus, f: &Frame) -> std::io::Result<()> {
    match bus.send(f) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        r => r,
    }
}

fn unix_now() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

/// Stamps the idle events that came since the last call with the wall clock.
fn stamp(emu: &mut Emulator) {
    while emu.idle_wall_times.len() < emu.idle_events.len() {
        emu.idle_wall_times.push(unix_now());
    }
}

pub fn run(
    emu: &mut Emulator,
    bus: &mut dyn Bus,
    tick: Duration,
    stop: &Arc<AtomicBool>,
    mut log: Option<CanLog>,
) -> std::io::Result<()> {
    let mut next = Instant::now() + tick;
    while !stop.load(Ordering::Relaxed) {
        let left = next.saturating_duration_since(Instant::now());
        if left.is_zero() {
            next += tick;
            if let Some(hb) = emu.tick(tick.as_secs_f64()) {
                send(bus, &hb)?;
            }
            stamp(emu);
            while let Some(reply) = emu.due_reply() {
                if let Some(l) = &mut log {
                    l.log(&reply)?;
                }
                send(bus, &reply)?;
            }
            continue;
        }
        match bus.recv(left)? {
            Some(BusEvent::Frame(f)) => {
                if let Some(l) = &mut log {
                    l.log(&f)?;
                }
                let reply = emu.handle(&f);
                stamp(emu);
                if let Some(reply) = reply {
                    if let Some(l) = &mut log {
                        l.log(&reply)?;
                    }
                    send(bus, &reply)?;
                }
            }
            Some(BusEvent::Error { description, .. }) => eprintln!("tinymovr-emu: {description}"),
            None => {}
        }
    }
    // Frames that arrived before the stop (an IDLE command, typically),
    // all of them: the host may be gone, so its replies may not go out.
    while let Some(BusEvent::Frame(f)) = bus.recv(Duration::from_millis(2))? {
        let reply = emu.handle(&f);
        stamp(emu);
        if let Some(reply) = reply {
            let _ = bus.send(&reply);
        }
    }
    Ok(())
}

/// An emulated driver on a thread of this process, on an in-memory wire:
/// `hil-run --interface emulated[:silent-after=S]` runs against it (tests
/// of the host binary on a machine without CAN). Dropping it stops the
/// emulator.
pub struct Background {
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

/// The faults of `--interface emulated[:OPTIONS]`: `spec` is what follows
/// `emulated` (empty, or `:silent-after=S`, the driver stops answering S
/// seconds after the start). Checked before anything runs: a bad option
/// is a bad argument, not a run that failed.
pub fn parse_spec(spec: &str) -> Result<crate::emulator::Faults, String> {
    let mut faults = crate::emulator::Faults::default();
    let Some(rest) = spec.strip_prefix(':') else {
        return if spec.is_empty() {
            Ok(faults)
        } else {
            Err("unknown interface (`emulated` or `emulated:silent-after=S`)".into())
        };
    };
    for item in rest.split(',') {
        match item.split_once('=') {
            Some(("silent-after", v)) => {
                if faults.silent_after.is_some() {
                    return Err("silent-after is given twice".into());
                }
                // A time on the emulator's clock: NaN would never come
                // (nor compare), infinity is "never" said in a way no
                // one means, a negative one is before the start.
                let t = v
                    .parse::<f64>()
                    .ok()
                    .filter(|t| t.is_finite() && *t >= 0.0)
                    .ok_or_else(|| format!("`{v}` must be a time in seconds, finite and >= 0"))?;
                faults.silent_after = Some(t);
            }
            _ => {
                let name = item.split_once('=').map_or(item, |(n, _)| n);
                return Err(format!(
                    "unknown option `{name}` (the one option is silent-after=S)"
                ));
            }
        }
    }
    Ok(faults)
}

impl Background {
    /// A driver on node `node` with `faults` (from [`parse_spec`]).
    pub fn start(
        node: u8,
        faults: crate::emulator::Faults,
    ) -> (crate::transport::memory::MemoryBus, Background) {
        let (host, mut dev) = crate::transport::memory::pair();
        let stop = Arc::new(AtomicBool::new(false));
        let s = stop.clone();
        let thread = std::thread::spawn(move || {
            let p = wheelbot::physics::Params::default();
            let mut emu = Emulator::new(&crate::tinymovr::spec::FIRMWARES[0], node, p, faults);
            let _ = run(&mut emu, &mut dev, Duration::from_micros(250), &s, None);
        });
        (
            host,
            Background {
                stop,
                thread: Some(thread),
            },
        )
    }
}

impl Drop for Background {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
