//! The command line behaves like its peers (issue 17): `--out -` is
//! standard output, every file written is reported on standard error in
//! one line (`-q` silences it, `-v` says more), nothing is written into the
//! current directory unasked, a directory is made only when asked for (and
//! said), an earlier run's stale outputs are removed and said, the figure's
//! format follows its file name, a reference file's bad first row is named,
//! `bridge --help` answers before the bridge program exists, `--version`
//! has the commit, and completions and man pages come from the command.
//!
//! `WHEELBOT_CLI=<path>` runs these against another build (an older one,
//! to see them fail).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn exe() -> PathBuf {
    std::env::var_os("WHEELBOT_CLI")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_BIN_EXE_wheelbot")))
}

/// `wheelbot ARGS` in the directory `cwd`.
fn run_in(cwd: &Path, args: &[&str]) -> Output {
    Command::new(exe())
        .args(args)
        .current_dir(cwd)
        .output()
        .unwrap()
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn entries(d: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn out_dash_is_standard_output_not_a_file_named_dash() {
    let d = tempfile::tempdir().unwrap();
    let o = run_in(d.path(), &["simulate", "--t-end", "0.2", "--out", "-"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let out = text(&o.stdout);
    assert!(
        out.starts_with("time,"),
        "the CSV on stdout: {:?}",
        &out[..out.len().min(80)]
    );
    // 0.2 s at 1 ms: 201 grid rows and the header.
    assert!(out.lines().count() >= 202, "{} lines", out.lines().count());
    assert!(entries(d.path()).is_empty(), "{:?}", entries(d.path()));
    // Two outputs cannot both be standard output.
    let o = run_in(
        d.path(),
        &[
            "simulate",
            "--t-end",
            "0.2",
            "--out",
            "-",
            "--summary-json",
            "-",
        ],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("standard output"),
        "{}",
        text(&o.stderr)
    );
    // The sweep's CSV too.
    let o = run_in(
        d.path(),
        &[
            "sweep",
            "--vary",
            "mu=0.3:0.5:2",
            "--t-end",
            "0.2",
            "--out",
            "-",
        ],
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(text(&o.stdout).starts_with("mu,"), "{}", text(&o.stdout));
    assert!(entries(d.path()).is_empty(), "{:?}", entries(d.path()));
}

#[test]
fn every_file_written_is_one_line_on_stderr_q_silences_v_says_more() {
    let d = tempfile::tempdir().unwrap();
    let p = |n: &str| d.path().join(n).display().to_string();
    let args = [
        "simulate",
        "--out",
        &p("a.csv"),
        "--plot",
        &p("a.svg"),
        "--summary-json",
        &p("s.json"),
        "--animate",
        &p("a.html"),
    ];
    let o = run_in(d.path(), &args);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let err = text(&o.stderr);
    for f in ["a.csv", "a.svg", "a_jumps.svg", "s.json", "a.html"] {
        let line = format!("wrote {}", p(f));
        assert_eq!(
            err.lines().filter(|l| *l == line).count(),
            1,
            "one line `{line}` in:\n{err}"
        );
        assert!(d.path().join(f).is_file(), "{f}");
    }
    assert!(o.stdout.is_empty(), "nothing on stdout unasked");
    let mut quiet = vec!["-q"];
    quiet.extend(args);
    let o = run_in(d.path(), &quiet);
    assert!(o.status.success());
    assert!(o.stderr.is_empty(), "-q: {}", text(&o.stderr));
    let mut verbose = vec!["-v"];
    verbose.extend(args);
    let o = run_in(d.path(), &verbose);
    let v = text(&o.stderr);
    assert!(o.status.success());
    assert!(
        v.contains("steps accepted") && v.lines().count() > err.lines().count(),
        "-v says more:\n{v}"
    );
}

#[test]
fn nothing_is_written_into_the_current_directory_unasked() {
    let d = tempfile::tempdir().unwrap();
    let o = run_in(d.path(), &["simulate", "--t-end", "0.5"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(entries(d.path()).is_empty(), "{:?}", entries(d.path()));
    let o = run_in(
        d.path(),
        &["sweep", "--vary", "mu=0.3:0.5:2", "--t-end", "0.2"],
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(text(&o.stdout).starts_with("mu,"), "the CSV is on stdout");
    assert!(entries(d.path()).is_empty(), "{:?}", entries(d.path()));
    // optimize must be told where its results go.
    let o = run_in(d.path(), &["optimize", "--generations", "1"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    assert!(text(&o.stderr).contains("--out-dir"), "{}", text(&o.stderr));
    assert!(entries(d.path()).is_empty(), "{:?}", entries(d.path()));
}

#[test]
fn a_directory_is_made_only_when_asked_and_then_said() {
    let d = tempfile::tempdir().unwrap();
    let deep = d.path().join("new").join("deeper").join("a.csv");
    let o = run_in(
        d.path(),
        &[
            "simulate",
            "--t-end",
            "0.2",
            "--out",
            deep.to_str().unwrap(),
        ],
    );
    assert_eq!(o.status.code(), Some(2));
    let err = text(&o.stderr);
    assert!(
        err.contains("does not exist") && err.contains("deeper"),
        "{err}"
    );
    assert!(entries(d.path()).is_empty(), "{:?}", entries(d.path()));
    // `--out-dir` asks for one: made, and said.
    let out = d.path().join("opt").join("run1");
    let o = run_in(
        d.path(),
        &[
            "optimize",
            "--generations",
            "1",
            "--population",
            "2",
            "--t-end",
            "6",
            "--out-dir",
            out.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    let err = text(&o.stderr);
    assert!(
        err.contains(&format!("made directory {}", out.display())),
        "{err}"
    );
    assert!(out.join("summary.json").is_file());
}

#[test]
fn a_stale_zoom_of_an_earlier_run_is_removed_and_said() {
    let d = tempfile::tempdir().unwrap();
    let plot = d.path().join("p.svg");
    let jumps = d.path().join("p_jumps.svg");
    let plot_arg = plot.to_str().unwrap();
    let o = run_in(d.path(), &["simulate", "--plot", plot_arg]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(jumps.is_file(), "the full run flies: a zoom");
    // To 1 s the robot only rolls: no zoom, and the earlier one goes.
    let o = run_in(d.path(), &["simulate", "--t-end", "1", "--plot", plot_arg]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(!jumps.exists(), "the earlier run's zoom is gone");
    let err = text(&o.stderr);
    assert!(
        err.contains(&format!("removed {}", jumps.display())),
        "{err}"
    );
}

#[test]
fn the_figure_format_follows_the_file_name() {
    let d = tempfile::tempdir().unwrap();
    let png = d.path().join("f.png");
    let o = run_in(
        d.path(),
        &["simulate", "--t-end", "6", "--plot", png.to_str().unwrap()],
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    for f in [png.clone(), d.path().join("f_jumps.png")] {
        let bytes = std::fs::read(&f).unwrap();
        assert_eq!(
            &bytes[..8],
            b"\x89PNG\r\n\x1a\n",
            "{} is a PNG",
            f.display()
        );
    }
    let svg = d.path().join("f.svg");
    let o = run_in(
        d.path(),
        &["simulate", "--t-end", "6", "--plot", svg.to_str().unwrap()],
    );
    assert!(o.status.success());
    assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
    for bad in ["f.pdf", "f", "f.svg.txt"] {
        let p = d.path().join(bad);
        let o = run_in(
            d.path(),
            &["simulate", "--t-end", "0.2", "--plot", p.to_str().unwrap()],
        );
        assert_eq!(o.status.code(), Some(2), "{bad}");
        assert!(
            text(&o.stderr).contains(".png or .svg"),
            "{}",
            text(&o.stderr)
        );
        assert!(!p.exists(), "{bad} not written");
    }
}

#[test]
fn a_typo_in_the_first_row_of_a_reference_file_is_named_not_taken_as_a_header() {
    let d = tempfile::tempdir().unwrap();
    let f = d.path().join("ref.csv");
    // `2O`, a letter O for a zero: the first row, not a header.
    std::fs::write(&f, "0,2O\n1,10\n2,10\n").unwrap();
    let o = run_in(
        d.path(),
        &[
            "simulate",
            "--t-end",
            "1",
            "--reference-file",
            f.to_str().unwrap(),
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    let err = text(&o.stderr);
    assert!(err.contains("line 1") && err.contains("2O"), "{err}");
    // A header of names is still a header.
    std::fs::write(&f, "time,psi_dot_ref\n0,0\n1,10\n").unwrap();
    let o = run_in(
        d.path(),
        &[
            "simulate",
            "--t-end",
            "1",
            "--reference-file",
            f.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
}

/// `wheelbot bridge --help` from a copy of the binary with no
/// `wheelbot-bridge` next to it, none on PATH and no cargo to build one.
fn help_without_the_bridge(sub: &str) -> Output {
    let d = tempfile::tempdir().unwrap();
    let copy = d.path().join("wheelbot");
    std::fs::copy(exe(), &copy).unwrap();
    Command::new(&copy)
        .args([sub, "--help"])
        .env_clear()
        .env("PATH", d.path().join("nothing"))
        .output()
        .unwrap()
}

#[test]
fn bridge_and_proxy_help_answer_before_the_bridge_program_is_built() {
    for (sub, options) in [
        (
            "bridge",
            &["--fmu", "--key", "--listen", "--config", "--hil"][..],
        ),
        ("proxy-fmu", &["--key", "--out", "--connect"][..]),
    ] {
        let started = std::time::Instant::now();
        let o = help_without_the_bridge(sub);
        let out = text(&o.stdout);
        assert!(o.status.success(), "{sub}: {}", text(&o.stderr));
        assert!(out.contains(&format!("Usage: wheelbot {sub}")), "{out}");
        for opt in options {
            assert!(out.contains(opt), "{sub} --help names {opt}:\n{out}");
        }
        assert!(
            out.contains("cargo build --release -p wheelbot-bridge"),
            "{out}"
        );
        // Answered, not built: no cargo here at all (a loose bound for a
        // loaded machine; a build takes minutes).
        assert!(started.elapsed().as_secs() < 30);
    }
}

#[test]
fn version_names_the_commit() {
    let d = tempfile::tempdir().unwrap();
    let o = run_in(d.path(), &["--version"]);
    assert!(o.status.success());
    let v = text(&o.stdout);
    let commit = v
        .trim()
        .strip_prefix(&format!("wheelbot {} (commit ", env!("CARGO_PKG_VERSION")))
        .and_then(|r| r.strip_suffix(')'))
        .unwrap_or_else(|| panic!("`{v}`"));
    let git = Command::new("git")
        .args(["rev-parse", "--short=12", "HEAD"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output();
    match git {
        Ok(g) if g.status.success() && std::env::var_os("WHEELBOT_CLI").is_none() => {
            assert_eq!(commit, text(&g.stdout).trim(), "the build's commit")
        }
        _ => assert!(
            commit == "unknown" || commit.chars().all(|c| c.is_ascii_hexdigit()),
            "{commit}"
        ),
    }
}

#[test]
fn completions_and_man_pages_come_from_the_command() {
    let d = tempfile::tempdir().unwrap();
    let o = run_in(d.path(), &["completions", "bash"]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let script = text(&o.stdout);
    for w in [
        "_wheelbot",
        "simulate",
        "--reference-file",
        "--summary-json",
    ] {
        assert!(script.contains(w), "{w}");
    }
    let f = d.path().join("wheelbot.bash");
    std::fs::write(&f, &script).unwrap();
    let syntax = Command::new("bash").arg("-n").arg(&f).status().unwrap();
    assert!(syntax.success(), "bash reads the completion script");
    for shell in ["zsh", "fish"] {
        let o = run_in(d.path(), &["completions", shell]);
        assert!(o.status.success() && !o.stdout.is_empty(), "{shell}");
    }
    let o = run_in(d.path(), &["man"]);
    assert!(o.status.success());
    let page = text(&o.stdout);
    assert!(
        page.contains(".TH wheelbot 1"),
        "{}",
        &page[..page.len().min(200)]
    );
    assert!(page.contains("simulate"));
    let dir = d.path().join("man");
    std::fs::create_dir(&dir).unwrap();
    let o = run_in(d.path(), &["man", "--out-dir", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let sim = std::fs::read_to_string(dir.join("wheelbot-simulate.1")).unwrap();
    assert!(
        sim.contains("reference\\-file"),
        "the simulate page has its options"
    );
    assert!(dir.join("wheelbot.1").is_file());
}
