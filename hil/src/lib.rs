//! Hardware in the loop: the robot's motor driver, a Tinymovr R5.1 on CAN,
//! behind the same plant interface as the simulation.
//!
//! [`tinymovr`] is the protocol, [`transport`] SocketCAN (and an in-memory
//! bus), [`driver`] the host side with the driver's safety features,
//! [`emulator`] a Tinymovr in software, [`plant`] the HIL plant,
//! [`candump`] the frame log.

pub mod candump;
pub mod clock;
pub mod consistency;
pub mod driver;
pub mod emulator;
pub mod emulator_runner;
pub mod error;
pub mod frame;
pub mod loop_stats;
pub mod plant;
pub mod realtime;
pub mod rounds;
pub mod tinymovr;
pub mod transport;
