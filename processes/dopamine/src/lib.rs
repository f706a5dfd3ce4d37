//! Dopamine: the reward of paper Eq. 11, `dop = γ / tms`, for the catch the world reports
//! (the catch test itself is [`tct_interfaces::caught`]).
//!
//! `tms` is read as the number of 16 ms cycles since the target appeared, so a faster catch
//! releases more dopamine. `γ = 1` cannot be taken literally in our units (a catch after 20 s
//! would release 1/1250); `γ` is scaled so that a typical catch gives a burst of about 0.5, the
//! size Izhikevich (2007) uses, and the burst is capped so that a lucky catch of a target that
//! appeared next to the robot does not dwarf every other reward.
//!
//! Optionally the release is taken relative to the expected reward: a running mean of the
//! release per cycle (time constant `baseline_tau_s`) is subtracted every cycle, so the dopamine
//! level averages zero and only better-than-usual outcomes strengthen their eligible synapses
//! (a reward baseline, as in REINFORCE, Williams 1992, and Frémaux & Gerstner 2016).
//!
//! # Layout
//! - this file: [`DopamineConfig`] and [`Dopamine`], the pure stage.
//! - [`process`]: the dopamine process (robot state in, release out).

#![warn(missing_docs)]

pub mod process;

use serde::{Deserialize, Serialize};
use tct_interfaces::{CYCLE_S, DopamineRelease};

/// Parameters of the reward.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DopamineConfig {
    /// `γ` of `dop = γ / tms`, with `tms` in cycles.
    pub gamma: f32,
    /// Largest single release.
    pub max_release: f32,
    /// Time constant of the expected-reward baseline, s; 0 turns the baseline off.
    pub baseline_tau_s: f32,
}

impl DopamineConfig {
    /// Eq. 11 with `γ` scaled: a catch after ~20 s (1250 cycles) releases 0.5; no baseline.
    pub const PAPER: DopamineConfig = DopamineConfig { gamma: 625.0, max_release: 2.0, baseline_tau_s: 0.0 };

    /// Checks ranges.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.gamma >= 0.0 && self.max_release >= 0.0 && self.baseline_tau_s >= 0.0) {
            return Err(format!("dopamine config out of range: {self:?}"));
        }
        Ok(())
    }

    /// The burst for a catch `cycles` cycles after the target appeared.
    pub fn reward(&self, cycles: u32) -> f32 {
        (self.gamma / cycles.max(1) as f32).min(self.max_release)
    }
}

/// The dopamine stage.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Dopamine {
    cfg: DopamineConfig,
    baseline: f64,
}

impl Dopamine {
    /// A stage with an empty baseline.
    pub fn new(cfg: DopamineConfig) -> Dopamine {
        Dopamine { cfg, baseline: 0.0 }
    }

    /// The configuration.
    pub fn config(&self) -> &DopamineConfig {
        &self.cfg
    }

    /// The release for this cycle: `catch` is the age of the target in cycles if it was caught
    /// this cycle.
    pub fn release(&mut self, catch: Option<u32>) -> DopamineRelease {
        let phasic = catch.map_or(0.0, |cycles| self.cfg.reward(cycles)) as f64;
        if self.cfg.baseline_tau_s <= 0.0 {
            return DopamineRelease { amount: phasic as f32 };
        }
        let amount = phasic - self.baseline;
        self.baseline += (phasic - self.baseline) * (CYCLE_S / self.cfg.baseline_tau_s as f64).min(1.0);
        DopamineRelease { amount: amount as f32 }
    }

    /// Current expected release per cycle.
    pub fn baseline(&self) -> f64 {
        self.baseline
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faster_catches_release_more_up_to_the_cap() {
        let c = DopamineConfig::PAPER;
        assert!((c.reward(1250) - 0.5).abs() < 1e-6);
        assert!(c.reward(625) > c.reward(1250));
        assert_eq!(c.reward(1), c.max_release);
        assert_eq!(c.reward(0), c.max_release);
        let mut d = Dopamine::new(c);
        assert_eq!(d.release(None).amount, 0.0);
        assert!((d.release(Some(2500)).amount - 0.25).abs() < 1e-6);
    }

    #[test]
    fn baseline_makes_the_average_release_zero() {
        let mut d = Dopamine::new(DopamineConfig { baseline_tau_s: 100.0, ..DopamineConfig::PAPER });
        let mut total = 0.0f64;
        let mut late = 0.0f64;
        let cycles = 200_000; // 3200 s, a catch every 1000 cycles (16 s)
        for k in 0..cycles {
            let r = d.release((k % 1000 == 999).then_some(1000)).amount as f64;
            total += r;
            if k >= cycles / 2 {
                late += r;
            }
        }
        let per_catch = DopamineConfig::PAPER.reward(1000) as f64;
        assert!(late.abs() < 0.05 * per_catch * 100.0, "late sum {late}");
        assert!(total > 0.0, "early catches beat the empty baseline");
        // Between catches the release is negative: the expectation is subtracted.
        assert!(d.release(None).amount < 0.0);
    }
}
