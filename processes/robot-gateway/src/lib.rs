//! Robot gateway: the robot the brain drives, and the pipeline's cycle clock.
//!
//! The robot is the simulated world (the paper's linear 1-DOF world of Fig. 4, or the
//! two-wheeled one) playing the run's schedule, or a real robot (or `tct robot-emulator`) over
//! the TCP robot link. One cycle clock drives either through the [`Robot`] trait; only
//! [`process`] talks to other processes.
//!
//! # Layout
//! - [`linear_world`]: robot and target on a 100 cm line.
//! - [`diff_world`]: the two-wheeled Tabrizbot in 2-D; [`world`]: either of the two.
//! - [`schedule`]: the episodes of a run (evaluations, training, free run) and the paired trials.
//! - [`robot`]: the [`Robot`] trait, what the cycle clock needs of a robot.
//! - [`cycle_clock`]: the cycle clock over any robot (lockstep or wall clock, deadline misses).
//! - [`sim_robot`]: the simulated world and its schedule as a robot.
//! - [`hardware`]: the TCP robot link (10 Hz, reconnects, safety stops);
//!   [`hardware_robot`]: the robot behind it as a robot of the clock (stale readings, outages).
//! - [`replay_robot`]: a recording's robot states played back, the commands compared.
//! - [`result`]: what the gateway reports at the end ([`GatewayResult`]).
//! - [`process`]: the robot-gateway process: its command line and the ports around the clock.

#![warn(missing_docs)]

pub mod cycle_clock;
pub mod diff_world;
pub mod hardware;
pub mod hardware_robot;
pub mod linear_world;
pub mod process;
pub mod replay_robot;
pub mod result;
pub mod robot;
pub mod schedule;
pub mod sim_robot;
pub mod world;

pub use diff_world::{DiffDriveConfig, DiffWorld};
pub use linear_world::{LinearWorld, Placement, WorldConfig};
pub use result::GatewayResult;
pub use robot::Robot;
pub use schedule::{EpisodeSpec, ScheduleOptions, TrialSet, schedule};
pub use world::{World, WorldKind};
