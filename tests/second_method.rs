//! The lift-off and landing times of the paper's vertical jump agree with an
//! independent second method: classic fixed-step RK4 at a tiny step, on the
//! paper's equations written out here and solved by a general LU (not the
//! closed forms of `physics::dynamics`), with the torque clamp applied
//! directly (no saturation modes) and events found by bisection on RK4
//! sub-steps.

mod common;
use common::*;
use nalgebra::{Matrix2, Matrix4, SVector, Vector2, Vector4};
use wheelbot::physics::Params;

type S = SVector<f64, 8>; // phi, theta, x, y, and their rates

#[derive(Clone, Copy, PartialEq)]
enum Phase {
    Rolling,
    Flight,
}

struct Model {
    p: Params,
    /// psi_dot_ref = a + b t on the current segment.
    a: f64,
    b: f64,
}

impl Model {
    fn tau(&self, t: f64, s: &S) -> f64 {
        let u = self.p.k_p * (self.a + self.b * t - (s[5] - s[4]));
        u.clamp(-self.p.tau_max, self.p.tau_max)
    }

    /// Returns (derivative, lambda_2).
    fn f(&self, ph: Phase, t: f64, s: &S) -> (S, f64) {
        let p = &self.p;
        let (m, mpl) = (p.m_o + p.m_p, p.m_p * p.l_p);
        let (sn, cs) = s[1].sin_cos();
        let (td, tau) = (s[5], self.tau(t, s));
        let mut d = S::zeros();
        d.fixed_rows_mut::<4>(0).copy_from(&s.fixed_rows::<4>(4));
        match ph {
            Phase::Rolling => {
                let mm = Matrix2::new(
                    p.i_o + m * p.r * p.r,
                    -mpl * p.r * cs,
                    -mpl * p.r * cs,
                    mpl * p.l_p,
                );
                let rhs = Vector2::new(-tau - mpl * p.r * td * td * sn, tau - mpl * p.g * sn);
                let q = mm.lu().solve(&rhs).unwrap();
                d[4] = q[0];
                d[5] = q[1];
                d[6] = p.r * q[0];
                let l2 = mpl * (td * td * cs + q[1] * sn) + m * p.g;
                (d, l2)
            }
            Phase::Flight => {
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
                let rhs = Vector4::new(
                    -tau,
                    tau - mpl * p.g * sn,
                    -mpl * td * td * sn,
                    -mpl * td * td * cs - m * p.g,
                );
                let q = mm.lu().solve(&rhs).unwrap();
                d.fixed_rows_mut::<4>(4).copy_from(&q);
                (d, 0.0)
            }
        }
    }

    fn rk4(&self, ph: Phase, t: f64, s: &S, h: f64) -> S {
        let k1 = self.f(ph, t, s).0;
        let k2 = self.f(ph, t + h / 2.0, &(s + k1 * (h / 2.0))).0;
        let k3 = self.f(ph, t + h / 2.0, &(s + k2 * (h / 2.0))).0;
        let k4 = self.f(ph, t + h, &(s + k3 * h)).0;
        s + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0)
    }

    /// The paper's lift-off condition: no normal force, centre of mass rising.
    fn lifts(&self, t: f64, s: &S) -> bool {
        let k = self.p.m_p / (self.p.m_o + self.p.m_p) * self.p.l_p;
        let vyc = s[7] + k * s[1].sin() * s[5];
        self.f(Phase::Rolling, t, s).1 <= 0.0 && vyc > 0.0
    }
}

/// Bisects for the first time in (0, h] where `hit` holds on an RK4 sub-step.
fn bisect(m: &Model, ph: Phase, t: f64, s: &S, h: f64, hit: impl Fn(f64, &S) -> bool) -> (f64, S) {
    let (mut lo, mut hi) = (0.0, h);
    while hi - lo > 1e-13 {
        let mid = 0.5 * (lo + hi);
        if hit(t + mid, &m.rk4(ph, t, s, mid)) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    (t + hi, m.rk4(ph, t, s, hi))
}

fn rk4_vertical_jump(h_target: f64) -> (f64, f64) {
    let p = Params::default();
    let segments = [
        (0.0, 5.0, 0.0, -2.0),
        (5.0, 5.2, -40.0, 0.0),
        (5.2, 6.0, 200.0, 0.0),
    ];
    let mut s = S::zeros();
    let mut ph = Phase::Rolling;
    let mut liftoff = None;
    let mut risen = false;
    for (t0, t1, a, b) in segments {
        let m = Model { p, a, b };
        let n = ((t1 - t0) / h_target).round() as u64;
        let h = (t1 - t0) / n as f64;
        for k in 0..n {
            let t = t0 + k as f64 * h;
            let next = m.rk4(ph, t, &s, h);
            match ph {
                Phase::Rolling if m.lifts(t + h, &next) => {
                    let (te, se) = bisect(&m, ph, t, &s, h, |t, x| m.lifts(t, x));
                    liftoff = Some(te);
                    // Finish this step in flight from the lift-off state.
                    ph = Phase::Flight;
                    let mut se = se;
                    se[7] = 0.0;
                    s = m.rk4(ph, te, &se, t + h - te);
                }
                // Landing: back to y = 0 after having risen above ground.
                Phase::Flight if risen && next[3] <= 0.0 => {
                    let (te, _) = bisect(&m, ph, t, &s, h, |_, x| x[3] <= 0.0);
                    return (liftoff.unwrap(), te);
                }
                _ => s = next,
            }
            if ph == Phase::Flight && s[3] > 0.0 {
                risen = true;
            }
        }
    }
    panic!("no landing");
}

#[test]
fn liftoff_and_landing_agree_with_fixed_step_rk4() {
    let (lo_rk, land_rk) = rk4_vertical_jump(2e-5);
    let s = vertical_jump(1e-12).summary;
    let (lo, land) = (s.liftoff_time.unwrap(), s.landing_time.unwrap());
    eprintln!(
        "lift-off {lo} vs RK4 {lo_rk} (diff {:e}); landing {land} vs RK4 {land_rk} (diff {:e})",
        lo - lo_rk,
        land - land_rk
    );
    assert!((lo - lo_rk).abs() < 1e-7, "lift-off {lo} vs RK4 {lo_rk}");
    assert!(
        (land - land_rk).abs() < 1e-7,
        "landing {land} vs RK4 {land_rk}"
    );
    // And at the default tolerance.
    let d = vertical_jump(1e-9).summary;
    assert!((d.liftoff_time.unwrap() - lo_rk).abs() < 1e-7);
}
