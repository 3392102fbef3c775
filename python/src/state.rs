//! `get_state()`/`set_state()`: a simulator in the library's saved-state
//! format (`wheelbot::saved_state`, the envelope of the FMU's
//! fmi2SerializeFMUstate: magic, format, model id, checksum, postcard
//! payload), with the Python simulator as payload.

use crate::core::Core;
use crate::errors::{err, Kind};
use pyo3::prelude::*;
use wheelbot::saved_state::Envelope;

/// Format 1: the stepper, the master's clock, the first lift-off and
/// landing times, the run's end and the flight figures.
const FORMAT: u32 = 1;

fn envelope() -> Envelope {
    let id = format!("wheelbot.Sim {}", env!("CARGO_PKG_VERSION"));
    Envelope {
        reader: "wheelbot.Sim",
        format: FORMAT,
        model_id: wheelbot::fnv::fnv1a_64(id.as_bytes()),
    }
}

pub fn encode(c: &Core) -> PyResult<Vec<u8>> {
    envelope().encode(c).map_err(|e| err(Kind::State, e))
}

/// Decodes and checks a state as the FMU checks one it deserializes: the
/// envelope, then the stepper's invariants and the clocks' agreement.
pub fn decode(b: &[u8]) -> PyResult<Core> {
    let c: Core = envelope().decode(b).map_err(|e| err(Kind::State, e))?;
    let bad = |m: String| {
        err(
            Kind::State,
            format!("serialized state is inconsistent: {m}"),
        )
    };
    c.stepper.check_invariants().map_err(bad)?;
    let t = c.stepper.time();
    if !(c.time.is_finite() && (t - c.time).abs() <= 1e-9 * c.time.abs().max(1.0)) {
        return Err(bad("the stepper's time and the simulator's disagree".into()));
    }
    for x in [c.liftoff_time, c.landing_time] {
        if !(x == crate::core::NOT_YET || (x.is_finite() && x >= 0.0 && x <= c.time)) {
            return Err(bad("an event time that does not fit the clock".into()));
        }
    }
    if c.ended != c.stepper.terminated() {
        return Err(bad("the run's end and the stepper's disagree".into()));
    }
    Ok(c)
}
