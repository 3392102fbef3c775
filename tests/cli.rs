//! `wheelbot simulate` end to end: files written, exact event rows, the
//! summary, a user's reference file, and clear errors for bad input.

use std::process::Command;

fn wheelbot(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_wheelbot"))
        .args(args)
        .output()
        .unwrap()
}

fn csv(path: &std::path::Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    (
        header,
        lines
            .map(|l| l.split(',').map(String::from).collect())
            .collect(),
    )
}

#[test]
fn vertical_jump_writes_csv_plot_and_summary() {
    let dir = tempfile::tempdir().unwrap();
    let (out, plot, sum) = (
        dir.path().join("r.csv"),
        dir.path().join("r.svg"),
        dir.path().join("s.json"),
    );
    // The paper's model: the run ends at the first landing.
    let o = wheelbot(&[
        "simulate",
        "--reference",
        "vertical-jump",
        "--set",
        "contact_model=0",
        "--out",
        out.to_str().unwrap(),
        "--plot",
        plot.to_str().unwrap(),
        "--summary-json",
        sum.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&sum).unwrap()).unwrap();
    for k in [
        "liftoff_time",
        "landing_time",
        "landing_x",
        "apex_y",
        "apex_body_lengths",
        "jumps",
        "end_time",
    ] {
        assert!(s.get(k).is_some(), "summary lacks {k}");
    }
    let (lo, land) = (
        s["liftoff_time"].as_f64().unwrap(),
        s["landing_time"].as_f64().unwrap(),
    );
    // The jump is after the swing starts at 5.2 s, and short.
    assert!(lo > 5.2 && land > lo && land - lo < 0.5);
    assert_eq!(s["end_time"].as_f64().unwrap(), land);
    assert_eq!(s["jumps"], 1);
    let r = 0.076;
    assert!(
        (s["apex_body_lengths"].as_f64().unwrap() - s["apex_y"].as_f64().unwrap() / (2.0 * r))
            .abs()
            < 1e-15
    );

    let (header, rows) = csv(&out);
    assert_eq!(header[0], "time");
    for name in [
        "x",
        "y",
        "phi",
        "theta",
        "psi",
        "x_dot",
        "y_dot",
        "phi_dot",
        "theta_dot",
        "psi_dot",
        "x_com",
        "y_com",
        "tau",
        "I_q",
        "lambda_1",
        "lambda_2",
        "phase",
        "jumps",
        "energy",
        "motor_work",
        "event",
    ] {
        assert!(header.iter().any(|h| h == name), "CSV lacks {name}");
    }
    let col = |n: &str| header.iter().position(|h| h == n).unwrap();
    let ev: Vec<&Vec<String>> = rows
        .iter()
        .filter(|r| !r[col("event")].is_empty())
        .collect();
    assert_eq!(ev.first().unwrap()[col("event")], "liftoff");
    assert_eq!(ev.last().unwrap()[col("event")], "landing");
    assert_eq!(ev[0][0].parse::<f64>().unwrap(), lo);
    assert_eq!(rows.last().unwrap()[0].parse::<f64>().unwrap(), land);
    // Grid rows every millisecond, in time order with the event rows.
    let times: Vec<f64> = rows.iter().map(|r| r[0].parse().unwrap()).collect();
    assert!(times.windows(2).all(|w| w[0] <= w[1]));
    let grid = rows.iter().filter(|r| r[col("event")].is_empty()).count();
    assert_eq!(grid, (land * 1000.0).floor() as usize + 1);
    let svg = std::fs::read_to_string(&plot).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("normal reaction") && svg.contains("paths"));
}

#[test]
fn summary_to_stdout_and_set_changes_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r.csv");
    let run = |extra: &[&str]| {
        let mut a = vec![
            "simulate",
            "--out",
            out.to_str().unwrap(),
            "--summary-json",
            "-",
        ];
        a.extend_from_slice(extra);
        let o = wheelbot(&a);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()
    };
    let base = run(&[]);
    // A stronger motor jumps higher.
    let strong = run(&["--set", "tau_max=0.6"]);
    assert!(strong["apex_y"].as_f64() > base["apex_y"].as_f64());
    let horizontal = run(&["--reference", "horizontal-jump"]);
    assert!(horizontal["liftoff_time"].as_f64().unwrap() < 4.75);
}

#[test]
fn reference_file_reproduces_the_built_in_profile() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("ref.csv");
    std::fs::write(
        &f,
        "time,psi_dot_ref\n0,0\n5,-10\n5,-40\n5.2,-40\n5.2,200\n",
    )
    .unwrap();
    let get = |extra: &[&str]| {
        let mut a: Vec<String> = vec![
            "simulate".into(),
            "--out".into(),
            dir.path().join("x.csv").to_str().unwrap().to_string(),
            "--summary-json".into(),
            "-".into(),
        ];
        a.extend(extra.iter().map(|s| s.to_string()));
        let a: Vec<&str> = a.iter().map(|s| s.as_str()).collect();
        let o = wheelbot(&a);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()
    };
    let a = get(&[]);
    let b = get(&["--reference-file", f.to_str().unwrap()]);
    let d = (a["liftoff_time"].as_f64().unwrap() - b["liftoff_time"].as_f64().unwrap()).abs();
    assert!(d < 1e-9, "lift-off differs by {d}");
}

#[test]
fn bad_values_and_files_get_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("never.csv");
    let o_arg = out.to_str().unwrap();
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "0,0\n2,1\n1,1\n").unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--set", "l_p=0.2"], "l_p"),
        (vec!["--set", "m_p=-1"], "m_p"),
        (vec!["--set", "rtol=0"], "rtol"),
        (vec!["--set", "nope=1"], "unknown parameter `nope`"),
        // Red team (issue 10): the driver's observer at 1e-300 rad/s never
        // tracks (the loop runs open); below its minimum it is refused.
        (
            vec!["--set", "observer_bw=1e-300"],
            "parameter `observer_bw`",
        ),
        (vec!["--set", "observer_bw=9.99"], "parameter `observer_bw`"),
        (vec!["--set", "g"], "NAME=VALUE"),
        (vec!["--set", "g=abc"], "not a number"),
        (vec!["--reference-file", bad.to_str().unwrap()], "line 3"),
        (
            vec!["--reference-file", "/nonexistent/ref.csv"],
            "/nonexistent/ref.csv",
        ),
        (vec!["--dt", "0"], "output interval"),
    ];
    for (extra, needle) in cases {
        let mut a = vec!["simulate", "--out", o_arg];
        a.extend_from_slice(&extra);
        let o = wheelbot(&a);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{extra:?} should fail");
        assert!(err.contains(needle), "{extra:?}: `{err}` lacks `{needle}`");
        assert!(!out.exists(), "{extra:?} wrote output");
    }
}

/// Runs `wheelbot` with a deadline: a regression that hangs fails the
/// test (the child is killed) instead of hanging the suite.
fn wheelbot_within(args: &[&str], secs: u64) -> std::process::Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_wheelbot"))
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed().as_secs() > secs {
            let _ = child.kill();
            let _ = child.wait();
            panic!("wheelbot {args:?} did not return within {secs} s");
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    child.wait_with_output().unwrap()
}

/// Red team: a reference file that is a FIFO blocked forever, /dev/zero
/// read forever; a table whose slope overflows and one with a second
/// header line were accepted. Each is refused at once, naming the file
/// (and the line at fault), and nothing is written.
#[test]
fn unreadable_and_overflowing_reference_files_are_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("never.csv");
    let fifo = dir.path().join("fifo.csv");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let steep = dir.path().join("steep.csv");
    std::fs::write(&steep, "time,psi_dot_ref\n0,-100\n5e-324,100\n").unwrap();
    let headers = dir.path().join("headers.csv");
    std::fs::write(&headers, "time,psi_dot_ref\nt,v\n0,0\n1,1\n").unwrap();
    for (file, needle) in [
        (fifo.to_str().unwrap(), "not a regular file"),
        ("/dev/zero", "not a regular file"),
        (steep.to_str().unwrap(), "line 3"),
        (headers.to_str().unwrap(), "line 2"),
    ] {
        let o = wheelbot_within(
            &[
                "simulate",
                "--reference-file",
                file,
                "--out",
                out.to_str().unwrap(),
            ],
            60,
        );
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{file}: {err}");
        assert!(
            err.contains(file) && err.contains(needle),
            "{file}: `{err}` lacks `{needle}`"
        );
        assert!(!out.exists(), "{file}: wrote output");
    }
}

#[test]
fn compare_sets_a_run_against_the_driver_loop_simulation() {
    let dir = tempfile::tempdir().unwrap();
    let (run, plot) = (dir.path().join("run.csv"), dir.path().join("c.svg"));
    // A "HIL run" that is the simulation itself (same reference, same
    // control_mode = 2): compare must find no difference and the same
    // lift-off, whatever grid (the CSV has exact event rows) it reads.
    let o = wheelbot(&[
        "simulate",
        "--reference",
        "vertical-jump",
        "--set",
        "contact_model=0",
        "--set",
        "control_mode=2",
        "--out",
        run.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = wheelbot(&[
        "compare",
        "--hil",
        run.to_str().unwrap(),
        "--set",
        "contact_model=0",
        "--plot",
        plot.to_str().unwrap(),
        "--summary-json",
        "-",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let num = |k: &str| s[k].as_f64().unwrap_or_else(|| panic!("{k}: {s}"));
    // The CSV's values are printed with enough digits to read back the
    // same f64s, and the trajectory does not depend on the grid.
    assert!(num("max_abs_psi_dot") < 1e-6, "{s}");
    assert!(num("max_abs_i_q") < 1e-6, "{s}");
    assert!(num("liftoff_difference").abs() < 1e-9, "{s}");
    assert!(std::fs::metadata(&plot).unwrap().len() > 1000);
    // A file without the columns is refused by name.
    std::fs::write(&run, "time,psi_dot\n0,0\n").unwrap();
    let o = wheelbot(&["compare", "--hil", run.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("`I_q`"));
}

/// Asserts that `simulate` with `extra` exits 2 within a few seconds,
/// before writing its `--out`, with a message holding every `needle`.
fn simulate_refused(extra: &[&str], needles: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("never.csv");
    let mut a = vec!["simulate", "--out", out.to_str().unwrap()];
    a.extend_from_slice(extra);
    let o = wheelbot_within(&a, 20);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{extra:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "{extra:?}: `{err}` lacks `{n}`");
    }
    assert!(!err.contains("panicked"), "{extra:?}: {err}");
    assert!(!out.exists(), "{extra:?} wrote output");
}

/// Red team (issue 11, A and B): `--dt 1e-300`, `--dt 1e-9 --t-end 0.01`
/// and `--t-end 1e308` kept rows until memory ran out; `--dt` longer than
/// `--t-end` gave an empty run with exit 0. Each is refused at once,
/// naming the option and its bound.
#[test]
fn time_grids_too_long_too_fine_or_empty_are_refused() {
    simulate_refused(&["--dt", "1e-300"], &["--dt", "rows"]);
    simulate_refused(&["--dt", "1e-9", "--t-end", "0.01"], &["--dt", "rows"]);
    simulate_refused(&["--t-end", "1e308"], &["--t-end", "10000"]);
    simulate_refused(
        &["--t-end", "1e308", "--dt", "1e300"],
        &["--t-end", "10000"],
    );
    simulate_refused(&["--dt", "1e10"], &["--dt", "--t-end"]);
    simulate_refused(&["--dt", "2", "--t-end", "1"], &["--dt", "--t-end"]);
}

/// Red team (issue 11, E): two outputs of one run could be one file
/// (`--out same.csv --plot same.csv`; the plot's `<name>_jumps.svg` as
/// `--out`), the later write silently replacing the earlier. Refused before
/// anything is written, naming both options; an existing file is kept.
#[test]
fn outputs_of_one_run_that_are_one_file_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let p = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
    std::fs::create_dir(dir.path().join("sub")).unwrap();
    std::fs::write(dir.path().join("kept.csv"), "keep").unwrap();
    let cases: Vec<(Vec<String>, [&str; 2])> = vec![
        (
            vec![
                "--out".into(),
                p("same.csv"),
                "--plot".into(),
                p("same.csv"),
            ],
            ["--out", "--plot"],
        ),
        (
            vec![
                "--out".into(),
                p("same.csv"),
                "--summary-json".into(),
                p("same.csv"),
            ],
            ["--out", "--summary-json"],
        ),
        (
            vec![
                "--out".into(),
                p("same.csv"),
                "--animate".into(),
                p("same.csv"),
            ],
            ["--out", "--animate"],
        ),
        (
            vec![
                "--plot".into(),
                p("p.svg"),
                "--out".into(),
                p("p_jumps.svg"),
            ],
            ["--out", "--plot"],
        ),
        // The same file by another path: canonical paths are compared.
        (
            vec![
                "--out".into(),
                p("kept.csv"),
                "--summary-json".into(),
                p("sub/../kept.csv"),
            ],
            ["--out", "--summary-json"],
        ),
        (
            vec![
                "--out".into(),
                p("sub/../new.csv"),
                "--plot".into(),
                p("new.csv"),
            ],
            ["--out", "--plot"],
        ),
    ];
    for (extra, names) in cases {
        let mut a = vec!["simulate", "--set", "contact_model=0"];
        a.extend(extra.iter().map(String::as_str));
        let o = wheelbot_within(&a, 20);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {err}");
        assert!(err.contains("same file"), "{extra:?}: {err}");
        for n in names {
            assert!(err.contains(n), "{extra:?}: `{err}` lacks `{n}`");
        }
        let mut left: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        left.sort();
        assert_eq!(left, ["kept.csv", "sub"], "{extra:?} wrote a file");
        assert_eq!(
            std::fs::read_to_string(dir.path().join("kept.csv")).unwrap(),
            "keep"
        );
    }
}

/// Runs `simulate --summary-json -` with `stdout` as its standard output;
/// `close` drops the reading end of a pipe at once (a reader gone).
fn summary_to(stdout: std::process::Stdio, close: bool) -> std::process::Output {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r.csv");
    let mut child = Command::new(env!("CARGO_BIN_EXE_wheelbot"))
        .args([
            "simulate",
            "--set",
            "contact_model=0",
            "--summary-json",
            "-",
            "--out",
            out.to_str().unwrap(),
        ])
        .stdout(stdout)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    if close {
        drop(child.stdout.take());
    }
    let t0 = std::time::Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed().as_secs() > 20 {
            let _ = child.kill();
            panic!("simulate did not return within 20 s");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

/// Red team (issue 11, F): `--summary-json -` into a closed pipe (`| head
/// -c 10`) or a full device panicked (exit 101, a backtrace hint). It is
/// one line naming standard output, and exit 3.
#[test]
fn a_closed_or_full_stdout_is_an_error_not_a_panic() {
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap();
    for (stdout, close) in [
        (std::process::Stdio::piped(), true),
        (std::process::Stdio::from(full), false),
    ] {
        let o = summary_to(stdout, close);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(3), "{err}");
        assert!(!err.contains("panicked"), "{err}");
        // One line says it (after the run's figures and the files written).
        let last = err.trim_end().lines().last().unwrap_or_default();
        assert!(last.contains("stdout"), "{err}");
        assert_eq!(err.matches("stdout").count(), 1, "{err}");
    }
}

/// Red team (issue 11, K and L): `--set reference=1` silently ran another
/// reference than `--reference` said, and of a parameter set twice the
/// last won. Both are refused, pointing to the right option.
#[test]
fn the_reference_from_set_and_a_parameter_set_twice_are_refused() {
    simulate_refused(
        &["--reference", "horizontal-jump", "--set", "reference=1"],
        &["--set reference", "--reference"],
    );
    simulate_refused(
        &["--set", "reference=2"],
        &["--set reference", "--reference"],
    );
    simulate_refused(
        &["--set", "mu=0.6", "--set", "mu=0.3"],
        &["--set mu", "twice"],
    );
}

/// Red team: with standard output closed, `--summary-json -` would be
/// written into the next file opened (`--out`'s CSV took descriptor 1).
#[test]
fn a_closed_stdout_is_reported_and_the_csv_stays_a_csv() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("run.csv");
    let o = std::process::Command::new("sh")
        .arg("-c")
        .arg(format!(
            "exec {} simulate --t-end 0.05 --out {} --summary-json - >&-",
            env!("CARGO_BIN_EXE_wheelbot"),
            csv.display()
        ))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(err.contains("standard output is closed"), "{err}");
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(
        text.starts_with("time,") && !text.contains("\"liftoff"),
        "{text:.200}"
    );
}

/// Red team, third round: `--out` naming the `--reference-file` replaced
/// the user's table with the run's CSV.
#[test]
fn no_output_may_overwrite_the_reference_file() {
    let dir = tempfile::tempdir().unwrap();
    let table = dir.path().join("r.csv");
    std::fs::write(&table, "0,0\n1,-30\n2,200\n").unwrap();
    for opt in ["--out", "--summary-json", "--plot"] {
        let o = Command::new(env!("CARGO_BIN_EXE_wheelbot"))
            .args([
                "simulate",
                "--reference-file",
                table.to_str().unwrap(),
                "--t-end",
                "2",
            ])
            .args([opt, table.to_str().unwrap()])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{opt}: {err}");
        assert!(err.contains("same file"), "{opt}: {err}");
        assert_eq!(
            std::fs::read_to_string(&table).unwrap(),
            "0,0\n1,-30\n2,200\n"
        );
    }
}
