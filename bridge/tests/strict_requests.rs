//! Requests are parsed strictly: what the bridge would otherwise ignore or
//! guess at (a payload where none is taken, an array for an object, an
//! unknown or repeated selector parameter) is refused by name, and changes
//! nothing. Found by the red team of issue 12 (finding 12).

mod support;

use serde_json::json;
use support::*;

#[test]
fn payloads_are_the_form_each_request_takes_or_refused() {
    let p = "wheelbot/t-strict";
    let (bridge, port) = start(p, &[("reference", json!(1))], None);
    let s = client_session(port);
    let k = |key: &str| format!("{p}/{key}");
    // A struct is an object, not the array serde would also take.
    let e = refusal(&s, &k("step"), b"[0.001]");
    assert!(e.error.contains("JSON object"), "{e:?}");
    let e = refusal(&s, &k("init"), b"[0, 1]");
    assert!(e.error.contains("JSON object"), "{e:?}");
    for (key, body) in [
        ("reset", br#"{"x": 1}"#.as_slice()),
        ("terminate", br#"{"x": 1}"#.as_slice()),
        ("state/save", br#"{"x": 1}"#.as_slice()),
        ("@/status", b"junk".as_slice()),
        ("describe", br#"{"x": 1}"#.as_slice()),
    ] {
        let e = refusal(&s, &k(key), body);
        assert!(e.error.contains("takes no payload"), "{key}: {e:?}");
    }
    for (key, body) in [
        ("state/restore", br#"[1]"#.as_slice()),
        ("state/drop", br#"[1]"#.as_slice()),
        ("claim", br#"["me"]"#.as_slice()),
        ("state/list", br#"[1]"#.as_slice()),
    ] {
        let e = refusal(&s, &k(key), body);
        assert!(e.error.contains("JSON object"), "{key}: {e:?}");
    }
    // Nothing above stepped, reset or saved anything.
    let st = ok(&s, &k("@/status"), b"");
    assert_eq!(st["steps"], json!(0));
    assert_eq!(st["saved_states"], json!(0));
    assert_eq!(st["initialized"], json!(false));
    // The forms that are right still work.
    ok(&s, &k("step"), b"0.001");
    ok(&s, &k("step"), br#"{"h": 0.001}"#);
    bridge.stop().unwrap();
}

#[test]
fn unknown_and_repeated_selector_parameters_are_refused_everywhere() {
    let p = "wheelbot/t-params";
    let (bridge, port) = start(p, &[], None);
    let s = client_session(port);
    let e = refusal(&s, &format!("{p}/describe?foo=1"), b"");
    assert!(e.error.contains("`foo`"), "{e:?}");
    let e = refusal(&s, &format!("{p}/step?format=json;format=bin"), b"");
    assert!(
        e.error.contains("`format` is given more than once"),
        "{e:?}"
    );
    let e = refusal(&s, &format!("{p}/describe?a=1;a=2"), b"");
    assert!(e.error.contains("more than once"), "{e:?}");
    assert_eq!(ok(&s, &format!("{p}/@/status"), b"")["steps"], json!(0));
    // Plain describe still answers.
    assert!(ok(&s, &format!("{p}/describe"), b"")["guid"].is_string());
    bridge.stop().unwrap();
}
