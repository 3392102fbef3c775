//! wheelbot: the dynamics of a pendulum-driven rolling, jumping wheel robot
//! (the hoop–pendulum model of the paper, docs/src/model.md), behind a stepping API
//! shaped for co-simulation.
//!
//! Rooms: [`physics`] is the mechanics, [`control`] the torque and reference,
//! [`integrator`] the numerics, [`sim`] the hybrid stepper that puts them
//! together; [`cli`] is the `wheelbot` command. None of them knows FMI,
//! Zenoh or CAN; those layers sit on [`sim::Stepper`]. [`variables`] is the
//! one table of the model's variables (names, units, ranges) that every face
//! declares and validates by.

pub mod cli;
pub mod control;
#[cfg(feature = "design")]
pub mod design;
pub mod driver_limits;
pub mod fnv;
pub mod integrator;
pub mod physics;
pub mod saved_state;
pub mod sim;
pub mod text_file;
pub mod variables;
