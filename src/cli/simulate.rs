//! `wheelbot simulate`: run a reference profile, write CSV, SVG and summary.

use super::{plot, run};
use crate::control::{ControlMode, Profile, Reference, Table};
use crate::physics::Params;
use crate::sim::Config;
use clap::{Args, ValueEnum};
use std::io::Write;
use std::path::PathBuf;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ReferenceArg {
    /// The paper's vertical jump: −2t until 5 s, −40 until 5.2 s, then 200 rad/s.
    VerticalJump,
    /// The paper's horizontal jump: −6.22t until 3.75 s, −150 until 4.75 s, then 0.
    HorizontalJump,
}

#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Built-in psi_dot reference profile.
    #[arg(
        long,
        value_enum,
        default_value = "vertical-jump",
        conflicts_with = "reference_file"
    )]
    pub reference: ReferenceArg,
    /// A psi_dot reference of your own: CSV rows `time,psi_dot_ref` (rad/s),
    /// linear between rows; a repeated time makes a step.
    #[arg(long, value_name = "FILE")]
    pub reference_file: Option<PathBuf>,
    /// Set a parameter (m_o, m_p, R, l_p, I_o, g, k_p, tau_max, K_t, rtol). Repeatable.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// CSV of every output at the output interval, plus exact event rows.
    #[arg(long, default_value = "run.csv")]
    pub out: PathBuf,
    /// SVG plot with the panels of the paper's simulation figure.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Summary JSON; `-` for standard output.
    #[arg(long, value_name = "FILE|-")]
    pub summary_json: Option<String>,
    /// Output interval (s).
    #[arg(long, default_value_t = 1e-3)]
    pub dt: f64,
    /// End time (s) if the robot has not landed by then.
    #[arg(long, default_value_t = 6.0)]
    pub t_end: f64,
}

/// Applies `NAME=VALUE` settings to a configuration; names the bad one.
pub fn apply_sets(cfg: &mut Config, sets: &[String]) -> Result<(), String> {
    for s in sets {
        let (name, value) = s
            .split_once('=')
            .ok_or_else(|| format!("--set `{s}`: expected NAME=VALUE"))?;
        let (name, value) = (name.trim(), value.trim());
        let v: f64 = value
            .parse()
            .map_err(|_| format!("--set {name}: `{value}` is not a number"))?;
        if name == "rtol" {
            cfg.rtol = v;
        } else if Params::NAMES.contains(&name) {
            cfg.params.set(name, v).map_err(|e| e.to_string())?;
        } else {
            return Err(format!(
                "--set: unknown parameter `{name}`; known: {}, rtol",
                Params::NAMES.join(", ")
            ));
        }
    }
    cfg.validate().map_err(|e| e.to_string())
}

pub fn config_from(args: &SimulateArgs) -> Result<Config, String> {
    let reference = match &args.reference_file {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| format!("--reference-file {}: {e}", path.display()))?;
            let table = Table::parse_csv(&text)
                .map_err(|e| format!("--reference-file {}: {e}", path.display()))?;
            Reference::Table(table)
        }
        None => Reference::Profile(match args.reference {
            ReferenceArg::VerticalJump => Profile::VerticalJump,
            ReferenceArg::HorizontalJump => Profile::HorizontalJump,
        }),
    };
    let mut cfg = Config {
        reference,
        control: ControlMode::Proportional,
        ..Config::default()
    };
    apply_sets(&mut cfg, &args.set)?;
    Ok(cfg)
}

pub fn simulate(args: &SimulateArgs) -> Result<(), String> {
    let cfg = config_from(args)?;
    let r = cfg.params.r;
    let result = run::run(cfg, args.dt, args.t_end).map_err(|e| e.to_string())?;
    let io = |p: &std::path::Path, e: std::io::Error| format!("{}: {e}", p.display());

    let mut csv = String::with_capacity(result.rows.len() * 400);
    csv.push_str(&run::csv_header());
    csv.push('\n');
    for row in &result.rows {
        csv.push_str(&run::csv_line(row));
        csv.push('\n');
    }
    create_parent(&args.out)?;
    std::fs::write(&args.out, csv).map_err(|e| io(&args.out, e))?;

    if let Some(p) = &args.plot {
        create_parent(p)?;
        plot::paper_figure(&result.rows, r, p)?;
    }
    let json = serde_json::to_string_pretty(&result.summary).expect("summary serializes");
    match args.summary_json.as_deref() {
        Some("-") => println!("{json}"),
        Some(f) => {
            let p = PathBuf::from(f);
            create_parent(&p)?;
            std::fs::write(&p, json + "\n").map_err(|e| io(&p, e))?;
        }
        None => {}
    }
    let s = &result.summary;
    let fmt = |v: Option<f64>| v.map_or("none".to_string(), |v| format!("{v:.6}"));
    let _ = writeln!(
        std::io::stderr(),
        "lift-off {} s, landing {} s at x = {} m, apex {} m ({} body lengths), end {:.6} s",
        fmt(s.liftoff_time),
        fmt(s.landing_time),
        fmt(s.landing_x),
        fmt(s.apex_y),
        fmt(s.apex_body_lengths),
        s.end_time
    );
    Ok(())
}

fn create_parent(p: &std::path::Path) -> Result<(), String> {
    match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => {
            std::fs::create_dir_all(d).map_err(|e| format!("{}: {e}", d.display()))
        }
        _ => Ok(()),
    }
}
