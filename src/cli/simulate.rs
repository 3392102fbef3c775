//! `wheelbot simulate`: run a reference profile, write CSV, SVG and summary.

use super::{animate, outputs, plot, report, run};
use crate::control::{ControlMode, Profile, Reference, Table};
use crate::physics::Params;
use crate::sim::Config;
use clap::{Args, ValueEnum};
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
    /// Set a parameter: m_o, m_p, R, l_p, I_o, g, k_p, tau_max, K_t, mu,
    /// e_n, v_bounce, the driver's loop (vel_p_gain, vel_i_gain, vel_limit,
    /// iq_limit, vel_increment, observer_bw), rtol, h_max, max_steps, or an
    /// Integer one: contact_model (0 the paper's, 1 slip and impacts),
    /// control_mode (0 torque from tau_cmd = 0, 1 proportional, 2 the
    /// driver's 20 kHz velocity loop). Each at most once; the reference
    /// is --reference or --reference-file.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// CSV of every output at the output interval, plus exact event rows;
    /// `-` for standard output. None: no CSV.
    #[arg(long, value_name = "FILE|-")]
    pub out: Option<PathBuf>,
    /// A figure (.png or .svg) with the panels of the paper's simulation
    /// figure, and next to it `<name>_jumps.<ext>`, zoomed on the flights.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Summary JSON; `-` for standard output.
    #[arg(long, value_name = "FILE|-")]
    pub summary_json: Option<String>,
    /// Output interval (s).
    #[arg(long, default_value_t = 1e-3)]
    pub dt: f64,
    /// End time (s). The paper's model (contact_model = 0) ends earlier,
    /// at the first landing.
    #[arg(long, default_value_t = 8.0)]
    pub t_end: f64,
    /// A self-contained HTML animation of the run (opens from the file in
    /// any browser; `?t=5.3` in the URL shows one instant).
    #[arg(long, value_name = "FILE")]
    pub animate: Option<PathBuf>,
    /// Playback speed of the animation: 1 real time, 0.1 ten times slower
    /// (0.01 to 100).
    #[arg(long, default_value_t = 1.0)]
    pub animate_speed: f64,
}

/// The Integer settings `--set` accepts besides the Real parameters.
/// (`reference` is declared, as the FMU's, but `--set` refuses it.)
const INTEGERS: [&str; 3] = ["contact_model", "control_mode", "max_steps"];

/// What a `--set NAME` takes, as the FMU declares it (its `min`/`max`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Declared {
    Real {
        min: f64,
        max: f64,
    },
    /// An Integer or an Enumeration's codes, `min..=max`.
    Integer {
        min: i64,
        max: i64,
    },
}

/// The declared type and range of a `--set` name (`None`: unknown), from
/// the variable table ([`crate::variables`]).
pub fn declared(name: &str) -> Option<Declared> {
    use crate::variables::Range;
    if name == "reference" {
        // --set refuses it; its codes here are the built-in references.
        return Some(Declared::Integer { min: 1, max: 2 });
    }
    match crate::variables::by_name(name)
        .filter(|v| v.in_config())?
        .range?
    {
        Range::Real(min, max) => Some(Declared::Real { min, max }),
        Range::Integer(min, max) => Some(Declared::Integer {
            min: min.into(),
            max: max.into(),
        }),
    }
}

/// Every name `--set` takes, for messages.
pub fn known_names() -> String {
    format!(
        "{}, rtol, h_max, {}",
        Params::NAMES.join(", "),
        INTEGERS.join(", ")
    )
}

/// Refuses a `--set NAME` given more than once: the last silently winning
/// would run something the command line does not say.
pub fn check_once(sets: &[String]) -> Result<(), String> {
    let mut seen: Vec<&str> = Vec::new();
    for s in sets {
        let name = s.split_once('=').map_or(s.as_str(), |(n, _)| n).trim();
        if seen.contains(&name) {
            return Err(format!(
                "--set {name} is given twice: one value per parameter"
            ));
        }
        seen.push(name);
    }
    Ok(())
}

/// Applies `NAME=VALUE` settings to a configuration and checks the whole
/// (e.g. `l_p < R`); names the bad one. See [`apply_each`].
pub fn apply_sets(cfg: &mut Config, sets: &[String], table_given: bool) -> Result<(), String> {
    apply_each(cfg, sets, table_given)?;
    cfg.validate().map_err(|e| e.to_string())
}

/// Applies `NAME=VALUE` settings one by one, each checked on its own (a
/// known name, a value of its type within its declared range, no name
/// twice), without the checks between parameters (`l_p < R`): an error
/// here is the `--set`'s alone. `reference` is refused: the reference is
/// `--reference` or `--reference-file` (`table_given` words the message).
pub fn apply_each(cfg: &mut Config, sets: &[String], table_given: bool) -> Result<(), String> {
    use crate::variables::{by_name, SetError, Value, VarType};
    check_once(sets)?;
    for s in sets {
        let (name, value) = s
            .split_once('=')
            .ok_or_else(|| format!("--set `{s}`: expected NAME=VALUE"))?;
        let (name, value) = (name.trim(), value.trim());
        if name == "reference" {
            let given = if table_given {
                " (here a --reference-file is given)"
            } else {
                ""
            };
            return Err(format!(
                "--set {s}: the reference is chosen with --reference (vertical-jump or \
                 horizontal-jump) or --reference-file{given}, not with --set"
            ));
        }
        // The value is read as the table types the name (a number for an
        // unknown one, so that its message is about the name); the check
        // is the library's (Config::set), the words are --set's.
        let integer = by_name(name).is_some_and(|v| v.in_config() && v.ty == VarType::Integer);
        let v = if integer {
            Value::Integer(
                value
                    .parse()
                    .map_err(|_| format!("--set {name}: `{value}` is not an integer"))?,
            )
        } else {
            Value::Real(
                value
                    .parse()
                    .map_err(|_| format!("--set {name}: `{value}` is not a number"))?,
            )
        };
        cfg.set(name, v).map_err(|e| match e {
            SetError::Unknown(_) | SetError::NotInConfig(_) => format!(
                "--set: unknown parameter `{name}`; known: {}",
                known_names()
            ),
            SetError::OutOfRange {
                value: Value::Real(_),
                ..
            } => format!("--set {name}: parameter `{name}` {}", e.reason()),
            e => format!("--set {name}: {}", e.reason()),
        })?;
    }
    Ok(())
}

pub fn config_from(args: &SimulateArgs) -> Result<Config, String> {
    let mut cfg = base_config(args.reference, args.reference_file.as_deref())?;
    apply_sets(&mut cfg, &args.set, args.reference_file.is_some())?;
    Ok(cfg)
}

/// The configuration of `simulate` before any `--set`: the reference (a
/// file is read here) and the paper's proportional controller.
pub fn base_config(
    reference: ReferenceArg,
    reference_file: Option<&std::path::Path>,
) -> Result<Config, String> {
    let reference = match reference_file {
        Some(path) => {
            let table = Table::read_file(path)
                .map_err(|e| format!("--reference-file {}: {e}", path.display()))?;
            Reference::Table(table)
        }
        None => Reference::Profile(match reference {
            ReferenceArg::VerticalJump => Profile::VerticalJump,
            ReferenceArg::HorizontalJump => Profile::HorizontalJump,
        }),
    };
    Ok(Config {
        reference,
        control: ControlMode::Proportional,
        ..Config::default()
    })
}

pub fn simulate(args: &SimulateArgs) -> Result<(), String> {
    run::check_grid(args.dt, args.t_end)?;
    let cfg = config_from(args)?;
    let (lo, hi) = animate::SPEED_RANGE;
    if args.animate.is_some() && !(lo..=hi).contains(&args.animate_speed) {
        return Err(format!(
            "--animate-speed: must be within [{lo}, {hi}], got {}",
            args.animate_speed
        ));
    }
    // Every output path before the run: all are written or none.
    let out = args.out.as_deref().filter(|p| p.as_os_str() != "-");
    let csv_to_stdout = args.out.is_some() && out.is_none();
    if csv_to_stdout && args.summary_json.as_deref() == Some("-") {
        return Err(
            "--out - and --summary-json -: only one of them can go to standard output".into(),
        );
    }
    let jumps = args.plot.as_deref().map(jumps_path);
    let summary = match args.summary_json.as_deref() {
        Some("-") | None => None,
        Some(f) => Some(PathBuf::from(f)),
    };
    let mut outs: Vec<(&str, &std::path::Path)> = out.iter().map(|p| ("--out", *p)).collect();
    outs.extend(args.plot.as_deref().map(|p| ("--plot", p)));
    outs.extend(
        jumps
            .as_deref()
            .map(|p| ("--plot (its <name>_jumps figure)", p)),
    );
    outs.extend(args.animate.as_deref().map(|p| ("--animate", p)));
    outs.extend(summary.as_deref().map(|p| ("--summary-json", p)));
    // The input too: no output may overwrite the user's reference table.
    if let Some(input) = args.reference_file.as_deref() {
        let mut all = vec![("--reference-file", input)];
        all.extend(outs.iter().copied());
        outputs::check_distinct(&all)?;
    }
    outputs::check_writable(&outs)?;
    if let Some(p) = args.plot.as_deref() {
        super::figure::format_of("--plot", p)?;
    }
    let r = cfg.params.r;
    let params = cfg.params;
    let started = std::time::Instant::now();
    let spinner = report::spinner_after(
        std::time::Duration::from_millis(500),
        format!("simulating to {} s", args.t_end),
    );
    let result = run::run(cfg, args.dt, args.t_end).map_err(|e| e.to_string());
    drop(spinner);
    let result = result?;
    report::detail(&format!(
        "{} rows to {:.6} s in {:.3} s: {} steps accepted, {} rejected, {} right-hand sides",
        result.rows.len(),
        result.summary.end_time,
        started.elapsed().as_secs_f64(),
        result.summary.steps_accepted,
        result.summary.steps_rejected,
        result.summary.rhs_evals
    ));
    // The run's figures first, then each file as it is written.
    let s = &result.summary;
    let fmt = |v: Option<f64>| v.map_or("none".to_string(), |v| format!("{v:.6}"));
    report::say(&format!(
        "lift-off {} s, landing {} s at x = {} m, apex {} m ({} body lengths), end {:.6} s",
        fmt(s.liftoff_time),
        fmt(s.landing_time),
        fmt(s.landing_x),
        fmt(s.apex_y),
        fmt(s.apex_body_lengths),
        s.end_time
    ));
    if s.flights.len() > 1 || cfg_is_full(&result) || report::level() >= 2 {
        report::say(&flights_table(&s.flights));
    }
    let io = |p: &std::path::Path, e: std::io::Error| format!("{}: {e}", p.display());

    if args.out.is_some() {
        let mut csv = String::with_capacity(result.rows.len() * 400);
        csv.push_str(&run::csv_header());
        csv.push('\n');
        for row in &result.rows {
            csv.push_str(&run::csv_line(row));
            csv.push('\n');
        }
        match out {
            Some(p) => {
                std::fs::write(p, csv).map_err(|e| io(p, e))?;
                report::wrote(p);
            }
            None => super::to_stdout("the CSV", &csv),
        }
    }

    if let Some(p) = &args.plot {
        plot::paper_figure(&result.rows, &result.summary.flights, r, p)?;
        report::wrote(p);
        let jumps = jumps_path(p);
        if result.summary.flights.is_empty() {
            // An earlier run's zoom must not pass for this run's.
            report::remove_stale(&jumps, "an earlier run's: this run has no flight")?;
        } else {
            plot::jumps_figure(&result.rows, &result.summary.flights, r, &jumps)?;
            report::wrote(&jumps);
        }
    }
    if let Some(p) = &args.animate {
        let page = animate::html(&result.rows, &params, args.animate_speed);
        std::fs::write(p, page).map_err(|e| io(p, e))?;
        report::wrote(p);
    }
    let json = serde_json::to_string_pretty(&result.summary).expect("summary serializes");
    match args.summary_json.as_deref() {
        Some("-") => super::to_stdout("the summary", &(json + "\n")),
        Some(f) => {
            let p = PathBuf::from(f);
            std::fs::write(&p, json + "\n").map_err(|e| io(&p, e))?;
            report::wrote(&p);
        }
        None => {}
    }
    Ok(())
}

fn cfg_is_full(r: &run::Run) -> bool {
    !r.summary.terminated
}

/// `run.svg` -> `run_jumps.svg`, `run.png` -> `run_jumps.png`.
pub fn jumps_path(p: &std::path::Path) -> PathBuf {
    super::figure::companion(p, "jumps")
}

/// The flights as a text table (body lengths are the hoop's diameter).
pub fn flights_table(flights: &[run::Flight]) -> String {
    use std::fmt::Write as _;
    let mut t = String::from(
        "flight  lift-off (s)  landing (s)  apex (m)  apex (BL)  distance (m)  distance (BL)  bounce",
    );
    for (i, f) in flights.iter().enumerate() {
        let opt = |v: Option<f64>, w: usize, p: usize| {
            v.map_or(format!("{:>w$}", "-"), |v| format!("{v:>w$.p$}"))
        };
        let _ = write!(
            t,
            "\n{:>6}  {:>12.6}  {}  {:>8.4}  {:>9.3}  {}  {}  {}",
            i + 1,
            f.liftoff_time,
            opt(f.landing_time, 11, 6),
            f.apex_y,
            f.apex_body_lengths,
            opt(f.distance, 12, 4),
            opt(f.distance_body_lengths, 13, 3),
            if f.bounce { "yes" } else { "no" }
        );
    }
    t
}
