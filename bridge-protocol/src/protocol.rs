//! Payloads of the bridge (the schema the README documents).
//!
//! JSON by default. A query whose selector has `format=bin` (for example
//! `wheelbot/w/step?format=bin`) is answered in the compact binary form,
//! and a binary `step` request is the step size as 8 little-endian bytes
//! (or the current communication point and the step size, 16 bytes).
//! JSON floats are printed shortest-round-trip and parsed exactly, so values
//! cross the bridge bit for bit either way. Requests are parsed strictly:
//! unknown fields and duplicate keys are refused ([`parse_strict`]).

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

/// `step` request: exactly one of `h` (a step size) or `until` (a target
/// time); `inputs` are set first, atomically with the step (all are checked
/// before any is applied). `current_time` is the master's current
/// communication point, passed to `fmi2DoStep` as it is (the FMU judges
/// it); without it the bridge steps from the time it reached.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepRequest {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub h: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub until: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub current_time: Option<f64>,
    #[serde(default, skip_serializing_if = "Map::is_empty")]
    pub inputs: Map<String, Value>,
}

/// `init` request: fmi2SetupExperiment's arguments, then the FMU enters
/// and leaves initialisation mode with the values set so far. Without an
/// `init`, the first step initialises with the defaults (start 0, no stop
/// time, no tolerance).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitRequest {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start_time: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stop_time: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tolerance: Option<f64>,
}

/// `claim` request (and `release` reply): the driver's id (a key chunk of
/// letters, digits, `-` and `_`, at most 64). The driver declares the
/// liveliness token `<p>/@/driver/<id>` before it claims; the claim ends
/// with `release` ([`ReleaseRequest`]) or when that token goes away (the
/// driver's session closed or its link dropped).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriverRef {
    pub driver: String,
}

/// `claim` reply: the driver, and the key that `release` needs. Only a
/// new claim carries the key (a driver that claims again keeps its key),
/// so that no one else learns it from the bridge.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClaimReply {
    pub driver: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub key: Option<String>,
}

/// `release` request: the driver and the key its claim reply carried. The
/// id alone is public (`@/status`, the liveliness token), the key reached
/// only the session that claimed: no other tool ends a claim by mistake.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReleaseRequest {
    pub driver: String,
    pub key: String,
}

/// Whether `id` can be a driver id (one plain key chunk).
pub fn valid_driver_id(id: &str) -> bool {
    !id.is_empty()
        && id.len() <= 64
        && id
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_')
}

/// FMI status of a step that did not fail.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StepStatus {
    Ok,
    Warning,
    Discard,
}

impl StepStatus {
    fn code(self) -> u8 {
        match self {
            StepStatus::Ok => 0,
            StepStatus::Warning => 1,
            StepStatus::Discard => 2,
        }
    }

    fn from_code(c: u8) -> Option<StepStatus> {
        Some(match c {
            0 => StepStatus::Ok,
            1 => StepStatus::Warning,
            2 => StepStatus::Discard,
            _ => return None,
        })
    }
}

/// `step` reply and `out` publication.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepReply {
    /// The communication time reached (the landing time after a
    /// terminating discard).
    pub time: f64,
    pub status: StepStatus,
    /// The FMU said the simulation is over (fmi2Terminated).
    pub terminated: bool,
    /// Every output by name.
    pub outputs: Map<String, Value>,
    /// What the FMU logged during the step (only in replies, not on `out`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub log: Vec<String>,
}

/// What an error reply means for the instance, so that a client (the proxy
/// FMU) can tell a refused request from a run that ended.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ErrorKind {
    /// The bridge refused the request before the FMU saw it (or undid what
    /// the FMU had applied of it): nothing changed.
    #[default]
    Refused,
    /// The FMU answered fmi2Error: the instance is in its error state, and
    /// only reads, `reset` and `state/restore` are served.
    Failed,
    /// The FMU answered fmi2Fatal: only a restart of the bridge helps.
    Fatal,
    /// The request named a driver that holds no claim (released, its token
    /// gone, or a bridge that restarted since the claim): the instance is
    /// not the one that driver was driving.
    NoClaim,
    /// The bridge is shutting down.
    ShuttingDown,
}

impl ErrorKind {
    fn is_refused(&self) -> bool {
        *self == ErrorKind::Refused
    }
}

/// Error replies: the message, what the FMU logged during the call, and
/// what the error means for the instance (absent: refused, nothing
/// changed).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ErrorReply {
    pub error: String,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub log: Vec<String>,
    #[serde(default, skip_serializing_if = "ErrorKind::is_refused")]
    pub kind: ErrorKind,
}

/// A saved state: `state/save` replies with it, `state/restore` and
/// `state/drop` take it (`time` is ignored there). `run` names the bridge
/// process that holds it (a random token made when the bridge starts):
/// ids start again at 1 in every run, so a reference kept across a
/// restart would otherwise name another state. A request with a `run`
/// other than the bridge's is refused; without one, the id alone counts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StateRef {
    pub id: u64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub run: Option<String>,
}

/// One entry of `state/list`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StateInfo {
    pub id: u64,
    pub time: f64,
    pub bytes: usize,
}

/// The most entries one `state/list` reply carries: replies stay far below
/// the message size Zenoh reassembles, whatever `--max-states` is.
pub const STATE_LIST_PAGE: usize = 1000;

/// `state/list` request (optional): the page after state `after`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StateListRequest {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub after: Option<u64>,
}

/// `state/list` reply: one page of the states held (in id order, at most
/// [`STATE_LIST_PAGE`]), how many there are in all, and the store's cap.
/// `next` is the `after` of the next page; absent on the last one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StateList {
    pub states: Vec<StateInfo>,
    pub count: usize,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub next: Option<u64>,
    pub bytes: usize,
    pub max_states: usize,
    pub max_bytes: usize,
}

/// One variable in `describe`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VariableInfo {
    pub name: String,
    pub value_reference: u32,
    #[serde(rename = "type")]
    pub ty: String,
    pub causality: String,
    pub variability: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unit: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<Value>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
}

/// `describe` reply.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Description {
    pub model_name: String,
    pub guid: String,
    pub instance: String,
    pub prefix: String,
    pub realtime: bool,
    /// Default communication step of the FMU (DefaultExperiment), if any.
    pub default_step: Option<f64>,
    pub variables: Vec<VariableInfo>,
    /// Output names in the order of the binary form.
    pub outputs: Vec<String>,
    /// The served FMU's `modelDescription.xml`, verbatim (the proxy FMU is
    /// made from it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model_description: Option<String>,
    /// This run of the bridge (see [`StateRef::run`]).
    #[serde(default)]
    pub run: String,
}

/// `@/status` reply.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Status {
    pub time: f64,
    pub initialized: bool,
    pub terminated: bool,
    pub steps: u64,
    pub requests: u64,
    pub errors: u64,
    pub realtime: bool,
    pub overruns: u64,
    /// Longest wall-clock time of one step so far, in microseconds.
    pub max_step_us: f64,
    pub saved_states: usize,
    /// The tool that holds the claim (see [`DriverRef`]), if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub driver: Option<String>,
    /// Why the FMU is in its error state (fmi2Error), if it is: only
    /// `reset` and `state/restore` (and reading) are served then.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub failed: Option<String>,
}

/// Parses JSON like `serde_json::from_slice`, but refuses an object that
/// names a key twice, at any depth (serde_json keeps the last silently,
/// which would hide a typo'd request).
pub fn parse_strict(bytes: &[u8]) -> Result<Value, serde_json::Error> {
    use serde::de::DeserializeSeed;
    let mut de = serde_json::Deserializer::from_slice(bytes);
    let v = Strict.deserialize(&mut de)?;
    de.end()?;
    Ok(v)
}

/// A JSON value with unique keys (the seed of [`parse_strict`]).
struct Strict;

impl<'de> serde::de::DeserializeSeed<'de> for Strict {
    type Value = Value;
    fn deserialize<D: serde::Deserializer<'de>>(self, d: D) -> Result<Value, D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de> serde::de::Visitor<'de> for Strict {
    type Value = Value;
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a JSON value")
    }
    fn visit_bool<E>(self, b: bool) -> Result<Value, E> {
        Ok(Value::Bool(b))
    }
    fn visit_i64<E>(self, i: i64) -> Result<Value, E> {
        Ok(Value::from(i))
    }
    fn visit_u64<E>(self, u: u64) -> Result<Value, E> {
        Ok(Value::from(u))
    }
    fn visit_f64<E>(self, x: f64) -> Result<Value, E> {
        Ok(Value::from(x))
    }
    fn visit_str<E>(self, s: &str) -> Result<Value, E> {
        Ok(Value::String(s.to_owned()))
    }
    fn visit_string<E>(self, s: String) -> Result<Value, E> {
        Ok(Value::String(s))
    }
    fn visit_unit<E>(self) -> Result<Value, E> {
        Ok(Value::Null)
    }
    fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut a: A) -> Result<Value, A::Error> {
        let mut v = Vec::new();
        while let Some(x) = a.next_element_seed(Strict)? {
            v.push(x);
        }
        Ok(Value::Array(v))
    }
    fn visit_map<A: serde::de::MapAccess<'de>>(self, mut a: A) -> Result<Value, A::Error> {
        let mut m = Map::new();
        while let Some(k) = a.next_key::<String>()? {
            if m.contains_key(&k) {
                return Err(serde::de::Error::custom(format!("duplicate key `{k}`")));
            }
            let v = a.next_value_seed(Strict)?;
            m.insert(k, v);
        }
        Ok(Value::Object(m))
    }
}

pub const BIN_MAGIC: [u8; 2] = *b"WB";
pub const BIN_VERSION: u8 = 1;
pub const BIN_HEADER: usize = 16;

/// Binary step reply: `"WB"`, version 1, status (0 ok, 1 warning,
/// 2 discard), terminated (0/1), 3 zero bytes, the time as f64, then one
/// f64 per output in `describe.outputs` order (Integers and Booleans as
/// their value), all little-endian.
pub fn encode_bin(time: f64, status: StepStatus, terminated: bool, values: &[f64]) -> Vec<u8> {
    let mut b = Vec::with_capacity(BIN_HEADER + 8 * values.len());
    b.extend_from_slice(&BIN_MAGIC);
    b.push(BIN_VERSION);
    b.push(status.code());
    b.push(u8::from(terminated));
    b.extend_from_slice(&[0; 3]);
    b.extend_from_slice(&time.to_le_bytes());
    for v in values {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b
}

/// A binary step request: `h` (8 bytes), or the current communication
/// point and `h` (16 bytes), little-endian f64.
pub fn encode_bin_step(current_time: Option<f64>, h: f64) -> Vec<u8> {
    let mut b = Vec::with_capacity(16);
    if let Some(t) = current_time {
        b.extend_from_slice(&t.to_le_bytes());
    }
    b.extend_from_slice(&h.to_le_bytes());
    b
}

/// The binary step request as (current time, h).
pub fn decode_bin_step(b: &[u8]) -> Result<(Option<f64>, f64), String> {
    let f = |i: usize| f64::from_le_bytes(b[i..i + 8].try_into().expect("8 bytes"));
    match b.len() {
        8 => Ok((None, f(0))),
        16 => Ok((Some(f(0)), f(8))),
        n => Err(format!(
            "a binary step request is the step size as 8 little-endian bytes, or the current \
             time and the step size as 16, got {n} bytes"
        )),
    }
}

/// The binary reply as (time, status, terminated, values).
pub fn decode_bin(b: &[u8]) -> Result<(f64, StepStatus, bool, Vec<f64>), String> {
    if b.len() < BIN_HEADER || b[..2] != BIN_MAGIC || b[2] != BIN_VERSION {
        return Err("not a wheelbot binary step reply (magic/version)".into());
    }
    if !(b.len() - BIN_HEADER).is_multiple_of(8) {
        return Err("binary step reply has a partial value".into());
    }
    let status = StepStatus::from_code(b[3]).ok_or("binary step reply: bad status")?;
    let f = |i: usize| f64::from_le_bytes(b[i..i + 8].try_into().expect("8 bytes"));
    let values = (BIN_HEADER..b.len()).step_by(8).map(f).collect();
    Ok((f(8), status, b[4] != 0, values))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn binary_round_trip_is_exact() {
        let v = [0.1, -2.5e-300, f64::MAX, 3.0];
        let b = encode_bin(5.386865925984, StepStatus::Discard, true, &v);
        let (t, s, term, back) = decode_bin(&b).unwrap();
        assert_eq!((t, s, term), (5.386865925984, StepStatus::Discard, true));
        assert_eq!(back, v);
        assert!(decode_bin(&b[..b.len() - 1]).is_err());
        assert!(decode_bin(b"XX").is_err());
    }

    #[test]
    fn json_floats_round_trip_bit_for_bit() {
        let xs: [f64; 5] = [
            0.1,
            1.0 / 3.0,
            5.287806690599123,
            2.2250738585072014e-308,
            -7.8e-10,
        ];
        for x in xs {
            let s = serde_json::to_string(&x).unwrap();
            assert_eq!(
                serde_json::from_str::<f64>(&s).unwrap().to_bits(),
                x.to_bits()
            );
        }
    }

    #[test]
    fn strict_parsing_refuses_duplicate_keys_at_any_depth() {
        let e = parse_strict(br#"{"m_p": 0.1, "m_p": 0.2}"#).unwrap_err();
        assert!(e.to_string().contains("duplicate key `m_p`"), "{e}");
        let e = parse_strict(br#"{"h": 0.001, "inputs": {"a": 1, "a": 2}}"#).unwrap_err();
        assert!(e.to_string().contains("duplicate key `a`"), "{e}");
        assert!(parse_strict(b"{} {}").is_err());
        // Floats still round trip exactly, as with serde_json itself.
        let v = parse_strict(br#"{"x": 5.287806690599123, "l": [1, true, null]}"#).unwrap();
        assert_eq!(v["x"].as_f64().unwrap(), 5.287806690599123);
        assert_eq!(v["l"], serde_json::json!([1, true, null]));
    }

    #[test]
    fn driver_ids_are_single_plain_key_chunks() {
        assert!(valid_driver_id("proxy-3f2a_1"));
        for bad in ["", "a/b", "*", "**", "a$b", "x?y", &"a".repeat(65)] {
            assert!(!valid_driver_id(bad), "{bad}");
        }
    }

    #[test]
    fn step_requests_refuse_unknown_fields() {
        assert!(serde_json::from_str::<StepRequest>(r#"{"h": 0.001, "hh": 1}"#).is_err());
        let r: StepRequest = serde_json::from_str(r#"{"until": 5.0}"#).unwrap();
        assert_eq!(r.until, Some(5.0));
    }
}
