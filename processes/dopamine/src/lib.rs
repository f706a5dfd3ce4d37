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
//! Optionally an approach is rewarded as it happens (shaping, Ng, Harada & Russell 1999: a
//! reward that is the change of a potential, here the distance, does not change which policy is
//! best): every cycle releases `approach_per_cm` for each centimetre the sensed target came
//! nearer since the previous cycle, and takes as much for each centimetre it went away. The
//! distance is the robot's own reading (the nearer of its two sensors), so the hardware robot
//! gets the same signal; a cycle without a reading on either side before or after, and the
//! cycle of a catch (whose reading is of the next target), release no shaping.
//!
//! # Layout
//! - this file: [`DopamineConfig`] and [`Dopamine`], the pure stage.
//! - [`process`]: the dopamine process (robot state in, release out).

#![warn(missing_docs)]

pub mod process;

use serde::{Deserialize, Serialize};
use tct_interfaces::{CYCLE_S, DopamineRelease, SensorReading};

/// The nearer of the two readings, if either is in range.
fn nearest(r: SensorReading) -> Option<f32> {
    match (r.right_cm, r.left_cm) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
}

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
    /// Shaping: release per cm the sensed target came nearer since the previous cycle (and
    /// taken per cm it went away); 0 turns it off.
    #[serde(default)]
    pub approach_per_cm: f32,
}

impl DopamineConfig {
    /// Eq. 11 with `γ` scaled: a catch after ~20 s (1250 cycles) releases 0.5; no baseline.
    pub const PAPER: DopamineConfig =
        DopamineConfig { gamma: 625.0, max_release: 2.0, baseline_tau_s: 0.0, approach_per_cm: 0.0 };

    /// Checks ranges.
    pub fn validate(&self) -> Result<(), String> {
        use tct_interfaces::ranges::at_least;
        at_least("[dopamine] gamma", self.gamma, 0.0)?;
        at_least("[dopamine] max_release", self.max_release, 0.0)?;
        at_least("[dopamine] baseline_tau_s", self.baseline_tau_s, 0.0)?;
        at_least("[dopamine] approach_per_cm", self.approach_per_cm, 0.0)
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
    /// The sensed distance of the previous cycle (shaping).
    last_cm: Option<f32>,
}

impl Dopamine {
    /// A stage with an empty baseline.
    pub fn new(cfg: DopamineConfig) -> Dopamine {
        Dopamine { cfg, baseline: 0.0, last_cm: None }
    }

    /// The configuration.
    pub fn config(&self) -> &DopamineConfig {
        &self.cfg
    }

    /// The release for this cycle: `catch` is the age of the target in cycles if it was caught
    /// this cycle, `reading` what the sensors read after this cycle's move (only shaping uses
    /// it).
    pub fn release(&mut self, catch: Option<u32>, reading: SensorReading) -> DopamineRelease {
        let phasic = catch.map_or(0.0, |cycles| self.cfg.reward(cycles)) as f64 + self.shaping(catch, reading) as f64;
        if self.cfg.baseline_tau_s <= 0.0 {
            return DopamineRelease { amount: phasic as f32 };
        }
        let amount = phasic - self.baseline;
        self.baseline += (phasic - self.baseline) * (CYCLE_S / self.cfg.baseline_tau_s as f64).min(1.0);
        DopamineRelease { amount: amount as f32 }
    }

    /// The shaping part of this cycle's release (0 when off); remembers the distance.
    pub fn shaping(&mut self, catch: Option<u32>, reading: SensorReading) -> f32 {
        if self.cfg.approach_per_cm == 0.0 {
            return 0.0;
        }
        let now = nearest(reading);
        let shaping = match (catch, self.last_cm, now) {
            (None, Some(before), Some(now)) => self.cfg.approach_per_cm * (before - now),
            _ => 0.0,
        };
        self.last_cm = now;
        shaping
    }

    /// Current expected release per cycle.
    pub fn baseline(&self) -> f64 {
        self.baseline
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const NONE: SensorReading = SensorReading { right_cm: None, left_cm: None };

    fn right(cm: f32) -> SensorReading {
        SensorReading { right_cm: Some(cm), left_cm: None }
    }

    fn left(cm: f32) -> SensorReading {
        SensorReading { right_cm: None, left_cm: Some(cm) }
    }

    #[test]
    fn shaping_rewards_each_cm_of_approach_and_takes_as_much_for_retreat() {
        let cfg = DopamineConfig { approach_per_cm: 0.1, ..DopamineConfig::PAPER };
        let mut d = Dopamine::new(cfg);
        // Nothing to compare the first reading with.
        assert_eq!(d.release(None, right(30.0)).amount, 0.0);
        assert!((d.release(None, right(28.0)).amount - 0.2).abs() < 1e-6);
        // The target crossing to the other side is still the same distance.
        assert!((d.release(None, left(27.5)).amount - 0.05).abs() < 1e-6);
        assert!((d.release(None, left(30.5)).amount + 0.3).abs() < 1e-6);
        // Lost from sight: no reading, no shaping, and none on the first reading after it.
        assert_eq!(d.release(None, NONE).amount, 0.0);
        assert_eq!(d.release(None, right(10.0)).amount, 0.0);
        // Both sensors: the nearer counts.
        let both = SensorReading { right_cm: Some(9.0), left_cm: Some(20.0) };
        assert!((d.release(None, both).amount - 0.1).abs() < 1e-6);
        // A catch's cycle pays the catch only (its reading is of the next target, far away),
        // and that reading is what the next cycle is compared with.
        let catch = d.release(Some(1250), right(40.0)).amount;
        assert!((catch - cfg.reward(1250)).abs() < 1e-6, "{catch}");
        assert!((d.release(None, right(39.0)).amount - 0.1).abs() < 1e-6);
        // Off by default: the same readings release nothing.
        let mut off = Dopamine::new(DopamineConfig::PAPER);
        assert_eq!(off.release(None, right(30.0)).amount + off.release(None, right(20.0)).amount, 0.0);
        assert!(DopamineConfig { approach_per_cm: -0.1, ..cfg }.validate().is_err());
        assert!(DopamineConfig { approach_per_cm: f32::NAN, ..cfg }.validate().is_err());
    }

    #[test]
    fn faster_catches_release_more_up_to_the_cap() {
        let c = DopamineConfig::PAPER;
        assert!((c.reward(1250) - 0.5).abs() < 1e-6);
        assert!(c.reward(625) > c.reward(1250));
        assert_eq!(c.reward(1), c.max_release);
        assert_eq!(c.reward(0), c.max_release);
        let mut d = Dopamine::new(c);
        assert_eq!(d.release(None, NONE).amount, 0.0);
        assert!((d.release(Some(2500), NONE).amount - 0.25).abs() < 1e-6);
    }

    #[test]
    fn baseline_makes_the_average_release_zero() {
        let mut d = Dopamine::new(DopamineConfig { baseline_tau_s: 100.0, ..DopamineConfig::PAPER });
        let mut total = 0.0f64;
        let mut late = 0.0f64;
        let cycles = 200_000; // 3200 s, a catch every 1000 cycles (16 s)
        for k in 0..cycles {
            let r = d.release((k % 1000 == 999).then_some(1000), NONE).amount as f64;
            total += r;
            if k >= cycles / 2 {
                late += r;
            }
        }
        let per_catch = DopamineConfig::PAPER.reward(1000) as f64;
        assert!(late.abs() < 0.05 * per_catch * 100.0, "late sum {late}");
        assert!(total > 0.0, "early catches beat the empty baseline");
        // Between catches the release is negative: the expectation is subtracted.
        assert!(d.release(None, NONE).amount < 0.0);
    }
}
