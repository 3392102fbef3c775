//! A whole run of the stepper on a fixed output grid, with the exact event
//! rows, and its summary. Used by `wheelbot simulate`, the tests and benches.

use crate::sim::{Config, EventKind, Outputs, StepError, Stepper};
use serde::Serialize;

/// One output row: a grid point (`event` is `None`) or a located event.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    pub outputs: Outputs,
    pub event: Option<EventKind>,
}

/// One flight: from a lift-off (or a bounce) to the next landing.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Flight {
    pub liftoff_time: f64,
    /// `null` if the run ended in the air.
    pub landing_time: Option<f64>,
    /// Highest hoop-centre height in the flight (m).
    pub apex_y: f64,
    /// `apex_y / (2 R)`.
    pub apex_body_lengths: f64,
    /// Hoop-centre x at landing minus at lift-off (m); `null` in the air.
    pub distance: Option<f64>,
    pub distance_body_lengths: Option<f64>,
    /// The flight began with a rebound (an impact that left the ground).
    pub bounce: bool,
}

/// The figures of merit of a run (the summary JSON, docs/src/cli.md).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// First lift-off (s), `null` if the robot never left the ground.
    pub liftoff_time: Option<f64>,
    /// First landing (s).
    pub landing_time: Option<f64>,
    /// Hoop-centre x at the first landing (m).
    pub landing_x: Option<f64>,
    /// Highest hoop-centre height in the first flight (m).
    pub apex_y: Option<f64>,
    /// `apex_y / (2 R)`.
    pub apex_body_lengths: Option<f64>,
    /// Number of lift-offs (bounces included).
    pub jumps: u32,
    /// Number of landings.
    pub landings: u32,
    /// Every flight, in order.
    pub flights: Vec<Flight>,
    /// The highest apex of all flights, in body lengths (`null` if none).
    pub max_apex_body_lengths: Option<f64>,
    /// Time the run ended (s): the first landing (paper's model), or the
    /// requested end.
    pub end_time: f64,
    /// The run ended at the first landing (the paper's scope).
    pub terminated: bool,
    /// The energy terms at the end (J): `energy − motor_work +
    /// friction_loss + impact_loss` stays at its start value; its largest
    /// deviation over the rows is `energy_balance_error`.
    pub motor_work: f64,
    pub friction_loss: f64,
    pub impact_loss: f64,
    pub energy_balance_error: f64,
    /// Deepest the hoop centre dipped below the ground in flight (m): the
    /// no-slip model's flight can begin pulled down (see the README).
    pub max_penetration: f64,
    /// Integrator steps accepted / rejected, right-hand side evaluations.
    pub steps_accepted: u64,
    pub steps_rejected: u64,
    pub rhs_evals: u64,
}

#[derive(Debug, Clone)]
pub struct Run {
    pub rows: Vec<Row>,
    pub summary: Summary,
}

/// The longest `--t-end` (s) the commands take. The robot's jumps take
/// seconds (the paper's runs 8 s); past this a run only rests or rolls,
/// and an unbounded end (1e308) made runs whose grid and step budget
/// could never finish (or, with a huge `--dt`, a misleading "too stiff"
/// budget message).
pub const MAX_T_END: f64 = 1e4;

/// The most output rows (`t_end / dt`) a run keeps: every row is held in
/// memory until the end (about 200 bytes each, and as many again for its
/// CSV line), so 1e6 rows are some 400 MB; a finer grid (`--dt 1e-300`)
/// filled the memory.
pub const MAX_ROWS: f64 = 1e6;

/// Checks `--dt` and `--t-end` of a command before any work: both finite
/// and positive, `t_end` at most [`MAX_T_END`], `dt` at most `t_end` (a
/// longer interval gave an empty run) and `t_end / dt` at most
/// [`MAX_ROWS`]. The message names the option and the allowed range.
pub fn check_grid(dt: f64, t_end: f64) -> Result<(), String> {
    if !(t_end.is_finite() && t_end > 0.0 && t_end <= MAX_T_END) {
        return Err(format!(
            "--t-end: must be within (0, {MAX_T_END}] s, got {t_end:e}"
        ));
    }
    if !(dt.is_finite() && dt > 0.0) {
        return Err(format!(
            "--dt: the output interval must be within (0, --t-end] s, got {dt:e}"
        ));
    }
    if dt > t_end {
        return Err(format!(
            "--dt {dt:e} is longer than --t-end {t_end:e}: the output interval must be within \
             (0, --t-end] s"
        ));
    }
    let rows = t_end / dt;
    if rows > MAX_ROWS {
        return Err(format!(
            "--dt {dt:e} with --t-end {t_end:e}: {rows:.3e} output rows, more than the {MAX_ROWS:.0} \
             a run keeps (--dt must be at least --t-end / {MAX_ROWS:.0} = {:e} s)",
            t_end / MAX_ROWS
        ));
    }
    Ok(())
}

/// Runs from `t = 0` to `t_end` (or, in the paper's model, the first
/// landing), reporting every `dt` and at each event. Grid times are `k · dt`
/// (no accumulated drift).
pub fn run(cfg: Config, dt: f64, t_end: f64) -> Result<Run, RunError> {
    check_times(dt, t_end)?;
    let mut st = Stepper::new(cfg).map_err(|e| RunError::Setup(e.to_string()))?;
    let mut rows = vec![Row {
        outputs: st.outputs(),
        event: None,
    }];
    for e in st.new_events() {
        rows.push(Row {
            outputs: e.outputs,
            event: Some(e.kind),
        });
    }
    let n = grid_points(dt, t_end);
    for k in 1..=n {
        let target = (k as f64 * dt).min(t_end);
        let adv = st.advance(target - st.time()).map_err(RunError::Step)?;
        for e in st.new_events() {
            rows.push(Row {
                outputs: e.outputs,
                event: Some(e.kind),
            });
        }
        if adv.terminated {
            break;
        }
        if !adv.complete {
            // The step budget ran out: the run cannot go on honestly from
            // a time that is not the one asked for.
            return Err(RunError::Step(StepError::Budget {
                t: st.time(),
                max_steps: st.config().max_steps,
            }));
        }
        rows.push(Row {
            outputs: st.outputs(),
            event: None,
        });
    }
    let summary = summarize(&st, &rows);
    Ok(Run { rows, summary })
}

/// The [`Summary`] of [`run`]`(cfg, dt, t_end)` without its rows: the
/// entry point of every command and binding that needs a run's figures
/// and not its trajectory (`wheelbot sweep`, batches of runs).
///
/// The same run as [`run`]'s, bit for bit: the same advances to the grid
/// `k · dt` (so the same step budget per advance), except those to grid
/// points the integrator has already passed, which take no step (see
/// [`Stepper::integrated_time`]); no outputs are computed there. Its
/// rows are the start, the events and the end, so every figure equals
/// [`run`]'s (flights, times, counters, work and losses, the integrator's
/// statistics) except `energy_balance_error`, which is the largest
/// deviation over these rows only: at most [`run`]'s, which also sees the
/// grid. It allocates per event, never per step or grid point.
pub fn summary(cfg: Config, dt: f64, t_end: f64) -> Result<Summary, RunError> {
    check_times(dt, t_end)?;
    let mut st = Stepper::new(cfg).map_err(|e| RunError::Setup(e.to_string()))?;
    let mut rows = Vec::with_capacity(64);
    rows.push(Row {
        outputs: st.outputs(),
        event: None,
    });
    let n = grid_points(dt, t_end);
    let target = |k: u64| (k as f64 * dt).min(t_end);
    let mut k = 1;
    while k <= n {
        k = first_ahead(k, n, st.integrated_time(), dt, target);
        let adv = st.advance_to(target(k)).map_err(RunError::Step)?;
        for e in st.new_events() {
            rows.push(Row {
                outputs: e.outputs,
                event: Some(e.kind),
            });
        }
        if adv.terminated {
            break;
        }
        if !adv.complete {
            return Err(RunError::Step(StepError::Budget {
                t: st.time(),
                max_steps: st.config().max_steps,
            }));
        }
        if k == n {
            rows.push(Row {
                outputs: st.outputs(),
                event: None,
            });
        }
        k += 1;
    }
    Ok(summarize(&st, &rows))
}

/// The first grid point from `k` on (up to the last, `n`, which is always
/// advanced to) that lies beyond `t`, where the integrator stands: the
/// ones before it would take no step.
fn first_ahead(k: u64, n: u64, t: f64, dt: f64, target: impl Fn(u64) -> f64) -> u64 {
    if target(k) > t || k == n {
        return k;
    }
    // An estimate from the division, then corrected against the grid's
    // own times (the division may round either way).
    let mut j = ((t / dt).floor() as u64).saturating_add(1).clamp(k, n);
    while j > k && target(j - 1) > t {
        j -= 1;
    }
    while j < n && target(j) <= t {
        j += 1;
    }
    j
}

/// The number of grid intervals of a run: the grid is `k · dt` for `k` in
/// `1..=n`, the last point clamped to `t_end`.
fn grid_points(dt: f64, t_end: f64) -> u64 {
    (t_end / dt - 1e-9).ceil() as u64
}

fn check_times(dt: f64, t_end: f64) -> Result<(), RunError> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(RunError::Setup(format!(
            "output interval must be positive, got {dt}"
        )));
    }
    if !(t_end.is_finite() && t_end > 0.0) {
        return Err(RunError::Setup(format!(
            "end time must be positive, got {t_end:e}"
        )));
    }
    Ok(())
}

/// The flights of a run, from its event rows: each starts at a lift-off or
/// bounce and ends at the next landing (or the run's last row); its apex
/// is the highest of the located apex events in it and its ends. Grid
/// rows between do not count: the highest point of a flight is an apex
/// (`y_dot` falling through 0) or an end, and a grid row near an apex could
/// only differ from it by rounding, which would make the figure depend on
/// the output grid.
pub fn flights(rows: &[Row], r: f64) -> Vec<Flight> {
    let mut out = Vec::new();
    let mut start: Option<(usize, bool)> = None;
    let close = |from: usize, to: Option<usize>, bounce: bool| {
        let lift = &rows[from].outputs;
        let end = to.unwrap_or(rows.len() - 1);
        let apex_y = rows[from..end]
            .iter()
            .filter(|r| r.event.is_some())
            .chain([&rows[end]])
            .map(|r| r.outputs.y)
            .fold(f64::NEG_INFINITY, f64::max);
        let land = to.map(|i| rows[i].outputs);
        let distance = land.map(|l| l.x - lift.x);
        Flight {
            liftoff_time: lift.time,
            landing_time: land.map(|l| l.time),
            apex_y,
            apex_body_lengths: apex_y / (2.0 * r),
            distance,
            distance_body_lengths: distance.map(|d| d / (2.0 * r)),
            bounce,
        }
    };
    for (i, row) in rows.iter().enumerate() {
        match row.event {
            Some(k) if k.begins_flight() => start = Some((i, k == EventKind::Bounce)),
            Some(EventKind::Landing) => {
                if let Some((from, bounce)) = start.take() {
                    out.push(close(from, Some(i), bounce));
                }
            }
            _ => {}
        }
    }
    if let Some((from, bounce)) = start {
        out.push(close(from, None, bounce));
    }
    out
}

fn summarize(st: &Stepper, rows: &[Row]) -> Summary {
    let r = st.params().r;
    let ev = |k: EventKind| rows.iter().find(|r| r.event == Some(k)).map(|r| r.outputs);
    let fl = flights(rows, r);
    let first = fl.first();
    let land = ev(EventKind::Landing);
    let stats = st.stats();
    let end = st.outputs();
    let e0 = rows[0].outputs.energy_balance();
    let balance_error = rows
        .iter()
        .map(|r| (r.outputs.energy_balance() - e0).abs())
        .fold(0.0, f64::max);
    Summary {
        liftoff_time: first.map(|f| f.liftoff_time),
        landing_time: land.map(|o| o.time),
        landing_x: land.map(|o| o.x),
        apex_y: first.map(|f| f.apex_y),
        apex_body_lengths: first.map(|f| f.apex_body_lengths),
        jumps: end.jumps,
        landings: end.landings,
        max_apex_body_lengths: fl
            .iter()
            .map(|f| f.apex_body_lengths)
            .fold(None, |m: Option<f64>, a| Some(m.map_or(a, |m| m.max(a)))),
        flights: fl,
        end_time: st.time(),
        terminated: st.terminated(),
        motor_work: end.motor_work,
        friction_loss: end.friction_loss,
        impact_loss: end.impact_loss,
        energy_balance_error: balance_error,
        max_penetration: st.max_penetration(),
        steps_accepted: stats.accepted,
        steps_rejected: stats.rejected,
        rhs_evals: stats.rhs_evals,
    }
}

#[derive(Debug, Clone, PartialEq)]
pub enum RunError {
    Setup(String),
    Step(StepError),
}

impl std::fmt::Display for RunError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunError::Setup(s) => write!(f, "{s}"),
            RunError::Step(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for RunError {}

/// CSV header: `time`, the real outputs, `phase`, `jumps`, `landings`, `event`.
pub fn csv_header() -> String {
    let mut h = String::from("time");
    for n in Outputs::REAL_NAMES {
        h.push(',');
        h.push_str(n);
    }
    h.push_str(",phase,jumps,landings,event");
    h
}

/// One CSV line (shortest round-trip float formatting: exact).
pub fn csv_line(r: &Row) -> String {
    use std::fmt::Write;
    let o = &r.outputs;
    let mut s = String::with_capacity(400);
    write!(s, "{}", o.time).unwrap();
    for v in o.reals() {
        write!(s, ",{v}").unwrap();
    }
    let ev = r.event.map_or("", |e| e.name());
    write!(s, ",{},{},{},{}", o.phase as i32, o.jumps, o.landings, ev).unwrap();
    s
}
