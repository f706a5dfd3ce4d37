//! The dopamine process: robot state in (the catch the last move made), release out.

use crate::{Dopamine, DopamineConfig};
use tct_interfaces::msg::{Metric, ProcessKind, RewardSignal, RobotState};
use tct_interfaces::services;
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

/// Runs the process. An episode starts with no release and a fresh reward baseline, as the
/// one-process loop does; afterwards the release of cycle k answers the catch of cycle k − 1.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let cfg: DopamineConfig = config_section(&args.common.config, "dopamine")?;
    cfg.validate().map_err(anyhow::Error::msg)?;
    let mut dopamine = Dopamine::new(cfg);
    let releases = std::cell::Cell::new(0u64);
    let total = std::cell::Cell::new(0.0f64);
    stage::run_stage::<RobotState, RewardSignal>(
        ProcessKind::Dopamine,
        &args.common,
        &services::ROBOT_STATE,
        &services::REWARD,
        Metric::HopGatewayDopamine,
        |s| {
            let (amount, reward) = if s.episode.starts() || s.episode.stops() {
                dopamine = Dopamine::new(cfg);
                (0.0, 0.0)
            } else {
                let caught = s.caught();
                let amount = dopamine.release(caught).amount;
                (amount, caught.map_or(0.0, |c| cfg.reward(c)))
            };
            if reward > 0.0 {
                releases.set(releases.get() + 1);
                total.set(total.get() + f64::from(reward));
            }
            RewardSignal { header: s.header, episode: s.episode, amount, reward }
        },
        || {
            let result = DopamineResult { rewards: releases.get(), reward_total: total.get() };
            serde_json::to_value(result).unwrap_or_default()
        },
    )
}
