//! `--can-log FILE`: every frame in candump's log format, the form
//! `candump -l` writes and python-can's `can.CanutilsLogReader` reads:
//! `(1700000000.123456) can0 0A012345#0102` for data,
//! `(1700000000.123456) can0 0A012345#R4` for a remote request of length 4.
//! Extended ids are written with 8 hex digits, which marks them extended.

use crate::frame::Frame;
use std::io::{self, BufWriter, Write};
use std::time::{SystemTime, UNIX_EPOCH};

pub struct CanLog {
    out: BufWriter<std::fs::File>,
    interface: String,
}

/// One log line (without the newline) at time `t` (seconds since the epoch).
pub fn line(t: f64, interface: &str, f: &Frame) -> String {
    let mut s = format!("({t:.6}) {interface} {:08X}#", f.id);
    if f.rtr {
        s.push_str(&format!("R{}", f.len));
    } else {
        for b in f.payload() {
            s.push_str(&format!("{b:02X}"));
        }
    }
    s
}

impl CanLog {
    pub fn create(path: &std::path::Path, interface: &str) -> io::Result<CanLog> {
        Ok(CanLog {
            out: BufWriter::new(std::fs::File::create(path)?),
            interface: interface.to_string(),
        })
    }

    pub fn log(&mut self, f: &Frame) -> io::Result<()> {
        let t = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map(|d| d.as_secs_f64())
            .unwrap_or(0.0);
        writeln!(self.out, "{}", line(t, &self.interface, f))
    }

    pub fn flush(&mut self) -> io::Result<()> {
        self.out.flush()
    }
}

impl Drop for CanLog {
    fn drop(&mut self) {
        let _ = self.out.flush();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_in_candump_format() {
        let d = Frame::data(0x0A01_2345, &[1, 2, 0xAB]);
        assert_eq!(line(12.5, "vcan0", &d), "(12.500000) vcan0 0A012345#0102AB");
        let r = Frame::remote(0x20_1001, 4);
        assert_eq!(line(1.0, "can0", &r), "(1.000000) can0 00201001#R4");
    }
}
