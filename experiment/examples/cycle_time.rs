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
//! With `--ab OTHER` (OTHER: another build of this harness, say the one of the commit before
//! a change) the two builds take turns on the same core, 200 cycles each, for 60 rounds per
//! case, each in a child process of its own that this one (which times nothing) drives over a
//! pipe: a change of the machine's speed that lasts longer than a turn falls on both alike,
//! which separate runs minutes apart cannot promise on these VMs. It prints each build's median and the median of the per-round ratio (OTHER over
//! this build), with its 10th and 90th percentiles. Pin it to one core: `taskset -c 1
//! target/release/examples/cycle_time --ab /tmp/old/cycle_time`.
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
    if let Some(k) = args.iter().position(|a| a == "--ab") {
        return ab(args.get(k + 1).expect("--ab OTHER"));
    }
    if args.iter().any(|a| a == "--ab-child") {
        return ab_child();
    }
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
    println!("sha after 60 s: {}", sha_after_60s());
}

/// The first 16 hex digits of the weights' hash of a fresh seed-1 brain after 60 s of
/// closed-loop training: an exact change keeps it.
fn sha_after_60s() -> String {
    let (brain, _) = closed_loop::warmed_up(Regime::Tuned, 1, true, 3750).expect("brain");
    brain.weights_sha256()[..16].to_string()
}

/// The cases `--ab` compares: (name, plastic).
const AB_CASES: [(&str, bool); 2] = [("plastic", true), ("frozen", false)];
/// Rounds per case and cycles per turn of `--ab`.
const AB_ROUNDS: usize = 60;
const AB_TURN: usize = 200;

/// One warmed-up brain and world per [`AB_CASES`] entry.
fn ab_brains() -> Vec<(tct_brain::Brain, ClosedLoop)> {
    AB_CASES
        .iter()
        .map(|&(_, plastic)| closed_loop::warmed_up(Regime::Tuned, 1, plastic, 3750).expect("brain"))
        .collect()
}

/// µs a cycle over one turn of [`AB_TURN`] cycles.
fn ab_turn(brain: &mut tct_brain::Brain, world: &mut ClosedLoop) -> f64 {
    let t = Instant::now();
    for _ in 0..AB_TURN {
        black_box(world.cycle(brain).spikes);
    }
    t.elapsed().as_secs_f64() * 1e6 / AB_TURN as f64
}

/// One build under `--ab`, a child process answering over a pipe.
struct AbChild {
    process: std::process::Child,
    to: std::process::ChildStdin,
    from: std::io::BufReader<std::process::ChildStdout>,
}

impl AbChild {
    fn start(exe: &std::path::Path) -> AbChild {
        let mut process = std::process::Command::new(exe)
            .arg("--ab-child")
            .stdin(std::process::Stdio::piped())
            .stdout(std::process::Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("starting {}: {e}", exe.display()));
        let to = process.stdin.take().expect("piped");
        let from = std::io::BufReader::new(process.stdout.take().expect("piped"));
        AbChild { process, to, from }
    }

    fn ask(&mut self, msg: &str) -> String {
        use std::io::{BufRead, Write};
        writeln!(self.to, "{msg}").expect("writing to a build");
        let mut line = String::new();
        self.from.read_line(&mut line).expect("reading a build");
        line.trim().to_string()
    }
}

/// `--ab OTHER`: this build and OTHER, each in a child process of its own (so that neither is
/// the one that coordinates), take turns.
fn ab(other: &str) {
    let this = std::env::current_exe().expect("this build's path");
    let mut builds = [AbChild::start(&this), AbChild::start(std::path::Path::new(other))];
    for b in &mut builds {
        assert_eq!(b.ask("ready"), "ready", "a build did not start");
    }
    println!("this build against {other}, turns of {AB_TURN} cycles, {AB_ROUNDS} rounds a case; µs a cycle:");
    for (c, &(name, _)) in AB_CASES.iter().enumerate() {
        let (mut mine, mut theirs, mut ratio) = (Vec::new(), Vec::new(), Vec::new());
        for r in 0..AB_ROUNDS {
            // Who goes first alternates, so neither build always follows the other.
            let mut turn = |k: usize| builds[k].ask(&format!("turn {c}")).parse::<f64>().expect("a time");
            let (a, b) = if r % 2 == 0 {
                let a = turn(0);
                (a, turn(1))
            } else {
                let b = turn(1);
                (turn(0), b)
            };
            mine.push(a);
            theirs.push(b);
            ratio.push(b / a);
        }
        let q = |v: &mut Vec<f64>, p: usize| {
            v.sort_by(f64::total_cmp);
            v[(v.len() - 1) * p / 100]
        };
        println!(
            "{name}: this {:.1}, other {:.1}; other / this p50 {:.3} (p10 {:.3}, p90 {:.3})",
            q(&mut mine, 50),
            q(&mut theirs, 50),
            q(&mut ratio, 50),
            q(&mut ratio, 10),
            q(&mut ratio, 90)
        );
    }
    let [a, b] = builds.each_mut().map(|b| b.ask("sha"));
    println!("sha after 60 s: this {a}, other {b}");
    for mut b in builds {
        drop(b.to);
        b.process.wait().expect("a build");
    }
}

/// The other side of `--ab`: answers `ready`, `turn CASE` (with its µs a cycle) and `sha`.
fn ab_child() {
    use std::io::{BufRead, Write};
    let mut brains = ab_brains();
    let mut out = std::io::stdout().lock();
    for line in std::io::stdin().lock().lines() {
        let line = line.expect("reading the pipe");
        let answer = match line.split_whitespace().collect::<Vec<_>>()[..] {
            ["ready"] => "ready".to_string(),
            ["turn", c] => {
                let (brain, world) = &mut brains[c.parse::<usize>().expect("a case")];
                format!("{}", ab_turn(brain, world))
            }
            ["sha"] => sha_after_60s(),
            _ => panic!("unknown request {line:?}"),
        };
        writeln!(out, "{answer}").expect("writing the pipe");
        out.flush().expect("writing the pipe");
    }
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

/// How a cycle after a gap is prepared for, for `--brain`.
#[derive(Clone, Copy, PartialEq)]
enum Warm {
    /// Not at all.
    No,
    /// `Brain::warm_caches` just before the cycle.
    Caches,
    /// A cycle of a copy of the brain and its world (made before the gap) first, then
    /// `Brain::warm_caches`.
    DryRun,
    /// Three cycles of the copy, then `Brain::warm_caches`.
    DryRun3,
    /// A cycle of the copy, then 900 µs of spinning in place, then `Brain::warm_caches`.
    DryRunThenSpin,
    /// A cycle of the brain itself on a copy of its world, everything the cycle changed put
    /// back (`Brain::rehearse_in_place`, the brain process's pre-wake).
    InPlace,
    /// The same, then 900 µs of yielding the core (`sched_yield` in a loop, as the pre-wake
    /// waits in the graph), then the cycle.
    InPlaceThenYield,
}

/// The modes `--brain` interleaves: (name, gap, how the cycle is prepared for).
const MODES: [(&str, Gap, Warm); 12] = [
    ("back to back", Gap::None, Warm::No),
    ("after a 16 ms sleep", Gap::Sleep, Warm::No),
    ("after a 16 ms sleep, warmed", Gap::Sleep, Warm::Caches),
    ("after a 16 ms sleep, dry run", Gap::Sleep, Warm::DryRun),
    ("after a 16 ms sleep, dry run x3", Gap::Sleep, Warm::DryRun3),
    ("after a 16 ms sleep, dry run, 900 us spin", Gap::Sleep, Warm::DryRunThenSpin),
    ("after a 16 ms sleep, in place", Gap::Sleep, Warm::InPlace),
    ("after a 16 ms sleep, in place, 900 us yield", Gap::Sleep, Warm::InPlaceThenYield),
    ("after 16 ms of spinning", Gap::Spin, Warm::No),
    ("after 16 ms of spinning, warmed", Gap::Spin, Warm::Caches),
    ("after 16 ms of spinning, dry run", Gap::Spin, Warm::DryRun),
    ("after 16 ms of spinning, in place", Gap::Spin, Warm::InPlace),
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
    let mut saved = None;
    for _ in 0..rounds {
        for (m, &(_, gap, warm)) in MODES.iter().enumerate() {
            let mut copy = matches!(warm, Warm::DryRun | Warm::DryRun3 | Warm::DryRunThenSpin)
                .then(|| (brain.clone(), world.clone()));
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
            if let Some((b, w)) = copy.as_mut() {
                black_box(w.cycle(b).spikes);
                if warm == Warm::DryRun3 {
                    black_box(w.cycle(b).spikes);
                    black_box(w.cycle(b).spikes);
                }
                if warm == Warm::DryRunThenSpin {
                    let until = Instant::now() + Duration::from_micros(900);
                    while Instant::now() < until {
                        std::hint::spin_loop();
                    }
                }
            }
            if matches!(warm, Warm::InPlace | Warm::InPlaceThenYield) {
                let mut w = world.clone();
                tct_brain::brain::CycleState::save(&brain, &mut saved);
                black_box(w.cycle(&mut brain).spikes);
                saved.as_ref().expect("saved").restore(&mut brain);
                if warm == Warm::InPlaceThenYield {
                    let until = Instant::now() + Duration::from_micros(900);
                    while Instant::now() < until {
                        std::thread::yield_now();
                    }
                }
            } else if warm != Warm::No {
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
            "{name:>46}: first cycle p50 {:.1}, p90 {:.1}; fifth cycle p50 {:.1}; core probe {:.1} before, {:.1} after",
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
