//! The serialized form of a simulator's state: the FMU's
//! (fmi2SerializeFMUstate) and the Python package's `Sim.get_state()`, one
//! format with one implementation.
//!
//! Layout, little-endian:
//!
//! | bytes | field |
//! |---|---|
//! | 8 | magic `WPFMUST\0` |
//! | 4 | format version |
//! | 8 | model id: a hash of what wrote it (the FMU: its GUID and version) |
//! | 8 | payload length |
//! | 8 | checksum: FNV-1a 64 over the header fields above and the payload |
//! | n | payload: the state in postcard (floats as their 8 bytes, exact) |
//!
//! The magic and version reject foreign buffers, the model id a state of
//! another writer or another build of it (whose internals may differ), the
//! checksum corruption. Decoding never trusts the length field further than
//! the buffer it was given. A decoded state has only passed these checks:
//! the reader checks its contents (`Stepper::check_invariants`) before use.

use crate::fnv::Fnv64;
use serde::de::DeserializeOwned;
use serde::Serialize;

const MAGIC: [u8; 8] = *b"WPFMUST\0";
/// Bytes before the payload.
pub const HEADER_LEN: usize = 8 + 4 + 8 + 8 + 8;

/// Who writes and reads a kind of state, for the header and the messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Envelope {
    /// The reader, as messages name it ("this FMU").
    pub reader: &'static str,
    /// The payload's format version.
    pub format: u32,
    /// Tells writers (and their builds) apart.
    pub model_id: u64,
}

fn checksum(head: &[u8], payload: &[u8]) -> u64 {
    Fnv64::default().update(head).update(payload).finish()
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(b[at..at + 8].try_into().expect("8 bytes"))
}

impl Envelope {
    pub fn encode<T: Serialize>(&self, state: &T) -> Result<Vec<u8>, String> {
        let payload = postcard::to_allocvec(state)
            .map_err(|e| format!("cannot encode the {} state: {e}", self.short()))?;
        let mut out = Vec::with_capacity(HEADER_LEN + payload.len());
        out.extend_from_slice(&MAGIC);
        out.extend_from_slice(&self.format.to_le_bytes());
        out.extend_from_slice(&self.model_id.to_le_bytes());
        out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        let sum = checksum(&out, &payload);
        out.extend_from_slice(&sum.to_le_bytes());
        out.extend_from_slice(&payload);
        Ok(out)
    }

    /// Decodes a buffer made by [`Envelope::encode`] with the same
    /// envelope, exactly: a buffer longer than the state it holds is
    /// refused too (the caller's size is part of the request).
    pub fn decode<T: DeserializeOwned>(&self, b: &[u8]) -> Result<T, String> {
        let reader = self.reader;
        if b.len() < HEADER_LEN || b[..8] != MAGIC {
            return Err(format!("not a serialized state of {reader} (bad magic)"));
        }
        let format = u32::from_le_bytes(b[8..12].try_into().expect("4 bytes"));
        if format != self.format {
            return Err(format!(
                "serialized state has format {format}, {reader} reads {}",
                self.format
            ));
        }
        if u64_at(b, 12) != self.model_id {
            return Err(format!(
                "serialized state comes from another build of {reader} (model id differs)"
            ));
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
        let (m, rest): (T, &[u8]) = postcard::take_from_bytes(payload)
            .map_err(|e| format!("serialized state does not decode: {e}"))?;
        if !rest.is_empty() {
            return Err("serialized state has trailing bytes in its payload".into());
        }
        Ok(m)
    }

    /// "FMU" of "this FMU", for the encoder's message.
    fn short(&self) -> &'static str {
        self.reader.strip_prefix("this ").unwrap_or(self.reader)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const E: Envelope = Envelope {
        reader: "this test",
        format: 7,
        model_id: 0x1234,
    };

    #[test]
    fn round_trip_is_exact_and_other_envelopes_are_refused() {
        let x = (0.1f64, -3i32, vec![f64::MIN_POSITIVE, 1e300]);
        let b = E.encode(&x).unwrap();
        assert_eq!(E.decode::<(f64, i32, Vec<f64>)>(&b).unwrap(), x);
        let other_id = Envelope { model_id: 1, ..E };
        let e = other_id.decode::<(f64, i32, Vec<f64>)>(&b).unwrap_err();
        assert!(e.contains("another build of this test"), "{e}");
        let other_format = Envelope { format: 8, ..E };
        let e = other_format.decode::<(f64, i32, Vec<f64>)>(&b).unwrap_err();
        assert!(e.contains("format 7, this test reads 8"), "{e}");
        for i in 0..b.len() {
            let mut bad = b.clone();
            bad[i] ^= 0x10;
            assert!(E.decode::<(f64, i32, Vec<f64>)>(&bad).is_err(), "byte {i}");
        }
        assert!(E.decode::<(f64, i32, Vec<f64>)>(&b[..b.len() - 1]).is_err());
    }
}
