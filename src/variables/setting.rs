//! A run's configuration by the table's names: the one check of a value
//! (its type, and its declared range: the `min`/`max` of
//! modelDescription.xml) and the one way to put it into a [`Config`].
//! `wheelbot simulate --set`, the FMU's setters (the check) and the Python
//! package's `Params` all go through here, so that a value one of them
//! refuses the others refuse too, with the same range.
//!
//! Each value is checked on its own; the relations between values (`l_p <
//! R`) are [`Config::validate`]'s, once all are set.

use super::{by_name, Range, Slot, VarType, Variable, VARIABLES};
use crate::control::ControlMode;
use crate::sim::{Config, ContactModel};
use std::fmt;

/// A value of a Real or an Integer variable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value {
    Real(f64),
    /// Wide enough for any integer a user writes, so that one outside the
    /// range is refused as such (not wrapped into it).
    Integer(i64),
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Value::Real(x) => write!(f, "{x}"),
            Value::Integer(i) => write!(f, "{i}"),
        }
    }
}

/// Why a value was refused; names the variable.
#[derive(Debug, Clone, PartialEq)]
pub enum SetError {
    /// No variable has this name.
    Unknown(String),
    /// A variable of the table that is not part of a run's [`Config`]: an
    /// input, an output, the reference (a [`Config::reference`] of its own)
    /// or a hardware-in-the-loop setting.
    NotInConfig(&'static str),
    /// A Real given to an Integer variable, or the other way round.
    WrongType {
        name: &'static str,
        expected: VarType,
    },
    /// A Real without a declared range (an input) that is not finite.
    NotFinite { name: &'static str, value: f64 },
    /// Outside the declared range (for a Real: or not finite).
    OutOfRange {
        name: &'static str,
        value: Value,
        range: Range,
    },
}

impl SetError {
    /// The variable's name.
    pub fn name(&self) -> &str {
        match self {
            SetError::Unknown(n) => n,
            SetError::NotInConfig(n) => n,
            SetError::WrongType { name, .. }
            | SetError::NotFinite { name, .. }
            | SetError::OutOfRange { name, .. } => name,
        }
    }

    /// What is wrong with the value, without the name: "must be within
    /// [0e0, 1e1], got 12" (Reals' ends in shortest exponent form, as
    /// `--set` has always written them), or for a coded Integer the codes:
    /// "0 (the paper's) or 1 (slip and impacts), got 5".
    pub fn reason(&self) -> String {
        match self {
            SetError::Unknown(_) => "unknown parameter".into(),
            SetError::NotInConfig(_) => {
                "not a parameter of a run's configuration (an input, an output, the \
                 reference or a hardware-in-the-loop setting)"
                    .into()
            }
            SetError::WrongType { expected, .. } => match expected {
                VarType::Integer => "is an Integer: give a whole number".into(),
                VarType::Real => "is a Real: give a number".into(),
                VarType::String => "is a String".into(),
            },
            SetError::NotFinite { value, .. } => format!("must be finite, got {value}"),
            SetError::OutOfRange { name, value, range } => match (codes(name), range) {
                (Some(c), _) => format!("{c}, got {value}"),
                (None, Range::Real(lo, hi)) => {
                    format!("must be within [{lo:e}, {hi:e}], got {value}")
                }
                (None, Range::Integer(lo, hi)) => {
                    format!("must be within [{lo}, {hi}], got {value}")
                }
            },
        }
    }
}

impl fmt::Display for SetError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "parameter `{}`: {}", self.name(), self.reason())
    }
}

impl std::error::Error for SetError {}

/// What the codes of an Integer setting mean, for messages.
fn codes(name: &str) -> Option<&'static str> {
    match name {
        "contact_model" => Some("0 (the paper's) or 1 (slip and impacts)"),
        "control_mode" => Some("0 (torque), 1 (proportional) or 2 (the driver's velocity loop)"),
        _ => None,
    }
}

impl Variable {
    /// The value if it has this variable's type and lies within its
    /// declared range (a Real without a range: if it is finite). The FMU's
    /// fmi2SetReal/fmi2SetInteger and [`Config::set`] check by this.
    pub fn check(&self, value: Value) -> Result<Value, SetError> {
        let out = |range| SetError::OutOfRange {
            name: self.name,
            value,
            range,
        };
        match (self.ty, value) {
            (VarType::Real, Value::Real(x)) => match self.range {
                Some(r @ Range::Real(lo, hi)) if !(x.is_finite() && (lo..=hi).contains(&x)) => {
                    Err(out(r))
                }
                None if !x.is_finite() => Err(SetError::NotFinite {
                    name: self.name,
                    value: x,
                }),
                _ => Ok(value),
            },
            (VarType::Integer, Value::Integer(i)) => match self.range {
                Some(r @ Range::Integer(lo, hi))
                    if !(i64::from(lo)..=i64::from(hi)).contains(&i) =>
                {
                    Err(out(r))
                }
                _ => Ok(value),
            },
            (expected, _) => Err(SetError::WrongType {
                name: self.name,
                expected,
            }),
        }
    }

    /// A parameter of a run's [`Config`]: a physical one, the integrator's
    /// (`rtol`, `h_max`, `max_steps`), `contact_model` or `control_mode`.
    pub fn in_config(&self) -> bool {
        matches!(
            self.slot,
            Slot::Param
                | Slot::Rtol
                | Slot::HMax
                | Slot::MaxSteps
                | Slot::ContactModel
                | Slot::ControlMode
        )
    }
}

/// The variables [`Config::set`] takes, in table order.
pub fn config_variables() -> impl Iterator<Item = &'static Variable> {
    VARIABLES.iter().filter(|v| v.in_config())
}

impl Config {
    /// Sets the parameter `name` (a [`config_variables`] name) after
    /// checking its type and range; on an error nothing changes. Does not
    /// check the relations between parameters: call [`Config::validate`]
    /// once all are set.
    pub fn set(&mut self, name: &str, value: Value) -> Result<(), SetError> {
        let v = by_name(name).ok_or_else(|| SetError::Unknown(name.to_string()))?;
        if !v.in_config() {
            return Err(SetError::NotInConfig(v.name));
        }
        match (v.slot, v.check(value)?) {
            (Slot::Param, Value::Real(x)) => self
                .params
                .set(v.name, x)
                .expect("table parameters are Params'"),
            (Slot::Rtol, Value::Real(x)) => self.rtol = x,
            (Slot::HMax, Value::Real(x)) => self.h_max = x,
            // Within their ranges (checked): each code is a variant, and
            // max_steps is positive.
            (Slot::MaxSteps, Value::Integer(i)) => self.max_steps = i as u64,
            (Slot::ContactModel, Value::Integer(i)) => {
                self.contact = ContactModel::from_code(i as i32).expect("in range")
            }
            (Slot::ControlMode, Value::Integer(i)) => {
                self.control = ControlMode::from_code(i as i32).expect("in range")
            }
            _ => unreachable!("check() matched the type to the slot"),
        }
        Ok(())
    }

    /// The value of the parameter `name` (`None`: not a
    /// [`config_variables`] name). The control mode of hardware in the
    /// loop (`Relative`) has no code of the table and reads as `None`.
    pub fn get(&self, name: &str) -> Option<Value> {
        let v = by_name(name).filter(|v| v.in_config())?;
        Some(match v.slot {
            Slot::Param => Value::Real(self.params.get(v.name)?),
            Slot::Rtol => Value::Real(self.rtol),
            Slot::HMax => Value::Real(self.h_max),
            Slot::MaxSteps => Value::Integer(i64::try_from(self.max_steps).ok()?),
            Slot::ContactModel => Value::Integer(self.contact.code().into()),
            Slot::ControlMode => Value::Integer(self.control.code()?.into()),
            _ => return None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_config_name_reads_back_what_was_set() {
        let mut cfg = Config::default();
        for v in config_variables() {
            let x = match (v.range, cfg.get(v.name).unwrap()) {
                // The top of each range differs from the default (the
                // defaults lie inside).
                (Some(Range::Real(_, hi)), Value::Real(_)) => Value::Real(hi),
                (Some(Range::Integer(lo, _)), Value::Integer(_)) => Value::Integer(lo.into()),
                other => panic!("{}: {other:?}", v.name),
            };
            cfg.set(v.name, x).unwrap();
            assert_eq!(cfg.get(v.name), Some(x), "{}", v.name);
        }
    }

    #[test]
    fn refusals_name_the_variable_and_change_nothing() {
        let mut cfg = Config::default();
        let before = cfg.clone();
        for (name, value, reason) in [
            (
                "mu",
                Value::Real(-0.1),
                "must be within [0e0, 1e1], got -0.1",
            ),
            (
                "mu",
                Value::Real(f64::NAN),
                "must be within [0e0, 1e1], got NaN",
            ),
            (
                "rtol",
                Value::Real(1.0),
                "must be within [1e-14, 1e-2], got 1",
            ),
            (
                "contact_model",
                Value::Integer(2),
                "0 (the paper's) or 1 (slip and impacts), got 2",
            ),
            (
                "max_steps",
                Value::Integer(0),
                "must be within [1, 100000000], got 0",
            ),
            (
                "control_mode",
                Value::Real(1.0),
                "is an Integer: give a whole number",
            ),
            ("m_o", Value::Integer(1), "is a Real: give a number"),
            ("nope", Value::Real(1.0), "unknown parameter"),
        ] {
            let e = cfg.set(name, value).unwrap_err();
            assert_eq!(e.name(), name);
            assert_eq!(e.reason(), reason, "{name}");
        }
        for name in ["reference", "x", "psi_dot_ref", "hil_node", "hil_interface"] {
            assert_eq!(
                cfg.set(name, Value::Integer(1)),
                Err(SetError::NotInConfig(by_name(name).unwrap().name))
            );
        }
        assert_eq!(cfg, before);
    }

    #[test]
    fn ends_of_ranges_are_inside() {
        let mut cfg = Config::default();
        cfg.set("g", Value::Real(1e-3)).unwrap();
        cfg.set("k_p", Value::Real(0.0)).unwrap();
        cfg.set("max_steps", Value::Integer(100_000_000)).unwrap();
        cfg.validate().unwrap();
    }
}
