//! The simulated robot: the world of the paper's simulation (or the differential-drive one)
//! playing the run's schedule, as a [`Robot`] of the cycle clock.
//!
//! Each cycle it samples the sensors into the state; the cycle's motor command moves the world
//! and does the episode's bookkeeping (catch times, training catches, the frozen run). An
//! episode ends on its catch, its timeout or its length, and the next one begins at once, so
//! every stage resets exactly when the one-process experiment would.

use crate::result::{CatchEvent, GatewayResult};
use crate::robot::Robot;
use crate::schedule::EpisodeSpec;
use crate::{DiffDriveConfig, World, WorldConfig, WorldKind};
use std::time::Instant;
use tct_interfaces::msg::{Episode, Header, Phase, RobotState};
use tct_interfaces::{CYCLE_S, MotorCommand, stream_seed, streams};
use tct_runtime::{Counters, Metrics};

/// The worlds a simulated run can use.
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
pub struct Worlds {
    /// Which world.
    pub kind: WorldKind,
    /// The linear world's parameters.
    pub linear: WorldConfig,
    /// The differential-drive world's parameters.
    pub diff: DiffDriveConfig,
}

/// The simulated robot and its schedule.
/// The whole of it is the gateway's checkpoint (beside the clock's cycle and counters).
#[derive(Debug, serde::Serialize, serde::Deserialize)]
pub struct SimRobot {
    worlds: Worlds,
    seed: u64,
    episodes: Vec<EpisodeSpec>,
    next_episode: usize,
    current: Option<EpisodeSpec>,
    world: World,
    ep_cycle: u64,
    /// Not in a checkpoint: a restored episode times its wall clock from the restart, on top of
    /// `ep_wall_s`.
    #[serde(skip, default = "Instant::now")]
    ep_start: Instant,
    /// Wall-clock seconds the episode ran before `ep_start` (in the launches before a restore:
    /// the checkpoint carries them beside the robot, [`Robot::state`]), so that a resumed
    /// training's `train_wall_s` is all of its training and its real-time factor an honest one
    /// (it used to divide the whole training's simulated time by the last launch's wall time).
    #[serde(skip)]
    ep_wall_s: f64,
    start_flag: bool,
    caught_prev: Option<u32>,
    last_cmd: MotorCommand,
    /// Cycles missed in a row (wall clock): past [`SAFETY_STOP_CYCLES`] the robot stands.
    missed_in_row: u32,
    result: GatewayResult,
}

/// Missed cycles in a row after which the simulated robot stops, as the robot link's safety stop
/// does after one quiet 100 ms link period (7 cycles: 112 ms).
pub const SAFETY_STOP_CYCLES: u32 = 7;

impl SimRobot {
    /// A robot that plays `episodes` in order, seeded from the experiment's `seed`; its first
    /// episode begins now. `clock` is the run's clock, by name, for the result.
    pub fn new(worlds: Worlds, seed: u64, episodes: Vec<EpisodeSpec>, clock: &str) -> SimRobot {
        let mut robot = SimRobot {
            worlds,
            seed,
            episodes,
            next_episode: 0,
            current: None,
            world: SimRobot::world(worlds, seed),
            ep_cycle: 0,
            ep_start: Instant::now(),
            ep_wall_s: 0.0,
            start_flag: true,
            caught_prev: None,
            last_cmd: MotorCommand::default(),
            missed_in_row: 0,
            result: GatewayResult { clock: clock.into(), ..GatewayResult::default() },
        };
        robot.begin_next_episode();
        robot
    }

    fn world(w: Worlds, seed: u64) -> World {
        World::new(w.kind, w.linear, w.diff, stream_seed(seed, streams::WORLD), true)
    }

    /// Moves the world by `cmd` for a cycle; the next episode begins when this one ended.
    fn step(&mut self, cmd: MotorCommand, c: &mut Counters) {
        if self.apply(cmd, c) {
            self.begin_next_episode();
        }
    }

    /// The result so far.
    pub fn result(&self) -> &GatewayResult {
        &self.result
    }

    /// Wall-clock seconds of the episode so far, over every launch it ran in.
    fn ep_wall(&self) -> f64 {
        self.ep_wall_s + self.ep_start.elapsed().as_secs_f64()
    }

    fn begin_next_episode(&mut self) {
        self.current = self.episodes.get(self.next_episode).copied();
        self.next_episode += 1;
        self.ep_cycle = 0;
        self.ep_start = Instant::now();
        self.ep_wall_s = 0.0;
        self.start_flag = true;
        self.caught_prev = None;
        self.last_cmd = MotorCommand::default();
        match self.current {
            Some(EpisodeSpec::Trial { placement, seed, .. }) => {
                self.world = SimRobot::world(self.worlds, seed);
                self.world.place(placement);
            }
            Some(EpisodeSpec::Train { .. } | EpisodeSpec::Run { .. }) => {
                self.world = SimRobot::world(self.worlds, self.seed);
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

    /// Moves the world with `cmd` and does the episode's bookkeeping; returns whether the
    /// episode ended.
    fn apply(&mut self, cmd: MotorCommand, c: &mut Counters) -> bool {
        self.last_cmd = cmd;
        let outcome = self.world.advance(cmd);
        self.ep_cycle += 1;
        c.sim_s += CYCLE_S;
        c.phase_sim_s += CYCLE_S;
        self.caught_prev = outcome.caught_after_cycles;
        let k = self.ep_cycle;
        if outcome.caught_after_cycles.is_some() {
            c.catches += 1;
            c.phase_catches += 1;
        }
        match self.current {
            Some(EpisodeSpec::Train { cycles, until_catches }) => {
                if let Some(age) = outcome.caught_after_cycles {
                    self.result
                        .train_catches
                        .push(CatchEvent { t_s: k as f64 * CYCLE_S, catch_s: age as f64 * CYCLE_S });
                }
                let enough = until_catches.is_some_and(|n| self.result.train_catches.len() as u64 >= n);
                if k >= cycles || enough {
                    self.result.train_sim_s = k as f64 * CYCLE_S;
                    self.result.train_wall_s = self.ep_wall();
                    return true;
                }
                false
            }
            Some(EpisodeSpec::Trial { phase, max_cycles, .. }) => {
                let caught = outcome.caught_after_cycles.is_some();
                if caught || k >= max_cycles {
                    let e = self.result.evaluations.entry(phase.name().to_string()).or_default();
                    e.times_s.push(k as f64 * CYCLE_S);
                    e.timed_out.push(!caught);
                    return true;
                }
                false
            }
            Some(EpisodeSpec::Run { cycles }) => {
                if outcome.caught_after_cycles.is_some() {
                    self.result.run_catches += 1;
                }
                self.result.run_cycles = k;
                if k >= cycles {
                    self.result.run_wall_s = self.ep_wall();
                    return true;
                }
                false
            }
            None => false,
        }
    }
}

impl Robot for SimRobot {
    const SIMULATED: bool = true;

    fn state(&self) -> anyhow::Result<Vec<u8>> {
        Ok(postcard::to_allocvec(&(self, self.ep_wall()))?)
    }

    fn restore(&mut self, state: &[u8]) -> anyhow::Result<()> {
        let (robot, wall_s): (SimRobot, f64) = postcard::from_bytes(state)?;
        *self = robot;
        self.ep_wall_s = wall_s;
        Ok(())
    }

    fn next_state(&mut self, header: Header, c: &mut Counters) -> RobotState {
        let mut s = RobotState { header, episode: self.episode(), ..RobotState::default() };
        if self.current.is_none() {
            return s;
        }
        s.set_reading(self.world.sense());
        s.caught_after_cycles = self.caught_prev.unwrap_or(0);
        let p = self.world.placement();
        s.robot_cm = p.robot_cm;
        s.target_cm = p.target_cm;
        s.catches = c.catches;
        self.start_flag = false;
        s
    }

    fn command(&mut self, cmd: MotorCommand, c: &mut Counters) {
        self.missed_in_row = 0;
        self.step(cmd, c);
    }

    /// The robot keeps its last velocity for the cycle; after [`SAFETY_STOP_CYCLES`] missed in
    /// a row (a crashed process, a stall) it stands until a command comes.
    fn missed(&mut self, c: &mut Counters) {
        self.missed_in_row = self.missed_in_row.saturating_add(1);
        let cmd = if self.missed_in_row >= SAFETY_STOP_CYCLES { MotorCommand::default() } else { self.last_cmd };
        self.step(cmd, c);
    }

    fn finish(mut self, complete: bool, _: &mut Counters, _: &mut Metrics) -> GatewayResult {
        self.result.complete = complete;
        if let Some(EpisodeSpec::Train { .. }) = self.current {
            // Stopped during training (a signal, a failure elsewhere): what was trained so far,
            // so the time matches the catches counted.
            self.result.train_sim_s = self.ep_cycle as f64 * CYCLE_S;
            self.result.train_wall_s = self.ep_wall();
        }
        self.result
    }
}

#[cfg(test)]
mod tests;
