//! The `wheelbot` command line: a whole run on an output grid, the
//! `simulate` command and its plot.

#[cfg(feature = "design")]
pub mod optimize;
pub mod plot;
pub mod run;
pub mod simulate;
