//! The Tinymovr R5.1's velocity mode, one 50 µs control period at a time,
//! in the driver's own units (encoder ticks, ticks/s, A). What the firmware
//! computes and in which order is in `docs/src/model.md`; this
//! is that cascade and nothing else: no CAN, no FMI, no time of its own.
//! The simulation (`ControlMode::Velocity`) and the emulated driver
//! (`wheelbot-hil`'s emulator) both call it, so they cannot drift apart.
//!
//! Simplifications, and why they are safe at our time scales:
//! - the current loop is ideal: the current delivered over a period is the
//!   set-point computed at its start. The firmware's current loop (PI at
//!   `I_bw` = 2000 rad/s behind a 140 µs filter) settles in about 0.5 ms,
//!   against the mechanical time constants of tens of ms (the P loop's
//!   `J / (K_t Kv)` is 6.5 ms with the default gains);
//! - the encoder position is the model's exact `psi` (no 1-tick
//!   quantisation: at rest its jitter would be ±1 tick, 0.8 mrad, and the
//!   observer smooths it);
//! - no current feed-forward in velocity mode unless the caller passes one
//!   (our host writes 0), no trip, no warnings (a host reads those from
//!   the emulator, which keeps its own).

use crate::physics::Params;
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;

/// The control period: one PWM period at 20 kHz (`PWM_FREQ_HZ`).
pub const TS: f64 = 1.0 / 20_000.0;
/// Encoder ticks per motor turn (`SENSOR_COMMON_RES_TICKS`).
pub const TICKS_PER_TURN: f64 = 8192.0;
/// Ticks per radian.
pub const TICKS_PER_RAD: f64 = TICKS_PER_TURN / TAU;
/// The integrator's decay per period while a limit clamps the output
/// (the firmware's anti-windup: a leak with a 10 ms time constant).
pub const LEAK: f64 = 0.995;

/// The loop's gains and limits, in the firmware's units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Gains {
    /// Velocity P gain `Kv`, A per (tick/s) (`controller.velocity.p_gain`).
    pub kv: f64,
    /// Velocity I gain `Ki`, A per tick (`controller.velocity.i_gain`).
    pub ki: f64,
    /// Velocity limit, ticks/s (`controller.velocity.limit`).
    pub vel_limit: f64,
    /// Current limit, A (`controller.current.Iq_limit`).
    pub iq_limit: f64,
    /// Set-point ramp, ticks per period (`controller.velocity.increment`);
    /// 0 takes the set-point at once.
    pub increment: f64,
    /// Observer (PLL) bandwidth, rad/s
    /// (`sensors.select.position_sensor.bandwidth`); 0 bypasses the
    /// observer: the loop sees the exact velocity (for tests of the PI;
    /// the model's `observer_bw` is at least
    /// `physics::params::OBSERVER_BW_MIN`, a PLL that tracks).
    pub observer_bw: f64,
}

impl Gains {
    /// The firmware's defaults for an R5 board.
    pub const FIRMWARE: Gains = Gains {
        kv: 8e-5,
        ki: 2e-4,
        vel_limit: 300_000.0,
        iq_limit: 10.0,
        increment: 100.0,
        observer_bw: 350.0,
    };

    /// The loop the model's parameters configure (`vel_p_gain`, ...).
    pub fn from_params(p: &Params) -> Gains {
        Gains {
            kv: p.vel_p_gain,
            ki: p.vel_i_gain,
            vel_limit: p.vel_limit,
            iq_limit: p.iq_limit,
            increment: p.vel_increment,
            observer_bw: p.observer_bw,
        }
    }
}

/// What the loop carries from one period to the next.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct LoopState {
    /// The ramped velocity set-point `r`, ticks/s.
    pub ramp: f64,
    /// The integrator `I`, A.
    pub integrator: f64,
    /// The observer's position estimate `x̂`, ticks (unwrapped: the
    /// firmware wraps it with a turn counter, which is the same number).
    pub pos_est: f64,
    /// The observer's velocity estimate `v̂`, ticks/s.
    pub vel_est: f64,
}

/// One period's result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Period {
    /// The Iq set-point, A: with an ideal current loop, the current over
    /// the period.
    pub iq: f64,
    /// The velocity the loop used (the observer's estimate), ticks/s.
    pub vel: f64,
    pub velocity_limited: bool,
    pub current_limited: bool,
}

impl LoopState {
    /// A driver whose observer has settled on a motor at `pos` ticks
    /// turning at `vel` ticks/s, with set-point and integrator at 0 (our
    /// host zeroes the set-point before closed loop).
    pub fn settled(pos: f64, vel: f64) -> LoopState {
        LoopState {
            ramp: 0.0,
            integrator: 0.0,
            pos_est: pos,
            vel_est: vel,
        }
    }

    /// The observer's update with the encoder reading `pos` (ticks): a PLL
    /// whose estimate error has the double pole `(s + bw)²`
    /// (`Kp = 2 bw`, `Ki = bw²`). `vel` (ticks/s) is the exact velocity,
    /// taken as the estimate when the observer is bypassed (`bw = 0`).
    pub fn observe(&mut self, g: &Gains, pos: f64, vel: f64) {
        if g.observer_bw <= 0.0 {
            self.pos_est = pos;
            self.vel_est = vel;
            return;
        }
        let (kp, ki) = (2.0 * g.observer_bw, g.observer_bw * g.observer_bw);
        let predicted = TS * self.vel_est;
        let err = (pos - self.pos_est) - predicted;
        self.pos_est += predicted + kp * TS * err;
        self.vel_est += ki * TS * err;
    }

    /// The velocity loop's part of a period, on the current estimate:
    /// ramp, PI (output from the integrator before its update), the
    /// velocity limit and the current limit, each clamp leaking the
    /// integrator. `setpoint` in ticks/s, `iq_ff` (feed-forward) in A.
    pub fn velocity_step(&mut self, g: &Gains, setpoint: f64, iq_ff: f64) -> Period {
        self.ramp = if g.increment > 0.0 {
            self.ramp + (setpoint - self.ramp).clamp(-g.increment, g.increment)
        } else {
            setpoint
        };
        let v = self.vel_est;
        let e = self.ramp - v;
        let mut u = iq_ff + g.kv * e + self.integrator;
        self.integrator += g.ki * TS * e;
        let (lo, hi) = ((-g.vel_limit - v) * g.kv, (g.vel_limit - v) * g.kv);
        let velocity_limited = u < lo || u > hi;
        if velocity_limited {
            u = u.clamp(lo, hi);
            self.integrator *= LEAK;
        }
        let current_limited = u.abs() > g.iq_limit;
        if current_limited {
            u = u.clamp(-g.iq_limit, g.iq_limit);
            self.integrator *= LEAK;
        }
        Period {
            iq: u,
            vel: v,
            velocity_limited,
            current_limited,
        }
    }

    /// A whole period in velocity mode: the observer on the encoder
    /// reading, then the loop.
    pub fn period(&mut self, g: &Gains, setpoint: f64, pos: f64, vel: f64) -> Period {
        self.observe(g, pos, vel);
        self.velocity_step(g, setpoint, 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn no_limits() -> Gains {
        Gains {
            kv: 1e-3,
            ki: 1e-2,
            vel_limit: 1e12,
            iq_limit: 1e12,
            increment: 0.0,
            observer_bw: 0.0,
        }
    }

    #[test]
    fn the_output_uses_the_integrator_before_its_update() {
        let g = no_limits();
        let mut s = LoopState::default();
        let p = s.period(&g, 1000.0, 0.0, 0.0);
        // First period: P only; the integrator has taken one increment.
        assert_eq!(p.iq, g.kv * 1000.0);
        assert_eq!(s.integrator, g.ki * TS * 1000.0);
        let p = s.period(&g, 1000.0, 0.0, 0.0);
        assert_eq!(p.iq, g.kv * 1000.0 + g.ki * TS * 1000.0);
    }

    #[test]
    fn the_ramp_slews_by_the_increment_per_period() {
        let g = Gains {
            increment: 100.0,
            ..no_limits()
        };
        let mut s = LoopState::default();
        for k in 1..=10 {
            s.period(&g, 2000.0, 0.0, 0.0);
            assert_eq!(s.ramp, 100.0 * k as f64);
        }
        for _ in 0..20 {
            s.period(&g, 2000.0, 0.0, 0.0);
        }
        assert_eq!(s.ramp, 2000.0, "it stops at the set-point");
    }

    #[test]
    fn the_observer_lags_a_constant_acceleration_by_two_over_its_bandwidth() {
        // x̂' = v̂ + Kp ε, v̂' = Ki ε, ε = x − x̂ gives
        // v̂ / v = Ki / (s² + Kp s + Ki) = bw² / (s + bw)²: a low-pass with
        // no zero, so to a constant acceleration a the velocity estimate
        // lags by a Kp/Ki = 2a/bw, and the position error settles at
        // a/Ki = a/bw² (final value theorem).
        let g = Gains::FIRMWARE;
        let a = 1e5; // ticks/s²
        let mut s = LoopState::default();
        let n = 20_000; // 1 s, many time constants of 1/350 s
        let mut err = 0.0;
        for k in 1..=n {
            let t = k as f64 * TS;
            let x = 0.5 * a * t * t;
            s.observe(&g, x, a * t);
            err = x - s.pos_est;
        }
        let t = n as f64 * TS;
        let bw = g.observer_bw;
        let lag = a * t - s.vel_est;
        // The discrete update at bw Ts = 0.0175 is within a few per cent
        // of the continuous loop.
        assert!((lag - 2.0 * a / bw).abs() < 0.03 * 2.0 * a / bw, "{lag}");
        // Discretely: in steady state v̂ gains a Ts per period = Ki Ts ε,
        // so the innovation ε is a/bw² exactly, and the update leaves
        // (1 − Kp Ts) of it.
        let expect = a / (bw * bw) * (1.0 - 2.0 * bw * TS);
        assert!((err - expect).abs() < 1e-6 * expect, "{err} vs {expect}");
    }
}
