//! A quick A/B harness of the brain cycle, for machines too noisy for criterion's figures:
//! the plastic and frozen `tuned` cycles of the `brain_cycle` bench (ROUNDS rounds of 500
//! cycles after 60 s of warm-up; min and median of the rounds' means), then the weights' hash of
//! a fresh seed-1 brain after 60 s of closed-loop training, so that an exact change is seen to
//! keep it. Deterministic work, so it also runs under `valgrind --tool=cachegrind` (built without
//! AVX-512, which valgrind does not know: `RUSTFLAGS="-C target-cpu=x86-64-v3"`) to compare
//! instruction counts and simulated cache misses of two builds:
//!
//! `cargo run --release -p tct-experiment --example cycle_time [ROUNDS]`
//!
//! With `--brain FILE` (a saved brain, as `tct bench latency --load-brain` drives) it times
//! that brain frozen in the same closed loop instead, back to back and then each cycle after a
//! 16 ms sleep (as on the wall clock), warmed by `Brain::warm_caches` or not, and after 16 ms of
//! spinning in place (the core kept busy): what separates the
//! bench's frozen cycle from the pipeline brain's processing time.
use std::hint::black_box;
use std::time::{Duration, Instant};
use tct_experiment::closed_loop::{self, ClosedLoop};
use tct_experiment::config::Regime;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if let Some(k) = args.iter().position(|a| a == "--brain") {
        let path = args.get(k + 1).expect("--brain FILE");
        return saved(std::path::Path::new(path));
    }
    let rounds: usize = args.first().and_then(|s| s.parse().ok()).unwrap_or(15);
    for (name, regime, plastic) in [("plastic", Regime::Tuned, true), ("frozen", Regime::Tuned, false)] {
        let (mut brain, mut world) = closed_loop::warmed_up(regime, 1, plastic, 3750).expect("brain");
        let (best, median) = back_to_back(&mut brain, &mut world, rounds);
        println!("{name}: min {best:.1} µs, median {median:.1} µs");
    }
    // Exactness: 60 s of seed-1 training from scratch, weights hash.
    let (brain, _) = closed_loop::warmed_up(Regime::Tuned, 1, true, 3750).expect("brain");
    println!("sha after 60 s: {}", &brain.weights_sha256()[..16]);
}

/// Min and median over `rounds` rounds of 500 cycles, µs a cycle.
fn back_to_back(brain: &mut tct_brain::Brain, world: &mut ClosedLoop, rounds: usize) -> (f64, f64) {
    let mut all = Vec::new();
    for _ in 0..rounds {
        let t = Instant::now();
        for _ in 0..500 {
            black_box(world.cycle(brain).spikes);
        }
        all.push(t.elapsed().as_secs_f64() * 1e6 / 500.0);
    }
    all.sort_by(f64::total_cmp);
    (all[0], all[all.len() / 2])
}

/// Percentiles of `n` cycles each after a 16 ms sleep (or 16 ms of spinning in place), µs.
fn after_sleep(brain: &mut tct_brain::Brain, world: &mut ClosedLoop, n: usize, warm: bool, spin: bool) -> String {
    let mut all = Vec::with_capacity(n);
    for _ in 0..n {
        if spin {
            let until = Instant::now() + Duration::from_millis(16);
            while Instant::now() < until {
                std::hint::spin_loop();
            }
        } else {
            std::thread::sleep(Duration::from_millis(16));
        }
        if warm {
            black_box(brain.warm_caches());
        }
        let t = Instant::now();
        black_box(world.cycle(brain).spikes);
        all.push(t.elapsed().as_secs_f64() * 1e6);
    }
    all.sort_by(f64::total_cmp);
    format!("p50 {:.1} µs, p90 {:.1} µs", all[n / 2], all[n * 9 / 10])
}

fn saved(path: &std::path::Path) {
    let cfg = Regime::Tuned.config();
    let file = tct_brain::brain_file::BrainFile::load(path, cfg.brain.plasticity.w_max_mv).expect("the brain file");
    let mut brain = file.into_brain(cfg.brain, 1).expect("brain");
    brain.set_plastic(false);
    let mut world = ClosedLoop::new(&cfg, 1);
    for _ in 0..3750 {
        world.cycle(&mut brain);
    }
    let (best, median) = back_to_back(&mut brain, &mut world, 15);
    println!("{}: frozen back to back: min {best:.1} µs, median {median:.1} µs", path.display());
    println!("after a 16 ms sleep: {}", after_sleep(&mut brain, &mut world, 300, false, false));
    println!("after a 16 ms sleep, warmed: {}", after_sleep(&mut brain, &mut world, 300, true, false));
    println!("after 16 ms of spinning: {}", after_sleep(&mut brain, &mut world, 300, false, true));
    let (best, median) = back_to_back(&mut brain, &mut world, 15);
    println!("back to back again: min {best:.1} µs, median {median:.1} µs");
}
