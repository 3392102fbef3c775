//! Hardware in the loop inside the FMU: with `hil = 1` the plant is the
//! real motor driver (a Tinymovr on the SocketCAN interface named by
//! `hil_interface`, which must be given: the FMU never talks to hardware
//! by default) instead of the simulated motor.
//!
//! A hardware run cannot be copied, restored or serialized: the handle is
//! shared by clones (so an FMU state taken of it is refused, not duplicated)
//! and never serialized.

use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::sync::{Arc, Mutex};
use std::time::Duration;
use wheelbot::sim::Config;
use wheelbot_hil::driver::{ConnectOptions, Tinymovr};
use wheelbot_hil::plant::HilPlant;
use wheelbot_hil::transport::socket::SocketBus;

/// The HIL settings (FMU parameters).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HilSettings {
    pub enabled: bool,
    pub interface: String,
    pub node: i32,
    /// The driver's watchdog timeout (s).
    pub watchdog: f64,
    /// Every frame to this file in candump log format ("" for none).
    pub can_log: String,
}

impl Default for HilSettings {
    fn default() -> Self {
        HilSettings {
            enabled: false,
            interface: String::new(),
            node: 1,
            watchdog: 0.1,
            can_log: String::new(),
        }
    }
}

#[derive(Clone, Default)]
pub struct HilHandle(pub Option<Arc<Mutex<HilPlant>>>);

impl std::fmt::Debug for HilHandle {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(if self.0.is_some() {
            "HilHandle(connected)"
        } else {
            "HilHandle(none)"
        })
    }
}

impl PartialEq for HilHandle {
    fn eq(&self, other: &Self) -> bool {
        match (&self.0, &other.0) {
            (None, None) => true,
            (Some(a), Some(b)) => Arc::ptr_eq(a, b),
            _ => false,
        }
    }
}

impl Serialize for HilHandle {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_unit()
    }
}

impl<'de> Deserialize<'de> for HilHandle {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        <()>::deserialize(d)?;
        Ok(HilHandle(None))
    }
}

/// Connects to the driver and builds the HIL plant (at fmi2ExitInitializationMode).
pub fn connect(s: &HilSettings, cfg: Config) -> Result<HilHandle, String> {
    if s.interface.trim().is_empty() {
        return Err(
            "`hil` = 1 needs `hil_interface`, the SocketCAN interface of the driver (e.g. can0)"
                .into(),
        );
    }
    // fmi2SetReal and fmi2SetInteger took only values within the declared
    // ranges, which are the host driver's own (`wheelbot_hil::driver`):
    // these say so in its words should a value get here otherwise.
    let (lo, hi) = wheelbot_hil::driver::NODE_RANGE;
    let node = u8::try_from(s.node)
        .ok()
        .filter(|n| (lo..=hi).contains(n))
        .ok_or_else(|| {
            format!(
                "`hil_node` must be within {}, got {}",
                wheelbot_hil::driver::range_text(lo, hi),
                s.node
            )
        })?;
    let (lo, hi) = wheelbot_hil::driver::WATCHDOG_RANGE;
    if !(lo..=hi).contains(&s.watchdog) {
        return Err(format!(
            "`hil_watchdog` must be within {} s ({}), got {}",
            wheelbot_hil::driver::range_text(lo, hi),
            wheelbot_hil::driver::WATCHDOG_RANGE_WHY,
            s.watchdog
        ));
    }
    let p = cfg.params;
    let defaults = ConnectOptions::default();
    let watchdog = Duration::from_secs_f64(s.watchdog);
    let opts = ConnectOptions {
        node,
        watchdog,
        // The FMU has no setting of its own for these: the replies a run
        // may miss in a row must end within the watchdog, so the default
        // timeout shrinks for a short one (16 ms at the shortest: 5.5 ms,
        // against the driver's ~0.5 ms to answer), and every hil_watchdog
        // the model description declares can be used.
        reply_timeout: defaults.reply_timeout.min(
            Duration::from_secs_f64(wheelbot_hil::driver::counted_watchdog(s.watchdog))
                / defaults.max_missed.max(1),
        ),
        current_limit: p.tau_max / p.k_t,
        current_mode: cfg.control == wheelbot::control::ControlMode::Torque,
        ..defaults
    };
    // The relations between the settings (the reply timeout within the
    // watchdog), before the bus is opened.
    opts.validate().map_err(|e| e.to_string())?;
    let bus = SocketBus::open(&s.interface, &[(u32::from(node) << 21, 0xFF << 21)])
        .map_err(|e| format!("`hil_interface` {}: {e}", s.interface))?;
    let log = if s.can_log.is_empty() {
        None
    } else {
        Some(
            wheelbot_hil::candump::CanLog::create(std::path::Path::new(&s.can_log), &s.interface)
                .map_err(|e| format!("`hil_can_log` {}: {e}", s.can_log))?,
        )
    };
    let driver = Tinymovr::connect(Box::new(bus), opts, log).map_err(|e| e.to_string())?;
    let plant = HilPlant::new(driver, cfg).map_err(|e| e.to_string())?;
    Ok(HilHandle(Some(Arc::new(Mutex::new(plant)))))
}
