//! The bridge proper: the key space on a Zenoh session, wired to one FMU
//! instance.
//!
//! Requests are served one at a time, in arrival order, under one lock:
//! FMI asks that an instance be called by one caller at a time, not from
//! one thread. When the instance is free, a request is served right in
//! Zenoh's callback (no hand-over to another thread: waking a thread costs
//! more than a whole step on a loaded machine). When it is busy (a long
//! step, a real-time step, another client's request), the callback only
//! queues the request for the bridge's own thread and returns, so Zenoh's
//! threads are never held waiting; once anything is queued, later requests
//! queue behind it, which keeps the arrival order. Publications use
//! congestion control `Drop`: a slow or stalled subscriber loses samples,
//! it never stalls stepping.

use crate::keys::Keys;
use crate::protocol::{
    decode_bin_step, encode_bin, parse_strict, valid_driver_id, ClaimReply, DriverRef, ErrorKind,
    ErrorReply, InitRequest, ReleaseRequest, StateListRequest, StateRef, Status, StepReply,
    StepRequest,
};
use crate::served::{Failure, Limits, Res, Served};
use fmi_import::Fmu;
use serde_json::{Map, Value};
use std::collections::HashSet;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use zenoh::bytes::Encoding;
use zenoh::qos::CongestionControl;
use zenoh::query::Query;
use zenoh::sample::{Sample, SampleKind};
use zenoh::{Config, Session, Wait};

/// The largest request payload the bridge reads; a larger one gets an
/// error reply without being parsed. The biggest legitimate request, a
/// `set` of every variable, is a few kilobytes.
pub const MAX_REQUEST_BYTES: usize = 1 << 20;

/// What Zenoh itself reassembles at most from one message on the default
/// config's links (its own default is 1 GiB); past it a message is dropped
/// before it takes memory. Above [`MAX_REQUEST_BYTES`] so that a request
/// that is merely too large still gets its error reply.
pub const MAX_MESSAGE_BYTES: usize = 8 << 20;

/// What to serve, and how.
pub struct Options {
    pub fmu: PathBuf,
    pub prefix: String,
    pub instance: String,
    pub config: Config,
    /// Free-running real-time mode with this communication step (s).
    pub realtime: Option<f64>,
    /// Parameters and inputs applied before the first step.
    pub start_values: Map<String, Value>,
    /// A Python interpreter whose libpython to preload (pythonfmu FMUs
    /// expect it loaded before their binary).
    pub python: Option<PathBuf>,
    /// The state store's cap.
    pub limits: Limits,
}

impl Options {
    /// Serve `fmu` under `prefix` with `config`, stepped on request, with
    /// the default limits.
    pub fn new(fmu: impl Into<PathBuf>, prefix: &str, config: Config) -> Options {
        Options {
            fmu: fmu.into(),
            prefix: prefix.to_string(),
            instance: prefix.rsplit('/').next().unwrap_or(prefix).to_string(),
            config,
            realtime: None,
            start_values: Map::new(),
            python: None,
            limits: Limits::default(),
        }
    }
}

/// The embedded default: peer mode on loopback, no scouting, so one
/// machine needs nothing else running.
pub fn default_config(listen: &str) -> Result<Config, String> {
    let mut c = Config::default();
    let set = |c: &mut Config, k: &str, v: &str| {
        c.insert_json5(k, v)
            .map_err(|e| format!("zenoh config {k}: {e}"))
    };
    set(&mut c, "mode", "\"peer\"")?;
    set(&mut c, "listen/endpoints", &format!("[\"{listen}\"]"))?;
    set(&mut c, "scouting/multicast/enabled", "false")?;
    set(
        &mut c,
        "transport/link/rx/max_message_size",
        &MAX_MESSAGE_BYTES.to_string(),
    )?;
    Ok(c)
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Op {
    Step,
    Set,
    Get,
    Init,
    Terminate,
    Reset,
    Save,
    Restore,
    Drop,
    List,
    Claim,
    Release,
    Status,
}

impl Op {
    /// Changes the instance (or who drives it): answered only for the exact
    /// key, and only for the driver while the instance is claimed.
    fn mutates(self) -> bool {
        !matches!(self, Op::Get | Op::List | Op::Status)
    }

    /// May have a binary reply.
    fn has_bin(self) -> bool {
        matches!(self, Op::Step | Op::Init)
    }
}

enum Cmd {
    Query(Op, Query),
    Input(Sample),
    /// A driver's liveliness token appeared (true) or went away (false).
    Driver(String, bool),
    Shutdown,
}

/// How long a stopping bridge keeps answering once its queue is quiet,
/// before it leaves the network: requests that Zenoh delivers only now
/// (they waited behind a long step served in Zenoh's own callback) get
/// "the bridge is shutting down" rather than no reply at all.
pub const SHUTDOWN_GRACE: Duration = Duration::from_millis(200);

/// The selector parameters the bridge knows.
#[derive(Default)]
struct Params {
    bin: bool,
    driver: Option<String>,
}

fn shutting_down() -> Failure {
    Failure::of(ErrorKind::ShuttingDown, "the bridge is shutting down")
}

/// Refuses a selector parameter given twice (`format=json;format=bin`):
/// which one counts would be a guess.
fn no_repeats<'a>(keys: impl Iterator<Item = &'a str>) -> Res<()> {
    let mut seen = HashSet::new();
    for k in keys {
        if !seen.insert(k) {
            return Err(Failure::new(format!(
                "selector parameter `{k}` is given more than once"
            )));
        }
    }
    Ok(())
}

fn params(q: &Query) -> Res<Params> {
    let mut p = Params::default();
    no_repeats(q.parameters().iter().map(|(k, _)| k))?;
    for (k, v) in q.parameters().iter() {
        match k {
            "format" => match v {
                "json" => p.bin = false,
                "bin" => p.bin = true,
                other => {
                    return Err(Failure::new(format!(
                        "unknown format `{other}`: `json` (the default) or `bin`"
                    )))
                }
            },
            "driver" if valid_driver_id(v) => p.driver = Some(v.to_string()),
            "driver" => {
                return Err(Failure::new(format!(
                    "`{v}` is not a driver id (letters, digits, `-`, `_`; at most 64)"
                )))
            }
            // Zenoh's own parameters (`_anyke`, `_time`...).
            k if k.starts_with('_') => {}
            other => {
                return Err(Failure::new(format!(
                    "unknown selector parameter `{other}` (the bridge knows `format` and `driver`)"
                )))
            }
        }
    }
    Ok(p)
}

/// `describe` takes neither a payload nor parameters (Zenoh's own `_`
/// ones aside), like every other reading request.
fn describe_request(q: &Query) -> Res<()> {
    no_payload(q, "describe")?;
    no_repeats(q.parameters().iter().map(|(k, _)| k))?;
    match q.parameters().iter().find(|(k, _)| !k.starts_with('_')) {
        Some((k, _)) => Err(Failure::new(format!(
            "unknown selector parameter `{k}` (describe takes none)"
        ))),
        None => Ok(()),
    }
}

fn json_bytes(v: &impl serde::Serialize) -> Vec<u8> {
    serde_json::to_vec(v).expect("plain data serialises")
}

fn reply_json(q: &Query, key: &str, v: &impl serde::Serialize) {
    // A querier that went away is not our error: ignore.
    let _ = q
        .reply(key, json_bytes(v))
        .encoding(Encoding::APPLICATION_JSON)
        .wait();
}

fn reply_err(q: &Query, f: &Failure) {
    let e = ErrorReply {
        error: f.message.clone(),
        log: f.log.clone(),
        kind: f.kind,
    };
    let _ = q
        .reply_err(json_bytes(&e))
        .encoding(Encoding::APPLICATION_JSON)
        .wait();
}

/// The request's payload as bytes (empty if none), within the size limit.
fn payload(q: &Query) -> Res<Vec<u8>> {
    let Some(p) = q.payload() else {
        return Ok(Vec::new());
    };
    if p.len() > MAX_REQUEST_BYTES {
        return Err(Failure::new(format!(
            "the request is {} bytes; the bridge reads at most {MAX_REQUEST_BYTES}",
            p.len()
        )));
    }
    Ok(p.to_bytes().into_owned())
}

fn payload_json(q: &Query) -> Res<Option<Value>> {
    let b = payload(q)?;
    if b.is_empty() {
        return Ok(None);
    }
    parse_strict(&b)
        .map(Some)
        .map_err(|e| Failure::new(format!("malformed JSON payload: {e}")))
}

/// A request that is a JSON object, as `what` (serde would also take a
/// struct from an array, `[0.001]` for `{"h": 0.001}`: refused here).
fn parse<T: serde::de::DeserializeOwned>(v: Value, what: &str, form: &str) -> Res<T> {
    if !v.is_object() {
        return Err(Failure::new(format!(
            "a {what} request is a JSON object {form}, got {v}"
        )));
    }
    serde_json::from_value(v).map_err(|e| Failure::new(format!("bad {what} request: {e}")))
}

/// The payload of a request that takes an optional JSON object.
fn payload_object<T: serde::de::DeserializeOwned + Default>(
    q: &Query,
    what: &str,
    form: &str,
) -> Res<T> {
    match payload_json(q)? {
        None => Ok(T::default()),
        Some(v) => parse(v, what, form),
    }
}

/// The payload of a request that takes a JSON object.
fn payload_required<T: serde::de::DeserializeOwned>(q: &Query, what: &str, form: &str) -> Res<T> {
    match payload_json(q)? {
        None => Err(Failure::new(format!("a {what} request is {form}"))),
        Some(v) => parse(v, what, form),
    }
}

/// Refuses content for a request that takes none (it would be ignored,
/// hiding the client's mistake).
fn no_payload(q: &Query, what: &str) -> Res<()> {
    if q.payload().is_some_and(|p| !p.is_empty()) {
        return Err(Failure::new(format!(
            "`{what}` takes no payload (got {} bytes)",
            q.payload().map_or(0, |p| p.len())
        )));
    }
    Ok(())
}

struct Server {
    /// None once the bridge has shut down.
    served: Option<Served>,
    keys: Keys,
    session: Session,
    out: zenoh::pubsub::Publisher<'static>,
    out_bin: zenoh::pubsub::Publisher<'static>,
    out_bin_wanted: Arc<AtomicBool>,
    status: Status,
    default_step: f64,
    realtime: Option<f64>,
    /// Why free-running stopped (a failed real-time step), if it did.
    halted: Option<String>,
    /// The real-time schedule starts anew (after a reset or a restore).
    restart_clock: bool,
    /// The one driver, while the instance is claimed.
    driver: Option<String>,
    /// The key of that claim, which `release` needs.
    claim_key: Option<String>,
    /// Driver tokens alive now.
    drivers_alive: HashSet<String>,
}

impl Server {
    fn served(&mut self) -> Res<&mut Served> {
        self.served.as_mut().ok_or_else(shutting_down)
    }

    /// Publishes a step on `out` (the JSON already made for the reply, if
    /// any) and, while someone listens, on `out/bin`.
    fn publish(&mut self, reply: &StepReply, json: Option<Vec<u8>>, flat: &[f64]) {
        let json = json.unwrap_or_else(|| json_bytes(reply));
        let _ = self.out.put(json).wait();
        if self.out_bin_wanted.load(Ordering::Relaxed) {
            let b = encode_bin(reply.time, reply.status, reply.terminated, flat);
            let _ = self.out_bin.put(b).wait();
        }
    }

    /// One step, timed; not yet published (the requester's reply goes
    /// first, so publishing never adds to its latency).
    fn step(
        &mut self,
        from: Option<f64>,
        h: f64,
        inputs: &Map<String, Value>,
    ) -> Res<(StepReply, Vec<f64>)> {
        let t0 = Instant::now();
        let r = self.served()?.step(from, h, inputs);
        let us = t0.elapsed().as_secs_f64() * 1e6;
        self.status.max_step_us = self.status.max_step_us.max(us);
        if r.is_ok() {
            self.status.steps += 1;
        }
        r
    }

    /// (current time, h, inputs) of a step request.
    fn parse_step(&mut self, q: &Query, bin: bool) -> Res<(Option<f64>, f64, Map<String, Value>)> {
        if bin {
            let b = payload(q)?;
            if b.is_empty() {
                return Ok((None, self.default_step, Map::new()));
            }
            let (from, h) = decode_bin_step(&b).map_err(Failure::new)?;
            return Ok((from, h, Map::new()));
        }
        match payload_json(q)? {
            None => Ok((None, self.default_step, Map::new())),
            Some(Value::Number(n)) => Ok((None, n.as_f64().unwrap_or(f64::NAN), Map::new())),
            Some(v) => {
                let form = "{\"h\": ...} or {\"until\": ...}, or a bare number (h)";
                let r: StepRequest = parse(v, "step", form)?;
                let from = r.current_time;
                let served = self.served()?;
                let h = served.step_size(r.h, r.until, from.unwrap_or(served.time()))?;
                Ok((from, h, r.inputs))
            }
        }
    }

    /// Whether a request with these parameters may change the instance.
    /// A request that names a driver without the claim is told so with
    /// [`ErrorKind::NoClaim`]: the instance is no longer the one it drove.
    fn gate(&self, p: &Params) -> Res<()> {
        match (&self.driver, &p.driver) {
            (None, None) => Ok(()),
            (Some(h), Some(d)) if h == d => Ok(()),
            (Some(h), None) => Err(Failure::new(format!(
                "{} is driven by `{h}` (one driver per instance); others may watch: \
                 describe, get, state/list, @/status, out",
                self.keys.prefix
            ))),
            (Some(h), Some(d)) => Err(Failure::of(
                ErrorKind::NoClaim,
                format!(
                    "driver `{d}` holds no claim on {}: it is driven by `{h}` now",
                    self.keys.prefix
                ),
            )),
            (None, Some(d)) => Err(Failure::of(
                ErrorKind::NoClaim,
                format!(
                    "driver `{d}` holds no claim on {} (it was released, its liveliness token \
                     went away: a closed session or a dropped link, or the bridge restarted); \
                     claim again",
                    self.keys.prefix
                ),
            )),
        }
    }

    fn reply_step(
        &self,
        q: &Query,
        key: &str,
        bin: bool,
        reply: &StepReply,
        flat: &[f64],
    ) -> Option<Vec<u8>> {
        if bin {
            let b = encode_bin(reply.time, reply.status, reply.terminated, flat);
            let _ = q
                .reply(key, b)
                .encoding(Encoding::APPLICATION_OCTET_STREAM)
                .wait();
            None
        } else {
            let json = json_bytes(reply);
            let _ = q
                .reply(key, json.clone())
                .encoding(Encoding::APPLICATION_JSON)
                .wait();
            Some(json)
        }
    }

    fn handle(&mut self, op: Op, q: Query) {
        self.status.requests += 1;
        let mut publish = None;
        let r: Res<()> = (|| {
            let p = params(&q)?;
            if p.bin && !op.has_bin() {
                return Err(Failure::new(
                    "the binary form (`format=bin`) is for `step` and `init` only",
                ));
            }
            if op.mutates() && !matches!(op, Op::Claim | Op::Release) {
                self.gate(&p)?;
            }
            match op {
                Op::Step => {
                    if self.realtime.is_some() {
                        return Err(Failure::new(
                            "the bridge is free-running in real time: steps are not taken on request",
                        ));
                    }
                    let (from, h, inputs) = self.parse_step(&q, p.bin)?;
                    let (mut reply, flat) = self.step(from, h, &inputs)?;
                    reply.log = self.served()?.take_last_log();
                    let json = self.reply_step(&q, &self.keys.step(), p.bin, &reply, &flat);
                    // `out` carries the outputs, not the requester's log.
                    let json = if reply.log.is_empty() { json } else { None };
                    reply.log.clear();
                    publish = Some((reply, json, flat));
                }
                Op::Init => {
                    let req: InitRequest = payload_object(
                        &q,
                        "init",
                        "{\"start_time\", \"stop_time\", \"tolerance\"} (all optional)",
                    )?;
                    let (mut reply, flat) = self.served()?.initialize(&req)?;
                    reply.log = self.served()?.take_last_log();
                    self.reply_step(&q, &self.keys.init(), p.bin, &reply, &flat);
                    self.restart_clock = true;
                }
                Op::Set => {
                    let m = match payload_json(&q)? {
                        Some(Value::Object(m)) => m,
                        _ => {
                            return Err(Failure::new(
                                "a set request is a JSON object {\"name\": value, ...}",
                            ))
                        }
                    };
                    self.served()?.set(&m)?;
                    reply_json(&q, &self.keys.set(), &serde_json::json!({"ok": true}));
                }
                Op::Get => {
                    let names: Vec<String> = match payload_json(&q)? {
                        None => Vec::new(),
                        Some(v) => serde_json::from_value(v).map_err(|_| {
                            Failure::new("a get request is a JSON array of variable names")
                        })?,
                    };
                    let values = self.served()?.get(&names)?;
                    reply_json(&q, &self.keys.get(), &values);
                }
                Op::Terminate => {
                    no_payload(&q, "terminate")?;
                    self.served()?.terminate_request()?;
                    reply_json(&q, &self.keys.terminate(), &serde_json::json!({"ok": true}));
                }
                Op::Reset => {
                    no_payload(&q, "reset")?;
                    let served = self.served()?;
                    served.reset()?;
                    let time = served.time();
                    self.halted = None;
                    self.restart_clock = true;
                    reply_json(&q, &self.keys.reset(), &serde_json::json!({"time": time}));
                }
                Op::Save => {
                    no_payload(&q, "state/save")?;
                    let served = self.served()?;
                    let (id, time) = served.save_state()?;
                    let r = StateRef {
                        id,
                        time: Some(time),
                        run: Some(served.run().to_string()),
                    };
                    reply_json(&q, &self.keys.state_save(), &r);
                }
                Op::Restore | Op::Drop => {
                    let form = "{\"id\": n} (and the \"run\" of state/save's reply)";
                    let r: StateRef = payload_required(&q, "state", form)?;
                    let run = r.run.as_deref();
                    if op == Op::Drop {
                        self.served()?.drop_state(r.id, run)?;
                        let reply = StateRef { time: None, ..r };
                        reply_json(&q, &self.keys.state_drop(), &reply);
                    } else {
                        let served = self.served()?;
                        let time = served.restore_state(r.id, run)?;
                        let reply = StateRef {
                            id: r.id,
                            time: Some(time),
                            run: Some(served.run().to_string()),
                        };
                        self.halted = None;
                        self.restart_clock = true;
                        reply_json(&q, &self.keys.state_restore(), &reply);
                    }
                }
                Op::List => {
                    let r: StateListRequest =
                        payload_object(&q, "state/list", "{\"after\": id} (optional)")?;
                    let l = self.served()?.list_states(r.after);
                    reply_json(&q, &self.keys.state_list(), &l);
                }
                Op::Claim => {
                    let r: DriverRef = payload_required(&q, "claim", "{\"driver\": id}")?;
                    let key = self.claim(&r.driver)?;
                    let reply = ClaimReply {
                        driver: r.driver,
                        key,
                    };
                    reply_json(&q, &self.keys.claim(), &reply);
                }
                Op::Release => {
                    let r: ReleaseRequest = payload_required(
                        &q,
                        "release",
                        "{\"driver\": id, \"key\": the key of the claim reply}",
                    )?;
                    self.release(&r)?;
                    reply_json(&q, &self.keys.release(), &DriverRef { driver: r.driver });
                }
                Op::Status => {
                    no_payload(&q, "@/status")?;
                    let mut s = self.status.clone();
                    let served = self.served()?;
                    s.time = served.time();
                    s.initialized = served.initialized();
                    s.terminated = served.terminated();
                    s.saved_states = served.saved_states();
                    s.failed = served.failed().map(str::to_string);
                    s.driver = self.driver.clone();
                    reply_json(&q, &self.keys.status(), &s);
                }
            }
            Ok(())
        })();
        if let Err(f) = r {
            self.status.errors += 1;
            reply_err(&q, &f);
        }
        // The query's final answer goes out when it drops: before the
        // publication, so that publishing adds nothing to the requester's
        // latency.
        drop(q);
        if let Some((reply, json, flat)) = publish {
            self.publish(&reply, json, &flat);
        }
    }

    /// A claim; the key of a new one (a driver that claims again keeps
    /// the key it has: the bridge never hands it out twice).
    fn claim(&mut self, id: &str) -> Res<Option<String>> {
        if !valid_driver_id(id) {
            return Err(Failure::new(format!(
                "`{id}` is not a driver id (letters, digits, `-`, `_`; at most 64)"
            )));
        }
        match &self.driver {
            Some(h) if h == id => Ok(None),
            Some(h) => Err(Failure::new(format!(
                "{} is driven by `{h}` (one driver per instance); others may watch",
                self.keys.prefix
            ))),
            None if !self.drivers_alive.contains(id) => Err(Failure::new(format!(
                "declare the liveliness token {} before claiming (not seen yet)",
                self.keys.driver(id)
            ))),
            None => {
                eprintln!("bridge: {} driven by `{id}`", self.keys.prefix);
                self.driver = Some(id.to_string());
                let key = crate::token::random_token();
                self.claim_key = Some(key.clone());
                Ok(Some(key))
            }
        }
    }

    /// Ends a claim: only with the key that the claim's reply carried, so
    /// that a tool that reads the driver's id in `@/status` cannot end it
    /// by mistake (it waits until the driver releases or goes away).
    fn release(&mut self, r: &ReleaseRequest) -> Res<()> {
        if self.driver.as_deref() != Some(r.driver.as_str()) {
            return Err(Failure::new(format!(
                "`{}` holds no claim on {}",
                r.driver, self.keys.prefix
            )));
        }
        if self.claim_key.as_deref() != Some(r.key.as_str()) {
            return Err(Failure::new(format!(
                "only the session that claimed {} as `{}` may release it (with the key of its \
                 claim reply); the claim also ends when that driver's liveliness token goes away",
                self.keys.prefix, r.driver
            )));
        }
        self.driver = None;
        self.claim_key = None;
        eprintln!("bridge: {} released by `{}`", self.keys.prefix, r.driver);
        Ok(())
    }

    fn driver_token(&mut self, id: String, alive: bool) {
        if alive {
            self.drivers_alive.insert(id);
            return;
        }
        self.drivers_alive.remove(&id);
        if self.driver.as_deref() == Some(id.as_str()) {
            eprintln!(
                "bridge: driver `{id}` went away (its session closed or its link dropped); {} is free",
                self.keys.prefix
            );
            self.driver = None;
            self.claim_key = None;
        }
    }

    fn input(&mut self, s: &Sample) {
        let key = s.key_expr().as_str().to_string();
        let r: Res<()> = (|| {
            let name = self
                .keys
                .input_name(&key)
                .ok_or_else(|| Failure::new(format!("`{key}` is not an input key")))?;
            let from = s
                .attachment()
                .map(|a| String::from_utf8_lossy(&a.to_bytes()).into_owned());
            self.gate(&Params {
                bin: false,
                driver: from,
            })?;
            let bytes = s.payload().to_bytes();
            if bytes.len() > MAX_REQUEST_BYTES {
                return Err(Failure::new(format!(
                    "{} bytes; an input value is a JSON value or 8 bytes",
                    bytes.len()
                )));
            }
            let value = if s.encoding() == &Encoding::APPLICATION_OCTET_STREAM {
                let b: [u8; 8] = bytes.as_ref().try_into().map_err(|_| {
                    Failure::new(format!(
                        "a binary input value is one f64 as 8 little-endian bytes, got {} bytes",
                        bytes.len()
                    ))
                })?;
                let x = f64::from_le_bytes(b);
                if !x.is_finite() {
                    return Err(Failure::new(format!(
                        "`{name}`: {x} is not a value an input can be set to"
                    )));
                }
                serde_json::json!(x)
            } else {
                parse_strict(&bytes)
                    .map_err(|e| Failure::new(format!("malformed JSON value: {e}")))?
            };
            self.served()?.set_input(name, value)
        })();
        if let Err(f) = r {
            self.status.errors += 1;
            eprintln!("bridge: {key}: {}", f.message);
            let _ = self
                .session
                .put(
                    self.keys.error(),
                    json_bytes(&serde_json::json!({"key": key, "error": f.message})),
                )
                .encoding(Encoding::APPLICATION_JSON)
                .wait();
        }
    }

    fn serve(&mut self, cmd: Cmd) {
        match cmd {
            Cmd::Query(op, q) => self.handle(op, q),
            Cmd::Input(s) => self.input(&s),
            Cmd::Driver(id, alive) => self.driver_token(id, alive),
            Cmd::Shutdown => {}
        }
    }

    /// One free-running step (real-time mode).
    fn realtime_step(&mut self, h: f64) {
        match self.step(None, h, &Map::new()) {
            Ok((reply, flat)) => self.publish(&reply, None, &flat),
            Err(f) => {
                // Stop rather than fail every millisecond from now on.
                let t = self.served.as_ref().map_or(0.0, Served::time);
                eprintln!(
                    "bridge: real-time stepping stopped at t = {t}: {} (`reset` or `state/restore` resumes)",
                    f.message
                );
                self.status.errors += 1;
                self.halted = Some(f.message);
            }
        }
    }
}

/// The lock and the queue: see the module docs.
struct Core {
    server: Mutex<Server>,
    /// Commands queued for the bridge's thread and not yet served.
    pending: AtomicUsize,
    tx: mpsc::Sender<Cmd>,
}

impl Core {
    fn lock(&self) -> MutexGuard<'_, Server> {
        // A panic while serving leaves the server usable: its state is
        // consistent between requests.
        self.server.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Serves `cmd` now if the instance is free and nothing is queued,
    /// else queues it.
    fn dispatch(&self, cmd: Cmd) {
        if self.pending.load(Ordering::SeqCst) == 0 {
            if let Ok(mut s) = self.server.try_lock() {
                if self.pending.load(Ordering::SeqCst) == 0 {
                    s.serve(cmd);
                    return;
                }
            }
        }
        self.pending.fetch_add(1, Ordering::SeqCst);
        if let Err(mpsc::SendError(cmd)) = self.tx.send(cmd) {
            // The bridge's thread has ended: the bridge is shutting down.
            self.pending.fetch_sub(1, Ordering::SeqCst);
            if let Cmd::Query(_, q) = cmd {
                reply_err(&q, &shutting_down());
            }
        }
    }
}

/// Everything declared on the session; undeclared on drop.
type Declarations = (
    Vec<zenoh::query::Queryable<()>>,
    zenoh::pubsub::Subscriber<()>,
    zenoh::pubsub::Subscriber<()>,
    zenoh::matching::MatchingListener<()>,
    zenoh::liveliness::LivelinessToken,
);

/// A running bridge. Dropping it (or [`Bridge::stop`]) shuts it down:
/// the FMU instance is terminated and freed, the session closed.
pub struct Bridge {
    tx: mpsc::Sender<Cmd>,
    thread: Option<JoinHandle<()>>,
    declarations: Option<Declarations>,
    session: Session,
    keys: Keys,
}

impl Bridge {
    /// Opens the FMU and the session, declares the key space, and starts
    /// serving. Returns once everything is declared.
    pub fn start(opts: Options) -> Result<Bridge, String> {
        if let Some(py) = &opts.python {
            fmi_import::PythonRuntime::query(py)
                .and_then(|r| r.preload())
                .map_err(|e| format!("preloading libpython of {}: {e}", py.display()))?;
        }
        let fmu = Fmu::open(&opts.fmu).map_err(|e| format!("{}: {e}", opts.fmu.display()))?;
        let default_step = opts
            .realtime
            .or(fmu
                .description()
                .default_experiment
                .as_ref()
                .and_then(|d| d.step_size))
            .unwrap_or(1e-3);
        let mut served =
            Served::open_with(fmu, &opts.instance, opts.limits).map_err(|f| f.message)?;
        served
            .set_base(&opts.start_values)
            .map_err(|f| format!("start values: {}", f.message))?;
        let keys = Keys::new(opts.prefix.clone());
        let session = zenoh::open(opts.config)
            .wait()
            .map_err(|e| format!("zenoh: {e}"))?;
        let z = |e: zenoh::Error| format!("zenoh: {e}");
        let describe = Arc::new(json_bytes(
            &served.describe(&keys.prefix, opts.realtime.is_some()),
        ));
        let model_name = served.describe(&keys.prefix, false).model_name;
        let out = session
            .declare_publisher(keys.out())
            .encoding(Encoding::APPLICATION_JSON)
            .congestion_control(CongestionControl::Drop)
            .wait()
            .map_err(z)?;
        let out_bin = session
            .declare_publisher(keys.out_bin())
            .encoding(Encoding::APPLICATION_OCTET_STREAM)
            .congestion_control(CongestionControl::Drop)
            .wait()
            .map_err(z)?;
        let wanted = Arc::new(AtomicBool::new(false));
        let listener = {
            let wanted = wanted.clone();
            out_bin
                .matching_listener()
                .callback(move |m| wanted.store(m.matching(), Ordering::Relaxed))
                .wait()
                .map_err(z)?
        };
        let (tx, rx) = mpsc::channel::<Cmd>();
        let core = Arc::new(Core {
            server: Mutex::new(Server {
                served: Some(served),
                keys: keys.clone(),
                session: session.clone(),
                out,
                out_bin,
                out_bin_wanted: wanted,
                status: Status {
                    realtime: opts.realtime.is_some(),
                    ..Status::default()
                },
                default_step,
                realtime: opts.realtime,
                halted: None,
                restart_clock: false,
                driver: None,
                claim_key: None,
                drivers_alive: HashSet::new(),
            }),
            pending: AtomicUsize::new(0),
            tx: tx.clone(),
        });

        // Driver tokens first (with the ones alive now), so that a claim
        // finds its token.
        let drivers = {
            let core = core.clone();
            let keys2 = keys.clone();
            session
                .liveliness()
                .declare_subscriber(keys.drivers())
                .history(true)
                .callback(move |s: Sample| {
                    if let Some(id) = keys2.driver_id(s.key_expr().as_str()) {
                        let alive = s.kind() == SampleKind::Put;
                        core.dispatch(Cmd::Driver(id.to_string(), alive));
                    }
                })
                .wait()
                .map_err(z)?
        };
        let mut queryables = Vec::new();
        for (key, op) in [
            (keys.step(), Op::Step),
            (keys.set(), Op::Set),
            (keys.get(), Op::Get),
            (keys.init(), Op::Init),
            (keys.terminate(), Op::Terminate),
            (keys.reset(), Op::Reset),
            (keys.state_save(), Op::Save),
            (keys.state_restore(), Op::Restore),
            (keys.state_drop(), Op::Drop),
            (keys.state_list(), Op::List),
            (keys.claim(), Op::Claim),
            (keys.release(), Op::Release),
            (keys.status(), Op::Status),
        ] {
            let core = core.clone();
            let exact = key.clone();
            let q = session
                .declare_queryable(key)
                .callback(move |q: Query| {
                    // A wildcard query (`wheelbot/**`) reaches every
                    // queryable it intersects: only the reading ones answer
                    // it. Dropping the query unanswered sends its final.
                    if op.mutates() && q.key_expr().as_str() != exact {
                        return;
                    }
                    core.dispatch(Cmd::Query(op, q));
                })
                .wait()
                .map_err(z)?;
            queryables.push(q);
        }
        // describe needs no instance: answered right in Zenoh's callback.
        let dkey = keys.describe();
        queryables.push(
            session
                .declare_queryable(dkey.clone())
                .callback(move |q: Query| {
                    if let Err(f) = describe_request(&q) {
                        reply_err(&q, &f);
                        return;
                    }
                    let _ = q
                        .reply(dkey.clone(), describe.as_slice().to_vec())
                        .encoding(Encoding::APPLICATION_JSON)
                        .wait();
                })
                .wait()
                .map_err(z)?,
        );
        let inputs = {
            let core = core.clone();
            session
                .declare_subscriber(keys.inputs())
                .callback(move |s: Sample| core.dispatch(Cmd::Input(s)))
                .wait()
                .map_err(z)?
        };
        let token = session
            .liveliness()
            .declare_token(keys.liveliness())
            .wait()
            .map_err(z)?;
        let thread = {
            let core = core.clone();
            let realtime = opts.realtime;
            std::thread::Builder::new()
                .name("bridge".into())
                .spawn(move || serve_queue(&core, rx, realtime))
                .map_err(|e| e.to_string())?
        };
        eprintln!(
            "bridge: serving {model_name} on {} ({})",
            keys.prefix,
            if opts.realtime.is_some() {
                "real time"
            } else {
                "stepped on request"
            }
        );
        Ok(Bridge {
            tx,
            thread: Some(thread),
            declarations: Some((queryables, drivers, inputs, listener, token)),
            session,
            keys,
        })
    }

    pub fn keys(&self) -> &Keys {
        &self.keys
    }

    pub fn session(&self) -> &Session {
        &self.session
    }

    /// A handle that asks the bridge to stop (for signal handlers).
    pub fn stopper(&self) -> impl Fn() + Send + Sync + 'static {
        let tx = self.tx.clone();
        move || {
            let _ = tx.send(Cmd::Shutdown);
        }
    }

    /// Blocks until the bridge stops (after a stopper was called).
    pub fn wait(mut self) -> Result<(), String> {
        self.join()
    }

    pub fn stop(mut self) -> Result<(), String> {
        let _ = self.tx.send(Cmd::Shutdown);
        self.join()
    }

    fn join(&mut self) -> Result<(), String> {
        let r = match self.thread.take() {
            Some(t) => t
                .join()
                .map_err(|_| "the bridge's thread panicked".to_string()),
            None => Ok(()),
        };
        self.declarations = None;
        let _ = self.session.close().wait();
        r
    }
}

impl Drop for Bridge {
    fn drop(&mut self) {
        if self.thread.is_some() {
            let _ = self.tx.send(Cmd::Shutdown);
            let _ = self.join();
        }
    }
}

/// After the instance is freed: every request still queued, and every one
/// that arrives until the queue has been quiet for [`SHUTDOWN_GRACE`], is
/// answered "the bridge is shutting down" (those served in Zenoh's
/// callback meanwhile get the same answer, as the instance is gone).
fn answer_the_rest(core: &Core, rx: &mpsc::Receiver<Cmd>) {
    while let Ok(cmd) = rx.recv_timeout(SHUTDOWN_GRACE) {
        if matches!(cmd, Cmd::Shutdown) {
            continue;
        }
        core.pending.fetch_sub(1, Ordering::SeqCst);
        if let Cmd::Query(_, q) = cmd {
            core.lock().status.requests += 1;
            reply_err(&q, &shutting_down());
        }
    }
}

/// The bridge's own thread: queued requests, free-running steps in real
/// time, and the end (terminate and free the instance).
fn serve_queue(core: &Core, rx: mpsc::Receiver<Cmd>, realtime: Option<f64>) {
    let mut next = Instant::now();
    let mut reported_overruns = 0;
    let mut last_report = Instant::now();
    loop {
        let running = realtime.is_some() && {
            let mut s = core.lock();
            if std::mem::take(&mut s.restart_clock) {
                next = Instant::now();
            }
            s.halted.is_none() && s.served.as_ref().is_some_and(|x| !x.terminated())
        };
        let cmd = if running {
            match rx.recv_timeout(next.saturating_duration_since(Instant::now())) {
                Ok(c) => c,
                Err(RecvTimeoutError::Disconnected) => Cmd::Shutdown,
                Err(RecvTimeoutError::Timeout) => {
                    let h = realtime.expect("running in real time");
                    next += Duration::from_secs_f64(h);
                    let mut s = core.lock();
                    s.realtime_step(h);
                    if Instant::now() > next {
                        s.status.overruns += 1;
                    }
                    if let Some(x) = s.served.as_ref().filter(|x| x.terminated()) {
                        eprintln!("bridge: the FMU terminated at t = {}", x.time());
                    }
                    if s.status.overruns > reported_overruns
                        && last_report.elapsed() > Duration::from_secs(1)
                    {
                        eprintln!(
                            "bridge: {} overruns in {} steps (longest step {:.1} us)",
                            s.status.overruns, s.status.steps, s.status.max_step_us
                        );
                        reported_overruns = s.status.overruns;
                        last_report = Instant::now();
                    }
                    continue;
                }
            }
        } else {
            rx.recv().unwrap_or(Cmd::Shutdown)
        };
        let mut s = core.lock();
        if let Cmd::Shutdown = cmd {
            let steps = s.status.steps;
            if let Some(mut served) = s.served.take() {
                served.terminate();
            }
            eprintln!("bridge: instance terminated and freed after {steps} steps");
            drop(s);
            answer_the_rest(core, &rx);
            return;
        }
        s.serve(cmd);
        core.pending.fetch_sub(1, Ordering::SeqCst);
    }
}
