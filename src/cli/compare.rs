//! `wheelbot compare`: a hardware-in-the-loop run (the CSV `hil-run --csv`
//! writes) against the simulation of the same reference with the driver's
//! velocity loop (`control_mode = 2`): the differences in `psi_dot` and
//! `I_q` at the run's rows, and in the lift-off time, printed and plotted.
//! What difference to expect, and why, is in `docs/src/hil.md`.

use super::figure::{self, Figure, Line, Mark, Panel, BLUE_, VERMILION};
use super::report;
use super::simulate::{apply_sets, ReferenceArg};
use crate::control::{ControlMode, Profile, Reference};
use crate::sim::{Config, EventKind, Phase, StepError, Stepper};
use clap::Args;
use plotters::prelude::*;
use serde::Serialize;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct CompareArgs {
    /// The HIL run's CSV (`hil-run --csv`): a header naming at least
    /// `time`, `psi_dot`, `I_q`, `phase` and `psi_dot_target` (which must
    /// be the reference simulated here: a run of another reference is
    /// refused).
    #[arg(long, value_name = "FILE")]
    pub hil: PathBuf,
    /// The reference the HIL run followed.
    #[arg(long, value_enum, default_value = "vertical-jump")]
    pub reference: ReferenceArg,
    /// A parameter of the simulation, as for `simulate` (the driver's
    /// limits as the host wrote them, e.g. `--set vel_limit=521553`);
    /// `control_mode` defaults to 2. Repeatable, once per name; not
    /// `reference` (that is `--reference`).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// A figure (.png or .svg): psi_dot and I_q of both runs, and their
    /// differences.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Summary JSON; `-` for standard output.
    #[arg(long, value_name = "FILE|-")]
    pub summary_json: Option<String>,
}

/// One row of the HIL run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HilRow {
    pub time: f64,
    pub psi_dot: f64,
    pub i_q: f64,
    pub phase: i32,
}

/// One `psi_dot_target` cell of the CSV and where it is, for the check
/// that the run followed the reference the simulation follows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SetPointCell {
    /// The file's line (1-based, as an editor counts).
    pub line: usize,
    pub time: f64,
    pub psi_dot_target: f64,
}

/// A HIL run's CSV: its rows (one per time) and every `psi_dot_target`.
#[derive(Debug, Clone, PartialEq)]
pub struct HilCsv {
    pub rows: Vec<HilRow>,
    pub set_points: Vec<SetPointCell>,
}

/// Reads the CSV by its header's names (any column order; extra columns
/// are ignored). Every value must be a finite number and `phase` one of
/// the interface's codes (0, 1, 2).
/// The largest HIL CSV `compare` reads (256 MiB, some 6 million rows of
/// `hil-run`'s: hours at 1 kHz): a device or a runaway file is refused
/// instead of filling memory.
pub const MAX_HIL_CSV_BYTES: u64 = 256 << 20;

pub fn read_hil_csv(text: &str) -> Result<HilCsv, String> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.starts_with('#'));
    let (_, header) = lines.next().ok_or("empty CSV")?;
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    // A name twice would leave which column is meant to chance.
    for (i, n) in names.iter().enumerate() {
        if names[..i].contains(n) {
            return Err(format!("the header names the column `{n}` twice"));
        }
    }
    let col = |n: &str| {
        names
            .iter()
            .position(|c| *c == n)
            .ok_or_else(|| format!("the header has no `{n}` column"))
    };
    let (ct, cv, ci, cp) = (col("time")?, col("psi_dot")?, col("I_q")?, col("phase")?);
    let cr = col("psi_dot_target")?;
    let mut rows: Vec<HilRow> = Vec::new();
    let mut set_points = Vec::new();
    for (i, line) in lines {
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        let num = |c: usize| -> Result<f64, String> {
            let s = f
                .get(c)
                .ok_or_else(|| format!("line {}: too few fields", i + 1))?;
            s.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| format!("line {}: `{s}` is not a finite number", i + 1))
        };
        let phase = num(cp)?;
        // The phase is a code, not a measurement: 2.5 or 7 is no phase
        // (and `as i32` would have read 2.5 as a flight).
        if ![0.0, 1.0, 2.0].contains(&phase) {
            return Err(format!(
                "line {}: phase `{}` must be 0 (rolling), 1 (slipping) or 2 (flight)",
                i + 1,
                f[cp]
            ));
        }
        let row = HilRow {
            time: num(ct)?,
            psi_dot: num(cv)?,
            i_q: num(ci)?,
            phase: phase as i32,
        };
        set_points.push(SetPointCell {
            line: i + 1,
            time: row.time,
            psi_dot_target: num(cr)?,
        });
        if row.time < 0.0 {
            return Err(format!(
                "line {}: time {} is before the run's start",
                i + 1,
                f[ct]
            ));
        }
        match rows.last() {
            Some(r) if row.time < r.time => {
                return Err(format!("line {}: time goes back", i + 1));
            }
            // A repeated time (an event row on the grid): the first row
            // stands for it. psi_dot is continuous, so a second row at the
            // same instant must agree on it (I_q and the phase may jump at
            // an event); one that does not is not the same run.
            Some(r) if row.time == r.time => {
                if row.psi_dot != r.psi_dot {
                    return Err(format!(
                        "line {}: a second row at time {} with another psi_dot ({} against {})",
                        i + 1,
                        f[ct],
                        row.psi_dot,
                        r.psi_dot
                    ));
                }
            }
            _ => rows.push(row),
        }
    }
    if rows.is_empty() {
        return Err("no rows".into());
    }
    Ok(HilCsv { rows, set_points })
}

/// The rows of [`read_hil_csv`].
pub fn parse_hil_csv(text: &str) -> Result<Vec<HilRow>, String> {
    read_hil_csv(text).map(|c| c.rows)
}

/// The `psi_dot_target` the simulation reports at `t` (`Outputs`: the
/// reference the controller tracks at that instant; 0 in torque mode).
pub fn simulated_set_point(cfg: &Config, t: f64) -> f64 {
    match cfg.control {
        ControlMode::Proportional | ControlMode::Velocity => cfg.reference.value(t, 0.0),
        ControlMode::Torque | ControlMode::Relative => 0.0,
    }
}

/// How far a HIL run's `psi_dot_target` may be from the simulated
/// reference `r` and still be the same set-point: it crosses the wire as
/// an f32 (ticks/s), and rounding to the nearest f32 moves it by at most
/// half an ulp, 2⁻²⁴ of the value; its conversions between rad/s and
/// ticks/s in f64 add a few f64 roundings (2⁻⁵³ of it each; four
/// allowed). A set-point of another reference, or one step late, is
/// orders of magnitude further (the vertical jump's ramp moves 2⁻⁹ of its
/// value per millisecond at 1 s).
pub fn set_point_tolerance(r: f64) -> f64 {
    r.abs() * (2f64.powi(-24) + 4.0 * 2f64.powi(-53))
}

/// Refuses a CSV whose `psi_dot_target` is not the simulated reference's
/// set-point at its time, naming the first line where it differs: a run
/// of another reference (or control mode) compared with this simulation
/// would show differences that are no measurement of anything.
pub fn check_set_points(cfg: &Config, cells: &[SetPointCell]) -> Result<(), String> {
    for c in cells {
        let want = simulated_set_point(cfg, c.time);
        // (Finite: the CSV's numbers are, and so is the reference.)
        let d = (c.psi_dot_target - want).abs();
        if d > set_point_tolerance(want) {
            return Err(format!(
                "line {}: psi_dot_target {} at t = {} s is not the simulated set-point {} \
                 (the simulation's reference, control_mode {}; they differ by {d:e}, more than \
                 the f32 precision of the wire): the run followed another reference or control mode",
                c.line,
                c.psi_dot_target,
                c.time,
                want,
                cfg.control
                    .code()
                    .map_or("none".to_string(), |c| c.to_string()),
            ));
        }
    }
    Ok(())
}

/// Both runs at one of the HIL run's times.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Pair {
    pub time: f64,
    pub hil_psi_dot: f64,
    pub sim_psi_dot: f64,
    pub hil_i_q: f64,
    pub sim_i_q: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    #[serde(skip)]
    pub pairs: Vec<Pair>,
    pub rows: usize,
    /// HIL rows after the simulation's end (the paper's contact model ends
    /// at its first landing), not compared.
    pub rows_not_compared: usize,
    pub max_abs_psi_dot: f64,
    pub rms_psi_dot: f64,
    pub max_abs_i_q: f64,
    pub rms_i_q: f64,
    pub hil_liftoff_time: Option<f64>,
    pub sim_liftoff_time: Option<f64>,
    /// HIL minus simulation (s).
    pub liftoff_difference: Option<f64>,
}

/// Steps the simulation to each of the HIL run's times (while it runs;
/// the paper's contact model ends at the first landing) and compares.
pub fn compare(cfg: Config, hil: &[HilRow]) -> Result<Comparison, String> {
    let mut sim = Stepper::new(cfg).map_err(|e| e.to_string())?;
    let mut pairs = Vec::with_capacity(hil.len());
    let mut sim_lift = None;
    for r in hil {
        if r.time > sim.time() {
            if sim.terminated() {
                break;
            }
            let a = sim
                .advance(r.time - sim.time())
                .map_err(|e| e.to_string())?;
            if !a.complete {
                return Err(StepError::Budget {
                    t: sim.time(),
                    max_steps: sim.config().max_steps,
                }
                .to_string());
            }
            if sim_lift.is_none() {
                sim_lift = sim
                    .new_events()
                    .iter()
                    .find(|e| e.kind == EventKind::Liftoff)
                    .map(|e| e.outputs.time);
            }
        }
        if sim.time() < r.time {
            break; // the simulation ended before this row
        }
        let o = sim.outputs();
        pairs.push(Pair {
            time: r.time,
            hil_psi_dot: r.psi_dot,
            sim_psi_dot: o.psi_dot,
            hil_i_q: r.i_q,
            sim_i_q: o.i_q,
        });
    }
    let n = pairs.len().max(1) as f64;
    let stat = |f: fn(&Pair) -> f64| {
        let max = pairs.iter().map(|p| f(p).abs()).fold(0.0, f64::max);
        let rms = (pairs.iter().map(|p| f(p).powi(2)).sum::<f64>() / n).sqrt();
        (max, rms)
    };
    let (max_abs_psi_dot, rms_psi_dot) = stat(|p| p.hil_psi_dot - p.sim_psi_dot);
    let (max_abs_i_q, rms_i_q) = stat(|p| p.hil_i_q - p.sim_i_q);
    let hil_lift = hil
        .iter()
        .find(|r| r.phase == Phase::Flight as i32)
        .map(|r| r.time);
    Ok(Comparison {
        rows: pairs.len(),
        rows_not_compared: hil.len() - pairs.len(),
        pairs,
        max_abs_psi_dot,
        rms_psi_dot,
        max_abs_i_q,
        rms_i_q,
        hil_liftoff_time: hil_lift,
        sim_liftoff_time: sim_lift,
        liftoff_difference: hil_lift.zip(sim_lift).map(|(a, b)| a - b),
    })
}

/// Four panels over time: psi_dot of both runs, I_q of both runs, and
/// their differences (HIL − simulation), each lift-off marked.
struct ComparePlot<'a>(&'a Comparison);

impl Figure for ComparePlot<'_> {
    fn size(&self) -> (u32, u32) {
        (1200, figure::TITLE_HEIGHT + 2 * 390)
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<(), String> {
        let c = self.0;
        let series = |f: fn(&Pair) -> f64| c.pairs.iter().map(|p| (p.time, f(p))).collect();
        let mut panels = [
            Panel::new(
                "(a) relative pendulum rate",
                "t (s)",
                "psi_dot (rad/s)",
                vec![
                    Line::new("HIL", VERMILION, series(|p| p.hil_psi_dot)),
                    Line::new("simulation", BLUE_, series(|p| p.sim_psi_dot)),
                ],
            ),
            Panel::new(
                "(b) motor current",
                "t (s)",
                "I_q (A)",
                vec![
                    Line::new("HIL", VERMILION, series(|p| p.hil_i_q)),
                    Line::new("simulation", BLUE_, series(|p| p.sim_i_q)),
                ],
            ),
            Panel::new(
                "(c) HIL − simulation: psi_dot",
                "t (s)",
                "rad/s",
                vec![Line::new(
                    "psi_dot",
                    VERMILION,
                    series(|p| p.hil_psi_dot - p.sim_psi_dot),
                )],
            ),
            Panel::new(
                "(d) HIL − simulation: I_q",
                "t (s)",
                "A",
                vec![Line::new("I_q", BLUE_, series(|p| p.hil_i_q - p.sim_i_q))],
            ),
        ];
        for p in &mut panels {
            p.marks = [(c.hil_liftoff_time, VERMILION), (c.sim_liftoff_time, BLUE_)]
                .into_iter()
                .filter_map(|(t, colour)| Some(Mark { at: t?, colour }))
                .collect();
        }
        figure::title(
            root,
            "HIL run against the simulation of the driver's loop (lift-offs marked)",
        )?;
        for (p, area) in panels.iter().zip(figure::cells(root, 2, 2).iter()) {
            figure::draw_panel(root, area, p)?;
        }
        Ok(())
    }
}

pub fn plot(c: &Comparison, path: &Path) -> Result<(), String> {
    if c.pairs.len() < 2 {
        return Err(format!("--plot {}: nothing to plot", path.display()));
    }
    figure::render(&ComparePlot(c), "--plot", path)
}

pub fn config_from(args: &CompareArgs) -> Result<Config, String> {
    // One way to set each thing: a later `--set` silently overriding an
    // earlier one (or `--reference`) would simulate something the command
    // line does not say.
    let mut seen: Vec<&str> = Vec::new();
    for s in &args.set {
        let name = s.split_once('=').map_or(s.as_str(), |(n, _)| n).trim();
        if name == "reference" {
            return Err(format!(
                "--set {s}: compare takes the reference from --reference \
                 (vertical-jump or horizontal-jump), not from --set"
            ));
        }
        if seen.contains(&name) {
            return Err(format!(
                "--set {name} is given twice: one value per parameter"
            ));
        }
        seen.push(name);
    }
    let mut cfg = Config {
        reference: Reference::Profile(match args.reference {
            ReferenceArg::VerticalJump => Profile::VerticalJump,
            ReferenceArg::HorizontalJump => Profile::HorizontalJump,
        }),
        control: ControlMode::Velocity,
        ..Config::default()
    };
    apply_sets(&mut cfg, &args.set, false)?;
    Ok(cfg)
}

pub fn run(args: &CompareArgs) -> Result<(), String> {
    // No output may overwrite the input or the other output.
    let summary = args
        .summary_json
        .as_deref()
        .filter(|s| *s != "-")
        .map(std::path::Path::new);
    let outputs = [
        ("--plot", args.plot.as_deref()),
        ("--summary-json", summary),
    ];
    for (i, (name, p)) in outputs.iter().enumerate() {
        let Some(p) = p else { continue };
        if super::outputs::same_file(p, &args.hil) {
            return Err(format!("{name} {} is the --hil input", p.display()));
        }
        for (other, q) in &outputs[..i] {
            if q.is_some_and(|q| super::outputs::same_file(p, q)) {
                return Err(format!("{name} {} is also {other}", p.display()));
            }
        }
    }
    if let Some(p) = args.plot.as_deref() {
        figure::format_of("--plot", p)?;
    }
    let outs: Vec<(&str, &Path)> = outputs
        .iter()
        .filter_map(|(n, p)| Some((*n, (*p)?)))
        .collect();
    super::outputs::check_writable(&outs)?;
    let cfg = config_from(args)?;
    let text = crate::text_file::read_regular(&args.hil, MAX_HIL_CSV_BYTES, "a HIL run's CSV")
        .map_err(|e| format!("--hil {}: {e}", args.hil.display()))?;
    let at = |e: String| format!("--hil {}: {e}", args.hil.display());
    let csv = read_hil_csv(&text).map_err(at)?;
    check_set_points(&cfg, &csv.set_points).map_err(at)?;
    let spinner = report::spinner_after(
        std::time::Duration::from_millis(500),
        format!("simulating the {} rows of the HIL run", csv.rows.len()),
    );
    let c = compare(cfg, &csv.rows);
    drop(spinner);
    let c = c?;
    let fmt = |v: Option<f64>| v.map_or("none".to_string(), |v| format!("{v:.4} s"));
    report::say(&format!(
        "{} rows ({} after the simulation's end not compared): psi_dot max |HIL − sim| {:.4} \
         rad/s (rms {:.4}); I_q max {:.4} A (rms {:.4}); lift-off HIL {}, simulation {}, \
         difference {}",
        c.rows,
        c.rows_not_compared,
        c.max_abs_psi_dot,
        c.rms_psi_dot,
        c.max_abs_i_q,
        c.rms_i_q,
        fmt(c.hil_liftoff_time),
        fmt(c.sim_liftoff_time),
        fmt(c.liftoff_difference)
    ));
    if let Some(p) = &args.plot {
        plot(&c, p)?;
        report::wrote(p);
    }
    let json = serde_json::to_string_pretty(&c).expect("the comparison serializes");
    match args.summary_json.as_deref() {
        Some("-") => super::to_stdout("the summary", &(json + "\n")),
        Some(f) => {
            std::fs::write(f, json + "\n").map_err(|e| format!("{f}: {e}"))?;
            report::wrote(Path::new(f));
        }
        None => {}
    }
    Ok(())
}
