//! The torque is the controller's law at every instant of a run with
//! impacts: `tau = clamp(k_p (psi_dot_ref − psi_dot), ±tau_max)`. An impact
//! changes `psi_dot` at once, so the saturation mode held before it may no
//! longer be the one the law gives after it. (Found by `optimize
//! --objective max-apex`: a run whose torque stayed at +tau_max after a
//! bounce, with psi_dot far above its reference, spun the pendulum up to
//! 2900 rad/s and "jumped" 67 body lengths.)

use wheelbot::cli::run;
use wheelbot::control::{Profile, Reference, Table};
use wheelbot::sim::Config;

fn check(cfg: Config) {
    let p = cfg.params;
    let r = run::run(cfg, 1e-3, 8.0).unwrap();
    assert!(r.summary.landings >= 2, "the case has impacts");
    for row in r.rows.iter().filter(|r| r.event.is_none()) {
        let o = &row.outputs;
        let law = (p.k_p * (o.psi_dot_target - o.psi_dot)).clamp(-p.tau_max, p.tau_max);
        // Between located saturation events the torque may be on the far
        // side of the kink by the event tolerance: 1e-6 N m is far below
        // the 0.75 N m between the two saturated values.
        assert!(
            (o.tau - law).abs() < 1e-6,
            "t = {}: tau {} but the law gives {law} (psi_dot {}, reference {})",
            o.time,
            o.tau,
            o.psi_dot,
            o.psi_dot_target
        );
    }
}

#[test]
fn torque_follows_the_law_through_the_vertical_jumps_bounces() {
    check(Config {
        reference: Reference::Profile(Profile::VerticalJump),
        ..Config::default()
    });
}

#[test]
fn torque_follows_the_law_after_the_bounce_that_optimize_exploited() {
    let t = Table::new(vec![
        (0.0, 0.0),
        (5.549487143199755, -43.659051373742074),
        (5.549487143199755, -176.98338803067247),
        (5.81232947421581, -176.98338803067247),
        (5.81232947421581, 200.0),
    ])
    .unwrap();
    let cfg = Config {
        reference: Reference::Table(t),
        ..Config::default()
    };
    check(cfg.clone());
    // And nothing like its 10 m apex: the highest flight stays below a
    // metre (the paper reports jumps under one body length, 0.152 m).
    let r = run::run(cfg, 1e-3, 8.0).unwrap();
    let top = r
        .summary
        .flights
        .iter()
        .map(|f| f.apex_y)
        .fold(0.0, f64::max);
    assert!(top < 1.0, "apex {top} m");
}
