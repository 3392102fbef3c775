//! wheelbot-bridge: serve any FMI 2.0 Co-Simulation FMU on Eclipse Zenoh.
//!
//! [`server::Bridge`] loads the FMU through `fmi-import` and serves the key
//! space of [`keys`] with the payloads of [`protocol`] (both from
//! `wheelbot-bridge-protocol`, with the Rust client [`client::RemoteFmu`]).
//! [`served`] is the FMU side, without Zenoh, with what it checks before
//! the FMU sees a request in [`checks`] and its saved states in
//! [`state_store`]. [`proxy_pack`] writes the
//! proxy FMU of a served instance. [`cli`] is the `wheelbot-bridge`
//! program, which `wheelbot bridge` and `wheelbot proxy-fmu` run.

pub mod checks;
pub mod cli;
pub mod proxy_pack;
pub mod served;
pub mod server;
pub mod state_store;
pub mod token;

pub use wheelbot_bridge_protocol::{client, keys, protocol, proxy};

pub use client::RemoteFmu;
pub use server::{default_config, Bridge, Options};
