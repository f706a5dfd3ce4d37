//! The command line of `tct`.

use crate::config::{ExperimentConfig, Regime};
use crate::experiment::{self, ExperimentOptions};
use crate::report;
use crate::training::TrainOptions;
use anyhow::{Context, bail};
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::Write;
use std::path::{Path, PathBuf};
use tct_brain::{IzhikevichParams, NeuronType};

/// The TCT robot pipeline: a spiking thalamo-cortico-thalamic brain that learns to catch a
/// target by dopamine-modulated STDP.
#[derive(Debug, Parser)]
#[command(name = "tct", version)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Evaluate the untrained brain, train it in the linear world, evaluate it again and
    /// evaluate a direction control, in one process; print a table beside the paper's figures.
    Experiment(ExperimentArgs),
    /// Simulate one Izhikevich neuron at a constant current with the brain's own integration
    /// code; print its spike times in ms, one per line.
    Neuron(NeuronArgs),
    /// Print one Markdown table over several `experiment --json` reports (e.g. ten seeds).
    Summary(SummaryArgs),
}

#[derive(Debug, Args)]
struct SummaryArgs {
    /// The JSON reports.
    #[arg(required = true)]
    files: Vec<PathBuf>,
}

#[derive(Debug, Args)]
struct ExperimentArgs {
    /// Seed of every random draw (wiring, babbling, sensors, placements).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Simulated training time, s.
    #[arg(long, default_value_t = 12_000.0)]
    train_s: f64,
    /// Stop training early after this many catches (the paper's Fig. 2 stops at 100).
    #[arg(long)]
    until_catches: Option<u64>,
    /// Evaluation trials per condition (the same start positions before and after).
    #[arg(long, default_value_t = 50)]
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
    /// Parameter regime to start from.
    #[arg(long, value_enum, default_value = "tuned")]
    regime: Regime,
    /// Read the whole configuration from this TOML file (see --print-config) instead.
    #[arg(long, value_name = "PATH", conflicts_with = "regime")]
    config: Option<PathBuf>,
    /// Print the configuration that would be used, as TOML, and exit.
    #[arg(long)]
    print_config: bool,
    /// Network description (groups and projections) instead of the shipped Table III file.
    #[arg(long, value_name = "PATH")]
    network: Option<PathBuf>,
    /// Sampling period of the training time series in the JSON, s.
    #[arg(long, default_value_t = 10.0)]
    sample_every_s: f64,
    /// Threads for evaluation (default: all cores). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// No progress bar.
    #[arg(long, short)]
    quiet: bool,
}

#[derive(Debug, Args)]
struct NeuronArgs {
    /// Izhikevich (2003) type: RS, IB, CH, FS, LTS, TC, RZ.
    #[arg(long = "type", value_name = "TYPE", default_value = "RS")]
    kind: String,
    /// Constant input current.
    #[arg(long, default_value_t = 10.0, allow_negative_numbers = true)]
    current: f32,
    /// Simulated time, ms.
    #[arg(long, default_value_t = 1000.0)]
    ms: f64,
    /// Override a.
    #[arg(long)]
    a: Option<f32>,
    /// Override b.
    #[arg(long)]
    b: Option<f32>,
    /// Override c, mV.
    #[arg(long, allow_negative_numbers = true)]
    c: Option<f32>,
    /// Override d.
    #[arg(long)]
    d: Option<f32>,
}

/// Runs the command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Experiment(a) => experiment_cmd(a),
        Command::Neuron(a) => neuron_cmd(a),
        Command::Summary(a) => {
            print!("{}", crate::summary::table(&a.files)?);
            Ok(())
        }
    }
}

fn load_config(a: &ExperimentArgs) -> anyhow::Result<ExperimentConfig> {
    let cfg = match &a.config {
        Some(path) => {
            let text = std::fs::read_to_string(path).with_context(|| format!("reading config {}", path.display()))?;
            toml::from_str(&text).with_context(|| format!("config {}", path.display()))?
        }
        None => a.regime.config(),
    };
    cfg.validate()?;
    Ok(cfg)
}

/// The configuration as TOML, with `f32` values written in their shortest form (`0.8`, not
/// `0.800000011920929`).
pub fn config_toml(cfg: &ExperimentConfig) -> anyhow::Result<String> {
    fn tidy(v: &mut toml::Value) {
        match v {
            toml::Value::Float(f) => {
                if let Ok(short) = (*f as f32).to_string().parse::<f64>() {
                    *f = short;
                }
            }
            toml::Value::Table(t) => t.iter_mut().for_each(|(_, v)| tidy(v)),
            toml::Value::Array(a) => a.iter_mut().for_each(tidy),
            _ => {}
        }
    }
    let mut v = toml::Value::try_from(cfg)?;
    tidy(&mut v);
    Ok(toml::to_string(&v)?)
}

/// Fails early, before hours of training, if an output cannot be written.
fn check_writable(path: &Path, what: &str) -> anyhow::Result<()> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if !dir.is_dir() {
        bail!("{what} {}: directory {} does not exist", path.display(), dir.display());
    }
    if path.is_dir() {
        bail!("{what} {} is a directory", path.display());
    }
    Ok(())
}

fn experiment_cmd(a: ExperimentArgs) -> anyhow::Result<()> {
    let cfg = load_config(&a)?;
    if a.print_config {
        print!("{}", config_toml(&cfg)?);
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
    for (p, what) in [(&a.json, "--json"), (&a.save_brain, "--save-brain")] {
        if let Some(p) = p {
            check_writable(p, what)?;
        }
    }
    let opts = ExperimentOptions {
        seed: a.seed,
        train: TrainOptions { train_s: a.train_s, until_catches: a.until_catches, sample_every_s: a.sample_every_s },
        eval_trials: a.eval_trials,
        threads: a.threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())),
        load_brain: a.load_brain.clone(),
        save_brain: a.save_brain.clone(),
        network: a.network.clone(),
    };
    let bar = if a.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::with_draw_target(Some(a.train_s.round() as u64), ProgressDrawTarget::stderr())
    };
    bar.set_style(
        ProgressStyle::with_template("{spinner} {prefix} [{bar:30}] {pos}/{len} sim s  {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let (report, _) = experiment::run(
        &cfg,
        &opts,
        |p| {
            bar.set_position(p.sim_s.round() as u64);
            let rtf = if p.wall_s > 0.0 { p.sim_s / p.wall_s } else { 0.0 };
            bar.set_message(format!("{} catches  {rtf:.0}x real time", p.catches));
        },
        |phase| {
            bar.set_prefix(phase.to_string());
            if !a.quiet && !bar.is_hidden() {
                bar.tick();
            } else if !a.quiet {
                eprintln!("{phase}...");
            }
        },
    )?;
    bar.finish_and_clear();
    if let Some(path) = &a.json {
        let mut f = std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
        serde_json::to_writer_pretty(&mut f, &report)?;
        writeln!(f)?;
    }
    print!("{}", report::table(&report));
    Ok(())
}

fn neuron_cmd(a: NeuronArgs) -> anyhow::Result<()> {
    let Some(kind) = NeuronType::from_name(&a.kind) else {
        let names: Vec<_> = NeuronType::ALL.iter().map(|t| t.name()).collect();
        bail!("unknown neuron type {:?}; one of {}", a.kind, names.join(", "));
    };
    if !(a.ms > 0.0 && a.ms <= 1e7) {
        bail!("--ms must be in (0, 1e7]");
    }
    let base = kind.params();
    let p = IzhikevichParams {
        a: a.a.unwrap_or(base.a),
        b: a.b.unwrap_or(base.b),
        c: a.c.unwrap_or(base.c),
        d: a.d.unwrap_or(base.d),
    };
    if ![p.a, p.b, p.c, p.d, a.current].iter().all(|x| x.is_finite()) {
        bail!("parameters and current must be finite");
    }
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    for t in tct_brain::neuron::spike_times(&p, a.current, a.ms, tct_interfaces::DT_MS) {
        writeln!(out, "{t}")?;
    }
    out.flush()?;
    Ok(())
}
