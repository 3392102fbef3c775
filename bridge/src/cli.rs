//! The `wheelbot-bridge` program: `bridge` serves an FMU, `proxy-fmu`
//! packs the proxy FMU of a served instance. `wheelbot bridge ...` and
//! `wheelbot proxy-fmu ...` run it (the `wheelbot` binary links no Zenoh).

use crate::served::Limits;
use crate::server::{default_config, Bridge, Options};
use clap::{Args, Parser, Subcommand};
use serde_json::{Map, Value};
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "wheelbot-bridge",
    version,
    about = "Serve an FMI 2.0 CS FMU on Zenoh; pack a proxy FMU of a served instance"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
    /// Serve an FMU (default: the built WheelPendulum.fmu) on Zenoh.
    Bridge(BridgeArgs),
    /// Write an FMU whose functions forward to an instance a bridge serves.
    #[command(name = "proxy-fmu")]
    ProxyFmu(crate::proxy_pack::ProxyArgs),
}

/// Runs the program's command line.
pub fn main_with(cli: &Cli) -> Result<(), String> {
    match &cli.command {
        Command::Bridge(a) => run(a),
        Command::ProxyFmu(a) => crate::proxy_pack::run(a),
    }
}

#[derive(Debug, Args)]
pub struct BridgeArgs {
    /// The FMU to serve (default: the built target/fmu/WheelPendulum.fmu).
    #[arg(long)]
    pub fmu: Option<PathBuf>,
    /// Name of the instance; the default prefix is `wheelbot/<name>`.
    #[arg(long, default_value = "wheel")]
    pub name: String,
    /// Key prefix of the key space (default `wheelbot/<name>`).
    #[arg(long = "key", value_name = "PREFIX")]
    pub key: Option<String>,
    /// A Zenoh JSON5 config (client mode behind routers, TLS, access
    /// control...). Without it: peer mode on --listen, no scouting.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Endpoint of the embedded default config.
    #[arg(long, default_value = "tcp/127.0.0.1:7447")]
    pub listen: String,
    /// Free-running: step at wall-clock pace and publish every step.
    #[arg(long)]
    pub realtime: bool,
    /// Communication step of the real-time mode (s).
    #[arg(long, default_value_t = 1e-3)]
    pub step: f64,
    /// Set a parameter or input before the first step (value as JSON:
    /// a number, true/false, or a string). Repeatable.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// Hardware in the loop: the FMU drives the real motor driver on this
    /// SocketCAN interface (sets the FMU's `hil` = 1 and `hil_interface`).
    #[arg(long, value_name = "INTERFACE")]
    pub hil: Option<String>,
    /// With --hil: write every CAN frame to this file, candump log format.
    #[arg(long, value_name = "FILE", requires = "hil")]
    pub can_log: Option<PathBuf>,
    /// Preload the libpython of this interpreter (for pythonfmu FMUs).
    #[arg(long, value_name = "PYTHON")]
    pub python: Option<PathBuf>,
    /// Saved states held at most (`state/save` beyond is refused; free
    /// them with `state/drop`).
    #[arg(long, default_value_t = Limits::default().max_states)]
    pub max_states: usize,
}

/// The FMU that `cargo run --release -p fmu` builds, next to this program
/// (target/<profile>/../fmu) or in the source tree's target directory.
pub fn default_fmu() -> PathBuf {
    let near_exe = std::env::current_exe().ok().and_then(|e| {
        e.parent()?
            .parent()
            .map(|t| t.join("fmu").join("WheelPendulum.fmu"))
    });
    match near_exe {
        Some(p) if p.exists() => p,
        _ => PathBuf::from(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../target/fmu/WheelPendulum.fmu"
        )),
    }
}

fn parse_sets(sets: &[String]) -> Result<Map<String, Value>, String> {
    let mut m = Map::new();
    for s in sets {
        let (k, v) = s
            .split_once('=')
            .ok_or_else(|| format!("--set `{s}`: expected NAME=VALUE"))?;
        let value = serde_json::from_str(v.trim()).unwrap_or_else(|_| Value::String(v.to_string()));
        m.insert(k.trim().to_string(), value);
    }
    Ok(m)
}

pub fn options(a: &BridgeArgs) -> Result<Options, String> {
    if a.realtime && !(a.step.is_finite() && a.step > 0.0) {
        return Err(format!("--step must be positive, got {}", a.step));
    }
    let config = match &a.config {
        Some(f) => zenoh::Config::from_file(f).map_err(|e| format!("{}: {e}", f.display()))?,
        None => default_config(&a.listen)?,
    };
    Ok(Options {
        fmu: a.fmu.clone().unwrap_or_else(default_fmu),
        prefix: a
            .key
            .clone()
            .unwrap_or_else(|| format!("wheelbot/{}", a.name)),
        instance: a.name.clone(),
        config,
        realtime: a.realtime.then_some(a.step),
        start_values: {
            let mut m = parse_sets(&a.set)?;
            if let Some(iface) = &a.hil {
                m.insert("hil".into(), Value::from(1));
                m.insert("hil_interface".into(), Value::String(iface.clone()));
                if let Some(log) = &a.can_log {
                    m.insert(
                        "hil_can_log".into(),
                        Value::String(log.display().to_string()),
                    );
                }
            }
            m
        },
        python: a.python.clone(),
        limits: Limits {
            max_states: a.max_states,
            ..Limits::default()
        },
    })
}

/// The exit status when a second signal ends the bridge at once.
pub const EXIT_SECOND_SIGNAL: i32 = 130;

/// Serves until SIGINT, SIGTERM or SIGHUP, then terminates and frees the
/// instance (a hardware run sends its driver to idle) and returns. The
/// instance can only be terminated once the request in progress returns
/// (an FMU's fmi2DoStep cannot be interrupted), which for a huge step can
/// take long: a second signal then exits at once, without terminating the
/// instance (its memory goes with the process). Not with `--hil`: the
/// driver must be commanded to idle, and a hardware step keeps wall-clock
/// pace, so it ends soon anyway.
pub fn run(a: &BridgeArgs) -> Result<(), String> {
    let bridge = Bridge::start(options(a)?)?;
    let stop = bridge.stopper();
    let hil = a.hil.is_some();
    let signals = std::sync::atomic::AtomicUsize::new(0);
    ctrlc::set_handler(
        move || match signals.fetch_add(1, std::sync::atomic::Ordering::SeqCst) {
            0 => stop(),
            _ if hil => eprintln!(
                "bridge: stopping once the step in progress ends (a hardware run idles its \
                 driver first)"
            ),
            _ => {
                eprintln!(
                    "bridge: second signal: exiting now, without waiting for the request in \
                     progress (the instance is not terminated)"
                );
                std::process::exit(EXIT_SECOND_SIGNAL);
            }
        },
    )
    .map_err(|e| format!("cannot install the signal handler: {e}"))?;
    bridge.wait()
}
