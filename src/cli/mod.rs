//! The `wheelbot` command line: a whole run on an output grid, the
//! `simulate` command and its plot.

pub mod animate;
#[cfg(feature = "design")]
pub mod optimize;
pub mod plot;
pub mod run;
pub mod simulate;
#[cfg(feature = "design")]
pub mod sweep;
