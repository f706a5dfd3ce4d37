//! One 16 ms brain cycle (64 steps of 0.25 ms) with realistic activity: the brain drives the
//! linear robot in closed loop (world → sensor-ingest → brain → motor-command, dopamine on
//! catches), as in training, after a minute of simulated warm-up.
//!
//! `cargo bench -p tct-benches --bench brain_cycle`. 160 µs per cycle is 100× real time. The
//! measured cycle includes the other four stages, which together cost well under a microsecond.

use criterion::{Criterion, criterion_group, criterion_main};
use dopamine::{Dopamine, DopamineConfig};
use motor_command::MotorConfig;
use robot_gateway::{LinearWorld, WorldConfig};
use sensor_ingest::{SensorConfig, SensorIngest};
use std::hint::black_box;
use tct_brain::{Brain, BrainConfig, NetworkSpec};
use tct_interfaces::DopamineRelease;

struct Loop {
    brain: Brain,
    world: LinearWorld,
    sensor: SensorIngest,
    dopamine: Dopamine,
    release: DopamineRelease,
}

impl Loop {
    fn new(plastic: bool) -> Loop {
        let mut brain = Brain::new(BrainConfig::TUNED, &NetworkSpec::default_spec(), 1).expect("brain");
        brain.set_plastic(plastic);
        let dopamine = Dopamine::new(DopamineConfig { baseline_tau_s: 100.0, ..DopamineConfig::PAPER });
        let mut lp = Loop {
            brain,
            world: LinearWorld::new(WorldConfig::PAPER, 2),
            sensor: SensorIngest::new(SensorConfig::SIMULATION, 3),
            dopamine,
            release: DopamineRelease::default(),
        };
        for _ in 0..3750 {
            lp.cycle();
        }
        lp
    }

    fn cycle(&mut self) -> f32 {
        let currents = self.sensor.currents(&self.world.sense());
        let spikes = self.brain.run_cycle(&currents, self.release);
        let command = MotorConfig::LINEAR.command(&spikes);
        let outcome = self.world.advance(command);
        self.release = self.dopamine.release(outcome.caught_after_cycles);
        command.velocity_cm_s
    }
}

fn bench(c: &mut Criterion) {
    for (name, plastic) in [("brain_cycle_plastic", true), ("brain_cycle_frozen", false)] {
        let mut lp = Loop::new(plastic);
        c.bench_function(name, |b| b.iter(|| black_box(lp.cycle())));
    }
}

#[allow(missing_docs)]
mod group {
    use super::*;
    criterion_group!(benches, bench);
}
use group::benches;
criterion_main!(benches);
