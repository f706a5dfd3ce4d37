//! The motor-command process: spike counts in, motor frame out.

use crate::MotorConfig;
use tct_interfaces::Group;
use tct_interfaces::msg::{Metric, MotorFrame, ProcessKind, SpikeCounts};
use tct_interfaces::services;
use tct_runtime::{CommonArgs, config_section, stage};

/// Command line of the process (the launcher starts it).
#[derive(Debug, clap::Parser)]
#[command(
    name = "motor-command",
    version,
    about = "Pipeline stage: PY spike counts → velocity (Vel = SP_PY_R − SP_PY_L)"
)]
pub struct Args {
    /// Options every process takes.
    #[command(flatten)]
    pub common: CommonArgs,
}

/// Runs the process.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let cfg: MotorConfig = config_section(&args.common.config, "motor")?;
    cfg.validate().map_err(anyhow::Error::msg)?;
    stage::run_stage::<SpikeCounts, MotorFrame>(
        ProcessKind::MotorCommand,
        &args.common,
        &services::SPIKES,
        &services::MOTOR,
        Metric::HopBrainMotor,
        |s| {
            let spikes = s.spikes();
            let cmd = cfg.command(&spikes);
            MotorFrame {
                header: s.header,
                episode: s.episode,
                velocity_cm_s: cmd.velocity_cm_s,
                spike_difference: spikes.of(Group::PyR) as i32 - spikes.of(Group::PyL) as i32,
                left_cm_s: cmd.left_cm_s,
                right_cm_s: cmd.right_cm_s,
            }
        },
        || serde_json::json!({}),
    )
}
