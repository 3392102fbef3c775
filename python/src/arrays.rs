//! Arguments that are arrays: checked for type, shape and finiteness
//! before anything is touched.

use crate::errors::{err, Kind};
use numpy::{
    PyArrayDescrMethods, PyArrayDyn, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods,
};
use pyo3::prelude::*;

/// `obj` as a float64 array: a numpy array or anything `numpy.asarray`
/// takes, of a real numeric dtype (floats, integers; a bool, complex,
/// string or object array is refused, not cast).
pub fn float_array<'py>(
    obj: &Bound<'py, PyAny>,
    what: &str,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let py = obj.py();
    let np = py.import("numpy")?;
    let arr = match obj.cast::<PyUntypedArray>() {
        Ok(a) => a.clone(),
        Err(_) => np
            .call_method1("asarray", (obj,))
            .and_then(|a| a.cast_into::<PyUntypedArray>().map_err(PyErr::from))
            .map_err(|e| {
                err(
                    Kind::InputType,
                    format!("{what}: expected an array of numbers ({e})"),
                )
            })?,
    };
    let kind = arr.dtype().kind();
    if !matches!(kind, b'f' | b'i' | b'u') {
        return Err(err(
            Kind::InputType,
            format!(
                "{what}: expected an array of real numbers (float64), got dtype {}",
                arr.dtype()
            ),
        ));
    }
    let arr = if arr.dtype().is_equiv_to(&numpy::dtype::<f64>(py)) {
        arr.into_any()
    } else {
        arr.call_method1("astype", ("float64",))?
    };
    Ok(arr.cast_into::<PyArrayDyn<f64>>()?)
}

/// One finite number per simulator: an array of shape `(n,)`.
pub fn per_sim(obj: &Bound<'_, PyAny>, n: usize, what: &str) -> PyResult<Vec<f64>> {
    let a = float_array(obj, what)?;
    let shape = a.shape().to_vec();
    if shape != [n] {
        return Err(err(
            Kind::Input,
            format!("{what}: expected shape ({n},), one value per simulator, got {shape:?}"),
        ));
    }
    let v: Vec<f64> = a.readonly().as_array().iter().copied().collect();
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(err(
            Kind::Input,
            format!("{what}[{i}] must be finite, got {}", v[i]),
        ));
    }
    Ok(v)
}

/// A step size: finite and positive.
pub fn step_size(h: f64) -> PyResult<f64> {
    if h.is_finite() && h > 0.0 {
        Ok(h)
    } else {
        Err(err(
            Kind::Input,
            format!("step size h must be positive and finite, got {h}"),
        ))
    }
}

/// A finite action.
pub fn action(name: &str, x: f64) -> PyResult<f64> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(err(
            Kind::Input,
            format!("action `{name}` must be finite, got {x}"),
        ))
    }
}
