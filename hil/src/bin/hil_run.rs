//! `hil-run`: the paper's jump with the real motor driver in the loop, at
//! wall-clock pace; prints the run's summary (JSON, stdout) and the loop
//! figures (stderr) at the end of every run, whatever ended it.
//!
//!     hil-run --interface can0 --reference vertical-jump --can-log run.log --csv run.csv
//!
//! Exit codes: 0 the run ended (landing or `--t-end`), 1 a fault (the
//! driver was sent to IDLE, unless the message says otherwise), 2 bad
//! arguments (nothing sent, no summary), 3 an output (CSV, CAN log,
//! stdout) could not be written, 130 SIGINT, 143 SIGTERM, 129 SIGHUP
//! (IDLE sent, log flushed, summary printed; a second signal changes
//! nothing: the first already ends every wait within a few ms). A signal
//! is held from the program's first instruction until its handler is in
//! place (before the arguments are parsed); one that comes while the
//! kernel and the dynamic loader start the program ends it, having done
//! nothing.

use clap::{Parser, ValueEnum};
use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Duration;
use wheelbot::control::{ControlMode, Profile, Reference};
use wheelbot::physics::Params;
use wheelbot::sim::{Config, Inputs, Plant};
use wheelbot_hil::candump::CanLog;
use wheelbot_hil::driver::{signal_name, ConnectOptions, HilError, Tinymovr};
use wheelbot_hil::plant::{HilOptions, HilPlant};
use wheelbot_hil::transport::socket::SocketBus;

#[derive(Clone, Copy, ValueEnum)]
enum Ref {
    VerticalJump,
    HorizontalJump,
}

#[derive(Clone, Copy, PartialEq, ValueEnum)]
enum Control {
    /// The driver in velocity mode: its PI loop follows `psi_dot_ref`.
    Velocity,
    /// The driver in current mode; the host runs the paper's law
    /// `tau = k_p (psi_dot_ref - psi_dot)` at the step rate and sends
    /// `I_q = tau / K_t`.
    Torque,
}

#[derive(Parser)]
#[command(
    name = "hil-run",
    version,
    about = "Run wheelbot with the Tinymovr driver in the loop"
)]
struct Args {
    /// SocketCAN interface of the driver (required: nothing talks to
    /// hardware by default). `emulated` (or `emulated:silent-after=S`):
    /// an emulated driver in this process, on an in-memory wire (tests).
    #[arg(long)]
    interface: String,
    /// The driver's CAN node id (1..=255).
    #[arg(long, default_value_t = 1)]
    node: u32,
    #[arg(long, value_enum, default_value = "vertical-jump")]
    reference: Ref,
    #[arg(long, value_enum, default_value = "velocity")]
    control: Control,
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
    /// A step that wakes later than this (s) behind the wall-clock
    /// schedule ends the run with the driver in IDLE (default: half the
    /// watchdog timeout).
    #[arg(long)]
    max_lateness: Option<f64>,
    /// Run the loop at SCHED_FIFO with locked memory (where permitted; a
    /// message and normal priority where not).
    #[arg(long)]
    realtime: bool,
    #[arg(long, default_value_t = 80)]
    rt_priority: i32,
    /// Every frame, in candump log format.
    #[arg(long)]
    can_log: Option<PathBuf>,
    /// Every output at every step.
    #[arg(long)]
    csv: Option<PathBuf>,
}

/// Prints to stderr; a stderr that cannot be written is no reason to stop
/// (the exit code still says how the run ended).
macro_rules! note {
    ($($t:tt)*) => {{
        let _ = writeln!(std::io::stderr(), $($t)*);
    }};
}

/// Exit code of a run that ended but an output could not be written.
const EXIT_OUTPUT: i32 = 3;

/// The shortest step: a step's frames (a set-point, four reads and their
/// replies, about 900 bits) take about 0.9 ms at 1 Mbit/s.
const MIN_STEP: f64 = 1e-3;

struct Failure {
    message: String,
    code: i32,
    summary: Option<serde_json::Value>,
}

impl Failure {
    fn args(message: String) -> Failure {
        Failure {
            message,
            code: 2,
            summary: None,
        }
    }
}

/// A number as given, short (`1e-300`, not three hundred digits).
fn num(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-4..1e7).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

fn check_args(a: &Args) -> Result<(), String> {
    let (lo, hi) = wheelbot_hil::driver::NODE_RANGE;
    if !(u32::from(lo)..=u32::from(hi)).contains(&a.node) {
        return Err(format!(
            "--node {} must be within {} (the firmware's CAN ids)",
            a.node,
            wheelbot_hil::driver::range_text(lo, hi)
        ));
    }
    if let Some(spec) = a.interface.strip_prefix("emulated") {
        wheelbot_hil::emulator_runner::parse_spec(spec)
            .map_err(|e| format!("--interface {}: {e}", a.interface))?;
    }
    let within = |name: &str, x: f64, min: f64, max: f64| {
        if x.is_finite() && x >= min && x <= max {
            Ok(())
        } else {
            Err(format!(
                "--{name} {} must be within [{}, {}]",
                num(x),
                num(min),
                num(max)
            ))
        }
    };
    within("step", a.step, MIN_STEP, 0.1)
        .map_err(|e| format!("{e} (a step's frames take about 0.9 ms on a 1 Mbit/s bus)"))?;
    within("t-end", a.t_end, a.step, 3600.0).map_err(|e| format!("{e} (at least one step)"))?;
    let n = a.t_end / a.step;
    if (n - n.round()).abs() > 1e-6 {
        return Err(format!(
            "--t-end {} is not a whole number of steps of {} ({} steps)",
            num(a.t_end),
            num(a.step),
            num(n)
        ));
    }
    let (wd_lo, wd_hi) = wheelbot_hil::driver::WATCHDOG_RANGE;
    within("watchdog", a.watchdog, wd_lo, wd_hi)
        .map_err(|e| format!("{e} ({})", wheelbot_hil::driver::WATCHDOG_RANGE_WHY))?;
    // The driver hears from us once a step: a step as long as its watchdog
    // (as the firmware counts it, rounded down to its ticks) trips it
    // between two steps. Half of it leaves a step's lateness a margin.
    let wd_counted = wheelbot_hil::driver::counted_watchdog(a.watchdog);
    if wd_counted >= 2.0 / wheelbot_hil::driver::WATCHDOG_TICK_HZ && a.step > 0.5 * wd_counted {
        return Err(format!(
            "--step {} is longer than half the driver's watchdog timeout ({} s as the firmware \
             counts {} s): the watchdog would trip between steps; raise --watchdog or shorten the step",
            num(a.step),
            num(wd_counted),
            num(a.watchdog)
        ));
    }
    if let Some(m) = a.max_lateness {
        // Later than the watchdog (as the firmware counts it), the watchdog
        // trips first; below 0.1 ms the wake-up of an ordinary kernel alone
        // exceeds it.
        within("max-lateness", m, 1e-4, wd_counted).map_err(|e| {
            format!(
                "{e} (0.1 ms to the watchdog timeout, {} s as the firmware counts it)",
                num(wd_counted)
            )
        })?;
    }
    if let (Some(csv), Some(log)) = (&a.csv, &a.can_log) {
        if wheelbot::cli::outputs::same_file(csv, log) {
            return Err(format!(
                "--csv and --can-log are one file ({}): each needs its own",
                csv.display()
            ));
        }
    }
    within("reply-timeout", a.reply_timeout, 1e-3, 1.0)?;
    if !(1..=99).contains(&a.rt_priority) {
        return Err(format!(
            "--rt-priority {} must be within 1..=99 (SCHED_FIFO)",
            a.rt_priority
        ));
    }
    Ok(())
}

/// The node id, once [`check_args`] has checked it.
fn node(a: &Args) -> u8 {
    u8::try_from(a.node).expect("check_args takes only 1..=255")
}

/// The signals that stop a run with IDLE: Ctrl-C, `kill`, and a closed
/// terminal (an ssh session that drops).
const SIGNALS: [i32; 3] = [
    signal_hook::consts::SIGINT,
    signal_hook::consts::SIGTERM,
    signal_hook::consts::SIGHUP,
];

/// The bus: SocketCAN, or an emulated driver on an in-memory wire.
fn open_bus(
    a: &Args,
    emulated: &mut Option<wheelbot_hil::emulator_runner::Background>,
) -> Result<Box<dyn wheelbot_hil::transport::Bus>, String> {
    if let Some(spec) = a.interface.strip_prefix("emulated") {
        let faults = wheelbot_hil::emulator_runner::parse_spec(spec)?;
        let (bus, emu) = wheelbot_hil::emulator_runner::Background::start(node(a), faults);
        *emulated = Some(emu);
        return Ok(Box::new(bus));
    }
    let filter = (u32::from(node(a)) << 21, 0xFF << 21);
    SocketBus::open(&a.interface, &[filter])
        .map(|b| Box::new(b) as Box<dyn wheelbot_hil::transport::Bus>)
        .map_err(|e| format!("{}: {e}", a.interface))
}

/// The CSV file: checked before anything is sent, emptied only once the
/// driver is connected (a failed connect leaves an earlier file as it was;
/// a file this run created is removed).
struct Csv {
    path: PathBuf,
    file: Option<std::io::BufWriter<std::fs::File>>,
    existed: bool,
}

impl Csv {
    fn open(path: &std::path::Path) -> std::io::Result<Csv> {
        let existed = path.exists();
        let file = std::fs::OpenOptions::new()
            .write(true)
            .create(true)
            .truncate(false)
            .open(path)?;
        Ok(Csv {
            path: path.to_path_buf(),
            file: Some(std::io::BufWriter::new(file)),
            existed,
        })
    }

    fn start(&mut self) -> std::io::Result<()> {
        let w = self.file.as_mut().expect("open");
        // A regular file is emptied; a device (/dev/null) cannot be.
        if w.get_ref().metadata()?.is_file() {
            w.get_ref().set_len(0)?;
        }
        writeln!(
            w,
            "time,x,y,phi,psi,psi_dot,psi_dot_target,I_q,tau,lambda_2,phase"
        )
    }

    fn unused(mut self) {
        self.file = None;
        if !self.existed {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

/// The summary of a run that ended before its loop: the same fields as at
/// the end of a loop, `null` where it never got.
fn early_summary(a: &Args, error: &str) -> serde_json::Value {
    serde_json::json!({
        "firmware": null,
        "control": if a.control == Control::Torque { "torque" } else { "velocity" },
        "step": a.step,
        "steps": 0,
        "end_time": 0.0,
        "terminated": false,
        "liftoff_time": null,
        "loop": null,
        "missed_deadlines": null,
        "max_lateness": null,
        "realtime": null,
        "frames": null,
        "stale_replies": null,
        "clamped_setpoints": null,
        "error": error,
    })
}

fn exit_code(signal: &AtomicUsize, otherwise: i32) -> i32 {
    match signal.load(Ordering::Relaxed) {
        0 => otherwise,
        sig => 128 + sig as i32,
    }
}

fn run(a: &Args, signal: &Arc<AtomicUsize>) -> Result<serde_json::Value, Failure> {
    check_args(a).map_err(Failure::args)?;
    let p = Params::default();
    let opts = ConnectOptions {
        node: node(a),
        reply_timeout: Duration::from_secs_f64(a.reply_timeout),
        max_missed: a.max_missed,
        watchdog: Duration::from_secs_f64(a.watchdog),
        current_limit: p.tau_max / p.k_t,
        current_mode: a.control == Control::Torque,
        ..ConnectOptions::default()
    };
    opts.validate().map_err(|e| Failure::args(e.to_string()))?;
    let mut csv = match &a.csv {
        Some(p) => Some(Csv::open(p).map_err(|e| Failure::args(format!("{}: {e}", p.display())))?),
        None => None,
    };
    let log = match &a.can_log {
        Some(p) => Some(
            CanLog::create(p, &a.interface)
                .map_err(|e| Failure::args(format!("{}: {e}", p.display())))?,
        ),
        None => None,
    };
    // From here on the run has started: every end prints a summary.
    let early = |csv: Option<Csv>, message: String| {
        if let Some(c) = csv {
            c.unused();
        }
        Failure {
            code: exit_code(signal, 1),
            summary: Some(early_summary(a, &message)),
            message,
        }
    };
    let mut emulated = None;
    let bus = match open_bus(a, &mut emulated) {
        Ok(b) => b,
        Err(e) => return Err(early(csv, e)),
    };
    let rt = a.realtime.then(|| {
        let rt = wheelbot_hil::realtime::enable(a.rt_priority);
        note!("hil-run: {rt}");
        rt
    });
    let driver = match Tinymovr::connect_with_stop(bus, opts, log, Some(signal.clone())) {
        Ok(d) => d,
        Err(e) => return Err(early(csv, e.to_string())),
    };
    let fw = driver.firmware().name;
    let warnings = driver.warnings_at_connect.warnings();
    if !warnings.is_empty() {
        note!("hil-run: the driver warns at connect: {warnings}");
    }
    let profile = match a.reference {
        Ref::VerticalJump => Profile::VerticalJump,
        Ref::HorizontalJump => Profile::HorizontalJump,
    };
    let cfg = Config {
        reference: Reference::Profile(profile),
        control: match a.control {
            Control::Velocity => ControlMode::Proportional,
            Control::Torque => ControlMode::Torque,
        },
        ..Config::default()
    };
    let reference = cfg.reference.clone();
    let hil_opts = HilOptions {
        max_lateness: a.max_lateness.map(Duration::from_secs_f64),
        expected_steps: (a.t_end / a.step).round() as usize + 1,
    };
    let mut hil = match HilPlant::with_options(driver, cfg, hil_opts) {
        Ok(h) => h,
        Err(e) => return Err(early(csv, e.to_string())),
    };
    let mut output_error: Option<String> = None;
    if let Some(c) = &mut csv {
        if let Err(e) = c.start() {
            output_error = Some(format!("csv: {e}"));
        }
    }
    let mut liftoff = None;
    // Steps completed (one CSV row each); the loop figures also count a
    // step that ended the run.
    let mut done: u64 = 0;
    let steps = (a.t_end / a.step).round() as u64;
    // An output that failed stops the run (IDLE) and sets the exit code.
    let mut output_failed = output_error.is_some();
    let result: Result<(), String> = loop {
        if let Some(e) = output_error.take() {
            break Err(hil.driver().abort(HilError::Output(e)).to_string());
        }
        let sig = signal.load(Ordering::Relaxed);
        if sig != 0 {
            break Err(hil
                .driver()
                .abort(HilError::Interrupted(signal_name(sig)))
                .to_string());
        }
        if hil.terminated() || done >= steps {
            break Ok(());
        }
        if a.control == Control::Torque {
            // The paper's proportional law on the measured rate.
            let o = hil.outputs();
            let r = reference.value(o.time, 0.0);
            let tau = p.k_p * (r - o.psi_dot);
            let set = hil.set_inputs(Inputs {
                tau_cmd: tau,
                ..Inputs::default()
            });
            if let Err(e) = set {
                break Err(hil
                    .driver()
                    .abort(HilError::BadSetpoint(e.to_string()))
                    .to_string());
            }
        }
        if let Err(e) = hil.advance(a.step) {
            let m = e.to_string();
            // A signal seen inside the step (a wait for replies) reads as
            // one seen between steps: "interrupted by SIGINT; ...".
            if signal.load(Ordering::Relaxed) != 0 {
                if let Some(rest) = m.strip_prefix("hardware: ") {
                    break Err(rest.to_string());
                }
            }
            break Err(m);
        }
        done += 1;
        let o = hil.outputs();
        if liftoff.is_none() && o.jumps > 0 {
            liftoff = Some(o.time);
        }
        if let Some(w) = csv.as_mut().and_then(|c| c.file.as_mut()) {
            let r = writeln!(
                w,
                "{},{},{},{},{},{},{},{},{},{},{}",
                o.time,
                o.x,
                o.y,
                o.phi,
                o.psi,
                o.psi_dot,
                // As the simulation's output of that name: the reference
                // at the row's time (in torque mode the one the host's
                // law takes for the next step; the plant says 0, as the
                // simulation's torque mode does).
                if a.control == Control::Torque {
                    reference.value(o.time, 0.0)
                } else {
                    o.psi_dot_target
                },
                o.i_q,
                o.tau,
                o.lambda_2,
                o.phase as i32
            );
            if let Err(e) = r {
                output_error = Some(format!("csv: {e}"));
                output_failed = true;
            }
        }
    };
    hil.driver().close();
    if let Some(w) = csv.as_mut().and_then(|c| c.file.as_mut()) {
        if let Err(e) = w.flush() {
            output_error.get_or_insert(format!("csv: {e}"));
        }
    }
    // (The driver stopped at the first failed log write; reported here
    // unless that stop is the run's error already.)
    if let Some(e) = hil.driver().log_error() {
        output_failed = true;
        let e = format!("CAN log: {e}");
        if !result.as_ref().err().is_some_and(|m| m.contains(&e)) {
            output_error.get_or_insert(e);
        }
    }
    output_failed |= output_error.is_some();
    drop(emulated);
    let s = hil.stats.clone();
    note!("hil-run: loop: {s}");
    let d = hil.driver().stats();
    let error = match (&result, &output_error) {
        (Err(e), _) => Some(e.clone()),
        (Ok(()), Some(o)) => Some(format!("output: {o}")),
        (Ok(()), None) => None,
    };
    let summary = serde_json::json!({
        "firmware": fw,
        "control": if a.control == Control::Torque { "torque" } else { "velocity" },
        "step": a.step,
        "steps": done,
        "end_time": hil.time(),
        "terminated": hil.terminated(),
        "liftoff_time": liftoff,
        "loop": s.to_json(),
        "missed_deadlines": s.missed_deadlines,
        "max_lateness": hil.max_lateness().as_secs_f64(),
        "realtime": rt.as_ref().map(|r| r.to_string()),
        "frames": d.frames,
        "stale_replies": d.stale_replies,
        "clamped_setpoints": d.clamped,
        "error": error,
    });
    match (result, output_error) {
        (Ok(()), None) => Ok(summary),
        (Err(message), o) => Err(Failure {
            message: match o {
                Some(o) => format!("{message} (and {o})"),
                None => message,
            },
            code: exit_code(signal, if output_failed { EXIT_OUTPUT } else { 1 }),
            summary: Some(summary),
        }),
        (Ok(()), Some(o)) => Err(Failure {
            message: format!("output: {o}"),
            code: exit_code(signal, EXIT_OUTPUT),
            summary: Some(summary),
        }),
    }
}

/// The signals' set, for the process's mask.
fn signal_set() -> libc::sigset_t {
    // SAFETY: sigemptyset initialises the set before sigaddset uses it.
    unsafe {
        let mut set: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        for sig in SIGNALS {
            libc::sigaddset(&mut set, sig);
        }
        set
    }
}

/// Blocks the stop signals as soon as the program runs, before Rust's own
/// start-up and `main` (an ELF constructor, run by the dynamic loader once
/// the libraries are loaded): one that arrives between here and
/// [`catch_signals`] is held pending and then handled, instead of ending
/// the process by its default action with no summary (red team, issue 10:
/// a SIGTERM in the first milliseconds of a run). Only the kernel's exec
/// and the loader's work come before this.
extern "C" fn block_signals_early() {
    let set = signal_set();
    // SAFETY: a plain sigprocmask on an initialised set; single-threaded.
    unsafe {
        libc::pthread_sigmask(libc::SIG_BLOCK, &set, std::ptr::null_mut());
    }
    // A standard descriptor the parent closed (`>&-`) must not be taken
    // by the CSV or the CAN log (the summary would land there): held by
    // /dev/null, and remembered, before Rust's start-up reopens it itself.
    wheelbot::cli::hold_standard_descriptors();
}

#[used]
#[link_section = ".init_array"]
static BLOCK_SIGNALS_EARLY: extern "C" fn() = block_signals_early;

/// Installs the stop flag's handlers, then unblocks the signals: a signal
/// that came before (held pending since [`block_signals_early`], or by a
/// mask the parent left blocked across exec) is delivered to the handler
/// now, not left for never.
fn catch_signals() -> Arc<AtomicUsize> {
    let signal = Arc::new(AtomicUsize::new(0));
    for sig in SIGNALS {
        // The first and any later one ask the run to stop (the waits for
        // replies look every few ms); none ends the process before IDLE,
        // the log's flush and the summary.
        signal_hook::flag::register_usize(sig, signal.clone(), sig as usize)
            .expect("signal handler");
    }
    let set = signal_set();
    // SAFETY: an initialised set and the calling thread's mask (the only
    // thread yet; the threads started later inherit it).
    unsafe {
        libc::pthread_sigmask(libc::SIG_UNBLOCK, &set, std::ptr::null_mut());
    }
    signal
}

fn main() {
    // Before the arguments are parsed: a signal during that is seen by the
    // run (a run that starts prints a summary); with bad arguments nothing
    // starts and the exit code is 2 as always.
    let signal = catch_signals();
    let a = Args::parse();
    let (summary, code, message) = match run(&a, &signal) {
        Ok(s) => (Some(s), 0, None),
        Err(f) => (f.summary, f.code, Some(f.message)),
    };
    if let Some(m) = &message {
        note!("hil-run: {m}");
    }
    let mut code = code;
    if let Some(s) = summary {
        let mut out = std::io::stdout().lock();
        // A closed pipe is EPIPE here (Rust ignores SIGPIPE), not a panic.
        let written = if wheelbot::cli::STDOUT_WAS_CLOSED.load(Ordering::Relaxed) {
            Err(std::io::Error::other("standard output is closed"))
        } else {
            writeln!(out, "{s}").and_then(|()| out.flush())
        };
        if let Err(e) = written {
            note!("hil-run: stdout: the summary could not be written: {e}");
            if code == 0 {
                code = EXIT_OUTPUT;
            }
        }
    }
    std::process::exit(code);
}
