//! The dopamine process: robot state in (the catch the last move made), release out.
//!
//! [`DopamineStage`] is the per-cycle computation, plain code; [`run`] puts the ports around it.

use crate::{Dopamine, DopamineConfig};
use tct_interfaces::msg::{Metric, ProcessKind, RewardSignal, RobotState};
use tct_interfaces::services::{self, ServiceSpec};
use tct_runtime::stage::Stage;
use tct_runtime::{CommonArgs, config_section, stage};

/// Command line of the process (the launcher starts it).
#[derive(Debug, clap::Parser)]
#[command(
    name = "dopamine",
    version,
    args_override_self = true,
    about = "Pipeline stage: catch → dopamine release (dop = γ / t_ms, Eq. 11)"
)]
pub struct Args {
    /// Options every process takes.
    #[command(flatten)]
    pub common: CommonArgs,
}

/// What the dopamine process reports at the end (its summary's `result`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DopamineResult {
    /// Cycles whose catch released dopamine.
    pub rewards: u64,
    /// The rewards' sum.
    pub reward_total: f64,
}

/// The process's computation: an episode starts with no release and a fresh reward baseline,
/// as the one-process loop does; afterwards the release of cycle k answers the catch of cycle
/// k − 1.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct DopamineStage {
    cfg: DopamineConfig,
    dopamine: Dopamine,
    result: DopamineResult,
}

impl DopamineStage {
    /// A stage with an empty baseline and nothing released yet.
    pub fn new(cfg: DopamineConfig) -> DopamineStage {
        DopamineStage { cfg, dopamine: Dopamine::new(cfg), result: DopamineResult { rewards: 0, reward_total: 0.0 } }
    }
}

impl Stage for DopamineStage {
    const KIND: ProcessKind = ProcessKind::Dopamine;
    const INPUT: ServiceSpec = services::ROBOT_STATE;
    const OUTPUT: ServiceSpec = services::REWARD;
    const HOP: Metric = Metric::HopGatewayDopamine;
    type Input = RobotState;
    type Output = RewardSignal;

    fn compute(&mut self, s: &RobotState) -> RewardSignal {
        let (amount, reward) = if s.episode.starts() || s.episode.stops() {
            self.dopamine = Dopamine::new(self.cfg);
            (0.0, 0.0)
        } else {
            let caught = s.caught();
            let amount = self.dopamine.release(caught, s.reading()).amount;
            (amount, caught.map_or(0.0, |c| self.cfg.reward(c)))
        };
        if reward > 0.0 {
            self.result.rewards += 1;
            self.result.reward_total += f64::from(reward);
        }
        RewardSignal { header: s.header, episode: s.episode, amount, reward }
    }

    fn result(&self) -> serde_json::Result<serde_json::Value> {
        serde_json::to_value(self.result)
    }
}

/// Runs the process.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let cfg: DopamineConfig = config_section(&args.common.config, "dopamine")?;
    cfg.validate().map_err(anyhow::Error::msg)?;
    stage::run_stage(&args.common, DopamineStage::new(cfg))
}

#[cfg(test)]
mod tests {
    use super::*;
    use tct_interfaces::msg::Episode;

    fn state(start: bool, caught_after_cycles: u32) -> RobotState {
        RobotState {
            episode: Episode { start: u8::from(start), ..Episode::default() },
            caught_after_cycles,
            ..RobotState::default()
        }
    }

    #[test]
    fn a_catch_releases_its_reward_and_an_episode_start_releases_nothing() {
        tct_runtime::stage::check_wiring::<DopamineStage>().expect("the stage sits where the services table puts it");
        let cfg = DopamineConfig { baseline_tau_s: 100.0, ..DopamineConfig::PAPER };
        let mut stage = DopamineStage::new(cfg);
        // The first cycle of an episode answers no move of this episode, even a caught one.
        let first = stage.compute(&state(true, 1250));
        assert_eq!((first.amount, first.reward), (0.0, 0.0));
        let caught = stage.compute(&state(false, 1250));
        assert!((caught.reward - 0.5).abs() < 1e-6, "{caught:?}");
        assert!((caught.amount - 0.5).abs() < 1e-6, "an empty baseline takes nothing off: {caught:?}");
        // The baseline has grown: a quiet cycle releases less than nothing.
        assert!(stage.compute(&state(false, 0)).amount < 0.0);
        // A new episode starts from a fresh baseline: the same catch releases the same again.
        stage.compute(&state(true, 0));
        assert_eq!(stage.compute(&state(false, 1250)).amount, caught.amount);
        let result: DopamineResult = serde_json::from_value(stage.result().expect("result")).expect("typed");
        assert_eq!(result.rewards, 2);
        assert!((result.reward_total - 1.0).abs() < 1e-6, "{result:?}");
    }
}
