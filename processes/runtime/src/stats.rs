//! Counters and the periodic statistics every process publishes.

use crate::ipc::{Ipc, Sender};
use crate::metrics::Metrics;
use crate::summary::Summary;
use anyhow::Result;
use std::time::{Duration, Instant};
use tct_interfaces::msg::{Header, ProcessKind, ProcessStats, RunState};
use tct_interfaces::services;

/// A process's counters (part of its checkpoint).
#[derive(Debug, Clone, Copy, Default, serde::Serialize, serde::Deserialize)]
pub struct Counters {
    /// Cycles handled.
    pub cycles: u64,
    /// 16 ms deadline misses.
    pub cycle_misses: u64,
    /// 100 ms link deadline misses.
    pub link_misses: u64,
    /// Inputs dropped.
    pub dropped: u64,
    /// Catches (gateway).
    pub catches: u64,
    /// Simulated time, s.
    pub sim_s: f64,
    /// Current phase as `u8` ([`tct_interfaces::msg::Phase::NONE`] before the first cycle).
    pub phase: u8,
    /// Catches in the current phase (gateway).
    pub phase_catches: u64,
    /// Simulated time in the current phase, s (gateway).
    pub phase_sim_s: f64,
    /// Header of the last cycle.
    pub last: Header,
}

/// Publishes [`ProcessStats`] every period.
#[derive(Debug)]
pub struct StatsPublisher {
    kind: ProcessKind,
    sender: Sender<ProcessStats>,
    every: Duration,
    next: Instant,
}

impl StatsPublisher {
    /// A publisher on the stats service.
    pub fn new(ipc: &Ipc, kind: ProcessKind, every_ms: u64) -> Result<StatsPublisher> {
        let every = Duration::from_millis(every_ms.max(10));
        Ok(StatsPublisher { kind, sender: ipc.sender(&services::PROCESS_STATS)?, every, next: Instant::now() + every })
    }

    /// When the next publication is due.
    pub fn due(&self) -> Instant {
        self.next
    }

    /// Publishes if due.
    pub fn tick(&mut self, c: &Counters, m: &Metrics) -> Result<()> {
        if Instant::now() >= self.next {
            self.publish(c, m, RunState::Running)?;
            self.next = Instant::now() + self.every;
        }
        Ok(())
    }

    /// Publishes now.
    pub fn publish(&mut self, c: &Counters, m: &Metrics, state: RunState) -> Result<()> {
        let msg = ProcessStats {
            header: c.last,
            cycles: c.cycles,
            cycle_misses: c.cycle_misses,
            link_misses: c.link_misses,
            dropped: c.dropped,
            catches: c.catches,
            sim_s: c.sim_s,
            metrics: m.stats(),
            process: self.kind as u8,
            state: state as u8,
            phase: c.phase,
            reserved: [0; 5],
            phase_catches: c.phase_catches,
            phase_sim_s: c.phase_sim_s,
        };
        self.sender.send(msg)?;
        Ok(())
    }
}

/// A summary with the counters filled in.
pub fn summary(kind: ProcessKind, ended: &str, c: &Counters, m: &Metrics, result: serde_json::Value) -> Summary {
    let mut s = Summary::new(kind.name(), ended, m);
    s.cycles = c.cycles;
    s.cycle_misses = c.cycle_misses;
    s.link_misses = c.link_misses;
    s.dropped = c.dropped;
    s.result = result;
    s
}
