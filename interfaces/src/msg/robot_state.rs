use super::{Episode, Header, message};
use crate::SensorReading;
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// What the robot gateway reads each cycle: the raw sensor readings and the robot's state.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("tct::RobotState")]
pub struct RobotState {
    /// Header (this is where `sample_ns` is set).
    pub header: Header,
    /// The episode.
    pub episode: Episode,
    /// Right distance, cm (valid when bit 0 of `in_range` is set).
    pub right_cm: f32,
    /// Left distance, cm (valid when bit 1 of `in_range` is set).
    pub left_cm: f32,
    /// Which readings are in range (bits 0 and 1), and bit 2 ([`RobotState::STALE`]): the
    /// robot has not answered for a while, so this state carries no reading at all.
    pub in_range: u32,
    /// `> 0`: the previous cycle's move caught the target, which had been there this many
    /// cycles (the reward for it is released this cycle).
    pub caught_after_cycles: u32,
    /// Robot position, cm (simulation; the hardware reports odometry or 0).
    pub robot_cm: f32,
    /// Target position, cm (simulation only).
    pub target_cm: f32,
    /// Catches since the gateway started.
    pub catches: u64,
}

impl RobotState {
    /// Bit of `in_range`: no fresh report from the robot (hardware link down or silent).
    pub const STALE: u32 = 1 << 2;

    /// Marks the state as having no fresh reading: nothing in range, flagged stale.
    pub fn mark_stale(&mut self) {
        self.set_reading(SensorReading { right_cm: None, left_cm: None });
        self.in_range |= Self::STALE;
    }

    /// Whether the state carries no fresh reading.
    pub fn is_stale(&self) -> bool {
        self.in_range & Self::STALE != 0
    }

    /// The sensor reading.
    pub fn reading(&self) -> SensorReading {
        SensorReading {
            right_cm: (self.in_range & 1 != 0).then_some(self.right_cm),
            left_cm: (self.in_range & 2 != 0).then_some(self.left_cm),
        }
    }

    /// Stores a sensor reading.
    pub fn set_reading(&mut self, r: SensorReading) {
        self.in_range = u32::from(r.right_cm.is_some()) | (u32::from(r.left_cm.is_some()) << 1);
        self.right_cm = r.right_cm.unwrap_or(0.0);
        self.left_cm = r.left_cm.unwrap_or(0.0);
    }

    /// The catch the previous cycle's move made, as the world reported it.
    pub fn caught(&self) -> Option<u32> {
        (self.caught_after_cycles > 0).then_some(self.caught_after_cycles)
    }
}

message!(RobotState, "tct::RobotState", 72, 8);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reading_round_trips() {
        let mut s = RobotState::default();
        for r in [
            SensorReading { right_cm: Some(3.5), left_cm: None },
            SensorReading { right_cm: None, left_cm: Some(0.0) },
            SensorReading { right_cm: None, left_cm: None },
        ] {
            s.set_reading(r);
            assert_eq!(s.reading(), r);
            assert!(!s.is_stale());
        }
        s.set_reading(SensorReading { right_cm: Some(3.5), left_cm: Some(1.0) });
        s.mark_stale();
        assert!(s.is_stale());
        assert_eq!(s.reading(), SensorReading { right_cm: None, left_cm: None });
    }
}
