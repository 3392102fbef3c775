//! `wheelbot.Sim`: one simulator stepped from Python, as the FMU is.

use crate::arrays;
use crate::core::{failure_kind, failure_message, output_names, Action, Core, NOT_YET, N_OUT};
use crate::errors::{err, Kind};
use crate::params::{config_of, Params};
use numpy::{PyArray1, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};

/// One simulator of the robot, stepped by the caller: `step(action, h)`
/// sets the action (`psi_dot_ref`, or `tau_cmd` when `control_mode` = 0)
/// and advances `h` seconds, locating every event inside the step as the
/// FMU does; the same step sizes give the FMU's outputs bit for bit.
#[pyclass(module = "wheelbot._native", name = "Sim")]
#[derive(Clone)]
pub struct Sim {
    pub core: Core,
    /// The configuration it was made with (reset() starts it again).
    pub dt: f64,
}

/// What `__reduce__` gives pickle: the function and its arguments.
type Reduced<'py> = (Bound<'py, PyAny>, (Bound<'py, PyBytes>, f64));

fn type_name(x: &Bound<'_, PyAny>) -> String {
    x.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".into())
}

pub fn raise_step(f: &crate::core::StepFailure) -> PyErr {
    err(failure_kind(f), failure_message(f))
}

impl Sim {
    pub fn make(cfg: wheelbot::sim::Config, dt: f64) -> PyResult<Sim> {
        arrays::step_size(dt)?;
        let core = Core::new(cfg).map_err(|e| err(Kind::Parameter, e))?;
        Ok(Sim { core, dt })
    }

    fn check_action(&self, action: Option<f64>) -> PyResult<Option<f64>> {
        match (self.core.action(), action) {
            (Action::None, Some(_)) => Err(err(
                Kind::Input,
                "this Sim follows its reference: its action is None (give reference=None \
                 for a psi_dot_ref action)",
            )),
            (Action::None, None) => Ok(None),
            (a, None) => Err(err(
                Kind::Input,
                format!("step() needs an action: `{}`", a.name().unwrap_or("")),
            )),
            (a, Some(x)) => Ok(Some(arrays::action(a.name().unwrap_or(""), x)?)),
        }
    }
}

#[pymethods]
impl Sim {
    /// `Sim(params=None, reference=None, dt=0.01)`: at rest at t = 0.
    /// `reference=None` takes the action as `psi_dot_ref`; a built-in name,
    /// a knots array or a file makes the simulator follow it (no action).
    #[new]
    #[pyo3(signature = (params=None, reference=None, dt=0.01))]
    fn new(
        params: Option<&Bound<'_, PyAny>>,
        reference: Option<&Bound<'_, PyAny>>,
        dt: f64,
    ) -> PyResult<Sim> {
        let mut cfg = config_of(params)?;
        cfg.reference = crate::reference::parse(reference)?;
        Sim::make(cfg, dt)
    }

    /// Back to rest at t = 0, with the same parameters and reference.
    fn reset(&mut self) -> PyResult<()> {
        self.core =
            Core::new(self.core.stepper.config().clone()).map_err(|e| err(Kind::Parameter, e))?;
        Ok(())
    }

    /// Sets the action and advances `h` s (default: `dt`). Returns the
    /// outputs at the new time (`wheelbot.OUTPUTS` order), in `out` if given
    /// (a float64 array of that length). Bad arguments raise and change
    /// nothing; a model failure raises `SimulationError`.
    #[pyo3(signature = (action=None, h=None, out=None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: Option<&Bound<'py, PyAny>>,
        h: Option<&Bound<'py, PyAny>>,
        out: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let number = |x: Option<&Bound<'py, PyAny>>, what: &str| -> PyResult<Option<f64>> {
            match x.filter(|x| !x.is_none()) {
                None => Ok(None),
                Some(x) if x.is_instance_of::<pyo3::types::PyBool>() => Err(err(
                    Kind::InputType,
                    format!("{what}: expected a number, got a bool"),
                )),
                Some(x) => x.extract::<f64>().map(Some).map_err(|_| {
                    err(
                        Kind::InputType,
                        format!("{what}: expected a number, got {}", type_name(x)),
                    )
                }),
            }
        };
        let action = number(action, "action")?;
        let h = arrays::step_size(number(h, "h")?.unwrap_or(self.dt))?;
        let out = match out.filter(|o| !o.is_none()) {
            None => None,
            Some(o) => Some(o.cast::<PyArray1<f64>>().cloned().map_err(|_| {
                err(
                    Kind::InputType,
                    format!(
                        "out: expected a 1-D float64 numpy array, got {}",
                        type_name(o)
                    ),
                )
            })?),
        };
        let action = self.check_action(action)?;
        if let Some(o) = &out {
            if o.len() != N_OUT {
                return Err(err(
                    Kind::Input,
                    format!(
                        "out: expected {N_OUT} float64 values, got shape {:?}",
                        o.shape()
                    ),
                ));
            }
        }
        self.core
            .step_caught(action, h)
            .map_err(|f| raise_step(&f))?;
        let arr = match out {
            Some(o) => {
                let mut w = o
                    .try_readwrite()
                    .map_err(|e| err(Kind::Input, format!("out: {e}")))?;
                let s = w
                    .as_slice_mut()
                    .map_err(|e| err(Kind::Input, format!("out: {e}")))?;
                self.core.write(s);
                drop(w);
                o
            }
            None => {
                let mut row = [0.0; N_OUT];
                self.core.write(&mut row);
                PyArray1::from_slice(py, &row)
            }
        };
        Ok(arr)
    }

    /// The outputs now, by name.
    #[getter]
    fn outputs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let mut row = [0.0; N_OUT];
        self.core.write(&mut row);
        let d = PyDict::new(py);
        for (n, v) in output_names().into_iter().zip(row) {
            d.set_item(n, v)?;
        }
        Ok(d)
    }

    /// The master's clock (s): the sum of the steps (the landing time once
    /// the paper's model has ended).
    #[getter]
    fn time(&self) -> f64 {
        self.core.time
    }

    /// The default step (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.dt
    }

    /// The run has ended (contact_model = 0: at the first landing).
    #[getter]
    fn terminated(&self) -> bool {
        self.core.ended
    }

    /// `"psi_dot_ref"`, `"tau_cmd"` or `None` (the simulator follows its
    /// reference).
    #[getter]
    fn action_name(&self) -> Option<&'static str> {
        self.core.action().name()
    }

    /// First lift-off and first landing time (s), `None` until then.
    #[getter]
    fn liftoff_time(&self) -> Option<f64> {
        Some(self.core.liftoff_time).filter(|&t| t != NOT_YET)
    }

    #[getter]
    fn landing_time(&self) -> Option<f64> {
        Some(self.core.landing_time).filter(|&t| t != NOT_YET)
    }

    /// The flights so far: (first flight's apex, highest apex, landed
    /// flights' distance) in m, the apexes NaN before the first lift-off.
    /// What the Gymnasium rewards are increments of.
    #[getter]
    fn figures(&self) -> (f64, f64, f64) {
        let f = &self.core.figures;
        (f.first_apex, f.max_apex, f.distance)
    }

    /// Events the latest step located: `[(kind, time), ...]` in time order.
    #[getter]
    fn events(&self) -> Vec<(&'static str, f64)> {
        self.core
            .events
            .iter()
            .map(|(k, t)| (k.name(), *t))
            .collect()
    }

    /// The parameters (a `wheelbot.Params`).
    #[getter]
    fn params(&self) -> Params {
        let mut cfg = self.core.stepper.config().clone();
        cfg.reference = wheelbot::control::Reference::Input;
        Params { cfg }
    }

    /// The whole simulator as bytes (the library's saved-state format, the
    /// envelope of the FMU's serialized states).
    fn get_state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        Ok(PyBytes::new(py, &crate::state::encode(&self.core)?))
    }

    /// Restores a `get_state()` of a simulator with the same parameters and
    /// reference; anything else raises `StateError` and changes nothing.
    fn set_state(&mut self, state: &[u8]) -> PyResult<()> {
        let c = crate::state::decode(state)?;
        if c.stepper.config() != self.core.stepper.config() {
            return Err(err(
                Kind::State,
                "the state is of a simulator with other parameters or another reference \
                 (Sim.from_state() makes a simulator of its own)",
            ));
        }
        self.core = c;
        Ok(())
    }

    /// A simulator made from a `get_state()`, with its parameters.
    #[staticmethod]
    #[pyo3(signature = (state, dt=0.01))]
    fn from_state(state: &[u8], dt: f64) -> PyResult<Sim> {
        arrays::step_size(dt)?;
        Ok(Sim {
            core: crate::state::decode(state)?,
            dt,
        })
    }

    /// An independent copy that continues identically.
    fn copy(&self) -> Sim {
        self.clone()
    }

    fn __copy__(&self) -> Sim {
        self.clone()
    }

    fn __deepcopy__(&self, _memo: &Bound<'_, PyAny>) -> Sim {
        self.clone()
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Reduced<'py>> {
        let f = py.import("wheelbot._native")?.getattr("_sim_from_state")?;
        Ok((f, (self.get_state(py)?, self.dt)))
    }

    fn __repr__(&self) -> String {
        format!(
            "Sim(t={}, reference={}, action={}, terminated={})",
            self.core.time,
            crate::reference::describe(&self.core.stepper.config().reference),
            self.core.action().name().unwrap_or("None"),
            if self.core.ended { "True" } else { "False" }
        )
    }
}

/// Unpickling: `Sim.from_state(state, dt)`.
#[pyfunction]
pub fn _sim_from_state(state: &[u8], dt: f64) -> PyResult<Sim> {
    Sim::from_state(state, dt)
}
