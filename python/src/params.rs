//! `wheelbot.Params`: a run's parameters by the variable table's names,
//! checked by the library (`Config::set`, then `Config::validate`): the
//! same checks, ranges and messages as `wheelbot simulate --set`.

use crate::errors::{err, Kind};
use pyo3::exceptions::PyAttributeError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyTuple};
use wheelbot::sim::Config;
use wheelbot::variables::{by_name, config_variables, SetError, Value, VarType};

/// The parameters of a run: every parameter of the variable table by its
/// FMI name (`Params.names()`), the paper's defaults unless given.
/// Immutable; `replace()` makes a changed copy.
#[pyclass(module = "wheelbot._native", name = "Params", frozen)]
#[derive(Clone)]
pub struct Params {
    /// The reference is not a parameter: it stays `Input` here and is set
    /// where a run is made (`simulate(reference=...)`).
    pub cfg: Config,
}

/// `simulate`'s configuration before any setting: the paper's
/// proportional controller, the full contact model (as the CLI's).
pub fn base() -> Config {
    Config::default()
}

fn known() -> String {
    config_variables()
        .map(|v| v.name)
        .collect::<Vec<_>>()
        .join(", ")
}

/// Sets `name` to the Python value `v` in `cfg`, by the table's type.
pub fn set_one(cfg: &mut Config, name: &str, v: &Bound<'_, PyAny>) -> PyResult<()> {
    let var = by_name(name).filter(|v| v.in_config());
    let Some(var) = var else {
        let msg = match name {
            "reference" | "reference_file" => format!(
                "`{name}` is not a Params field: the reference is the `reference=` argument \
                 of simulate, Sim, batch and BatchSim"
            ),
            _ if by_name(name).is_some() => format!(
                "`{name}` is not a parameter of a run (an input, an output or a \
                 hardware-in-the-loop setting); parameters: {}",
                known()
            ),
            _ => format!("unknown parameter `{name}`; known: {}", known()),
        };
        return Err(err(Kind::Parameter, msg));
    };
    let wrong = |want: &str| {
        let r = v.repr().map(|r| r.to_string()).unwrap_or_default();
        err(
            Kind::Parameter,
            format!("parameter `{name}`: {want}, got {r}"),
        )
    };
    let value = if v.is_instance_of::<PyBool>() {
        return Err(wrong(match var.ty {
            VarType::Integer => "is an Integer: give a whole number (not a bool)",
            _ => "is a Real: give a number (not a bool)",
        }));
    } else if var.ty == VarType::Integer {
        if v.is_instance_of::<PyFloat>() {
            return Err(wrong("is an Integer: give a whole number"));
        }
        Value::Integer(
            v.extract::<i64>()
                .map_err(|_| wrong("is an Integer: give a whole number"))?,
        )
    } else {
        Value::Real(
            v.extract::<f64>()
                .map_err(|_| wrong("is a Real: give a number"))?,
        )
    };
    cfg.set(name, value).map_err(|e| match e {
        SetError::OutOfRange { .. } => err(Kind::Parameter, e.to_string()),
        e => err(Kind::Parameter, e.to_string()),
    })
}

/// `cfg` with the keyword arguments applied and the whole checked.
pub fn with_kwargs(mut cfg: Config, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Config> {
    if let Some(kw) = kwargs {
        for (k, v) in kw.iter() {
            let name: String = k.extract()?;
            set_one(&mut cfg, &name, &v)?;
        }
    }
    cfg.validate()
        .map_err(|e| err(Kind::Parameter, e.to_string()))?;
    Ok(cfg)
}

fn to_py(py: Python<'_>, v: Value) -> PyResult<Py<PyAny>> {
    Ok(match v {
        Value::Real(x) => x.into_pyobject(py)?.into_any().unbind(),
        Value::Integer(i) => i.into_pyobject(py)?.into_any().unbind(),
    })
}

fn repr_value(v: Value) -> String {
    match v {
        // Rust's shortest round-trip form reads back in Python as the same
        // float (1e-9, 0.6, 300000.0).
        Value::Real(x) => format!("{x:?}"),
        Value::Integer(i) => i.to_string(),
    }
}

impl Params {
    pub fn values(&self) -> Vec<(&'static str, Value)> {
        config_variables()
            .map(|v| (v.name, self.cfg.get(v.name).expect("a config name")))
            .collect()
    }
}

#[pymethods]
impl Params {
    /// `Params(mu=0.6, e_n=0.3)`: the defaults with these changed. Raises
    /// `ParameterError` (a `ValueError`) naming the parameter, the value
    /// and the allowed range, as `wheelbot simulate --set` does.
    #[new]
    #[pyo3(signature = (**kwargs))]
    fn new(kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Params> {
        Ok(Params {
            cfg: with_kwargs(base(), kwargs)?,
        })
    }

    /// A copy with these parameters changed (checked as in `Params(...)`).
    #[pyo3(signature = (**kwargs))]
    fn replace(&self, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Params> {
        Ok(Params {
            cfg: with_kwargs(self.cfg.clone(), kwargs)?,
        })
    }

    /// Every parameter by name, in the variable table's order.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (n, v) in self.values() {
            d.set_item(n, to_py(py, v)?)?;
        }
        Ok(d)
    }

    /// The parameter names, in the variable table's order.
    #[staticmethod]
    fn names<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        PyTuple::new(py, config_variables().map(|v| v.name).collect::<Vec<_>>())
    }

    fn __getattr__(&self, py: Python<'_>, name: &str) -> PyResult<Py<PyAny>> {
        match self.cfg.get(name) {
            Some(v) => to_py(py, v),
            None => Err(PyAttributeError::new_err(format!(
                "Params has no parameter `{name}`; known: {}",
                known()
            ))),
        }
    }

    fn __dir__(&self) -> Vec<&'static str> {
        let mut d: Vec<&'static str> = config_variables().map(|v| v.name).collect();
        d.extend(["replace", "to_dict", "names"]);
        d
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<Params>()
            .is_ok_and(|o| o.get().cfg == self.cfg)
    }

    fn __hash__(&self) -> u64 {
        let mut h = wheelbot::fnv::Fnv64::default();
        for (_, v) in self.values() {
            match v {
                Value::Real(x) => h.update(&(x + 0.0).to_bits().to_le_bytes()),
                Value::Integer(i) => h.update(&i.to_le_bytes()),
            };
        }
        h.finish()
    }

    /// `Params(mu=0.6, e_n=0.3)`: the parameters that differ from the
    /// defaults (`eval` gives back an equal `Params`).
    fn __repr__(&self) -> String {
        let d = Params { cfg: base() };
        let changed: Vec<String> = self
            .values()
            .into_iter()
            .zip(d.values())
            .filter(|((_, a), (_, b))| a != b)
            .map(|((n, v), _)| format!("{n}={}", repr_value(v)))
            .collect();
        format!("Params({})", changed.join(", "))
    }

    fn __reduce__<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, PyDict>,))> {
        let f = py
            .import("wheelbot._native")?
            .getattr("_params_from_dict")?;
        Ok((f, (self.to_dict(py)?,)))
    }
}

/// Unpickling: `Params(**d)`.
#[pyfunction]
pub fn _params_from_dict(d: &Bound<'_, PyDict>) -> PyResult<Params> {
    Ok(Params {
        cfg: with_kwargs(base(), Some(d))?,
    })
}

/// `params` argument: `None` (the defaults) or a `Params`.
pub fn config_of(params: Option<&Bound<'_, PyAny>>) -> PyResult<Config> {
    match params.filter(|p| !p.is_none()) {
        None => Ok(base()),
        Some(p) => p
            .cast::<Params>()
            .map(|p| p.get().cfg.clone())
            .map_err(|_| {
                err(
                    Kind::InputType,
                    format!(
                        "params: expected a wheelbot.Params, got {}",
                        p.get_type()
                            .name()
                            .map(|n| n.to_string())
                            .unwrap_or_default()
                    ),
                )
            }),
    }
}
