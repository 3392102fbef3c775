//! WheelPendulum: the wheelbot model as an FMI 2.0 Co-Simulation FMU.
//!
//! Built as a cdylib (the FMU's binary, exporting exactly the 34 FMI
//! functions of [`exports`]) and as an rlib, so that the packing tool and
//! the tests can use the same variable table and model description.
//!
//! Rooms: [`variables`] is the one table (the library's); [`model`] is the
//! FMI state machine and values in plain Rust; [`exports`] is the C shell
//! around it; [`state`] the serialized FMU state; [`model_description`] the
//! XML.

pub mod exports;
pub mod ffi_types;
mod hash;
pub mod hil;
pub mod instance;
pub mod logging;
pub mod model;
pub mod model_description;
mod registry;
pub mod state;
pub mod variables;
pub mod variables_page;

/// Live instances and FMU states of this library, as `(instances,
/// states)`: what a leak test counts (every fmi2Instantiate and state made
/// is here until it is freed, directly or with its instance).
pub fn live_objects() -> (usize, usize) {
    registry::counts()
}
