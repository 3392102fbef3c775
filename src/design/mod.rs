//! The jump designer: which reference makes the robot jump highest or
//! farthest under its limits. [`family`] turns a parameter vector into a
//! reference table, [`objective`] scores a run of it, [`search`] is the
//! seeded, parallel CMA-ES that maximises the score, [`sweep`] runs a grid
//! or a Latin hypercube of model parameters.
//!
//! Behind the `design` feature (cmaes, rayon, indicatif), so that the FMU
//! and the HIL crates never compile those.

pub mod family;
pub mod objective;
pub mod search;
pub mod sweep;

pub use family::{Family, Parametrisation};
pub use objective::{evaluate, Evaluation, Objective, Term};
pub use search::{minimize, minimize_until, Generation, SearchOptions, SearchResult};
