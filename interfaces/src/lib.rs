//! The one shared contract of the TCT pipeline.
//!
//! Every stage library and, later, every process refers to these constants and plain value
//! types instead of repeating them: the integration step, the 16 ms sensor cycle, the layout of
//! the 1090 neurons in nine groups, and the values that cross a stage boundary.
//!
//! # Layout
//! - [`defaults`]: defaults several command lines state (prefix, robot id, pre-wake, ...).
//! - [`timing`]: `DT_MS`, `STEPS_PER_CYCLE`, `CYCLE_MS`.
//! - [`groups`]: the nine neuron groups, their index ranges and the four TCR→PY pathways.
//! - [`stage_values`]: what one stage hands the next each cycle (sensor reading, TCR currents,
//!   PY spike counts, velocity, dopamine release).
//! - [`msg`]: the shared-memory messages of the pipeline, one type per file.
//! - [`services`]: every service, its message type, publisher and subscribers.
//! - [`catch`]: when the robot has caught the target (the world decides with it, the reward
//!   follows from it).
//! - [`robot_link`]: the framed TCP protocol between the host and the robot.
//! - [`zenoh_keys`]: the zenoh key expressions.
//! - [`wire`]: the zenoh wire format: a bridged payload (version byte + postcard) and the
//!   status documents the bridge answers with.
//! - [`seeds`]: `stream_seed` and the named generator streams.
//! - [`ranges`]: range checks of configuration values whose errors name the value.

#![warn(missing_docs)]

pub mod catch;
pub mod defaults;
pub mod groups;
pub mod msg;
pub mod ranges;
pub mod robot_link;
pub mod seeds;
pub mod services;
pub mod stage_values;
pub mod timing;
pub mod wire;
pub mod zenoh_keys;

pub use catch::caught;
pub use groups::{GROUPS, Group, N_NEURONS, N_TCR, Pathway, Side};
pub use seeds::{stream_seed, streams};
pub use stage_values::{CycleSpikes, DopamineRelease, MotorCommand, SensorReading, TcrCurrents};
pub use timing::{CYCLE_MS, CYCLE_S, DT_MS, STEPS_PER_CYCLE};
