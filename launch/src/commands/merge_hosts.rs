//! `tct merge-hosts`: one experiment report from the `tct launch --host NAME --report` files of
//! every host of a graph across hosts (`tct_experiment::pipeline_result::merge_hosts`).

use crate::output::JsonOut;
use anyhow::Context;
use clap::Args;
use std::path::PathBuf;
use tct_experiment::pipeline_result::{self, HostFields, RunResult};
use tct_experiment::report;

/// The options of `tct merge-hosts`.
#[derive(Debug, Args)]
pub struct MergeHostsArgs {
    /// The `--report` file of every host of one run.
    #[arg(required = true)]
    reports: Vec<PathBuf>,
    /// The brain the brain's host saved (`--save-brain`) [default: the path its report names].
    #[arg(long, value_name = "PATH")]
    brain: Option<PathBuf>,
    /// Write the merged report here (the fields of `tct experiment --json`).
    #[arg(long, value_name = "PATH")]
    json: Option<PathBuf>,
}

/// Runs `tct merge-hosts`.
pub fn run(a: MergeHostsArgs) -> anyhow::Result<()> {
    let json = JsonOut::check(a.json, "--json")?;
    let mut reports = Vec::new();
    for p in a.reports {
        let text = std::fs::read_to_string(&p).with_context(|| format!("reading {}", p.display()))?;
        // Every field of the host's part is required and typed; the timing is not read.
        let host: HostFields = serde_json::from_str(&text).with_context(|| {
            format!(
                "{}: not the report of one host of a graph across hosts (`tct launch --host NAME --report`)",
                p.display()
            )
        })?;
        reports.push((p, host));
    }
    let run = pipeline_result::merge_hosts(&reports, a.brain.as_deref())?;
    json.write(&run)?;
    match &run {
        RunResult::Experiment(e) => print!("{}", report::table(e)),
        RunResult::Run(f) => println!(
            "TCT pipeline across hosts  seed {}  trained {:.0} s ({} catches)  weights {}  (no complete evaluation: no table)",
            f.seed, f.train_sim_s, f.catches_during_training, f.weights_sha256
        ),
    }
    Ok(())
}
