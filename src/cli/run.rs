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

/// The figures of merit of a run (see `INTERFACE.md`).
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
    /// Number of lift-offs.
    pub jumps: u32,
    /// Time the run ended (s): the first landing, or the requested end.
    pub end_time: f64,
    /// The run ended at the first landing (the paper's scope).
    pub terminated: bool,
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

/// Runs from `t = 0` to `t_end` (or the first landing), reporting every
/// `dt` and at each event. Grid times are `k · dt` (no accumulated drift).
pub fn run(cfg: Config, dt: f64, t_end: f64) -> Result<Run, RunError> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(RunError::Setup(format!(
            "output interval must be positive, got {dt}"
        )));
    }
    if !(t_end.is_finite() && t_end > 0.0) {
        return Err(RunError::Setup(format!(
            "end time must be positive, got {t_end}"
        )));
    }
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
    let n = (t_end / dt - 1e-9).ceil() as u64;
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
        rows.push(Row {
            outputs: st.outputs(),
            event: None,
        });
    }
    let summary = summarize(&st, &rows);
    Ok(Run { rows, summary })
}

fn summarize(st: &Stepper, rows: &[Row]) -> Summary {
    let ev = |k: EventKind| rows.iter().find(|r| r.event == Some(k)).map(|r| r.outputs);
    let lift = ev(EventKind::Liftoff);
    let land = ev(EventKind::Landing);
    let apex_y = lift.map(|l| {
        let t0 = l.time;
        let t1 = land.map_or(f64::INFINITY, |o| o.time);
        rows.iter()
            .filter(|r| r.outputs.time >= t0 && r.outputs.time <= t1)
            .map(|r| r.outputs.y)
            .fold(f64::NEG_INFINITY, f64::max)
    });
    let stats = st.stats();
    Summary {
        liftoff_time: lift.map(|o| o.time),
        landing_time: land.map(|o| o.time),
        landing_x: land.map(|o| o.x),
        apex_y,
        apex_body_lengths: apex_y.map(|y| y / (2.0 * st.params().r)),
        jumps: st.outputs().jumps,
        end_time: st.time(),
        terminated: st.terminated(),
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

/// CSV header: `time`, the real outputs, `phase`, `jumps`, `event`.
pub fn csv_header() -> String {
    let mut h = String::from("time");
    for n in Outputs::REAL_NAMES {
        h.push(',');
        h.push_str(n);
    }
    h.push_str(",phase,jumps,event");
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
    let ev = match r.event {
        None => "",
        Some(EventKind::Liftoff) => "liftoff",
        Some(EventKind::Apex) => "apex",
        Some(EventKind::Landing) => "landing",
    };
    write!(s, ",{},{},{}", o.phase as i32, o.jumps, ev).unwrap();
    s
}
