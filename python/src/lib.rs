//! `wheelbot._native`: the Python package's extension module, a thin layer
//! over the wheelbot library (no physics here: the stepper, the runs and
//! the checks are the library's, as the CLI's and the FMU's are).
//!
//! Rooms: [`params`] (Params by the variable table), [`reference`] (the
//! `reference=` argument), [`core`] (one simulator stepped as the FMU steps
//! it), [`sim`] (`Sim`), [`simulate`], [`batch`] and [`batch_sim`]
//! (`BatchSim`), [`parallel`] (rayon without the GIL, Ctrl-C), [`state`]
//! (saved states), [`arrays`] (argument checks), [`errors`].

mod arrays;
mod batch;
mod batch_sim;
mod core;
mod errors;
mod parallel;
mod params;
mod reference;
mod sim;
mod simulate;
mod state;

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use wheelbot::variables::{Causality, Range, VarType, VARIABLES};

/// The variable table: one dict per variable (name, value reference, type,
/// causality, unit, min, max, description), in modelDescription.xml order.
#[pyfunction]
fn variables<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
    let out = PyList::empty(py);
    for v in VARIABLES {
        let d = PyDict::new(py);
        d.set_item("name", v.name)?;
        d.set_item("value_reference", v.vr)?;
        d.set_item(
            "type",
            match v.ty {
                VarType::Real => "Real",
                VarType::Integer => "Integer",
                VarType::String => "String",
            },
        )?;
        d.set_item(
            "causality",
            match v.causality {
                Causality::Parameter => "parameter",
                Causality::Input => "input",
                Causality::Output => "output",
            },
        )?;
        d.set_item("unit", v.unit)?;
        match v.range {
            Some(Range::Real(lo, hi)) => {
                d.set_item("min", lo)?;
                d.set_item("max", hi)?;
            }
            Some(Range::Integer(lo, hi)) => {
                d.set_item("min", lo)?;
                d.set_item("max", hi)?;
            }
            None => {
                d.set_item("min", py.None())?;
                d.set_item("max", py.None())?;
            }
        }
        d.set_item("description", v.description)?;
        d.set_item("in_params", v.in_config())?;
        out.append(d)?;
    }
    Ok(out)
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<params::Params>()?;
    m.add_class::<sim::Sim>()?;
    m.add_class::<batch_sim::BatchSim>()?;
    m.add_function(wrap_pyfunction!(simulate::_simulate, m)?)?;
    m.add_function(wrap_pyfunction!(batch::batch, m)?)?;
    m.add_function(wrap_pyfunction!(variables, m)?)?;
    m.add_function(wrap_pyfunction!(params::_params_from_dict, m)?)?;
    m.add_function(wrap_pyfunction!(sim::_sim_from_state, m)?)?;
    m.add("OUTPUTS", core::output_names())?;
    m.add("REFERENCES", reference::NAMES.to_vec())?;
    m.add("PSI_DOT_MAX", wheelbot::design::family::DEFAULT_PSI_DOT_MAX)?;
    m.add("VERSION", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
