use super::{Episode, Header, message};
use crate::{N_TCR, TcrCurrents};
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// Sensor-ingest's output: the input current of every TCR neuron for one cycle.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, Serialize, Deserialize)]
#[type_name("tct::SensorFrame")]
pub struct SensorFrame {
    /// Header.
    pub header: Header,
    /// The episode (forwarded from the robot state).
    pub episode: Episode,
    /// Currents, TCR_R first, then TCR_L.
    #[serde(with = "serde_big_array::BigArray")]
    pub currents: [f32; N_TCR],
    /// Padding to a multiple of 8.
    pub reserved: [u8; 8],
}

impl Default for SensorFrame {
    fn default() -> Self {
        SensorFrame { header: Header::default(), episode: Episode::default(), currents: [0.0; N_TCR], reserved: [0; 8] }
    }
}

impl SensorFrame {
    /// The currents as the brain takes them.
    pub fn tcr_currents(&self) -> TcrCurrents {
        TcrCurrents(self.currents)
    }
}

message!(SensorFrame, "tct::SensorFrame", 248, 8);
