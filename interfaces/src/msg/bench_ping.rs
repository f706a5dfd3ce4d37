use super::{Header, message};
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// The 64-byte message of `tct bench latency`'s raw iceoryx2 ping-pong baseline.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("tct::BenchPing")]
pub struct BenchPing {
    /// `cycle`: sequence number (`u64::MAX` ends the run); `sent_ns`: when it was sent.
    pub header: Header,
    /// In the reply: when the ping arrived at the other process.
    pub received_ns: u64,
    /// Payload up to 64 bytes.
    pub payload: [u64; 4],
}

message!(BenchPing, "tct::BenchPing", 64, 8);
