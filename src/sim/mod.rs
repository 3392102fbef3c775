//! Time stepping of the hybrid model for co-simulation.

pub mod outputs;
pub mod plant;
pub mod stepper;

pub use outputs::{Outputs, Phase};
pub use plant::{Measured, Plant, PlantError};
pub use stepper::{Advance, Config, Event, EventKind, Inputs, Stats, StepError, Stepper};
