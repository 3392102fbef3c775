//! The FMU's variables: the model's one table, `wheelbot::variables`
//! (value references, types, units, ranges, descriptions), from which the
//! getters and setters and modelDescription.xml are derived. It lives in
//! the library so that `--set`, the FMU and the Python package declare and
//! check the same names and ranges.

pub use wheelbot::variables::*;
