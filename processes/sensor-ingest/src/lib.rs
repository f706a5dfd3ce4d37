//! Sensor ingest: turns the two distance readings of a cycle into the input currents of the TCR
//! neurons (paper Eqs. 8-9).
//!
//! If the target is within the sensor range on the right, every TCR_R neuron draws its current
//! for the cycle from `poisson(α)` with `α = min(k_in / D, α_max)`; likewise TCR_L for the left.
//! Out of range: no sensory current on that side.
//!
//! # Layout
//! - this file: [`SensorConfig`] and [`SensorIngest`], the pure stage.
//! - [`process`]: the sensor-ingest process (robot state in, TCR currents out).

#![warn(missing_docs)]

pub mod process;

use rand::SeedableRng;
use rand_distr::{Distribution, Poisson};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};
use tct_interfaces::{SensorReading, Side, TcrCurrents};

/// Parameters of the sensor encoding.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorConfig {
    /// Detection range, cm (100 in the paper's simulation, 80 for the SRF-04).
    pub range_cm: f32,
    /// `k_in` of `α = k_in / D`, current·cm.
    pub k_in: f32,
    /// Cap on `α`.
    pub alpha_max: f32,
}

impl SensorConfig {
    /// The simulation's encoding (SPEC "A regime known to learn": `α = 2000/D` capped at 40).
    pub const SIMULATION: SensorConfig = SensorConfig { range_cm: 100.0, k_in: 2000.0, alpha_max: 40.0 };

    /// Checks ranges.
    pub fn validate(&self) -> Result<(), String> {
        use tct_interfaces::ranges::{above, at_least};
        above("[sensor] range_cm", self.range_cm, 0.0)?;
        at_least("[sensor] k_in", self.k_in, 0.0)?;
        at_least("[sensor] alpha_max", self.alpha_max, 0.0)
    }

    /// Mean current `α` for a reading at `distance_cm`, or `None` when out of range.
    pub fn alpha(&self, distance_cm: Option<f32>) -> Option<f32> {
        let d = distance_cm?;
        if !(d.is_finite() && d >= 0.0 && d <= self.range_cm) {
            return None;
        }
        Some(if d <= 0.0 { self.alpha_max } else { (self.k_in / d).min(self.alpha_max) })
    }
}

/// The sensor-ingest stage.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct SensorIngest {
    cfg: SensorConfig,
    rng: Xoshiro256PlusPlus,
}

impl SensorIngest {
    /// A stage drawing its Poisson currents from `seed`.
    pub fn new(cfg: SensorConfig, seed: u64) -> SensorIngest {
        SensorIngest { cfg, rng: Xoshiro256PlusPlus::seed_from_u64(seed) }
    }

    /// The configuration.
    pub fn config(&self) -> &SensorConfig {
        &self.cfg
    }

    /// The TCR currents for one cycle.
    pub fn currents(&mut self, reading: &SensorReading) -> TcrCurrents {
        let mut out = TcrCurrents::default();
        for (side, distance) in [(Side::Right, reading.right_cm), (Side::Left, reading.left_cm)] {
            let Some(alpha) = self.cfg.alpha(distance) else { continue };
            if alpha <= 0.0 {
                continue;
            }
            let Ok(poisson) = Poisson::new(alpha as f64) else { continue };
            for i in side.tcr().range() {
                out.0[i] = poisson.sample(&mut self.rng) as f32;
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tct_interfaces::Group;

    #[test]
    fn range_cut_off_and_inverse_distance() {
        let c = SensorConfig::SIMULATION;
        assert_eq!(c.alpha(None), None);
        assert_eq!(c.alpha(Some(100.5)), None);
        assert_eq!(c.alpha(Some(100.0)), Some(20.0));
        assert_eq!(c.alpha(Some(80.0)), Some(25.0));
        assert_eq!(c.alpha(Some(10.0)), Some(40.0), "capped");
        assert_eq!(c.alpha(Some(f32::NAN)), None);
        let srf04 = SensorConfig { range_cm: 80.0, ..c };
        assert_eq!(srf04.alpha(Some(90.0)), None);
    }

    #[test]
    fn only_the_sensing_side_gets_current_with_poisson_mean() {
        let mut s = SensorIngest::new(SensorConfig::SIMULATION, 1);
        let mut sum = 0.0f64;
        let n = 2000;
        for _ in 0..n {
            let cur = s.currents(&SensorReading { right_cm: Some(80.0), left_cm: None });
            assert!(cur.0[Group::TcrL.range()].iter().all(|&x| x == 0.0));
            sum += cur.0[Group::TcrR.range()].iter().map(|&x| x as f64).sum::<f64>();
        }
        let mean = sum / (n * 25) as f64;
        assert!((mean - 25.0).abs() < 0.2, "mean {mean}");
        let cur = s.currents(&SensorReading { right_cm: Some(150.0), left_cm: Some(150.0) });
        assert!(cur.0.iter().all(|&x| x == 0.0), "out of range on both sides");
    }
}
