//! What a launch reports (`--report`): how it ended, the experiment's part (from the processes'
//! typed results, `tct_experiment::pipeline_result`), and the timing.

use super::graph::HostPlan;
use super::options::{GatewayBackend, LaunchOptions, Realtime};
use super::realtime::SchedulingReport;
use super::timing::TimingReport;
use anyhow::{Context, Result};
use serde::Serialize;
use std::path::Path;
use tct_brain::process::BrainResult;
use tct_experiment::config::ExperimentConfig;
use tct_experiment::experiment::ExperimentReport;
use tct_experiment::pipeline_result::{self, HostFields, HostRun, RunFields, RunResult};
use tct_interfaces::msg::ProcessKind;
use tct_runtime::summary::Summary;

use robot_gateway::process::GatewayResult;

/// What a launch ends with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Every process finished its work.
    Finished,
    /// Every process finished, but the robot link was lost during the run (hardware).
    Degraded,
    /// Stopped by SIGINT/SIGTERM; every process stopped cleanly.
    Interrupted,
    /// A process failed.
    Failed,
}

impl Outcome {
    /// Its name in the report.
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Finished => "finished",
            Outcome::Degraded => "degraded",
            Outcome::Interrupted => "interrupted",
            Outcome::Failed => "failed",
        }
    }
}

/// What a run that failed before every process wrote its summary knows.
#[derive(Debug, Clone, Serialize)]
pub struct FailedFields {
    /// Seed.
    pub seed: u64,
    /// The processes that wrote no summary (killed, or failed before the end).
    pub missing_summaries: Vec<String>,
    /// The phase the gateway last reported.
    pub last_phase: Option<String>,
    /// Simulated training time reached, s, as the gateway last reported it.
    pub train_sim_s: Option<f64>,
    /// Catches since the gateway started, as it last reported them.
    pub catches: Option<u64>,
    /// Whole wall time, s.
    pub wall_s: f64,
}

/// The experiment part of the report.
#[derive(Debug, Clone, Serialize)]
#[serde(untagged)]
pub enum RunPart {
    /// Evaluations ran: the same fields as `tct experiment --json`.
    Experiment(Box<ExperimentReport>),
    /// No evaluation.
    Run(Box<RunFields>),
    /// One host of a graph across hosts.
    Host(Box<HostFields>),
    /// The run failed before every process wrote its summary.
    Failed(Box<FailedFields>),
}

impl RunPart {
    /// The trained weights' digest, where the run has one.
    pub fn weights_sha256(&self) -> Option<&str> {
        match self {
            RunPart::Experiment(e) => Some(&e.weights_sha256),
            RunPart::Run(f) => Some(&f.weights_sha256),
            RunPart::Host(h) => h.weights_sha256.as_deref(),
            RunPart::Failed(_) => None,
        }
    }
}

impl From<RunResult> for RunPart {
    fn from(r: RunResult) -> RunPart {
        match r {
            RunResult::Experiment(e) => RunPart::Experiment(e),
            RunResult::Run(f) => RunPart::Run(f),
        }
    }
}

/// The `--report` JSON.
#[derive(Debug, Clone, Serialize)]
pub struct LaunchReport {
    /// Experiment fields.
    #[serde(flatten)]
    pub run: RunPart,
    /// How the launch ended: finished, degraded, interrupted or failed.
    pub outcome: String,
    /// Why it failed or is degraded.
    pub failure: Option<String>,
    /// Graph name.
    pub graph: String,
    /// Gateway backend.
    pub gateway: GatewayBackend,
    /// iceoryx2 prefix.
    pub prefix: String,
    /// The scheduling asked for (each process's own, read back from the kernel, is in its
    /// summary under `pipeline.processes`).
    pub scheduling: SchedulingReport,
    /// Timing.
    pub pipeline: TimingReport,
    /// Checkpoints and restarts.
    pub recovery: super::recovery::RecoveryReport,
    /// The recording (`--record`): what it holds and lost.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub record: Option<crate::record::RecordReport>,
    /// The replay (`--gateway replay`): the motor commands and weights against the recording's.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub replay: Option<crate::record::replay::ReplayReport>,
    /// The live view (`--foxglove`): its clients and what it sent and refused.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub live: Option<crate::live::LiveReport>,
    /// The recording (`--record`) failed: why (the run and this report stand).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub record_error: Option<String>,
    /// `--save-brain` failed after the run: why, and where the brain is instead.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub brain_save: Option<BrainSaveFailure>,
}

/// A brain the run trained but could not copy to `--save-brain`.
#[derive(Debug, Clone, Serialize)]
pub struct BrainSaveFailure {
    /// What the copy said.
    pub error: String,
    /// Where the brain is instead (the run directory's, or beside the temporary one); `None`
    /// when it could not be kept.
    pub kept: Option<std::path::PathBuf>,
}

impl LaunchReport {
    /// A report of `run` under the options `o`, ended with `outcome`.
    pub fn new(o: &LaunchOptions, plan: &HostPlan, run: RunPart, outcome: Outcome, timing: TimingReport) -> Self {
        LaunchReport {
            run,
            outcome: outcome.name().into(),
            failure: None,
            graph: plan.graph.clone(),
            gateway: o.gateway,
            prefix: o.prefix.clone(),
            scheduling: SchedulingReport {
                requested: if o.realtime == Realtime::Off { "normal" } else { "realtime" }.into(),
                fallback: None,
                keep_cores_awake: o.keep_cores_awake,
            },
            pipeline: timing,
            recovery: super::recovery::RecoveryReport::default(),
            record: None,
            replay: None,
            live: None,
            brain_save: None,
            record_error: None,
        }
    }
}

/// The summary `kind` wrote.
pub fn summary_of(summaries: &[Summary], kind: ProcessKind) -> Result<&Summary> {
    summaries.iter().find(|s| s.process == kind.name()).with_context(|| format!("no summary from {}", kind.name()))
}

/// The typed result of `kind`'s summary, read strictly (a missing or unknown field is an error
/// naming the process); `None` when `kind` wrote no summary (it ran on another host).
pub fn result_of<T: serde::de::DeserializeOwned>(summaries: &[Summary], kind: ProcessKind) -> Result<Option<T>> {
    let Ok(s) = summary_of(summaries, kind) else { return Ok(None) };
    serde_json::from_value(s.result.clone())
        .map(Some)
        .with_context(|| format!("reading the result in {}'s summary", kind.name()))
}

/// What the run of every process that wrote a summary makes: the experiment's fields when the
/// gateway and the brain ran here, else this host's part of a graph across hosts.
pub struct Finished<'a> {
    /// The configuration.
    pub cfg: &'a ExperimentConfig,
    /// The options.
    pub options: &'a LaunchOptions,
    /// This host's part of the graph.
    pub plan: &'a HostPlan,
    /// Every summary.
    pub summaries: &'a [Summary],
    /// Where the brain process saved the brain.
    pub brain: &'a Path,
    /// The run options every host shares.
    pub run_options: &'a str,
    /// Whole wall time, s.
    pub wall_s: f64,
}

impl Finished<'_> {
    /// The report's experiment part.
    pub fn run_part(&self) -> Result<RunPart> {
        let o = self.options;
        let gw: Option<GatewayResult> = result_of(self.summaries, ProcessKind::RobotGateway)?;
        let brain: Option<BrainResult> = result_of(self.summaries, ProcessKind::TctBrain)?;
        // What was trained for and from what brain: the brain's host knows its brain file.
        let train = tct_experiment::training::TrainOptions {
            train_s: o.train_s,
            until_catches: o.until_catches,
            sample_every_s: o.sample_every_s,
        };
        let protocol = match brain {
            Some(_) => {
                match tct_experiment::experiment::Protocol::of(&train, o.load_brain.as_deref(), o.network.as_deref()) {
                    Ok(p) => Some(p),
                    Err(e) => {
                        eprintln!("warning: the report says nothing of the brain the run started from: {e:#}");
                        None
                    }
                }
            }
            None => None,
        };
        Ok(match (gw, brain) {
            (Some(gw), Some(brain)) => pipeline_result::experiment_part(
                self.cfg,
                o.seed,
                o.eval_trials,
                protocol,
                gw,
                brain,
                self.brain,
                self.wall_s,
            )?
            .into(),
            (gw, brain) => RunPart::Host(Box::new(HostFields::new(
                self.cfg,
                HostRun {
                    host: &self.plan.host.name,
                    processes: self.plan.local.iter().map(|k| k.name().to_string()).collect(),
                    seed: o.seed,
                    eval_trials: o.eval_trials,
                    run_options: self.run_options,
                    brain_file: o.save_brain.clone(),
                    wall_s: self.wall_s,
                    protocol,
                },
                gw,
                brain,
            ))),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use robot_gateway::process::GatewayResult;
    use tct_brain::process::BrainResult;

    fn summary(kind: ProcessKind, result: serde_json::Value) -> Summary {
        let mut s = Summary::new(kind.name(), "finished", &tct_runtime::Metrics::default());
        s.result = result;
        s
    }

    /// A process's result round-trips, and a renamed or missing field is an error that names
    /// the process instead of a silent zero.
    #[test]
    fn results_are_read_strictly() {
        let gw = GatewayResult { clock: "lockstep".into(), train_sim_s: 12.5, complete: true, ..Default::default() };
        let good = serde_json::to_value(&gw).expect("encodes");
        let read: Option<GatewayResult> =
            result_of(&[summary(ProcessKind::RobotGateway, good.clone())], ProcessKind::RobotGateway).expect("reads");
        assert_eq!(read, Some(gw));
        let mut renamed = good.clone();
        let v = renamed.as_object_mut().expect("an object").remove("train_sim_s").expect("has the field");
        renamed["train_sim_seconds"] = v;
        let err = result_of::<GatewayResult>(&[summary(ProcessKind::RobotGateway, renamed)], ProcessKind::RobotGateway)
            .expect_err("a renamed field is refused");
        assert!(format!("{err:#}").contains("robot-gateway"), "{err:#}");
        let err = result_of::<BrainResult>(
            &[summary(ProcessKind::TctBrain, serde_json::json!({ "weights_sha256": "00" }))],
            ProcessKind::TctBrain,
        )
        .expect_err("missing fields are refused");
        assert!(format!("{err:#}").contains("tct-brain"), "{err:#}");
        // A process of another host wrote no summary here: nothing, and no error.
        assert!(result_of::<BrainResult>(&[], ProcessKind::TctBrain).expect("no summary is no error").is_none());
    }
}
