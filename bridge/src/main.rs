//! `wheelbot-bridge`: the same as `wheelbot bridge`, on its own.

use clap::Parser;
use wheelbot_bridge::cli::{run, BridgeArgs};

#[derive(Parser)]
#[command(
    name = "wheelbot-bridge",
    version,
    about = "Serve an FMI 2.0 CS FMU on Zenoh"
)]
struct Cli {
    #[command(flatten)]
    args: BridgeArgs,
}

fn main() {
    if let Err(e) = run(&Cli::parse().args) {
        eprintln!("wheelbot-bridge: {e}");
        std::process::exit(2);
    }
}
