//! The command line of `tct`.

use crate::bench;
use crate::config::{ExperimentConfig, Regime};
use crate::experiment::{self, ExperimentOptions};
use crate::pipeline::launch::{self, GatewayBackend, LaunchOptions, Outcome, RunPart};
use crate::report;
use crate::training::TrainOptions;
use anyhow::{Context, bail};
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use tct_brain::{IzhikevichParams, NeuronType};
use tct_runtime::Clock;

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
    /// Run the five-process pipeline over iceoryx2 from a graph file: train and evaluate
    /// (lockstep clock) or drive the robot in real time (wall clock); print the result and the
    /// latency/deadline report.
    Launch(Box<LaunchArgs>),
    /// Watch a running graph over zenoh (alive processes, cycle rate, latency, misses, the
    /// brain's weights and rates, the robot); read-only.
    Monitor(MonitorArgs),
    /// Make the certificates for mutual TLS between bridges and monitors (docs/zenoh-security.md):
    /// a CA, a bridge certificate (CN tct-bridge) and a monitor certificate (CN tct-monitor).
    TlsCerts(TlsCertsArgs),
    /// Benchmarks: `tct bench latency` measures a raw iceoryx2 ping-pong and the pipeline's
    /// per-hop and end-to-end latency in one run.
    #[command(subcommand)]
    Bench(BenchCommand),
    /// A TCP server that behaves like the Tabrizbot's firmware (Algorithm A1): ultrasonic
    /// sensors, motors, watchdog, and injectable link faults; runs until Ctrl-C.
    RobotEmulator(EmulatorArgs),
    /// The paper's Table V: a trained brain drives the emulated robot through the hardware
    /// gateway to targets 20/30/40 cm away on the right and on the left.
    Table5(Table5Args),
    /// Simulate one Izhikevich neuron at a constant current with the brain's own integration
    /// code; print its spike times in ms, one per line.
    Neuron(NeuronArgs),
    /// Print one Markdown table over several `experiment --json` reports (e.g. ten seeds).
    Summary(SummaryArgs),
    /// One experiment table from the `tct launch --host ... --report` files of every host of a
    /// graph across hosts (the gateway's host has the world, the brain's host the weights).
    MergeHosts(MergeHostsArgs),
}

#[derive(Debug, Args)]
struct LaunchArgs {
    /// Process graph file (default: the built-in copy of launch/graph.toml); a graph across
    /// hosts (launch/two_hosts.toml) also needs --host.
    graph: Option<PathBuf>,
    /// Robot backend of the gateway: the simulated world, or a robot over TCP (`--robot`).
    #[arg(long, value_enum, default_value = "sim")]
    gateway: GatewayBackend,
    /// The robot's address for `--gateway hardware` (the Tabrizbot, or `tct robot-emulator`).
    #[arg(long, value_name = "HOST:PORT")]
    robot: Option<String>,
    /// lockstep: the world advances when the cycle's motor command arrives (fast, exactly
    /// reproducible); wall: a 16 ms cycle in real time, late messages counted.
    #[arg(long, value_enum, default_value = "lockstep")]
    clock: Clock,
    /// Seed of every random draw.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Simulated training time, s [default: 12000 with the lockstep clock, 0 with the wall clock].
    #[arg(long)]
    train_s: Option<f64>,
    /// Stop training early after this many catches.
    #[arg(long)]
    until_catches: Option<u64>,
    /// Evaluation trials per condition, before and after training and for the direction
    /// control [default: 50 with the lockstep clock, 0 with the wall clock].
    #[arg(long)]
    eval_trials: Option<usize>,
    /// After everything else, drive the robot with the frozen brain this long, simulated s.
    #[arg(long, default_value_t = 0.0)]
    duration_s: f64,
    /// Start from a saved brain.
    #[arg(long, value_name = "PATH")]
    load_brain: Option<PathBuf>,
    /// Save the brain here when the run finishes (a failed or interrupted run leaves the file
    /// as it was, unless --save-partial-brain).
    #[arg(long, value_name = "PATH")]
    save_brain: Option<PathBuf>,
    /// With --save-brain: save the brain also when the run fails or is interrupted.
    #[arg(long, requires = "save_brain")]
    save_partial_brain: bool,
    /// Write the report (experiment fields and latency percentiles) as JSON here; a failed run
    /// writes one too, with its outcome and what is known.
    #[arg(long, value_name = "PATH")]
    report: Option<PathBuf>,
    /// Parameter regime to start from.
    #[arg(long, value_enum, default_value = "tuned")]
    regime: Regime,
    /// Which world the robot lives in (overrides the configuration's `world_kind`).
    #[arg(long, value_enum)]
    world: Option<robot_gateway::WorldKind>,
    /// Read the whole configuration from this TOML file instead.
    #[arg(long, value_name = "PATH", conflicts_with = "regime")]
    config: Option<PathBuf>,
    /// Network description instead of the shipped Table III file.
    #[arg(long, value_name = "PATH")]
    network: Option<PathBuf>,
    /// Start the part of a graph across hosts that runs on this host (its `[[host]]` name).
    #[arg(long, value_name = "NAME")]
    host: Option<String>,
    /// The zenoh bridge.
    #[command(flatten)]
    bridge: BridgeArgs,
    /// Do not start the graph's zenoh bridge.
    #[arg(long)]
    no_bridge: bool,
    /// iceoryx2 prefix of the run: graphs under different prefixes never see each other.
    #[arg(long, default_value = "tct_")]
    prefix: String,
    /// Keep the run's files (configuration, summaries) in this directory.
    #[arg(long, value_name = "DIR")]
    run_dir: Option<PathBuf>,
    /// Processes poll their inputs continuously (yielding the core between polls) instead of
    /// blocking: the lowest latency, at the price of every core the machine has.
    #[arg(long)]
    spin: bool,
    /// Wall clock: processes wake this long before their next input is due and poll (yielding)
    /// until it arrives, µs; 0: always block [default: 1000 with the wall clock, 0 with lockstep].
    #[arg(long)]
    prewake_us: Option<u64>,
    /// Sampling period of the training time series, s.
    #[arg(long, default_value_t = 10.0)]
    sample_every_s: f64,
    /// A process not ready after this long is a failure, s.
    #[arg(long, default_value_t = 60.0)]
    ready_timeout_s: f64,
    /// A process that receives nothing for this long gives up, s.
    #[arg(long, default_value_t = 60.0)]
    idle_timeout_s: f64,
    /// A running process that publishes no statistics for this long (they come every second)
    /// is stalled: the run stops and names it, s (0: never).
    #[arg(long, default_value_t = launch::DEFAULT_STALL_TIMEOUT_S)]
    stall_timeout_s: f64,
    /// No progress bar.
    #[arg(long, short)]
    quiet: bool,
}

#[derive(Debug, Args)]
struct EmulatorFaults {
    /// Ultrasonic range, cm (out of range reads as the maximum).
    #[arg(long, default_value_t = 80.0)]
    range_cm: f32,
    /// Sensor noise, sd in cm.
    #[arg(long, default_value_t = 0.3)]
    noise_cm: f32,
    /// How long the motors run after each command before they stop, ms.
    #[arg(long, default_value_t = 60)]
    burst_ms: u64,
    /// Motors off when no command came for this long, ms.
    #[arg(long, default_value_t = 200)]
    watchdog_ms: u64,
    /// Extra delay before each reply, ms.
    #[arg(long, default_value_t = 0.0)]
    latency_ms: f64,
    /// Uniform jitter on that delay, ± ms.
    #[arg(long, default_value_t = 0.0)]
    jitter_ms: f64,
    /// Probability that a reply is lost.
    #[arg(long, default_value_t = 0.0)]
    loss: f64,
    /// Probability that a reply is corrupted or replaced by garbage.
    #[arg(long, default_value_t = 0.0)]
    corrupt: f64,
    /// Within this distance the robot is at the target, cm.
    #[arg(long, default_value_t = 2.0)]
    target_radius_cm: f32,
    /// Seed of the noise and the faults.
    #[arg(long, default_value_t = 1)]
    emulator_seed: u64,
}

impl EmulatorFaults {
    fn config(&self, drive: crate::emulator::Drive) -> anyhow::Result<crate::emulator::EmulatorConfig> {
        for (p, name) in [(self.loss, "--loss"), (self.corrupt, "--corrupt")] {
            if !(0.0..=1.0).contains(&p) {
                bail!("{name} must be a probability in [0, 1]");
            }
        }
        if !(self.range_cm > 0.0 && self.noise_cm >= 0.0 && self.latency_ms >= 0.0 && self.jitter_ms >= 0.0) {
            bail!("--range-cm must be > 0 and --noise-cm, --latency-ms, --jitter-ms >= 0");
        }
        if self.burst_ms == 0 || self.watchdog_ms == 0 {
            bail!("--burst-ms and --watchdog-ms must be > 0");
        }
        Ok(crate::emulator::EmulatorConfig {
            drive,
            range_cm: self.range_cm,
            noise_cm: self.noise_cm,
            burst_ms: self.burst_ms,
            watchdog_ms: self.watchdog_ms,
            latency_ms: self.latency_ms,
            jitter_ms: self.jitter_ms,
            loss: self.loss,
            corrupt: self.corrupt,
            target_radius_cm: self.target_radius_cm,
            seed: self.emulator_seed,
        })
    }
}

#[derive(Debug, Args)]
struct EmulatorArgs {
    /// Address to listen on.
    #[arg(long, default_value = "127.0.0.1:7878")]
    listen: String,
    /// The robot's body.
    #[arg(long, value_enum, default_value = "linear")]
    drive: crate::emulator::Drive,
    /// Where the target is: this far to the robot's right, cm (negative: left).
    #[arg(long, default_value_t = 30.0, allow_negative_numbers = true)]
    target_cm: f32,
    /// Append every event as a JSON line to this file.
    #[arg(long, value_name = "PATH")]
    log: Option<PathBuf>,
    /// Sensor, motor and link fault settings.
    #[command(flatten)]
    faults: EmulatorFaults,
}

#[derive(Debug, Args)]
struct Table5Args {
    /// The trained brain (`tct launch --save-brain` or `tct experiment --save-brain`).
    #[arg(long, value_name = "PATH")]
    load_brain: PathBuf,
    /// Trials per side and distance.
    #[arg(long, default_value_t = 3)]
    trials: usize,
    /// Target distances, cm.
    #[arg(long, value_delimiter = ',', default_value = "20,30,40")]
    distances: Vec<f32>,
    /// A trial that has not reached the target by then is stopped and counted at this time, s.
    #[arg(long, default_value_t = 120.0)]
    timeout_s: f64,
    /// Base seed of the trials' babbling.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Parameter regime of the brain.
    #[arg(long, value_enum, default_value = "tuned")]
    regime: Regime,
    /// iceoryx2 prefix.
    #[arg(long, default_value = "tcttable5_")]
    prefix: String,
    /// Write the result as JSON here.
    #[arg(long, value_name = "PATH")]
    json: Option<PathBuf>,
    /// No progress messages.
    #[arg(long, short)]
    quiet: bool,
    /// Emulator settings.
    #[command(flatten)]
    faults: EmulatorFaults,
}

/// The zenoh bridge's options, for `tct launch` and `tct bench cross-host`.
#[derive(Debug, Args)]
struct BridgeArgs {
    /// Robot id of the zenoh keys (`tct/<ID>/...`), what `tct monitor --robot` asks for.
    #[arg(long, default_value = "tct")]
    robot_id: String,
    /// Where the zenoh bridge listens (repeatable) [default: the graph's host entry; on one
    /// host tcp/127.0.0.1:7447, this machine only].
    #[arg(long, value_name = "ENDPOINT")]
    zenoh_listen: Vec<String>,
    /// Whom the zenoh bridge connects to (repeatable) [default: the graph's host entry].
    #[arg(long, value_name = "ENDPOINT")]
    zenoh_connect: Vec<String>,
    /// The bridge's zenoh configuration (JSON5), e.g. launch/zenoh/bridge.json5 for the
    /// access-control policy [default: the graph's host entry].
    #[arg(long, value_name = "PATH")]
    zenoh_config: Option<PathBuf>,
    /// Mutual TLS for the bridge with the certificates in this directory (`tct tls-certs`)
    /// [default: the graph's host entry].
    #[arg(long, value_name = "DIR")]
    tls_dir: Option<PathBuf>,
    /// Across hosts: how long the gateway's host waits for the other hosts to start, s.
    #[arg(long, default_value_t = 120.0)]
    host_wait_s: f64,
    /// Let the bridge listen on or connect to addresses beyond loopback without mutual TLS and
    /// the access-control policy (it warns on every start): anyone who reaches it can then read
    /// the graph and, across hosts, inject its inputs. The graph file's `zenoh_config` and
    /// `tls_dir` are not used (--zenoh-config and --tls-dir still are).
    #[arg(long)]
    insecure: bool,
}

impl BridgeArgs {
    /// `opts` with these bridge options.
    fn apply(self, opts: LaunchOptions) -> LaunchOptions {
        LaunchOptions {
            robot_id: self.robot_id,
            zenoh_listen: self.zenoh_listen,
            zenoh_connect: self.zenoh_connect,
            zenoh_config: self.zenoh_config,
            tls_dir: self.tls_dir,
            host_wait_s: self.host_wait_s,
            insecure: self.insecure,
            ..opts
        }
    }
}

#[derive(Debug, Args)]
struct CrossHostArgs {
    /// The graph across hosts (e.g. launch/two_hosts.toml).
    graph: PathBuf,
    /// This host's name in the graph: the gateway's host.
    #[arg(long, value_name = "NAME")]
    host: String,
    /// Wall-clock run, s.
    #[arg(long, default_value_t = 60.0)]
    duration_s: f64,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// The zenoh bridge.
    #[command(flatten)]
    bridge: BridgeArgs,
    /// iceoryx2 prefix.
    #[arg(long, default_value = "tct_")]
    prefix: String,
    /// Pre-wake before an expected input, µs.
    #[arg(long, default_value_t = DEFAULT_PREWAKE_US)]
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

#[derive(Debug, Args)]
struct TlsCertsArgs {
    /// Directory to write them to (created if missing).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Host names and addresses the bridges are reached at (repeatable); localhost and
    /// 127.0.0.1 are always included.
    #[arg(long = "san", value_name = "NAME|IP")]
    sans: Vec<String>,
    /// Also a bridge certificate of this graph host's own (repeatable): `bridge-NAME.pem`, CN
    /// `tct-bridge-NAME`. A bridge started with `--host NAME` uses it, and its links then take
    /// each input only from the certificate of the host that produces it.
    #[arg(long = "host", value_name = "NAME")]
    hosts: Vec<String>,
    /// Replace certificates that are already there.
    #[arg(long)]
    force: bool,
}

#[derive(Debug, Args)]
struct MonitorArgs {
    /// The graph's zenoh endpoint (repeatable).
    #[arg(long, value_name = "ENDPOINT", default_value = "tcp/127.0.0.1:7447")]
    connect: Vec<String>,
    /// Robot id (`tct launch --robot-id`).
    #[arg(long, default_value = "tct")]
    robot: String,
    /// One snapshot, then exit.
    #[arg(long)]
    once: bool,
    /// Print the snapshot as JSON.
    #[arg(long)]
    json: bool,
    /// How long each snapshot watches the data keys, s.
    #[arg(long, default_value_t = 1.5)]
    window_s: f64,
    /// A zenoh configuration (JSON5) to start from, e.g. launch/zenoh/monitor.json5.
    #[arg(long, value_name = "PATH")]
    zenoh_config: Option<PathBuf>,
    /// Mutual TLS as a monitor with the certificates in this directory (`tct tls-certs`);
    /// connect to a tls/HOST:PORT endpoint.
    #[arg(long, value_name = "DIR")]
    tls_dir: Option<PathBuf>,
}

#[derive(Debug, Subcommand)]
enum BenchCommand {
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

#[derive(Debug, Args)]
struct LatencyArgs {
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
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Base of the iceoryx2 prefixes of the two parts.
    #[arg(long, default_value = "tctbench_")]
    prefix: String,
    /// Spin instead of blocking, in both parts.
    #[arg(long)]
    spin: bool,
    /// Pipeline processes wake this long before their next input is due, µs (0: always block).
    #[arg(long, default_value_t = DEFAULT_PREWAKE_US)]
    prewake_us: u64,
    /// Write the result as JSON here.
    #[arg(long, value_name = "PATH")]
    json: Option<PathBuf>,
    /// No progress messages.
    #[arg(long, short)]
    quiet: bool,
}

#[derive(Debug, Args)]
struct MergeHostsArgs {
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
    /// Which world the robot lives in (overrides the configuration's `world_kind`).
    #[arg(long, value_enum)]
    world: Option<robot_gateway::WorldKind>,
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
pub fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Experiment(a) => experiment_cmd(a).map(|()| ExitCode::SUCCESS),
        Command::Launch(a) => launch_cmd(*a),
        Command::Monitor(a) => monitor_cmd(a).map(|()| ExitCode::SUCCESS),
        Command::TlsCerts(a) => {
            for p in zenoh_bridge::security::generate(&a.out, &a.sans, &a.hosts, a.force)? {
                println!("{}", p.display());
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Bench(BenchCommand::Latency(a)) => latency_cmd(a).map(|()| ExitCode::SUCCESS),
        Command::Bench(BenchCommand::CrossHost(a)) => cross_host_cmd(*a).map(|()| ExitCode::SUCCESS),
        Command::Bench(BenchCommand::Pong { prefix, spin }) => bench::pong(&prefix, spin).map(|()| ExitCode::SUCCESS),
        Command::RobotEmulator(a) => emulator_cmd(a).map(|()| ExitCode::SUCCESS),
        Command::Table5(a) => table5_cmd(a).map(|()| ExitCode::SUCCESS),
        Command::Neuron(a) => neuron_cmd(a).map(|()| ExitCode::SUCCESS),
        Command::Summary(a) => {
            print!("{}", crate::summary::table(&a.files)?);
            Ok(ExitCode::SUCCESS)
        }
        Command::MergeHosts(a) => merge_hosts_cmd(a),
    }
}

fn merge_hosts_cmd(a: MergeHostsArgs) -> anyhow::Result<ExitCode> {
    if let Some(p) = &a.json {
        check_writable(p, "--json")?;
    }
    let mut reports = Vec::new();
    for p in &a.reports {
        let text = std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
        let v: serde_json::Value = serde_json::from_str(&text).with_context(|| format!("{}: not JSON", p.display()))?;
        reports.push((p.clone(), v));
    }
    let run = launch::merge_hosts(&reports, a.brain.as_deref())?;
    if let Some(path) = &a.json {
        write_json(path, &run)?;
    }
    match &run {
        RunPart::Experiment(e) => print!("{}", report::table(e)),
        RunPart::Run(f) => println!(
            "TCT pipeline across hosts  seed {}  trained {:.0} s ({} catches)  weights {}  (no complete evaluation: no table)",
            f.seed, f.train_sim_s, f.catches_during_training, f.weights_sha256
        ),
        RunPart::Host(_) | RunPart::Failed(_) => bail!("merging made the report of one host"),
    }
    Ok(ExitCode::SUCCESS)
}

fn launch_cmd(a: LaunchArgs) -> anyhow::Result<ExitCode> {
    let mut cfg = load_config(a.regime, a.config.as_deref())?;
    if let Some(w) = a.world {
        // A configuration file is taken as written; a named regime adapts to the world.
        cfg = if a.config.is_some() { ExperimentConfig { world_kind: w, ..cfg } } else { cfg.for_world(w) };
    }
    let wall = a.clock == Clock::Wall;
    for (p, what) in [(&a.report, "--report"), (&a.save_brain, "--save-brain")] {
        if let Some(p) = p {
            check_writable(p, what)?;
        }
    }
    if !(a.sample_every_s > 0.0) {
        bail!("--sample-every-s must be > 0");
    }
    if !(a.ready_timeout_s > 0.0 && a.idle_timeout_s >= 0.0 && a.stall_timeout_s >= 0.0) {
        bail!("--ready-timeout-s must be > 0, --idle-timeout-s and --stall-timeout-s >= 0");
    }
    let opts = a.bridge.apply(LaunchOptions {
        graph: a.graph,
        gateway: a.gateway,
        robot: a.robot,
        stop_at_target: false,
        bridge: !a.no_bridge,
        host: a.host,
        clock: a.clock,
        train_s: a.train_s.unwrap_or(if wall { 0.0 } else { 12_000.0 }),
        until_catches: a.until_catches,
        eval_trials: a.eval_trials.unwrap_or(if wall { 0 } else { 50 }),
        load_brain: a.load_brain,
        save_brain: a.save_brain,
        network: a.network,
        report: a.report.clone(),
        run_dir: a.run_dir,
        spin: a.spin,
        prewake_us: a.prewake_us.unwrap_or(if wall { DEFAULT_PREWAKE_US } else { 0 }),
        sample_every_s: a.sample_every_s,
        quiet: a.quiet,
        ready_timeout: std::time::Duration::from_secs_f64(a.ready_timeout_s),
        idle_timeout_s: a.idle_timeout_s,
        stall_timeout_s: a.stall_timeout_s,
        save_partial_brain: a.save_partial_brain,
        // The bridge options come from `a.bridge`; seed, length and prefix from here.
        ..LaunchOptions::wall_run(a.seed, a.duration_s, a.prefix)
    });
    let (report, outcome) = launch::run(&cfg, &opts)?;
    if let Some(r) = &report {
        if let Some(path) = &a.report {
            write_json(path, r)?;
        }
        if let RunPart::Failed(f) = &r.run {
            println!(
                "TCT pipeline  seed {}  FAILED{}  (no summary from {})",
                f.seed,
                match (&f.last_phase, f.train_sim_s, f.catches) {
                    (Some(p), Some(t), Some(c)) => format!(" in {p} after {t:.0} s trained, {c} catches"),
                    (Some(p), None, Some(c)) => format!(" in {p}, {c} catches"),
                    _ => String::new(),
                },
                f.missing_summaries.join(", ")
            );
        } else if let RunPart::Experiment(e) = &r.run {
            print!("{}", report::table(e));
        } else if let RunPart::Run(f) = &r.run {
            println!(
                "TCT pipeline  seed {}  trained {:.0} s ({} catches)  frozen run {:.0} s ({} catches)  weights {}",
                f.seed,
                f.train_sim_s,
                f.catches_during_training,
                f.run_cycles as f64 * tct_interfaces::CYCLE_S,
                f.run_catches,
                f.weights_sha256
            );
            if let Some(l) = &f.link {
                println!(
                    "robot link: {} commands, {} answered in time, {} deadline misses (100 ms), {} connects, {} disconnects, {:.1} s without a connection, {} stale cycles, {} safety stops, {} bad frames ({} bytes skipped)",
                    l.sent,
                    l.answered,
                    l.deadline_misses,
                    l.connects,
                    l.disconnects,
                    l.outage_ms as f64 / 1000.0,
                    l.stale_cycles,
                    l.safety_stops,
                    l.decode.rejected(),
                    l.decode.skipped_bytes
                );
            }
        } else if let RunPart::Host(h) = &r.run {
            println!("TCT pipeline, host {}  ({})  seed {}", h.host, h.processes.join(", "), h.seed);
            if let (Some(t), Some(c)) = (h.train_sim_s, h.catches_during_training) {
                println!("trained {t:.0} s, {c} catches, {:.0}x real time", h.realtime_factor.unwrap_or(0.0));
            }
            for (phase, e) in h.evaluations.iter().flatten() {
                println!(
                    "{phase}: {} trials, mean catch time {:.1} s (sd {:.1}), {} timeouts",
                    e.trials, e.mean_s, e.sd_s, e.timeouts
                );
            }
            if let Some(sha) = &h.weights_sha256 {
                println!(
                    "weights {sha}  {}",
                    h.weights_mv.as_ref().map(|w| serde_json::json!(w).to_string()).unwrap_or_default()
                );
            }
        }
        println!();
        print!("{}", r.pipeline.table());
    }
    Ok(match outcome {
        Outcome::Finished => ExitCode::SUCCESS,
        Outcome::Degraded => {
            eprintln!("degraded: every process finished, but the robot link was lost during the run (exit code 2)");
            ExitCode::from(2)
        }
        Outcome::Interrupted => {
            eprintln!("interrupted: every process stopped cleanly");
            ExitCode::from(130)
        }
        Outcome::Failed => {
            eprintln!("error: the pipeline failed (see the messages above)");
            ExitCode::FAILURE
        }
    })
}

/// Default pre-wake on the wall clock, µs (README: measured against blocking and spinning).
const DEFAULT_PREWAKE_US: u64 = 1000;

fn cross_host_cmd(a: CrossHostArgs) -> anyhow::Result<()> {
    if let Some(p) = &a.json {
        check_writable(p, "--json")?;
    }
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
    if let Some(path) = &a.json {
        write_json(path, &b)?;
    }
    print!("{}", crate::bench_cross::table(&b));
    Ok(())
}

fn latency_cmd(a: LatencyArgs) -> anyhow::Result<()> {
    if let Some(p) = &a.json {
        check_writable(p, "--json")?;
    }
    let cfg = Regime::Tuned.config();
    let b = bench::latency(
        &cfg,
        &bench::BenchOptions {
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
    if let Some(path) = &a.json {
        write_json(path, &b)?;
    }
    print!("{}", bench::table(&b));
    Ok(())
}

fn monitor_cmd(a: MonitorArgs) -> anyhow::Result<()> {
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, Ordering};
    if !tct_interfaces::zenoh_keys::valid_robot(&a.robot) {
        bail!("--robot {:?}: letters, digits, '-' and '_' only", a.robot);
    }
    if !(a.window_s > 0.0) {
        bail!("--window-s must be > 0");
    }
    let window = std::time::Duration::from_secs_f64(a.window_s);
    let session = crate::monitor::session(&a.connect, a.zenoh_config.as_deref(), a.tls_dir.as_deref())?;
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop))?;
    }
    loop {
        let snap = crate::monitor::snapshot(&session, &a.robot, window)?;
        if a.json {
            println!("{}", serde_json::to_string_pretty(&snap)?);
        } else {
            if !a.once {
                print!("\x1b[2J\x1b[H");
            }
            print!("{}", crate::monitor::render(&snap));
        }
        std::io::stdout().flush()?;
        if a.once || stop.load(Ordering::Relaxed) {
            return Ok(());
        }
    }
}

fn emulator_cmd(a: EmulatorArgs) -> anyhow::Result<()> {
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, Ordering};
    let cfg = a.faults.config(a.drive)?;
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop))?;
    }
    let emu = crate::emulator::Emulator::start(&a.listen, cfg, a.target_cm)?;
    println!("robot emulator listening on {}", emu.addr);
    let mut log = match &a.log {
        Some(p) => Some(
            std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(p)
                .with_context(|| format!("opening {}", p.display()))?,
        ),
        None => None,
    };
    let mut shown = 0;
    loop {
        let events: Vec<_> = {
            let s = emu.state.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
            s.events[shown..].to_vec()
        };
        shown += events.len();
        for e in events {
            println!("{:10.1} ms  {}", e.t_ms, e.what);
            if let Some(f) = log.as_mut() {
                writeln!(f, "{}", serde_json::to_string(&e)?)?;
            }
        }
        std::io::stdout().flush()?;
        if stop.load(Ordering::Relaxed) {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    emu.shutdown();
    Ok(())
}

fn table5_cmd(a: Table5Args) -> anyhow::Result<()> {
    if let Some(p) = &a.json {
        check_writable(p, "--json")?;
    }
    let cfg = a.regime.config();
    let t = crate::table5::run(
        &cfg,
        &crate::table5::Table5Options {
            brain: a.load_brain,
            trials: a.trials,
            distances: a.distances,
            timeout_s: a.timeout_s,
            emulator: a.faults.config(crate::emulator::Drive::Linear)?,
            seed: a.seed,
            prefix: a.prefix,
            quiet: a.quiet,
        },
    )?;
    if let Some(path) = &a.json {
        write_json(path, &t)?;
    }
    print!("{}", crate::table5::table(&t));
    Ok(())
}

fn load_config(regime: Regime, config: Option<&Path>) -> anyhow::Result<ExperimentConfig> {
    let cfg = match config {
        Some(path) => {
            let text = std::fs::read_to_string(path).with_context(|| format!("reading config {}", path.display()))?;
            toml::from_str(&text).with_context(|| format!("config {}", path.display()))?
        }
        None => regime.config(),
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
/// Checks before any work that `path` can be written: its directory exists and takes a new file
/// (a probe file, created and removed: this is what refuses /proc and read-only mounts), the
/// path is not a directory, and an existing file opens for writing. Nothing at `path` changes.
fn check_writable(path: &Path, what: &str) -> anyhow::Result<()> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if !dir.is_dir() {
        bail!("{what} {}: directory {} does not exist", path.display(), dir.display());
    }
    if path.is_dir() {
        bail!("{what} {} is a directory", path.display());
    }
    let probe = dir.join(format!(".tct-write-probe-{}", std::process::id()));
    match std::fs::File::create(&probe) {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
        }
        Err(e) => bail!("{what} {}: cannot write in {}: {e}", path.display(), dir.display()),
    }
    if path.exists() {
        std::fs::OpenOptions::new()
            .append(true)
            .open(path)
            .with_context(|| format!("{what} {}: cannot be written", path.display()))?;
    }
    Ok(())
}

/// Writes `value` as pretty JSON to `path` through a temporary file and a rename, so a reader
/// never sees half a report; errors name the path.
fn write_json(path: &Path, value: &impl serde::Serialize) -> anyhow::Result<()> {
    if std::fs::metadata(path).is_ok_and(|m| !m.is_file()) {
        // A device or a pipe (/dev/stdout, /dev/null): written as it is, never replaced.
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .open(path)
            .with_context(|| format!("writing {}", path.display()))?;
        serde_json::to_writer_pretty(&mut f, value)?;
        writeln!(f)?;
        return Ok(());
    }
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.tct-tmp-{}", std::process::id()));
    let write = || -> anyhow::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        serde_json::to_writer_pretty(&mut f, value)?;
        writeln!(f)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)?;
        Ok(())
    };
    write().map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        e.context(format!("writing {}", path.display()))
    })
}

fn experiment_cmd(a: ExperimentArgs) -> anyhow::Result<()> {
    let mut cfg = load_config(a.regime, a.config.as_deref())?;
    if let Some(w) = a.world {
        // A configuration file is taken as written; a named regime adapts to the world.
        cfg = if a.config.is_some() { ExperimentConfig { world_kind: w, ..cfg } } else { cfg.for_world(w) };
    }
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
        write_json(path, &report)?;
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
