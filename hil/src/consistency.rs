//! Whether two measurements of the pendulum can both be true: the
//! velocity estimate against the position estimate and the largest
//! acceleration the motor can give.
//!
//! Each estimate alone may be within its range (the driver's limits) and
//! still be impossible next to the previous one: a velocity that jumps
//! from rest to 767 rad/s in one millisecond while the position barely
//! moves would make the body model see a lift-off that did not happen.
//!
//! The bound: the relative acceleration `psi''` is at most
//! `A = (K_t I_trip + m_p g l_p) (1/I_o + 1/(mu l_p^2))`, the driver's trip
//! current (beyond it the firmware latches an error and stops) plus the
//! pendulum's weight, on the smallest inertia the relative motion can have
//! (the two bodies in the air, `mu` their reduced mass); the check allows
//! [`SLACK`] times that. The samples of two rounds are taken at most
//! `t_hi` apart (the end of one round's replies to the start of the
//! previous round's requests); the check widens that window ([`WINDOW_FACTOR`], [`WINDOW_MARGIN`]) for an
//! emulated driver's clock, and refuses a pair of readings that no motion
//! within the bound joins in any time of the window. An impact (a
//! landing) changes `psi'` at once, by at most [`IMPACT_JUMP`]; it never
//! moves the position.

use wheelbot::physics::Params;

/// How many times the physical bound the check allows: the estimates come
/// from the driver's observer, which may overshoot in a transient.
pub const SLACK: f64 = 2.0;
/// Estimate noise allowed on the velocity (rad/s) and the position (rad).
pub const VELOCITY_NOISE: f64 = 5.0;
pub const POSITION_NOISE: f64 = 0.05;

/// The largest relative acceleration (rad/s²) the check allows, for the
/// driver's current limit `iq_limit` (A).
pub fn max_acceleration(p: &Params, iq_limit: f64) -> f64 {
    let trip = crate::driver::iq_trip(iq_limit);
    let mu = p.m_o * p.m_p / (p.m_o + p.m_p);
    let torque = p.k_t * trip + p.m_p * p.g * p.l_p;
    SLACK * torque * (1.0 / p.i_o + 1.0 / (mu * p.l_p * p.l_p))
}

/// One measurement: relative angle (rad) and rate (rad/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    pub psi: f64,
    pub psi_dot: f64,
}

/// The samples may be further apart than the host's clock says by this
/// factor and margin: an emulated driver (a thread or a process on the
/// same machine) that was not scheduled for a while catches up on its own
/// clock in a burst. A real driver's samples are within `t_lo..=t_hi`.
pub const WINDOW_FACTOR: f64 = 2.0;
pub const WINDOW_MARGIN: f64 = 0.02;

/// The largest change of `psi'` an impact may make at once (rad/s): a
/// landing changes the hub's velocity and the hoop's spin in an instant,
/// by at most the landing speed `v` over `l_p` and over `R`; for `v` up to
/// 2 m/s (a 0.2 m fall) that is 66 rad/s on the paper's robot, taken 3
/// times.
pub const IMPACT_JUMP: f64 = 200.0;

/// Whether some motion with `|psi''| <= accel` between impacts takes `a`
/// to `b` in `tau` seconds, within the noise allowed: the velocity change
/// at most `accel tau` plus [`IMPACT_JUMP`], the displacement between the
/// slower and the faster of the two rates held over `tau`, give or take
/// `accel tau² / 2` (impacts change velocities, never the position).
fn feasible(a: Sample, b: Sample, tau: f64, accel: f64) -> bool {
    let dv = (b.psi_dot - a.psi_dot).abs();
    if dv > accel * tau + IMPACT_JUMP + 2.0 * VELOCITY_NOISE {
        return false;
    }
    let (slow, fast) = (a.psi_dot.min(b.psi_dot), a.psi_dot.max(b.psi_dot));
    let swing = accel * tau * tau / 2.0 + POSITION_NOISE + VELOCITY_NOISE * tau;
    let d = b.psi - a.psi;
    (slow * tau - swing..=fast * tau + swing).contains(&d)
}

/// `Err(why)` if no motion with at most `accel` (rad/s²) takes `a` to `b`
/// in a time up to `WINDOW_FACTOR t_hi + WINDOW_MARGIN` (tried on a grid
/// of 256 times). `t_lo` is not used as a lower bound: the estimates of
/// one round need not be sampled together (a reply held up in the
/// driver, a re-request answered later than the first one), so two
/// rounds' samples may be closer than their rounds are. A position that
/// stands still under a steady high velocity is therefore not caught
/// here (the range checks and the state read remain).
pub fn check(a: Sample, b: Sample, _t_lo: f64, t_hi: f64, accel: f64) -> Result<(), String> {
    let (lo, hi) = (0.0, WINDOW_FACTOR * t_hi + WINDOW_MARGIN);
    const N: usize = 256;
    let possible = (0..=N).any(|i| {
        let tau = lo + (hi - lo) * i as f64 / N as f64;
        feasible(a, b, tau, accel)
    });
    if possible {
        return Ok(());
    }
    Err(format!(
        "from {:.3} rad/s to {:.3} rad/s while the position moved {:.4} rad, within {:.1} to {:.1} ms: no motion with |psi''| <= {:.3e} rad/s² (what the motor can give) does that",
        a.psi_dot,
        b.psi_dot,
        b.psi - a.psi,
        lo * 1e3,
        hi * 1e3,
        accel
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(psi: f64, psi_dot: f64) -> Sample {
        Sample { psi, psi_dot }
    }

    #[test]
    fn the_bound_is_generous_but_not_absurd() {
        let p = Params::default();
        let a = max_acceleration(&p, p.tau_max / p.k_t);
        // The paper's torque on the paper's bodies: ~1.9e3 rad/s²; the
        // trip current's, twice: ~5e3.
        assert!((3e3..3e4).contains(&a), "{a}");
    }

    #[test]
    fn a_jump_of_the_velocity_with_no_motion_is_refused() {
        let a = 1e4;
        // The red team's reading: -0.4 -> 767 rad/s in one step.
        let e = check(s(0.0, -0.4), s(0.0004, 767.0), 0.5e-3, 1.5e-3, a).unwrap_err();
        assert!(e.contains("no motion"), "{e}");
        // (A constant rate with the position standing still is not
        // caught: the samples may be closer than the rounds.)
        check(s(0.0, 300.0), s(0.0, 300.0), 0.5e-3, 1.5e-3, a).unwrap();
        // The UML run with a late reply: 96 -> 104 rad/s, 0.1956 rad, the
        // rounds 4.4 ms apart at least.
        check(s(0.0, 96.182), s(0.1956, 104.172), 4.4e-3, 31.3e-3, a).unwrap();
        // A position that jumps three turns while the rate is small.
        assert!(check(s(0.0, 1.0), s(20.0, 1.0), 0.5e-3, 1.5e-3, a).is_err());
    }

    #[test]
    fn real_motion_passes() {
        let a = 1e4;
        // 2000 rad/s² for 1 ms from 100 rad/s.
        let (v0, acc, t) = (100.0, 2000.0, 1e-3);
        let v1 = v0 + acc * t;
        let d = v0 * t + acc * t * t / 2.0;
        check(s(1.0, v0), s(1.0 + d, v1), 0.5e-3, 1.5e-3, a).unwrap();
        // At rest with noise.
        check(s(0.0, 0.3), s(0.001, -0.2), 0.5e-3, 1.5e-3, a).unwrap();
        // A stall: the samples 30 ms apart at 200 rad/s.
        check(s(0.0, 200.0), s(6.0, 200.0), 29e-3, 31e-3, a).unwrap();
        // An emulator that caught up 12.6 ms of its clock within 4.7 ms
        // of the host's (seen in the tests on a loaded machine).
        check(s(0.0, -39.75), s(-0.5061, -39.78), 2e-3, 4.74e-3, a).unwrap();
        // Full torque from rest for 10 ms, seen within 3 ms.
        let (acc, t) = (2000.0, 10e-3);
        check(s(0.0, 0.0), s(acc * t * t / 2.0, acc * t), 1e-3, 3e-3, a).unwrap();
        // A landing seen by the emulated driver in the tests: -60 rad/s
        // within about a millisecond.
        check(s(0.0, 194.736), s(0.1886, 134.918), 0.9e-3, 1.9e-3, a).unwrap();
    }
}
