//! The `wheelbot` command line: a whole run on an output grid, the
//! `simulate` command and its plot, `compare` (a HIL run against the
//! simulation of the driver's loop).

pub mod animate;
pub mod compare;
#[cfg(feature = "design")]
pub mod interrupt;
#[cfg(feature = "design")]
pub mod optimize;
pub mod outputs;
pub mod plot;
pub mod run;
pub mod simulate;
#[cfg(feature = "design")]
pub mod sweep;
