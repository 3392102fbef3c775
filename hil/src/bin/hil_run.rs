//! `hil-run`: the paper's jump (or a constant reference) with the real
//! motor driver in the loop, at wall-clock pace; prints the loop figures.
//!
//!     hil-run --interface can0 --reference vertical-jump --can-log run.log --csv run.csv

use clap::{Parser, ValueEnum};
use std::io::Write;
use std::path::PathBuf;
use std::time::Duration;
use wheelbot::control::{Profile, Reference};
use wheelbot::physics::Params;
use wheelbot::sim::{Config, Plant};
use wheelbot_hil::candump::CanLog;
use wheelbot_hil::driver::{ConnectOptions, Tinymovr};
use wheelbot_hil::plant::HilPlant;
use wheelbot_hil::transport::socket::SocketBus;

#[derive(Clone, Copy, ValueEnum)]
enum Ref {
    VerticalJump,
    HorizontalJump,
}

#[derive(Parser)]
#[command(
    name = "hil-run",
    version,
    about = "Run wheelbot with the Tinymovr driver in the loop"
)]
struct Args {
    /// SocketCAN interface of the driver (required: nothing talks to
    /// hardware by default).
    #[arg(long)]
    interface: String,
    #[arg(long, default_value_t = 1)]
    node: u8,
    #[arg(long, value_enum, default_value = "vertical-jump")]
    reference: Ref,
    /// Communication step (s).
    #[arg(long, default_value_t = 1e-3)]
    step: f64,
    /// Stop here if the robot has not landed.
    #[arg(long, default_value_t = 6.0)]
    t_end: f64,
    /// The driver's watchdog timeout (s).
    #[arg(long, default_value_t = 0.1)]
    watchdog: f64,
    /// Reply timeout (s) and missed replies in a row that end the run.
    #[arg(long, default_value_t = 0.02)]
    reply_timeout: f64,
    #[arg(long, default_value_t = 3)]
    max_missed: u32,
    /// Every frame, in candump log format.
    #[arg(long)]
    can_log: Option<PathBuf>,
    /// Every output at every step.
    #[arg(long)]
    csv: Option<PathBuf>,
}

fn run(a: &Args) -> Result<serde_json::Value, String> {
    let p = Params::default();
    let opts = ConnectOptions {
        node: a.node,
        reply_timeout: Duration::from_secs_f64(a.reply_timeout),
        max_missed: a.max_missed,
        watchdog: Duration::from_secs_f64(a.watchdog),
        current_limit: p.tau_max / p.k_t,
        ..ConnectOptions::default()
    };
    let filter = (u32::from(a.node) << 21, 0xFF << 21);
    let bus =
        SocketBus::open(&a.interface, &[filter]).map_err(|e| format!("{}: {e}", a.interface))?;
    let log = match &a.can_log {
        Some(p) => {
            Some(CanLog::create(p, &a.interface).map_err(|e| format!("{}: {e}", p.display()))?)
        }
        None => None,
    };
    let driver = Tinymovr::connect(Box::new(bus), opts, log).map_err(|e| e.to_string())?;
    let fw = driver.firmware().name;
    let profile = match a.reference {
        Ref::VerticalJump => Profile::VerticalJump,
        Ref::HorizontalJump => Profile::HorizontalJump,
    };
    let cfg = Config {
        reference: Reference::Profile(profile),
        ..Config::default()
    };
    let mut hil = HilPlant::new(driver, cfg).map_err(|e| e.to_string())?;
    let mut csv = match &a.csv {
        Some(p) => Some(std::io::BufWriter::new(
            std::fs::File::create(p).map_err(|e| e.to_string())?,
        )),
        None => None,
    };
    if let Some(w) = &mut csv {
        writeln!(
            w,
            "time,x,y,phi,psi,psi_dot,psi_dot_target,I_q,tau,lambda_2,phase"
        )
        .map_err(|e| e.to_string())?;
    }
    let mut liftoff = None;
    let result = loop {
        if hil.terminated() || hil.time() >= a.t_end - 1e-9 {
            break Ok(());
        }
        if let Err(e) = hil.advance(a.step) {
            break Err(e.to_string());
        }
        let o = hil.outputs();
        if liftoff.is_none() && o.jumps > 0 {
            liftoff = Some(o.time);
        }
        if let Some(w) = &mut csv {
            writeln!(
                w,
                "{},{},{},{},{},{},{},{},{},{},{}",
                o.time,
                o.x,
                o.y,
                o.phi,
                o.psi,
                o.psi_dot,
                o.psi_dot_target,
                o.i_q,
                o.tau,
                o.lambda_2,
                o.phase as i32
            )
            .map_err(|e| e.to_string())?;
        }
    };
    hil.driver().close();
    let s = hil.stats.clone();
    let steps = s.steps.max(1) as f64;
    let summary = serde_json::json!({
        "firmware": fw,
        "steps": s.steps,
        "end_time": hil.time(),
        "terminated": hil.terminated(),
        "liftoff_time": liftoff,
        "missed_deadlines": s.missed_deadlines,
        "max_jitter_us": s.max_jitter.as_secs_f64() * 1e6,
        "mean_jitter_us": s.sum_jitter.as_secs_f64() * 1e6 / steps,
        "frames": hil.driver().frames,
        "error": result.as_ref().err(),
    });
    match result {
        Ok(()) => Ok(summary),
        Err(e) => Err(format!("{e}\n{summary}")),
    }
}

fn main() {
    let a = Args::parse();
    match run(&a) {
        Ok(s) => println!("{s}"),
        Err(e) => {
            eprintln!("hil-run: {e}");
            std::process::exit(1);
        }
    }
}
