//! One simulator as `Sim` and each of `BatchSim`'s hold it: the library's
//! `Stepper`, advanced as the FMU's fmi2DoStep advances it (the master's
//! clock kept apart from the stepper's, the same step to the same target),
//! so that the same step sizes give the FMU's outputs bit for bit.

use serde::{Deserialize, Serialize};
use wheelbot::control::{ControlMode, Reference};
use wheelbot::sim::{Config, EventKind, Inputs, Outputs, StepError, Stepper};

/// Columns of an observation: `time`, the real outputs, `phase`, `jumps`,
/// `landings` (the CSV's columns but `event`).
pub const N_OUT: usize = 1 + Outputs::REAL_NAMES.len() + 3;

pub fn output_names() -> Vec<&'static str> {
    let mut v = vec!["time"];
    v.extend(Outputs::REAL_NAMES);
    v.extend(["phase", "jumps", "landings"]);
    v
}

/// What a step's action sets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    PsiDotRef,
    TauCmd,
    /// The simulator follows its own reference: no action.
    None,
}

impl Action {
    pub fn of(cfg: &Config) -> Action {
        match (cfg.control, &cfg.reference) {
            (ControlMode::Torque, _) => Action::TauCmd,
            (_, Reference::Input) => Action::PsiDotRef,
            _ => Action::None,
        }
    }

    pub fn name(self) -> Option<&'static str> {
        match self {
            Action::PsiDotRef => Some("psi_dot_ref"),
            Action::TauCmd => Some("tau_cmd"),
            Action::None => None,
        }
    }
}

/// Not yet (the FMU's `liftoff_time` and `landing_time` before the event).
pub const NOT_YET: f64 = -1.0;

/// The flights so far, from the located events and the step ends: what
/// the Gymnasium rewards are increments of (m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Figures {
    /// Highest hoop-centre height in the first flight (NaN before it).
    pub first_apex: f64,
    /// Highest in any flight (NaN before the first).
    pub max_apex: f64,
    /// Sum of the landed flights' distances (hoop-centre x at landing
    /// minus at lift-off).
    pub distance: f64,
    flights: u32,
    in_flight: bool,
    liftoff_x: f64,
    apex: f64,
}

impl Default for Figures {
    fn default() -> Self {
        Figures {
            first_apex: f64::NAN,
            max_apex: f64::NAN,
            distance: 0.0,
            flights: 0,
            in_flight: false,
            liftoff_x: 0.0,
            apex: f64::NAN,
        }
    }
}

impl Figures {
    fn see(&mut self, kind: Option<EventKind>, o: &Outputs) {
        match kind {
            Some(k) if k.begins_flight() => {
                self.flights += 1;
                self.in_flight = true;
                self.liftoff_x = o.x;
                self.apex = o.y;
            }
            Some(EventKind::Landing) if self.in_flight => {
                self.apex = self.apex.max(o.y);
                self.distance += o.x - self.liftoff_x;
                self.in_flight = false;
            }
            _ if self.in_flight => self.apex = self.apex.max(o.y),
            _ => return,
        }
        if self.flights == 1 {
            self.first_apex = self.apex;
        }
        self.max_apex = if self.max_apex.is_nan() {
            self.apex
        } else {
            self.max_apex.max(self.apex)
        };
    }
}

/// Why a step failed.
#[derive(Debug)]
pub enum StepFailure {
    /// The run ended before (the paper's model at its first landing).
    Ended(f64),
    /// `max_steps` ran out: the simulator stands where it got to.
    Budget(StepError),
    /// The model could not go on; nothing changed.
    Model(StepError),
    /// A panic in the model, caught; nothing is known of the state.
    Panic(String),
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Core {
    pub stepper: Stepper,
    /// The master's clock, as the FMU keeps it.
    pub time: f64,
    pub liftoff_time: f64,
    pub landing_time: f64,
    pub ended: bool,
    pub figures: Figures,
    /// Events located by the latest step (kind, time); not saved.
    #[serde(skip)]
    pub events: Vec<(EventKind, f64)>,
    /// A panic inside the model left the state unknown: every step is
    /// refused until a reset or a set_state.
    #[serde(skip)]
    pub broken: Option<String>,
    /// The outputs after the latest step (each step computes them once:
    /// they cost a solve of the contact forces).
    #[serde(skip)]
    out: Option<Outputs>,
}

impl Core {
    pub fn new(cfg: Config) -> Result<Core, String> {
        let stepper = Stepper::new(cfg).map_err(|e| e.to_string())?;
        Ok(Core {
            time: stepper.time(),
            stepper,
            liftoff_time: NOT_YET,
            landing_time: NOT_YET,
            ended: false,
            figures: Figures::default(),
            events: Vec::new(),
            broken: None,
            out: None,
        })
    }

    pub fn action(&self) -> Action {
        Action::of(self.stepper.config())
    }

    /// fmi2SetReal of the action's input then fmi2DoStep(time, h), as the
    /// FMU does them (`Model::set_reals`, `Model::do_step`). The action is
    /// checked finite by the caller. On a `Model` failure nothing changed.
    pub fn step(&mut self, action: Option<f64>, h: f64) -> Result<(), StepFailure> {
        if let Some(m) = &self.broken {
            return Err(StepFailure::Panic(m.clone()));
        }
        if self.ended {
            return Err(StepFailure::Ended(self.time));
        }
        let before = self.stepper.inputs();
        if let Some(a) = action {
            let mut i = before;
            match self.action() {
                Action::PsiDotRef => i.psi_dot_ref = a,
                Action::TauCmd => i.tau_cmd = a,
                Action::None => {}
            }
            self.stepper.set_inputs(i).map_err(StepFailure::Model)?;
        }
        let target = self.time + h;
        let dt = target - self.stepper.time();
        self.events.clear();
        self.out = None;
        if dt <= 0.0 {
            self.time = target.max(self.time);
            return Ok(());
        }
        let adv = match self.stepper.advance(dt) {
            Ok(a) => a,
            Err(e) => {
                let _ = self.stepper.set_inputs(before);
                return Err(StepFailure::Model(e));
            }
        };
        for e in self.stepper.new_events() {
            let slot = match e.kind {
                EventKind::Liftoff => Some(&mut self.liftoff_time),
                EventKind::Landing => Some(&mut self.landing_time),
                _ => None,
            };
            if let Some(s) = slot.filter(|s| **s == NOT_YET) {
                *s = e.outputs.time;
            }
            self.figures.see(Some(e.kind), &e.outputs);
            self.events.push((e.kind, e.outputs.time));
        }
        let o = self.stepper.outputs();
        self.figures.see(None, &o);
        self.out = Some(o);
        if adv.terminated {
            self.time = adv.time;
            self.ended = true;
        } else if !adv.complete {
            self.time = adv.time;
            return Err(StepFailure::Budget(StepError::Budget {
                t: adv.time,
                max_steps: self.stepper.config().max_steps,
            }));
        } else {
            self.time = target;
        }
        Ok(())
    }

    /// [`Core::step`] with a panic caught.
    pub fn step_caught(&mut self, action: Option<f64>, h: f64) -> Result<(), StepFailure> {
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| self.step(action, h)))
            .unwrap_or_else(|p| {
                let m = format!(
                    "{}; the simulator is unusable until reset() or set_state()",
                    crate::errors::panic_message(p)
                );
                self.broken = Some(m.clone());
                Err(StepFailure::Panic(m))
            })
    }

    /// The observation row ([`output_names`]).
    pub fn write(&self, out: &mut [f64]) {
        let o = self.out.unwrap_or_else(|| self.stepper.outputs());
        write_outputs(&o, out);
    }

    pub fn inputs(&self) -> Inputs {
        self.stepper.inputs()
    }
}

/// Outputs as a row of [`output_names`].
pub fn write_outputs(o: &Outputs, out: &mut [f64]) {
    out[0] = o.time;
    let r = o.reals();
    out[1..1 + r.len()].copy_from_slice(&r);
    let k = 1 + r.len();
    out[k] = f64::from(o.phase as i32);
    out[k + 1] = f64::from(o.jumps);
    out[k + 2] = f64::from(o.landings);
}

pub fn failure_message(f: &StepFailure) -> String {
    match f {
        StepFailure::Ended(t) => format!(
            "the run ended at the first landing at t = {t} s (contact_model = 0, the paper's \
             model); reset() to run again"
        ),
        StepFailure::Budget(e) => format!("{e}; the simulator stands at that time"),
        StepFailure::Model(e) => format!("{e}; the simulator is as it was before the step"),
        StepFailure::Panic(m) => m.clone(),
    }
}

pub fn failure_kind(f: &StepFailure) -> crate::errors::Kind {
    use crate::errors::Kind;
    match f {
        StepFailure::Ended(_) => Kind::Ended,
        StepFailure::Budget(_) => Kind::Budget,
        StepFailure::Model(_) | StepFailure::Panic(_) => Kind::Simulation,
    }
}
