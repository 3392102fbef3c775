//! `wheelbot.batch`: many whole runs in parallel with the GIL released,
//! each one `wheelbot::design::evaluate`, the run that `cargo bench
//! --bench throughput` measures and `optimize` ranks (its flights equal
//! `simulate`'s), so that a batch goes as fast as the library does.

use crate::errors::{err, Kind};
use crate::parallel::{check_threads, map_interruptible};
use crate::params::{base, config_of, set_one, Params};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use wheelbot::cli::run::{check_grid, RunError};
use wheelbot::design::{evaluate, Evaluation, Objective};
use wheelbot::sim::Config;

/// The configurations of `params`: a `Params`, a sequence of them, or a
/// dict of columns (`{"mu": array of n, "e_n": 0.3}`: arrays of one length,
/// scalars for every row) over `base` (default: the defaults). A bad row
/// is named with its index.
pub fn configs(
    params: Option<&Bound<'_, PyAny>>,
    base_params: Option<&Bound<'_, PyAny>>,
    n_wanted: Option<usize>,
) -> PyResult<Vec<Config>> {
    let base_cfg = match base_params {
        Some(b) if !b.is_none() => config_of(Some(b))?,
        _ => base(),
    };
    let broadcast = |c: Config| -> PyResult<Vec<Config>> { Ok(vec![c; n_wanted.unwrap_or(1)]) };
    let Some(p) = params.filter(|p| !p.is_none()) else {
        return broadcast(base_cfg);
    };
    if let Ok(p) = p.cast::<Params>() {
        return broadcast(p.get().cfg.clone());
    }
    if let Ok(d) = p.cast::<PyDict>() {
        let mut n: Option<usize> = n_wanted;
        let mut cols: Vec<(String, Bound<'_, PyAny>, bool)> = Vec::new();
        for (k, v) in d.iter() {
            let name: String = k.extract().map_err(|_| {
                err(
                    Kind::InputType,
                    "params: the keys of a dict of columns are parameter names",
                )
            })?;
            let is_col = v.hasattr("__len__")? && !v.is_instance_of::<pyo3::types::PyString>();
            if is_col {
                let len = v.len()?;
                match n {
                    Some(m) if m != len => {
                        return Err(err(
                            Kind::Input,
                            format!(
                                "params[{name:?}]: {len} values, where {m} simulations are \
                                 asked for (every column has one value per simulation)"
                            ),
                        ))
                    }
                    _ => n = Some(len),
                }
            }
            cols.push((name, v, is_col));
        }
        let n = n.unwrap_or(1);
        let mut out = Vec::with_capacity(n);
        for i in 0..n {
            let mut c = base_cfg.clone();
            for (name, v, is_col) in &cols {
                let x = if *is_col { v.get_item(i)? } else { v.clone() };
                set_one(&mut c, name, &x).map_err(|e| prefix(e, i))?;
            }
            c.validate()
                .map_err(|e| err(Kind::Parameter, format!("params[{i}]: {e}")))?;
            out.push(c);
        }
        return Ok(out);
    }
    if p.is_instance_of::<PyList>() || p.is_instance_of::<PyTuple>() {
        let mut out = Vec::new();
        for (i, x) in p.try_iter()?.enumerate() {
            let x = x?;
            let c = x.cast::<Params>().map_err(|_| {
                err(
                    Kind::InputType,
                    format!("params[{i}]: expected a wheelbot.Params"),
                )
            })?;
            out.push(c.get().cfg.clone());
        }
        if let Some(m) = n_wanted.filter(|&m| m != out.len()) {
            return Err(err(
                Kind::Input,
                format!("params: {} Params for {m} simulations", out.len()),
            ));
        }
        return Ok(out);
    }
    Err(err(
        Kind::InputType,
        "params: expected a Params, a list of Params or a dict of parameter columns",
    ))
}

fn prefix(e: PyErr, i: usize) -> PyErr {
    Python::attach(|py| {
        let msg = e.value(py).to_string();
        let kind = if e.is_instance_of::<pyo3::exceptions::PyTypeError>(py) {
            Kind::InputType
        } else {
            Kind::Parameter
        };
        err(kind, format!("params[{i}]: {msg}"))
    })
}

/// The raw batch: a dict of columns; `wheelbot.batch` is this.
#[pyfunction]
#[pyo3(signature = (params=None, reference=None, t_end=8.0, dt=1e-3, objective="total-distance", threads=None, on_error="raise", base=None))]
#[allow(clippy::too_many_arguments)]
pub fn batch<'py>(
    py: Python<'py>,
    params: Option<&Bound<'py, PyAny>>,
    reference: Option<&Bound<'py, PyAny>>,
    t_end: f64,
    dt: f64,
    objective: &str,
    threads: Option<i64>,
    on_error: &str,
    base: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let threads = check_threads(threads)?;
    let raise = match on_error {
        "raise" => true,
        "nan" => false,
        _ => {
            return Err(err(
                Kind::Input,
                format!("on_error must be 'raise' or 'nan', got {on_error:?}"),
            ))
        }
    };
    let obj =
        Objective::parse(objective).map_err(|e| err(Kind::Input, format!("objective: {e}")))?;
    check_grid(dt, t_end).map_err(|e| {
        err(
            Kind::Input,
            e.replace("--t-end", "t_end").replace("--dt", "dt"),
        )
    })?;
    let reference = crate::reference::parse(reference)?;
    let mut cfgs = configs(params, base, None)?;
    for c in &mut cfgs {
        c.reference = reference.clone();
    }
    let runs: Vec<Result<Evaluation, String>> = map_interruptible(py, &cfgs, threads, |c| {
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            evaluate(c.clone(), &obj, dt, t_end)
        }))
        .map_err(crate::errors::panic_message)
        .and_then(|r| r.map_err(|e: RunError| e.to_string()))
    })?;
    if raise {
        if let Some((i, Err(m))) = runs.iter().enumerate().find(|(_, r)| r.is_err()) {
            return Err(err(
                Kind::Simulation,
                format!("run {i} failed: {m} (on_error='nan' records it and goes on)"),
            ));
        }
    }
    columns(py, &runs)
}

fn columns<'py>(
    py: Python<'py>,
    runs: &[Result<Evaluation, String>],
) -> PyResult<Bound<'py, PyDict>> {
    let n = runs.len();
    let nan = f64::NAN;
    let mut f: Vec<(&str, Vec<f64>)> = [
        "liftoff_time",
        "landing_time",
        "apex_y",
        "apex_body_lengths",
        "max_apex_body_lengths",
        "distance",
        "distance_body_lengths",
        "end_time",
        "score",
        "value",
    ]
    .into_iter()
    .map(|k| (k, Vec::with_capacity(n)))
    .collect();
    let mut jumps = Vec::with_capacity(n);
    let mut landings = Vec::with_capacity(n);
    let mut errors: Vec<Option<String>> = Vec::with_capacity(n);
    for r in runs {
        let vals: [f64; 10] = match r {
            Ok(e) => {
                let first = e.flights.first();
                let landed = e.flights.iter().filter_map(|f| f.distance);
                let landed_bl = e.flights.iter().filter_map(|f| f.distance_body_lengths);
                let any = e.flights.iter().any(|f| f.distance.is_some());
                jumps.push(e.flights.len() as i64);
                landings.push(
                    e.flights
                        .iter()
                        .filter(|f| f.landing_time.is_some())
                        .count() as i64,
                );
                errors.push(None);
                [
                    first.map_or(nan, |f| f.liftoff_time),
                    first.and_then(|f| f.landing_time).unwrap_or(nan),
                    first.map_or(nan, |f| f.apex_y),
                    first.map_or(nan, |f| f.apex_body_lengths),
                    e.flights
                        .iter()
                        .map(|f| f.apex_body_lengths)
                        .reduce(f64::max)
                        .unwrap_or(nan),
                    if any { landed.sum() } else { nan },
                    if any { landed_bl.sum() } else { nan },
                    e.end_time,
                    e.score,
                    e.value.unwrap_or(nan),
                ]
            }
            Err(m) => {
                jumps.push(-1);
                landings.push(-1);
                errors.push(Some(m.clone()));
                [nan; 10]
            }
        };
        for (c, v) in f.iter_mut().zip(vals) {
            c.1.push(v);
        }
    }
    let d = PyDict::new(py);
    for (k, v) in f {
        d.set_item(k, PyArray1::from_vec(py, v))?;
    }
    d.set_item("jumps", PyArray1::from_vec(py, jumps))?;
    d.set_item("landings", PyArray1::from_vec(py, landings))?;
    d.set_item("error", errors)?;
    Ok(d)
}
