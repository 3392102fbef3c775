//! Requests the bridge can tell are wrong never reach the FMU (FMI 2.0
//! makes an fmi2Error the end of the run): values outside their min/max,
//! a step from another communication point or past the stop time, a step
//! or set after a discarded step. Each is refused with a clear message,
//! the instance is not in its error state afterwards, and the run goes on
//! as if the request had never been sent. Found by the red team of
//! issue 12 (findings 1, 3, 5, 7, 13).

mod support;

use serde_json::{json, Value};
use support::*;
use zenoh::Session;

fn status(s: &Session, p: &str) -> Value {
    ok(s, &format!("{p}/@/status"), b"")
}

fn step(s: &Session, p: &str, h: f64) -> Value {
    ok(
        s,
        &format!("{p}/step"),
        json!({ "h": h }).to_string().as_bytes(),
    )
}

fn not_failed(s: &Session, p: &str) {
    let st = status(s, p);
    assert!(
        st.get("failed").is_none(),
        "the instance is in its error state: {st}"
    );
}

#[test]
fn values_outside_min_and_max_are_refused_by_the_bridge_and_the_run_goes_on() {
    let p = "wheelbot/t-range";
    let (bridge, port) = start(p, &[], None);
    let s = client_session(port);
    let set = format!("{p}/set");
    let e = refusal(&s, &set, br#"{"m_p": -1}"#);
    assert!(
        e.error.contains("`m_p`") && e.error.contains("outside its range"),
        "{e:?}"
    );
    assert_eq!(e.kind, "refused");
    not_failed(&s, p);
    let e = refusal(&s, &set, br#"{"reference": 99}"#);
    assert!(
        e.error.contains("`reference`") && e.error.contains("outside its range"),
        "{e:?}"
    );
    not_failed(&s, p);
    // The instance takes good values and steps.
    ok(&s, &set, br#"{"m_p": 0.2, "reference": 1}"#);
    assert_eq!(step(&s, p, 1e-3)["time"], json!(1e-3));
    let v = ok(&s, &format!("{p}/get"), br#"["m_p", "reference"]"#);
    assert_eq!(v, json!({"m_p": 0.2, "reference": 1}));
    bridge.stop().unwrap();
}

#[test]
fn a_set_is_all_or_nothing_when_a_later_value_is_out_of_range() {
    let p = "wheelbot/t-atomic";
    let (bridge, port) = start(p, &[], None);
    let s = client_session(port);
    let get = format!("{p}/get");
    let before = ok(&s, &get, br#"["m_p", "reference"]"#);
    // Either order: JSON objects are applied in name order, m_p first.
    for body in [
        br#"{"m_p": 0.2, "reference": 99}"#.as_slice(),
        br#"{"reference": 99, "m_p": 0.2}"#.as_slice(),
    ] {
        refusal(&s, &format!("{p}/set"), body);
        assert_eq!(ok(&s, &get, br#"["m_p", "reference"]"#), before);
        not_failed(&s, p);
    }
    step(&s, p, 1e-3);
    assert_eq!(ok(&s, &get, br#"["m_p"]"#)["m_p"], before["m_p"]);
    bridge.stop().unwrap();
}

#[test]
fn a_value_the_fmu_refuses_before_initialisation_is_undone() {
    // An FMU whose description declares no range for m_p but which refuses
    // m_p < 1e-9 itself: the bridge cannot know, the FMU answers fmi2Error.
    // Before initialisation nothing is lost by a reset, so the request is
    // undone and the instance goes on.
    let dir = tempfile_dir("wb-undone");
    let fmu = patched_fmu(
        &dir,
        "NoRange.fmu",
        &[(
            r#"<Real unit="kg" min="1e-9" max="10000.0" start="0.125"/>"#,
            r#"<Real unit="kg" start="0.125"/>"#,
        )],
    );
    let p = "wheelbot/t-undone";
    let (bridge, port) = start_fmu(p, &fmu, &[("reference", json!(1))], Default::default());
    let s = client_session(port);
    let set = format!("{p}/set");
    ok(&s, &set, br#"{"l_p": 0.06}"#);
    let e = refusal(&s, &set, br#"{"m_p": -1, "psi_dot_ref": 2.0}"#);
    assert!(
        e.error.contains("FMU refused") && e.error.contains("nothing was set"),
        "{e:?}"
    );
    assert_eq!(e.kind, "refused");
    not_failed(&s, p);
    // The values of earlier requests (and the bridge's own) are back, the
    // refused request left nothing.
    let v = ok(
        &s,
        &format!("{p}/get"),
        br#"["l_p", "m_p", "reference", "psi_dot_ref"]"#,
    );
    assert_eq!(
        v,
        json!({"l_p": 0.06, "m_p": 0.125, "reference": 1, "psi_dot_ref": 0.0})
    );
    assert_eq!(step(&s, p, 1e-3)["time"], json!(1e-3));
    bridge.stop().unwrap();
    std::fs::remove_dir_all(&dir).ok();
}

fn tempfile_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn a_step_from_another_communication_point_is_refused_and_the_next_one_runs() {
    let p = "wheelbot/t-commpoint";
    let (bridge, port) = start(p, &[("reference", json!(1))], None);
    let s = client_session(port);
    let key = format!("{p}/step");
    step(&s, p, 1e-3);
    let e = refusal(&s, &key, br#"{"h": 0.001, "current_time": 5}"#);
    assert!(
        e.error.contains("current_time 5") && e.error.contains("0.001"),
        "{e:?}"
    );
    assert_eq!(e.kind, "refused");
    not_failed(&s, p);
    // The right one, given explicitly, and within rounding of it.
    let r = ok(&s, &key, br#"{"h": 0.001, "current_time": 0.001}"#);
    assert_eq!(r["time"], json!(0.002));
    let t = 0.002 + 1e-15;
    let r = ok(
        &s,
        &key,
        json!({"h": 0.001, "current_time": t})
            .to_string()
            .as_bytes(),
    );
    assert_eq!(r["status"], json!("ok"));
    // The binary form is checked the same way.
    let bin = wheelbot_bridge::protocol::encode_bin_step(Some(7.0), 1e-3);
    let e = refusal(&s, &format!("{key}?format=bin"), &bin);
    assert!(e.error.contains("current_time 7"), "{e:?}");
    not_failed(&s, p);
    assert_eq!(status(&s, p)["steps"], json!(3));
    bridge.stop().unwrap();
}

#[test]
fn a_step_past_the_stop_time_is_refused() {
    let p = "wheelbot/t-stop";
    let (bridge, port) = start(p, &[("reference", json!(1))], None);
    let s = client_session(port);
    ok(&s, &format!("{p}/init"), br#"{"stop_time": 0.01}"#);
    let e = refusal(&s, &format!("{p}/step"), br#"{"h": 0.02}"#);
    assert!(e.error.contains("stop time 0.01"), "{e:?}");
    not_failed(&s, p);
    assert_eq!(step(&s, p, 0.01)["status"], json!("ok"));
    bridge.stop().unwrap();
}

#[test]
fn after_a_discard_the_bridge_refuses_steps_itself_and_a_restore_goes_on() {
    let p = "wheelbot/t-discard";
    let (bridge, port) = start(
        p,
        &[("reference", json!(1)), ("max_steps", json!(100))],
        None,
    );
    let s = client_session(port);
    step(&s, p, 1e-3);
    let saved = ok(&s, &format!("{p}/state/save"), b"");
    let expected = step(&s, p, 1e-3);
    ok(
        &s,
        &format!("{p}/state/restore"),
        json!({"id": saved["id"]}).to_string().as_bytes(),
    );
    // A step too long for 100 integrator steps: fmi2Discard, not the end.
    let r = step(&s, p, 1000.0);
    assert_eq!(r["status"], json!("discard"));
    assert_eq!(r["terminated"], json!(false));
    for (key, body) in [
        ("step", br#"{"h": 0.001}"#.as_slice()),
        ("set", br#"{"psi_dot_ref": 1.0}"#.as_slice()),
    ] {
        let e = refusal(&s, &format!("{p}/{key}"), body);
        assert!(
            e.error.contains("fmi2Discard") && e.error.contains("state/restore"),
            "{key}: {e:?}"
        );
        assert_eq!(e.kind, "refused");
        not_failed(&s, p);
    }
    // Reading and saving the discarded state stay possible, as FMI allows.
    ok(&s, &format!("{p}/get"), br#"["x"]"#);
    ok(
        &s,
        &format!("{p}/state/restore"),
        json!({"id": saved["id"]}).to_string().as_bytes(),
    );
    assert_eq!(step(&s, p, 1e-3), expected);
    bridge.stop().unwrap();
}

#[test]
fn a_state_saved_after_terminate_restores_as_terminated_and_earlier_ones_run_on() {
    // FMI 2.0 allows fmi2GetFMUstate and fmi2SetFMUstate after
    // fmi2Terminate: a state saved then is a terminated run, one saved
    // before is a running one.
    let p = "wheelbot/t-term";
    let (bridge, port) = start(p, &[("reference", json!(1))], None);
    let s = client_session(port);
    step(&s, p, 1e-3);
    let running = ok(&s, &format!("{p}/state/save"), b"");
    let expected = step(&s, p, 1e-3);
    ok(&s, &format!("{p}/terminate"), b"");
    let ended = ok(&s, &format!("{p}/state/save"), b"");
    let e = refusal(&s, &format!("{p}/step"), br#"{"h": 0.001}"#);
    assert!(e.error.contains("terminate"), "{e:?}");
    let restore = |id: &Value| {
        ok(
            &s,
            &format!("{p}/state/restore"),
            json!({ "id": id }).to_string().as_bytes(),
        )
    };
    restore(&running["id"]);
    assert_eq!(step(&s, p, 1e-3), expected);
    restore(&ended["id"]);
    let e = refusal(&s, &format!("{p}/step"), br#"{"h": 0.001}"#);
    assert!(e.error.contains("terminate"), "{e:?}");
    not_failed(&s, p);
    restore(&running["id"]);
    assert_eq!(step(&s, p, 1e-3), expected);
    bridge.stop().unwrap();
}
