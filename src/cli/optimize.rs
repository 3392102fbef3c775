//! `wheelbot optimize`: the reference that maximises a jump objective under
//! the model's limits (CMA-ES over a parametrised reference; see
//! `crate::design`). Writes the best reference as a `--reference-file` CSV,
//! the convergence log, a summary JSON and the plot of the best run.

use super::simulate::{apply_sets, jumps_path};
use super::{plot, run};
use crate::control::reference::PSI_DOT_REF_MAX;
use crate::control::{ControlMode, Profile, Reference};
use crate::design::family::{table_csv, DEFAULT_PSI_DOT_MAX, PAPER_VERTICAL};
use crate::design::{evaluate, minimize, Family, Objective, Parametrisation, SearchOptions};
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

    /// What CMA-ES minimises: minus the score, plus the box penalty. A run
    /// that fails scores below any run that stands.
    pub fn cost(&self, u: &[f64]) -> f64 {
        let (p, out) = self.decode(u);
        let score = evaluate(self.config(&p), &self.objective, self.dt, self.t_end)
            .map_or(-2.0, |e| e.score);
        -score + BOX_PENALTY * out
    }

    /// The objective of the paper's vertical jump (its built-in profile, not
    /// the family) under the same model and limits.
    pub fn paper_vertical_value(&self) -> Result<f64, String> {
        self.paper_value(Profile::VerticalJump)
    }

    /// The objective of one of the paper's profiles under the same model
    /// and limits.
    pub fn paper_value(&self, profile: Profile) -> Result<f64, String> {
        let mut cfg = self.base.clone();
        cfg.reference = Reference::Profile(profile);
        let e = evaluate(cfg, &self.objective, self.dt, self.t_end).map_err(|e| e.to_string())?;
        Ok(e.value)
    }
}

/// The outcome of a search, in the problem's units.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Found {
    pub parameters: Vec<(String, f64)>,
    pub value: f64,
    pub evals: usize,
    pub generations: usize,
    pub stopped: Vec<String>,
    /// `generation,evals,best,best_so_far,sigma,<parameters>` lines.
    #[serde(skip)]
    pub log: String,
}

/// Runs the search on the current rayon pool; `tick` after each generation.
pub fn search(
    prob: &Problem,
    opts: &SearchOptions,
    mut tick: impl FnMut(),
) -> Result<Found, String> {
    let names = prob.par.names();
    let mut log = format!(
        "generation,evals,best,best_so_far,sigma,{}\n",
        names.join(",")
    );
    let x0 = prob.encode(&prob.par.start());
    let res = minimize(
        |u| prob.cost(u),
        &x0,
        opts,
        |g| {
            let (p, _) = prob.decode(&g.best_x);
            let ps: Vec<String> = p.iter().map(|v| v.to_string()).collect();
            log.push_str(&format!(
                "{},{},{},{},{},{}\n",
                g.index,
                g.evals,
                -g.best,
                -g.best_so_far,
                g.sigma,
                ps.join(",")
            ));
            tick();
        },
    )?;
    let (p, _) = prob.decode(&res.best_x);
    let value = evaluate(prob.config(&p), &prob.objective, prob.dt, prob.t_end)
        .map_err(|e| e.to_string())?
        .value;
    Ok(Found {
        parameters: names.into_iter().zip(p).collect(),
        value,
        evals: res.evals,
        generations: res.generations,
        stopped: res.stopped,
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
    let prob = problem_from(args)?;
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
    let found = pool.install(|| search(&prob, &opts, || bar.inc(1)))?;
    bar.finish_and_clear();
    let paper = prob.paper_vertical_value()?;

    let dir = &args.out_dir;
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
    let svg = dir.join("best.svg");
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
        "paper_vertical_value_body_lengths": paper,
        "improvement_body_lengths": found.value - paper,
        "improvement_ratio": if paper > 0.0 { Some(found.value / paper) } else { None },
        "seed": args.seed,
        "evals": found.evals,
        "generations": found.generations,
        "stopped": found.stopped,
        "paper_vertical_parameters": PAPER_VERTICAL,
        "paper_horizontal_value_body_lengths": prob.paper_value(Profile::HorizontalJump)?,
        "best_run": best.summary,
    });
    write(
        "summary.json",
        &(serde_json::to_string_pretty(&summary).expect("serializes") + "\n"),
    )?;
    let mut err = std::io::stderr();
    let _ = writeln!(
        err,
        "{}: {:.4} body lengths (paper's vertical jump: {:.4}) after {} runs; {}",
        prob.objective.name(),
        found.value,
        paper,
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
    Ok(())
}
