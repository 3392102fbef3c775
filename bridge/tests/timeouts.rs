//! A query that gets no reply in time says so ("no reply from ... within
//! ..."), as a transport error: Zenoh's own "Timeout" error reply is not a
//! refusal by a bridge. Found by the red team of issue 12 (finding 11).

mod support;

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use support::*;
use wheelbot_bridge::client::{raw_query, Error};
use zenoh::Wait;

#[test]
fn a_silent_queryable_is_a_transport_error_that_names_the_timeout() {
    let port = free_port();
    let silent = zenoh::open(wheelbot_bridge::default_config(&endpoint(port)).unwrap())
        .wait()
        .unwrap();
    // Holds every query unanswered (the final reply would end the wait).
    let held = Arc::new(Mutex::new(Vec::new()));
    let h = held.clone();
    let _q = silent
        .declare_queryable("wheelbot/t-silent/step")
        .callback(move |q| h.lock().unwrap().push(q))
        .wait()
        .unwrap();
    let s = client_session(port);
    std::thread::sleep(Duration::from_millis(300));
    let t0 = Instant::now();
    let r = raw_query(
        &s,
        "wheelbot/t-silent/step",
        None,
        Duration::from_millis(500),
    );
    assert!(t0.elapsed() >= Duration::from_millis(450));
    match r {
        Err(Error::Transport(m)) => assert!(
            m.contains("no reply from wheelbot/t-silent/step within 500ms"),
            "{m}"
        ),
        other => panic!("expected a transport error, got {other:?}"),
    }
    assert_eq!(held.lock().unwrap().len(), 1);
}
