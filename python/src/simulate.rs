//! `wheelbot.simulate`: the run of `wheelbot simulate` (the library's
//! `cli::run::run` on the same grid), its outputs as columns.

use crate::errors::{err, Kind};
use crate::params::config_of;
use numpy::PyArrayMethods;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use wheelbot::cli::run;

/// The raw run: `{"names", "data" (columns x rows), "event", "summary"}`;
/// `wheelbot.simulate` wraps it in a `SimResult`.
#[pyfunction]
#[pyo3(signature = (params=None, reference=None, t_end=8.0, output_interval=1e-3))]
pub fn _simulate<'py>(
    py: Python<'py>,
    params: Option<&Bound<'py, PyAny>>,
    reference: Option<&Bound<'py, PyAny>>,
    t_end: f64,
    output_interval: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let mut cfg = config_of(params)?;
    cfg.reference = crate::reference::parse(reference)?;
    // The CLI's own limits on the grid, in this function's words.
    run::check_grid(output_interval, t_end).map_err(|e| {
        err(
            Kind::Input,
            e.replace("--t-end", "t_end")
                .replace("--dt", "output_interval"),
        )
    })?;
    let result = py
        .detach(|| {
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                run::run(cfg, output_interval, t_end)
            }))
            .map_err(crate::errors::panic_message)
        })
        .map_err(|m| err(Kind::Simulation, m))?
        .map_err(|e| match e {
            run::RunError::Setup(m) => err(Kind::Parameter, m),
            run::RunError::Step(e) => err(Kind::Simulation, e.to_string()),
        })?;
    let names = crate::core::output_names();
    let n = result.rows.len();
    let mut data = vec![0.0; names.len() * n];
    let mut row = [0.0; crate::core::N_OUT];
    let mut events = Vec::with_capacity(n);
    for (j, r) in result.rows.iter().enumerate() {
        crate::core::write_outputs(&r.outputs, &mut row);
        for (i, v) in row.iter().enumerate() {
            data[i * n + j] = *v;
        }
        events.push(r.event.map_or("", |e| e.name()));
    }
    let arr = numpy::PyArray1::from_vec(py, data).reshape([names.len(), n])?;
    let d = PyDict::new(py);
    d.set_item("names", names)?;
    d.set_item("data", arr)?;
    d.set_item("event", events)?;
    d.set_item(
        "summary",
        serde_json::to_string(&result.summary).expect("a summary serializes"),
    )?;
    Ok(d)
}
