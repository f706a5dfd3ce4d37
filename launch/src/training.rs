//! Training: the closed loop with plasticity on, recording what a later plot needs.

use crate::closed_loop::ClosedLoop;
use serde::Serialize;
use std::time::Instant;
use tct_brain::Brain;
use tct_interfaces::{CYCLE_S, GROUPS, Pathway};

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

/// One catch during training.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct CatchEvent {
    /// Simulated time of the catch, s.
    pub t_s: f64,
    /// How long the target had been there, s.
    pub catch_s: f64,
}

/// One sample of the training's time series.
#[derive(Debug, Clone, Serialize)]
pub struct Sample {
    /// Simulated time at the end of the window, s.
    pub t_s: f64,
    /// Catches so far.
    pub catches: u64,
    /// Mean weight of the four pathways, mV, in `TCR_R->PY_R, TCR_R->PY_L, TCR_L->PY_R,
    /// TCR_L->PY_L` order.
    pub weights_mv: [f32; 4],
    /// Firing rate of each group over the window, Hz, in group order.
    pub rates_hz: [f32; 9],
    /// Mean phasic dopamine over the window.
    pub dopamine: f32,
}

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
}

/// Trains `brain` in `world` for `opts.train_s`, calling `progress` about every simulated 10 s.
pub fn train(
    brain: &mut Brain,
    world: &mut ClosedLoop,
    opts: TrainOptions,
    mut progress: impl FnMut(Progress),
) -> TrainRecord {
    brain.set_plastic(true);
    let cycles = (opts.train_s / CYCLE_S).round() as u64;
    let sample_cycles = ((opts.sample_every_s / CYCLE_S).round() as u64).max(1);
    let progress_cycles = (10.0 / CYCLE_S) as u64;
    let start = Instant::now();
    let mut rec = TrainRecord { sim_s: 0.0, wall_s: 0.0, catches: Vec::new(), samples: Vec::new() };
    let mut window = [0u64; 9];
    let mut window_dopamine = 0.0f64;
    let mut window_cycles = 0u64;
    let mut done = 0u64;
    for k in 1..=cycles {
        let r = world.cycle(brain);
        done = k;
        for (w, s) in window.iter_mut().zip(r.spikes.0) {
            *w += s as u64;
        }
        window_dopamine += brain.dopamine() as f64;
        window_cycles += 1;
        if let Some(age) = r.caught_after_cycles {
            rec.catches.push(CatchEvent { t_s: k as f64 * CYCLE_S, catch_s: age as f64 * CYCLE_S });
        }
        let stop = opts.until_catches.is_some_and(|n| rec.catches.len() as u64 >= n);
        if k % sample_cycles == 0 || k == cycles || stop {
            let secs = window_cycles as f64 * CYCLE_S;
            let mut rates = [0.0f32; 9];
            for (g, r) in GROUPS.iter().zip(rates.iter_mut()) {
                *r = (window[g.index()] as f64 / secs / g.count() as f64) as f32;
            }
            rec.samples.push(Sample {
                t_s: k as f64 * CYCLE_S,
                catches: rec.catches.len() as u64,
                weights_mv: brain.pathway_weights(),
                rates_hz: rates,
                dopamine: (window_dopamine / window_cycles as f64) as f32,
            });
            window = [0; 9];
            window_dopamine = 0.0;
            window_cycles = 0;
        }
        if k % progress_cycles == 0 {
            progress(Progress {
                sim_s: k as f64 * CYCLE_S,
                train_s: opts.train_s,
                catches: rec.catches.len() as u64,
                wall_s: start.elapsed().as_secs_f64(),
            });
        }
        if stop {
            break;
        }
    }
    rec.sim_s = done as f64 * CYCLE_S;
    rec.wall_s = start.elapsed().as_secs_f64();
    rec
}

/// Names of the four pathways in sample order.
pub fn pathway_names() -> [&'static str; 4] {
    Pathway::ALL.map(|p| p.name())
}
