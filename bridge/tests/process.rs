//! The bridge as a process: SIGINT frees the instance and exits cleanly;
//! the free-running real-time mode keeps pace and publishes every step.

mod support;

use std::io::Read;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use support::*;
use wheelbot_bridge::RemoteFmu;
use zenoh::Wait;

fn spawn(prefix: &str, port: u16, extra: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_wheelbot-bridge"))
        .args([
            "bridge",
            "--fmu",
            fmu_path().to_str().unwrap(),
            "--key",
            prefix,
            "--listen",
            &endpoint(port),
        ])
        .args(extra)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn wait_exit(child: &mut Child, within: Duration) -> std::process::ExitStatus {
    let deadline = Instant::now() + within;
    loop {
        if let Some(st) = child.try_wait().unwrap() {
            return st;
        }
        if Instant::now() > deadline {
            child.kill().unwrap();
            panic!("the bridge did not exit within {within:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn sigint(child: &Child) {
    let ok = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
}

#[test]
fn sigint_terminates_and_frees_the_instance() {
    let prefix = "wheelbot/test-sigint";
    let port = free_port();
    let mut child = spawn(prefix, port, &["--set", "reference=1"]);
    let s = client_session(port);
    let mut fmu = RemoteFmu::connect(&s, prefix, TIMEOUT).unwrap();
    for _ in 0..10 {
        fmu.do_step(fmu.time(), 1e-3).unwrap();
    }
    sigint(&child);
    let st = wait_exit(&mut child, TIMEOUT);
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    assert!(st.success(), "exit {st:?}: {err}");
    assert!(
        err.contains("instance terminated and freed after 10 steps"),
        "{err}"
    );
}

#[test]
fn realtime_mode_steps_at_wall_clock_pace_and_publishes_every_step() {
    let prefix = "wheelbot/test-rt";
    let port = free_port();
    let h = 2e-3;
    let mut child = spawn(
        prefix,
        port,
        &["--set", "reference=1", "--realtime", "--step", "0.002"],
    );
    let s = client_session(port);
    let fmu = RemoteFmu::connect(&s, prefix, TIMEOUT).unwrap();
    assert!(fmu.description().realtime);
    let out = s
        .declare_subscriber(format!("{prefix}/out"))
        .wait()
        .unwrap();
    std::thread::sleep(Duration::from_millis(100));
    let t0 = fmu.status().unwrap();
    let wall = Instant::now();
    let mut times = Vec::new();
    while wall.elapsed() < Duration::from_millis(500) {
        if let Ok(Some(sample)) = out.recv_timeout(Duration::from_millis(100)) {
            let v: serde_json::Value =
                serde_json::from_slice(&sample.payload().to_bytes()).unwrap();
            times.push(v["time"].as_f64().unwrap());
        }
    }
    let t1 = fmu.status().unwrap();
    let elapsed = wall.elapsed().as_secs_f64();
    // Simulated time advanced like the wall clock (within 20 %), and every
    // step was published: consecutive samples are one step apart.
    let sim = t1.time - t0.time;
    assert!(
        (sim / elapsed - 1.0).abs() < 0.2,
        "sim {sim} s in {elapsed} s of wall clock"
    );
    assert!(times.len() > 150, "{} samples", times.len());
    for w in times.windows(2) {
        assert!(
            (w[1] - w[0] - h).abs() < 1e-9,
            "gap {} between samples",
            w[1] - w[0]
        );
    }
    // Requests to step are refused while free-running.
    let mut f2 = RemoteFmu::connect(&s, prefix, TIMEOUT).unwrap();
    assert!(f2
        .do_step(0.0, h)
        .unwrap_err()
        .to_string()
        .contains("real time"));
    eprintln!(
        "real time: {} steps, {} overruns, longest step {:.1} us",
        t1.steps, t1.overruns, t1.max_step_us
    );
    sigint(&child);
    assert!(wait_exit(&mut child, TIMEOUT).success());
}

fn signal(child: &Child, sig: &str) {
    let ok = Command::new("kill")
        .args([sig, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
}

fn stderr_of(child: &mut Child) -> String {
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    err
}

#[test]
fn sigterm_terminates_and_frees_the_instance_too() {
    // What systemd, Docker and Kubernetes send to stop a service.
    let prefix = "wheelbot/test-sigterm";
    let port = free_port();
    let mut child = spawn(prefix, port, &["--set", "reference=1"]);
    let s = client_session(port);
    let mut fmu = RemoteFmu::connect(&s, prefix, TIMEOUT).unwrap();
    for _ in 0..5 {
        fmu.do_step(fmu.time(), 1e-3).unwrap();
    }
    signal(&child, "-TERM");
    let st = wait_exit(&mut child, TIMEOUT);
    let err = stderr_of(&mut child);
    assert!(st.success(), "exit {st:?}: {err}");
    assert!(
        err.contains("instance terminated and freed after 5 steps"),
        "{err}"
    );
}

#[test]
fn in_real_time_a_bad_set_is_refused_and_the_stream_goes_on() {
    let prefix = "wheelbot/test-rt-bad";
    let port = free_port();
    let mut child = spawn(
        prefix,
        port,
        &["--set", "reference=1", "--realtime", "--step", "0.002"],
    );
    let s = client_session(port);
    let fmu = RemoteFmu::connect(&s, prefix, TIMEOUT).unwrap();
    let out = s
        .declare_subscriber(format!("{prefix}/out"))
        .wait()
        .unwrap();
    std::thread::sleep(Duration::from_millis(200));
    let e = fmu.set_real_by_name("m_p", 0.2).unwrap_err().to_string();
    assert!(e.contains("fixed"), "{e}");
    // Samples keep coming after the refusal.
    while out.try_recv().ok().flatten().is_some() {}
    let t0 = fmu.status().unwrap().time;
    std::thread::sleep(Duration::from_millis(300));
    let t1 = fmu.status().unwrap().time;
    assert!(t1 > t0 + 0.1, "stepping stopped at {t0} ({t1})");
    assert!(out.recv_timeout(TIMEOUT).unwrap().is_some());
    sigint(&child);
    assert!(wait_exit(&mut child, TIMEOUT).success());
    let err = stderr_of(&mut child);
    // One line for the refusal at most, not one per step.
    assert!(err.lines().count() < 20, "{err}");
}

/// Every reply `selector` gets before its final, ok or error, as text.
fn replies(s: &zenoh::Session, selector: &str, payload: &str, within: Duration) -> Vec<String> {
    let r = s
        .get(selector)
        .payload(payload.to_string())
        .timeout(within)
        .wait()
        .unwrap();
    let mut out = Vec::new();
    while let Ok(reply) = r.recv() {
        out.push(match reply.result() {
            Ok(sample) => format!("ok {}", sample.payload().try_to_string().unwrap()),
            Err(e) => format!("error {}", e.payload().try_to_string().unwrap()),
        });
    }
    out
}

/// A bridge whose steps are slow (an integrator step of at most 1 us), and
/// a first step taken: a step of `h` then takes seconds of wall clock.
fn slow_bridge(prefix: &str) -> (Child, zenoh::Session) {
    let port = free_port();
    let child = spawn(
        prefix,
        port,
        &["--set", "max_steps=100000000", "--set", "h_max=1e-6"],
    );
    let s = client_session(port);
    let mut fmu = RemoteFmu::connect(&s, prefix, TIMEOUT).unwrap();
    fmu.do_step(0.0, 1e-3).unwrap();
    (child, s)
}

#[test]
fn sigterm_during_a_long_step_answers_every_queued_request() {
    let prefix = "wheelbot/test-sigterm-queued";
    let (mut child, s) = slow_bridge(prefix);
    let step = format!("{prefix}/step");
    let long = {
        let (s, step) = (s.clone(), step.clone());
        std::thread::spawn(move || replies(&s, &step, r#"{"h": 3.0}"#, Duration::from_secs(60)))
    };
    std::thread::sleep(Duration::from_millis(300));
    let queued: Vec<_> = (0..2)
        .map(|_| {
            let (s, step) = (s.clone(), step.clone());
            let t = std::thread::spawn(move || {
                replies(&s, &step, r#"{"h": 0.001}"#, Duration::from_secs(60))
            });
            std::thread::sleep(Duration::from_millis(100));
            t
        })
        .collect();
    std::thread::sleep(Duration::from_millis(300));
    signal(&child, "-TERM");
    let st = wait_exit(&mut child, Duration::from_secs(60));
    let err = stderr_of(&mut child);
    assert!(st.success(), "exit {st:?}: {err}");
    assert_eq!(long.join().unwrap().len(), 1, "the long step's reply");
    for q in queued {
        let r = q.join().unwrap();
        assert_eq!(r.len(), 1, "{r:?}\n{err}");
        assert!(
            r[0].starts_with("ok") || r[0].contains("the bridge is shutting down"),
            "{r:?}"
        );
    }
}

#[test]
fn a_second_signal_during_a_long_step_exits_at_once() {
    let prefix = "wheelbot/test-sigterm-twice";
    let (mut child, s) = slow_bridge(prefix);
    let step = format!("{prefix}/step");
    let _long =
        std::thread::spawn(move || replies(&s, &step, r#"{"h": 30.0}"#, Duration::from_secs(60)));
    std::thread::sleep(Duration::from_millis(500));
    signal(&child, "-TERM");
    std::thread::sleep(Duration::from_millis(300));
    let t0 = Instant::now();
    signal(&child, "-INT");
    let st = wait_exit(&mut child, Duration::from_secs(5));
    assert!(t0.elapsed() < Duration::from_secs(3));
    let err = stderr_of(&mut child);
    assert_eq!(st.code(), Some(130), "{err}");
    assert!(err.contains("second signal"), "{err}");
}
