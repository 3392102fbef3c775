//! `fmu-fuzz`: random FMI 2.0 call sequences against an FMU, one child
//! process per seed under a watchdog. See the crate docs and the README.

use clap::Parser;
use fmu_fuzz::run::{Fuzzer, Progress, Totals};
use fmu_fuzz::target::Target;
use std::path::PathBuf;
use std::process::{Command, ExitCode, Stdio};
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

#[derive(Parser)]
#[command(
    about = "Random FMI 2.0 call sequences against an FMU's C ABI, checked against the standard's state machine"
)]
struct Args {
    /// The FMU (.fmu) to test.
    #[arg(long, default_value = "target/fmu/WheelPendulum.fmu")]
    fmu: PathBuf,
    /// First seed; seeds `seed .. seed + seeds` are run.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Number of seeds (each in its own child process).
    #[arg(long, default_value_t = 1)]
    seeds: u64,
    /// FMI calls per seed.
    #[arg(long, default_value_t = 100_000)]
    calls: u64,
    /// A call that takes longer than this (s) is a hang.
    #[arg(long, default_value_t = 10.0)]
    call_timeout: f64,
    /// Print every call (to read the calls leading to a finding: one seed, `--calls` up to it).
    #[arg(long)]
    trace: bool,
    /// Run one seed in this process (what the parent starts).
    #[arg(long, hide = true)]
    child: bool,
}

fn child(a: &Args) -> ExitCode {
    let t = match Target::open(&a.fmu) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("fmu-fuzz: {e}");
            return ExitCode::from(2);
        }
    };
    let progress: &'static Progress = Box::leak(Box::default());
    let timeout = Duration::from_secs_f64(a.call_timeout);
    let epoch = Instant::now();
    // The watchdog: a call running longer than the timeout is a hang;
    // report it and end the process (a stuck call cannot be cancelled).
    std::thread::spawn(move || loop {
        std::thread::sleep(Duration::from_millis(50));
        let started = progress.started_ns.load(Ordering::Acquire);
        if started == 0 {
            continue;
        }
        let running = epoch
            .elapsed()
            .saturating_sub(Duration::from_nanos(started));
        if running > timeout {
            let f = *progress.current.lock().unwrap_or_else(|p| p.into_inner());
            let n = progress.calls.load(Ordering::Relaxed);
            println!(
                "{}",
                serde_json::json!({"hang": {"call": n, "function": f, "seconds": running.as_secs_f64()}})
            );
            std::process::exit(3);
        }
    });
    let _ = epoch;
    let mut f = Fuzzer::new(&t, a.seed, a.trace, progress);
    let totals = f.run(a.calls);
    println!("{}", serde_json::to_string(&totals).expect("serializes"));
    if totals.unexpected > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    }
}

fn main() -> ExitCode {
    let a = Args::parse();
    if a.child {
        return child(&a);
    }
    let me = std::env::current_exe().expect("own path");
    let started = Instant::now();
    let mut all = Totals::default();
    let (mut hangs, mut crashes) = (0u64, 0u64);
    for seed in a.seed..a.seed + a.seeds {
        let out = Command::new(&me)
            .arg("--child")
            .args(["--fmu".as_ref(), a.fmu.as_os_str()])
            .args(["--seed", &seed.to_string()])
            .args(["--calls", &a.calls.to_string()])
            .args(["--call-timeout", &a.call_timeout.to_string()])
            .args(a.trace.then_some("--trace"))
            .stderr(Stdio::inherit())
            .output()
            .expect("run the child");
        let text = String::from_utf8_lossy(&out.stdout);
        let last = text.lines().last().unwrap_or("");
        match serde_json::from_str::<serde_json::Value>(last) {
            Ok(v) if v.get("hang").is_some() => {
                hangs += 1;
                println!("seed {seed}: HANG {}", v["hang"]);
            }
            Ok(v) => {
                let t: Totals = Totals {
                    seed,
                    calls: v["calls"].as_u64().unwrap_or(0),
                    unexpected: v["unexpected"].as_u64().unwrap_or(0),
                    ..Totals::default()
                };
                all.calls += t.calls;
                all.unexpected += t.unexpected;
                for (k, x) in all.by_status.iter_mut().enumerate() {
                    *x += v["by_status"][k].as_u64().unwrap_or(0);
                }
                for key in [
                    "instances",
                    "states",
                    "steps_ok",
                    "steps_discard",
                    "model_failures",
                    "crafted_refused",
                    "crafted_accepted",
                    "state_calls_unknown",
                ] {
                    let add = v[key].as_u64().unwrap_or(0);
                    match key {
                        "instances" => all.instances += add,
                        "states" => all.states += add,
                        "steps_ok" => all.steps_ok += add,
                        "steps_discard" => all.steps_discard += add,
                        "model_failures" => all.model_failures += add,
                        "crafted_refused" => all.crafted_refused += add,
                        "state_calls_unknown" => all.state_calls_unknown += add,
                        _ => all.crafted_accepted += add,
                    }
                }
                if let Some(f) = v["findings"].as_array() {
                    for x in f.iter().take(5) {
                        all.findings.push(x.as_str().unwrap_or("").to_string());
                    }
                }
                println!(
                    "seed {seed}: {} calls, {} unexpected",
                    t.calls, t.unexpected
                );
            }
            Err(_) => {
                crashes += 1;
                println!("seed {seed}: CRASH ({}), last output {last:?}", out.status);
            }
        }
    }
    let summary = serde_json::json!({
        "seeds": a.seeds,
        "calls": all.calls,
        "hangs": hangs,
        "crashes": crashes,
        "unexpected": all.unexpected,
        "by_status": {"ok": all.by_status[0], "warning": all.by_status[1], "discard": all.by_status[2], "error": all.by_status[3], "fatal": all.by_status[4], "pending": all.by_status[5]},
        "instances": all.instances,
        "states": all.states,
        "steps_ok": all.steps_ok,
        "steps_discard": all.steps_discard,
        "model_failures": all.model_failures,
        "crafted_refused": all.crafted_refused,
        "crafted_accepted": all.crafted_accepted,
        "state_calls_unknown": all.state_calls_unknown,
        "seconds": started.elapsed().as_secs_f64(),
        "findings": all.findings,
    });
    println!("{}", serde_json::to_string_pretty(&summary).expect("json"));
    if hangs + crashes + all.unexpected > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    }
}
