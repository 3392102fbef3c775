//! The Tinymovr R5.1's CAN protocol (Avlos-based firmware 2.4 to 3.1).
//!
//! - ids: `endpoint | (hash & 0xFF) << 12 | node << 21` (29 bits: 12 for
//!   the endpoint, 9 for the hash byte, 8 for the node); a hash field of 0
//!   is a wildcard the firmware accepts (it is how the hash itself is read
//!   before the host knows it).
//! - a read is a remote (RTR) frame, answered by a data frame with the same
//!   id; a write is a data frame (no answer); a call is a frame with the
//!   arguments packed (RTR when there are none), answered only when it
//!   returns a value. Values are little-endian.

pub mod flags;
pub mod spec;

use crate::frame::Frame;
use spec::Ty;

pub const ID_EP_BITS: u32 = 0xFFF;

pub fn frame_id(node: u8, hash8: u8, ep: u16) -> u32 {
    (u32::from(ep) & ID_EP_BITS) | (u32::from(hash8) << 12) | (u32::from(node) << 21)
}

/// (node, hash8, endpoint) of an id.
pub fn split_id(id: u32) -> (u8, u8, u16) {
    (
        ((id >> 21) & 0xFF) as u8,
        ((id >> 12) & 0x1FF) as u8,
        (id & ID_EP_BITS) as u16,
    )
}

/// The heartbeat a device sends when it has been silent for a second:
/// extended id `0x700 | node`, the hash and four version characters.
pub fn heartbeat(node: u8, hash: u32, version: &[u8; 4]) -> Frame {
    let mut d = [0u8; 8];
    d[..4].copy_from_slice(&hash.to_le_bytes());
    d[4..].copy_from_slice(version);
    Frame::data(0x700 | u32::from(node), &d)
}

/// A typed value on the wire.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value {
    Bool(bool),
    U8(u8),
    U32(u32),
    F32(f32),
}

impl Value {
    pub fn encode(self) -> Vec<u8> {
        match self {
            Value::Bool(b) => vec![u8::from(b)],
            Value::U8(x) => vec![x],
            Value::U32(x) => x.to_le_bytes().to_vec(),
            Value::F32(x) => x.to_le_bytes().to_vec(),
        }
    }

    pub fn decode(ty: Ty, b: &[u8]) -> Result<Value, String> {
        if b.len() != ty.size() {
            return Err(format!(
                "a {ty:?} takes {} byte{}, got {}",
                ty.size(),
                if ty.size() == 1 { "" } else { "s" },
                b.len()
            ));
        }
        Ok(match ty {
            // The firmware sends a bool as 0 or 1; anything else is no
            // bool (it read as true: `motor.calibrated` = 2 was taken).
            Ty::Bool => match b[0] {
                0 => Value::Bool(false),
                1 => Value::Bool(true),
                x => return Err(format!("a Bool is 0 or 1, got {x}")),
            },
            Ty::U8 => Value::U8(b[0]),
            Ty::U32 => Value::U32(u32::from_le_bytes(b.try_into().expect("4"))),
            Ty::F32 => Value::F32(f32::from_le_bytes(b.try_into().expect("4"))),
            Ty::Call => return Err("a call has no value".into()),
        })
    }

    pub fn as_f64(self) -> f64 {
        match self {
            Value::Bool(b) => f64::from(u8::from(b)),
            Value::U8(x) => f64::from(x),
            Value::U32(x) => f64::from(x),
            Value::F32(x) => f64::from(x),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_short_reply_says_how_many_bytes_in_good_english() {
        let e = Value::decode(Ty::U8, &[]).unwrap_err();
        assert_eq!(e, "a U8 takes 1 byte, got 0");
        let e = Value::decode(Ty::F32, &[1, 2, 3]).unwrap_err();
        assert_eq!(e, "a F32 takes 4 bytes, got 3");
    }

    #[test]
    fn a_bool_is_0_or_1() {
        assert_eq!(Value::decode(Ty::Bool, &[0]).unwrap(), Value::Bool(false));
        assert_eq!(Value::decode(Ty::Bool, &[1]).unwrap(), Value::Bool(true));
        // The red team's (stop 16): 2 read as true.
        let e = Value::decode(Ty::Bool, &[2]).unwrap_err();
        assert_eq!(e, "a Bool is 0 or 1, got 2");
    }

    #[test]
    fn id_layout_matches_the_protocol() {
        // Node 1, hash byte 0x2e, endpoint 27 (velocity setpoint on 3.1.x).
        assert_eq!(frame_id(1, 0x2e, 27), 0x0022_E01B);
        assert_eq!(split_id(0x0022_E01B), (1, 0x2e, 27));
        // The first read of the hash: wildcard hash field.
        assert_eq!(frame_id(1, 0, 0), 0x0020_0000);
        // The hash field has 9 bits but carries one byte: bit 20 stays 0.
        assert_eq!(frame_id(255, 0xFF, 0xFFF), 0x1FEF_FFFF);
    }

    #[test]
    fn values_round_trip_little_endian() {
        assert_eq!(Value::F32(1000.0).encode(), vec![0x00, 0x00, 0x7a, 0x44]);
        assert_eq!(
            Value::decode(Ty::F32, &[0x00, 0x00, 0x7a, 0x44]).unwrap(),
            Value::F32(1000.0)
        );
        assert_eq!(
            Value::decode(Ty::U32, &957_896_750u32.to_le_bytes()).unwrap(),
            Value::U32(957_896_750)
        );
        assert!(Value::decode(Ty::F32, &[1, 2]).is_err());
    }
}
