//! The landing impact: an impulse at the hoop's contact point with Coulomb
//! friction inside the impulse and Stronge's energetic restitution,
//! integrated in the normal impulse (Routh's method). Derivation and
//! checks: `docs/src/contact.md`.
//!
//! During the impact the configuration is fixed, so the contact-point
//! velocity `v = (v_t, v_n) = (x' − R phi', y')` responds linearly to the
//! impulse `P = (P_t, P_n)`: `Δv = W P`, `W = J M⁻¹ Jᵀ`. Parametrised by the
//! normal impulse `p`, `v(p)` is piecewise linear: while the contact slides
//! in direction `s`, `dP_t/dp = −mu s`; while it sticks, `dP_t/dp` keeps
//! `v_t = 0` (possible when `|W_tn| <= mu W_tt`). Compression ends where
//! `v_n = 0`; restitution ends where the work of the normal impulse in it
//! is `e_n²` times that in compression, taken with the other sign. Every
//! piece is solved exactly, so the result has no discretisation error.

use super::dynamics::{ix, State};
use super::params::Params;

/// `W = J M⁻¹ Jᵀ` at a configuration (symmetric positive definite).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactInverseMass {
    pub tt: f64,
    pub tn: f64,
    pub nn: f64,
}

/// The response of the contact-point velocity to an impulse at it, from
/// [`apply_impulse`]'s closed form (see `with_contact_force`).
pub fn inverse_mass(p: &Params, s: &State) -> ContactInverseMass {
    let (sin, cos) = s[ix::THETA].sin_cos();
    let m = p.m();
    let k = p.m_p / (m * p.m_o);
    ContactInverseMass {
        tt: 1.0 / m + p.r * p.r / p.i_o + k * cos * cos,
        tn: -k * sin * cos,
        nn: 1.0 / m + k * sin * sin,
    }
}

/// The generalised velocities after an impulse `(p_t, p_n)` at the contact
/// point: `Δq' = M⁻¹ Jᵀ P`.
pub fn apply_impulse(p: &Params, s: &State, p_t: f64, p_n: f64) -> State {
    let (sin, cos) = s[ix::THETA].sin_cos();
    let m = p.m();
    let mpl = p.m_p * p.l_p;
    let d_theta = (cos * p_t - sin * p_n) / (p.m_o * p.l_p);
    let mut out = *s;
    out[ix::PHI_D] += -p.r * p_t / p.i_o;
    out[ix::THETA_D] += d_theta;
    out[ix::X_D] += (p_t + mpl * cos * d_theta) / m;
    out[ix::Y_D] += (p_n - mpl * sin * d_theta) / m;
    out
}

/// What an impact did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Impulse {
    /// Tangential and normal impulse (N s).
    pub p_t: f64,
    pub p_n: f64,
    /// Contact-point velocity after the impact.
    pub v_t: f64,
    pub v_n: f64,
    /// Work of the tangential and the normal impulse (J, both <= 0): the
    /// kinetic energy changes by their sum.
    pub work_t: f64,
    pub work_n: f64,
    /// The contact slid at some moment of the impact / stuck at its end.
    pub slid: bool,
    pub stuck_at_end: bool,
}

/// When the rigid impact problem has no solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ImpactError {
    /// Sliding with `W_nn − mu s W_nt <= 0` during compression: the normal
    /// velocity can never come back to zero (an impact jam; the normal
    /// impulse would be unbounded).
    Jam { mu: f64, slope: f64 },
    /// The piecewise solution did not end (it has at most a handful of
    /// pieces; this guards the loop).
    NoEnd,
}

impl std::fmt::Display for ImpactError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ImpactError::Jam { mu, slope } => write!(
                f,
                "impact jam: with mu = {mu} the sliding contact cannot end its compression \
                 (dv_n/dp = {slope:e} <= 0); the rigid impact has no solution"
            ),
            ImpactError::NoEnd => write!(f, "the impact did not end"),
        }
    }
}

/// The impact of a contact point arriving with `(v_t, v_n)`, `v_n < 0`.
pub fn impact(
    w: ContactInverseMass,
    v_t0: f64,
    v_n0: f64,
    mu: f64,
    e_n: f64,
) -> Result<Impulse, ImpactError> {
    let mut r = Impulse {
        v_t: v_t0,
        v_n: v_n0,
        ..Impulse::default()
    };
    if v_n0 >= 0.0 {
        return Ok(r);
    }
    // A velocity below this is "zero" for the stick test (it comes out of
    // a piece end computed to rounding).
    let tiny = 1e-14 * (v_t0.abs() + v_n0.abs());
    let can_stick = w.tn.abs() <= mu * w.tt;
    let mut compression = true;
    let mut w_c = 0.0; // work of the normal impulse in compression (< 0)
    let mut done = false;
    for _ in 0..16 {
        // The slopes of this piece.
        let stuck = r.v_t.abs() <= tiny;
        let (dpt, dvt, dvn) = if stuck && can_stick {
            let dpt = -w.tn / w.tt;
            (dpt, 0.0, w.nn + w.tn * dpt)
        } else {
            let s = if stuck { w.tn.signum() } else { r.v_t.signum() };
            r.slid = true;
            (-mu * s, w.tn - mu * s * w.tt, w.nn - mu * s * w.tn)
        };
        if stuck && can_stick {
            r.v_t = 0.0;
        }
        // Where the piece ends.
        let mut dp = f64::INFINITY;
        let mut ends = Piece::Open;
        if !(stuck && can_stick) && r.v_t * dvt < 0.0 {
            dp = -r.v_t / dvt;
            ends = Piece::StopSliding;
        }
        if compression {
            if dvn <= 0.0 {
                return Err(ImpactError::Jam { mu, slope: dvn });
            }
            let d = -r.v_n / dvn;
            if d <= dp {
                dp = d;
                ends = Piece::Compressed;
            }
        } else {
            // Restitution: the normal work still to do.
            let left = -e_n * e_n * w_c - (r.work_n - w_c);
            let d = if dvn.abs() < 1e-300 {
                left / r.v_n
            } else {
                let disc = r.v_n * r.v_n + 2.0 * dvn * left;
                if disc < 0.0 {
                    // v_n comes back to 0 before the work is done: the
                    // contact separates no more; the impact ends there.
                    -r.v_n / dvn
                } else {
                    (-r.v_n + disc.sqrt()) / dvn
                }
            };
            if d <= dp {
                dp = d.max(0.0);
                ends = Piece::Restituted;
            }
        }
        // Advance along the piece.
        r.work_n += r.v_n * dp + 0.5 * dvn * dp * dp;
        r.work_t += dpt * (r.v_t * dp + 0.5 * dvt * dp * dp);
        r.p_n += dp;
        r.p_t += dpt * dp;
        r.v_t += dvt * dp;
        r.v_n += dvn * dp;
        match ends {
            Piece::StopSliding => r.v_t = 0.0,
            Piece::Compressed => {
                r.v_n = 0.0;
                compression = false;
                w_c = r.work_n;
                if e_n == 0.0 {
                    done = true;
                    break;
                }
            }
            Piece::Restituted => {
                done = true;
                break;
            }
            Piece::Open => return Err(ImpactError::NoEnd),
        }
    }
    if !done {
        return Err(ImpactError::NoEnd);
    }
    r.v_n = r.v_n.max(0.0);
    r.stuck_at_end = r.v_t.abs() <= tiny;
    Ok(r)
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Piece {
    Open,
    StopSliding,
    Compressed,
    Restituted,
}
