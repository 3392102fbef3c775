//! A classic CAN frame as the protocol sees it (29-bit id, data or remote
//! request, up to 8 bytes), independent of the transport.

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Frame {
    /// 29-bit extended identifier.
    pub id: u32,
    /// A remote transmission request (a read) rather than data.
    pub rtr: bool,
    /// Data length code: the payload length, or for an RTR the length asked.
    pub len: u8,
    pub data: [u8; 8],
}

pub const EXTENDED_ID_MASK: u32 = 0x1FFF_FFFF;

impl Frame {
    pub fn data(id: u32, payload: &[u8]) -> Frame {
        assert!(
            payload.len() <= 8,
            "a classic CAN frame carries at most 8 bytes"
        );
        let mut data = [0; 8];
        data[..payload.len()].copy_from_slice(payload);
        Frame {
            id: id & EXTENDED_ID_MASK,
            rtr: false,
            len: payload.len() as u8,
            data,
        }
    }

    pub fn remote(id: u32, len: u8) -> Frame {
        Frame {
            id: id & EXTENDED_ID_MASK,
            rtr: true,
            len: len.min(8),
            data: [0; 8],
        }
    }

    pub fn payload(&self) -> &[u8] {
        if self.rtr {
            &[]
        } else {
            &self.data[..self.len as usize]
        }
    }
}
