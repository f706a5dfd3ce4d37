//! What the in-process experiment shows of each cycle when it is recorded (`tct experiment
//! --record`): the values the pipeline's stages put into their messages, so that a recording of
//! either has the same channels. Reading them changes nothing in the run.

use std::sync::Arc;
use tct_interfaces::msg::Phase;
use tct_interfaces::{CycleSpikes, MotorCommand, SensorReading, TcrCurrents};

/// One cycle of the closed loop, as the pipeline's messages carry it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleTrace {
    /// The sensor reading (the robot state's).
    pub reading: SensorReading,
    /// `> 0`: the previous cycle's move caught the target, this many cycles after it appeared.
    pub caught_after_cycles: u32,
    /// Robot position, cm.
    pub robot_cm: f32,
    /// Target position, cm.
    pub target_cm: f32,
    /// Catches of the episode before this cycle.
    pub catches: u64,
    /// The currents into TCR_R and TCR_L (sensor-ingest's).
    pub currents: TcrCurrents,
    /// The dopamine the brain took this cycle (the dopamine stage's amount).
    pub dopamine: f32,
    /// The reward of the catch the dopamine is for, 0 without one.
    pub reward: f32,
    /// Spikes per group (the brain's).
    pub spikes: CycleSpikes,
    /// The motor command (motor-command's).
    pub command: MotorCommand,
}

/// A run of consecutive cycles of one episode.
#[derive(Debug, Clone)]
pub struct TracePart {
    /// The phase.
    pub phase: Phase,
    /// The trial within an evaluation (0 in training).
    pub trial: u32,
    /// The episode's seed (the trial's, or the experiment's in training).
    pub seed: u64,
    /// Whether the part starts the episode.
    pub starts: bool,
    /// Its cycles, in order.
    pub cycles: Vec<CycleTrace>,
}

/// Where the traced cycles go. Training sends its parts in order as it goes; an evaluation
/// sends each trial whole when it ends, from the thread that ran it, so in any order of trials.
#[derive(Clone)]
pub struct TraceSink(pub Arc<dyn Fn(TracePart) + Send + Sync>);

impl std::fmt::Debug for TraceSink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("TraceSink")
    }
}

/// Training hands its cycles on in parts of this many.
pub const PART_CYCLES: usize = 4096;

/// A closed loop's tracing: the episode it is in and the cycles not yet handed on.
#[derive(Debug, Clone)]
pub struct Tracer {
    sink: TraceSink,
    phase: Phase,
    trial: u32,
    seed: u64,
    starts: bool,
    buf: Vec<CycleTrace>,
}

impl Tracer {
    /// Traces the episode (`phase`, `trial`, `seed`) into `sink`.
    pub fn new(sink: TraceSink, phase: Phase, trial: u32, seed: u64) -> Tracer {
        Tracer { sink, phase, trial, seed, starts: true, buf: Vec::new() }
    }

    /// Takes one cycle; in training hands on a part when it is full.
    pub fn push(&mut self, c: CycleTrace) {
        self.buf.push(c);
        if self.phase == Phase::Train && self.buf.len() >= PART_CYCLES {
            self.flush();
        }
    }

    /// Hands on what it holds.
    pub fn flush(&mut self) {
        if self.buf.is_empty() {
            return;
        }
        let cycles = std::mem::take(&mut self.buf);
        (self.sink.0)(TracePart { phase: self.phase, trial: self.trial, seed: self.seed, starts: self.starts, cycles });
        self.starts = false;
    }
}
