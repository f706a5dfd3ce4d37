//! The robot-gateway process, hardware backend: the same messages as the sim backend, with the
//! robot on the other end of a TCP link (`crate::hardware`). Wall clock only: every 16 ms it
//! publishes the robot's latest report as the cycle's state, and it hands each cycle's motor
//! command to the link, which talks to the robot at 10 Hz.

use crate::hardware::{Link, STALE_AFTER, at_target, reading};
use crate::process::{Args, GatewayResult};
use anyhow::Result;
use std::time::{Duration, Instant};
use tct_interfaces::msg::{Episode, Header, Metric, MotorFrame, Phase, ProcessKind, RobotState, RunState, now_ns};
use tct_interfaces::{CYCLE_S, services};
use tct_runtime::event_loop::Flow;
use tct_runtime::stage::{CYCLE_NS, IdleGuard, event_loop};
use tct_runtime::stats::summary;
use tct_runtime::{Clock, Counters, Ipc, Metrics, StatsPublisher};

/// Runs the hardware backend.
pub fn run(args: &Args) -> Result<()> {
    let common = &args.common;
    anyhow::ensure!(common.clock == Clock::Wall, "the hardware backend runs on the wall clock only (--clock wall)");
    let robot = args.robot.as_deref().ok_or_else(|| anyhow::anyhow!("the hardware backend needs --robot HOST:PORT"))?;
    anyhow::ensure!(
        args.train_s == 0.0 && args.eval_trials == 0,
        "the hardware backend drives a trained brain: give --duration-s, not --train-s or --eval-trials"
    );
    anyhow::ensure!(args.duration_s > 0.0, "the hardware backend needs --duration-s");
    let cycles = (args.duration_s / CYCLE_S).round() as u64;
    common.pin()?;
    let kind = ProcessKind::RobotGateway;
    let ipc = Ipc::new(&common.prefix, kind.name())?;
    let mut tx = ipc.sender::<RobotState>(&services::ROBOT_STATE)?;
    let rx = ipc.receiver::<MotorFrame>(&services::MOTOR)?;
    let mut stats = StatsPublisher::new(&ipc, kind, common.stats_every_ms)?;
    let mut metrics = Metrics::default();
    let mut idle = IdleGuard::new(common);
    let mut c = Counters::default();
    let world_kind: crate::WorldKind = tct_runtime::config_section(&common.config, "world_kind")?;
    let mut link = Link::start(robot, world_kind == crate::WorldKind::DiffDrive)?;
    // A run that cannot reach the robot ends here, before the graph starts its clock.
    link.wait_connected(robot, Duration::from_secs_f64(args.robot_connect_timeout_s))?;
    tct_runtime::announce_ready(kind);
    tx.wait_for_subscribers(args.expect_subscribers, Duration::from_secs_f64(args.subscribers_timeout_s))?;
    let period = Duration::from_nanos(CYCLE_NS);
    let start = Instant::now();
    let mut next_tick = start;
    let mut cycle = 0u64;
    let mut awaiting: Option<u64> = None;
    let mut last_sample: Option<u64> = None;
    let mut stopping = false;
    let mut finished = false;
    let mut was_at_target = false;
    let mut stale_cycles = 0u64;
    let mut result = GatewayResult { clock: common.clock.name().into(), ..GatewayResult::default() };
    let ended = event_loop(common).run(&ipc, &[&rx.listener], || {
        let mut got_input = false;
        while let Some(m) = rx.try_recv()? {
            got_input = true;
            let now = now_ns();
            metrics.record_span(Metric::HopMotorGateway, m.header.sent_ns, now);
            if m.episode.stops() {
                finished = stopping;
                continue;
            }
            if awaiting == Some(m.header.cycle) {
                awaiting = None;
                metrics.record_span(Metric::EndToEnd, m.header.sample_ns, now);
                link.command(m.command());
                c.cycles += 1;
                c.last = m.header;
            } else {
                c.dropped += 1;
            }
        }
        if finished {
            return Ok(Flow::Stop);
        }
        if !stopping && Instant::now() >= next_tick {
            if awaiting.take().is_some() {
                c.cycle_misses += 1;
            }
            next_tick += period;
            if next_tick < Instant::now() {
                next_tick = Instant::now() + period;
            }
            cycle += 1;
            let t = now_ns();
            let (latest, link_misses) = {
                let s = link.shared.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
                (s.latest, s.counters.deadline_misses)
            };
            c.link_misses = link_misses;
            let mut s = RobotState { header: Header { cycle, sample_ns: t, sent_ns: t }, ..RobotState::default() };
            let k = cycle - 1;
            let done = k >= cycles || (args.stop_at_target && result.at_target_s.is_some());
            if done {
                stopping = true;
                s.episode = Episode { stop: 1, phase: Phase::Run as u8, seed: args.seed, ..Episode::default() };
            } else {
                s.episode =
                    Episode { start: u8::from(k == 0), phase: Phase::Run as u8, seed: args.seed, ..Episode::default() };
                // A report older than two link periods (link down or robot silent) is not the
                // robot's reading now: the state says so and carries none.
                let fresh = latest.filter(|(_, at)| at.elapsed() <= STALE_AFTER);
                if latest.is_some() && fresh.is_none() {
                    s.mark_stale();
                    stale_cycles += 1;
                }
                if let Some((r, _)) = fresh {
                    s.set_reading(reading(&r, args.robot_range_cm));
                    let at = at_target(&r);
                    if at && !was_at_target {
                        c.catches += 1;
                        result.run_catches += 1;
                        s.caught_after_cycles = k.max(1) as u32;
                        if result.at_target_s.is_none() {
                            result.at_target_s = Some(start.elapsed().as_secs_f64());
                        }
                    }
                    was_at_target = at;
                }
                awaiting = Some(cycle);
                result.run_cycles = k + 1;
                c.sim_s += CYCLE_S;
            }
            if let Some(prev) = last_sample {
                metrics.record_span(Metric::CyclePeriod, prev, t);
            }
            last_sample = Some(t);
            c.phase = Phase::Run as u8;
            tx.send(s)?;
            idle.check(true, services::MOTOR.name)?;
        }
        stats.tick(&c, &metrics)?;
        let wake_at = if stopping { stats.due() } else { next_tick.min(stats.due()) };
        Ok(Flow::Continue { wake_at: Some(wake_at), got_input })
    })?;
    let mut counters = link.shutdown();
    counters.stale_cycles = stale_cycles;
    if counters.disconnects > 0 {
        result.degraded = Some(format!(
            "the robot link was lost {} time(s): {:.1} s without a connection, {} cycles without a fresh reading",
            counters.disconnects,
            counters.outage_ms as f64 / 1000.0,
            counters.stale_cycles
        ));
    }
    {
        let s = link.shared.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        metrics.absorb(&s.metrics);
    }
    c.link_misses = counters.deadline_misses;
    result.run_wall_s = start.elapsed().as_secs_f64();
    result.complete = finished;
    result.link = Some(counters);
    stats.publish(&c, &metrics, RunState::Finished)?;
    if let Some(path) = &common.summary {
        summary(kind, ended.name(), &c, &metrics, serde_json::to_value(&result)?).write(path)?;
    }
    Ok(())
}
