//! Regression test of the red team's issue 10 on the FMU, through the C
//! ABI (run with `WHEELBOT_FMU=<old .fmu>` to see it fail against an older
//! build): a vanishing velocity observer bandwidth.

mod support;
use support::*;

/// `observer_bw = 1e-300` was within the declared range [0, 4000]: the
/// PLL's gain `bw²` underflows to 0 and the driver loop's velocity
/// estimate never moves, so `control_mode = 2` ran an open loop that spun
/// the pendulum up and lifted off at 0.6 s. The declared minimum is now
/// a bandwidth that tracks (10 rad/s, `src/physics/params.rs`); below it
/// fmi2SetReal refuses, naming the parameter, and changes nothing.
#[test]
fn a_vanishing_observer_bandwidth_is_refused_when_it_is_set() {
    within(60.0, "observer_bw = 1e-300", || {
        let t = target();
        let v = t.var("observer_bw").expect("observer_bw");
        let min = v.min.expect("a declared min");
        assert!(min >= 1.0, "the declared minimum tracks: {v:?}");
        let s = Session::new(&t);
        for bad in [1e-300, 0.0, min * (1.0 - 1e-12)] {
            assert_eq!(s.set_real("observer_bw", bad), ERROR, "{bad:e}");
            let log = s.take_log();
            assert!(
                log.iter().any(|r| r.message.contains("`observer_bw`")),
                "{bad:e}: {log:?}"
            );
        }
        assert_eq!(s.set_integer("control_mode", 2), OK);
        s.init();
        assert_eq!(
            s.real("observer_bw"),
            350.0,
            "the refused values changed nothing"
        );
        assert_eq!(s.step(0.0, 1e-3), OK);
        s.free();
        // The minimum itself is a bandwidth the loop runs with.
        let s = Session::new(&t);
        assert_eq!(s.set_real("observer_bw", min), OK);
        assert_eq!(s.set_integer("control_mode", 2), OK);
        s.init();
        assert_eq!(s.step(0.0, 1e-3), OK);
        s.free();
    });
}
