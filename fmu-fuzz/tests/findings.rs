//! Regression tests of the findings of issue 8, through the FMU's C ABI.
//! Each one failed (or hung, and failed by its watchdog) against the FMU
//! before the fix: run them with `WHEELBOT_FMU=<old .fmu>` to see.

mod support;
use fmu_fuzz::fnv;
use std::process::Command;
use support::*;

/// (a) In torque mode at rest the error estimate is 0 and the step grew
/// without bound; a step of 1e308 never returned. Now the internal step
/// is bounded (`h_max`) and so is the work of one step (`max_steps`):
/// the step ends early with fmi2Discard, not terminated, at a consistent
/// time with finite outputs.
#[test]
fn a_huge_step_in_torque_mode_returns_with_discard() {
    within(60.0, "fmi2DoStep(0, 1e308) in torque mode", || {
        let t = target();
        let s = Session::new(&t);
        assert_eq!(s.set_integer("control_mode", 0), OK);
        s.init();
        let st = s.step(0.0, 1e308);
        assert_eq!(st, DISCARD, "{:?}", s.take_log());
        let (a, lst) = s.last_successful_time();
        let (b, term) = s.terminated();
        assert_eq!((a, b), (OK, OK));
        assert!(lst > 0.0 && lst.is_finite(), "last successful time {lst}");
        assert!(!term, "running out of steps is not the end of the run");
        for (n, x) in s.outputs() {
            assert!(x.is_finite(), "{n} = {x}");
        }
        let log = s.take_log();
        assert!(
            log.iter().any(|r| r.message.contains("max_steps")),
            "the Discard names its cause: {log:?}"
        );
        s.free();
    });
}

/// (b) `g = 1e50` was accepted; the next steps then never returned. A
/// value outside the declared range is now refused when it is set, and
/// the rest of the tester's sequence runs normally.
#[test]
fn absurd_gravity_is_refused_and_the_run_goes_on() {
    within(60.0, "the g = 1e50 sequence", || {
        let t = target();
        let g = t.var("g").unwrap();
        assert!(
            g.max.is_some_and(|m| m < 1e50) && g.min.is_some(),
            "the model description declares g's range: {g:?}"
        );
        let s = Session::new(&t);
        assert_eq!(s.set_real("g", 1e50), ERROR);
        let log = s.take_log();
        assert!(log.iter().any(|r| r.message.contains("`g`")), "{log:?}");
        s.init();
        assert_eq!(s.real("g"), 9.81, "the refused value changed nothing");
        assert_eq!(s.step(0.0, 1e-3), OK);
        assert_eq!(s.set_real("psi_dot_ref", 8.22), OK);
        assert_eq!(s.step(1e-3, 1e-3), OK);
        s.free();
    });
}

/// A very large step at rest panicked (`min > max`), with the panic text
/// and, under RUST_BACKTRACE, a backtrace on the host's stderr. Run in a
/// child process whose stderr is captured.
#[test]
fn a_huge_step_at_rest_neither_panics_nor_prints() {
    if std::env::var_os("FMU_FUZZ_CHILD").is_some() {
        let t = target();
        let s = Session::new(&t);
        s.init();
        let st = s.step(0.0, 1e308);
        let log = s.take_log();
        assert_ne!(st, ERROR, "{log:?}");
        assert!(!log.iter().any(|r| r.message.contains("panic")), "{log:?}");
        s.free();
        return;
    }
    let out = Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "a_huge_step_at_rest_neither_panics_nor_prints",
            "--nocapture",
            "--test-threads=1",
        ])
        .env("FMU_FUZZ_CHILD", "1")
        .env("RUST_BACKTRACE", "1")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "child failed: {err}");
    assert!(
        !err.contains("panicked") && !err.contains("stack backtrace"),
        "the FMU wrote to the host's stderr:\n{err}"
    );
}

/// Status kinds the slave cannot provide answer fmi2Discard (FMI 2.0,
/// 4.2.3), and the last step's status is part of the FMU state.
#[test]
fn status_queries_follow_the_standard() {
    within(60.0, "status queries", || {
        let t = target();
        let s = Session::new(&t);
        assert_eq!(s.set_integer("reference", 1), OK);
        // The paper's contact model: its run ends (Discard) at the landing.
        assert_eq!(s.set_integer("contact_model", 0), OK);
        s.init();
        assert_eq!(s.step(0.0, 1e-3), OK);
        let f = t.f();
        let (mut st, mut r, mut b, mut i) = (0i32, 0f64, 0i32, 0i32);
        let mut p: *const std::ffi::c_char = std::ptr::null();
        // SAFETY: writable outputs of the right types.
        unsafe {
            for kind in [1, 2, 3] {
                assert_eq!(
                    (f.get_status)(s.c, kind, &mut st),
                    DISCARD,
                    "GetStatus({kind})"
                );
            }
            for kind in [0, 1, 3] {
                assert_eq!(
                    (f.get_real_status)(s.c, kind, &mut r),
                    DISCARD,
                    "GetRealStatus({kind})"
                );
            }
            for kind in [0, 1, 2] {
                assert_eq!(
                    (f.get_boolean_status)(s.c, kind, &mut b),
                    DISCARD,
                    "GetBooleanStatus({kind})"
                );
            }
            for kind in [0, 1, 2, 3] {
                assert_eq!(
                    (f.get_integer_status)(s.c, kind, &mut i),
                    DISCARD,
                    "GetIntegerStatus({kind})"
                );
                assert_eq!(
                    (f.get_string_status)(s.c, kind, &mut p),
                    DISCARD,
                    "GetStringStatus({kind})"
                );
            }
        }
        assert_eq!(s.do_step_status(), (OK, OK));
        // Take a state before the landing, run into the landing (Discard),
        // restore: the restored instance reports the status of its step.
        let mut time = 1e-3;
        let before = loop {
            if time > 5.3 {
                break s.get_state();
            }
            assert_eq!(s.step(time, 1e-2), OK);
            time += 1e-2;
        };
        let saved_time = time;
        loop {
            match s.step(time, 1e-2) {
                OK => time += 1e-2,
                DISCARD => break,
                x => panic!("step {x}"),
            }
        }
        assert_eq!(s.do_step_status(), (OK, DISCARD));
        assert_eq!(s.terminated(), (OK, true));
        assert_eq!(s.set_state(before), OK);
        assert_eq!(s.do_step_status(), (OK, OK));
        assert_eq!(s.terminated(), (OK, false));
        assert_eq!(s.step(saved_time, 1e-2), OK);
        s.free();
    });
}

/// A state of one instance is refused by another (it belongs to its
/// instance; moving one goes through serialization), and a state left
/// behind by a freed instance is gone with it.
#[test]
fn states_belong_to_their_instance() {
    within(60.0, "state ownership", || {
        let t = target();
        let a = Session::new(&t);
        let b = Session::new(&t);
        a.init();
        b.init();
        assert_eq!(a.step(0.0, 0.1), OK);
        let sa = a.get_state();
        assert_eq!(b.set_state(sa), ERROR, "another instance's state");
        let log = b.take_log();
        assert!(
            log.iter().any(|r| r.message.contains("another instance")),
            "{log:?}"
        );
        // Through serialization it moves, as FMI intends.
        let bytes = a.serialize(sa);
        let (st, sb) = b.deserialize(&bytes);
        assert_eq!(st, OK);
        assert_eq!(b.set_state(sb), OK);
        assert_eq!(b.step(0.1, 0.1), OK);
        // Orphan: `a` is freed without fmi2FreeFMUstate; its state goes too.
        a.free();
        assert_eq!(b.set_state(sa), ERROR, "an orphaned state was accepted");
        b.free();
    });
}

/// Memory stays flat over 10^5 instantiate / take states / free cycles in
/// which the states are never freed by the master (they leaked about
/// 1.1 kB a cycle).
#[test]
fn freeing_instances_frees_their_states() {
    within(300.0, "10^5 instance cycles", || {
        let t = target();
        let log = fmi_import::raw::RawLogger::new();
        let name = std::ffi::CString::new("cycle").unwrap();
        let f = t.f();
        let cycle = || {
            // SAFETY: `log` outlives every instance made here.
            let c = unsafe { t.instantiate(Some(&name), Some(&t.guid), 1, &log, false) };
            assert!(!c.is_null());
            let mut s1: *mut std::ffi::c_void = std::ptr::null_mut();
            let mut s2: *mut std::ffi::c_void = std::ptr::null_mut();
            // SAFETY: a live instance and writable state pointers.
            unsafe {
                assert_eq!((f.get_fmu_state)(c, &mut s1), OK);
                assert_eq!((f.enter_initialization_mode)(c), OK);
                assert_eq!((f.get_fmu_state)(c, &mut s2), OK);
                (f.free_instance)(c);
            }
            let _ = log.take();
        };
        for _ in 0..20_000 {
            cycle();
        }
        let before = rss();
        for _ in 0..100_000 {
            cycle();
        }
        let grown = rss().saturating_sub(before);
        eprintln!(
            "10^5 instantiate / 2 orphaned states / free cycles: RSS {} kB -> {} kB",
            before >> 10,
            (before + grown) >> 10
        );
        assert!(
            grown < 8 << 20,
            "resident memory grew by {} kB over 10^5 cycles",
            grown >> 10
        );
    });
}

/// A state with a few payload bytes changed and its checksum recomputed
/// (anyone can) was accepted, and the next fmi2DoStep never returned. Each
/// byte of an in-flight state's payload is now set to 0x00, 0x7f and
/// 0xff in turn: every such state is refused, or it steps (returns, with
/// finite outputs or an error).
#[test]
fn crafted_states_are_refused_or_harmless() {
    within(300.0, "crafted states", || {
        let t = target();
        let s = Session::new(&t);
        assert_eq!(s.set_integer("reference", 1), OK);
        s.init();
        let mut time = 0.0;
        while time < 5.32 {
            assert_eq!(s.step(time, 1e-2), OK);
            time += 1e-2;
        }
        let good = s.serialize(s.get_state());
        let (mut refused, mut accepted) = (0, 0);
        for at in fnv::HEADER..good.len() {
            for v in [0x00u8, 0x7f, 0xff] {
                if good[at] == v {
                    continue;
                }
                let mut b = good.clone();
                b[at] = v;
                assert!(fnv::reseal(&mut b));
                let (st, state) = s.deserialize(&b);
                if st != OK {
                    refused += 1;
                    continue;
                }
                accepted += 1;
                assert_eq!(s.set_state(state), OK);
                let (_, t_now) = s.last_successful_time();
                if s.step(t_now, 1e-3) == OK {
                    for (n, x) in s.outputs() {
                        assert!(x.is_finite(), "byte {at} = {v:#x}: {n} = {x}");
                    }
                }
                let mut st = state;
                // SAFETY: our own state, freed once.
                unsafe { (t.f().free_fmu_state)(s.c, &mut st) };
                let _ = s.take_log();
            }
        }
        assert!(refused > 0, "no crafted state was refused");
        eprintln!("crafted states: {refused} refused, {accepted} accepted and harmless");
        s.free();
    });
}
