use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// What every message starts with.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend, Serialize, Deserialize)]
pub struct Header {
    /// The 16 ms cycle this message belongs to, counted from 1 since the gateway started.
    pub cycle: u64,
    /// When the sensor sample this message descends from was taken, ns since the Unix epoch.
    pub sample_ns: u64,
    /// When this message was sent, ns since the Unix epoch.
    pub sent_ns: u64,
}

impl Header {
    /// A header for the next stage: same cycle and sample time, sent now.
    pub fn forward(&self) -> Header {
        Header { cycle: self.cycle, sample_ns: self.sample_ns, sent_ns: now_ns() }
    }
}

/// The clock of every timestamp: ns since the Unix epoch (the same clock in every process of
/// the host).
pub fn now_ns() -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64)
}

const _: () = assert!(core::mem::size_of::<Header>() == 24);
