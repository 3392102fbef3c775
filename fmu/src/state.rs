//! The serialized form of an FMU state (fmi2SerializeFMUstate).
//!
//! Layout, little-endian:
//!
//! | bytes | field |
//! |---|---|
//! | 8 | magic `WPFMUST\0` |
//! | 4 | format version |
//! | 8 | model id: FNV-1a 64 of the GUID and the FMU's version |
//! | 8 | payload length |
//! | 8 | checksum: FNV-1a 64 over the header fields above and the payload |
//! | n | payload: the `Model` in postcard (floats as their 8 bytes, exact) |
//!
//! The magic and version reject foreign buffers, the model id a state of
//! another build of the FMU (whose variables or internals may differ), the
//! checksum corruption. Decoding never trusts the length field further than
//! the buffer it was given.

use crate::hash::{fnv1a_64, Fnv64};
use crate::model::{Model, Res};

const MAGIC: [u8; 8] = *b"WPFMUST\0";
/// Version 2: the step budget (`h_max`, `max_steps`) and the last step's
/// status joined the state. Version 3: `reference_file` and its table.
const FORMAT: u32 = 3;
pub const HEADER_LEN: usize = 8 + 4 + 8 + 8 + 8;

fn model_id() -> u64 {
    let mut s = String::from(crate::model_description::guid());
    s.push_str(env!("CARGO_PKG_VERSION"));
    fnv1a_64(s.as_bytes())
}

fn checksum(head: &[u8], payload: &[u8]) -> u64 {
    Fnv64::default().update(head).update(payload).finish()
}

pub fn encode(m: &Model) -> Res<Vec<u8>> {
    let payload =
        postcard::to_allocvec(m).map_err(|e| format!("cannot encode the FMU state: {e}"))?;
    let mut out = Vec::with_capacity(HEADER_LEN + payload.len());
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&FORMAT.to_le_bytes());
    out.extend_from_slice(&model_id().to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    let sum = checksum(&out, &payload);
    out.extend_from_slice(&sum.to_le_bytes());
    out.extend_from_slice(&payload);
    Ok(out)
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(b[at..at + 8].try_into().expect("8 bytes"))
}

/// Decodes a buffer made by [`encode`], exactly: a buffer longer than the
/// state it holds is refused too (the caller's size is part of the request).
pub fn decode(b: &[u8]) -> Res<Model> {
    if b.len() < HEADER_LEN || b[..8] != MAGIC {
        return Err("not a serialized state of this FMU (bad magic)".into());
    }
    let format = u32::from_le_bytes(b[8..12].try_into().expect("4 bytes"));
    if format != FORMAT {
        return Err(format!(
            "serialized state has format {format}, this FMU reads {FORMAT}"
        ));
    }
    if u64_at(b, 12) != model_id() {
        return Err(
            "serialized state comes from another build of this FMU (model id differs)".into(),
        );
    }
    let len = u64_at(b, 20);
    let avail = (b.len() - HEADER_LEN) as u64;
    if len > avail {
        return Err(format!(
            "serialized state is truncated: payload of {len} bytes, {avail} given"
        ));
    }
    if len < avail {
        return Err(format!(
            "serialized state has {} bytes after its payload of {len} (the size given is not the state's)",
            avail - len
        ));
    }
    let payload = &b[HEADER_LEN..HEADER_LEN + len as usize];
    if checksum(&b[..28], payload) != u64_at(b, 28) {
        return Err("serialized state is corrupt (checksum mismatch)".into());
    }
    let (m, rest): (Model, &[u8]) = postcard::take_from_bytes(payload)
        .map_err(|e| format!("serialized state does not decode: {e}"))?;
    if !rest.is_empty() {
        return Err("serialized state has trailing bytes in its payload".into());
    }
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
                    let sum = checksum(&b[..28], &b[HEADER_LEN..]);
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
