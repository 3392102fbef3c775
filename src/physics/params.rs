//! Physical parameters of the wheel–pendulum robot, with the paper's defaults
//! (see `MODEL.md`) and validation that names the offending field.

use serde::{Deserialize, Serialize};
use std::fmt;

/// Physical parameters. Field names on the wire (serde, FMI, Zenoh) are the
/// interface names: `m_o`, `m_p`, `R`, `l_p`, `I_o`, `g`, `k_p`, `tau_max`, `K_t`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Params {
    /// Hoop mass (kg).
    pub m_o: f64,
    /// Pendulum point mass (kg).
    pub m_p: f64,
    /// Hoop radius (m).
    #[serde(rename = "R")]
    pub r: f64,
    /// Pendulum arm length (m), strictly inside the hoop.
    pub l_p: f64,
    /// Hoop moment of inertia about its centre (kg m²).
    #[serde(rename = "I_o")]
    pub i_o: f64,
    /// Gravitational acceleration (m/s²).
    pub g: f64,
    /// Proportional gain of the `psi_dot` controller (N m s/rad).
    pub k_p: f64,
    /// Motor torque limit (N m), applied in every control mode.
    pub tau_max: f64,
    /// Motor torque constant (N m/A), `I_q = tau / K_t`.
    #[serde(rename = "K_t")]
    pub k_t: f64,
}

impl Default for Params {
    fn default() -> Self {
        let m_total = 0.600;
        let m_p = 0.125;
        let m_o = m_total - m_p;
        let r = 0.076;
        Params {
            m_o,
            m_p,
            r,
            l_p: 0.051,
            i_o: m_o * r * r,
            g: 9.81,
            k_p: 0.05,
            tau_max: 0.376,
            k_t: 60.0 / (2.0 * std::f64::consts::PI * 380.0),
        }
    }
}

/// A parameter value that fails validation; names the field and says why.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamError {
    pub field: String,
    pub reason: String,
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "parameter `{}`: {}", self.field, self.reason)
    }
}

impl std::error::Error for ParamError {}

fn err(field: &str, reason: impl Into<String>) -> ParamError {
    ParamError {
        field: field.to_string(),
        reason: reason.into(),
    }
}

impl Params {
    /// Interface names of all physical parameters, in table order.
    pub const NAMES: [&'static str; 9] = [
        "m_o", "m_p", "R", "l_p", "I_o", "g", "k_p", "tau_max", "K_t",
    ];

    /// Total mass `m = m_o + m_p`.
    pub fn m(&self) -> f64 {
        self.m_o + self.m_p
    }

    /// The value of a parameter by its interface name.
    pub fn get(&self, name: &str) -> Option<f64> {
        Some(match name {
            "m_o" => self.m_o,
            "m_p" => self.m_p,
            "R" => self.r,
            "l_p" => self.l_p,
            "I_o" => self.i_o,
            "g" => self.g,
            "k_p" => self.k_p,
            "tau_max" => self.tau_max,
            "K_t" => self.k_t,
            _ => return None,
        })
    }

    /// Sets a parameter by its interface name. Does not validate (a set of
    /// values is only meaningful together, e.g. `l_p < R`): call
    /// [`Params::validate`] once all are set.
    pub fn set(&mut self, name: &str, value: f64) -> Result<(), ParamError> {
        let slot = match name {
            "m_o" => &mut self.m_o,
            "m_p" => &mut self.m_p,
            "R" => &mut self.r,
            "l_p" => &mut self.l_p,
            "I_o" => &mut self.i_o,
            "g" => &mut self.g,
            "k_p" => &mut self.k_p,
            "tau_max" => &mut self.tau_max,
            "K_t" => &mut self.k_t,
            _ => return Err(err(name, "unknown parameter")),
        };
        *slot = value;
        Ok(())
    }

    /// Checks every field; the first bad one is named in the error.
    pub fn validate(&self) -> Result<(), ParamError> {
        for name in Self::NAMES {
            let v = self.get(name).expect("name from NAMES");
            if !v.is_finite() {
                return Err(err(name, format!("must be finite, got {v}")));
            }
        }
        let positive = [
            ("m_o", self.m_o),
            ("m_p", self.m_p),
            ("R", self.r),
            ("l_p", self.l_p),
            ("I_o", self.i_o),
            ("tau_max", self.tau_max),
            ("K_t", self.k_t),
        ];
        for (name, v) in positive {
            if v <= 0.0 {
                return Err(err(name, format!("must be positive, got {v}")));
            }
        }
        if self.g < 0.0 {
            return Err(err("g", format!("must not be negative, got {}", self.g)));
        }
        if self.k_p < 0.0 {
            return Err(err(
                "k_p",
                format!("must not be negative, got {}", self.k_p),
            ));
        }
        if self.l_p >= self.r {
            return Err(err(
                "l_p",
                format!(
                    "must be shorter than R = {} (the pendulum swings inside the hoop), got {}",
                    self.r, self.l_p
                ),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_match_the_paper() {
        let p = Params::default();
        p.validate().unwrap();
        assert!((p.m() - 0.6).abs() < 1e-15);
        // Thin hoop: I_o = m_o R^2.
        assert!((p.i_o - 2.7436e-3).abs() < 1e-7);
        assert!((p.k_t - 0.025130).abs() < 1e-6);
    }

    #[test]
    fn validation_names_the_bad_field() {
        let mut p = Params::default();
        p.set("l_p", 0.2).unwrap();
        assert_eq!(p.validate().unwrap_err().field, "l_p");
        let mut p = Params::default();
        p.set("m_p", -1.0).unwrap();
        assert_eq!(p.validate().unwrap_err().field, "m_p");
        let mut p = Params::default();
        p.set("K_t", f64::NAN).unwrap();
        assert_eq!(p.validate().unwrap_err().field, "K_t");
        assert_eq!(
            Params::default().set("nope", 1.0).unwrap_err().field,
            "nope"
        );
    }

    #[test]
    fn serde_uses_interface_names() {
        let json = serde_json::to_string(&Params::default()).unwrap();
        assert!(json.contains("\"R\"") && json.contains("\"K_t\"") && json.contains("\"I_o\""));
        let p: Params = serde_json::from_str(r#"{"R": 0.1}"#).unwrap();
        assert_eq!(p.r, 0.1);
        assert!(serde_json::from_str::<Params>(r#"{"r": 0.1}"#).is_err());
    }
}
