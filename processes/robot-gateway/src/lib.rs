//! Robot gateway: the worlds a brain can drive. For now the linear 1-DOF world of the paper's
//! simulation (Fig. 4).
//!
//! # Layout
//! - [`linear_world`]: robot and target on a 100 cm line.
//! - [`diff_world`]: the two-wheeled Tabrizbot in 2-D; [`world`]: either of the two.
//! - [`schedule`]: the episodes of a run (evaluations, training, free run) and the paired trials.
//! - [`process`]: the robot-gateway process (sim backend) that drives the pipeline's clock.
//! - [`hardware`], [`process_hardware`]: the hardware backend: the TCP robot link and the process
//!   around it.

#![warn(missing_docs)]

pub mod diff_world;
pub mod hardware;
pub mod linear_world;
pub mod process;
pub mod process_hardware;
pub mod schedule;
pub mod world;

pub use diff_world::{DiffDriveConfig, DiffWorld};
pub use linear_world::{LinearWorld, Placement, WorldConfig};
pub use schedule::{EpisodeSpec, ScheduleOptions, TrialSet, schedule};
pub use world::{World, WorldKind};
