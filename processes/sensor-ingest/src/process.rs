//! The sensor-ingest process: robot state in, TCR currents out.
//!
//! [`IngestStage`] is the per-cycle computation, plain code; [`run`] puts the ports around it.

use crate::{SensorConfig, SensorIngest};
use tct_interfaces::msg::{Metric, ProcessKind, RobotState, SensorFrame};
use tct_interfaces::services::{self, ServiceSpec};
use tct_interfaces::{stream_seed, streams};
use tct_runtime::stage::Stage;
use tct_runtime::{CommonArgs, config_section, stage};

/// Command line of the process (the launcher starts it).
#[derive(Debug, clap::Parser)]
#[command(
    name = "sensor-ingest",
    version,
    args_override_self = true,
    about = "Pipeline stage: distance readings → TCR input currents (Eqs. 8-9)"
)]
pub struct Args {
    /// Options every process takes.
    #[command(flatten)]
    pub common: CommonArgs,
}

/// The process's computation: each episode start reseeds the Poisson draws from the episode's
/// seed, as the one-process loop does; the stop message carries no current.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct IngestStage {
    cfg: SensorConfig,
    ingest: SensorIngest,
}

impl IngestStage {
    /// A stage; its draws are seeded by the first episode start.
    pub fn new(cfg: SensorConfig) -> IngestStage {
        IngestStage { cfg, ingest: SensorIngest::new(cfg, 0) }
    }
}

impl Stage for IngestStage {
    const KIND: ProcessKind = ProcessKind::SensorIngest;
    const INPUT: ServiceSpec = services::ROBOT_STATE;
    const OUTPUT: ServiceSpec = services::SENSOR_FRAME;
    const HOP: Metric = Metric::HopGatewaySensor;
    type Input = RobotState;
    type Output = SensorFrame;

    fn compute(&mut self, s: &RobotState) -> SensorFrame {
        if s.episode.starts() {
            self.ingest = SensorIngest::new(self.cfg, stream_seed(s.episode.seed, streams::SENSOR));
        }
        let currents = if s.episode.stops() { Default::default() } else { self.ingest.currents(&s.reading()) };
        SensorFrame { header: s.header, episode: s.episode, currents: currents.0, reserved: [0; 8] }
    }
}

/// Runs the process.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let cfg: SensorConfig = config_section(&args.common.config, "sensor")?;
    cfg.validate().map_err(anyhow::Error::msg)?;
    stage::run_stage(&args.common, IngestStage::new(cfg))
}

#[cfg(test)]
mod tests {
    use super::*;
    use tct_interfaces::SensorReading;
    use tct_interfaces::msg::Episode;

    fn state(seed: u64, start: bool, stop: bool) -> RobotState {
        let mut s = RobotState {
            episode: Episode { seed, start: u8::from(start), stop: u8::from(stop), ..Episode::default() },
            ..RobotState::default()
        };
        s.set_reading(SensorReading { right_cm: Some(30.0), left_cm: None });
        s
    }

    #[test]
    fn an_episode_start_reseeds_the_draws_and_the_stop_carries_no_current() {
        tct_runtime::stage::check_wiring::<IngestStage>().expect("the stage sits where the services table puts it");
        let mut stage = IngestStage::new(SensorConfig::SIMULATION);
        let episode = |stage: &mut IngestStage, seed| {
            let mut frames = vec![stage.compute(&state(seed, true, false)).currents];
            frames.extend((0..3).map(|_| stage.compute(&state(seed, false, false)).currents));
            frames
        };
        let first = episode(&mut stage, 7);
        assert!(first.iter().all(|c| c.iter().any(|&x| x > 0.0)), "the right target drives TCR_R");
        assert_ne!(first[0], first[1], "the draws go on within an episode");
        assert_eq!(episode(&mut stage, 7), first, "the same seed draws the same currents");
        assert_ne!(episode(&mut stage, 8), first, "another seed draws others");
        assert!(stage.compute(&state(8, false, true)).currents.iter().all(|&x| x == 0.0));
    }
}
