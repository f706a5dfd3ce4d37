//! What a launch is asked to do ([`LaunchOptions`]), its defaults, and the checks of the options
//! that need no graph.

use anyhow::{Result, bail};
use std::path::PathBuf;
use std::time::Duration;
use tct_interfaces::defaults;
use tct_runtime::Clock;

/// Which robot the gateway talks to: the gateway's own backend enum.
pub use robot_gateway::process::Backend as GatewayBackend;

/// A process not ready after this long is a failure, s (`--ready-timeout-s`).
pub const READY_TIMEOUT_S: f64 = 60.0;

/// A process that receives nothing for this long gives up, s (`--idle-timeout-s`).
pub const IDLE_TIMEOUT_S: f64 = 60.0;

/// A running process that publishes no statistics for this long is stalled, s
/// (`--stall-timeout-s`): five of the processes' 1 s statistics periods.
pub const STALL_TIMEOUT_S: f64 = 5.0;

/// Real-time scheduling of the processes (`--realtime`, `pipeline::realtime`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Realtime {
    /// The normal policy.
    Off,
    /// SCHED_FIFO at the graph's priorities, memory locked; refused where not permitted.
    On,
    /// As `On`, but where the machine refuses, normal priority (warned, and in the report).
    OrNormal,
}

/// A checkpoint every this long of simulated time, s (`--checkpoint-every-s`).
pub const CHECKPOINT_EVERY_S: f64 = 60.0;

/// Restarts of one process before its failure ends the run (`--max-restarts`).
pub const MAX_RESTARTS: u32 = 3;

/// The wait before the first restart, ms (`--restart-delay-ms`); it doubles with each restart of
/// the same process, up to [`RESTART_DELAY_CAP`].
pub const RESTART_DELAY_MS: u64 = 200;

/// The longest wait before a restart.
pub const RESTART_DELAY_CAP: Duration = Duration::from_secs(5);

/// What the launcher does when a process of the pipeline dies (`--restart`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RestartPolicy {
    /// The run ends, the process named (as before checkpoints existed).
    Never,
    /// Lockstep: the graph restarts from its latest complete checkpoint; wall clock: the dead
    /// process restarts alone from its own latest checkpoint; up to --max-restarts times per
    /// process.
    OnFailure,
    /// The same as on-failure (for graph files written for other supervisors): a pipeline
    /// process's only clean exit is the end of the run, so every exit before it is a failure.
    Always,
}

/// How a run survives a crash: checkpoints, restarts, and a chaos test that kills.
#[derive(Debug, Clone, PartialEq)]
pub struct Recovery {
    /// A checkpoint every this long, simulated s (0: none).
    pub checkpoint_every_s: f64,
    /// What a dead process causes.
    pub restart: RestartPolicy,
    /// Restarts per process before its failure ends the run.
    pub max_restarts: u32,
    /// The wait before a process's first restart (doubling, capped).
    pub restart_delay: Duration,
    /// Start from the latest complete checkpoint in the run directory (`--resume`).
    pub resume: bool,
    /// Kill a random pipeline process this many times at random moments, from this seed
    /// (`--chaos SEED --chaos-kills N`).
    pub chaos: Option<(u64, u32)>,
}

impl Default for Recovery {
    fn default() -> Recovery {
        Recovery {
            checkpoint_every_s: CHECKPOINT_EVERY_S,
            restart: RestartPolicy::OnFailure,
            max_restarts: MAX_RESTARTS,
            restart_delay: Duration::from_millis(RESTART_DELAY_MS),
            resume: false,
            chaos: None,
        }
    }
}

/// What to launch.
#[derive(Debug, Clone)]
pub struct LaunchOptions {
    /// Graph file (`None`: the default graph).
    pub graph: Option<PathBuf>,
    /// Gateway backend.
    pub gateway: GatewayBackend,
    /// The robot's address (hardware backend).
    pub robot: Option<String>,
    /// The robot link's key file (hardware backend): version 2, authenticated.
    pub robot_key: Option<PathBuf>,
    /// Hardware, no key: drive a robot off loopback over version 1 all the same.
    pub insecure_robot_link: bool,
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
    /// Across hosts, let a bridge without its host's own certificate use the shared one.
    pub shared_bridge_certificate: bool,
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
    /// Frozen run at the end, s (simulated with the lockstep clock, real with the wall clock).
    pub duration_s: f64,
    /// Start from this brain.
    pub load_brain: Option<PathBuf>,
    /// Save the brain here.
    pub save_brain: Option<PathBuf>,
    /// Network file.
    pub network: Option<PathBuf>,
    /// iceoryx2 prefix.
    pub prefix: String,
    /// Directory for the run's files (default: a new temporary directory, removed afterwards).
    pub run_dir: Option<PathBuf>,
    /// Spin instead of blocking.
    pub spin: bool,
    /// Real-time scheduling.
    pub realtime: Realtime,
    /// Keep every core from going idle during the run (`pipeline::realtime::KeepAwake`).
    pub keep_cores_awake: bool,
    /// Pre-wake before an expected input, µs (wall clock).
    pub prewake_us: u64,
    /// Training time-series sampling, s.
    pub sample_every_s: f64,
    /// No progress on stderr.
    pub quiet: bool,
    /// Where stderr is not a terminal, a progress line this often.
    pub progress_every: Duration,
    /// A process that has not announced itself after this long is a failure.
    pub ready_timeout: Duration,
    /// A process that receives nothing for this long gives up, s.
    pub idle_timeout_s: f64,
    /// A running process that has published no statistics for this long is stalled: the run
    /// stops and names it, s (0: never).
    pub stall_timeout_s: f64,
    /// Copy the brain to `save_brain` also when the run did not finish.
    pub save_partial_brain: bool,
    /// `--gateway hardware` may drive the robot with a freshly wired, untrained brain (no
    /// `load_brain`).
    pub untrained_brain: bool,
    /// Checkpoints and restarts.
    pub recovery: Recovery,
    /// Record the services into an MCAP file (`--record`).
    pub record: Option<RecordChoice>,
    /// The recording the replay backend plays (`--replay`).
    pub replay: Option<PathBuf>,
    /// The replay's speed on the wall clock, times real time (`--replay-speed`).
    pub replay_speed: f64,
    /// Serve the services live to Foxglove on this address (`--foxglove`, checked by
    /// `live::resolve`).
    pub foxglove: Option<std::net::SocketAddr>,
}

/// What `--record` records, and where.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordChoice {
    /// The MCAP file.
    pub path: PathBuf,
    /// The channels (indexes into `record::CHANNELS`).
    pub channels: Vec<usize>,
    /// Of the per-cycle services, every this many cycles.
    pub every: u64,
}

impl LaunchOptions {
    /// A wall-clock run of `duration_s` of the default one-host graph with the simulated robot:
    /// no training, no evaluation, no bridge, no files, quiet, every other option at its
    /// default. `tct launch`, the benches and `tct table5` start from it and change what they
    /// need.
    pub fn wall_run(seed: u64, duration_s: f64, prefix: String) -> LaunchOptions {
        LaunchOptions {
            graph: None,
            gateway: GatewayBackend::Sim,
            robot: None,
            robot_key: None,
            insecure_robot_link: false,
            stop_at_target: false,
            bridge: false,
            robot_id: defaults::ROBOT_ID.into(),
            host: None,
            zenoh_listen: Vec::new(),
            zenoh_connect: Vec::new(),
            zenoh_config: None,
            tls_dir: None,
            host_wait_s: defaults::HOST_WAIT_S,
            insecure: false,
            shared_bridge_certificate: false,
            clock: Clock::Wall,
            seed,
            train_s: 0.0,
            until_catches: None,
            eval_trials: 0,
            duration_s,
            load_brain: None,
            save_brain: None,
            network: None,
            prefix,
            run_dir: None,
            spin: false,
            realtime: Realtime::Off,
            keep_cores_awake: false,
            prewake_us: defaults::WALL_PREWAKE_US,
            sample_every_s: defaults::SAMPLE_EVERY_S,
            quiet: true,
            progress_every: Duration::from_secs_f64(defaults::PROGRESS_EVERY_S),
            ready_timeout: Duration::from_secs_f64(READY_TIMEOUT_S),
            idle_timeout_s: IDLE_TIMEOUT_S,
            stall_timeout_s: STALL_TIMEOUT_S,
            save_partial_brain: false,
            untrained_brain: false,
            recovery: Recovery::default(),
            record: None,
            replay: None,
            replay_speed: 1.0,
            foxglove: None,
        }
    }

    /// Refuses options that cannot make a run, before anything starts.
    pub fn check(&self) -> Result<()> {
        if !(self.host_wait_s > 0.0 && self.host_wait_s.is_finite()) {
            bail!("--host-wait-s must be > 0");
        }
        let max = tct_interfaces::defaults::MAX_RUN_S;
        if !((0.0..=max).contains(&self.train_s) && (0.0..=max).contains(&self.duration_s)) {
            bail!("--train-s and --duration-s must be in [0, {max:e}] s, got {} and {}", self.train_s, self.duration_s);
        }
        if !(self.sample_every_s > 0.0 && self.sample_every_s <= max) {
            bail!("--sample-every-s must be in (0, {max:e}] s, got {}", self.sample_every_s);
        }
        let most = tct_interfaces::defaults::MAX_EVAL_TRIALS;
        if self.eval_trials > most {
            bail!("--eval-trials must be at most {most}, got {}", self.eval_trials);
        }
        if self.until_catches == Some(0) {
            bail!("--until-catches must be at least 1 (--train-s 0 evaluates without training)");
        }
        if !(self.ready_timeout > Duration::ZERO && self.idle_timeout_s >= 0.0 && self.stall_timeout_s >= 0.0) {
            bail!("--ready-timeout-s must be > 0, --idle-timeout-s and --stall-timeout-s >= 0");
        }
        let r = &self.recovery;
        if !(r.checkpoint_every_s >= 0.0 && r.checkpoint_every_s.is_finite()) {
            bail!("--checkpoint-every-s must be finite and >= 0");
        }
        if r.chaos.is_some() && r.restart == RestartPolicy::Never {
            bail!("--chaos kills processes of a run that restarts them: it needs --restart on-failure");
        }
        if r.resume && self.clock != Clock::Lockstep {
            bail!("only a lockstep run can be resumed from a checkpoint");
        }
        match (self.gateway, &self.replay) {
            (GatewayBackend::Replay, None) => bail!("--gateway replay needs --replay FILE.mcap"),
            (GatewayBackend::Replay, Some(_)) => {
                if self.robot.is_some() {
                    bail!("--robot is for --gateway hardware");
                }
                if self.replay_speed != 1.0 && self.clock != Clock::Wall {
                    bail!(
                        "--replay-speed paces a replay on the wall clock (add --clock wall); in lockstep it goes as fast as the graph"
                    );
                }
                if !(1.0..=robot_gateway::process::MAX_REPLAY_SPEED).contains(&self.replay_speed) {
                    bail!("--replay-speed must be within 1..={}", robot_gateway::process::MAX_REPLAY_SPEED);
                }
                // The schedule is the recording's.
                return Ok(());
            }
            (_, Some(_)) => bail!("--replay is for --gateway replay"),
            _ if self.replay_speed != 1.0 => bail!("--replay-speed is for --gateway replay"),
            _ => {}
        }
        if self.train_s == 0.0 && self.eval_trials == 0 && self.duration_s == 0.0 {
            bail!("nothing to run: give --train-s, --eval-trials or --duration-s");
        }
        if let Some(r) = &self.record {
            if r.channels.is_empty() || r.every == 0 {
                bail!("--record needs at least one topic and --record-every >= 1");
            }
            if let Some(dir) = r.path.parent().filter(|d| !d.as_os_str().is_empty())
                && !dir.is_dir()
            {
                bail!("--record {}: the directory {} does not exist", r.path.display(), dir.display());
            }
        }
        if self.gateway == GatewayBackend::Hardware {
            if self.clock != Clock::Wall {
                bail!("--gateway hardware runs on the wall clock: add --clock wall");
            }
            if self.robot.is_none() {
                bail!("--gateway hardware needs --robot HOST:PORT");
            }
            if self.train_s > 0.0 || self.eval_trials > 0 || self.duration_s == 0.0 {
                bail!("--gateway hardware drives a trained brain for --duration-s; it does not train or evaluate");
            }
            if self.load_brain.is_none() && !self.untrained_brain {
                bail!(
                    "--gateway hardware drives a trained brain: give --load-brain FILE (`tct experiment --save-brain` \
                     or `bash launch/train.sh --save-brain` makes one); --untrained-brain drives the robot with a \
                     freshly wired one"
                );
            }
        } else if self.robot.is_some() {
            bail!("--robot is for --gateway hardware");
        } else if self.robot_key.is_some() || self.insecure_robot_link {
            bail!("--robot-key and --insecure-robot-link are for --gateway hardware");
        }
        Ok(())
    }
}
