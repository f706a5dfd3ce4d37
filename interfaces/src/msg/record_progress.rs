use super::{Header, message};
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// What the launcher's recorder (`tct launch --record`) has taken off the pipeline's services:
/// `header.cycle` is the last cycle of which every service of the chain has been received. A
/// lockstep gateway that is told to (`--record-window N`) starts a cycle only while it is at most
/// N cycles ahead of it, so that no message overflows the recorder's queues.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("tct::RecordProgress")]
pub struct RecordProgress {
    /// `cycle`: received through this cycle; `sent_ns`: when it was sent.
    pub header: Header,
}

message!(RecordProgress, "tct::RecordProgress", 24, 8);
