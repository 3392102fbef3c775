//! `wheelbot`: simulate the wheel–pendulum robot (see README).

mod handover;

use clap::{Parser, Subcommand};
use wheelbot::cli::compare::CompareArgs;
use wheelbot::cli::simulate::{simulate, SimulateArgs};

#[derive(Parser)]
#[command(
    name = "wheelbot",
    version,
    about = "Pendulum-driven rolling, jumping wheel robot"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate a reference profile (to --t-end; the paper's model to its first landing); write CSV, plot, summary.
    Simulate(SimulateArgs),
    /// Compare a HIL run's CSV (`hil-run --csv`) with the simulation of the
    /// driver's velocity loop (control_mode = 2): psi_dot, I_q, lift-off.
    Compare(CompareArgs),
    /// Find the reference that jumps highest or farthest under the model's limits.
    #[cfg(feature = "design")]
    Optimize(wheelbot::cli::optimize::OptimizeArgs),
    /// Run a grid or a Latin hypercube of parameters in parallel: one CSV row per run.
    #[cfg(feature = "design")]
    Sweep(wheelbot::cli::sweep::SweepArgs),
    /// Serve an FMU (default: the built WheelPendulum.fmu) on Zenoh (`wheelbot bridge --help`).
    #[command(disable_help_flag = true)]
    Bridge(handover::Forwarded),
    /// Write a proxy FMU that steps a served instance over Zenoh (`wheelbot proxy-fmu --help`).
    #[command(name = "proxy-fmu", disable_help_flag = true)]
    ProxyFmu(handover::Forwarded),
}

/// Run by the dynamic loader before `main` (an ELF constructor): Rust's
/// runtime start-up reopens closed standard descriptors on /dev/null
/// itself, after which a stdout the parent closed could not be told from
/// one sent to /dev/null on purpose.
extern "C" fn hold_standard_descriptors_early() {
    wheelbot::cli::hold_standard_descriptors();
}

#[used]
#[link_section = ".init_array"]
static HOLD_STANDARD_DESCRIPTORS: extern "C" fn() = hold_standard_descriptors_early;

fn main() {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Simulate(a) => simulate(a),
        Command::Compare(a) => wheelbot::cli::compare::run(a),
        #[cfg(feature = "design")]
        Command::Optimize(a) => wheelbot::cli::optimize::optimize(a),
        #[cfg(feature = "design")]
        Command::Sweep(a) => wheelbot::cli::sweep::sweep(a),
        Command::Bridge(a) => handover::run("bridge", a),
        Command::ProxyFmu(a) => handover::run("proxy-fmu", a),
    };
    if let Err(e) = result {
        // Not `eprintln!`: a closed stderr must not turn a refusal into a panic.
        use std::io::Write;
        let _ = writeln!(std::io::stderr(), "wheelbot: {e}");
        std::process::exit(2);
    }
}
