//! What a training records about the brain over time, and the weight histogram: the same code
//! for the one-process experiment and the brain process.

use crate::Brain;
use serde::{Deserialize, Serialize};
use tct_interfaces::{CYCLE_S, CycleSpikes, GROUPS};

/// One sample of the training's time series.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Simulated training time at the end of the window, s.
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

/// Samples the brain every `sample_cycles` cycles of a training.
#[derive(Debug, Clone)]
pub struct SeriesRecorder {
    sample_cycles: u64,
    k: u64,
    window: [u64; 9],
    window_dopamine: f64,
    window_cycles: u64,
    /// The samples so far.
    pub samples: Vec<Sample>,
}

impl SeriesRecorder {
    /// A recorder sampling every `sample_every_s` simulated seconds.
    pub fn new(sample_every_s: f64) -> SeriesRecorder {
        SeriesRecorder {
            sample_cycles: ((sample_every_s / CYCLE_S).round() as u64).max(1),
            k: 0,
            window: [0; 9],
            window_dopamine: 0.0,
            window_cycles: 0,
            samples: Vec::new(),
        }
    }

    /// Cycles recorded.
    pub fn cycles(&self) -> u64 {
        self.k
    }

    /// Notes one cycle of `brain` (after it ran) and samples at the end of each window.
    pub fn push(&mut self, brain: &Brain, spikes: &CycleSpikes, catches: u64) {
        self.k += 1;
        for (w, s) in self.window.iter_mut().zip(spikes.0) {
            *w += s as u64;
        }
        self.window_dopamine += brain.dopamine() as f64;
        self.window_cycles += 1;
        if self.k.is_multiple_of(self.sample_cycles) {
            self.sample(brain, catches);
        }
    }

    /// Samples a partial last window, if any.
    pub fn finish(&mut self, brain: &Brain, catches: u64) {
        if self.window_cycles > 0 {
            self.sample(brain, catches);
        }
    }

    fn sample(&mut self, brain: &Brain, catches: u64) {
        let secs = self.window_cycles as f64 * CYCLE_S;
        let mut rates = [0.0f32; 9];
        for (g, r) in GROUPS.iter().zip(rates.iter_mut()) {
            *r = (self.window[g.index()] as f64 / secs / g.count() as f64) as f32;
        }
        self.samples.push(Sample {
            t_s: self.k as f64 * CYCLE_S,
            catches,
            weights_mv: brain.pathway_weights(),
            rates_hz: rates,
            dopamine: (self.window_dopamine / self.window_cycles as f64) as f32,
        });
        self.window = [0; 9];
        self.window_dopamine = 0.0;
        self.window_cycles = 0;
    }
}

/// A weight histogram.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Histogram {
    /// Bin edges, mV (one more than counts).
    pub edges_mv: Vec<f32>,
    /// Synapses per bin.
    pub counts: Vec<u64>,
}

/// Histogram of `w` over `[0, w_max]` in `bins` equal bins (the top edge is inclusive).
pub fn histogram(w: &[f32], w_max: f32, bins: usize) -> Histogram {
    let edges_mv = (0..=bins).map(|k| w_max * k as f32 / bins as f32).collect();
    let mut counts = vec![0u64; bins];
    for &x in w {
        let k = ((x / w_max) * bins as f32).floor() as isize;
        counts[k.clamp(0, bins as isize - 1) as usize] += 1;
    }
    Histogram { edges_mv, counts }
}

/// The histogram every report uses: all plastic weights in 30 bins.
pub fn weight_histogram(brain: &Brain) -> Histogram {
    histogram(&brain.plastic_weights(), brain.config().plasticity.w_max_mv, 30)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histogram_puts_bounds_in_the_end_bins() {
        let h = histogram(&[0.0, 0.05, 0.1, 2.95, 3.0], 3.0, 30);
        assert_eq!(h.edges_mv.len(), 31);
        assert_eq!(h.counts[0], 2);
        assert_eq!(h.counts[1], 1);
        assert_eq!(h.counts[29], 2);
        assert_eq!(h.counts.iter().sum::<u64>(), 5);
    }
}
