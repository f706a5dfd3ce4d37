//! `tct table5`: the paper's Table V through the hardware gateway and the robot emulator
//! ([`crate::table5`]).

use crate::output::JsonOut;
use clap::Args;
use robot_emulator::{Drive, FaultArgs};
use std::path::PathBuf;
use tct_experiment::config::Regime;
use tct_interfaces::defaults;

/// The options of `tct table5`.
#[derive(Debug, Args)]
pub struct Table5Args {
    /// The trained brain (`tct launch --save-brain` or `tct experiment --save-brain`).
    #[arg(long, value_name = "PATH")]
    load_brain: PathBuf,
    /// Trials per side and distance.
    #[arg(long, default_value_t = 3)]
    trials: usize,
    /// Target distances, cm.
    #[arg(long, value_delimiter = ',', default_value = "20,30,40")]
    distances: Vec<f32>,
    /// A trial that has not reached the target by then is stopped and counted at this time, s.
    #[arg(long, default_value_t = 120.0)]
    timeout_s: f64,
    /// Base seed of the trials' babbling.
    #[arg(long, default_value_t = defaults::SEED)]
    seed: u64,
    /// Parameter regime of the brain.
    #[arg(long, value_enum, default_value_t = Regime::Tuned)]
    regime: Regime,
    /// iceoryx2 prefix.
    #[arg(long, value_parser = super::common::prefix_arg, default_value = "tcttable5_")]
    prefix: String,
    /// Write the result as JSON here.
    #[arg(long, value_name = "PATH")]
    json: Option<PathBuf>,
    /// No progress messages.
    #[arg(long, short)]
    quiet: bool,
    /// Emulator settings.
    #[command(flatten)]
    faults: FaultArgs,
}

/// Runs `tct table5`.
pub fn run(a: Table5Args) -> anyhow::Result<()> {
    let json = JsonOut::check(a.json, "--json")?;
    let t = crate::table5::run(
        &a.regime.config(),
        &crate::table5::Table5Options {
            brain: a.load_brain,
            trials: a.trials,
            distances: a.distances,
            timeout_s: a.timeout_s,
            emulator: a.faults.config(Drive::Linear)?,
            seed: a.seed,
            prefix: a.prefix,
            quiet: a.quiet,
        },
    )?;
    json.write(&t)?;
    print!("{}", crate::table5::table(&t));
    Ok(())
}
