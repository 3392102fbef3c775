//! The importer against our own FMU, WheelPendulum.fmu (built by
//! `cargo run --release -p fmu`; see support::wheel_pendulum_fmu).
//!
//! The expectations come from the FMI 2.0 standard and the interface
//! (docs/src/variables.md), not from recorded output: a restored state must
//! continue exactly like a run that was never interrupted (bit for bit,
//! the FMU is deterministic), through slips, impacts and flights in the full
//! contact model; instances must not share state; the paper's model ends
//! with a Discard at the first landing, the full one goes on; and bad
//! requests are errors.

mod support;

use std::sync::{Arc, Barrier};

use fmi_import::{Error, Fmu, Instance, Status, StepStatus};

/// Communication step: 1 ms, as a controller would use.
const H: f64 = 1e-3;
/// Where the interrupted runs save their state: t = 1 s, while rolling.
const SAVE_AT: u32 = 1000;
/// How far they wander off before restoring: t = 1.7 s.
const WANDER_TO: u32 = 1700;

type Outputs = Vec<(String, u64)>;

fn open() -> Fmu {
    Fmu::open(support::wheel_pendulum_fmu()).unwrap()
}

/// The contact models: 0 (the paper's, ends at the first landing) and
/// 1 (slip, impacts, repeated jumps; the default).
const PAPER: i32 = 0;
const FULL: i32 = 1;
/// Steps of an uninterrupted run: the paper's model lands by 10 s, the
/// full one runs 8 s (several flights, slips and impacts).
fn end_of(contact: i32) -> u32 {
    if contact == PAPER {
        10_000
    } else {
        8_000
    }
}

/// An initialised instance running the built-in vertical jump.
fn jump(fmu: &Fmu, name: &str, contact: i32) -> Instance {
    let inst = fmu.instantiate(name, false, false).unwrap();
    inst.set_integer_by_name("reference", 1).unwrap();
    inst.set_integer_by_name("contact_model", contact).unwrap();
    inst.initialize(0.0, None).unwrap();
    inst
}

/// Steps k = from..to (time k H, never accumulated) and stops early at a
/// Discard. Returns the outputs after each step and the step status.
fn run(inst: &Instance, from: u32, to: u32) -> Vec<(StepStatus, Outputs)> {
    let mut out = Vec::new();
    for k in from..to {
        let status = inst.do_step(k as f64 * H, H, false).unwrap();
        out.push((status, support::all_outputs(inst)));
        if status == StepStatus::Discard {
            break;
        }
    }
    out
}

fn steps_to(inst: &Instance, from: u32, to: u32) {
    for k in from..to {
        assert_eq!(
            inst.do_step(k as f64 * H, H, true).unwrap(),
            StepStatus::Ok,
            "step {k}"
        );
    }
}

/// An uninterrupted run from 0 to the end (the landing in the paper's
/// model, 8 s in the full one): the outputs at SAVE_AT and everything after.
fn uninterrupted(fmu: &Fmu, contact: i32) -> (Outputs, Vec<(StepStatus, Outputs)>) {
    let inst = jump(fmu, "uninterrupted", contact);
    steps_to(&inst, 0, SAVE_AT);
    let at_save = support::all_outputs(&inst);
    let rest = run(&inst, SAVE_AT, end_of(contact));
    if contact == PAPER {
        assert_eq!(
            rest.last().unwrap().0,
            StepStatus::Discard,
            "the vertical jump should end with a Discard at landing within 10 s"
        );
    } else {
        assert!(rest.iter().all(|r| r.0 == StepStatus::Ok));
        let landings = inst.get_integer_by_name("landings").unwrap();
        assert!(
            landings >= 2,
            "the restored run must cross impacts: {landings} landings"
        );
    }
    (at_save, rest)
}

fn assert_same_run(what: &str, got: &[(StepStatus, Outputs)], want: &[(StepStatus, Outputs)]) {
    assert_eq!(
        got.len(),
        want.len(),
        "{what}: number of steps to the landing"
    );
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert_eq!(g, w, "{what}: step {} after the restore differs", i);
    }
}

#[test]
fn get_set_state_continues_bit_for_bit() {
    for contact in [PAPER, FULL] {
        get_set_state_case(contact);
    }
}

fn get_set_state_case(contact: i32) {
    let fmu = open();
    let (at_save, reference) = uninterrupted(&fmu, contact);

    let inst = jump(&fmu, "interrupted", contact);
    steps_to(&inst, 0, SAVE_AT);
    let saved = inst.get_fmu_state().unwrap();
    steps_to(&inst, SAVE_AT, WANDER_TO);
    assert_ne!(support::all_outputs(&inst), at_save, "the run moved on");

    inst.set_fmu_state(&saved).unwrap();
    assert_eq!(
        support::all_outputs(&inst),
        at_save,
        "outputs right after the restore"
    );
    let continued = run(&inst, SAVE_AT, end_of(contact));
    assert_same_run("get/set FMU state", &continued, &reference);
    // The same state can be restored again (it is not consumed).
    inst.set_fmu_state(&saved).unwrap();
    assert_eq!(support::all_outputs(&inst), at_save);
    inst.free_fmu_state(saved).unwrap();
}

#[test]
fn serialized_state_continues_bit_for_bit_here_and_in_a_second_instance() {
    for contact in [PAPER, FULL] {
        serialized_state_case(contact);
    }
}

fn serialized_state_case(contact: i32) {
    let fmu = open();
    let (at_save, reference) = uninterrupted(&fmu, contact);

    let inst = jump(&fmu, "serializing", contact);
    steps_to(&inst, 0, SAVE_AT);
    let bytes = inst.serialize_state().unwrap();
    assert!(!bytes.is_empty());
    steps_to(&inst, SAVE_AT, WANDER_TO);
    inst.deserialize_state(&bytes).unwrap();
    assert_eq!(support::all_outputs(&inst), at_save);
    assert_same_run(
        "serialize/deserialize",
        &run(&inst, SAVE_AT, end_of(contact)),
        &reference,
    );

    // A fresh instance left at its defaults (reference = 0, i.e. not the
    // jump): the FMU state is the whole state, parameters included, so
    // after deserialising it continues the jump.
    let second = fmu.instantiate("second", false, false).unwrap();
    second.initialize(0.0, None).unwrap();
    second.deserialize_state(&bytes).unwrap();
    assert_eq!(second.get_integer_by_name("reference").unwrap(), 1);
    assert_eq!(
        second.get_integer_by_name("contact_model").unwrap(),
        contact
    );
    assert_eq!(support::all_outputs(&second), at_save);
    assert_same_run(
        "state restored in a second instance",
        &run(&second, SAVE_AT, end_of(contact)),
        &reference,
    );

    // Serialising is deterministic: the same state gives the same bytes.
    let third = jump(&fmu, "third", contact);
    steps_to(&third, 0, SAVE_AT);
    assert_eq!(third.serialize_state().unwrap(), bytes);
}

/// Each configuration: (reference, rtol).
const CONFIGS: [(i32, f64); 4] = [(1, 1e-9), (2, 1e-9), (1, 1e-7), (2, 1e-6)];

/// Three simulated seconds of one configuration; outputs every 50 steps.
fn simulate(inst: &Instance, (reference, rtol): (i32, f64)) -> Vec<Outputs> {
    inst.set_integer_by_name("reference", reference).unwrap();
    inst.set_real_by_name("rtol", rtol).unwrap();
    inst.initialize(0.0, None).unwrap();
    let mut samples = Vec::new();
    for k in 0..3000u32 {
        let status = inst.do_step(k as f64 * H, H, true).unwrap();
        if k % 50 == 49 || status == StepStatus::Discard {
            samples.push(support::all_outputs(inst));
        }
        if status == StepStatus::Discard {
            break;
        }
    }
    samples
}

#[test]
fn parallel_instances_match_a_serial_run() {
    let fmu = open();
    let serial: Vec<Vec<Outputs>> = CONFIGS
        .iter()
        .enumerate()
        .map(|(i, &c)| {
            simulate(
                &fmu.instantiate(&format!("serial{i}"), false, false)
                    .unwrap(),
                c,
            )
        })
        .collect();
    assert_ne!(
        serial[0], serial[1],
        "the configurations differ, so cross-talk would show"
    );

    let barrier = Arc::new(Barrier::new(CONFIGS.len()));
    let threads: Vec<_> = CONFIGS
        .iter()
        .enumerate()
        .map(|(i, &c)| {
            let fmu = fmu.clone();
            let barrier = barrier.clone();
            std::thread::spawn(move || {
                let inst = fmu
                    .instantiate(&format!("parallel{i}"), false, false)
                    .unwrap();
                barrier.wait();
                simulate(&inst, c)
            })
        })
        .collect();
    for (i, t) in threads.into_iter().enumerate() {
        assert_eq!(
            t.join().unwrap(),
            serial[i],
            "configuration {:?}",
            CONFIGS[i]
        );
    }
}

/// The vertical jump ends at the first landing: Discard, Terminated, and
/// LastSuccessfulTime at the landing time the FMU reports, after a lift-off.
#[test]
fn vertical_jump_ends_with_discard_at_landing() {
    let fmu = open();
    let inst = jump(&fmu, "jump", PAPER);
    assert_eq!(inst.get_real_by_name("liftoff_time").unwrap(), -1.0);
    assert_eq!(inst.get_real_by_name("landing_time").unwrap(), -1.0);
    assert_eq!(
        inst.get_integer_by_name("phase").unwrap(),
        0,
        "starts rolling"
    );

    let mut k = 0u32;
    let mut saw_flight = false;
    let status = loop {
        let status = inst.do_step(k as f64 * H, H, true).unwrap();
        k += 1;
        if status != StepStatus::Ok || k > 10_000 {
            break status;
        }
        saw_flight |= inst.get_integer_by_name("phase").unwrap() == 2;
    };
    assert_eq!(status, StepStatus::Discard, "the run ends with fmi2Discard");
    assert!(saw_flight, "phase 2 (flight) was reported");
    assert!(
        inst.terminated().unwrap(),
        "fmi2Terminated is true after landing"
    );

    let landing = inst.get_real_by_name("landing_time").unwrap();
    let liftoff = inst.get_real_by_name("liftoff_time").unwrap();
    let last = inst.last_successful_time().unwrap();
    assert!(
        0.0 < liftoff && liftoff < landing,
        "liftoff {liftoff}, landing {landing}"
    );
    assert_eq!(last, landing, "LastSuccessfulTime is the landing time");
    // The landing falls inside the discarded step.
    assert!(((k - 1) as f64 * H) < landing && landing <= k as f64 * H);
    // Interface: the built-in vertical jump lands at t ≈ 5.39 s.
    assert!((landing - 5.39).abs() < 0.05, "landing at {landing}");
    assert_eq!(inst.get_integer_by_name("jumps").unwrap(), 1);
    inst.terminate().unwrap();
}

#[test]
fn unknown_names_and_wrong_types_are_errors() {
    let fmu = open();
    let inst = jump(&fmu, "names", FULL);
    assert!(matches!(
        inst.get_real_by_name("no_such_variable"),
        Err(Error::UnknownVariable(n)) if n == "no_such_variable"
    ));
    assert!(matches!(
        inst.get_real_by_name("phase"),
        Err(Error::WrongType { .. })
    ));
    assert!(matches!(
        inst.set_integer_by_name("x", 3),
        Err(Error::WrongType { .. })
    ));
    assert!(matches!(
        inst.get_boolean_by_name("reference"),
        Err(Error::WrongType { .. })
    ));
    assert!(matches!(
        inst.get_real(&[123_456]),
        Err(Error::UnknownValueReference { .. })
    ));
    // None of that disturbed the instance.
    steps_to(&inst, 0, 10);

    // Setting an output is forbidden by FMI: the FMU refuses it itself.
    let err = inst.set_real_by_name("x", 1.0).unwrap_err();
    assert!(
        matches!(
            err,
            Error::Fmi {
                function: "fmi2SetReal",
                status: Status::Error | Status::Discard
            }
        ),
        "{err}"
    );
}

#[test]
fn corrupted_serialized_state_is_refused() {
    let fmu = open();
    let source = jump(&fmu, "source", FULL);
    steps_to(&source, 0, SAVE_AT);
    let good = source.serialize_state().unwrap();

    let mut flipped_payload = good.clone();
    let last = flipped_payload.len() - 1;
    flipped_payload[last] ^= 0x01;
    let mut flipped_header = good.clone();
    flipped_header[0] ^= 0x20;
    let mut flipped_middle = good.clone();
    flipped_middle[good.len() / 2] ^= 0x80;
    let trivial_state = {
        let t = Fmu::open(support::trivial_fmu()).unwrap();
        let i = t.instantiate("t", false, false).unwrap();
        i.initialize(0.0, None).unwrap();
        i.serialize_state().unwrap()
    };
    let cases: [(&str, &[u8]); 7] = [
        ("empty", &[]),
        ("truncated by one byte", &good[..good.len() - 1]),
        ("header only", &good[..good.len().min(36)]),
        ("last payload bit flipped", &flipped_payload),
        ("magic changed", &flipped_header),
        ("middle byte flipped", &flipped_middle),
        ("another FMU's state", &trivial_state),
    ];
    for (what, bytes) in cases {
        let inst = jump(&fmu, "target", FULL);
        steps_to(&inst, 0, 10);
        let before = support::all_outputs(&inst);
        match inst.deserialize_state(bytes) {
            Err(Error::Fmi {
                function: "fmi2DeSerializeFMUstate",
                status,
            }) => assert!(
                matches!(status, Status::Error | Status::Discard),
                "{what}: {status}"
            ),
            other => panic!("{what}: expected fmi2DeSerializeFMUstate to fail, got {other:?}"),
        }
        assert_eq!(
            support::all_outputs(&inst),
            before,
            "{what}: state untouched"
        );
        // After fmi2Error a reset brings the instance back.
        inst.reset().unwrap();
        inst.set_integer_by_name("reference", 1).unwrap();
        inst.initialize(0.0, None).unwrap();
        steps_to(&inst, 0, 10);
        assert_eq!(
            support::all_outputs(&inst),
            before,
            "{what}: usable after reset"
        );
    }
    // The good buffer is still accepted.
    let inst = jump(&fmu, "target", FULL);
    inst.deserialize_state(&good).unwrap();
}
