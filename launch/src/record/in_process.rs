//! `tct experiment --record`: the in-process experiment's cycles as the pipeline's messages, on
//! the same channels as a recording of `tct launch`.
//!
//! The experiment hands its cycles over as they come ([`tct_experiment::trace`]): the training
//! in order, each evaluation trial whole when it ends, from whichever thread ran it. This
//! numbers them as the pipeline's gateway does (one cycle count over the whole run: the
//! evaluation before, the training, the evaluation after, the control; each evaluation's trials
//! in trial order) and sends the messages to the recorder's writer. Message times are the
//! simulated time of the cycle (the run has no wall clock of its own).

use super::channels::{CHANNELS, Payload};
use std::collections::BTreeMap;
use std::sync::mpsc::SyncSender;
use std::sync::{Arc, Mutex};
use tct_experiment::trace::{CycleTrace, TracePart, TraceSink};
use tct_interfaces::groups::Group;
use tct_interfaces::msg::{Episode, Header, MotorFrame, Phase, RewardSignal, RobotState, SensorFrame, SpikeCounts};

/// The channels the in-process experiment has: the chain (the statistics are the processes').
pub fn channels() -> Vec<usize> {
    (0..CHANNELS.len()).filter(|&i| CHANNELS[i].per_cycle).collect()
}

struct State {
    tx: Option<SyncSender<Payload>>,
    record: [bool; CHANNELS.len()],
    every: u64,
    cycle: u64,
    /// The evaluation under way: its phase and its trials so far.
    pending: Option<(Phase, BTreeMap<u32, Vec<TracePart>>)>,
    decimated: u64,
    lost: u64,
}

/// Turns the experiment's cycles into messages for the recorder.
#[derive(Clone)]
pub struct Collector(Arc<Mutex<State>>);

impl Collector {
    /// Sends the messages of `channels` (of the chain) to `tx`, of every `every`th cycle.
    pub fn new(tx: SyncSender<Payload>, channels: &[usize], every: u64) -> Collector {
        let mut record = [false; CHANNELS.len()];
        for &c in channels {
            record[c] = true;
        }
        Collector(Arc::new(Mutex::new(State {
            tx: Some(tx),
            record,
            every: every.max(1),
            cycle: 0,
            pending: None,
            decimated: 0,
            lost: 0,
        })))
    }

    /// The experiment's sink.
    pub fn sink(&self) -> TraceSink {
        let me = self.clone();
        TraceSink(Arc::new(move |part| me.take(part)))
    }

    fn take(&self, part: TracePart) {
        let Ok(mut s) = self.0.lock() else { return };
        // A part of another phase ends the evaluation under way.
        if s.pending.as_ref().is_some_and(|(p, _)| *p != part.phase) {
            s.flush_pending();
        }
        if part.phase == Phase::Train {
            s.write(&part);
        } else {
            let pending = s.pending.get_or_insert_with(|| (part.phase, BTreeMap::new()));
            pending.1.entry(part.trial).or_default().push(part);
        }
    }

    /// Writes what is pending and lets the writer go (its queue's sender is dropped). Returns
    /// the cycles left out by `every`, and the messages the writer could no longer take.
    pub fn finish(&self) -> (u64, u64) {
        let Ok(mut s) = self.0.lock() else { return (0, 0) };
        s.flush_pending();
        s.tx = None;
        (s.decimated, s.lost)
    }
}

impl State {
    fn flush_pending(&mut self) {
        if let Some((_, trials)) = self.pending.take() {
            for part in trials.into_values().flatten() {
                self.write(&part);
            }
        }
    }

    fn write(&mut self, part: &TracePart) {
        for (i, c) in part.cycles.iter().enumerate() {
            self.cycle += 1;
            let cycle = self.cycle;
            if !(cycle - 1).is_multiple_of(self.every) {
                self.decimated += 1;
                continue;
            }
            let episode = Episode {
                seed: part.seed,
                trial: part.trial,
                phase: part.phase as u8,
                start: u8::from(part.starts && i == 0),
                ..Episode::default()
            };
            let t_ns = (cycle as f64 * tct_interfaces::CYCLE_S * 1e9) as u64;
            let header = Header { cycle, sample_ns: t_ns, sent_ns: t_ns };
            for p in messages(c, header, episode) {
                if self.record[p.channel()] {
                    match &self.tx {
                        Some(tx) if tx.send(p).is_ok() => {}
                        _ => self.lost += 1,
                    }
                }
            }
        }
    }
}

/// The five messages of one cycle, as the pipeline's stages write them.
fn messages(c: &CycleTrace, header: Header, episode: Episode) -> [Payload; 5] {
    let mut state = RobotState { header, episode, ..RobotState::default() };
    state.set_reading(c.reading);
    state.caught_after_cycles = c.caught_after_cycles;
    state.robot_cm = c.robot_cm;
    state.target_cm = c.target_cm;
    state.catches = c.catches;
    let spikes = SpikeCounts { header, episode, groups: c.spikes.0, ..SpikeCounts::default() };
    let motor = MotorFrame {
        header,
        episode,
        velocity_cm_s: c.command.velocity_cm_s,
        spike_difference: c.spikes.of(Group::PyR) as i32 - c.spikes.of(Group::PyL) as i32,
        left_cm_s: c.command.left_cm_s,
        right_cm_s: c.command.right_cm_s,
    };
    [
        Payload::RobotState(state),
        Payload::SensorFrame(SensorFrame { header, episode, currents: c.currents.0, reserved: [0; 8] }),
        Payload::Reward(RewardSignal { header, episode, amount: c.dopamine, reward: c.reward }),
        Payload::Spikes(spikes),
        Payload::Motor(motor),
    ]
}
