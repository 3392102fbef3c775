//! [`RemoteFmu`]: an FMU served by a bridge, with the calls of the local
//! importer (`do_step`, `set_real_by_name`, `get_real_by_name`, state save
//! and restore, `reset`), over Zenoh queries.

use crate::keys::Keys;
use crate::protocol::{
    decode_bin, encode_bin_step, ClaimReply, Description, DriverRef, ErrorKind, ErrorReply,
    InitRequest, ReleaseRequest, StateList, StateListRequest, StateRef, StepReply, StepRequest,
    StepStatus,
};
use serde::de::DeserializeOwned;
use serde_json::{Map, Value};
use std::time::Duration;
use zenoh::bytes::Encoding;
use zenoh::query::ConsolidationMode;
use zenoh::{Config, Session, Wait};

#[derive(Debug, Clone, PartialEq)]
pub enum Error {
    /// The bridge answered with an error (an FMI error, a bad request);
    /// `kind` says what it means for the instance.
    Remote {
        error: String,
        log: Vec<String>,
        kind: ErrorKind,
    },
    /// No answer in time, or Zenoh failed (or an error reply that did not
    /// come from a bridge, such as Zenoh's own timeout).
    Transport(String),
    /// The answer did not parse.
    Protocol(String),
}

impl std::fmt::Display for Error {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Error::Remote { error, log, .. } if log.is_empty() => write!(f, "bridge: {error}"),
            Error::Remote { error, log, .. } => {
                write!(f, "bridge: {error} (FMU log: {})", log.join("; "))
            }
            Error::Transport(e) => write!(f, "zenoh: {e}"),
            Error::Protocol(e) => write!(f, "protocol: {e}"),
        }
    }
}

impl std::error::Error for Error {}

pub type Result<T> = std::result::Result<T, Error>;

/// A client config for one machine: peer mode, no scouting, connected to
/// the bridge's endpoint (and listening on a free loopback port).
pub fn client_config(connect: &str) -> std::result::Result<Config, String> {
    let mut c = Config::default();
    for (k, v) in [
        ("mode", "\"peer\"".to_string()),
        ("connect/endpoints", format!("[\"{connect}\"]")),
        ("listen/endpoints", "[\"tcp/127.0.0.1:0\"]".to_string()),
        ("scouting/multicast/enabled", "false".to_string()),
    ] {
        c.insert_json5(k, &v)
            .map_err(|e| format!("zenoh config {k}: {e}"))?;
    }
    Ok(c)
}

pub struct RemoteFmu {
    session: Session,
    keys: Keys,
    timeout: Duration,
    description: Description,
    /// The communication time as the bridge last reported it.
    time: f64,
    /// The driver id this client claimed the instance with, if it did:
    /// sent with every request that changes the instance.
    driver: Option<String>,
    /// The key of that claim (its `release` needs it).
    claim_key: Option<String>,
    _token: Option<zenoh::liveliness::LivelinessToken>,
}

impl RemoteFmu {
    /// Connects to the bridge under `prefix` on `session`: waits (up to
    /// `timeout`) for its `describe` to answer.
    pub fn connect(session: &Session, prefix: &str, timeout: Duration) -> Result<RemoteFmu> {
        let keys = Keys::new(prefix);
        let deadline = std::time::Instant::now() + timeout;
        let description = loop {
            match query::<Description>(session, &keys.describe(), None, Duration::from_millis(500))
            {
                Ok(d) => break d,
                Err(e) if std::time::Instant::now() >= deadline => return Err(e),
                Err(_) => std::thread::sleep(Duration::from_millis(50)),
            }
        };
        Ok(RemoteFmu {
            session: session.clone(),
            keys,
            timeout,
            description,
            time: 0.0,
            driver: None,
            claim_key: None,
            _token: None,
        })
    }

    /// Becomes the instance's one driver under `id`: declares the driver's
    /// liveliness token, then claims. Other clients may still watch
    /// (`describe`, `get`, `@/status`, `out`), but the bridge refuses their
    /// steps, sets, resets and state requests until this client releases
    /// the claim ([`RemoteFmu::release`]) or its session goes away.
    pub fn claim(&mut self, id: &str) -> Result<()> {
        let token = self
            .session
            .liveliness()
            .declare_token(self.keys.driver(id))
            .wait()
            .map_err(|e| Error::Transport(e.to_string()))?;
        let req = DriverRef {
            driver: id.to_string(),
        };
        let r: ClaimReply = self.call(&self.keys.claim(), Some(json(&req)))?;
        if r.key.is_some() {
            self.claim_key = r.key;
        }
        self.driver = Some(id.to_string());
        self._token = Some(token);
        Ok(())
    }

    /// Ends this client's claim.
    pub fn release(&mut self) -> Result<()> {
        if let Some(id) = self.driver.take() {
            let req = ReleaseRequest {
                driver: id,
                key: self.claim_key.take().unwrap_or_default(),
            };
            let _: Value = self.call(
                &self.driven_by(self.keys.release(), &req.driver),
                Some(json(&req)),
            )?;
        }
        self._token = None;
        Ok(())
    }

    /// `key`, with this client's driver id as a selector parameter.
    fn driven(&self, key: String) -> String {
        match &self.driver {
            Some(id) => self.driven_by(key, id),
            None => key,
        }
    }

    fn driven_by(&self, key: String, id: &str) -> String {
        format!("{key}?driver={id}")
    }

    pub fn description(&self) -> &Description {
        &self.description
    }

    pub fn time(&self) -> f64 {
        self.time
    }

    fn call<T: DeserializeOwned>(&self, key: &str, payload: Option<Vec<u8>>) -> Result<T> {
        query(&self.session, key, payload, self.timeout)
    }

    /// Steps by `h` from the bridge's current time (`current_time` must be
    /// it, as for a local `fmi2DoStep`); returns the reply with every output.
    pub fn do_step(&mut self, current_time: f64, h: f64) -> Result<StepReply> {
        if current_time != self.time {
            return Err(Error::Protocol(format!(
                "current_time {current_time} is not the bridge's time {}",
                self.time
            )));
        }
        self.step(StepRequest {
            h: Some(h),
            ..StepRequest::default()
        })
    }

    /// Any step request (`h` or `until`, inputs applied with the step).
    pub fn step(&mut self, req: StepRequest) -> Result<StepReply> {
        let r: StepReply = self.call(&self.driven(self.keys.step()), Some(json(&req)))?;
        self.time = r.time;
        Ok(r)
    }

    /// The step in the compact binary form: (time, status, terminated,
    /// outputs in `description().outputs` order).
    pub fn do_step_bin(&mut self, h: f64) -> Result<(f64, StepStatus, bool, Vec<f64>)> {
        let key = match &self.driver {
            Some(id) => format!("{}?format=bin;driver={id}", self.keys.step()),
            None => format!("{}?format=bin", self.keys.step()),
        };
        let bytes = raw_query(
            &self.session,
            &key,
            Some(encode_bin_step(None, h)),
            self.timeout,
        )?;
        let r = decode_bin(&bytes).map_err(Error::Protocol)?;
        self.time = r.0;
        Ok(r)
    }

    /// Initialises the FMU now (otherwise the first step does).
    pub fn init(&mut self, req: InitRequest) -> Result<StepReply> {
        let r: StepReply = self.call(&self.driven(self.keys.init()), Some(json(&req)))?;
        self.time = r.time;
        Ok(r)
    }

    /// fmi2Terminate on the served instance.
    pub fn terminate(&self) -> Result<()> {
        let _: Value = self.call(&self.driven(self.keys.terminate()), None)?;
        Ok(())
    }

    pub fn set(&self, values: Map<String, Value>) -> Result<()> {
        let _: Value = self.call(&self.driven(self.keys.set()), Some(json(&values)))?;
        Ok(())
    }

    pub fn set_real_by_name(&self, name: &str, value: f64) -> Result<()> {
        self.set(Map::from_iter([(
            name.to_string(),
            serde_json::json!(value),
        )]))
    }

    pub fn set_integer_by_name(&self, name: &str, value: i32) -> Result<()> {
        self.set(Map::from_iter([(
            name.to_string(),
            serde_json::json!(value),
        )]))
    }

    pub fn get(&self, names: &[&str]) -> Result<Map<String, Value>> {
        self.call(
            &self.keys.get(),
            Some(serde_json::to_vec(names).expect("json")),
        )
    }

    pub fn get_real_by_name(&self, name: &str) -> Result<f64> {
        self.get(&[name])?
            .get(name)
            .and_then(Value::as_f64)
            .ok_or_else(|| Error::Protocol(format!("`{name}` is not a Real")))
    }

    pub fn get_integer_by_name(&self, name: &str) -> Result<i32> {
        self.get(&[name])?
            .get(name)
            .and_then(Value::as_i64)
            .and_then(|i| i32::try_from(i).ok())
            .ok_or_else(|| Error::Protocol(format!("`{name}` is not an Integer")))
    }

    /// Publishes an input (fire and forget, like a signal on a wire).
    pub fn put_input(&self, name: &str, value: f64) -> Result<()> {
        self.session
            .put(
                self.keys.input(name),
                serde_json::to_vec(&value).expect("json"),
            )
            .encoding(Encoding::APPLICATION_JSON)
            .wait()
            .map_err(|e| Error::Transport(e.to_string()))
    }

    pub fn reset(&mut self) -> Result<()> {
        let _: Value = self.call(&self.driven(self.keys.reset()), None)?;
        self.time = 0.0;
        Ok(())
    }

    /// Saves the FMU state in the bridge; returns its id.
    pub fn save_state(&self) -> Result<u64> {
        let r: StateRef = self.call(&self.driven(self.keys.state_save()), None)?;
        Ok(r.id)
    }

    /// The state store's run token (see [`StateRef::run`]).
    fn run(&self) -> Option<String> {
        Some(self.description.run.clone()).filter(|r| !r.is_empty())
    }

    pub fn restore_state(&mut self, id: u64) -> Result<()> {
        let req = StateRef {
            id,
            time: None,
            run: self.run(),
        };
        let r: StateRef = self.call(&self.driven(self.keys.state_restore()), Some(json(&req)))?;
        self.time = r.time.unwrap_or(self.time);
        Ok(())
    }

    /// Frees a saved state in the bridge.
    pub fn drop_state(&self, id: u64) -> Result<()> {
        let req = StateRef {
            id,
            time: None,
            run: self.run(),
        };
        let _: Value = self.call(&self.driven(self.keys.state_drop()), Some(json(&req)))?;
        Ok(())
    }

    /// The first page of saved states (see [`StateList::next`]).
    pub fn list_states(&self) -> Result<StateList> {
        self.call(&self.keys.state_list(), None)
    }

    /// The page of saved states after state `after`.
    pub fn list_states_after(&self, after: u64) -> Result<StateList> {
        let req = StateListRequest { after: Some(after) };
        self.call(&self.keys.state_list(), Some(json(&req)))
    }

    pub fn status(&self) -> Result<crate::protocol::Status> {
        self.call(&self.keys.status(), None)
    }
}

fn json(v: &impl serde::Serialize) -> Vec<u8> {
    serde_json::to_vec(v).expect("plain data serialises")
}

/// One query, one reply: its payload bytes, or the error reply.
pub fn raw_query(
    session: &Session,
    key: &str,
    payload: Option<Vec<u8>>,
    timeout: Duration,
) -> Result<Vec<u8>> {
    let t0 = std::time::Instant::now();
    // No consolidation: the reply is delivered as soon as it arrives.
    let mut g = session
        .get(key)
        .timeout(timeout)
        .consolidation(ConsolidationMode::None);
    if let Some(p) = payload {
        g = g.payload(p);
    }
    let replies = g.wait().map_err(|e| Error::Transport(e.to_string()))?;
    let reply = replies.recv().map_err(|_| {
        // The reply channel closes early when no queryable answers (no
        // bridge, or it went away mid-call); late, at the timeout.
        let waited = t0.elapsed();
        Error::Transport(if waited + Duration::from_millis(10) < timeout {
            format!("no bridge answered {key} (none reachable, or it went away after {waited:.1?})")
        } else {
            format!("no reply from {key} within {timeout:?}")
        })
    })?;
    match reply.result() {
        Ok(s) => Ok(s.payload().to_bytes().into_owned()),
        Err(e) => {
            let bytes = e.payload().to_bytes();
            // The bridge's error replies are JSON; anything else comes from
            // Zenoh itself, which answers "Timeout" when the query's time is
            // up (no reply came, or it came too late).
            if e.encoding() != &Encoding::APPLICATION_JSON {
                let text = String::from_utf8_lossy(&bytes);
                return Err(Error::Transport(if text == "Timeout" {
                    format!("no reply from {key} within {timeout:?}")
                } else {
                    format!("{key}: {text}")
                }));
            }
            Err(match serde_json::from_slice::<ErrorReply>(&bytes) {
                Ok(r) => Error::Remote {
                    error: r.error,
                    log: r.log,
                    kind: r.kind,
                },
                Err(_) => Error::Protocol(format!(
                    "{key}: an error reply that is not the bridge's: {}",
                    String::from_utf8_lossy(&bytes)
                )),
            })
        }
    }
}

fn query<T: DeserializeOwned>(
    session: &Session,
    key: &str,
    payload: Option<Vec<u8>>,
    timeout: Duration,
) -> Result<T> {
    let bytes = raw_query(session, key, payload, timeout)?;
    serde_json::from_slice(&bytes).map_err(|e| Error::Protocol(format!("{key}: {e}")))
}
