//! The FMU side of the bridge: one instance and everything the key space
//! can ask of it, in plain Rust (no Zenoh here). Lives on one thread: FMI
//! instances are not thread-safe, and serving requests in arrival order is
//! what makes concurrent clients well defined.

use crate::protocol::{Description, StepReply, StepStatus, VariableInfo};
use fmi_import::{Causality, Fmu, Instance, StartValue, ValueType};
use serde_json::{Map, Value};
use std::collections::BTreeMap;

/// An error for the client: the message and what the FMU logged meanwhile.
#[derive(Debug, Clone, PartialEq)]
pub struct Failure {
    pub message: String,
    pub log: Vec<String>,
}

impl Failure {
    pub fn new(message: impl Into<String>) -> Failure {
        Failure {
            message: message.into(),
            log: Vec::new(),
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
    terminated: bool,
    /// Values set since the last reset, re-applied if initialisation fails
    /// (the instance is reset then, which would drop them).
    sets: Vec<(String, Value)>,
    states: BTreeMap<u64, (f64, bool, bool, Vec<u8>)>,
    next_state: u64,
}

fn start_json(s: &StartValue) -> Value {
    match s {
        StartValue::Real(x) => serde_json::json!(x),
        StartValue::Integer(i) | StartValue::Enumeration(i) => serde_json::json!(i),
        StartValue::Boolean(b) => serde_json::json!(b),
        StartValue::String(s) => serde_json::json!(s),
    }
}

impl Served {
    pub fn open(fmu: Fmu, instance_name: &str) -> Res<Served> {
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
            sets: Vec::new(),
            states: BTreeMap::new(),
            next_state: 1,
        };
        s.inst.take_log();
        Ok(s)
    }

    pub fn time(&self) -> f64 {
        self.time
    }
    pub fn initialized(&self) -> bool {
        self.initialized
    }
    pub fn terminated(&self) -> bool {
        self.terminated
    }
    pub fn saved_states(&self) -> usize {
        self.states.len()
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
                causality: format!("{:?}", v.causality).to_lowercase(),
                variability: format!("{:?}", v.variability).to_lowercase(),
                unit: v.unit.clone(),
                start: v.start.as_ref().map(start_json),
                description: v.description.clone(),
            })
            .collect();
        Description {
            model_name: md.model_name.clone(),
            guid: md.guid.clone(),
            instance: self.name.clone(),
            prefix: prefix.to_string(),
            realtime,
            default_step: md.default_experiment.as_ref().and_then(|d| d.step_size),
            variables,
            outputs: self.outputs.iter().map(|o| o.name.clone()).collect(),
        }
    }

    /// Runs `f` and attaches the FMU's log of the call to a failure.
    fn logged<T>(&mut self, f: impl FnOnce(&mut Self) -> Res<T>) -> Res<T> {
        let r = f(self);
        let log = self.inst.take_log();
        for l in &log {
            eprintln!("[{}] {} {}: {}", self.name, l.category, l.status, l.message);
        }
        r.map_err(|mut e| {
            e.log.extend(log.into_iter().map(|l| l.message));
            e
        })
    }

    /// Sets one parameter or input, checking name, causality and JSON type
    /// first, so that a bad request never reaches the FMU.
    fn set_one(&mut self, name: &str, value: &Value) -> Res<()> {
        let md = self.fmu.description();
        let v = md
            .variable(name)
            .ok_or_else(|| Failure::new(format!("unknown variable `{name}`")))?;
        if !matches!(v.causality, Causality::Parameter | Causality::Input) {
            return Err(Failure::new(format!(
                "`{name}` is {:?}: only parameters and inputs can be set",
                v.causality
            )));
        }
        let wrong = |want: &str| Failure::new(format!("`{name}` is {want}, got {value}"));
        match v.value_type {
            ValueType::Real => {
                let x = value
                    .as_f64()
                    .ok_or_else(|| wrong("a Real (a JSON number)"))?;
                self.inst.set_real_by_name(name, x)?;
            }
            ValueType::Integer | ValueType::Enumeration => {
                let i = value
                    .as_i64()
                    .and_then(|i| i32::try_from(i).ok())
                    .ok_or_else(|| wrong("an Integer (a JSON integer within 32 bits)"))?;
                self.inst.set_integer_by_name(name, i)?;
            }
            ValueType::Boolean => {
                let b = value
                    .as_bool()
                    .ok_or_else(|| wrong("a Boolean (true or false)"))?;
                self.inst.set_boolean_by_name(name, b)?;
            }
            ValueType::String => {
                let s = value.as_str().ok_or_else(|| wrong("a String"))?;
                self.inst.set_string_by_name(name, s)?;
            }
        }
        Ok(())
    }

    /// `set`: every name is checked before any value is applied.
    pub fn set(&mut self, values: &Map<String, Value>) -> Res<()> {
        self.logged(|s| {
            for name in values.keys() {
                if s.fmu.description().variable(name).is_none() {
                    return Err(Failure::new(format!("unknown variable `{name}`")));
                }
            }
            for (name, value) in values {
                s.set_one(name, value)?;
                s.sets.push((name.clone(), value.clone()));
            }
            Ok(())
        })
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

    fn get_one(&self, name: &str) -> Res<Value> {
        let v = self
            .fmu
            .description()
            .variable(name)
            .ok_or_else(|| Failure::new(format!("unknown variable `{name}`")))?;
        Ok(match v.value_type {
            ValueType::Real => serde_json::json!(self.inst.get_real_by_name(name)?),
            ValueType::Integer | ValueType::Enumeration => {
                serde_json::json!(self.inst.get_integer_by_name(name)?)
            }
            ValueType::Boolean => serde_json::json!(self.inst.get_boolean_by_name(name)?),
            ValueType::String => serde_json::json!(self.inst.get_string_by_name(name)?),
        })
    }

    /// `get`. Before initialisation only parameters and inputs are readable
    /// (FMI allows no fmi2Get in the Instantiated state).
    pub fn get(&mut self, names: &[String]) -> Res<Map<String, Value>> {
        self.logged(|s| {
            let names: Vec<String> = if names.is_empty() {
                s.outputs.iter().map(|o| o.name.clone()).collect()
            } else {
                names.to_vec()
            };
            let mut out = Map::new();
            for n in &names {
                if !s.initialized {
                    let v = s
                        .fmu
                        .description()
                        .variable(n)
                        .ok_or_else(|| Failure::new(format!("unknown variable `{n}`")))?;
                    if !matches!(v.causality, Causality::Parameter | Causality::Input) {
                        return Err(Failure::new(format!(
                            "`{n}` is not available before the first step (the FMU is not initialised)"
                        )));
                    }
                    // The last value set, else the declared start value.
                    let set = s.sets.iter().rev().find(|(k, _)| k == n).map(|(_, v)| v.clone());
                    let val = set.or_else(|| v.start.as_ref().map(start_json)).unwrap_or(Value::Null);
                    out.insert(n.clone(), val);
                } else {
                    out.insert(n.clone(), s.get_one(n)?);
                }
            }
            Ok(out)
        })
    }

    fn ensure_initialized(&mut self) -> Res<()> {
        if self.initialized {
            return Ok(());
        }
        if let Err(e) = self.inst.initialize(0.0, None) {
            // Back to Instantiated with the user's values, so that they can
            // correct the bad one and step again.
            let failure = Failure::new(format!("initialisation failed: {e}"));
            let _ = self.inst.reset();
            let sets = std::mem::take(&mut self.sets);
            for (n, v) in &sets {
                let _ = self.set_one(n, v);
            }
            self.sets = sets;
            return Err(failure);
        }
        self.initialized = true;
        self.time = 0.0;
        Ok(())
    }

    /// Every output, as JSON, and the Reals in `describe.outputs` order for
    /// the binary form.
    pub fn outputs(&mut self) -> Res<(Map<String, Value>, Vec<f64>)> {
        self.inst
            .get_real_into(&self.real_vrs, &mut self.real_buf)?;
        let mut map = Map::new();
        let mut flat = Vec::with_capacity(self.outputs.len());
        let mut k = 0;
        for o in &self.outputs {
            let (json, x) = match o.ty {
                ValueType::Real => {
                    let x = self.real_buf[k];
                    k += 1;
                    (serde_json::json!(x), x)
                }
                ValueType::Integer | ValueType::Enumeration => {
                    let i = self.inst.get_integer(&[o.vr])?[0];
                    (serde_json::json!(i), f64::from(i))
                }
                ValueType::Boolean => {
                    let b = self.inst.get_boolean(&[o.vr])?[0];
                    (serde_json::json!(b), f64::from(u8::from(b)))
                }
                ValueType::String => (
                    serde_json::json!(self.inst.get_string(&[o.vr])?[0]),
                    f64::NAN,
                ),
            };
            map.insert(o.name.clone(), json);
            flat.push(x);
        }
        Ok((map, flat))
    }

    /// `step`: by `h`, from the current communication point; the bridge's
    /// time is the running sum of the steps (as a master's would be).
    pub fn step(&mut self, h: f64, inputs: &Map<String, Value>) -> Res<(StepReply, Vec<f64>)> {
        self.logged(|s| {
            if s.terminated {
                return Err(Failure::new(format!(
                    "the simulation has terminated at t = {}; `reset` to start again",
                    s.time
                )));
            }
            if !(h.is_finite() && h > 0.0) {
                return Err(Failure::new(format!(
                    "the step size must be positive and finite, got {h}"
                )));
            }
            for n in inputs.keys() {
                let var = s.fmu.description().variable(n);
                if var.is_none_or(|v| v.causality != Causality::Input) {
                    return Err(Failure::new(format!("`{n}` is not an input of the FMU")));
                }
            }
            s.ensure_initialized()?;
            for (n, v) in inputs {
                s.set_one(n, v)?;
            }
            let status = match s.inst.do_step(s.time, h, false)? {
                fmi_import::StepStatus::Ok => StepStatus::Ok,
                fmi_import::StepStatus::Warning => StepStatus::Warning,
                fmi_import::StepStatus::Discard => StepStatus::Discard,
                fmi_import::StepStatus::Pending => {
                    return Err(Failure::new(
                        "the FMU returned fmi2Pending; asynchronous FMUs are not served",
                    ))
                }
            };
            if status == StepStatus::Discard {
                s.terminated = s.inst.terminated().unwrap_or(false);
                s.time = s.inst.last_successful_time().unwrap_or(s.time);
            } else {
                s.time += h;
            }
            let (outputs, flat) = s.outputs()?;
            Ok((
                StepReply {
                    time: s.time,
                    status,
                    terminated: s.terminated,
                    outputs,
                },
                flat,
            ))
        })
    }

    /// Step size for a `step` request (exactly one of `h` and `until`).
    pub fn step_size(&self, h: Option<f64>, until: Option<f64>) -> Res<f64> {
        match (h, until) {
            (Some(h), None) => Ok(h),
            (None, Some(t)) => Ok(t - self.time),
            _ => Err(Failure::new(
                "a step request needs exactly one of `h` and `until`",
            )),
        }
    }

    /// `reset`: fmi2Reset, the user's values forgotten, time 0.
    pub fn reset(&mut self) -> Res<()> {
        self.logged(|s| {
            s.inst.reset()?;
            s.initialized = false;
            s.terminated = false;
            s.time = 0.0;
            s.sets.clear();
            Ok(())
        })
    }

    pub fn save_state(&mut self) -> Res<(u64, f64)> {
        self.logged(|s| {
            s.ensure_initialized()?;
            let bytes = s.inst.serialize_state()?;
            let id = s.next_state;
            s.next_state += 1;
            s.states
                .insert(id, (s.time, s.initialized, s.terminated, bytes));
            Ok((id, s.time))
        })
    }

    pub fn restore_state(&mut self, id: u64) -> Res<f64> {
        self.logged(|s| {
            let (time, init, term, bytes) = s
                .states
                .get(&id)
                .cloned()
                .ok_or_else(|| Failure::new(format!("no saved state with id {id}")))?;
            s.ensure_initialized()?;
            s.inst.deserialize_state(&bytes)?;
            (s.time, s.initialized, s.terminated) = (time, init, term);
            Ok(time)
        })
    }

    /// Ends the instance cleanly (fmi2Terminate if it was running; the
    /// instance is freed when `self` drops).
    pub fn terminate(&mut self) {
        if self.initialized {
            let _ = self.inst.terminate();
        }
    }
}
