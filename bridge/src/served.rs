//! The FMU side of the bridge: one instance and everything the key space
//! can ask of it, in plain Rust (no Zenoh here). Driven by one caller at a
//! time: FMI instances are not thread-safe, and serving requests in arrival
//! order is what makes concurrent clients well defined.
//!
//! Requests that FMI 2.0 forbids, or that would put the FMU in its error
//! state for nothing (a fixed parameter set while running, a value outside
//! its `min`/`max`, a step from another communication point or after a
//! discarded one, a non-finite Real), are refused here, before the FMU
//! sees them, from what the model description says and what the bridge
//! knows of the run ([`crate::checks`]): a client mistake leaves the
//! instance as it was. Everything a request asks is checked before any of
//! it is applied.
//!
//! An fmi2Error that the FMU answers all the same is, as FMI 2.0 says
//! (2.1.3), the end of the run: the instance is in its error state, and
//! only reads, `reset` and `state/restore` (a state saved before) are
//! served. One exception: before initialisation nothing is lost by an
//! fmi2Reset, so a `set` the FMU refuses is undone that way (the values of
//! earlier requests applied again), and the instance stays usable.

use crate::checks::{check_step, check_stop, same_time, typed_value, Typed};
use crate::protocol::{
    Description, ErrorKind, InitRequest, StateList, StepReply, StepStatus, VariableInfo,
};
use crate::state_store::{Saved, StateStore};
use fmi_import::{
    Causality, Fmu, Instance, ScalarVariable, StartValue, Status, ValueType, Variability,
};
use serde_json::{Map, Value};

pub use crate::checks::MIN_RELATIVE_STEP;
pub use crate::state_store::Limits;

/// An error for the client: the message, what the FMU logged meanwhile,
/// and what it means for the instance.
#[derive(Debug, Clone, PartialEq)]
pub struct Failure {
    pub message: String,
    pub log: Vec<String>,
    pub kind: ErrorKind,
}

impl Failure {
    /// A refusal: nothing changed.
    pub fn new(message: impl Into<String>) -> Failure {
        Failure::of(ErrorKind::Refused, message)
    }

    pub fn of(kind: ErrorKind, message: impl Into<String>) -> Failure {
        Failure {
            message: message.into(),
            log: Vec::new(),
            kind,
        }
    }
}

impl From<fmi_import::Error> for Failure {
    fn from(e: fmi_import::Error) -> Failure {
        Failure::new(e.to_string())
    }
}

pub type Res<T> = Result<T, Failure>;

struct Output {
    name: String,
    ty: ValueType,
    vr: u32,
}

pub struct Served {
    // Field order: the instance must drop (fmi2FreeInstance) before the
    // FMU unloads its library.
    inst: Instance,
    fmu: Fmu,
    name: String,
    outputs: Vec<Output>,
    real_vrs: Vec<u32>,
    real_buf: Vec<f64>,
    time: f64,
    initialized: bool,
    /// The FMU said the simulation is over (fmi2Terminated after a Discard).
    terminated: bool,
    /// The last step ended early with fmi2Discard and the simulation is not
    /// over (StepFailed): FMI allows no step and no set from there.
    step_failed: bool,
    /// fmi2Terminate was called on request.
    ended: bool,
    /// The FMU answered fmi2Error (or fmi2Fatal): why. Only reset and
    /// restore are served until it is cleared.
    failed: Option<String>,
    fatal: bool,
    /// Values set since the last reset, re-applied when the instance has
    /// to be reset underneath (a failed initialisation, a restore after
    /// an FMU error).
    sets: Vec<(String, Value)>,
    experiment: InitRequest,
    /// The bridge's own start values (`--set`, `--hil`): applied after
    /// every reset too, as the served instance's defaults.
    base: Map<String, Value>,
    states: StateStore,
    /// What the FMU logged during the last request.
    last_log: Vec<String>,
}

fn start_json(s: &StartValue) -> Value {
    match s {
        StartValue::Real(x) => serde_json::json!(x),
        StartValue::Integer(i) | StartValue::Enumeration(i) => serde_json::json!(i),
        StartValue::Boolean(b) => serde_json::json!(b),
        StartValue::String(s) => serde_json::json!(s),
    }
}

fn lower<T: std::fmt::Debug>(x: T) -> String {
    format!("{x:?}").to_lowercase()
}

impl Served {
    pub fn open(fmu: Fmu, instance_name: &str) -> Res<Served> {
        Served::open_with(fmu, instance_name, Limits::default())
    }

    pub fn open_with(fmu: Fmu, instance_name: &str, limits: Limits) -> Res<Served> {
        let inst = fmu.instantiate(instance_name, false, true)?;
        let md = fmu.description();
        let outputs: Vec<Output> = md
            .output_variables()
            .map(|v| Output {
                name: v.name.clone(),
                ty: v.value_type,
                vr: v.value_reference,
            })
            .collect();
        let real_vrs: Vec<u32> = outputs
            .iter()
            .filter(|o| o.ty == ValueType::Real)
            .map(|o| o.vr)
            .collect();
        let n = real_vrs.len();
        let s = Served {
            inst,
            fmu,
            name: instance_name.to_string(),
            outputs,
            real_vrs,
            real_buf: vec![0.0; n],
            time: 0.0,
            initialized: false,
            terminated: false,
            step_failed: false,
            ended: false,
            failed: None,
            fatal: false,
            sets: Vec::new(),
            experiment: InitRequest::default(),
            base: Map::new(),
            states: StateStore::new(limits),
            last_log: Vec::new(),
        };
        s.inst.take_log();
        Ok(s)
    }

    /// The communication point the next step starts from: the time
    /// reached, or before initialisation the experiment's start.
    pub fn time(&self) -> f64 {
        if self.initialized {
            self.time
        } else {
            self.experiment.start_time.unwrap_or(0.0)
        }
    }
    /// This run of the bridge (the token in every state reference).
    pub fn run(&self) -> &str {
        self.states.run()
    }
    pub fn initialized(&self) -> bool {
        self.initialized
    }
    pub fn terminated(&self) -> bool {
        self.terminated || self.ended
    }
    pub fn saved_states(&self) -> usize {
        self.states.len()
    }
    /// The last step ended early with fmi2Discard, short of the end.
    pub fn step_failed(&self) -> bool {
        self.step_failed
    }
    /// Why the FMU is in its error state, if it is.
    pub fn failed(&self) -> Option<&str> {
        self.failed.as_deref()
    }
    /// What the FMU logged during the last request (taken).
    pub fn take_last_log(&mut self) -> Vec<String> {
        std::mem::take(&mut self.last_log)
    }

    pub fn describe(&self, prefix: &str, realtime: bool) -> Description {
        let md = self.fmu.description();
        let variables = md
            .variables
            .iter()
            .map(|v| VariableInfo {
                name: v.name.clone(),
                value_reference: v.value_reference,
                ty: v.value_type.to_string(),
                causality: lower(v.causality),
                variability: lower(v.variability),
                unit: v.unit.clone(),
                start: v.start.as_ref().map(start_json),
                description: v.description.clone(),
            })
            .collect();
        let xml = std::fs::read_to_string(self.fmu.unpacked_dir().join("modelDescription.xml"));
        Description {
            model_name: md.model_name.clone(),
            guid: md.guid.clone(),
            instance: self.name.clone(),
            prefix: prefix.to_string(),
            realtime,
            default_step: md.default_experiment.as_ref().and_then(|d| d.step_size),
            variables,
            outputs: self.outputs.iter().map(|o| o.name.clone()).collect(),
            model_description: xml.ok(),
            run: self.run().to_string(),
        }
    }

    /// Runs `f`; keeps what the FMU logged meanwhile (echoed on stderr,
    /// attached to a failure, else kept for the reply), and notes an FMU
    /// error state.
    fn logged<T>(&mut self, f: impl FnOnce(&mut Self) -> Res<T>) -> Res<T> {
        let r = f(self);
        let log: Vec<String> = self
            .inst
            .take_log()
            .into_iter()
            .map(|l| {
                eprintln!("[{}] {} {}: {}", self.name, l.category, l.status, l.message);
                l.message
            })
            .collect();
        match r {
            Ok(x) => {
                self.last_log = log;
                Ok(x)
            }
            Err(mut e) => {
                e.log.extend(log);
                Err(e)
            }
        }
    }

    /// An FMU call's error as a failure; an fmi2Error or fmi2Fatal from the
    /// FMU itself puts the instance in its error state.
    fn fmu_error(&mut self, e: fmi_import::Error) -> Failure {
        let status = match &e {
            fmi_import::Error::Fmi { status, .. } => Some(*status),
            _ => None,
        };
        let mut f = Failure::from(e);
        if let Some(status @ (Status::Error | Status::Fatal)) = status {
            self.fatal |= status == Status::Fatal;
            self.failed = Some(f.message.clone());
            f.kind = if self.fatal {
                ErrorKind::Fatal
            } else {
                ErrorKind::Failed
            };
        }
        f
    }

    /// Refuses requests while the FMU is in its error state.
    fn usable(&self) -> Res<()> {
        match &self.failed {
            None => Ok(()),
            Some(why) if self.fatal => Err(Failure::of(
                ErrorKind::Fatal,
                format!(
                    "the FMU answered fmi2Fatal ({why}): it cannot be called any more; restart \
                     the bridge"
                ),
            )),
            Some(why) => Err(Failure::of(
                ErrorKind::Failed,
                format!(
                    "the FMU is in its error state ({why}): only `reset` and `state/restore` \
                     are served until one of them succeeds"
                ),
            )),
        }
    }

    /// Refuses a set or a step where FMI allows none: after fmi2Terminate,
    /// at the end of the simulation, after a discarded step.
    fn running(&self, what: &str) -> Res<()> {
        if self.ended {
            return Err(Failure::new(format!(
                "no {what} after `terminate` (fmi2Terminate): `reset` to start again, or \
                 `state/restore` a saved state"
            )));
        }
        if self.terminated {
            return Err(Failure::new(format!(
                "no {what}: the simulation has terminated at t = {} (the FMU said so with \
                 fmi2Discard); `reset` to start again, or `state/restore` a saved state",
                self.time
            )));
        }
        if self.step_failed {
            return Err(Failure::new(format!(
                "no {what}: the last step ended early at t = {} with fmi2Discard (FMI allows \
                 no further step or set from there); `state/restore` a state saved before it \
                 (and take shorter steps), or `reset`",
                self.time
            )));
        }
        Ok(())
    }

    fn variable(&self, name: &str) -> Res<&ScalarVariable> {
        self.fmu
            .description()
            .variable(name)
            .ok_or_else(|| Failure::new(format!("unknown variable `{name}`")))
    }

    /// Checks one value for a `set` now (causality, variability and phase,
    /// type, range of the type), without applying it.
    fn check_set(&self, name: &str, value: &Value) -> Res<(u32, ValueType, Typed)> {
        let v = self.variable(name)?;
        match (v.causality, v.variability) {
            (Causality::Input, _) => {}
            (Causality::Parameter, Variability::Tunable) => {}
            (Causality::Parameter, Variability::Fixed) if !self.initialized => {}
            (Causality::Parameter, _) => {
                return Err(Failure::new(format!(
                    "`{name}` is a {} parameter: it can be set only before the first step \
                     (`reset` first to change it)",
                    lower(v.variability)
                )))
            }
            (c, _) => {
                return Err(Failure::new(format!(
                    "`{name}` is {}: only parameters and inputs can be set",
                    lower(c)
                )))
            }
        }
        let typed = typed_value(v, value)?;
        Ok((v.value_reference, v.value_type, typed))
    }

    /// Applies checked values, one FMU call per type (so that an FMU that
    /// applies a call all or nothing, as FMI intends, keeps each type's
    /// values together).
    fn apply_all(&mut self, values: &[(u32, Typed)]) -> Res<()> {
        let (mut reals, mut ints, mut bools, mut strings) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for (vr, t) in values {
            match t {
                Typed::Real(x) => reals.push((*vr, *x)),
                Typed::Integer(i) => ints.push((*vr, *i)),
                Typed::Boolean(b) => bools.push((*vr, *b)),
                Typed::String(s) => strings.push((*vr, s.as_str())),
            }
        }
        fn split<T: Copy>(v: &[(u32, T)]) -> (Vec<u32>, Vec<T>) {
            v.iter().copied().unzip()
        }
        let inst = &self.inst;
        let r = Ok(())
            .and_then(|_| match split(&reals) {
                (vr, _) if vr.is_empty() => Ok(()),
                (vr, x) => inst.set_real(&vr, &x),
            })
            .and_then(|_| match split(&ints) {
                (vr, _) if vr.is_empty() => Ok(()),
                (vr, i) => inst.set_integer(&vr, &i),
            })
            .and_then(|_| match split(&bools) {
                (vr, _) if vr.is_empty() => Ok(()),
                (vr, b) => inst.set_boolean(&vr, &b),
            })
            .and_then(|_| match split(&strings) {
                (vr, _) if vr.is_empty() => Ok(()),
                (vr, st) => inst.set_string(&vr, &st),
            });
        r.map_err(|e| self.fmu_error(e))
    }

    /// Checks every value, then applies them all (none if any is refused:
    /// by the bridge's checks, or before initialisation by the FMU, whose
    /// refusal is undone with a reset).
    fn set_checked(&mut self, values: &Map<String, Value>) -> Res<()> {
        let checked = values
            .iter()
            .map(|(n, v)| self.check_set(n, v).map(|(vr, _, t)| (vr, t)))
            .collect::<Res<Vec<_>>>()?;
        if checked.is_empty() {
            return Ok(());
        }
        if let Err(mut refused) = self.apply_all(&checked) {
            if self.initialized {
                // A running FMU's fmi2Error cannot be undone without a
                // state saved before it: the run is in its error state.
                return Err(refused);
            }
            // Nothing but the values set so far to lose: fmi2Reset and
            // those values again, and the request is as if never sent.
            match self.reset_underneath() {
                Ok(()) => {
                    refused.message = format!(
                        "the FMU refused the request ({}); nothing was set (the instance was \
                         reset underneath and the values set before applied again)",
                        refused.message
                    );
                    refused.kind = ErrorKind::Refused;
                }
                Err(e) => {
                    refused.message = format!(
                        "the FMU refused the request ({}), and resetting it failed too ({})",
                        refused.message, e.message
                    );
                    refused.kind = e.kind;
                }
            }
            return Err(refused);
        }
        if !self.initialized {
            self.sets
                .extend(values.iter().map(|(n, v)| (n.clone(), v.clone())));
        }
        Ok(())
    }

    /// `set`: parameters and inputs, all or nothing.
    pub fn set(&mut self, values: &Map<String, Value>) -> Res<()> {
        self.logged(|s| {
            s.usable()?;
            s.running("set")?;
            s.set_checked(values)
        })
    }

    /// The bridge's start values: set now, and again after every reset.
    pub fn set_base(&mut self, values: &Map<String, Value>) -> Res<()> {
        self.set(values)?;
        self.base = values.clone();
        Ok(())
    }

    /// An `in/<variable>` message: inputs only.
    pub fn set_input(&mut self, name: &str, value: Value) -> Res<()> {
        let is_input = self
            .fmu
            .description()
            .variable(name)
            .is_some_and(|v| v.causality == Causality::Input);
        if !is_input {
            return Err(Failure::new(format!("`{name}` is not an input of the FMU")));
        }
        let mut m = Map::new();
        m.insert(name.to_string(), value);
        self.set(&m)
    }

    fn get_one(&mut self, v: &ScalarVariable) -> Res<Value> {
        let vr = v.value_reference;
        let r = match v.value_type {
            ValueType::Real => self.inst.get_real(&[vr]).map(|x| serde_json::json!(x[0])),
            ValueType::Integer | ValueType::Enumeration => self
                .inst
                .get_integer(&[vr])
                .map(|x| serde_json::json!(x[0])),
            ValueType::Boolean => self
                .inst
                .get_boolean(&[vr])
                .map(|x| serde_json::json!(x[0])),
            ValueType::String => self.inst.get_string(&[vr]).map(|x| serde_json::json!(x[0])),
        };
        r.map_err(|e| self.fmu_error(e))
    }

    /// `get`. Before initialisation FMI allows no fmi2Get: the bridge
    /// answers from the values set since the last reset, else the declared
    /// start values; a variable with neither is refused.
    pub fn get(&mut self, names: &[String]) -> Res<Map<String, Value>> {
        self.logged(|s| {
            let names: Vec<String> = if names.is_empty() {
                s.outputs.iter().map(|o| o.name.clone()).collect()
            } else {
                names.to_vec()
            };
            let mut out = Map::new();
            for n in &names {
                let v = s.variable(n)?.clone();
                let val = if s.initialized {
                    s.get_one(&v)?
                } else {
                    let set = s.sets.iter().rev().find(|(k, _)| k == n).map(|(_, v)| v);
                    match set.cloned().or_else(|| v.start.as_ref().map(start_json)) {
                        Some(x) => x,
                        None => {
                            return Err(Failure::new(format!(
                                "`{n}` has no start value and is not available before the \
                                 first step (the FMU is not initialised)"
                            )))
                        }
                    }
                };
                out.insert(n.clone(), val);
            }
            Ok(out)
        })
    }

    fn check_experiment(e: &InitRequest) -> Res<()> {
        // (fmi2SetupExperiment's arguments, before the FMU sees them.)
        let finite = |x: Option<f64>| x.is_none_or(f64::is_finite);
        if !(finite(e.start_time) && finite(e.stop_time) && finite(e.tolerance)) {
            return Err(Failure::new(
                "start_time, stop_time and tolerance must be finite",
            ));
        }
        if let (Some(a), Some(b)) = (e.start_time, e.stop_time) {
            if b <= a {
                return Err(Failure::new(format!(
                    "stop_time {b} is not after start_time {a}"
                )));
            }
        }
        if e.tolerance.is_some_and(|t| t <= 0.0) {
            return Err(Failure::new("tolerance must be positive"));
        }
        Ok(())
    }

    /// Initialises with `self.experiment`. A failure of initialisation (a
    /// bad parameter, typically) resets the instance and re-applies the
    /// user's values, so that they can correct the bad one and go on.
    fn initialize_now(&mut self) -> Res<()> {
        let e = self.experiment.clone();
        let start = e.start_time.unwrap_or(0.0);
        let r = self
            .inst
            .setup_experiment(e.tolerance, start, e.stop_time)
            .and_then(|_| self.inst.enter_initialization_mode())
            .and_then(|_| self.inst.exit_initialization_mode());
        if let Err(err) = r {
            let failure = Failure::new(format!("initialisation failed: {err}"));
            self.reset_underneath()?;
            return Err(failure);
        }
        self.initialized = true;
        self.time = start;
        Ok(())
    }

    /// fmi2Reset and the values set since the last reset again, with the
    /// instance's own bookkeeping back to "instantiated".
    fn reset_underneath(&mut self) -> Res<()> {
        self.inst.reset().map_err(|e| self.fmu_error(e))?;
        self.failed = None;
        self.initialized = false;
        self.terminated = false;
        self.step_failed = false;
        self.ended = false;
        self.time = 0.0;
        let checked: Vec<(u32, Typed)> = self
            .sets
            .iter()
            .filter_map(|(n, v)| self.check_set(n, v).ok().map(|(vr, _, t)| (vr, t)))
            .collect();
        self.apply_all(&checked)
    }

    fn ensure_initialized(&mut self) -> Res<()> {
        if self.initialized {
            Ok(())
        } else {
            self.initialize_now()
        }
    }

    /// `init`: initialise now, with this experiment.
    pub fn initialize(&mut self, e: &InitRequest) -> Res<(StepReply, Vec<f64>)> {
        self.logged(|s| {
            s.usable()?;
            if s.initialized {
                return Err(Failure::new(
                    "the FMU is already initialised; `reset` first to initialise it again",
                ));
            }
            Served::check_experiment(e)?;
            s.experiment = e.clone();
            s.initialize_now()?;
            let (outputs, flat) = s.outputs()?;
            Ok((
                StepReply {
                    time: s.time,
                    status: StepStatus::Ok,
                    terminated: false,
                    outputs,
                    log: Vec::new(),
                },
                flat,
            ))
        })
    }

    /// Every output, as JSON, and the Reals in `describe.outputs` order for
    /// the binary form.
    pub fn outputs(&mut self) -> Res<(Map<String, Value>, Vec<f64>)> {
        if let Err(e) = self.inst.get_real_into(&self.real_vrs, &mut self.real_buf) {
            return Err(self.fmu_error(e));
        }
        let mut map = Map::new();
        let mut flat = Vec::with_capacity(self.outputs.len());
        let mut k = 0;
        for i in 0..self.outputs.len() {
            let (ty, vr) = (self.outputs[i].ty, self.outputs[i].vr);
            let r = match ty {
                ValueType::Real => {
                    let x = self.real_buf[k];
                    k += 1;
                    Ok((serde_json::json!(x), x))
                }
                ValueType::Integer | ValueType::Enumeration => self
                    .inst
                    .get_integer(&[vr])
                    .map(|i| (serde_json::json!(i[0]), f64::from(i[0]))),
                ValueType::Boolean => self
                    .inst
                    .get_boolean(&[vr])
                    .map(|b| (serde_json::json!(b[0]), f64::from(u8::from(b[0])))),
                ValueType::String => self
                    .inst
                    .get_string(&[vr])
                    .map(|s| (serde_json::json!(s[0]), f64::NAN)),
            };
            let (json, x) = r.map_err(|e| self.fmu_error(e))?;
            map.insert(self.outputs[i].name.clone(), json);
            flat.push(x);
        }
        Ok((map, flat))
    }

    /// `step`: by `h`, from `current_time` if given (it must be the time the
    /// bridge reached, within rounding, and is passed to fmi2DoStep as it
    /// is), else from that time (the running sum of the steps, as a
    /// master's would be). Inputs are checked with the step, then applied,
    /// then the FMU steps.
    pub fn step(
        &mut self,
        current_time: Option<f64>,
        h: f64,
        inputs: &Map<String, Value>,
    ) -> Res<(StepReply, Vec<f64>)> {
        self.logged(|s| {
            s.usable()?;
            s.running("step")?;
            let now = s.time();
            let from = match current_time {
                None => now,
                Some(t) if !t.is_finite() => {
                    return Err(Failure::new(format!(
                        "current_time must be finite, got {t}"
                    )))
                }
                Some(t) if !same_time(t, now) => {
                    return Err(Failure::new(format!(
                        "current_time {t} is not the instance's communication point {now} \
                         (FMI 2.0: a step starts where the last one ended)"
                    )))
                }
                Some(t) => t,
            };
            check_step(from, h)?;
            check_stop(from + h, s.experiment.stop_time)?;
            for (n, v) in inputs {
                let var = s.variable(n)?;
                if var.causality != Causality::Input {
                    return Err(Failure::new(format!("`{n}` is not an input of the FMU")));
                }
                s.check_set(n, v)?;
            }
            s.ensure_initialized()?;
            s.set_checked(inputs)?;
            let status = match s.inst.do_step(from, h, false) {
                Ok(fmi_import::StepStatus::Ok) => StepStatus::Ok,
                Ok(fmi_import::StepStatus::Warning) => StepStatus::Warning,
                Ok(fmi_import::StepStatus::Discard) => StepStatus::Discard,
                Ok(fmi_import::StepStatus::Pending) => {
                    return Err(Failure::new(
                        "the FMU returned fmi2Pending; asynchronous FMUs are not served",
                    ))
                }
                Err(e) => return Err(s.fmu_error(e)),
            };
            if status == StepStatus::Discard {
                s.terminated = s.inst.terminated().unwrap_or(false);
                s.step_failed = !s.terminated;
                s.time = s.inst.last_successful_time().unwrap_or(from);
            } else {
                s.time = from + h;
            }
            let (outputs, flat) = s.outputs()?;
            Ok((
                StepReply {
                    time: s.time,
                    status,
                    terminated: s.terminated,
                    outputs,
                    log: Vec::new(),
                },
                flat,
            ))
        })
    }

    /// Step size for a `step` request (exactly one of `h` and `until`,
    /// the latter from time `from`).
    pub fn step_size(&self, h: Option<f64>, until: Option<f64>, from: f64) -> Res<f64> {
        match (h, until) {
            (Some(h), None) => Ok(h),
            (None, Some(t)) if t.is_finite() && t > from => Ok(t - from),
            (None, Some(t)) => Err(Failure::new(format!(
                "`until` = {t} is not after the current time {from}"
            ))),
            _ => Err(Failure::new(
                "a step request needs exactly one of `h` and `until`",
            )),
        }
    }

    /// `reset`: fmi2Reset, the user's values forgotten (the bridge's own
    /// start values applied again), time 0. Also the way out of the FMU's
    /// error state.
    pub fn reset(&mut self) -> Res<()> {
        self.logged(|s| {
            if s.fatal {
                s.usable()?;
            }
            s.inst.reset().map_err(|e| s.fmu_error(e))?;
            s.initialized = false;
            s.terminated = false;
            s.step_failed = false;
            s.ended = false;
            s.failed = None;
            s.time = 0.0;
            s.sets.clear();
            s.experiment = InitRequest::default();
            let base = s.base.clone();
            s.set_checked(&base)
        })
    }

    /// `terminate`: fmi2Terminate (a hardware run commands its driver to
    /// idle); afterwards only `reset` starts again.
    pub fn terminate_request(&mut self) -> Res<()> {
        self.logged(|s| {
            s.usable()?;
            if s.ended {
                return Ok(());
            }
            if s.initialized {
                s.inst.terminate().map_err(|e| s.fmu_error(e))?;
            }
            s.ended = true;
            Ok(())
        })
    }

    /// `state/save`. Only a running instance has a state worth saving:
    /// before the first step the FMU is at its start values (`reset` gets
    /// there again), and saving must not initialise it as a side effect.
    pub fn save_state(&mut self) -> Res<(u64, f64)> {
        self.logged(|s| {
            s.usable()?;
            if !s.initialized {
                return Err(Failure::new(
                    "nothing to save before the first step (the FMU is at its start values; \
                     `reset` returns there)",
                ));
            }
            s.states.check_room()?;
            let bytes = s.inst.serialize_state().map_err(|e| s.fmu_error(e))?;
            let id = s.states.insert(Saved {
                time: s.time,
                terminated: s.terminated,
                step_failed: s.step_failed,
                ended: s.ended,
                bytes,
            })?;
            Ok((id, s.time))
        })
    }

    /// `state/restore` (`run`, if given, must be this bridge's). From the
    /// FMU's error state too, as FMI 2.0 allows for a state saved before
    /// the error, and after `terminate` (FMI 2.0 allows fmi2SetFMUstate in
    /// the Terminated state): the instance is reset, initialised again with
    /// the same values and then given the state. The run is where the
    /// state was: a state saved after a discarded step, at the end of the
    /// simulation or after `terminate` restores to just that.
    pub fn restore_state(&mut self, id: u64, run: Option<&str>) -> Res<f64> {
        self.logged(|s| {
            if s.fatal {
                s.usable()?;
            }
            s.states.get(id, run)?;
            if s.failed.is_some() || s.ended {
                s.reset_underneath()?;
            }
            s.ensure_initialized()?;
            let saved = s.states.get(id, run)?;
            let (time, terminated, step_failed, ended) =
                (saved.time, saved.terminated, saved.step_failed, saved.ended);
            let r = s.inst.deserialize_state(&saved.bytes);
            if let Err(e) = r {
                return Err(s.fmu_error(e));
            }
            (s.time, s.terminated, s.step_failed, s.ended) = (time, terminated, step_failed, ended);
            Ok(time)
        })
    }

    /// `state/drop`.
    pub fn drop_state(&mut self, id: u64, run: Option<&str>) -> Res<()> {
        self.states.remove(id, run)
    }

    /// `state/list`: the page after state `after`.
    pub fn list_states(&self, after: Option<u64>) -> StateList {
        self.states.list(after)
    }

    /// Ends the instance cleanly (fmi2Terminate if it was running; the
    /// instance is freed when `self` drops).
    pub fn terminate(&mut self) {
        if self.initialized && !self.ended && self.failed.is_none() {
            let _ = self.inst.terminate();
        }
    }
}
