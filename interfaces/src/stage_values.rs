//! The values one stage hands the next each 16 ms cycle.
//!
//! These are plain, fixed-size `Copy` types; the pipeline turns them into shared-memory messages
//! without changing what they mean.

use crate::groups::{GROUPS, Group, N_TCR};
use serde::{Deserialize, Serialize};

/// What the robot's two distance sensors read in one cycle.
///
/// A distance is `None` when nothing is within the sensor's range on that side.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct SensorReading {
    /// Distance to the target on the right, cm.
    pub right_cm: Option<f32>,
    /// Distance to the target on the left, cm.
    pub left_cm: Option<f32>,
}

/// Input current of every TCR neuron (TCR_R first, then TCR_L), held for one cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TcrCurrents(pub [f32; N_TCR]);

impl Default for TcrCurrents {
    fn default() -> Self {
        TcrCurrents([0.0; N_TCR])
    }
}

/// Spikes counted per group over one cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct CycleSpikes(pub [u32; GROUPS.len()]);

impl CycleSpikes {
    /// Spikes of one group.
    pub fn of(&self, group: Group) -> u32 {
        self.0[group.index()]
    }
}

/// Dopamine released into the network at the start of a cycle (added to the phasic level `d`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct DopamineRelease {
    /// Amount added to `d`, in the brain's dopamine units.
    pub amount: f32,
}

/// The command that moves the robot for one cycle: the linear robot takes the velocity, the
/// differential-drive robot the two wheel speeds.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct MotorCommand {
    /// Signed velocity, cm/s; positive moves right.
    pub velocity_cm_s: f32,
    /// Left wheel speed, cm/s (driven by PY_L).
    pub left_cm_s: f32,
    /// Right wheel speed, cm/s (driven by PY_R).
    pub right_cm_s: f32,
}
