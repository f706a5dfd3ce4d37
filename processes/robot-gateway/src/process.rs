//! The robot-gateway process: it owns the robot and the pipeline's cycle clock.
//!
//! Each cycle it publishes the robot state; the motor command that comes back through
//! sensor-ingest, the brain and motor-command moves the robot. The robot is the simulated world
//! ([`SimRobot`], lockstep or wall clock) or a robot over TCP ([`HardwareRobot`], wall clock
//! only); one [`CycleClock`] drives either. This file holds the command line and the ports
//! around them.

use crate::cycle_clock::CycleClock;
use crate::hardware::{Limits, Link, link_key, resolve};
use crate::hardware_robot::{HardwareRobot, HardwareRun};
use crate::replay_robot::{ReplayInput, ReplayRobot};
use crate::robot::Robot;
use crate::schedule::{ScheduleOptions, schedule};
use crate::sim_robot::{SimRobot, Worlds};
use crate::{DiffDriveConfig, WorldConfig, WorldKind};
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::time::{Duration, Instant};
use tct_interfaces::msg::{Message, MotorFrame, ProcessKind, RecordProgress, RobotState, RunState, now_ns};
use tct_interfaces::{CYCLE_S, services};
use tct_runtime::event_loop::Flow;
use tct_runtime::stage::{IdleGuard, event_loop};
use tct_runtime::stats::summary;
use tct_runtime::{Clock, CommonArgs, Counters, Ipc, StatsPublisher, config_section};

pub use crate::result::{CatchEvent, GatewayResult, PhaseTimes};

/// Command line of the process (the launcher starts it).
#[derive(Debug, clap::Parser)]
#[command(
    name = "robot-gateway",
    version,
    args_override_self = true,
    about = "Pipeline stage: the robot (simulated world or TCP robot link) and the cycle clock"
)]
pub struct Args {
    /// Options every process takes.
    #[command(flatten)]
    pub common: CommonArgs,
    /// Experiment seed (world placements and evaluation trials).
    #[arg(long, default_value_t = tct_interfaces::defaults::SEED)]
    pub seed: u64,
    /// Evaluation trials per condition before and after training (0: none).
    #[arg(long, default_value_t = 0)]
    pub eval_trials: usize,
    /// Simulated training time, s.
    #[arg(long, default_value_t = 0.0)]
    pub train_s: f64,
    /// Stop training after this many catches.
    #[arg(long)]
    pub until_catches: Option<u64>,
    /// After everything else, run the frozen brain this long, simulated s.
    #[arg(long, default_value_t = 0.0)]
    pub duration_s: f64,
    /// Wait for this many subscribers on the robot state before the first cycle.
    #[arg(long, default_value_t = 2)]
    pub expect_subscribers: usize,
    /// How long to wait for them, s (across hosts: until every host is up).
    #[arg(long, default_value_t = tct_interfaces::defaults::SUBSCRIBERS_TIMEOUT_S)]
    pub subscribers_timeout_s: f64,
    /// sim: the simulated linear world; hardware: a robot over TCP (`--robot`), wall clock only.
    #[arg(long, value_enum, default_value_t = Backend::Sim)]
    pub backend: Backend,
    /// The robot's address for the hardware backend.
    #[arg(long, value_name = "HOST:PORT")]
    pub robot: Option<String>,
    /// Range of the robot's ultrasonic sensors, cm: a reading at the range is nothing in range.
    #[arg(long, default_value_t = tct_interfaces::defaults::ROBOT_RANGE_CM)]
    pub robot_range_cm: f32,
    /// Hardware: end the run when the robot reports it is at its target (Table V trials).
    #[arg(long)]
    pub stop_at_target: bool,
    /// Hardware: the key the robot shares (`tct robot-key FILE`): the link is version 2, the
    /// robot and every frame authenticated. Without it the link is version 1, which
    /// authenticates nothing: a robot on loopback only, unless --insecure-robot-link.
    #[arg(long, value_name = "FILE")]
    pub robot_key: Option<std::path::PathBuf>,
    /// Hardware: drive a robot that is not on loopback without a key (version 1: any host that
    /// reaches its port can drive it too).
    #[arg(long)]
    pub insecure_robot_link: bool,
    /// Hardware: fail when the robot cannot be reached within this long at the start, s.
    #[arg(long, default_value_t = 5.0)]
    pub robot_connect_timeout_s: f64,
    /// Lockstep: start a cycle only while it is at most this many cycles ahead of what the
    /// launcher's recorder has received (`tct launch --record`), so that a recording loses
    /// nothing (0: no recorder to wait for).
    #[arg(long, default_value_t = 0, value_parser = clap::value_parser!(u64).range(0..=RECORD_WINDOW_MAX))]
    pub record_window: u64,
    /// Replay backend: the recorded robot states and motor commands to play (the launcher writes
    /// this file from the recording, `tct launch --gateway replay --replay FILE.mcap`).
    #[arg(long, value_name = "FILE")]
    pub replay_input: Option<std::path::PathBuf>,
    /// Replay backend on the wall clock: play the states this many times faster than real time
    /// (a cycle every 16 ms / N; a command not back within it is a deadline miss).
    #[arg(long, default_value_t = 1.0, value_name = "N")]
    pub replay_speed: f64,
}

/// The fastest replay (`--replay-speed`): a cycle every 0.5 ms.
pub const MAX_REPLAY_SPEED: f64 = 32.0;

/// The largest `--record-window`: the recorder's subscribers queue
/// [`tct_runtime::ipc::RECORD_BUFFER`] messages of each service, one a cycle, and must find room
/// for the cycles in flight too.
pub const RECORD_WINDOW_MAX: u64 = tct_runtime::ipc::RECORD_BUFFER as u64 / 2;

/// Where the robot is: the gateway's backend (`--backend` here, `--gateway` of `tct launch`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// The simulated world (`--world linear` or `diff-drive`), lockstep or on the wall clock.
    Sim,
    /// A robot (or `tct robot-emulator`) over TCP at `--robot HOST:PORT`; wall clock only.
    Hardware,
    /// A recording's robot states played back (`--replay`), the motor commands compared with
    /// the recorded ones; lockstep or wall clock.
    Replay,
}

impl Backend {
    /// Its name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Backend::Sim => "sim",
            Backend::Hardware => "hardware",
            Backend::Replay => "replay",
        }
    }
}

#[derive(serde::Deserialize)]
struct EvalSection {
    timeout_s: f64,
}

/// Runs the process.
pub fn run(args: &Args) -> Result<()> {
    match args.backend {
        Backend::Sim => {
            let robot = sim_robot(args)?;
            drive(args, || Ok(robot))
        }
        Backend::Replay => {
            let path = args.replay_input.as_ref().context("--backend replay needs --replay-input FILE")?;
            let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
            let input: ReplayInput =
                postcard::from_bytes(&bytes).with_context(|| format!("{}: not a replay input", path.display()))?;
            input.check()?;
            let robot = ReplayRobot::new(input, args.common.clock.name());
            drive(args, || Ok(robot))
        }
        Backend::Hardware => {
            let (robot, run) = hardware_run(args)?;
            let world_kind: WorldKind = config_section(&args.common.config, "world_kind")?;
            // The robot is never asked for more than motor-command's limits.
            let limits: Limits = config_section(&args.common.config, "motor")?;
            // Resolved once: the address checked is the one the link connects to.
            let addr = resolve(robot)?;
            let key = link_key(robot, addr, args.robot_key.as_deref(), args.insecure_robot_link)?;
            drive(args, || {
                let link = Link::start(addr, world_kind == WorldKind::DiffDrive, limits, key)?;
                // A run that cannot reach the robot ends here, before the graph starts its clock.
                link.wait_connected(robot, Duration::from_secs_f64(args.robot_connect_timeout_s))?;
                Ok(HardwareRobot::new(link, run, args.common.clock.name()))
            })
        }
    }
}

/// The simulated robot with the run's schedule, from the configuration and the command line.
fn sim_robot(args: &Args) -> Result<SimRobot> {
    let common = &args.common;
    let linear: WorldConfig = config_section(&common.config, "world")?;
    linear.validate().map_err(anyhow::Error::msg)?;
    let kind: WorldKind = config_section(&common.config, "world_kind")?;
    let diff: DiffDriveConfig = config_section(&common.config, "diff_drive")?;
    diff.validate().map_err(anyhow::Error::msg)?;
    let eval: EvalSection = config_section(&common.config, "eval")?;
    anyhow::ensure!(args.train_s >= 0.0 && args.duration_s >= 0.0, "--train-s and --duration-s must be >= 0");
    let episodes = schedule(
        &linear,
        &ScheduleOptions {
            seed: args.seed,
            eval_trials: args.eval_trials,
            eval_timeout_s: eval.timeout_s,
            train_s: args.train_s,
            until_catches: args.until_catches,
            duration_s: args.duration_s,
        },
    );
    anyhow::ensure!(!episodes.is_empty(), "nothing to run: give --train-s, --eval-trials or --duration-s");
    Ok(SimRobot::new(Worlds { kind, linear, diff }, args.seed, episodes, common.clock.name()))
}

/// The robot's address and what the hardware run does, checked against the command line.
fn hardware_run(args: &Args) -> Result<(&str, HardwareRun)> {
    anyhow::ensure!(
        args.common.clock == Clock::Wall,
        "the hardware backend runs on the wall clock only (--clock wall)"
    );
    let robot = args.robot.as_deref().ok_or_else(|| anyhow::anyhow!("the hardware backend needs --robot HOST:PORT"))?;
    anyhow::ensure!(
        args.train_s == 0.0 && args.eval_trials == 0,
        "the hardware backend drives a trained brain: give --duration-s, not --train-s or --eval-trials"
    );
    anyhow::ensure!(args.duration_s > 0.0, "the hardware backend needs --duration-s");
    let run = HardwareRun {
        cycles: (args.duration_s / CYCLE_S).round() as u64,
        seed: args.seed,
        range_cm: args.robot_range_cm,
        stop_at_target: args.stop_at_target,
    };
    Ok((robot, run))
}

/// Creates the ports, gets the robot from `connect` once they exist, waits for the stages
/// downstream, then runs the cycle clock over the robot until the stop message is back or a
/// signal comes, and writes the summary.
fn drive<R: Robot>(args: &Args, connect: impl FnOnce() -> Result<R>) -> Result<()> {
    let common = &args.common;
    common.pin()?;
    let kind = ProcessKind::RobotGateway;
    let ipc = Ipc::new(&common.prefix, kind.name())?;
    let tx = ipc.sender::<RobotState>(&services::ROBOT_STATE)?;
    let rx = ipc.receiver::<MotorFrame>(&services::MOTOR)?;
    // A lockstep recording: the recorder's progress paces the cycles.
    let recorder = (args.record_window > 0 && common.clock == Clock::Lockstep)
        .then(|| ipc.receiver::<RecordProgress>(&services::RECORD_PROGRESS))
        .transpose()?;
    let mut recorded = 0u64;
    let mut stats = StatsPublisher::new(&ipc, kind, common.stats_every_ms)?;
    let mut idle = IdleGuard::new(common);
    let robot = connect()?;
    // (Its thread before real time: it writes at the normal priority.)
    let mut ck = common.checkpoint.writer(kind)?;
    common.enter_realtime()?;
    tct_runtime::announce_ready(kind);
    // Start only when the downstream stages are listening, so the first cycle is not lost.
    tx.wait_for_subscribers(args.expect_subscribers, Duration::from_secs_f64(args.subscribers_timeout_s))?;
    anyhow::ensure!(
        args.replay_speed >= 1.0 && args.replay_speed <= MAX_REPLAY_SPEED,
        "--replay-speed must be within 1..={MAX_REPLAY_SPEED}"
    );
    let period_ns = (tct_runtime::stage::CYCLE_NS as f64 / args.replay_speed).round() as u64;
    let mut clock = CycleClock::new(robot, common.clock, Instant::now()).with_period(period_ns);
    // On the wall clock a first checkpoint right after the first cycle: a gateway restarted
    // before the first periodic one then goes on with the run's time, not from its start (a
    // hardware run would drive the robot for its whole length again).
    let first_wall = common.clock == Clock::Wall && common.checkpoint.restore_cycle.is_none();
    // The clock, the counters, the robot, and when it was taken (ns on the message clock).
    if let Some((cycle, (done, counters, robot, at_ns))) =
        common.checkpoint.restore::<(u64, Counters, Vec<u8>, u64)>(kind)?
    {
        anyhow::ensure!(done + 1 == cycle, "checkpoint of cycle {cycle} holds the gateway after cycle {done}");
        clock.restore((done, counters, robot))?;
        if common.clock == Clock::Wall {
            // A wall-clock restart: the robot's time went on without the gateway.
            clock.skip(now_ns().saturating_sub(at_ns) / clock.period_ns());
        }
    }
    let mut listeners: Vec<&dyn tct_runtime::Input> = vec![&rx];
    listeners.extend(recorder.as_ref().map(|r| r as &dyn tct_runtime::Input));
    let tx = std::cell::RefCell::new(tx);
    let step = || {
        let mut tx = tx.borrow_mut();
        let mut got_input = false;
        while let Some(m) = rx.try_recv()? {
            got_input = true;
            clock.receive(&m, now_ns());
        }
        if let Some(r) = &recorder {
            while let Some(p) = r.try_recv()? {
                got_input = true;
                recorded = recorded.max(p.header().cycle);
            }
        }
        if clock.finished() {
            return Ok(Flow::Stop);
        }
        if recorder.is_some() && clock.boundary().is_some_and(|next| next > recorded + args.record_window) {
            // The recorder is behind: the next cycle waits for its progress.
            idle.check(got_input, services::RECORD_PROGRESS.name)?;
            stats.tick(&clock.counters, &clock.metrics)?;
            return Ok(Flow::Continue { wake_at: Some(stats.due()), got_input });
        }
        let state = clock.tick_after_boundary(Instant::now(), now_ns, |clock, next| {
            if !(ck.due(next) || (first_wall && next == 2)) {
                return Ok(());
            }
            ck.write(next, || {
                let (cycle, counters, robot) = clock.checkpoint()?;
                Ok((cycle, counters, robot, now_ns()))
            })
        })?;
        let sent = state.is_some();
        if let Some(s) = state {
            tx.send(s)?;
        }
        if let Some(ended) = clock.take_phase_end() {
            // The ended phase's final counters, at once: the launcher's progress ends on them.
            stats.publish(&ended, &clock.metrics, RunState::Running)?;
        }
        idle.check(got_input || sent, services::MOTOR.name)?;
        stats.tick(&clock.counters, &clock.metrics)?;
        Ok(Flow::Continue { wake_at: Some(clock.wake_at(stats.due())), got_input })
    };
    // The pre-wake warms the send path of the next tick's state (a sample loaned and handed
    // back unsent; the tick's time stamp is taken before its send).
    let ended = event_loop(common).run_with_prewake(&ipc, &listeners, step, || tx.borrow_mut().rehearse())?;
    let checkpoints = ck.finish()?;
    let (result, c, metrics) = clock.finish();
    stats.publish(&c, &metrics, RunState::Finished)?;
    if let Some(path) = &common.summary {
        let s = summary(kind, ended.name(), &c, &metrics, serde_json::to_value(&result)?);
        tct_runtime::Summary { checkpoints, ..s }.write(path)?;
    }
    Ok(())
}
