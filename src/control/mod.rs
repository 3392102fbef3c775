//! Motor control: where the torque comes from, and the reference profiles.

pub mod reference;
pub mod tinymovr_loop;

pub use reference::{Profile, Reference, Segment, Table, TableError};

/// How the motor torque is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum ControlMode {
    /// `tau = clamp(tau_cmd)`: the input is the torque set-point.
    Torque,
    /// The paper's controller: `tau = clamp(k_p (psi_dot_ref − psi_dot))`.
    Proportional,
    /// The relative motion is prescribed: `psi'' = psi_ddot` (an input), and
    /// the torque is whatever gives it. Hardware in the loop drives the
    /// bodies this way with the motor's measured motion (no torque limit:
    /// the real motor had its own).
    Relative,
    /// The driver's velocity mode (`control_mode = 2`): the Tinymovr's
    /// 20 kHz PI cascade ([`tinymovr_loop`]) on `psi_dot` towards the
    /// reference, `tau = K_t I_q`, the current held over each 50 µs period.
    Velocity,
}

impl ControlMode {
    /// The interface's integer code (`control_mode`); `Relative` has none
    /// (HIL-internal).
    pub fn code(self) -> Option<i32> {
        match self {
            ControlMode::Torque => Some(0),
            ControlMode::Proportional => Some(1),
            ControlMode::Velocity => Some(2),
            ControlMode::Relative => None,
        }
    }

    pub fn from_code(c: i32) -> Option<ControlMode> {
        match c {
            0 => Some(ControlMode::Torque),
            1 => Some(ControlMode::Proportional),
            2 => Some(ControlMode::Velocity),
            _ => None,
        }
    }
}

/// Which side of the torque limit the controller is on. Part of the hybrid
/// state: inside one mode the torque is smooth, so the integrator never steps
/// across a saturation kink (entering and leaving are located as events).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Saturation {
    Free,
    Upper,
    Lower,
}

impl Saturation {
    /// The mode an unclamped torque `u` belongs to.
    pub fn of(u: f64, tau_max: f64) -> Saturation {
        if u > tau_max {
            Saturation::Upper
        } else if u < -tau_max {
            Saturation::Lower
        } else {
            Saturation::Free
        }
    }

    /// Torque in this mode (the clamp, without its kink).
    #[inline]
    pub fn apply(self, u: f64, tau_max: f64) -> f64 {
        match self {
            Saturation::Free => u,
            Saturation::Upper => tau_max,
            Saturation::Lower => -tau_max,
        }
    }

    /// Switching function: positive while `u` stays in this mode; its zero is
    /// the saturation event.
    #[inline]
    pub fn margin(self, u: f64, tau_max: f64) -> f64 {
        match self {
            Saturation::Free => tau_max - u.abs(),
            Saturation::Upper => u - tau_max,
            Saturation::Lower => -tau_max - u,
        }
    }
}
