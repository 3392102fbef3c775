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
use std::io::{IsTerminal, Write};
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
    /// Knots of the free table.
    #[arg(long, default_value_t = 12)]
    pub knots: usize,
    /// Time span of the free table's knots (s).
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
    /// Points per generation (default: CMA-ES's 4 + 3 ln n).
    #[arg(long)]
    pub population: Option<usize>,
    /// Initial step, as a fraction of each parameter's range.
    #[arg(long, default_value_t = 0.15)]
    pub sigma: f64,
    /// Worker threads (default: all cores). Any count gives the same result.
    #[arg(long)]
    pub threads: Option<usize>,
    #[arg(long, default_value_t = 1e-3)]
    pub dt: f64,
    #[arg(long, default_value_t = 8.0)]
    pub t_end: f64,
    /// Directory for best_reference.csv, convergence.csv, summary.json,
    /// best_run.csv, best.svg and best.html (the animation, at 1/4 speed).
    #[arg(long, default_value = "optimize")]
    pub out_dir: PathBuf,
}

/// The files written to `--out-dir` (and `best_jumps.svg` when the best
/// run flies).
const OUTPUTS: [&str; 6] = [
    "best_reference.csv",
    "convergence.csv",
    "summary.json",
    "best_run.csv",
    "best.svg",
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
    pub fn config(&self, p: &[f64]) -> Config {
        Config {
            reference: Reference::Table(self.par.table(p)),
            ..self.base.clone()
        }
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
        evaluate(self.config(p), &self.objective, self.dt, self.t_end)
            .map_or(FAILED_SCORE, |e| e.score)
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
        let cfg = Config {
            reference: Reference::Table(par.table(&parameters)),
            ..self.base.clone()
        };
        let e = evaluate(cfg, &self.objective, self.dt, self.t_end);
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
    /// `generation,evals,best_score,best_so_far_score,sigma,<parameters>` lines.
    #[serde(skip)]
    pub log: String,
}

/// The convergence log's header: scores are [`Problem::score`], without
/// the box penalty.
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
    let x0 = prob.encode(&prob.par.start());
    // The score of the best so far, computed again only when it moves.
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
    let e = evaluate(prob.config(&p), &prob.objective, prob.dt, prob.t_end)
        .map_err(|e| e.to_string())?;
    Ok(Found {
        parameters: names.into_iter().zip(p).collect(),
        value: e.value,
        score: e.score,
        evals: res.evals,
        generations: res.generations,
        stopped: res.stopped,
        interrupted: res.interrupted,
        log,
    })
}

pub fn problem_from(args: &OptimizeArgs) -> Result<Problem, String> {
    let objective = Objective::parse(&args.objective)?;
    let family = match args.family {
        FamilyArg::Paper => Family::Paper,
        FamilyArg::Knots => {
            if args.knots < 2 {
                return Err(format!("--knots: at least 2, got {}", args.knots));
            }
            if !(args.horizon.is_finite() && args.horizon > 0.0) {
                return Err(format!("--horizon: must be positive, got {}", args.horizon));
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
    let mut base = Config {
        control: ControlMode::Proportional,
        ..Config::default()
    };
    apply_sets(&mut base, &args.set, true)?;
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
    let prob = problem_from(args)?;
    // Every output path before the search: all are written or none.
    let dir = &args.out_dir;
    let svg = dir.join("best.svg");
    let files: Vec<PathBuf> = OUTPUTS
        .iter()
        .map(|n| dir.join(n))
        .chain([jumps_path(&svg)])
        .collect();
    let outs: Vec<(&str, &std::path::Path)> =
        files.iter().map(|p| ("--out-dir", p.as_path())).collect();
    let made = super::outputs::check_writable(&outs)?;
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
    let bar = if std::io::stderr().is_terminal() {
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

    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).map_err(|e| format!("{}: {e}", p.display()))
    };
    let p: Vec<f64> = found.parameters.iter().map(|(_, v)| *v).collect();
    let rows = prob.par.rows(&p);
    write("best_reference.csv", &table_csv(&rows))?;
    write("convergence.csv", &found.log)?;
    // The best reference's whole run, as `simulate` gives it.
    let best = run::run(prob.config(&p), prob.dt, prob.t_end).map_err(|e| e.to_string())?;
    let mut csv = run::csv_header() + "\n";
    for r in &best.rows {
        csv.push_str(&run::csv_line(r));
        csv.push('\n');
    }
    write("best_run.csv", &csv)?;
    plot::paper_figure(&best.rows, &best.summary.flights, prob.base.params.r, &svg)?;
    if !best.summary.flights.is_empty() {
        plot::jumps_figure(
            &best.rows,
            &best.summary.flights,
            prob.base.params.r,
            &jumps_path(&svg),
        )?;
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
        "interrupted": interrupt.signal().filter(|_| found.interrupted).map(super::interrupt::name),
        "paper_vertical_parameters": vertical.parameters,
        "paper_horizontal_value_body_lengths": horizontal,
        "best_run": best.summary,
    });
    write(
        "summary.json",
        &(serde_json::to_string_pretty(&summary).expect("serializes") + "\n"),
    )?;
    let mut err = std::io::stderr();
    let bl = |v: Option<f64>| {
        v.map_or("none (no such flight)".into(), |v| {
            format!("{v:.4} body lengths")
        })
    };
    let _ = writeln!(
        err,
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
    );
    let _ = writeln!(
        err,
        "{}",
        super::simulate::flights_table(&best.summary.flights)
    );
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
