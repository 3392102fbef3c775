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
    (
        h,
        l.map(|r| r.split(',').map(String::from).collect())
            .collect(),
    )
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
        ("total_distance_body_lengths", Some(dists.iter().sum())),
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
