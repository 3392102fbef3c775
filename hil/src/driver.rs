//! The host side of a Tinymovr: connect with the checks and limits its
//! makers recommend, command it, read it, and put it in IDLE on any fault.
//!
//! Safety, as the firmware intends it to be used:
//! - at connect: read the protocol hash (with the wildcard hash field) and
//!   send nothing else, not even IDLE, to a firmware we do not know or that
//!   does not answer; refuse latched errors (sensor errors included) and an
//!   uncalibrated motor; write the velocity and current limits, zero the
//!   set-points, set the watchdog timeout and enable the watchdog (it is
//!   off at every power-up), and read every one of them back (the firmware
//!   ignores out-of-range values silently); enter the control mode and read
//!   back the mode and that closed loop was entered;
//! - set-points are clamped to the limits read back; a non-finite one is
//!   refused without sending anything;
//! - replies are paired with their requests ([`crate::rounds`]), so a late
//!   duplicate is never taken for a new measurement; a reply of the wrong
//!   size or an estimate that cannot be true is a fault;
//! - on any error bit, a read without reply `max_missed` times in a row, a
//!   bus error or bus-off, a failed write, a drop out of closed loop (the
//!   watchdog, or the driver's own error handling), on `close` and on drop:
//!   command IDLE and report, by name, what the driver says; never re-enter
//!   closed loop by itself.

use crate::candump::CanLog;
pub use crate::error::{DriverFlags, HilError, IdleOutcome};
use crate::frame::Frame;
use crate::rounds::{Reply, Rounds};
use crate::tinymovr::spec::*;
use crate::tinymovr::{frame_id, split_id, Value};
use crate::transport::{Bus, BusEvent};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// At rest, for the start of a run: a relative rate below this (rad/s,
/// 650 ticks/s, far above an encoder's jitter at standstill).
pub const AT_REST_PSI_DOT: f64 = 0.5;

/// The shortest reply timeout: a round of four reads and their replies
/// takes about 0.5 ms on the wire at 1 Mbit/s, and the firmware answers
/// from its CAN interrupt; below 1 ms a healthy driver would look silent.
pub const MIN_REPLY_TIMEOUT: Duration = Duration::from_millis(1);

/// The longest slice of a wait for replies: a stop request (SIGINT) is
/// seen within it, whatever the reply timeout.
const WAIT_SLICE: Duration = Duration::from_millis(5);

/// Frames read at most before a round's requests go out (`drain`).
const DRAIN_MAX: usize = 256;

/// Rounds in a row with more answers than requests that mean two
/// devices answer on the node id (one is a copy, or a duplicate the bus
/// delivered; three in a row is not chance).
const EXTRA_ROUNDS: u32 = 3;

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

/// The firmware's watchdog tick, its timeout range and its CAN node ids:
/// stated once in the library (`wheelbot::driver_limits`), where the
/// variable table declares them as `hil_watchdog`'s and `hil_node`'s min
/// and max; `hil-run --watchdog/--node` and [`ConnectOptions::validate`]
/// take them from there.
pub use wheelbot::driver_limits::{
    NODE_RANGE, WATCHDOG_RANGE, WATCHDOG_RANGE_WHY, WATCHDOG_TICK_HZ,
};

/// A watchdog timeout as the firmware counts it: its ticks, rounded down.
pub fn counted_watchdog(secs: f64) -> f64 {
    // A timeout written as a whole number of ticks in decimal (0.016384 s
    // is 2) must not lose one to the product's rounding.
    (secs * WATCHDOG_TICK_HZ * (1.0 + 1e-12)).floor() / WATCHDOG_TICK_HZ
}

/// `[lo, hi]` with the numbers as given (shortest round trip), so that a
/// message states a limit exactly as the code and the FMU hold it.
pub fn range_text<T: std::fmt::Display>(lo: T, hi: T) -> String {
    format!("[{lo}, {hi}]")
}

/// The R5.1's own trip current: the firmware latches
/// CURRENT_LIMIT_EXCEEDED beyond `max(1.5 Iq_limit, 5 A)`.
pub fn iq_trip(iq_limit: f64) -> f64 {
    (1.5 * iq_limit).max(5.0)
}

/// Beyond this many ticks an f32 position estimate no longer resolves one
/// tick (2^24: 2048 turns).
pub const POSITION_RANGE_TICKS: f64 = 16_777_216.0;

impl ConnectOptions {
    /// Refuses settings that cannot work, before anything is sent.
    pub fn validate(&self) -> Result<(), HilError> {
        let bad = |s: String| Err(HilError::BadOption(s));
        if !(NODE_RANGE.0..=NODE_RANGE.1).contains(&self.node) {
            return bad(format!(
                "node {} must be within {} (the firmware's CAN ids)",
                self.node,
                range_text(NODE_RANGE.0, NODE_RANGE.1)
            ));
        }
        if self.reply_timeout < MIN_REPLY_TIMEOUT || self.reply_timeout > Duration::from_secs(1) {
            return bad(format!(
                "reply timeout {:?} must be within [1 ms, 1 s] (a round of reads takes about 0.5 ms on the wire)",
                self.reply_timeout
            ));
        }
        if self.max_missed == 0 || self.max_missed > 100 {
            return bad(format!(
                "max_missed {} must be within 1..=100",
                self.max_missed
            ));
        }
        let wd = self.watchdog.as_secs_f64();
        if !(WATCHDOG_RANGE.0..=WATCHDOG_RANGE.1).contains(&wd) {
            return bad(format!(
                "watchdog timeout {wd} s must be within {} s ({WATCHDOG_RANGE_WHY})",
                range_text(WATCHDOG_RANGE.0, WATCHDOG_RANGE.1)
            ));
        }
        // Each request kicks the driver's watchdog: a host that kept asking
        // a driver whose replies no longer reach it would hold it in closed
        // loop blind. The reads a run may miss in a row must end within
        // the watchdog timeout (and `Tinymovr` stops sending at that
        // timeout in any case).
        let blind = self.reply_timeout.as_secs_f64() * f64::from(self.max_missed);
        // The watchdog as the firmware counts it (its ticks, rounded down).
        let counted = counted_watchdog(wd);
        if blind > counted * (1.0 + 1e-9) {
            return bad(format!(
                "reply timeout {:?} x max_missed {} = {blind} s exceeds the watchdog timeout {wd} s \
                 ({counted} s as the firmware counts it): the host's requests would keep the \
                 driver in closed loop that long without a reply",
                self.reply_timeout, self.max_missed
            ));
        }
        let vl = rad_to_ticks(self.velocity_limit);
        if !(vl.is_finite() && vl > 0.0 && vl < f64::from(f32::MAX)) {
            return bad(format!(
                "velocity limit {} rad/s must be positive and finite",
                self.velocity_limit
            ));
        }
        // The firmware takes an Iq limit in (0, 60) A.
        if !(self.current_limit > 0.0 && self.current_limit < 60.0) {
            return bad(format!(
                "current limit {} A must be within (0, 60) A",
                self.current_limit
            ));
        }
        Ok(())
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

/// The limits as the driver reads them back.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Limits {
    /// ticks/s
    pub velocity: f32,
    /// A
    pub current: f32,
    pub watchdog: Duration,
}

/// Counters of a session.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DriverStats {
    /// Frames sent and received.
    pub frames: u64,
    /// Replies dropped as answers to an earlier round's request.
    pub stale_replies: u64,
    /// Set-points clamped to the limits.
    pub clamped: u64,
}

pub struct Tinymovr {
    bus: Box<dyn Bus>,
    opts: ConnectOptions,
    /// Known once the hash has been read and recognised; until then
    /// nothing but the hash read is sent.
    fw: Option<&'static Firmware>,
    missed: u32,
    closed: bool,
    log: Option<CanLog>,
    rounds: Rounds,
    /// Reads sent so far (re-requests too).
    requests: u64,
    /// Rounds in a row that got more answers than requests.
    rounds_with_extra: u32,
    limits: Limits,
    /// Warnings read at connect.
    pub warnings_at_connect: DriverFlags,
    last_send: Option<Instant>,
    longest_gap: Duration,
    /// Frames sent and received (for the loop statistics).
    pub frames: u64,
    clamped: u64,
    /// When the oldest request still without a valid reply went out (none
    /// since the last reply: `None`): no frame goes out once this is a
    /// watchdog timeout old, since our frames would keep kicking the
    /// watchdog of a driver we no longer hear.
    unanswered_since: Option<Instant>,
    /// Anything but a read was sent (a setting, a mode, a set-point).
    wrote: bool,
    /// Set (to the signal number) to end the session: a wait for replies
    /// ends within [`WAIT_SLICE`].
    stop: Option<Arc<AtomicUsize>>,
    /// The first failed write to the CAN log.
    log_error: Option<String>,
}

/// The name of a stop signal.
pub fn signal_name(sig: usize) -> &'static str {
    match sig as i32 {
        libc::SIGINT => "SIGINT",
        libc::SIGTERM => "SIGTERM",
        libc::SIGHUP => "SIGHUP",
        _ => "a signal",
    }
}

impl Tinymovr {
    /// Connects to the driver on `bus` and brings it into closed loop.
    /// On failure the driver is left in IDLE if its firmware is known, and
    /// untouched otherwise.
    pub fn connect(
        bus: Box<dyn Bus>,
        opts: ConnectOptions,
        log: Option<CanLog>,
    ) -> Result<Tinymovr, HilError> {
        Tinymovr::connect_with_stop(bus, opts, log, None)
    }

    /// [`Tinymovr::connect`], and the session ends (IDLE if the firmware
    /// is known) as soon as `stop` is non-zero, also in the middle of a
    /// wait for replies; the error is [`HilError::Interrupted`].
    pub fn connect_with_stop(
        bus: Box<dyn Bus>,
        opts: ConnectOptions,
        log: Option<CanLog>,
        stop: Option<Arc<AtomicUsize>>,
    ) -> Result<Tinymovr, HilError> {
        opts.validate()?;
        let mut t = Tinymovr {
            bus,
            opts,
            fw: None,
            missed: 0,
            closed: false,
            log,
            rounds: Rounds::new(),
            requests: 0,
            rounds_with_extra: 0,
            limits: Limits::default(),
            warnings_at_connect: DriverFlags::default(),
            last_send: None,
            longest_gap: Duration::ZERO,
            frames: 0,
            clamped: 0,
            unanswered_since: None,
            wrote: false,
            stop,
            log_error: None,
        };
        // The hash first, with the wildcard hash field.
        let hash_id = frame_id(t.opts.node, 0, 0);
        let hash = match t.read_ids([hash_id], [Ty::U32], ["protocol_hash"]) {
            Ok([Value::U32(h)]) => h,
            Ok(_) => unreachable!("decoded as U32"),
            Err(e) => return Err(t.stop(e)),
        };
        if let Err(e) = t.no_second_answer(hash_id) {
            return Err(t.stop(e));
        }
        match firmware(hash) {
            Some(fw) => t.fw = Some(fw),
            None => return Err(t.stop(HilError::UnknownFirmware(hash))),
        }
        match t.bring_up() {
            Ok(()) => Ok(t),
            Err(e) => Err(t.stop(e)),
        }
    }

    /// Two devices on one node id answer every read twice (and each one's
    /// replies on a setting's id read as writes to the other, so IDLE
    /// does not hold). Seen at connect as a second answer to the hash
    /// read within a reply timeout, beyond the host's own re-requests and
    /// other hosts' reads of it on the bus. (A second device answers
    /// within a frame time or two of the first: the window is the reply
    /// timeout, at most 20 ms.)
    fn no_second_answer(&mut self, id: u32) -> Result<(), HilError> {
        let mut allowed = self.requests.saturating_sub(1);
        let window = self.opts.reply_timeout.min(Duration::from_millis(20));
        let deadline = Instant::now() + window;
        loop {
            self.check_stop()?;
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Ok(());
            }
            let Some(f) = self.recv_frame(left.min(WAIT_SLICE))? else {
                continue;
            };
            if f.id != id {
                continue;
            }
            if f.rtr {
                allowed += 1; // another host's read: its answer will come
            } else if allowed > 0 {
                allowed -= 1;
                let _ = self.rounds.received(id);
            } else {
                return Err(HilError::TwoDevices {
                    node: self.opts.node,
                });
            }
        }
    }

    fn bring_up(&mut self) -> Result<(), HilError> {
        // Before anything is written: a driver in closed loop is another
        // host's run (or one still within its watchdog), and a pendulum
        // already turning is not the rest a run starts from.
        let [state, mode, vel] = self.read_many([Ep::State, Ep::Mode, Ep::VelEstimate])?;
        let (state, mode) = (state.as_f64() as u8, mode.as_f64() as u8);
        if state == STATE_CL_CONTROL {
            return Err(HilError::Busy { mode });
        }
        let psi_dot = ticks_to_rad(vel.as_f64());
        // (A NaN is not rest either.)
        if psi_dot.is_nan() || psi_dot.abs() > AT_REST_PSI_DOT {
            return Err(HilError::NotAtRest { psi_dot });
        }
        let flags = self.read_flags()?;
        if flags.any_error() {
            return Err(HilError::DriverErrors(flags));
        }
        self.warnings_at_connect = flags;
        if !self.read_bool(Ep::Calibrated)? || !self.read_bool(Ep::MotorCalibrated)? {
            return Err(HilError::NotCalibrated);
        }
        let vel_limit = rad_to_ticks(self.opts.velocity_limit) as f32;
        let iq_limit = self.opts.current_limit as f32;
        self.limits.velocity = self.write_checked(Ep::VelLimit, vel_limit)?;
        self.limits.current = self.write_checked(Ep::IqLimit, iq_limit)?;
        self.write_checked(Ep::VelSetpoint, 0.0)?;
        self.write_checked(Ep::IqSetpoint, 0.0)?;
        self.limits.watchdog = self.write_watchdog_timeout()?;
        self.write(Ep::WatchdogEnabled, Value::Bool(true))?;
        if !self.read_bool(Ep::WatchdogEnabled)? {
            return Err(HilError::SettingRefused {
                endpoint: def(Ep::WatchdogEnabled).name,
                wanted: 1.0,
                got: 0.0,
            });
        }
        let (call, mode) = if self.opts.current_mode {
            (Ep::CurrentMode, MODE_CURRENT)
        } else {
            (Ep::VelocityMode, MODE_VELOCITY)
        };
        self.call(call)?;
        let [got_mode, state] = self.read_many([Ep::Mode, Ep::State])?;
        let (got_mode, state) = (got_mode.as_f64() as u8, state.as_f64() as u8);
        if state != STATE_CL_CONTROL {
            return Err(self.why_not_closed_loop(state));
        }
        if got_mode != mode {
            return Err(HilError::SettingRefused {
                endpoint: def(Ep::Mode).name,
                wanted: f64::from(mode),
                got: f64::from(got_mode),
            });
        }
        // Pauses count from closed loop on.
        self.longest_gap = Duration::ZERO;
        Ok(())
    }

    /// The firmware stores the timeout as a count of its watchdog ticks,
    /// rounded down: it reads back within one tick below what was written.
    fn write_watchdog_timeout(&mut self) -> Result<Duration, HilError> {
        let want = self.opts.watchdog.as_secs_f64();
        self.write(Ep::WatchdogTimeout, Value::F32(want as f32))?;
        let got = f64::from(self.read_f32(Ep::WatchdogTimeout)?);
        let tick = 1.0 / WATCHDOG_TICK_HZ;
        let eps = 1e-6 * want;
        if !(got > 0.0 && got <= want + eps && got > want - tick - eps) {
            return Err(HilError::SettingRefused {
                endpoint: def(Ep::WatchdogTimeout).name,
                wanted: want,
                got,
            });
        }
        Ok(Duration::from_secs_f64(got))
    }

    pub fn firmware(&self) -> &'static Firmware {
        self.fw.expect("connected: the firmware is known")
    }

    /// The limits the driver read back (set-points are clamped to them).
    pub fn limits(&self) -> Limits {
        self.limits
    }

    pub fn stats(&self) -> DriverStats {
        DriverStats {
            frames: self.frames,
            stale_replies: self.rounds.dropped(),
            clamped: self.clamped,
        }
    }

    fn id(&self, ep: Ep) -> u32 {
        let fw = self.fw.expect("ids only once the firmware is known");
        frame_id(self.opts.node, fw.hash8(), fw.id(ep))
    }

    /// Logs `f`; the first failure is kept (and ends the session at the
    /// next frame to send).
    fn log_frame(&mut self, f: &Frame) {
        if let Some(l) = &mut self.log {
            if let Err(e) = l.log(f) {
                self.log_error.get_or_insert(e.to_string());
            }
        }
    }

    /// The first failed write to the CAN log, if any.
    pub fn log_error(&self) -> Option<&str> {
        self.log_error.as_deref()
    }

    /// The watchdog timeout in force: read back once set, the one asked
    /// for until then.
    fn watchdog(&self) -> Duration {
        if self.limits.watchdog.is_zero() {
            self.opts.watchdog
        } else {
            self.limits.watchdog
        }
    }

    /// Why no frame may go out now: a stop request, a CAN log that cannot
    /// be written, or no valid reply for a watchdog timeout (our frames
    /// would keep kicking the watchdog of a driver we no longer hear).
    fn may_send(&self) -> Result<(), HilError> {
        self.check_stop()?;
        if let Some(e) = &self.log_error {
            return Err(HilError::Output(format!("CAN log: {e}")));
        }
        if let Some(t) = self.unanswered_since {
            let blind = t.elapsed();
            if blind >= self.watchdog() {
                return Err(HilError::Blind {
                    since: blind,
                    watchdog: self.watchdog(),
                });
            }
        }
        Ok(())
    }

    fn send(&mut self, f: &Frame) -> Result<(), HilError> {
        self.may_send()?;
        self.log_frame(f);
        self.frames += 1;
        let now = Instant::now();
        if let Some(prev) = self.last_send {
            self.longest_gap = self.longest_gap.max(now - prev);
        }
        self.last_send = Some(now);
        self.bus
            .send(f)
            .map_err(|e| HilError::Bus(format!("write failed: {e}")))
    }

    fn read(&mut self, ep: Ep) -> Result<Value, HilError> {
        let [v] = self.read_many([ep])?;
        Ok(v)
    }

    fn read_bool(&mut self, ep: Ep) -> Result<bool, HilError> {
        Ok(self.read(ep)?.as_f64() != 0.0)
    }

    fn read_f32(&mut self, ep: Ep) -> Result<f32, HilError> {
        Ok(self.read(ep)?.as_f64() as f32)
    }

    fn write(&mut self, ep: Ep, v: Value) -> Result<(), HilError> {
        if self.closed {
            return Err(HilError::Closed);
        }
        self.wrote = true;
        self.send(&Frame::data(self.id(ep), &v.encode()))
    }

    /// Writes `x` and reads it back: the value the driver took.
    fn write_checked(&mut self, ep: Ep, x: f32) -> Result<f32, HilError> {
        self.write(ep, Value::F32(x))?;
        let got = self.read_f32(ep)?;
        if got != x {
            return Err(HilError::SettingRefused {
                endpoint: def(ep).name,
                wanted: f64::from(x),
                got: f64::from(got),
            });
        }
        Ok(got)
    }

    fn call(&mut self, ep: Ep) -> Result<(), HilError> {
        if self.closed {
            return Err(HilError::Closed);
        }
        self.wrote = true;
        self.send(&Frame::remote(self.id(ep), 0))
    }

    /// Every error and warning register (one round trip).
    pub fn read_flags(&mut self) -> Result<DriverFlags, HilError> {
        let v = self.read_many(DriverFlags::EPS)?;
        Ok(DriverFlags::from_bits(v.map(|v| v.as_f64() as u8)))
    }

    /// Why the driver is not in closed loop: its error bits by name, or
    /// (none set) whether our frames paused longer than its watchdog.
    fn why_not_closed_loop(&mut self, state: u8) -> HilError {
        match self.read_flags() {
            Ok(flags) if flags.any_error() => HilError::DriverErrors(flags),
            Ok(_) => HilError::LeftClosedLoop {
                state,
                longest_gap: self.longest_gap,
                watchdog: self.limits.watchdog,
            },
            Err(e) => e,
        }
    }

    /// Commands IDLE (best effort: also when the bus has failed) and closes
    /// the connection. Nothing is sent to a firmware we do not know.
    fn idle(&mut self) -> IdleOutcome {
        self.closed = true;
        let outcome = match self.fw {
            None => IdleOutcome::NotSent,
            // Reads change nothing on the driver: IDLE would only stop
            // what another host runs on it.
            Some(_) if !self.wrote => IdleOutcome::OnlyReads,
            Some(fw) => {
                let f = Frame::remote(frame_id(self.opts.node, fw.hash8(), fw.id(Ep::Idle)), 0);
                self.log_frame(&f);
                match self.bus.send(&f) {
                    Ok(()) => IdleOutcome::Sent,
                    Err(e) => IdleOutcome::SendFailed(e.to_string()),
                }
            }
        };
        if let Some(l) = &mut self.log {
            if let Err(e) = l.flush() {
                self.log_error.get_or_insert(e.to_string());
            }
        }
        outcome
    }

    /// Ends the session on a fault: IDLE, and the fault with what became
    /// of IDLE.
    fn stop(&mut self, cause: HilError) -> HilError {
        // Already ended (and IDLE already sent or not): claim nothing new.
        if self.closed || matches!(cause, HilError::Stopped { .. }) {
            return cause;
        }
        let idle = self.idle();
        HilError::Stopped {
            cause: Box::new(cause),
            idle,
        }
    }

    /// Ends the session for a reason outside the driver (the loop fell
    /// behind, a signal): IDLE, and the reason with what became of IDLE.
    pub fn abort(&mut self, cause: HilError) -> HilError {
        self.stop(cause)
    }

    /// Any fault ends the run with the driver in IDLE.
    fn guard<T>(&mut self, r: Result<T, HilError>) -> Result<T, HilError> {
        r.map_err(|e| self.stop(e))
    }

    /// The set-point of the control mode: `psi_dot_ref` (rad/s) in
    /// velocity mode, the current `iq` (A) in current mode; clamped to the
    /// limits read back. A non-finite set-point is refused and nothing is
    /// sent (the driver keeps the last one until its watchdog, if the
    /// caller sends nothing else).
    pub fn command(&mut self, psi_dot_ref: f64, iq: f64) -> Result<(), HilError> {
        if self.closed {
            return Err(HilError::Closed);
        }
        let (ep, x, limit) = if self.opts.current_mode {
            (Ep::IqSetpoint, iq, self.limits.current)
        } else {
            (
                Ep::VelSetpoint,
                rad_to_ticks(psi_dot_ref),
                self.limits.velocity,
            )
        };
        if !x.is_finite() {
            return Err(HilError::BadSetpoint(format!(
                "`{}` = {x} is not finite",
                def(ep).name
            )));
        }
        let limit = f64::from(limit);
        let clamped = x.clamp(-limit, limit);
        if clamped != x {
            self.clamped += 1;
        }
        let r = self.write(ep, Value::F32(clamped as f32));
        self.guard(r)
    }

    /// Reads several ids in one round trip: all requests go out back to
    /// back, the replies (each on its request's id) are collected in any
    /// order; anything else on the bus, and replies to an earlier round's
    /// requests, are skipped (and logged). A reply still missing after the
    /// timeout is asked again, up to `max_missed` times in a row.
    fn read_ids<const N: usize>(
        &mut self,
        ids: [u32; N],
        tys: [Ty; N],
        names: [&'static str; N],
    ) -> Result<[Value; N], HilError> {
        if self.closed {
            return Err(HilError::Closed);
        }
        // The drain first: what it reads belongs to the last round's tally.
        self.drain(&ids, &tys, &names)?;
        if self.rounds.next_round() {
            self.rounds_with_extra += 1;
            if self.rounds_with_extra >= EXTRA_ROUNDS {
                return Err(HilError::TwoDevices {
                    node: self.opts.node,
                });
            }
        } else {
            self.rounds_with_extra = 0;
        }
        let mut got: [Option<Value>; N] = [None; N];
        loop {
            for k in 0..N {
                if got[k].is_none() {
                    self.send(&Frame::remote(ids[k], 0))?;
                    self.requests += 1;
                    self.unanswered_since.get_or_insert(Instant::now());
                    self.rounds.sent(ids[k]);
                }
            }
            // Not beyond a watchdog timeout of unanswered requests (they
            // kick it).
            let mut deadline = Instant::now() + self.opts.reply_timeout;
            if let Some(t) = self.unanswered_since {
                deadline = deadline.min(t + self.watchdog());
            }
            while got.iter().any(Option::is_none) {
                self.check_stop()?;
                let left = deadline.saturating_duration_since(Instant::now());
                if left.is_zero() {
                    break;
                }
                let Some(f) = self.recv_frame(left.min(WAIT_SLICE))? else {
                    continue;
                };
                let Some((value, Reply::Current)) = self.reply_of(&f, &ids, &tys, &names)? else {
                    continue;
                };
                let Some(k) = (0..N).find(|&k| got[k].is_none() && f.id == ids[k]) else {
                    // The second answer of this round (to a re-request):
                    // the first one counts.
                    continue;
                };
                self.missed = 0;
                self.unanswered_since = None;
                got[k] = Some(value);
            }
            match (0..N).find(|&k| got[k].is_none()) {
                None => return Ok(got.map(|v| v.expect("all replies are in"))),
                Some(k) => {
                    self.missed += 1;
                    // The next request may not go out (requests unanswered
                    // for a watchdog timeout): say so rather than ask again.
                    self.may_send()?;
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

    /// Before a round's requests go out: the frames that arrived since the
    /// last round (a late or extra answer, another host's traffic) are
    /// read now, so that none is taken for the answer to a request sent
    /// after it came. A frame on one of `ids` is still checked for its
    /// form and counted; bus errors end the run as in a round. At most
    /// [`DRAIN_MAX`] frames (a flood must not hold the loop).
    fn drain<const N: usize>(
        &mut self,
        ids: &[u32; N],
        tys: &[Ty; N],
        names: &[&'static str; N],
    ) -> Result<(), HilError> {
        for _ in 0..DRAIN_MAX {
            let Some(f) = self.recv_frame(Duration::ZERO)? else {
                return Ok(());
            };
            self.reply_of(&f, ids, tys, names)?;
        }
        Ok(())
    }

    /// The next frame within `timeout`, logged; a bus error is an error.
    fn recv_frame(&mut self, timeout: Duration) -> Result<Option<Frame>, HilError> {
        let event = self
            .bus
            .recv(timeout)
            .map_err(|e| HilError::Bus(format!("read failed: {e}")))?;
        match event {
            Some(BusEvent::Frame(f)) => {
                self.log_frame(&f);
                Ok(Some(f))
            }
            Some(BusEvent::Error {
                bus_off,
                description,
            }) => Err(HilError::Bus(if bus_off {
                format!("bus-off ({description})")
            } else {
                description
            })),
            None => Ok(None),
        }
    }

    /// A frame read in a round or its drain, as a reply to one of `ids`:
    /// None for anything else (requests, ours cannot come back but another
    /// host's can; frames on ids not asked). A data frame on one of `ids`
    /// is decoded whatever request it answers (a malformed frame is a
    /// fault of the driver, or of a second node on its id), counted and
    /// paired.
    fn reply_of<const N: usize>(
        &mut self,
        f: &Frame,
        ids: &[u32; N],
        tys: &[Ty; N],
        names: &[&'static str; N],
    ) -> Result<Option<(Value, Reply)>, HilError> {
        if f.rtr && ids.contains(&f.id) {
            self.rounds.foreign_request();
        }
        let Some(j) = (0..N).find(|&k| !f.rtr && f.id == ids[k]) else {
            return Ok(None);
        };
        self.frames += 1;
        let value = Value::decode(tys[j], f.payload()).map_err(|e| HilError::MalformedReply {
            endpoint: names[j],
            detail: e,
        })?;
        Ok(Some((value, self.rounds.received(f.id))))
    }

    /// A signal asked the run to stop.
    fn check_stop(&self) -> Result<(), HilError> {
        match self.stop.as_ref().map(|s| s.load(Ordering::Relaxed)) {
            Some(sig) if sig != 0 => Err(HilError::Interrupted(signal_name(sig))),
            _ => Ok(()),
        }
    }

    fn read_many<const N: usize>(&mut self, eps: [Ep; N]) -> Result<[Value; N], HilError> {
        let ids = eps.map(|e| self.id(e));
        let values = self.read_ids(ids, eps.map(|e| def(e).ty), eps.map(|e| def(e).name))?;
        for (ep, v) in eps.iter().zip(&values) {
            // A state the firmware does not have is no state change (it
            // read as "left closed loop (state 7)").
            if *ep == Ep::State && v.as_f64() > f64::from(STATE_CL_CONTROL) {
                return Err(HilError::MalformedReply {
                    endpoint: def(*ep).name,
                    detail: format!(
                        "state {} is none of IDLE 0, CALIBRATE 1, CL_CONTROL 2",
                        v.as_f64()
                    ),
                });
            }
        }
        Ok(values)
    }

    /// Reads the estimates, and that the driver is still in closed loop
    /// without errors (one round trip).
    pub fn measure(&mut self) -> Result<Estimates, HilError> {
        let r = self.measure_unguarded();
        self.guard(r)
    }

    fn measure_unguarded(&mut self) -> Result<Estimates, HilError> {
        let eps = [Ep::PosEstimate, Ep::VelEstimate, Ep::IqEstimate, Ep::State];
        let [pos, vel, iq, state] = self.read_many(eps)?;
        let state = state.as_f64() as u8;
        if state != STATE_CL_CONTROL {
            return Err(self.why_not_closed_loop(state));
        }
        let (pos, vel, iq) = (pos.as_f64(), vel.as_f64(), iq.as_f64());
        self.check_estimate(
            Ep::PosEstimate,
            pos,
            POSITION_RANGE_TICKS,
            "beyond what an f32 position resolves to a tick",
        )?;
        // The firmware's velocity limit acts on the current: the velocity
        // can overshoot it under load, but not double it.
        let vmax = 2.0 * f64::from(self.limits.velocity);
        self.check_estimate(
            Ep::VelEstimate,
            vel,
            vmax,
            "more than twice the velocity limit",
        )?;
        // Past the trip current the firmware latches an error and leaves
        // closed loop; a read in closed loop beyond twice it is not real.
        let imax = 2.0 * iq_trip(f64::from(self.limits.current));
        self.check_estimate(
            Ep::IqEstimate,
            iq,
            imax,
            "more than twice the driver's trip current",
        )?;
        Ok(Estimates {
            psi: ticks_to_rad(pos),
            psi_dot: ticks_to_rad(vel),
            iq,
        })
    }

    fn check_estimate(&self, ep: Ep, x: f64, bound: f64, beyond: &str) -> Result<(), HilError> {
        let why = if !x.is_finite() {
            "not a finite number".to_string()
        } else if x.abs() > bound {
            format!("{beyond} ({bound})")
        } else {
            return Ok(());
        };
        Err(HilError::BadMeasurement {
            endpoint: def(ep).name,
            value: x,
            why,
        })
    }

    /// Ends the session: IDLE (nothing if the firmware is unknown or the
    /// session already ended). What became of IDLE, if it was sent now.
    pub fn close(&mut self) -> Option<IdleOutcome> {
        if self.closed {
            None
        } else {
            Some(self.idle())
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
