//! `wheelbot compare`'s input (red team, issue 10): a HIL CSV of another
//! reference, a phase that is no phase, and two ways of setting the same
//! thing are refused as bad input (exit code 2), naming the line or the
//! setting; a CSV whose set-points differ from the reference only by the
//! f32 rounding of the wire is still accepted.

use std::path::{Path, PathBuf};
use std::process::Command;

fn wheelbot(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_wheelbot"))
        .args(args)
        .output()
        .unwrap()
}

/// A "HIL run" that is the simulation of the vertical jump with the
/// driver's loop (paper's contact model, 0.3 s): what compare simulates.
fn simulated_run(dir: &Path) -> PathBuf {
    let run = dir.join("run.csv");
    let o = wheelbot(&[
        "simulate",
        "--set",
        "contact_model=0",
        "--set",
        "control_mode=2",
        "--t-end",
        "0.3",
        "--out",
        run.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    run
}

/// The CSV with column `name` of every data row replaced by `f(time, cell)`.
fn rewrite(src: &Path, dst: &Path, name: &str, f: impl Fn(f64, &str) -> String) {
    let text = std::fs::read_to_string(src).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    let cols: Vec<&str> = header.split(',').collect();
    let (ct, cn) = (
        cols.iter().position(|c| *c == "time").unwrap(),
        cols.iter().position(|c| *c == name).unwrap(),
    );
    let mut out = format!("{header}\n");
    for l in lines {
        let mut cells: Vec<String> = l.split(',').map(String::from).collect();
        let t: f64 = cells[ct].parse().unwrap();
        cells[cn] = f(t, &cells[cn]);
        out.push_str(&cells.join(","));
        out.push('\n');
    }
    std::fs::write(dst, out).unwrap();
}

fn compare(csv: &Path, extra: &[&str]) -> (Option<i32>, String) {
    let mut a = vec![
        "compare",
        "--hil",
        csv.to_str().unwrap(),
        "--set",
        "contact_model=0",
    ];
    a.extend_from_slice(extra);
    let o = wheelbot(&a);
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn a_run_of_another_reference_is_refused_at_its_first_differing_line() {
    let dir = tempfile::tempdir().unwrap();
    let run = simulated_run(dir.path());
    // The same run is accepted (the reference and the set-points agree).
    let (code, err) = compare(&run, &[]);
    assert_eq!(code, Some(0), "{err}");
    // Compared with the horizontal jump: the ramps (−2t and −6.22t) agree
    // at t = 0 (line 2) and differ from the next row on (line 3).
    let (code, err) = compare(&run, &["--reference", "horizontal-jump"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("line 3:") && err.contains("psi_dot_target"),
        "{err}"
    );
    // The set-point one step late (the value at t − 1 ms).
    let late = dir.path().join("late.csv");
    rewrite(&run, &late, "psi_dot_target", |t, _| {
        format!("{}", -2.0 * (t - 1e-3).max(0.0))
    });
    let (code, err) = compare(&late, &[]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("line 3:"), "{err}");
    // The set-points as they cross the wire (f32 ticks/s, read back): the
    // same reference.
    let wire = dir.path().join("wire.csv");
    let ticks_per_rad = wheelbot::control::tinymovr_loop::TICKS_PER_RAD;
    rewrite(&run, &wire, "psi_dot_target", |_, cell| {
        let v: f64 = cell.parse().unwrap();
        format!("{}", f64::from((v * ticks_per_rad) as f32) / ticks_per_rad)
    });
    let (code, err) = compare(&wire, &[]);
    assert_eq!(code, Some(0), "{err}");
    // A CSV without the column cannot be checked: refused by name.
    let text = std::fs::read_to_string(&run)
        .unwrap()
        .replace("psi_dot_target", "something_else");
    std::fs::write(&late, text).unwrap();
    let (code, err) = compare(&late, &[]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("`psi_dot_target`"), "{err}");
}

#[test]
fn a_phase_that_is_no_phase_is_refused_with_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let run = simulated_run(dir.path());
    for bad in ["2.5", "7", "-1", "0.1"] {
        let f = dir.path().join("bad.csv");
        // Line 11 (the header is line 1, t = 0 line 2): t = 9 ms.
        rewrite(&run, &f, "phase", |t, cell| {
            if (t - 0.009).abs() < 1e-12 {
                bad.to_string()
            } else {
                cell.to_string()
            }
        });
        let (code, err) = compare(&f, &[]);
        assert_eq!(code, Some(2), "phase {bad}: {err}");
        assert!(
            err.contains("line 11:") && err.contains("phase") && err.contains(bad),
            "phase {bad}: {err}"
        );
    }
}

#[test]
fn two_ways_of_setting_the_same_thing_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let run = simulated_run(dir.path());
    for (extra, says) in [
        // `--set reference` overrode `--reference` without a word.
        (&["--set", "reference=2"][..], "--reference"),
        (
            &["--reference", "vertical-jump", "--set", "reference=1"],
            "--reference",
        ),
        (
            &["--set", "k_p=0.1", "--set", "k_p=0.2"],
            "k_p is given twice",
        ),
        (
            &["--set", "control_mode=2", "--set", " control_mode = 2"],
            "control_mode is given twice",
        ),
    ] {
        let (code, err) = compare(&run, extra);
        assert_eq!(code, Some(2), "{extra:?}: {err}");
        assert!(err.contains(says), "{extra:?}: {err}");
    }
}

/// Red team, second round: a device or a FIFO given as the HIL CSV hung
/// compare (reading `/dev/zero` filled memory); both are refused at once.
#[test]
fn a_device_or_a_fifo_is_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("fifo");
    let made = Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(made.success());
    for path in [Path::new("/dev/zero"), fifo.as_path()] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_wheelbot"))
            .args(["compare", "--hil", path.to_str().unwrap()])
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let t0 = std::time::Instant::now();
        let status = loop {
            if let Some(s) = child.try_wait().unwrap() {
                break Some(s);
            }
            if t0.elapsed() > std::time::Duration::from_secs(20) {
                child.kill().unwrap();
                child.wait().unwrap();
                break None;
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        };
        let status =
            status.unwrap_or_else(|| panic!("{}: still reading after 20 s", path.display()));
        let mut err = String::new();
        std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
        assert_eq!(status.code(), Some(2), "{}: {err}", path.display());
        assert!(err.contains("not a regular file"), "{err}");
    }
}

/// Red team: `--plot` or `--summary-json` naming the input replaced the
/// HIL run's CSV; two outputs naming one file overwrote each other.
#[test]
fn no_output_may_overwrite_the_input_or_another_output() {
    let dir = tempfile::tempdir().unwrap();
    let run = simulated_run(dir.path());
    let before = std::fs::read(&run).unwrap();
    let run_s = run.to_str().unwrap();
    let other = dir.path().join("out.x");
    let other_s = other.to_str().unwrap();
    let dotted = format!("{}/./run.csv", dir.path().display());
    for (extra, says) in [
        (vec!["--plot", run_s], "--plot"),
        (vec!["--summary-json", run_s], "--summary-json"),
        (vec!["--plot", &dotted], "--plot"),
        (
            vec!["--plot", other_s, "--summary-json", other_s],
            "is also --plot",
        ),
    ] {
        let (code, err) = compare(&run, &extra);
        assert_eq!(code, Some(2), "{extra:?}: {err}");
        assert!(err.contains(says), "{extra:?}: {err}");
        assert_eq!(
            std::fs::read(&run).unwrap(),
            before,
            "{extra:?}: the input changed"
        );
        assert!(!other.exists(), "{extra:?}");
    }
}

/// Red team: a second row at the same time with another psi_dot was
/// dropped without a word (a 5 rad/s difference vanished); a repeated
/// column name picked the first; a time before the start was counted.
#[test]
fn rows_and_columns_that_cannot_be_one_run_are_refused_by_line() {
    let dir = tempfile::tempdir().unwrap();
    let run = simulated_run(dir.path());
    let text = std::fs::read_to_string(&run).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let header = lines[0].clone();
    let cols: Vec<&str> = header.split(',').collect();
    let cv = cols.iter().position(|c| *c == "psi_dot").unwrap();
    // Line 50 (1-based) repeated with psi_dot + 5.
    let mut dup: Vec<String> = lines[49].split(',').map(String::from).collect();
    let v: f64 = dup[cv].parse().unwrap();
    dup[cv] = (v + 5.0).to_string();
    let mut with_dup = lines.clone();
    with_dup.insert(50, dup.join(","));
    let f = dir.path().join("dup.csv");
    std::fs::write(&f, with_dup.join("\n") + "\n").unwrap();
    let (code, err) = compare(&f, &[]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("line 51") && err.contains("another psi_dot"),
        "{err}"
    );
    // The same row repeated exactly is an event row: accepted.
    let mut same = lines.clone();
    same.insert(50, lines[49].clone());
    std::fs::write(&f, same.join("\n") + "\n").unwrap();
    let (code, err) = compare(&f, &[]);
    assert_eq!(code, Some(0), "{err}");
    // A header naming psi_dot twice.
    let mut twice = lines.clone();
    twice[0] = header.replacen(",x,", ",psi_dot,", 1);
    assert_ne!(twice[0], header);
    std::fs::write(&f, twice.join("\n") + "\n").unwrap();
    let (code, err) = compare(&f, &[]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("`psi_dot` twice"), "{err}");
    // A row before the start.
    let mut early: Vec<String> = lines[1].split(',').map(String::from).collect();
    early[0] = "-0.001".into();
    lines.insert(1, early.join(","));
    std::fs::write(&f, lines.join("\n") + "\n").unwrap();
    let (code, err) = compare(&f, &[]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("line 2") && err.contains("before the run's start"),
        "{err}"
    );
}

/// Red team: `--summary-json -` with standard output closed lost the
/// summary and exited 0 (and the next file opened could take the closed
/// descriptor and get the summary).
#[test]
fn a_summary_to_a_closed_stdout_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let run = simulated_run(dir.path());
    let before = std::fs::read(&run).unwrap();
    let o = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "exec {} compare --hil {} --set contact_model=0 --summary-json - >&-",
            env!("CARGO_BIN_EXE_wheelbot"),
            run.display()
        ))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(err.contains("standard output is closed"), "{err}");
    assert_eq!(std::fs::read(&run).unwrap(), before);
}
