//! A Tinymovr R5.1 in software: the driver's protocol, state machine,
//! errors, limits and watchdog, with its velocity loop (PI to an Iq
//! set-point, an ideal current loop) turning the wheel–pendulum model.
//!
//! What the firmware does and this copies (firmware 2.4–3.1 sources):
//! - frames to another node are ignored; to ours, with a hash field that is
//!   neither ours nor 0 or an endpoint beyond the spec, ignored too, but
//!   every frame to our node kicks the watchdog;
//! - reads are answered with the same id; writes and void calls are not;
//!   writes outside a setter's range are silently ignored;
//! - closed loop is entered only from IDLE, without errors, calibrated;
//!   any other state request means IDLE; errors are latched until reset
//!   and force IDLE;
//! - the watchdog (off at power-up) drops closed loop to IDLE when no frame
//!   came within its timeout, with no error bit;
//! - `|Iq|` beyond `max(1.5 Iq_limit, 5 A)` sets CURRENT_LIMIT_EXCEEDED;
//! - a heartbeat (`0x700 | node`) after a second without replies;
//! - any sensor error is an error like the others: it forces IDLE.
//!
//! Faults a test can inject ([`Faults`]) make it lie in the ways a real
//! bus or driver can: late, NaN or short replies, ignored settings, a
//! sensor fault, silence, an unknown hash. Each time it leaves closed loop
//! it records when and why ([`IdleEvent`]).

use crate::frame::Frame;
use crate::tinymovr::spec::*;
use crate::tinymovr::{frame_id, heartbeat, split_id, Value};
use std::collections::VecDeque;
use std::f64::consts::TAU;
use wheelbot::control::tinymovr_loop::{Gains, LoopState, TS};
use wheelbot::control::{ControlMode, Reference};
use wheelbot::physics::Params;
use wheelbot::sim::{Config, Inputs, Stepper};

/// Faults a test can inject.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Faults {
    /// Stop answering (and stop kicking the watchdog) from this time on.
    pub silent_after: Option<f64>,
    /// Latch this system error bit at this time.
    pub error_at: Option<(f64, u8)>,
    /// Report this protocol hash instead of the firmware's.
    pub hash: Option<u32>,
    /// `(t, delay)`: the first read of the position estimate (the first of
    /// every measurement round) at or after `t` is answered `delay`
    /// seconds late; replies queue behind it (the driver stalls once).
    pub late_once: Option<(f64, f64)>,
    /// `(t, value)`: from `t` on the velocity estimate reads `value`
    /// (NaN, infinite, absurd).
    pub bad_velocity: Option<(f64, f32)>,
    /// The first reply at or after this time is one byte short.
    pub short_reply_at: Option<f64>,
    /// Writes to this endpoint are silently ignored.
    pub ignore_write: Option<Ep>,
    /// `(t, bits)`: latch these onboard sensor error bits at `t`.
    pub sensor_error_at: Option<(f64, u8)>,
}

/// Why closed loop ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IdleCause {
    /// An IDLE command (or another state request) from a host.
    Host,
    Watchdog,
    /// A latched error bit.
    Error,
}

/// Closed loop ended at `time` (the emulator's clock) for `cause`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdleEvent {
    pub time: f64,
    pub cause: IdleCause,
}

pub struct Emulator {
    pub fw: &'static Firmware,
    pub node: u8,
    pub faults: Faults,
    pub state: u8,
    pub mode: u8,
    pub errors: u8,
    pub controller_errors: u8,
    pub motor_errors: u8,
    pub calibrated: bool,
    pub vel_setpoint: f32,
    pub vel_limit: f32,
    pub p_gain: f32,
    pub i_gain: f32,
    pub iq_setpoint: f32,
    pub iq_limit: f32,
    /// The set-point ramp, ticks per period (`controller.velocity.increment`).
    pub vel_increment: f32,
    /// The observer's bandwidth, rad/s (`sensors.select.position_sensor.bandwidth`).
    pub observer_bw: f32,
    pub watchdog_enabled: bool,
    pub watchdog_timeout: f32,
    pub watchdog_triggered: bool,
    /// Times the watchdog dropped closed loop.
    pub watchdog_trips: u32,
    pub onboard_sensor_errors: u8,
    /// Every end of closed loop.
    pub idle_events: Vec<IdleEvent>,
    /// The wall-clock time (s since the epoch) at which the runner saw
    /// each of `idle_events` (filled by [`crate::emulator_runner`]).
    pub idle_wall_times: Vec<f64>,
    /// When an injected fault first took effect (the emulator's clock).
    pub fault_at: Option<f64>,
    /// Frames received for our node (any endpoint).
    pub frames_received: u64,
    /// Replies held back by `late_once`, with the time they are due.
    outbox: VecDeque<(f64, Frame)>,
    late_done: bool,
    short_done: bool,
    last_frame: f64,
    last_reply: f64,
    /// The firmware's loop state (ramp, integrator, observer): the
    /// simulation's own code, `wheelbot::control::tinymovr_loop`.
    drive: LoopState,
    /// Control periods run so far (the next at `periods · TS`).
    periods: u64,
    /// The emulator's time at which the wheel's clock was 0 (a reset
    /// starts a new wheel at rest).
    plant_origin: f64,
    iq: f64,
    k_t: f64,
    plant: Stepper,
    /// The emulator's clock (s).
    pub time: f64,
}

fn ticks(rad: f64) -> f64 {
    rad * TICKS_PER_TURN / TAU
}

impl Emulator {
    /// A driver at power-up (IDLE, calibrated, watchdog off) on `node`,
    /// turning the wheel–pendulum with parameters `p`.
    pub fn new(fw: &'static Firmware, node: u8, p: Params, faults: Faults) -> Emulator {
        let cfg = Config {
            params: p,
            reference: Reference::Input,
            control: ControlMode::Torque,
            ..Config::default()
        };
        // The robot's driver is configured like the model's velocity mode
        // (`control_mode = 2`, the same parameters); the limits are the
        // firmware's power-up values (the host writes its own).
        Emulator {
            fw,
            node,
            faults,
            state: STATE_IDLE,
            mode: MODE_CURRENT,
            errors: 0,
            controller_errors: 0,
            motor_errors: 0,
            calibrated: true,
            vel_setpoint: 0.0,
            vel_limit: 300_000.0,
            p_gain: p.vel_p_gain as f32,
            i_gain: p.vel_i_gain as f32,
            iq_setpoint: 0.0,
            iq_limit: 10.0,
            vel_increment: p.vel_increment as f32,
            observer_bw: p.observer_bw as f32,
            watchdog_enabled: false,
            watchdog_timeout: 1.0,
            watchdog_triggered: false,
            watchdog_trips: 0,
            onboard_sensor_errors: 0,
            idle_events: Vec::new(),
            idle_wall_times: Vec::new(),
            fault_at: None,
            frames_received: 0,
            outbox: VecDeque::new(),
            late_done: false,
            short_done: false,
            last_frame: 0.0,
            last_reply: 0.0,
            // At power-up the pendulum hangs at rest: the observer has
            // settled on it.
            drive: LoopState::default(),
            periods: 0,
            plant_origin: 0.0,
            iq: 0.0,
            k_t: p.k_t,
            plant: Stepper::new(cfg).expect("valid parameters"),
            time: 0.0,
        }
    }

    fn hash(&self) -> u32 {
        self.faults.hash.unwrap_or(self.fw.hash)
    }

    fn silent(&self) -> bool {
        self.faults.silent_after.is_some_and(|t| self.time >= t)
    }

    pub fn plant(&self) -> &Stepper {
        &self.plant
    }

    pub fn iq_estimate(&self) -> f64 {
        self.iq
    }

    fn any_error(&self) -> bool {
        self.errors | self.controller_errors | self.motor_errors | self.onboard_sensor_errors != 0
    }

    /// Leaves closed loop (if in it), recording why.
    fn drop_to_idle(&mut self, cause: IdleCause) {
        if self.state == STATE_CL_CONTROL {
            self.idle_events.push(IdleEvent {
                time: self.time,
                cause,
            });
        }
        self.state = STATE_IDLE;
    }

    fn mark_fault(&mut self) {
        self.fault_at.get_or_insert(self.time);
    }

    fn request_state(&mut self, s: u8) {
        if s != STATE_CL_CONTROL {
            self.drop_to_idle(IdleCause::Host);
        }
        self.state = match s {
            STATE_CL_CONTROL if !self.any_error() && self.calibrated => {
                self.drive.integrator = 0.0;
                STATE_CL_CONTROL
            }
            // Calibration of a motor already calibrated: done at once.
            STATE_CALIBRATE if !self.any_error() => STATE_IDLE,
            _ => STATE_IDLE,
        };
    }

    fn read(&self, ep: Ep) -> Option<Value> {
        // What the firmware reports: its observer's estimates.
        let (pos, vel) = (self.drive.pos_est, self.drive.vel_est);
        Some(match ep {
            Ep::ProtocolHash => Value::U32(self.hash()),
            Ep::Uid => Value::U32(0x5EED_0000 | u32::from(self.node)),
            Ep::Vbus => Value::F32(if self.errors & SYSTEM_ERROR_UNDERVOLTAGE != 0 {
                9.0
            } else {
                12.0
            }),
            Ep::Calibrated | Ep::MotorCalibrated => Value::Bool(self.calibrated),
            Ep::Errors => Value::U8(self.errors),
            Ep::State => Value::U8(self.state),
            Ep::Mode => Value::U8(self.mode),
            Ep::ControllerErrors => Value::U8(self.controller_errors),
            Ep::VelSetpoint => Value::F32(self.vel_setpoint),
            Ep::VelLimit => Value::F32(self.vel_limit),
            Ep::VelPGain => Value::F32(self.p_gain),
            Ep::VelIGain => Value::F32(self.i_gain),
            Ep::IqSetpoint => Value::F32(self.iq_setpoint),
            Ep::IqLimit => Value::F32(self.iq_limit),
            Ep::IqEstimate => Value::F32(self.iq as f32),
            Ep::MotorErrors => Value::U8(self.motor_errors),
            Ep::PosEstimate => Value::F32(pos as f32),
            Ep::VelEstimate => match self.faults.bad_velocity {
                Some((t, v)) if self.time >= t => Value::F32(v),
                _ => Value::F32(vel as f32),
            },
            Ep::WatchdogEnabled => Value::Bool(self.watchdog_enabled),
            Ep::WatchdogTriggered => Value::Bool(self.watchdog_triggered),
            Ep::WatchdogTimeout => Value::F32(self.watchdog_timeout),
            Ep::OnboardSensorErrors => Value::U8(self.onboard_sensor_errors),
            // No external encoder or hall sensors on this one; no warnings.
            Ep::ExternalSpiSensorErrors
            | Ep::HallSensorErrors
            | Ep::Warnings
            | Ep::ControllerWarnings => Value::U8(0),
            Ep::Reset | Ep::Idle | Ep::VelocityMode | Ep::CurrentMode => return None,
        })
    }

    fn write(&mut self, ep: Ep, v: Value) {
        if self.faults.ignore_write == Some(ep) {
            self.mark_fault();
            return;
        }
        let f = v.as_f64() as f32;
        match ep {
            Ep::State => self.request_state(f as u8),
            Ep::Mode if f <= 4.0 => self.mode = f as u8,
            Ep::VelSetpoint => self.vel_setpoint = f,
            Ep::VelLimit if f > 0.0 => self.vel_limit = f,
            Ep::VelPGain if f >= 0.0 => self.p_gain = f,
            Ep::VelIGain if f >= 0.0 => self.i_gain = f,
            Ep::IqSetpoint => {
                self.iq_setpoint = f;
                // The current loop runs at 20 kHz, far faster than our
                // ticks: in current mode the Iq is there by the next read.
                if self.state == STATE_CL_CONTROL && self.mode == MODE_CURRENT {
                    let limit = f64::from(self.iq_limit);
                    self.iq = f64::from(f).clamp(-limit, limit);
                }
            }
            Ep::IqLimit if f > 0.0 && f < 60.0 => self.iq_limit = f,
            Ep::WatchdogEnabled => {
                self.watchdog_enabled = f != 0.0;
                self.watchdog_triggered = false;
            }
            // The firmware's timer resolution: 4 MHz / 32768.
            Ep::WatchdogTimeout if f > 0.0 => {
                let hz = 4e6 / 32768.0;
                self.watchdog_timeout = ((f64::from(f) * hz).floor().min(65535.0) / hz) as f32;
            }
            _ => {}
        }
    }

    fn call(&mut self, ep: Ep) {
        match ep {
            Ep::Idle => self.drop_to_idle(IdleCause::Host),
            Ep::VelocityMode => {
                self.mode = MODE_VELOCITY;
                self.request_state(STATE_CL_CONTROL);
            }
            Ep::CurrentMode => {
                self.mode = MODE_CURRENT;
                self.request_state(STATE_CL_CONTROL);
            }
            Ep::Reset => {
                let p = *self.plant.params();
                let (fw, node, faults) = (self.fw, self.node, self.faults.clone());
                self.drop_to_idle(IdleCause::Host);
                let t = self.time;
                let events = std::mem::take(&mut self.idle_events);
                let walls = std::mem::take(&mut self.idle_wall_times);
                *self = Emulator::new(fw, node, p, faults);
                self.time = t;
                self.plant_origin = t;
                self.periods = (t / TS).ceil() as u64;
                self.last_frame = t;
                self.idle_events = events;
                self.idle_wall_times = walls;
            }
            _ => {}
        }
    }

    /// One received frame; the reply to send, if any.
    pub fn handle(&mut self, f: &Frame) -> Option<Frame> {
        let (node, hash8, id) = split_id(f.id);
        if node != self.node || self.silent() {
            return None;
        }
        self.last_frame = self.time;
        self.frames_received += 1;
        if !self.watchdog_enabled || self.state != STATE_CL_CONTROL {
            self.watchdog_triggered = false;
        }
        let ours = (self.hash() & 0xFF) as u8;
        if (hash8 != 0 && hash8 != ours) || id >= self.fw.endpoint_count {
            return None;
        }
        let ep = self.fw.ep_of(id)?;
        let d = def(ep);
        match d.ty {
            Ty::Call => {
                self.call(ep);
                None
            }
            _ if f.rtr => {
                let v = self.read(ep)?;
                if ep == Ep::VelEstimate
                    && self
                        .faults
                        .bad_velocity
                        .is_some_and(|(t, _)| self.time >= t)
                {
                    self.mark_fault();
                }
                self.last_reply = self.time;
                let mut payload = v.encode();
                if !self.short_done && self.faults.short_reply_at.is_some_and(|t| self.time >= t) {
                    self.short_done = true;
                    self.mark_fault();
                    payload.pop();
                }
                let reply = Frame::data(f.id, &payload);
                let due = match self.faults.late_once {
                    Some((t, delay))
                        if !self.late_done && ep == Ep::PosEstimate && self.time >= t =>
                    {
                        self.late_done = true;
                        self.mark_fault();
                        self.time + delay
                    }
                    _ => self.time,
                };
                // One stall: what comes after a late reply waits behind it.
                if due > self.time || !self.outbox.is_empty() {
                    self.outbox.push_back((due, reply));
                    return None;
                }
                Some(reply)
            }
            ty if d.writable => {
                if let Ok(v) = Value::decode(ty, f.payload()) {
                    self.write(ep, v);
                }
                None
            }
            _ => None,
        }
    }

    /// The loop's gains and limits as the endpoints hold them.
    pub fn gains(&self) -> Gains {
        Gains {
            kv: f64::from(self.p_gain),
            ki: f64::from(self.i_gain),
            vel_limit: f64::from(self.vel_limit),
            iq_limit: f64::from(self.iq_limit),
            increment: f64::from(self.vel_increment),
            observer_bw: f64::from(self.observer_bw),
        }
    }

    /// The velocity mode's Iq set-point for this period, from the
    /// observer's estimate: the simulation's loop
    /// (`wheelbot::control::tinymovr_loop`, the same code as its
    /// `control_mode = 2`), with the written Iq set-point as the
    /// firmware's feed-forward.
    fn velocity_loop(&mut self) -> f64 {
        let g = self.gains();
        self.drive
            .velocity_step(
                &g,
                f64::from(self.vel_setpoint),
                f64::from(self.iq_setpoint),
            )
            .iq
    }

    /// One 50 µs control period with the encoder reading `pos` and the
    /// exact rate `vel` (ticks, ticks/s; the rate is used only with the
    /// observer bypassed): the observer runs in every state, the loop in
    /// closed loop. Returns the current held over the period (A).
    pub fn control_period(&mut self, pos: f64, vel: f64) -> f64 {
        let g = self.gains();
        self.drive.observe(&g, pos, vel);
        let limit = f64::from(self.iq_limit);
        let iq_cmd = match (self.state, self.mode) {
            (STATE_CL_CONTROL, MODE_VELOCITY) => self.velocity_loop(),
            (STATE_CL_CONTROL, _) => {
                // Below velocity mode the firmware resets the integrator.
                self.drive.integrator = 0.0;
                f64::from(self.iq_setpoint)
            }
            _ => 0.0,
        };
        // An ideal current loop delivers the clamped set-point.
        self.iq = iq_cmd.clamp(-limit, limit);
        if self.iq.abs() > (1.5 * limit).max(5.0) {
            self.controller_errors |= CONTROLLER_ERROR_CURRENT_LIMIT_EXCEEDED;
        }
        self.iq
    }

    /// Turns the wheel to the emulator's time `t` with the current held.
    fn advance_plant_to(&mut self, t: f64) {
        let h = t - self.plant_origin - self.plant.time();
        if self.plant.terminated() || h <= 1e-12 * t.max(1.0) {
            return;
        }
        let tau = self.k_t * self.iq;
        let _ = self.plant.set_inputs(Inputs {
            tau_cmd: tau,
            ..Inputs::default()
        });
        let _ = self.plant.advance(h);
    }

    /// Advances the driver and the wheel by `dt`; returns a heartbeat when
    /// one is due. The control periods inside run at `k · TS` of the
    /// emulator's clock, each on the wheel's state at its start. A period
    /// that starts at the tick's end (within rounding: the clock is
    /// summed) runs with the next tick: its update takes effect just
    /// after its start, as in the firmware (whose interrupt computes it
    /// once the period has begun) and in the model's `control_mode = 2`,
    /// so what a read at the end of this tick sees is the period that
    /// ends there, and a set-point that comes in between takes part.
    pub fn tick(&mut self, dt: f64) -> Option<Frame> {
        let end = self.time + dt;
        self.time = end;
        if let Some((t, bit)) = self.faults.error_at {
            if self.time >= t && self.errors & bit == 0 {
                self.errors |= bit;
                self.mark_fault();
            }
        }
        if let Some((t, bits)) = self.faults.sensor_error_at {
            if self.time >= t && self.onboard_sensor_errors & bits != bits {
                self.onboard_sensor_errors |= bits;
                self.mark_fault();
            }
        }
        // Watchdog: closed loop ends without a frame within the timeout.
        if self.watchdog_enabled && self.time - self.last_frame > f64::from(self.watchdog_timeout) {
            if self.state == STATE_CL_CONTROL {
                self.drop_to_idle(IdleCause::Watchdog);
                self.watchdog_trips += 1;
                self.last_frame = self.time;
            } else {
                self.watchdog_triggered = true;
            }
        }
        if self.any_error() {
            self.drop_to_idle(IdleCause::Error);
        }
        loop {
            let tk = self.periods as f64 * TS;
            if tk >= end - 1e-12 * end.max(1.0) {
                break;
            }
            self.advance_plant_to(tk);
            let o = self.plant.outputs();
            self.control_period(ticks(o.psi), ticks(o.psi_dot));
            self.periods += 1;
        }
        // The wheel to the tick's end; where that is the next period's
        // start (within the rounding of the summed clock), to that start
        // exactly, so that ticks of every size turn the wheel through the
        // same times and agree bit for bit.
        let tk = self.periods as f64 * TS;
        let due = (tk - end).abs() <= 1e-12 * end.max(1.0);
        self.advance_plant_to(if due { tk } else { end });
        if !self.silent() && self.time - self.last_reply >= 1.0 {
            self.last_reply = self.time;
            let v = *b"emu0";
            return Some(heartbeat(self.node, self.hash(), &v));
        }
        None
    }

    /// The next held-back reply that is due by now, if any.
    pub fn due_reply(&mut self) -> Option<Frame> {
        match self.outbox.front() {
            Some(&(due, f)) if due <= self.time => {
                self.outbox.pop_front();
                Some(f)
            }
            _ => None,
        }
    }

    pub fn id(&self, ep: Ep) -> u32 {
        frame_id(self.node, self.fw.hash8(), self.fw.id(ep))
    }

    /// The end-of-run line of `tinymovr-emu` (tests read it).
    pub fn report(&self) -> String {
        let events: Vec<String> = self
            .idle_events
            .iter()
            .map(|e| format!("{:?} at {:.4} s", e.cause, e.time))
            .collect();
        format!(
            "stopped at t = {:.3} s, state {}, watchdog trips {}, watchdog timeout {} s, idle events [{}], fault at {}",
            self.time,
            self.state,
            self.watchdog_trips,
            self.watchdog_timeout,
            events.join(", "),
            self.fault_at.map_or("none".into(), |t| format!("{t:.4} s")),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn emu() -> Emulator {
        Emulator::new(&FIRMWARES[0], 1, Params::default(), Faults::default())
    }

    fn read(e: &mut Emulator, ep: Ep) -> Value {
        let r = e.handle(&Frame::remote(e.id(ep), 0)).expect("a reply");
        assert_eq!(r.id, e.id(ep));
        Value::decode(def(ep).ty, r.payload()).unwrap()
    }

    fn write(e: &mut Emulator, ep: Ep, v: Value) {
        assert!(e.handle(&Frame::data(e.id(ep), &v.encode())).is_none());
    }

    #[test]
    fn hash_is_read_with_the_wildcard_and_other_nodes_are_ignored() {
        let mut e = emu();
        let r = e.handle(&Frame::remote(frame_id(1, 0, 0), 0)).unwrap();
        assert_eq!(
            Value::decode(Ty::U32, r.payload()).unwrap(),
            Value::U32(FIRMWARES[0].hash)
        );
        assert!(e.handle(&Frame::remote(frame_id(2, 0, 0), 0)).is_none());
        assert!(e.handle(&Frame::remote(frame_id(1, 0x55, 0), 0)).is_none());
    }

    #[test]
    fn velocity_mode_tracks_the_set_point_within_the_current_limit() {
        let mut e = emu();
        assert!(e
            .handle(&Frame::remote(e.id(Ep::VelocityMode), 0))
            .is_none());
        assert_eq!(read(&mut e, Ep::State), Value::U8(STATE_CL_CONTROL));
        let target = ticks(-20.0) as f32;
        write(&mut e, Ep::VelSetpoint, Value::F32(target));
        for _ in 0..400 {
            e.handle(&Frame::remote(e.id(Ep::State), 0)); // keep the host "alive"
            e.tick(5e-4);
        }
        let v = read(&mut e, Ep::VelEstimate).as_f64();
        // A P loop leaves a steady error against gravity and the hoop's
        // reaction, small next to the set-point.
        assert!(
            (v - f64::from(target)).abs() < 0.05 * f64::from(target).abs(),
            "{v} vs {target}"
        );
        assert!(e.iq_estimate().abs() <= 10.0);
    }

    #[test]
    fn watchdog_drops_closed_loop_without_an_error() {
        let mut e = emu();
        write(&mut e, Ep::WatchdogTimeout, Value::F32(0.1));
        write(&mut e, Ep::WatchdogEnabled, Value::Bool(true));
        e.handle(&Frame::remote(e.id(Ep::VelocityMode), 0));
        for _ in 0..100 {
            e.tick(5e-4);
        }
        assert_eq!(e.state, STATE_CL_CONTROL);
        for _ in 0..200 {
            e.tick(5e-4);
        }
        assert_eq!(e.state, STATE_IDLE);
        assert_eq!((e.errors, e.controller_errors, e.watchdog_trips), (0, 0, 1));
    }

    #[test]
    fn errors_latch_and_refuse_closed_loop() {
        let mut e = Emulator::new(
            &FIRMWARES[0],
            1,
            Params::default(),
            Faults {
                error_at: Some((0.01, SYSTEM_ERROR_UNDERVOLTAGE)),
                ..Faults::default()
            },
        );
        e.handle(&Frame::remote(e.id(Ep::VelocityMode), 0));
        for _ in 0..40 {
            e.tick(5e-4);
        }
        assert_eq!(e.state, STATE_IDLE);
        e.handle(&Frame::remote(e.id(Ep::VelocityMode), 0));
        assert_eq!(read(&mut e, Ep::State), Value::U8(STATE_IDLE));
        assert_eq!(
            read(&mut e, Ep::Errors),
            Value::U8(SYSTEM_ERROR_UNDERVOLTAGE)
        );
    }

    #[test]
    fn out_of_range_limits_are_ignored() {
        let mut e = emu();
        write(&mut e, Ep::IqLimit, Value::F32(75.0));
        assert_eq!(read(&mut e, Ep::IqLimit), Value::F32(10.0));
        write(&mut e, Ep::IqLimit, Value::F32(12.5));
        assert_eq!(read(&mut e, Ep::IqLimit), Value::F32(12.5));
        write(&mut e, Ep::VelLimit, Value::F32(-1.0));
        assert_eq!(read(&mut e, Ep::VelLimit), Value::F32(300_000.0));
    }
}
