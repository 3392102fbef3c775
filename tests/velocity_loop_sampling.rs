//! `control_mode = 2`'s outputs are a function of time, not of how the
//! caller steps to it (red team, issue 10). The driver's loop updates at
//! every `k · 50 µs`; the convention (README, "The driver's velocity
//! loop"; docs/src/hil.md) is that the update at `t = k · TS` takes
//! effect just after `t`, as in the firmware (whose interrupt computes the
//! new current after the period starts) and as FMI's inputs need (an
//! input set at `t` takes part in the update at `t`): the outputs at `t`
//! are those of the period that ends there. Communication grids `i h`
//! meet the period grid only to within a few ulps (0.001 · 3 is not
//! 60 · 50e-6 in floating point), so a time within rounding of a boundary
//! is that boundary.

use wheelbot::control::tinymovr_loop::TS;
use wheelbot::control::{ControlMode, Profile, Reference};
use wheelbot::sim::{Config, ContactModel, Outputs, Stepper};

fn cfg() -> Config {
    Config {
        reference: Reference::Profile(Profile::VerticalJump),
        control: ControlMode::Velocity,
        contact: ContactModel::Full,
        ..Config::default()
    }
}

/// Outputs at every millisecond up to `n` ms, reached with steps of `h`:
/// `summed` adds `h` to the stepper's time at each step (as an FMU master
/// does, `t + h`), otherwise the times are counted (`i h`).
fn sampled(h: f64, summed: bool, n: u64) -> Vec<Outputs> {
    let mut s = Stepper::new(cfg()).unwrap();
    let per_ms = (1e-3 / h).round() as u64;
    let mut out = Vec::new();
    for i in 1..=n * per_ms {
        if summed {
            s.advance(h).unwrap();
        } else {
            let t = i as f64 * h;
            s.advance(t - s.time()).unwrap();
        }
        if i % per_ms == 0 {
            out.push(s.outputs());
        }
    }
    out
}

/// Every output but the time, as bits.
fn bits(o: &Outputs) -> Vec<u64> {
    let mut v: Vec<u64> = o.reals().iter().map(|x| x.to_bits()).collect();
    v.extend([o.phase as u64, u64::from(o.jumps), u64::from(o.landings)]);
    v
}

#[test]
fn outputs_at_shared_times_do_not_depend_on_the_step_that_reached_them() {
    // 0.3 s of the vertical jump's ramp: the current changes every period.
    let n = 300;
    let exact = sampled(TS, false, n); // on the period grid itself, k · TS
    for (name, run) in [
        ("50 µs summed", sampled(TS, true, n)),
        ("1 ms counted", sampled(1e-3, false, n)),
        ("1 ms summed", sampled(1e-3, true, n)),
        ("0.25 ms summed", sampled(2.5e-4, true, n)),
    ] {
        for (k, (a, b)) in exact.iter().zip(&run).enumerate() {
            // The times themselves are the callers' (a few ulps apart).
            assert!(
                (a.time - b.time).abs() <= 1e-12 * a.time,
                "{name}: {a:?} {b:?}"
            );
            // Everything else is the same point, bit for bit: the state at
            // the boundary and the current of the period that ends there.
            assert_eq!(
                bits(a),
                bits(b),
                "{name}, t = {} ms: I_q {} vs {}",
                k + 1,
                a.i_q,
                b.i_q
            );
        }
    }
}

#[test]
fn the_current_at_a_boundary_is_the_one_of_the_period_that_ends_there() {
    // Midway through period k − 1 nothing is ambiguous; at its end (the
    // boundary k · TS, reached by any grid) the current is still its own.
    let mut s = Stepper::new(cfg()).unwrap();
    let mut t = 0.0;
    for k in 1..=2000u64 {
        let mid = (k as f64 - 0.5) * TS;
        s.advance(mid - s.time()).unwrap();
        let inside = s.outputs().i_q;
        t += TS; // summed: within ulps of k · TS, on either side
        s.advance(t - s.time()).unwrap();
        assert_eq!(s.outputs().i_q, inside, "period {k}, t = {t:e}");
    }
}
