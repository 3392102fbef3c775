//! One proxy instance: a Zenoh session, the served instance's description,
//! the claim that makes this proxy its one driver, and every FMI call as a
//! request to the bridge.
//!
//! The proxy keeps the FMI state machine itself (a call FMI forbids is
//! refused without a round trip) and the outputs of the last step or
//! initialisation, so that the tool's fmi2Get of outputs after fmi2DoStep
//! costs nothing; any set, reset or restore forgets them.
//!
//! Timeouts: `fmi2Instantiate` waits `connect_timeout_s` for the bridge;
//! every other call `timeout_s` (fmi2DoStep: plus its step size, since a
//! hardware run keeps wall-clock pace). A bridge that is gone answers no
//! query, which Zenoh reports at once; a link that went silent is noticed
//! at the timeout (or when Zenoh's lease of 10 s expires, if that is
//! sooner). fmi2FreeInstance tidies up (terminate, free states, release
//! the claim) with at most [`CLEANUP_TIMEOUT`] per request and stops at
//! the first that fails.

use crate::logger::Logger;
use serde_json::{Map, Value};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};
use wheelbot_bridge_protocol::client::{raw_query, Error as ClientError};
use wheelbot_bridge_protocol::keys::Keys;
use wheelbot_bridge_protocol::protocol::{
    decode_bin, encode_bin_step, ClaimReply, Description, DriverRef, ErrorKind, InitRequest,
    ReleaseRequest, StateRef, StepReply, StepStatus,
};
use wheelbot_bridge_protocol::proxy::{ProxySettings, SETTINGS_FILE, ZENOH_CONFIG_FILE};
use zenoh::{Session, Wait};

/// The most each tidying-up request of fmi2FreeInstance waits.
pub const CLEANUP_TIMEOUT: Duration = Duration::from_secs(2);

/// The FMI 2.0 Co-Simulation states the proxy tracks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    Instantiated,
    InitializationMode,
    StepComplete,
    /// After fmi2Discard.
    StepFailed,
    Terminated,
    /// After the proxy answered fmi2Error: only reset, restoring a state,
    /// getters and freeing.
    Error,
}

/// The four types of fmi2Get/fmi2Set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Kind {
    Real,
    Integer,
    Boolean,
    String,
}

impl Kind {
    fn of(ty: &str) -> Option<Kind> {
        Some(match ty {
            "Real" => Kind::Real,
            "Integer" | "Enumeration" => Kind::Integer,
            "Boolean" => Kind::Boolean,
            "String" => Kind::String,
            _ => return None,
        })
    }
}

/// A value for or from the bridge.
#[derive(Debug, Clone, PartialEq)]
pub enum Val {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(String),
}

impl Val {
    fn json(&self) -> Value {
        match self {
            Val::Real(x) => serde_json::json!(x),
            Val::Integer(i) => serde_json::json!(i),
            Val::Boolean(b) => serde_json::json!(b),
            Val::String(s) => serde_json::json!(s),
        }
    }

    fn from_json(kind: Kind, v: &Value) -> Option<Val> {
        Some(match kind {
            Kind::Real => Val::Real(v.as_f64()?),
            Kind::Integer => Val::Integer(i32::try_from(v.as_i64()?).ok()?),
            Kind::Boolean => Val::Boolean(v.as_bool()?),
            Kind::String => Val::String(v.as_str()?.to_string()),
        })
    }

    /// From the binary form's f64 (Integers and Booleans are exact there).
    fn from_flat(kind: Kind, x: f64) -> Option<Val> {
        Some(match kind {
            Kind::Real => Val::Real(x),
            Kind::Integer => Val::Integer(x as i32),
            Kind::Boolean => Val::Boolean(x != 0.0),
            Kind::String => return None,
        })
    }
}

/// A saved FMU state: the bridge holds it; the proxy's handle knows its id
/// and the bridge run that holds it.
#[derive(Debug, Clone, PartialEq)]
pub struct StateHandle {
    pub id: u64,
    /// The bridge run's token (`StateRef::run`), as 16 bytes.
    pub run: [u8; 16],
    pub time: f64,
    pub mode: Mode,
    pub terminated: bool,
    /// The status of the last step before the state was saved (what
    /// fmi2GetStatus(fmi2DoStepStatus) answers after it is restored).
    pub last_status: StepStatus,
    /// Freeing the handle frees the bridge's state, unless it was
    /// serialised (the bytes refer to it, and may be deserialised later).
    pub owned: bool,
}

/// Version 2: the bridge run and a checksum (version 1 named neither, so a
/// reference kept across a bridge restart restored another state).
const STATE_MAGIC: &[u8; 8] = b"WBPXST02";
/// magic, run, id, time, mode, terminated, last status, checksum.
pub const SERIALIZED_STATE_LEN: usize = 8 + 16 + 8 + 8 + 3 + 8;

/// FNV-1a, 64 bits: enough to tell a damaged reference from a real one
/// (it guards against accidents, not forgers).
fn checksum(b: &[u8]) -> u64 {
    b.iter().fold(0xcbf2_9ce4_8422_2325, |h, &x| {
        (h ^ u64::from(x)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// A run token (32 hex digits) as bytes; anything else as zeros, which no
/// bridge run has.
pub fn run_bytes(run: &str) -> [u8; 16] {
    let mut out = [0u8; 16];
    if run.len() == 32 {
        for (i, o) in out.iter_mut().enumerate() {
            match u8::from_str_radix(&run[2 * i..2 * i + 2], 16) {
                Ok(x) => *o = x,
                Err(_) => return [0; 16],
            }
        }
    }
    out
}

pub fn run_text(run: &[u8; 16]) -> String {
    run.iter().map(|b| format!("{b:02x}")).collect()
}

fn mode_code(m: Mode) -> u8 {
    match m {
        Mode::StepFailed => 1,
        Mode::Terminated => 2,
        _ => 0,
    }
}

fn status_code(s: StepStatus) -> u8 {
    match s {
        StepStatus::Ok => 0,
        StepStatus::Warning => 1,
        StepStatus::Discard => 2,
    }
}

impl StateHandle {
    pub fn serialize(&self) -> Vec<u8> {
        let mut b = Vec::with_capacity(SERIALIZED_STATE_LEN);
        b.extend_from_slice(STATE_MAGIC);
        b.extend_from_slice(&self.run);
        b.extend_from_slice(&self.id.to_le_bytes());
        b.extend_from_slice(&self.time.to_le_bytes());
        b.push(mode_code(self.mode));
        b.push(u8::from(self.terminated));
        b.push(status_code(self.last_status));
        let sum = checksum(&b);
        b.extend_from_slice(&sum.to_le_bytes());
        b
    }

    pub fn deserialize(b: &[u8]) -> Result<StateHandle, String> {
        if b.len() != SERIALIZED_STATE_LEN || &b[..8] != STATE_MAGIC {
            return Err(format!(
                "not a serialized state of this wheelbot proxy FMU ({} bytes; a state is {} \
                 bytes starting with {:?})",
                b.len(),
                SERIALIZED_STATE_LEN,
                String::from_utf8_lossy(STATE_MAGIC)
            ));
        }
        let body = SERIALIZED_STATE_LEN - 8;
        let u = |i: usize| u64::from_le_bytes(b[i..i + 8].try_into().expect("8"));
        if checksum(&b[..body]) != u(body) {
            return Err("the serialized state is damaged (its checksum does not match)".into());
        }
        let mode = match b[40] {
            0 => Mode::StepComplete,
            1 => Mode::StepFailed,
            2 => Mode::Terminated,
            m => return Err(format!("the serialized state has an unknown mode {m}")),
        };
        let last_status = match b[42] {
            0 => StepStatus::Ok,
            1 => StepStatus::Warning,
            2 => StepStatus::Discard,
            s => return Err(format!("the serialized state has an unknown status {s}")),
        };
        Ok(StateHandle {
            run: b[8..24].try_into().expect("16"),
            id: u(24),
            time: f64::from_bits(u(32)),
            mode,
            terminated: b[41] != 0,
            last_status,
            owned: false,
        })
    }
}

/// What the tool asked of fmi2SetupExperiment.
#[derive(Debug, Clone, Default)]
struct Experiment {
    tolerance: Option<f64>,
    start: f64,
    stop: Option<f64>,
}

/// A failed call: what to log; the call answers fmi2Error. `lost`: the
/// served instance is not where the proxy believes it is: no valid reply
/// came (a timeout, a bridge that went away, a garbled reply), or the
/// bridge said the FMU failed (fmi2Error, fmi2Fatal) or that this proxy's
/// claim is gone (a bridge restarted, another driver). Otherwise the
/// bridge refused the request and nothing changed.
#[derive(Debug, Clone, PartialEq)]
pub struct Fail {
    pub msg: String,
    pub lost: bool,
}

impl From<String> for Fail {
    fn from(msg: String) -> Fail {
        Fail { msg, lost: false }
    }
}

impl From<&str> for Fail {
    fn from(msg: &str) -> Fail {
        Fail::from(msg.to_string())
    }
}

fn lost(msg: String) -> Fail {
    Fail { msg, lost: true }
}

pub type Res<T> = Result<T, Fail>;

static NEXT_DRIVER: AtomicU64 = AtomicU64::new(1);

pub struct Proxy {
    pub logger: Logger,
    session: Session,
    keys: Keys,
    settings: ProxySettings,
    timeout: Duration,
    driver: String,
    /// The key of this proxy's claim (its release needs it).
    claim_key: Option<String>,
    _token: zenoh::liveliness::LivelinessToken,
    /// The served FMU's GUID (checked again when the proxy claims anew).
    guid: String,
    /// The bridge run this proxy last heard of (its states carry it).
    run: String,
    pub mode: Mode,
    experiment: Experiment,
    time: f64,
    terminated: bool,
    /// The status of the last step (fmi2GetStatus(fmi2DoStepStatus)).
    last_status: StepStatus,
    /// (kind, value reference) → variable name (the first of aliases).
    names: HashMap<(Kind, u32), String>,
    /// (kind, value reference) → position in `describe.outputs`.
    output_pos: HashMap<(Kind, u32), usize>,
    output_kinds: Vec<Kind>,
    output_names: Vec<String>,
    /// The outputs of the last step or initialisation, in
    /// `describe.outputs` order; None when a set, reset or restore may
    /// have changed them.
    cache: Option<Vec<Val>>,
    /// Strings returned by fmi2GetString, valid until the next call (FMI).
    pub strings: Vec<std::ffi::CString>,
    /// States this proxy saved and still owns (freed at fmi2FreeInstance).
    pub owned_states: Vec<u64>,
}

/// `fmuResourceLocation` (a file URI) as a path.
pub fn resource_dir(uri: &str) -> Res<PathBuf> {
    let rest = uri
        .strip_prefix("file://localhost")
        .or_else(|| uri.strip_prefix("file://"))
        .or_else(|| uri.strip_prefix("file:"))
        .ok_or_else(|| format!("fmuResourceLocation `{uri}` is not a file URI"))?;
    let b = rest.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let hex = |c: u8| (c as char).to_digit(16);
        if b[i] == b'%' && i + 2 < b.len() {
            if let (Some(h), Some(l)) = (hex(b[i + 1]), hex(b[i + 2])) {
                out.push((h * 16 + l) as u8);
                i += 3;
                continue;
            }
        }
        out.push(b[i]);
        i += 1;
    }
    use std::os::unix::ffi::OsStringExt;
    Ok(PathBuf::from(std::ffi::OsString::from_vec(out)))
}

fn client_error(what: &str, e: ClientError) -> Fail {
    match e {
        ClientError::Remote { error, log, kind } => {
            let msg = if log.is_empty() {
                format!("{what}: {error}")
            } else {
                format!("{what}: {error} (FMU log: {})", log.join("; "))
            };
            Fail {
                msg,
                lost: kind != ErrorKind::Refused,
            }
        }
        ClientError::Transport(t) => lost(format!("{what}: {t}")),
        ClientError::Protocol(p) => lost(format!("{what}: bad reply: {p}")),
    }
}

impl Proxy {
    /// fmi2Instantiate: settings from the resources, the session, the
    /// bridge's `describe` (within the connect timeout), the GUID check,
    /// the claim, and a reset of the served instance (a fresh instance, as
    /// fmi2Instantiate promises).
    pub fn connect(logger: Logger, guid: &str, resources: &Path) -> Result<Proxy, String> {
        let read = |f: &str| {
            let p = resources.join(f);
            std::fs::read_to_string(&p).map_err(|e| format!("cannot read {}: {e}", p.display()))
        };
        let settings: ProxySettings = serde_json::from_str(&read(SETTINGS_FILE)?)
            .map_err(|e| format!("resources/{SETTINGS_FILE}: {e}"))?;
        settings
            .check()
            .map_err(|e| format!("resources/{SETTINGS_FILE}: {e}"))?;
        let config = zenoh::Config::from_json5(&read(ZENOH_CONFIG_FILE)?)
            .map_err(|e| format!("resources/{ZENOH_CONFIG_FILE}: {e}"))?;
        let endpoints = config
            .get_json("connect/endpoints")
            .unwrap_or_else(|_| "[]".into());
        let session = zenoh::open(config)
            .wait()
            .map_err(|e| format!("cannot open a Zenoh session to {endpoints}: {e}"))?;
        let keys = Keys::new(settings.key.clone());
        let connect_timeout = Duration::from_secs_f64(settings.connect_timeout_s);
        let deadline = Instant::now() + connect_timeout;
        let describe = match describe(&session, &keys, guid, deadline) {
            Ok(d) => d,
            Err(e) => {
                let _ = session.close().wait();
                return Err(format!("{e} (Zenoh endpoints {endpoints})"));
            }
        };
        let driver = format!(
            "proxy-{}-{}-{}",
            session.zid(),
            std::process::id(),
            NEXT_DRIVER.fetch_add(1, Ordering::Relaxed)
        );
        let token = session
            .liveliness()
            .declare_token(keys.driver(&driver))
            .wait()
            .map_err(|e| format!("zenoh: {e}"))?;
        let timeout = Duration::from_secs_f64(settings.timeout_s);
        let mut names = HashMap::new();
        let mut kinds = HashMap::new();
        for v in &describe.variables {
            if let Some(k) = Kind::of(&v.ty) {
                names
                    .entry((k, v.value_reference))
                    .or_insert_with(|| v.name.clone());
                kinds.insert(v.name.clone(), k);
            }
        }
        let mut output_pos = HashMap::new();
        let mut output_kinds = Vec::new();
        for (i, n) in describe.outputs.iter().enumerate() {
            let v = describe.variables.iter().find(|v| &v.name == n);
            let k = kinds.get(n).copied().unwrap_or(Kind::String);
            if let Some(v) = v {
                output_pos.entry((k, v.value_reference)).or_insert(i);
            }
            output_kinds.push(k);
        }
        let mut p = Proxy {
            logger,
            session,
            keys,
            settings,
            timeout,
            driver,
            claim_key: None,
            _token: token,
            guid: guid.to_string(),
            run: describe.run.clone(),
            mode: Mode::Instantiated,
            experiment: Experiment::default(),
            time: 0.0,
            terminated: false,
            last_status: StepStatus::Ok,
            names,
            output_pos,
            output_kinds,
            output_names: describe.outputs.clone(),
            cache: None,
            strings: Vec::new(),
            owned_states: Vec::new(),
        };
        if let Err(e) = p.claim(deadline) {
            p.close_session();
            return Err(e.msg);
        }
        if let Err(e) = p.request(&p.keys.reset(), None, timeout) {
            p.close();
            return Err(format!("resetting the served instance: {}", e.msg));
        }
        Ok(p)
    }

    /// Claims the served instance; the bridge may not have seen the token
    /// yet, so a refusal for that reason is tried again until `deadline`.
    fn claim(&mut self, deadline: Instant) -> Res<()> {
        let req = serde_json::to_vec(&DriverRef {
            driver: self.driver.clone(),
        })
        .expect("json");
        loop {
            match raw_query(
                &self.session,
                &self.keys.claim(),
                Some(req.clone()),
                self.timeout,
            ) {
                Ok(b) => {
                    let r: ClaimReply = serde_json::from_slice(&b)
                        .map_err(|e| lost(format!("claim: bad reply: {e}")))?;
                    // A driver that claims again keeps the key it has.
                    if r.key.is_some() {
                        self.claim_key = r.key;
                    }
                    return Ok(());
                }
                Err(ClientError::Remote { error, .. })
                    if error.contains("not seen yet") && Instant::now() < deadline =>
                {
                    std::thread::sleep(Duration::from_millis(20));
                }
                Err(e) => return Err(client_error(&format!("claiming {}", self.keys.prefix), e)),
            }
        }
    }

    fn close_session(self) {
        let _ = self.session.close().wait();
    }

    /// The outputs in `describe` order.
    pub fn output_names(&self) -> Vec<String> {
        self.output_names.clone()
    }

    pub fn key(&self) -> &str {
        &self.settings.key
    }

    /// A request as this proxy's driver; its reply's bytes.
    fn request(&self, key: &str, payload: Option<Vec<u8>>, timeout: Duration) -> Res<Vec<u8>> {
        self.request_raw(key, payload, timeout)
            .map_err(|e| client_error(key.rsplit('/').next().unwrap_or(key), e))
    }

    fn request_raw(
        &self,
        key: &str,
        payload: Option<Vec<u8>>,
        timeout: Duration,
    ) -> Result<Vec<u8>, ClientError> {
        let selector = format!("{key}?driver={}", self.driver);
        raw_query(&self.session, &selector, payload, timeout)
    }

    fn request_bin(&self, key: &str, payload: Vec<u8>, timeout: Duration) -> Res<Vec<u8>> {
        let selector = format!("{key}?format=bin;driver={}", self.driver);
        raw_query(&self.session, &selector, Some(payload), timeout)
            .map_err(|e| client_error(key.rsplit('/').next().unwrap_or(key), e))
    }

    pub fn name_of(&self, kind: Kind, vr: u32) -> Res<&str> {
        self.names
            .get(&(kind, vr))
            .map(String::as_str)
            .ok_or_else(|| {
                format!("value reference {vr} is not a {kind:?} variable of this FMU").into()
            })
    }

    /// fmi2Set*: all values in one `set` request (all or nothing).
    pub fn set(&mut self, kind: Kind, vrs: &[u32], values: Vec<Val>) -> Res<()> {
        let mut m = Map::new();
        for (vr, v) in vrs.iter().zip(values) {
            if let Val::Real(x) = v {
                if !x.is_finite() {
                    return Err(format!(
                        "{x} for `{}`: only finite Reals cross the bridge",
                        self.name_of(kind, *vr)?
                    )
                    .into());
                }
            }
            let name = self.name_of(kind, *vr)?.to_string();
            m.insert(name, v.json());
        }
        if m.is_empty() {
            return Ok(());
        }
        self.cache = None;
        let body = serde_json::to_vec(&m).expect("json");
        self.request(&self.keys.set(), Some(body), self.timeout)?;
        Ok(())
    }

    /// fmi2Get*: outputs from the last step's reply, anything else from
    /// the bridge (one request for all of them).
    pub fn get(&mut self, kind: Kind, vrs: &[u32]) -> Res<Vec<Val>> {
        let mut out: Vec<Option<Val>> = vec![None; vrs.len()];
        let mut missing = Vec::new();
        for (i, vr) in vrs.iter().enumerate() {
            let name = self.name_of(kind, *vr)?;
            let cached = self
                .cache
                .as_ref()
                .zip(self.output_pos.get(&(kind, *vr)))
                .map(|(c, &pos)| c[pos].clone());
            match cached {
                Some(v) => out[i] = Some(v),
                None => missing.push((i, name.to_string())),
            }
        }
        if !missing.is_empty() {
            let names: Vec<&str> = missing.iter().map(|(_, n)| n.as_str()).collect();
            let body = serde_json::to_vec(&names).expect("json");
            let b = self.request(&self.keys.get(), Some(body), self.timeout)?;
            let m: Map<String, Value> =
                serde_json::from_slice(&b).map_err(|e| lost(format!("get: bad reply: {e}")))?;
            for (i, n) in missing {
                let v = m
                    .get(&n)
                    .and_then(|v| Val::from_json(kind, v))
                    .ok_or_else(|| {
                        lost(format!("get: no {kind:?} value for `{n}` in the reply"))
                    })?;
                out[i] = Some(v);
            }
        }
        Ok(out.into_iter().map(|v| v.expect("filled")).collect())
    }

    fn cache_flat(&mut self, flat: &[f64]) {
        if flat.len() != self.output_kinds.len() || self.output_kinds.contains(&Kind::String) {
            // String outputs are not in the binary form: ask for them.
            self.cache = None;
            return;
        }
        self.cache = self
            .output_kinds
            .iter()
            .zip(flat)
            .map(|(&k, &x)| Val::from_flat(k, x))
            .collect();
    }

    fn cache_json(&mut self, outputs: &Map<String, Value>, names: &[String]) {
        self.cache = names
            .iter()
            .zip(&self.output_kinds)
            .map(|(n, &k)| outputs.get(n).and_then(|v| Val::from_json(k, v)))
            .collect();
    }

    pub fn setup_experiment(&mut self, tolerance: Option<f64>, start: f64, stop: Option<f64>) {
        self.experiment = Experiment {
            tolerance,
            start,
            stop,
        };
    }

    /// fmi2ExitInitializationMode: the bridge initialises the instance with
    /// the experiment and the values set so far.
    pub fn initialize(&mut self, output_names: &[String]) -> Res<()> {
        let req = InitRequest {
            start_time: Some(self.experiment.start),
            stop_time: self.experiment.stop,
            tolerance: self.experiment.tolerance,
        };
        let body = serde_json::to_vec(&req).expect("json");
        if self.logger.debug {
            let b = self.request(&self.keys.init(), Some(body), self.timeout)?;
            let r: StepReply =
                serde_json::from_slice(&b).map_err(|e| lost(format!("init: {e}")))?;
            self.log_remote(&r.log);
            self.cache_json(&r.outputs, output_names);
            self.time = r.time;
        } else {
            let b = self.request_bin(&self.keys.init(), body, self.timeout)?;
            let (time, _, _, flat) = decode_bin(&b).map_err(|e| lost(format!("init: {e}")))?;
            self.cache_flat(&flat);
            self.time = time;
        }
        self.terminated = false;
        Ok(())
    }

    fn log_remote(&self, log: &[String]) {
        for l in log {
            self.logger.remote(l);
        }
    }

    /// fmi2DoStep from the tool's current communication point, as it is.
    pub fn do_step(&mut self, current: f64, h: f64, output_names: &[String]) -> Res<StepStatus> {
        let timeout = self.timeout + Duration::from_secs_f64(h.clamp(0.0, 86_400.0));
        self.cache = None;
        let (time, status, terminated) = if self.logger.debug {
            let req = serde_json::json!({"h": h, "current_time": current});
            let body = serde_json::to_vec(&req).map_err(|e| format!("step: {e}"))?;
            let b = self.request(&self.keys.step(), Some(body), timeout)?;
            let r: StepReply =
                serde_json::from_slice(&b).map_err(|e| lost(format!("step: {e}")))?;
            self.log_remote(&r.log);
            self.cache_json(&r.outputs, output_names);
            (r.time, r.status, r.terminated)
        } else {
            let b = self.request_bin(
                &self.keys.step(),
                encode_bin_step(Some(current), h),
                timeout,
            )?;
            let (time, status, terminated, flat) =
                decode_bin(&b).map_err(|e| lost(format!("step: {e}")))?;
            self.cache_flat(&flat);
            (time, status, terminated)
        };
        self.time = time;
        self.terminated = terminated;
        self.last_status = status;
        Ok(status)
    }

    /// The status of the last step (OK before any).
    pub fn last_status(&self) -> StepStatus {
        self.last_status
    }

    pub fn time(&self) -> f64 {
        self.time
    }

    pub fn terminated(&self) -> bool {
        self.terminated
    }

    pub fn terminate(&mut self) -> Res<()> {
        self.request(&self.keys.terminate(), None, self.timeout)?;
        Ok(())
    }

    /// fmi2Reset. A bridge that restarted since this proxy claimed its
    /// instance (or that dropped the claim when the link was down) answers
    /// that the claim is gone: the proxy then checks what it serves
    /// (`describe`: the GUID), claims it again and resets, so that fmi2Reset
    /// is the way back after any failure.
    pub fn reset(&mut self) -> Res<()> {
        self.cache = None;
        match self.request_raw(&self.keys.reset(), None, self.timeout) {
            Ok(_) => {}
            Err(ClientError::Remote {
                kind: ErrorKind::NoClaim,
                ..
            }) => {
                self.reclaim()?;
                self.request(&self.keys.reset(), None, self.timeout)?;
            }
            Err(e) => return Err(client_error("reset", e)),
        }
        self.time = 0.0;
        self.terminated = false;
        self.last_status = StepStatus::Ok;
        self.experiment = Experiment::default();
        Ok(())
    }

    /// The served instance again after its claim was lost: the same FMU
    /// (GUID), this bridge run's token, the claim. The states this proxy
    /// owned were the old run's (a restarted bridge holds none of them).
    fn reclaim(&mut self) -> Res<()> {
        let deadline = Instant::now() + Duration::from_secs_f64(self.settings.connect_timeout_s);
        let d = describe(&self.session, &self.keys, &self.guid, deadline).map_err(lost)?;
        if d.run != self.run {
            self.owned_states.clear();
        }
        self.run = d.run;
        self.claim_key = None;
        self.claim(deadline)
    }

    /// The bridge run this proxy last heard of.
    pub fn run(&self) -> &str {
        &self.run
    }

    /// fmi2GetFMUstate: the bridge saves the state and keeps it.
    pub fn save_state(&mut self) -> Res<StateHandle> {
        let b = self.request(&self.keys.state_save(), None, self.timeout)?;
        let r: StateRef = serde_json::from_slice(&b).map_err(|e| lost(format!("save: {e}")))?;
        if let Some(run) = &r.run {
            self.run = run.clone();
        }
        self.owned_states.push(r.id);
        // The bridge saves only an initialised instance; a proxy in its
        // error state (a lost reply) saved what the bridge holds, a run.
        let mode = match self.mode {
            Mode::StepFailed | Mode::Terminated => self.mode,
            _ => Mode::StepComplete,
        };
        Ok(StateHandle {
            id: r.id,
            run: run_bytes(&self.run),
            time: r.time.unwrap_or(self.time),
            mode,
            terminated: self.terminated,
            last_status: self.last_status,
            owned: true,
        })
    }

    fn state_ref(&self, id: u64, run: &[u8; 16]) -> Vec<u8> {
        serde_json::to_vec(&StateRef {
            id,
            time: None,
            run: Some(run_text(run)),
        })
        .expect("json")
    }

    pub fn restore_state(&mut self, s: &StateHandle) -> Res<()> {
        self.cache = None;
        let body = self.state_ref(s.id, &s.run);
        let b = self.request(&self.keys.state_restore(), Some(body), self.timeout)?;
        let r: StateRef = serde_json::from_slice(&b).map_err(|e| lost(format!("restore: {e}")))?;
        self.time = r.time.unwrap_or(s.time);
        self.terminated = s.terminated;
        self.last_status = s.last_status;
        Ok(())
    }

    /// fmi2FreeFMUstate of a handle that owns its bridge state.
    pub fn drop_state(&mut self, id: u64) -> Res<()> {
        self.owned_states.retain(|&x| x != id);
        let body = self.state_ref(id, &run_bytes(&self.run));
        self.request(&self.keys.state_drop(), Some(body), self.timeout)?;
        Ok(())
    }

    /// A serialised handle refers to its bridge state: the proxy no longer
    /// frees it on its own.
    pub fn disown_state(&mut self, id: u64) {
        self.owned_states.retain(|&x| x != id);
    }

    /// fmi2FreeInstance: terminate a running served instance (a hardware
    /// run idles its driver), free the states this proxy owns, release the
    /// claim, close the session. Bounded: see [`CLEANUP_TIMEOUT`].
    pub fn close(mut self) {
        let t = CLEANUP_TIMEOUT.min(self.timeout);
        let running = matches!(
            self.mode,
            Mode::InitializationMode | Mode::StepComplete | Mode::StepFailed
        );
        let mut ok = true;
        if running {
            ok = self.request(&self.keys.terminate(), None, t).is_ok();
        }
        for id in std::mem::take(&mut self.owned_states) {
            if !ok {
                break;
            }
            let body = self.state_ref(id, &run_bytes(&self.run));
            ok = self.request(&self.keys.state_drop(), Some(body), t).is_ok();
        }
        if let (true, Some(key)) = (ok, self.claim_key.take()) {
            let body = serde_json::to_vec(&ReleaseRequest {
                driver: self.driver.clone(),
                key,
            })
            .expect("json");
            let _ = self.request_raw(&self.keys.release(), Some(body), t);
        }
        let _ = self.session.close().wait();
    }
}

/// The bridge's `describe`, tried until `deadline`, for an FMU with this
/// GUID.
fn describe(
    session: &Session,
    keys: &Keys,
    guid: &str,
    deadline: Instant,
) -> Result<Description, String> {
    let t0 = Instant::now();
    let d = loop {
        let left = deadline.saturating_duration_since(Instant::now());
        let attempt = left
            .min(Duration::from_millis(500))
            .max(Duration::from_millis(50));
        match raw_query(session, &keys.describe(), None, attempt) {
            Ok(b) => match serde_json::from_slice::<Description>(&b) {
                Ok(d) => break d,
                Err(e) => return Err(format!("{}: bad reply: {e}", keys.describe())),
            },
            Err(e) if Instant::now() >= deadline => {
                return Err(format!(
                    "no bridge answers {} within {:?}: {}",
                    keys.describe(),
                    t0.elapsed(),
                    client_error("describe", e).msg
                ));
            }
            Err(_) => std::thread::sleep(Duration::from_millis(50)),
        }
    };
    if d.guid != guid {
        return Err(format!(
            "{} serves an FMU with GUID {}, this proxy was made for {guid}: make the proxy \
             again (wheelbot proxy-fmu)",
            keys.prefix, d.guid
        ));
    }
    Ok(d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resource_locations_are_file_uris_percent_decoded() {
        let p = |u: &str| resource_dir(u).unwrap();
        assert_eq!(
            p("file:///tmp/a%20b/resources"),
            PathBuf::from("/tmp/a b/resources")
        );
        assert_eq!(p("file:/tmp/x"), PathBuf::from("/tmp/x"));
        assert_eq!(p("file://localhost/tmp/x"), PathBuf::from("/tmp/x"));
        // A stray % is kept as it is.
        assert_eq!(p("file:///tmp/100%"), PathBuf::from("/tmp/100%"));
        assert!(resource_dir("http://example.com/r").is_err());
    }

    #[test]
    fn serialized_states_round_trip_and_refuse_anything_else() {
        let h = StateHandle {
            id: 42,
            run: run_bytes("00112233445566778899aabbccddeeff"),
            time: 0.1 + 0.2,
            mode: Mode::StepFailed,
            terminated: true,
            last_status: StepStatus::Discard,
            owned: true,
        };
        let b = h.serialize();
        assert_eq!(b.len(), SERIALIZED_STATE_LEN);
        let back = StateHandle::deserialize(&b).unwrap();
        // A deserialised handle never frees the bridge's state by itself.
        assert_eq!(back, StateHandle { owned: false, ..h });
        assert_eq!(run_text(&back.run), "00112233445566778899aabbccddeeff");
        assert!(StateHandle::deserialize(&b[1..]).is_err());
        // Every flipped bit is noticed: the magic, the run, the id, the
        // time, the flags and the checksum itself.
        for i in 0..b.len() {
            for bit in 0..8 {
                let mut other = b.clone();
                other[i] ^= 1 << bit;
                assert!(
                    StateHandle::deserialize(&other).is_err(),
                    "byte {i} bit {bit}"
                );
            }
        }
        assert_eq!(run_bytes("not a token"), [0; 16]);
    }
}
