//! `hil-run`'s bad input: a clear error naming the setting, exit code 2,
//! and nothing sent (the bus is not even opened: these run on a machine
//! without CAN). And the binary's own ends (signals, outputs, the
//! summary), against an emulated driver in its process
//! (`--interface emulated`).

use std::io::Read;
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

fn hil_run(args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_hil-run"))
        .args(["--interface", "no-such-can9"])
        .args(args)
        .output()
        .expect("hil-run runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// For runs meant to end well: this shared machine stalls now and then
/// for up to ~100 ms (a CPU quota), which a 0.1 s watchdog would not
/// survive.
const LENIENT: [&str; 6] = [
    "--watchdog",
    "1",
    "--reply-timeout",
    "0.1",
    "--max-missed",
    "5",
];

/// hil-run with `args` (the interface among them).
fn run_with(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hil-run"))
        .args(args)
        .output()
        .expect("hil-run runs")
}

fn spawn(args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_hil-run"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("hil-run runs")
}

fn summary(stdout: &[u8]) -> serde_json::Value {
    let s = String::from_utf8_lossy(stdout);
    serde_json::from_str(s.trim()).unwrap_or_else(|e| panic!("no JSON summary ({e}): {s:?}"))
}

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("hil-run-cli-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

#[test]
fn bad_settings_are_refused_before_the_bus_is_opened() {
    for (args, says) in [
        (&["--step", "0"][..], "--step 0 must be within"),
        (&["--step", "NaN"], "--step NaN must be within"),
        (&["--step", "1e-9"], "--step 1e-9 must be within"),
        // Red team: a step the watchdog cannot outlast tripped it at once.
        (&["--step", "0.1"], "longer than half the driver's watchdog"),
        (&["--t-end=-1"], "--t-end -1 must be within"),
        (&["--max-lateness", "0"], "--max-lateness 0 must be within"),
        // Red team: the firmware counts the default 0.1 s as 0.098304 s, so
        // a lateness bound of 0.1 s was later than the watchdog itself.
        (&["--max-lateness", "0.1"], "as the firmware counts it"),
        (
            &["--max-lateness", "0.0983041"],
            "--max-lateness 0.0983041 must be within",
        ),
        (
            &[
                "--reply-timeout",
                "0.1",
                "--max-missed",
                "1",
                "--watchdog",
                "0.1",
            ],
            "as the firmware counts it",
        ),
        // Red team: one file for both tore the CAN log (an audit record).
        (
            &["--csv", "/tmp/same.out", "--can-log", "/tmp/same.out"],
            "one file",
        ),
        (
            &["--csv", "/tmp/same.out", "--can-log", "/tmp/./same.out"],
            "one file",
        ),
        (
            &["--reply-timeout", "5"],
            "--reply-timeout 5 must be within",
        ),
        (&["--watchdog", "0.001"], "--watchdog 0.001 must be within"),
        (&["--watchdog", "1000"], "--watchdog 1000 must be within"),
        (&["--max-missed", "0"], "max_missed 0 must be within"),
        // The red team's (issue 10): each was accepted, then failed (or
        // ran) after frames were sent.
        (
            &["--max-lateness", "1e-12"],
            "--max-lateness 1e-12 must be within",
        ),
        (
            &["--rt-priority", "0"],
            "--rt-priority 0 must be within 1..=99",
        ),
        (
            &["--rt-priority", "100"],
            "--rt-priority 100 must be within",
        ),
        (&["--node", "0"], "--node 0 must be within [1, 255]"),
        (&["--node", "256"], "--node 256 must be within [1, 255]"),
        (&["--step", "1e-6"], "--step 1e-6 must be within [0.001"),
        (
            &["--reply-timeout", "1e-9"],
            "--reply-timeout 1e-9 must be within",
        ),
        (&["--t-end", "1e-300"], "--t-end 1e-300 must be within"),
        (
            &["--t-end", "0.005", "--step", "0.01"],
            "--t-end 0.005 must be within",
        ),
        (
            &["--t-end", "0.015", "--step", "0.01"],
            "not a whole number of steps",
        ),
        (
            &["--reply-timeout", "1", "--max-missed", "100"],
            "exceeds the watchdog timeout",
        ),
        (
            &["--watchdog", "0.2", "--max-lateness", "0.3"],
            "--max-lateness 0.3 must be within",
        ),
    ] {
        let (code, err) = hil_run(args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
        assert!(
            !err.contains("no-such-can9"),
            "{args:?}: the bus was opened: {err}"
        );
    }
    // A number too small for plain digits is written short.
    let (_, err) = hil_run(&["--step", "1e-300"]);
    assert!(err.contains("1e-300") && err.len() < 300, "{err}");
}

#[test]
fn bad_emulator_options_are_bad_arguments() {
    // Red team (issue 10): these were taken for a started run (exit 1 and
    // a summary) or, for `nan`, `inf` and negative times, ran.
    for (spec, says) in [
        ("emulated:silent-after=abc", "`abc` must be a time"),
        ("emulated:silent-after=nan", "`nan` must be a time"),
        ("emulated:silent-after=NaN", "`NaN` must be a time"),
        ("emulated:silent-after=inf", "`inf` must be a time"),
        ("emulated:silent-after=-1", "`-1` must be a time"),
        ("emulated:silent-after=", "`` must be a time"),
        ("emulated:bogus=1", "unknown option `bogus`"),
        ("emulated:silent-after", "unknown option `silent-after`"),
        ("emulated:", "unknown option ``"),
        ("emulated:silent-after=1,silent-after=2", "given twice"),
        ("emulatedx", "unknown interface"),
    ] {
        let out = run_with(&["--interface", spec]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{spec}: {err}");
        assert!(
            err.contains(&format!("--interface {spec}")) && err.contains(says),
            "{spec}: {err}"
        );
        assert!(
            out.stdout.is_empty(),
            "{spec}: a summary for a run that never started"
        );
    }
    // The ends of what is allowed are not refused as arguments.
    for spec in ["emulated:silent-after=0", "emulated:silent-after=1e300"] {
        let out = run_with(&[
            "--interface",
            spec,
            "--reply-timeout",
            "0.01",
            "--t-end",
            "0.01",
        ]);
        assert_ne!(out.status.code(), Some(2), "{spec}");
    }
}

#[test]
fn the_node_and_watchdog_limits_are_the_drivers_one_statement_of_them() {
    // Red team (issue 10): --watchdog said [0, 535], the driver's check
    // 0.0164 s to 536.9 s, the FMU's hil_watchdog [0.001, 60]; --node and
    // hil_node took 0, which the driver refuses. Each limit is now one
    // constant (`wheelbot_hil::driver`), stated as such in the message and
    // declared by the FMU (fmu/tests/hil_limits.rs); here hil-run takes
    // exactly its ends and refuses what lies beyond.
    use wheelbot_hil::driver::{NODE_RANGE, WATCHDOG_RANGE};
    let (lo, hi) = WATCHDOG_RANGE;
    // (A reply timeout short enough for the shortest watchdog.)
    let quick = ["--reply-timeout", "0.005", "--max-missed", "3"];
    let watchdog = |w: f64| {
        let w = format!("{w:?}");
        let mut a = vec!["--watchdog", w.as_str()];
        a.extend(quick);
        hil_run(&a)
    };
    for w in [lo, hi] {
        let (code, err) = watchdog(w);
        // Past the arguments: the bus was opened (and is missing).
        assert_eq!(code, 1, "--watchdog {w:?}: {err}");
        assert!(err.contains("no-such-can9"), "--watchdog {w:?}: {err}");
    }
    let says = format!("must be within [{lo}, {hi}]");
    for w in [lo * (1.0 - 1e-12), hi * (1.0 + 1e-12), 0.0] {
        let (code, err) = watchdog(w);
        assert_eq!(code, 2, "--watchdog {w:?}: {err}");
        assert!(err.contains(&says), "--watchdog {w:?}: {err} lacks {says}");
    }
    let (lo, hi) = NODE_RANGE;
    for n in [lo, hi] {
        let (code, err) = hil_run(&["--node", &n.to_string()]);
        assert_eq!(code, 1, "--node {n}: {err}");
    }
    let says = format!("must be within [{lo}, {hi}]");
    for n in [u32::from(lo) - 1, u32::from(hi) + 1] {
        let (code, err) = hil_run(&["--node", &n.to_string()]);
        assert_eq!(code, 2, "--node {n}: {err}");
        assert!(err.contains(&says), "--node {n}: {err}");
    }
}

#[test]
fn a_missing_interface_is_named_and_nothing_else_happens() {
    let (code, err) = hil_run(&[]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("no-such-can9"), "{err}");
    assert!(!err.contains("IDLE"), "{err}");
}

#[test]
fn every_run_that_started_prints_a_summary() {
    // No driver (the interface does not exist).
    let out = run_with(&["--interface", "no-such-can9"]);
    assert_eq!(out.status.code(), Some(1));
    let s = summary(&out.stdout);
    assert!(s["error"].as_str().unwrap().contains("no-such-can9"), "{s}");
    // The fields of every summary, null where the run never got.
    for k in [
        "firmware", "steps", "end_time", "loop", "frames", "realtime",
    ] {
        assert!(s.get(k).is_some(), "{k}: {s}");
    }
    // A driver that does not answer the hash read.
    let out = run_with(&[
        "--interface",
        "emulated:silent-after=0",
        "--reply-timeout",
        "0.01",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let s = summary(&out.stdout);
    assert!(
        s["error"].as_str().unwrap().contains("protocol_hash"),
        "{s}"
    );
}

#[test]
fn a_failed_connect_leaves_the_csv_as_it_was() {
    let csv = tmp("keep.csv");
    std::fs::write(&csv, "an earlier run\n").unwrap();
    let out = run_with(&[
        "--interface",
        "no-such-can9",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(std::fs::read_to_string(&csv).unwrap(), "an earlier run\n");
    // A file this run would have created is not left behind.
    let new = tmp("new.csv");
    let _ = std::fs::remove_file(&new);
    run_with(&[
        "--interface",
        "no-such-can9",
        "--csv",
        new.to_str().unwrap(),
    ]);
    assert!(!new.exists());
}

/// Waits for `child` at most `limit`; its output and how long it took.
fn wait(mut child: Child, limit: Duration) -> (Option<i32>, String, String, Duration) {
    let t0 = Instant::now();
    loop {
        if let Some(st) = child.try_wait().unwrap() {
            let (mut out, mut err) = (String::new(), String::new());
            child
                .stdout
                .take()
                .unwrap()
                .read_to_string(&mut out)
                .unwrap();
            child
                .stderr
                .take()
                .unwrap()
                .read_to_string(&mut err)
                .unwrap();
            return (st.code(), out, err, t0.elapsed());
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("hil-run did not end within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn kill(child: &Child, sig: i32) {
    // SAFETY: a plain kill(2) on our child's pid.
    assert_eq!(unsafe { libc::kill(child.id() as i32, sig) }, 0);
}

/// A driver that stops answering 0.5 s into the run, with a host that
/// would wait 5 s (1 s timeouts, 5 in a row, a 6 s watchdog).
const SILENT_MID_RUN: [&str; 10] = [
    "--interface",
    "emulated:silent-after=0.5",
    "--watchdog",
    "6",
    "--reply-timeout",
    "1",
    "--max-missed",
    "5",
    "--step",
    "0.005",
];

#[test]
fn a_signal_ends_a_wait_for_replies_at_once() {
    let log = tmp("sigterm.log");
    let mut args = SILENT_MID_RUN.to_vec();
    args.extend(["--can-log", log.to_str().unwrap()]);
    let child = spawn(&args);
    // Half way through a 1 s wait (the driver is silent from 0.5 s: the
    // waits end near 1.5 s and 2.5 s): a host that looked at the signal
    // only between waits would take 0.5 s.
    std::thread::sleep(Duration::from_millis(2000));
    kill(&child, libc::SIGTERM);
    let (code, out, err, took) = wait(child, Duration::from_secs(10));
    assert_eq!(code, Some(143), "{err}");
    assert!(took < Duration::from_millis(300), "took {took:?}: {err}");
    assert!(
        err.contains("interrupted by SIGTERM") && err.contains("the driver was sent to IDLE"),
        "{err}"
    );
    let s = summary(out.as_bytes());
    assert!(
        s["error"]
            .as_str()
            .unwrap()
            .starts_with("interrupted by SIGTERM"),
        "{s}"
    );
    // The log ends with IDLE (RTR on endpoint Idle of firmware 3.1.x).
    let text = std::fs::read_to_string(&log).unwrap();
    assert!(text.lines().count() > 10, "{text}");
}

#[test]
fn a_second_signal_still_gets_idle_the_log_and_the_summary() {
    let log = tmp("sigint2.log");
    let mut args = SILENT_MID_RUN.to_vec();
    args.extend(["--can-log", log.to_str().unwrap()]);
    let child = spawn(&args);
    // Half way through a 1 s wait (the driver is silent from 0.5 s: the
    // waits end near 1.5 s and 2.5 s): a host that looked at the signal
    // only between waits would take 0.5 s.
    std::thread::sleep(Duration::from_millis(2000));
    kill(&child, libc::SIGINT);
    kill(&child, libc::SIGINT);
    let (code, out, err, took) = wait(child, Duration::from_secs(10));
    assert_eq!(code, Some(130), "{err}");
    assert!(took < Duration::from_millis(300), "took {took:?}: {err}");
    assert!(err.contains("the driver was sent to IDLE"), "{err}");
    summary(out.as_bytes());
    assert!(std::fs::read_to_string(&log).unwrap().lines().count() > 10);
}

#[test]
fn a_signal_during_connect_is_not_ignored() {
    // The hash read never answered: 5 reads of 1 s.
    let child = spawn(&[
        "--interface",
        "emulated:silent-after=0",
        "--watchdog",
        "6",
        "--reply-timeout",
        "1",
        "--max-missed",
        "5",
    ]);
    std::thread::sleep(Duration::from_millis(500));
    kill(&child, libc::SIGINT);
    let (code, out, err, took) = wait(child, Duration::from_secs(10));
    assert_eq!(code, Some(130), "{err}");
    assert!(took < Duration::from_millis(300), "took {took:?}: {err}");
    assert!(
        err.contains("interrupted by SIGINT") && err.contains("not even IDLE"),
        "{err}"
    );
    summary(out.as_bytes());
}

/// A run that, left alone, goes on for seconds (the emulated driver
/// answers; 3 s of steps).
const LONG_RUN: [&str; 4] = ["--interface", "emulated", "--t-end", "3"];

#[test]
fn a_signal_at_the_very_start_still_gets_a_summary() {
    // Red team (issue 10): a SIGINT or SIGTERM in the first milliseconds
    // (before the handlers, or while connecting) ended hil-run with no
    // summary. The earliest a signal can come that this program could
    // ever see: sent right after spawn, to a child whose parent left the
    // signals blocked across exec (so it waits, pending, for the program
    // to take it). It must stop the run at once, with the summary and the
    // signal's exit code; it was ignored (blocked for the whole run).
    use std::os::unix::process::CommandExt;
    for (sig, code) in [(libc::SIGTERM, 143), (libc::SIGINT, 130)] {
        for _ in 0..3 {
            let mut c = Command::new(env!("CARGO_BIN_EXE_hil-run"));
            c.args(LONG_RUN)
                .args(LENIENT)
                .stdout(Stdio::piped())
                .stderr(Stdio::piped());
            // SAFETY: between fork and exec only async-signal-safe calls
            // (sigemptyset, sigaddset, sigprocmask) on a local set.
            unsafe {
                c.pre_exec(|| {
                    let mut set: libc::sigset_t = std::mem::zeroed();
                    libc::sigemptyset(&mut set);
                    libc::sigaddset(&mut set, libc::SIGINT);
                    libc::sigaddset(&mut set, libc::SIGTERM);
                    libc::sigprocmask(libc::SIG_BLOCK, &set, std::ptr::null_mut());
                    Ok(())
                });
            }
            let child = c.spawn().expect("hil-run runs");
            kill(&child, sig);
            let (st, out, err, took) = wait(child, Duration::from_secs(20));
            assert_eq!(st, Some(code), "signal {sig}: {err}");
            assert!(took < Duration::from_secs(2), "took {took:?}: {err}");
            let s = summary(out.as_bytes());
            assert!(
                s["error"]
                    .as_str()
                    .unwrap()
                    .starts_with("interrupted by SIG"),
                "{s}"
            );
        }
    }
    // And with nothing blocked, the signal right after spawn and a few
    // milliseconds later: the program either never ran (the signal came
    // while the kernel and the dynamic loader started it, before any of
    // its code: it ended by the signal, having written nothing, opened
    // nothing) or it prints the summary with the signal's exit code.
    // Never a run that started and ended without one.
    use std::os::unix::process::ExitStatusExt;
    let (mut before, mut summarised) = (0, 0);
    for delay_us in [0u64, 0, 200, 500, 1000, 1500, 2000, 3000, 5000] {
        let mut child = spawn(&LONG_RUN.iter().chain(&LENIENT).copied().collect::<Vec<_>>());
        std::thread::sleep(Duration::from_micros(delay_us));
        kill(&child, libc::SIGTERM);
        let st = child.wait().unwrap();
        let (mut out, mut err) = (String::new(), String::new());
        child
            .stdout
            .take()
            .unwrap()
            .read_to_string(&mut out)
            .unwrap();
        child
            .stderr
            .take()
            .unwrap()
            .read_to_string(&mut err)
            .unwrap();
        if st.signal() == Some(libc::SIGTERM) {
            assert!(
                out.is_empty() && err.is_empty(),
                "{delay_us} µs: {out} {err}"
            );
            before += 1;
        } else {
            assert_eq!(st.code(), Some(143), "{delay_us} µs: {err}");
            summary(out.as_bytes());
            summarised += 1;
        }
    }
    eprintln!("{before} ended before the program ran, {summarised} with a summary");
}

#[test]
fn unwritable_outputs_are_errors() {
    let run = |args: &[&str]| {
        let mut a = vec![
            "--interface",
            "emulated",
            "--step",
            "0.005",
            "--t-end",
            "0.5",
        ];
        a.extend(LENIENT);
        a.extend(args);
        run_with(&a)
    };
    for (args, says) in [
        (&["--csv", "/dev/full"][..], "csv: "),
        (&["--can-log", "/dev/full"], "CAN log: "),
    ] {
        let out = run(args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            out.status.code() == Some(3),
            "{args:?}: {:?} {err}",
            out.status
        );
        assert!(
            err.contains(says) && err.contains("No space left"),
            "{args:?}: {err}"
        );
        let s = summary(&out.stdout);
        assert!(s["error"].as_str().unwrap().contains(says), "{args:?}: {s}");
    }
    // stdout itself: a full disk and a closed pipe; no panic (101).
    let out = Command::new(env!("CARGO_BIN_EXE_hil-run"))
        .args([
            "--interface",
            "emulated",
            "--step",
            "0.005",
            "--t-end",
            "0.05",
        ])
        .args(LENIENT)
        .stdout(std::fs::File::create("/dev/full").unwrap())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{err}");
    assert!(err.contains("stdout") && !err.contains("panicked"), "{err}");
    let mut a = vec![
        "--interface",
        "emulated",
        "--step",
        "0.005",
        "--t-end",
        "0.05",
    ];
    a.extend(LENIENT);
    let mut child = spawn(&a);
    drop(child.stdout.take());
    let st = child.wait().unwrap();
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    assert_eq!(st.code(), Some(3), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

fn csv_rows(path: &std::path::Path) -> Vec<Vec<f64>> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect()
}

#[test]
fn torque_mode_writes_the_reference_it_follows() {
    let csv = tmp("torque.csv");
    let mut a = vec![
        "--interface",
        "emulated",
        "--control",
        "torque",
        "--step",
        "0.005",
        "--t-end",
        "0.5",
        "--csv",
        csv.to_str().unwrap(),
    ];
    a.extend(LENIENT);
    let out = run_with(&a);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rows = csv_rows(&csv);
    assert_eq!(rows.len(), 100);
    assert_set_points_are_the_reference_at_the_row_times(&rows);
}

/// Column 6, psi_dot_target, is what the simulation reports under that
/// name at the same time (`wheelbot::sim::Outputs`: the reference the
/// controller tracks at that instant), here the vertical jump's −2t at
/// the row's time: the set-point the host sends at that time for the
/// next step. (It was the one sent at the step's start, one step behind
/// the simulation's: red team, issue 10.)
fn assert_set_points_are_the_reference_at_the_row_times(rows: &[Vec<f64>]) {
    use wheelbot::control::{Profile, Reference};
    let reference = Reference::Profile(Profile::VerticalJump);
    assert!(!rows.is_empty());
    for r in rows {
        assert_eq!(r[6], reference.value(r[0], 0.0), "row {r:?}");
    }
}

#[test]
fn velocity_mode_writes_the_set_point_at_the_rows_time() {
    let csv = tmp("velocity.csv");
    let mut a = vec![
        "--interface",
        "emulated",
        "--step",
        "0.005",
        "--t-end",
        "0.1",
        "--csv",
        csv.to_str().unwrap(),
    ];
    a.extend(LENIENT);
    let out = run_with(&a);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rows = csv_rows(&csv);
    assert_eq!(rows.len(), 20);
    assert_set_points_are_the_reference_at_the_row_times(&rows);
}

#[test]
fn the_summary_counts_the_steps_the_csv_has() {
    // A run that ends at t-end, and one that ends on a fault.
    let csv = tmp("steps.csv");
    let mut a = vec![
        "--interface",
        "emulated",
        "--step",
        "0.005",
        "--t-end",
        "0.05",
        "--csv",
        csv.to_str().unwrap(),
    ];
    a.extend(LENIENT);
    let out = run_with(&a);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    let s = summary(&out.stdout);
    assert_eq!(s["steps"], 10);
    assert_eq!(s["end_time"], 0.05);
    assert_eq!(csv_rows(&csv).len(), 10);
    // The process stopped for 80 ms mid-run: the step wakes 80 ms late,
    // beyond the 20 ms bound, and ends the run (its figures count in the
    // loop statistics, not as a step done).
    let mut child = Command::new(env!("CARGO_BIN_EXE_hil-run"))
        .args([
            "--interface",
            "emulated",
            "--step",
            "0.005",
            "--watchdog",
            "1",
            "--reply-timeout",
            "0.1",
            "--max-missed",
            "5",
            "--max-lateness",
            "0.02",
            "--csv",
            csv.to_str().unwrap(),
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // (Well into the loop: connect takes a few hundred ms on this loaded
    // machine.)
    std::thread::sleep(Duration::from_millis(1500));
    kill(&child, libc::SIGSTOP);
    std::thread::sleep(Duration::from_millis(80));
    kill(&child, libc::SIGCONT);
    let st = child.wait().unwrap();
    let mut out = Vec::new();
    child.stdout.take().unwrap().read_to_end(&mut out).unwrap();
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    assert_eq!(
        st.code(),
        Some(1),
        "{err} {}",
        String::from_utf8_lossy(&out)
    );
    assert!(err.contains("fell behind"), "{err}");
    let s = summary(&out);
    assert_eq!(
        s["steps"].as_u64().unwrap() as usize,
        csv_rows(&csv).len(),
        "{s}"
    );
}

/// Red team: with standard output closed (`>&-`) the summary was lost and
/// the run exited 0 (and the next file opened would have taken the
/// descriptor, the CSV getting the summary).
#[test]
fn a_closed_stdout_is_reported_and_no_file_takes_its_place() {
    let csv = tmp("closed-stdout.csv");
    let log = tmp("closed-stdout.log");
    let o = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "exec {} --interface emulated --t-end 0.05 --csv {} --can-log {} >&-",
            env!("CARGO_BIN_EXE_hil-run"),
            csv.display(),
            log.display()
        ))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(err.contains("standard output is closed"), "{err}");
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.starts_with("time,"), "the CSV is a CSV: {text:.80}");
    assert!(!text.contains("\"error\""), "no summary in the CSV");
    let log_text = std::fs::read_to_string(&log).unwrap();
    assert!(!log_text.contains("\"error\""), "no summary in the CAN log");
}
