//! The full contact model's first slip start, first lift-off and first
//! landing in the paper's vertical jump agree with an independent second
//! method: fixed-step RK4 at a tiny step on the Lagrangian equations of
//! the hoop and pendulum written out here, the contact forces found as
//! Lagrange multipliers of a general LU solve of the constrained system
//! (not the closed forms of `physics::dynamics`), the torque clamp applied
//! directly, and every switch found by bisection on RK4 sub-steps.

mod common;
use common::*;
use nalgebra::{SMatrix, SVector};
use wheelbot::control::Profile;
use wheelbot::physics::Params;
use wheelbot::sim::{EventKind, Stepper};

type S = SVector<f64, 8>; // phi, theta, x, y, and their rates

#[derive(Clone, Copy, PartialEq, Debug)]
enum Phase {
    Rolling,
    /// Sliding; `sigma` is the sign of the contact point's velocity.
    Slipping(f64),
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

    /// The mass matrix and the generalised forces without contact, in
    /// q = [phi, theta, x, y], from T = ½ m_o |v_o|² + ½ I_o phi'² +
    /// ½ m_p |v_p|², V = m_o g y + m_p g (y − l_p cos θ), the motor
    /// torque +tau on theta and −tau on phi.
    fn mass_and_forces(&self, t: f64, s: &S) -> (SMatrix<f64, 4, 4>, SVector<f64, 4>) {
        let p = &self.p;
        let (m, mpl) = (p.m_o + p.m_p, p.m_p * p.l_p);
        let (sn, cs) = s[1].sin_cos();
        let td = s[5];
        let tau = self.tau(t, s);
        let mut mm = SMatrix::<f64, 4, 4>::zeros();
        mm[(0, 0)] = p.i_o;
        mm[(1, 1)] = mpl * p.l_p;
        mm[(2, 2)] = m;
        mm[(3, 3)] = m;
        mm[(1, 2)] = -mpl * cs;
        mm[(2, 1)] = -mpl * cs;
        mm[(1, 3)] = mpl * sn;
        mm[(3, 1)] = mpl * sn;
        let c = SVector::<f64, 4>::new(
            -tau,
            tau - mpl * p.g * sn,
            -mpl * td * td * sn,
            -mpl * td * td * cs - m * p.g,
        );
        (mm, c)
    }

    /// Accelerations and the contact force (f_t, f_n) on the hoop.
    fn solve(&self, ph: Phase, t: f64, s: &S) -> (SVector<f64, 4>, f64, f64) {
        let (mm, c) = self.mass_and_forces(t, s);
        let r = self.p.r;
        // Contact Jacobians: v_t = x' − R phi', v_n = y'.
        let jt = SVector::<f64, 4>::new(-r, 0.0, 1.0, 0.0);
        let jn = SVector::<f64, 4>::new(0.0, 0.0, 0.0, 1.0);
        match ph {
            Phase::Flight => (mm.lu().solve(&c).unwrap(), 0.0, 0.0),
            Phase::Rolling => {
                // [M −Jᵀ; J 0] [q''; f] = [c; 0]
                let mut a = SMatrix::<f64, 6, 6>::zeros();
                let mut b = SVector::<f64, 6>::zeros();
                a.fixed_view_mut::<4, 4>(0, 0).copy_from(&mm);
                for i in 0..4 {
                    a[(i, 4)] = -jt[i];
                    a[(i, 5)] = -jn[i];
                    a[(4, i)] = jt[i];
                    a[(5, i)] = jn[i];
                    b[i] = c[i];
                }
                let x = a.lu().solve(&b).unwrap();
                (x.fixed_rows::<4>(0).into(), x[4], x[5])
            }
            Phase::Slipping(sigma) => {
                // f_t = −mu sigma f_n; unknowns q'' and f_n; y'' = 0.
                let mu = self.p.mu;
                let mut a = SMatrix::<f64, 5, 5>::zeros();
                let mut b = SVector::<f64, 5>::zeros();
                a.fixed_view_mut::<4, 4>(0, 0).copy_from(&mm);
                for i in 0..4 {
                    a[(i, 4)] = -(jn[i] - mu * sigma * jt[i]);
                    a[(4, i)] = jn[i];
                    b[i] = c[i];
                }
                let x = a.lu().solve(&b).unwrap();
                (x.fixed_rows::<4>(0).into(), -mu * sigma * x[4], x[4])
            }
        }
    }

    fn f(&self, ph: Phase, t: f64, s: &S) -> S {
        let (q, _, _) = self.solve(ph, t, s);
        let mut d = S::zeros();
        d.fixed_rows_mut::<4>(0).copy_from(&s.fixed_rows::<4>(4));
        d.fixed_rows_mut::<4>(4).copy_from(&q);
        d
    }

    fn rk4(&self, ph: Phase, t: f64, s: &S, h: f64) -> S {
        let k1 = self.f(ph, t, s);
        let k2 = self.f(ph, t + h / 2.0, &(s + k1 * (h / 2.0)));
        let k3 = self.f(ph, t + h / 2.0, &(s + k2 * (h / 2.0)));
        let k4 = self.f(ph, t + h, &(s + k3 * h));
        s + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0)
    }

    fn v_c(&self, s: &S) -> f64 {
        s[6] - self.p.r * s[4]
    }

    /// The switch that ends phase `ph` at (t, s), if any, and the phase
    /// that follows.
    fn switch(&self, ph: Phase, t: f64, s: &S, risen: bool) -> Option<(EventKind, Phase)> {
        let mu = self.p.mu;
        match ph {
            Phase::Rolling => {
                let (_, ft, fn_) = self.solve(ph, t, s);
                if fn_ <= 0.0 {
                    Some((EventKind::Liftoff, Phase::Flight))
                } else if ft.abs() > mu * fn_ {
                    // The contact slides against the friction it needed.
                    Some((EventKind::SlipStart, Phase::Slipping(-ft.signum())))
                } else {
                    None
                }
            }
            Phase::Slipping(sigma) => {
                let (_, _, fn_) = self.solve(ph, t, s);
                if fn_ <= 0.0 {
                    Some((EventKind::Liftoff, Phase::Flight))
                } else if sigma * self.v_c(s) <= 0.0 {
                    let (_, ft, fr) = self.solve(Phase::Rolling, t, s);
                    if ft.abs() <= mu * fr {
                        Some((EventKind::Stick, Phase::Rolling))
                    } else {
                        Some((EventKind::SlipReversal, Phase::Slipping(-ft.signum())))
                    }
                } else {
                    None
                }
            }
            Phase::Flight if risen && s[3] <= 0.0 => Some((EventKind::Landing, Phase::Flight)),
            Phase::Flight => None,
        }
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

/// The events of the vertical jump up to the first landing, in order.
fn rk4_events(h_target: f64) -> Vec<(EventKind, f64)> {
    let p = Params::default();
    let segments = [
        (0.0, 5.0, 0.0, -2.0),
        (5.0, 5.2, -40.0, 0.0),
        (5.2, 6.0, 200.0, 0.0),
    ];
    let mut s = S::zeros();
    let mut ph = Phase::Rolling;
    let mut risen = false;
    let mut events = Vec::new();
    for (t0, t1, a, b) in segments {
        let m = Model { p, a, b };
        // A torque step at a breakpoint can switch the contact at once.
        while let Some((kind, next)) = m.switch(ph, t0, &s, risen) {
            events.push((kind, t0));
            ph = next;
            if ph == Phase::Flight {
                s[7] = 0.0;
            }
        }
        let n = ((t1 - t0) / h_target).round() as u64;
        let h = (t1 - t0) / n as f64;
        for k in 0..n {
            let t = t0 + k as f64 * h;
            let (mut tc, mut sc) = (t, s);
            // Events inside this step, each followed by the rest of it.
            loop {
                let left = t + h - tc;
                let next = m.rk4(ph, tc, &sc, left);
                if m.switch(ph, tc + left, &next, risen).is_none() {
                    sc = next;
                    break;
                }
                let (te, se) = bisect(&m, ph, tc, &sc, left, |t, x| {
                    m.switch(ph, t, x, risen).is_some()
                });
                let (kind, new) = m.switch(ph, te, &se, risen).unwrap();
                events.push((kind, te));
                if kind == EventKind::Landing {
                    return events;
                }
                (tc, sc, ph) = (te, se, new);
                match kind {
                    EventKind::Liftoff => {
                        sc[7] = 0.0;
                        risen = false;
                    }
                    // The contact point is at rest: make it exactly so.
                    EventKind::Stick => sc[6] = p.r * sc[4],
                    _ => {}
                }
                if te >= t + h {
                    break;
                }
            }
            s = sc;
            if ph == Phase::Flight && s[3] > 0.0 {
                risen = true;
            }
        }
    }
    panic!("no landing: {events:?}");
}

fn first(events: &[(EventKind, f64)], kind: EventKind) -> f64 {
    events
        .iter()
        .find(|e| e.0 == kind)
        .unwrap_or_else(|| panic!("no {kind:?} in {events:?}"))
        .1
}

#[test]
fn slip_start_liftoff_and_landing_agree_with_fixed_step_rk4() {
    let rk = rk4_events(4e-5);
    let mut st = Stepper::new(full(Profile::VerticalJump, 1e-12)).unwrap();
    let ours: Vec<(EventKind, f64)> = st
        .run_until(6.0, 1e-3)
        .unwrap()
        .iter()
        .map(|e| (e.kind, e.outputs.time))
        .filter(|e| e.0 != EventKind::Apex)
        .take(rk.len())
        .collect();
    eprintln!("stepper {ours:?}\nRK4     {rk:?}");
    for kind in [EventKind::SlipStart, EventKind::Liftoff, EventKind::Landing] {
        let (a, b) = (first(&ours, kind), first(&rk, kind));
        eprintln!("{kind:?}: stepper {a}, RK4 {b}, diff {:e}", a - b);
        assert!((a - b).abs() < 1e-7, "{kind:?}: {a} vs RK4 {b}");
    }
    // Every contact switch up to the landing, in the same order at the
    // same times (slip starts, sticks, reversals, lift-off).
    assert_eq!(ours.len(), rk.len(), "stepper {ours:?}\nRK4 {rk:?}");
    for (a, b) in ours.iter().zip(&rk) {
        assert_eq!(a.0, b.0, "stepper {ours:?}\nRK4 {rk:?}");
        assert!((a.1 - b.1).abs() < 1e-7, "{a:?} vs RK4 {b:?}");
    }
    // With finite friction the wheel slips before it flies (docs/src/model.md).
    assert!(first(&rk, EventKind::SlipStart) < first(&rk, EventKind::Liftoff));
}
