//! `wheelbot optimize`: the reference that maximises a jump objective under
//! the model's limits (CMA-ES over a parametrised reference; see
//! `crate::design`). Writes the best reference as a `--reference-file` CSV,
//! the convergence log, a summary JSON and the plot of the best run.

use super::simulate::{apply_sets, jumps_path};
use super::{plot, run};
use crate::control::reference::PSI_DOT_REF_MAX;
use crate::control::{ControlMode, Reference};
use crate::design::family::{table_csv, DEFAULT_PSI_DOT_MAX, PAPER_HORIZONTAL, PAPER_VERTICAL};
use crate::design::{evaluate, minimize_until, Family, Objective, Parametrisation, SearchOptions};
use crate::sim::Config;
use clap::{Args, ValueEnum};
use std::io::IsTerminal;
use std::path::PathBuf;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FamilyArg {
    /// The paper's: ramp rate and duration, pre-swing level and duration, jump speed.
    Paper,
    /// A free piecewise-linear table of `--knots` values over `--horizon`.
    Knots,
}

#[derive(Debug, Args)]
pub struct OptimizeArgs {
    /// first-apex, max-apex, flight-distance[:K], total-distance, or
    /// mix:TERM=WEIGHT,... (body lengths).
    #[arg(long, default_value = "first-apex")]
    pub objective: String,
    #[arg(long, value_enum, default_value = "paper")]
    pub family: FamilyArg,
    /// Knots of the free table (2 to 1000).
    #[arg(long, default_value_t = 12)]
    pub knots: usize,
    /// Time span of the free table's knots (s, 1e-3 to 1e4).
    #[arg(long, default_value_t = 6.0)]
    pub horizon: f64,
    /// Speed limit on the reference (rad/s): every value is clamped to it.
    #[arg(long, default_value_t = DEFAULT_PSI_DOT_MAX)]
    pub psi_dot_max: f64,
    /// Model parameters, as on `simulate` (e.g. mu=0.6, e_n=0.3, tau_max=0.3).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The most generations to run (at least 1; the search may stop
    /// earlier, once its values settle).
    #[arg(long, default_value_t = 40)]
    pub generations: usize,
    /// Points per generation, 2 to 1000 (default: CMA-ES's 4 + 3 ln n).
    #[arg(long)]
    pub population: Option<usize>,
    /// Initial step, as a fraction of each parameter's range (1e-6 to 1).
    #[arg(long, default_value_t = 0.15)]
    pub sigma: f64,
    /// Worker threads, 1 to 256 (default: one per core). Any count gives
    /// the same result.
    #[arg(long)]
    pub threads: Option<usize>,
    #[arg(long, default_value_t = 1e-3)]
    pub dt: f64,
    #[arg(long, default_value_t = 8.0)]
    pub t_end: f64,
    /// Directory for best_reference.csv, convergence.csv, summary.json,
    /// best_run.csv, the figures best.<ext> and best_jumps.<ext>, and
    /// best.html (the animation, at 1/4 speed); made if missing.
    #[arg(long, value_name = "DIR")]
    pub out_dir: PathBuf,
    /// The figures' format: png or svg.
    #[arg(long, value_name = "png|svg", default_value = "svg")]
    pub figures: String,
}

/// The files written to `--out-dir` besides the figures `best.<ext>` and
/// (when the best run flies) `best_jumps.<ext>`.
const OUTPUTS: [&str; 5] = [
    "best_reference.csv",
    "convergence.csv",
    "summary.json",
    "best_run.csv",
    "best.html",
];

/// A design problem: the model, the parametrisation and the objective.
#[derive(Debug, Clone)]
pub struct Problem {
    pub base: Config,
    pub par: Parametrisation,
    pub objective: Objective,
    pub dt: f64,
    pub t_end: f64,
}

/// Penalty per unit (of the normalised range) squared outside the box:
/// larger than any objective difference in body lengths, so the search
/// comes back inside.
const BOX_PENALTY: f64 = 100.0;

impl Problem {
    /// The configuration that runs parameters `p`; an error if they make
    /// no valid reference table (never inside the box of the limits the
    /// command line accepts).
    pub fn config(&self, p: &[f64]) -> Result<Config, String> {
        Ok(Config {
            reference: Reference::Table(self.par.try_table(p)?),
            ..self.base.clone()
        })
    }

    /// Normalised `u` (the box is `[0, 1]^n`) to parameters, and the
    /// squared distance outside the box.
    pub fn decode(&self, u: &[f64]) -> (Vec<f64>, f64) {
        let mut out = 0.0;
        let p = u
            .iter()
            .zip(self.par.bounds())
            .map(|(&ui, (lo, hi))| {
                let c = ui.clamp(0.0, 1.0);
                out += (ui - c) * (ui - c);
                lo + (hi - lo) * c
            })
            .collect();
        (p, out)
    }

    pub fn encode(&self, p: &[f64]) -> Vec<f64> {
        p.iter()
            .zip(self.par.bounds())
            .map(|(&pi, (lo, hi))| (pi - lo) / (hi - lo))
            .collect()
    }

    /// What the search maximises at parameters `p` inside the box: the
    /// run's [`score`](crate::design::Evaluation::score); a run that fails
    /// scores below any run that stands. No box penalty: this is the number
    /// reported (convergence log, summary), for candidates and the
    /// baseline alike.
    pub fn score(&self, p: &[f64]) -> f64 {
        self.config(p).ok().map_or(FAILED_SCORE, |cfg| {
            evaluate(cfg, &self.objective, self.dt, self.t_end).map_or(FAILED_SCORE, |e| e.score)
        })
    }

    /// What CMA-ES minimises: minus the score, plus the box penalty.
    pub fn cost(&self, u: &[f64]) -> f64 {
        let (p, out) = self.decode(u);
        -self.score(&p) + BOX_PENALTY * out
    }

    /// One of the paper's profiles (in the paper family's parameters) as a
    /// candidate would be run: moved into the search box and clamped to
    /// `±psi_dot_max`, so that the baseline obeys the candidates' limits.
    pub fn baseline(&self, paper: &[f64; 5]) -> Baseline {
        let par = Parametrisation {
            family: Family::Paper,
            psi_dot_max: self.par.psi_dot_max,
        };
        let parameters = par.clamp(paper);
        let e = par
            .try_table(&parameters)
            .map_err(crate::cli::run::RunError::Setup)
            .and_then(|table| {
                let cfg = Config {
                    reference: Reference::Table(table),
                    ..self.base.clone()
                };
                evaluate(cfg, &self.objective, self.dt, self.t_end)
            });
        Baseline {
            parameters,
            score: e.as_ref().map_or(FAILED_SCORE, |e| e.score),
            value: e.map_err(|e| e.to_string()),
        }
    }

    /// The objective of the paper's vertical jump under the same model and
    /// limits (`None`: the flight it needs never happens).
    pub fn paper_vertical_value(&self) -> Result<Option<f64>, String> {
        self.baseline(&PAPER_VERTICAL).value.map(|e| e.value)
    }
}

/// The score of a run that fails (below the lift-off surrogate's -1).
const FAILED_SCORE: f64 = -2.0;

/// The paper's profile under the problem's limits, and what it scores.
#[derive(Debug, Clone)]
pub struct Baseline {
    /// The paper-family parameters actually run (clamped).
    pub parameters: Vec<f64>,
    pub score: f64,
    pub value: Result<crate::design::Evaluation, String>,
}

/// The outcome of a search, in the problem's units.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Found {
    pub parameters: Vec<(String, f64)>,
    /// The objective of the best run (`None`: a flight it needs never
    /// happened).
    pub value: Option<f64>,
    /// The best run's score ([`Problem::score`]), the convergence log's
    /// last `best_so_far_score`.
    pub score: f64,
    pub evals: usize,
    pub generations: usize,
    pub stopped: Vec<String>,
    /// A stop request ended the search (the result is of the generations
    /// completed before it).
    pub interrupted: bool,
    /// The starting point ([`Parametrisation::start`], run under the same
    /// limits) scored higher than every point the search ran, and is the
    /// result: the result is never worse than the start.
    pub start_kept: bool,
    /// The starting point's score.
    pub start_score: f64,
    /// `generation,evals,best_score,best_so_far_score,sigma,<parameters>` lines.
    #[serde(skip)]
    pub log: String,
}

/// The convergence log's header: scores are [`Problem::score`], without
/// the box penalty; `best_so_far_score` (and the parameters) are of the
/// best of the starting point and every generation so far.
pub fn log_header(names: &[String]) -> String {
    format!(
        "generation,evals,best_score,best_so_far_score,sigma,{}\n",
        names.join(",")
    )
}

/// Runs the search on the current rayon pool; `tick` after each generation.
pub fn search(prob: &Problem, opts: &SearchOptions, tick: impl FnMut()) -> Result<Found, String> {
    search_until(prob, opts, || false, tick)
}

/// [`search`] that ends once `stop()` is true, with the best of the
/// generations completed (`Found::interrupted`).
pub fn search_until(
    prob: &Problem,
    opts: &SearchOptions,
    stop: impl Fn() -> bool + Sync,
    mut tick: impl FnMut(),
) -> Result<Found, String> {
    let names = prob.par.names();
    let mut log = log_header(&names);
    let start = prob.par.try_start()?;
    let x0 = prob.encode(&start);
    // The start is the baseline the search must beat: scored first, it is
    // the best so far until a generation scores higher.
    let start_score = prob.score(&start);
    // The score of the search's best so far, computed again only when it
    // moves.
    let mut best: Option<(Vec<f64>, f64)> = None;
    let res = minimize_until(
        |u| prob.cost(u),
        &x0,
        opts,
        stop,
        |g| {
            // Scores of the decoded points (a point outside the box runs
            // clamped to it), evaluated again so that the log carries the
            // score, not the cost with its penalty.
            let (p, _) = prob.decode(&g.best_x);
            let so_far = match &best {
                Some((x, s)) if *x == g.best_x => *s,
                _ => prob.score(&p),
            };
            best = Some((g.best_x.clone(), so_far));
            let this = if g.x == g.best_x {
                so_far
            } else {
                prob.score(&prob.decode(&g.x).0)
            };
            let (p, so_far) = if start_score > so_far {
                (start.clone(), start_score)
            } else {
                (p, so_far)
            };
            let ps: Vec<String> = p.iter().map(|v| v.to_string()).collect();
            log.push_str(&format!(
                "{},{},{},{},{},{}\n",
                g.index,
                g.evals,
                this,
                so_far,
                g.sigma,
                ps.join(",")
            ));
            tick();
        },
    )?;
    let (p, _) = prob.decode(&res.best_x);
    let e = evaluate(prob.config(&p)?, &prob.objective, prob.dt, prob.t_end);
    let searched = e.as_ref().map_or(FAILED_SCORE, |e| e.score);
    let start_kept = start_score > searched;
    let (p, e) = if start_kept {
        let e = evaluate(prob.config(&start)?, &prob.objective, prob.dt, prob.t_end);
        (start, e)
    } else {
        (p, e)
    };
    let e = e.map_err(|e| e.to_string())?;
    Ok(Found {
        parameters: names.into_iter().zip(p).collect(),
        value: e.value,
        score: e.score,
        evals: res.evals,
        generations: res.generations,
        stopped: res.stopped,
        interrupted: res.interrupted,
        start_kept,
        start_score,
        log,
    })
}

/// The most knots of the free table: each is a dimension of the search
/// (CMA-ES keeps an n × n covariance; 100000 knots asked for 80 GB).
pub const MAX_KNOTS: usize = 1000;

/// The shortest `--horizon` (s): the knots of a shorter table are so close
/// in time that their slopes overflow (1e-310 panicked); the longest is
/// the longest run, [`run::MAX_T_END`].
pub const MIN_HORIZON: f64 = 1e-3;

/// The most points per generation: each is a whole run.
pub const MAX_POPULATION: usize = 1000;

/// The range of `--sigma`, a fraction of each parameter's range (the box
/// is `[0, 1]`): the cmaes crate takes any positive normal number, but a
/// step below 1e-6 of a range never moves and one above the box only
/// samples its walls.
pub const SIGMA_RANGE: (f64, f64) = (1e-6, 1.0);

pub fn problem_from(args: &OptimizeArgs) -> Result<Problem, String> {
    let objective = Objective::parse(&args.objective)?;
    run::check_grid(args.dt, args.t_end)?;
    let family = match args.family {
        FamilyArg::Paper => Family::Paper,
        FamilyArg::Knots => {
            if !(2..=MAX_KNOTS).contains(&args.knots) {
                return Err(format!(
                    "--knots: must be within [2, {MAX_KNOTS}], got {}",
                    args.knots
                ));
            }
            let top = run::MAX_T_END;
            if !(args.horizon.is_finite() && (MIN_HORIZON..=top).contains(&args.horizon)) {
                return Err(format!(
                    "--horizon: must be within [{MIN_HORIZON}, {top}] s, got {:e}",
                    args.horizon
                ));
            }
            Family::Knots {
                knots: args.knots,
                horizon: args.horizon,
            }
        }
    };
    // The upper end keeps the family's products finite (1e308 made NaN
    // knots) and the tables within the range a reference table may hold.
    let top = PSI_DOT_REF_MAX;
    if !(args.psi_dot_max.is_finite() && args.psi_dot_max > 0.0 && args.psi_dot_max <= top) {
        return Err(format!(
            "--psi-dot-max: must be in (0, {top:e}] rad/s, got {:e}",
            args.psi_dot_max
        ));
    }
    // The reference is what the search finds: no `--set` chooses it.
    if let Some(s) = args
        .set
        .iter()
        .find(|s| s.split_once('=').map_or(s.as_str(), |(n, _)| n).trim() == "reference")
    {
        return Err(format!(
            "--set {s}: optimize searches the reference itself (--family); \
             replay its best_reference.csv with simulate --reference-file"
        ));
    }
    let mut base = Config {
        control: ControlMode::Proportional,
        ..Config::default()
    };
    apply_sets(&mut base, &args.set, false)?;
    // The search runs the full contact model (the README's promise): the
    // paper's ends every run at the first landing and has no slip.
    if base.contact != crate::sim::ContactModel::Full {
        return Err(
            "--set contact_model: optimize runs the full contact model (contact_model = 1); \
             the paper's (0) is for simulate and sweep"
                .into(),
        );
    }
    Ok(Problem {
        base,
        par: Parametrisation {
            family,
            psi_dot_max: args.psi_dot_max,
        },
        objective,
        dt: args.dt,
        t_end: args.t_end,
    })
}

pub fn optimize(args: &OptimizeArgs) -> Result<(), String> {
    // Zero would still run the crate's first generation.
    if args.generations == 0 {
        return Err("--generations: at least 1".into());
    }
    // The cmaes crate's own checks, with the option and its range named
    // (it says only `PopulationSize` or `InitialStepSize`).
    if let Some(n) = args.population {
        if !(2..=MAX_POPULATION).contains(&n) {
            return Err(format!(
                "--population: must be within [2, {MAX_POPULATION}], got {n}"
            ));
        }
    }
    let (lo, hi) = SIGMA_RANGE;
    if !(lo..=hi).contains(&args.sigma) {
        return Err(format!(
            "--sigma: must be within [{lo:e}, {hi}] (a fraction of each parameter's range), got {}",
            args.sigma
        ));
    }
    super::sweep::check_threads(args.threads)?;
    let prob = problem_from(args)?;
    let ext = match args.figures.as_str() {
        "png" | "svg" => args.figures.as_str(),
        other => return Err(format!("--figures: png or svg, got `{other}`")),
    };
    // Every output path before the search: all are written or none.
    let dir = &args.out_dir;
    let svg = dir.join(format!("best.{ext}"));
    super::figure::format_of("--figures", &svg)?;
    let files: Vec<PathBuf> = OUTPUTS
        .iter()
        .map(|n| dir.join(n))
        .chain([svg.clone(), jumps_path(&svg)])
        .collect();
    let outs: Vec<(&str, &std::path::Path)> =
        files.iter().map(|p| ("--out-dir", p.as_path())).collect();
    // The directory is asked for: made (and said), then the files probed.
    let made = super::outputs::make_out_dir("--out-dir", dir)?;
    if let Err(e) = super::outputs::check_writable(&outs) {
        made.undo();
        return Err(e);
    }
    let opts = SearchOptions {
        seed: args.seed,
        population: args.population,
        max_generations: args.generations,
        sigma: args.sigma,
        ..SearchOptions::default()
    };
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(n) = args.threads {
        pool = pool.num_threads(n);
    }
    let pool = pool.build().map_err(|e| format!("--threads: {e}"))?;
    let bar = if std::io::stderr().is_terminal() && super::report::progress_allowed() {
        indicatif::ProgressBar::new(args.generations as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} generation {pos}/{len} {elapsed}")
            .expect("a valid template"),
    );
    // From here on a signal stops the search, which then writes its best
    // so far (and the log) and exits with 128 + the signal.
    let interrupt = super::interrupt::Interrupt::register()?;
    let found = match pool
        .install(|| search_until(&prob, &opts, || interrupt.requested(), || bar.inc(1)))
    {
        Ok(f) => f,
        Err(e) => {
            made.undo();
            return Err(e);
        }
    };
    bar.finish_and_clear();
    // The paper's profiles under the same limits as every candidate.
    let vertical = prob.baseline(&PAPER_VERTICAL);
    let paper = vertical.value.clone()?.value;
    let horizontal = prob.baseline(&PAPER_HORIZONTAL).value?.value;

    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).map_err(|e| format!("{}: {e}", p.display()))?;
        super::report::wrote(&p);
        Ok::<(), String>(())
    };
    let p: Vec<f64> = found.parameters.iter().map(|(_, v)| *v).collect();
    let rows = prob.par.rows(&p);
    write("best_reference.csv", &table_csv(&rows))?;
    write("convergence.csv", &found.log)?;
    // The best reference's whole run, as `simulate` gives it.
    let best = run::run(prob.config(&p)?, prob.dt, prob.t_end).map_err(|e| e.to_string())?;
    let mut csv = run::csv_header() + "\n";
    for r in &best.rows {
        csv.push_str(&run::csv_line(r));
        csv.push('\n');
    }
    write("best_run.csv", &csv)?;
    plot::paper_figure(&best.rows, &best.summary.flights, prob.base.params.r, &svg)?;
    super::report::wrote(&svg);
    if best.summary.flights.is_empty() {
        super::report::remove_stale(
            &jumps_path(&svg),
            "an earlier run's: this best run has no flight",
        )?;
    } else {
        plot::jumps_figure(
            &best.rows,
            &best.summary.flights,
            prob.base.params.r,
            &jumps_path(&svg),
        )?;
        super::report::wrote(&jumps_path(&svg));
    }
    // The other format's figures of an earlier run are not this run's.
    let other = dir.join(format!("best.{}", if ext == "png" { "svg" } else { "png" }));
    for f in [other.clone(), jumps_path(&other)] {
        super::report::remove_stale(&f, "an earlier run's, in the other format")?;
    }
    write(
        "best.html",
        &super::animate::html(&best.rows, &prob.base.params, 0.25),
    )?;
    let summary = serde_json::json!({
        "objective": prob.objective.name(),
        "family": format!("{:?}", prob.par.family),
        "psi_dot_max": prob.par.psi_dot_max,
        "parameters": found.parameters.iter().map(|(n, v)| (n.clone(), serde_json::json!(v))).collect::<serde_json::Map<_, _>>(),
        "value_body_lengths": found.value,
        "score": found.score,
        "paper_vertical_value_body_lengths": paper,
        "paper_vertical_score": vertical.score,
        "improvement_body_lengths": found.value.zip(paper).map(|(v, p)| v - p),
        "improvement_ratio": found.value.zip(paper).filter(|&(_, p)| p > 0.0).map(|(v, p)| v / p),
        "seed": args.seed,
        "evals": found.evals,
        "generations": found.generations,
        "stopped": found.stopped,
        "start_kept": found.start_kept,
        "start_score": found.start_score,
        "interrupted": interrupt.signal().filter(|_| found.interrupted).map(super::interrupt::name),
        "paper_vertical_parameters": vertical.parameters,
        "paper_horizontal_value_body_lengths": horizontal,
        "best_run": best.summary,
    });
    write(
        "summary.json",
        &(serde_json::to_string_pretty(&summary).expect("serializes") + "\n"),
    )?;
    let bl = |v: Option<f64>| {
        v.map_or("none (no such flight)".into(), |v| {
            format!("{v:.4} body lengths")
        })
    };
    super::report::say(&format!(
        "{}: {} (paper's vertical jump under the same limits: {}) after {} runs; {}",
        prob.objective.name(),
        bl(found.value),
        bl(paper),
        found.evals,
        found
            .parameters
            .iter()
            .map(|(n, v)| format!("{n} = {v:.4}"))
            .collect::<Vec<_>>()
            .join(", ")
    ));
    if found.start_kept {
        super::report::say(&format!(
            "the search found nothing better than its starting point (score {}): that is the result",
            found.start_score
        ));
    }
    super::report::say(&super::simulate::flights_table(&best.summary.flights));
    if let Some(sig) = interrupt.signal() {
        super::interrupt::exit(
            sig,
            &format!(
                "the best of {} generations is in {}",
                found.generations,
                dir.display()
            ),
        );
    }
    Ok(())
}
