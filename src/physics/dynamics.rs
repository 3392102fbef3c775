//! Equations of motion of the hoop–pendulum system (paper, eqs. for the
//! rolling and flight phases; restated in docs/src/model.md).
//!
//! The state is one vector for every phase so that a phase change is a change
//! of right-hand side, not of layout:
//! `[phi, theta, x, y, phi', theta', x', y', W, F]`, where `W = ∫ tau psi' dt`
//! is the motor work and `F = ∫ mu lambda_2 |v_c| dt` the work friction
//! dissipates while the wheel slips, integrated with the motion so that the
//! energy balance `T + V - W + F + (impact losses) = const` is a check on
//! the integration itself. (See `docs/src/contact.md` for the derivation
//! of the slip and impact equations.)

use super::params::Params;
use nalgebra::SVector;

/// Length of the state vector.
pub const N: usize = 10;
/// Components of the paper's model (the error norm of the paper-only model
/// runs over these, so that it gives the paper model's results unchanged).
pub const N_PAPER: usize = 9;
pub type State = SVector<f64, N>;

/// Indices into [`State`].
pub mod ix {
    pub const PHI: usize = 0;
    pub const THETA: usize = 1;
    pub const X: usize = 2;
    pub const Y: usize = 3;
    pub const PHI_D: usize = 4;
    pub const THETA_D: usize = 5;
    pub const X_D: usize = 6;
    pub const Y_D: usize = 7;
    pub const WORK: usize = 8;
    pub const FRICTION: usize = 9;
}

/// Interface names of the state components, in [`ix`] order (for messages).
pub const STATE_NAMES: [&str; N] = [
    "phi",
    "theta",
    "x",
    "y",
    "phi_dot",
    "theta_dot",
    "x_dot",
    "y_dot",
    "motor_work",
    "friction_loss",
];

/// Which set of constraints is active.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Contact {
    /// Rolling without slip: `x = R phi`, `y = 0`.
    Rolling,
    /// On the ground (`y = 0`), the contact point sliding: forward
    /// (`v_c = x' − R phi' > 0`) or backward; Coulomb friction `mu lambda_2`
    /// opposes it.
    Slipping { forward: bool },
    /// No contact.
    Flight,
}

impl Contact {
    /// The slip direction `sign(v_c)` while slipping.
    pub fn sigma(self) -> f64 {
        match self {
            Contact::Slipping { forward: true } => 1.0,
            Contact::Slipping { forward: false } => -1.0,
            _ => 0.0,
        }
    }
}

/// Generalised accelerations and constraint forces at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Accel {
    pub phi_dd: f64,
    pub theta_dd: f64,
    pub x_dd: f64,
    pub y_dd: f64,
    /// Friction force (paper's sign convention), 0 in flight.
    pub lambda_1: f64,
    /// Normal force, 0 in flight.
    pub lambda_2: f64,
    /// Power friction dissipates (W, >= 0): `mu lambda_2 |v_c|` while
    /// slipping, 0 otherwise.
    pub friction_power: f64,
}

/// Accelerations in the rolling phase for motor torque `tau` (on the pendulum).
///
/// Solves the paper's 2×2 system
/// `(I_o + m R²) phi'' − m_p l_p R cosθ theta'' = −tau − m_p l_p R theta'² sinθ`,
/// `−m_p l_p R cosθ phi'' + m_p l_p² theta'' = tau − m_p l_p g sinθ`
/// in closed form (its determinant is bounded away from zero because
/// `l_p < R`), then the constraint forces from the paper's expressions.
#[inline]
pub fn rolling(p: &Params, s: &State, tau: f64) -> Accel {
    let (sin, cos) = s[ix::THETA].sin_cos();
    rolling_sc(p, s, sin, cos, tau)
}

/// [`rolling`] with `(sin θ, cos θ)` given (the stepper evaluates several
/// functions of one state and computes them once).
#[inline(always)]
pub fn rolling_sc(p: &Params, s: &State, sin: f64, cos: f64, tau: f64) -> Accel {
    let td = s[ix::THETA_D];
    let m = p.m();
    let mpl = p.m_p * p.l_p;
    let m11 = p.i_o + m * p.r * p.r;
    let m12 = -mpl * p.r * cos;
    let m22 = mpl * p.l_p;
    let b1 = -tau - mpl * p.r * td * td * sin;
    let b2 = tau - mpl * p.g * sin;
    let det = m11 * m22 - m12 * m12;
    let phi_dd = (b1 * m22 - m12 * b2) / det;
    let theta_dd = (m11 * b2 - m12 * b1) / det;
    let lambda_1 = mpl * (-td * td * sin + theta_dd * cos) - m * p.r * phi_dd;
    let lambda_2 = mpl * (td * td * cos + theta_dd * sin) + m * p.g;
    Accel {
        phi_dd,
        theta_dd,
        x_dd: p.r * phi_dd,
        y_dd: 0.0,
        lambda_1,
        lambda_2,
        friction_power: 0.0,
    }
}

/// Accelerations in flight for motor torque `tau`.
///
/// The paper's four equations decouple: `phi'' = −tau / I_o`; eliminating
/// `x''` and `y''` from the pendulum equation leaves
/// `(m_o m_p / m) l_p² theta'' = tau` (the reduced mass about the common
/// centre of mass); `x''` and `y''` then follow from the last two equations.
#[inline]
pub fn flight(p: &Params, s: &State, tau: f64) -> Accel {
    let (sin, cos) = s[ix::THETA].sin_cos();
    flight_sc(p, s, sin, cos, tau)
}

/// [`flight`] with `(sin θ, cos θ)` given.
#[inline(always)]
pub fn flight_sc(p: &Params, s: &State, sin: f64, cos: f64, tau: f64) -> Accel {
    let td = s[ix::THETA_D];
    let m = p.m();
    let mpl = p.m_p * p.l_p;
    let theta_dd = tau * m / (p.m_o * p.m_p * p.l_p * p.l_p);
    Accel {
        phi_dd: -tau / p.i_o,
        theta_dd,
        x_dd: -mpl / m * (td * td * sin - theta_dd * cos),
        y_dd: -p.g - mpl / m * (td * td * cos + theta_dd * sin),
        lambda_1: 0.0,
        lambda_2: 0.0,
        friction_power: 0.0,
    }
}

/// Accelerations of the free robot with a force `(f_t, f_n)` (horizontal,
/// vertical) on the hoop at its contact point: the flight equations plus
/// `Jᵀ F`, `J = [[-R, 0, 1, 0], [0, 0, 0, 1]]`. In closed form (the
/// pendulum–hoop block solved by its Schur complement, `docs/src/contact.md`):
///
/// `phi'' = (−tau − R f_t) / I_o`,
/// `theta'' = tau m / (m_o m_p l_p²) + (cos θ f_t − sin θ f_n) / (m_o l_p)`,
/// `m x'' = f_t − m_p l_p θ'² sin θ + m_p l_p cos θ theta''`,
/// `m y'' = f_n − m g − m_p l_p θ'² cos θ − m_p l_p sin θ theta''`.
#[inline]
pub fn with_contact_force(p: &Params, s: &State, tau: f64, f_t: f64, f_n: f64) -> Accel {
    let (sin, cos) = s[ix::THETA].sin_cos();
    with_contact_force_sc(p, s, sin, cos, tau, f_t, f_n)
}

/// [`with_contact_force`] with `(sin θ, cos θ)` given.
#[inline]
pub fn with_contact_force_sc(
    p: &Params,
    s: &State,
    sin: f64,
    cos: f64,
    tau: f64,
    f_t: f64,
    f_n: f64,
) -> Accel {
    let td = s[ix::THETA_D];
    let m = p.m();
    let mpl = p.m_p * p.l_p;
    let theta_dd =
        tau * m / (p.m_o * p.m_p * p.l_p * p.l_p) + (cos * f_t - sin * f_n) / (p.m_o * p.l_p);
    Accel {
        phi_dd: (-tau - p.r * f_t) / p.i_o,
        theta_dd,
        x_dd: (f_t - mpl * td * td * sin + mpl * cos * theta_dd) / m,
        y_dd: (f_n - m * p.g - mpl * td * td * cos - mpl * sin * theta_dd) / m,
        lambda_1: -f_t,
        lambda_2: f_n,
        friction_power: 0.0,
    }
}

/// The denominator of the normal force while slipping in direction
/// `sigma`: `1 + (m_p/m_o)(sin²θ + mu sigma sinθ cosθ)`. At or below zero
/// the rigid contact problem has no unique solution (Painlevé's paradox).
#[inline]
pub fn slip_denominator(p: &Params, s: &State, sigma: f64) -> f64 {
    let (sin, cos) = s[ix::THETA].sin_cos();
    slip_denominator_sc(p, sin, cos, sigma)
}

/// [`slip_denominator`] with `(sin θ, cos θ)` given.
#[inline]
pub fn slip_denominator_sc(p: &Params, sin: f64, cos: f64, sigma: f64) -> f64 {
    1.0 + p.m_p / p.m_o * (sin * sin + p.mu * sigma * sin * cos)
}

/// Accelerations while slipping in direction `sigma = sign(v_c)`: on the
/// ground (`y'' = 0`), friction `f_t = −mu sigma lambda_2`. Requiring
/// `y'' = 0` in [`with_contact_force`] gives
/// `lambda_2 = (m g + m_p l_p θ'² cos θ + sin θ tau m / (m_o l_p)) / slip_denominator`.
#[inline]
pub fn slipping(p: &Params, s: &State, tau: f64, sigma: f64) -> Accel {
    let (sin, cos) = s[ix::THETA].sin_cos();
    slipping_sc(p, s, sin, cos, tau, sigma)
}

/// [`slipping`] with `(sin θ, cos θ)` given.
#[inline(always)]
pub fn slipping_sc(p: &Params, s: &State, sin: f64, cos: f64, tau: f64, sigma: f64) -> Accel {
    let td = s[ix::THETA_D];
    let m = p.m();
    let num = m * p.g + p.m_p * p.l_p * td * td * cos + sin * tau * m / (p.m_o * p.l_p);
    let lambda_2 = num / slip_denominator_sc(p, sin, cos, sigma);
    let f_t = -p.mu * sigma * lambda_2;
    let mut a = with_contact_force_sc(p, s, sin, cos, tau, f_t, lambda_2);
    a.y_dd = 0.0; // the constraint, exact (the closed form gives it to rounding)
    a.friction_power = -f_t * contact_velocity(p, s);
    a
}

/// Velocity of the hoop's contact point along the ground, `x' − R phi'`
/// (zero while rolling).
#[inline]
pub fn contact_velocity(p: &Params, s: &State) -> f64 {
    s[ix::X_D] - p.r * s[ix::PHI_D]
}

#[inline]
pub fn accel(p: &Params, contact: Contact, s: &State, tau: f64) -> Accel {
    let (sin, cos) = s[ix::THETA].sin_cos();
    accel_sc(p, contact, s, sin, cos, tau)
}

/// [`accel`] with `(sin θ, cos θ)` given.
#[inline(always)]
pub fn accel_sc(p: &Params, contact: Contact, s: &State, sin: f64, cos: f64, tau: f64) -> Accel {
    match contact {
        Contact::Rolling => rolling_sc(p, s, sin, cos, tau),
        Contact::Slipping { .. } => slipping_sc(p, s, sin, cos, tau, contact.sigma()),
        Contact::Flight => flight_sc(p, s, sin, cos, tau),
    }
}

/// The relative pendulum angle `psi = theta − phi` (the motor encoder's).
#[inline]
pub fn psi(s: &State) -> f64 {
    s[ix::THETA] - s[ix::PHI]
}

/// Relative pendulum rate `psi' = theta' − phi'` (what the encoder measures).
#[inline]
pub fn psi_dot(s: &State) -> f64 {
    s[ix::THETA_D] - s[ix::PHI_D]
}

/// Time derivative of the state.
#[inline]
pub fn derivative(s: &State, a: &Accel, tau: f64) -> State {
    State::from([
        s[ix::PHI_D],
        s[ix::THETA_D],
        s[ix::X_D],
        s[ix::Y_D],
        a.phi_dd,
        a.theta_dd,
        a.x_dd,
        a.y_dd,
        tau * psi_dot(s),
        a.friction_power,
    ])
}

/// Centre of mass `(x_c, y_c)`.
pub fn com(p: &Params, s: &State) -> (f64, f64) {
    let (sin, cos) = s[ix::THETA].sin_cos();
    com_sc(p, s, sin, cos)
}

/// [`com`] with `(sin θ, cos θ)` given.
#[inline]
pub fn com_sc(p: &Params, s: &State, sin: f64, cos: f64) -> (f64, f64) {
    let k = p.m_p / p.m() * p.l_p;
    (s[ix::X] - k * sin, s[ix::Y] - k * cos)
}

/// Velocity of the centre of mass.
pub fn com_velocity(p: &Params, s: &State) -> (f64, f64) {
    let (sin, cos) = s[ix::THETA].sin_cos();
    com_velocity_sc(p, s, sin, cos)
}

/// [`com_velocity`] with `(sin θ, cos θ)` given.
#[inline]
pub fn com_velocity_sc(p: &Params, s: &State, sin: f64, cos: f64) -> (f64, f64) {
    let k = p.m_p / p.m() * p.l_p;
    let td = s[ix::THETA_D];
    (s[ix::X_D] - k * cos * td, s[ix::Y_D] + k * sin * td)
}

/// Kinetic plus potential energy (paper's `T` and `V`), J.
pub fn energy(p: &Params, s: &State) -> f64 {
    let (sin, cos) = s[ix::THETA].sin_cos();
    energy_sc(p, s, sin, cos)
}

/// [`energy`] with `(sin θ, cos θ)` given.
#[inline]
pub fn energy_sc(p: &Params, s: &State, sin: f64, cos: f64) -> f64 {
    let (xd, yd, td, pd) = (s[ix::X_D], s[ix::Y_D], s[ix::THETA_D], s[ix::PHI_D]);
    let vpx = xd - p.l_p * td * cos;
    let vpy = yd + p.l_p * td * sin;
    let t = 0.5 * p.m_o * (xd * xd + yd * yd)
        + 0.5 * p.i_o * pd * pd
        + 0.5 * p.m_p * (vpx * vpx + vpy * vpy);
    let v = p.m_o * p.g * s[ix::Y] + p.m_p * p.g * (s[ix::Y] - p.l_p * cos);
    t + v
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix4, Vector4};

    fn state(theta: f64, phi_d: f64, theta_d: f64) -> State {
        let mut s = State::zeros();
        s[ix::THETA] = theta;
        s[ix::PHI] = 0.3;
        s[ix::PHI_D] = phi_d;
        s[ix::THETA_D] = theta_d;
        s
    }

    /// The closed forms satisfy the paper's equations as written (residuals
    /// of the unreduced systems, solved here by a general LU as a second method).
    #[test]
    fn closed_forms_solve_the_papers_equations() {
        let p = Params::default();
        let m = p.m();
        let mpl = p.m_p * p.l_p;
        for &(theta, pd, td, tau) in &[
            (0.4, 2.0, -3.0, 0.1),
            (2.9, -10.0, 40.0, -0.376),
            (-1.2, 0.0, 0.0, 0.2),
        ] {
            let s = state(theta, pd, td);
            let (sn, cs) = f64::sin_cos(theta);
            // Rolling: residuals of both equations.
            let a = rolling(&p, &s, tau);
            let r1 = (p.i_o + m * p.r * p.r) * a.phi_dd
                + mpl * p.r * (-a.theta_dd * cs + td * td * sn)
                + tau;
            let r2 = mpl * p.l_p * a.theta_dd + mpl * (-p.r * a.phi_dd * cs + p.g * sn) - tau;
            assert!(r1.abs() < 1e-12 && r2.abs() < 1e-12, "{r1} {r2}");
            // Flight: the 4×4 system [phi'', theta'', x'', y''] by LU.
            let mm = Matrix4::new(
                p.i_o,
                0.0,
                0.0,
                0.0,
                0.0,
                mpl * p.l_p,
                -mpl * cs,
                mpl * sn,
                0.0,
                -mpl * cs,
                m,
                0.0,
                0.0,
                mpl * sn,
                0.0,
                m,
            );
            let b = Vector4::new(
                -tau,
                tau - mpl * p.g * sn,
                -mpl * td * td * sn,
                -mpl * td * td * cs - m * p.g,
            );
            let q = mm.lu().solve(&b).unwrap();
            let f = flight(&p, &s, tau);
            for (got, want) in [f.phi_dd, f.theta_dd, f.x_dd, f.y_dd].iter().zip(q.iter()) {
                assert!(
                    (got - want).abs() < 1e-9 * (1.0 + want.abs()),
                    "{got} vs {want}"
                );
            }
        }
    }

    /// Newton for the whole system in contact: m y_c'' = lambda_2 − m g and
    /// m x_c'' = −lambda_1 (the paper's friction sign), with the centre-of-mass
    /// accelerations computed independently from the kinematics.
    #[test]
    fn constraint_forces_balance_the_centre_of_mass() {
        let p = Params::default();
        let m = p.m();
        let s = state(1.0, 5.0, -7.0);
        let a = rolling(&p, &s, 0.2);
        let k = p.m_p / m * p.l_p;
        let (sn, cs) = f64::sin_cos(1.0);
        let xc_dd = a.x_dd - k * (cs * a.theta_dd - sn * 49.0);
        let yc_dd = k * (sn * a.theta_dd + cs * 49.0);
        assert!((m * yc_dd - (a.lambda_2 - m * p.g)).abs() < 1e-12);
        assert!((m * xc_dd + a.lambda_1).abs() < 1e-12);
    }
}

/// Accelerations when the relative pendulum motion is prescribed (the
/// motor's measured motion drives the bodies, as in hardware in the loop):
/// the torque that gives `psi'' = psi_dd`, and the accelerations it causes.
/// Both phases are affine in the torque, so two evaluations determine it.
pub fn accel_for_relative(p: &Params, contact: Contact, s: &State, psi_dd: f64) -> (Accel, f64) {
    let rel = |a: &Accel| a.theta_dd - a.phi_dd;
    let a0 = accel(p, contact, s, 0.0);
    let a1 = accel(p, contact, s, 1.0);
    // d(psi'')/d(tau) > 0: torque on the pendulum speeds it up relative to
    // the hoop, whatever the configuration (the mass matrix is positive).
    let tau = (psi_dd - rel(&a0)) / (rel(&a1) - rel(&a0));
    (accel(p, contact, s, tau), tau)
}

#[cfg(test)]
mod relative_tests {
    use super::*;

    #[test]
    fn prescribed_relative_motion_inverts_the_torque() {
        let p = Params::default();
        let s = State::from([
            0.3,
            1.1,
            0.3 * p.r,
            0.0,
            2.0,
            -5.0,
            2.0 * p.r,
            0.0,
            0.0,
            0.0,
        ]);
        for contact in [Contact::Rolling, Contact::Flight] {
            for tau in [-0.3, 0.0, 0.2] {
                let a = accel(&p, contact, &s, tau);
                let (b, t) = accel_for_relative(&p, contact, &s, a.theta_dd - a.phi_dd);
                assert!((t - tau).abs() < 1e-12, "{contact:?}: {t} vs {tau}");
                assert!(
                    (b.phi_dd - a.phi_dd).abs() < 1e-9 && (b.lambda_2 - a.lambda_2).abs() < 1e-9
                );
            }
        }
    }
}
