//! Frames in and out: SocketCAN through the `socketcan` crate, and an
//! in-memory bus for tests without a kernel.

use crate::frame::Frame;
use std::io;
use std::time::Duration;

/// What a read can bring besides a frame.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum BusEvent {
    Frame(Frame),
    /// An error frame from the controller (bus-off, error passive, ...).
    Error {
        bus_off: bool,
        description: String,
    },
}

pub trait Bus: Send {
    fn send(&mut self, f: &Frame) -> io::Result<()>;
    /// The next event, or `Ok(None)` after `timeout` with nothing.
    fn recv(&mut self, timeout: Duration) -> io::Result<Option<BusEvent>>;
}

impl<B: Bus + ?Sized> Bus for Box<B> {
    fn send(&mut self, f: &Frame) -> io::Result<()> {
        (**self).send(f)
    }
    fn recv(&mut self, timeout: Duration) -> io::Result<Option<BusEvent>> {
        (**self).recv(timeout)
    }
}

/// The names of the error class bits of a SocketCAN error frame
/// (linux/can/error.h), for the message that ends a run.
pub fn error_class_names(class: u32) -> String {
    const NAMES: [(u32, &str); 9] = [
        (0x001, "TX timeout"),
        (0x002, "lost arbitration"),
        (0x004, "controller problem"),
        (0x008, "protocol violation"),
        (0x010, "transceiver status"),
        (0x020, "no ACK on transmission"),
        (0x040, "bus-off"),
        (0x080, "bus error"),
        (0x100, "controller restarted"),
    ];
    let names: Vec<&str> = NAMES
        .iter()
        .filter(|(bit, _)| class & bit != 0)
        .map(|&(_, n)| n)
        .collect();
    if names.is_empty() {
        "no class bit set".into()
    } else {
        names.join(", ")
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn error_classes_are_named() {
        assert_eq!(super::error_class_names(0x20), "no ACK on transmission");
        assert_eq!(
            super::error_class_names(0x88),
            "protocol violation, bus error"
        );
        assert_eq!(super::error_class_names(0x40), "bus-off");
        assert_eq!(super::error_class_names(0), "no class bit set");
    }
}

pub mod socket {
    use super::*;
    use socketcan::{
        CanDataFrame, CanFilter, CanFrame, CanRemoteFrame, CanSocket, EmbeddedFrame, ExtendedId,
        Frame as _, Socket, SocketOptions,
    };

    /// A raw CAN socket on `interface`, receiving only frames whose ids
    /// match `filter` (`(id, mask)` pairs; empty for all) and error frames.
    pub struct SocketBus {
        sock: CanSocket,
    }

    impl SocketBus {
        pub fn open(interface: &str, filters: &[(u32, u32)]) -> io::Result<SocketBus> {
            let sock = CanSocket::open(interface)?;
            if !filters.is_empty() {
                // CAN_EFF_FLAG in id and mask: only extended frames match.
                let eff = 0x8000_0000u32;
                let fs: Vec<CanFilter> = filters
                    .iter()
                    .map(|&(id, mask)| CanFilter::new(id | eff, mask | eff))
                    .collect();
                sock.set_filters(&fs)?;
            }
            sock.set_error_filter_accept_all()?;
            Ok(SocketBus { sock })
        }
    }

    fn to_socketcan(f: &Frame) -> io::Result<CanFrame> {
        let id = ExtendedId::new(f.id).ok_or_else(|| io::Error::other("id beyond 29 bits"))?;
        let frame = if f.rtr {
            CanRemoteFrame::new_remote(id, f.len as usize).map(CanFrame::Remote)
        } else {
            CanDataFrame::new(id, f.payload()).map(CanFrame::Data)
        };
        frame.ok_or_else(|| io::Error::other("cannot build the CAN frame"))
    }

    impl Bus for SocketBus {
        fn send(&mut self, f: &Frame) -> io::Result<()> {
            self.sock.write_frame(&to_socketcan(f)?)
        }

        fn recv(&mut self, timeout: Duration) -> io::Result<Option<BusEvent>> {
            match self.sock.read_frame_timeout(timeout) {
                Ok(CanFrame::Data(d)) if d.is_extended() => {
                    Ok(Some(BusEvent::Frame(Frame::data(d.raw_id(), d.data()))))
                }
                Ok(CanFrame::Remote(r)) if r.is_extended() => Ok(Some(BusEvent::Frame(
                    Frame::remote(r.raw_id(), r.dlc() as u8),
                ))),
                // Standard-id frames are not Tinymovr's: skip them.
                Ok(CanFrame::Data(_)) | Ok(CanFrame::Remote(_)) => Ok(None),
                Ok(CanFrame::Error(e)) => {
                    let raw = e.raw_id();
                    // CAN_ERR_BUSOFF = 0x40 in the error class bits.
                    Ok(Some(BusEvent::Error {
                        bus_off: raw & 0x40 != 0,
                        description: format!(
                            "error frame, class 0x{raw:08X} ({})",
                            super::error_class_names(raw)
                        ),
                    }))
                }
                // A signal (SIGINT to stop the run) cuts the wait short:
                // nothing came; the caller looks at its deadline again.
                Err(e)
                    if matches!(
                        e.kind(),
                        io::ErrorKind::WouldBlock
                            | io::ErrorKind::TimedOut
                            | io::ErrorKind::Interrupted
                    ) =>
                {
                    Ok(None)
                }
                Err(e) => Err(e),
            }
        }
    }
}

pub mod memory {
    //! Two ends of a wire: what one sends the other receives.
    use super::*;
    use std::sync::mpsc::{channel, Receiver, RecvTimeoutError, Sender};

    pub struct MemoryBus {
        tx: Sender<Frame>,
        rx: Receiver<Frame>,
    }

    pub fn pair() -> (MemoryBus, MemoryBus) {
        let (a_tx, b_rx) = channel();
        let (b_tx, a_rx) = channel();
        (
            MemoryBus { tx: a_tx, rx: a_rx },
            MemoryBus { tx: b_tx, rx: b_rx },
        )
    }

    impl Bus for MemoryBus {
        fn send(&mut self, f: &Frame) -> io::Result<()> {
            self.tx
                .send(*f)
                .map_err(|_| io::Error::new(io::ErrorKind::BrokenPipe, "the other end is gone"))
        }

        fn recv(&mut self, timeout: Duration) -> io::Result<Option<BusEvent>> {
            match self.rx.recv_timeout(timeout) {
                Ok(f) => Ok(Some(BusEvent::Frame(f))),
                Err(RecvTimeoutError::Timeout) => Ok(None),
                Err(RecvTimeoutError::Disconnected) => Err(io::Error::new(
                    io::ErrorKind::BrokenPipe,
                    "the other end is gone",
                )),
            }
        }
    }
}
