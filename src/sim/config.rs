//! What defines a run (parameters, reference, control, contact model,
//! integrator settings) and the inputs held over a communication step.

use crate::control::{ControlMode, Reference};
use crate::physics::params::{range, Range};
use crate::physics::{ParamError, Params};
use serde::{Deserialize, Serialize};

/// Which contact physics the run uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ContactModel {
    /// The paper's model exactly: rolling without slip, flight, and the run
    /// ends at the first landing (`contact_model = 0`).
    Paper,
    /// Slip with Coulomb friction, impacts with friction and restitution,
    /// bounces, repeated jumps; the run goes on (`contact_model = 1`).
    Full,
}

impl ContactModel {
    /// The interface's integer code.
    pub fn code(self) -> i32 {
        match self {
            ContactModel::Paper => 0,
            ContactModel::Full => 1,
        }
    }

    pub fn from_code(c: i32) -> Option<ContactModel> {
        match c {
            0 => Some(ContactModel::Paper),
            1 => Some(ContactModel::Full),
            _ => None,
        }
    }
}

/// Everything that defines a run; fixed once the stepper is built.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Config {
    pub params: Params,
    pub reference: Reference,
    pub control: ControlMode,
    pub contact: ContactModel,
    /// Relative tolerance of the integrator; the absolute tolerance is
    /// `rtol` in SI units of each state component.
    pub rtol: f64,
    /// Largest internal step (s). Bounds the step size where the dynamics
    /// are quiet (at rest the error estimate is 0 and the step would grow
    /// without end) and keeps the event search's samples close enough
    /// together to see a sign change of a switching function.
    pub h_max: f64,
    /// Most integrator step attempts (accepted or rejected) in one
    /// `advance`. When they run out, `advance` stops where it got to and
    /// says so (`Advance::complete` is false) instead of looping: a whole
    /// 8 s run of the vertical jump takes a few thousand.
    pub max_steps: u64,
}

/// Range of `rtol`: below 1e-14 the steps would be lost in rounding; above
/// 1e-2 events and energy are meaningless.
pub const RTOL_RANGE: Range = range("rtol", 1e-14, 1e-2);
/// Range of `h_max` (s).
pub const H_MAX_RANGE: Range = range("h_max", 1e-6, 1.0);
/// Range of `max_steps`: at the top, one `advance` may take about a
/// minute, which is as long as a bounded call should be allowed to take.
pub const MAX_STEPS_RANGE: (u64, u64) = (1, 100_000_000);

impl Default for Config {
    fn default() -> Self {
        Config {
            params: Params::default(),
            reference: Reference::Input,
            control: ControlMode::Proportional,
            contact: ContactModel::Full,
            rtol: 1e-9,
            h_max: 0.1,
            max_steps: 1_000_000,
        }
    }
}

impl Config {
    pub fn validate(&self) -> Result<(), ParamError> {
        self.params.validate()?;
        RTOL_RANGE.check(self.rtol)?;
        H_MAX_RANGE.check(self.h_max)?;
        let (lo, hi) = MAX_STEPS_RANGE;
        if !(lo..=hi).contains(&self.max_steps) {
            return Err(ParamError {
                field: "max_steps".into(),
                reason: format!("must be within [{lo}, {hi}], got {}", self.max_steps),
            });
        }
        Ok(())
    }
}

/// Inputs, held constant over a communication interval.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Inputs {
    /// Reference for `psi_dot` (rad/s), used when the reference is `Input`.
    pub psi_dot_ref: f64,
    /// Torque set-point (N m), used in torque mode.
    pub tau_cmd: f64,
    /// Prescribed `psi''` (rad/s²), used in `ControlMode::Relative`.
    #[serde(default)]
    pub psi_ddot: f64,
}

/// A state to start from other than rest (`Stepper::with_initial`). The
/// contact follows from it: in the air if `y > 0` (or leaving the ground,
/// `y = 0` with `y_dot > 0`), else on the ground, slipping if the contact
/// point moves (`x_dot != R phi_dot`, the full model only).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct InitialState {
    pub phi: f64,
    pub theta: f64,
    pub x: f64,
    pub y: f64,
    pub phi_dot: f64,
    pub theta_dot: f64,
    pub x_dot: f64,
    pub y_dot: f64,
}
