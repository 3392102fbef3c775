//! The Tinymovr driver's limits on the hardware-in-the-loop settings: what
//! its firmware's watchdog counter holds and the CAN node ids it takes.
//! The one statement of each: the variable table declares them
//! (`hil_watchdog`, `hil_node`), and the host driver (`wheelbot-hil`:
//! `hil-run --watchdog/--node`, `ConnectOptions::validate`) enforces them.
//! Plain numbers here, so that the table needs no CAN code.

/// The firmware's watchdog counts at 4 MHz / 32768 (its timeout reads
/// back rounded down to a count of these).
pub const WATCHDOG_TICK_HZ: f64 = 4e6 / 32768.0;

/// The driver's watchdog timeouts a host may ask for (s): what the
/// firmware's 16-bit counter holds, at least 2 of its ticks (one tick
/// could trip between any two frames).
pub const WATCHDOG_RANGE: (f64, f64) = (2.0 / WATCHDOG_TICK_HZ, 65535.0 / WATCHDOG_TICK_HZ);

/// Why [`WATCHDOG_RANGE`] is what it is, for messages.
pub const WATCHDOG_RANGE_WHY: &str = "the firmware's watchdog counts 2 to 65535 ticks of 8.192 ms";

/// The CAN node ids the firmware takes (`CAN_set_ID`: 1..=255; it
/// refuses 0).
pub const NODE_RANGE: (u8, u8) = (1, 255);
