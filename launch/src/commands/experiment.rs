//! `tct experiment`: the whole experiment in one process (`tct_experiment`).

use super::common::ConfigArgs;
use crate::output::{self, Extent, JsonOut, Progress};
use crate::record::in_process::{self, Collector};
use crate::record::{RecordOptions, RecordReport, Recorder};
use crate::runs::{RunDir, SaveArgs};
use anyhow::{Context, bail};
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;
use tct_experiment::experiment::{self, DEFAULT_EVAL_TRIALS, DEFAULT_TRAIN_S, Event, ExperimentOptions, Interrupted};
use tct_experiment::report;
use tct_experiment::training::{Progress as TrainProgress, TrainOptions};
use tct_interfaces::defaults;

/// The options of `tct experiment`.
#[derive(Debug, Args)]
pub struct ExperimentArgs {
    /// Seed of every random draw (wiring, babbling, sensors, placements).
    #[arg(long, default_value_t = defaults::SEED)]
    pub(super) seed: u64,
    /// Several seeds instead of one, each a whole experiment, on --jobs threads: a list such as
    /// `1-10` or `1,3,5` or `101-105,120`. Prints the `tct summary` table of them at the end,
    /// each seed's result as it finishes. Each seed has its own run directory (with --run-dir
    /// DIR: DIR/seed<S>); --json and --save-brain need `{seed}` in their paths. Results equal
    /// the same seeds run one by one.
    #[arg(long, value_name = "LIST", conflicts_with_all = ["seed", "record"], value_parser = super::seeds::parse_list)]
    pub(super) seeds: Option<super::seeds::SeedList>,
    /// With --seeds: how many seeds run at once, one core each (default: one per core, at most
    /// one per seed). Evaluation then uses cores / jobs threads per seed unless --threads.
    #[arg(long, requires = "seeds", value_parser = clap::value_parser!(u64).range(1..=256))]
    pub(super) jobs: Option<u64>,
    /// Simulated training time, s.
    #[arg(long, default_value_t = DEFAULT_TRAIN_S)]
    pub(super) train_s: f64,
    /// Stop training early after this many catches (the paper's Fig. 2 stops at 100).
    #[arg(long)]
    pub(super) until_catches: Option<u64>,
    /// Evaluation trials per condition (the same start positions before and after).
    #[arg(long, default_value_t = DEFAULT_EVAL_TRIALS)]
    pub(super) eval_trials: usize,
    /// Write the full report as JSON here.
    #[arg(long, value_name = "PATH")]
    pub(super) json: Option<PathBuf>,
    /// Save the trained brain here.
    #[arg(long, value_name = "PATH")]
    pub(super) save_brain: Option<PathBuf>,
    /// Start from a saved brain instead of a freshly wired one.
    #[arg(long, value_name = "PATH")]
    pub(super) load_brain: Option<PathBuf>,
    /// The configuration.
    #[command(flatten)]
    pub(super) config: ConfigArgs,
    /// Where the run's results are kept.
    #[command(flatten)]
    pub(super) save: SaveArgs,
    /// Print the configuration that would be used, as TOML, and exit.
    #[arg(long)]
    pub(super) print_config: bool,
    /// Network description (groups and projections) instead of the shipped Table III file.
    #[arg(long, value_name = "PATH")]
    pub(super) network: Option<PathBuf>,
    /// Sampling period of the training time series in the JSON, s.
    #[arg(long, default_value_t = defaults::SAMPLE_EVERY_S)]
    pub(super) sample_every_s: f64,
    /// Threads for evaluation (default: all cores). Results do not depend on it.
    #[arg(long)]
    pub(super) threads: Option<usize>,
    /// No progress on stderr (a bar on a terminal, otherwise a line every --progress-every-s).
    #[arg(long, short)]
    pub(super) quiet: bool,
    /// Where stderr is not a terminal (a file, a pipe): a progress line this often, s.
    #[arg(long, default_value_t = defaults::PROGRESS_EVERY_S, value_name = "S")]
    pub(super) progress_every_s: f64,
    /// Record every cycle into this MCAP file, on the channels of a `tct launch --record`
    /// recording (robot_state, sensor_frame, reward, spikes, motor: the statistics channels are
    /// the pipeline processes'), message times the simulated time. Refused if the file exists.
    /// Nothing is lost: the experiment waits for the writer.
    #[arg(long, value_name = "FILE.mcap")]
    pub(super) record: Option<PathBuf>,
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
        ("clock".to_string(), crate::record::read::IN_PROCESS_CLOCK.to_string()),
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

/// The exit code of a run stopped by SIGINT or SIGTERM (128 + SIGINT, as a shell reports it).
pub(super) const INTERRUPTED: u8 = 130;

/// SIGINT and SIGTERM set the returned flag, which stops the experiment after the cycle or
/// trial in progress; a second one while the flag is set quits at once (exit 130, the run lost).
pub(super) fn stop_on_signals() -> anyhow::Result<Arc<AtomicBool>> {
    let flag = Arc::new(AtomicBool::new(false));
    for s in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        // Registered first, so it sees the flag as the previous signal left it.
        signal_hook::flag::register_conditional_shutdown(s, i32::from(INTERRUPTED), Arc::clone(&flag))
            .context("installing the SIGINT/SIGTERM handlers")?;
        signal_hook::flag::register(s, Arc::clone(&flag)).context("installing the SIGINT/SIGTERM handlers")?;
    }
    Ok(flag)
}

/// Keeps what an interrupted run leaves: the part-trained brain as the run directory's
/// `brain.partial.tctbrain`, and the run's index saying how it ended. Returns what to say.
pub(super) fn keep_interrupted(
    i: &Interrupted,
    dir: Option<&RunDir>,
    save_brain: Option<&std::path::Path>,
    seed: u64,
    cfg: &tct_experiment::config::ExperimentConfig,
) -> anyhow::Result<String> {
    let brain = match (&i.brain, dir) {
        (Some(b), Some(d)) => {
            let path = d.file(RunDir::PARTIAL_BRAIN);
            experiment::brain_file(b, seed, i.train_sim_s, cfg).save(&path)?;
            format!("the part-trained brain is {} (--load-brain starts from it)", path.display())
        }
        (Some(_), None) => "the part-trained brain is not kept (--no-save)".to_string(),
        (None, _) if i.trained => match dir.map(|d| d.file(RunDir::BRAIN)).or(save_brain.map(PathBuf::from)) {
            Some(p) => format!("the training had ended: the trained brain is {}, not evaluated", p.display()),
            None => "the training had ended; its brain is not kept (--no-save)".to_string(),
        },
        (None, _) => "nothing trained yet".to_string(),
    };
    let mut line = format!("{i}: no report; {brain}");
    if let Some(d) = dir {
        let result = format!("{i}");
        line = format!("{line}\n{}", d.close("interrupted", &result)?);
    }
    Ok(line)
}

/// Runs `tct experiment`.
pub fn run(a: ExperimentArgs) -> anyhow::Result<ExitCode> {
    let cfg = a.config.load()?;
    if a.print_config {
        print!("{}", cfg.to_toml()?);
        return Ok(ExitCode::SUCCESS);
    }
    let max = tct_interfaces::defaults::MAX_RUN_S;
    if !(0.0..=max).contains(&a.train_s) {
        bail!("--train-s must be in [0, {max:e}] s, got {}", a.train_s);
    }
    let most = tct_interfaces::defaults::MAX_EVAL_TRIALS;
    if !(1..=most).contains(&a.eval_trials) {
        bail!("--eval-trials must be in [1, {most}], got {}", a.eval_trials);
    }
    if a.until_catches == Some(0) {
        bail!("--until-catches must be at least 1 (--train-s 0 evaluates without training)");
    }
    if !(a.sample_every_s > 0.0 && a.sample_every_s <= max) {
        bail!("--sample-every-s must be in (0, {max:e}] s, got {}", a.sample_every_s);
    }
    if !(a.progress_every_s > 0.0 && a.progress_every_s <= max) {
        bail!("--progress-every-s must be in (0, {max:e}] s, got {}", a.progress_every_s);
    }
    if a.threads == Some(0) {
        bail!("--threads must be at least 1");
    }
    if let Some(seeds) = &a.seeds {
        return super::seeds::run(&a, &cfg, &seeds.0);
    }
    let stop = stop_on_signals()?;
    output::distinct_io(
        &[("--json", a.json.as_deref()), ("--save-brain", a.save_brain.as_deref()), ("--record", a.record.as_deref())],
        &[
            ("--load-brain", a.load_brain.as_deref()),
            ("--config", a.config.config.as_deref()),
            ("--network", a.network.as_deref()),
        ],
    )?;
    let json = JsonOut::check(a.json.clone(), "--json")?;
    if let Some(p) = &a.save_brain {
        output::check_writable(p, "--save-brain")?;
    }
    let dir = start_dir(&a.save, a.seed, &cfg)?;
    // After the run directory: a directory that cannot be made leaves no recording file behind.
    let record = match &a.record {
        Some(path) => {
            match start_recording(path, &a.record_topics, a.record_every, &cfg, a.seed, a.train_s, a.eval_trials) {
                Ok(r) => Some(r),
                Err(e) => {
                    if let Some(d) = dir {
                        d.abandon(&e);
                    }
                    return Err(e);
                }
            }
        }
        None => None,
    };
    let threads = a.threads.unwrap_or_else(crate::cores);
    let opts = options(&a, a.seed, threads, dir.as_ref(), a.save_brain.as_deref(), Some(&stop));
    let mut progress = Progress::new(a.quiet, Duration::from_secs_f64(a.progress_every_s));
    let sink = record.as_ref().map(|(_, c)| c.sink());
    let run = experiment::run_traced(
        &cfg,
        &opts,
        |e| show(&mut progress, &e, opts.eval_trials, opts.train.until_catches),
        sink,
    );
    if run.as_ref().is_err_and(|e| e.is::<Interrupted>()) {
        progress.cut_short();
    }
    progress.finish();
    // The recording ends with the report, or where the run failed.
    // A recording that failed (the disk full) costs the recording only: the run's results are
    // kept, and the command exits 1 after them.
    let mut record_failed = None;
    let recorded = match record {
        Some((mut rec, collector)) => {
            let (decimated, lost) = collector.finish();
            let path = a.record.clone().unwrap_or_default();
            let finished = rec.stop().and_then(|counts| {
                let json = serde_json::to_vec_pretty(&run.as_ref().ok().map(|(r, _)| r))?;
                let counts =
                    RecordReport { decimated, dropped_write_failed: counts.dropped_write_failed + lost, ..counts };
                let bytes = rec.finish(&counts, &json)?;
                Ok(RecordReport { bytes, ..counts })
            });
            match finished {
                Ok(r) => {
                    if let Some(e) = &r.error {
                        record_failed = Some(format!("the recording {} failed: {e}", path.display()));
                    }
                    Some(r)
                }
                Err(e) => {
                    record_failed = Some(format!("the recording {} failed: {e:#}", path.display()));
                    None
                }
            }
        }
        None => None,
    };
    if let Some(e) = &record_failed {
        eprintln!("warning: {e}");
    }
    let (report, _) = match run {
        Ok(r) => r,
        Err(e) => {
            if let Some(i) = e.downcast_ref::<Interrupted>() {
                if let Some(r) = &recorded {
                    eprintln!("{}", r.line());
                }
                eprintln!("{}", keep_interrupted(i, dir.as_ref(), a.save_brain.as_deref(), a.seed, &cfg)?);
                return Ok(ExitCode::from(INTERRUPTED));
            }
            if let Some(d) = dir {
                d.abandon(&e);
            }
            return Err(e);
        }
    };
    // Kept before anything is printed: a closed stdout (`| head`) costs the printing only.
    let kept = keep(&report, dir.as_ref(), &json, a.save_brain.as_deref())?;
    print!("{}", report::table(&report));
    if let Some(r) = &recorded {
        println!("{}", r.line());
    }
    if let Some(line) = kept {
        println!("{line}");
    }
    if let Some(e) = record_failed {
        eprintln!("error: {e}; the run's results are kept");
        return Ok(ExitCode::FAILURE);
    }
    Ok(ExitCode::SUCCESS)
}

/// A run's directory (none with --no-save), made now, with the configuration in it.
pub(super) fn start_dir(
    save: &SaveArgs,
    seed: u64,
    cfg: &tct_experiment::config::ExperimentConfig,
) -> anyhow::Result<Option<RunDir>> {
    let dir = save.create("experiment", seed)?;
    if let Some(d) = &dir {
        let path = d.file(RunDir::CONFIG);
        std::fs::write(&path, cfg.to_toml()?).with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(dir)
}

/// The experiment's options for `seed`: the trained brain goes to the run directory (copied to
/// `save_brain` at the end), or to `save_brain` without one.
pub(super) fn options(
    a: &ExperimentArgs,
    seed: u64,
    threads: usize,
    dir: Option<&RunDir>,
    save_brain: Option<&std::path::Path>,
    stop: Option<&Arc<AtomicBool>>,
) -> ExperimentOptions {
    ExperimentOptions {
        seed,
        train: TrainOptions { train_s: a.train_s, until_catches: a.until_catches, sample_every_s: a.sample_every_s },
        eval_trials: a.eval_trials,
        threads,
        load_brain: a.load_brain.clone(),
        save_brain: dir.map(|d| d.file(RunDir::BRAIN)).or(save_brain.map(PathBuf::from)),
        network: a.network.clone(),
        stop: stop.cloned(),
    }
}

/// The progress of one run's event (`until`: its `--until-catches`).
fn show(progress: &mut Progress, e: &Event<'_>, eval_trials: usize, until: Option<u64>) {
    match e {
        Event::Phase { name, train_s: Some(train_s) } => progress.phase(name, training_extent(*train_s, until)),
        Event::Phase { name, train_s: None } => progress.phase(name, Extent::Trials(eval_trials)),
        Event::Train(p) => {
            let rtf = if p.wall_s > 0.0 { p.sim_s / p.wall_s } else { 0.0 };
            let what = match until {
                None => format!("{} catches, {rtf:.0}x real time", p.catches),
                Some(_) => format!("{:.0} of at most {:.0} s simulated, {rtf:.0}x real time", p.sim_s, p.train_s),
            };
            progress.update(training_done(p, until), &what);
        }
        Event::Eval { done, .. } => progress.update(*done as f64, ""),
    }
}

/// How long a training is: `train_s` simulated seconds, or with `--until-catches N` N catches.
pub(super) fn training_extent(train_s: f64, until: Option<u64>) -> Extent {
    until.map_or(Extent::SimS(train_s), Extent::Catches)
}

/// How far a training is in the unit of [`training_extent`]: with `--until-catches` its
/// catches (a training that `--train-s` ends first ends short of them, as the bar says).
pub(super) fn training_done(p: &TrainProgress, until: Option<u64>) -> f64 {
    match until {
        None => p.sim_s,
        Some(n) => (p.catches as f64).min(n as f64),
    }
}

/// Keeps a finished run's results: the JSON report, and in the run directory the report and
/// the index saying it finished (the trained brain copied to `save_brain`). Returns the line
/// saying where the run is kept.
pub(super) fn keep(
    report: &experiment::ExperimentReport,
    dir: Option<&RunDir>,
    json: &JsonOut,
    save_brain: Option<&std::path::Path>,
) -> anyhow::Result<Option<String>> {
    let Some(d) = dir else {
        json.write(report)?;
        return Ok(None);
    };
    // The run directory's report first: an output elsewhere that cannot be written (its
    // directory removed, the disk full) leaves the run kept, its index saying what is missing.
    let headline = report::headline(report);
    let failed = |e: anyhow::Error, what: &str| {
        let _ = d.close("failed", &format!("{headline}; {what} ({e:#})"));
        Err(e.context(format!("the run is kept in {}", d.path.display())))
    };
    if let Err(e) = output::write_json(&d.file(RunDir::REPORT), report) {
        return failed(e, "its report.json could not be written");
    }
    if let Err(e) = json.write(report) {
        return failed(e, "the --json report could not be written; it is report.json here");
    }
    if let Some(dest) = save_brain
        && let Err(e) = output::copy_file(&d.file(RunDir::BRAIN), dest).context("saving the brain (--save-brain)")
    {
        return failed(e, "the brain was not saved to --save-brain; it is kept here");
    }
    Ok(Some(d.close("finished", &headline)?))
}
