//! The FMU's model: the FMI state machine, the variables' values and the
//! stepper, with every rule of FMI 2.0 Co-Simulation that concerns values
//! and time. No C types here (those are in `exports`), so it can be tested
//! and reasoned about as plain Rust; errors are messages for the log.
//!
//! A `Model` is exactly what an FMU state (fmi2GetFMUstate) captures: it is
//! Clone + serde, and the stepper inside continues bit for bit from a copy.

use crate::hil::{HilHandle, HilSettings};
use crate::variables::{self, Causality, Range, SetError, Slot, VarType, Variable};
use serde::{Deserialize, Serialize};
use wheelbot::control::{ControlMode, Profile, Reference, Table};
use wheelbot::physics::Params;
use wheelbot::sim::{Config, ContactModel, Event, EventKind, Inputs, Outputs, StepError, Stepper};

/// States of an FMI 2.0 Co-Simulation instance (the synchronous subset:
/// this FMU never returns fmi2Pending, so there is no stepInProgress or
/// stepCanceled).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Mode {
    Instantiated,
    InitializationMode,
    StepComplete,
    /// After fmi2Discard: here, the run ended at the first landing.
    StepFailed,
    Terminated,
    Error,
}

impl Mode {
    pub fn name(self) -> &'static str {
        match self {
            Mode::Instantiated => "Instantiated",
            Mode::InitializationMode => "InitializationMode",
            Mode::StepComplete => "StepComplete",
            Mode::StepFailed => "StepFailed",
            Mode::Terminated => "Terminated",
            Mode::Error => "Error",
        }
    }

    /// Bit for allowed-state masks.
    pub const fn bit(self) -> u32 {
        1 << (self as u32)
    }
}

/// A start or current value of a scalar variable.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Real(f64),
    Integer(i32),
    String(String),
}

/// What a successful fmi2DoStep did.
#[derive(Debug, Clone, PartialEq)]
pub struct StepReport {
    /// Events located inside the step, in time order.
    pub events: Vec<Event>,
    /// The run ended (first landing) inside the step, at `time`.
    pub ended: bool,
    /// `max_steps` ran out before the end of the step: `time` is where the
    /// integration got to (fmi2Discard, not terminated).
    pub incomplete: bool,
    /// The time reached: `currentCommunicationPoint + h`, the landing, or
    /// where the step budget ran out.
    pub time: f64,
    /// Why an incomplete step stopped, when it is not the budget (the
    /// integrator's step size underflowed: dynamics too stiff for it).
    pub stopped_by: Option<String>,
}

/// The status of the last fmi2DoStep (fmi2GetStatus(fmi2DoStepStatus)).
/// Part of the FMU state: a restored state reports the status its step had.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum StepStatus {
    Ok,
    Discard,
}

pub type Res<T> = Result<T, String>;

/// Outputs hold this until the event happened.
pub const NOT_YET: f64 = -1.0;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Model {
    pub mode: Mode,
    params: Params,
    rtol: f64,
    /// `rtol` was set through fmi2SetReal: the experiment's tolerance must
    /// not override it.
    rtol_set: bool,
    h_max: f64,
    max_steps: i32,
    reference: i32,
    /// The `reference_file` parameter, and the table read from it at
    /// fmi2ExitInitializationMode when `reference` = 3 (kept in the FMU
    /// state, so that a restored state does not read the file again).
    reference_file: String,
    table: Option<Table>,
    control_mode: i32,
    contact_model: i32,
    inputs: Inputs,
    stop_time: Option<f64>,
    /// The communication time as the master knows it (the stepper's own
    /// clock may differ from it in the last bit).
    time: f64,
    stepper: Option<Stepper>,
    liftoff_time: f64,
    landing_time: f64,
    ended: bool,
    pub last_step: StepStatus,
    hil: HilSettings,
    /// The hardware plant while `hil` = 1 runs (never serialized).
    plant_hil: HilHandle,
}

impl Default for Model {
    fn default() -> Self {
        Model::new()
    }
}

fn reference_of(code: i32) -> Reference {
    match code {
        1 => Reference::Profile(Profile::VerticalJump),
        2 => Reference::Profile(Profile::HorizontalJump),
        _ => Reference::Input,
    }
}

fn control_of(code: i32) -> ControlMode {
    // The table's range (0..=2) is enforced by the setter.
    ControlMode::from_code(code).unwrap_or(ControlMode::Proportional)
}

fn lookup(vr: u32, ty: VarType) -> Res<&'static Variable> {
    let v = variables::by_vr(vr).ok_or_else(|| format!("unknown value reference {vr}"))?;
    if v.ty != ty {
        return Err(format!(
            "value reference {vr} (`{}`) is of type {}, not {}",
            v.name,
            v.ty.xml_name(),
            ty.xml_name()
        ));
    }
    Ok(v)
}

impl Model {
    /// The model right after fmi2Instantiate (or fmi2Reset): every variable
    /// at the start value of modelDescription.xml. The FMU applies these
    /// itself; a master need not set them.
    pub fn new() -> Model {
        let cfg = Config::default();
        Model {
            mode: Mode::Instantiated,
            params: cfg.params,
            rtol: cfg.rtol,
            rtol_set: false,
            h_max: cfg.h_max,
            max_steps: i32::try_from(cfg.max_steps).expect("default fits"),
            reference: 0,
            reference_file: String::new(),
            table: None,
            control_mode: 1,
            contact_model: cfg.contact.code(),
            inputs: Inputs::default(),
            stop_time: None,
            time: 0.0,
            stepper: None,
            liftoff_time: NOT_YET,
            landing_time: NOT_YET,
            ended: false,
            last_step: StepStatus::Ok,
            hil: HilSettings::default(),
            plant_hil: HilHandle::default(),
        }
    }

    pub fn time(&self) -> f64 {
        self.time
    }

    /// The run ended at the first landing (fmi2Terminated status).
    pub fn ended(&self) -> bool {
        self.ended
    }

    pub fn stepper(&self) -> Option<&Stepper> {
        self.stepper.as_ref()
    }

    /// The configuration the current parameter values describe.
    pub fn config(&self) -> Config {
        Config {
            params: self.params,
            reference: match (self.reference, &self.table) {
                (3, Some(t)) => Reference::Table(t.clone()),
                _ => reference_of(self.reference),
            },
            control: control_of(self.control_mode),
            // Stored only within its declared range (0 or 1).
            contact: ContactModel::from_code(self.contact_model).unwrap_or(ContactModel::Full),
            rtol: self.rtol,
            h_max: self.h_max,
            // Stored only within its declared range, which is positive.
            max_steps: u64::try_from(self.max_steps).unwrap_or(1),
        }
    }

    /// Value of a parameter or input (what it holds now; the start value on
    /// a fresh model). Outputs have none: see [`Model::get_reals`].
    pub fn stored(&self, v: &Variable) -> Option<Value> {
        Some(match v.slot {
            Slot::Param => Value::Real(self.params.get(v.name)?),
            Slot::Rtol => Value::Real(self.rtol),
            Slot::HMax => Value::Real(self.h_max),
            Slot::MaxSteps => Value::Integer(self.max_steps),
            Slot::Reference => Value::Integer(self.reference),
            Slot::ControlMode => Value::Integer(self.control_mode),
            Slot::ContactModel => Value::Integer(self.contact_model),
            Slot::PsiDotRef => Value::Real(self.inputs.psi_dot_ref),
            Slot::TauCmd => Value::Real(self.inputs.tau_cmd),
            Slot::Hil => Value::Integer(i32::from(self.hil.enabled)),
            Slot::HilInterface => Value::String(self.hil.interface.clone()),
            Slot::HilCanLog => Value::String(self.hil.can_log.clone()),
            Slot::ReferenceFile => Value::String(self.reference_file.clone()),
            Slot::HilNode => Value::Integer(self.hil.node),
            Slot::HilWatchdog => Value::Real(self.hil.watchdog),
            _ => return None,
        })
    }

    /// Outputs at the current time. Before fmi2ExitInitializationMode they
    /// are those the current parameters give at t = 0 (FMI lets a master
    /// read outputs in Initialization Mode).
    fn outputs(&self) -> Res<Outputs> {
        if let Some(p) = &self.plant_hil.0 {
            use wheelbot::sim::Plant;
            return Ok(p
                .lock()
                .map_err(|_| "the HIL plant failed".to_string())?
                .outputs());
        }
        match &self.stepper {
            Some(s) => Ok(s.outputs()),
            None => Stepper::with_inputs(self.config(), self.inputs)
                .map(|s| s.outputs())
                .map_err(|e| format!("outputs are undefined: {e}")),
        }
    }

    /// May `v` be set in the current state? (FMI 2.0, CS state table.)
    fn check_settable(&self, v: &Variable) -> Res<()> {
        match v.causality {
            Causality::Output => Err(format!("`{}` is an output: it cannot be set", v.name)),
            Causality::Parameter => match self.mode {
                Mode::Instantiated | Mode::InitializationMode => Ok(()),
                m => Err(format!(
                    "`{}` is a fixed parameter: it can be set only before fmi2ExitInitializationMode (state is {})",
                    v.name,
                    m.name()
                )),
            },
            Causality::Input => match self.mode {
                Mode::Instantiated | Mode::InitializationMode | Mode::StepComplete => Ok(()),
                m => Err(format!("input `{}` cannot be set in state {}", v.name, m.name())),
            },
        }
    }

    /// fmi2SetReal. All or nothing: every pair is checked before any is set.
    pub fn set_reals(&mut self, vrs: &[u32], values: &[f64]) -> Res<()> {
        for (&vr, &x) in vrs.iter().zip(values) {
            let v = lookup(vr, VarType::Real)?;
            self.check_settable(v)?;
            // The table's check (the one `--set` and Python use), in the
            // FMU's words.
            v.check(variables::Value::Real(x)).map_err(|e| match e {
                _ if !x.is_finite() => format!("`{}` must be finite, got {x}", v.name),
                SetError::OutOfRange {
                    range: Range::Real(lo, hi),
                    ..
                } => format!(
                    "`{}` must be within [{lo:e}, {hi:e}] (its min and max), got {x}",
                    v.name
                ),
                e => e.to_string(),
            })?;
        }
        for (&vr, &x) in vrs.iter().zip(values) {
            let v = lookup(vr, VarType::Real)?;
            match v.slot {
                Slot::Param => self.params.set(v.name, x).map_err(|e| e.to_string())?,
                Slot::Rtol => {
                    self.rtol = x;
                    self.rtol_set = true;
                }
                Slot::HMax => self.h_max = x,
                Slot::PsiDotRef => self.inputs.psi_dot_ref = x,
                Slot::TauCmd => self.inputs.tau_cmd = x,
                Slot::HilWatchdog => self.hil.watchdog = x,
                _ => unreachable!("check_settable lets only parameters and inputs through"),
            }
        }
        if let Some(s) = &mut self.stepper {
            // Finite, checked above: the stepper accepts them.
            s.set_inputs(self.inputs).map_err(|e| e.to_string())?;
        }
        Ok(())
    }

    /// fmi2SetInteger. All or nothing, as `set_reals`.
    pub fn set_integers(&mut self, vrs: &[u32], values: &[i32]) -> Res<()> {
        for (&vr, &x) in vrs.iter().zip(values) {
            let v = lookup(vr, VarType::Integer)?;
            self.check_settable(v)?;
            v.check(variables::Value::Integer(x.into()))
                .map_err(|e| match e {
                    SetError::OutOfRange {
                        range: Range::Integer(lo, hi),
                        ..
                    } => format!("`{}` must be within {lo}..{hi}, got {x}", v.name),
                    e => e.to_string(),
                })?;
        }
        for (&vr, &x) in vrs.iter().zip(values) {
            match lookup(vr, VarType::Integer)?.slot {
                Slot::Reference => self.reference = x,
                Slot::ControlMode => self.control_mode = x,
                Slot::MaxSteps => self.max_steps = x,
                Slot::ContactModel => self.contact_model = x,
                Slot::Hil => self.hil.enabled = x == 1,
                Slot::HilNode => self.hil.node = x,
                _ => unreachable!("the settable Integers are parameters"),
            }
        }
        Ok(())
    }

    /// fmi2GetReal into `out` (same length as `vrs`).
    pub fn get_reals(&self, vrs: &[u32], out: &mut [f64]) -> Res<()> {
        let vars = vrs
            .iter()
            .map(|&vr| lookup(vr, VarType::Real))
            .collect::<Res<Vec<_>>>()?;
        // Any output (the event times too) is defined only for a parameter
        // set that can be initialised, as in fmi2GetInteger.
        let needs_outputs = vars.iter().any(|v| v.causality == Causality::Output);
        let o = if needs_outputs {
            Some(self.outputs()?)
        } else {
            None
        };
        for (v, slot) in vars.iter().zip(out.iter_mut()) {
            *slot = match v.slot {
                Slot::Output => o
                    .as_ref()
                    .and_then(|o| o.real(v.name))
                    .expect("table outputs are Outputs::REAL_NAMES"),
                Slot::LiftoffTime => self.liftoff_time,
                Slot::LandingTime => self.landing_time,
                _ => match self.stored(v) {
                    Some(Value::Real(x)) => x,
                    _ => unreachable!("Real parameters and inputs are stored"),
                },
            };
        }
        Ok(())
    }

    /// fmi2GetInteger into `out`.
    pub fn get_integers(&self, vrs: &[u32], out: &mut [i32]) -> Res<()> {
        let vars = vrs
            .iter()
            .map(|&vr| lookup(vr, VarType::Integer))
            .collect::<Res<Vec<_>>>()?;
        let needs_outputs = vars.iter().any(|v| v.causality == Causality::Output);
        let o = if needs_outputs {
            Some(self.outputs()?)
        } else {
            None
        };
        for (v, slot) in vars.iter().zip(out.iter_mut()) {
            *slot = match (v.slot, &o) {
                (Slot::Measured, _) => i32::from(self.plant_hil.0.is_some()),
                (Slot::Phase, Some(o)) => o.phase as i32,
                (Slot::Jumps, Some(o)) => i32::try_from(o.jumps).unwrap_or(i32::MAX),
                (Slot::Landings, Some(o)) => i32::try_from(o.landings).unwrap_or(i32::MAX),
                _ => match self.stored(v) {
                    Some(Value::Integer(x)) => x,
                    _ => unreachable!("Integer parameters are stored"),
                },
            };
        }
        Ok(())
    }

    /// fmi2SetString. All or nothing.
    pub fn set_strings(&mut self, vrs: &[u32], values: &[String]) -> Res<()> {
        for &vr in vrs {
            self.check_settable(lookup(vr, VarType::String)?)?;
        }
        for (&vr, x) in vrs.iter().zip(values) {
            match lookup(vr, VarType::String)?.slot {
                Slot::HilInterface => self.hil.interface = x.clone(),
                Slot::HilCanLog => self.hil.can_log = x.clone(),
                Slot::ReferenceFile => self.reference_file = x.clone(),
                _ => unreachable!("the Strings are parameters"),
            }
        }
        Ok(())
    }

    /// fmi2GetString.
    pub fn get_strings(&self, vrs: &[u32]) -> Res<Vec<String>> {
        vrs.iter()
            .map(|&vr| match self.stored(lookup(vr, VarType::String)?) {
                Some(Value::String(s)) => Ok(s),
                _ => unreachable!("Strings are stored"),
            })
            .collect()
    }

    /// Checks a model that did not come from this code (a deserialized FMU
    /// state) as fmi2SetXXX and fmi2ExitInitializationMode would have: each
    /// value within its declared range, the stepper's own invariants, and
    /// the pieces in agreement. Anything else could make the next call
    /// misbehave (or, before the integrator was hardened, never return).
    pub fn check_invariants(&self) -> Res<()> {
        for v in variables::VARIABLES {
            let ok = match (self.stored(v), v.range) {
                (Some(Value::Real(x)), Some(Range::Real(lo, hi))) => (lo..=hi).contains(&x),
                (Some(Value::Real(x)), _) => x.is_finite(),
                (Some(Value::Integer(x)), Some(Range::Integer(lo, hi))) => (lo..=hi).contains(&x),
                _ => true,
            };
            if !ok {
                return Err(format!(
                    "`{}` = {:?} is not a value it can hold",
                    v.name,
                    self.stored(v)
                ));
            }
        }
        if let Some(t) = &self.table {
            // A decoded state's rows have not been through Table's checks.
            Table::new(t.rows().to_vec())
                .map_err(|e| format!("the reference table of the state: {e}"))?;
            if self.reference != 3 {
                return Err("a reference table without reference = 3".into());
            }
        }
        if !(self.time.is_finite() && self.time >= 0.0) {
            return Err(format!("time {} is not a model time", self.time));
        }
        // Inputs without a variable of their own (psi_ddot drives the
        // bodies in HIL) are held here too.
        let i = self.inputs;
        if ![i.psi_dot_ref, i.tau_cmd, i.psi_ddot]
            .iter()
            .all(|x| x.is_finite())
        {
            return Err("an input that is not finite".into());
        }
        for (n, t) in [
            ("liftoff_time", self.liftoff_time),
            ("landing_time", self.landing_time),
        ] {
            if !(t == NOT_YET || (t.is_finite() && t >= 0.0 && t <= self.time)) {
                return Err(format!("`{n}` = {t} does not fit the time {}", self.time));
            }
        }
        if self.stop_time.is_some_and(|s| !(s.is_finite() && s > 0.0)) {
            return Err("the stop time is not a time".into());
        }
        let running = matches!(
            self.mode,
            Mode::StepComplete | Mode::StepFailed | Mode::Terminated
        );
        if running && self.hil.enabled {
            return Err("a hardware-in-the-loop run has no FMU state".into());
        }
        match (&self.stepper, running) {
            (Some(s), _) => {
                if *s.config() != self.config() {
                    return Err("the stepper and the parameters disagree".into());
                }
                s.check_invariants()?;
                // The master's clock and the stepper's agree to rounding.
                if (s.time() - self.time).abs() > 1e-9 * self.time.abs().max(1.0) {
                    return Err("the stepper's time and the instance's disagree".into());
                }
                if !matches!(self.mode, Mode::Error) && !running {
                    return Err("a stepper before initialisation".into());
                }
            }
            (None, true) => return Err("no stepper after initialisation".into()),
            (None, false) => {}
        }
        Ok(())
    }

    /// A hardware run cannot be copied or rolled back.
    pub fn check_state_allowed(&self) -> Res<()> {
        if self.plant_hil.0.is_some() {
            return Err(
                "a hardware-in-the-loop run has no FMU state: the motor cannot be rolled back"
                    .into(),
            );
        }
        Ok(())
    }

    /// fmi2SetupExperiment. The model's clock (and its built-in profiles)
    /// starts at 0, so another start time is refused rather than silently
    /// shifting the profiles. A given tolerance becomes `rtol` unless `rtol`
    /// was set explicitly (brought into rtol's range, with the warning
    /// returned here, if it is outside it).
    pub fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start: f64,
        stop: Option<f64>,
    ) -> Res<Option<String>> {
        if start != 0.0 {
            return Err(format!(
                "startTime must be 0 (the model starts at rest at t = 0), got {start}"
            ));
        }
        if let Some(stop) = stop {
            if !(stop.is_finite() && stop > start) {
                return Err(format!(
                    "stopTime must be finite and after startTime, got {stop}"
                ));
            }
        }
        let mut warning = None;
        if let Some(tol) = tolerance {
            if !(tol.is_finite() && tol > 0.0) {
                return Err(format!("tolerance must be positive and finite, got {tol}"));
            }
            if !self.rtol_set {
                // The master's tolerance is a wish: outside rtol's range it
                // is brought to the nearest end of it, and said so.
                let r = wheelbot::sim::config::RTOL_RANGE;
                let used = tol.clamp(r.min, r.max);
                if used != tol {
                    warning = Some(format!(
                        "tolerance {tol} is outside rtol's range [{:e}, {:e}]; using rtol = {used:e}",
                        r.min, r.max
                    ));
                }
                self.rtol = used;
            }
        }
        self.stop_time = stop;
        Ok(warning)
    }

    /// Which tolerance the integrator takes and why, after
    /// fmi2SetupExperiment with the master's `tolerance` (logged at
    /// fmi2OK: masters pass very different ones, OMSimulator 1e-4 by
    /// default, and the later bounces move with it).
    pub fn tolerance_note(&self, tolerance: Option<f64>) -> String {
        let default = wheelbot::sim::Config::default().rtol;
        match tolerance {
            _ if self.rtol_set => format!(
                "rtol = {:e}, as set through fmi2SetReal (a value set explicitly wins over \
                 the master's tolerance{})",
                self.rtol,
                tolerance.map_or(String::new(), |t| format!(" {t:e}"))
            ),
            None => format!(
                "rtol = {:e}, the FMU's default: the master gave no tolerance \
                 (toleranceDefined = false)",
                self.rtol
            ),
            Some(t) => format!(
                "rtol = {:e} from the master's tolerance {t:e} (toleranceDefined = true; the \
                 FMU's default is {default:e}; set the parameter rtol to choose it yourself)",
                self.rtol
            ),
        }
    }

    /// The tolerance the run integrates with (logged at
    /// fmi2ExitInitializationMode).
    pub fn rtol(&self) -> (f64, bool) {
        (self.rtol, self.rtol_set)
    }

    pub fn enter_initialization_mode(&mut self) {
        self.mode = Mode::InitializationMode;
    }

    /// Validates the parameters (the core's rules; the error names the
    /// variable) and builds the stepper at t = 0. On error the instance
    /// stays in Initialization Mode, so a master may correct and retry.
    pub fn exit_initialization_mode(&mut self) -> Res<()> {
        self.table = if self.reference == 3 {
            Some(self.read_table()?)
        } else {
            None
        };
        let s = Stepper::with_inputs(self.config(), self.inputs).map_err(|e| e.to_string())?;
        if self.hil.enabled {
            self.plant_hil = crate::hil::connect(&self.hil, self.config())?;
        }
        self.time = s.time();
        self.stepper = Some(s);
        self.mode = Mode::StepComplete;
        Ok(())
    }

    /// The table of `reference_file` (errors name the file and the line).
    fn read_table(&self) -> Res<Table> {
        if self.reference_file.is_empty() {
            return Err("reference = 3 needs a table: set `reference_file`".into());
        }
        let f = &self.reference_file;
        // Only a regular file of bounded size: a FIFO or a device must not
        // hang or exhaust the host inside fmi2ExitInitializationMode.
        Table::read_file(std::path::Path::new(f)).map_err(|e| format!("reference_file {f}: {e}"))
    }

    /// fmi2DoStep from `ccp` over `h`, holding the inputs. Events inside the
    /// step are located by the stepper. At the first landing the run ends:
    /// the report says so and the state becomes StepFailed (the caller
    /// answers fmi2Discard with fmi2Terminated = true).
    pub fn do_step(&mut self, ccp: f64, h: f64) -> Res<StepReport> {
        if self.mode != Mode::StepComplete {
            return Err(format!(
                "fmi2DoStep is not allowed in state {}",
                self.mode.name()
            ));
        }
        if !(h.is_finite() && h > 0.0) {
            return Err(format!(
                "communicationStepSize must be positive and finite, got {h}"
            ));
        }
        let tol = 1e-9 * self.time.abs().max(1.0);
        if !ccp.is_finite() || (ccp - self.time).abs() > tol {
            return Err(format!(
                "currentCommunicationPoint {ccp} does not match the instance's time {}",
                self.time
            ));
        }
        let target = ccp + h;
        if let Some(stop) = self.stop_time {
            if target > stop + 1e-9 * stop.abs().max(1.0) {
                return Err(format!(
                    "the step would end at t = {target}, after stopTime = {stop}"
                ));
            }
        }
        if let Some(p) = self.plant_hil.0.clone() {
            return self.do_step_hil(&p, target);
        }
        let stepper = self.stepper.as_mut().expect("StepComplete has a stepper");
        let dt = target - stepper.time();
        if dt <= 0.0 {
            // A positive step too small to change the time in floating
            // point (t + h == t): a valid request that has nothing to do.
            // The master's next communication point is `target` too.
            self.time = target.max(self.time);
            self.last_step = StepStatus::Ok;
            return Ok(StepReport {
                events: Vec::new(),
                ended: false,
                incomplete: false,
                time: self.time,
                stopped_by: None,
            });
        }
        let adv = match stepper.advance(dt) {
            Ok(a) => a,
            Err(StepError::StepSizeUnderflow(t)) => {
                // The dynamics need steps below the integrator's floor
                // (e.g. a stiff gain on a tiny inertia). Nothing moved: the
                // stepper is back at the start of the step, a consistent
                // point, so this is fmi2Discard at the last successful time
                // (the master may restore a state or change parameters).
                self.mode = Mode::StepFailed;
                self.last_step = StepStatus::Discard;
                return Ok(StepReport {
                    events: Vec::new(),
                    ended: false,
                    incomplete: true,
                    time: self.time,
                    stopped_by: Some(format!(
                        "the integrator's step size underflowed at t = {t:.12} s: the \
                         dynamics with these parameters are too stiff to integrate"
                    )),
                });
            }
            Err(e @ (StepError::NonFinite { .. } | StepError::Contact { .. })) => {
                // The model cannot go on from here (a master may still
                // restore an earlier FMU state).
                self.mode = Mode::Error;
                return Err(e.to_string());
            }
            Err(e) => return Err(e.to_string()),
        };
        let events = stepper.new_events().to_vec();
        for e in &events {
            let slot = match e.kind {
                EventKind::Liftoff => &mut self.liftoff_time,
                EventKind::Landing => &mut self.landing_time,
                _ => continue,
            };
            if *slot == NOT_YET {
                *slot = e.outputs.time;
            }
        }
        if adv.terminated {
            self.time = adv.time;
            self.ended = true;
            self.mode = Mode::StepFailed;
        } else if !adv.complete {
            // fmi2Discard: the outputs are those at the time reached; the
            // master may restore an earlier state and take smaller steps.
            self.time = adv.time;
            self.mode = Mode::StepFailed;
        } else {
            // Exactly the point the master will pass next.
            self.time = target;
        }
        self.last_step = if adv.complete && !adv.terminated {
            StepStatus::Ok
        } else {
            StepStatus::Discard
        };
        Ok(StepReport {
            events,
            ended: adv.terminated,
            incomplete: !adv.complete,
            time: self.time,
            stopped_by: None,
        })
    }

    /// fmi2DoStep with the driver in the loop: the plant keeps wall-clock
    /// pace; a hardware fault (the driver is then in IDLE) ends the run
    /// with fmi2Error.
    fn do_step_hil(
        &mut self,
        p: &std::sync::Arc<std::sync::Mutex<wheelbot_hil::plant::HilPlant>>,
        target: f64,
    ) -> Res<StepReport> {
        use wheelbot::sim::Plant;
        let mut plant = p.lock().map_err(|_| "the HIL plant failed".to_string())?;
        plant.set_inputs(self.inputs).map_err(|e| e.to_string())?;
        let dt = target - plant.time();
        let adv = match plant.advance(dt) {
            Ok(a) => a,
            Err(e) => {
                self.mode = Mode::Error;
                return Err(e.to_string());
            }
        };
        let o = plant.outputs();
        if o.jumps > 0 && self.liftoff_time == NOT_YET {
            self.liftoff_time = o.time;
        }
        if adv.terminated {
            self.landing_time = adv.time;
            self.time = adv.time;
            self.ended = true;
            self.mode = Mode::StepFailed;
            self.last_step = StepStatus::Discard;
        } else {
            self.time = target;
            self.last_step = StepStatus::Ok;
        }
        Ok(StepReport {
            events: Vec::new(),
            ended: adv.terminated,
            incomplete: false,
            time: self.time,
            stopped_by: None,
        })
    }

    /// fmi2Terminate; with the driver in the loop, it is sent to IDLE.
    pub fn terminate(&mut self) {
        if let Some(p) = &self.plant_hil.0 {
            if let Ok(mut p) = p.lock() {
                p.driver().close();
            }
        }
        self.mode = Mode::Terminated;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vr(name: &str) -> u32 {
        variables::by_name(name).unwrap().vr
    }

    fn real(m: &Model, name: &str) -> f64 {
        let mut x = [0.0];
        m.get_reals(&[vr(name)], &mut x).unwrap();
        x[0]
    }

    fn initialized(reference: i32) -> Model {
        let mut m = Model::new();
        m.set_integers(&[vr("reference")], &[reference]).unwrap();
        m.setup_experiment(None, 0.0, None).unwrap();
        m.enter_initialization_mode();
        m.exit_initialization_mode().unwrap();
        m
    }

    #[test]
    fn start_values_are_the_core_defaults() {
        let m = Model::new();
        let p = Params::default();
        for n in Params::NAMES {
            assert_eq!(
                m.stored(variables::by_name(n).unwrap()),
                Some(Value::Real(p.get(n).unwrap()))
            );
        }
        assert_eq!(
            m.stored(variables::by_name("rtol").unwrap()),
            Some(Value::Real(1e-9))
        );
        assert_eq!(
            m.stored(variables::by_name("control_mode").unwrap()),
            Some(Value::Integer(1))
        );
        assert_eq!(
            m.stored(variables::by_name("reference").unwrap()),
            Some(Value::Integer(0))
        );
    }

    #[test]
    fn bad_parameters_are_named_at_exit_initialization() {
        let mut m = Model::new();
        m.set_reals(&[vr("l_p")], &[0.2]).unwrap();
        m.enter_initialization_mode();
        let e = m.exit_initialization_mode().unwrap_err();
        assert!(e.contains("`l_p`"), "{e}");
        assert_eq!(m.mode, Mode::InitializationMode);
        // A value outside its declared range is refused when it is set,
        // and nothing changes.
        let before = m.clone();
        let e = m
            .set_reals(&[vr("l_p"), vr("rtol")], &[0.05, 1.0])
            .unwrap_err();
        assert!(e.contains("`rtol`") && e.contains("min and max"), "{e}");
        assert_eq!(m, before);
        let e = m.set_reals(&[vr("g")], &[1e50]).unwrap_err();
        assert!(e.contains("`g`"), "{e}");
        m.set_reals(&[vr("l_p")], &[0.05]).unwrap();
        m.exit_initialization_mode().unwrap();
    }

    #[test]
    fn refused_values_change_nothing() {
        let mut m = Model::new();
        let before = m.clone();
        assert!(m
            .set_reals(&[vr("psi_dot_ref"), vr("tau_cmd")], &[1.0, f64::NAN])
            .is_err());
        assert!(m.set_reals(&[vr("m_o"), 9999], &[1.0, 1.0]).is_err());
        assert!(m
            .set_reals(&[vr("reference")], &[1.0])
            .unwrap_err()
            .contains("Integer"));
        assert!(m
            .set_reals(&[vr("x")], &[1.0])
            .unwrap_err()
            .contains("output"));
        assert!(m.set_integers(&[vr("reference")], &[4]).is_err());
        assert!(m.set_integers(&[vr("control_mode")], &[-1]).is_err());
        assert_eq!(m, before);
    }

    #[test]
    fn fixed_parameters_are_refused_after_initialization() {
        let mut m = initialized(0);
        assert!(m
            .set_reals(&[vr("m_p")], &[0.2])
            .unwrap_err()
            .contains("fixed"));
        assert!(m.set_integers(&[vr("reference")], &[1]).is_err());
        m.set_reals(&[vr("psi_dot_ref")], &[3.0]).unwrap();
        assert_eq!(real(&m, "psi_dot_ref"), 3.0);
    }

    #[test]
    fn do_step_checks_time_and_step() {
        let mut m = initialized(1);
        assert!(m.do_step(0.0, 0.0).is_err());
        assert!(m.do_step(0.0, -1e-3).is_err());
        assert!(m.do_step(0.5, 1e-3).is_err());
        m.do_step(0.0, 1e-3).unwrap();
        assert_eq!(m.time(), 1e-3);
        m.do_step(1e-3 + 1e-13, 1e-3).unwrap();
    }

    #[test]
    fn vertical_jump_ends_at_the_landing_in_the_paper_s_model() {
        let mut m = Model::new();
        m.set_integers(&[vr("reference"), vr("contact_model")], &[1, 0])
            .unwrap();
        m.setup_experiment(None, 0.0, None).unwrap();
        m.enter_initialization_mode();
        m.exit_initialization_mode().unwrap();
        let h = 1e-2;
        let mut t = 0.0;
        let report = loop {
            let r = m.do_step(t, h).unwrap();
            if r.ended {
                break r;
            }
            t = r.time;
        };
        assert_eq!(m.mode, Mode::StepFailed);
        assert!(report.events.iter().any(|e| e.kind == EventKind::Landing));
        let lift = real(&m, "liftoff_time");
        let land = real(&m, "landing_time");
        assert!(lift > 5.2 && land > lift, "{lift} {land}");
        assert_eq!(land, m.time());
        assert!(real(&m, "y").abs() < 1e-9);
    }

    #[test]
    fn the_full_model_lands_and_goes_on() {
        let mut m = initialized(1);
        let h = 1e-2;
        let mut kinds = Vec::new();
        for i in 0..800 {
            let r = m.do_step(i as f64 * h, h).unwrap();
            assert!(!r.ended, "the full model does not end the run");
            kinds.extend(r.events.iter().map(|e| e.kind));
        }
        assert_eq!(m.mode, Mode::StepComplete);
        let landings = kinds.iter().filter(|k| **k == EventKind::Landing).count();
        let mut n = [0];
        m.get_integers(&[vr("landings")], &mut n).unwrap();
        assert!(landings > 1, "{kinds:?}");
        assert_eq!(n[0] as usize, landings);
        assert!(real(&m, "impact_loss") > 0.0 && real(&m, "friction_loss") > 0.0);
    }

    #[test]
    fn control_mode_2_runs_the_driver_loop_through_the_fmu() {
        // The driver's loop with its gains set through the variable table:
        // with no ramp, a set-point step of psi_dot_ref gives, in the
        // first period, the P part alone (the observer, settled on the
        // robot at rest, reads 0 there):
        // I_q = vel_p_gain · (ticks/rad) · psi_dot_ref.
        let mut m = Model::new();
        m.set_integers(&[vr("control_mode"), vr("contact_model")], &[2, 0])
            .unwrap();
        m.set_reals(&[vr("vel_increment")], &[0.0]).unwrap();
        m.setup_experiment(None, 0.0, None).unwrap();
        m.enter_initialization_mode();
        m.exit_initialization_mode().unwrap();
        m.set_reals(&[vr("psi_dot_ref")], &[1.0]).unwrap();
        let ts = wheelbot::control::tinymovr_loop::TS;
        m.do_step(0.0, ts).unwrap();
        let p = Params::default();
        let expect = p.vel_p_gain * wheelbot::control::tinymovr_loop::TICKS_PER_RAD;
        let iq = real(&m, "I_q");
        assert!((iq - expect).abs() < 1e-12 * expect, "{iq} vs {expect}");
        assert!(Model::new()
            .set_integers(&[vr("control_mode")], &[3])
            .is_err());
    }

    #[test]
    fn reference_three_reads_the_table_file() {
        let dir = std::env::temp_dir().join(format!("wp-table-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("ref.csv");
        std::fs::write(&f, "time,psi_dot_ref\n0,0\n1,-10\n1,50\n").unwrap();
        let rf = vr("reference_file");
        let mut m = Model::new();
        m.set_integers(&[vr("reference")], &[3]).unwrap();
        m.enter_initialization_mode();
        // No file named: refused, and the instance can still be corrected.
        assert!(m
            .exit_initialization_mode()
            .unwrap_err()
            .contains("reference_file"));
        m.set_strings(&[rf], &[dir.join("none.csv").display().to_string()])
            .unwrap();
        assert!(m.exit_initialization_mode().is_err());
        std::fs::write(dir.join("bad.csv"), "0,0\n2,1\n1,1\n").unwrap();
        m.set_strings(&[rf], &[dir.join("bad.csv").display().to_string()])
            .unwrap();
        assert!(m.exit_initialization_mode().unwrap_err().contains("line 3"));
        m.set_strings(&[rf], &[f.display().to_string()]).unwrap();
        m.exit_initialization_mode().unwrap();
        assert_eq!(m.mode, Mode::StepComplete);
        let table = Table::parse_csv(&std::fs::read_to_string(&f).unwrap()).unwrap();
        assert_eq!(
            m.stepper().unwrap().config().reference,
            Reference::Table(table)
        );
        m.check_invariants().unwrap();
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// Red team: `reference_file` naming a FIFO blocked
    /// fmi2ExitInitializationMode forever, /dev/zero read forever. Both are
    /// errors naming the file, at once, and the instance can be corrected.
    #[test]
    fn reference_file_that_is_not_a_regular_file_is_an_error_not_a_hang() {
        let dir = std::env::temp_dir().join(format!("wp-fifo-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let fifo = dir.join("fifo.csv");
        let _ = std::fs::remove_file(&fifo);
        assert!(std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success());
        let good = dir.join("good.csv");
        std::fs::write(&good, "time,psi_dot_ref\n0,0\n1,-10\n").unwrap();
        let rf = vr("reference_file");
        // On a thread, so that a regression fails the test instead of
        // hanging it.
        let (tx, rx) = std::sync::mpsc::channel();
        let (f, g) = (fifo.display().to_string(), good.display().to_string());
        std::thread::spawn(move || {
            let mut m = Model::new();
            m.set_integers(&[vr("reference")], &[3]).unwrap();
            m.enter_initialization_mode();
            let mut errs = Vec::new();
            for p in [f.as_str(), "/dev/zero"] {
                m.set_strings(&[rf], &[p.to_string()]).unwrap();
                errs.push(m.exit_initialization_mode().unwrap_err());
            }
            m.set_strings(&[rf], &[g]).unwrap();
            let fixed = m.exit_initialization_mode().map(|_| m.mode);
            let _ = tx.send((errs, fixed));
        });
        let (errs, fixed) = rx
            .recv_timeout(std::time::Duration::from_secs(30))
            .expect("fmi2ExitInitializationMode returns");
        for (e, p) in errs
            .iter()
            .zip([fifo.display().to_string(), "/dev/zero".into()])
        {
            assert!(e.contains(&p) && e.contains("not a regular file"), "{e}");
        }
        assert_eq!(fixed, Ok(Mode::StepComplete));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
