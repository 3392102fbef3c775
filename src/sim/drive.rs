//! Velocity mode (`ControlMode::Velocity`): the driver's loop as a
//! discrete controller inside the hybrid simulation.
//!
//! An exact emulation of the firmware's timing, not a sample-and-hold at
//! the communication step: the loop runs at every `k · TS` (20 kHz), each
//! period's start is a time event (a step never crosses it), and the
//! current it computes is held over the period (an ideal current loop),
//! so the torque is piecewise constant and the integrator sees smooth
//! dynamics inside each step. The loop state lives in the stepper's
//! point, so a rollback, a clone or a saved FMU state continues bit for
//! bit. The update happens when a step *starts* at a period boundary, with
//! the inputs then held: an input set at a communication point on the
//! boundary takes part in that period, whether the integrator stopped
//! exactly there or ran ahead and was rolled back.

use super::events::StepError;
use super::stepper::Stepper;
use crate::control::tinymovr_loop::{Gains, TICKS_PER_RAD, TS};
use crate::physics::dynamics;

impl Stepper {
    /// When the next period starts (counted, not summed: no drift).
    pub(super) fn next_period_time(&self) -> f64 {
        self.cur.periods as f64 * TS
    }

    /// The next period starts at the current time (within rounding: a
    /// communication grid `i h` and the period grid `k TS` meet only to
    /// within a few ulps).
    pub(super) fn period_due(&self) -> bool {
        let t = self.cur.t;
        t >= self.next_period_time() - 1e-12 * t.abs().max(1.0)
    }

    /// `t` is, within the rounding `period_due` allows, the start of the
    /// next period: a communication time there is that boundary, and the
    /// outputs there are those of the period that ends there (the update
    /// takes effect after `t`, with the inputs set at `t`), whichever grid
    /// of communication times reached it.
    pub(super) fn at_next_period(&self, t: f64) -> bool {
        self.cfg.control == crate::control::ControlMode::Velocity
            && (t - self.next_period_time()).abs() <= 1e-12 * t.abs().max(1.0)
    }

    /// One period of the driver at the current point: the encoder reads
    /// the model's `psi`, the loop gives the current held until the next
    /// period. A torque step is a time event: the contact may change at
    /// once (a lift-off), which `settle_mode` checks.
    pub(super) fn start_period(&mut self) -> Result<(), StepError> {
        let g = Gains::from_params(&self.cfg.params);
        let (seg, _) = self.segment(self.cur.t);
        let y = &self.cur.y;
        let setpoint = seg.at(self.cur.t) * TICKS_PER_RAD;
        let pos = dynamics::psi(y) * TICKS_PER_RAD;
        let vel = dynamics::psi_dot(y) * TICKS_PER_RAD;
        let out = self.cur.drive.period(&g, setpoint, pos, vel);
        self.cur.mode.iq = out.iq;
        self.cur.periods += 1;
        self.settle_mode()
    }
}
