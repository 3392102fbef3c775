//! Each finding of issue 12, tried as a new user would, with plain Zenoh
//! queries: the request is refused or ignored with a clear message, and
//! the instance goes on stepping as if it had never been sent.

mod support;

use serde_json::{json, Value};
use std::time::Duration;
use support::*;
use wheelbot_bridge::client::{raw_query, Error};
use zenoh::bytes::Encoding;
use zenoh::{Session, Wait};

fn q(s: &Session, key: &str, payload: &[u8]) -> Result<Value, String> {
    match raw_query(s, key, Some(payload.to_vec()), TIMEOUT) {
        Ok(b) => Ok(serde_json::from_slice(&b).unwrap_or(Value::Null)),
        Err(Error::Remote { error, .. }) => Err(error),
        Err(e) => panic!("{key}: no answer: {e}"),
    }
}

fn refused(s: &Session, key: &str, payload: &[u8]) -> String {
    match q(s, key, payload) {
        Err(e) => e,
        Ok(v) => panic!("{key} {}: accepted: {v}", String::from_utf8_lossy(payload)),
    }
}

fn status(s: &Session, p: &str) -> Value {
    q(s, &format!("{p}/@/status"), b"").unwrap()
}

fn step(s: &Session, p: &str, h: f64) -> Value {
    q(
        s,
        &format!("{p}/step"),
        json!({ "h": h }).to_string().as_bytes(),
    )
    .unwrap_or_else(|e| panic!("a step after the refused request failed: {e}"))
}

/// Every reply a query gets (ok or error), until its final.
fn all_replies(s: &Session, selector: &str) -> usize {
    let r = s
        .get(selector)
        .timeout(Duration::from_secs(3))
        .wait()
        .unwrap();
    let mut n = 0;
    while let Ok(_reply) = r.recv() {
        n += 1;
    }
    n
}

#[test]
fn wildcard_queries_change_nothing() {
    let p = "wheelbot/t-wild";
    let (bridge, port) = start(p, &[("reference", json!(1))], None);
    let s = client_session(port);
    for _ in 0..3 {
        step(&s, p, 1e-3);
    }
    let before = status(&s, p);
    let mut answered = 0;
    for sel in [
        "wheelbot/**",
        "wheelbot/t-wild/*",
        "wheelbot/*/step",
        "wheelbot/t-wild/state/*",
        "**",
    ] {
        answered += all_replies(&s, sel);
    }
    // The reading queryables (describe, get) still answer wildcards...
    assert!(answered >= 4, "{answered} replies");
    // ...and nothing stepped, reset or saved a state.
    let after = status(&s, p);
    assert_eq!(after["steps"], before["steps"]);
    assert_eq!(after["time"], json!(3e-3));
    assert_eq!(after["saved_states"], json!(0));
    assert_eq!(step(&s, p, 1e-3)["time"], json!(4e-3));
    bridge.stop().unwrap();
}

#[test]
fn a_fixed_parameter_set_while_running_is_refused_and_stepping_goes_on() {
    let p = "wheelbot/t-fixed";
    let (bridge, port) = start(p, &[("reference", json!(1))], None);
    let s = client_session(port);
    step(&s, p, 1e-3);
    let e = refused(&s, &format!("{p}/set"), br#"{"m_p": 0.2}"#);
    assert!(e.contains("m_p") && e.contains("fixed"), "{e}");
    assert_eq!(step(&s, p, 1e-3)["time"], json!(2e-3));
    assert!(status(&s, p).get("failed").is_none());
    bridge.stop().unwrap();
}

#[test]
fn steps_too_small_to_advance_time_are_refused_and_stepping_goes_on() {
    let p = "wheelbot/t-tiny";
    let (bridge, port) = start(p, &[("reference", json!(1))], None);
    let s = client_session(port);
    // Before the first step (the FMU would initialise, then fail) and after.
    let e = refused(&s, &format!("{p}/step"), br#"{"h": 1e-300}"#);
    assert!(e.contains("too small"), "{e}");
    step(&s, p, 1e-3);
    let e = refused(&s, &format!("{p}/step"), br#"{"h": 1e-300}"#);
    assert!(e.contains("too small"), "{e}");
    let e = refused(&s, &format!("{p}/step"), br#"{"until": 0.0005}"#);
    assert!(e.contains("not after the current time"), "{e}");
    assert!(!e.contains('-'), "no negative step size in {e}");
    assert_eq!(step(&s, p, 1e-3)["time"], json!(2e-3));
    bridge.stop().unwrap();
}

#[test]
fn state_save_before_the_first_step_does_not_initialise_the_fmu() {
    let p = "wheelbot/t-save0";
    let (bridge, port) = start(p, &[], None);
    let s = client_session(port);
    let e = refused(&s, &format!("{p}/state/save"), b"");
    assert!(e.contains("before the first step"), "{e}");
    assert_eq!(status(&s, p)["initialized"], json!(false));
    // Parameters can still be set: the FMU is not running.
    q(&s, &format!("{p}/set"), br#"{"m_p": 0.13, "reference": 1}"#).unwrap();
    assert_eq!(step(&s, p, 1e-3)["time"], json!(1e-3));
    bridge.stop().unwrap();
}

#[test]
fn the_state_store_has_a_cap_and_states_can_be_listed_and_dropped() {
    let p = "wheelbot/t-cap";
    let (bridge, port) = start(p, &[("reference", json!(1))], None);
    let s = client_session(port);
    step(&s, p, 1e-3);
    // The documented default cap: 1000 states.
    let cap = 1000;
    let mut ids = Vec::new();
    for k in 0..=cap {
        match q(&s, &format!("{p}/state/save"), b"") {
            Ok(r) => ids.push(r["id"].as_u64().unwrap()),
            Err(e) => {
                assert_eq!(k, cap, "refused early: {e}");
                assert!(e.contains("full") && e.contains("state/drop"), "{e}");
            }
        }
    }
    assert_eq!(ids.len(), cap, "the store took more than its cap");
    let list = q(&s, &format!("{p}/state/list"), b"").unwrap();
    assert_eq!(list["states"].as_array().unwrap().len(), cap);
    assert_eq!(list["max_states"], json!(cap));
    q(
        &s,
        &format!("{p}/state/drop"),
        json!({"id": ids[0]}).to_string().as_bytes(),
    )
    .unwrap();
    let e = refused(
        &s,
        &format!("{p}/state/restore"),
        json!({"id": ids[0]}).to_string().as_bytes(),
    );
    assert!(e.contains("no saved state"), "{e}");
    assert!(q(&s, &format!("{p}/state/save"), b"").is_ok());
    assert_eq!(step(&s, p, 1e-3)["time"], json!(2e-3));
    bridge.stop().unwrap();
}

#[test]
fn set_and_step_inputs_are_all_or_nothing() {
    let p = "wheelbot/t-atomic";
    let (bridge, port) = start(p, &[], None);
    let s = client_session(port);
    let e = refused(
        &s,
        &format!("{p}/set"),
        br#"{"psi_dot_ref": 2.0, "m_p": "heavy"}"#,
    );
    assert!(e.contains("m_p"), "{e}");
    let v = q(&s, &format!("{p}/get"), br#"["psi_dot_ref"]"#).unwrap();
    assert_eq!(v["psi_dot_ref"], json!(0.0), "the first value was applied");
    step(&s, p, 1e-3);
    let e = refused(
        &s,
        &format!("{p}/step"),
        br#"{"h": 0.001, "inputs": {"psi_dot_ref": 3.0, "tau_cmd": "x"}}"#,
    );
    assert!(e.contains("tau_cmd"), "{e}");
    // reference = 0: the target is the input; it was not applied.
    let r = step(&s, p, 1e-3);
    assert_eq!(r["outputs"]["psi_dot_target"], json!(0.0));
    bridge.stop().unwrap();
}

#[test]
fn messages_say_what_is_wrong() {
    let p = "wheelbot/t-msg";
    let (bridge, port) = start(p, &[], None);
    let s = client_session(port);
    let errors = s.declare_subscriber(format!("{p}/error")).wait().unwrap();
    std::thread::sleep(Duration::from_millis(200));
    let put_bin = |bytes: &[u8]| {
        s.put(format!("{p}/in/psi_dot_ref"), bytes.to_vec())
            .encoding(Encoding::APPLICATION_OCTET_STREAM)
            .wait()
            .unwrap();
        let sample = errors
            .recv_timeout(TIMEOUT)
            .unwrap()
            .expect("an error report");
        String::from_utf8(sample.payload().to_bytes().into_owned()).unwrap()
    };
    let e = put_bin(&f64::NAN.to_le_bytes());
    assert!(e.contains("NaN") && !e.contains("null"), "{e}");
    let e = put_bin(&[0; 7]);
    assert!(
        e.contains("8 little-endian bytes") && e.contains('7'),
        "{e}"
    );
    let e = refused(&s, &format!("{p}/step?format=xml"), b"0.001");
    assert!(e.contains("format") && e.contains("xml"), "{e}");
    let e = refused(&s, &format!("{p}/step"), br#"{"h": 0.001, "h": 0.002}"#);
    assert!(e.contains("duplicate key `h`"), "{e}");
    let e = refused(&s, &format!("{p}/set"), br#"{"m_p": 0.1, "m_p": 0.2}"#);
    assert!(e.contains("duplicate key `m_p`"), "{e}");
    assert_eq!(status(&s, p)["steps"], json!(0));
    assert_eq!(step(&s, p, 1e-3)["time"], json!(1e-3));
    bridge.stop().unwrap();
}

#[test]
fn oversized_requests_are_refused_unread() {
    let p = "wheelbot/t-big";
    let (bridge, port) = start(p, &[], None);
    let s = client_session(port);
    // Valid JSON, 2 MB: refused for its size, not parsed.
    let big = format!(
        r#"{{"psi_dot_ref": 1.0, "pad": "{}"}}"#,
        "x".repeat(2 << 20)
    );
    let e = refused(&s, &format!("{p}/set"), big.as_bytes());
    assert!(e.contains("bytes") && e.contains("at most"), "{e}");
    assert_eq!(step(&s, p, 1e-3)["time"], json!(1e-3));
    bridge.stop().unwrap();
}

#[test]
fn after_an_fmu_error_only_reset_and_restore_are_served_and_restore_recovers() {
    // An FMU whose description says m_p is tunable while the FMU itself
    // refuses it once running: the bridge lets the set through, and the
    // FMU's fmi2Error is a genuine one (the bridge refuses every mistake it
    // can see itself).
    let dir = std::env::temp_dir().join(format!("wb-recover-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let fmu = patched_fmu(
        &dir,
        "Tunable.fmu",
        &[(
            r#"name="m_p" valueReference="1" description="Pendulum point mass" causality="parameter" variability="fixed""#,
            r#"name="m_p" valueReference="1" description="Pendulum point mass" causality="parameter" variability="tunable""#,
        )],
    );
    let p = "wheelbot/t-recover";
    let (bridge, port) = start_fmu(p, &fmu, &[("reference", json!(1))], Default::default());
    let s = client_session(port);
    step(&s, p, 1e-3);
    let id = q(&s, &format!("{p}/state/save"), b"").unwrap()["id"].clone();
    let expected = step(&s, p, 1e-3);
    let e = support::refusal(&s, &format!("{p}/set"), br#"{"m_p": 0.2}"#);
    assert_eq!(e.kind, "failed", "{e:?}");
    assert!(status(&s, p)["failed"].is_string());
    let e = support::refusal(&s, &format!("{p}/step"), br#"{"h": 0.001}"#);
    assert!(e.error.contains("error state"), "{e:?}");
    assert_eq!(e.kind, "failed");
    // FMI 2.0: a state saved before the error may be restored.
    let r = q(
        &s,
        &format!("{p}/state/restore"),
        json!({ "id": id }).to_string().as_bytes(),
    )
    .unwrap();
    assert_eq!(r["time"], json!(1e-3));
    assert!(status(&s, p).get("failed").is_none());
    assert_eq!(
        step(&s, p, 1e-3),
        expected,
        "the restored run is the original"
    );
    bridge.stop().unwrap();
    std::fs::remove_dir_all(&dir).ok();
}

/// WheelPendulum.fmu with the output `x` declared `initial="exact"` with a
/// start value (the FMU never reads its description; the GUID is kept).
fn fmu_with_an_output_start_value(dir: &std::path::Path) -> std::path::PathBuf {
    let from = r#"name="x" valueReference="200" description="Hoop centre, horizontal" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>"#;
    let to = from
        .replace("initial=\"calculated\"", "initial=\"exact\"")
        .replace("<Real unit=\"m\"/>", "<Real unit=\"m\" start=\"0\"/>");
    patched_fmu(dir, "StartValue.fmu", &[(from, &to)])
}

#[test]
fn get_before_the_first_step_answers_outputs_that_have_start_values() {
    let dir = std::env::temp_dir().join(format!("wb-start-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let fmu = fmi_import::Fmu::open(fmu_with_an_output_start_value(&dir)).unwrap();
    let mut s = wheelbot_bridge::served::Served::open(fmu, "start").unwrap();
    let v = s.get(&["x".to_string()]).unwrap();
    assert_eq!(v["x"], json!(0.0));
    // An output without a start value is still unknown before the first step.
    let e = s.get(&["y_com".to_string()]).unwrap_err().message;
    assert!(e.contains("before the first step"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_bridges_own_start_values_survive_a_reset() {
    // `--set reference=1` (or `--hil can0`) configures the served instance:
    // a tool's reset (every proxy FMU's fmi2Instantiate does one) must not
    // drop it, while the tool's own values are forgotten.
    let p = "wheelbot/t-base";
    let (bridge, port) = start(p, &[("reference", json!(1))], None);
    let s = client_session(port);
    q(&s, &format!("{p}/set"), br#"{"m_p": 0.2}"#).unwrap();
    q(&s, &format!("{p}/reset"), b"").unwrap();
    let v = q(&s, &format!("{p}/get"), br#"["reference", "m_p"]"#).unwrap();
    assert_eq!(v["reference"], json!(1));
    assert_ne!(v["m_p"], json!(0.2));
    bridge.stop().unwrap();
}
