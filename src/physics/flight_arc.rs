//! The flight phase in closed form.
//!
//! In flight the equations of [`super::dynamics::flight`] decouple: the
//! torque alone drives both angles (`phi'' = −tau / I_o`,
//! `theta'' = c tau` with `c = m / (m_o m_p l_p²)`), and the hoop centre is
//! the ballistic centre of mass plus the pendulum's offset,
//! `x = X_c(t) + k sin θ`, `y = Y_c(t) + k cos θ` with `k = m_p l_p / m`
//! (differentiate twice: these are the flight equations' `x''` and `y''`).
//! So when the torque over an interval is known as a function of time, the
//! motion is known exactly. Every control law of the model gives, over one
//! step, a torque of the form `tau(τ) = a + b e^{−λτ}`:
//!
//! - a held torque (torque mode, the driver's current over one period of
//!   its loop, the saturated proportional law, a prescribed `psi''`): `b = 0`;
//! - the unsaturated proportional law `tau = k_p (r(t) − psi')` on a
//!   reference segment of slope `s`: in flight `psi'' = tau / J` with
//!   `1/J = c + 1/I_o`, so the tracking error obeys a linear first-order
//!   equation and `tau(τ) = J s + (tau_0 − J s) e^{−λτ}`, `λ = k_p / J`.
//!
//! With `I1 = ∫tau` and `I2 = ∫∫tau` in closed form the angles follow, and
//! the motor work `W = ∫ tau psi' = psi'_0 I1 + I1² / (2J)` (because
//! `psi' = psi'_0 + I1 / J`). The arc is exact up to rounding: the
//! integrator needs no step-size control in flight, only event sampling
//! (the hoop's height oscillates with the pendulum's turn).

use super::dynamics::{ix, State};
use super::params::Params;
use serde::{Deserialize, Serialize};

/// `tau(τ) = a + b e^{−λτ}` over an arc, `τ` the time since its start.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ArcTorque {
    pub a: f64,
    pub b: f64,
    pub lambda: f64,
}

impl ArcTorque {
    /// A torque held constant.
    pub fn held(tau: f64) -> ArcTorque {
        ArcTorque {
            a: tau,
            b: 0.0,
            lambda: 0.0,
        }
    }

    /// The unsaturated proportional law `k_p (r − psi')` from `tau0` at the
    /// arc's start, on a reference of slope `slope`.
    pub fn proportional(p: &Params, tau0: f64, slope: f64) -> ArcTorque {
        let j = relative_inertia(p);
        ArcTorque {
            a: j * slope,
            b: tau0 - j * slope,
            lambda: p.k_p / j,
        }
    }

    pub fn at(&self, tau: f64) -> f64 {
        if self.b == 0.0 {
            self.a
        } else {
            self.a + self.b * (-self.lambda * tau).exp()
        }
    }

    /// `(∫₀^τ tau, ∫₀^τ ∫₀^s tau)`.
    #[inline]
    fn integrals(&self, tau: f64) -> (f64, f64) {
        let (mut i1, mut i2) = (self.a * tau, 0.5 * self.a * tau * tau);
        if self.b != 0.0 {
            let (f1, f2) = phi12(self.lambda * tau);
            i1 += self.b * tau * f1;
            i2 += self.b * tau * tau * f2;
        }
        (i1, i2)
    }

    /// An upper bound of `|tau|` over the arc.
    pub fn bound(&self) -> f64 {
        self.a.abs() + self.b.abs()
    }

    pub fn is_finite(&self) -> bool {
        self.a.is_finite() && self.b.is_finite() && self.lambda.is_finite() && self.lambda >= 0.0
    }
}

/// `((1 − e^{−x}) / x, (x − 1 + e^{−x}) / x²)`: `(1, 1/2)` at 0. The
/// second by its series below 0.01, where the difference would lose digits
/// (the truncation error there is under 1e-14).
#[inline]
fn phi12(x: f64) -> (f64, f64) {
    if x == 0.0 {
        return (1.0, 0.5);
    }
    let em1 = (-x).exp_m1();
    let f2 = if x.abs() < 0.01 {
        1.0 / 2.0 - x * (1.0 / 6.0 - x * (1.0 / 24.0 - x * (1.0 / 120.0 - x / 720.0)))
    } else {
        (x + em1) / (x * x)
    };
    (-em1 / x, f2)
}

/// `c = m / (m_o m_p l_p²)`: `theta'' = c tau` in flight.
fn theta_gain(p: &Params) -> f64 {
    p.m() / (p.m_o * p.m_p * p.l_p * p.l_p)
}

/// `J` with `psi'' = tau / J` in flight: `1/J = c + 1/I_o`.
pub fn relative_inertia(p: &Params) -> f64 {
    1.0 / (theta_gain(p) + 1.0 / p.i_o)
}

/// The exact flight from `y0` at `t0` under `torque`, valid on
/// `[t0, t0 + h]` (the step it served; the formula holds beyond).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FlightArc {
    pub t0: f64,
    pub h: f64,
    pub y0: State,
    pub torque: ArcTorque,
}

/// What the flight's switching functions read: the hoop centre's height
/// and vertical velocity, and the two angular rates (the motor's
/// `psi' = theta' − phi'`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightSample {
    pub y: f64,
    pub y_dot: f64,
    pub phi_dot: f64,
    pub theta_dot: f64,
}

impl FlightSample {
    /// `base` with the sampled components in place: a state for the
    /// flight's switching functions, which read only these (the stepper's
    /// tests check that they give what the whole state gives).
    pub fn into_state(self, base: &State) -> State {
        let mut s = *base;
        s[ix::Y] = self.y;
        s[ix::Y_D] = self.y_dot;
        s[ix::PHI_D] = self.phi_dot;
        s[ix::THETA_D] = self.theta_dot;
        s
    }
}

impl FlightArc {
    pub fn new(t0: f64, h: f64, y0: State, torque: ArcTorque) -> FlightArc {
        FlightArc { t0, h, y0, torque }
    }

    pub fn t1(&self) -> f64 {
        self.t0 + self.h
    }

    /// The arc with its constants worked out, for evaluating it often.
    #[inline]
    pub fn prepare(&self, p: &Params) -> ArcEval {
        let s = &self.y0;
        let k = p.m_p * p.l_p / p.m();
        let (sin0, cos0) = s[ix::THETA].sin_cos();
        // The centre of mass, `(x, y) − k (sin θ, cos θ)`, moves ballistically.
        let vx_c = s[ix::X_D] - k * cos0 * s[ix::THETA_D];
        let vy_c = s[ix::Y_D] + k * sin0 * s[ix::THETA_D];
        ArcEval {
            arc: *self,
            k,
            c: theta_gain(p),
            inv_io: 1.0 / p.i_o,
            inv_j: 1.0 / relative_inertia(p),
            g: p.g,
            x_c: s[ix::X] - k * sin0,
            y_c: s[ix::Y] - k * cos0,
            vx_c,
            vy_c,
        }
    }

    /// The state at `t`.
    pub fn eval(&self, p: &Params, t: f64) -> State {
        self.prepare(p).eval(t)
    }

    /// A bound of `|theta'|` over `[t0, t0 + h]`: `|theta'_0| + c max|tau| h`.
    pub fn theta_rate_bound(&self, p: &Params, h: f64) -> f64 {
        self.y0[ix::THETA_D].abs() + theta_gain(p) * self.torque.bound() * h
    }

    pub fn is_finite(&self) -> bool {
        self.t0.is_finite()
            && self.h.is_finite()
            && self.h > 0.0
            && self.y0.iter().all(|x| x.is_finite())
            && self.torque.is_finite()
    }
}

/// A [`FlightArc`] with its constants: what the event search samples.
#[derive(Debug, Clone, Copy)]
pub struct ArcEval {
    arc: FlightArc,
    k: f64,
    c: f64,
    inv_io: f64,
    inv_j: f64,
    g: f64,
    x_c: f64,
    y_c: f64,
    vx_c: f64,
    vy_c: f64,
}

impl ArcEval {
    /// `(tau, phi, phi', theta, theta', I1)` at `t`.
    #[inline]
    fn angles(&self, t: f64) -> (f64, f64, f64, f64, f64, f64) {
        let s = &self.arc.y0;
        let tau = t - self.arc.t0;
        let (i1, i2) = self.arc.torque.integrals(tau);
        (
            tau,
            s[ix::PHI] + s[ix::PHI_D] * tau - i2 * self.inv_io,
            s[ix::PHI_D] - i1 * self.inv_io,
            s[ix::THETA] + s[ix::THETA_D] * tau + self.c * i2,
            s[ix::THETA_D] + self.c * i1,
            i1,
        )
    }

    /// The hoop centre's height and vertical velocity.
    #[inline]
    fn vertical(&self, tau: f64, sin: f64, cos: f64, theta_d: f64) -> (f64, f64) {
        let y_c = self.y_c + self.vy_c * tau - 0.5 * self.g * tau * tau;
        (
            y_c + self.k * cos,
            self.vy_c - self.g * tau - self.k * sin * theta_d,
        )
    }

    /// The state at `t`.
    pub fn eval(&self, t: f64) -> State {
        let s = &self.arc.y0;
        let (tau, phi, phi_d, theta, theta_d, i1) = self.angles(t);
        let (sin, cos) = theta.sin_cos();
        let (y, y_d) = self.vertical(tau, sin, cos, theta_d);
        let psi_d0 = s[ix::THETA_D] - s[ix::PHI_D];
        let mut out = *s;
        out[ix::PHI] = phi;
        out[ix::THETA] = theta;
        out[ix::X] = self.x_c + self.vx_c * tau + self.k * sin;
        out[ix::Y] = y;
        out[ix::PHI_D] = phi_d;
        out[ix::THETA_D] = theta_d;
        out[ix::X_D] = self.vx_c + self.k * cos * theta_d;
        out[ix::Y_D] = y_d;
        out[ix::WORK] = s[ix::WORK] + psi_d0 * i1 + 0.5 * i1 * i1 * self.inv_j;
        // Friction does no work in flight: `F` is unchanged.
        out
    }

    /// A bound of `|theta'|` over the first `h` of the arc:
    /// `|theta'_0| + c max|tau| h`.
    pub fn theta_rate_bound(&self, h: f64) -> f64 {
        self.arc.y0[ix::THETA_D].abs() + self.c * self.arc.torque.bound() * h
    }

    /// `(max|theta'|, max|theta''|, max|theta'''|)` over the first `h`.
    fn rate_bounds(&self, h: f64) -> (f64, f64, f64) {
        let t = &self.arc.torque;
        (
            self.theta_rate_bound(h),
            self.c * t.bound(),
            self.c * t.lambda * t.b.abs(),
        )
    }

    /// A bound of `|y''|` over the first `h`: `y'' = −g − k (θ'' sin θ +
    /// θ'² cos θ)`.
    pub fn height_curvature(&self, h: f64) -> f64 {
        let (w1, w2, _) = self.rate_bounds(h);
        self.g + self.k * (w1 * w1 + w2)
    }

    /// A bound of `|y'''|` over the first `h`: differentiating `y''`,
    /// `|y'''| <= k (|θ'''| + 3 |θ'| |θ''| + |θ'|³)`.
    pub fn rise_curvature(&self, h: f64) -> f64 {
        let (w1, w2, w3) = self.rate_bounds(h);
        self.k * (w3 + 3.0 * w1 * w2 + w1 * w1 * w1)
    }

    /// What the switching functions need at `t`, for less than [`Self::eval`].
    #[inline]
    pub fn sample(&self, t: f64) -> FlightSample {
        let (tau, _, phi_dot, theta, theta_dot, _) = self.angles(t);
        let (sin, cos) = theta.sin_cos();
        let (y, y_dot) = self.vertical(tau, sin, cos, theta_dot);
        FlightSample {
            y,
            y_dot,
            phi_dot,
            theta_dot,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::dynamics::{self, derivative};

    fn state() -> State {
        State::from([0.4, -2.0, 0.1, 0.02, 3.0, 150.0, 1.2, 2.5, 0.7, 0.1])
    }

    /// The arc's time derivative, by central differences, is the flight
    /// equations' right-hand side with the arc's torque.
    #[test]
    fn the_arc_solves_the_flight_equations() {
        let p = Params::default();
        for torque in [
            ArcTorque::held(0.0),
            ArcTorque::held(-0.3),
            ArcTorque::proportional(&p, 0.37, -2.0),
            ArcTorque::proportional(&p, -0.2, 40.0),
        ] {
            let arc = FlightArc::new(1.0, 0.1, state(), torque);
            for t in [1.0 + 1e-3, 1.013, 1.05, 1.09] {
                let d = 1e-5;
                let num = (arc.eval(&p, t + d) - arc.eval(&p, t - d)) / (2.0 * d);
                let y = arc.eval(&p, t);
                let tau = torque.at(t - 1.0);
                let a = dynamics::flight(&p, &y, tau);
                let f = derivative(&y, &a, tau);
                for i in 0..dynamics::N {
                    let scale = 1.0 + f[i].abs();
                    assert!(
                        (num[i] - f[i]).abs() < 1e-5 * scale,
                        "{torque:?} t {t} component {i}: {} vs {}",
                        num[i],
                        f[i]
                    );
                }
                // The sample is the state's.
                let s = arc.prepare(&p).sample(t);
                assert_eq!(
                    (s.y, s.y_dot, s.phi_dot, s.theta_dot),
                    (y[ix::Y], y[ix::Y_D], y[ix::PHI_D], y[ix::THETA_D])
                );
            }
            // It starts where it should.
            let y0 = arc.eval(&p, 1.0);
            for i in 0..dynamics::N {
                assert!((y0[i] - state()[i]).abs() < 1e-15 * (1.0 + state()[i].abs()));
            }
        }
    }

    /// The proportional law's torque along the arc is `k_p (r − psi')` of
    /// the arc's own `psi'`.
    #[test]
    fn the_proportional_torque_is_the_law_on_the_arc() {
        let p = Params::default();
        let y0 = state();
        let (r0, slope) = (160.0, -2.0);
        let tau0 = p.k_p * (r0 - (y0[ix::THETA_D] - y0[ix::PHI_D]));
        let arc = FlightArc::new(0.0, 0.1, y0, ArcTorque::proportional(&p, tau0, slope));
        for t in [0.0, 0.004, 0.03, 0.1] {
            let y = arc.eval(&p, t);
            let law = p.k_p * (r0 + slope * t - (y[ix::THETA_D] - y[ix::PHI_D]));
            assert!((arc.torque.at(t) - law).abs() < 1e-12, "t {t}");
        }
    }

    #[test]
    fn the_series_and_the_closed_forms_meet() {
        for x in [0.0099999f64, 0.01] {
            let closed = (x + (-x).exp_m1()) / (x * x);
            assert!((phi12(x).1 - closed).abs() < 1e-13);
        }
        assert_eq!(phi12(0.0), (1.0, 0.5));
        assert!((phi12(1e-300).0 - 1.0).abs() < 1e-15);
    }
}
