//! The robot's mechanics only: parameters, equations of motion, energy.
//! Nothing here knows about FMI, Zenoh, CAN or files.

pub mod dynamics;
pub mod flight_arc;
pub mod impact;
pub mod params;

pub use dynamics::{Accel, Contact, State};
pub use params::{ParamError, Params};
