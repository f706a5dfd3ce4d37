//! The messages of the pipeline: one `#[repr(C)]`, fixed-size, zero-copy type per file.
//!
//! Every message starts with a [`Header`]: the cycle it belongs to, the time the sensor sample
//! it descends from was taken, and the time it was sent. Types carry a pinned iceoryx2
//! `type_name` (so a renamed Rust type still talks to an old process, and a different type
//! under the same name is refused) and const size and alignment checks (so a layout change is a
//! compile error here, not a silent misread in another process). They also derive serde, for
//! the zenoh bridge.

mod bench_ping;
mod brain_stats;
mod episode;
mod header;
mod motor_frame;
mod process_stats;
mod record_progress;
mod reward_signal;
mod robot_state;
mod sensor_frame;
mod spike_counts;

pub use bench_ping::BenchPing;
pub use brain_stats::BrainStats;
pub use episode::{Episode, Phase};
pub use header::{Header, now_ns};
pub use motor_frame::MotorFrame;
pub use process_stats::{Metric, MetricStats, ProcessKind, ProcessStats, RunState};
pub use record_progress::RecordProgress;
pub use reward_signal::RewardSignal;
pub use robot_state::RobotState;
pub use sensor_frame::SensorFrame;
pub use spike_counts::SpikeCounts;

/// A message type: its pinned name on the wire.
pub trait Message: Copy + Default + core::fmt::Debug + iceoryx2::prelude::ZeroCopySend + 'static {
    /// The iceoryx2 type name (equal to the `type_name` attribute).
    const TYPE_NAME: &'static str;
    /// The header.
    fn header(&self) -> &Header;
    /// The header, mutable.
    fn header_mut(&mut self) -> &mut Header;
}

/// A message that carries the episode of its cycle.
pub trait Episodic: Message {
    /// The episode.
    fn episode(&self) -> &Episode;
}

macro_rules! episodic {
    ($($t:ty),*) => {
        $(impl Episodic for $t {
            fn episode(&self) -> &Episode {
                &self.episode
            }
        })*
    };
}
episodic!(RobotState, SensorFrame, RewardSignal, SpikeCounts, MotorFrame);

macro_rules! message {
    ($t:ty, $name:literal, $size:expr, $align:expr) => {
        impl $crate::msg::Message for $t {
            const TYPE_NAME: &'static str = $name;
            fn header(&self) -> &$crate::msg::Header {
                &self.header
            }
            fn header_mut(&mut self) -> &mut $crate::msg::Header {
                &mut self.header
            }
        }
        const _: () = assert!(core::mem::size_of::<$t>() == $size);
        const _: () = assert!(core::mem::align_of::<$t>() == $align);
    };
}
pub(crate) use message;

#[cfg(test)]
mod tests {
    use super::*;
    use iceoryx2::prelude::ZeroCopySend;

    fn pinned<T: Message>() -> (&'static str, &'static str) {
        // SAFETY-free: type_name is an unsafe trait fn only because implementors promise
        // uniqueness; reading it is harmless.
        #[allow(unsafe_code)]
        let name = unsafe { <T as ZeroCopySend>::type_name() };
        (name, T::TYPE_NAME)
    }

    #[test]
    fn type_names_are_pinned_and_distinct() {
        let names = [
            pinned::<RobotState>(),
            pinned::<SensorFrame>(),
            pinned::<RewardSignal>(),
            pinned::<SpikeCounts>(),
            pinned::<MotorFrame>(),
            pinned::<BrainStats>(),
            pinned::<ProcessStats>(),
            pinned::<BenchPing>(),
            pinned::<RecordProgress>(),
        ];
        for (wire, declared) in names {
            assert_eq!(wire, declared);
            assert!(wire.starts_with("tct::"), "{wire}");
        }
        let mut v: Vec<_> = names.iter().map(|n| n.0).collect();
        v.sort();
        v.dedup();
        assert_eq!(v.len(), names.len());
    }
}
