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

/// Spikes and dopamine summed over a window of cycles: the training's samples and the brain
/// process's periodic statistics both report a window's rates and mean dopamine.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ActivityWindow {
    spikes: [u64; 9],
    dopamine: f64,
    cycles: u64,
}

impl ActivityWindow {
    /// Adds one cycle's spikes and the brain's dopamine level after it.
    pub fn push(&mut self, spikes: &CycleSpikes, dopamine: f32) {
        for (w, s) in self.spikes.iter_mut().zip(spikes.0) {
            *w += u64::from(s);
        }
        self.dopamine += f64::from(dopamine);
        self.cycles += 1;
    }

    /// Cycles in the window.
    pub fn cycles(&self) -> u64 {
        self.cycles
    }

    /// Firing rate of each group over the window, Hz, in group order.
    pub fn rates_hz(&self) -> [f32; 9] {
        let secs = self.cycles as f64 * CYCLE_S;
        let mut rates = [0.0f32; 9];
        for (g, r) in GROUPS.iter().zip(rates.iter_mut()) {
            *r = (self.spikes[g.index()] as f64 / secs / g.count() as f64) as f32;
        }
        rates
    }

    /// Mean dopamine level over the window.
    pub fn mean_dopamine(&self) -> f32 {
        (self.dopamine / self.cycles as f64) as f32
    }
}

/// Samples the brain every `sample_cycles` cycles of a training.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct SeriesRecorder {
    sample_cycles: u64,
    k: u64,
    window: ActivityWindow,
    /// The samples so far.
    pub samples: Vec<Sample>,
}

impl SeriesRecorder {
    /// A recorder sampling every `sample_every_s` simulated seconds.
    pub fn new(sample_every_s: f64) -> SeriesRecorder {
        SeriesRecorder {
            sample_cycles: ((sample_every_s / CYCLE_S).round() as u64).max(1),
            k: 0,
            window: ActivityWindow::default(),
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
        self.window.push(spikes, brain.dopamine());
        if self.k.is_multiple_of(self.sample_cycles) {
            self.sample(brain, catches);
        }
    }

    /// Samples a partial last window, if any.
    pub fn finish(&mut self, brain: &Brain, catches: u64) {
        if self.window.cycles() > 0 {
            self.sample(brain, catches);
        }
    }

    fn sample(&mut self, brain: &Brain, catches: u64) {
        let w = std::mem::take(&mut self.window);
        self.samples.push(Sample {
            t_s: self.k as f64 * CYCLE_S,
            catches,
            weights_mv: brain.pathway_weights(),
            rates_hz: w.rates_hz(),
            dopamine: w.mean_dopamine(),
        });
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
