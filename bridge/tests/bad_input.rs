//! Bad requests get clear error replies and change nothing; concurrent and
//! vanishing clients; the bridge keeps serving throughout.

mod support;

use serde_json::json;
use std::time::Duration;
use support::*;
use wheelbot_bridge::client::{raw_query, Error};
use zenoh::Wait;

fn remote_error(r: Result<Vec<u8>, Error>) -> String {
    match r {
        Err(Error::Remote { error, .. }) => error,
        other => panic!("expected an error reply, got {other:?}"),
    }
}

#[test]
fn malformed_unknown_and_mistyped_requests_are_refused() {
    let prefix = "wheelbot/test-bad";
    let (bridge, port) = start(prefix, &[("reference", json!(1))], None);
    let (s, mut fmu) = remote(port, prefix);
    let q = |key: &str, payload: &[u8]| {
        raw_query(
            &s,
            &format!("{prefix}/{key}"),
            Some(payload.to_vec()),
            TIMEOUT,
        )
    };
    assert!(remote_error(q("step", b"{not json")).contains("malformed JSON"));
    assert!(remote_error(q("step", br#"{"h": 0.001, "until": 2}"#)).contains("exactly one"));
    assert!(remote_error(q("step", br#"{"dt": 0.001}"#)).contains("unknown field"));
    assert!(remote_error(q("step", b"-1")).contains("positive"));
    assert!(
        remote_error(q("step", br#"{"h": 0.001, "inputs": {"x": 1}}"#)).contains("not an input")
    );
    assert!(remote_error(q("step?format=bin", b"abc")).contains("8 little-endian bytes"));
    assert!(remote_error(q("set", br#"{"no_such": 1}"#)).contains("unknown variable"));
    assert!(remote_error(q("set", br#"{"m_p": "heavy"}"#)).contains("Real"));
    assert!(remote_error(q("set", br#"{"reference": 1.5}"#)).contains("Integer"));
    assert!(remote_error(q("set", br#"{"y": 1.0}"#)).contains("only parameters and inputs"));
    assert!(remote_error(q("set", b"[1, 2]")).contains("JSON object"));
    assert!(remote_error(q("get", br#"{"x": 1}"#)).contains("array"));
    assert!(remote_error(q("get", br#"["no_such"]"#)).contains("unknown variable"));
    assert!(remote_error(q("get", br#"["x"]"#)).contains("not available before the first step"));
    assert!(remote_error(q("state/restore", b"{}")).contains("id"));
    // A bad parameter is named when the FMU initialises at the first step;
    // correcting it lets the run go on.
    fmu.set_real_by_name("l_p", 0.5).unwrap();
    let e = fmu.do_step(0.0, 1e-3).unwrap_err().to_string();
    assert!(e.contains("l_p"), "{e}");
    fmu.set_real_by_name("l_p", 0.051).unwrap();
    let r = fmu.do_step(0.0, 1e-3).unwrap();
    assert_eq!(r.time, 1e-3);
    // Parameters are fixed once the FMU runs: the FMU's own refusal and log.
    let e = fmu.set_real_by_name("m_p", 0.2).unwrap_err().to_string();
    assert!(e.contains("m_p"), "{e}");
    // Nothing above moved the model.
    assert_eq!(fmu.status().unwrap().steps, 1);
    assert!(fmu.status().unwrap().errors >= 17);
    bridge.stop().unwrap();
}

#[test]
fn bad_input_messages_are_reported_on_the_error_key() {
    let prefix = "wheelbot/test-bad-in";
    let (bridge, port) = start(prefix, &[], None);
    let (s, mut fmu) = remote(port, prefix);
    let errors = s
        .declare_subscriber(format!("{prefix}/error"))
        .wait()
        .unwrap();
    std::thread::sleep(Duration::from_millis(200)); // let the subscription propagate
    s.put(format!("{prefix}/in/psi_dot_ref"), "oops")
        .wait()
        .unwrap();
    s.put(format!("{prefix}/in/m_p"), "0.2").wait().unwrap();
    s.put(format!("{prefix}/in/no_such"), "1").wait().unwrap();
    let mut msgs = Vec::new();
    while msgs.len() < 3 {
        let sample = errors
            .recv_timeout(TIMEOUT)
            .unwrap()
            .expect("an error report in time");
        msgs.push(String::from_utf8(sample.payload().to_bytes().into_owned()).unwrap());
    }
    assert!(msgs[0].contains("malformed JSON"), "{msgs:?}");
    assert!(msgs[1].contains("not an input"), "{msgs:?}");
    assert!(msgs[2].contains("not an input"), "{msgs:?}");
    // A good one is applied (in order with the step that follows).
    fmu.put_input("psi_dot_ref", 7.5).unwrap();
    std::thread::sleep(Duration::from_millis(100));
    let r = fmu.do_step(0.0, 1e-3).unwrap();
    assert_eq!(r.outputs["psi_dot_target"], json!(7.5));
    bridge.stop().unwrap();
}

#[test]
fn two_clients_stepping_at_once_each_get_their_reply() {
    let prefix = "wheelbot/test-two";
    let (bridge, port) = start(prefix, &[("reference", json!(1))], None);
    let h = 1e-3;
    let n = 150;
    let run = move || {
        let s = client_session(port);
        let mut times = Vec::new();
        for _ in 0..n {
            let b = raw_query(
                &s,
                &format!("{prefix}/step"),
                Some(h.to_string().into_bytes()),
                TIMEOUT,
            )
            .unwrap();
            let r: serde_json::Value = serde_json::from_slice(&b).unwrap();
            times.push(r["time"].as_f64().unwrap());
        }
        times
    };
    let a = std::thread::spawn(run);
    let b = std::thread::spawn(run);
    let (ta, tb) = (a.join().unwrap(), b.join().unwrap());
    // Served in order, one at a time: each client sees its own times rise,
    // and together the replies are exactly the 2n steps, none lost or doubled.
    assert!(ta.windows(2).all(|w| w[0] < w[1]) && tb.windows(2).all(|w| w[0] < w[1]));
    let mut all: Vec<f64> = ta.into_iter().chain(tb).collect();
    all.sort_by(f64::total_cmp);
    let mut t = 0.0;
    for x in &all {
        t += h;
        assert_eq!(*x, t);
    }
    let (_s, fmu) = remote(port, prefix);
    assert_eq!(fmu.status().unwrap().steps, 2 * n as u64);
    bridge.stop().unwrap();
}

#[test]
fn a_client_that_vanishes_mid_step_does_not_disturb_the_bridge() {
    let prefix = "wheelbot/test-vanish";
    let (bridge, port) = start(prefix, &[("reference", json!(1))], None);
    {
        let s = client_session(port);
        // A long step (to t = 5.3 s, through the lift-off), then gone
        // before the reply can arrive.
        let _replies = s
            .get(format!("{prefix}/step"))
            .payload(r#"{"until": 5.3}"#)
            .timeout(Duration::from_millis(1))
            .wait()
            .unwrap();
        s.close().wait().unwrap();
    }
    let (_s, mut fmu) = remote(port, prefix);
    // Wait for the orphaned step to be served, then go on from there.
    let deadline = std::time::Instant::now() + TIMEOUT;
    let t = loop {
        let st = fmu.status().unwrap();
        if st.steps == 1 || std::time::Instant::now() > deadline {
            break st.time;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    assert_eq!(t, 5.3);
    let r = fmu
        .step(wheelbot_bridge::protocol::StepRequest {
            until: Some(5.31),
            ..Default::default()
        })
        .unwrap();
    assert_eq!(r.time, 5.31);
    bridge.stop().unwrap();
}
