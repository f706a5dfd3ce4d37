//! A quick A/B harness of the brain cycle, for machines too noisy for criterion's figures:
//! the plastic and frozen `tuned` cycles of the `brain_cycle` bench (ROUNDS rounds of 500
//! cycles after 60 s of warm-up; min and median of the rounds' means), then the weights' hash of
//! a fresh seed-1 brain after 60 s of closed-loop training, so that an exact change is seen to
//! keep it. Deterministic work, so it also runs under `valgrind --tool=cachegrind` (built without
//! AVX-512, which valgrind does not know: `RUSTFLAGS="-C target-cpu=x86-64-v3"`) to compare
//! instruction counts and simulated cache misses of two builds:
//!
//! `cargo run --release -p tct-experiment --example cycle_time [ROUNDS]`
use std::hint::black_box;
use std::time::Instant;
use tct_experiment::closed_loop;
use tct_experiment::config::Regime;

fn main() {
    let rounds: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(15);
    for (name, regime, plastic) in [("plastic", Regime::Tuned, true), ("frozen", Regime::Tuned, false)] {
        let (mut brain, mut world) = closed_loop::warmed_up(regime, 1, plastic, 3750).expect("brain");
        let mut best = f64::INFINITY;
        let mut all = Vec::new();
        for _ in 0..rounds {
            let t = Instant::now();
            for _ in 0..500 {
                black_box(world.cycle(&mut brain).spikes);
            }
            let us = t.elapsed().as_secs_f64() * 1e6 / 500.0;
            best = best.min(us);
            all.push(us);
        }
        all.sort_by(f64::total_cmp);
        println!("{name}: min {best:.1} µs, median {:.1} µs", all[all.len() / 2]);
    }
    // Exactness: 60 s of seed-1 training from scratch, weights hash.
    let (brain, _) = closed_loop::warmed_up(Regime::Tuned, 1, true, 3750).expect("brain");
    println!("sha after 60 s: {}", &brain.weights_sha256()[..16]);
}
