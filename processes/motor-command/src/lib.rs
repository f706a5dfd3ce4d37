//! Motor command: the paper's readout `Vel = SP_PY_R − SP_PY_L` (Eq. 10), spikes counted over
//! one 16 ms cycle, turned into a velocity with a gain and clamped to the robot's top speed.
//!
//! # Layout
//! - this file: [`MotorConfig`] and [`MotorConfig::command`], the pure stage.
//! - [`process`]: the motor-command process (spike counts in, motor frame out).

#![warn(missing_docs)]

pub mod process;

use serde::{Deserialize, Serialize};
use tct_interfaces::{CycleSpikes, Group, MotorCommand};

/// Parameters of the readout.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorConfig {
    /// cm/s per spike of difference between PY_R and PY_L in one cycle.
    pub gain_cm_s_per_spike: f32,
    /// Top speed, cm/s.
    pub max_speed_cm_s: f32,
    /// Differential drive: cm/s of a wheel per spike of its PY half in one cycle.
    #[serde(default = "default_wheel_gain")]
    pub wheel_gain_cm_s_per_spike: f32,
    /// Differential drive: top wheel speed, cm/s.
    #[serde(default = "default_wheel_max")]
    pub max_wheel_cm_s: f32,
    /// Differential drive: spikes per cycle subtracted from each PY half before the gain (a
    /// wheel turns backwards below it).
    #[serde(default)]
    pub wheel_offset_spikes: f32,
}

fn default_wheel_gain() -> f32 {
    MotorConfig::LINEAR.wheel_gain_cm_s_per_spike
}

fn default_wheel_max() -> f32 {
    MotorConfig::LINEAR.max_wheel_cm_s
}

impl MotorConfig {
    /// The linear robot of the simulation (SPEC: 2 cm/s per spike, top speed 20 cm/s); for the
    /// differential drive 0.6 cm/s of a wheel per spike of its PY half, up to 60 cm/s (about 27
    /// cm/s per wheel at the untrained ~46 spikes per cycle; 0.3 and 20 gave 13 catches in 3000 s
    /// of training against 19, seed 1).
    pub const LINEAR: MotorConfig = MotorConfig {
        gain_cm_s_per_spike: 2.0,
        max_speed_cm_s: 20.0,
        wheel_gain_cm_s_per_spike: 1.5,
        max_wheel_cm_s: 40.0,
        wheel_offset_spikes: 40.0,
    };

    /// Checks ranges.
    pub fn validate(&self) -> Result<(), String> {
        use tct_interfaces::ranges::{at_least, finite};
        at_least("[motor] gain_cm_s_per_spike", self.gain_cm_s_per_spike, 0.0)?;
        at_least("[motor] max_speed_cm_s", self.max_speed_cm_s, 0.0)?;
        at_least("[motor] wheel_gain_cm_s_per_spike", self.wheel_gain_cm_s_per_spike, 0.0)?;
        at_least("[motor] max_wheel_cm_s", self.max_wheel_cm_s, 0.0)?;
        finite("[motor] wheel_offset_spikes", self.wheel_offset_spikes)
    }

    /// The command for one cycle's spikes; positive moves right.
    pub fn command(&self, spikes: &CycleSpikes) -> MotorCommand {
        let diff = spikes.of(Group::PyR) as f32 - spikes.of(Group::PyL) as f32;
        let v = (diff * self.gain_cm_s_per_spike).clamp(-self.max_speed_cm_s, self.max_speed_cm_s);
        let wheel = |g: Group| {
            ((spikes.of(g) as f32 - self.wheel_offset_spikes) * self.wheel_gain_cm_s_per_spike)
                .clamp(-self.max_wheel_cm_s, self.max_wheel_cm_s)
        };
        MotorCommand { velocity_cm_s: v, left_cm_s: wheel(Group::PyL), right_cm_s: wheel(Group::PyR) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spikes(r: u32, l: u32) -> CycleSpikes {
        let mut s = CycleSpikes::default();
        s.0[Group::PyR.index()] = r;
        s.0[Group::PyL.index()] = l;
        s.0[Group::ExIn.index()] = 1000; // other groups do not move the robot
        s
    }

    #[test]
    fn right_minus_left_times_gain_clamped() {
        let m = MotorConfig::LINEAR;
        assert_eq!(m.command(&spikes(5, 2)).velocity_cm_s, 6.0);
        assert_eq!(m.command(&spikes(2, 5)).velocity_cm_s, -6.0);
        assert_eq!(m.command(&spikes(7, 7)).velocity_cm_s, 0.0);
        assert_eq!(m.command(&spikes(100, 0)).velocity_cm_s, 20.0);
        assert_eq!(m.command(&spikes(0, 100)).velocity_cm_s, -20.0);
    }
}
