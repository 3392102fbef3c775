//! What the bridge checks itself before the FMU sees a request, from the
//! model description and the time the bridge reached: a value against its
//! variable (type, range of the type, the declared `min` and `max`), a
//! step against the communication point, the step size and the stop time.
//!
//! Why here and not left to the FMU: FMI 2.0 (2.1.3) makes fmi2Error the
//! end of the run ("the simulation cannot be continued with this FMU
//! instance"; only fmi2SetFMUstate of an earlier state, fmi2Reset or
//! fmi2FreeInstance), so a mistake the bridge can see must never reach the
//! FMU as a call it will refuse.

use crate::served::{Failure, Res};
use fmi_import::{ScalarVariable, ValueType};
use serde_json::Value;

/// The smallest step the bridge passes on, relative to `max(|t|, 1)`:
/// below it a step cannot advance time by a meaningful amount (an FMU's
/// integrator reports a step-size underflow, an fmi2Error, or time does
/// not move at all: `t + h == t`). 1e-12 s at t = 1 s is still a thousand
/// times finer than any sensible communication step.
pub const MIN_RELATIVE_STEP: f64 = 1e-12;

/// How far, relative to `max(|t|, 1)`, a step's `current_time` may be from
/// the time the bridge reached and still count as the same communication
/// point. FMI 2.0 asks for the master's time exactly; a master that
/// computes it as `n * h` rather than a running sum differs in the last
/// bits, which an FMU accepts (WheelPendulum allows the same 1e-9).
pub const COMMUNICATION_POINT_TOLERANCE: f64 = 1e-9;

/// A value checked against its variable's type, ready for the FMU.
#[derive(Debug, Clone, PartialEq)]
pub enum Typed {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(String),
}

/// A bound as a reader would write it: integers whole, tiny or huge
/// numbers with an exponent (`1e-9`, not `0.000000001`).
fn plain(x: f64) -> String {
    if x.fract() == 0.0 && x.abs() < 1e15 {
        format!("{}", x as i64)
    } else if x != 0.0 && !(1e-4..1e15).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// `value` as a value of `v` (its type, the range of the type, the
/// declared `min`/`max`), or why not.
pub fn typed_value(v: &ScalarVariable, value: &Value) -> Res<Typed> {
    let name = &v.name;
    let wrong = |want: &str| Failure::new(format!("`{name}` is {want}, got {value}"));
    let typed = match v.value_type {
        ValueType::Real => {
            let x = value
                .as_f64()
                .ok_or_else(|| wrong("a Real (a JSON number)"))?;
            if !x.is_finite() {
                return Err(wrong("a finite Real"));
            }
            Typed::Real(x)
        }
        ValueType::Integer | ValueType::Enumeration => {
            let i = value
                .as_i64()
                .and_then(|i| i32::try_from(i).ok())
                .ok_or_else(|| wrong("an Integer (a JSON integer within 32 bits)"))?;
            Typed::Integer(i)
        }
        ValueType::Boolean => Typed::Boolean(
            value
                .as_bool()
                .ok_or_else(|| wrong("a Boolean (true or false)"))?,
        ),
        ValueType::String => {
            let s = value.as_str().ok_or_else(|| wrong("a String"))?;
            if s.contains('\0') {
                return Err(wrong("a String without NUL characters"));
            }
            Typed::String(s.to_string())
        }
    };
    let x = match typed {
        Typed::Real(x) => x,
        Typed::Integer(i) => f64::from(i),
        _ => return Ok(typed),
    };
    let below = v.min.is_some_and(|lo| x < lo);
    let above = v.max.is_some_and(|hi| x > hi);
    if below || above {
        let bound = |b: Option<f64>, inf: &str| b.map_or(inf.to_string(), plain);
        return Err(Failure::new(format!(
            "`{name}` = {value} is outside its range [{}, {}] (its min and max in the model \
             description); nothing was set",
            bound(v.min, "-inf"),
            bound(v.max, "inf"),
        )));
    }
    Ok(typed)
}

/// Whether `t` is the communication point `now` (see
/// [`COMMUNICATION_POINT_TOLERANCE`]).
pub fn same_time(t: f64, now: f64) -> bool {
    (t - now).abs() <= COMMUNICATION_POINT_TOLERANCE * now.abs().max(1.0)
}

/// A step of `h` from `from`: finite, positive, and large enough to move
/// the clock.
pub fn check_step(from: f64, h: f64) -> Res<()> {
    if !(h.is_finite() && h > 0.0) {
        return Err(Failure::new(format!(
            "the step size must be positive and finite, got {h}"
        )));
    }
    let min = MIN_RELATIVE_STEP * from.abs().max(1.0);
    if h < min || from + h == from {
        return Err(Failure::new(format!(
            "the step size {h:e} is too small to advance time from t = {from} \
             (the least is {min:e}, {MIN_RELATIVE_STEP:e} of max(|t|, 1))"
        )));
    }
    Ok(())
}

/// A step that ends at `end` within the experiment's stop time (FMI 2.0:
/// computing past `stopTime` is an error of the FMU).
pub fn check_stop(end: f64, stop: Option<f64>) -> Res<()> {
    match stop {
        Some(stop) if end > stop && !same_time(end, stop) => Err(Failure::new(format!(
            "the step would end at t = {end}, after the stop time {stop} given to `init`"
        ))),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fmi_import::{Causality, Variability};
    use serde_json::json;

    fn var(ty: ValueType, min: Option<f64>, max: Option<f64>) -> ScalarVariable {
        ScalarVariable {
            name: "v".into(),
            value_reference: 1,
            description: None,
            causality: Causality::Parameter,
            variability: Variability::Fixed,
            initial: None,
            value_type: ty,
            unit: None,
            declared_type: None,
            start: None,
            min,
            max,
        }
    }

    #[test]
    fn values_outside_min_and_max_are_refused_with_the_range() {
        let r = var(ValueType::Real, Some(1e-9), Some(1e4));
        assert_eq!(typed_value(&r, &json!(0.2)).unwrap(), Typed::Real(0.2));
        let e = typed_value(&r, &json!(-1)).unwrap_err().message;
        assert!(e.contains("outside its range [1e-9, 10000]"), "{e}");
        assert!(typed_value(&r, &json!(1e4)).is_ok());
        let i = var(ValueType::Integer, Some(0.0), Some(2.0));
        let e = typed_value(&i, &json!(99)).unwrap_err().message;
        assert!(e.contains("[0, 2]"), "{e}");
        assert!(typed_value(&i, &json!(2)).is_ok());
        let open = var(ValueType::Real, None, Some(0.0));
        assert!(typed_value(&open, &json!(-1e300)).is_ok());
        assert!(typed_value(&open, &json!(1))
            .unwrap_err()
            .message
            .contains("-inf"));
    }

    #[test]
    fn communication_points_match_within_rounding_only() {
        assert!(same_time(0.1 + 0.2, 0.3));
        assert!(!same_time(5.0, 0.001));
        assert!(check_stop(1.0, Some(1.0)).is_ok());
        assert!(check_stop(1.0 + 1e-12, Some(1.0)).is_ok());
        assert!(check_stop(1.01, Some(1.0)).is_err());
        assert!(check_stop(1e9, None).is_ok());
    }
}
