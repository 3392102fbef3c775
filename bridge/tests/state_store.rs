//! The bridge's store of saved states stays within its cap (checked before
//! a state is added), and `state/list` answers in pages of bounded size
//! however many states are held. Found by the red team of issue 12
//! (finding 14).

mod support;

use serde_json::json;
use support::*;
use wheelbot_bridge::served::Limits;

/// The page size the README documents.
const STATE_LIST_PAGE: usize = 1000;

#[test]
fn the_byte_cap_is_never_exceeded() {
    let p = "wheelbot/t-bytecap";
    // Find one state's size, then allow two and a half of them.
    let (bridge, port) = start(p, &[("reference", json!(1))], None);
    let s = client_session(port);
    ok(&s, &format!("{p}/step"), b"0.001");
    ok(&s, &format!("{p}/state/save"), b"");
    let one = ok(&s, &format!("{p}/state/list"), b"")["bytes"]
        .as_u64()
        .unwrap() as usize;
    bridge.stop().unwrap();
    let cap = one * 5 / 2;
    let (bridge, port) = start_with(
        p,
        &[("reference", json!(1))],
        Limits {
            max_states: 100,
            max_state_bytes: cap,
        },
    );
    let s = client_session(port);
    ok(&s, &format!("{p}/step"), b"0.001");
    ok(&s, &format!("{p}/state/save"), b"");
    ok(&s, &format!("{p}/state/save"), b"");
    let e = refusal(&s, &format!("{p}/state/save"), b"");
    assert!(e.error.contains("full"), "{e:?}");
    let l = ok(&s, &format!("{p}/state/list"), b"");
    assert!(l["bytes"].as_u64().unwrap() as usize <= cap, "{l}");
    assert_eq!(l["count"], json!(2));
    bridge.stop().unwrap();
}

#[test]
fn state_lists_come_in_pages() {
    let p = "wheelbot/t-pages";
    let n = STATE_LIST_PAGE + 7;
    let (bridge, port) = start_with(
        p,
        &[("reference", json!(1))],
        Limits {
            max_states: 2 * STATE_LIST_PAGE,
            ..Limits::default()
        },
    );
    let s = client_session(port);
    ok(&s, &format!("{p}/step"), b"0.001");
    for _ in 0..n {
        ok(&s, &format!("{p}/state/save"), b"");
    }
    let list = format!("{p}/state/list");
    let first = ok(&s, &list, b"");
    assert_eq!(first["states"].as_array().unwrap().len(), STATE_LIST_PAGE);
    assert_eq!(first["count"], json!(n));
    let next = first["next"].clone();
    assert!(next.is_u64(), "{}", first["next"]);
    let second = ok(&s, &list, json!({ "after": next }).to_string().as_bytes());
    let ids: Vec<u64> = second["states"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x["id"].as_u64().unwrap())
        .collect();
    assert_eq!(ids.len(), 7);
    assert_eq!(ids[0], next.as_u64().unwrap() + 1);
    assert!(second.get("next").is_none(), "{second}");
    bridge.stop().unwrap();
}
