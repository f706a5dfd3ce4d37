//! The robot emulator: a TCP server that behaves like the Tabrizbot's firmware (paper Algorithm
//! A1), so the gateway's hardware backend runs without the robot.
//!
//! A tool beside the pipeline, not a part of it: it speaks only the robot link protocol
//! (`tct_interfaces::robot_link`, docs/robot-link.md), no iceoryx2 and no zenoh.
//!
//! - [`emulator`]: the robot: sensors, motors, watchdog, injectable link faults.
//! - [`cli`]: its command line, shared by the `robot-emulator` binary and `tct robot-emulator`
//!   (the one the tests start), and by `tct table5` for the emulator settings.

pub mod cli;
pub mod emulator;

pub use cli::{EmulatorArgs, FaultArgs};
pub use emulator::{Drive, Emulator, EmulatorConfig};
