//! `tct bench`: `latency` (the raw iceoryx2 ping-pong beside the pipeline on one host,
//! [`crate::bench`]) and `cross-host` (the hops between hosts beside a raw zenoh ping-pong,
//! [`crate::bench_cross`]).

use super::common::BridgeArgs;
use crate::output::JsonOut;
use crate::pipeline::LaunchOptions;
use anyhow::bail;
use clap::{Args, Subcommand};
use std::path::PathBuf;
use tct_experiment::config::Regime;
use tct_interfaces::defaults;

/// The benchmarks.
#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// Raw iceoryx2 ping-pong between two processes (the baseline), then the pipeline in
    /// wall-clock mode; prints both and their ratio.
    Latency(LatencyArgs),
    /// The gateway's half of a graph across hosts on the wall clock: the hops that cross hosts
    /// next to a raw zenoh ping-pong between the bridges over the same link, in the same run,
    /// and the deadline report. Start the other half with `tct launch GRAPH --host NAME
    /// --clock wall`.
    CrossHost(Box<CrossHostArgs>),
    /// The other side of the ping-pong (started by `bench latency`).
    #[command(hide = true)]
    Pong {
        /// iceoryx2 prefix.
        #[arg(long)]
        prefix: String,
        /// Spin instead of blocking.
        #[arg(long)]
        spin: bool,
        /// SCHED_FIFO priority (0: normal).
        #[arg(long, default_value_t = 0)]
        rt_priority: u8,
    },
    /// One table of several `bench latency --json` results side by side (what
    /// launch/realtime_bench.sh prints).
    Table {
        /// The JSON files, one row each, in order, each named by its file name (without `.json`).
        #[arg(required = true)]
        files: Vec<PathBuf>,
    },
    /// A CPU hog for `bench latency --load` (spins until killed or its parent dies).
    #[command(hide = true)]
    Hog,
}

/// The options of `tct bench latency`.
#[derive(Debug, Args)]
pub struct LatencyArgs {
    /// Ping-pong samples.
    #[arg(long, default_value_t = 1000)]
    samples: usize,
    /// Period between pings, ms (16: the sensor cycle).
    #[arg(long, default_value_t = 16.0)]
    period_ms: f64,
    /// Length of the wall-clock pipeline run, s.
    #[arg(long, default_value_t = 30.0)]
    duration_s: f64,
    /// Brain for the pipeline run (default: a freshly wired one).
    #[arg(long, value_name = "PATH")]
    load_brain: Option<PathBuf>,
    /// Seed of the pipeline run.
    #[arg(long, default_value_t = defaults::SEED)]
    seed: u64,
    /// Base of the iceoryx2 prefixes of the two parts.
    #[arg(long, default_value = "tctbench_")]
    prefix: String,
    /// Spin instead of blocking, in both parts.
    #[arg(long)]
    spin: bool,
    /// Pipeline processes wake this long before their next input is due, µs (0: always block;
    /// at most one 16 ms cycle).
    #[arg(long, default_value_t = defaults::WALL_PREWAKE_US,
          value_parser = clap::value_parser!(u64).range(0..=defaults::MAX_PREWAKE_US))]
    prewake_us: u64,
    /// Every part under SCHED_FIFO as `tct launch --realtime` runs it (the baselines at the
    /// gateway's priority); refused where the machine does not permit it.
    #[arg(long, conflicts_with = "spin")]
    realtime: bool,
    /// Start a CPU hog at normal priority on every core for the whole benchmark.
    #[arg(long)]
    load: bool,
    /// Keep every core from going idle for the whole benchmark, as `tct launch
    /// --keep-cores-awake` does.
    #[arg(long)]
    keep_cores_awake: bool,
    /// Run the pipeline with its zenoh bridge listening at this loopback endpoint and a `tct
    /// monitor` attached to it (e.g. tcp/127.0.0.1:7450).
    #[arg(long, value_name = "ENDPOINT")]
    bridge: Option<String>,
    /// Write the result as JSON here.
    #[arg(long, value_name = "PATH")]
    json: Option<PathBuf>,
    /// No progress messages.
    #[arg(long, short)]
    quiet: bool,
}

/// The options of `tct bench cross-host`.
#[derive(Debug, Args)]
pub struct CrossHostArgs {
    /// The graph across hosts (e.g. launch/two_hosts.toml).
    graph: PathBuf,
    /// This host's name in the graph: the gateway's host.
    #[arg(long, value_name = "NAME")]
    host: String,
    /// Wall-clock run, s.
    #[arg(long, default_value_t = 60.0)]
    duration_s: f64,
    /// Seed.
    #[arg(long, default_value_t = defaults::SEED)]
    seed: u64,
    /// The zenoh bridge.
    #[command(flatten)]
    bridge: BridgeArgs,
    /// iceoryx2 prefix.
    #[arg(long, value_parser = super::common::prefix_arg, default_value = defaults::PREFIX)]
    prefix: String,
    /// Pre-wake before an expected input, µs (at most one 16 ms cycle).
    #[arg(long, default_value_t = defaults::WALL_PREWAKE_US,
          value_parser = clap::value_parser!(u64).range(0..=defaults::MAX_PREWAKE_US))]
    prewake_us: u64,
    /// Poll instead of blocking.
    #[arg(long)]
    spin: bool,
    /// Also write the result as JSON here.
    #[arg(long, value_name = "PATH")]
    json: Option<PathBuf>,
    /// No progress messages.
    #[arg(long, short)]
    quiet: bool,
}

/// Runs `tct bench ...`.
pub fn run(c: BenchCommand) -> anyhow::Result<()> {
    match c {
        BenchCommand::Latency(a) => latency(a),
        BenchCommand::CrossHost(a) => cross_host(*a),
        BenchCommand::Pong { prefix, spin, rt_priority } => crate::bench::pong(&prefix, spin, rt_priority),
        BenchCommand::Hog => crate::bench_floor::hog(),
        BenchCommand::Table { files } => {
            let name =
                |f: &PathBuf| f.file_stem().map_or_else(|| f.display().to_string(), |n| n.to_string_lossy().into());
            let rows = files
                .iter()
                .map(|f| Ok((name(f), crate::bench::read_result(f)?)))
                .collect::<anyhow::Result<Vec<_>>>()?;
            print!("{}", crate::bench::comparison(&rows));
            Ok(())
        }
    }
}

fn latency(a: LatencyArgs) -> anyhow::Result<()> {
    let json = JsonOut::check(a.json, "--json")?;
    let b = crate::bench::latency(
        &Regime::Tuned.config(),
        &crate::bench::BenchOptions {
            samples: a.samples,
            period_ms: a.period_ms,
            duration_s: a.duration_s,
            load_brain: a.load_brain,
            prefix: a.prefix,
            spin: a.spin,
            prewake_us: a.prewake_us,
            seed: a.seed,
            realtime: super::launch::realtime_of(a.realtime, false),
            load: a.load,
            keep_cores_awake: a.keep_cores_awake,
            bridge: a.bridge,
            quiet: a.quiet,
        },
    )?;
    json.write(&b)?;
    print!("{}", crate::bench::table(&b));
    Ok(())
}

fn cross_host(a: CrossHostArgs) -> anyhow::Result<()> {
    let json = JsonOut::check(a.json, "--json")?;
    if !(a.duration_s > 0.0) {
        bail!("--duration-s must be > 0");
    }
    let opts = a.bridge.apply(LaunchOptions {
        graph: Some(a.graph),
        bridge: true,
        host: Some(a.host),
        spin: a.spin,
        prewake_us: a.prewake_us,
        quiet: a.quiet,
        ..LaunchOptions::wall_run(a.seed, a.duration_s, a.prefix)
    });
    let b = crate::bench_cross::cross_host(&Regime::Tuned.config(), &opts)?;
    json.write(&b)?;
    print!("{}", crate::bench_cross::table(&b));
    Ok(())
}
