//! The hybrid stepper: the contact modes (rolling, slipping, flight), the
//! controller's saturation modes, the reference's breakpoints and the
//! events between them, advanced one communication interval at a time.
//! The modes, their switching functions and what happens at each switch
//! are in `modes.rs`; this file is the integration around them.
//!
//! Integration runs ahead of the communication point: a step is never cut
//! just because a communication point falls inside it; the outputs there
//! come from the step's dense output. So with unchanged inputs the trajectory
//! does not depend on the communication grid. When an input changes, the
//! stepper rolls back to the start of the step that covers the communication
//! point and re-steps exactly to it, then continues with the new input.
//!
//! Steps end exactly at the reference's breakpoints and at located events
//! (the step is redone to the event time, so the state there has the
//! method's full order). All per-step state is fixed-size: no heap use.

use super::config::{Config, ContactModel, InitialState, Inputs};
use super::continuation::Continuation;
use super::events::{Advance, Event, EventKind, Stats, StepError};
use super::memo::AtMemo;
use super::modes::{Mode, Switch, MAX_SWITCHES};
use super::outputs::{Counters, Outputs};
use crate::control::tinymovr_loop::{LoopState, TICKS_PER_RAD};
use crate::control::{ControlMode, Reference, Saturation, Segment};
use crate::integrator::{dopri5, roots};
use crate::physics::dynamics::{self, ix, N, N_PAPER};
use crate::physics::flight_arc::{ArcTorque, FlightArc};
use crate::physics::{Accel, Contact, ParamError, Params, State};
use serde::{Deserialize, Serialize};
use std::cell::Cell;

/// Event times are located to this width (s).
pub const EVENT_TOL: f64 = 1e-12;
/// Flight after lift-off may begin with the hoop centre dipping below the
/// ground: at the instant the normal force vanishes, the friction the no-slip
/// model needed vanishes too, and the pendulum's reaction can pull the hoop
/// down before its swing lifts it (the paper integrates through this). A dip
/// deeper than this fraction of `R` before the hoop ever rose is a landing.
pub const PENETRATION_LIMIT: f64 = 1e-3;
/// Number of interior samples of each step's dense output checked for a sign
/// change of the switching functions (besides the step's ends).
const SAMPLES: usize = 4;
/// Most coarse samples of one exact flight arc: with [`ARC_SAMPLE_TURN`]
/// this bounds an arc's length by the pendulum's turn.
const MAX_ARC_SAMPLES: usize = 64;
/// Largest turn of the pendulum (rad) between the coarse samples of an
/// exact flight arc. The hoop centre's height is the ballistic centre of
/// mass plus `k cos θ`, so its zero crossings (landings) and its
/// velocity's (apexes) follow the pendulum's turn. A bound of each
/// function's second derivative on the arc tells where two samples
/// suffice (the function is monotone between them, or cannot reach zero);
/// elsewhere the interval is sampled finely (see [`ARC_FINE_TURN`]).
const ARC_SAMPLE_TURN: f64 = 0.25;
/// The fine sampling of an interval that may hold more than its ends
/// show: 0.05 rad is what the integrator's samples spanned at the paper's
/// jump speed (steps of about 1 ms at 200 rad/s, four samples each), so
/// what it could see is seen.
const ARC_FINE_TURN: f64 = 0.05;

/// The integrator's point: time, state, mode and everything else that a
/// rollback must restore.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub(super) struct Point {
    pub t: f64,
    pub y: State,
    /// `f(t, y)` in the current mode (first stage of the next step).
    pub f: State,
    pub mode: Mode,
    pub counters: Counters,
    /// Proposed size of the next step.
    pub h: f64,
    /// Events recorded up to this point (length of `Stepper::events`).
    pub n_events: usize,
    pub ended: bool,
    /// In flight: the hoop centre has been above the ground since lift-off.
    pub risen: bool,
    /// Deepest the hoop centre has been below the ground (m, >= 0).
    pub max_penetration: f64,
    /// The switch whose event ended the previous step.
    pub just: Option<Switch>,
    /// Velocity mode: the driver's loop (set-point ramp, integrator,
    /// observer), updated at the start of each period.
    pub drive: LoopState,
    /// Velocity mode: periods started so far; the next one starts at
    /// `periods · TS`.
    pub periods: u64,
}

/// What [`Stepper::at`] computes at a point.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct At {
    pub sin: f64,
    pub cos: f64,
    /// The controller's unclamped torque ([`Stepper::demand`]).
    pub demand: f64,
    pub tau: f64,
    pub accel: Accel,
}

/// The last accepted step: the point it started from and its dense output.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub(super) struct LastStep {
    pub before: Point,
    pub dense: Continuation,
}

/// The hybrid simulation of one robot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Stepper {
    pub(super) cfg: Config,
    inputs: Inputs,
    /// Inputs the integration ahead of `t_comm` was computed with.
    pub(super) held: Inputs,
    t_comm: f64,
    pub(super) cur: Point,
    last: Option<LastStep>,
    pub(super) events: Vec<Event>,
    /// Events before this index were reported by an earlier `advance`.
    reported: usize,
    /// Range of `events` reported by the latest `advance`.
    new_events: (usize, usize),
    pub(super) stats: Stats,
    /// The last evaluation at a step's end, for the event search at that
    /// point (see `memo.rs`); not saved with the state.
    #[serde(skip)]
    pub(super) memo: AtMemo,
}

impl Stepper {
    /// A robot at rest on the ground, pendulum hanging down, at `t = 0`.
    pub fn new(cfg: Config) -> Result<Stepper, ParamError> {
        Self::with_inputs(cfg, Inputs::default())
    }

    pub fn with_inputs(cfg: Config, inputs: Inputs) -> Result<Stepper, ParamError> {
        Self::with_initial(cfg, inputs, InitialState::default())
    }

    /// A robot in the state `init` at `t = 0` (see [`InitialState`] for how
    /// the contact follows from it). Refused: a state below the ground,
    /// moving into it, or slipping in the paper's model (which has no slip).
    pub fn with_initial(
        cfg: Config,
        inputs: Inputs,
        init: InitialState,
    ) -> Result<Stepper, ParamError> {
        cfg.validate()?;
        let bad = |field: &str, reason: String| ParamError {
            field: field.into(),
            reason,
        };
        for (n, v) in [
            ("psi_dot_ref", inputs.psi_dot_ref),
            ("tau_cmd", inputs.tau_cmd),
            ("psi_ddot", inputs.psi_ddot),
        ] {
            if !v.is_finite() {
                return Err(bad(n, format!("must be finite, got {v}")));
            }
        }
        let mut y = State::zeros();
        for (i, v) in [
            init.phi,
            init.theta,
            init.x,
            init.y,
            init.phi_dot,
            init.theta_dot,
            init.x_dot,
            init.y_dot,
        ]
        .into_iter()
        .enumerate()
        {
            if !v.is_finite() {
                return Err(bad(
                    dynamics::STATE_NAMES[i],
                    format!("must be finite, got {v}"),
                ));
            }
            y[i] = v;
        }
        if init.y < 0.0 || (init.y == 0.0 && init.y_dot < 0.0) {
            return Err(bad(
                "y",
                "the hoop cannot start below the ground or moving into it".into(),
            ));
        }
        let v_c = dynamics::contact_velocity(&cfg.params, &y);
        let contact = if init.y > 0.0 || init.y_dot > 0.0 {
            Contact::Flight
        } else if v_c != 0.0 {
            if cfg.contact == ContactModel::Paper {
                return Err(bad(
                    "x_dot",
                    format!(
                        "the paper's model rolls without slip: x_dot must be R phi_dot = {}",
                        cfg.params.r * init.phi_dot
                    ),
                ));
            }
            Contact::Slipping { forward: v_c > 0.0 }
        } else {
            Contact::Rolling
        };
        let mut s = Stepper {
            cfg,
            inputs,
            held: inputs,
            t_comm: 0.0,
            cur: Point {
                t: 0.0,
                y,
                f: State::zeros(),
                mode: Mode {
                    contact,
                    sat: Saturation::Free,
                    iq: 0.0,
                },
                drive: LoopState::settled(
                    dynamics::psi(&y) * TICKS_PER_RAD,
                    dynamics::psi_dot(&y) * TICKS_PER_RAD,
                ),
                periods: 0,
                counters: Counters::default(),
                h: 0.0,
                n_events: 0,
                ended: false,
                risen: init.y > 0.0,
                max_penetration: 0.0,
                just: None,
            },
            last: None,
            events: Vec::with_capacity(64),
            reported: 0,
            new_events: (0, 0),
            stats: Stats::default(),
            memo: AtMemo::default(),
        };
        s.settle_mode()
            .map_err(|e| bad("initial state", e.to_string()))?;
        let (seg, t_bp) = s.segment(0.0);
        let sys = |t: f64, y: &State| s.rhs(s.cur.mode, seg, t, y);
        s.cur.h = dopri5::initial_step(
            &sys,
            0.0,
            &s.cur.y,
            &s.cur.f,
            s.cfg.rtol,
            s.cfg.rtol,
            t_bp.min(s.cfg.h_max),
            s.n_err(),
        );
        s.commit_events();
        Ok(s)
    }

    pub fn config(&self) -> &Config {
        &self.cfg
    }

    pub fn params(&self) -> &Params {
        &self.cfg.params
    }

    /// Current communication time.
    pub fn time(&self) -> f64 {
        self.t_comm
    }

    pub fn inputs(&self) -> Inputs {
        self.inputs
    }

    /// Sets the inputs for the next interval. Non-finite values are refused.
    pub fn set_inputs(&mut self, inputs: Inputs) -> Result<(), StepError> {
        if !inputs.psi_dot_ref.is_finite() {
            return Err(StepError::BadInput("psi_dot_ref", inputs.psi_dot_ref));
        }
        if !inputs.tau_cmd.is_finite() {
            return Err(StepError::BadInput("tau_cmd", inputs.tau_cmd));
        }
        if !inputs.psi_ddot.is_finite() {
            return Err(StepError::BadInput("psi_ddot", inputs.psi_ddot));
        }
        self.inputs = inputs;
        Ok(())
    }

    /// True once the run has ended (the paper's model: at the first
    /// landing) at the current time.
    pub fn terminated(&self) -> bool {
        self.cur.ended && self.cur.t <= self.t_comm
    }

    /// Deepest the hoop centre went below the ground in flight (m).
    pub fn max_penetration(&self) -> f64 {
        self.cur.max_penetration
    }

    pub fn stats(&self) -> Stats {
        self.stats
    }

    /// Events located by the latest `advance` (in time order). Events are
    /// kept only until the next `advance`, so that a run of any length
    /// holds a bounded amount of memory (the full model never ends).
    pub fn new_events(&self) -> &[Event] {
        &self.events[self.new_events.0..self.new_events.1]
    }

    /// Advances in steps of `h` until `t_end` (the last step is shortened
    /// to end there) or the end of the run, and returns every event located
    /// on the way.
    pub fn run_until(&mut self, t_end: f64, h: f64) -> Result<Vec<Event>, StepError> {
        let mut events = Vec::new();
        let t0 = self.t_comm;
        let mut i = 0u64;
        while !self.terminated() && self.t_comm < t_end {
            i += 1;
            // Time as t0 + i h, not a running sum, so that the grid has no
            // drift; the last step lands on t_end exactly.
            let next = (t0 + i as f64 * h).min(t_end);
            if next <= self.t_comm {
                continue;
            }
            let a = self.advance(next - self.t_comm)?;
            events.extend_from_slice(self.new_events());
            if !a.complete {
                return Err(StepError::Budget {
                    t: self.t_comm,
                    max_steps: self.cfg.max_steps,
                });
            }
        }
        Ok(events)
    }

    /// Outputs at the current communication time.
    pub fn outputs(&self) -> Outputs {
        if self.cur.t <= self.t_comm || self.comm_at_period_start() {
            // (At the caller's time: within rounding of the point's.)
            let mut o = self.outputs_at_point(&self.cur);
            o.time = self.t_comm;
            return o;
        }
        let last = self
            .last
            .as_ref()
            .expect("a step covers the communication point");
        let y = last.dense.eval(&self.cfg.params, self.t_comm);
        let b = &last.before;
        self.outputs_at(self.t_comm, &y, b.mode, b.counters)
    }

    /// Advances the communication time by `h`, holding the inputs. Events
    /// inside are located and applied; in the paper's model the run ends at
    /// the first landing and the returned time is the landing time. At most
    /// `Config::max_steps` step attempts are made; if they run out first,
    /// the communication time stops where the integrator got to
    /// (`Advance::complete` false).
    pub fn advance(&mut self, h: f64) -> Result<Advance, StepError> {
        let target = self.t_comm + h;
        // A step so small that it does not move the clock is refused too:
        // it could never be completed.
        if !(h.is_finite() && h > 0.0) {
            return Err(StepError::BadStepSize(h));
        }
        if !(target.is_finite() && target > self.t_comm) {
            return Err(StepError::StepTooSmall { h, t: self.t_comm });
        }
        self.advance_checked(target)
    }

    /// [`Self::advance`] to the communication time `t` itself, given
    /// rather than as `time() + h` (which need not round back to `t` when
    /// `h` is large against `time()`): a run that leaves out communication
    /// points ([`Self::integrated_time`]) still lands on its grid exactly.
    pub fn advance_to(&mut self, t: f64) -> Result<Advance, StepError> {
        if !(t.is_finite() && t > self.t_comm) {
            return Err(StepError::BadStepSize(t - self.t_comm));
        }
        self.advance_checked(t)
    }

    /// How far the integrator has run ahead: it steps past the
    /// communication time and serves points inside its last step from the
    /// dense output, so an `advance` to any time up to this one takes no
    /// step (and, with the inputs unchanged, only moves the clock and
    /// reports the events up to it).
    pub fn integrated_time(&self) -> f64 {
        self.cur.t
    }

    fn advance_checked(&mut self, target: f64) -> Result<Advance, StepError> {
        if self.terminated() {
            return Err(StepError::Terminated(self.t_comm));
        }
        self.forget_reported_events();
        if (self.cur.ended || self.cur.t >= target) && !self.relevant_inputs_changed() {
            // Nothing to integrate (the common case on a fine grid): no
            // step, so nothing to save for a rollback.
            return Ok(self.finish_advance(target, true));
        }
        let saved = (
            self.cur,
            self.last,
            self.events.len(),
            self.stats,
            self.held,
        );
        let restore = |s: &mut Self| {
            // Leave everything as it was: the caller may retry or stop.
            (s.cur, s.last, _, s.stats, s.held) = saved;
            s.events.truncate(saved.2);
        };
        if self.relevant_inputs_changed() {
            if let Err(e) = self.restart_at_comm() {
                restore(self);
                return Err(e);
            }
        }
        let budget_end = self.attempts().saturating_add(self.cfg.max_steps);
        let mut complete = true;
        while !self.cur.ended && self.cur.t < target {
            // Velocity mode: a target within rounding of the period that
            // starts here is this boundary (a grid `i h` just past it):
            // the period begins with the next advance, with the inputs
            // set then, so the outputs at the target are those of the
            // period that ends here, as on any other grid.
            if self.period_due() && self.at_next_period(target) {
                break;
            }
            match self.take_step(budget_end) {
                Ok(true) => {}
                Ok(false) => {
                    complete = false;
                    break;
                }
                Err(e) => {
                    restore(self);
                    return Err(e);
                }
            }
        }
        Ok(self.finish_advance(target, complete))
    }

    /// Moves the communication time to `target` (or to where the run
    /// ended, or where the budget ran out) and reports the events up to it.
    fn finish_advance(&mut self, target: f64, complete: bool) -> Advance {
        let terminated = self.cur.ended && self.cur.t <= target;
        self.t_comm = if terminated || !complete {
            self.cur.t
        } else {
            target
        };
        self.commit_events();
        Advance {
            time: self.t_comm,
            terminated,
            complete: complete || terminated,
        }
    }

    /// Velocity mode: the integrator stands at the start of a period not
    /// yet begun, and the communication time is that boundary within
    /// rounding (a grid `i h` just short of it), with no event between:
    /// the outputs are the point's, those of the period that ends there.
    fn comm_at_period_start(&self) -> bool {
        self.period_due() && self.at_next_period(self.t_comm) && self.reported == self.events.len()
    }

    /// Step attempts so far (the budget of `advance` counts these).
    fn attempts(&self) -> u64 {
        self.stats.accepted + self.stats.rejected
    }

    /// The error norm runs over the components the model uses (the
    /// paper's model does not have the friction loss).
    #[inline]
    pub(super) fn n_err(&self) -> usize {
        match self.cfg.contact {
            ContactModel::Paper => N_PAPER,
            ContactModel::Full => N,
        }
    }

    /// Drops the events earlier `advance` calls reported; only those
    /// located ahead of the communication time stay (a step may overshoot
    /// it), with the indices that point into the list moved with them.
    fn forget_reported_events(&mut self) {
        let n = self.reported;
        if n == 0 {
            return;
        }
        self.events.drain(..n);
        self.cur.n_events -= n.min(self.cur.n_events);
        if let Some(l) = self.last.as_mut() {
            l.before.n_events -= n.min(l.before.n_events);
        }
        self.reported = 0;
        self.new_events = (0, 0);
    }

    fn commit_events(&mut self) {
        let start = self.reported;
        while self.reported < self.events.len()
            && self.events[self.reported].outputs.time <= self.t_comm
        {
            self.reported += 1;
        }
        self.new_events = (start, self.reported);
    }

    fn relevant_inputs_changed(&self) -> bool {
        match (self.cfg.control, &self.cfg.reference) {
            (ControlMode::Torque, _) => self.inputs.tau_cmd != self.held.tau_cmd,
            (ControlMode::Proportional | ControlMode::Velocity, Reference::Input) => {
                self.inputs.psi_dot_ref != self.held.psi_dot_ref
            }
            (ControlMode::Proportional | ControlMode::Velocity, _) => false,
            (ControlMode::Relative, _) => self.inputs.psi_ddot != self.held.psi_ddot,
        }
    }

    /// New inputs take effect at `t_comm`: bring the integrator back to
    /// exactly that point, then settle the mode with the new torque.
    fn restart_at_comm(&mut self) -> Result<(), StepError> {
        if self.cur.t > self.t_comm {
            let last = self.last.expect("a step covers the communication point");
            self.cur = last.before;
            self.events.truncate(self.cur.n_events);
            let h = self.t_comm - self.cur.t;
            if h > 0.0 {
                let (seg, _) = self.segment(self.cur.t);
                let mode = self.cur.mode;
                let (y1, dense) = if self.flies_exactly(mode) {
                    let torque = self.arc_torque(mode, seg, self.cur.t, &self.cur.y);
                    let arc = FlightArc::new(self.cur.t, h, self.cur.y, torque);
                    (
                        arc.eval(&self.cfg.params, self.t_comm),
                        Continuation::Flight(arc),
                    )
                } else {
                    let sys = |t: f64, y: &State| self.rhs(mode, seg, t, y);
                    let s = dopri5::step(
                        &sys,
                        self.cur.t,
                        &self.cur.y,
                        &self.cur.f,
                        h,
                        self.cfg.rtol,
                        self.cfg.rtol,
                        self.n_err(),
                    );
                    self.stats.rhs_evals += 6;
                    (s.y1, Continuation::Dopri(s.dense))
                };
                self.last = Some(LastStep {
                    before: self.cur,
                    dense,
                });
                self.cur.t = self.t_comm;
                self.cur.y = y1;
                // The communication point is not where an event ended a
                // step: no switch may be exempt from detection here (an
                // inherited exemption let a slip's end go unseen when a new
                // input turned the contact point back within one step).
                self.cur.just = None;
            }
        }
        self.held = self.inputs;
        self.settle_mode()?;
        self.check_derivative()
    }

    /// The derivative at `cur` must be finite before a step starts from it:
    /// a step from a non-finite slope can only fail.
    fn check_derivative(&self) -> Result<(), StepError> {
        if finite(&self.cur.f) {
            return Ok(());
        }
        Err(StepError::NonFinite {
            quantity: format!(
                "the derivative of `{}`",
                dynamics::STATE_NAMES[first_non_finite(&self.cur.f)]
            ),
            t: self.cur.t,
        })
    }

    pub(super) fn segment(&self, t: f64) -> (Segment, f64) {
        self.cfg.reference.segment(t, self.held.psi_dot_ref)
    }

    /// The unclamped controller torque; `Relative` mode has no limit to
    /// saturate against (its torque is [`Self::torque`]'s), so 0.
    #[inline]
    pub(super) fn demand(&self, seg: Segment, t: f64, y: &State) -> f64 {
        match self.cfg.control {
            ControlMode::Torque => self.held.tau_cmd,
            ControlMode::Proportional => self.cfg.params.k_p * (seg.at(t) - dynamics::psi_dot(y)),
            ControlMode::Relative | ControlMode::Velocity => 0.0,
        }
    }

    #[inline]
    pub(super) fn torque(&self, mode: Mode, seg: Segment, t: f64, y: &State) -> f64 {
        self.torque_of(mode, self.demand(seg, t, y), y)
    }

    /// The torque in `mode` given the controller's demand at the point
    /// ([`Self::demand`], which the other control modes ignore).
    #[inline(always)]
    fn torque_of(&self, mode: Mode, demand: f64, y: &State) -> f64 {
        if self.cfg.control == ControlMode::Relative {
            let p = &self.cfg.params;
            return dynamics::accel_for_relative(p, mode.contact, y, self.held.psi_ddot).1;
        }
        if self.cfg.control == ControlMode::Velocity {
            // The driver's current over the period; the torque limit holds
            // in every mode (with the default iq_limit = tau_max / K_t it
            // is the same limit).
            let p = &self.cfg.params;
            return (p.k_t * mode.iq).clamp(-p.tau_max, p.tau_max);
        }
        mode.sat.apply(demand, self.cfg.params.tau_max)
    }

    /// The demand, the torque and the accelerations at one point: what the
    /// right-hand side and the switching functions on the ground read,
    /// with `sin θ, cos θ` computed once for all of them.
    #[inline(always)]
    pub(super) fn at(&self, mode: Mode, seg: Segment, t: f64, y: &State) -> At {
        let (sin, cos) = y[ix::THETA].sin_cos();
        let demand = self.demand(seg, t, y);
        let tau = self.torque_of(mode, demand, y);
        let accel = dynamics::accel_sc(&self.cfg.params, mode.contact, y, sin, cos, tau);
        At {
            sin,
            cos,
            demand,
            tau,
            accel,
        }
    }

    #[inline]
    pub(super) fn rhs(&self, mode: Mode, seg: Segment, t: f64, y: &State) -> State {
        let a = self.at(mode, seg, t, y);
        dynamics::derivative(y, &a.accel, a.tau)
    }

    /// The full model's flight is solved in closed form
    /// ([`crate::physics::flight_arc`]); the paper's model keeps the
    /// integrator (its results are the reference ones, bit for bit).
    #[inline]
    fn flies_exactly(&self, mode: Mode) -> bool {
        mode.contact == Contact::Flight && self.cfg.contact == ContactModel::Full
    }

    /// The torque over a flight step from `(t0, y0)`: the proportional law
    /// while it is not saturated, otherwise the torque held (torque mode,
    /// the driver's current over a period, a saturated law, a prescribed
    /// `psi''`: none of these depends on the state in flight).
    fn arc_torque(&self, mode: Mode, seg: Segment, t0: f64, y0: &State) -> ArcTorque {
        let tau0 = self.torque(mode, seg, t0, y0);
        if self.cfg.control == ControlMode::Proportional && mode.sat == Saturation::Free {
            ArcTorque::proportional(&self.cfg.params, tau0, seg.b)
        } else {
            ArcTorque::held(tau0)
        }
    }

    fn psi_dot_target(&self, seg: Segment, t: f64) -> f64 {
        match self.cfg.control {
            ControlMode::Torque | ControlMode::Relative => 0.0,
            ControlMode::Proportional | ControlMode::Velocity => seg.at(t),
        }
    }

    fn outputs_at(&self, t: f64, y: &State, mode: Mode, counters: Counters) -> Outputs {
        let (seg, _) = self.segment(t);
        let tau = self.torque(mode, seg, t, y);
        Outputs::compute(
            &self.cfg.params,
            t,
            y,
            mode.contact,
            counters,
            tau,
            self.psi_dot_target(seg, t),
        )
    }

    pub(super) fn outputs_at_point(&self, p: &Point) -> Outputs {
        self.outputs_at(p.t, &p.y, p.mode, p.counters)
    }

    pub(super) fn record(&mut self, kind: EventKind) {
        let o = self.outputs_at_point(&self.cur);
        self.events.push(Event { kind, outputs: o });
        self.cur.n_events = self.events.len();
        self.stats.events += 1;
    }

    /// Takes one accepted step from `cur`, ending at the next breakpoint or
    /// event if either comes first, and applies what happens there. Every
    /// attempt counts against the budget: with it spent (false), `cur` is
    /// left where it was.
    fn take_step(&mut self, budget_end: u64) -> Result<bool, StepError> {
        if self.cfg.control == ControlMode::Velocity && self.period_due() {
            self.start_period()?;
            if self.cur.ended {
                return Ok(true);
            }
        }
        self.check_derivative()?;
        let (seg, t_bp) = self.segment(self.cur.t);
        // Velocity mode: a step never crosses the start of a period (the
        // torque steps there).
        let t_bp = if self.cfg.control == ControlMode::Velocity {
            t_bp.min(self.next_period_time())
        } else {
            t_bp
        };
        let rtol = self.cfg.rtol;
        let n_err = self.n_err();
        let mode = self.cur.mode;
        let t0 = self.cur.t;
        let to_bp = t_bp - t0;
        let hmax = to_bp.min(self.cfg.h_max);
        let hmin = 1e-14 * t0.abs().max(1.0);
        let p = &self.cfg.params;
        let exact = self.flies_exactly(mode);
        // The last stage of a Dormand–Prince step is f(t0 + h, y1): the
        // end sample's evaluation on the ground.
        let last_stage: Cell<Option<At>> = Cell::new(None);
        // Written in place: a tuple of the results cost copies of the dense
        // output.
        let (h, y1, f1, cont, n_samples, prepared);
        if exact {
            if self.attempts() >= budget_end {
                return Ok(false);
            }
            // The arc is exact: the step is limited only by the breakpoint,
            // h_max and the event sampling (MAX_ARC_SAMPLES samples of at
            // most ARC_SAMPLE_TURN of the pendulum's turn each).
            let torque = self.arc_torque(mode, seg, t0, &self.cur.y);
            let probe = FlightArc::new(t0, hmax, self.cur.y, torque);
            let turn = probe.theta_rate_bound(p, hmax);
            let longest = MAX_ARC_SAMPLES as f64 * ARC_SAMPLE_TURN;
            let h_arc = if turn * hmax > longest {
                longest / turn
            } else {
                hmax
            };
            let t1 = if h_arc == to_bp { t_bp } else { t0 + h_arc };
            let arc = FlightArc::new(t0, h_arc, self.cur.y, torque);
            // Its constants, once for the end, the samples, the roots.
            let arc_eval = arc.prepare(p);
            let y1_arc = arc_eval.eval(t1);
            if !finite(&y1_arc) {
                return Err(StepError::NonFinite {
                    quantity: format!("`{}`", dynamics::STATE_NAMES[first_non_finite(&y1_arc)]),
                    t: t0,
                });
            }
            let f1_arc = self.rhs(mode, seg, t1, &y1_arc);
            self.stats.accepted += 1;
            self.stats.rhs_evals += 1;
            let n = ((turn * h_arc / ARC_SAMPLE_TURN).ceil() as usize).clamp(1, MAX_ARC_SAMPLES);
            (h, y1, f1, n_samples) = (h_arc, y1_arc, f1_arc, n);
            cont = Continuation::Flight(arc);
            prepared = Some(arc_eval);
        } else {
            loop {
                if self.attempts() >= budget_end {
                    return Ok(false);
                }
                let mut h_try = self.cur.h.min(hmax);
                // Reach a breakpoint instead of leaving a sliver before it.
                if h_try < hmax && h_try > 0.9 * hmax {
                    h_try = hmax;
                }
                let t_h = t0 + h_try;
                let sys = |t: f64, y: &State| {
                    let a = self.at(mode, seg, t, y);
                    if t == t_h {
                        last_stage.set(Some(a));
                    }
                    dynamics::derivative(y, &a.accel, a.tau)
                };
                let s = dopri5::step(&sys, t0, &self.cur.y, &self.cur.f, h_try, rtol, rtol, n_err);
                self.stats.rhs_evals += 6;
                // `err <= 1` is false for NaN; an accepted state must be finite.
                if s.err <= 1.0 && finite(&s.y1) {
                    self.stats.accepted += 1;
                    self.cur.h = h_try * dopri5::next_factor(s.err, false);
                    (h, y1, f1) = (h_try, s.y1, s.f1);
                    cont = Continuation::Dopri(s.dense);
                    break;
                }
                self.stats.rejected += 1;
                // A non-finite state or error estimate says nothing about the
                // right step size (the estimate may even look fine while a
                // stage overflowed): shrink as hard as the controller ever does.
                let fac = if s.err.is_finite() && finite(&s.y1) {
                    dopri5::next_factor(s.err, true)
                } else {
                    0.2
                };
                self.cur.h = h_try * fac;
                // A NaN step size also stops here.
                if self.cur.h.is_nan() || self.cur.h < hmin {
                    if s.err.is_finite() && finite(&s.y1) {
                        return Err(StepError::StepSizeUnderflow(t0));
                    }
                    let (what, v) = if finite(&s.y1) {
                        ("the derivative of", &s.f1)
                    } else {
                        ("", &s.y1)
                    };
                    let name = dynamics::STATE_NAMES[first_non_finite(v)];
                    return Err(StepError::NonFinite {
                        quantity: format!("{what} `{name}`").trim_start().to_string(),
                        t: t0,
                    });
                }
            }
            n_samples = SAMPLES;
            prepared = None;
        }
        let at_bp = h == to_bp;
        let t1 = if at_bp { t_bp } else { t0 + h };
        let before = self.cur;
        self.cur.just = None;

        // Event search: sign changes of each switching function between
        // samples of the step's continuation; the earliest located root wins.
        let (sws, nsw) = self.switches(mode);
        let sws = &sws[..nsw];
        let sample_t = |k: usize| {
            if k == n_samples {
                t1
            } else {
                t0 + h * k as f64 / n_samples as f64
            }
        };
        let arc = prepared;
        let state_at = |t: f64| match (&arc, &cont) {
            _ if t >= t1 => y1,
            (Some(arc), _) => arc.eval(t),
            (None, c) => c.eval(p, t),
        };
        // Every function at the same samples, in time order, the contact
        // forces solved once per sample for all of them (the search's main
        // cost); on an exact arc a sample computes only what the flight's
        // functions read, and an interval is sampled finely only where a
        // crossing could hide. Past the earliest root found so far no
        // later crossing can win, so the samples stop there.
        let sample = |t: f64, last: bool| match &arc {
            Some(arc) if !last => arc.sample(t).into_state(&before.y),
            _ => state_at(t),
        };
        // Per function, a bound of its second derivative over the arc, and
        // the fine sample spacing.
        let (curvature, fine) = match &arc {
            Some(a) => {
                let mut c = [0.0; MAX_SWITCHES];
                for (c, &sw) in c.iter_mut().zip(sws) {
                    *c = match sw {
                        Switch::Landing => a.height_curvature(h),
                        Switch::Apex => a.rise_curvature(h),
                        // The torque, or the demand, along an arc is
                        // monotone: a + b e^{−λτ}, or linear when saturated.
                        _ => 0.0,
                    };
                }
                (c, ARC_FINE_TURN / a.theta_rate_bound(h).max(1e-300))
            }
            None => ([0.0; MAX_SWITCHES], f64::INFINITY),
        };
        // On the ground, the evaluations at the step's ends are the ones
        // made already: the previous step's end, and the last stage.
        let on_ground = mode.contact != Contact::Flight;
        let y_start = sample(t0, false);
        let start_at = if on_ground {
            self.kept_at(mode, seg, t0, &y_start)
        } else {
            None
        };
        let end_at = match last_stage.get() {
            Some(a) if on_ground && t1 == t0 + h => a,
            _ if on_ground => self.at(mode, seg, t1, &y1),
            // Unused in flight.
            _ => At::default(),
        };
        let mut ga = self.switch_values(sws, mode, seg, t0, &y_start, start_at);
        for (i, &sw) in sws.iter().enumerate() {
            // The event located at the end of the previous step must not be
            // found again at the start of this one.
            if before.just == Some(sw) {
                ga[i] = ga[i].min(0.0);
            }
        }
        let mut done = [false; MAX_SWITCHES];
        let mut first: Option<(f64, Switch)> = None;
        let mut ta = t0;
        let mut deepest = self.cur.max_penetration;
        let mut risen = self.cur.risen;
        'coarse: for k in 1..=n_samples {
            if first.is_some_and(|(te, _)| ta >= te) {
                break;
            }
            let tk = sample_t(k);
            let yk = sample(tk, k == n_samples);
            let known = (on_ground && k == n_samples).then_some(end_at);
            let gk = self.switch_values(sws, mode, seg, tk, &yk, known);
            // How finely the interval must be sampled (1: its ends suffice).
            // With |g''| <= M on an interval of length d and chord slope s,
            // |g' − s| <= M d: if |s| > M d the function is monotone there
            // (one crossing at most, seen at the ends); otherwise, if both
            // ends have one sign and the chord's smaller end exceeds
            // M d² / 8, it cannot reach zero. Anything else is sampled finely.
            let mut m = 1usize;
            if arc.is_some() {
                let d = tk - ta;
                for i in 0..nsw {
                    let (a, b, bend) = (ga[i], gk[i], curvature[i] * d * d);
                    let monotone = (a - b).abs() > bend;
                    let one_sign = (a > 0.0) == (b > 0.0);
                    let clear = one_sign && a.abs().min(b.abs()) > bend / 8.0;
                    if !done[i] && !monotone && !clear {
                        m = m.max(((d / fine).ceil() as usize).clamp(1, 16));
                    }
                }
            }
            let t_start = ta;
            for j in 1..=m {
                let between;
                let (tj, yj, gj) = if j == m {
                    (tk, &yk, &gk)
                } else {
                    let tj = t_start + (tk - t_start) * j as f64 / m as f64;
                    let yj = sample(tj, false);
                    between = (yj, self.switch_values(sws, mode, seg, tj, &yj, None));
                    (tj, &between.0, &between.1)
                };
                // Most samples see no crossing: the values move on at once
                // (those of switches done are read no more).
                let crossed = (0..nsw).any(|i| !done[i] && ga[i] > 0.0 && gj[i] <= 0.0);
                for (i, &sw) in sws.iter().enumerate().filter(|_| crossed) {
                    if done[i] {
                        continue;
                    }
                    if ga[i] > 0.0 && gj[i] <= 0.0 {
                        // On an arc the flight's functions read only what
                        // a sample computes.
                        let g = |t: f64| self.switch_value(sw, mode, seg, t, &sample(t, t >= t1));
                        let te = roots::find_crossing(g, ta, tj, EVENT_TOL);
                        if first.is_none_or(|(t, _)| te < t) {
                            first = Some((te, sw));
                        }
                        done[i] = true;
                    } else {
                        ga[i] = gj[i];
                    }
                }
                if !crossed {
                    ga = *gj;
                }
                if mode.contact == Contact::Flight && first.is_none_or(|(te, _)| tj <= te) {
                    // Deepest point in this step, from the same samples (the
                    // no-slip model's flight can start with the hoop centre
                    // accelerating down).
                    deepest = deepest.max(-yj[ix::Y]);
                    risen |= yj[ix::Y] > 0.0;
                }
                ta = tj;
                if first.is_some_and(|(te, _)| ta >= te) {
                    break 'coarse;
                }
            }
        }
        self.cur.max_penetration = deepest;
        self.cur.risen = risen;
        match first {
            Some((te, sw)) if te < t1 => {
                // Redo the step to the event so the state there is of full
                // order (an arc is exact: it is evaluated there).
                let (y_e, cont_e) = match cont {
                    Continuation::Flight(arc) => {
                        let arc = FlightArc::new(t0, te - t0, before.y, arc.torque);
                        // The same arc to te: the same constants.
                        let y_e = match &prepared {
                            Some(a) => a.eval(te),
                            None => arc.eval(p, te),
                        };
                        (y_e, Continuation::Flight(arc))
                    }
                    Continuation::Dopri(_) => {
                        let sys = |t: f64, y: &State| self.rhs(mode, seg, t, y);
                        let s = dopri5::step(
                            &sys,
                            t0,
                            &before.y,
                            &before.f,
                            te - t0,
                            rtol,
                            rtol,
                            n_err,
                        );
                        self.stats.rhs_evals += 6;
                        (s.y1, Continuation::Dopri(s.dense))
                    }
                };
                self.last = Some(LastStep {
                    before,
                    dense: cont_e,
                });
                self.cur.t = te;
                self.cur.y = y_e;
                self.apply_switch(sw)?;
            }
            Some((_, sw)) => {
                self.last = Some(LastStep {
                    before,
                    dense: cont,
                });
                self.cur.t = t1;
                self.cur.y = y1;
                self.apply_switch(sw)?;
                if at_bp && !self.cur.ended {
                    self.settle_mode()?;
                }
            }
            None => {
                self.last = Some(LastStep {
                    before,
                    dense: cont,
                });
                self.cur.t = t1;
                self.cur.y = y1;
                self.cur.f = f1;
                if at_bp {
                    self.settle_mode()?;
                }
            }
        }
        if on_ground {
            self.keep_at(mode, seg, t1, &y1, end_at);
        }
        Ok(true)
    }

    /// Checks a state that did not come from this code (a deserialized
    /// FMU state): every number finite, every index in range, the clocks in
    /// order. A state that passes is one `advance` can step from without
    /// looping (it may still fail with an error).
    pub fn check_invariants(&self) -> Result<(), String> {
        self.cfg.validate().map_err(|e| e.to_string())?;
        let bad = |what: &str| Err(format!("inconsistent stepper state: {what}"));
        let point_ok = |p: &Point| {
            p.t.is_finite()
                && p.t >= 0.0
                && finite(&p.y)
                && finite(&p.f)
                && p.h.is_finite()
                && p.h > 0.0
                && p.max_penetration.is_finite()
                && p.max_penetration >= 0.0
                && p.n_events <= self.events.len()
                && p.counters.impact_loss.is_finite()
                && p.counters.impact_loss >= 0.0
                && p.y[ix::FRICTION] >= 0.0
                && p.mode.iq.is_finite()
                && [
                    p.drive.ramp,
                    p.drive.integrator,
                    p.drive.pos_est,
                    p.drive.vel_est,
                ]
                .iter()
                .all(|x| x.is_finite())
                && (self.cfg.contact == ContactModel::Full
                    || matches!(p.mode.contact, Contact::Rolling | Contact::Flight))
        };
        if !point_ok(&self.cur) {
            return bad("the integrator's point");
        }
        for i in [&self.inputs, &self.held] {
            if !(i.psi_dot_ref.is_finite() && i.tau_cmd.is_finite() && i.psi_ddot.is_finite()) {
                return bad("inputs");
            }
        }
        if !(self.t_comm.is_finite() && self.t_comm >= 0.0) {
            return bad("the communication time");
        }
        if self.cur.t > self.t_comm {
            // The integrator ran ahead: its last step must cover t_comm.
            match &self.last {
                Some(l)
                    if point_ok(&l.before)
                        && l.dense.is_finite()
                        && l.before.t <= self.t_comm
                        && l.dense.t0() == l.before.t
                        && l.dense.t1() >= self.t_comm => {}
                _ => return bad("no step covers the communication time"),
            }
        } else if self.cur.t < self.t_comm
            && !self.cur.ended
            && !(self.period_due() && self.at_next_period(self.t_comm))
        {
            return bad("the integrator is behind the communication time");
        }
        let (a, b) = self.new_events;
        if !(a <= b && b <= self.reported && self.reported <= self.events.len()) {
            return bad("event indices");
        }
        if self.events.iter().any(|e| {
            !(e.outputs.time.is_finite()
                && e.outputs.time <= self.cur.t
                && e.outputs.reals().iter().all(|x| x.is_finite()))
        }) {
            return bad("events");
        }
        if self.cur.mode.contact != Contact::Flight
            && (self.cur.y[ix::Y] != 0.0 || self.cur.y[ix::Y_D] != 0.0)
        {
            return bad("on the ground but off it");
        }
        // Finite numbers can still be absurd: speeds whose energy overflows,
        // at the communication point or where the integrator stands.
        let sane = |o: Outputs| o.reals().iter().all(|x| x.is_finite());
        if !sane(self.outputs()) || !sane(self.outputs_at_point(&self.cur)) {
            return bad("outputs that are not finite");
        }
        Ok(())
    }
}

/// Every component finite (one pass; NaN and infinities both fail).
#[inline]
pub(super) fn finite(v: &State) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn first_non_finite(v: &State) -> usize {
    v.iter().position(|x| !x.is_finite()).unwrap_or(0)
}
