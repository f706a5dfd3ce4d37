//! `tct experiment`: the whole experiment in one process (`tct_experiment`).

use super::common::ConfigArgs;
use crate::output::{self, Extent, JsonOut, Progress};
use crate::record::in_process::{self, Collector};
use crate::record::{RecordOptions, RecordReport, Recorder};
use crate::runs::{RunDir, SaveArgs};
use anyhow::{Context, bail};
use clap::Args;
use std::path::PathBuf;
use std::time::Duration;
use tct_experiment::experiment::{self, DEFAULT_EVAL_TRIALS, DEFAULT_TRAIN_S, Event, ExperimentOptions};
use tct_experiment::report;
use tct_experiment::training::TrainOptions;
use tct_interfaces::defaults;

/// The options of `tct experiment`.
#[derive(Debug, Args)]
pub struct ExperimentArgs {
    /// Seed of every random draw (wiring, babbling, sensors, placements).
    #[arg(long, default_value_t = defaults::SEED)]
    seed: u64,
    /// Simulated training time, s.
    #[arg(long, default_value_t = DEFAULT_TRAIN_S)]
    train_s: f64,
    /// Stop training early after this many catches (the paper's Fig. 2 stops at 100).
    #[arg(long)]
    until_catches: Option<u64>,
    /// Evaluation trials per condition (the same start positions before and after).
    #[arg(long, default_value_t = DEFAULT_EVAL_TRIALS)]
    eval_trials: usize,
    /// Write the full report as JSON here.
    #[arg(long, value_name = "PATH")]
    json: Option<PathBuf>,
    /// Save the trained brain here.
    #[arg(long, value_name = "PATH")]
    save_brain: Option<PathBuf>,
    /// Start from a saved brain instead of a freshly wired one.
    #[arg(long, value_name = "PATH")]
    load_brain: Option<PathBuf>,
    /// The configuration.
    #[command(flatten)]
    config: ConfigArgs,
    /// Where the run's results are kept.
    #[command(flatten)]
    save: SaveArgs,
    /// Print the configuration that would be used, as TOML, and exit.
    #[arg(long)]
    print_config: bool,
    /// Network description (groups and projections) instead of the shipped Table III file.
    #[arg(long, value_name = "PATH")]
    network: Option<PathBuf>,
    /// Sampling period of the training time series in the JSON, s.
    #[arg(long, default_value_t = defaults::SAMPLE_EVERY_S)]
    sample_every_s: f64,
    /// Threads for evaluation (default: all cores). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// No progress on stderr (a bar on a terminal, otherwise a line every --progress-every-s).
    #[arg(long, short)]
    quiet: bool,
    /// Where stderr is not a terminal (a file, a pipe): a progress line this often, s.
    #[arg(long, default_value_t = defaults::PROGRESS_EVERY_S, value_name = "S")]
    progress_every_s: f64,
    /// Record every cycle into this MCAP file, on the channels of a `tct launch --record`
    /// recording (robot_state, sensor_frame, reward, spikes, motor: the statistics channels are
    /// the pipeline processes'), message times the simulated time. Refused if the file exists.
    /// Nothing is lost: the experiment waits for the writer.
    #[arg(long, value_name = "FILE.mcap")]
    record: Option<PathBuf>,
    /// With --record: which channels, `all` or keys separated by commas.
    #[arg(long, default_value = "all", requires = "record", value_name = "LIST")]
    record_topics: String,
    /// With --record: only every Nth cycle. For long trainings.
    #[arg(long, default_value_t = 1, requires = "record", value_name = "N",
          value_parser = clap::value_parser!(u64).range(1..))]
    record_every: u64,
}

/// Creates the recording of `--record` and what feeds it.
fn start_recording(
    path: &std::path::Path,
    topics: &str,
    every: u64,
    cfg: &tct_experiment::config::ExperimentConfig,
    seed: u64,
    train_s: f64,
    eval_trials: usize,
) -> anyhow::Result<(Recorder, Collector)> {
    let channels = crate::record::channels::parse_topics(topics)?;
    let chain = in_process::channels();
    let channels: Vec<usize> = if topics.trim() == "all" { chain.clone() } else { channels };
    if let Some(&c) = channels.iter().find(|c| !chain.contains(c)) {
        bail!(
            "--record-topics: {} is a statistic of the pipeline's processes; the in-process experiment has {}",
            crate::record::CHANNELS[c].spec.key,
            chain.iter().map(|&i| crate::record::CHANNELS[i].spec.key).collect::<Vec<_>>().join(", ")
        );
    }
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty())
        && !dir.is_dir()
    {
        bail!("--record {}: the directory {} does not exist", path.display(), dir.display());
    }
    let run = std::collections::BTreeMap::from([
        ("command".to_string(), std::env::args().collect::<Vec<_>>().join(" ")),
        ("version".to_string(), env!("CARGO_PKG_VERSION").to_string()),
        ("clock".to_string(), "in-process".to_string()),
        ("seed".to_string(), seed.to_string()),
        ("train_s".to_string(), train_s.to_string()),
        ("eval_trials".to_string(), eval_trials.to_string()),
        ("record_every".to_string(), every.to_string()),
    ]);
    let (rec, tx) = Recorder::start_direct(RecordOptions {
        path: path.to_path_buf(),
        channels: channels.clone(),
        every,
        lockstep: true,
        prefix: String::new(),
        run,
        config_toml: cfg.to_toml()?,
    })?;
    Ok((rec, Collector::new(tx, &channels, every)))
}

/// Runs `tct experiment`.
pub fn run(a: ExperimentArgs) -> anyhow::Result<()> {
    let cfg = a.config.load()?;
    if a.print_config {
        print!("{}", cfg.to_toml()?);
        return Ok(());
    }
    if !(a.train_s >= 0.0 && a.train_s.is_finite()) {
        bail!("--train-s must be >= 0");
    }
    if a.eval_trials == 0 {
        bail!("--eval-trials must be at least 1");
    }
    if !(a.sample_every_s > 0.0) {
        bail!("--sample-every-s must be > 0");
    }
    if !(a.progress_every_s > 0.0 && a.progress_every_s.is_finite()) {
        bail!("--progress-every-s must be > 0");
    }
    let json = JsonOut::check(a.json, "--json")?;
    if let Some(p) = &a.save_brain {
        output::check_writable(p, "--save-brain")?;
    }
    let record = match &a.record {
        Some(path) => {
            Some(start_recording(path, &a.record_topics, a.record_every, &cfg, a.seed, a.train_s, a.eval_trials)?)
        }
        None => None,
    };
    let dir = a.save.create("experiment", a.seed)?;
    if let Some(d) = &dir {
        let path = d.file(RunDir::CONFIG);
        std::fs::write(&path, cfg.to_toml()?).with_context(|| format!("writing {}", path.display()))?;
    }
    let opts = ExperimentOptions {
        seed: a.seed,
        train: TrainOptions { train_s: a.train_s, until_catches: a.until_catches, sample_every_s: a.sample_every_s },
        eval_trials: a.eval_trials,
        threads: a.threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())),
        load_brain: a.load_brain,
        // The run directory's brain, copied to --save-brain at the end.
        save_brain: dir.as_ref().map(|d| d.file(RunDir::BRAIN)).or(a.save_brain.clone()),
        network: a.network,
    };
    let mut progress = Progress::new(a.quiet, Duration::from_secs_f64(a.progress_every_s));
    let sink = record.as_ref().map(|(_, c)| c.sink());
    let run = experiment::run_traced(
        &cfg,
        &opts,
        |e| match e {
            Event::Phase { name, train_s } => {
                progress.phase(name, train_s.map_or(Extent::Trials(opts.eval_trials), Extent::SimS))
            }
            Event::Train(p) => {
                let rtf = if p.wall_s > 0.0 { p.sim_s / p.wall_s } else { 0.0 };
                progress.update(p.sim_s, &format!("{} catches, {rtf:.0}x real time", p.catches));
            }
            Event::Eval { done, .. } => progress.update(done as f64, ""),
        },
        sink,
    );
    progress.finish();
    // The recording ends with the report, or where the run failed.
    let recorded = match record {
        Some((mut rec, collector)) => {
            let (decimated, lost) = collector.finish();
            let counts = rec.stop()?;
            let json = serde_json::to_vec_pretty(&run.as_ref().ok().map(|(r, _)| r))?;
            let counts = RecordReport { decimated, dropped_write_failed: counts.dropped_write_failed + lost, ..counts };
            let bytes = rec.finish(&counts, &json)?;
            Some(RecordReport { bytes, ..counts })
        }
        None => None,
    };
    let (report, _) = match run {
        Ok(r) => r,
        Err(e) => {
            if let Some(d) = dir {
                d.abandon(&e);
            }
            return Err(e);
        }
    };
    json.write(&report)?;
    print!("{}", report::table(&report));
    if let Some(r) = &recorded {
        println!("{}", r.line());
    }
    if let Some(d) = &dir {
        output::write_json(&d.file(RunDir::REPORT), &report)?;
        if let Some(dest) = &a.save_brain {
            output::copy_file(&d.file(RunDir::BRAIN), dest).context("saving the brain (--save-brain)")?;
        }
        d.finish("finished", &report::headline(&report))?;
    }
    Ok(())
}
