//! Checks against analytic results: the linearised rolling oscillation, the
//! mirror symmetry of the model, and convergence as the tolerance tightens.

mod common;
use common::*;
use wheelbot::cli::run::run;
use wheelbot::control::{ControlMode, Profile, Reference, Table};
use wheelbot::physics::Params;
use wheelbot::sim::{Config, EventKind, Inputs, Stepper};

/// With no torque, small motions about the hanging equilibrium while rolling
/// have `ω² = g (I_o + m R²) / (l_p (I_o + m R² − m_p R²))` (from the paper's
/// rolling equations linearised at θ = 0: mass matrix M₀, stiffness
/// diag(0, m_p g l_p)). A short torque pulse excites the motion; θ then
/// oscillates about 0 while the wheel drifts.
#[test]
fn small_rolling_oscillation_has_the_linearised_frequency() {
    let p = Params::default();
    let j = p.i_o + p.m() * p.r * p.r;
    let omega = (p.g * j / (p.l_p * (j - p.m_p * p.r * p.r))).sqrt();
    let cfg = Config {
        control: ControlMode::Torque,
        rtol: 1e-12,
        ..Config::default()
    };
    let mut st = Stepper::new(cfg).unwrap();
    st.set_inputs(Inputs {
        tau_cmd: 1e-4,
        psi_dot_ref: 0.0,
        ..Inputs::default()
    })
    .unwrap();
    st.advance(0.01).unwrap();
    st.set_inputs(Inputs {
        tau_cmd: 0.0,
        psi_dot_ref: 0.0,
        ..Inputs::default()
    })
    .unwrap();
    // Zero crossings of θ, located by linear interpolation on a fine grid.
    let h = 1e-4;
    let mut prev = st.outputs();
    let mut crossings = Vec::new();
    let mut amp: f64 = 0.0;
    while st.time() < 5.0 {
        st.advance(h).unwrap();
        let o = st.outputs();
        amp = amp.max(o.theta.abs());
        if prev.theta.signum() != o.theta.signum() && prev.theta != 0.0 {
            let s = prev.theta / (prev.theta - o.theta);
            crossings.push(prev.time + s * (o.time - prev.time));
        }
        prev = o;
    }
    assert!(amp > 1e-5 && amp < 1e-2, "amplitude {amp}");
    let n = crossings.len();
    assert!(n > 10, "{n} crossings");
    let period = 2.0 * (crossings[n - 1] - crossings[0]) / (n - 1) as f64;
    let expected = 2.0 * std::f64::consts::PI / omega;
    let rel = (period - expected).abs() / expected;
    // Amplitude correction is O(amp²) ≈ 1e-7; interpolation error similar.
    assert!(
        rel < 1e-5,
        "period {period} vs linearised {expected} (rel {rel:e})"
    );
}

/// The model is symmetric under reflection x → −x: negating the reference
/// negates x, φ, θ and every rate, leaves y, λ₂ and the energies alone, and
/// the events happen at the same times. The negated reference is given as a
/// table, so this also checks the table path against the built-in profile.
#[test]
fn negated_reference_mirrors_the_trajectory() {
    let rows = vec![
        (0.0, 0.0),
        (5.0, 10.0),
        (5.0, 40.0),
        (5.2, 40.0),
        (5.2, -200.0),
    ];
    let mirrored = Config {
        reference: Reference::Table(Table::new(rows).unwrap()),
        rtol: 1e-10,
        ..paper(Profile::VerticalJump, 1e-10)
    };
    let a = run(paper(Profile::VerticalJump, 1e-10), 1e-3, 6.0).unwrap();
    let b = run(mirrored, 1e-3, 6.0).unwrap();
    let la = event(&a.rows, EventKind::Liftoff).outputs.time;
    let lb = event(&b.rows, EventKind::Liftoff).outputs.time;
    assert!((la - lb).abs() < 1e-9, "lift-off {la} vs {lb}");
    let grid = |r: &&wheelbot::cli::run::Row| r.event.is_none();
    let mut n = 0;
    for (ra, rb) in a.rows.iter().filter(grid).zip(b.rows.iter().filter(grid)) {
        let (oa, ob) = (&ra.outputs, &rb.outputs);
        assert_eq!(oa.time, ob.time);
        let tol = 1e-7 * (1.0 + oa.theta_dot.abs());
        for (va, vb) in [
            (oa.x, ob.x),
            (oa.phi, ob.phi),
            (oa.theta, ob.theta),
            (oa.psi_dot, ob.psi_dot),
            (oa.tau, ob.tau),
            (oa.lambda_1, ob.lambda_1),
        ] {
            assert!((va + vb).abs() < tol, "t {}: {va} vs {vb}", oa.time);
        }
        for (va, vb) in [
            (oa.y, ob.y),
            (oa.lambda_2, ob.lambda_2),
            (oa.energy, ob.energy),
        ] {
            assert!((va - vb).abs() < tol, "t {}: {va} vs {vb}", oa.time);
        }
        n += 1;
    }
    assert!(n > 5000);
}

/// Tightening rtol converges: successive lift-off and landing times differ
/// by less and less, and the default tolerance is within 1e-9 s of the
/// tightest.
#[test]
fn event_times_converge_as_rtol_tightens() {
    let times: Vec<(f64, f64)> = [1e-6, 1e-8, 1e-10, 1e-12]
        .iter()
        .map(|&r| {
            let s = vertical_jump(r).summary;
            (s.liftoff_time.unwrap(), s.landing_time.unwrap())
        })
        .collect();
    let d: Vec<f64> = times
        .windows(2)
        .map(|w| (w[0].0 - w[1].0).abs().max((w[0].1 - w[1].1).abs()))
        .collect();
    assert!(
        d[0] > d[1] && d[1] > d[2],
        "differences do not shrink: {d:?}"
    );
    assert!(d[2] < 1e-9, "{d:?}");
    let default = vertical_jump(1e-9).summary;
    assert!((default.liftoff_time.unwrap() - times[3].0).abs() < 1e-9);
}
