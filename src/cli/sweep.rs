//! `wheelbot sweep`: one `simulate` run per sample of the model's
//! parameters (a grid or a Latin hypercube), in parallel, one CSV row each,
//! and a line plot or heat map of one figure.

use super::run;
use super::simulate::{
    apply_each, apply_sets, base_config, declared, known_names, Declared, ReferenceArg,
};
use crate::design::sweep::{figures, grid, latin_hypercube, Vary, FIGURES};
use crate::sim::Config;
use clap::Args;
use rayon::prelude::*;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct SweepArgs {
    /// NAME=LO:HI:N (a grid axis of N values) or, with --lhs, NAME=LO:HI.
    /// Any parameter `--set` takes. Repeatable.
    #[arg(long = "vary", value_name = "NAME=LO:HI[:N]", required = true)]
    pub vary: Vec<String>,
    /// A Latin hypercube of this many samples instead of the grid.
    #[arg(long, value_name = "N")]
    pub lhs: Option<usize>,
    /// Seed of the Latin hypercube.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[arg(
        long,
        value_enum,
        default_value = "vertical-jump",
        conflicts_with = "reference_file"
    )]
    pub reference: ReferenceArg,
    #[arg(long, value_name = "FILE")]
    pub reference_file: Option<PathBuf>,
    /// Fixed settings of every run, as on `simulate`.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    #[arg(long, default_value_t = 1e-3)]
    pub dt: f64,
    #[arg(long, default_value_t = 8.0)]
    pub t_end: f64,
    /// The CSV of the runs, one row each; `-` or none: standard output.
    #[arg(long, value_name = "FILE|-")]
    pub out: Option<PathBuf>,
    /// A figure of `--figure` (.png or .svg): over one parameter a line,
    /// over two a heat map (grid) or coloured points (Latin hypercube).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// The figure to plot (a column of the CSV).
    #[arg(long, default_value = "apex_body_lengths")]
    pub figure: String,
    /// Worker threads, 1 to 256 (default: one per core).
    #[arg(long)]
    pub threads: Option<usize>,
}

/// The most worker threads `--threads` takes: beyond it a typo (10000)
/// spent minutes spawning threads, for no speed (the runs are CPU-bound).
pub const MAX_THREADS: usize = 256;

/// Checks `--threads` (of `sweep` and `optimize`): 1 to [`MAX_THREADS`].
pub fn check_threads(threads: Option<usize>) -> Result<(), String> {
    match threads {
        Some(n) if !(1..=MAX_THREADS).contains(&n) => Err(format!(
            "--threads: must be within [1, {MAX_THREADS}] (leave it out for one per core), got {n}"
        )),
        _ => Ok(()),
    }
}

/// The value as `--set` would be given it (shortest round trip: the same
/// f64 as the sweep used).
fn set_of(name: &str, v: f64) -> String {
    format!("{name}={v}")
}

/// The `--set` arguments of one sample: the fixed ones, then the axes'.
pub fn sample_sets(args: &SweepArgs, axes: &[Vary], p: &[f64]) -> Vec<String> {
    let mut set = args.set.clone();
    set.extend(axes.iter().zip(p).map(|(a, &v)| set_of(&a.name, v)));
    set
}

/// The samples and, for each, its figures or the reason the run failed.
pub type Rows = Vec<(Vec<f64>, Result<Vec<Option<f64>>, String>)>;

/// A sweep checked against everything its arguments decide, before any run.
pub struct Plan {
    pub axes: Vec<Vary>,
    pub samples: Vec<Vec<f64>>,
    /// The configuration before any `--set` (the reference file read once).
    pub base: Config,
}

/// The axes against the declared parameters: each named once (and not
/// also `--set`), a Real's range within its declared min/max, an Integer
/// or Enumeration only on a grid of its valid integers. A Latin hypercube
/// is refused over an Integer parameter rather than rounded: rounding
/// would break the one-point-per-stratum property the design promises.
fn check_axes(args: &SweepArgs, axes: &[Vary]) -> Result<(), String> {
    for (i, a) in axes.iter().enumerate() {
        if let Some(b) = axes[..i].iter().find(|b| b.name == a.name) {
            return Err(format!(
                "--vary {}: given more than once (`{}` and `{}`): vary each parameter once",
                a.name, b.spec, a.spec
            ));
        }
        let set_here = args
            .set
            .iter()
            .any(|s| s.split_once('=').is_some_and(|(n, _)| n.trim() == a.name));
        if set_here {
            return Err(format!(
                "--set {} and --vary {}: a varied parameter cannot also be set",
                a.name, a.spec
            ));
        }
        if a.name == "reference" {
            return Err(format!(
                "--vary {}: the reference is chosen with --reference (vertical-jump or \
                 horizontal-jump) or --reference-file, not varied",
                a.spec
            ));
        }
        match declared(&a.name) {
            None => {
                return Err(format!(
                    "--vary {}: unknown parameter `{}`; known: {}",
                    a.spec,
                    a.name,
                    known_names()
                ))
            }
            Some(Declared::Real { min, max }) => {
                if !(min <= a.lo.min(a.hi) && a.lo.max(a.hi) <= max) {
                    return Err(format!(
                        "--vary {}: {} must be within its declared range [{min}, {max}]",
                        a.spec, a.name
                    ));
                }
            }
            Some(Declared::Integer { min, max }) => {
                if args.lhs.is_some() {
                    return Err(format!(
                        "--vary {}: {} is an Integer parameter and --lhs samples continuous \
                         ranges; sweep it on a grid (NAME=LO:HI:N with integer values)",
                        a.spec, a.name
                    ));
                }
                if let Some(v) = a
                    .values()
                    .into_iter()
                    .find(|&v| !(v.fract() == 0.0 && (min as f64..=max as f64).contains(&v)))
                {
                    return Err(format!(
                        "--vary {}: {} takes the integers {min} to {max}; the grid value {v} is not one",
                        a.spec, a.name
                    ));
                }
            }
        }
    }
    Ok(())
}

/// Parses and checks a sweep: every refusal the arguments decide happens
/// here (exit 2, the argument named), so that a sweep either stops before
/// its first run or runs every sample, a failing run becoming an error row.
pub fn plan(args: &SweepArgs) -> Result<Plan, String> {
    let axes: Vec<Vary> = args
        .vary
        .iter()
        .map(|s| Vary::parse(s))
        .collect::<Result<_, _>>()?;
    check_axes(args, &axes)?;
    // What `run` would refuse (or run empty) in every row.
    run::check_grid(args.dt, args.t_end)?;
    check_threads(args.threads)?;
    // The runs are planned before they start: a bound on their number
    // keeps a typo (1e6 × 1e6) from taking the machine's memory.
    let planned = match args.lhs {
        Some(n) => n as f64,
        None => axes.iter().map(|a| a.n.unwrap_or(1) as f64).product(),
    };
    if planned > MAX_RUNS as f64 {
        return Err(format!(
            "{planned:.0} runs planned, more than the {MAX_RUNS} a sweep takes: split it"
        ));
    }
    let samples = match args.lhs {
        Some(n) => {
            if n == 0 {
                return Err("--lhs: at least one sample".into());
            }
            latin_hypercube(&axes, n, args.seed)
        }
        None => {
            if let Some(a) = axes.iter().find(|a| a.n.is_none()) {
                return Err(format!("--vary {}: a grid axis needs LO:HI:N", a.spec));
            }
            grid(&axes)
        }
    };
    let base = base_config(args.reference, args.reference_file.as_deref())?;
    // Every sample's settings together (`l_p < R` may fail at some only),
    // checked on a copy without the table: the check does not need it.
    let probe = Config {
        reference: crate::control::Reference::Input,
        ..base.clone()
    };
    let table_given = args.reference_file.is_some();
    // The fixed settings on their own first: an error there is the
    // `--set`'s, not the `--vary`'s.
    apply_each(&mut probe.clone(), &args.set, table_given)?;
    for p in &samples {
        let sets = sample_sets(args, &axes, p);
        apply_sets(&mut probe.clone(), &sets, table_given).map_err(|e| {
            let at: Vec<String> = axes
                .iter()
                .zip(p)
                .map(|(a, &v)| set_of(&a.name, v))
                .collect();
            let specs: Vec<&str> = axes.iter().map(|a| a.spec.as_str()).collect();
            format!(
                "--vary {}: at {}: {e}",
                specs.join(" --vary "),
                at.join(", ")
            )
        })?;
    }
    Ok(Plan {
        axes,
        samples,
        base,
    })
}

pub fn run_sweep(args: &SweepArgs) -> Result<(Vec<Vary>, Rows), String> {
    let plan = plan(args)?;
    let rows = run_plan(args, &plan)?;
    Ok((plan.axes, rows))
}

/// The runs of a plan, in parallel; rows in sample order.
pub fn run_plan(args: &SweepArgs, plan: &Plan) -> Result<Rows, String> {
    run_plan_until(args, plan, || false)
}

/// [`run_plan`] that starts no run once `stop()` is true: the rows are
/// those of the runs finished (the runs under way finish), in sample order.
pub fn run_plan_until(
    args: &SweepArgs,
    plan: &Plan,
    stop: impl Fn() -> bool + Sync,
) -> Result<Rows, String> {
    let table_given = args.reference_file.is_some();
    let one = |p: &Vec<f64>| {
        if stop() {
            return None;
        }
        let mut cfg = plan.base.clone();
        let r = apply_sets(&mut cfg, &sample_sets(args, &plan.axes, p), table_given)
            .and_then(|()| run::summary(cfg, args.dt, args.t_end).map_err(|e| e.to_string()));
        Some((p.clone(), r.map(|s| figures(&s))))
    };
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(n) = args.threads {
        pool = pool.num_threads(n);
    }
    let pool = pool.build().map_err(|e| format!("--threads: {e}"))?;
    // An indexed parallel map: rows come back in sample order.
    let rows: Vec<_> = pool.install(|| plan.samples.par_iter().map(one).collect());
    Ok(rows.into_iter().flatten().collect())
}

pub fn csv(axes: &[Vary], rows: &Rows) -> String {
    let mut s: String = axes
        .iter()
        .map(|a| a.name.as_str())
        .chain(FIGURES)
        .chain(["error"])
        .collect::<Vec<_>>()
        .join(",");
    s.push('\n');
    for (p, r) in rows {
        let mut cols: Vec<String> = p.iter().map(|v| v.to_string()).collect();
        match r {
            Ok(f) => {
                cols.extend(f.iter().map(|v| v.map_or(String::new(), |v| v.to_string())));
                cols.push(String::new());
            }
            Err(e) => {
                cols.extend(FIGURES.iter().map(|_| String::new()));
                cols.push(format!("\"{}\"", e.replace('"', "'")));
            }
        }
        s.push_str(&cols.join(","));
        s.push('\n');
    }
    s
}

/// Most runs one sweep plans (each row is kept until the CSV is written).
pub const MAX_RUNS: usize = 1_000_000;

pub fn sweep(args: &SweepArgs) -> Result<(), String> {
    use super::report;
    let fig = FIGURES
        .iter()
        .position(|f| *f == args.figure)
        .ok_or_else(|| format!("--figure: one of {}", FIGURES.join(", ")))?;
    let plan = plan(args)?;
    if args.plot.is_some() && !(1..=2).contains(&plan.axes.len()) {
        return Err(format!(
            "--plot: vary one or two parameters, not {}",
            plan.axes.len()
        ));
    }
    // Every output path before the first run: all are written or none.
    // No `--out` (or `-`): the CSV goes to standard output.
    let out = args.out.as_deref().filter(|p| p.as_os_str() != "-");
    let mut outs: Vec<(&str, &std::path::Path)> = out.iter().map(|p| ("--out", *p)).collect();
    outs.extend(args.plot.as_deref().map(|p| ("--plot", p)));
    super::outputs::check_writable(&outs)?;
    if let Some(p) = args.plot.as_deref() {
        super::figure::format_of("--plot", p)?;
    }
    let bar = progress(plan.samples.len() as u64);
    // From here on a signal stops the sweep, which then writes the rows
    // finished and exits with 128 + the signal.
    let interrupt = super::interrupt::Interrupt::register()?;
    // The bar counts runs as they start (the stop check runs once before
    // each): the last ones end a run's time after it fills.
    let rows = run_plan_until(args, &plan, || {
        bar.inc(1);
        interrupt.requested()
    })?;
    bar.finish_and_clear();
    let axes = plan.axes;
    let text = csv(&axes, &rows);
    match out {
        Some(p) => {
            std::fs::write(p, text).map_err(|e| format!("--out {}: {e}", p.display()))?;
            report::wrote(p);
        }
        None => super::to_stdout("the CSV", &text),
    }
    if let Some(p) = &args.plot {
        let pts: Vec<(Vec<f64>, f64)> = rows
            .iter()
            .filter_map(|(p, r)| Some((p.clone(), r.as_ref().ok()?[fig]?)))
            .collect();
        // Rows without the figure (a flight that never happened, a failed
        // run) are not drawn; the chart says how many, and with none at
        // all it is an empty chart that says so, not a blank one.
        let note = match rows.len() - pts.len() {
            0 => None,
            _ if pts.is_empty() => Some(format!(
                "no run has a {}: every row's cell is empty",
                args.figure
            )),
            k => Some(format!(
                "{k} of {} runs have no {} (not drawn)",
                rows.len(),
                args.figure
            )),
        };
        if let Some(n) = &note {
            report::say(&format!("wheelbot: --plot {}: {n}", p.display()));
        }
        let f = super::sweep_plot::SweepFigure {
            axes: &axes,
            figure: &args.figure,
            points: &pts,
            is_grid: args.lhs.is_none(),
            note: note.as_deref(),
        };
        super::sweep_plot::plot(&f, p)?;
        report::wrote(p);
    }
    let failed = rows.iter().filter(|(_, r)| r.is_err()).count();
    let to = out.map_or("standard output".to_string(), |p| p.display().to_string());
    if let Some(sig) = interrupt.signal() {
        super::interrupt::exit(
            sig,
            &format!(
                "{} of {} runs finished ({failed} failed) -> {to}",
                rows.len(),
                plan.samples.len(),
            ),
        );
    }
    report::say(&format!("{} runs ({failed} failed) -> {to}", rows.len()));
    Ok(())
}

/// A progress bar on standard error when it is a terminal (and not
/// `-q`), hidden otherwise: a log or a pipe gets no bar.
pub fn progress(len: u64) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    if !(std::io::stderr().is_terminal() && super::report::progress_allowed()) {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} run {pos}/{len} {elapsed} (eta {eta})")
            .expect("a valid template"),
    );
    bar
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Red team: a sweep plot's error did not name the file.
    #[test]
    fn plot_errors_name_the_file() {
        let p = std::env::temp_dir()
            .join(format!("wb-sweep-plot-{}", std::process::id()))
            .join("none")
            .join("s.svg");
        let name = p.display().to_string();
        let pts = vec![(vec![0.1, 0.2], 1.0), (vec![0.3, 0.4], 2.0)];
        let axes = [
            Vary::parse("mu=0.1:0.3:2").unwrap(),
            Vary::parse("e_n=0.2:0.4:2").unwrap(),
        ];
        for (axes, grid) in [(&axes[..1], false), (&axes[..], true)] {
            let f = super::super::sweep_plot::SweepFigure {
                axes,
                figure: "apex",
                points: &pts,
                is_grid: grid,
                note: None,
            };
            let e = super::super::sweep_plot::plot(&f, &p).unwrap_err();
            assert!(e.contains(&name), "{e}");
        }
    }
}
