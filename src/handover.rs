//! `wheelbot bridge` and `wheelbot proxy-fmu` run the `wheelbot-bridge`
//! program (bridge/), which links Zenoh. This binary does not, so that the
//! main job (`wheelbot simulate`) builds in a fraction of the time, and the
//! `wheelbot` library never depends on the bridge.
//!
//! Where the program comes from: run by cargo (`cargo run -- bridge`), it
//! is built first with the same cargo and profile, as the FMU's packer
//! builds its shared library (the first time compiles Zenoh; afterwards
//! the build is a no-op). Otherwise it is the `wheelbot-bridge` next to
//! this binary, else the one on PATH. The process is replaced (exec), so
//! signals (SIGINT, SIGTERM) and the exit code are the bridge's own.

use clap::Args;
use std::ffi::{OsStr, OsString};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::Command;

const PROGRAM: &str = "wheelbot-bridge";

/// The arguments, handed over as they are (`--help` included).
#[derive(Debug, Args)]
pub struct Forwarded {
    #[arg(trailing_var_arg = true, allow_hyphen_values = true, num_args = 0..)]
    args: Vec<OsString>,
}

/// Replaces this process with `wheelbot-bridge <subcommand> <args>`;
/// returns only if that fails. `--help` never waits for a build: it is
/// the built program's own when there is one, else a summary here.
pub fn run(subcommand: &str, a: &Forwarded) -> Result<(), String> {
    if asks_for_help(&a.args) {
        if let Some(program) = built() {
            let err = Command::new(&program).arg(subcommand).args(&a.args).exec();
            return Err(format!("cannot run {}: {err}", program.display()));
        }
        let text = match subcommand {
            "bridge" => BRIDGE_HELP,
            _ => PROXY_HELP,
        };
        wheelbot::cli::to_stdout("the help", &format!("{text}\n{NOT_BUILT}\n"));
        return Ok(());
    }
    let program = locate()?;
    let err = Command::new(&program).arg(subcommand).args(&a.args).exec();
    Err(format!("cannot run {}: {err}", program.display()))
}

/// `-h` or `--help` before any `--`.
fn asks_for_help(args: &[OsString]) -> bool {
    args.iter()
        .take_while(|a| *a != "--")
        .any(|a| a == "-h" || a == "--help")
}

/// The program if it is already built (next to this binary, or on PATH),
/// without building it.
fn built() -> Option<PathBuf> {
    let exe = std::env::current_exe().ok()?;
    let sibling = exe.parent()?.join(PROGRAM);
    if sibling.is_file() {
        return Some(sibling);
    }
    std::env::var_os("PATH")
        .iter()
        .flat_map(std::env::split_paths)
        .map(|d| d.join(PROGRAM))
        .find(|p| p.is_file())
}

/// The options named here are checked against the built program's own
/// help by a test (tests/cli_help.rs), so they cannot drift away from it.
const BRIDGE_HELP: &str = "\
Serve an FMU (default: the built WheelPendulum.fmu) on Zenoh

Usage: wheelbot bridge [OPTIONS]

Options (the main ones):
      --fmu <FMU>               The FMU to serve (default: target/fmu/WheelPendulum.fmu)
      --name <NAME>             Name of the instance; the key prefix is wheelbot/<name> [default: wheel]
      --key <PREFIX>            Key prefix of the key space
      --config <FILE>           A Zenoh JSON5 config (client mode behind routers, TLS, access control)
      --listen <LISTEN>         Endpoint of the default config [default: tcp/127.0.0.1:7447]
      --set <NAME=VALUE>        Set a parameter or input before the first step
      --hil <INTERFACE>         Hardware in the loop on this SocketCAN interface
      --realtime                Step at wall-clock pace and publish every step

The manual's chapter on the bridge (docs/src/bridge.md) has the key space.";

const PROXY_HELP: &str = "\
Write a proxy FMU that steps a served instance over Zenoh

Usage: wheelbot proxy-fmu --key <PREFIX> --out <FILE> [OPTIONS]

Options (the main ones):
      --key <PREFIX>            Key prefix of the served instance (e.g. wheelbot/wheel)
      --out <FILE>              The FMU to write (e.g. Robot.fmu)
      --connect <ENDPOINT>      The bridge's endpoint (e.g. tcp/127.0.0.1:7447)
      --config <FILE>           A Zenoh JSON5 config instead (client of a router)
      --timeout <S>             Seconds a call waits for the bridge's reply

The manual's chapter on the bridge (docs/src/bridge.md) has the proxy FMU.";

const NOT_BUILT: &str = "\
(wheelbot-bridge, the program that runs this command, is not built yet:
`cargo build --release -p wheelbot-bridge` builds it, compiling Zenoh, a few
minutes; `wheelbot bridge --help` then lists every option.)";

fn locate() -> Result<PathBuf, String> {
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let dir = exe.parent().ok_or("this program has no directory")?;
    let sibling = dir.join(PROGRAM);
    if let Some(cargo) = std::env::var_os("CARGO") {
        build(&cargo, dir, sibling.is_file())?;
        return Ok(sibling);
    }
    if sibling.is_file() {
        return Ok(sibling);
    }
    if let Some(p) = std::env::var_os("PATH")
        .iter()
        .flat_map(std::env::split_paths)
        .map(|d| d.join(PROGRAM))
        .find(|p| p.is_file())
    {
        return Ok(p);
    }
    Err(format!(
        "`{PROGRAM}` is neither next to {} nor on PATH: build it with \
         `cargo build --release -p wheelbot-bridge` (or run `cargo run --release -- ...`, \
         which builds it)",
        exe.display()
    ))
}

/// `cargo build -p wheelbot-bridge --bin wheelbot-bridge` into the target
/// directory this binary is in, with its profile.
fn build(cargo: &OsStr, profile_dir: &Path, exists: bool) -> Result<(), String> {
    let profile = profile_dir
        .file_name()
        .and_then(|p| p.to_str())
        .ok_or("no profile directory")?;
    let target_dir = profile_dir.parent().ok_or("no target directory")?;
    if !exists {
        eprintln!("wheelbot: building {PROGRAM} (the first time compiles Zenoh: a few minutes)");
    }
    let mut cmd = Command::new(cargo);
    cmd.args(["build", "-q", "-p", "wheelbot-bridge", "--bin", PROGRAM])
        .arg("--manifest-path")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("Cargo.toml"))
        .env("CARGO_TARGET_DIR", target_dir);
    match profile {
        "debug" => {}
        "release" => {
            cmd.arg("--release");
        }
        other => {
            cmd.args(["--profile", other]);
        }
    }
    let status = cmd.status().map_err(|e| format!("cannot run cargo: {e}"))?;
    if !status.success() {
        return Err(format!("building {PROGRAM} failed"));
    }
    Ok(())
}
