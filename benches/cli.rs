//! The whole commands as a user runs them, at their defaults (the full
//! contact model's vertical jump, 8 s, `--dt` 1 ms), timed from outside
//! from start to exit:
//!
//! - `wheelbot sweep --vary mu=0.4:0.4:N` (N copies of the default run,
//!   mu = 0.4 being the default) on 1 and 2 threads, in runs per second,
//!   next to `run::summary` in this process on as many threads (the
//!   library's rate for the same runs, measured in the same run: the ratio
//!   is what the command adds, start-up and CSV included);
//! - `wheelbot optimize` at its defaults (40 generations) on 1 and 2
//!   threads, in seconds.
//!
//! With `WHEELBOT_BASELINE=/path/to/wheelbot` (another build, e.g. of
//! main), that binary runs the same commands in turn with this one
//! (A B A B ...) and the ratios of the pairs are printed: the machine's
//! drift during the call cancels. Medians of the repetitions.
//!
//!     cargo bench --bench cli
//!     WHEELBOT_BASELINE=/tmp/main/target/release/wheelbot cargo bench --bench cli

use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;
use wheelbot::cli::run;
use wheelbot::control::{Profile, Reference};
use wheelbot::sim::Config;

/// CPU seconds (user + system) of the children waited for so far.
fn children_cpu() -> f64 {
    // SAFETY: getrusage writes the struct it is given.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut u) };
    let s = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    s(u.ru_utime) + s(u.ru_stime)
}

/// Wall and CPU seconds of one command, which must succeed.
fn time(bin: &Path, args: &[String]) -> (f64, f64) {
    let (t0, c0) = (Instant::now(), children_cpu());
    let out = Command::new(bin).args(args).output().unwrap();
    let wall = t0.elapsed().as_secs_f64();
    assert!(
        out.status.success(),
        "{} {args:?}: {}",
        bin.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    (wall, children_cpu() - c0)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Runs per second of `run::summary` of the default run on `threads`.
fn library_rate(threads: usize, n: usize) -> f64 {
    let cfg = Config {
        reference: Reference::Profile(Profile::VerticalJump),
        ..Config::default()
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let t0 = Instant::now();
        let s: f64 = (0..n)
            .into_par_iter()
            .map(|_| run::summary(cfg.clone(), 1e-3, 8.0).unwrap().end_time)
            .sum();
        assert!(s.is_finite());
        n as f64 / t0.elapsed().as_secs_f64()
    })
}

struct Timed {
    wall: Vec<f64>,
    cpu: Vec<f64>,
    /// Baseline's wall over this one's, pair by pair.
    ratio: Vec<f64>,
}

/// `reps` runs of `args` (with the baseline's in turn, if any).
fn timed(bin: &Path, baseline: Option<&Path>, args: &[String], reps: usize) -> Timed {
    let mut t = Timed {
        wall: Vec::new(),
        cpu: Vec::new(),
        ratio: Vec::new(),
    };
    time(bin, args); // warm up (page cache, the first run's set-up)
    for _ in 0..reps {
        let (w, c) = time(bin, args);
        t.wall.push(w);
        t.cpu.push(c);
        if let Some(b) = baseline {
            let (wb, _) = time(b, args);
            t.ratio.push(wb / w);
        }
    }
    t
}

fn main() {
    // `cargo test --benches` runs this with --bench absent: be quick then.
    let quick = !std::env::args().any(|a| a == "--bench");
    let (n, reps) = if quick { (20, 1) } else { (2000, 5) };
    let bin = PathBuf::from(env!("CARGO_BIN_EXE_wheelbot"));
    let baseline = std::env::var_os("WHEELBOT_BASELINE").map(PathBuf::from);
    let dir = tempfile::tempdir().unwrap();
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!(
        "whole commands at their defaults (full model, vertical jump, 8 s, --dt 1e-3); load average {}",
        load.split_whitespace().next().unwrap_or("?")
    );
    if let Some(b) = &baseline {
        println!(
            "  baseline: {} (ratios: baseline time / this one's)",
            b.display()
        );
    }
    let s = |x: &str| x.to_string();
    for threads in [1, 2] {
        let out = dir.path().join("sweep.csv");
        let args = vec![
            s("sweep"),
            s("--vary"),
            format!("mu=0.4:0.4:{n}"),
            s("--threads"),
            threads.to_string(),
            s("--out"),
            out.display().to_string(),
        ];
        let t = timed(&bin, baseline.as_deref(), &args, reps);
        let lib = library_rate(threads, n);
        let wall = median(t.wall);
        let cli = n as f64 / wall;
        println!(
            "  sweep, {n} runs, {threads} thread(s): {cli:6.0} runs/s ({:.3} ms CPU per run); \
             run::summary in process: {lib:6.0} runs/s; command / library x{:.2}",
            1e3 * median(t.cpu) / n as f64,
            cli / lib
        );
        if !t.ratio.is_empty() {
            println!(
                "    baseline: x{:.2} the time (pairs: {})",
                median(t.ratio.clone()),
                t.ratio
                    .iter()
                    .map(|r| format!("{r:.2}"))
                    .collect::<Vec<_>>()
                    .join(" ")
            );
        }
    }
    if quick {
        return;
    }
    for threads in [1, 2] {
        let args = vec![
            s("optimize"),
            s("--threads"),
            threads.to_string(),
            s("--out-dir"),
            dir.path().join("optimize").display().to_string(),
        ];
        let t = timed(&bin, baseline.as_deref(), &args, reps);
        println!(
            "  optimize, {threads} thread(s): {:.3} s wall, {:.3} s CPU",
            median(t.wall),
            median(t.cpu)
        );
        if !t.ratio.is_empty() {
            println!(
                "    baseline: x{:.2} the time (pairs: {})",
                median(t.ratio.clone()),
                t.ratio
                    .iter()
                    .map(|r| format!("{r:.2}"))
                    .collect::<Vec<_>>()
                    .join(" ")
            );
        }
    }
}
