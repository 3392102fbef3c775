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
    if !(s.watchdog.is_finite() && s.watchdog > 0.0) {
        return Err(format!(
            "`hil_watchdog` must be positive, got {}",
            s.watchdog
        ));
    }
    let node = u8::try_from(s.node)
        .map_err(|_| format!("`hil_node` must be within 0..255, got {}", s.node))?;
    let p = cfg.params;
    let opts = ConnectOptions {
        node,
        watchdog: Duration::from_secs_f64(s.watchdog),
        current_limit: p.tau_max / p.k_t,
        current_mode: cfg.control == wheelbot::control::ControlMode::Torque,
        ..ConnectOptions::default()
    };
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
