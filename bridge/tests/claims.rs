//! Only the session that claimed an instance ends its claim: `release`
//! needs the key that only the claim's reply carried, so a tool that reads
//! the driver's id (in `@/status`) cannot release it by mistake. Found by
//! the red team of issue 12 (finding 8).

mod support;

use serde_json::json;
use std::time::Duration;
use support::*;
use zenoh::Wait;

#[test]
fn only_the_claiming_session_may_release() {
    let p = "wheelbot/t-release";
    let (bridge, port) = start(p, &[("reference", json!(1))], None);
    let alice = client_session(port);
    let other = client_session(port);
    let _token = alice
        .liveliness()
        .declare_token(format!("{p}/@/driver/alice"))
        .wait()
        .unwrap();
    std::thread::sleep(Duration::from_millis(300));
    let claim = ok(&alice, &format!("{p}/claim"), br#"{"driver": "alice"}"#);
    let key = claim["key"].as_str().unwrap_or_default().to_string();
    assert_eq!(
        ok(&other, &format!("{p}/@/status"), b"")["driver"],
        json!("alice")
    );
    // The other tool knows the id, not the key.
    for body in [
        json!({"driver": "alice"}),
        json!({"driver": "alice", "key": ""}),
        json!({"driver": "alice", "key": "0123456789abcdef0123456789abcdef"}),
    ] {
        let e = refusal(
            &other,
            &format!("{p}/release?driver=alice"),
            body.to_string().as_bytes(),
        );
        assert!(!e.error.is_empty(), "{body}");
    }
    let e = refusal(&other, &format!("{p}/step"), b"0.001");
    assert!(e.error.contains("driven by `alice`"), "{e:?}");
    ok(&alice, &format!("{p}/step?driver=alice"), b"0.001");
    // Claiming again keeps the claim and hands out no key.
    let again = ok(&alice, &format!("{p}/claim"), br#"{"driver": "alice"}"#);
    assert!(again.get("key").is_none(), "{again}");
    // Alice releases with her key; then anyone drives.
    ok(
        &alice,
        &format!("{p}/release"),
        json!({"driver": "alice", "key": key})
            .to_string()
            .as_bytes(),
    );
    ok(&other, &format!("{p}/step"), b"0.001");
    bridge.stop().unwrap();
}
