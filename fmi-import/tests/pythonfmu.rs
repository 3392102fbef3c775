//! The importer against an FMU we did not write: tests/pyfmu/FirstOrder.py
//! built by pythonfmu (its C++ binary embeds CPython).
//!
//! FirstOrder integrates dy/dt = (K u - y)/tau exactly over each step, so
//! with constant inputs y(t) = K u (1 - exp(-t/tau)) from y(0) = 0: the test
//! compares with that closed form, not with recorded output.
//!
//! Everything runs in one #[test] because the embedded interpreter is
//! process-wide state and libpython has to be preloaded before the first
//! FMU opens; the parts run in a fixed order.

mod support;

use fmi_import::{Error, Fmu, PythonRuntime, Status, StepStatus, ValueType};

fn analytic(k: f64, u: f64, tau: f64, t: f64) -> f64 {
    k * u * (1.0 - (-t / tau).exp())
}

#[test]
fn pythonfmu_first_order_lag() {
    let python = support::python();
    let dir = tempfile::tempdir().unwrap();
    let fmu_path = support::build_pythonfmu(&python, "FirstOrder", dir.path());

    // Without libpython loaded first, the binary cannot even be loaded
    // (it leaves the CPython symbols to the host process). That must be an
    // error that says what to do, not a crash.
    match Fmu::open(&fmu_path) {
        Err(Error::LibraryLoad { message, .. }) => assert!(
            message.contains("preload_library_global"),
            "the load error should explain the fix: {message}"
        ),
        Err(e) => panic!("expected a LibraryLoad error before preloading libpython, got {e}"),
        Ok(_) => panic!("the pythonfmu binary loaded without libpython: was it preloaded?"),
    }

    let runtime = PythonRuntime::query(&python).unwrap();
    assert!(runtime.shared_library.is_file());
    runtime.preload().unwrap();
    let fmu = Fmu::open(&fmu_path).unwrap();

    let md = fmu.description();
    assert_eq!(md.model_name, "FirstOrder");
    assert_eq!(md.co_simulation.model_identifier, "FirstOrder");
    assert!(md
        .generation_tool
        .as_deref()
        .unwrap_or("")
        .contains("PythonFMU"));
    assert_eq!(
        md.output_variables()
            .map(|v| v.name.as_str())
            .collect::<Vec<_>>(),
        ["y", "steps"]
    );

    analytic_solution_and_logging(&fmu);
    boolean_input_pauses(&fmu);
    bad_calls_are_errors(&fmu);
    two_instances_are_independent(&fmu);
}

/// Parameters and inputs set by name (Real, Integer, String), then stepped:
/// y follows the closed form, `steps` counts, and the FMU's per-step log
/// messages arrive through the logger callback, formatted.
fn analytic_solution_and_logging(fmu: &Fmu) {
    let (tau, k, u, h, n) = (0.25, 3.0, 0.5, 0.01, 40);
    let inst = fmu.instantiate("lag", false, true).unwrap();
    inst.set_real_by_name("tau", tau).unwrap();
    inst.set_real_by_name("K", k).unwrap();
    inst.set_real_by_name("u", u).unwrap();
    inst.set_integer_by_name("max_steps", n).unwrap();
    inst.set_string_by_name("label", "lag").unwrap();
    inst.initialize(0.0, None).unwrap();

    // Read back by name: what we set is what the FMU holds.
    assert_eq!(inst.get_real_by_name("tau").unwrap(), tau);
    assert_eq!(inst.get_real_by_name("K").unwrap(), k);
    assert_eq!(inst.get_integer_by_name("max_steps").unwrap(), n);
    assert_eq!(inst.get_string_by_name("label").unwrap(), "lag");
    assert!(
        inst.get_boolean_by_name("enabled").unwrap(),
        "start value true"
    );
    assert_eq!(inst.get_real_by_name("y").unwrap(), 0.0);
    inst.take_log();

    let y_vr = inst.value_reference("y", ValueType::Real).unwrap();
    for i in 1..=n {
        let t = (i - 1) as f64 * h;
        assert_eq!(inst.do_step(t, h, true).unwrap(), StepStatus::Ok);
        let y = inst.get_real(&[y_vr]).unwrap()[0];
        let expected = analytic(k, u, tau, i as f64 * h);
        assert!(
            (y - expected).abs() <= 1e-12 * expected.abs().max(1.0),
            "step {i}: y = {y}, closed form {expected}"
        );
        assert_eq!(inst.get_integer_by_name("steps").unwrap(), i);
    }
    // After 40 steps of 0.01 s with tau = 0.25 s: 1 - e^-1.6 of the way to K u.
    let y_end = inst.get_real_by_name("y").unwrap();
    assert!((y_end - 1.5 * (1.0 - (-1.6f64).exp())).abs() < 1e-12);

    let log = inst.take_log();
    let steps: Vec<_> = log
        .iter()
        .filter(|r| r.message.starts_with("lag: step "))
        .collect();
    assert_eq!(
        steps.len(),
        n as usize,
        "one log message per step: {log:#?}"
    );
    assert_eq!(steps[0].message, "lag: step 1 to t=0.010");
    assert_eq!(steps[39].message, "lag: step 40 to t=0.400");
    assert_eq!(steps[0].instance, "lag");
    assert_eq!(steps[0].status, Status::Ok);

    // Step 41 exceeds max_steps: the model's do_step returns False, which
    // pythonfmu reports as fmi2Discard (not an error: the step just did not
    // happen), and the state is left as it was.
    assert_eq!(
        inst.do_step(n as f64 * h, h, true).unwrap(),
        StepStatus::Discard
    );
    assert_eq!(inst.get_real_by_name("y").unwrap(), y_end);
    assert_eq!(inst.get_integer_by_name("steps").unwrap(), n);
    let log = inst.take_log();
    assert!(
        log.iter().any(|r| r.message.contains("max_steps reached")),
        "{log:#?}"
    );
}

/// Boolean input: with `enabled` false the state holds still.
fn boolean_input_pauses(fmu: &Fmu) {
    let inst = fmu.instantiate("paused", false, false).unwrap();
    inst.initialize(0.0, None).unwrap();
    let (k, u, tau) = (2.0, 1.0, 0.5); // the model's start values
    for i in 0..10 {
        inst.do_step(i as f64 * 0.1, 0.1, true).unwrap();
    }
    let y1 = inst.get_real_by_name("y").unwrap();
    assert!((y1 - analytic(k, u, tau, 1.0)).abs() < 1e-12);
    inst.set_boolean_by_name("enabled", false).unwrap();
    assert!(!inst.get_boolean_by_name("enabled").unwrap());
    for i in 10..20 {
        inst.do_step(i as f64 * 0.1, 0.1, true).unwrap();
    }
    assert_eq!(
        inst.get_real_by_name("y").unwrap(),
        y1,
        "paused: y unchanged"
    );
    assert_eq!(
        inst.get_integer_by_name("steps").unwrap(),
        20,
        "still counted"
    );
}

fn bad_calls_are_errors(fmu: &Fmu) {
    let inst = fmu.instantiate("bad", false, false).unwrap();
    // Not yet initialised: refused before reaching the FMU.
    assert!(matches!(
        inst.do_step(0.0, 0.1, true),
        Err(Error::IllegalCall {
            function: "fmi2DoStep",
            ..
        })
    ));
    inst.initialize(0.0, None).unwrap();
    assert!(matches!(
        inst.get_real_by_name("nope"),
        Err(Error::UnknownVariable(n)) if n == "nope"
    ));
    assert!(matches!(
        inst.get_real_by_name("steps"),
        Err(Error::WrongType {
            expected: ValueType::Real,
            actual: ValueType::Integer,
            ..
        })
    ));
    assert!(matches!(
        inst.set_integer_by_name("y", 1),
        Err(Error::WrongType { .. })
    ));
    assert!(matches!(
        inst.get_real(&[999]),
        Err(Error::UnknownValueReference { vr: 999, .. })
    ));
    assert!(matches!(
        inst.set_real(&[0, 1], &[1.0]),
        Err(Error::LengthMismatch { .. })
    ));
    assert!(matches!(
        inst.set_string_by_name("label", "a\0b"),
        Err(Error::NulInString { .. })
    ));
    // pythonfmu FMUs built without --handle-state declare no state support.
    assert!(matches!(inst.get_fmu_state(), Err(Error::Unsupported(_))));
    // The instance still works after all that.
    assert_eq!(inst.do_step(0.0, 0.1, true).unwrap(), StepStatus::Ok);
    assert!(matches!(
        inst.enter_initialization_mode(),
        Err(Error::IllegalCall { .. })
    ));
    inst.terminate().unwrap();
    assert!(matches!(
        inst.do_step(0.1, 0.1, true),
        Err(Error::IllegalCall { .. })
    ));
}

/// Two live instances do not share state.
fn two_instances_are_independent(fmu: &Fmu) {
    let a = fmu.instantiate("a", false, false).unwrap();
    let b = fmu.instantiate("b", false, false).unwrap();
    a.set_real_by_name("u", 1.0).unwrap();
    b.set_real_by_name("u", -4.0).unwrap();
    a.initialize(0.0, None).unwrap();
    b.initialize(0.0, None).unwrap();
    for i in 0..5 {
        a.do_step(i as f64 * 0.2, 0.2, true).unwrap();
        b.do_step(i as f64 * 0.2, 0.2, true).unwrap();
    }
    let ya = a.get_real_by_name("y").unwrap();
    let yb = b.get_real_by_name("y").unwrap();
    assert!((ya - analytic(2.0, 1.0, 0.5, 1.0)).abs() < 1e-12, "{ya}");
    assert!((yb - analytic(2.0, -4.0, 0.5, 1.0)).abs() < 1e-12, "{yb}");
}
