//! The bridge on loopback with the Rust client: the same trajectory as the
//! FMU stepped directly, bit for bit; state rollback; describe; liveliness.

mod support;

use fmi_import::{Fmu, ValueType};
use serde_json::json;
use support::*;
use wheelbot_bridge::protocol::{StepRequest, StepStatus};
use zenoh::Wait;

/// The FMU stepped directly through the importer: (time, every output as
/// f64) after each step, until the terminating discard.
fn direct_run(
    h: f64,
    max_steps: usize,
    contact_model: i32,
    input_at: impl Fn(f64) -> Option<f64>,
) -> Vec<(f64, Vec<f64>)> {
    let fmu = Fmu::open(fmu_path()).unwrap();
    let inst = fmu.instantiate("direct", false, false).unwrap();
    let md = fmu.description().clone();
    let outs: Vec<_> = md.output_variables().cloned().collect();
    inst.set_integer_by_name("reference", if input_at(0.0).is_some() { 0 } else { 1 })
        .unwrap();
    inst.set_integer_by_name("contact_model", contact_model)
        .unwrap();
    inst.initialize(0.0, None).unwrap();
    let mut t = 0.0;
    let mut rows = Vec::new();
    loop {
        if let Some(u) = input_at(t) {
            inst.set_real_by_name("psi_dot_ref", u).unwrap();
        }
        let st = inst.do_step(t, h, false).unwrap();
        if st == fmi_import::StepStatus::Discard {
            t = inst.last_successful_time().unwrap();
        } else {
            t += h;
        }
        let vals = outs
            .iter()
            .map(|v| match v.value_type {
                ValueType::Real => inst.get_real_by_name(&v.name).unwrap(),
                _ => f64::from(inst.get_integer_by_name(&v.name).unwrap()),
            })
            .collect();
        rows.push((t, vals));
        if st == fmi_import::StepStatus::Discard || rows.len() == max_steps {
            return rows;
        }
    }
}

fn as_f64(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap()
}

/// In the paper's contact model (the run ends at the landing) and in the
/// full one (8 s through slips, impacts and flights).
#[test]
fn vertical_jump_through_zenoh_equals_the_direct_run_bit_for_bit() {
    for (contact, steps) in [(0, 100_000), (1, 8_000)] {
        let prefix = format!("wheelbot/test-bits-{contact}");
        let (bridge, port) = start(
            &prefix,
            &[("reference", json!(1)), ("contact_model", json!(contact))],
            None,
        );
        let (_s, mut fmu) = remote(port, &prefix);
        let names = fmu.description().outputs.clone();
        let h = 1e-3;
        let direct = direct_run(h, steps, contact, |_| None);
        let mut n = 0;
        loop {
            let r = fmu.do_step(fmu.time(), h).unwrap();
            let (t, vals) = &direct[n];
            assert_eq!(r.time.to_bits(), t.to_bits(), "time at step {n}");
            for (name, v) in names.iter().zip(vals) {
                assert_eq!(
                    as_f64(&r.outputs[name]).to_bits(),
                    v.to_bits(),
                    "{name} at step {n}"
                );
            }
            n += 1;
            if r.terminated {
                assert_eq!(r.status, StepStatus::Discard);
                break;
            }
            if n == direct.len() {
                break;
            }
        }
        assert_eq!(n, direct.len());
        if contact == 0 {
            assert!(n > 5000, "the jump lands after about 5.39 s");
            // A step after the end is an error, and the bridge keeps serving.
            let e = fmu.do_step(fmu.time(), h).unwrap_err().to_string();
            assert!(e.contains("terminated"), "{e}");
            assert!(fmu.status().unwrap().terminated);
        } else {
            assert!(!fmu.status().unwrap().terminated, "the full model goes on");
        }
        bridge.stop().unwrap();
    }
}

#[test]
fn inputs_with_the_step_drive_it_as_direct_inputs_do() {
    let prefix = "wheelbot/test-inputs";
    let (bridge, port) = start(prefix, &[("reference", json!(0))], None);
    let (_s, mut fmu) = remote(port, prefix);
    let profile = |t: f64| Some(if t < 0.5 { -4.0 * t } else { 30.0 });
    let h = 2e-3;
    let direct = direct_run(h, 400, 1, profile);
    let names = fmu.description().outputs.clone();
    let k_x = names.iter().position(|n| n == "x").unwrap();
    // The bridge's time is the running sum of the steps, as the direct
    // master's is, so `profile` sees the same times.
    for (n, (t, vals)) in direct.iter().enumerate() {
        let u = profile(fmu.time()).unwrap();
        let r = fmu
            .step(StepRequest {
                h: Some(h),
                inputs: serde_json::Map::from_iter([("psi_dot_ref".to_string(), json!(u))]),
                ..StepRequest::default()
            })
            .unwrap();
        assert_eq!(r.time.to_bits(), t.to_bits());
        assert_eq!(
            as_f64(&r.outputs["x"]).to_bits(),
            vals[k_x].to_bits(),
            "x at step {n}"
        );
    }
    bridge.stop().unwrap();
}

#[test]
fn binary_steps_equal_json_steps() {
    let (b1, p1) = start("wheelbot/test-bin-a", &[("reference", json!(1))], None);
    let (b2, p2) = start("wheelbot/test-bin-b", &[("reference", json!(1))], None);
    let (_s1, mut json_fmu) = remote(p1, "wheelbot/test-bin-a");
    let (_s2, mut bin_fmu) = remote(p2, "wheelbot/test-bin-b");
    let names = json_fmu.description().outputs.clone();
    for _ in 0..200 {
        let r = json_fmu.do_step(json_fmu.time(), 5e-3).unwrap();
        let (t, st, term, vals) = bin_fmu.do_step_bin(5e-3).unwrap();
        assert_eq!(
            (t.to_bits(), st, term),
            (r.time.to_bits(), r.status, r.terminated)
        );
        for (n, v) in names.iter().zip(&vals) {
            assert_eq!(as_f64(&r.outputs[n]).to_bits(), v.to_bits(), "{n}");
        }
    }
    b1.stop().unwrap();
    b2.stop().unwrap();
}

#[test]
fn state_save_and_restore_roll_back_exactly() {
    let prefix = "wheelbot/test-state";
    let (bridge, port) = start(prefix, &[("reference", json!(1))], None);
    let (_s, mut fmu) = remote(port, prefix);
    for _ in 0..100 {
        fmu.do_step(fmu.time(), 1e-2).unwrap();
    }
    let id = fmu.save_state().unwrap();
    let t0 = fmu.time();
    let first: Vec<_> = (0..50)
        .map(|_| fmu.do_step(fmu.time(), 1e-2).unwrap())
        .collect();
    fmu.restore_state(id).unwrap();
    assert_eq!(fmu.time(), t0);
    let again: Vec<_> = (0..50)
        .map(|_| fmu.do_step(fmu.time(), 1e-2).unwrap())
        .collect();
    assert_eq!(first, again);
    assert!(fmu
        .restore_state(999)
        .unwrap_err()
        .to_string()
        .contains("999"));
    bridge.stop().unwrap();
}

#[test]
fn describe_and_liveliness_let_tools_discover_the_instance() {
    let prefix = "wheelbot/test-describe";
    let (bridge, port) = start(prefix, &[], None);
    let (s, fmu) = remote(port, prefix);
    let d = fmu.description();
    assert_eq!(d.model_name, "WheelPendulum");
    let y = d.variables.iter().find(|v| v.name == "y").unwrap();
    assert_eq!(
        (y.causality.as_str(), y.unit.as_deref()),
        ("output", Some("m"))
    );
    let m_p = d.variables.iter().find(|v| v.name == "m_p").unwrap();
    assert_eq!(m_p.causality, "parameter");
    assert_eq!(m_p.start, Some(json!(0.125)));
    assert!(d.outputs.contains(&"lambda_2".to_string()));
    let tokens = s
        .liveliness()
        .get("wheelbot/**")
        .timeout(TIMEOUT)
        .wait()
        .unwrap();
    let mut found = Vec::new();
    while let Ok(r) = tokens.recv() {
        if let Ok(sample) = r.result() {
            found.push(sample.key_expr().to_string());
        }
    }
    assert!(found.contains(&prefix.to_string()), "{found:?}");
    // Parameters before the first step: set, read back, validated at init.
    fmu.set_real_by_name("m_p", 0.13).unwrap();
    assert_eq!(fmu.get_real_by_name("m_p").unwrap(), 0.13);
    bridge.stop().unwrap();
}
