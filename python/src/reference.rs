//! The `reference=` argument: a built-in name, a table of knots, a file.

use crate::errors::{err, Kind};
use numpy::{PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyString;
use wheelbot::control::{Profile, Reference, Table};

/// The names of the built-in references.
pub const NAMES: [&str; 3] = ["vertical-jump", "horizontal-jump", "input"];

/// `None` (the input), `"vertical-jump"`, `"horizontal-jump"`, `"input"`,
/// an (n, 2) array of `(t, psi_dot_ref)` knots (linear between them, a
/// repeated time a step: what `--reference-file` reads), or a path to such
/// a CSV file (a `str` that is not a name, or an `os.PathLike`).
pub fn parse(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Reference> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(Reference::Input);
    };
    let py = obj.py();
    if let Ok(s) = obj.cast::<PyString>() {
        let s: String = s.extract()?;
        return Ok(match s.as_str() {
            "vertical-jump" => Reference::Profile(Profile::VerticalJump),
            "horizontal-jump" => Reference::Profile(Profile::HorizontalJump),
            "input" => Reference::Input,
            _ => from_file(&s)?,
        });
    }
    let os = py.import("os")?;
    if obj.is_instance(&os.getattr("PathLike")?)? {
        let p: String = os.call_method1("fspath", (obj,))?.extract()?;
        return from_file(&p);
    }
    let arr = crate::arrays::float_array(obj, "reference")?;
    let a = arr.readonly();
    let shape = a.shape().to_vec();
    if shape.len() != 2 || shape[1] != 2 || shape[0] == 0 {
        return Err(err(
            Kind::Reference,
            format!(
                "reference: a table of knots is an (n, 2) array of (t, psi_dot_ref) rows, got shape {shape:?}"
            ),
        ));
    }
    let v = a.as_array();
    let rows: Vec<(f64, f64)> = v.rows().into_iter().map(|r| (r[0], r[1])).collect();
    Table::new(rows)
        .map(Reference::Table)
        .map_err(|e| err(Kind::Reference, format!("reference table: {e}")))
}

fn from_file(path: &str) -> PyResult<Reference> {
    Table::read_file(std::path::Path::new(path))
        .map(Reference::Table)
        .map_err(|e| {
            err(
                Kind::Reference,
                format!(
                    "reference `{path}`: {e} (a reference is one of {} or a CSV file of \
                     time,psi_dot_ref rows)",
                    NAMES.join(", ")
                ),
            )
        })
}

/// A short description, for reprs.
pub fn describe(r: &Reference) -> String {
    match r {
        Reference::Input => "'input'".into(),
        Reference::Profile(Profile::VerticalJump) => "'vertical-jump'".into(),
        Reference::Profile(Profile::HorizontalJump) => "'horizontal-jump'".into(),
        Reference::Table(t) => format!("<table of {} knots>", t.rows().len()),
    }
}
