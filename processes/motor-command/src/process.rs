//! The motor-command process: spike counts in, motor frame out.
//!
//! [`MotorStage`] is the per-cycle computation, plain code; [`run`] puts the ports around it.

use crate::MotorConfig;
use tct_interfaces::Group;
use tct_interfaces::msg::{Metric, MotorFrame, ProcessKind, SpikeCounts};
use tct_interfaces::services::{self, ServiceSpec};
use tct_runtime::stage::Stage;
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

/// The process's computation: one motor frame per cycle's spike counts, with the spike
/// difference it came from.
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
pub struct MotorStage(pub MotorConfig);

impl Stage for MotorStage {
    const KIND: ProcessKind = ProcessKind::MotorCommand;
    const INPUT: ServiceSpec = services::SPIKES;
    const OUTPUT: ServiceSpec = services::MOTOR;
    const HOP: Metric = Metric::HopBrainMotor;
    type Input = SpikeCounts;
    type Output = MotorFrame;

    fn compute(&mut self, s: &SpikeCounts) -> MotorFrame {
        let spikes = s.spikes();
        let cmd = self.0.command(&spikes);
        MotorFrame {
            header: s.header,
            episode: s.episode,
            velocity_cm_s: cmd.velocity_cm_s,
            spike_difference: spikes.of(Group::PyR) as i32 - spikes.of(Group::PyL) as i32,
            left_cm_s: cmd.left_cm_s,
            right_cm_s: cmd.right_cm_s,
        }
    }
}

/// Runs the process.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let cfg: MotorConfig = config_section(&args.common.config, "motor")?;
    cfg.validate().map_err(anyhow::Error::msg)?;
    stage::run_stage(&args.common, MotorStage(cfg))
}

#[cfg(test)]
mod tests {
    use super::*;
    use tct_interfaces::msg::{Episode, Header};

    #[test]
    fn the_frame_carries_the_command_and_the_spike_difference_of_its_cycle() {
        tct_runtime::stage::check_wiring::<MotorStage>().expect("the stage sits where the services table puts it");
        let mut groups = [0u32; 9];
        groups[Group::PyR.index()] = 2;
        groups[Group::PyL.index()] = 5;
        let header = Header { cycle: 42, sample_ns: 7, sent_ns: 9 };
        let episode = Episode { trial: 3, ..Episode::default() };
        let frame = MotorStage(MotorConfig::LINEAR).compute(&SpikeCounts { header, episode, groups, reserved: 0 });
        assert_eq!(frame.spike_difference, -3);
        assert_eq!(frame.velocity_cm_s, -6.0, "moves left, towards the side that spiked more");
        assert_eq!((frame.header, frame.episode), (header, episode));
    }
}
