//! `tct runs`: the run directories `tct experiment` and `tct launch` kept ([`crate::runs`]).

use clap::Args;
use std::path::PathBuf;

/// The options of `tct runs`.
#[derive(Debug, Args)]
pub struct RunsArgs {
    /// Where the run directories are.
    #[arg(long, value_name = "DIR", env = "TCT_RUNS_DIR", default_value = "runs")]
    runs_dir: PathBuf,
}

/// Runs `tct runs`.
pub fn run(a: RunsArgs) -> anyhow::Result<()> {
    print!("{}", crate::runs::list(&a.runs_dir)?);
    Ok(())
}
