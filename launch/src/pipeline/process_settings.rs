//! The launcher ↔ process contract: what `tct launch` tells each process of the graph, as one
//! typed value per process ([`ProcessSettings`]: the options every process takes, and its kind's
//! own), turned into the process's command line in one place ([`ProcessSettings::argv`]).
//!
//! Every flag set here is one a graph file's `args` may not set (`graph::LAUNCHER_OWNED`), and
//! every process's own command line accepts what this module writes; the unit tests check both.

use super::graph::{CheckedGraph, HostPlan, Node};
use super::options::{GatewayBackend, LaunchOptions};
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};
use tct_interfaces::defaults;
use tct_interfaces::msg::ProcessKind;
use tct_runtime::Clock;

/// What every process is told (`tct_runtime::CommonArgs`).
#[derive(Debug, Clone, PartialEq)]
pub struct Common {
    /// iceoryx2 prefix.
    pub prefix: String,
    /// Clock of the run.
    pub clock: Clock,
    /// The experiment configuration the launcher wrote.
    pub config: PathBuf,
    /// Where the process writes its summary.
    pub summary: PathBuf,
    /// Pre-wake before an expected input, µs.
    pub prewake_us: u64,
    /// Give up after this long without input, s.
    pub idle_timeout_s: f64,
    /// Poll instead of blocking.
    pub spin: bool,
    /// Pin to this core (the graph's `core = N`).
    pub core: Option<usize>,
    /// SCHED_FIFO priority (0: normal; `--realtime` and the graph's `priority = N`).
    pub rt_priority: u8,
    /// Checkpoints (pipeline processes of a lockstep run).
    pub checkpoint: Option<CheckpointSettings>,
}

/// Where and how often the pipeline's processes write checkpoints, and which one they start
/// from (`tct_runtime::checkpoint`).
#[derive(Debug, Clone, PartialEq)]
pub struct CheckpointSettings {
    /// The run's checkpoint directory.
    pub dir: PathBuf,
    /// A checkpoint every this many cycles.
    pub every_cycles: u64,
    /// The run's key.
    pub key: String,
    /// Start from this checkpoint.
    pub restore: Option<u64>,
}

/// The robot over TCP (the gateway's hardware backend).
#[derive(Debug, Clone, PartialEq)]
pub struct HardwareSettings {
    /// The robot's address.
    pub robot: Option<String>,
    /// The robot link's key file (version 2), absolute.
    pub robot_key: Option<PathBuf>,
    /// Without a key, a robot off loopback all the same.
    pub insecure_robot_link: bool,
    /// End the run when the robot reports it is at its target.
    pub stop_at_target: bool,
}

/// The gateway's own settings: the schedule, and which robot.
#[derive(Debug, Clone, PartialEq)]
pub struct GatewaySettings {
    /// Subscribers of the robot state to wait for before the first cycle.
    pub expect_subscribers: usize,
    /// Lockstep with a recorder: how far ahead of it the graph may run, cycles (0: no recorder).
    pub record_window: u64,
    /// How long to wait for them, s.
    pub subscribers_timeout_s: f64,
    /// Seed.
    pub seed: u64,
    /// Training, simulated s.
    pub train_s: f64,
    /// Evaluation trials per condition.
    pub eval_trials: usize,
    /// Frozen run at the end, s.
    pub duration_s: f64,
    /// Stop training after this many catches.
    pub until_catches: Option<u64>,
    /// The robot over TCP (`None`: the simulated world).
    pub hardware: Option<HardwareSettings>,
    /// The replay backend's input (the recording's states, `record::replay::input`).
    pub replay_input: Option<PathBuf>,
    /// The replay's speed on the wall clock, times real time.
    pub replay_speed: f64,
}

/// The brain's own settings.
#[derive(Debug, Clone, PartialEq)]
pub struct BrainSettings {
    /// Seed.
    pub seed: u64,
    /// Where it saves the brain at the end (always the run directory).
    pub save_brain: PathBuf,
    /// Sampling period of the training time series, s.
    pub sample_every_s: f64,
    /// Start from this brain.
    pub load_brain: Option<PathBuf>,
    /// Network file.
    pub network: Option<PathBuf>,
}

/// What the bridge of a host opens its zenoh session with: the command line's endpoints and
/// files, else the graph's (its files but with `--insecure`, which runs without them).
#[derive(Debug, Clone, PartialEq)]
pub struct BridgeSession {
    /// Where it listens.
    pub listen: Vec<String>,
    /// Whom it connects to.
    pub connect: Vec<String>,
    /// Its zenoh configuration file.
    pub config: Option<PathBuf>,
    /// Mutual TLS with the certificates in this directory.
    pub tls_dir: Option<PathBuf>,
}

impl BridgeSession {
    /// The session of `plan`'s host under the options `o`.
    pub fn of(o: &LaunchOptions, plan: &HostPlan) -> BridgeSession {
        let h = &plan.host;
        let or = |cli: &Vec<String>, graph: &Vec<String>| if cli.is_empty() { graph.clone() } else { cli.clone() };
        let dir = o.graph.as_deref().and_then(Path::parent).unwrap_or(Path::new(""));
        let file = |cli: &Option<PathBuf>, graph: &Option<PathBuf>| {
            cli.clone().or_else(|| graph.as_ref().filter(|_| !o.insecure).map(|p| relative_to(dir, p)))
        };
        BridgeSession {
            listen: or(&o.zenoh_listen, &h.zenoh_listen),
            connect: or(&o.zenoh_connect, &h.zenoh_connect),
            config: file(&o.zenoh_config, &h.zenoh_config),
            tls_dir: file(&o.tls_dir, &h.tls_dir),
        }
    }

    /// Checks, before anything starts, that the bridge of `host` in a graph of `graph_hosts`
    /// will open this session (the bridge checks it again, whoever starts it): with its TLS
    /// directory, the certificate the bridge will present (the host's own, or across hosts the
    /// shared one only with `shared_certificate`) and, with the host's own, an access-control
    /// policy it can bind the hosts in; a bridge that reaches beyond loopback needs mutual TLS
    /// and the access-control policy, or `insecure`.
    pub fn check(&self, host: &str, graph_hosts: &[String], insecure: bool, shared_certificate: bool) -> Result<()> {
        use zenoh_bridge::security;
        let context = || format!("the zenoh bridge of host {host}");
        let mut cfg = zenoh_bridge::zenoh_config(self.config.as_deref(), "peer", &self.listen, &self.connect)
            .with_context(context)?;
        if let Some(dir) = &self.tls_dir
            && security::apply_bridge_tls(&mut cfg, dir, host, graph_hosts, shared_certificate).with_context(context)?
        {
            // The robot id and the imports change the rules, not whether they can be made.
            security::bind_hosts(&mut cfg, defaults::ROBOT_ID, graph_hosts, &[]).with_context(context)?;
        }
        security::check_exposure(&cfg, insecure).with_context(context)?;
        for endpoint in &self.listen {
            check_port_free(endpoint).with_context(context)?;
        }
        Ok(())
    }
}

/// A TCP or TLS listen endpoint at an IP address whose port another socket holds (most often
/// the bridge of another graph on this machine) is refused before anything starts, with what to
/// do instead; zenoh's own message names the port only once the graph is half up. Other
/// endpoints, and other failures to bind, are the bridge's to report.
fn check_port_free(endpoint: &str) -> Result<()> {
    let Some(addr) = endpoint
        .strip_prefix("tcp/")
        .or_else(|| endpoint.strip_prefix("tls/"))
        .map(|a| a.split(['?', '#']).next().unwrap_or(a))
        .and_then(|a| a.parse::<std::net::SocketAddr>().ok())
    else {
        return Ok(());
    };
    match std::net::TcpListener::bind(addr) {
        Err(e) if e.kind() == std::io::ErrorKind::AddrInUse => anyhow::bail!(
            "it cannot listen on {endpoint}: the port is taken (another graph's bridge, or a `tct monitor`?); \
             give this graph another, e.g. --zenoh-listen {}/{}, or run it with --no-bridge",
            &endpoint[..3],
            std::net::SocketAddr::new(addr.ip(), addr.port().wrapping_add(1).max(1))
        ),
        _ => Ok(()),
    }
}

/// `p` relative to `dir` (absolute paths as they are).
fn relative_to(dir: &Path, p: &Path) -> PathBuf {
    if p.is_absolute() { p.to_path_buf() } else { dir.join(p) }
}

/// A service the bridge takes from zenoh into iceoryx2.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Import {
    /// The service.
    pub key: &'static str,
    /// Its local subscribers.
    pub subscribers: usize,
    /// The host that produces it (none: every host does, the statistics). With per-host
    /// certificates the bridge takes it only from that host's bridge.
    pub producer: Option<String>,
}

impl std::fmt::Display for Import {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}={}", self.key, self.subscribers)?;
        match &self.producer {
            Some(h) => write!(f, "@{h}"),
            None => Ok(()),
        }
    }
}

/// The bridge's own settings.
#[derive(Debug, Clone, PartialEq)]
pub struct BridgeSettings {
    /// Robot id of the zenoh keys.
    pub robot_id: String,
    /// This host.
    pub host: String,
    /// The run options every host must share.
    pub run_options: String,
    /// Every host of the graph.
    pub graph_hosts: Vec<String>,
    /// The zenoh session.
    pub session: BridgeSession,
    /// Reach beyond loopback without mutual TLS.
    pub insecure: bool,
    /// Across hosts, the shared bridge certificate where the host has none of its own.
    pub shared_certificate: bool,
    /// This host's pipeline processes.
    pub processes: Vec<ProcessKind>,
    /// Services forwarded to zenoh.
    pub export: Vec<&'static str>,
    /// Of those, the ones only monitors watch (forwarded in batches).
    pub watched: Vec<&'static str>,
    /// Services taken from zenoh.
    pub import: Vec<Import>,
    /// The gateway's host: the hosts to wait for, and how long, s.
    pub await_hosts: Option<(Vec<String>, f64)>,
}

/// A process's own settings, by kind.
#[derive(Debug, Clone, PartialEq)]
pub enum Role {
    /// robot-gateway.
    Gateway(GatewaySettings),
    /// tct-brain.
    Brain(BrainSettings),
    /// zenoh-bridge.
    Bridge(Box<BridgeSettings>),
    /// sensor-ingest, dopamine, motor-command: nothing beyond the common options.
    Stage,
}

/// Everything the launcher tells one process.
#[derive(Debug, Clone, PartialEq)]
pub struct ProcessSettings {
    /// Which process.
    pub kind: ProcessKind,
    /// What every process is told.
    pub common: Common,
    /// What this kind is told.
    pub role: Role,
}

/// The run a process is started for: the options, the graph and this host's part of it, and the
/// run's files.
#[derive(Debug, Clone, Copy)]
pub struct RunContext<'a> {
    /// The launch options.
    pub options: &'a LaunchOptions,
    /// The graph.
    pub graph: &'a CheckedGraph,
    /// This host's part.
    pub plan: &'a HostPlan,
    /// The configuration file the processes read.
    pub config: &'a Path,
    /// Where the brain process saves the brain.
    pub brain: &'a Path,
    /// The run options every host must share ([`run_options`]).
    pub run_options: &'a str,
    /// Checkpoints of the pipeline's processes.
    pub checkpoint: Option<&'a CheckpointSettings>,
    /// The replay backend's input file.
    pub replay_input: Option<&'a Path>,
}

impl ProcessSettings {
    /// The settings of `node` in the run `r`, writing its summary to `summary`.
    pub fn of(node: &Node, r: &RunContext<'_>, summary: PathBuf) -> ProcessSettings {
        let o = r.options;
        let common = Common {
            prefix: o.prefix.clone(),
            clock: o.clock,
            config: r.config.to_path_buf(),
            summary,
            prewake_us: o.prewake_us,
            idle_timeout_s: o.idle_timeout_s,
            spin: o.spin,
            core: node.decl.core,
            rt_priority: super::realtime::priority_of(o, node.kind, node.decl.priority),
            checkpoint: r.checkpoint.filter(|_| ProcessKind::PIPELINE.contains(&node.kind)).cloned(),
        };
        let role = match node.kind {
            ProcessKind::RobotGateway => Role::Gateway(GatewaySettings {
                expect_subscribers: r.plan.gateway_subscribers
                    + usize::from(o.record.as_ref().is_some_and(|c| {
                        crate::record::recorder::subscribed(&c.channels, o.clock == Clock::Lockstep).contains(&0)
                    }))
                    + usize::from(o.foxglove.is_some()),
                record_window: if o.record.is_some() && o.clock == Clock::Lockstep {
                    crate::record::recorder::LOCKSTEP_WINDOW
                } else {
                    0
                },
                subscribers_timeout_s: defaults::SUBSCRIBERS_TIMEOUT_S
                    + if r.graph.multi_host() { o.host_wait_s } else { 0.0 },
                seed: o.seed,
                train_s: o.train_s,
                eval_trials: o.eval_trials,
                duration_s: o.duration_s,
                until_catches: o.until_catches,
                hardware: (o.gateway == GatewayBackend::Hardware).then(|| HardwareSettings {
                    robot: o.robot.clone(),
                    // The gateway may start elsewhere than the launcher's directory.
                    robot_key: o.robot_key.as_ref().map(|p| std::path::absolute(p).unwrap_or_else(|_| p.clone())),
                    insecure_robot_link: o.insecure_robot_link,
                    stop_at_target: o.stop_at_target,
                }),
                replay_input: r.replay_input.filter(|_| o.gateway == GatewayBackend::Replay).map(Path::to_path_buf),
                replay_speed: o.replay_speed,
            }),
            ProcessKind::TctBrain => Role::Brain(BrainSettings {
                seed: o.seed,
                save_brain: r.brain.to_path_buf(),
                sample_every_s: o.sample_every_s,
                load_brain: o.load_brain.clone(),
                network: o.network.clone(),
            }),
            ProcessKind::ZenohBridge => Role::Bridge(Box::new(bridge(r))),
            _ => Role::Stage,
        };
        ProcessSettings { kind: node.kind, common, role }
    }

    /// The command line the process is started with (before the graph's own `args`).
    pub fn argv(&self) -> Vec<String> {
        let mut a = Argv::default();
        let c = &self.common;
        a.value("--prefix", &c.prefix);
        a.value("--clock", c.clock.name());
        a.value("--config", c.config.display());
        a.value("--summary", c.summary.display());
        a.value("--prewake-us", c.prewake_us);
        a.value("--idle-timeout-s", c.idle_timeout_s);
        a.switch("--spin", c.spin);
        a.maybe("--core", c.core);
        if c.rt_priority > 0 {
            a.value("--rt-priority", c.rt_priority);
        }
        if let Some(k) = &c.checkpoint {
            a.value("--checkpoint-dir", k.dir.display());
            a.value("--checkpoint-every-cycles", k.every_cycles);
            a.value("--checkpoint-key", &k.key);
            a.maybe("--restore-cycle", k.restore);
        }
        match &self.role {
            Role::Gateway(g) => {
                a.value("--expect-subscribers", g.expect_subscribers);
                if g.record_window > 0 {
                    a.value("--record-window", g.record_window);
                }
                a.value("--subscribers-timeout-s", g.subscribers_timeout_s);
                a.value("--seed", g.seed);
                a.value("--train-s", g.train_s);
                a.value("--eval-trials", g.eval_trials);
                a.value("--duration-s", g.duration_s);
                a.maybe("--until-catches", g.until_catches);
                if let Some(path) = &g.replay_input {
                    a.value("--backend", GatewayBackend::Replay.name());
                    a.value("--replay-input", path.display());
                    if g.replay_speed != 1.0 {
                        a.value("--replay-speed", g.replay_speed);
                    }
                }
                if let Some(h) = &g.hardware {
                    a.value("--backend", GatewayBackend::Hardware.name());
                    a.maybe("--robot", h.robot.as_ref());
                    a.maybe("--robot-key", h.robot_key.as_ref().map(|p| p.display()));
                    a.switch("--insecure-robot-link", h.insecure_robot_link);
                    a.switch("--stop-at-target", h.stop_at_target);
                }
            }
            Role::Brain(b) => {
                a.value("--seed", b.seed);
                a.value("--save-brain", b.save_brain.display());
                a.value("--sample-every-s", b.sample_every_s);
                a.maybe("--load-brain", b.load_brain.as_ref().map(|p| p.display()));
                a.maybe("--network", b.network.as_ref().map(|p| p.display()));
            }
            Role::Bridge(b) => {
                a.value("--robot", &b.robot_id);
                a.value("--host", &b.host);
                a.value("--run-options", &b.run_options);
                a.list("--graph-hosts", &b.graph_hosts);
                for e in &b.session.listen {
                    a.value("--zenoh-listen", e);
                }
                for e in &b.session.connect {
                    a.value("--zenoh-connect", e);
                }
                a.maybe("--zenoh-config", b.session.config.as_ref().map(|p| p.display()));
                a.maybe("--tls-dir", b.session.tls_dir.as_ref().map(|p| p.display()));
                a.switch("--insecure", b.insecure);
                a.switch("--shared-bridge-certificate", b.shared_certificate);
                a.list("--processes", b.processes.iter().map(|k| k.name()));
                a.list("--export", &b.export);
                if !b.watched.is_empty() {
                    a.list("--watch-only", &b.watched);
                }
                if !b.import.is_empty() {
                    a.list("--import", &b.import);
                }
                if let Some((hosts, timeout_s)) = &b.await_hosts {
                    a.list("--await-hosts", hosts);
                    a.value("--await-timeout-s", timeout_s);
                }
            }
            Role::Stage => {}
        }
        a.0
    }
}

/// The bridge's settings in the run `r`.
fn bridge(r: &RunContext<'_>) -> BridgeSettings {
    let (o, graph, plan) = (r.options, r.graph, r.plan);
    // Each import with the host of its producer: with per-host certificates, the bridge takes it
    // only from that host's bridge.
    let producer = |k: &str| {
        let p = tct_interfaces::services::by_key(k).and_then(|s| s.publisher)?;
        graph.nodes.iter().find(|n| n.kind == p).and_then(|n| n.host.clone())
    };
    BridgeSettings {
        robot_id: o.robot_id.clone(),
        host: plan.host.name.clone(),
        run_options: r.run_options.to_string(),
        graph_hosts: graph.hosts.iter().map(|h| h.name.clone()).collect(),
        session: BridgeSession::of(o, plan),
        insecure: o.insecure,
        shared_certificate: o.shared_bridge_certificate,
        processes: plan.local.clone(),
        export: plan.export.clone(),
        watched: plan.watched.clone(),
        import: plan.import.iter().map(|(k, n)| Import { key: k, subscribers: *n, producer: producer(k) }).collect(),
        await_hosts: (!plan.await_hosts.is_empty()).then(|| (plan.await_hosts.clone(), o.host_wait_s)),
    }
}

/// A command line being written.
#[derive(Debug, Default)]
struct Argv(Vec<String>);

impl Argv {
    fn value(&mut self, flag: &str, v: impl std::fmt::Display) {
        self.0.extend([flag.to_string(), v.to_string()]);
    }

    fn maybe(&mut self, flag: &str, v: Option<impl std::fmt::Display>) {
        if let Some(v) = v {
            self.value(flag, v);
        }
    }

    fn switch(&mut self, flag: &str, on: bool) {
        if on {
            self.0.push(flag.to_string());
        }
    }

    /// One comma-separated value.
    fn list<T: std::fmt::Display>(&mut self, flag: &str, items: impl IntoIterator<Item = T>) {
        let items: Vec<String> = items.into_iter().map(|i| i.to_string()).collect();
        self.value(flag, items.join(","));
    }
}

/// The options that decide a run, as the bridges compare them across hosts: the halves of a
/// graph launched with different ones would not compute the one-host answer (`config` is a hash
/// of the experiment configuration every process reads).
pub fn run_options(o: &LaunchOptions, config_toml: &str) -> String {
    use sha2::{Digest, Sha256};
    let hash: String = Sha256::digest(config_toml.as_bytes()).iter().take(6).map(|b| format!("{b:02x}")).collect();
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::graph::{Graph, launcher_owned};
    use clap::Parser;

    const TWO_HOSTS: &str = include_str!("../../two_hosts.toml");

    #[test]
    fn a_bridge_whose_listen_port_is_taken_is_refused_before_anything_starts() {
        let held = std::net::TcpListener::bind("127.0.0.1:0").expect("bind");
        let port = held.local_addr().expect("addr").port();
        let session = |listen: &str| BridgeSession {
            listen: vec![listen.to_string()],
            connect: Vec::new(),
            config: None,
            tls_dir: None,
        };
        let taken = format!("tcp/127.0.0.1:{port}");
        let e = format!("{:#}", session(&taken).check("local", &["local".into()], false, false).expect_err("taken"));
        assert!(
            e.contains(&taken) && e.contains("port is taken") && e.contains("--zenoh-listen tcp/127.0.0.1:"),
            "{e}"
        );
        // With zenoh's options after the address too.
        let with_options = format!("{taken}?iface=lo");
        assert!(session(&with_options).check("local", &["local".into()], false, false).is_err());
        drop(held);
        session(&taken).check("local", &["local".into()], false, false).expect("free again");
    }

    /// Options that make the launcher set every flag it has.
    fn every_option() -> LaunchOptions {
        let mut o = LaunchOptions::wall_run(7, 1.0, "tct_".into());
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
        o.shared_bridge_certificate = true;
        o
    }

    /// Every process's settings on every host of `graph`.
    fn settings(graph: &CheckedGraph, o: &LaunchOptions) -> Vec<ProcessSettings> {
        settings_replaying(graph, o, None)
    }

    /// [`settings`], the gateway replaying `replay`.
    fn settings_replaying(graph: &CheckedGraph, o: &LaunchOptions, replay: Option<&Path>) -> Vec<ProcessSettings> {
        let mut out = Vec::new();
        for host in &graph.hosts {
            let plan = graph.plan(host);
            let checkpoint =
                CheckpointSettings { dir: "k".into(), every_cycles: 3750, key: "x".into(), restore: Some(7501) };
            let r = RunContext {
                options: o,
                graph,
                plan: &plan,
                config: Path::new("c"),
                brain: Path::new("b"),
                run_options: "x",
                checkpoint: Some(&checkpoint),
                replay_input: replay,
            };
            for node in &plan.nodes {
                out.push(ProcessSettings::of(node, &r, PathBuf::from("s")));
            }
        }
        out
    }

    fn two_hosts() -> CheckedGraph {
        Graph::parse(TWO_HOSTS).unwrap_or_else(|e| panic!("{e:#}"))
    }

    /// Every flag the launcher hands a process is one a graph's `args` may not override.
    #[test]
    fn every_flag_the_launcher_sets_is_launcher_owned() {
        let graph = two_hosts();
        let mut flags = Vec::new();
        for mut s in settings(&graph, &every_option()) {
            s.common.core = Some(0);
            flags.extend(s.argv());
        }
        // A lockstep recording of a replay: the gateway's recorder window and replay flags.
        let replaying = LaunchOptions {
            gateway: GatewayBackend::Replay,
            robot: None,
            clock: Clock::Lockstep,
            replay_speed: 2.0,
            record: Some(crate::pipeline::options::RecordChoice { path: "r.mcap".into(), channels: vec![0], every: 1 }),
            ..every_option()
        };
        let default = Graph::parse(crate::pipeline::graph::DEFAULT_GRAPH).unwrap_or_else(|e| panic!("{e:#}"));
        for s in settings_replaying(&default, &replaying, Some(Path::new("in.postcard"))) {
            flags.extend(s.argv());
        }
        for f in ["--record-window", "--replay-input", "--replay-speed"] {
            assert!(flags.iter().any(|x| x == f), "the options covered {f}");
        }
        for f in flags.iter().filter(|f| f.starts_with("--")) {
            assert!(launcher_owned(f).is_some(), "{f} is set by the launcher but not in LAUNCHER_OWNED");
        }
        assert!(flags.iter().any(|f| f == "--await-hosts"), "the plan covered the gateway's host");
    }

    /// Every process's own command line takes what the launcher writes, and reads back the
    /// values it was given.
    #[test]
    fn every_process_accepts_its_command_line() {
        fn parse<P: Parser>(name: &str, argv: &[String]) -> P {
            P::try_parse_from(std::iter::once(name.to_string()).chain(argv.iter().cloned()))
                .unwrap_or_else(|e| panic!("{name} refuses {argv:?}: {e}"))
        }
        let default = Graph::parse(crate::pipeline::graph::DEFAULT_GRAPH).unwrap_or_else(|e| panic!("{e:#}"));
        let plain = LaunchOptions { gateway: GatewayBackend::Sim, robot: None, ..every_option() };
        let mut kinds = std::collections::BTreeSet::new();
        for (graph, o) in [(two_hosts(), every_option()), (default, plain)] {
            for s in settings(&graph, &o) {
                let argv = s.argv();
                let name = s.kind.name();
                kinds.insert(name);
                let common = match (&s.role, s.kind) {
                    (Role::Gateway(g), ProcessKind::RobotGateway) => {
                        let p: robot_gateway::process::Args = parse(name, &argv);
                        assert_eq!((p.seed, p.until_catches, p.duration_s), (g.seed, g.until_catches, g.duration_s));
                        let backend = if g.hardware.is_some() { GatewayBackend::Hardware } else { GatewayBackend::Sim };
                        assert_eq!(p.backend, backend);
                        assert_eq!(p.robot, g.hardware.as_ref().and_then(|h| h.robot.clone()));
                        p.common
                    }
                    (Role::Brain(b), ProcessKind::TctBrain) => {
                        let p: tct_brain::process::Args = parse(name, &argv);
                        assert_eq!((p.seed, p.load_brain.as_ref()), (b.seed, b.load_brain.as_ref()));
                        assert_eq!(p.save_brain.as_ref(), Some(&b.save_brain));
                        p.common
                    }
                    (Role::Bridge(b), ProcessKind::ZenohBridge) => {
                        let p: zenoh_bridge::Args = parse(name, &argv);
                        assert_eq!((&p.robot, &p.host, &p.run_options), (&b.robot_id, &b.host, &b.run_options));
                        let imports: Vec<String> = b.import.iter().map(Import::to_string).collect();
                        assert_eq!(p.imports, imports);
                        assert_eq!(p.await_hosts, b.await_hosts.as_ref().map(|(h, _)| h.clone()).unwrap_or_default());
                        p.common
                    }
                    (Role::Stage, ProcessKind::SensorIngest) => {
                        parse::<sensor_ingest::process::Args>(name, &argv).common
                    }
                    (Role::Stage, ProcessKind::Dopamine) => parse::<dopamine::process::Args>(name, &argv).common,
                    (Role::Stage, ProcessKind::MotorCommand) => {
                        parse::<motor_command::process::Args>(name, &argv).common
                    }
                    (role, kind) => panic!("{kind:?} has the settings of {role:?}"),
                };
                assert_eq!(
                    (&common.prefix, common.clock, common.spin),
                    (&s.common.prefix, s.common.clock, s.common.spin)
                );
                assert_eq!((common.prewake_us, &common.config), (s.common.prewake_us, &s.common.config));
                let ck = &common.checkpoint;
                let told = s.common.checkpoint.as_ref();
                assert_eq!(ck.checkpoint_dir.as_ref(), told.map(|k| &k.dir), "{name}");
                assert_eq!(ck.restore_cycle, told.and_then(|k| k.restore), "{name}");
                assert_eq!(told.is_some(), ProcessKind::PIPELINE.contains(&s.kind), "{name}");
            }
        }
        assert_eq!(kinds.len(), ProcessKind::ALL.len(), "{kinds:?}");
    }

    /// Each bridge is told the producing host of every import it takes (statistics, which every
    /// host produces, without one).
    #[test]
    fn each_import_names_its_producing_host() {
        let graph = two_hosts();
        let o = LaunchOptions::wall_run(1, 1.0, "tct_".into());
        let imports = |host: &str| {
            let s = settings(&graph, &o);
            let bridge = s
                .iter()
                .find_map(|s| match &s.role {
                    Role::Bridge(b) if b.host == host => Some(s.argv()),
                    _ => None,
                })
                .unwrap_or_else(|| panic!("no bridge on {host}"));
            let i = bridge.iter().position(|f| f == "--import").unwrap_or_else(|| panic!("no --import: {bridge:?}"));
            bridge[i + 1].split(',').map(str::to_string).collect::<Vec<_>>()
        };
        let robot = imports("robot");
        assert!(robot.iter().any(|i| i.starts_with("motor=") && i.ends_with("@pc")), "{robot:?}");
        assert!(robot.iter().any(|i| i.starts_with("process_stats=") && !i.contains('@')), "{robot:?}");
        let pc = imports("pc");
        assert!(pc.iter().any(|i| i.starts_with("robot_state=") && i.ends_with("@robot")), "{pc:?}");
    }

    /// The launcher's check before anything starts takes what the bridge will use: on each host
    /// of the two-host graph, a directory with only ca.pem and that host's own pair (as
    /// `tct tls-certs --host robot --host pc` makes them and the README deploys them) passes; one
    /// without the host's own certificate is refused, naming it, and so is one with only the
    /// shared pair unless `--shared-bridge-certificate`.
    #[test]
    fn the_bridge_check_wants_the_hosts_own_certificate_across_hosts() {
        use zenoh_bridge::security;
        let tmp = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
        let hosts = vec!["robot".to_string(), "pc".to_string()];
        let made = tmp.path().join("made");
        security::generate(&made, &[], &hosts, false).unwrap_or_else(|e| panic!("{e:#}"));
        let session = |dir: &Path| BridgeSession {
            listen: vec!["tls/0.0.0.0:7447".into()],
            connect: Vec::new(),
            config: Some(Path::new(env!("CARGO_MANIFEST_DIR")).join("zenoh/bridge.json5")),
            tls_dir: Some(dir.to_path_buf()),
        };
        let copy = |name: &str, files: &[String]| {
            let dir = tmp.path().join(name);
            std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
            for f in files {
                std::fs::copy(made.join(f), dir.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
            }
            dir
        };
        for host in &hosts {
            let own = [format!("bridge-{host}.pem"), format!("bridge-{host}-key.pem")];
            let dir = copy(host, &["ca.pem".to_string(), own[0].clone(), own[1].clone()]);
            session(&dir).check(host, &hosts, false, false).unwrap_or_else(|e| panic!("{host}: {e:#}"));
            // Without its own certificate: refused, naming the file and how to make it.
            std::fs::remove_file(dir.join(&own[0])).unwrap_or_else(|e| panic!("{e}"));
            let err = session(&dir).check(host, &hosts, false, false).err().map(|e| format!("{e:#}"));
            let err = err.unwrap_or_default();
            assert!(err.contains(&format!("bridge-{host}.pem is missing")), "{err}");
            assert!(err.contains("tct tls-certs --out") && err.contains("--host robot --host pc"), "{err}");
        }
        // Only the shared pair: refused across hosts, taken when told, and on one host.
        let shared = copy("shared", &["ca.pem".into(), "bridge.pem".into(), "bridge-key.pem".into()]);
        let err = session(&shared).check("robot", &hosts, false, false).err().map(|e| format!("{e:#}"));
        assert!(err.as_deref().is_some_and(|e| e.contains("bridge-robot.pem is missing")), "{err:?}");
        session(&shared).check("robot", &hosts, false, true).unwrap_or_else(|e| panic!("{e:#}"));
        session(&shared).check("robot", &hosts[..1], false, false).unwrap_or_else(|e| panic!("{e:#}"));
        // The host's own certificate without the access-control policy: refused before the start.
        let robot = tmp.path().join("robot");
        std::fs::copy(made.join("bridge-robot.pem"), robot.join("bridge-robot.pem")).unwrap_or_else(|e| panic!("{e}"));
        let local = BridgeSession { listen: vec!["tls/127.0.0.1:7447".into()], config: None, ..session(&robot) };
        let err = local.check("robot", &hosts, false, false).err().map(|e| format!("{e:#}"));
        assert!(err.as_deref().is_some_and(|e| e.contains("no access control")), "{err:?}");
    }

    /// Across hosts the gateway waits for its subscribers as long as for the other hosts, and
    /// longer than it does on one host.
    #[test]
    fn the_gateway_waits_for_the_other_hosts() {
        let o = LaunchOptions::wall_run(1, 1.0, "tct_".into());
        let timeout = |graph: &CheckedGraph| {
            settings(graph, &o)
                .into_iter()
                .find_map(|s| match s.role {
                    Role::Gateway(g) => Some(g.subscribers_timeout_s),
                    _ => None,
                })
                .unwrap_or_else(|| panic!("no gateway"))
        };
        let one = Graph::parse(crate::pipeline::graph::DEFAULT_GRAPH).unwrap_or_else(|e| panic!("{e:#}"));
        assert_eq!(timeout(&one), defaults::SUBSCRIBERS_TIMEOUT_S);
        assert_eq!(timeout(&two_hosts()), defaults::SUBSCRIBERS_TIMEOUT_S + defaults::HOST_WAIT_S);
    }
}
