//! Payloads of the bridge (the schema the README documents).
//!
//! JSON by default. A query whose selector has `format=bin` (for example
//! `wheelbot/w/step?format=bin`) is answered in the compact binary form,
//! and a binary `step` request is the step size as 8 little-endian bytes.
//! JSON floats are printed shortest-round-trip and parsed exactly, so values
//! cross the bridge bit for bit either way.

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

/// `step` request: exactly one of `h` (a step size) or `until` (a target
/// time); `inputs` are set first, atomically with the step.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepRequest {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub h: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub until: Option<f64>,
    #[serde(default, skip_serializing_if = "Map::is_empty")]
    pub inputs: Map<String, Value>,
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
}

/// Error replies: the message, and what the FMU logged during the call.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ErrorReply {
    pub error: String,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub log: Vec<String>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StateRef {
    pub id: u64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time: Option<f64>,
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
    fn step_requests_refuse_unknown_fields() {
        assert!(serde_json::from_str::<StepRequest>(r#"{"h": 0.001, "hh": 1}"#).is_err());
        let r: StepRequest = serde_json::from_str(r#"{"until": 5.0}"#).unwrap();
        assert_eq!(r.until, Some(5.0));
    }
}
