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
    },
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
    /// Pipeline processes wake this long before their next input is due, µs (0: always block).
    #[arg(long, default_value_t = defaults::WALL_PREWAKE_US)]
    prewake_us: u64,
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
    #[arg(long, default_value = defaults::PREFIX)]
    prefix: String,
    /// Pre-wake before an expected input, µs.
    #[arg(long, default_value_t = defaults::WALL_PREWAKE_US)]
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
        BenchCommand::Pong { prefix, spin } => crate::bench::pong(&prefix, spin),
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
