//! Regression tests of the second red-team pass on the FMU (after issue 8),
//! through the C ABI. Each failed against the FMU before its fix (run with
//! `WHEELBOT_FMU=<old .fmu>` to see). The crafted-float finding (a NaN
//! input with no variable of its own, accepted with a recomputed checksum)
//! is tested exhaustively on the decoder, `fmu/src/state.rs`.

mod support;
use support::*;

/// `g = 0` was inside the declared range, and the run started "in flight"
/// with a jump counted and no lift-off time, then "landed" 76 µm inside
/// the ground. With no weight nothing holds the robot on the ground: the
/// range now starts above zero and says so.
#[test]
fn zero_gravity_is_refused() {
    within(30.0, "g = 0", || {
        let t = target();
        let g = t.var("g").unwrap();
        assert!(g.min.is_some_and(|m| m > 0.0), "{g:?}");
        let s = Session::new(&t);
        assert_eq!(s.set_real("g", 0.0), ERROR);
        assert_eq!(s.set_real("g", g.min.unwrap()), OK);
        s.init();
        // At the floor of the range the robot stands and rolls.
        assert_eq!(s.step(0.0, 1e-3), OK);
        assert_eq!(s.real("y"), 0.0);
        s.free();
    });
}

/// A positive finite step that cannot change the time in floating point
/// (t = 1, h = 1e-16: t + h == t) is a valid request with nothing to do:
/// fmi2OK, not fmi2Error.
#[test]
fn a_step_too_small_to_move_the_clock_is_ok() {
    within(30.0, "tiny steps", || {
        let t = target();
        let s = Session::new(&t);
        assert_eq!(s.set_integer("reference", 1), OK);
        s.init();
        assert_eq!(s.step(0.0, 1.0), OK);
        let before = s.outputs();
        for h in [1e-16, 1e-300, 5e-324] {
            assert_eq!(s.step(1.0, h), OK, "h = {h}: {:?}", s.take_log());
            assert_eq!(s.outputs(), before, "h = {h} changed nothing");
        }
        assert_eq!(s.step(1.0, 1e-3), OK);
        s.free();
    });
}

/// Stiff parameters inside their ranges (a huge gain on a tiny pendulum)
/// underflowed the integrator's step and left the instance in its error
/// state. A step the dynamics cannot be integrated through is
/// fmi2Discard with the last successful time, not terminated, and an
/// earlier state can be restored.
#[test]
fn dynamics_too_stiff_to_integrate_discard_the_step() {
    within(60.0, "stiff parameters", || {
        let t = target();
        let s = Session::new(&t);
        for (n, v) in [
            ("k_p", 1e3),
            ("tau_max", 1e4),
            ("m_p", 1e-9),
            ("l_p", 1e-6),
            ("I_o", 1e-12),
        ] {
            assert_eq!(s.set_real(n, v), OK, "{n}");
        }
        assert_eq!(s.set_integer("reference", 1), OK);
        s.init();
        let start = s.get_state();
        let st = s.step(0.0, 1e-3);
        assert_eq!(st, DISCARD, "{:?}", s.take_log());
        let (a, lst) = s.last_successful_time();
        let (b, term) = s.terminated();
        assert_eq!((a, b), (OK, OK));
        assert_eq!(lst, 0.0);
        assert!(!term);
        // The Discard names its cause, and the instance is not in error:
        // a state can be restored.
        assert_eq!(s.set_state(start), OK);
        s.free();
    });
}

/// Bytes after a serialized state (a size larger than the state's) were
/// ignored; the size given is part of the request, so the state is
/// refused.
#[test]
fn a_serialized_state_with_trailing_bytes_is_refused() {
    within(30.0, "trailing bytes", || {
        let t = target();
        let s = Session::new(&t);
        s.init();
        assert_eq!(s.step(0.0, 1e-3), OK);
        let mut b = s.serialize(s.get_state());
        assert_eq!(s.deserialize(&b).0, OK);
        b.push(0);
        assert_eq!(s.deserialize(&b).0, ERROR);
        s.free();
    });
}
