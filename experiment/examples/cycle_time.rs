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
//! that brain frozen in the same closed loop instead: back to back, and then each cycle alone
//! after 16 ms asleep (as on the wall clock) or spinning in place (the core kept busy), warmed by
//! `Brain::warm_caches` or not; the first and the fifth cycle after the gap, the modes
//! interleaved so that the VM's changes of speed fall on all of them, and beside each a probe
//! of the core's clock (a chain of dependent multiplies): what separates the bench's frozen
//! cycle from the pipeline brain's processing time.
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

/// How the 16 ms before a timed cycle are spent, for `--brain`.
#[derive(Clone, Copy)]
enum Gap {
    /// No gap: 20 cycles back to back, then the timed ones.
    None,
    /// Asleep (as a blocking wall-clock stage).
    Sleep,
    /// Spinning in place, the core never idle, touching nothing.
    Spin,
}

/// The modes `--brain` interleaves: (name, gap, `Brain::warm_caches` just before the cycle).
const MODES: [(&str, Gap, bool); 5] = [
    ("back to back", Gap::None, false),
    ("after a 16 ms sleep", Gap::Sleep, false),
    ("after a 16 ms sleep, warmed", Gap::Sleep, true),
    ("after 16 ms of spinning", Gap::Spin, false),
    ("after 16 ms of spinning, warmed", Gap::Spin, true),
];

/// Cycles timed after each gap: the first and the fifth are reported.
const AFTER_GAP: usize = 5;

/// The core's clock: a chain of 20 000 dependent shift-xor-multiplies in registers (a fixed
/// number of clocks each), µs. The VMs this runs on change speed by 2x within minutes; the
/// probe beside each mode shows whether the core itself ran slower there.
fn core_probe() -> f64 {
    let t = Instant::now();
    let mut x = black_box(1u64);
    for i in 0..20_000u64 {
        x = (x ^ (x >> 29)).wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ i;
    }
    black_box(x);
    t.elapsed().as_secs_f64() * 1e6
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
    // The modes interleaved, one after the other 200 times, so that a change of the machine's
    // speed during the run falls on every mode alike.
    let rounds = 200;
    let mut first = vec![Vec::with_capacity(rounds); MODES.len()];
    let mut fifth = vec![Vec::with_capacity(rounds); MODES.len()];
    let mut probe = vec![Vec::with_capacity(rounds); MODES.len()];
    let mut probe_before = vec![Vec::with_capacity(rounds); MODES.len()];
    for _ in 0..rounds {
        for (m, &(_, gap, warm)) in MODES.iter().enumerate() {
            match gap {
                Gap::None => {
                    for _ in 0..20 {
                        black_box(world.cycle(&mut brain).spikes);
                    }
                }
                Gap::Sleep => std::thread::sleep(Duration::from_millis(16)),
                Gap::Spin => {
                    let until = Instant::now() + Duration::from_millis(16);
                    while Instant::now() < until {
                        std::hint::spin_loop();
                    }
                }
            }
            probe_before[m].push(core_probe());
            if warm {
                black_box(brain.warm_caches());
            }
            for k in 0..AFTER_GAP {
                let t = Instant::now();
                black_box(world.cycle(&mut brain).spikes);
                let us = t.elapsed().as_secs_f64() * 1e6;
                if k == 0 {
                    first[m].push(us);
                } else if k == AFTER_GAP - 1 {
                    fifth[m].push(us);
                }
            }
            probe[m].push(core_probe());
        }
    }
    let pct = |v: &mut Vec<f64>, q: usize| {
        v.sort_by(f64::total_cmp);
        v[v.len() * q / 100]
    };
    println!("each cycle timed alone, {rounds} rounds of the modes interleaved; µs:");
    for (m, &(name, _, _)) in MODES.iter().enumerate() {
        println!(
            "{name:>32}: first cycle p50 {:.1}, p90 {:.1}; fifth cycle p50 {:.1}; core probe {:.1} before, {:.1} after",
            pct(&mut first[m], 50),
            pct(&mut first[m], 90),
            pct(&mut fifth[m], 50),
            pct(&mut probe_before[m], 50),
            pct(&mut probe[m], 50)
        );
    }
    let (best, median) = back_to_back(&mut brain, &mut world, 15);
    println!("back to back again: min {best:.1} µs, median {median:.1} µs");
}
