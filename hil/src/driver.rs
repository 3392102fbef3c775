//! The host side of a Tinymovr: connect with the checks and limits its
//! makers recommend, command it, read it, and put it in IDLE on any fault.
//!
//! Safety, as the firmware intends it to be used:
//! - at connect: refuse a protocol hash we do not know (before sending
//!   anything but the hash read); refuse latched errors and an uncalibrated
//!   motor; set the velocity and current limits and read them back (the
//!   firmware ignores out-of-range values silently); zero the set-points;
//!   enable the watchdog (it is off at every power-up); enter the control
//!   mode and read back that closed loop was entered;
//! - on any error bit, a read without reply `max_missed` times in a row, a
//!   bus error or bus-off, a failed write, a drop out of closed loop (the
//!   watchdog, or the driver's own error handling), on `close` and on drop:
//!   command IDLE and report; never re-enter closed loop by itself.

use crate::candump::CanLog;
use crate::frame::Frame;
use crate::tinymovr::spec::*;
use crate::tinymovr::{frame_id, split_id, Value};
use crate::transport::{Bus, BusEvent};
use std::fmt;
use std::time::{Duration, Instant};

#[derive(Debug, Clone, PartialEq)]
pub enum HilError {
    UnknownFirmware(u32),
    NoReply {
        endpoint: &'static str,
        missed: u32,
    },
    DriverErrors {
        system: u8,
        controller: u8,
        motor: u8,
    },
    NotCalibrated,
    LimitRefused {
        endpoint: &'static str,
        wanted: f32,
        got: f32,
    },
    LeftClosedLoop {
        state: u8,
    },
    Bus(String),
    Closed,
}

impl fmt::Display for HilError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            HilError::UnknownFirmware(h) => write!(
                f,
                "the driver reports protocol hash {h} (0x{h:08x}), which no supported firmware has (supported: {})",
                FIRMWARES.iter().map(|f| format!("{} 0x{:08x}", f.name, f.hash)).collect::<Vec<_>>().join(", ")
            ),
            HilError::NoReply { endpoint, missed } => {
                write!(f, "no reply to `{endpoint}` ({missed} missed in a row); the driver was sent to IDLE")
            }
            HilError::DriverErrors { system, controller, motor } => write!(
                f,
                "the driver reports errors (system 0x{system:02x}, controller 0x{controller:02x}, motor 0x{motor:02x}); it is in IDLE and needs a reset"
            ),
            HilError::NotCalibrated => write!(f, "the driver is not calibrated: calibrate it first"),
            HilError::LimitRefused { endpoint, wanted, got } => {
                write!(f, "the driver did not take `{endpoint}` = {wanted} (reads {got})")
            }
            HilError::LeftClosedLoop { state } => write!(
                f,
                "the driver left closed loop (state {state}, no error bits: its watchdog, or a lost link); it stays in IDLE"
            ),
            HilError::Bus(e) => write!(f, "CAN bus: {e}; the driver was sent to IDLE"),
            HilError::Closed => write!(f, "the connection to the driver is closed (after a fault)"),
        }
    }
}

impl std::error::Error for HilError {}

/// Settings of a connection.
#[derive(Debug, Clone, PartialEq)]
pub struct ConnectOptions {
    pub node: u8,
    /// How long to wait for a reply.
    pub reply_timeout: Duration,
    /// Missed replies in a row that end the run.
    pub max_missed: u32,
    /// The driver's watchdog timeout.
    pub watchdog: Duration,
    /// Velocity limit (rad/s of the pendulum relative to the hoop).
    pub velocity_limit: f64,
    /// Current limit (A).
    pub current_limit: f64,
    /// Closed loop in current (torque) mode instead of velocity mode.
    pub current_mode: bool,
}

impl Default for ConnectOptions {
    fn default() -> Self {
        ConnectOptions {
            node: 1,
            reply_timeout: Duration::from_millis(20),
            max_missed: 3,
            watchdog: Duration::from_millis(100),
            velocity_limit: 400.0,
            current_limit: 15.0,
            current_mode: false,
        }
    }
}

/// One measurement: what the driver estimates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimates {
    /// Relative pendulum angle (rad) and rate (rad/s) from the encoder.
    pub psi: f64,
    pub psi_dot: f64,
    /// Quadrature current (A).
    pub iq: f64,
}

pub fn rad_to_ticks(x: f64) -> f64 {
    x * TICKS_PER_TURN / std::f64::consts::TAU
}

pub fn ticks_to_rad(x: f64) -> f64 {
    x * std::f64::consts::TAU / TICKS_PER_TURN
}

pub struct Tinymovr {
    bus: Box<dyn Bus>,
    opts: ConnectOptions,
    fw: &'static Firmware,
    missed: u32,
    closed: bool,
    log: Option<CanLog>,
    /// Frames sent and received (for the loop statistics).
    pub frames: u64,
}

impl Tinymovr {
    /// Connects to the driver on `bus` and brings it into closed loop.
    /// On failure the driver is left in IDLE (if it answers at all).
    pub fn connect(
        bus: Box<dyn Bus>,
        opts: ConnectOptions,
        log: Option<CanLog>,
    ) -> Result<Tinymovr, HilError> {
        let mut t = Tinymovr {
            bus,
            opts,
            fw: &FIRMWARES[0],
            missed: 0,
            closed: false,
            log,
            frames: 0,
        };
        // The hash first, with the wildcard hash field; nothing else is
        // sent to a driver whose protocol we do not know.
        let hash = match t.request(frame_id(t.opts.node, 0, 0), Ty::U32, "protocol_hash")? {
            Value::U32(h) => h,
            _ => unreachable!("decoded as U32"),
        };
        match firmware(hash) {
            Some(fw) => t.fw = fw,
            None => {
                // Not even IDLE: we do not know what its ids mean.
                t.closed = true;
                return Err(HilError::UnknownFirmware(hash));
            }
        }
        let r = t.bring_up();
        if r.is_err() {
            t.idle();
        }
        r.map(|_| t)
    }

    fn bring_up(&mut self) -> Result<(), HilError> {
        self.check_errors()?;
        if !self.read_bool(Ep::Calibrated)? || !self.read_bool(Ep::MotorCalibrated)? {
            return Err(HilError::NotCalibrated);
        }
        let vel_limit = rad_to_ticks(self.opts.velocity_limit) as f32;
        let iq_limit = self.opts.current_limit as f32;
        self.write_checked(Ep::VelLimit, vel_limit)?;
        self.write_checked(Ep::IqLimit, iq_limit)?;
        self.write(Ep::VelSetpoint, Value::F32(0.0))?;
        self.write(Ep::IqSetpoint, Value::F32(0.0))?;
        self.write(
            Ep::WatchdogTimeout,
            Value::F32(self.opts.watchdog.as_secs_f32()),
        )?;
        self.write(Ep::WatchdogEnabled, Value::Bool(true))?;
        if !self.read_bool(Ep::WatchdogEnabled)? {
            return Err(HilError::LimitRefused {
                endpoint: def(Ep::WatchdogEnabled).name,
                wanted: 1.0,
                got: 0.0,
            });
        }
        self.call(if self.opts.current_mode {
            Ep::CurrentMode
        } else {
            Ep::VelocityMode
        })?;
        let state = self.read_u8(Ep::State)?;
        if state != STATE_CL_CONTROL {
            self.check_errors()?;
            return Err(HilError::LeftClosedLoop { state });
        }
        Ok(())
    }

    pub fn firmware(&self) -> &'static Firmware {
        self.fw
    }

    fn id(&self, ep: Ep) -> u32 {
        frame_id(self.opts.node, self.fw.hash8(), self.fw.id(ep))
    }

    fn send(&mut self, f: &Frame) -> Result<(), HilError> {
        if let Some(l) = &mut self.log {
            let _ = l.log(f);
        }
        self.frames += 1;
        self.bus
            .send(f)
            .map_err(|e| HilError::Bus(format!("write failed: {e}")))
    }

    /// One read of `id` (see [`Tinymovr::read_ids`]).
    fn request(&mut self, id: u32, ty: Ty, name: &'static str) -> Result<Value, HilError> {
        let [v] = self.read_ids([id], [ty], [name])?;
        Ok(v)
    }

    fn read(&mut self, ep: Ep) -> Result<Value, HilError> {
        let d = def(ep);
        self.request(self.id(ep), d.ty, d.name)
    }

    fn read_bool(&mut self, ep: Ep) -> Result<bool, HilError> {
        Ok(self.read(ep)?.as_f64() != 0.0)
    }

    fn read_u8(&mut self, ep: Ep) -> Result<u8, HilError> {
        Ok(self.read(ep)?.as_f64() as u8)
    }

    fn read_f32(&mut self, ep: Ep) -> Result<f32, HilError> {
        Ok(self.read(ep)?.as_f64() as f32)
    }

    fn write(&mut self, ep: Ep, v: Value) -> Result<(), HilError> {
        if self.closed {
            return Err(HilError::Closed);
        }
        self.send(&Frame::data(self.id(ep), &v.encode()))
    }

    fn write_checked(&mut self, ep: Ep, x: f32) -> Result<(), HilError> {
        self.write(ep, Value::F32(x))?;
        let got = self.read_f32(ep)?;
        if (got - x).abs() > 1e-6 * x.abs().max(1.0) {
            return Err(HilError::LimitRefused {
                endpoint: def(ep).name,
                wanted: x,
                got,
            });
        }
        Ok(())
    }

    fn call(&mut self, ep: Ep) -> Result<(), HilError> {
        if self.closed {
            return Err(HilError::Closed);
        }
        self.send(&Frame::remote(self.id(ep), 0))
    }

    fn check_errors(&mut self) -> Result<(), HilError> {
        let system = self.read_u8(Ep::Errors)?;
        let controller = self.read_u8(Ep::ControllerErrors)?;
        let motor = self.read_u8(Ep::MotorErrors)?;
        if system | controller | motor != 0 {
            return Err(HilError::DriverErrors {
                system,
                controller,
                motor,
            });
        }
        Ok(())
    }

    /// Commands IDLE (best effort: also when the bus has failed) and closes
    /// the connection: nothing more is sent but further IDLE commands.
    pub fn idle(&mut self) {
        let id = frame_id(self.opts.node, self.fw.hash8(), self.fw.id(Ep::Idle));
        let f = Frame::remote(id, 0);
        if let Some(l) = &mut self.log {
            let _ = l.log(&f);
        }
        let _ = self.bus.send(&f);
        self.closed = true;
        if let Some(l) = &mut self.log {
            let _ = l.flush();
        }
    }

    /// Any fault ends the run with the driver in IDLE.
    fn guard<T>(&mut self, r: Result<T, HilError>) -> Result<T, HilError> {
        if r.is_err() && !self.closed {
            self.idle();
        }
        r
    }

    /// The set-point of the control mode: `psi_dot_ref` (rad/s) in
    /// velocity mode, the current `iq` (A) in current mode.
    pub fn command(&mut self, psi_dot_ref: f64, iq: f64) -> Result<(), HilError> {
        let r = if self.opts.current_mode {
            self.write(Ep::IqSetpoint, Value::F32(iq as f32))
        } else {
            self.write(
                Ep::VelSetpoint,
                Value::F32(rad_to_ticks(psi_dot_ref) as f32),
            )
        };
        self.guard(r)
    }

    /// Reads several ids in one round trip: all requests go out back to
    /// back, the replies (each on its request's id) are collected in any
    /// order, anything else on the bus is skipped (and logged). A reply still
    /// missing after the timeout is asked again, up to `max_missed` times in
    /// a row.
    fn read_ids<const N: usize>(
        &mut self,
        ids: [u32; N],
        tys: [Ty; N],
        names: [&'static str; N],
    ) -> Result<[Value; N], HilError> {
        if self.closed {
            return Err(HilError::Closed);
        }
        let mut got: [Option<Value>; N] = [None; N];
        loop {
            for k in 0..N {
                if got[k].is_none() {
                    self.send(&Frame::remote(ids[k], 0))?;
                }
            }
            let deadline = Instant::now() + self.opts.reply_timeout;
            while got.iter().any(Option::is_none) {
                let left = deadline.saturating_duration_since(Instant::now());
                if left.is_zero() {
                    break;
                }
                let event = self
                    .bus
                    .recv(left)
                    .map_err(|e| HilError::Bus(format!("read failed: {e}")))?;
                match event {
                    Some(BusEvent::Frame(f)) => {
                        if let Some(l) = &mut self.log {
                            let _ = l.log(&f);
                        }
                        let Some(k) =
                            (0..N).find(|&k| got[k].is_none() && !f.rtr && f.id == ids[k])
                        else {
                            continue;
                        };
                        self.frames += 1;
                        self.missed = 0;
                        got[k] = Some(
                            Value::decode(tys[k], f.payload())
                                .map_err(|e| HilError::Bus(format!("malformed reply: {e}")))?,
                        );
                    }
                    Some(BusEvent::Error {
                        bus_off,
                        description,
                    }) => {
                        return Err(HilError::Bus(if bus_off {
                            format!("bus-off ({description})")
                        } else {
                            description
                        }))
                    }
                    None => {}
                }
            }
            match (0..N).find(|&k| got[k].is_none()) {
                None => return Ok(got.map(|v| v.expect("all replies are in"))),
                Some(k) => {
                    self.missed += 1;
                    if self.missed >= self.opts.max_missed {
                        return Err(HilError::NoReply {
                            endpoint: names[k],
                            missed: self.missed,
                        });
                    }
                }
            }
        }
    }

    fn read_many<const N: usize>(&mut self, eps: [Ep; N]) -> Result<[Value; N], HilError> {
        let ids = eps.map(|e| self.id(e));
        self.read_ids(ids, eps.map(|e| def(e).ty), eps.map(|e| def(e).name))
    }

    /// Reads the estimates, and that the driver is still in closed loop
    /// without errors (one round trip).
    pub fn measure(&mut self) -> Result<Estimates, HilError> {
        let r = (|| {
            let [pos, vel, iq, state] =
                self.read_many([Ep::PosEstimate, Ep::VelEstimate, Ep::IqEstimate, Ep::State])?;
            let (pos, vel, iq, state) = (
                pos.as_f64(),
                vel.as_f64(),
                iq.as_f64(),
                state.as_f64() as u8,
            );
            if state != STATE_CL_CONTROL {
                self.check_errors()?;
                return Err(HilError::LeftClosedLoop { state });
            }
            Ok(Estimates {
                psi: ticks_to_rad(pos),
                psi_dot: ticks_to_rad(vel),
                iq,
            })
        })();
        self.guard(r)
    }

    /// Ends the session: IDLE.
    pub fn close(&mut self) {
        if !self.closed {
            self.idle();
        }
    }

    pub fn is_closed(&self) -> bool {
        self.closed
    }
}

impl Drop for Tinymovr {
    fn drop(&mut self) {
        self.close();
    }
}

/// The node, hash byte and endpoint of a frame (for logs and tests).
pub fn describe(f: &Frame) -> String {
    let (node, hash, ep) = split_id(f.id);
    format!(
        "node {node} hash 0x{hash:02x} ep {ep}{}",
        if f.rtr { " RTR" } else { "" }
    )
}
