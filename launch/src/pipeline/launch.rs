//! One run of the graph: check, start, watch, stop, report.

use super::graph::{CheckedGraph, Graph, HostPlan};
use super::supervisor::{self, Running, describe};
use super::timing::TimingReport;
use crate::cli::config_toml;
use crate::config::ExperimentConfig;
use crate::evaluation::Evaluation;
use crate::experiment::{ExperimentReport, Parts};
use crate::training::TrainRecord;
use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use nix::sys::signal::Signal;
use robot_gateway::process::GatewayResult;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use tct_brain::Brain;
use tct_brain::brain_file::BrainFile;
use tct_brain::process::BrainResult;
use tct_interfaces::msg::{Phase, ProcessKind, ProcessStats};
use tct_interfaces::services;
use tct_runtime::summary::Summary;
use tct_runtime::{Clock, Ipc, ipc, prefix_files};

/// Which robot the gateway talks to: the gateway's own backend enum.
pub use robot_gateway::process::Backend as GatewayBackend;

/// What to launch.
#[derive(Debug, Clone)]
pub struct LaunchOptions {
    /// Graph file (`None`: the default graph).
    pub graph: Option<PathBuf>,
    /// Gateway backend.
    pub gateway: GatewayBackend,
    /// The robot's address (hardware backend).
    pub robot: Option<String>,
    /// Hardware: end the run when the robot reports it is at its target.
    pub stop_at_target: bool,
    /// Run the graph's zenoh bridge (if the graph has one).
    pub bridge: bool,
    /// Robot id of the zenoh keys (`tct/<robot>/...`).
    pub robot_id: String,
    /// The graph's host this launch starts (`None`: the graph has one host).
    pub host: Option<String>,
    /// Where the bridge's zenoh session listens (empty: what the graph says).
    pub zenoh_listen: Vec<String>,
    /// Whom it connects to (empty: what the graph says).
    pub zenoh_connect: Vec<String>,
    /// The bridge's zenoh configuration file (default: the graph's).
    pub zenoh_config: Option<PathBuf>,
    /// Mutual TLS with the certificates in this directory (default: the graph's).
    pub tls_dir: Option<PathBuf>,
    /// Across hosts: how long the gateway's host waits for the others, s.
    pub host_wait_s: f64,
    /// Let the bridge reach beyond loopback without mutual TLS and the access-control policy;
    /// the graph's `zenoh_config` and `tls_dir` are then not used.
    pub insecure: bool,
    /// Clock.
    pub clock: Clock,
    /// Seed.
    pub seed: u64,
    /// Training, simulated s.
    pub train_s: f64,
    /// Stop training after this many catches.
    pub until_catches: Option<u64>,
    /// Evaluation trials per condition (0: none).
    pub eval_trials: usize,
    /// Frozen run at the end, simulated s.
    pub duration_s: f64,
    /// Start from this brain.
    pub load_brain: Option<PathBuf>,
    /// Save the brain here.
    pub save_brain: Option<PathBuf>,
    /// Network file.
    pub network: Option<PathBuf>,
    /// Write the report JSON here.
    pub report: Option<PathBuf>,
    /// iceoryx2 prefix.
    pub prefix: String,
    /// Directory for the run's files (default: a new temporary directory, removed afterwards).
    pub run_dir: Option<PathBuf>,
    /// Spin instead of blocking.
    pub spin: bool,
    /// Pre-wake before an expected input, µs (wall clock).
    pub prewake_us: u64,
    /// Training time-series sampling, s.
    pub sample_every_s: f64,
    /// No progress bar.
    pub quiet: bool,
    /// A process that has not announced itself after this long is a failure.
    pub ready_timeout: Duration,
    /// A process that receives nothing for this long gives up, s.
    pub idle_timeout_s: f64,
    /// A running process that has published no statistics for this long is stalled: the run
    /// stops and names it, s (0: never).
    pub stall_timeout_s: f64,
    /// Copy the brain to `save_brain` also when the run did not finish.
    pub save_partial_brain: bool,
}

impl LaunchOptions {
    /// A wall-clock run of `duration_s` of the default one-host graph with the simulated robot:
    /// no training, no evaluation, no bridge, no files, quiet. The benches and `tct table5`
    /// start from it and change what they need.
    pub fn wall_run(seed: u64, duration_s: f64, prefix: String) -> LaunchOptions {
        LaunchOptions {
            graph: None,
            gateway: GatewayBackend::Sim,
            robot: None,
            stop_at_target: false,
            bridge: false,
            robot_id: "tct".into(),
            host: None,
            zenoh_listen: Vec::new(),
            zenoh_connect: Vec::new(),
            zenoh_config: None,
            tls_dir: None,
            host_wait_s: 120.0,
            insecure: false,
            clock: Clock::Wall,
            seed,
            train_s: 0.0,
            until_catches: None,
            eval_trials: 0,
            duration_s,
            load_brain: None,
            save_brain: None,
            network: None,
            report: None,
            prefix,
            run_dir: None,
            spin: false,
            prewake_us: 1000,
            sample_every_s: 10.0,
            quiet: true,
            ready_timeout: Duration::from_secs(60),
            idle_timeout_s: 60.0,
            stall_timeout_s: DEFAULT_STALL_TIMEOUT_S,
            save_partial_brain: false,
        }
    }
}

/// Default of [`LaunchOptions::stall_timeout_s`]: five of the processes' 1 s statistics
/// periods.
pub const DEFAULT_STALL_TIMEOUT_S: f64 = 5.0;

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

/// The run's own fields when there was no evaluation.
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

/// What one host of a graph across hosts knows of the run.
#[derive(Debug, Clone, Serialize)]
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
    /// Timing.
    pub pipeline: TimingReport,
}

fn common_args(o: &LaunchOptions, config: &std::path::Path, summary: &std::path::Path) -> Vec<String> {
    let mut a = vec![
        "--prefix".into(),
        o.prefix.clone(),
        "--clock".into(),
        o.clock.name().into(),
        "--config".into(),
        config.display().to_string(),
        "--summary".into(),
        summary.display().to_string(),
        "--prewake-us".into(),
        o.prewake_us.to_string(),
        "--idle-timeout-s".into(),
        o.idle_timeout_s.to_string(),
    ];
    if o.spin {
        a.push("--spin".into());
    }
    a
}

fn process_args(
    o: &LaunchOptions,
    graph: &CheckedGraph,
    plan: &HostPlan,
    kind: ProcessKind,
    brain_path: &std::path::Path,
    run_options: &str,
) -> Vec<String> {
    let mut a = Vec::new();
    let list = |v: Vec<String>| v.join(",");
    match kind {
        ProcessKind::RobotGateway => {
            a.extend([
                "--expect-subscribers".into(),
                plan.gateway_subscribers.to_string(),
                "--subscribers-timeout-s".into(),
                (if graph.multi_host() { o.host_wait_s + 30.0 } else { 30.0 }).to_string(),
                "--seed".into(),
                o.seed.to_string(),
                "--train-s".into(),
                o.train_s.to_string(),
                "--eval-trials".into(),
                o.eval_trials.to_string(),
                "--duration-s".into(),
                o.duration_s.to_string(),
            ]);
            if let Some(n) = o.until_catches {
                a.extend(["--until-catches".into(), n.to_string()]);
            }
            if o.gateway == GatewayBackend::Hardware {
                a.extend(["--backend".into(), GatewayBackend::Hardware.name().into()]);
                if let Some(r) = &o.robot {
                    a.extend(["--robot".into(), r.clone()]);
                }
                if o.stop_at_target {
                    a.push("--stop-at-target".into());
                }
            }
        }
        ProcessKind::TctBrain => {
            a.extend([
                "--seed".into(),
                o.seed.to_string(),
                "--save-brain".into(),
                brain_path.display().to_string(),
                "--sample-every-s".into(),
                o.sample_every_s.to_string(),
            ]);
            if let Some(p) = &o.load_brain {
                a.extend(["--load-brain".into(), p.display().to_string()]);
            }
            if let Some(p) = &o.network {
                a.extend(["--network".into(), p.display().to_string()]);
            }
        }
        ProcessKind::ZenohBridge => {
            let h = &plan.host;
            let b = bridge_session(o, plan);
            a.extend(["--robot".into(), o.robot_id.clone(), "--host".into(), h.name.clone()]);
            a.extend(["--run-options".into(), run_options.to_string()]);
            let hosts: Vec<String> = graph.hosts.iter().map(|h| h.name.clone()).collect();
            a.extend(["--graph-hosts".into(), list(hosts)]);
            for e in b.listen {
                a.extend(["--zenoh-listen".into(), e]);
            }
            for e in b.connect {
                a.extend(["--zenoh-connect".into(), e]);
            }
            if let Some(p) = b.config {
                a.extend(["--zenoh-config".into(), p.display().to_string()]);
            }
            if let Some(p) = b.tls_dir {
                a.extend(["--tls-dir".into(), p.display().to_string()]);
            }
            if o.insecure {
                a.push("--insecure".into());
            }
            a.extend(["--processes".into(), list(plan.local.iter().map(|k| k.name().to_string()).collect())]);
            a.extend(["--export".into(), list(plan.export.iter().map(|k| k.to_string()).collect())]);
            if !plan.import.is_empty() {
                // Each import with the host of its producer (`SERVICE=N@HOST`): with per-host
                // certificates, the bridge takes it only from that host's bridge.
                let producer = |k: &str| {
                    let p = tct_interfaces::services::by_key(k).and_then(|s| s.publisher)?;
                    graph.nodes.iter().find(|n| n.kind == p).and_then(|n| n.host.clone())
                };
                let imports = plan.import.iter().map(|(k, n)| match producer(k) {
                    Some(h) => format!("{k}={n}@{h}"),
                    None => format!("{k}={n}"),
                });
                a.extend(["--import".into(), list(imports.collect())]);
            }
            if !plan.await_hosts.is_empty() {
                a.extend([
                    "--await-hosts".into(),
                    list(plan.await_hosts.clone()),
                    "--await-timeout-s".into(),
                    o.host_wait_s.to_string(),
                ]);
            }
        }
        _ => {}
    }
    a
}

/// What the bridge of a host opens its zenoh session with: the command line's endpoints and
/// files, else the graph's (its files but with `--insecure`, which runs without them).
struct BridgeSession {
    listen: Vec<String>,
    connect: Vec<String>,
    config: Option<PathBuf>,
    tls_dir: Option<PathBuf>,
}

fn bridge_session(o: &LaunchOptions, plan: &HostPlan) -> BridgeSession {
    let h = &plan.host;
    let or = |cli: &Vec<String>, graph: &Vec<String>| if cli.is_empty() { graph.clone() } else { cli.clone() };
    let file = |cli: &Option<PathBuf>, graph: &Option<PathBuf>| {
        cli.clone().or_else(|| graph.as_ref().filter(|_| !o.insecure).map(|p| graph_dir(graph_dir_of(o), p)))
    };
    BridgeSession {
        listen: or(&o.zenoh_listen, &h.zenoh_listen),
        connect: or(&o.zenoh_connect, &h.zenoh_connect),
        config: file(&o.zenoh_config, &h.zenoh_config),
        tls_dir: file(&o.tls_dir, &h.tls_dir),
    }
}

/// Checks, before anything starts, that the bridge will open its session: a bridge that reaches
/// beyond loopback needs mutual TLS and the access-control policy, or `--insecure` (the bridge
/// checks it again, whoever starts it).
fn check_bridge_session(o: &LaunchOptions, plan: &HostPlan) -> Result<()> {
    let b = bridge_session(o, plan);
    let host = &plan.host.name;
    let mut cfg = zenoh_bridge::zenoh_config(b.config.as_deref(), "peer", &b.listen, &b.connect)
        .with_context(|| format!("the zenoh bridge of host {host}"))?;
    if let Some(dir) = &b.tls_dir {
        zenoh_bridge::security::apply_tls(&mut cfg, dir, zenoh_bridge::security::Role::Bridge).with_context(|| {
            format!(
                "the zenoh bridge of host {host}: no certificates in {} (make them with `tct tls-certs --out {} \
                 --san ADDRESS` for every address the bridges are reached at, and copy them to every host; see \
                 docs/zenoh-security.md), or give --tls-dir DIR",
                dir.display(),
                dir.display()
            )
        })?;
    }
    zenoh_bridge::security::check_exposure(&cfg, o.insecure)
        .with_context(|| format!("the zenoh bridge of host {host}"))?;
    Ok(())
}

/// The directory relative paths of the graph file are relative to.
fn graph_dir_of(o: &LaunchOptions) -> &std::path::Path {
    o.graph.as_deref().and_then(std::path::Path::parent).unwrap_or(std::path::Path::new(""))
}

/// `p` relative to `dir` (absolute paths as they are).
fn graph_dir(dir: &std::path::Path, p: &std::path::Path) -> PathBuf {
    if p.is_absolute() { p.to_path_buf() } else { dir.join(p) }
}

/// What [`clean_prefix`] removed.
#[derive(Debug, Clone, Default)]
pub struct Cleaned {
    /// Dead nodes iceoryx2 cleaned.
    pub nodes: usize,
    /// Files removed by name once no node of the prefix was alive.
    pub files: usize,
    /// Dead nodes iceoryx2 could not clean, with its reason (their files were removed by name
    /// when no node of the prefix was alive).
    pub uncleanable: Vec<String>,
}

impl Cleaned {
    /// Whether anything was there to clean.
    pub fn any(&self) -> bool {
        self.nodes > 0 || self.files > 0 || !self.uncleanable.is_empty()
    }
}

impl std::fmt::Display for Cleaned {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} dead node(s) cleaned by iceoryx2, {} leftover file(s) removed", self.nodes, self.files)?;
        if !self.uncleanable.is_empty() {
            write!(f, " (iceoryx2 could not clean {})", self.uncleanable.join(", "))?;
        }
        Ok(())
    }
}

/// Removes what iceoryx2 leaves under `prefix`, and only `prefix`'s
/// ([`tct_runtime::prefix_files`]): the resources of dead nodes, through iceoryx2; then, once no
/// node of the prefix is alive, every file of the prefix that is still there. Those are the
/// prefix's node counter in `/dev/shm`, which iceoryx2 keeps for good, and what a process killed
/// while it created its node or a service leaves half-made: iceoryx2 can neither clean those
/// (`ResourcesAlreadyCleanedUp`, `InternalError`) nor open the service again
/// (`HangsInCreation`), so before they made every later launch under the prefix fail.
pub fn clean_prefix(prefix: &str) -> Result<Cleaned> {
    prefix_files::check_prefix(prefix)?;
    let dead = ipc::clean_dead_nodes(prefix)?;
    let mut cleaned = Cleaned { nodes: dead.cleaned, files: 0, uncleanable: dead.failed };
    if ipc::alive_nodes(prefix)?.is_empty() {
        cleaned.files = prefix_files::remove_all(prefix)?;
    }
    Ok(cleaned)
}

/// The temporary run directory of the launcher with process id `pid` under `prefix`.
fn temp_run_dir(pid: u32, prefix: &str) -> PathBuf {
    std::env::temp_dir().join(format!("{RUN_DIR_PREFIX}{pid}-{prefix}"))
}

/// How the temporary run directories start (`tct-run-<pid>-<prefix>`).
const RUN_DIR_PREFIX: &str = "tct-run-";

/// Removes the temporary run directories that launchers under `prefix` left when they died
/// without removing theirs (a launcher killed by SIGKILL cannot); returns what it removed. Only
/// this prefix's: another prefix is another graph, whose own next launch cleans up after it (and
/// a graph running under it may be between checks). A directory whose launcher's process id is
/// in use is left alone, even when the id was reused by another process: that costs a
/// directory, while removing a live launcher's would break its run.
fn remove_dead_run_dirs(prefix: &str) -> Vec<PathBuf> {
    let mut removed = Vec::new();
    let Ok(entries) = std::fs::read_dir(std::env::temp_dir()) else { return removed };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some((pid, rest)) = name.strip_prefix(RUN_DIR_PREFIX).and_then(|r| r.split_once('-')) else { continue };
        if rest != prefix {
            continue;
        }
        let Ok(pid) = pid.parse::<u32>() else { continue };
        if pid == std::process::id()
            || Path::new(&format!("/proc/{pid}")).exists()
            || !e.file_type().is_ok_and(|t| t.is_dir())
        {
            continue;
        }
        match std::fs::remove_dir_all(e.path()) {
            Ok(()) => removed.push(e.path()),
            Err(err) => eprintln!("warning: could not remove {} of a launcher that died: {err}", e.path().display()),
        }
    }
    removed
}

/// Runs the graph. Returns the report (when the processes got far enough to write one) and
/// how the run ended.
pub fn run(cfg: &ExperimentConfig, o: &LaunchOptions) -> Result<(Option<LaunchReport>, Outcome)> {
    cfg.validate()?;
    let graph = Graph::load(o.graph.as_deref())?;
    let plan = graph.plan(graph.host(o.host.as_deref())?);
    if graph.multi_host() && !o.bridge {
        bail!(
            "graph {} spans hosts: its bridges carry the edges between them, so --no-bridge cannot be used",
            graph.name
        );
    }
    if o.bridge {
        check_bridge_session(o, &plan)?;
    }
    if !(o.host_wait_s > 0.0 && o.host_wait_s.is_finite()) {
        bail!("--host-wait-s must be > 0");
    }
    if !(o.train_s >= 0.0 && o.train_s.is_finite() && o.duration_s >= 0.0 && o.duration_s.is_finite()) {
        bail!("--train-s and --duration-s must be finite and >= 0");
    }
    if o.train_s == 0.0 && o.eval_trials == 0 && o.duration_s == 0.0 {
        bail!("nothing to run: give --train-s, --eval-trials or --duration-s");
    }
    if o.gateway == GatewayBackend::Hardware {
        if o.clock != Clock::Wall {
            bail!("--gateway hardware runs on the wall clock: add --clock wall");
        }
        if o.robot.is_none() {
            bail!("--gateway hardware needs --robot HOST:PORT");
        }
        if o.train_s > 0.0 || o.eval_trials > 0 || o.duration_s == 0.0 {
            bail!("--gateway hardware drives a trained brain for --duration-s; it does not train or evaluate");
        }
    } else if o.robot.is_some() {
        bail!("--robot is for --gateway hardware");
    }
    prefix_files::check_prefix(&o.prefix).context("--prefix")?;
    // SIGINT/SIGTERM are the launcher's from here on, under iceoryx2's own handler rather than
    // replaced by it later (see `tct_runtime::signals`).
    tct_runtime::signals::install()?;
    let alive = ipc::alive_nodes(&o.prefix)?;
    if !alive.is_empty() {
        bail!(
            "another graph is running under the iceoryx2 prefix {:?} (nodes: {}); stop it or use --prefix",
            o.prefix,
            alive.join(", ")
        );
    }
    // What a launch that died or was killed left behind. Said even with -q: it means an earlier
    // run did not end cleanly.
    let stale = clean_prefix(&o.prefix)?;
    if stale.any() {
        eprintln!("removed stale iceoryx2 resources under {:?}: {stale}", o.prefix);
    }
    for dir in remove_dead_run_dirs(&o.prefix) {
        eprintln!("removed the run directory of a launcher that died: {}", dir.display());
    }
    let (run_dir, temp) = match &o.run_dir {
        Some(d) => {
            std::fs::create_dir_all(d).with_context(|| format!("creating {}", d.display()))?;
            (d.clone(), false)
        }
        None => {
            // Removed at the end of the run; if the launcher is killed first, by the next launch.
            let d = temp_run_dir(std::process::id(), &o.prefix);
            std::fs::create_dir_all(&d).with_context(|| format!("creating {}", d.display()))?;
            (d, true)
        }
    };
    let config_path = run_dir.join("config.toml");
    let config = config_toml(cfg)?;
    std::fs::write(&config_path, &config).with_context(|| format!("writing {}", config_path.display()))?;
    // The brain process always saves into the run directory; the launcher copies it to
    // --save-brain only when the run finished, so a failed or interrupted run never replaces a
    // good brain with a part-trained one unless asked (--save-partial-brain).
    let brain_path = run_dir.join("brain.tctbrain");
    let _ = std::fs::remove_file(&brain_path);
    let files = RunFiles { dir: &run_dir, config: &config_path, brain: &brain_path, options: run_options(o, &config) };
    let mut result = supervise(cfg, o, &graph, &plan, &files);
    if let (Ok((report, outcome)), Some(dest)) = (&mut result, &o.save_brain)
        && plan.local.contains(&ProcessKind::TctBrain)
    {
        let saved = keep_brain(&brain_path, dest, *outcome, o.save_partial_brain);
        if let Some(r) = report
            && let RunPart::Host(h) = &mut r.run
            && !matches!(saved, Ok(true))
        {
            h.brain_file = None;
        }
        if let Err(e) = saved {
            result = Err(e);
        }
    }
    let cleaned = clean_prefix(&o.prefix);
    if temp {
        let _ = std::fs::remove_dir_all(&run_dir);
    }
    let (report, outcome) = result?;
    cleaned?;
    Ok((report, outcome))
}

/// Copies the brain the brain process saved to `dest` (via a temporary file and a rename, so
/// `dest` is either the old file or the whole new one) when the run finished, or when `partial`
/// asks for it; says what it did. Returns whether it copied.
fn keep_brain(saved: &std::path::Path, dest: &std::path::Path, outcome: Outcome, partial: bool) -> Result<bool> {
    let done = matches!(outcome, Outcome::Finished | Outcome::Degraded);
    if !saved.is_file() {
        eprintln!("no brain saved to {}: the brain process wrote none", dest.display());
        return Ok(false);
    }
    if !done && !partial {
        eprintln!(
            "the brain was not saved to {}: the run did not finish (--save-partial-brain keeps a part-trained brain)",
            dest.display()
        );
        return Ok(false);
    }
    if std::fs::metadata(dest).is_ok_and(|m| !m.is_file()) {
        // A device or a pipe: written as it is, never replaced by a rename.
        std::fs::write(dest, std::fs::read(saved)?)
            .with_context(|| format!("saving the brain to {}", dest.display()))?;
        return Ok(true);
    }
    let tmp = dest.with_file_name(format!(
        ".{}.tct-partial-{}",
        dest.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(),
        std::process::id()
    ));
    std::fs::copy(saved, &tmp).with_context(|| format!("saving the brain to {}", tmp.display()))?;
    std::fs::rename(&tmp, dest).with_context(|| format!("saving the brain to {}", dest.display()))?;
    if !done {
        eprintln!("saved the part-trained brain to {} (--save-partial-brain)", dest.display());
    }
    Ok(true)
}

/// Where a launch keeps its files, and the run options every host of the graph must share.
struct RunFiles<'a> {
    dir: &'a std::path::Path,
    config: &'a std::path::Path,
    brain: &'a std::path::Path,
    options: String,
}

/// The options that decide a run, as the bridges compare them across hosts: the halves of a
/// graph launched with different ones would not compute the one-host answer (`config` is a hash
/// of the experiment configuration every process reads).
fn run_options(o: &LaunchOptions, config: &str) -> String {
    use sha2::{Digest, Sha256};
    let hash: String = Sha256::digest(config.as_bytes()).iter().take(6).map(|b| format!("{b:02x}")).collect();
    let until = o.until_catches.map_or("none".to_string(), |n| n.to_string());
    format!(
        "seed={} train-s={} eval-trials={} duration-s={} until-catches={until} clock={} config={hash}",
        o.seed,
        o.train_s,
        o.eval_trials,
        o.duration_s,
        o.clock.name()
    )
}

fn supervise(
    cfg: &ExperimentConfig,
    o: &LaunchOptions,
    graph: &CheckedGraph,
    plan: &HostPlan,
    files: &RunFiles<'_>,
) -> Result<(Option<LaunchReport>, Outcome)> {
    let (run_dir, config_path, brain_path) = (files.dir, files.config, files.brain);
    let start = Instant::now();
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop)).context("installing the signal handler")?;
    }
    let me = Ipc::new(&o.prefix, "tct-launch")?;
    let stats_rx = me.receiver::<ProcessStats>(&services::PROCESS_STATS)?;
    let bar = progress_bar(o);
    let mut procs: Vec<Running> = Vec::new();
    for node in plan.nodes.iter().filter(|n| o.bridge || n.kind != ProcessKind::ZenohBridge) {
        let summary = run_dir.join(format!("{}.json", node.kind.name()));
        let _ = std::fs::remove_file(&summary);
        let mut args = common_args(o, config_path, &summary);
        if let Some(core) = node.decl.core {
            args.extend(["--core".into(), core.to_string()]);
        }
        args.extend(process_args(o, graph, plan, node.kind, brain_path, &files.options));
        // Ctrl-C during the start: start nothing more, stop what runs.
        if stop.load(Ordering::Relaxed) {
            supervisor::stop_all(&mut procs, STOP_GRACE)?;
            bar.finish_and_clear();
            return Ok((None, Outcome::Interrupted));
        }
        bar.set_prefix(format!("starting {}", node.kind.name()));
        match supervisor::start(node, args, summary, o.ready_timeout) {
            Ok(r) => procs.push(r),
            Err(e) => {
                supervisor::stop_all(&mut procs, STOP_GRACE)?;
                bar.finish_and_clear();
                if stop.load(Ordering::Relaxed) {
                    return Ok((None, Outcome::Interrupted));
                }
                return Err(e.context("starting the graph"));
            }
        }
    }
    let mut outcome = Outcome::Finished;
    let mut failure: Option<String> = None;
    let mut train_base: Option<f64> = None;
    let mut last_phase = u8::MAX;
    let mut aux_stopped = false;
    let mut remote: BTreeMap<String, tct_interfaces::wire::Status> = BTreeMap::new();
    // When each local pipeline process last showed a sign of life (its statistics, every
    // second even when idle): a process that stops publishing while it runs is stalled. A
    // process is watched from its first statistics on: before them it may rightly wait (the
    // gateway of a graph across hosts waits for the other hosts before its first cycle).
    let mut seen: BTreeMap<ProcessKind, Instant> = BTreeMap::new();
    let mut last_gateway: Option<ProcessStats> = None;
    let mut stopping_since: Option<Instant> = None;
    while procs.iter().any(|p| p.status.is_none()) {
        // The bridge serves the pipeline: once the five are gone, it is told to stop too.
        if !aux_stopped && procs.iter().filter(|p| ProcessKind::PIPELINE.contains(&p.kind)).all(|p| p.status.is_some())
        {
            aux_stopped = true;
            for p in procs.iter_mut().filter(|p| p.status.is_none()) {
                let _ = nix::sys::signal::kill(nix::unistd::Pid::from_raw(p.child.id() as i32), Signal::SIGINT);
            }
        }
        if stop.load(Ordering::Relaxed) && outcome == Outcome::Finished {
            outcome = Outcome::Interrupted;
            bar.set_prefix("stopping");
            stop_graph(&mut procs, &mut stopping_since);
        }
        for (kind, status) in supervisor::reap(&mut procs)? {
            // Auxiliary processes (the bridge) are stopped by the launcher itself once the
            // pipeline is done, so for them a clean exit is enough.
            let finished_ok = status.success()
                && (!ProcessKind::PIPELINE.contains(&kind)
                    || Summary::read(&procs[procs.iter().position(|p| p.kind == kind).unwrap_or(0)].summary)
                        .is_ok_and(|s| s.ended == "finished"));
            if !finished_ok && outcome != Outcome::Interrupted && failure.is_none() {
                let mut why = format!("{} stopped unexpectedly ({})", kind.name(), describe(status));
                // A process that gives up waiting for its input is seldom the culprit: name the
                // one that went quiet first.
                if let Some(stalled) = stalled(&procs, &seen, STALL_HINT, Some(kind)) {
                    why = format!("{stalled}; then {why}");
                }
                failure = Some(why);
                outcome = Outcome::Failed;
                stop_graph(&mut procs, &mut stopping_since);
            }
        }
        while let Some(s) = stats_rx.try_recv()? {
            let Some(kind) = ProcessKind::from_u8(s.process) else { continue };
            if !plan.local.contains(&kind) {
                let st = tct_interfaces::wire::Status::of(&s);
                remote.insert(st.process.clone(), st);
            } else if ProcessKind::PIPELINE.contains(&kind) {
                seen.insert(kind, Instant::now());
            }
            if kind == ProcessKind::RobotGateway {
                if s.phase != last_phase {
                    last_phase = s.phase;
                    bar.set_prefix(Phase::from_u8(s.phase).map_or("running", Phase::name).to_string());
                }
                if s.phase == Phase::Train as u8 {
                    let base = *train_base.get_or_insert(s.sim_s);
                    bar.set_position((s.sim_s - base).round() as u64);
                }
                let rtf = s.sim_s / start.elapsed().as_secs_f64().max(1e-9);
                bar.set_message(format!("{} catches  {:.0}x real time  {} misses", s.catches, rtf, s.cycle_misses));
                last_gateway = Some(s);
            }
        }
        if o.stall_timeout_s > 0.0
            && failure.is_none()
            && outcome == Outcome::Finished
            && let Some(why) = stalled(&procs, &seen, Duration::from_secs_f64(o.stall_timeout_s), None)
        {
            failure = Some(why);
            outcome = Outcome::Failed;
            stop_graph(&mut procs, &mut stopping_since);
        }
        // A process that does not stop within the grace period (stopped, hung) is killed, so
        // the launcher never waits forever on it.
        if stopping_since.is_some_and(|t| t.elapsed() > STOP_GRACE) {
            supervisor::signal_all(&mut procs, Signal::SIGKILL);
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    bar.finish_and_clear();
    drop(stats_rx);
    drop(me);
    if let Some(f) = &failure {
        eprintln!("error: {f}");
    }
    let summaries: Vec<Summary> = procs.iter().filter_map(|p| Summary::read(&p.summary).ok()).collect();
    if summaries.len() < procs.len() {
        // Somebody was killed or failed before writing its summary: the report says what is
        // known, marked failed.
        let missing = procs
            .iter()
            .filter(|p| !summaries.iter().any(|s| s.process == p.kind.name()))
            .map(|p| p.kind.name().to_string())
            .collect();
        let gw = last_gateway.as_ref();
        let run = RunPart::Failed(Box::new(FailedFields {
            seed: o.seed,
            missing_summaries: missing,
            last_phase: gw.and_then(|g| Phase::from_u8(g.phase)).map(|p| p.name().to_string()),
            train_sim_s: gw.filter(|g| g.phase == Phase::Train as u8).map(|g| g.sim_s - train_base.unwrap_or(0.0)),
            catches: gw.map(|g| g.catches),
            wall_s: start.elapsed().as_secs_f64(),
        }));
        let failure = failure.or_else(|| Some("a process wrote no summary".into()));
        let report = LaunchReport {
            run,
            outcome: outcome_name(Outcome::Failed).into(),
            failure,
            graph: plan.graph.clone(),
            gateway: o.gateway,
            prefix: o.prefix.clone(),
            pipeline: TimingReport::gather(o.clock.name(), &summaries),
        };
        return Ok((Some(report), Outcome::Failed));
    }
    let outcome = if failure.is_some() { Outcome::Failed } else { outcome };
    let mut report = assemble(cfg, o, plan, &summaries, files, start, outcome)?;
    report.failure = failure;
    if report.pipeline.cycles == 0
        && let Some(gw) = remote.get(ProcessKind::RobotGateway.name())
    {
        // The gateway runs on another host: its count, as it last reported it.
        report.pipeline.cycles = gw.cycles;
    }
    report.pipeline.remote = remote;
    let degraded = summary_of(&summaries, ProcessKind::RobotGateway)
        .ok()
        .and_then(|s| serde_json::from_value::<GatewayResult>(s.result.clone()).ok())
        .and_then(|g| g.degraded);
    if let Some(why) = degraded
        && outcome == Outcome::Finished
    {
        eprintln!("warning: degraded run: {why}");
        report.outcome = outcome_name(Outcome::Degraded).into();
        report.failure = Some(why);
        return Ok((Some(report), Outcome::Degraded));
    }
    Ok((Some(report), outcome))
}

/// How long the processes have to stop after SIGINT before they are killed.
const STOP_GRACE: Duration = Duration::from_secs(10);

/// When another process fails, one whose statistics are this much older than a second (their
/// period) is named as the stalled one.
const STALL_HINT: Duration = Duration::from_millis(1600);

/// Tells every running process to stop (once); SIGCONT too, so a stopped one can hear it.
fn stop_graph(procs: &mut [Running], since: &mut Option<Instant>) {
    if since.is_none() {
        *since = Some(Instant::now());
        supervisor::signal_all(procs, Signal::SIGINT);
        supervisor::signal_all(procs, Signal::SIGCONT);
    }
}

/// The running pipeline process that has shown no sign of life for longer than `limit` (the
/// quietest), other than `except`, described: stopped by a signal, or hung.
fn stalled(
    procs: &[Running],
    seen: &BTreeMap<ProcessKind, Instant>,
    limit: Duration,
    except: Option<ProcessKind>,
) -> Option<String> {
    let (p, quiet) = procs
        .iter()
        .filter(|p| p.status.is_none() && Some(p.kind) != except)
        .filter_map(|p| seen.get(&p.kind).map(|t| (p, t.elapsed())))
        .filter(|(_, quiet)| *quiet > limit)
        .max_by_key(|(_, quiet)| *quiet)?;
    let state = match supervisor::proc_state(p.child.id()) {
        Some('T' | 't') => "stopped by a signal (SIGSTOP or a debugger)",
        Some('D') => "blocked in the kernel (uninterruptible sleep)",
        Some('Z') => "exited",
        _ => "hung: running but not making progress",
    };
    Some(format!("{} stalled: no statistics for {:.1} s, {state}", p.kind.name(), quiet.as_secs_f64()))
}

fn outcome_name(o: Outcome) -> &'static str {
    match o {
        Outcome::Finished => "finished",
        Outcome::Degraded => "degraded",
        Outcome::Interrupted => "interrupted",
        Outcome::Failed => "failed",
    }
}

fn progress_bar(o: &LaunchOptions) -> ProgressBar {
    let bar = if o.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::with_draw_target(Some(o.train_s.round() as u64), ProgressDrawTarget::stderr())
    };
    bar.set_style(
        ProgressStyle::with_template("{spinner} {prefix} [{bar:30}] {pos}/{len} train s  {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.enable_steady_tick(Duration::from_millis(200));
    bar
}

fn summary_of(summaries: &[Summary], kind: ProcessKind) -> Result<&Summary> {
    summaries.iter().find(|s| s.process == kind.name()).with_context(|| format!("no summary from {}", kind.name()))
}

/// The typed result of `kind`'s summary, read strictly (a missing or unknown field is an error
/// naming the process); `None` when `kind` wrote no summary (it ran on another host).
fn result_of<T: serde::de::DeserializeOwned>(summaries: &[Summary], kind: ProcessKind) -> Result<Option<T>> {
    let Ok(s) = summary_of(summaries, kind) else { return Ok(None) };
    serde_json::from_value(s.result.clone())
        .map(Some)
        .with_context(|| format!("reading the result in {}'s summary", kind.name()))
}

fn assemble(
    cfg: &ExperimentConfig,
    o: &LaunchOptions,
    plan: &HostPlan,
    summaries: &[Summary],
    files: &RunFiles<'_>,
    start: Instant,
    outcome: Outcome,
) -> Result<LaunchReport> {
    let timing = TimingReport::gather(o.clock.name(), summaries);
    let has = |k: ProcessKind| summaries.iter().any(|s| s.process == k.name());
    let run = if has(ProcessKind::RobotGateway) && has(ProcessKind::TctBrain) {
        whole_run(cfg, o, summaries, files.brain, start)?
    } else {
        // One host of a graph across hosts: what this host's processes know.
        let gw: Option<GatewayResult> = result_of(summaries, ProcessKind::RobotGateway)?;
        let brain: Option<BrainResult> = result_of(summaries, ProcessKind::TctBrain)?;
        RunPart::Host(Box::new(HostFields {
            host: plan.host.name.clone(),
            processes: plan.local.iter().map(|k| k.name().to_string()).collect(),
            seed: o.seed,
            train_sim_s: gw.as_ref().map(|g| g.train_sim_s),
            catches_during_training: gw.as_ref().map(|g| g.train_catches.len() as u64),
            realtime_factor: gw.as_ref().filter(|g| g.train_wall_s > 0.0).map(|g| g.train_sim_s / g.train_wall_s),
            evaluations: gw.as_ref().map(|g| {
                g.evaluations
                    .iter()
                    .map(|(phase, t)| {
                        let trials: Vec<(f64, bool)> =
                            t.times_s.iter().copied().zip(t.timed_out.iter().copied()).collect();
                        (phase.clone(), Evaluation::from_trials(&trials))
                    })
                    .collect()
            }),
            weights_mv: brain.as_ref().map(|b| b.weights_mv.clone()),
            weights_sha256: brain.as_ref().map(|b| b.weights_sha256.clone()),
            wall_s: start.elapsed().as_secs_f64(),
            eval_trials: o.eval_trials,
            run_options: files.options.clone(),
            config: cfg.clone(),
            brain_file: o.save_brain.clone().filter(|_| brain.is_some()),
            gateway_result: gw,
            brain_result: brain,
        }))
    };
    Ok(LaunchReport {
        run,
        outcome: outcome_name(outcome).into(),
        failure: None,
        graph: plan.graph.clone(),
        gateway: o.gateway,
        prefix: o.prefix.clone(),
        pipeline: timing,
    })
}

/// The run's fields when the gateway and the brain ran on this host.
fn whole_run(
    cfg: &ExperimentConfig,
    o: &LaunchOptions,
    summaries: &[Summary],
    brain_path: &std::path::Path,
    start: Instant,
) -> Result<RunPart> {
    let gw: GatewayResult =
        result_of(summaries, ProcessKind::RobotGateway)?.context("no summary from robot-gateway")?;
    let brain: BrainResult = result_of(summaries, ProcessKind::TctBrain)?.context("no summary from tct-brain")?;
    experiment_part(cfg, o.seed, o.eval_trials, gw, brain, brain_path, start.elapsed().as_secs_f64())
}

/// The experiment's report from the gateway's and the brain's results (the experiment table's
/// fields when every evaluation is complete, else the run's fields).
fn experiment_part(
    cfg: &ExperimentConfig,
    seed: u64,
    eval_trials: usize,
    gw: GatewayResult,
    brain_result: BrainResult,
    brain_path: &std::path::Path,
    wall_s: f64,
) -> Result<RunPart> {
    let BrainResult { weights_sha256: sha, weights_before_mv, weights_mv, mut samples, .. } = brain_result;
    for s in &mut samples {
        s.catches = gw.train_catches.iter().filter(|c| c.t_s <= s.t_s).count() as u64;
    }
    let evals = |p: Phase| {
        gw.evaluations.get(p.name()).map(|t| {
            let trials: Vec<(f64, bool)> = t.times_s.iter().copied().zip(t.timed_out.iter().copied()).collect();
            Evaluation::from_trials(&trials)
        })
    };
    let complete = |e: &Option<Evaluation>| e.as_ref().is_some_and(|e| e.trials == eval_trials && eval_trials > 0);
    let (before, after, control) = (evals(Phase::EvalBefore), evals(Phase::EvalAfter), evals(Phase::EvalControl));
    let run = if complete(&before) && complete(&after) && complete(&control) && gw.complete {
        let file = BrainFile::load(brain_path, cfg.brain.plasticity.w_max_mv)
            .with_context(|| format!("loading the brain the pipeline saved ({})", brain_path.display()))?;
        let brain = Brain::from_parts(cfg.brain, file.params, file.synapses, seed)?;
        if brain.weights_sha256() != sha {
            bail!(
                "the saved brain's weights ({}) differ from what the brain process reported ({sha})",
                brain.weights_sha256()
            );
        }
        let rec =
            TrainRecord { sim_s: gw.train_sim_s, wall_s: gw.train_wall_s, catches: gw.train_catches.clone(), samples };
        RunPart::Experiment(Box::new(ExperimentReport::assemble(Parts {
            seed,
            cfg,
            rec,
            before: before.unwrap_or_else(|| unreachable!()),
            after: after.unwrap_or_else(|| unreachable!()),
            control: control.unwrap_or_else(|| unreachable!()),
            weights_before: weights_to_static(weights_before_mv),
            brain: &brain,
            wall_s,
        })))
    } else {
        RunPart::Run(Box::new(RunFields {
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
        }))
    };
    Ok(run)
}

fn weights_to_static(m: BTreeMap<String, f32>) -> BTreeMap<&'static str, f32> {
    tct_interfaces::Pathway::ALL.iter().filter_map(|p| m.get(p.name()).map(|w| (p.name(), *w))).collect()
}

/// `tct merge-hosts`: one experiment report from the `--report` files of every host of a graph
/// across hosts. `brain` is the brain's host's saved brain (default: where its report says it
/// saved it).
pub fn merge_hosts(reports: &[(PathBuf, serde_json::Value)], brain: Option<&std::path::Path>) -> Result<RunPart> {
    let with = |field: &str| -> Result<&(PathBuf, serde_json::Value)> {
        let found: Vec<_> = reports.iter().filter(|(_, r)| !r[field].is_null()).collect();
        match found.as_slice() {
            [one] => Ok(*one),
            [] => bail!(
                "none of the reports has a {field} (give the `tct launch --host ... --report` file of every host)"
            ),
            _ => bail!("{} reports have a {field}; give one run's reports", found.len()),
        }
    };
    for (path, r) in reports {
        if r["host"].is_null() {
            bail!("{}: not the report of one host of a graph across hosts (no \"host\")", path.display());
        }
    }
    let (gw_path, gw_report) = with("gateway_result")?;
    let (brain_report_path, brain_report) = with("brain_result")?;
    let options = |r: &serde_json::Value| r["run_options"].as_str().unwrap_or_default().to_string();
    for (path, r) in reports {
        if options(r) != options(gw_report) {
            bail!(
                "{} is of another run: {} (against {} in {})",
                path.display(),
                options(r),
                options(gw_report),
                gw_path.display()
            );
        }
    }
    let cfg: ExperimentConfig = serde_json::from_value(gw_report["config"].clone())
        .with_context(|| format!("{}: reading the experiment configuration", gw_path.display()))?;
    let gw: GatewayResult = serde_json::from_value(gw_report["gateway_result"].clone())
        .with_context(|| format!("{}: reading the gateway's result", gw_path.display()))?;
    let brain_path = match (brain, brain_report["brain_file"].as_str()) {
        (Some(p), _) => p.to_path_buf(),
        (None, Some(p)) => PathBuf::from(p),
        (None, None) => bail!(
            "{} saved no brain: give --brain, or launch the brain's host with --save-brain",
            brain_report_path.display()
        ),
    };
    let seed = gw_report["seed"].as_u64().context("no seed in the gateway's report")?;
    let eval_trials = gw_report["eval_trials"].as_u64().context("no eval_trials in the gateway's report")? as usize;
    let wall_s = reports.iter().filter_map(|(_, r)| r["wall_s"].as_f64()).fold(0.0, f64::max);
    let brain_result: BrainResult = serde_json::from_value(brain_report["brain_result"].clone())
        .with_context(|| format!("{}: reading the brain's result", brain_report_path.display()))?;
    experiment_part(&cfg, seed, eval_trials, gw, brain_result, &brain_path, wall_s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::graph::launcher_owned;

    /// A dead launcher's run directory is removed by the next launch under its prefix only;
    /// a live launcher's never.
    #[test]
    fn only_this_prefixs_dead_run_dirs_are_removed() {
        // Above any pid_max Linux allows (4 194 304), so never a live process.
        let dead = 4_194_305 + std::process::id();
        let tag = format!("unit{}_", std::process::id());
        let mine = temp_run_dir(dead, &tag);
        let longer = temp_run_dir(dead, &format!("{tag}x_"));
        let live = temp_run_dir(1, &tag);
        for d in [&mine, &longer, &live] {
            std::fs::create_dir_all(d).unwrap();
        }
        let removed = remove_dead_run_dirs(&tag);
        let left = [longer.is_dir(), live.is_dir(), mine.exists()];
        for d in [&mine, &longer, &live] {
            let _ = std::fs::remove_dir_all(d);
        }
        assert_eq!(removed, vec![mine]);
        assert_eq!(left, [true, true, false]);
    }

    /// Every flag the launcher hands a process is one a graph's `args` may not override.
    #[test]
    fn every_flag_the_launcher_sets_is_launcher_owned() {
        let graph = Graph::parse(include_str!("../../two_hosts.toml")).unwrap_or_else(|e| panic!("{e:#}"));
        let mut o = LaunchOptions::wall_run(1, 1.0, "tct_".into());
        o.spin = true;
        o.until_catches = Some(3);
        o.gateway = GatewayBackend::Hardware;
        o.robot = Some("127.0.0.1:1".into());
        o.stop_at_target = true;
        o.load_brain = Some("b".into());
        o.network = Some("n".into());
        o.zenoh_listen = vec!["tcp/127.0.0.1:1".into()];
        o.zenoh_connect = vec!["tcp/127.0.0.1:2".into()];
        o.zenoh_config = Some("z".into());
        o.tls_dir = Some("t".into());
        o.insecure = true;
        let mut flags = Vec::new();
        for host in ["robot", "pc"] {
            let plan = graph.plan(graph.host(Some(host)).unwrap_or_else(|e| panic!("{e:#}")));
            flags.extend(common_args(&o, std::path::Path::new("c"), std::path::Path::new("s")));
            for node in &plan.nodes {
                flags.extend(process_args(&o, &graph, &plan, node.kind, std::path::Path::new("b"), "x"));
            }
        }
        for f in flags.iter().filter(|f| f.starts_with("--")) {
            assert!(launcher_owned(f).is_some(), "{f} is set by the launcher but not in LAUNCHER_OWNED");
        }
        assert!(flags.iter().any(|f| f == "--await-hosts"), "the plan covered the gateway's host");
    }

    /// Each bridge is told the producing host of every import it takes (statistics, which every
    /// host produces, without one).
    #[test]
    fn each_import_names_its_producing_host() {
        let graph = Graph::parse(include_str!("../../two_hosts.toml")).unwrap_or_else(|e| panic!("{e:#}"));
        let o = LaunchOptions::wall_run(1, 1.0, "tct_".into());
        let imports = |host: &str| {
            let plan = graph.plan(graph.host(Some(host)).unwrap_or_else(|e| panic!("{e:#}")));
            let a = process_args(&o, &graph, &plan, ProcessKind::ZenohBridge, std::path::Path::new("b"), "x");
            let i = a.iter().position(|f| f == "--import").unwrap_or_else(|| panic!("no --import: {a:?}"));
            a[i + 1].split(',').map(str::to_string).collect::<Vec<_>>()
        };
        let robot = imports("robot");
        assert!(robot.iter().any(|i| i.starts_with("motor=") && i.ends_with("@pc")), "{robot:?}");
        assert!(robot.iter().any(|i| i.starts_with("process_stats=") && !i.contains('@')), "{robot:?}");
        let pc = imports("pc");
        assert!(pc.iter().any(|i| i.starts_with("robot_state=") && i.ends_with("@robot")), "{pc:?}");
    }
}
