//! The hybrid stepper: rolling and flight, the controller's saturation modes,
//! the reference's breakpoints and the contact events, advanced one
//! communication interval at a time.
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

use super::outputs::Outputs;
use crate::control::{ControlMode, Reference, Saturation, Segment};
use crate::integrator::{dopri5, roots};
use crate::physics::dynamics::{self, ix, N};
use crate::physics::{Contact, ParamError, Params, State};
use serde::{Deserialize, Serialize};
use std::fmt;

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

/// Everything that defines a run; fixed once the stepper is built.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Config {
    pub params: Params,
    pub reference: Reference,
    pub control: ControlMode,
    /// Relative tolerance of the integrator; the absolute tolerance is
    /// `rtol` in SI units of each state component.
    pub rtol: f64,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            params: Params::default(),
            reference: Reference::Input,
            control: ControlMode::Proportional,
            rtol: 1e-9,
        }
    }
}

impl Config {
    pub fn validate(&self) -> Result<(), ParamError> {
        self.params.validate()?;
        if !(self.rtol.is_finite() && self.rtol >= 1e-14 && self.rtol <= 1e-2) {
            return Err(ParamError {
                field: "rtol".into(),
                reason: format!("must be within [1e-14, 1e-2], got {}", self.rtol),
            });
        }
        Ok(())
    }
}

/// Inputs, held constant over a communication interval.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Inputs {
    /// Reference for `psi_dot` (rad/s), used when the reference is `Input`.
    pub psi_dot_ref: f64,
    /// Torque set-point (N m), used in torque mode.
    pub tau_cmd: f64,
}

/// A discrete event of the hybrid system.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum EventKind {
    Liftoff,
    Apex,
    Landing,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Event {
    pub kind: EventKind,
    pub outputs: Outputs,
}

/// Why `advance` refused to run. Nothing was changed.
#[derive(Debug, Clone, PartialEq)]
pub enum StepError {
    BadStepSize(f64),
    BadInput(&'static str, f64),
    Terminated(f64),
    /// The integrator could not meet the tolerance (step size underflow).
    StepSizeUnderflow(f64),
}

impl fmt::Display for StepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StepError::BadStepSize(h) => {
                write!(f, "communication step must be positive and finite, got {h}")
            }
            StepError::BadInput(n, v) => write!(f, "input `{n}` must be finite, got {v}"),
            StepError::Terminated(t) => write!(f, "the run ended at the landing at t = {t} s"),
            StepError::StepSizeUnderflow(t) => write!(f, "step size underflow at t = {t} s"),
        }
    }
}

impl std::error::Error for StepError {}

/// What one `advance` did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Advance {
    /// The new communication time (the landing time if the run ended inside).
    pub time: f64,
    /// The run ended (first landing) at `time`.
    pub terminated: bool,
}

/// Work counters, for benchmarks and logs.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Stats {
    pub accepted: u64,
    pub rejected: u64,
    pub rhs_evals: u64,
    pub events: u64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct Mode {
    contact: Contact,
    sat: Saturation,
}

/// The integrator's point: time, state, mode and everything else that a
/// rollback must restore.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct Point {
    t: f64,
    y: State,
    /// `f(t, y)` in the current mode (first stage of the next step).
    f: State,
    mode: Mode,
    jumps: u32,
    /// Proposed size of the next step.
    h: f64,
    /// Events recorded up to this point (length of `Stepper::events`).
    n_events: usize,
    ended: bool,
    /// In flight: the hoop centre has been above the ground since lift-off.
    risen: bool,
    /// Deepest the hoop centre has been below the ground (m, >= 0).
    max_penetration: f64,
    /// The switch whose event ended the previous step.
    just: Option<Switch>,
}

/// The last accepted step: the point it started from and its dense output.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct LastStep {
    before: Point,
    dense: dopri5::Dense<N>,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
enum Switch {
    Liftoff,
    Landing,
    Apex,
    SatUp,
    SatLo,
    SatExit,
}

/// The hybrid simulation of one robot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Stepper {
    cfg: Config,
    inputs: Inputs,
    /// Inputs the integration ahead of `t_comm` was computed with.
    held: Inputs,
    t_comm: f64,
    cur: Point,
    last: Option<LastStep>,
    events: Vec<Event>,
    /// Events before this index were reported by an earlier `advance`.
    reported: usize,
    /// Range of `events` reported by the latest `advance`.
    new_events: (usize, usize),
    stats: Stats,
}

impl Stepper {
    /// A robot at rest on the ground, pendulum hanging down, at `t = 0`.
    pub fn new(cfg: Config) -> Result<Stepper, ParamError> {
        Self::with_inputs(cfg, Inputs::default())
    }

    pub fn with_inputs(cfg: Config, inputs: Inputs) -> Result<Stepper, ParamError> {
        cfg.validate()?;
        for (n, v) in [
            ("psi_dot_ref", inputs.psi_dot_ref),
            ("tau_cmd", inputs.tau_cmd),
        ] {
            if !v.is_finite() {
                return Err(ParamError {
                    field: n.into(),
                    reason: format!("must be finite, got {v}"),
                });
            }
        }
        let mut s = Stepper {
            cfg,
            inputs,
            held: inputs,
            t_comm: 0.0,
            cur: Point {
                t: 0.0,
                y: State::zeros(),
                f: State::zeros(),
                mode: Mode {
                    contact: Contact::Rolling,
                    sat: Saturation::Free,
                },
                jumps: 0,
                h: 0.0,
                n_events: 0,
                ended: false,
                risen: false,
                max_penetration: 0.0,
                just: None,
            },
            last: None,
            events: Vec::with_capacity(64),
            reported: 0,
            new_events: (0, 0),
            stats: Stats::default(),
        };
        s.settle_mode();
        let (seg, t_bp) = s.segment(0.0);
        let sys = |t: f64, y: &State| s.rhs(s.cur.mode, seg, t, y);
        s.cur.h = dopri5::initial_step(
            &sys,
            0.0,
            &s.cur.y,
            &s.cur.f,
            s.cfg.rtol,
            s.cfg.rtol,
            t_bp.min(0.1),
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
        self.inputs = inputs;
        Ok(())
    }

    /// True once the run has ended at the first landing (at the current time).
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

    /// Events located up to the current communication time.
    pub fn events(&self) -> &[Event] {
        &self.events[..self.reported]
    }

    /// Events located by the latest `advance` (in time order).
    pub fn new_events(&self) -> &[Event] {
        &self.events[self.new_events.0..self.new_events.1]
    }

    /// Outputs at the current communication time.
    pub fn outputs(&self) -> Outputs {
        if self.cur.t <= self.t_comm {
            return self.outputs_at_point(&self.cur);
        }
        let last = self
            .last
            .as_ref()
            .expect("a step covers the communication point");
        let y = last.dense.eval(self.t_comm);
        let b = &last.before;
        self.outputs_at(self.t_comm, &y, b.mode, b.jumps)
    }

    /// Advances the communication time by `h`, holding the inputs. Events
    /// inside are located and applied; at the first landing the run ends and
    /// the returned time is the landing time.
    pub fn advance(&mut self, h: f64) -> Result<Advance, StepError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(StepError::BadStepSize(h));
        }
        if self.terminated() {
            return Err(StepError::Terminated(self.t_comm));
        }
        let target = self.t_comm + h;
        if self.relevant_inputs_changed() {
            self.restart_at_comm();
        }
        let saved = (self.cur, self.last, self.events.len(), self.stats);
        while !self.cur.ended && self.cur.t < target {
            if let Err(e) = self.take_step() {
                // Leave everything as it was: the caller may retry or stop.
                (self.cur, self.last, _, self.stats) = saved;
                self.events.truncate(saved.2);
                return Err(e);
            }
        }
        let terminated = self.cur.ended && self.cur.t <= target;
        self.t_comm = if terminated { self.cur.t } else { target };
        self.commit_events();
        Ok(Advance {
            time: self.t_comm,
            terminated,
        })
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
            (ControlMode::Proportional, Reference::Input) => {
                self.inputs.psi_dot_ref != self.held.psi_dot_ref
            }
            (ControlMode::Proportional, _) => false,
        }
    }

    /// New inputs take effect at `t_comm`: bring the integrator back to
    /// exactly that point, then settle the mode with the new torque.
    fn restart_at_comm(&mut self) {
        if self.cur.t > self.t_comm {
            let last = self.last.expect("a step covers the communication point");
            self.cur = last.before;
            self.events.truncate(self.cur.n_events);
            let h = self.t_comm - self.cur.t;
            if h > 0.0 {
                let (seg, _) = self.segment(self.cur.t);
                let mode = self.cur.mode;
                let sys = |t: f64, y: &State| self.rhs(mode, seg, t, y);
                let s = dopri5::step(
                    &sys,
                    self.cur.t,
                    &self.cur.y,
                    &self.cur.f,
                    h,
                    self.cfg.rtol,
                    self.cfg.rtol,
                );
                self.stats.rhs_evals += 6;
                self.last = Some(LastStep {
                    before: self.cur,
                    dense: s.dense,
                });
                self.cur.t = self.t_comm;
                self.cur.y = s.y1;
            }
        }
        self.held = self.inputs;
        self.settle_mode();
    }

    fn segment(&self, t: f64) -> (Segment, f64) {
        self.cfg.reference.segment(t, self.held.psi_dot_ref)
    }

    /// The unclamped controller torque.
    #[inline]
    fn demand(&self, seg: Segment, t: f64, y: &State) -> f64 {
        match self.cfg.control {
            ControlMode::Torque => self.held.tau_cmd,
            ControlMode::Proportional => self.cfg.params.k_p * (seg.at(t) - dynamics::psi_dot(y)),
        }
    }

    #[inline]
    fn torque(&self, mode: Mode, seg: Segment, t: f64, y: &State) -> f64 {
        mode.sat
            .apply(self.demand(seg, t, y), self.cfg.params.tau_max)
    }

    #[inline]
    fn rhs(&self, mode: Mode, seg: Segment, t: f64, y: &State) -> State {
        let tau = self.torque(mode, seg, t, y);
        let a = dynamics::accel(&self.cfg.params, mode.contact, y, tau);
        dynamics::derivative(y, &a, tau)
    }

    fn psi_dot_target(&self, seg: Segment, t: f64) -> f64 {
        match self.cfg.control {
            ControlMode::Torque => 0.0,
            ControlMode::Proportional => seg.at(t),
        }
    }

    fn outputs_at(&self, t: f64, y: &State, mode: Mode, jumps: u32) -> Outputs {
        let (seg, _) = self.segment(t);
        let tau = self.torque(mode, seg, t, y);
        Outputs::compute(
            &self.cfg.params,
            t,
            y,
            mode.contact,
            jumps,
            tau,
            self.psi_dot_target(seg, t),
        )
    }

    fn outputs_at_point(&self, p: &Point) -> Outputs {
        self.outputs_at(p.t, &p.y, p.mode, p.jumps)
    }

    /// Re-derives the discrete mode at `cur` from the state and the current
    /// segment (after a breakpoint, a restart or an event): saturation from
    /// the demanded torque, and lift-off if the normal force is not positive.
    fn settle_mode(&mut self) {
        let (seg, _) = self.segment(self.cur.t);
        let u = self.demand(seg, self.cur.t, &self.cur.y);
        self.cur.mode.sat = Saturation::of(u, self.cfg.params.tau_max);
        self.lift_off_if_due(seg);
        self.cur.f = self.rhs(self.cur.mode, seg, self.cur.t, &self.cur.y);
        self.stats.rhs_evals += 1;
    }

    /// Lifts off now if rolling and the contact can no longer hold (the
    /// switching function is already at or below zero).
    fn lift_off_if_due(&mut self, seg: Segment) {
        if self.cur.mode.contact == Contact::Rolling
            && self.switch_value(Switch::Liftoff, self.cur.mode, seg, self.cur.t, &self.cur.y)
                <= 0.0
        {
            self.lift_off();
        }
    }

    fn record(&mut self, kind: EventKind) {
        let o = self.outputs_at_point(&self.cur);
        self.events.push(Event { kind, outputs: o });
        self.cur.n_events = self.events.len();
        self.stats.events += 1;
    }

    fn lift_off(&mut self) {
        let r = self.cfg.params.r;
        self.cur.mode.contact = Contact::Flight;
        self.cur.risen = false;
        self.cur.jumps += 1;
        // Velocities are continuous at lift-off: the rolling constraint's.
        self.cur.y[ix::X_D] = r * self.cur.y[ix::PHI_D];
        self.cur.y[ix::Y_D] = 0.0;
        self.cur.y[ix::Y] = 0.0;
        self.record(EventKind::Liftoff);
    }

    fn switches(&self, mode: Mode) -> ([Switch; 4], usize) {
        let mut out = [Switch::Liftoff; 4];
        let mut n = 0;
        let mut push = |s| {
            out[n] = s;
            n += 1;
        };
        match mode.contact {
            Contact::Rolling => push(Switch::Liftoff),
            Contact::Flight => {
                push(Switch::Landing);
                push(Switch::Apex);
            }
        }
        if self.cfg.control == ControlMode::Proportional {
            match mode.sat {
                Saturation::Free => {
                    push(Switch::SatUp);
                    push(Switch::SatLo);
                }
                _ => push(Switch::SatExit),
            }
        }
        (out, n)
    }

    /// Switching function: positive while the mode holds.
    #[inline]
    fn switch_value(&self, sw: Switch, mode: Mode, seg: Segment, t: f64, y: &State) -> f64 {
        let tmax = self.cfg.params.tau_max;
        match sw {
            Switch::Liftoff => {
                // Paper: the normal force vanishes *and* the centre of mass
                // moves up. max(.,.) <= 0 exactly when both hold.
                let tau = self.torque(mode, seg, t, y);
                let l2 = dynamics::rolling(&self.cfg.params, y, tau).lambda_2;
                let (_, vyc) = dynamics::com_velocity(&self.cfg.params, y);
                l2.max(-vyc)
            }
            Switch::Landing => {
                if self.cur.risen {
                    y[ix::Y]
                } else {
                    y[ix::Y] + PENETRATION_LIMIT * self.cfg.params.r
                }
            }
            Switch::Apex => y[ix::Y_D],
            Switch::SatUp => tmax - self.demand(seg, t, y),
            Switch::SatLo => tmax + self.demand(seg, t, y),
            Switch::SatExit => mode.sat.margin(self.demand(seg, t, y), tmax),
        }
    }

    /// Takes one accepted step from `cur`, ending at the next breakpoint or
    /// event if either comes first, and applies what happens there.
    fn take_step(&mut self) -> Result<(), StepError> {
        let (seg, t_bp) = self.segment(self.cur.t);
        let rtol = self.cfg.rtol;
        let mode = self.cur.mode;
        let t0 = self.cur.t;
        let hmax = t_bp - t0;
        let hmin = 1e-14 * t0.abs().max(1.0);
        let (step, h) = loop {
            let mut h = self.cur.h.min(hmax);
            // Reach a breakpoint instead of leaving a sliver before it.
            if h < hmax && h > 0.9 * hmax {
                h = hmax;
            }
            let sys = |t: f64, y: &State| self.rhs(mode, seg, t, y);
            let s = dopri5::step(&sys, t0, &self.cur.y, &self.cur.f, h, rtol, rtol);
            self.stats.rhs_evals += 6;
            if s.err <= 1.0 {
                self.stats.accepted += 1;
                self.cur.h = h * dopri5::next_factor(s.err, false);
                break (s, h);
            }
            self.stats.rejected += 1;
            self.cur.h = h * dopri5::next_factor(s.err, true);
            if self.cur.h < hmin {
                return Err(StepError::StepSizeUnderflow(t0));
            }
        };
        let at_bp = h == hmax;
        let t1 = if at_bp { t_bp } else { t0 + h };
        let before = self.cur;
        self.cur.just = None;

        // Event search: sign changes of each switching function between
        // samples of the dense output; the earliest located root wins.
        let (sws, nsw) = self.switches(mode);
        let mut first: Option<(f64, Switch)> = None;
        for &sw in &sws[..nsw] {
            let g = |t: f64| {
                let y = if t >= t1 { step.y1 } else { step.dense.eval(t) };
                self.switch_value(sw, mode, seg, t, &y)
            };
            let mut ta = t0;
            let mut ga = g(t0);
            // The event located at the end of the previous step must not be
            // found again at the start of this one.
            if before.just == Some(sw) {
                ga = ga.min(0.0);
            }
            for k in 1..=SAMPLES {
                let tk = if k == SAMPLES {
                    t1
                } else {
                    t0 + h * k as f64 / SAMPLES as f64
                };
                if let Some((te, _)) = first {
                    if ta >= te {
                        break;
                    }
                }
                let gk = g(tk);
                if ga > 0.0 && gk <= 0.0 {
                    let te = roots::find_crossing(g, ta, tk, EVENT_TOL);
                    if first.is_none_or(|(t, _)| te < t) {
                        first = Some((te, sw));
                    }
                    break;
                }
                ta = tk;
                ga = gk;
            }
        }

        if mode.contact == Contact::Flight {
            // Deepest point in this step, from the same samples (the no-slip
            // model's flight can start with the hoop centre accelerating down).
            let t_cut = first.map_or(t1, |(te, _)| te);
            for k in 1..=SAMPLES {
                let tk = t0 + h * k as f64 / SAMPLES as f64;
                if tk > t_cut {
                    break;
                }
                let yk = if k == SAMPLES {
                    step.y1[ix::Y]
                } else {
                    step.dense.eval(tk)[ix::Y]
                };
                self.cur.max_penetration = self.cur.max_penetration.max(-yk);
                if yk > 0.0 {
                    self.cur.risen = true;
                }
            }
        }
        match first {
            Some((te, sw)) if te < t1 => {
                // Redo the step to the event so the state there is of full order.
                let sys = |t: f64, y: &State| self.rhs(mode, seg, t, y);
                let s = dopri5::step(&sys, t0, &before.y, &before.f, te - t0, rtol, rtol);
                self.stats.rhs_evals += 6;
                self.last = Some(LastStep {
                    before,
                    dense: s.dense,
                });
                self.cur.t = te;
                self.cur.y = s.y1;
                self.apply_switch(sw);
            }
            Some((_, sw)) => {
                self.last = Some(LastStep {
                    before,
                    dense: step.dense,
                });
                self.cur.t = t1;
                self.cur.y = step.y1;
                self.apply_switch(sw);
                if at_bp && !self.cur.ended {
                    self.settle_mode();
                }
            }
            None => {
                self.last = Some(LastStep {
                    before,
                    dense: step.dense,
                });
                self.cur.t = t1;
                self.cur.y = step.y1;
                self.cur.f = step.f1;
                if at_bp {
                    self.settle_mode();
                }
            }
        }
        Ok(())
    }

    fn apply_switch(&mut self, sw: Switch) {
        self.cur.just = Some(sw);
        match sw {
            Switch::Liftoff => self.lift_off(),
            Switch::Landing => {
                self.cur.ended = true;
                self.record(EventKind::Landing);
            }
            Switch::Apex => self.record(EventKind::Apex),
            Switch::SatUp => self.cur.mode.sat = Saturation::Upper,
            Switch::SatLo => self.cur.mode.sat = Saturation::Lower,
            Switch::SatExit => self.cur.mode.sat = Saturation::Free,
        }
        let (seg, _) = self.segment(self.cur.t);
        if matches!(sw, Switch::SatUp | Switch::SatLo | Switch::SatExit) {
            // A torque change (saturation) can itself end the contact.
            self.lift_off_if_due(seg);
        }
        self.cur.f = self.rhs(self.cur.mode, seg, self.cur.t, &self.cur.y);
        self.stats.rhs_evals += 1;
    }
}
