//! `run::summary`, the run without its output grid (what `wheelbot sweep`
//! and batches of runs call), against the second method it replaces: the
//! summary of the whole run on a fine output grid (`run::run`, what
//! `simulate` writes). The stepper integrates ahead of the communication
//! points and serves them from its dense output, so leaving them out
//! changes nothing but the rows nobody reads.

use wheelbot::cli::run::{self, Summary};
use wheelbot::control::{ControlMode, Profile, Reference};
use wheelbot::sim::{Config, ContactModel};

fn config(profile: Profile, contact: ContactModel, control: ControlMode) -> Config {
    Config {
        reference: Reference::Profile(profile),
        contact,
        control,
        ..Config::default()
    }
}

/// Both paper profiles in both contact models, the driver's velocity loop,
/// and floors other than the default (a slippery one, a dead one).
fn cases() -> Vec<(String, Config)> {
    let mut out = Vec::new();
    for profile in [Profile::VerticalJump, Profile::HorizontalJump] {
        for contact in [ContactModel::Paper, ContactModel::Full] {
            out.push((
                format!("{profile:?} {contact:?}"),
                config(profile, contact, ControlMode::Proportional),
            ));
        }
    }
    let mut slippery = config(
        Profile::VerticalJump,
        ContactModel::Full,
        ControlMode::Proportional,
    );
    slippery.params.mu = 0.15;
    slippery.params.e_n = 0.9;
    out.push(("slippery, lively".into(), slippery));
    let mut dead = config(
        Profile::HorizontalJump,
        ContactModel::Full,
        ControlMode::Proportional,
    );
    dead.params.e_n = 0.0;
    dead.params.m_p = 0.15;
    out.push(("dead floor, heavy pendulum".into(), dead));
    out.push((
        "velocity loop".into(),
        config(
            Profile::VerticalJump,
            ContactModel::Full,
            ControlMode::Velocity,
        ),
    ));
    out
}

/// Every field as its exact text (shortest round trip: distinct floats,
/// `-0.0` included, never print alike).
fn exact(s: &Summary) -> String {
    serde_json::to_string(s).unwrap()
}

#[test]
fn the_summary_is_the_fine_grid_run_s_summary() {
    for (name, cfg) in cases() {
        let t_end = if cfg.control == ControlMode::Velocity {
            6.0
        } else {
            8.0
        };
        let fast = run::summary(cfg.clone(), 1e-3, t_end).unwrap();
        let whole = run::run(cfg, 1e-4, t_end).unwrap();
        // The energy balance is the only figure sampled on the rows: the
        // fast run's rows (start, events, end) are among the whole run's.
        let mut full = whole.summary.clone();
        assert!(
            fast.energy_balance_error <= full.energy_balance_error,
            "{name}: {} > {}",
            fast.energy_balance_error,
            full.energy_balance_error
        );
        full.energy_balance_error = fast.energy_balance_error;
        assert_eq!(exact(&fast), exact(&full), "{name}");
        assert!(fast.jumps > 0, "{name}: no jump to compare");
    }
}

#[test]
fn summaries_do_not_depend_on_the_output_grid() {
    for (name, cfg) in cases()
        .into_iter()
        .filter(|(_, c)| c.control != ControlMode::Velocity)
    {
        let at = |dt: f64| exact(&run::summary(cfg.clone(), dt, 8.0).unwrap());
        let reference = at(1e-3);
        // Fine, coarse, not dividing the end time, one interval.
        for dt in [1e-4, 0.01, 1.0 / 3.0, 0.37, 8.0] {
            assert_eq!(at(dt), reference, "{name} at dt = {dt}");
        }
    }
}

/// The apex of a flight is the highest of its located apex events and its
/// ends (the definition that makes it independent of the grid): no grid
/// row of a fine run rises above it by more than rounding.
#[test]
fn the_apex_is_the_highest_point_of_its_flight() {
    let mut flights = 0;
    for (name, cfg) in cases()
        .into_iter()
        .filter(|(_, c)| c.control != ControlMode::Velocity)
    {
        let r = run::run(cfg, 1e-4, 8.0).unwrap();
        for f in &r.summary.flights {
            let end = f.landing_time.unwrap_or(f64::INFINITY);
            let highest = r
                .rows
                .iter()
                .filter(|row| (f.liftoff_time..=end).contains(&row.outputs.time))
                .map(|row| row.outputs.y)
                .fold(f64::NEG_INFINITY, f64::max);
            assert!(highest >= f.apex_y, "{name}: the apex is one of the rows");
            assert!(
                highest - f.apex_y <= 1e-12,
                "{name}: a grid row {} m above the apex {} m of the flight at {} s",
                highest - f.apex_y,
                f.apex_y,
                f.liftoff_time
            );
            flights += 1;
        }
    }
    assert!(flights > 20, "{flights} flights");
}

#[test]
fn a_run_cut_short_by_its_budget_fails_as_the_whole_run_does() {
    // The budget counts step attempts per advance to a grid point: the
    // summary makes the same advances (less those that take no step).
    let mut cfg = config(
        Profile::VerticalJump,
        ContactModel::Full,
        ControlMode::Proportional,
    );
    let mut failed = 0;
    for max_steps in [3, 8, 40] {
        cfg.max_steps = max_steps;
        for dt in [1e-3, 0.05, 1.0] {
            let no_balance = |mut s: Summary| {
                s.energy_balance_error = 0.0;
                exact(&s)
            };
            let fast = run::summary(cfg.clone(), dt, 8.0).map(no_balance);
            let whole = run::run(cfg.clone(), dt, 8.0).map(|r| no_balance(r.summary));
            assert_eq!(fast, whole, "max_steps {max_steps}, dt {dt}");
            failed += usize::from(fast.is_err());
        }
    }
    // Budgets that stop some runs and not others.
    assert!(failed > 0 && failed < 9, "{failed} of 9 failed");
}
