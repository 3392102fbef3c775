//! Physical parameters of the wheel–pendulum robot, with the paper's defaults
//! (docs/src/model.md) and validation that names the offending field.

use crate::control::tinymovr_loop::TICKS_PER_RAD;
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
    /// Coulomb friction coefficient between hoop and floor (slip model).
    pub mu: f64,
    /// Normal coefficient of restitution at an impact (Stronge's,
    /// energetic), in [0, 1].
    pub e_n: f64,
    /// A landing whose rebound leaves the ground slower than this (m/s)
    /// ends in contact instead of another bounce: it ends a sequence of
    /// shrinking bounces in finite time.
    pub v_bounce: f64,
    /// The driver's velocity loop (`control_mode = 2`, see
    /// `control::tinymovr_loop`), in the driver's units: P gain, A per
    /// (tick/s); 8192 ticks per turn.
    pub vel_p_gain: f64,
    /// Its I gain, A per tick.
    pub vel_i_gain: f64,
    /// Its velocity limit, ticks/s.
    pub vel_limit: f64,
    /// Its current limit, A (`tau = K_t I_q`).
    pub iq_limit: f64,
    /// Its set-point ramp, ticks per 50 µs period (0: no ramp).
    pub vel_increment: f64,
    /// Its velocity observer's bandwidth, rad/s.
    pub observer_bw: f64,
}

impl Default for Params {
    fn default() -> Self {
        let m_total = 0.600;
        let m_p = 0.125;
        let m_o = m_total - m_p;
        let r = 0.076;
        let k_t = 60.0 / (2.0 * std::f64::consts::PI * 380.0);
        Params {
            m_o,
            m_p,
            r,
            l_p: 0.051,
            i_o: m_o * r * r,
            g: 9.81,
            k_p: 0.05,
            tau_max: 0.376,
            k_t,
            // A 3D-printed (PLA) hoop on a hard floor: see the README,
            // "Contact: slip and impacts", for where these come from.
            mu: 0.4,
            e_n: 0.5,
            v_bounce: 0.01,
            // The paper's proportional law in the driver's units,
            // k_p / K_t A/(rad/s) (1.53e-3 A/(tick/s)); the I gain puts the
            // PI's zero where the firmware's defaults put it
            // (Ki/Kv = 2e-4/8e-5 = 2.5 /s); the current limit is the
            // paper's torque limit; the velocity limit, the ramp and the
            // observer are the firmware's defaults.
            vel_p_gain: 0.05 / k_t / TICKS_PER_RAD,
            vel_i_gain: 2.5 * 0.05 / k_t / TICKS_PER_RAD,
            vel_limit: 300_000.0,
            iq_limit: 0.376 / k_t,
            vel_increment: 100.0,
            observer_bw: 350.0,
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
    pub const NAMES: [&'static str; 18] = [
        "m_o",
        "m_p",
        "R",
        "l_p",
        "I_o",
        "g",
        "k_p",
        "tau_max",
        "K_t",
        "mu",
        "e_n",
        "v_bounce",
        "vel_p_gain",
        "vel_i_gain",
        "vel_limit",
        "iq_limit",
        "vel_increment",
        "observer_bw",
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
            "mu" => self.mu,
            "e_n" => self.e_n,
            "v_bounce" => self.v_bounce,
            "vel_p_gain" => self.vel_p_gain,
            "vel_i_gain" => self.vel_i_gain,
            "vel_limit" => self.vel_limit,
            "iq_limit" => self.iq_limit,
            "vel_increment" => self.vel_increment,
            "observer_bw" => self.observer_bw,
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
            "mu" => &mut self.mu,
            "e_n" => &mut self.e_n,
            "v_bounce" => &mut self.v_bounce,
            "vel_p_gain" => &mut self.vel_p_gain,
            "vel_i_gain" => &mut self.vel_i_gain,
            "vel_limit" => &mut self.vel_limit,
            "iq_limit" => &mut self.iq_limit,
            "vel_increment" => &mut self.vel_increment,
            "observer_bw" => &mut self.observer_bw,
            _ => return Err(err(name, "unknown parameter")),
        };
        *slot = value;
        Ok(())
    }

    /// Checks every field against its range ([`RANGES`]) and the one
    /// relation between fields (`l_p < R`); the first bad one is named.
    pub fn validate(&self) -> Result<(), ParamError> {
        for r in &RANGES {
            let v = self.get(r.name).expect("range names are parameter names");
            r.check(v)?;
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

/// The range in which a value keeps the model meaningful, inclusive at
/// both ends. Declared as `min`/`max` in the FMU's model description (the
/// FMU's variable table takes these rows) and enforced by [`Params::validate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    pub name: &'static str,
    pub min: f64,
    pub max: f64,
}

impl Range {
    /// The value if it is finite and within the range, else an error naming it.
    pub fn check(&self, v: f64) -> Result<f64, ParamError> {
        if !v.is_finite() {
            return Err(err(self.name, format!("must be finite, got {v}")));
        }
        if !(self.min..=self.max).contains(&v) {
            return Err(err(
                self.name,
                format!("must be within [{:e}, {:e}], got {v}", self.min, self.max),
            ));
        }
        Ok(v)
    }
}

pub const fn range(name: &'static str, min: f64, max: f64) -> Range {
    Range { name, min, max }
}

/// Ranges of the physical parameters, in [`Params::NAMES`] order.
///
/// Masses, lengths and the inertia must be positive (a zero one makes the
/// mass matrix singular); the upper ends are far beyond any wheel robot
/// and keep every product in the equations well inside f64, so that a
/// typo (`g = 1e50`) is refused instead of integrated. `m_p` may be tiny:
/// the `m_p → 0` limit (a bare hoop) is a meaningful analytic check.
/// Gravity must be positive: the robot starts standing on the ground, and
/// with `g = 0` nothing presses it there (the normal force is exactly 0 at
/// rest, so the contact is neither holding nor lifting). A milli-g is
/// the floor. `k_p = 0` (motor idle) is meaningful, and so are a
/// frictionless floor (`mu = 0`) and a plastic impact (`e_n = 0`);
/// `e_n` above 1 would create energy. A bounce threshold of 0 would let
/// shrinking bounces go on for ever. The driver's loop takes what its
/// firmware's setters take: gains not negative, a current limit in
/// (0, 60) A (`I_HARD_LIMIT`), a positive velocity limit (the firmware
/// accepts one value above its 600 000 ticks/s hard limit; we stop at
/// 10⁷); an observer bandwidth below 4000 rad/s keeps the 20 kHz PLL's
/// discrete poles `(1 − bw Ts)` well inside the unit circle (bw Ts ≤ 0.2).
/// Its lower end, [`OBSERVER_BW_MIN`], is a PLL that tracks at all.
pub const RANGES: [Range; 18] = [
    range("m_o", 1e-6, 1e4),
    range("m_p", 1e-9, 1e4),
    range("R", 1e-3, 10.0),
    range("l_p", 1e-6, 10.0),
    range("I_o", 1e-12, 1e4),
    range("g", 1e-3, 1e3),
    range("k_p", 0.0, 1e3),
    range("tau_max", 1e-9, 1e4),
    range("K_t", 1e-6, 1e2),
    range("mu", 0.0, 10.0),
    range("e_n", 0.0, 1.0),
    range("v_bounce", 1e-6, 1.0),
    range("vel_p_gain", 0.0, 1.0),
    range("vel_i_gain", 0.0, 100.0),
    range("vel_limit", 1e-3, 1e7),
    range("iq_limit", 1e-6, 60.0),
    range("vel_increment", 0.0, 1e7),
    range("observer_bw", OBSERVER_BW_MIN, 4000.0),
];

/// The slowest velocity observer the model takes (rad/s). The PLL's
/// estimate lags the motion by `2/bw` under a steady acceleration, and
/// its transients decay as `e^(−bw t)`: at 10 rad/s that is 0.2 s, as
/// long as the paper's vertical jump holds −40 rad/s before its step to
/// 200 rad/s. Slower, the driver's loop acts on a velocity from before
/// the previous set-point, and the observer is slower than the loop it
/// feeds (the firmware's own default gains close that loop on this
/// pendulum at `K_t Kv / (m_p l_p²)` ≈ 8 rad/s): no driver is set up so,
/// and what the model computes then is no driver's loop. Towards 0 it is
/// a trap: at 1e-300 rad/s the PLL's gain `bw²` underflows to 0, the
/// estimate never moves, and the loop runs open (the red team's, issue
/// 10: the pendulum spun up and lifted the robot at 0.6 s).
pub const OBSERVER_BW_MIN: f64 = 10.0;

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
    fn ranges_follow_the_names_and_hold_the_defaults() {
        let p = Params::default();
        for (r, n) in RANGES.iter().zip(Params::NAMES) {
            assert_eq!(r.name, n);
            let v = p.get(n).unwrap();
            assert!(
                r.min <= v && v <= r.max,
                "default {n} = {v} outside its range"
            );
        }
    }

    #[test]
    fn absurd_values_are_refused_by_name() {
        for (name, v) in [
            ("observer_bw", 1e-300),
            ("observer_bw", 0.0),
            ("g", 1e50),
            ("g", -1.0),
            ("g", 0.0),
            ("m_o", 0.0),
            ("k_p", -0.1),
            ("K_t", 1e9),
        ] {
            let mut p = Params::default();
            p.set(name, v).unwrap();
            let e = p.validate().unwrap_err();
            assert_eq!(e.field, name, "{e}");
        }
        // The ends of a range are inside it.
        let mut p = Params::default();
        p.set("g", 1e-3).unwrap();
        p.set("k_p", 0.0).unwrap();
        p.validate().unwrap();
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
