//! The robot over the TCP link ([`crate::hardware`]) as a [`Robot`] of the cycle clock: the
//! same messages as the simulated robot, wall clock only. Every 16 ms the cycle's state is the
//! robot's latest report, and each cycle's motor command goes to the link, which talks to the
//! robot at 10 Hz.
//!
//! Honesty about the link: a report older than [`STALE_AFTER`] is not the robot's reading now,
//! so the state says "stale" and carries none; a run in which the link was lost is degraded,
//! with the outage in its result; the robot is told to stop when the gateway ends.

use crate::hardware::{Link, STALE_AFTER, at_target, reading};
use crate::result::GatewayResult;
use crate::robot::Robot;
use std::time::Instant;
use tct_interfaces::msg::{Episode, Header, Phase, RobotState};
use tct_interfaces::{CYCLE_S, MotorCommand};
use tct_runtime::{Counters, Metrics};

/// What a hardware run does.
#[derive(Debug, Clone, Copy)]
pub struct HardwareRun {
    /// Cycles of the frozen run.
    pub cycles: u64,
    /// The experiment's seed (the episode tag).
    pub seed: u64,
    /// The robot's sensor range, cm: a reading at the range is nothing in range.
    pub range_cm: f32,
    /// End the run when the robot reports it is at its target.
    pub stop_at_target: bool,
}

/// The robot at the other end of the link.
#[derive(Debug)]
pub struct HardwareRobot {
    link: Link,
    run: HardwareRun,
    /// When the first cycle started.
    start: Option<Instant>,
    was_at_target: bool,
    stale_cycles: u64,
    result: GatewayResult,
}

impl HardwareRobot {
    /// The robot behind a started `link`. `clock` is the run's clock, by name, for the result.
    pub fn new(link: Link, run: HardwareRun, clock: &str) -> HardwareRobot {
        HardwareRobot {
            link,
            run,
            start: None,
            was_at_target: false,
            stale_cycles: 0,
            result: GatewayResult { clock: clock.into(), ..GatewayResult::default() },
        }
    }

    /// The link.
    pub fn link(&self) -> &Link {
        &self.link
    }
}

/// What a checkpoint of the hardware robot holds: the result so far and what the next cycles
/// need (not the link: the restarted gateway connects again and counts its link anew).
#[derive(serde::Serialize, serde::Deserialize)]
struct HardwareState {
    /// How long the run had gone, s.
    ran_s: Option<f64>,
    was_at_target: bool,
    stale_cycles: u64,
    result: GatewayResult,
}

impl Robot for HardwareRobot {
    const SIMULATED: bool = false;

    fn state(&self) -> anyhow::Result<Vec<u8>> {
        let s = HardwareState {
            ran_s: self.start.map(|t| t.elapsed().as_secs_f64()),
            was_at_target: self.was_at_target,
            stale_cycles: self.stale_cycles,
            result: self.result.clone(),
        };
        Ok(postcard::to_allocvec(&s)?)
    }

    fn restore(&mut self, state: &[u8]) -> anyhow::Result<()> {
        let s: HardwareState = postcard::from_bytes(state)?;
        self.start = s.ran_s.and_then(|r| Instant::now().checked_sub(std::time::Duration::from_secs_f64(r)));
        (self.was_at_target, self.stale_cycles, self.result) = (s.was_at_target, s.stale_cycles, s.result);
        Ok(())
    }

    fn next_state(&mut self, header: Header, c: &mut Counters) -> RobotState {
        let start = *self.start.get_or_insert_with(Instant::now);
        let (latest, link_misses) = self.link.latest();
        c.link_misses = link_misses;
        let mut s = RobotState { header, ..RobotState::default() };
        let k = header.cycle - 1;
        let episode = Episode { phase: Phase::Run as u8, seed: self.run.seed, ..Episode::default() };
        if k >= self.run.cycles || (self.run.stop_at_target && self.result.at_target_s.is_some()) {
            s.episode = Episode { stop: 1, ..episode };
            return s;
        }
        s.episode = Episode { start: u8::from(k == 0), ..episode };
        // A report older than two link periods (link down or robot silent) is not the robot's
        // reading now: the state says so and carries none. So is no report at all two link
        // periods into the run (a robot that never answered, which reads as nothing in range).
        let fresh = latest.filter(|(_, at)| at.elapsed() <= STALE_AFTER);
        if fresh.is_none() && (latest.is_some() || start.elapsed() > STALE_AFTER) {
            s.mark_stale();
            self.stale_cycles += 1;
        }
        if let Some((r, _)) = fresh {
            s.set_reading(reading(&r, self.run.range_cm));
            let at = at_target(&r);
            if at && !self.was_at_target {
                c.catches += 1;
                self.result.run_catches += 1;
                s.caught_after_cycles = k.max(1) as u32;
                if self.result.at_target_s.is_none() {
                    self.result.at_target_s = Some(start.elapsed().as_secs_f64());
                }
            }
            self.was_at_target = at;
        }
        self.result.run_cycles = k + 1;
        c.sim_s += CYCLE_S;
        c.phase_sim_s += CYCLE_S;
        s
    }

    fn command(&mut self, cmd: MotorCommand, _: &mut Counters) {
        self.link.command(cmd);
    }

    /// Nothing to do: the link keeps sending the last velocity, and stops the robot when the
    /// pipeline stays quiet.
    fn missed(&mut self, _: &mut Counters) {}

    fn finish(mut self, complete: bool, c: &mut Counters, metrics: &mut Metrics) -> GatewayResult {
        let mut counters = self.link.shutdown();
        counters.stale_cycles = self.stale_cycles;
        if counters.disconnects > 0 {
            self.result.degraded = Some(format!(
                "the robot link was lost {} time(s): {:.1} s without a connection, {} cycles without a fresh reading",
                counters.disconnects,
                counters.outage_ms as f64 / 1000.0,
                counters.stale_cycles
            ));
        }
        self.link.record_into(metrics);
        c.link_misses = counters.deadline_misses;
        self.result.run_wall_s = self.start.map_or(0.0, |t| t.elapsed().as_secs_f64());
        self.result.complete = complete;
        self.result.link = Some(counters);
        self.result
    }
}

#[cfg(test)]
mod tests;
