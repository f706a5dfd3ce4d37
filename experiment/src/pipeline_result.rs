//! The experiment's report from the results the pipeline's processes hand back: the gateway's
//! ([`GatewayResult`]: the schedule, the catches, the evaluation trials) and the brain's
//! ([`BrainResult`]: the weights, the sampled series).
//!
//! On one host `tct launch` has both ([`experiment_part`]). Across hosts each host's report
//! carries what its own processes returned ([`HostFields`]), and `tct merge-hosts` joins the
//! gateway's host's and the brain's host's ([`merge_hosts`]). Either way the report is the one
//! `tct experiment` makes, checked against the brain file the brain process saved.

use crate::config::ExperimentConfig;
use crate::evaluation::Evaluation;
use crate::experiment::{ExperimentReport, Parts};
use crate::training::TrainRecord;
use anyhow::{Context, Result, bail};
use robot_gateway::process::GatewayResult;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use tct_brain::brain_file::BrainFile;
use tct_brain::process::BrainResult;
use tct_interfaces::msg::Phase;

/// A run's own fields when there was no complete evaluation (a wall-clock drive, a frozen run).
#[derive(Debug, Clone, Serialize)]
pub struct RunFields {
    /// Seed.
    pub seed: u64,
    /// Simulated training time, s.
    pub train_sim_s: f64,
    /// Catches during training.
    pub catches_during_training: u64,
    /// Mean weight of the four pathways at the end, mV.
    pub weights_mv: BTreeMap<String, f32>,
    /// SHA-256 of the final weights.
    pub weights_sha256: String,
    /// Cycles of the frozen run and its catches.
    pub run_cycles: u64,
    /// Catches in the frozen run.
    pub run_catches: u64,
    /// Whole wall time, s.
    pub wall_s: f64,
    /// Simulated training seconds per wall second.
    pub realtime_factor: f64,
    /// Hardware: seconds until the robot reported being at its target.
    pub at_target_s: Option<f64>,
    /// Hardware: the robot link's counters.
    pub link: Option<robot_gateway::hardware::LinkCounters>,
    /// Hardware: why the run is degraded (the robot link was lost).
    pub degraded: Option<String>,
}

/// What the gateway's and the brain's results make.
#[derive(Debug, Clone, Serialize)]
#[serde(untagged)]
pub enum RunResult {
    /// Every evaluation ran: the fields of `tct experiment --json`.
    Experiment(Box<ExperimentReport>),
    /// No complete evaluation.
    Run(Box<RunFields>),
}

/// What one host of a graph across hosts knows of the run: its part of `tct launch --host NAME
/// --report`, read back by `tct merge-hosts` (every field is required; the rest of the report,
/// its timing, is not read).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HostFields {
    /// This host.
    pub host: String,
    /// Its pipeline processes.
    pub processes: Vec<String>,
    /// Seed.
    pub seed: u64,
    /// Simulated training time, s (the gateway's host).
    pub train_sim_s: Option<f64>,
    /// Catches during training (the gateway's host).
    pub catches_during_training: Option<u64>,
    /// Simulated training seconds per wall second (the gateway's host).
    pub realtime_factor: Option<f64>,
    /// Evaluations by phase (the gateway's host).
    pub evaluations: Option<BTreeMap<String, Evaluation>>,
    /// Mean weight of the four pathways at the end, mV (the brain's host).
    pub weights_mv: Option<BTreeMap<String, f32>>,
    /// SHA-256 of the final weights (the brain's host).
    pub weights_sha256: Option<String>,
    /// Whole wall time, s.
    pub wall_s: f64,
    /// Evaluation trials per condition the run was launched with.
    pub eval_trials: usize,
    /// The run options every host shares (what the bridges compare).
    pub run_options: String,
    /// The experiment configuration.
    pub config: ExperimentConfig,
    /// Where the brain's host saved the trained brain (`--save-brain`).
    pub brain_file: Option<PathBuf>,
    /// The gateway's own end-of-run result (the gateway's host): what `tct merge-hosts` needs.
    pub gateway_result: Option<GatewayResult>,
    /// The brain's own end-of-run result (the brain's host).
    pub brain_result: Option<BrainResult>,
    /// The training asked for and the brain it started from (what this host knows of it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub protocol: Option<crate::experiment::Protocol>,
}

/// The host of a graph across hosts that ran `processes` (the ones whose results are given).
#[derive(Debug, Clone)]
pub struct HostRun<'a> {
    /// The host's name.
    pub host: &'a str,
    /// Its pipeline processes.
    pub processes: Vec<String>,
    /// Seed.
    pub seed: u64,
    /// Evaluation trials per condition the run was launched with.
    pub eval_trials: usize,
    /// The run options every host shares.
    pub run_options: &'a str,
    /// Where the brain was saved, if it was (the brain's host).
    pub brain_file: Option<PathBuf>,
    /// Whole wall time, s.
    pub wall_s: f64,
    /// The training asked for and the brain it started from.
    pub protocol: Option<crate::experiment::Protocol>,
}

impl HostFields {
    /// One host's fields from its processes' results.
    pub fn new(
        cfg: &ExperimentConfig,
        run: HostRun<'_>,
        gw: Option<GatewayResult>,
        brain: Option<BrainResult>,
    ) -> HostFields {
        HostFields {
            host: run.host.to_string(),
            processes: run.processes,
            seed: run.seed,
            train_sim_s: gw.as_ref().map(|g| g.train_sim_s),
            catches_during_training: gw.as_ref().map(|g| g.train_catches.len() as u64),
            realtime_factor: gw.as_ref().filter(|g| g.train_wall_s > 0.0).map(|g| g.train_sim_s / g.train_wall_s),
            evaluations: gw.as_ref().map(|g| {
                g.evaluations.iter().map(|(phase, t)| (phase.clone(), evaluation(&t.times_s, &t.timed_out))).collect()
            }),
            weights_mv: brain.as_ref().map(|b| b.weights_mv.clone()),
            weights_sha256: brain.as_ref().map(|b| b.weights_sha256.clone()),
            wall_s: run.wall_s,
            eval_trials: run.eval_trials,
            run_options: run.run_options.to_string(),
            config: cfg.clone(),
            brain_file: run.brain_file.filter(|_| brain.is_some()),
            gateway_result: gw,
            brain_result: brain,
            protocol: run.protocol,
        }
    }
}

fn evaluation(times_s: &[f64], timed_out: &[bool]) -> Evaluation {
    let trials: Vec<(f64, bool)> = times_s.iter().copied().zip(timed_out.iter().copied()).collect();
    Evaluation::from_trials(&trials)
}

/// The experiment's report from the gateway's and the brain's results: the experiment table's
/// fields when every evaluation is complete (the trained weights checked against the brain file
/// the brain process saved at `brain_path`), else the run's fields.
#[allow(clippy::too_many_arguments)]
pub fn experiment_part(
    cfg: &ExperimentConfig,
    seed: u64,
    eval_trials: usize,
    protocol: Option<crate::experiment::Protocol>,
    gw: GatewayResult,
    brain_result: BrainResult,
    brain_path: &Path,
    wall_s: f64,
) -> Result<RunResult> {
    let BrainResult { weights_sha256: sha, weights_before_mv, weights_mv, mut samples, .. } = brain_result;
    for s in &mut samples {
        s.catches = gw.train_catches.iter().filter(|c| c.t_s <= s.t_s).count() as u64;
    }
    let evals = |p: Phase| gw.evaluations.get(p.name()).map(|t| evaluation(&t.times_s, &t.timed_out));
    let complete = |e: &Option<Evaluation>| e.as_ref().is_some_and(|e| e.trials == eval_trials && eval_trials > 0);
    let (before, after, control) = (evals(Phase::EvalBefore), evals(Phase::EvalAfter), evals(Phase::EvalControl));
    if complete(&before)
        && complete(&after)
        && complete(&control)
        && gw.complete
        && let (Some(before), Some(after), Some(control)) = (before, after, control)
    {
        let file = BrainFile::load(brain_path, cfg.brain.plasticity.w_max_mv)
            .with_context(|| format!("loading the brain the pipeline saved ({})", brain_path.display()))?;
        let brain = file.into_brain(cfg.brain, seed)?;
        if brain.weights_sha256() != sha {
            bail!(
                "the saved brain's weights ({}) differ from what the brain process reported ({sha})",
                brain.weights_sha256()
            );
        }
        let rec = TrainRecord {
            sim_s: gw.train_sim_s,
            wall_s: gw.train_wall_s,
            catches: gw.train_catches.clone(),
            samples,
            stopped: false,
        };
        return Ok(RunResult::Experiment(Box::new(ExperimentReport::assemble(Parts {
            seed,
            cfg,
            rec,
            before,
            after,
            control,
            weights_before: weights_to_static(weights_before_mv),
            brain: &brain,
            wall_s,
            protocol,
        }))));
    }
    Ok(RunResult::Run(Box::new(RunFields {
        seed,
        train_sim_s: gw.train_sim_s,
        catches_during_training: gw.train_catches.len() as u64,
        weights_mv,
        weights_sha256: sha,
        run_cycles: gw.run_cycles,
        run_catches: gw.run_catches,
        wall_s,
        realtime_factor: if gw.train_wall_s > 0.0 { gw.train_sim_s / gw.train_wall_s } else { 0.0 },
        at_target_s: gw.at_target_s,
        link: gw.link,
        degraded: gw.degraded.clone(),
    })))
}

fn weights_to_static(m: BTreeMap<String, f32>) -> BTreeMap<&'static str, f32> {
    tct_interfaces::Pathway::ALL.iter().filter_map(|p| m.get(p.name()).map(|w| (p.name(), *w))).collect()
}

/// `tct merge-hosts`: one experiment report from the reports of every host of a graph across
/// hosts (each with the file it came from, for the messages). `brain` is the brain's host's
/// saved brain (default: where its report says it saved it).
pub fn merge_hosts(reports: &[(PathBuf, HostFields)], brain: Option<&Path>) -> Result<RunResult> {
    let with = |field: &str, has: fn(&HostFields) -> bool| -> Result<&(PathBuf, HostFields)> {
        let found: Vec<_> = reports.iter().filter(|(_, r)| has(r)).collect();
        match found.as_slice() {
            [one] => Ok(*one),
            [] => bail!(
                "none of the reports has a {field} (give the `tct launch --host ... --report` file of every host)"
            ),
            _ => bail!("{} reports have a {field}; give one run's reports", found.len()),
        }
    };
    let (gw_path, gw_host) = with("gateway_result", |r| r.gateway_result.is_some())?;
    let (brain_report_path, brain_host) = with("brain_result", |r| r.brain_result.is_some())?;
    for (path, r) in reports {
        if r.run_options != gw_host.run_options {
            bail!(
                "{} is of another run: {} (against {} in {})",
                path.display(),
                r.run_options,
                gw_host.run_options,
                gw_path.display()
            );
        }
    }
    let brain_path = match (brain, &brain_host.brain_file) {
        (Some(p), _) => p.to_path_buf(),
        (None, Some(p)) => p.clone(),
        (None, None) => bail!(
            "{} saved no brain: give --brain, or launch the brain's host with --save-brain",
            brain_report_path.display()
        ),
    };
    let gw = gw_host.gateway_result.clone().context("the gateway's report has no gateway_result")?;
    let brain_result = brain_host.brain_result.clone().context("the brain's report has no brain_result")?;
    let wall_s = reports.iter().map(|(_, r)| r.wall_s).fold(0.0, f64::max);
    // The brain's host knows the brain it started from.
    let protocol = brain_host.protocol.clone();
    experiment_part(&gw_host.config, gw_host.seed, gw_host.eval_trials, protocol, gw, brain_result, &brain_path, wall_s)
}
