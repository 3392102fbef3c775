//! What can end a HIL session, and what became of the IDLE command.
//!
//! Every message names its cause; none claims an IDLE that was not sent.

use crate::tinymovr::flags;
use crate::tinymovr::spec::{Ep, FIRMWARES};
use std::fmt;
use std::time::Duration;

/// The driver's error and warning registers, read together.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DriverFlags {
    pub system: u8,
    pub controller: u8,
    pub motor: u8,
    pub onboard_sensor: u8,
    pub external_spi_sensor: u8,
    pub hall_sensor: u8,
    pub warnings: u8,
    pub controller_warnings: u8,
}

impl DriverFlags {
    /// The registers read for a report, in the order of the fields.
    pub const EPS: [Ep; 8] = [
        Ep::Errors,
        Ep::ControllerErrors,
        Ep::MotorErrors,
        Ep::OnboardSensorErrors,
        Ep::ExternalSpiSensorErrors,
        Ep::HallSensorErrors,
        Ep::Warnings,
        Ep::ControllerWarnings,
    ];

    pub fn from_bits(b: [u8; 8]) -> DriverFlags {
        DriverFlags {
            system: b[0],
            controller: b[1],
            motor: b[2],
            onboard_sensor: b[3],
            external_spi_sensor: b[4],
            hall_sensor: b[5],
            warnings: b[6],
            controller_warnings: b[7],
        }
    }

    fn bits(&self) -> [u8; 8] {
        [
            self.system,
            self.controller,
            self.motor,
            self.onboard_sensor,
            self.external_spi_sensor,
            self.hall_sensor,
            self.warnings,
            self.controller_warnings,
        ]
    }

    /// Any error bit (warnings are not errors: the firmware stays in
    /// closed loop with them).
    pub fn any_error(&self) -> bool {
        self.bits()[..6].iter().any(|&b| b != 0)
    }

    fn named(&self, range: std::ops::Range<usize>) -> String {
        let bits = self.bits();
        range
            .filter(|&i| bits[i] != 0)
            .map(|i| {
                let ep = Self::EPS[i];
                format!(
                    "{} {}",
                    crate::tinymovr::spec::def(ep).name,
                    flags::describe(ep, bits[i])
                )
            })
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// The error bits by name, e.g. `sensors.setup.onboard.errors READING_UNSTABLE`.
    pub fn errors(&self) -> String {
        self.named(0..6)
    }

    /// The warning bits by name (empty if none).
    pub fn warnings(&self) -> String {
        self.named(6..8)
    }
}

/// Whether the driver was commanded to IDLE when the session ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum IdleOutcome {
    Sent,
    /// The send failed; the driver's watchdog (if it was enabled) is what
    /// stops it.
    SendFailed(String),
    /// The firmware is not known: nothing but the hash read was sent (or
    /// not even that, when the run was stopped before it).
    NotSent,
    /// Nothing but reads went to the driver (no setting, no mode): IDLE
    /// would change nothing of ours, and could stop another host's run.
    OnlyReads,
}

impl fmt::Display for IdleOutcome {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            IdleOutcome::Sent => write!(f, "the driver was sent to IDLE"),
            IdleOutcome::SendFailed(e) => write!(
                f,
                "sending IDLE failed ({e}): the driver's watchdog, if it was enabled, is what stops it"
            ),
            IdleOutcome::NotSent => write!(
                f,
                "nothing but, at most, the protocol hash read was sent to the driver (not even IDLE)"
            ),
            IdleOutcome::OnlyReads => write!(
                f,
                "nothing but reads was sent to the driver (no setting, not even IDLE)"
            ),
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub enum HilError {
    UnknownFirmware(u32),
    /// A second device answers on the node id.
    TwoDevices {
        node: u8,
    },
    NoReply {
        endpoint: &'static str,
        missed: u32,
    },
    DriverErrors(DriverFlags),
    NotCalibrated,
    /// A written setting read back different from what was written (the
    /// firmware ignores out-of-range values silently).
    SettingRefused {
        endpoint: &'static str,
        wanted: f64,
        got: f64,
    },
    /// Closed loop ended without an error bit.
    LeftClosedLoop {
        state: u8,
        /// The longest time between two of our frames since closed loop
        /// was entered, and the watchdog timeout read back.
        longest_gap: Duration,
        watchdog: Duration,
    },
    /// A reply of the wrong size.
    MalformedReply {
        endpoint: &'static str,
        detail: String,
    },
    /// An estimate that cannot be true (NaN, infinite, beyond what the
    /// driver can measure or carry).
    BadMeasurement {
        endpoint: &'static str,
        value: f64,
        why: String,
    },
    /// A set-point the host refuses to send (nothing was sent).
    BadSetpoint(String),
    /// Bad settings given to the host (nothing was sent).
    BadOption(String),
    /// The loop fell behind the wall clock by more than the bound.
    FellBehind {
        time: f64,
        late: Duration,
        bound: Duration,
    },
    /// SIGINT, SIGTERM or SIGHUP.
    Interrupted(&'static str),
    /// At connect, the driver was already in closed loop (in `mode`):
    /// another host's run, or one that ended less than a watchdog timeout
    /// ago.
    Busy {
        mode: u8,
    },
    /// At connect, the pendulum was turning.
    NotAtRest {
        psi_dot: f64,
    },
    /// No valid reply for a watchdog timeout: the host stopped sending
    /// (its requests would keep the driver's watchdog from tripping).
    Blind {
        since: Duration,
        watchdog: Duration,
    },
    /// An output (the CAN log) could not be written.
    Output(String),
    Bus(String),
    Closed,
    /// The fault that ended the session, and what became of IDLE.
    Stopped {
        cause: Box<HilError>,
        idle: IdleOutcome,
    },
}

impl HilError {
    /// The fault itself (without the IDLE outcome).
    pub fn cause(&self) -> &HilError {
        match self {
            HilError::Stopped { cause, .. } => cause.cause(),
            e => e,
        }
    }

    /// What became of IDLE, if the session was ended by this error.
    pub fn idle(&self) -> Option<&IdleOutcome> {
        match self {
            HilError::Stopped { idle, .. } => Some(idle),
            _ => None,
        }
    }
}

impl fmt::Display for HilError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            HilError::UnknownFirmware(h) => write!(
                f,
                "the driver reports protocol hash {h} (0x{h:08x}), which no supported firmware has (supported: {})",
                FIRMWARES.iter().map(|f| format!("{} 0x{:08x}", f.name, f.hash)).collect::<Vec<_>>().join(", ")
            ),
            HilError::TwoDevices { node } => write!(
                f,
                "two devices answer on node {node}: reads are answered twice (give each Tinymovr its own node id, `can_id` in Tinymovr Studio; with two on one id, IDLE may not hold: each one's replies on `controller.state` read as writes to the other)"
            ),
            HilError::NoReply { endpoint, missed } => {
                write!(f, "no reply to `{endpoint}` ({missed} missed in a row)")
            }
            HilError::DriverErrors(flags) => {
                write!(f, "the driver reports errors: {}", flags.errors())?;
                let w = flags.warnings();
                if !w.is_empty() {
                    write!(f, " (warnings: {w})")?;
                }
                write!(f, "; they are latched until a reset")
            }
            HilError::NotCalibrated => write!(f, "the driver is not calibrated: calibrate it first"),
            HilError::SettingRefused { endpoint, wanted, got } => {
                write!(f, "the driver did not take `{endpoint}` = {wanted} (reads back {got})")
            }
            HilError::LeftClosedLoop { state, longest_gap, watchdog } => {
                write!(f, "the driver left closed loop (state {state}) with no error bit set; ")?;
                if longest_gap > watchdog {
                    write!(
                        f,
                        "its watchdog: our frames paused for {:.1} ms, longer than its timeout of {:.1} ms",
                        longest_gap.as_secs_f64() * 1e3,
                        watchdog.as_secs_f64() * 1e3
                    )
                } else {
                    write!(
                        f,
                        "not its watchdog (our longest pause, {:.1} ms, is within its {:.1} ms): another host, a reset or a power loss",
                        longest_gap.as_secs_f64() * 1e3,
                        watchdog.as_secs_f64() * 1e3
                    )
                }
            }
            HilError::MalformedReply { endpoint, detail } => {
                write!(f, "malformed reply to `{endpoint}`: {detail}")
            }
            HilError::BadMeasurement { endpoint, value, why } => {
                write!(f, "the driver's `{endpoint}` reads {value}: {why}")
            }
            HilError::BadSetpoint(e) => write!(f, "set-point refused (not sent): {e}"),
            HilError::BadOption(e) => write!(f, "bad HIL setting: {e}"),
            HilError::FellBehind { time, late, bound } => write!(
                f,
                "the loop fell behind the wall clock by {:.1} ms at t = {time:.4} s (bound {:.1} ms)",
                late.as_secs_f64() * 1e3,
                bound.as_secs_f64() * 1e3
            ),
            HilError::Interrupted(sig) => write!(f, "interrupted by {sig}"),
            HilError::Busy { mode } => write!(
                f,
                "the driver is already in closed loop ({} mode): another host is driving it, or one that stopped is still within its watchdog timeout; this host leaves it alone",
                if *mode == crate::tinymovr::spec::MODE_VELOCITY { "velocity" } else if *mode == crate::tinymovr::spec::MODE_CURRENT { "current" } else { "another" }
            ),
            HilError::NotAtRest { psi_dot } => write!(
                f,
                "the robot must be at rest when the run starts: psi_dot reads {psi_dot:.3} rad/s (beyond {} rad/s)",
                crate::driver::AT_REST_PSI_DOT
            ),
            HilError::Blind { since, watchdog } => write!(
                f,
                "no valid reply from the driver for {:.1} ms, its watchdog timeout ({:.1} ms): stopped sending (our requests would keep its watchdog from tripping)",
                since.as_secs_f64() * 1e3,
                watchdog.as_secs_f64() * 1e3
            ),
            HilError::Output(e) => write!(f, "output: {e}"),
            HilError::Bus(e) => write!(f, "CAN bus: {e}"),
            HilError::Closed => write!(f, "the connection to the driver is closed (after a fault)"),
            HilError::Stopped { cause, idle } => write!(f, "{cause}; {idle}"),
        }
    }
}

impl std::error::Error for HilError {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sensor_fault_is_named() {
        let f = DriverFlags {
            onboard_sensor: crate::tinymovr::spec::SENSOR_ERROR_READING_UNSTABLE,
            ..DriverFlags::default()
        };
        assert!(f.any_error());
        let msg = HilError::DriverErrors(f).to_string();
        assert!(
            msg.contains("sensors.setup.onboard.errors READING_UNSTABLE"),
            "{msg}"
        );
        assert!(!msg.contains("watchdog"), "{msg}");
    }

    #[test]
    fn warnings_alone_are_no_error() {
        let f = DriverFlags {
            controller_warnings: 2,
            ..DriverFlags::default()
        };
        assert!(!f.any_error());
        assert_eq!(f.warnings(), "controller.warnings CURRENT_LIMITED");
    }

    #[test]
    fn only_a_sent_idle_is_claimed() {
        let e = HilError::Stopped {
            cause: Box::new(HilError::UnknownFirmware(7)),
            idle: IdleOutcome::NotSent,
        };
        assert!(!e.to_string().contains("sent to IDLE"), "{e}");
        let e = HilError::Stopped {
            cause: Box::new(HilError::Bus("x".into())),
            idle: IdleOutcome::SendFailed("broken pipe".into()),
        };
        assert!(!e.to_string().contains("sent to IDLE"), "{e}");
        assert!(matches!(e.cause(), HilError::Bus(_)));
    }
}
