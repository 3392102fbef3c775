//! Physics that cannot lie: the energy balance, and the centre of mass
//! flying a parabola.

mod common;
use common::*;
use wheelbot::sim::{EventKind, Phase};

/// `T + V − ∫ tau psi' dt` is a constant of motion in rolling (the contact
/// forces do no work without slip) and in flight. Checked at every output
/// and event row of the paper's vertical jump, through both phases.
#[test]
fn energy_minus_motor_work_is_constant_through_rolling_and_flight() {
    let run = vertical_jump(1e-11);
    let e0 = run.rows[0].outputs.energy - run.rows[0].outputs.motor_work;
    // At rest, pendulum down: T = 0, V = −m_p g l_p.
    let p = wheelbot::physics::Params::default();
    assert!((e0 + p.m_p * p.g * p.l_p).abs() < 1e-15);
    let mut worst: f64 = 0.0;
    let mut flight_rows = 0;
    for r in &run.rows {
        let o = &r.outputs;
        worst = worst.max((o.energy - o.motor_work - e0).abs());
        flight_rows += (o.phase == Phase::Flight) as usize;
    }
    assert!(flight_rows > 50, "the run must include a flight");
    // The motor did real work: the balance is not trivially 0 = 0.
    let last = run.rows.last().unwrap().outputs;
    assert!(
        last.motor_work.abs() > 1.0,
        "motor work {}",
        last.motor_work
    );
    assert!(worst < 1e-9, "energy balance off by {worst:e} J");
}

/// In flight the only external force is gravity: the centre of mass moves
/// with constant horizontal velocity and vertical acceleration −g, from its
/// position and velocity at lift-off (taken from the lift-off state).
#[test]
fn centre_of_mass_flies_a_parabola() {
    let run = vertical_jump(1e-10);
    let p = wheelbot::physics::Params::default();
    let lo = event(&run.rows, EventKind::Liftoff).outputs;
    let k = p.m_p / p.m() * p.l_p;
    let vx = lo.x_dot - k * lo.theta.cos() * lo.theta_dot;
    let vy = lo.y_dot + k * lo.theta.sin() * lo.theta_dot;
    assert!(
        vy > 0.0,
        "the paper's lift-off condition: centre of mass moving up"
    );
    let mut n = 0;
    for r in run.rows.iter().filter(|r| r.outputs.phase == Phase::Flight) {
        let o = &r.outputs;
        let dt = o.time - lo.time;
        let xc = lo.x_com + vx * dt;
        let yc = lo.y_com + vy * dt - 0.5 * p.g * dt * dt;
        assert!(
            (o.x_com - xc).abs() < 1e-8,
            "x_com off by {} at {}",
            o.x_com - xc,
            o.time
        );
        assert!(
            (o.y_com - yc).abs() < 1e-8,
            "y_com off by {} at {}",
            o.y_com - yc,
            o.time
        );
        n += 1;
    }
    assert!(n > 50);
    // The hoop centre does not: it circles the centre of mass.
    let far = run
        .rows
        .iter()
        .filter(|r| r.outputs.phase == Phase::Flight)
        .map(|r| (r.outputs.y - r.outputs.y_com).abs())
        .fold(0.0, f64::max);
    assert!(
        far > 0.5 * k,
        "hoop centre stays {far} from the centre of mass"
    );
}

/// Landing is where the hoop centre returns to the ground moving down, and
/// the apex is the highest point between lift-off and landing.
#[test]
fn landing_and_apex_are_where_they_should_be() {
    let run = vertical_jump(1e-10);
    let land = event(&run.rows, EventKind::Landing).outputs;
    assert!(
        land.y.abs() < 1e-9 && land.y_dot < 0.0,
        "landing y {} y' {}",
        land.y,
        land.y_dot
    );
    let apex = run.summary.apex_y.unwrap();
    let grid_max = run
        .rows
        .iter()
        .filter(|r| r.outputs.phase == Phase::Flight)
        .map(|r| r.outputs.y)
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(
        apex >= grid_max && apex - grid_max < 1e-4,
        "apex {apex} vs grid {grid_max}"
    );
    assert_eq!(run.rows.last().unwrap().event, Some(EventKind::Landing));
    assert!(run.summary.terminated);
}
