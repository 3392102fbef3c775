//! The jump designer's commands end to end: a sweep's rows are the figures
//! of single `simulate` runs of the same parameters, a Latin hypercube is
//! seeded, and `optimize`'s best reference replays through `simulate
//! --reference-file` to the same flights.

use std::path::Path;
use std::process::Command;

fn wheelbot(args: &[&str]) -> std::process::Output {
    let o = Command::new(env!("CARGO_BIN_EXE_wheelbot"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "wheelbot {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn rows(p: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(p).unwrap();
    let mut l = text.lines();
    let h = l.next().unwrap().split(',').map(String::from).collect();
    (h, l.map(cells).collect())
}

/// The cells of a CSV line; a quoted cell (an error message) may hold commas.
fn cells(line: &str) -> Vec<String> {
    let (mut out, mut cur, mut quoted) = (Vec::new(), String::new(), false);
    for c in line.chars() {
        match c {
            '"' => quoted = !quoted,
            ',' if !quoted => out.push(std::mem::take(&mut cur)),
            _ => cur.push(c),
        }
    }
    out.push(cur);
    out
}

/// The sweep's figures, recomputed here from a `simulate` summary JSON.
fn figures_of(s: &serde_json::Value) -> Vec<(&'static str, Option<f64>)> {
    let f = |k: &str| s[k].as_f64();
    let flights = s["flights"].as_array().unwrap();
    let dists: Vec<f64> = flights
        .iter()
        .filter_map(|f| f["distance_body_lengths"].as_f64())
        .collect();
    vec![
        ("liftoff_time", f("liftoff_time")),
        ("landing_time", f("landing_time")),
        ("landing_x", f("landing_x")),
        ("apex_y", f("apex_y")),
        ("apex_body_lengths", f("apex_body_lengths")),
        ("jumps", f("jumps")),
        ("landings", f("landings")),
        ("max_apex_body_lengths", f("max_apex_body_lengths")),
        (
            "first_distance_body_lengths",
            flights
                .first()
                .and_then(|f| f["distance_body_lengths"].as_f64()),
        ),
        // Missing without a landed flight.
        (
            "total_distance_body_lengths",
            dists.iter().copied().reduce(|a, b| a + b),
        ),
        ("end_time", f("end_time")),
    ]
}

#[test]
fn sweep_rows_equal_single_simulate_runs() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("sweep.csv");
    let svg = d.path().join("sweep.svg");
    wheelbot(&[
        "sweep",
        "--vary",
        "mu=0.3:0.9:2",
        "--vary",
        "m_p=0.11:0.14:2",
        "--set",
        "e_n=0.4",
        "--reference",
        "horizontal-jump",
        "--threads",
        "2",
        "--out",
        out.to_str().unwrap(),
        "--plot",
        svg.to_str().unwrap(),
    ]);
    assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
    let (h, rs) = rows(&out);
    assert_eq!(rs.len(), 4);
    let col = |name: &str| h.iter().position(|c| c == name).unwrap();
    for r in &rs {
        let (mu, m_p) = (&r[col("mu")], &r[col("m_p")]);
        let sum = d.path().join("s.json");
        wheelbot(&[
            "simulate",
            "--reference",
            "horizontal-jump",
            "--set",
            "e_n=0.4",
            "--set",
            &format!("mu={mu}"),
            "--set",
            &format!("m_p={m_p}"),
            "--out",
            d.path().join("run.csv").to_str().unwrap(),
            "--summary-json",
            sum.to_str().unwrap(),
        ]);
        for (name, v) in figures_of(&json(&sum)) {
            let cell = &r[col(name)];
            let got = if cell.is_empty() {
                None
            } else {
                Some(cell.parse::<f64>().unwrap())
            };
            assert_eq!(got, v, "{name} at mu={mu}, m_p={m_p}");
        }
        assert_eq!(r[col("error")], "");
    }
}

/// A sweep's rows need only each run's summary, which the output grid
/// does not change: the same file at any `--dt` (the runs compute no
/// output at the grid points), in both contact models.
#[test]
fn sweep_rows_do_not_depend_on_the_output_interval() {
    let d = tempfile::tempdir().unwrap();
    for model in ["contact_model=0", "contact_model=1"] {
        let at = |dt: &str| {
            let out = d.path().join(format!("sweep-{model}-{dt}.csv"));
            wheelbot(&[
                "sweep",
                "--vary",
                "mu=0.2:0.8:2",
                "--vary",
                "e_n=0.1:0.7:2",
                "--set",
                model,
                "--dt",
                dt,
                "--out",
                out.to_str().unwrap(),
            ]);
            std::fs::read_to_string(out).unwrap()
        };
        let default = at("1e-3");
        assert_eq!(default.lines().count(), 5);
        for dt in ["1e-4", "0.01", "0.37", "8"] {
            assert_eq!(at(dt), default, "{model} at --dt {dt}");
        }
    }
}

#[test]
fn latin_hypercube_sweeps_are_seeded() {
    let d = tempfile::tempdir().unwrap();
    let run = |seed: &str, name: &str| {
        let out = d.path().join(name);
        wheelbot(&[
            "sweep",
            "--vary",
            "mu=0.2:1.0",
            "--vary",
            "e_n=0.2:0.8",
            "--lhs",
            "6",
            "--seed",
            seed,
            "--t-end",
            "6",
            "--out",
            out.to_str().unwrap(),
        ]);
        std::fs::read_to_string(out).unwrap()
    };
    let (a, b, c) = (run("4", "a.csv"), run("4", "b.csv"), run("5", "c.csv"));
    assert_eq!(a, b);
    assert_ne!(a, c);
    assert_eq!(a.lines().count(), 7);
}

#[test]
fn optimized_reference_replays_to_the_same_flights() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("opt");
    wheelbot(&[
        "optimize",
        "--objective",
        "total-distance",
        "--generations",
        "3",
        "--population",
        "6",
        "--set",
        "mu=0.6",
        "--out-dir",
        dir.to_str().unwrap(),
    ]);
    for f in [
        "best_reference.csv",
        "convergence.csv",
        "best_run.csv",
        "best.svg",
        "best.html",
    ] {
        assert!(dir.join(f).exists(), "{f}");
    }
    let s = json(&dir.join("summary.json"));
    let sum = d.path().join("replay.json");
    wheelbot(&[
        "simulate",
        "--reference-file",
        dir.join("best_reference.csv").to_str().unwrap(),
        "--set",
        "mu=0.6",
        "--out",
        d.path().join("r.csv").to_str().unwrap(),
        "--summary-json",
        sum.to_str().unwrap(),
    ]);
    let replay = json(&sum);
    assert_eq!(replay["flights"], s["best_run"]["flights"]);
    let total: f64 = replay["flights"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|f| f["distance_body_lengths"].as_f64())
        .sum();
    assert_eq!(total.abs(), s["value_body_lengths"].as_f64().unwrap());
    // Three generations' lines and a header.
    assert_eq!(
        std::fs::read_to_string(dir.join("convergence.csv"))
            .unwrap()
            .lines()
            .count(),
        4
    );
    // The run flies: its score is the objective, in the log and the summary.
    let last = last_row(&dir.join("convergence.csv"));
    let score = s["score"].as_f64().unwrap();
    assert_eq!(num(&last["best_so_far_score"]).to_bits(), score.to_bits());
    assert_eq!(score, s["value_body_lengths"].as_f64().unwrap());
}

/// Red team: a sweep of 1e6 × 1e6 runs planned all its rows before the
/// first run and took the machine's memory; `--psi-dot-max 1e308`
/// panicked. Both are refused with a message, exit 2.
#[test]
fn absurd_sweeps_and_limits_are_refused_before_anything_runs() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s.csv");
    for args in [
        vec![
            "sweep",
            "--vary",
            "mu=0.2:1.0:1000000",
            "--vary",
            "e_n=0:1:1000000",
            "--out",
            out.to_str().unwrap(),
        ],
        vec![
            "sweep",
            "--vary",
            "mu=0.2:1.0",
            "--lhs",
            "1000000000000",
            "--out",
            out.to_str().unwrap(),
        ],
        vec![
            "optimize",
            "--psi-dot-max",
            "1e308",
            "--out-dir",
            dir.path().to_str().unwrap(),
        ],
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_wheelbot"))
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
    assert!(!out.exists());
}

/// Red team: a free 50-knot table met a contact state where the slip
/// direction contradicted the contact point's motion (a crossing unseen
/// between samples), and the whole search stopped with an error. The
/// slip now follows the point's motion, and the search ends normally.
#[test]
fn a_many_knot_search_runs_to_its_end() {
    let dir = tempfile::tempdir().unwrap();
    wheelbot(&[
        "optimize",
        "--family",
        "knots",
        "--knots",
        "50",
        "--generations",
        "2",
        "--population",
        "8",
        "--seed",
        "1",
        "--out-dir",
        dir.path().to_str().unwrap(),
    ]);
    assert!(dir.path().join("summary.json").exists());
}

/// Runs `wheelbot` without requiring success.
fn wheelbot_any(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_wheelbot"))
        .args(args)
        .output()
        .unwrap()
}

/// Asserts that `args` exit 2 before writing `out`, with a message that
/// contains every one of `needles`.
fn refused(args: &[&str], out: &Path, needles: &[&str]) {
    let o = wheelbot_any(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: `{err}` lacks `{n}`");
    }
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    assert!(!out.exists(), "{args:?} wrote {}", out.display());
}

/// Red team: `--vary mu=... --vary mu=...` was accepted (the second
/// silently won); so was a `--set` of a varied parameter.
#[test]
fn a_parameter_varied_twice_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("s.csv");
    let o = out.to_str().unwrap();
    refused(
        &[
            "sweep",
            "--vary",
            "mu=0.2:0.4:2",
            "--vary",
            "mu=0.5:0.6:2",
            "--out",
            o,
        ],
        &out,
        &["--vary", "mu", "more than once"],
    );
    refused(
        &[
            "sweep",
            "--vary",
            "mu=0.2:0.4:2",
            "--set",
            "mu=0.5",
            "--out",
            o,
        ],
        &out,
        &["--set mu", "--vary"],
    );
}

/// Red team: an LHS over an Integer parameter aborted the sweep, an
/// out-of-range grid aborted it, with messages about `--set`; a
/// non-integer grid value of an Integer parameter became an error row.
/// Anything the arguments decide is refused before any run (exit 2, the
/// argument named); a Latin hypercube never samples an Integer parameter.
#[test]
fn sweep_arguments_that_cannot_apply_are_refused_before_any_run() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("s.csv");
    let o = out.to_str().unwrap();
    let cases: [(&[&str], &str); 7] = [
        (
            &["--vary", "contact_model=0:1", "--lhs", "4"],
            "--vary contact_model=0:1",
        ),
        (
            &[
                "--vary",
                "mu=0.2:1",
                "--vary",
                "max_steps=10:1000",
                "--lhs",
                "4",
            ],
            "--vary max_steps=10:1000",
        ),
        (&["--vary", "mu=-1:1:3"], "--vary mu=-1:1:3"),
        (&["--vary", "e_n=0.5:1.5:3"], "--vary e_n=0.5:1.5:3"),
        (
            &["--vary", "contact_model=0:1:3"],
            "--vary contact_model=0:1:3",
        ),
        (
            &["--vary", "control_mode=0:5:6"],
            "--vary control_mode=0:5:6",
        ),
        // l_p must stay below R (0.076 m): the last grid value is not.
        (&["--vary", "l_p=0.05:0.1:3"], "--vary l_p=0.05:0.1:3"),
    ];
    for (extra, needle) in cases {
        let mut a = vec!["sweep", "--out", o];
        a.extend_from_slice(extra);
        refused(&a, &out, &[needle]);
    }
}

/// A run that fails for physics reasons (here the step size underflows:
/// k_p = 1e3 on a 1e-9 kg pendulum is too stiff) is a row with an error;
/// the other rows are run and the sweep succeeds.
#[test]
fn a_failing_run_is_an_error_row_and_the_sweep_goes_on() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("s.csv");
    wheelbot(&[
        "sweep",
        "--vary",
        "m_p=1e-9:0.12:2",
        "--vary",
        "mu=0.4:0.8:2",
        "--set",
        "k_p=1e3",
        "--t-end",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    let (h, rs) = rows(&out);
    let col = |name: &str| h.iter().position(|c| c == name).unwrap();
    assert_eq!(rs.len(), 4);
    for r in &rs {
        let failed = !r[col("error")].is_empty();
        assert_eq!(failed, num(&r[col("m_p")]) == 1e-9, "{r:?}");
        assert_eq!(r[col("end_time")].is_empty(), failed, "{r:?}");
    }
}

/// The last line of a CSV as a map from the header's names.
fn last_row(p: &Path) -> std::collections::HashMap<String, String> {
    let (h, rs) = rows(p);
    h.into_iter().zip(rs.last().unwrap().clone()).collect()
}

fn num(s: &str) -> f64 {
    s.parse().unwrap()
}

/// Red team: `--generations 0` ran one generation. It is refused.
#[test]
fn zero_generations_are_refused() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("opt");
    refused(
        &[
            "optimize",
            "--generations",
            "0",
            "--out-dir",
            dir.to_str().unwrap(),
        ],
        &dir,
        &["--generations"],
    );
}

/// Red team: the baseline (the paper's vertical jump) ignored
/// `--psi-dot-max`, so the improvement was against a reference that broke
/// the limit. The baseline is the paper's profile under the same limit:
/// what `simulate` gives for the vertical jump clamped to ±100 rad/s.
#[test]
fn the_baseline_obeys_the_speed_limit() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("opt");
    wheelbot(&[
        "optimize",
        "--psi-dot-max",
        "100",
        "--generations",
        "1",
        "--population",
        "4",
        "--out-dir",
        dir.to_str().unwrap(),
    ]);
    let s = json(&dir.join("summary.json"));
    // The paper's vertical jump (-2t to 5 s, -40 to 5.2 s, then 200 rad/s)
    // with every value clamped to the limit.
    let clamped = d.path().join("clamped.csv");
    std::fs::write(&clamped, "0,0\n5,-10\n5,-40\n5.2,-40\n5.2,100\n").unwrap();
    let sum = d.path().join("c.json");
    wheelbot(&[
        "simulate",
        "--reference-file",
        clamped.to_str().unwrap(),
        "--out",
        d.path().join("c.csv").to_str().unwrap(),
        "--summary-json",
        sum.to_str().unwrap(),
    ]);
    let want = json(&sum)["apex_body_lengths"].as_f64().unwrap();
    let base = s["paper_vertical_value_body_lengths"].as_f64().unwrap();
    assert!(
        (base - want).abs() <= 1e-9 * want,
        "baseline {base}, clamped profile {want}"
    );
    let value = s["value_body_lengths"].as_f64().unwrap();
    let imp = s["improvement_body_lengths"].as_f64().unwrap();
    assert!(
        (imp - (value - base)).abs() < 1e-12,
        "{imp} vs {value} - {base}"
    );
}

/// Red team: convergence.csv's best values included the box penalty (and
/// the no-lift-off surrogate), the summary's did not. Both report the same
/// score, named in the header; without a lift-off the objective's value
/// and every flight figure are null, never a 0 that reads like a result.
#[test]
fn the_log_and_the_summary_report_the_same_best_and_a_run_without_flight_has_no_value() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("opt");
    // A motor this weak never lifts the robot off.
    wheelbot(&[
        "optimize",
        "--set",
        "tau_max=0.001",
        "--generations",
        "2",
        "--population",
        "4",
        "--t-end",
        "6",
        "--out-dir",
        dir.to_str().unwrap(),
    ]);
    let s = json(&dir.join("summary.json"));
    let last = last_row(&dir.join("convergence.csv"));
    let score = s["score"].as_f64().unwrap();
    assert_eq!(num(&last["best_so_far_score"]).to_bits(), score.to_bits());
    assert!(
        (-1.0..=0.0).contains(&score),
        "the lift-off surrogate: {score}"
    );
    assert!(s["best_run"]["liftoff_time"].is_null());
    for k in [
        "value_body_lengths",
        "paper_vertical_value_body_lengths",
        "improvement_body_lengths",
        "improvement_ratio",
    ] {
        assert!(s[k].is_null(), "{k} = {}", s[k]);
    }
}

/// Red team: a run without a landed flight reported 0 for its total
/// distance, like a real 0. Its flight figures are empty cells.
#[test]
fn a_sweep_row_without_flight_has_empty_flight_figures() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("s.csv");
    wheelbot(&[
        "sweep",
        "--vary",
        "tau_max=0.001:0.002:2",
        "--t-end",
        "6",
        "--out",
        out.to_str().unwrap(),
    ]);
    let (h, rs) = rows(&out);
    let col = |name: &str| h.iter().position(|c| c == name).unwrap();
    for r in &rs {
        assert_eq!(r[col("jumps")], "0", "{r:?}");
        for f in [
            "apex_body_lengths",
            "max_apex_body_lengths",
            "first_distance_body_lengths",
            "total_distance_body_lengths",
        ] {
            assert_eq!(r[col(f)], "", "{f} of a run without flight: {r:?}");
        }
    }
}

/// Red team: with one output path unusable (best.html a directory), the
/// other outputs were written and that one not. Every output path is
/// checked before the work starts: exit 2 naming it, nothing written.
#[test]
fn an_unusable_output_path_is_refused_before_anything_is_written() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("opt");
    std::fs::create_dir_all(dir.join("best.html")).unwrap();
    let o = wheelbot_any(&[
        "optimize",
        "--generations",
        "1",
        "--population",
        "4",
        "--out-dir",
        dir.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("best.html"), "{err}");
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left, ["best.html"], "written despite the refusal");

    // sweep: the plot's path is a directory; simulate: the animation's,
    // and a plot under a regular file.
    let out = d.path().join("s.csv");
    let o = out.to_str().unwrap();
    let plotdir = d.path().join("plot.svg");
    std::fs::create_dir_all(&plotdir).unwrap();
    let p = plotdir.to_str().unwrap();
    let file = d.path().join("file");
    std::fs::write(&file, "").unwrap();
    let under = file.join("x.svg");
    let u = under.to_str().unwrap();
    refused(
        &["sweep", "--vary", "mu=0.3:0.9:2", "--out", o, "--plot", p],
        &out,
        &[p],
    );
    refused(&["simulate", "--out", o, "--animate", p], &out, &[p]);
    refused(&["simulate", "--out", o, "--plot", u], &out, &[u]);
    refused(&["simulate", "--out", p], &out, &[p]);
}

/// Starts `wheelbot args`, sends it `sig` after `after`, and waits at most
/// a minute for it to end (killing it if it does not).
fn interrupted(args: &[&str], sig: i32, after: std::time::Duration) -> std::process::Output {
    let child = Command::new(env!("CARGO_BIN_EXE_wheelbot"))
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(after);
    // SAFETY: a signal to our own child, which has not been waited for.
    assert_eq!(unsafe { libc::kill(child.id() as i32, sig) }, 0);
    let pid = child.id();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(child.wait_with_output());
    });
    match rx.recv_timeout(std::time::Duration::from_secs(60)) {
        Ok(o) => o.unwrap(),
        Err(_) => {
            // SAFETY: as above; the child did not end on its own.
            unsafe { libc::kill(pid as i32, libc::SIGKILL) };
            panic!("wheelbot {args:?} did not end within 60 s of the signal");
        }
    }
}

/// Red team: Ctrl-C during a sweep wrote nothing. The rows finished are
/// written, the exit status is 128 + SIGINT, and the message says so.
#[test]
fn an_interrupted_sweep_writes_the_rows_it_finished() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("s.csv");
    // 10 000 runs on one thread: far more than a second and a half.
    let o = interrupted(
        &[
            "sweep",
            "--vary",
            "mu=0.2:1.0:100",
            "--vary",
            "e_n=0:1:100",
            "--threads",
            "1",
            "--out",
            out.to_str().unwrap(),
        ],
        libc::SIGINT,
        std::time::Duration::from_millis(1500),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(err.contains("SIGINT"), "{err}");
    let (h, rs) = rows(&out);
    assert_eq!(&h[..2], ["mu", "e_n"]);
    assert!(!rs.is_empty() && rs.len() < 10_000, "{} rows", rs.len());
    let col = h.iter().position(|c| c == "end_time").unwrap();
    for r in &rs {
        assert_eq!(r.len(), h.len());
        assert_eq!(num(&r[col]), 8.0, "a finished run: {r:?}");
    }
}

/// Red team: Ctrl-C during optimize wrote nothing. SIGTERM stops the
/// search; the best so far, its files and the convergence log are
/// written, and the exit status is 128 + SIGTERM.
#[test]
fn an_interrupted_search_writes_its_best_so_far() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("opt");
    // A 30-knot table, all the way to 8 s: minutes of generations.
    let o = interrupted(
        &[
            "optimize",
            "--objective",
            "total-distance",
            "--family",
            "knots",
            "--knots",
            "30",
            "--generations",
            "100000",
            "--population",
            "8",
            "--threads",
            "1",
            "--out-dir",
            dir.to_str().unwrap(),
        ],
        libc::SIGTERM,
        std::time::Duration::from_millis(2500),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(143), "{err}");
    assert!(err.contains("SIGTERM"), "{err}");
    let s = json(&dir.join("summary.json"));
    assert_eq!(s["interrupted"], "SIGTERM");
    let (_, log) = rows(&dir.join("convergence.csv"));
    assert!(!log.is_empty(), "generations were done before the signal");
    assert_eq!(s["generations"].as_u64().unwrap() as usize, log.len());
    let last = last_row(&dir.join("convergence.csv"));
    assert_eq!(
        num(&last["best_so_far_score"]).to_bits(),
        s["score"].as_f64().unwrap().to_bits()
    );
    for f in [
        "best_reference.csv",
        "best_run.csv",
        "best.svg",
        "best.html",
    ] {
        assert!(dir.join(f).exists(), "{f}");
    }
}

/// Runs `wheelbot args` and kills it after `secs` (a regression that
/// hangs or spawns forever fails the test instead of stalling the suite).
fn within(args: &[&str], secs: u64) -> std::process::Output {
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
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

/// [`refused`] within 20 s, and `absent` lacks from the message.
fn refused_at_once(args: &[&str], out: &Path, needles: &[&str], absent: &[&str]) {
    let o = within(args, 20);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: `{err}` lacks `{n}`");
    }
    for n in absent.iter().chain(&["panicked"]) {
        assert!(!err.contains(n), "{args:?}: `{err}` has `{n}`");
    }
    assert!(!out.exists(), "{args:?} wrote {}", out.display());
}

/// `optimize ARGS --out-dir <tmp>/opt` and `sweep --vary mu=0.3:0.9:2 ARGS
/// --out <tmp>/s.csv`, each refused at once with the needles.
fn both_refuse(extra: &[&str], needles: &[&str]) {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("opt");
    let mut a = vec!["optimize", "--out-dir", dir.to_str().unwrap()];
    a.extend_from_slice(extra);
    refused_at_once(&a, &dir, needles, &[]);
    let out = d.path().join("s.csv");
    let mut a = vec![
        "sweep",
        "--vary",
        "mu=0.3:0.9:2",
        "--out",
        out.to_str().unwrap(),
    ];
    a.extend_from_slice(extra);
    refused_at_once(&a, &out, needles, &[]);
}

/// Red team (issue 11, A, B, G): an unbounded `--t-end`, a `--dt` longer
/// than `--t-end` (an empty run, exit 0; optimize failed late at its
/// plot), `--threads 10000` (spawning for minutes) or `0` (undocumented).
#[test]
fn design_time_grids_and_thread_counts_are_bounded() {
    both_refuse(&["--t-end", "1e308"], &["--t-end", "10000"]);
    both_refuse(&["--dt", "1e-9", "--t-end", "0.01"], &["--dt", "rows"]);
    both_refuse(&["--dt", "1e10"], &["--dt", "--t-end"]);
    both_refuse(&["--threads", "10000"], &["--threads", "256"]);
    both_refuse(&["--threads", "100000"], &["--threads", "256"]);
    both_refuse(&["--threads", "0"], &["--threads", "256"]);
}

/// Red team (issue 11, C, D, I): `--knots 100000` aborted on an 80 GB
/// allocation, `--horizon 1e308` (1.7e308, 1e-310) panicked building the
/// table, and bad CMA-ES options gave the crate's bare error names.
#[test]
fn search_options_out_of_range_are_refused_naming_the_range() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("opt");
    let o = dir.to_str().unwrap();
    let cmaes = ["CMA-ES options", "InitialStepSize", "PopulationSize"];
    for (extra, needles) in [
        (
            vec!["--family", "knots", "--knots", "100000"],
            vec!["--knots", "1000"],
        ),
        (
            vec!["--family", "knots", "--knots", "1"],
            vec!["--knots", "1000"],
        ),
        (
            vec!["--family", "knots", "--horizon", "1e308"],
            vec!["--horizon", "10000"],
        ),
        (
            vec!["--family", "knots", "--horizon", "1.7e308"],
            vec!["--horizon", "10000"],
        ),
        (
            vec!["--family", "knots", "--horizon", "1e-310"],
            vec!["--horizon", "0.001"],
        ),
        (vec!["--sigma", "0"], vec!["--sigma", "1"]),
        (vec!["--sigma", "nan"], vec!["--sigma", "1"]),
        (vec!["--sigma=-0.1"], vec!["--sigma", "1"]),
        (vec!["--population", "0"], vec!["--population", "2"]),
        (vec!["--population", "1"], vec!["--population", "2"]),
        (
            vec!["--population", "1000000"],
            vec!["--population", "1000"],
        ),
    ] {
        let mut a = vec!["optimize", "--out-dir", o];
        a.extend_from_slice(&extra);
        refused_at_once(&a, &dir, &needles, &cmaes);
    }
}

/// Red team (issue 11, H): one generation of two points reported a best
/// (0.0001 BL) far below its own starting point, the paper's vertical jump
/// (0.1966 BL). The start is evaluated under the same limits; the result
/// is never worse than it, and the summary says when it was kept.
#[test]
fn the_reported_best_is_never_worse_than_the_start() {
    for extra in [
        vec!["--generations", "1", "--population", "2"],
        vec![
            "--psi-dot-max",
            "50",
            "--generations",
            "4",
            "--population",
            "6",
        ],
    ] {
        let d = tempfile::tempdir().unwrap();
        let dir = d.path().join("opt");
        let mut a = vec![
            "optimize",
            "--seed",
            "1",
            "--out-dir",
            dir.to_str().unwrap(),
        ];
        a.extend_from_slice(&extra);
        wheelbot(&a);
        let s = json(&dir.join("summary.json"));
        let (score, start) = (
            s["score"].as_f64().unwrap(),
            s["paper_vertical_score"].as_f64().unwrap(),
        );
        assert!(score >= start, "{extra:?}: {score} < the start's {start}");
        let kept = s["start_kept"].as_bool().unwrap();
        if kept {
            // The paper family starts at the paper's vertical jump.
            let names = [
                "ramp_rate",
                "ramp_duration",
                "preswing_level",
                "preswing_duration",
                "jump_speed",
            ];
            let p: Vec<f64> = names
                .iter()
                .map(|n| s["parameters"][n].as_f64().unwrap())
                .collect();
            let v: Vec<f64> = s["paper_vertical_parameters"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            assert_eq!(p, v, "{extra:?}");
            assert_eq!(score, start);
        }
        // The log's last best-so-far is the summary's score.
        let last = last_row(&dir.join("convergence.csv"));
        assert_eq!(num(&last["best_so_far_score"]).to_bits(), score.to_bits());
    }
}

/// Red team (issue 11, J): a sweep whose figure is empty in every row
/// (no lift-off) wrote a blank chart with made-up axes, exit 0. The plot
/// says so on the chart, spans the varied range, and stderr names the file.
#[test]
fn a_sweep_plot_without_values_says_so() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("s.csv");
    let svg = d.path().join("p.svg");
    let o = within(
        &[
            "sweep",
            "--vary",
            "mu=0.2:0.4:2",
            "--set",
            "tau_max=0.01",
            "--t-end",
            "2",
            "--figure",
            "liftoff_time",
            "--out",
            out.to_str().unwrap(),
            "--plot",
            svg.to_str().unwrap(),
        ],
        60,
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains(svg.to_str().unwrap()), "{err}");
    assert!(err.contains("liftoff_time"), "{err}");
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("no run has a liftoff_time"), "{text}");
    // The x axis is the varied range, not a unit span around 0.
    assert!(text.contains("0.2") && text.contains("0.4"));
}

/// Red team (issue 11, K, L, M): `--set reference=...` ran another
/// reference silently (sweep) or blamed a `--reference-file` never given
/// (optimize); a sweep credited a bad `--set` to its `--vary`; a parameter
/// set twice kept the last; optimize ran the paper's contact model though
/// it promises the full one.
#[test]
fn set_arguments_that_cannot_apply_are_refused_naming_the_set() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("s.csv");
    let o = out.to_str().unwrap();
    let dir = d.path().join("opt");
    let od = dir.to_str().unwrap();
    fn cat<'a>(head: &[&'a str], extra: &[&'a str]) -> Vec<&'a str> {
        head.iter().chain(extra).copied().collect()
    }
    let sweep_head = ["sweep", "--vary", "mu=0.2:0.4:2", "--out", o];
    let sweep = |extra| cat(&sweep_head, extra);
    let opt_head = ["optimize", "--out-dir", od];
    let optimize = |extra| cat(&opt_head, extra);
    refused_at_once(
        &sweep(&["--reference", "horizontal-jump", "--set", "reference=1"]),
        &out,
        &["--set reference", "--reference"],
        &["--vary"],
    );
    refused_at_once(
        &sweep(&["--set", "rtol=0"]),
        &out,
        &["--set rtol"],
        &["--vary"],
    );
    refused_at_once(&sweep(&["--set", "g=-1"]), &out, &["--set g"], &["--vary"]);
    refused_at_once(
        &sweep(&["--set", "e_n=0.6", "--set", "e_n=0.3"]),
        &out,
        &["--set e_n", "twice"],
        &["--vary"],
    );
    refused_at_once(
        &optimize(&["--set", "reference=2"]),
        &dir,
        &["--set reference"],
        &["--reference-file is given"],
    );
    refused_at_once(
        &optimize(&["--set", "mu=0.6", "--set", "mu=0.3"]),
        &dir,
        &["--set mu", "twice"],
        &[],
    );
    refused_at_once(
        &optimize(&["--set", "contact_model=0"]),
        &dir,
        &["--set contact_model", "full contact model"],
        &[],
    );
    // E: a sweep's CSV and plot as one file.
    refused_at_once(
        &sweep(&["--plot", o]),
        &out,
        &["same file", "--out", "--plot"],
        &[],
    );
}

/// Red team (issue 11, N): grid values carried rounding (`0.2:1.0:3` gave
/// 0.6000000000000001). The grid is `lo (1 - f) + hi f`: the midpoint is
/// 0.6 exactly, and its row is `simulate --set mu=0.6`.
#[test]
fn grid_points_are_exact_and_match_simulate() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("s.csv");
    wheelbot(&[
        "sweep",
        "--vary",
        "mu=0.2:1.0:3",
        "--out",
        out.to_str().unwrap(),
    ]);
    let (h, rs) = rows(&out);
    let col = |name: &str| h.iter().position(|c| c == name).unwrap();
    let mus: Vec<&str> = rs.iter().map(|r| r[col("mu")].as_str()).collect();
    assert_eq!(mus, ["0.2", "0.6", "1"]);
    let sum = d.path().join("s.json");
    wheelbot(&[
        "simulate",
        "--set",
        "mu=0.6",
        "--out",
        d.path().join("run.csv").to_str().unwrap(),
        "--summary-json",
        sum.to_str().unwrap(),
    ]);
    for (name, v) in figures_of(&json(&sum)) {
        let cell = &rs[1][col(name)];
        let got = (!cell.is_empty()).then(|| cell.parse::<f64>().unwrap());
        assert_eq!(got, v, "{name}");
    }
}
