//! The bridge proper: the key space on a Zenoh session, wired to one FMU
//! thread.
//!
//! Zenoh delivers queries and samples on its own threads; their callbacks
//! only push a command into an unbounded channel (they never block, so
//! Zenoh's threads are never held up). The FMU thread takes the commands
//! one at a time, in arrival order, and replies itself. Publications use
//! congestion control `Drop`: a slow or stalled subscriber loses samples,
//! it never stalls stepping.

use crate::keys::Keys;
use crate::protocol::{encode_bin, ErrorReply, StateRef, Status, StepReply, StepRequest};
use crate::served::{Failure, Res, Served};
use fmi_import::Fmu;
use serde_json::{Map, Value};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use zenoh::bytes::Encoding;
use zenoh::qos::CongestionControl;
use zenoh::query::Query;
use zenoh::sample::Sample;
use zenoh::{Config, Session, Wait};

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
    Ok(c)
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Op {
    Step,
    Set,
    Get,
    Reset,
    Save,
    Restore,
    Status,
}

enum Cmd {
    Query(Op, Query),
    Input(String, Option<Encoding>, Vec<u8>),
    Shutdown,
}

/// A running bridge. Dropping it (or [`Bridge::stop`]) shuts it down:
/// the FMU instance is terminated and freed, the session closed.
pub struct Bridge {
    tx: mpsc::Sender<Cmd>,
    thread: Option<JoinHandle<Result<(), String>>>,
    session: Session,
    keys: Keys,
}

impl Bridge {
    /// Opens the FMU and the session, declares the key space, and starts
    /// serving on a thread of its own. Returns once everything is declared.
    pub fn start(opts: Options) -> Result<Bridge, String> {
        if let Some(py) = &opts.python {
            fmi_import::PythonRuntime::query(py)
                .and_then(|r| r.preload())
                .map_err(|e| format!("preloading libpython of {}: {e}", py.display()))?;
        }
        let fmu = Fmu::open(&opts.fmu).map_err(|e| format!("{}: {e}", opts.fmu.display()))?;
        let keys = Keys::new(opts.prefix.clone());
        let session = zenoh::open(opts.config)
            .wait()
            .map_err(|e| format!("zenoh: {e}"))?;
        let (tx, rx) = mpsc::channel::<Cmd>();
        let (ready_tx, ready_rx) = mpsc::channel::<Result<(), String>>();
        let thread = {
            let session = session.clone();
            let keys = keys.clone();
            let instance = opts.instance.clone();
            let start_values = opts.start_values.clone();
            let realtime = opts.realtime;
            let tx = tx.clone();
            std::thread::Builder::new()
                .name("fmu".into())
                .spawn(move || {
                    fmu_thread(
                        fmu,
                        session,
                        keys,
                        instance,
                        start_values,
                        realtime,
                        tx,
                        rx,
                        ready_tx,
                    )
                })
                .map_err(|e| e.to_string())?
        };
        match ready_rx.recv() {
            Ok(Ok(())) => Ok(Bridge {
                tx,
                thread: Some(thread),
                session,
                keys,
            }),
            Ok(Err(e)) => {
                let _ = thread.join();
                Err(e)
            }
            Err(_) => Err(thread
                .join()
                .map_err(|_| "the FMU thread panicked".to_string())
                .and_then(|r| r)
                .err()
                .unwrap_or_else(|| "the FMU thread ended".into())),
        }
    }

    pub fn keys(&self) -> &Keys {
        &self.keys
    }

    pub fn session(&self) -> &Session {
        &self.session
    }

    /// A handle that asks the bridge to stop (for signal handlers).
    pub fn stopper(&self) -> impl Fn() + Send + Sync + 'static {
        let tx = std::sync::Mutex::new(self.tx.clone());
        move || {
            if let Ok(t) = tx.lock() {
                let _ = t.send(Cmd::Shutdown);
            }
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
                .map_err(|_| "the FMU thread panicked".to_string())?,
            None => Ok(()),
        };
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
    };
    let _ = q
        .reply_err(json_bytes(&e))
        .encoding(Encoding::APPLICATION_JSON)
        .wait();
}

fn payload_json(q: &Query) -> Res<Option<Value>> {
    match q.payload() {
        None => Ok(None),
        Some(p) if p.is_empty() => Ok(None),
        Some(p) => serde_json::from_slice(&p.to_bytes())
            .map(Some)
            .map_err(|e| Failure::new(format!("malformed JSON payload: {e}"))),
    }
}

fn wants_bin(q: &Query) -> bool {
    q.parameters().get("format") == Some("bin")
}

struct Server {
    served: Served,
    session: Session,
    keys: Keys,
    out: zenoh::pubsub::Publisher<'static>,
    out_bin: zenoh::pubsub::Publisher<'static>,
    out_bin_wanted: Arc<AtomicBool>,
    status: Status,
    default_step: f64,
    realtime: Option<f64>,
}

impl Server {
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
    fn step(&mut self, h: f64, inputs: &Map<String, Value>) -> Res<(StepReply, Vec<f64>)> {
        let t0 = Instant::now();
        let r = self.served.step(h, inputs);
        let us = t0.elapsed().as_secs_f64() * 1e6;
        self.status.max_step_us = self.status.max_step_us.max(us);
        if r.is_ok() {
            self.status.steps += 1;
        }
        r
    }

    fn parse_step(&self, q: &Query) -> Res<(f64, Map<String, Value>)> {
        if wants_bin(q) {
            return match q.payload().map(|p| p.to_bytes().into_owned()) {
                None => Ok((self.default_step, Map::new())),
                Some(b) if b.is_empty() => Ok((self.default_step, Map::new())),
                Some(b) if b.len() == 8 => {
                    Ok((f64::from_le_bytes(b.try_into().expect("8")), Map::new()))
                }
                Some(b) => Err(Failure::new(format!(
                    "a binary step request is the step size as 8 little-endian bytes, got {} bytes",
                    b.len()
                ))),
            };
        }
        match payload_json(q)? {
            None => Ok((self.default_step, Map::new())),
            Some(Value::Number(n)) => Ok((n.as_f64().unwrap_or(f64::NAN), Map::new())),
            Some(v) => {
                let r: StepRequest = serde_json::from_value(v)
                    .map_err(|e| Failure::new(format!("bad step request: {e}")))?;
                Ok((self.served.step_size(r.h, r.until)?, r.inputs))
            }
        }
    }

    fn handle(&mut self, op: Op, q: Query) {
        self.status.requests += 1;
        let mut pending = None;
        let r: Res<()> = (|| {
            match op {
                Op::Step => {
                    if self.realtime.is_some() {
                        return Err(Failure::new(
                            "the bridge is free-running in real time: steps are not taken on request",
                        ));
                    }
                    let (h, inputs) = self.parse_step(&q)?;
                    let (reply, flat) = self.step(h, &inputs)?;
                    let json = if wants_bin(&q) {
                        let b = encode_bin(reply.time, reply.status, reply.terminated, &flat);
                        let _ = q
                            .reply(self.keys.step(), b)
                            .encoding(Encoding::APPLICATION_OCTET_STREAM)
                            .wait();
                        None
                    } else {
                        let json = json_bytes(&reply);
                        let _ = q
                            .reply(self.keys.step(), json.clone())
                            .encoding(Encoding::APPLICATION_JSON)
                            .wait();
                        Some(json)
                    };
                    pending = Some((reply, json, flat));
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
                    self.served.set(&m)?;
                    reply_json(&q, &self.keys.set(), &serde_json::json!({"ok": true}));
                }
                Op::Get => {
                    let names: Vec<String> = match payload_json(&q)? {
                        None => Vec::new(),
                        Some(v) => serde_json::from_value(v).map_err(|_| {
                            Failure::new("a get request is a JSON array of variable names")
                        })?,
                    };
                    let values = self.served.get(&names)?;
                    reply_json(&q, &self.keys.get(), &values);
                }
                Op::Reset => {
                    self.served.reset()?;
                    reply_json(
                        &q,
                        &self.keys.reset(),
                        &serde_json::json!({"time": self.served.time()}),
                    );
                }
                Op::Save => {
                    let (id, time) = self.served.save_state()?;
                    reply_json(
                        &q,
                        &self.keys.state_save(),
                        &StateRef {
                            id,
                            time: Some(time),
                        },
                    );
                }
                Op::Restore => {
                    let r: StateRef = payload_json(&q)?
                        .and_then(|v| serde_json::from_value(v).ok())
                        .ok_or_else(|| Failure::new("a restore request is {\"id\": n}"))?;
                    let time = self.served.restore_state(r.id)?;
                    reply_json(
                        &q,
                        &self.keys.state_restore(),
                        &StateRef {
                            id: r.id,
                            time: Some(time),
                        },
                    );
                }
                Op::Status => {
                    let mut s = self.status.clone();
                    s.time = self.served.time();
                    s.initialized = self.served.initialized();
                    s.terminated = self.served.terminated();
                    s.saved_states = self.served.saved_states();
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
        if let Some((reply, json, flat)) = pending {
            self.publish(&reply, json, &flat);
        }
    }

    fn input(&mut self, key: &str, enc: Option<Encoding>, bytes: &[u8]) {
        let r: Res<()> = (|| {
            let name = self
                .keys
                .input_name(key)
                .ok_or_else(|| Failure::new(format!("`{key}` is not an input key")))?;
            let value =
                if enc.as_ref() == Some(&Encoding::APPLICATION_OCTET_STREAM) && bytes.len() == 8 {
                    serde_json::json!(f64::from_le_bytes(bytes.try_into().expect("8")))
                } else {
                    serde_json::from_slice(bytes)
                        .map_err(|e| Failure::new(format!("{key}: malformed JSON value: {e}")))?
                };
            self.served.set_input(name, value)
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
}

/// How long the FMU thread busy-polls for the next request before it
/// sleeps. Waking a sleeping thread costs tens of microseconds, a large
/// part of a loopback round trip; a client stepping in a loop sends its
/// next request well within this window. The price is one busy core while
/// a client steps back to back, none when it stops. (Yielding between
/// polls instead was measured: on a 2-core machine it made the latency
/// noisier and no lower than sleeping.)
const HOT_WAIT: Duration = Duration::from_micros(300);

fn recv_hot(rx: &mpsc::Receiver<Cmd>) -> Cmd {
    let until = Instant::now() + HOT_WAIT;
    while Instant::now() < until {
        match rx.try_recv() {
            Ok(c) => return c,
            Err(mpsc::TryRecvError::Disconnected) => return Cmd::Shutdown,
            Err(mpsc::TryRecvError::Empty) => std::hint::spin_loop(),
        }
    }
    rx.recv().unwrap_or(Cmd::Shutdown)
}

#[allow(clippy::too_many_arguments)]
fn fmu_thread(
    fmu: Fmu,
    session: Session,
    keys: Keys,
    instance: String,
    start_values: Map<String, Value>,
    realtime: Option<f64>,
    tx: mpsc::Sender<Cmd>,
    rx: mpsc::Receiver<Cmd>,
    ready: mpsc::Sender<Result<(), String>>,
) -> Result<(), String> {
    let setup = || -> Result<_, String> {
        let default_step = realtime
            .or(fmu
                .description()
                .default_experiment
                .as_ref()
                .and_then(|d| d.step_size))
            .unwrap_or(1e-3);
        let mut served = Served::open(fmu, &instance).map_err(|f| f.message)?;
        served
            .set(&start_values)
            .map_err(|f| format!("start values: {}", f.message))?;
        let z = |e: zenoh::Error| format!("zenoh: {e}");
        let describe = Arc::new(json_bytes(
            &served.describe(&keys.prefix, realtime.is_some()),
        ));
        // Queryables: describe is answered right in Zenoh's callback (it
        // needs no FMU); everything else goes to this thread.
        let mut decls = Vec::new();
        for (key, op) in [
            (keys.step(), Op::Step),
            (keys.set(), Op::Set),
            (keys.get(), Op::Get),
            (keys.reset(), Op::Reset),
            (keys.state_save(), Op::Save),
            (keys.state_restore(), Op::Restore),
            (keys.status(), Op::Status),
        ] {
            let tx = tx.clone();
            let q = session
                .declare_queryable(key)
                .callback(move |q| {
                    let _ = tx.send(Cmd::Query(op, q));
                })
                .wait()
                .map_err(z)?;
            decls.push(q);
        }
        let dkey = keys.describe();
        let describe_q = {
            let dkey = dkey.clone();
            session
                .declare_queryable(dkey.clone())
                .callback(move |q: Query| {
                    let _ = q
                        .reply(dkey.clone(), describe.as_slice().to_vec())
                        .encoding(Encoding::APPLICATION_JSON)
                        .wait();
                })
                .wait()
                .map_err(z)?
        };
        let input_tx = tx.clone();
        let inputs = session
            .declare_subscriber(keys.inputs())
            .callback(move |s: Sample| {
                let _ = input_tx.send(Cmd::Input(
                    s.key_expr().to_string(),
                    Some(s.encoding().clone()),
                    s.payload().to_bytes().into_owned(),
                ));
            })
            .wait()
            .map_err(z)?;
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
        let token = session
            .liveliness()
            .declare_token(keys.liveliness())
            .wait()
            .map_err(z)?;
        let server = Server {
            served,
            session: session.clone(),
            keys: keys.clone(),
            out,
            out_bin,
            out_bin_wanted: wanted,
            status: Status {
                realtime: realtime.is_some(),
                ..Status::default()
            },
            default_step,
            realtime,
        };
        Ok((server, (decls, describe_q, inputs, listener, token)))
    };
    let (mut server, declarations) = match setup() {
        Ok(x) => {
            let _ = ready.send(Ok(()));
            x
        }
        Err(e) => {
            let _ = ready.send(Err(e.clone()));
            return Err(e);
        }
    };
    drop(tx);

    eprintln!(
        "bridge: serving {} on {} ({})",
        server.served.describe(&keys.prefix, false).model_name,
        keys.prefix,
        if realtime.is_some() {
            "real time"
        } else {
            "stepped on request"
        }
    );
    let mut next = Instant::now();
    let mut reported_overruns = 0;
    let mut last_report = Instant::now();
    loop {
        let cmd = match realtime {
            Some(h) if !server.served.terminated() => {
                match rx.recv_timeout(next.saturating_duration_since(Instant::now())) {
                    Ok(c) => Some(c),
                    Err(RecvTimeoutError::Timeout) => {
                        next += Duration::from_secs_f64(h);
                        match server.step(h, &Map::new()) {
                            Ok((reply, flat)) => server.publish(&reply, None, &flat),
                            Err(f) => {
                                eprintln!("bridge: real-time step failed: {}", f.message);
                                server.status.errors += 1;
                            }
                        }
                        if Instant::now() > next {
                            server.status.overruns += 1;
                        }
                        if server.served.terminated() {
                            eprintln!("bridge: the FMU terminated at t = {}", server.served.time());
                        }
                        if server.status.overruns > reported_overruns
                            && last_report.elapsed() > Duration::from_secs(1)
                        {
                            eprintln!(
                                "bridge: {} overruns in {} steps (longest step {:.1} us)",
                                server.status.overruns,
                                server.status.steps,
                                server.status.max_step_us
                            );
                            reported_overruns = server.status.overruns;
                            last_report = Instant::now();
                        }
                        None
                    }
                    Err(RecvTimeoutError::Disconnected) => Some(Cmd::Shutdown),
                }
            }
            _ => Some(recv_hot(&rx)),
        };
        match cmd {
            None => {}
            Some(Cmd::Query(op, q)) => {
                let was_reset = op == Op::Reset;
                server.handle(op, q);
                if was_reset {
                    next = Instant::now();
                }
            }
            Some(Cmd::Input(key, enc, bytes)) => server.input(&key, enc, &bytes),
            Some(Cmd::Shutdown) => break,
        }
    }
    drop(declarations);
    server.served.terminate();
    let steps = server.status.steps;
    drop(server);
    eprintln!("bridge: instance terminated and freed after {steps} steps");
    Ok(())
}
