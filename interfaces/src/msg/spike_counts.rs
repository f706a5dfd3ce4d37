use super::{Episode, Header, message};
use crate::{CycleSpikes, GROUPS};
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// The brain's output: spikes per group in one cycle (PY_R and PY_L drive the motors).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("tct::SpikeCounts")]
pub struct SpikeCounts {
    /// Header.
    pub header: Header,
    /// The episode (forwarded).
    pub episode: Episode,
    /// Spikes per group, in group order.
    pub groups: [u32; GROUPS.len()],
    /// Padding.
    pub reserved: u32,
}

impl SpikeCounts {
    /// As the motor stage takes them.
    pub fn spikes(&self) -> CycleSpikes {
        CycleSpikes(self.groups)
    }
}

message!(SpikeCounts, "tct::SpikeCounts", 80, 8);
