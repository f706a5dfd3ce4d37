//! The launcher's subscribers of the graph's services, whatever their message type: what the
//! recorder and the live view take the messages off with.
//!
//! Each is a subscriber *without a listener* ([`Ipc::poller`]): its owner polls it, so no sender
//! in the pipeline spends a notification on it, and a full queue overwrites its oldest message
//! rather than hold a sender up.

use super::channels::{CHANNELS, Payload};
use anyhow::Result;
use tct_interfaces::msg::{
    BrainStats, Message, MotorFrame, ProcessStats, RewardSignal, RobotState, SensorFrame, SpikeCounts,
};
use tct_runtime::{Ipc, Poller};

/// One subscribed service (made and used on one thread).
pub trait Tap {
    /// The next message, if one has come.
    fn next(&self) -> Result<Option<Payload>>;
}

struct TapOf<T: Message> {
    rx: Poller<T>,
    wrap: fn(T) -> Payload,
}

impl<T: Message> Tap for TapOf<T> {
    fn next(&self) -> Result<Option<Payload>> {
        Ok(self.rx.try_recv()?.map(self.wrap))
    }
}

/// A subscriber of the channel `ch` (an index into [`CHANNELS`]) on `ipc`'s node.
pub fn tap(ipc: &Ipc, ch: usize) -> Result<Box<dyn Tap>> {
    fn of<T: Message>(ipc: &Ipc, ch: usize, wrap: fn(T) -> Payload) -> Result<Box<dyn Tap>> {
        Ok(Box::new(TapOf { rx: ipc.poller::<T>(CHANNELS[ch].spec)?, wrap }))
    }
    match ch {
        0 => of::<RobotState>(ipc, ch, Payload::RobotState),
        1 => of::<SensorFrame>(ipc, ch, Payload::SensorFrame),
        2 => of::<RewardSignal>(ipc, ch, Payload::Reward),
        3 => of::<SpikeCounts>(ipc, ch, Payload::Spikes),
        4 => of::<MotorFrame>(ipc, ch, Payload::Motor),
        5 => of::<BrainStats>(ipc, ch, Payload::BrainStats),
        _ => of::<ProcessStats>(ipc, ch, Payload::ProcessStats),
    }
}
