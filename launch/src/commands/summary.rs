//! `tct summary`: one Markdown table over several `tct experiment --json` reports
//! (`tct_experiment::summary`).

use clap::Args;
use std::path::PathBuf;

/// The options of `tct summary`.
#[derive(Debug, Args)]
pub struct SummaryArgs {
    /// The JSON reports.
    #[arg(required = true)]
    files: Vec<PathBuf>,
}

/// Runs `tct summary`.
pub fn run(a: SummaryArgs) -> anyhow::Result<()> {
    print!("{}", tct_experiment::summary::table(&a.files)?);
    Ok(())
}
