//! The one plant interface the FMU, the bridge and hardware in the loop sit
//! on: inputs held over a communication step, `advance(h)`, outputs after
//! it. The simulation ([`Stepper`]) is one plant; the HIL plant (the real
//! motor driver with the bodies computed from its measured motion) is
//! another.

use super::{Advance, Inputs, Outputs, StepError, Stepper};
use std::fmt;

/// Which outputs come from a measurement rather than the model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct Measured {
    /// `psi`, `psi_dot`, `I_q` and `tau` (from the driver's estimates).
    pub motor: bool,
}

#[derive(Debug, Clone, PartialEq)]
pub enum PlantError {
    Step(StepError),
    /// The hardware failed (the driver is in IDLE).
    Hardware(String),
}

impl fmt::Display for PlantError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PlantError::Step(e) => e.fmt(f),
            PlantError::Hardware(e) => write!(f, "hardware: {e}"),
        }
    }
}

impl std::error::Error for PlantError {}

impl From<StepError> for PlantError {
    fn from(e: StepError) -> Self {
        PlantError::Step(e)
    }
}

pub trait Plant {
    fn set_inputs(&mut self, inputs: Inputs) -> Result<(), PlantError>;
    fn advance(&mut self, h: f64) -> Result<Advance, PlantError>;
    fn outputs(&self) -> Outputs;
    fn time(&self) -> f64;
    fn terminated(&self) -> bool;
    fn measured(&self) -> Measured;
}

impl Plant for Stepper {
    fn set_inputs(&mut self, inputs: Inputs) -> Result<(), PlantError> {
        Ok(Stepper::set_inputs(self, inputs)?)
    }
    fn advance(&mut self, h: f64) -> Result<Advance, PlantError> {
        Ok(Stepper::advance(self, h)?)
    }
    fn outputs(&self) -> Outputs {
        Stepper::outputs(self)
    }
    fn time(&self) -> f64 {
        Stepper::time(self)
    }
    fn terminated(&self) -> bool {
        Stepper::terminated(self)
    }
    fn measured(&self) -> Measured {
        Measured::default()
    }
}
