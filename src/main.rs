//! `wheelbot`: simulate the wheel–pendulum robot (the manual: docs/src/cli.md).

mod handover;

use clap::{Args, CommandFactory, Parser, Subcommand};
use wheelbot::cli::compare::CompareArgs;
use wheelbot::cli::simulate::{simulate, SimulateArgs};

/// The version and, in a build from a git checkout, its commit
/// (build.rs): `0.1.0 (commit 1234abcd5678)`.
const VERSION: &str = match option_env!("WHEELBOT_VERSION") {
    Some(v) => v,
    None => env!("CARGO_PKG_VERSION"),
};

#[derive(Parser)]
#[command(
    name = "wheelbot",
    version = VERSION,
    about = "Pendulum-driven rolling, jumping wheel robot"
)]
struct Cli {
    /// Say nothing on standard error but errors (no file list, no
    /// figures, no progress bar).
    #[arg(short, long, global = true, conflicts_with = "verbose")]
    quiet: bool,
    /// Say more: the integrator's work, every flight (-vv: more still).
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    verbose: u8,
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
    /// Print a shell completion script (bash, zsh, fish, elvish, powershell).
    #[cfg(feature = "cli-extras")]
    Completions(CompletionsArgs),
    /// Print the man page (roff), or write one page per command into a directory.
    #[cfg(feature = "cli-extras")]
    Man(ManArgs),
}

#[cfg(feature = "cli-extras")]
#[derive(Args)]
struct CompletionsArgs {
    /// The shell, e.g. `wheelbot completions bash > ~/.local/share/bash-completion/completions/wheelbot`.
    shell: clap_complete::Shell,
}

#[cfg(feature = "cli-extras")]
#[derive(Args)]
struct ManArgs {
    /// Write wheelbot.1 and wheelbot-<command>.1 here (an existing
    /// directory) instead of printing wheelbot.1.
    #[arg(long, value_name = "DIR")]
    out_dir: Option<std::path::PathBuf>,
}

#[cfg(feature = "cli-extras")]
fn completions(a: &CompletionsArgs) -> Result<(), String> {
    let mut out = Vec::new();
    clap_complete::generate(a.shell, &mut Cli::command(), "wheelbot", &mut out);
    wheelbot::cli::to_stdout("the completions", &String::from_utf8_lossy(&out));
    Ok(())
}

#[cfg(feature = "cli-extras")]
fn man(a: &ManArgs) -> Result<(), String> {
    let cmd = Cli::command();
    match &a.out_dir {
        None => {
            let mut out = Vec::new();
            clap_mangen::Man::new(cmd)
                .render(&mut out)
                .map_err(|e| format!("man page: {e}"))?;
            wheelbot::cli::to_stdout("the man page", &String::from_utf8_lossy(&out));
        }
        Some(dir) => {
            if !dir.is_dir() {
                return Err(format!(
                    "--out-dir {}: not an existing directory (make it first)",
                    dir.display()
                ));
            }
            let mut pages = vec![("wheelbot".to_string(), cmd.clone())];
            for sub in cmd.get_subcommands() {
                pages.push((format!("wheelbot-{}", sub.get_name()), sub.clone()));
            }
            for (name, c) in pages {
                let path = dir.join(format!("{name}.1"));
                let mut out = Vec::new();
                // clap names are 'static (its `string` feature aside): a
                // few bytes leaked, once, in a process that then ends.
                let leaked: &'static str = Box::leak(name.clone().into_boxed_str());
                clap_mangen::Man::new(c.name(leaked))
                    .render(&mut out)
                    .map_err(|e| format!("man page: {e}"))?;
                std::fs::write(&path, out).map_err(|e| format!("{}: {e}", path.display()))?;
                wheelbot::cli::report::wrote(&path);
            }
        }
    }
    Ok(())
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
    wheelbot::cli::report::set_level(cli.quiet, cli.verbose);
    let result = match &cli.command {
        Command::Simulate(a) => simulate(a),
        Command::Compare(a) => wheelbot::cli::compare::run(a),
        #[cfg(feature = "design")]
        Command::Optimize(a) => wheelbot::cli::optimize::optimize(a),
        #[cfg(feature = "design")]
        Command::Sweep(a) => wheelbot::cli::sweep::sweep(a),
        Command::Bridge(a) => handover::run("bridge", a),
        Command::ProxyFmu(a) => handover::run("proxy-fmu", a),
        #[cfg(feature = "cli-extras")]
        Command::Completions(a) => completions(a),
        #[cfg(feature = "cli-extras")]
        Command::Man(a) => man(a),
    };
    if let Err(e) = result {
        // Not `eprintln!`: a closed stderr must not turn a refusal into a panic.
        use std::io::Write;
        let _ = writeln!(std::io::stderr(), "wheelbot: {e}");
        std::process::exit(2);
    }
}
