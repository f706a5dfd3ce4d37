//! The pipeline's cycle clock, over any [`Robot`]: when a cycle starts, which motor command
//! belongs to the cycle in flight, and what counts as a deadline miss. Plain code: the process
//! ([`crate::process`]) hands it the messages and the time, a unit test does the same with a
//! fake robot.
//!
//! Lockstep: the next cycle starts once the command of the cycle in flight is back, so a run
//! is exactly reproducible. Wall clock: a cycle starts every 16 ms; a command that is not back
//! by then is a deadline miss and nothing waits for it.

use crate::result::{GatewayResult, MAX_OUTAGES, OUTAGE_CYCLES, Outage};
use crate::robot::Robot;
use std::time::{Duration, Instant};
use tct_interfaces::msg::{Header, Metric, MotorFrame, Phase, RobotState};
use tct_runtime::stage::CYCLE_NS;
use tct_runtime::{Clock, Counters, Metrics};

/// The cycle clock and the robot it drives.
#[derive(Debug)]
pub struct CycleClock<R: Robot> {
    robot: R,
    wall: bool,
    /// The wall clock's period, ns: 16 ms, or less for a replay faster than real time.
    period_ns: u64,
    next_tick: Instant,
    cycle: u64,
    /// The cycle whose command is awaited.
    awaiting: Option<u64>,
    last_sample_ns: Option<u64>,
    /// The stop message went out: no more cycles.
    stopping: bool,
    /// The stop message came back through the whole pipeline.
    finished: bool,
    /// The gateway's counters.
    pub counters: Counters,
    /// The counters at the end of the phase that just ended, until taken.
    phase_ended: Option<Counters>,
    /// Its histograms: the motor hop, end to end, the cycle period.
    pub metrics: Metrics,
    /// The missed cycles in a row so far (wall clock): the first one, how many, when the first
    /// started (ns).
    missed_run: Option<(u64, u64, u64)>,
    outages: Vec<Outage>,
    outages_total: u64,
}

impl<R: Robot> CycleClock<R> {
    /// A clock whose first cycle starts at the first [`CycleClock::tick`] (at or after `start`).
    pub fn new(robot: R, clock: Clock, start: Instant) -> CycleClock<R> {
        CycleClock {
            robot,
            wall: clock == Clock::Wall,
            period_ns: CYCLE_NS,
            next_tick: start,
            cycle: 0,
            awaiting: None,
            last_sample_ns: None,
            stopping: false,
            finished: false,
            counters: Counters { phase: Phase::NONE, ..Counters::default() },
            phase_ended: None,
            metrics: Metrics::default(),
            missed_run: None,
            outages: Vec::new(),
            outages_total: 0,
        }
    }

    /// The same clock with a wall-clock cycle every `period_ns` instead of 16 ms (a replay at
    /// N times real time): a command not back within it is a miss.
    pub fn with_period(mut self, period_ns: u64) -> CycleClock<R> {
        self.period_ns = period_ns.max(1);
        self
    }

    /// The wall clock's period, ns.
    pub fn period_ns(&self) -> u64 {
        self.period_ns
    }

    /// Ends the missed cycles in a row under way at `now_ns`: an outage, when long enough.
    fn end_missed_run(&mut self, now_ns: u64) {
        let Some((first_cycle, cycles, since_ns)) = self.missed_run.take() else { return };
        if cycles >= OUTAGE_CYCLES {
            self.outages_total += 1;
            if self.outages.len() < MAX_OUTAGES {
                self.outages.push(Outage { first_cycle, cycles, ms: now_ns.saturating_sub(since_ns) as f64 / 1e6 });
            }
        }
    }

    /// The robot.
    pub fn robot(&self) -> &R {
        &self.robot
    }

    /// The counters at the end of the phase that just ended, once.
    pub fn take_phase_end(&mut self) -> Option<Counters> {
        self.phase_ended.take()
    }

    /// Whether the stop message has come back: the run is over.
    pub fn finished(&self) -> bool {
        self.finished
    }

    /// A motor frame from the pipeline, received at `now_ns`: the command of the cycle in
    /// flight moves the robot; any other (a late one, after its deadline) is dropped.
    pub fn receive(&mut self, m: &MotorFrame, now_ns: u64) {
        let c = &mut self.counters;
        self.metrics.record_span(Metric::HopMotorGateway, m.header.sent_ns, now_ns);
        if m.episode.stops() {
            self.finished = self.stopping;
            return;
        }
        if self.awaiting != Some(m.header.cycle) {
            c.dropped += 1;
            return;
        }
        self.awaiting = None;
        self.metrics.record_span(Metric::EndToEnd, m.header.sample_ns, now_ns);
        if R::SIMULATED && now_ns.saturating_sub(m.header.sample_ns) > self.period_ns {
            c.cycle_misses += 1;
        }
        self.robot.command(m.command(), c);
        c.cycles += 1;
        c.last = m.header;
        self.end_missed_run(now_ns);
    }

    /// The state that starts a cycle, if one starts at `now` (`now_ns` on the message clock):
    /// on the wall clock at every 16 ms tick, in lockstep once the cycle in flight is back.
    pub fn tick(&mut self, now: Instant, now_ns: u64) -> Option<RobotState> {
        if self.stopping {
            return None;
        }
        if self.wall {
            if now < self.next_tick {
                return None;
            }
            if let Some(missed) = self.awaiting.take() {
                let since = self.last_sample_ns.unwrap_or(now_ns);
                let run = self.missed_run.get_or_insert((missed, 0, since));
                run.1 += 1;
                self.counters.cycle_misses += 1;
                self.robot.missed(&mut self.counters);
                if R::SIMULATED {
                    self.counters.cycles += 1;
                }
            }
            let period = Duration::from_nanos(self.period_ns);
            self.next_tick += period;
            if self.next_tick < now {
                self.next_tick = now + period;
            }
        } else if self.awaiting.is_some() {
            return None;
        }
        self.cycle += 1;
        let header = Header { cycle: self.cycle, sample_ns: now_ns, sent_ns: now_ns };
        let s = self.robot.next_state(header, &mut self.counters);
        if s.episode.stops() {
            self.stopping = true;
        } else {
            self.awaiting = Some(self.cycle);
        }
        if let Some(prev) = self.last_sample_ns {
            self.metrics.record_span(Metric::CyclePeriod, prev, now_ns);
        }
        self.last_sample_ns = Some(now_ns);
        // (The stop message that ends the run belongs to no phase.)
        if self.counters.phase != s.episode.phase && !s.episode.stops() {
            // A new phase: its own catches and simulated time count from here; the ended
            // phase's final counters are published at once (the progress ends on them).
            if self.counters.phase != Phase::NONE {
                self.phase_ended = Some(self.counters);
            }
            self.counters.phase = s.episode.phase;
            self.counters.phase_catches = 0;
            self.counters.phase_sim_s = 0.0;
        }
        Some(s)
    }

    /// As [`CycleClock::tick`], first calling `at_boundary` with the clock and the cycle about to
    /// start when one starts at `now` (the boundary a checkpoint is taken at); the state's time
    /// stamp is read from `now_ns` after it. One instant for both: a boundary asked for at an
    /// instant before the tick's would miss a tick that falls between them (on the wall clock
    /// the pre-wake's spin calls this at every turn, and about 1 % of the ticks came a few ns
    /// after the turn's first clock reading).
    pub fn tick_after_boundary(
        &mut self,
        now: Instant,
        now_ns: impl FnOnce() -> u64,
        at_boundary: impl FnOnce(&Self, u64) -> anyhow::Result<()>,
    ) -> anyhow::Result<Option<RobotState>> {
        if let Some(next) = self.boundary().or_else(|| self.wall_boundary(now)) {
            at_boundary(self, next)?;
        }
        Ok(self.tick(now, now_ns()))
    }

    /// The cycle a lockstep checkpoint of the gateway would be taken before: the next one, once
    /// the cycle in flight is back and before the next starts (`None` on the wall clock, while
    /// a cycle is in flight, and once stopping).
    pub fn boundary(&self) -> Option<u64> {
        (!self.wall && self.awaiting.is_none() && !self.stopping).then_some(self.cycle + 1)
    }

    /// The cycle a wall-clock checkpoint of the gateway would be taken before: the next one, when
    /// its tick is due at `now` (`None` in lockstep, before the tick, and once stopping). The
    /// cycle in flight, if any, is lost to a restart from it, as it is to the restart anyway.
    pub fn wall_boundary(&self, now: Instant) -> Option<u64> {
        (self.wall && !self.stopping && now >= self.next_tick).then_some(self.cycle + 1)
    }

    /// Wall clock, after a restore: the cycles that would have started since the checkpoint are
    /// skipped, so that the cycle numbers go on as if the clock had not stopped.
    pub fn skip(&mut self, cycles: u64) {
        self.cycle += cycles;
    }

    /// What a checkpoint of the clock holds, beside the robot's state: the cycle last done and
    /// the counters.
    pub fn checkpoint(&self) -> anyhow::Result<(u64, Counters, Vec<u8>)> {
        Ok((self.cycle, self.counters, self.robot.state()?))
    }

    /// Back to a [`CycleClock::checkpoint`]: the next cycle is the checkpoint's.
    pub fn restore(&mut self, (cycle, counters, robot): (u64, Counters, Vec<u8>)) -> anyhow::Result<()> {
        self.robot.restore(&robot)?;
        self.cycle = cycle;
        self.counters = counters;
        Ok(())
    }

    /// When the clock needs to run again at the latest (on the wall clock, the next tick), or
    /// `later` if that comes first.
    pub fn wake_at(&self, later: Instant) -> Instant {
        if self.wall && !self.stopping { self.next_tick.min(later) } else { later }
    }

    /// Ends the run: the result, the counters, the histograms (with the robot's own).
    pub fn finish(mut self) -> (GatewayResult, Counters, Metrics) {
        self.end_missed_run(tct_interfaces::msg::now_ns());
        let mut result = self.robot.finish(self.finished, &mut self.counters, &mut self.metrics);
        result.outages = std::mem::take(&mut self.outages);
        result.outages_total = self.outages_total;
        (result, self.counters, self.metrics)
    }
}

#[cfg(test)]
mod tests;
