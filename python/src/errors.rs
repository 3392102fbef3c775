//! The package's exceptions, raised from Rust. The classes are defined in
//! Python (`wheelbot/errors.py`), where one can derive from two bases
//! (`ParameterError` is a `WheelbotError` and a `ValueError`); this looks
//! them up there.

use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::PyType;

/// Which exception of `wheelbot.errors`.
#[derive(Debug, Clone, Copy)]
pub enum Kind {
    /// A parameter name or value (`ValueError`).
    Parameter,
    /// A reference: an unknown name, a bad table, an unreadable file.
    Reference,
    /// An argument's value: a shape, a NaN action, a step size, an index.
    Input,
    /// An argument's type: a dtype, an object that is no array.
    InputType,
    /// A state that `set_state` refuses.
    State,
    /// The model could not go on (non-finite state, contact, step size).
    Simulation,
    /// The step budget (`max_steps`) ran out inside a step.
    Budget,
    /// A step of a run that has ended (the paper's model at its landing).
    Ended,
}

impl Kind {
    fn class_name(self) -> &'static str {
        match self {
            Kind::Parameter => "ParameterError",
            Kind::Reference => "ReferenceTableError",
            Kind::Input => "InputError",
            Kind::InputType => "InputTypeError",
            Kind::State => "StateError",
            Kind::Simulation => "SimulationError",
            Kind::Budget => "StepBudgetError",
            Kind::Ended => "SimulationEnded",
        }
    }
}

static MODULE: PyOnceLock<Py<PyModule>> = PyOnceLock::new();

/// The exception `kind` with `msg`.
pub fn err(kind: Kind, msg: impl Into<String>) -> PyErr {
    let msg = msg.into();
    Python::attach(|py| {
        let class = MODULE
            .get_or_try_init(py, || py.import("wheelbot.errors").map(Bound::unbind))
            .and_then(|m| m.bind(py).getattr(kind.class_name()))
            .and_then(|c| c.cast_into::<PyType>().map_err(PyErr::from));
        match class {
            Ok(c) => PyErr::from_type(c, msg),
            // Only if wheelbot.errors cannot be imported (a broken install).
            Err(e) => e,
        }
    })
}

/// A panic inside the model, caught before it crosses into Python.
pub fn panic_message(p: Box<dyn std::any::Any + Send>) -> String {
    let what = p
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "(no message)".into());
    format!("internal error in the wheelbot model (please report it): {what}")
}
