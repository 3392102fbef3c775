//! `tinymovr-emu`: a Tinymovr R5.1 on a SocketCAN interface, turning the
//! wheel–pendulum model (for tests, demos and development without the
//! robot).

use clap::Parser;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;
use wheelbot::physics::Params;
use wheelbot_hil::candump::CanLog;
use wheelbot_hil::emulator::{Emulator, Faults};
use wheelbot_hil::tinymovr::spec::{self, FIRMWARES};
use wheelbot_hil::transport::socket::SocketBus;

#[derive(Parser)]
#[command(
    name = "tinymovr-emu",
    version,
    about = "A Tinymovr R5.1 emulator on SocketCAN"
)]
struct Args {
    /// SocketCAN interface (e.g. vcan0).
    #[arg(long, required_unless_present = "print_spec")]
    interface: Option<String>,
    /// CAN node id.
    #[arg(long, default_value_t = 1)]
    node: u8,
    /// Firmware to emulate (its protocol and hash).
    #[arg(long, default_value = "3.1.x")]
    firmware: String,
    /// Driver and model time step (s).
    #[arg(long, default_value_t = 5e-4)]
    tick: f64,
    /// Fault: stop answering after this many seconds.
    #[arg(long)]
    silent_after: Option<f64>,
    /// Fault: latch the undervoltage error after this many seconds.
    #[arg(long)]
    error_after: Option<f64>,
    /// Fault: report this protocol hash.
    #[arg(long)]
    hash: Option<u32>,
    /// Write every frame in candump log format.
    #[arg(long)]
    can_log: Option<PathBuf>,
    /// Print the endpoint table of the supported firmwares as JSON and exit.
    #[arg(long)]
    print_spec: bool,
}

fn main() {
    let a = Args::parse();
    if a.print_spec {
        println!(
            "{}",
            serde_json::to_string_pretty(&spec::to_json()).expect("json")
        );
        return;
    }
    let interface = a.interface.expect("clap requires it");
    let Some(fw) = FIRMWARES.iter().find(|f| f.name == a.firmware) else {
        eprintln!(
            "tinymovr-emu: unknown firmware {} (known: {})",
            a.firmware,
            FIRMWARES
                .iter()
                .map(|f| f.name)
                .collect::<Vec<_>>()
                .join(", ")
        );
        std::process::exit(2);
    };
    let faults = Faults {
        silent_after: a.silent_after,
        error_at: a.error_after.map(|t| (t, spec::SYSTEM_ERROR_UNDERVOLTAGE)),
        hash: a.hash,
    };
    let mut emu = Emulator::new(fw, a.node, Params::default(), faults);
    // Only our node's frames (ids with our node field).
    let filter = (u32::from(a.node) << 21, 0xFF << 21);
    let mut bus = match SocketBus::open(&interface, &[filter]) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("tinymovr-emu: {interface}: {e}");
            std::process::exit(1);
        }
    };
    let log = a
        .can_log
        .as_ref()
        .map(|p| CanLog::create(p, &interface).expect("can log"));
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        ctrlc::set_handler(move || stop.store(true, Ordering::Relaxed)).expect("signal handler");
    }
    eprintln!(
        "tinymovr-emu: node {} firmware {} on {interface}",
        a.node, fw.name
    );
    if let Err(e) = wheelbot_hil::emulator_runner::run(
        &mut emu,
        &mut bus,
        Duration::from_secs_f64(a.tick),
        &stop,
        log,
    ) {
        eprintln!("tinymovr-emu: {e}");
        std::process::exit(1);
    }
    eprintln!(
        "tinymovr-emu: stopped at t = {:.3} s, state {}, watchdog trips {}",
        emu.time, emu.state, emu.watchdog_trips
    );
}
