use super::{Header, message};
use crate::GROUPS;
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// What the brain reports about itself, about once per simulated second.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("tct::BrainStats")]
pub struct BrainStats {
    /// Header of the last cycle in the window.
    pub header: Header,
    /// Simulated time the brain has run, s.
    pub sim_s: f64,
    /// Mean weight of the four TCR→PY pathways, mV (`Pathway::ALL` order).
    pub weights_mv: [f32; 4],
    /// Firing rate of each group over the window, Hz.
    pub rates_hz: [f32; GROUPS.len()],
    /// Mean phasic dopamine over the window.
    pub dopamine: f32,
    /// [`super::Phase`] as `u8`.
    pub phase: u8,
    /// 1 when plasticity is on.
    pub plastic: u8,
    /// Padding.
    pub reserved: [u8; 2],
}

message!(BrainStats, "tct::BrainStats", 96, 8);
