//! The stepper cannot spin: a non-finite state or slope stops `advance`
//! with an error naming the quantity, the step size is bounded above
//! (`h_max`) and the work of one `advance` too (`max_steps`), after which
//! it stops at a consistent point and says so.

mod common;
use std::sync::mpsc;
use std::time::Duration;
use wheelbot::control::ControlMode;
use wheelbot::sim::{Config, StepError, Stepper};

fn within<T: Send + 'static>(secs: u64, f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(f());
    });
    rx.recv_timeout(Duration::from_secs(secs))
        .expect("advance did not return")
}

/// A stepper state edited from outside (as a crafted FMU state would be):
/// `theta_dot` = 1e200 makes `theta_dot²` overflow in the dynamics.
#[test]
fn a_non_finite_slope_is_an_error_that_names_it() {
    let (before, after, err) = within(30, || {
        let mut s = Stepper::new(Config::default()).unwrap();
        s.advance(0.01).unwrap();
        let mut v = serde_json::to_value(&s).unwrap();
        // cur.y[THETA_D] and the slope stored with it.
        v["cur"]["y"][5] = serde_json::json!(1e200);
        let mut s: Stepper = serde_json::from_value(v).unwrap();
        let before = s.clone();
        let err = s.advance(0.01).unwrap_err();
        (before, s, err)
    });
    match &err {
        StepError::NonFinite { quantity, t } => {
            assert!(
                wheelbot::physics::dynamics::STATE_NAMES
                    .iter()
                    .any(|n| quantity.contains(&format!("`{n}`"))),
                "names a state component: {err}"
            );
            // Where the integrator stood (it runs ahead of the last
            // communication point), not some later time.
            assert!(*t >= 0.01 && *t < 0.02, "{err}");
        }
        e => panic!("expected a non-finite error, got {e}"),
    }
    assert_eq!(before, after, "a failed advance changes nothing");
}

/// A speed so large that a Runge–Kutta stage overflows while the error
/// estimate still looks small (it is relative to that speed): the step
/// must shrink, not be retried at the same size for ever.
#[test]
fn an_overflowing_stage_shrinks_the_step() {
    let err = within(30, || {
        // In flight (the vertical jump just after lift-off), as in the
        // crafted FMU state that found this.
        let mut s = Stepper::new(common::paper(
            wheelbot::control::Profile::VerticalJump,
            1e-9,
        ))
        .unwrap();
        s.advance(5.31).unwrap();
        let mut v = serde_json::to_value(&s).unwrap();
        v["cur"]["y"][7] = serde_json::json!(1.7e308); // y_dot
        let mut s: Stepper = serde_json::from_value(v).unwrap();
        // Past the point the integrator had reached, so it steps from it.
        s.advance(0.01)
    });
    assert!(matches!(err, Err(StepError::NonFinite { .. })), "{err:?}");
}

/// At rest with no torque the error estimate is 0, so the step would grow
/// fivefold per step: `h_max` bounds it, `max_steps` bounds the work.
#[test]
fn a_huge_step_at_rest_stops_at_the_budget() {
    let cfg = Config {
        control: ControlMode::Torque,
        max_steps: 1000,
        ..Config::default()
    };
    let h_max = cfg.h_max;
    let a = within(30, move || {
        let mut s = Stepper::new(cfg).unwrap();
        let a = s.advance(1e308).unwrap();
        let o = s.outputs();
        assert!(o.reals().iter().all(|x| x.is_finite()));
        assert_eq!(o.time, a.time);
        // It goes on from there.
        let b = s.advance(1.0).unwrap();
        assert!(b.complete && b.time > a.time);
        a
    });
    assert!(!a.complete && !a.terminated);
    assert!(
        a.time > 0.0 && a.time <= 1000.0 * h_max * (1.0 + 1e-12),
        "{a:?}"
    );
}

/// A step too small to move the clock is refused, not looped on.
#[test]
fn a_step_below_the_clocks_resolution_is_refused() {
    let mut s = Stepper::new(Config::default()).unwrap();
    s.advance(1.0).unwrap();
    let before = s.clone();
    assert!(matches!(
        s.advance(1e-300),
        Err(StepError::StepTooSmall { .. })
    ));
    assert_eq!(s, before);
}

/// Out-of-range settings are refused by name.
#[test]
fn integrator_settings_have_ranges() {
    for (cfg, field) in [
        (
            Config {
                h_max: 0.0,
                ..Config::default()
            },
            "h_max",
        ),
        (
            Config {
                max_steps: 0,
                ..Config::default()
            },
            "max_steps",
        ),
        (
            Config {
                rtol: 1e-20,
                ..Config::default()
            },
            "rtol",
        ),
    ] {
        assert_eq!(cfg.validate().unwrap_err().field, field);
    }
}

/// Red team: the CLI's run ignored an incomplete `advance` (the step
/// budget spent) and went on silently from the wrong time, so that
/// `max_steps` seemed to have no effect. It is now an error naming the
/// budget and the time.
#[test]
fn a_run_that_spends_its_step_budget_says_so() {
    let mut cfg = wheelbot::sim::Config {
        reference: wheelbot::control::Reference::Profile(wheelbot::control::Profile::VerticalJump),
        max_steps: 1000,
        ..wheelbot::sim::Config::default()
    };
    cfg.params.i_o = 1e-12;
    let e = wheelbot::cli::run::run(cfg, 1e-3, 5.2)
        .unwrap_err()
        .to_string();
    assert!(e.contains("max_steps = 1000"), "{e}");
}

/// Red team: `compare` dropped HIL rows the simulation could not reach in
/// one step budget (a row at t = 51 s) and still reported success. It is
/// now an error naming the budget; rows after a paper-model landing are
/// counted as not compared.
#[test]
fn compare_refuses_rows_it_cannot_reach_and_counts_those_after_the_end() {
    use wheelbot::cli::compare::{compare, HilRow};
    let row = |time| HilRow {
        time,
        psi_dot: 0.0,
        i_q: 0.0,
        phase: 0,
    };
    let cfg = wheelbot::sim::Config {
        control: wheelbot::control::ControlMode::Velocity,
        reference: wheelbot::control::Reference::Profile(wheelbot::control::Profile::VerticalJump),
        max_steps: 1000,
        ..wheelbot::sim::Config::default()
    };
    let e = compare(cfg, &[row(0.001), row(51.0)]).unwrap_err();
    assert!(e.contains("max_steps = 1000"), "{e}");
    let paper = wheelbot::sim::Config {
        control: wheelbot::control::ControlMode::Velocity,
        contact: wheelbot::sim::ContactModel::Paper,
        reference: wheelbot::control::Reference::Profile(wheelbot::control::Profile::VerticalJump),
        ..wheelbot::sim::Config::default()
    };
    let c = compare(paper, &[row(1.0), row(5.0), row(7.0)]).unwrap();
    assert_eq!((c.rows, c.rows_not_compared), (2, 1));
}

#[test]
fn a_breakpoint_a_hair_after_the_start_is_stepped_over() {
    // Rows 1e-300 s apart: the starting step size once underflowed to 0
    // and every step went nowhere until the budget ran out.
    use wheelbot::control::{Reference, Table};
    for dt in [1e-300, 1e-250, 1e-200] {
        let table = Table::new(vec![(0.0, 0.0), (dt, 100.0)]).unwrap();
        let cfg = Config {
            reference: Reference::Table(table),
            ..Config::default()
        };
        let mut st = Stepper::new(cfg).unwrap();
        let a = st.advance(0.01).unwrap();
        assert!(a.complete, "rows {dt} s apart: {a:?}");
        assert_eq!(st.time(), 0.01);
        assert!(st.stats().accepted < 10_000, "{:?}", st.stats());
    }
}
