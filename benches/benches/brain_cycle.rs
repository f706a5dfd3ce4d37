//! One 16 ms brain cycle (64 steps of 0.25 ms) with realistic activity: the target sensed on one
//! side through sensor-ingest, babbling on, plasticity on, a reward now and then.
//!
//! `cargo bench -p tct-benches --bench brain_cycle`. 160 µs per cycle is 100x real time.

use criterion::{Criterion, criterion_group, criterion_main};
use sensor_ingest::{SensorConfig, SensorIngest};
use std::hint::black_box;
use tct_brain::{Brain, BrainConfig, NetworkSpec};
use tct_interfaces::{DopamineRelease, SensorReading};

fn bench(c: &mut Criterion) {
    let spec = NetworkSpec::default_spec();
    for (name, plastic) in [("brain_cycle_plastic", true), ("brain_cycle_frozen", false)] {
        let mut brain = Brain::new(BrainConfig::TUNED, &spec, 1).expect("brain");
        brain.set_plastic(plastic);
        let mut sensor = SensorIngest::new(SensorConfig::SIMULATION, 2);
        let reading = SensorReading { right_cm: Some(30.0), left_cm: None };
        // Warm up into steady activity.
        for _ in 0..500 {
            let cur = sensor.currents(&reading);
            brain.run_cycle(&cur, DopamineRelease::default());
        }
        let mut k = 0u32;
        c.bench_function(name, |b| {
            b.iter(|| {
                k += 1;
                let cur = sensor.currents(&reading);
                let release = DopamineRelease { amount: if k.is_multiple_of(1000) { 0.5 } else { -0.0005 } };
                black_box(brain.run_cycle(black_box(&cur), release))
            })
        });
    }
}

#[allow(missing_docs)]
mod group {
    use super::*;
    criterion_group!(benches, bench);
}
use group::benches;
criterion_main!(benches);
