//! `wheelbot`: simulate the wheel–pendulum robot (see README).

use clap::{Parser, Subcommand};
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
    /// Simulate a reference profile until the first landing; write CSV, plot, summary.
    Simulate(SimulateArgs),
    /// Serve an FMU (default: the built WheelPendulum.fmu) on Zenoh.
    #[cfg(feature = "bridge")]
    Bridge(wheelbot_bridge::cli::BridgeArgs),
}

fn main() {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Simulate(a) => simulate(a),
        #[cfg(feature = "bridge")]
        Command::Bridge(a) => wheelbot_bridge::cli::run(a),
    };
    if let Err(e) = result {
        eprintln!("wheelbot: {e}");
        std::process::exit(2);
    }
}
