//! The experiment's configuration: every stage's parameters in one value, with named regimes.
//!
//! `tct experiment --print-config` prints the active configuration as TOML; `--config FILE`
//! reads one back (every field required, unknown fields refused), so any parameter can be varied
//! without rebuilding. The launcher writes the same TOML for its processes
//! ([`ExperimentConfig::to_toml`]).

use anyhow::Context;
use dopamine::DopamineConfig;
use motor_command::MotorConfig;
use robot_gateway::{DiffDriveConfig, WorldConfig, WorldKind};
use sensor_ingest::SensorConfig;
use serde::{Deserialize, Serialize};
use std::path::Path;
use tct_brain::BrainConfig;

/// Evaluation settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvalConfig {
    /// A trial that has not caught its target after this long is stopped and counted as a
    /// timeout at this time, s.
    pub timeout_s: f64,
}

/// Everything an experiment needs besides seed and lengths.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentConfig {
    /// Name of the regime this configuration started from.
    pub regime: String,
    /// The brain.
    pub brain: BrainConfig,
    /// Sensor encoding.
    pub sensor: SensorConfig,
    /// Reward.
    pub dopamine: DopamineConfig,
    /// Readout.
    pub motor: MotorConfig,
    /// Which world the robot lives in.
    #[serde(default)]
    pub world_kind: WorldKind,
    /// The linear world.
    pub world: WorldConfig,
    /// The differential-drive world.
    #[serde(default)]
    pub diff_drive: DiffDriveConfig,
    /// Evaluation.
    pub eval: EvalConfig,
}

/// The named starting points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Regime {
    /// The SPEC's literal numbers where the paper gives them (A−/A+ = 1.5, tonic dopamine 0.01,
    /// no reward baseline, no normalisation); the rest as in `tuned`.
    Paper,
    /// The regime this project measured to learn (see the README): A−/A+ = 0.8, no tonic
    /// dopamine, dopamine relative to a 100 s running mean of the reward, synaptic
    /// normalisation of each TCR neuron's weights onto PY, learning rate annealed from 1/4 at
    /// the start of training to 1/32 (τ 1000 s of training).
    Tuned,
    /// `tuned` at the constant learning rate 1/32 (the default before the schedule): it learns
    /// more slowly early (29 % after the paper's 100 catches on the tuning seeds), as well after
    /// 12 000 s; its ten-seed table is in the README.
    TunedConstant,
    /// `tuned-constant` with a plasticity period of four cycles (64 ms): the weight pass over
    /// every synapse runs a quarter as often and dopamine takes effect at the next period start
    /// (up to 48 ms late). About 11 % faster; its own ten-seed table is in the README.
    TunedFast,
}

/// Plasticity period of the `tuned-fast` regime, cycles.
pub const FAST_PERIOD_CYCLES: u32 = 4;

impl Regime {
    /// The name `--regime` takes, which the configuration's `regime` field also carries.
    pub fn name(self) -> &'static str {
        match self {
            Regime::Paper => "paper",
            Regime::Tuned => "tuned",
            Regime::TunedConstant => "tuned-constant",
            Regime::TunedFast => "tuned-fast",
        }
    }

    /// The configuration of the regime.
    pub fn config(self) -> ExperimentConfig {
        let paper = ExperimentConfig {
            regime: Regime::Paper.name().into(),
            brain: BrainConfig::PAPER,
            sensor: SensorConfig::SIMULATION,
            dopamine: DopamineConfig::PAPER,
            motor: MotorConfig::LINEAR,
            world_kind: WorldKind::Linear,
            world: WorldConfig::PAPER,
            diff_drive: DiffDriveConfig::TABRIZBOT,
            eval: EvalConfig { timeout_s: 120.0 },
        };
        let tuned = ExperimentConfig {
            regime: Regime::Tuned.name().into(),
            brain: BrainConfig::TUNED,
            dopamine: DopamineConfig { baseline_tau_s: 100.0, ..paper.dopamine },
            ..paper.clone()
        };
        let constant = ExperimentConfig {
            regime: Regime::TunedConstant.name().into(),
            brain: BrainConfig::TUNED_CONSTANT,
            ..tuned.clone()
        };
        match self {
            Regime::Paper => paper,
            Regime::Tuned => tuned,
            Regime::TunedConstant => constant,
            Regime::TunedFast => {
                let mut fast = ExperimentConfig { regime: Regime::TunedFast.name().into(), ..constant };
                fast.brain.plasticity.period_cycles = FAST_PERIOD_CYCLES;
                fast
            }
        }
    }
}

/// Learning rate of the tuned regime in the differential-drive world. Catches are some twelve
/// times rarer there than on the line (178 against 2210 in 12 000 s, seed 1), so each one has
/// to teach more: at the linear 1/32 the crossed pathways led by only 0.03-0.06 mV after
/// 12 000 s and the catch time did not improve; 1/8 and 1/4 were tried on 6000 s (33 % and
/// 32 % faster, crossed lead 0.19-0.42 mV), 1/4 kept.
pub const DIFF_DRIVE_LEARNING_RATE: f32 = 0.25;

/// Dopamine per cm of approach (shaping, [`DopamineConfig::approach_per_cm`]) of the tuned
/// regimes in the differential-drive world. Without it a catch came about once a minute (169-209
/// in 12 000 s, seeds 1-4), and only the last second before it was credited (the eligibility's
/// τ = 1 s); the turn that made it came earlier. Tried on seeds 101-104, 12 000 s: 0.02 61-76 %
/// (mean 66.9 %), 0.05 68-80 % (mean 74.8 %, 738-817 catches, crossed pathways ahead 0.5-0.9
/// mV), 0.2 57-74 % (mean 64.3 %); 0.05 kept.
pub const DIFF_DRIVE_APPROACH_PER_CM: f32 = 0.05;

impl ExperimentConfig {
    /// The configuration for `kind`: the world switched, and for the differential drive the
    /// tuned regimes' learning rate raised to a constant [`DIFF_DRIVE_LEARNING_RATE`] and their
    /// approach rewarded ([`DIFF_DRIVE_APPROACH_PER_CM`]).
    pub fn for_world(mut self, kind: WorldKind) -> ExperimentConfig {
        self.world_kind = kind;
        let tuned = [Regime::Tuned, Regime::TunedConstant, Regime::TunedFast].iter().any(|r| r.name() == self.regime);
        if kind == WorldKind::DiffDrive && tuned {
            self.brain.plasticity.learning_rate = DIFF_DRIVE_LEARNING_RATE;
            self.brain.plasticity.schedule = None;
            self.dopamine.approach_per_cm = DIFF_DRIVE_APPROACH_PER_CM;
        }
        self
    }

    /// The configuration a command line asks for: the file `path` (taken as written, only its
    /// world switched to `world`) or the named `regime` (adapted to `world`, see
    /// [`ExperimentConfig::for_world`]); checked.
    pub fn choose(regime: Regime, path: Option<&Path>, world: Option<WorldKind>) -> anyhow::Result<ExperimentConfig> {
        let cfg = match path {
            Some(path) => {
                let text =
                    std::fs::read_to_string(path).with_context(|| format!("reading config {}", path.display()))?;
                let cfg: ExperimentConfig =
                    toml::from_str(&text).with_context(|| format!("config {}", path.display()))?;
                match world {
                    Some(w) => ExperimentConfig { world_kind: w, ..cfg },
                    None => cfg,
                }
            }
            None => match world {
                Some(w) => regime.config().for_world(w),
                None => regime.config(),
            },
        };
        cfg.validate()?;
        Ok(cfg)
    }

    /// The configuration as TOML (what `--print-config` prints, `--config` reads and the
    /// pipeline's processes are given), with `f32` values written in their shortest form (`0.8`,
    /// not `0.800000011920929`).
    pub fn to_toml(&self) -> anyhow::Result<String> {
        fn tidy(v: &mut toml::Value) {
            match v {
                toml::Value::Float(f) => {
                    if let Ok(short) = (*f as f32).to_string().parse::<f64>() {
                        *f = short;
                    }
                }
                toml::Value::Table(t) => t.iter_mut().for_each(|(_, v)| tidy(v)),
                toml::Value::Array(a) => a.iter_mut().for_each(tidy),
                _ => {}
            }
        }
        let mut v = toml::Value::try_from(self)?;
        tidy(&mut v);
        Ok(toml::to_string(&v)?)
    }

    /// Checks every stage's values.
    pub fn validate(&self) -> anyhow::Result<()> {
        self.brain.validate()?;
        self.sensor.validate().map_err(anyhow::Error::msg)?;
        self.dopamine.validate().map_err(anyhow::Error::msg)?;
        self.motor.validate().map_err(anyhow::Error::msg)?;
        self.world.validate().map_err(anyhow::Error::msg)?;
        self.diff_drive.validate().map_err(anyhow::Error::msg)?;
        // At least one cycle (a shorter trial would end before it starts: every reduction NaN),
        // at most a run's longest.
        let (cycle, max) = (tct_interfaces::CYCLE_S, tct_interfaces::defaults::MAX_RUN_S);
        if !(self.eval.timeout_s >= cycle && self.eval.timeout_s <= max) {
            anyhow::bail!(
                "eval.timeout_s must be in [{cycle}, {max:e}] s (one 16 ms cycle at least), got {}",
                self.eval.timeout_s
            );
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::ValueEnum;
    use tct_brain::PlasticityConfig;

    #[test]
    fn an_evaluation_timeout_is_at_least_one_cycle_and_bounded() {
        let mut c = Regime::Tuned.config();
        for bad in [0.005, 0.0, -1.0, f64::NAN, f64::INFINITY, 1e300] {
            c.eval.timeout_s = bad;
            let e = c.validate().expect_err("refused").to_string();
            assert!(e.contains("eval.timeout_s must be in"), "{bad}: {e}");
        }
        for good in [tct_interfaces::CYCLE_S, 120.0] {
            c.eval.timeout_s = good;
            c.validate().expect("taken");
        }
    }

    #[test]
    fn each_regime_carries_the_name_it_is_chosen_by() {
        for r in Regime::value_variants() {
            let value = r.to_possible_value().expect("named");
            assert_eq!(r.name(), value.get_name());
            assert_eq!(r.config().regime, r.name());
        }
    }

    #[test]
    fn the_tuned_regime_anneals_its_rate_and_the_others_keep_it_constant() {
        let tuned = Regime::Tuned.config().brain.plasticity;
        assert_eq!(tuned.schedule, Some(tct_brain::brain::RATE_SCHEDULE));
        let constant = Regime::TunedConstant.config();
        assert_eq!(constant.brain.plasticity, PlasticityConfig { schedule: None, ..tuned });
        assert_eq!(Regime::TunedFast.config().brain.plasticity.schedule, None);
        assert_eq!(Regime::Paper.config().brain.plasticity.schedule, None);
        // The differential drive learns at its own constant rate in every tuned regime.
        for r in [Regime::Tuned, Regime::TunedConstant, Regime::TunedFast] {
            let dd = r.config().for_world(WorldKind::DiffDrive);
            let p = dd.brain.plasticity;
            assert_eq!((p.learning_rate, p.schedule), (DIFF_DRIVE_LEARNING_RATE, None), "{}", r.name());
            // ... and rewards approach there, and only there.
            assert_eq!(dd.dopamine.approach_per_cm, DIFF_DRIVE_APPROACH_PER_CM, "{}", r.name());
            assert_eq!(r.config().dopamine.approach_per_cm, 0.0, "{}", r.name());
            let back: ExperimentConfig = toml::from_str(&dd.to_toml().expect("toml")).expect("reads back");
            assert_eq!(back, dd);
        }
        // The paper's regime stays literal in either world.
        let paper = Regime::Paper.config();
        assert_eq!(
            paper.clone().for_world(WorldKind::DiffDrive),
            ExperimentConfig { world_kind: WorldKind::DiffDrive, ..paper }
        );
        // Both forms go through the TOML the processes are given and come back the same.
        for r in [Regime::Tuned, Regime::TunedConstant] {
            let text = r.config().to_toml().expect("toml");
            assert_eq!(text.contains("[brain.plasticity.schedule]"), r == Regime::Tuned, "{text}");
            let back: ExperimentConfig = toml::from_str(&text).expect("reads back");
            assert_eq!(back, r.config());
        }
        // Everything else of tuned-constant is tuned's.
        assert_eq!(
            ExperimentConfig { regime: "tuned".into(), brain: Regime::Tuned.config().brain, ..constant },
            Regime::Tuned.config()
        );
    }
}
