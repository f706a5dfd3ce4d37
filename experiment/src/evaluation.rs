//! Evaluation: catch times from fixed start positions with plasticity frozen.
//!
//! Every trial starts the brain from rest with a babbling and sensor seed of its own, so the
//! untrained brain, the trained brain and the direction control meet the same start positions
//! and the same noise: the comparison is paired. Trials run on several threads; each trial is
//! self-contained, so the result does not depend on the thread count.

use crate::closed_loop::ClosedLoop;
use crate::config::ExperimentConfig;
use crate::stats;
use crate::trace::{TraceSink, Tracer};
use robot_gateway::Placement;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Duration;
use tct_brain::Brain;
use tct_interfaces::CYCLE_S;
use tct_interfaces::msg::Phase;

pub use robot_gateway::TrialSet;

/// Catch times of one evaluation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Evaluation {
    /// Number of trials.
    pub trials: usize,
    /// Mean catch time, s (a timeout counts as the timeout).
    pub mean_s: f64,
    /// Sample standard deviation, s.
    pub sd_s: f64,
    /// Trials that hit the timeout.
    pub timeouts: usize,
    /// Every trial's catch time, s, in trial order.
    pub times_s: Vec<f64>,
}

/// Runs every trial of `set` with a frozen copy of `brain` on `threads` threads, calling
/// `progress(trials done, trials)` from the calling thread about five times a second. Results do
/// not depend on `threads`.
pub fn evaluate_with_progress(
    brain: &Brain,
    cfg: &ExperimentConfig,
    set: &TrialSet,
    threads: usize,
    progress: impl FnMut(usize, usize),
) -> Evaluation {
    evaluate_traced(brain, cfg, set, threads, progress, None, None)
}

/// [`evaluate_with_progress`], each trial's cycles handed to `trace` (as `phase`) when it ends.
/// Once `stop` is set no further trial starts; the result is then not one to report (the
/// trials not run are left at 0 s), and [`crate::experiment::run`] discards it.
pub fn evaluate_traced(
    brain: &Brain,
    cfg: &ExperimentConfig,
    set: &TrialSet,
    threads: usize,
    mut progress: impl FnMut(usize, usize),
    trace: Option<(&TraceSink, Phase)>,
    stop: Option<&AtomicBool>,
) -> Evaluation {
    let n = set.placements.len();
    let max_cycles = (cfg.eval.timeout_s / CYCLE_S).round() as u32;
    let mut results = vec![(0.0f64, false); n];
    let threads = threads.clamp(1, n.max(1));
    let chunk = n.div_ceil(threads).max(1);
    let done = AtomicUsize::new(0);
    std::thread::scope(|s| {
        let mut workers = Vec::new();
        for (c, out) in results.chunks_mut(chunk).enumerate() {
            let mut b = brain.clone();
            let done = &done;
            workers.push(s.spawn(move || {
                b.set_plastic(false);
                for (k, slot) in out.iter_mut().enumerate() {
                    if stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
                        break;
                    }
                    let i = c * chunk + k;
                    let tracer = trace.map(|(sink, phase)| Tracer::new(sink.clone(), phase, i as u32, set.seeds[i]));
                    *slot = trial(&mut b, cfg, set.placements[i], set.seeds[i], max_cycles, tracer);
                    done.fetch_add(1, Ordering::Relaxed);
                }
            }));
        }
        // Until every worker has ended (a panicking one too: the scope then re-raises it).
        while !workers.iter().all(|w| w.is_finished()) {
            progress(done.load(Ordering::Relaxed), n);
            std::thread::sleep(Duration::from_millis(200));
        }
    });
    progress(n, n);
    Evaluation::from_trials(&results)
}

impl Evaluation {
    /// From each trial's catch time and whether it timed out.
    pub fn from_trials(results: &[(f64, bool)]) -> Evaluation {
        let times: Vec<f64> = results.iter().map(|r| r.0).collect();
        Evaluation {
            trials: results.len(),
            mean_s: stats::mean(&times),
            sd_s: stats::sd(&times),
            timeouts: results.iter().filter(|r| r.1).count(),
            times_s: times,
        }
    }
}

/// One trial: catch time in s and whether it timed out.
fn trial(
    brain: &mut Brain,
    cfg: &ExperimentConfig,
    p: Placement,
    seed: u64,
    max_cycles: u32,
    tracer: Option<Tracer>,
) -> (f64, bool) {
    brain.reset_state();
    brain.reseed(seed);
    let mut lp = ClosedLoop::new(cfg, seed);
    lp.tracer = tracer;
    lp.place(p);
    let mut result = (max_cycles as f64 * CYCLE_S, true);
    for k in 1..=max_cycles {
        if lp.cycle(brain).caught_after_cycles.is_some() {
            result = (k as f64 * CYCLE_S, false);
            break;
        }
    }
    if let Some(t) = &mut lp.tracer {
        t.flush();
    }
    result
}

/// One evaluation trial with every spike kept (Fig. 8 (a)).
#[derive(Debug, Clone)]
pub struct RasterTrial {
    /// Its index in the trial set.
    pub trial: usize,
    /// Every spike: ms from the trial's start, neuron.
    pub spikes: Vec<(f64, u32)>,
    /// The trial's length, ms.
    pub length_ms: f64,
    /// Whether it ended with a catch (else the timeout).
    pub caught: bool,
}

/// Of the `trials` evaluation trials of `seed`, the first whose target is first seen on the
/// right (`right`) or the left, run as the evaluation runs it with a frozen copy of `brain` and
/// every spike kept; `None` when no trial starts seen on that side.
pub fn raster_trial(
    brain: &Brain,
    cfg: &ExperimentConfig,
    seed: u64,
    trials: usize,
    right: bool,
) -> Option<RasterTrial> {
    let set = TrialSet::new(&cfg.world, seed, trials);
    let max_cycles = (cfg.eval.timeout_s / CYCLE_S).round() as u32;
    for (i, (&p, &s)) in set.placements.iter().zip(&set.seeds).enumerate() {
        let mut lp = ClosedLoop::new(cfg, s);
        lp.place(p);
        let r = lp.world.sense();
        if (r.right_cm.is_some(), r.left_cm.is_some()) != (right, !right) {
            continue;
        }
        let mut b = brain.clone();
        b.set_plastic(false);
        b.reset_state();
        b.reseed(s);
        let t0_ms = b.time_s() * 1e3;
        b.record_raster();
        let mut cycles = 0;
        let mut caught = false;
        while cycles < max_cycles && !caught {
            caught = lp.cycle(&mut b).caught_after_cycles.is_some();
            cycles += 1;
        }
        let dt = f64::from(tct_interfaces::DT_MS);
        let spikes = b.take_raster().into_iter().map(|(step, n)| (step as f64 * dt - t0_ms, u32::from(n))).collect();
        return Some(RasterTrial { trial: i, spikes, length_ms: f64::from(cycles) * CYCLE_S * 1e3, caught });
    }
    None
}
