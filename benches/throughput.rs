//! Throughput of whole runs: the full contact model's 8 s vertical jump
//! (about 750 steps, some twenty flights and bounces) through the library
//! functions the commands call for each run, per second on one thread and
//! on every core, with the per-run CPU time:
//!
//! - `run::summary`, the entry point for "run this `Config` to `t_end`
//!   and give me its `Summary`" (each row of `wheelbot sweep`; batches of
//!   runs from other front ends call it too), at the default 1 ms grid;
//! - `design::evaluate`, what `wheelbot optimize` scores each candidate
//!   with (here `total-distance`, decided only at the end, so every run
//!   goes to 8 s);
//!
//! and, next to them, one run of the same case through the FMU with fmpy
//! (when `.venv/bin/python` and the built FMU are there). The whole
//! commands are timed by `benches/cli.rs`. Prints the figures and their
//! ratios; no harness.
//!
//!     cargo bench --bench throughput

use rayon::prelude::*;
use std::time::Instant;
use wheelbot::cli::run;
use wheelbot::control::{Profile, Reference};
use wheelbot::design::{evaluate, Objective};
use wheelbot::sim::Config;

fn config(rtol: f64) -> Config {
    Config {
        reference: Reference::Profile(Profile::VerticalJump),
        rtol,
        ..Config::default() // the full contact model
    }
}

/// One run through `run::summary`; its end time, to keep it observed.
fn summary_run(rtol: f64) -> f64 {
    run::summary(config(rtol), 1e-3, 8.0).unwrap().end_time
}

/// One run through `design::evaluate`, as `optimize` scores a candidate.
fn evaluate_run(rtol: f64) -> f64 {
    let obj = Objective::parse("total-distance").unwrap();
    evaluate(config(rtol), &obj, 1e-3, 8.0).unwrap().score
}

/// This process's CPU time (user + system, s), from /proc (clock ticks of
/// 10 ms: fine over runs of seconds).
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // Fields after the command name's closing parenthesis; utime and stime
    // are the 14th and 15th fields of the line.
    let rest = stat.rsplit_once(')').map_or("", |(_, r)| r);
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |i: usize| f.get(i).and_then(|x| x.parse::<f64>().ok());
    match (tick(11), tick(12)) {
        (Some(u), Some(s)) => (u + s) / 100.0,
        _ => f64::NAN,
    }
}

/// Runs per wall-clock second and per CPU second of `n` runs on a pool of
/// `threads`. On a shared machine the wall figure depends on the others'
/// load; the CPU figure does not (much).
fn rate(threads: usize, n: usize, one: &(dyn Fn() -> f64 + Sync)) -> (f64, f64) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let (t0, c0) = (Instant::now(), cpu_seconds());
        let s: f64 = (0..n).into_par_iter().map(|_| one()).sum();
        assert!(s.is_finite());
        let wall = t0.elapsed().as_secs_f64();
        (n as f64 / wall, n as f64 / (cpu_seconds() - c0))
    })
}

/// Seconds of one fmpy run of the same case (`simulate_fmu` of the
/// vertical jump, full model, 1 ms steps, 8 s), best of 3.
fn fmpy_seconds() -> Option<f64> {
    let root = env!("CARGO_MANIFEST_DIR");
    let py = format!("{root}/.venv/bin/python");
    let fmu = format!("{root}/target/fmu/WheelPendulum.fmu");
    if !std::path::Path::new(&py).exists() || !std::path::Path::new(&fmu).exists() {
        return None;
    }
    let script = format!(
        "import time\nfrom fmpy import simulate_fmu\nbest = 1e9\nfor _ in range(3):\n    t0 = time.perf_counter()\n    simulate_fmu({fmu:?}, start_values={{'reference': 1, 'contact_model': 1}}, step_size=1e-3, output_interval=1e-3, stop_time=8.0, output=['x', 'y'])\n    best = min(best, time.perf_counter() - t0)\nprint(best)\n"
    );
    let out = std::process::Command::new(py)
        .args(["-c", &script])
        .output()
        .ok()?;
    String::from_utf8_lossy(&out.stdout).trim().parse().ok()
}

fn main() {
    // `cargo test --benches` runs this with --bench absent: be quick then.
    let quick = !std::env::args().any(|a| a == "--bench");
    let n = if quick { 20 } else { 2000 };
    let cores = std::thread::available_parallelism().map_or(1, |c| c.get());
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!(
        "full-model vertical jump, 8 s, 1 ms grid, {n} runs; load average {}",
        load.split_whitespace().next().unwrap_or("?")
    );
    let mut summary_single = 0.0;
    let cases: [(&str, f64, &(dyn Fn() -> f64 + Sync)); 3] = [
        ("run::summary (sweep)", 1e-9, &|| summary_run(1e-9)),
        ("design::evaluate (optimize)", 1e-9, &|| evaluate_run(1e-9)),
        ("run::summary (sweep)", 1e-6, &|| summary_run(1e-6)),
    ];
    for (name, rtol, one) in cases {
        one(); // warm up
        let (single, single_cpu) = rate(1, n, one);
        let (all, all_cpu) = rate(cores, n, one);
        if summary_single == 0.0 {
            summary_single = single;
        }
        println!("  {name}, rtol {rtol:e}:");
        println!(
            "    1 thread:  {single:7.0} runs/s wall, {single_cpu:7.0} per CPU second ({:.3} ms per run)",
            1e3 / single_cpu
        );
        println!(
            "    {cores} threads: {all:7.0} runs/s wall (x{:.2} of one thread), {all_cpu:7.0} per CPU second; \
             an idle {cores}-core machine: ~{:.0} runs/s",
            all / single,
            all_cpu * cores as f64
        );
    }
    match fmpy_seconds() {
        Some(s) => println!(
            "  fmpy, one run through the FMU (rtol 1e-9): {:.3} s = {:.0} x one in-process run",
            s,
            s * summary_single
        ),
        None => println!("  fmpy: no .venv/bin/python or target/fmu/WheelPendulum.fmu; skipped"),
    }
}
