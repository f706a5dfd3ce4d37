//! `tct experiment`: evaluate the untrained brain, train it, evaluate it again, and evaluate the
//! direction control, all in one process.

use crate::closed_loop::{ClosedLoop, streams};
use crate::config::ExperimentConfig;
use crate::evaluation::{Evaluation, TrialSet, evaluate_traced};
use crate::stats;
use crate::trace::{TraceSink, Tracer};
use crate::training::{CatchEvent, Progress, Sample, TrainOptions, TrainRecord, pathway_names, train};
use anyhow::Context;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;
use tct_brain::brain_file::BrainFile;
use tct_brain::{Brain, NetworkSpec, stream_seed};
use tct_interfaces::msg::Phase;

/// Simulated training time of the experiment unless told otherwise, s (`tct experiment`, and
/// `tct launch` on the lockstep clock).
pub const DEFAULT_TRAIN_S: f64 = 12_000.0;

/// Evaluation trials per condition unless told otherwise (`tct experiment`, and `tct launch` on
/// the lockstep clock).
pub const DEFAULT_EVAL_TRIALS: usize = 50;

/// What to run.
#[derive(Debug, Clone)]
pub struct ExperimentOptions {
    /// Seed of every random draw.
    pub seed: u64,
    /// Training length and sampling.
    pub train: TrainOptions,
    /// Evaluation trials per condition.
    pub eval_trials: usize,
    /// Threads for evaluation.
    pub threads: usize,
    /// Start from this saved brain instead of a fresh one.
    pub load_brain: Option<PathBuf>,
    /// Save the trained brain here.
    pub save_brain: Option<PathBuf>,
    /// Network description file (default: the shipped one).
    pub network: Option<PathBuf>,
    /// Once set (by a signal handler, say), the run stops after the cycle or trial in progress
    /// and returns [`Interrupted`] instead of a report.
    pub stop: Option<Arc<AtomicBool>>,
}

/// The error of a run stopped through [`ExperimentOptions::stop`]: where it was, and what of it
/// can be kept.
#[derive(Debug)]
pub struct Interrupted {
    /// The phase it was in ("training", "evaluating the trained brain", ...).
    pub phase: &'static str,
    /// Simulated training done, s.
    pub train_sim_s: f64,
    /// Catches in that training.
    pub catches: u64,
    /// Whether the training had run to its end: the trained brain was then saved to
    /// [`ExperimentOptions::save_brain`], only its evaluation is missing.
    pub trained: bool,
    /// The part-trained brain (plasticity off), when the run was stopped in its training.
    pub brain: Option<Box<Brain>>,
}

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "interrupted while {}", self.phase)?;
        if self.trained || self.brain.is_some() {
            let s = if self.catches == 1 { "" } else { "es" };
            write!(f, ", after {:.0} s of training ({} catch{s})", self.train_sim_s, self.catches)?;
        }
        Ok(())
    }
}

impl std::error::Error for Interrupted {}

/// A brain as a file, with what it was trained from in its metadata (the seed, the simulated
/// training, the configuration).
pub fn brain_file(brain: &Brain, seed: u64, train_sim_s: f64, cfg: &ExperimentConfig) -> BrainFile {
    BrainFile::of(brain, serde_json::json!({ "seed": seed, "train_sim_s": train_sim_s, "config": cfg }))
}

pub use tct_brain::series::{Histogram, histogram};

/// Time series sampled during training.
#[derive(Debug, Clone, Serialize)]
pub struct Series {
    /// Every catch.
    pub catches: Vec<CatchEvent>,
    /// Order of `weights_mv` in each sample.
    pub pathways: [&'static str; 4],
    /// Order of `rates_hz` in each sample.
    pub groups: Vec<&'static str>,
    /// Samples.
    pub samples: Vec<Sample>,
}

/// How an experiment was run beyond its configuration: what it trained for and what it started
/// from. `tct summary` compares it as it compares the configuration.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct Protocol {
    /// The training asked for, simulated s (at most; see `until_catches`).
    pub train_s: f64,
    /// The training stops after this many catches (`--until-catches`).
    pub until_catches: Option<u64>,
    /// The brain it started from (`--load-brain`): the file's SHA-256; none: a fresh brain
    /// wired from the seed.
    pub loaded_brain_sha256: Option<String>,
    /// The network description (`--network`): the file's SHA-256; none: the shipped one.
    pub network_sha256: Option<String>,
}

impl Protocol {
    /// The protocol of a training of `train` from the brain file `load_brain` (or a fresh
    /// brain of the network file `network`, or of the shipped network).
    pub fn of(train: &TrainOptions, load_brain: Option<&Path>, network: Option<&Path>) -> anyhow::Result<Protocol> {
        let sha = |p: Option<&Path>| -> anyhow::Result<Option<String>> {
            use sha2::Digest;
            let Some(p) = p else { return Ok(None) };
            let bytes = std::fs::read(p).with_context(|| format!("reading {}", p.display()))?;
            Ok(Some(sha2::Sha256::digest(&bytes).iter().map(|b| format!("{b:02x}")).collect()))
        };
        Ok(Protocol {
            train_s: train.train_s,
            until_catches: train.until_catches,
            loaded_brain_sha256: sha(load_brain)?,
            // A loaded brain brings its own wiring: --network is not read then.
            network_sha256: if load_brain.is_some() { None } else { sha(network)? },
        })
    }
}

/// Everything an experiment reports (the `--json` file).
#[derive(Debug, Clone, Serialize)]
pub struct ExperimentReport {
    /// Seed.
    pub seed: u64,
    /// Regime the configuration started from.
    pub regime: String,
    /// Simulated training time, s.
    pub train_sim_s: f64,
    /// Catches during training.
    pub catches_during_training: u64,
    /// The brain before training.
    pub before: Evaluation,
    /// The trained brain.
    pub after: Evaluation,
    /// The trained brain with each TCR neuron's PY weights shuffled between sides.
    pub control: Evaluation,
    /// `1 − after.mean_s / before.mean_s`.
    pub reduction: f64,
    /// Paired two-tailed t-test, before vs after.
    pub p_value: f64,
    /// `1 − after.mean_s / control.mean_s`.
    pub reduction_vs_control: f64,
    /// Paired two-tailed t-test, control vs after.
    pub p_value_vs_control: f64,
    /// Mean weight of the four pathways before training, mV.
    pub weights_before_mv: BTreeMap<&'static str, f32>,
    /// Mean weight of the four pathways after training, mV.
    pub weights_mv: BTreeMap<&'static str, f32>,
    /// Distribution of every plastic weight after training.
    pub weight_histogram: Histogram,
    /// SHA-256 of the final weights.
    pub weights_sha256: String,
    /// Group firing rates over the last tenth of training, Hz.
    pub final_rates_hz: BTreeMap<&'static str, f32>,
    /// Whole experiment wall time, s.
    pub wall_s: f64,
    /// Training wall time, s.
    pub train_wall_s: f64,
    /// Simulated training seconds per wall second.
    pub realtime_factor: f64,
    /// The sampled time series.
    pub series: Series,
    /// The full configuration used.
    pub config: ExperimentConfig,
    /// The training asked for and the brain it started from (none: a run across hosts whose
    /// brain host's report predates the field).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub protocol: Option<Protocol>,
}

/// Builds the starting brain: loaded from a file or freshly wired from the seed.
pub fn initial_brain(cfg: &ExperimentConfig, opts: &ExperimentOptions) -> anyhow::Result<Brain> {
    if let Some(path) = &opts.load_brain {
        return Ok(BrainFile::load(path, cfg.brain.plasticity.w_max_mv)?.into_brain(cfg.brain, opts.seed)?);
    }
    let spec = match &opts.network {
        Some(path) => {
            let text =
                std::fs::read_to_string(path).with_context(|| format!("reading network file {}", path.display()))?;
            NetworkSpec::parse(&text).with_context(|| format!("network file {}", path.display()))?
        }
        None => NetworkSpec::default_spec(),
    };
    Ok(Brain::new(cfg.brain, &spec, opts.seed)?)
}

/// What [`run`] tells its caller as it goes.
#[derive(Debug, Clone, Copy)]
pub enum Event<'a> {
    /// A phase starts: what it does, and, for the training, how long it is in simulated s.
    Phase {
        /// What the phase does ("training", "evaluating the untrained brain", ...).
        name: &'a str,
        /// The training's length, s; `None` for an evaluation.
        train_s: Option<f64>,
    },
    /// The training's progress, about every simulated 10 s.
    Train(Progress),
    /// An evaluation's progress: trials done, of how many.
    Eval {
        /// Trials done.
        done: usize,
        /// Trials in all.
        trials: usize,
    },
}

/// Runs the experiment, telling `on` each phase and its progress.
pub fn run(
    cfg: &ExperimentConfig,
    opts: &ExperimentOptions,
    on: impl FnMut(Event<'_>),
) -> anyhow::Result<(ExperimentReport, Brain)> {
    run_traced(cfg, opts, on, None)
}

/// [`run`], every cycle of every phase handed to `trace` (`tct experiment --record`): the
/// training's in order as it goes, each evaluation trial whole when it ends. The result is
/// [`run`]'s.
pub fn run_traced(
    cfg: &ExperimentConfig,
    opts: &ExperimentOptions,
    mut on: impl FnMut(Event<'_>),
    trace: Option<TraceSink>,
) -> anyhow::Result<(ExperimentReport, Brain)> {
    cfg.validate()?;
    let start = Instant::now();
    let stop = opts.stop.as_deref();
    let stopped = || stop.is_some_and(|s| s.load(Ordering::Relaxed));
    let interrupted = |phase, rec: Option<&TrainRecord>, trained, brain: Option<&Brain>| Interrupted {
        phase,
        train_sim_s: rec.map_or(0.0, |r| r.sim_s),
        catches: rec.map_or(0, |r| r.catches.len() as u64),
        trained,
        brain: brain.map(|b| Box::new(b.clone())),
    };
    let protocol = Protocol::of(&opts.train, opts.load_brain.as_deref(), opts.network.as_deref())?;
    let mut brain = initial_brain(cfg, opts)?;
    let set = TrialSet::new(&cfg.world, opts.seed, opts.eval_trials);
    let evaluation = |name: &str, phase: Phase, brain: &Brain, on: &mut dyn FnMut(Event<'_>)| {
        on(Event::Phase { name, train_s: None });
        let progress = |done, trials| on(Event::Eval { done, trials });
        evaluate_traced(brain, cfg, &set, opts.threads, progress, trace.as_ref().map(|t| (t, phase)), stop)
    };
    const BEFORE: &str = "evaluating the untrained brain";
    let before = evaluation(BEFORE, Phase::EvalBefore, &brain, &mut on);
    if stopped() {
        return Err(interrupted(BEFORE, None, false, None).into());
    }
    let weights_before = pathway_map(&brain);
    on(Event::Phase { name: "training", train_s: Some(opts.train.train_s) });
    let mut world = ClosedLoop::new(cfg, opts.seed);
    world.tracer = trace.clone().map(|t| Tracer::new(t, Phase::Train, 0, opts.seed));
    let rec = train(&mut brain, &mut world, opts.train, stop, |p| on(Event::Train(p)));
    brain.set_plastic(false);
    if rec.stopped {
        return Err(interrupted("training", Some(&rec), false, Some(&brain)).into());
    }
    if let Some(path) = &opts.save_brain {
        brain_file(&brain, opts.seed, rec.sim_s, cfg).save(path)?;
    }
    const AFTER: &str = "evaluating the trained brain";
    let after = evaluation(AFTER, Phase::EvalAfter, &brain, &mut on);
    if stopped() {
        return Err(interrupted(AFTER, Some(&rec), true, None).into());
    }
    let mut control_brain = brain.clone();
    control_brain.shuffle_tcr_to_py(stream_seed(opts.seed, streams::CONTROL));
    const CONTROL: &str = "evaluating the direction control";
    let control = evaluation(CONTROL, Phase::EvalControl, &control_brain, &mut on);
    if stopped() {
        return Err(interrupted(CONTROL, Some(&rec), true, None).into());
    }
    let report = ExperimentReport::assemble(Parts {
        seed: opts.seed,
        cfg,
        rec,
        before,
        after,
        control,
        weights_before,
        brain: &brain,
        wall_s: start.elapsed().as_secs_f64(),
        protocol: Some(protocol),
    });
    Ok((report, brain))
}

/// What an experiment's report is made of (one process or the pipeline).
#[derive(Debug)]
pub struct Parts<'a> {
    /// Seed.
    pub seed: u64,
    /// Configuration.
    pub cfg: &'a ExperimentConfig,
    /// The training.
    pub rec: TrainRecord,
    /// Untrained evaluation.
    pub before: Evaluation,
    /// Trained evaluation.
    pub after: Evaluation,
    /// Direction control.
    pub control: Evaluation,
    /// Pathway weights before training.
    pub weights_before: BTreeMap<&'static str, f32>,
    /// The trained brain.
    pub brain: &'a Brain,
    /// Whole wall time, s.
    pub wall_s: f64,
    /// The training asked for and the brain it started from (none: a run across hosts whose
    /// brain host's report predates the field).
    pub protocol: Option<Protocol>,
}

impl ExperimentReport {
    /// Assembles the report and its derived figures.
    pub fn assemble(p: Parts<'_>) -> ExperimentReport {
        let Parts { seed, cfg, rec, before, after, control, weights_before, brain, wall_s, protocol } = p;
        ExperimentReport {
            seed,
            regime: cfg.regime.clone(),
            train_sim_s: rec.sim_s,
            catches_during_training: rec.catches.len() as u64,
            reduction: 1.0 - after.mean_s / before.mean_s,
            p_value: stats::paired_t_test_p(&before.times_s, &after.times_s),
            reduction_vs_control: 1.0 - after.mean_s / control.mean_s,
            p_value_vs_control: stats::paired_t_test_p(&control.times_s, &after.times_s),
            before,
            after,
            control,
            weights_before_mv: weights_before,
            weights_mv: pathway_map(brain),
            weight_histogram: tct_brain::series::weight_histogram(brain),
            weights_sha256: brain.weights_sha256(),
            final_rates_hz: final_rates(&rec),
            wall_s,
            train_wall_s: rec.wall_s,
            realtime_factor: if rec.wall_s > 0.0 { rec.sim_s / rec.wall_s } else { 0.0 },
            series: Series {
                catches: rec.catches,
                pathways: pathway_names(),
                groups: tct_interfaces::GROUPS.iter().map(|g| g.name()).collect(),
                samples: rec.samples,
            },
            config: cfg.clone(),
            protocol,
        }
    }
}

fn pathway_map(brain: &Brain) -> BTreeMap<&'static str, f32> {
    pathway_names().into_iter().zip(brain.pathway_weights()).collect()
}

fn final_rates(rec: &TrainRecord) -> BTreeMap<&'static str, f32> {
    let n = rec.samples.len();
    let tail = &rec.samples[n - (n / 10).max(1).min(n)..];
    tct_interfaces::GROUPS
        .iter()
        .enumerate()
        .map(|(i, g)| (g.name(), tail.iter().map(|s| s.rates_hz[i]).sum::<f32>() / tail.len().max(1) as f32))
        .collect()
}
