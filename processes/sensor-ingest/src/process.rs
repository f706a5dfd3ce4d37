//! The sensor-ingest process: robot state in, TCR currents out.

use crate::{SensorConfig, SensorIngest};
use tct_interfaces::msg::{Metric, ProcessKind, RobotState, SensorFrame};
use tct_interfaces::{services, stream_seed, streams};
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

/// Runs the process. Each episode start reseeds the Poisson draws from the episode's seed, as
/// the one-process loop does.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let cfg: SensorConfig = config_section(&args.common.config, "sensor")?;
    cfg.validate().map_err(anyhow::Error::msg)?;
    let mut ingest = SensorIngest::new(cfg, 0);
    stage::run_stage::<RobotState, SensorFrame>(
        ProcessKind::SensorIngest,
        &args.common,
        &services::ROBOT_STATE,
        &services::SENSOR_FRAME,
        Metric::HopGatewaySensor,
        |s| {
            if s.episode.starts() {
                ingest = SensorIngest::new(cfg, stream_seed(s.episode.seed, streams::SENSOR));
            }
            let currents = if s.episode.stops() { Default::default() } else { ingest.currents(&s.reading()) };
            SensorFrame { header: s.header, episode: s.episode, currents: currents.0, reserved: [0; 8] }
        },
        || serde_json::json!({}),
    )
}
