//! What the stepper reports: events, the result of an `advance`, errors,
//! work counters.

use super::outputs::Outputs;
use serde::{Deserialize, Serialize};
use std::fmt;

/// A discrete event of the hybrid system.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum EventKind {
    /// The normal force reached zero: the robot leaves the ground.
    Liftoff,
    /// Highest point of the hoop centre in a flight (`y_dot = 0`).
    Apex,
    /// The hoop reaches the ground (outputs just before the impact).
    Landing,
    /// After an impact the hoop leaves the ground again (outputs just
    /// after the impact): a flight that begins with a rebound.
    Bounce,
    /// After an impact the hoop stays on the ground (outputs just after).
    Touchdown,
    /// Rolling ends: the friction rolling needs leaves the cone `mu lambda_2`.
    SlipStart,
    /// Slipping ends: the contact point stops and the friction needed to
    /// roll is inside the cone.
    Stick,
    /// The contact point stops and slides the other way.
    SlipReversal,
}

impl EventKind {
    /// The name in CSV files and logs.
    pub fn name(self) -> &'static str {
        match self {
            EventKind::Liftoff => "liftoff",
            EventKind::Apex => "apex",
            EventKind::Landing => "landing",
            EventKind::Bounce => "bounce",
            EventKind::Touchdown => "touchdown",
            EventKind::SlipStart => "slip_start",
            EventKind::Stick => "stick",
            EventKind::SlipReversal => "slip_reversal",
        }
    }

    /// A flight begins here.
    pub fn begins_flight(self) -> bool {
        matches!(self, EventKind::Liftoff | EventKind::Bounce)
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Event {
    pub kind: EventKind,
    pub outputs: Outputs,
}

/// Why `advance` refused to run or could not go on. Nothing was changed.
#[derive(Debug, Clone, PartialEq)]
pub enum StepError {
    BadStepSize(f64),
    /// `t + h` rounds to `t` (or overflows): the clock cannot move.
    StepTooSmall {
        h: f64,
        t: f64,
    },
    BadInput(&'static str, f64),
    Terminated(f64),
    /// The integrator could not meet the tolerance (step size underflow).
    StepSizeUnderflow(f64),
    /// A state component or its derivative became NaN or infinite at `t`
    /// and no smaller step avoided it: the model has left the range where
    /// its equations mean anything.
    NonFinite {
        quantity: String,
        t: f64,
    },
    /// The rigid contact problem has no unique solution here (Painlevé's
    /// paradox while slipping, or an impact jam): any number returned
    /// would be wrong, so the run stops and says why.
    Contact {
        what: String,
        t: f64,
    },
    /// A run that needs every step complete (`Stepper::run_until`, the
    /// CLI) spent `max_steps` attempts in one `advance` and stopped at `t`.
    Budget {
        t: f64,
        max_steps: u64,
    },
}

impl fmt::Display for StepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StepError::BadStepSize(h) => {
                write!(f, "communication step must be positive and finite, got {h}")
            }
            StepError::StepTooSmall { h, t } => write!(
                f,
                "communication step {h} s is too small to move the clock from t = {t} s"
            ),
            StepError::BadInput(n, v) => write!(f, "input `{n}` must be finite, got {v}"),
            StepError::Budget { t, max_steps } => write!(
                f,
                "max_steps = {max_steps} integrator steps ran out at t = {t} s (dynamics too \
                 stiff for these parameters, or raise max_steps)"
            ),
            StepError::Terminated(t) => write!(f, "the run ended at the landing at t = {t} s"),
            StepError::StepSizeUnderflow(t) => write!(f, "step size underflow at t = {t} s"),
            StepError::NonFinite { quantity, t } => {
                write!(f, "{quantity} became non-finite at t = {t} s")
            }
            StepError::Contact { what, t } => write!(f, "at t = {t} s: {what}"),
        }
    }
}

impl std::error::Error for StepError {}

/// What one `advance` did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Advance {
    /// The new communication time (the landing time if the run ended inside).
    pub time: f64,
    /// The run ended (the paper's model: the first landing) at `time`.
    pub terminated: bool,
    /// The whole interval was covered. False when `Config::max_steps` ran
    /// out: then `time` is the last point the integrator reached (a
    /// consistent state, with outputs there), short of the target.
    pub complete: bool,
}

/// Work counters, for benchmarks and logs.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Stats {
    pub accepted: u64,
    pub rejected: u64,
    pub rhs_evals: u64,
    pub events: u64,
}
