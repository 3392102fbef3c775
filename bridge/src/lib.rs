//! wheelbot-bridge: serve any FMI 2.0 Co-Simulation FMU on Eclipse Zenoh.
//!
//! [`server::Bridge`] loads the FMU through `fmi-import` and serves the key
//! space of [`keys`] with the payloads of [`protocol`]; [`client::RemoteFmu`]
//! is the Rust client. [`cli`] is `wheelbot bridge`.

pub mod cli;
pub mod client;
pub mod keys;
pub mod protocol;
pub mod served;
pub mod server;

pub use client::RemoteFmu;
pub use server::{default_config, Bridge, Options};
