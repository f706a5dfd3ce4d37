//! The robot-gateway process, sim backend: it owns the world and the pipeline's clock.
//!
//! Each cycle it samples the sensors and publishes the robot state; the motor command that comes
//! back through sensor-ingest, the brain and motor-command moves the robot. With the lockstep
//! clock the next cycle starts when that command arrives; with the wall clock a cycle starts
//! every 16 ms and a command that has not arrived by then is a deadline miss (the robot keeps
//! the last velocity).

use crate::schedule::{EpisodeSpec, ScheduleOptions, schedule};
use crate::{DiffDriveConfig, World, WorldConfig, WorldKind};
use anyhow::Result;
use serde::{Deserialize, Serialize};
use std::time::{Duration, Instant};
use tct_interfaces::msg::{Episode, Header, Metric, MotorFrame, Phase, ProcessKind, RobotState, RunState, now_ns};
use tct_interfaces::{CYCLE_S, MotorCommand, services, stream_seed, streams};
use tct_runtime::event_loop::Flow;
use tct_runtime::stage::{CYCLE_NS, IdleGuard, event_loop};
use tct_runtime::stats::summary;
use tct_runtime::{Clock, CommonArgs, Counters, Ipc, Metrics, StatsPublisher, config_section};

/// Command line of the process (the launcher starts it).
#[derive(Debug, clap::Parser)]
#[command(
    name = "robot-gateway",
    version,
    args_override_self = true,
    about = "Pipeline stage: the robot (sim backend) and the cycle clock"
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
    /// Hardware: fail when the robot cannot be reached within this long at the start, s.
    #[arg(long, default_value_t = 5.0)]
    pub robot_connect_timeout_s: f64,
}

/// Where the robot is: the gateway's backend (`--backend` here, `--gateway` of `tct launch`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// The simulated world (`--world line` or `diff-drive`), lockstep or on the wall clock.
    Sim,
    /// A robot (or `tct robot-emulator`) over TCP at `--robot HOST:PORT`; wall clock only.
    Hardware,
}

impl Backend {
    /// Its name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Backend::Sim => "sim",
            Backend::Hardware => "hardware",
        }
    }
}

#[derive(serde::Deserialize)]
struct EvalSection {
    timeout_s: f64,
}

/// One catch during training.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CatchEvent {
    /// Simulated time into training, s.
    pub t_s: f64,
    /// How long the target had been there, s.
    pub catch_s: f64,
}

/// Catch times of one evaluation, in trial order.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PhaseTimes {
    /// Catch time per trial, s (a timeout counts as the timeout).
    pub times_s: Vec<f64>,
    /// Whether each trial timed out.
    pub timed_out: Vec<bool>,
}

/// What the gateway reports at the end (its summary's `result`), read back strictly by the
/// launcher and by `tct merge-hosts`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GatewayResult {
    /// Clock of the run.
    pub clock: String,
    /// Evaluations by phase name.
    pub evaluations: std::collections::BTreeMap<String, PhaseTimes>,
    /// Training catches.
    pub train_catches: Vec<CatchEvent>,
    /// Simulated training time, s.
    pub train_sim_s: f64,
    /// Wall time of the training, s.
    pub train_wall_s: f64,
    /// Cycles of the frozen run.
    pub run_cycles: u64,
    /// Catches in the frozen run.
    pub run_catches: u64,
    /// Wall time of the frozen run, s.
    pub run_wall_s: f64,
    /// Whether the schedule ran to its end.
    pub complete: bool,
    /// Hardware: the robot link's counters.
    pub link: Option<crate::hardware::LinkCounters>,
    /// Hardware: seconds from the start of the run until the robot reported being at its
    /// target.
    pub at_target_s: Option<f64>,
    /// Hardware: why the run is degraded (the robot link was lost during it); `None`: it was not.
    #[serde(default)]
    pub degraded: Option<String>,
}

struct Gateway {
    cfg: WorldConfig,
    kind: WorldKind,
    diff: DiffDriveConfig,
    seed: u64,
    episodes: Vec<EpisodeSpec>,
    next_episode: usize,
    current: Option<EpisodeSpec>,
    world: World,
    ep_cycle: u64,
    ep_start: Instant,
    start_flag: bool,
    cycle: u64,
    awaiting: Option<Header>,
    caught_prev: Option<u32>,
    last_cmd: MotorCommand,
    stopping: bool,
    result: GatewayResult,
    c: Counters,
}

impl Gateway {
    fn begin_next_episode(&mut self) {
        self.current = self.episodes.get(self.next_episode).copied();
        self.next_episode += 1;
        self.ep_cycle = 0;
        self.ep_start = Instant::now();
        self.start_flag = true;
        self.caught_prev = None;
        self.last_cmd = MotorCommand::default();
        match self.current {
            Some(EpisodeSpec::Trial { placement, seed, .. }) => {
                self.world = World::new(self.kind, self.cfg, self.diff, stream_seed(seed, streams::WORLD), true);
                self.world.place(placement);
            }
            Some(EpisodeSpec::Train { .. } | EpisodeSpec::Run { .. }) => {
                self.world = World::new(self.kind, self.cfg, self.diff, stream_seed(self.seed, streams::WORLD), true);
            }
            None => {}
        }
    }

    fn episode(&self) -> Episode {
        let (seed, trial, phase) = match self.current {
            Some(EpisodeSpec::Trial { phase, index, seed, .. }) => (seed, index, phase),
            Some(EpisodeSpec::Train { .. }) | None => (self.seed, 0, Phase::Train),
            Some(EpisodeSpec::Run { .. }) => (self.seed, 0, Phase::Run),
        };
        Episode {
            seed,
            trial,
            phase: phase as u8,
            start: u8::from(self.start_flag),
            stop: u8::from(self.current.is_none()),
            reserved: 0,
        }
    }

    /// Samples the sensors and builds the next cycle's state (or the stop message).
    fn next_state(&mut self) -> RobotState {
        self.cycle += 1;
        let now = now_ns();
        let header = Header { cycle: self.cycle, sample_ns: now, sent_ns: now };
        let mut s = RobotState { header, episode: self.episode(), ..RobotState::default() };
        if self.current.is_none() {
            self.stopping = true;
            return s;
        }
        s.set_reading(self.world.sense());
        s.caught_after_cycles = self.caught_prev.unwrap_or(0);
        let p = self.world.placement();
        s.robot_cm = p.robot_cm;
        s.target_cm = p.target_cm;
        s.catches = self.c.catches;
        self.start_flag = false;
        self.awaiting = Some(header);
        s
    }

    /// Moves the world with `cmd` for the cycle in flight and does the episode's bookkeeping.
    fn apply(&mut self, cmd: MotorCommand) {
        self.awaiting = None;
        self.last_cmd = cmd;
        let outcome = self.world.advance(cmd);
        self.ep_cycle += 1;
        self.c.sim_s += CYCLE_S;
        self.caught_prev = outcome.caught_after_cycles;
        let k = self.ep_cycle;
        if outcome.caught_after_cycles.is_some() {
            self.c.catches += 1;
        }
        let done = match self.current {
            Some(EpisodeSpec::Train { cycles, until_catches }) => {
                if let Some(age) = outcome.caught_after_cycles {
                    self.result
                        .train_catches
                        .push(CatchEvent { t_s: k as f64 * CYCLE_S, catch_s: age as f64 * CYCLE_S });
                }
                let enough = until_catches.is_some_and(|n| self.result.train_catches.len() as u64 >= n);
                if k >= cycles || enough {
                    self.result.train_sim_s = k as f64 * CYCLE_S;
                    self.result.train_wall_s = self.ep_start.elapsed().as_secs_f64();
                    true
                } else {
                    false
                }
            }
            Some(EpisodeSpec::Trial { phase, max_cycles, .. }) => {
                let caught = outcome.caught_after_cycles.is_some();
                if caught || k >= max_cycles {
                    let e = self.result.evaluations.entry(phase.name().to_string()).or_default();
                    e.times_s.push(k as f64 * CYCLE_S);
                    e.timed_out.push(!caught);
                    true
                } else {
                    false
                }
            }
            Some(EpisodeSpec::Run { cycles }) => {
                if outcome.caught_after_cycles.is_some() {
                    self.result.run_catches += 1;
                }
                self.result.run_cycles = k;
                if k >= cycles {
                    self.result.run_wall_s = self.ep_start.elapsed().as_secs_f64();
                    true
                } else {
                    false
                }
            }
            None => false,
        };
        if done {
            self.begin_next_episode();
        }
    }
}

/// Runs the process.
pub fn run(args: &Args) -> Result<()> {
    if args.backend == Backend::Hardware {
        return crate::process_hardware::run(args);
    }
    let common = &args.common;
    let cfg: WorldConfig = config_section(&common.config, "world")?;
    cfg.validate().map_err(anyhow::Error::msg)?;
    let world_kind: WorldKind = config_section(&common.config, "world_kind")?;
    let diff: DiffDriveConfig = config_section(&common.config, "diff_drive")?;
    diff.validate().map_err(anyhow::Error::msg)?;
    let eval: EvalSection = config_section(&common.config, "eval")?;
    anyhow::ensure!(args.train_s >= 0.0 && args.duration_s >= 0.0, "--train-s and --duration-s must be >= 0");
    let episodes = schedule(
        &cfg,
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
    common.pin()?;
    let kind = ProcessKind::RobotGateway;
    let ipc = Ipc::new(&common.prefix, kind.name())?;
    let mut tx = ipc.sender::<RobotState>(&services::ROBOT_STATE)?;
    let rx = ipc.receiver::<MotorFrame>(&services::MOTOR)?;
    let mut stats = StatsPublisher::new(&ipc, kind, common.stats_every_ms)?;
    let mut metrics = Metrics::default();
    let mut idle = IdleGuard::new(common);
    let mut gw = Gateway {
        cfg,
        kind: world_kind,
        diff,
        seed: args.seed,
        episodes,
        next_episode: 0,
        current: None,
        world: World::new(world_kind, cfg, diff, stream_seed(args.seed, streams::WORLD), true),
        ep_cycle: 0,
        ep_start: Instant::now(),
        start_flag: true,
        cycle: 0,
        awaiting: None,
        caught_prev: None,
        last_cmd: MotorCommand::default(),
        stopping: false,
        result: GatewayResult { clock: common.clock.name().into(), ..GatewayResult::default() },
        c: Counters::default(),
    };
    gw.begin_next_episode();
    tct_runtime::announce_ready(kind);
    // Start only when the downstream stages are listening, so the first cycle is not lost.
    tx.wait_for_subscribers(args.expect_subscribers, Duration::from_secs_f64(args.subscribers_timeout_s))?;
    let period = Duration::from_nanos(CYCLE_NS);
    let wall = common.clock == Clock::Wall;
    let mut next_tick = Instant::now();
    let mut last_sample: Option<u64> = None;
    let mut finished = false;
    let ended = event_loop(common).run(&ipc, &[&rx.listener], || {
        let mut got_input = false;
        while let Some(m) = rx.try_recv()? {
            got_input = true;
            let now = now_ns();
            metrics.record_span(Metric::HopMotorGateway, m.header.sent_ns, now);
            if m.episode.stops() {
                finished = gw.stopping;
                continue;
            }
            match gw.awaiting {
                Some(h) if h.cycle == m.header.cycle => {
                    metrics.record_span(Metric::EndToEnd, m.header.sample_ns, now);
                    if now.saturating_sub(m.header.sample_ns) > CYCLE_NS {
                        gw.c.cycle_misses += 1;
                    }
                    gw.apply(m.command());
                    gw.c.cycles += 1;
                    gw.c.last = m.header;
                }
                _ => gw.c.dropped += 1,
            }
        }
        if finished {
            return Ok(Flow::Stop);
        }
        let mut send = false;
        if wall {
            if Instant::now() >= next_tick && !gw.stopping {
                if gw.awaiting.is_some() {
                    // The command for the cycle in flight is late: counted, and the robot keeps
                    // its last velocity for this cycle.
                    gw.c.cycle_misses += 1;
                    let cmd = gw.last_cmd;
                    gw.apply(cmd);
                    gw.c.cycles += 1;
                }
                send = true;
                next_tick += period;
                if next_tick < Instant::now() {
                    next_tick = Instant::now() + period;
                }
            }
        } else if gw.awaiting.is_none() && !gw.stopping {
            send = true;
        }
        if send {
            let s = gw.next_state();
            if let Some(prev) = last_sample {
                metrics.record_span(Metric::CyclePeriod, prev, s.header.sample_ns);
            }
            last_sample = Some(s.header.sample_ns);
            gw.c.phase = s.episode.phase;
            tx.send(s)?;
        }
        idle.check(got_input || send, services::MOTOR.name)?;
        stats.tick(&gw.c, &metrics)?;
        let wake_at = if wall && !gw.stopping { next_tick.min(stats.due()) } else { stats.due() };
        Ok(Flow::Continue { wake_at: Some(wake_at), got_input })
    })?;
    gw.result.complete = finished;
    if let Some(EpisodeSpec::Train { .. }) = gw.current {
        // Stopped during training (a signal, a failure elsewhere): what was trained so far, so
        // the time matches the catches counted.
        gw.result.train_sim_s = gw.ep_cycle as f64 * CYCLE_S;
        gw.result.train_wall_s = gw.ep_start.elapsed().as_secs_f64();
    }
    stats.publish(&gw.c, &metrics, RunState::Finished)?;
    if let Some(path) = &common.summary {
        summary(kind, ended.name(), &gw.c, &metrics, serde_json::to_value(&gw.result)?).write(path)?;
    }
    Ok(())
}
