//! The five stages wired directly, in one process: world → sensor-ingest → brain →
//! motor-command → world, with the dopamine stage closing the learning loop.

use crate::config::ExperimentConfig;
use crate::trace::{CycleTrace, Tracer};
use dopamine::{Dopamine, DopamineConfig};
use motor_command::MotorConfig;
use robot_gateway::{Placement, World};
use sensor_ingest::SensorIngest;
use tct_brain::Brain;
use tct_interfaces::stream_seed;
use tct_interfaces::{CycleSpikes, DopamineRelease};

pub use tct_interfaces::streams;

/// What one cycle produced.
#[derive(Debug, Clone, Copy)]
pub struct CycleResult {
    /// Spikes per group.
    pub spikes: CycleSpikes,
    /// Target age in cycles if it was caught this cycle.
    pub caught_after_cycles: Option<u32>,
}

/// The stages around a brain.
#[derive(Debug, Clone)]
pub struct ClosedLoop {
    /// The world.
    pub world: World,
    /// Sensor-ingest.
    pub sensor: SensorIngest,
    /// Dopamine.
    pub dopamine: Dopamine,
    /// Motor-command.
    pub motor: MotorConfig,
    release: DopamineRelease,
    /// When recorded (`tct experiment --record`): where each cycle's values go.
    pub tracer: Option<Tracer>,
    dopamine_cfg: DopamineConfig,
    caught_prev: u32,
    catches: u64,
}

/// A fresh brain of `regime` wired from `seed`, plastic or frozen, and its closed loop after
/// `warm_up` cycles: the `brain_cycle` bench's starting point (and `examples/cycle_time`'s).
pub fn warmed_up(
    regime: crate::config::Regime,
    seed: u64,
    plastic: bool,
    warm_up: usize,
) -> Result<(Brain, ClosedLoop), tct_brain::BrainError> {
    let cfg = regime.config();
    let mut brain = Brain::new(cfg.brain, &tct_brain::NetworkSpec::default_spec(), seed)?;
    brain.set_plastic(plastic);
    let mut world = ClosedLoop::new(&cfg, seed);
    for _ in 0..warm_up {
        world.cycle(&mut brain);
    }
    Ok((brain, world))
}

impl ClosedLoop {
    /// Stages seeded from `seed` (one stream per stage).
    pub fn new(cfg: &ExperimentConfig, seed: u64) -> ClosedLoop {
        ClosedLoop {
            world: World::new(cfg.world_kind, cfg.world, cfg.diff_drive, stream_seed(seed, streams::WORLD), true),
            sensor: SensorIngest::new(cfg.sensor, stream_seed(seed, streams::SENSOR)),
            dopamine: Dopamine::new(cfg.dopamine),
            motor: cfg.motor,
            release: DopamineRelease::default(),
            tracer: None,
            dopamine_cfg: cfg.dopamine,
            caught_prev: 0,
            catches: 0,
        }
    }

    /// Places robot and target.
    pub fn place(&mut self, p: Placement) {
        self.world.place(p);
    }

    /// One 16 ms cycle. The dopamine a catch releases reaches the brain at the next cycle.
    pub fn cycle(&mut self, brain: &mut Brain) -> CycleResult {
        let reading = self.world.sense();
        let currents = self.sensor.currents(&reading);
        let spikes = brain.run_cycle(&currents, self.release);
        let command = self.motor.command(&spikes);
        if let Some(t) = &mut self.tracer {
            // As the pipeline's messages of this cycle carry them: the state before the move,
            // the dopamine the brain took, its spikes, the command.
            let p = self.world.placement();
            let caught = self.caught_prev;
            t.push(CycleTrace {
                reading,
                caught_after_cycles: caught,
                robot_cm: p.robot_cm,
                target_cm: p.target_cm,
                catches: self.catches,
                currents,
                dopamine: self.release.amount,
                reward: if caught > 0 { self.dopamine_cfg.reward(caught) } else { 0.0 },
                spikes,
                command,
            });
        }
        let outcome = self.world.advance(command);
        self.caught_prev = outcome.caught_after_cycles.unwrap_or(0);
        self.catches += u64::from(outcome.caught_after_cycles.is_some());
        // The reading the next cycle starts from, as the pipeline's next robot state carries it.
        self.release = self.dopamine.release(outcome.caught_after_cycles, self.world.sense());
        CycleResult { spikes, caught_after_cycles: outcome.caught_after_cycles }
    }
}
