//! Time stepping of the hybrid model for co-simulation.

pub mod config;
mod continuation;
mod drive;
pub mod events;
pub mod memo;
mod modes;
pub mod outputs;
pub mod plant;
pub mod stepper;

pub use config::{Config, ContactModel, InitialState, Inputs};
pub use events::{Advance, Event, EventKind, Stats, StepError};
pub use modes::PAINLEVE_MARGIN;
pub use outputs::{Counters, Outputs, Phase};
pub use plant::{Measured, Plant, PlantError};
pub use stepper::Stepper;
