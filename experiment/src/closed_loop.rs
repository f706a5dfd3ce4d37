//! The five stages wired directly, in one process: world → sensor-ingest → brain →
//! motor-command → world, with the dopamine stage closing the learning loop.

use crate::config::ExperimentConfig;
use dopamine::Dopamine;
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
        let outcome = self.world.advance(command);
        self.release = self.dopamine.release(outcome.caught_after_cycles);
        CycleResult { spikes, caught_after_cycles: outcome.caught_after_cycles }
    }
}
