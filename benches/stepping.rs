//! Cost of co-simulation stepping, each figure next to a baseline measured
//! in the same run:
//!
//! - `rolling_1ms/*`: one 1 ms communication step while rolling (the
//!   average over 1000 consecutive steps from t = 1 s, outputs read after
//!   each), for our stepper at rtol = 1e-9, for `ode_solvers::Dopri5`
//!   restarted every step (it has no event support, so a co-simulation
//!   wrapper must restart it at each communication point), and for a plain
//!   fixed-step RK4 at the step that reaches the same accuracy at t = 5 s.
//! - `vertical_jump_1kHz/*`: the paper's whole vertical jump at 1 kHz
//!   communication: our stepper, and the same RK4 with events located by
//!   linear interpolation between steps.
//! - `slipping_1ms/*`: one 1 ms step while the hoop slides (a hoop thrown
//!   along the floor at 2 m/s without spin, `mu` = 0.05, so that it slides
//!   for 2 s), next to the same stepper rolling (`rolling_1ms`'s set-up in
//!   the full model).
//! - `full_model_1kHz/*`: the whole 8 s vertical run of the full contact
//!   model (slips, impacts, several flights) at 1 kHz, next to the paper
//!   model's run to its landing.
//!
//! The accuracy-matched RK4 step is found at start-up and printed.

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use std::time::{Duration, Instant};
use wheelbot::control::{Profile, Reference, Segment};
use wheelbot::physics::{dynamics, dynamics::ix, Contact, Params, State};
use wheelbot::sim::{Config, ContactModel, InitialState, Inputs, Phase, Stepper};

/// The paper's model (the figures before the contact model are of it).
fn cfg(rtol: f64) -> Config {
    Config {
        reference: Reference::Profile(Profile::VerticalJump),
        contact: ContactModel::Paper,
        rtol,
        ..Config::default()
    }
}

fn full(rtol: f64) -> Config {
    Config {
        contact: ContactModel::Full,
        ..cfg(rtol)
    }
}

/// A hoop thrown along the floor without spin, sliding for about 2 s.
fn sliding() -> Stepper {
    let mut c = full(1e-9);
    c.reference = Reference::Input;
    c.params.mu = 0.05;
    let init = InitialState {
        x_dot: 2.0,
        ..InitialState::default()
    };
    Stepper::with_initial(c, Inputs::default(), init).unwrap()
}

fn stepper_at(t: f64, rtol: f64) -> Stepper {
    let mut s = Stepper::new(cfg(rtol)).unwrap();
    s.advance(t).unwrap();
    s
}

/// The state at `t` as the stepper reports it.
fn state_of(s: &Stepper) -> State {
    let o = s.outputs();
    State::from([
        o.phi,
        o.theta,
        o.x,
        o.y,
        o.phi_dot,
        o.theta_dot,
        o.x_dot,
        o.y_dot,
        o.motor_work,
        o.friction_loss,
    ])
}

// ---- Plain fixed-step RK4 on the same closed-form dynamics ----

fn f(p: &Params, c: Contact, seg: Segment, t: f64, y: &State) -> State {
    let u = p.k_p * (seg.at(t) - dynamics::psi_dot(y));
    let tau = u.clamp(-p.tau_max, p.tau_max);
    let a = dynamics::accel(p, c, y, tau);
    dynamics::derivative(y, &a, tau)
}

fn rk4(p: &Params, c: Contact, seg: Segment, t: f64, y: &State, h: f64) -> State {
    let k1 = f(p, c, seg, t, y);
    let k2 = f(p, c, seg, t + 0.5 * h, &(y + k1 * (0.5 * h)));
    let k3 = f(p, c, seg, t + 0.5 * h, &(y + k2 * (0.5 * h)));
    let k4 = f(p, c, seg, t + h, &(y + k3 * h));
    y + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0)
}

/// RK4 from `t0` over `n` communication steps of `dt`, `m` sub-steps each.
fn rk4_rolling(p: &Params, t0: f64, y0: &State, dt: f64, n: usize, m: usize) -> State {
    let seg = Segment { a: 0.0, b: -2.0 };
    let h = dt / m as f64;
    let mut y = *y0;
    for k in 0..n {
        let tc = t0 + k as f64 * dt;
        for j in 0..m {
            y = rk4(p, Contact::Rolling, seg, tc + j as f64 * h, &y, h);
        }
        black_box(&y);
    }
    y
}

/// Whole vertical jump with RK4: breakpoints hit exactly, lift-off and
/// landing by linear interpolation of the switching function.
fn rk4_vertical_jump(p: &Params, m: usize) -> f64 {
    let dt = 1e-3;
    let h = dt / m as f64;
    let mut y = State::zeros();
    let mut c = Contact::Rolling;
    let mut risen = false;
    let mut k = 0u64;
    loop {
        let t = k as f64 * dt;
        let (seg, _) = Reference::Profile(Profile::VerticalJump).segment(t, 0.0);
        for j in 0..m {
            let tj = t + j as f64 * h;
            y = rk4(p, c, seg, tj, &y, h);
            match c {
                Contact::Rolling => {
                    let u = (p.k_p * (seg.at(tj + h) - dynamics::psi_dot(&y)))
                        .clamp(-p.tau_max, p.tau_max);
                    if dynamics::rolling(p, &y, u).lambda_2 <= 0.0 {
                        c = Contact::Flight;
                        y[ix::Y_D] = 0.0;
                    }
                }
                Contact::Slipping { .. } => unreachable!("the paper's model does not slip"),
                Contact::Flight => {
                    // Landing once the hoop has been above the ground (the
                    // no-slip flight starts with a sub-micrometre dip).
                    risen |= y[ix::Y] > 0.0;
                    if risen && y[ix::Y] <= 0.0 {
                        return tj + h;
                    }
                }
            }
        }
        black_box(&y);
        k += 1;
    }
}

// ---- ode_solvers, restarted at every communication point ----

mod ode {
    use super::*;
    pub type V = ode_solvers::SVector<f64, 9>;
    pub struct Sys(pub Params);
    impl ode_solvers::System<f64, V> for Sys {
        fn system(&self, t: f64, y: &V, dy: &mut V) {
            let s = State::from_column_slice(y.as_slice());
            let d = f(
                &self.0,
                Contact::Rolling,
                Segment { a: 0.0, b: -2.0 },
                t,
                &s,
            );
            dy.copy_from_slice(d.as_slice());
        }
    }
    pub fn rolling(p: &Params, t0: f64, y0: &State, dt: f64, n: usize, rtol: f64) -> V {
        let mut y = V::from_column_slice(y0.as_slice());
        for k in 0..n {
            let t = t0 + k as f64 * dt;
            let mut s = ode_solvers::Dopri5::new(Sys(*p), t, t + dt, dt, y, rtol, rtol);
            s.integrate().unwrap();
            y = *s.y_out().last().unwrap();
            black_box(&y);
        }
        y
    }
}

/// The largest RK4 sub-step count per 1 ms whose error at t = 5 s (from
/// t = 1 s) is no worse than our stepper's at rtol = 1e-9.
fn matched_rk4_substeps(p: &Params) -> usize {
    let y1 = state_of(&stepper_at(1.0, 1e-13));
    let exact = state_of(&stepper_at(5.0, 1e-13));
    let ours = state_of(&stepper_at(5.0, 1e-9));
    let err = |y: &State| (y - exact).fixed_rows::<8>(0).amax();
    let target = err(&ours);
    for m in [1, 2, 3, 4, 6, 8, 12, 16, 24, 32] {
        let e = err(&rk4_rolling(p, 1.0, &y1, 1e-3, 4000, m));
        if e <= target {
            eprintln!(
                "accuracy at t = 5 s: stepper (rtol 1e-9) {target:.2e}, RK4 with {m} sub-steps per ms (h = {:.2e} s) {e:.2e}",
                1e-3 / m as f64
            );
            return m;
        }
    }
    32
}

/// Times `iters` communication steps, run in chunks of `n` from a fresh
/// start each (set-up outside the timing).
fn per_step<S>(iters: u64, n: usize, setup: impl Fn() -> S, run: impl Fn(S)) -> Duration {
    let chunks = iters.div_ceil(n as u64).max(1);
    let mut total = Duration::ZERO;
    for _ in 0..chunks {
        let s = setup();
        let t = Instant::now();
        run(s);
        total += t.elapsed();
    }
    total.mul_f64(iters as f64 / (chunks * n as u64) as f64)
}

fn benches(c: &mut Criterion) {
    let p = Params::default();
    let m = matched_rk4_substeps(&p);
    let start = stepper_at(1.0, 1e-9);
    let y1 = state_of(&start);
    let n = 1000;

    let mut g = c.benchmark_group("rolling_1ms");
    g.bench_function("wheelbot_stepper", |b| {
        b.iter_custom(|iters| {
            per_step(
                iters,
                n,
                || start.clone(),
                |mut s| {
                    for _ in 0..n {
                        s.advance(1e-3).unwrap();
                        black_box(s.outputs());
                    }
                },
            )
        })
    });
    g.bench_function("ode_solvers_dopri5_restarted", |b| {
        b.iter_custom(|iters| {
            per_step(
                iters,
                n,
                || (),
                |_| {
                    ode::rolling(&p, 1.0, &y1, 1e-3, n, 1e-9);
                },
            )
        })
    });
    g.bench_function(format!("rk4_fixed_{m}_substeps"), |b| {
        b.iter_custom(|iters| {
            per_step(
                iters,
                n,
                || (),
                |_| {
                    rk4_rolling(&p, 1.0, &y1, 1e-3, n, m);
                },
            )
        })
    });
    g.finish();

    let mut g = c.benchmark_group("vertical_jump_1kHz");
    g.sample_size(20);
    g.bench_function("wheelbot_stepper", |b| {
        b.iter(|| {
            let mut s = Stepper::new(cfg(1e-9)).unwrap();
            while !s.advance(1e-3).unwrap().terminated {
                black_box(s.outputs());
            }
            s.time()
        })
    });
    g.bench_function(format!("rk4_fixed_{m}_substeps"), |b| {
        b.iter(|| rk4_vertical_jump(&p, m))
    });
    g.finish();

    let slide = sliding();
    {
        let mut s = slide.clone();
        for _ in 0..n {
            s.advance(1e-3).unwrap();
        }
        assert_eq!(
            s.outputs().phase,
            Phase::Slipping,
            "slides through the bench"
        );
    }
    let rolling_full = {
        let mut s = Stepper::new(full(1e-9)).unwrap();
        s.advance(1.0).unwrap();
        s
    };
    let mut g = c.benchmark_group("slipping_1ms");
    for (name, start) in [("slipping", &slide), ("rolling", &rolling_full)] {
        g.bench_function(name, |b| {
            b.iter_custom(|iters| {
                per_step(
                    iters,
                    n,
                    || start.clone(),
                    |mut s| {
                        for _ in 0..n {
                            s.advance(1e-3).unwrap();
                            black_box(s.outputs());
                        }
                    },
                )
            })
        });
    }
    g.finish();

    let mut g = c.benchmark_group("full_model_1kHz");
    g.sample_size(10);
    g.bench_function("paper_model_to_landing", |b| {
        b.iter(|| {
            let mut s = Stepper::new(cfg(1e-9)).unwrap();
            while !s.advance(1e-3).unwrap().terminated {
                black_box(s.outputs());
            }
            s.time()
        })
    });
    g.bench_function("full_model_8s", |b| {
        b.iter(|| {
            let mut s = Stepper::new(full(1e-9)).unwrap();
            for _ in 0..8000 {
                s.advance(1e-3).unwrap();
                black_box(s.outputs());
            }
            s.time()
        })
    });
    g.finish();
}

criterion_group!(stepping, benches);
criterion_main!(stepping);
