use super::{Episode, Header, message};
use crate::DopamineRelease;
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// The dopamine stage's output: the release entering the brain this cycle.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("tct::RewardSignal")]
pub struct RewardSignal {
    /// Header.
    pub header: Header,
    /// The episode (forwarded).
    pub episode: Episode,
    /// Amount added to the phasic dopamine level.
    pub amount: f32,
    /// The reward before the baseline was subtracted (`γ / t_ms`, 0 without a catch).
    pub reward: f32,
}

impl RewardSignal {
    /// The release as the brain takes it.
    pub fn release(&self) -> DopamineRelease {
        DopamineRelease { amount: self.amount }
    }
}

message!(RewardSignal, "tct::RewardSignal", 48, 8);
