//! `tct merge-hosts`: one experiment report from the `tct launch --host NAME --report` files of
//! every host of a graph across hosts (`tct_experiment::pipeline_result::merge_hosts`).

use crate::output::JsonOut;
use anyhow::Context;
use clap::Args;
use std::path::{Path, PathBuf};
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
    if let Some(out) = &a.json {
        refuse_overwriting_an_input(out, a.reports.iter().chain(&a.brain))?;
    }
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

/// Refuses an output that is one of the inputs, under any spelling of its path (`./a.json`, a
/// symbolic link): the merged report would replace the host's report it was made from.
fn refuse_overwriting_an_input<'a>(out: &Path, inputs: impl IntoIterator<Item = &'a PathBuf>) -> anyhow::Result<()> {
    // An output that does not exist yet is no input (an input that does not exist is refused
    // when it is read).
    let Ok(out_real) = out.canonicalize() else { return Ok(()) };
    for input in inputs {
        if input.canonicalize().is_ok_and(|i| i == out_real) {
            anyhow::bail!(
                "--json {} is the input {}: the merged report would overwrite it; write it to another file",
                out.display(),
                input.display()
            );
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_merged_report_never_overwrites_an_input() {
        let dir = tempfile::tempdir().expect("tempdir");
        let a = dir.path().join("a.json");
        let b = dir.path().join("b.json");
        std::fs::write(&a, "{\"host\": \"a\"}").expect("write");
        std::fs::write(&b, "{\"host\": \"b\"}").expect("write");
        // The same file under another spelling of its path.
        let again = dir.path().join(".").join("b.json");
        let args = MergeHostsArgs { reports: vec![a.clone(), b.clone()], brain: None, json: Some(again.clone()) };
        let err = format!("{:#}", run(args).expect_err("refused"));
        assert!(err.contains(&again.display().to_string()) && err.contains(&b.display().to_string()), "{err}");
        assert!(err.contains("would overwrite it"), "{err}");
        assert_eq!(std::fs::read_to_string(&b).expect("read"), "{\"host\": \"b\"}", "the input is untouched");
        // Nor the brain it names.
        let brain = dir.path().join("brain.tctbrain");
        std::fs::write(&brain, "brain").expect("write");
        let args = MergeHostsArgs { reports: vec![a.clone()], brain: Some(brain.clone()), json: Some(brain.clone()) };
        assert!(format!("{:#}", run(args).expect_err("refused")).contains("would overwrite it"));
        // A new file is fine as far as this check goes (the reports are then read and refused).
        refuse_overwriting_an_input(&dir.path().join("merged.json"), [&a, &b]).expect("a new file");
    }
}
