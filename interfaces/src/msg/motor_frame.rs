use super::{Episode, Header, message};
use crate::MotorCommand;
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// Motor-command's output: the velocity for one cycle.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("tct::MotorFrame")]
pub struct MotorFrame {
    /// Header.
    pub header: Header,
    /// The episode (forwarded).
    pub episode: Episode,
    /// Signed velocity, cm/s; positive moves right.
    pub velocity_cm_s: f32,
    /// `SP_PY_R − SP_PY_L`, the spike difference the velocity came from.
    pub spike_difference: i32,
    /// Left wheel speed, cm/s (differential drive).
    pub left_cm_s: f32,
    /// Right wheel speed, cm/s (differential drive).
    pub right_cm_s: f32,
}

impl MotorFrame {
    /// As the world takes it.
    pub fn command(&self) -> MotorCommand {
        MotorCommand { velocity_cm_s: self.velocity_cm_s, left_cm_s: self.left_cm_s, right_cm_s: self.right_cm_s }
    }
}

message!(MotorFrame, "tct::MotorFrame", 56, 8);
