//! One 16 ms brain cycle (64 steps of 0.25 ms) with realistic activity: the brain drives the
//! linear robot in closed loop exactly as `tct experiment` trains it (the same `ClosedLoop`:
//! world → sensor-ingest → brain → motor-command, dopamine on catches), after a minute of
//! simulated warm-up.
//!
//! `cargo bench -p tct-benches --bench brain_cycle`. 160 µs per cycle is 100× real time. The
//! measured cycle includes the other four stages, which together cost well under a microsecond.
//! Three cases: the `tuned` regime plastic (as in training) and frozen (as in evaluation), and
//! the `tuned-fast` regime plastic (its weight pass runs once per four cycles). A fourth,
//! `brain_cycle_frozen_after_16ms_sleep`, times a frozen cycle that follows a 16 ms sleep, as
//! every cycle of the pipeline on the wall clock does (what the caches and the idle core cost),
//! plain, `warmed` by `Brain::warm_caches` first, `rehearsed` (a cycle of a scratch copy of the
//! brain, then `Brain::warm_caches`, as the brain process's pre-wake did before) and
//! `rehearsed_in_place` (a cycle of the brain itself, everything it changed put back:
//! `Brain::rehearse_in_place`, as the brain process does by default when it wakes before its
//! input, `--prewake-us`, `tct-brain --warm-up`).

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use tct_brain::brain::CycleState;
use tct_experiment::closed_loop;
use tct_experiment::config::Regime;

fn bench(c: &mut Criterion) {
    let cases = [
        ("brain_cycle_plastic", Regime::Tuned, true),
        ("brain_cycle_frozen", Regime::Tuned, false),
        ("brain_cycle_plastic_tuned_fast", Regime::TunedFast, true),
    ];
    for (name, regime, plastic) in cases {
        let (mut brain, mut world) = closed_loop::warmed_up(regime, 1, plastic, 3750).expect("brain");
        c.bench_function(name, |b| b.iter(|| black_box(world.cycle(&mut brain).spikes)));
        if !plastic && regime == Regime::Tuned {
            let mut g = c.benchmark_group("brain_cycle_frozen_after_16ms_sleep");
            g.sample_size(20).measurement_time(std::time::Duration::from_secs(8));
            g.bench_function("cycle", |b| {
                b.iter_custom(|iters| {
                    let mut total = std::time::Duration::ZERO;
                    for _ in 0..iters {
                        std::thread::sleep(std::time::Duration::from_millis(16));
                        let t = std::time::Instant::now();
                        black_box(world.cycle(&mut brain).spikes);
                        total += t.elapsed();
                    }
                    total
                })
            });
            // As the brain process pre-wakes: `Brain::warm_caches` just before the cycle.
            g.bench_function("warmed", |b| {
                b.iter_custom(|iters| {
                    let mut total = std::time::Duration::ZERO;
                    for _ in 0..iters {
                        std::thread::sleep(std::time::Duration::from_millis(16));
                        black_box(brain.warm_caches());
                        let t = std::time::Instant::now();
                        black_box(world.cycle(&mut brain).spikes);
                        total += t.elapsed();
                    }
                    total
                })
            });
            // As the brain process pre-wakes by default (`--warm-up rehearse`): a cycle of a
            // scratch copy of the brain (taken before, run on its own input), then
            // `Brain::warm_caches`, then the cycle timed.
            let (mut copy, mut copy_world) = (brain.clone(), world.clone());
            g.bench_function("rehearsed", |b| {
                b.iter_custom(|iters| {
                    let mut total = std::time::Duration::ZERO;
                    for _ in 0..iters {
                        std::thread::sleep(std::time::Duration::from_millis(16));
                        black_box(copy_world.cycle(&mut copy).spikes);
                        black_box(brain.warm_caches());
                        let t = std::time::Instant::now();
                        black_box(world.cycle(&mut brain).spikes);
                        total += t.elapsed();
                    }
                    total
                })
            });
            // As the brain process pre-wakes by default now: a cycle of the brain itself (on
            // the input of a copy of its world), and what the cycle changed put back.
            let mut saved = None;
            g.bench_function("rehearsed_in_place", |b| {
                b.iter_custom(|iters| {
                    let mut total = std::time::Duration::ZERO;
                    for _ in 0..iters {
                        std::thread::sleep(std::time::Duration::from_millis(16));
                        let mut rehearsal_world = world.clone();
                        CycleState::save(&brain, &mut saved);
                        black_box(rehearsal_world.cycle(&mut brain).spikes);
                        saved.as_ref().expect("saved").restore(&mut brain);
                        let t = std::time::Instant::now();
                        black_box(world.cycle(&mut brain).spikes);
                        total += t.elapsed();
                    }
                    total
                })
            });
            g.finish();
        }
    }
}

#[allow(missing_docs)]
mod group {
    use super::*;
    criterion_group!(benches, bench);
}
use group::benches;
criterion_main!(benches);
