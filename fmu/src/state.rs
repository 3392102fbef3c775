//! The serialized form of an FMU state (fmi2SerializeFMUstate): the
//! library's format (`wheelbot::saved_state`, whose doc gives the layout)
//! with the whole `Model` as its payload and, as model id, FNV-1a 64 of the
//! GUID and the FMU's version: a state of another build of the FMU (whose
//! variables or internals may differ) is refused. A decoded model is
//! checked as the setters would have checked it before it is used.

use crate::model::{Model, Res};
use wheelbot::saved_state::Envelope;
pub use wheelbot::saved_state::HEADER_LEN;

/// Version 2: the step budget (`h_max`, `max_steps`) and the last step's
/// status joined the state. Version 3: `reference_file` and its table.
const FORMAT: u32 = 3;

fn envelope() -> Envelope {
    let mut s = String::from(crate::model_description::guid());
    s.push_str(env!("CARGO_PKG_VERSION"));
    Envelope {
        reader: "this FMU",
        format: FORMAT,
        model_id: crate::hash::fnv1a_64(s.as_bytes()),
    }
}

pub fn encode(m: &Model) -> Res<Vec<u8>> {
    envelope().encode(m)
}

/// Decodes a buffer made by [`encode`], exactly: a buffer longer than the
/// state it holds is refused too (the caller's size is part of the request).
pub fn decode(b: &[u8]) -> Res<Model> {
    let m: Model = envelope().decode(b)?;
    m.check_invariants()
        .map_err(|e| format!("serialized state is inconsistent: {e}"))?;
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::variables::by_name;

    fn running_model() -> Model {
        let mut m = Model::new();
        m.set_integers(&[by_name("reference").unwrap().vr], &[1])
            .unwrap();
        m.enter_initialization_mode();
        m.exit_initialization_mode().unwrap();
        let mut t = 0.0;
        while t < 5.3 {
            t = m.do_step(t, 0.01).unwrap().time;
        }
        m
    }

    #[test]
    fn round_trip_is_exact_and_continues_bit_for_bit() {
        let mut a = running_model();
        let bytes = encode(&a).unwrap();
        let mut b = decode(&bytes).unwrap();
        assert_eq!(a, b);
        let t = a.time();
        let ra = a.do_step(t, 0.0137).unwrap();
        let rb = b.do_step(t, 0.0137).unwrap();
        assert_eq!(ra, rb);
        assert_eq!(a, b);
    }

    #[test]
    fn corrupt_and_foreign_buffers_are_refused() {
        let bytes = encode(&running_model()).unwrap();
        assert!(decode(&[]).is_err());
        assert!(decode(&bytes[..HEADER_LEN - 1]).is_err());
        assert!(decode(&bytes[..bytes.len() - 1]).is_err());
        for i in [
            0,
            9,
            13,
            21,
            29,
            HEADER_LEN,
            HEADER_LEN + 100,
            bytes.len() - 1,
        ] {
            let mut bad = bytes.clone();
            bad[i] ^= 0x40;
            assert!(decode(&bad).is_err(), "flipped byte {i} accepted");
        }
        let garbage: Vec<u8> = (0..4096u32)
            .map(|i| (i.wrapping_mul(2654435761) >> 13) as u8)
            .collect();
        assert!(decode(&garbage).is_err());
    }

    /// Every single 8-byte overwrite of the payload with NaN or an
    /// infinity, with the checksum recomputed (anyone can), is refused: a
    /// float the model reads is never taken unchecked.
    #[test]
    fn no_crafted_non_finite_float_is_accepted() {
        for contact in [0, 1] {
            let mut m = Model::new();
            m.set_integers(
                &[
                    by_name("reference").unwrap().vr,
                    by_name("contact_model").unwrap().vr,
                ],
                &[1, contact],
            )
            .unwrap();
            m.enter_initialization_mode();
            m.exit_initialization_mode().unwrap();
            let mut t = 0.0;
            while t < 5.33 {
                t = m.do_step(t, 0.01).unwrap().time;
            }
            let good = encode(&m).unwrap();
            for o in HEADER_LEN..good.len() - 8 {
                for v in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                    let mut b = good.clone();
                    b[o..o + 8].copy_from_slice(&v.to_le_bytes());
                    let sum = crate::hash::Fnv64::default()
                        .update(&b[..28])
                        .update(&b[HEADER_LEN..])
                        .finish();
                    b[28..36].copy_from_slice(&sum.to_le_bytes());
                    if let Ok(d) = decode(&b) {
                        assert!(
                            d == d,
                            "contact_model {contact}: NaN at payload byte {} accepted",
                            o - HEADER_LEN
                        );
                        let e = format!("{d:?}");
                        assert!(
                            !e.contains("inf"),
                            "contact_model {contact}: infinity at payload byte {} accepted",
                            o - HEADER_LEN
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn bytes_after_the_state_are_refused() {
        let mut bytes = encode(&running_model()).unwrap();
        bytes.push(0);
        let e = decode(&bytes).unwrap_err();
        assert!(e.contains("after its payload"), "{e}");
    }
}
