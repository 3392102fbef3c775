//! wheelbot: the dynamics of a pendulum-driven rolling, jumping wheel robot
//! (the hoop–pendulum model of the paper, docs/src/model.md), behind a stepping API
//! shaped for co-simulation.
//!
//! Rooms: [`physics`] is the mechanics, [`control`] the torque and reference,
//! [`integrator`] the numerics, [`sim`] the hybrid stepper that puts them
//! together; [`cli`] is the `wheelbot` command. None of them knows FMI,
//! Zenoh or CAN; those layers sit on [`sim::Stepper`].

pub mod cli;
pub mod control;
#[cfg(feature = "design")]
pub mod design;
pub mod integrator;
pub mod physics;
pub mod sim;
pub mod text_file;
