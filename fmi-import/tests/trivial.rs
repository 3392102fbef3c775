//! The importer against tests/trivial, an FMU of our own whose behaviour is
//! known exactly: x is the time, advanced by adding h in each DoStep; u is
//! an input that is only stored. Also checks that malformed FMUs and bad
//! calls come back as errors.

mod support;

use std::sync::{Arc, Mutex};

use fmi_import::{Error, Fmu, LogRecord, Status, StepStatus};

fn open() -> Fmu {
    Fmu::open(support::trivial_fmu()).unwrap()
}

#[test]
fn description_is_parsed() {
    let fmu = open();
    let md = fmu.description();
    assert_eq!(md.model_name, "Trivial");
    assert_eq!(md.co_simulation.model_identifier, "Trivial");
    assert!(md.co_simulation.can_get_and_set_fmu_state);
    assert!(md.co_simulation.can_serialize_fmu_state);
    assert_eq!(md.default_experiment.unwrap().step_size, Some(0.001));
    let x = md.variable("x").unwrap();
    assert_eq!((x.value_reference, x.unit.as_deref()), (0, Some("s")));
    assert!(fmu.library_path().ends_with("binaries/linux64/Trivial.so"));
}

/// x follows the time exactly as the FMU computes it (t += h), messages
/// logged during instantiation arrive at the callback with their printf
/// arguments formatted, and an input set by name reads back.
#[test]
fn steps_and_logs() {
    let fmu = open();
    let log: Arc<Mutex<Vec<LogRecord>>> = Arc::default();
    let sink = log.clone();
    let inst = fmu
        .instantiate_with_logger("triv", false, true, move |r| sink.lock().unwrap().push(r))
        .unwrap();
    assert_eq!(
        log.lock().unwrap().as_slice(),
        [LogRecord {
            instance: "triv".into(),
            status: Status::Ok,
            category: "logAll".into(),
            message: "instantiated triv: 2 variables, start time 0.0, ok".into(),
        }]
    );
    assert!(
        inst.take_log().is_empty(),
        "a callback sink buffers nothing"
    );

    inst.initialize(0.25, Some(2.0)).unwrap();
    assert_eq!(inst.get_real_by_name("x").unwrap(), 0.25, "start time");
    inst.set_real_by_name("u", -7.5).unwrap();
    assert_eq!(inst.get_real_by_name("u").unwrap(), -7.5);

    let h = 1e-3;
    let mut t = 0.25;
    for _ in 0..1000 {
        assert_eq!(inst.do_step(t, h, true).unwrap(), StepStatus::Ok);
        t += h;
        assert_eq!(inst.get_real(&[0]).unwrap()[0], t);
    }
    assert!((t - 1.25).abs() < 1e-12);
    assert_eq!(inst.last_successful_time().unwrap(), t);
    assert!(!inst.terminated().unwrap());

    inst.terminate().unwrap();
    let log = log.lock().unwrap();
    assert_eq!(
        log.last().unwrap().message,
        format!("terminated at t={}", fmt_g(t))
    );
}

/// C's "%g" for the values used here (6 significant digits).
fn fmt_g(x: f64) -> String {
    let s = format!("{x:.5}");
    s.trim_end_matches('0').trim_end_matches('.').to_owned()
}

#[test]
fn state_save_restore_and_serialize() {
    let fmu = open();
    let a = fmu.instantiate("a", false, false).unwrap();
    a.initialize(0.0, None).unwrap();
    a.set_real_by_name("u", 3.0).unwrap();
    for k in 0..10 {
        a.do_step(k as f64 * 0.1, 0.1, false).unwrap();
    }
    let x_saved = a.get_real_by_name("x").unwrap();
    let saved = a.get_fmu_state().unwrap();
    a.set_real_by_name("u", 4.0).unwrap();
    a.do_step(x_saved, 0.5, false).unwrap();
    assert_ne!(a.get_real_by_name("x").unwrap(), x_saved);

    a.set_fmu_state(&saved).unwrap();
    assert_eq!(a.get_real_by_name("x").unwrap(), x_saved);
    assert_eq!(a.get_real_by_name("u").unwrap(), 3.0);

    let bytes = a.serialize_fmu_state(&saved).unwrap();
    assert_eq!(bytes.len(), 4 + 16, "tag plus time and u");
    a.free_fmu_state(saved).unwrap();

    // A second instance takes the serialised state over.
    let b = fmu.instantiate("b", false, false).unwrap();
    b.initialize(0.0, None).unwrap();
    b.deserialize_state(&bytes).unwrap();
    assert_eq!(b.get_real_by_name("x").unwrap(), x_saved);
    assert_eq!(b.get_real_by_name("u").unwrap(), 3.0);

    // A state belongs to the instance that made it.
    let foreign = a.get_fmu_state().unwrap();
    assert!(matches!(
        b.set_fmu_state(&foreign),
        Err(Error::ForeignState)
    ));

    // Updating a saved state in place.
    let mut s = b.get_fmu_state().unwrap();
    b.do_step(x_saved, 1.0, false).unwrap();
    b.update_fmu_state(&mut s).unwrap();
    b.do_step(x_saved + 1.0, 1.0, false).unwrap();
    b.set_fmu_state(&s).unwrap();
    assert_eq!(b.get_real_by_name("x").unwrap(), x_saved + 1.0);
}

#[test]
fn corrupted_serialized_state_is_refused() {
    let fmu = open();
    let inst = fmu.instantiate("c", false, false).unwrap();
    inst.initialize(0.0, None).unwrap();
    let good = inst.serialize_state().unwrap();

    let truncated = &good[..good.len() - 1];
    let err = inst.deserialize_state(truncated).unwrap_err();
    assert!(
        matches!(
            err,
            Error::Fmi {
                function: "fmi2DeSerializeFMUstate",
                status: Status::Error
            }
        ),
        "{err}"
    );
    let log = inst.take_log();
    assert!(
        log.iter()
            .any(|r| r.message == "serialized state has 19 bytes, expected 20"),
        "{log:?}"
    );
    // After fmi2Error the instance only allows reset.
    assert!(matches!(
        inst.do_step(0.0, 0.1, true),
        Err(Error::IllegalCall { .. })
    ));
    inst.reset().unwrap();
    inst.initialize(0.0, None).unwrap();

    let mut wrong_tag = good.clone();
    wrong_tag[0] ^= 0xff;
    assert!(inst.deserialize_state(&wrong_tag).is_err());
    assert!(inst.deserialize_state(&[]).is_err());
}

#[test]
fn bad_calls_are_errors() {
    let fmu = open();
    let inst = fmu.instantiate("bad", false, false).unwrap();
    assert!(matches!(
        inst.do_step(0.0, 0.1, true),
        Err(Error::IllegalCall { .. })
    ));
    assert!(matches!(inst.terminate(), Err(Error::IllegalCall { .. })));
    inst.initialize(0.0, None).unwrap();
    assert!(matches!(
        inst.get_real_by_name("y"),
        Err(Error::UnknownVariable(_))
    ));
    assert!(matches!(
        inst.get_integer_by_name("x"),
        Err(Error::WrongType { .. })
    ));
    assert!(matches!(
        inst.get_real(&[0, 7]),
        Err(Error::UnknownValueReference { vr: 7, .. })
    ));
    assert!(matches!(
        inst.get_boolean(&[0]),
        Err(Error::UnknownValueReference { .. })
    ));
    assert!(matches!(
        inst.get_real_into(&[0], &mut [0.0; 2]),
        Err(Error::LengthMismatch { .. })
    ));
    assert!(matches!(
        inst.get_directional_derivative(&[0], &[1], &[1.0]),
        Err(Error::Unsupported(_))
    ));
    assert!(matches!(
        inst.get_real_output_derivatives(&[0], &[1]),
        Err(Error::Unsupported(_))
    ));
    // Empty requests are fine.
    assert!(inst.get_real(&[]).unwrap().is_empty());

    // A negative step: the FMU itself answers fmi2Error and says why.
    let err = inst.do_step(0.0, -1.0, true).unwrap_err();
    assert!(matches!(
        err,
        Error::Fmi {
            function: "fmi2DoStep",
            status: Status::Error
        }
    ));
    assert!(inst
        .take_log()
        .iter()
        .any(|r| r.message == "negative step size -1" && r.status == Status::Error));
    // Getters stay allowed for diagnosis, steps do not; reset recovers.
    assert_eq!(inst.get_real_by_name("x").unwrap(), 0.0);
    assert!(matches!(
        inst.do_step(0.0, 0.1, true),
        Err(Error::IllegalCall { .. })
    ));
    inst.reset().unwrap();
    inst.initialize(0.0, None).unwrap();
    assert_eq!(inst.do_step(0.0, 0.1, true).unwrap(), StepStatus::Ok);

    assert!(matches!(
        fmu.instantiate("nul\0name", false, false),
        Err(Error::NulInString { .. })
    ));
}

#[test]
fn malformed_fmus_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("none.fmu");
    assert!(matches!(Fmu::open(&missing), Err(Error::Io { .. })));

    let not_zip = dir.path().join("junk.fmu");
    std::fs::write(&not_zip, b"this is not a zip archive").unwrap();
    assert!(matches!(Fmu::open(&not_zip), Err(Error::Archive { .. })));

    let md = support::trivial_description();
    let no_binary = support::trivial_variant("NoBinary", &md, None);
    assert!(matches!(Fmu::open(no_binary), Err(Error::Unsupported(_))));

    let bad_xml = support::trivial_variant("BadXml", "<fmiModelDescription", Some("Trivial"));
    assert!(matches!(
        Fmu::open(bad_xml),
        Err(Error::ModelDescription(_))
    ));

    let escape = md.replace(
        r#"modelIdentifier="Trivial""#,
        r#"modelIdentifier="../Trivial""#,
    );
    let escape = support::trivial_variant("Escape", &escape, Some("Trivial"));
    assert!(matches!(Fmu::open(escape), Err(Error::ModelDescription(_))));

    // A GUID that does not match the binary: fmi2Instantiate returns NULL,
    // and the error carries what the FMU logged about it.
    let wrong_guid = md.replace("{7c1f0a52-trivial-fmu-wheelbot-0001}", "{other}");
    let fmu = Fmu::open(support::trivial_variant(
        "WrongGuid",
        &wrong_guid,
        Some("Trivial"),
    ))
    .unwrap();
    match fmu.instantiate("g", false, false) {
        Err(Error::Instantiate { instance, log }) => {
            assert_eq!(instance, "g");
            assert_eq!(log.len(), 1, "{log:?}");
            assert!(log[0].contains("wrong GUID {other}"), "{log:?}");
        }
        other => panic!("expected an instantiation error, got {other:?}"),
    }
}

/// Instances move to other threads, the Fmu is shared, and an instance
/// keeps its FMU loaded after the last `Fmu` handle is gone.
#[test]
fn threads_and_lifetimes() {
    let fmu = open();
    let handles: Vec<_> = (0..4)
        .map(|i| {
            let inst = fmu.instantiate(&format!("t{i}"), false, false).unwrap();
            std::thread::spawn(move || {
                inst.initialize(0.0, None).unwrap();
                let h = 0.001 * (i + 1) as f64;
                let mut t = 0.0;
                for _ in 0..1000 {
                    inst.do_step(t, h, true).unwrap();
                    t += h;
                }
                assert_eq!(inst.get_real_by_name("x").unwrap(), t);
                t
            })
        })
        .collect();
    let dir = fmu.unpacked_dir().to_owned();
    let inst = fmu.instantiate("survivor", false, false).unwrap();
    drop(fmu);
    for h in handles {
        h.join().unwrap();
    }
    assert!(dir.is_dir(), "still unpacked while an instance lives");
    inst.initialize(0.0, None).unwrap();
    inst.do_step(0.0, 0.5, true).unwrap();
    assert_eq!(inst.get_real_by_name("x").unwrap(), 0.5);
    drop(inst);
    assert!(
        !dir.exists(),
        "unpacked directory removed with the last user"
    );
}
