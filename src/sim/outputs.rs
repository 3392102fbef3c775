//! What the stepper reports at a communication point or an event.

use crate::physics::{dynamics, dynamics::ix, Accel, Contact, Params, State};

/// Phase of the hybrid system, as the interface numbers it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Phase {
    Rolling = 0,
    Slipping = 1,
    Flight = 2,
}

impl From<Contact> for Phase {
    fn from(c: Contact) -> Phase {
        match c {
            Contact::Rolling => Phase::Rolling,
            Contact::Slipping { .. } => Phase::Slipping,
            Contact::Flight => Phase::Flight,
        }
    }
}

/// The discrete part of the hybrid state that outputs report.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Counters {
    /// Lift-offs so far (bounces included).
    pub jumps: u32,
    /// Landings (impacts) so far.
    pub landings: u32,
    /// Kinetic energy the impacts took (J, >= 0).
    pub impact_loss: f64,
}

/// Every output of the interface at one instant (SI units).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Outputs {
    pub time: f64,
    pub x: f64,
    pub y: f64,
    pub phi: f64,
    pub theta: f64,
    pub psi: f64,
    pub x_dot: f64,
    pub y_dot: f64,
    pub phi_dot: f64,
    pub theta_dot: f64,
    pub psi_dot: f64,
    pub x_com: f64,
    pub y_com: f64,
    pub tau: f64,
    #[serde(rename = "I_q")]
    pub i_q: f64,
    pub lambda_1: f64,
    pub lambda_2: f64,
    pub phase: Phase,
    pub jumps: u32,
    pub landings: u32,
    pub energy: f64,
    pub motor_work: f64,
    /// The `psi_dot` reference the controller tracked at this instant (from
    /// the input or the built-in profile; 0 in torque mode).
    pub psi_dot_target: f64,
    /// Contact-point velocity `x_dot − R phi_dot` on the ground (0 in flight).
    pub v_slip: f64,
    /// Work friction dissipated while slipping (J, >= 0).
    pub friction_loss: f64,
    /// Kinetic energy the impacts took (J, >= 0).
    pub impact_loss: f64,
}

impl Outputs {
    pub fn compute(
        p: &Params,
        time: f64,
        s: &State,
        contact: Contact,
        counters: Counters,
        tau: f64,
        psi_dot_target: f64,
    ) -> Outputs {
        // One sin θ, cos θ for the three functions of the state that read them.
        let (sin, cos) = s[ix::THETA].sin_cos();
        let a: Accel = dynamics::accel_sc(p, contact, s, sin, cos, tau);
        let (x_com, y_com) = dynamics::com_sc(p, s, sin, cos);
        Outputs {
            time,
            x: s[ix::X],
            y: s[ix::Y],
            phi: s[ix::PHI],
            theta: s[ix::THETA],
            psi: s[ix::THETA] - s[ix::PHI],
            x_dot: s[ix::X_D],
            y_dot: s[ix::Y_D],
            phi_dot: s[ix::PHI_D],
            theta_dot: s[ix::THETA_D],
            psi_dot: dynamics::psi_dot(s),
            x_com,
            y_com,
            tau,
            i_q: tau / p.k_t,
            lambda_1: a.lambda_1,
            lambda_2: a.lambda_2,
            phase: contact.into(),
            jumps: counters.jumps,
            landings: counters.landings,
            energy: dynamics::energy_sc(p, s, sin, cos),
            motor_work: s[ix::WORK],
            psi_dot_target,
            v_slip: if contact == Contact::Flight {
                0.0
            } else {
                dynamics::contact_velocity(p, s)
            },
            friction_loss: s[ix::FRICTION],
            impact_loss: counters.impact_loss,
        }
    }

    /// Names of the real-valued outputs, in [`Outputs::reals`] order.
    pub const REAL_NAMES: [&'static str; 22] = [
        "x",
        "y",
        "phi",
        "theta",
        "psi",
        "x_dot",
        "y_dot",
        "phi_dot",
        "theta_dot",
        "psi_dot",
        "x_com",
        "y_com",
        "tau",
        "I_q",
        "lambda_1",
        "lambda_2",
        "energy",
        "motor_work",
        "psi_dot_target",
        "v_slip",
        "friction_loss",
        "impact_loss",
    ];

    pub fn reals(&self) -> [f64; 22] {
        [
            self.x,
            self.y,
            self.phi,
            self.theta,
            self.psi,
            self.x_dot,
            self.y_dot,
            self.phi_dot,
            self.theta_dot,
            self.psi_dot,
            self.x_com,
            self.y_com,
            self.tau,
            self.i_q,
            self.lambda_1,
            self.lambda_2,
            self.energy,
            self.motor_work,
            self.psi_dot_target,
            self.v_slip,
            self.friction_loss,
            self.impact_loss,
        ]
    }

    /// A real-valued output by its interface name.
    pub fn real(&self, name: &str) -> Option<f64> {
        Self::REAL_NAMES
            .iter()
            .position(|n| *n == name)
            .map(|i| self.reals()[i])
    }

    /// The conserved total of the energy balance:
    /// `energy − motor_work + friction_loss + impact_loss`.
    pub fn energy_balance(&self) -> f64 {
        self.energy - self.motor_work + self.friction_loss + self.impact_loss
    }
}
