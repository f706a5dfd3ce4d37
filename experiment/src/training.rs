//! Training: the closed loop with plasticity on, recording what a later plot needs.

use crate::closed_loop::ClosedLoop;
use serde::Serialize;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;
use tct_brain::Brain;
use tct_brain::series::SeriesRecorder;
use tct_interfaces::{CYCLE_S, Pathway};

/// How long to train and how often to sample.
#[derive(Debug, Clone, Copy)]
pub struct TrainOptions {
    /// Simulated training time, s.
    pub train_s: f64,
    /// Stop early after this many catches (the paper's Fig. 2 loop stops at 100).
    pub until_catches: Option<u64>,
    /// Sampling period of the time series, s.
    pub sample_every_s: f64,
}

pub use robot_gateway::process::CatchEvent;
pub use tct_brain::series::Sample;

/// Progress of a running training.
#[derive(Debug, Clone, Copy)]
pub struct Progress {
    /// Simulated time so far, s.
    pub sim_s: f64,
    /// Target simulated time, s.
    pub train_s: f64,
    /// Catches so far.
    pub catches: u64,
    /// Wall time so far, s.
    pub wall_s: f64,
}

/// What a training produced.
#[derive(Debug, Clone, Serialize)]
pub struct TrainRecord {
    /// Simulated time trained, s.
    pub sim_s: f64,
    /// Wall time, s.
    pub wall_s: f64,
    /// Every catch.
    pub catches: Vec<CatchEvent>,
    /// The sampled time series.
    pub samples: Vec<Sample>,
    /// Whether `stop` ended it before its length or its catches.
    #[serde(skip)]
    pub stopped: bool,
}

/// Trains `brain` in `world` for `opts.train_s`, calling `progress` about every simulated 10 s.
/// Ends early, after the cycle in progress, once `stop` is set (the record is of the cycles done).
pub fn train(
    brain: &mut Brain,
    world: &mut ClosedLoop,
    opts: TrainOptions,
    stop: Option<&AtomicBool>,
    mut progress: impl FnMut(Progress),
) -> TrainRecord {
    brain.set_plastic(true);
    let cycles = (opts.train_s / CYCLE_S).round() as u64;
    let progress_cycles = (10.0 / CYCLE_S) as u64;
    let start = Instant::now();
    let mut rec = TrainRecord { sim_s: 0.0, wall_s: 0.0, catches: Vec::new(), samples: Vec::new(), stopped: false };
    let mut series = SeriesRecorder::new(opts.sample_every_s);
    let mut done = 0u64;
    for k in 1..=cycles {
        let r = world.cycle(brain);
        done = k;
        if let Some(age) = r.caught_after_cycles {
            rec.catches.push(CatchEvent { t_s: k as f64 * CYCLE_S, catch_s: age as f64 * CYCLE_S });
        }
        series.push(brain, &r.spikes, rec.catches.len() as u64);
        if k % progress_cycles == 0 {
            progress(Progress {
                sim_s: k as f64 * CYCLE_S,
                train_s: opts.train_s,
                catches: rec.catches.len() as u64,
                wall_s: start.elapsed().as_secs_f64(),
            });
        }
        if opts.until_catches.is_some_and(|n| rec.catches.len() as u64 >= n) {
            break;
        }
        if k < cycles && stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
            rec.stopped = true;
            break;
        }
    }
    // The training's last figures, those of its record.
    progress(Progress {
        sim_s: done as f64 * CYCLE_S,
        train_s: opts.train_s,
        catches: rec.catches.len() as u64,
        wall_s: start.elapsed().as_secs_f64(),
    });
    if let Some(t) = &mut world.tracer {
        t.flush();
    }
    series.finish(brain, rec.catches.len() as u64);
    rec.samples = series.samples;
    rec.sim_s = done as f64 * CYCLE_S;
    rec.wall_s = start.elapsed().as_secs_f64();
    rec
}

/// Names of the four pathways in sample order.
pub fn pathway_names() -> [&'static str; 4] {
    Pathway::ALL.map(|p| p.name())
}
