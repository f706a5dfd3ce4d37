//! Motor babbling: the random current into PY_R and PY_L that makes the untrained robot wander
//! (paper Fig. 2, `I_motorbabbling`).
//!
//! Every PY neuron gets `mean + sd·N(0,1)` redrawn every `noise_ms`, plus `side_bias` on one
//! side, which side being redrawn on average every `bias_switch_s` seconds. The normal deviates
//! come from a quantile table indexed by a fast generator: 600 neurons × 1000 draws per
//! simulated second would otherwise dominate the brain's cost.

use rand::{Rng, RngCore};
use serde::{Deserialize, Serialize};
use tct_interfaces::{CYCLE_S, DT_MS, Group, Side};

/// Parameters of the babbling current.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BabblingConfig {
    /// Mean current into every PY neuron.
    pub mean: f32,
    /// Standard deviation of the per-neuron noise.
    pub sd: f32,
    /// How long one noise value is held, ms (a multiple of the 0.25 ms step).
    pub noise_ms: f32,
    /// Extra current into one PY side.
    pub side_bias: f32,
    /// Mean time between redraws of the biased side, s.
    pub bias_switch_s: f32,
}

impl BabblingConfig {
    /// Steps a noise value is held.
    pub fn noise_steps(&self) -> usize {
        ((self.noise_ms / DT_MS).round() as usize).max(1)
    }

    /// Checks ranges.
    pub fn validate(&self) -> Result<(), String> {
        use tct_interfaces::ranges::{at_least, finite};
        finite("babbling mean", self.mean)?;
        at_least("babbling sd", self.sd, 0.0)?;
        finite("babbling side_bias", self.side_bias)?;
        if !(self.noise_ms >= DT_MS && self.noise_ms <= 16.0) {
            return Err(format!("babbling noise_ms must be in [{DT_MS}, 16], got {}", self.noise_ms));
        }
        tct_interfaces::ranges::above("babbling bias_switch_s", self.bias_switch_s, 0.0)?;
        Ok(())
    }
}

const TABLE_BITS: u32 = 12;
const TABLE_LEN: usize = 1 << TABLE_BITS;

/// The table of standard normal quantiles the generator draws from.
fn normal_table() -> Box<[f32; TABLE_LEN]> {
    let mut normal = Box::new([0.0f32; TABLE_LEN]);
    for (k, x) in normal.iter_mut().enumerate() {
        *x = inverse_normal_cdf((k as f64 + 0.5) / TABLE_LEN as f64) as f32;
    }
    normal
}

/// The babbling generator.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Babbling {
    cfg: BabblingConfig,
    /// Computed, not part of a checkpoint.
    #[serde(skip, default = "normal_table")]
    normal: Box<[f32; TABLE_LEN]>,
    biased: Side,
}

impl Babbling {
    /// A generator; the biased side starts right.
    pub fn new(cfg: BabblingConfig) -> Babbling {
        Babbling { cfg, normal: normal_table(), biased: Side::Right }
    }

    /// The configuration.
    pub fn config(&self) -> &BabblingConfig {
        &self.cfg
    }

    /// Back to the initial biased side (right).
    pub fn reset(&mut self) {
        self.biased = Side::Right;
    }

    /// At a cycle start: maybe redraw the biased side.
    pub fn start_cycle(&mut self, rng: &mut impl Rng) {
        if rng.random::<f64>() < CYCLE_S / self.cfg.bias_switch_s as f64 {
            self.biased = if rng.random::<bool>() { Side::Right } else { Side::Left };
        }
    }

    /// Writes fresh babbling currents into the PY part of `current` (indexed by neuron).
    pub fn draw(&self, current: &mut [f32], rng: &mut impl RngCore) {
        let mask = TABLE_LEN as u64 - 1;
        for side in [Side::Right, Side::Left] {
            let base = self.cfg.mean + if side == self.biased { self.cfg.side_bias } else { 0.0 };
            let sd = self.cfg.sd;
            // Five deviates a draw of the generator, each from its own 12 bits.
            for chunk in current[side.py().range()].chunks_exact_mut(5) {
                let bits = rng.next_u64();
                for (k, x) in chunk.iter_mut().enumerate() {
                    *x = base + sd * self.normal[(bits >> (k as u32 * TABLE_BITS) & mask) as usize];
                }
            }
        }
    }

    /// The side currently receiving the bias.
    pub fn biased_side(&self) -> Side {
        self.biased
    }

    /// Puts the bias back on `side` (what [`crate::brain::CycleState`] restores).
    pub(crate) fn set_biased_side(&mut self, side: Side) {
        self.biased = side;
    }
}

const _: () = assert!(Group::PyR.range().end == Group::PyL.range().start);
// Whole draws of five a side (the loop has no remainder to handle).
const _: () = assert!(Group::PyR.count().is_multiple_of(5) && Group::PyL.count().is_multiple_of(5));

/// Inverse of the standard normal CDF (Acklam's rational approximation, |rel. error| < 1.2e-9).
#[allow(clippy::excessive_precision)] // Acklam's published coefficients, verbatim
pub fn inverse_normal_cdf(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.383577518672690e2,
        -3.066479806614716e1,
        2.506628277459239,
    ];
    const B: [f64; 5] =
        [-5.447609879822406e1, 1.615858368580409e2, -1.556989798598866e2, 6.680131188771972e1, -1.328068155288572e1];
    const C: [f64; 6] = [
        -7.784894002430293e-3,
        -3.223964580411365e-1,
        -2.400758277161838,
        -2.549732539343734,
        4.374664141464968,
        2.938163982698783,
    ];
    const D: [f64; 4] = [7.784695709041462e-3, 3.224671290700398e-1, 2.445134137142996, 3.754408661907416];
    let p_low = 0.02425;
    if p < p_low {
        let q = (-2.0 * p.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    } else if p <= 1.0 - p_low {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    } else {
        -inverse_normal_cdf(1.0 - p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;
    use tct_interfaces::N_NEURONS;

    #[test]
    fn quantiles_are_right() {
        assert!(inverse_normal_cdf(0.5).abs() < 1e-9);
        assert!((inverse_normal_cdf(0.975) - 1.959964).abs() < 1e-5);
        assert!((inverse_normal_cdf(0.001) + 3.090232).abs() < 1e-5);
    }

    #[test]
    fn currents_have_the_configured_moments_and_bias() {
        let cfg = BabblingConfig { mean: 3.0, sd: 3.0, noise_ms: 1.0, side_bias: 0.75, bias_switch_s: 1.0 };
        let b = Babbling::new(cfg);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        let mut cur = vec![0.0f32; N_NEURONS];
        let (mut sum, mut sq, mut n) = (0.0f64, 0.0f64, 0.0f64);
        let mut right_minus_left = 0.0f64;
        for _ in 0..200 {
            b.draw(&mut cur, &mut rng);
            for &x in &cur[Group::PyL.range()] {
                sum += x as f64;
                sq += (x as f64).powi(2);
                n += 1.0;
            }
            let mean = |g: Group| cur[g.range()].iter().map(|&x| x as f64).sum::<f64>() / 300.0;
            right_minus_left += mean(Group::PyR) - mean(Group::PyL);
            assert!(cur[..50].iter().all(|&x| x == 0.0), "TCR untouched");
        }
        let mean = sum / n;
        let sd = (sq / n - mean * mean).sqrt();
        assert!((mean - 3.0).abs() < 0.05, "{mean}");
        assert!((sd - 3.0).abs() < 0.05, "{sd}");
        assert!((right_minus_left / 200.0 - 0.75).abs() < 0.05);
    }

    #[test]
    fn the_biased_side_switches_about_once_per_configured_period() {
        let cfg = BabblingConfig { mean: 3.0, sd: 3.0, noise_ms: 1.0, side_bias: 0.75, bias_switch_s: 1.0 };
        let mut b = Babbling::new(cfg);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(2);
        let mut changes = 0;
        let mut prev = b.biased_side();
        let cycles = (1000.0 / CYCLE_S) as usize;
        for _ in 0..cycles {
            b.start_cycle(&mut rng);
            if b.biased_side() != prev {
                changes += 1;
                prev = b.biased_side();
            }
        }
        // Redraws every ~1 s, half of which pick the other side: ~500 changes in 1000 s.
        assert!((400..600).contains(&changes), "{changes}");
    }
}
