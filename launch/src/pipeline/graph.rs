//! The process graph file (`launch/graph.toml`): which processes run, in which order, with
//! which arguments and core pinning, and which services connect them. It is checked against the
//! contract in `tct_interfaces::services` before anything starts.

use anyhow::{Context, Result, bail};
use serde::Deserialize;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use tct_interfaces::msg::ProcessKind;
use tct_interfaces::services::{self, SERVICES};

/// The default graph, shipped in the binary (the same text as `launch/graph.toml`).
pub const DEFAULT_GRAPH: &str = include_str!("../../graph.toml");

/// A service declaration in the graph.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServiceDecl {
    /// Service key (`robot_state`, `sensor_frame`, ...).
    pub key: String,
    /// Message type it carries (`tct::RobotState`, ...).
    #[serde(rename = "type")]
    pub type_name: String,
}

/// A host of a graph that spans machines (`[[host]]`).
#[derive(Debug, Clone, Deserialize, PartialEq, Eq)]
#[serde(deny_unknown_fields)]
pub struct HostDecl {
    /// Its name (`tct launch --host NAME`, and `host = "NAME"` on its processes).
    pub name: String,
    /// Where its bridge's zenoh session listens.
    #[serde(default)]
    pub zenoh_listen: Vec<String>,
    /// Whom its bridge connects to.
    #[serde(default)]
    pub zenoh_connect: Vec<String>,
    /// A zenoh configuration file for its bridge (relative to the graph file).
    pub zenoh_config: Option<PathBuf>,
    /// Mutual TLS with the certificates in this directory (relative to the graph file).
    pub tls_dir: Option<PathBuf>,
}

/// The name of the one host of a graph without `[[host]]`.
pub const LOCAL_HOST: &str = tct_interfaces::defaults::LOCAL_HOST;

/// Where the bridge of a graph without `[[host]]` listens: this machine only (`tct monitor`
/// connects here unless told otherwise).
pub const LOCAL_ZENOH_ENDPOINT: &str = "tcp/127.0.0.1:7447";

/// A process in the graph.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProcessDecl {
    /// Process name (one of the five).
    pub name: String,
    /// The host it runs on (graphs with `[[host]]`; the bridge runs on every host).
    pub host: Option<String>,
    /// Executable to run (default: the process's binary next to `tct`).
    pub binary: Option<PathBuf>,
    /// Pin to this core.
    pub core: Option<usize>,
    /// Its SCHED_FIFO priority under `tct launch --realtime` (1-49; 0: it stays at normal
    /// priority); default: `pipeline::realtime::default_priority`.
    pub priority: Option<u8>,
    /// What its death causes in a lockstep run (`never`, `on-failure`); default: `tct launch
    /// --restart`.
    pub restart: Option<super::options::RestartPolicy>,
    /// Its restarts before its death ends the run; default: `tct launch --max-restarts`.
    pub max_restarts: Option<u32>,
    /// Extra arguments.
    #[serde(default)]
    pub args: Vec<String>,
    /// Services it subscribes to.
    pub subscribes: Vec<String>,
    /// Services it publishes.
    pub publishes: Vec<String>,
}

/// The graph file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Graph {
    /// Name of the graph.
    pub name: String,
    /// Hosts (none: everything on this machine).
    #[serde(default, rename = "host")]
    pub hosts: Vec<HostDecl>,
    /// Services.
    #[serde(rename = "service")]
    pub services: Vec<ServiceDecl>,
    /// Processes in start order.
    #[serde(rename = "process")]
    pub processes: Vec<ProcessDecl>,
}

/// A checked process.
#[derive(Debug, Clone)]
pub struct Node {
    /// Which process.
    pub kind: ProcessKind,
    /// Its declaration.
    pub decl: ProcessDecl,
    /// Its host (`None`: the bridge, which runs on every host).
    pub host: Option<String>,
}

/// A checked graph.
#[derive(Debug, Clone)]
pub struct CheckedGraph {
    /// Name.
    pub name: String,
    /// Where it came from.
    pub source: String,
    /// Processes in start order.
    pub nodes: Vec<Node>,
    /// Hosts (one, [`LOCAL_HOST`], when the file declares none).
    pub hosts: Vec<HostDecl>,
    /// The graph file's directory: relative paths in it are relative to this.
    pub dir: PathBuf,
}

/// What one host of a graph runs and what its bridge carries.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct HostPlan {
    /// The graph's name.
    pub graph: String,
    /// The host.
    pub host: HostDecl,
    /// Its processes in start order (the bridge first, if the graph has one).
    pub nodes: Vec<Node>,
    /// Its pipeline processes.
    pub local: Vec<ProcessKind>,
    /// Services its bridge forwards to zenoh.
    pub export: Vec<&'static str>,
    /// Of those, the ones no process of another host takes (monitors only): the bridge
    /// forwards them in batches instead of waking on each message.
    pub watched: Vec<&'static str>,
    /// Services its bridge takes from zenoh, with the number of local subscribers.
    pub import: Vec<(&'static str, usize)>,
    /// The gateway's host: the hosts to wait for before the clock starts.
    pub await_hosts: Vec<String>,
    /// Subscribers the gateway waits for on the robot state (if it runs here).
    pub gateway_subscribers: usize,
}

impl PartialEq for Node {
    fn eq(&self, other: &Node) -> bool {
        self.kind == other.kind && self.host == other.host
    }
}
impl Eq for Node {}

impl CheckedGraph {
    /// Whether the graph spans more than one host.
    pub fn multi_host(&self) -> bool {
        self.hosts.len() > 1
    }

    /// The host `name` asks for (`None`: the graph's only host).
    pub fn host(&self, name: Option<&str>) -> Result<&HostDecl> {
        let names = || self.hosts.iter().map(|h| h.name.as_str()).collect::<Vec<_>>().join(", ");
        match name {
            None if self.multi_host() => {
                bail!("graph {} spans the hosts {}: say which one this is with --host NAME", self.name, names())
            }
            None => Ok(&self.hosts[0]),
            Some(n) => self
                .hosts
                .iter()
                .find(|h| h.name == n)
                .with_context(|| format!("--host {n}: graph {} has the hosts {}", self.name, names())),
        }
    }

    /// What `host` runs.
    pub fn plan(&self, host: &HostDecl) -> HostPlan {
        let here = |n: &Node| n.host.as_deref().is_none_or(|h| h == host.name);
        let nodes: Vec<Node> = self.nodes.iter().filter(|n| here(n)).cloned().collect();
        let local: Vec<ProcessKind> =
            nodes.iter().map(|n| n.kind).filter(|k| ProcessKind::PIPELINE.contains(k)).collect();
        let subscribers = |key: &str, local_only: bool| {
            self.nodes
                .iter()
                .filter(|n| n.kind != ProcessKind::ZenohBridge && n.decl.subscribes.iter().any(|s| s == key))
                .filter(|n| !local_only || here(n))
                .count()
        };
        let mut export = Vec::new();
        let mut watched = Vec::new();
        let mut import = Vec::new();
        for spec in services::SERVICES {
            match spec.publisher {
                Some(p) if local.contains(&p) => {
                    let remote = subscribers(spec.key, false) > subscribers(spec.key, true);
                    let monitored = tct_interfaces::zenoh_keys::MONITORED.contains(&spec.key);
                    if remote || monitored {
                        export.push(spec.key);
                    }
                    // Only monitors take it: the bridge need not wake for each message.
                    if !remote && monitored {
                        watched.push(spec.key);
                    }
                }
                Some(_) => {
                    let n = subscribers(spec.key, true);
                    if n > 0 {
                        import.push((spec.key, n));
                    }
                }
                None => {
                    // Statistics are watched even across hosts: a launcher's progress display
                    // may see them a cycle late.
                    export.push(spec.key);
                    watched.push(spec.key);
                    if self.multi_host() {
                        // The other hosts' statistics, for this host's progress display.
                        import.push((spec.key, 0));
                    }
                }
            }
        }
        let gateway_here = local.contains(&ProcessKind::RobotGateway);
        let await_hosts = if gateway_here && self.multi_host() {
            self.hosts.iter().filter(|h| h.name != host.name).map(|h| h.name.clone()).collect()
        } else {
            Vec::new()
        };
        let gateway_subscribers = subscribers(services::ROBOT_STATE.key, true) + usize::from(self.multi_host());
        HostPlan {
            graph: self.name.clone(),
            host: host.clone(),
            nodes,
            local,
            export,
            watched,
            import,
            await_hosts,
            gateway_subscribers,
        }
    }
}

impl Graph {
    /// Reads a graph file (or the default graph when `path` is `None`).
    pub fn load(path: Option<&Path>) -> Result<CheckedGraph> {
        let (text, source) = match path {
            Some(p) => (
                std::fs::read_to_string(p).with_context(|| format!("reading graph {}", p.display()))?,
                p.display().to_string(),
            ),
            None => (DEFAULT_GRAPH.to_string(), "built-in launch/graph.toml".to_string()),
        };
        Graph::parse(&text).with_context(|| format!("graph {source}")).map(|mut g| {
            g.source = source;
            g.dir = path.and_then(Path::parent).map(Path::to_path_buf).unwrap_or_default();
            // A `binary =` is relative to the graph file, as its other paths are, not to
            // wherever the launch is run from.
            for n in &mut g.nodes {
                if let Some(b) = n.decl.binary.as_mut().filter(|b| b.is_relative()) {
                    *b = g.dir.join(&*b);
                }
            }
            g
        })
    }

    /// Parses and checks a graph.
    pub fn parse(text: &str) -> Result<CheckedGraph> {
        let g: Graph = toml::from_str(text)?;
        g.check()
    }

    /// Checks the graph against the interfaces' contract.
    pub fn check(self) -> Result<CheckedGraph> {
        // The cores this process may run on, by id (under `taskset -c 1` that is [1], not [0]).
        let cores: Vec<usize> = core_affinity::get_core_ids().map_or(Vec::new(), |c| c.iter().map(|c| c.id).collect());
        let mut declared = BTreeSet::new();
        for s in &self.services {
            let Some(spec) = services::by_key(&s.key) else {
                let known: Vec<_> = SERVICES.iter().map(|s| s.key).collect();
                bail!("unknown service {:?} (known: {})", s.key, known.join(", "));
            };
            if s.type_name != spec.type_name {
                bail!("service {} carries {}, not {:?}", s.key, spec.type_name, s.type_name);
            }
            if !declared.insert(s.key.clone()) {
                bail!("service {} declared twice", s.key);
            }
        }
        let mut hosts = self.hosts.clone();
        for (i, h) in hosts.iter().enumerate() {
            if !tct_interfaces::zenoh_keys::valid_host(&h.name) {
                bail!("host {:?}: letters, digits, '-' and '_' only", h.name);
            }
            if hosts[..i].iter().any(|o| o.name == h.name) {
                bail!("host {} declared twice", h.name);
            }
        }
        if hosts.is_empty() {
            hosts.push(HostDecl {
                name: LOCAL_HOST.into(),
                // This machine only: `tct monitor` runs here, and a bridge reached from other
                // machines needs mutual TLS and the access-control policy (--zenoh-listen).
                zenoh_listen: vec![LOCAL_ZENOH_ENDPOINT.into()],
                zenoh_connect: Vec::new(),
                zenoh_config: None,
                tls_dir: None,
            });
        }
        let mut nodes: Vec<Node> = Vec::new();
        for p in &self.processes {
            let Some(kind) = ProcessKind::from_name(&p.name) else {
                let known: Vec<_> = ProcessKind::ALL.iter().map(|k| k.name()).collect();
                bail!("unknown process {:?} (known: {})", p.name, known.join(", "));
            };
            if nodes.iter().any(|n| n.kind == kind) {
                bail!("process {} listed twice", p.name);
            }
            if let Some(flag) = p.args.iter().find_map(|a| launcher_owned(a)) {
                bail!(
                    "process {}: args sets {flag}, which tct launch sets itself (use the tct launch option, or \
                     `core = N` for the core)",
                    p.name
                );
            }
            if let Some(core) = p.core
                && !cores.contains(&core)
            {
                bail!(
                    "process {}: core {core} is not one this launch may run on (cores {})",
                    p.name,
                    cores.iter().map(usize::to_string).collect::<Vec<_>>().join(", ")
                );
            }
            if let Some(prio) = p.priority
                && prio > tct_runtime::realtime::MAX_PRIORITY
            {
                bail!(
                    "process {}: priority {prio} is above {}, where the kernel's interrupt threads run (0 keeps it \
                     at normal priority)",
                    p.name,
                    tct_runtime::realtime::MAX_PRIORITY
                );
            }
            for (list, what, expected) in [
                (&p.subscribes, "subscribes to", services::subscribed_by(kind)),
                (&p.publishes, "publishes", services::published_by(kind)),
            ] {
                for key in list {
                    if services::by_key(key).is_none() {
                        bail!("process {} {what} unknown service {key:?}", p.name);
                    }
                    if !declared.contains(key) {
                        bail!("process {} {what} {key}, which the graph does not declare in [[service]]", p.name);
                    }
                }
                let want: BTreeSet<&str> = expected.iter().map(|s| s.key).collect();
                let have: BTreeSet<&str> = list.iter().map(String::as_str).collect();
                if want != have {
                    let want: Vec<_> = want.into_iter().collect();
                    bail!(
                        "process {} {what} [{}], but that process {what} exactly [{}]",
                        p.name,
                        list.join(", "),
                        want.join(", ")
                    );
                }
            }
            let host = match (&p.host, kind) {
                (Some(_), ProcessKind::ZenohBridge) => {
                    bail!("process zenoh-bridge: no host; it runs on every host of the graph")
                }
                (None, ProcessKind::ZenohBridge) => None,
                (Some(h), _) if self.hosts.iter().any(|d| d.name == *h) => Some(h.clone()),
                (Some(h), _) if self.hosts.is_empty() => {
                    bail!("process {} is on host {h:?}, but the graph declares no [[host]]", p.name)
                }
                (Some(h), _) => bail!("process {} is on host {h:?}, which the graph does not declare", p.name),
                (None, _) if self.hosts.len() > 1 => {
                    bail!("process {}: the graph spans hosts, so say which one it runs on (host = \"...\")", p.name)
                }
                (None, _) => Some(hosts[0].name.clone()),
            };
            nodes.push(Node { kind, decl: p.clone(), host });
        }
        for kind in ProcessKind::PIPELINE {
            if !nodes.iter().any(|n| n.kind == kind) {
                bail!("the graph has no {} process; the pipeline needs all of them", kind.name());
            }
        }
        // Start order: the gateway starts the clock, so it comes last; every other process
        // starts after everyone who listens to it, so that no first message is lost.
        if nodes.last().map(|n| n.kind) != Some(ProcessKind::RobotGateway) {
            bail!("robot-gateway must be the last process: it starts the cycle clock once the others are listening");
        }
        for h in &hosts {
            if !nodes.iter().any(|n| n.host.as_deref() == Some(&h.name)) {
                bail!("host {} runs no process", h.name);
            }
        }
        if hosts.len() > 1 && !nodes.iter().any(|n| n.kind == ProcessKind::ZenohBridge) {
            bail!("the graph spans hosts, so it needs the zenoh-bridge process: it carries the edges between them");
        }
        // (Across hosts, the bridges hold the clock until every host is ready.)
        let same_host = |a: &Node, b: &Node| a.host.is_none() || b.host.is_none() || a.host == b.host;
        for (i, n) in nodes.iter().enumerate() {
            for key in &n.decl.publishes {
                for later in nodes[i + 1..].iter().filter(|l| same_host(n, l)) {
                    if later.kind != ProcessKind::RobotGateway && later.decl.subscribes.contains(key) {
                        bail!(
                            "process {} must start after {}, which subscribes to its {key} (list processes downstream first)",
                            n.decl.name,
                            later.decl.name
                        );
                    }
                }
            }
        }
        Ok(CheckedGraph { name: self.name, source: String::new(), nodes, hosts, dir: PathBuf::new() })
    }
}

/// The options `tct launch` gives the processes itself (`process_settings::ProcessSettings::argv`):
/// a graph's `args` may not set them, since a later copy of a flag wins and a graph file could
/// otherwise move a process to another prefix, seed or robot.
pub const LAUNCHER_OWNED: &[&str] = &[
    // Every process.
    "--prefix",
    "--clock",
    "--config",
    "--summary",
    "--prewake-us",
    "--idle-timeout-s",
    "--spin",
    "--core",
    "--rt-priority",
    "--checkpoint-dir",
    "--checkpoint-every-cycles",
    "--checkpoint-key",
    "--restore-cycle",
    // The gateway.
    "--expect-subscribers",
    "--subscribers-timeout-s",
    "--seed",
    "--train-s",
    "--eval-trials",
    "--duration-s",
    "--until-catches",
    "--backend",
    "--robot",
    "--stop-at-target",
    "--record-window",
    "--replay-input",
    "--replay-speed",
    // The brain.
    "--save-brain",
    "--load-brain",
    "--sample-every-s",
    "--network",
    // The bridge.
    "--host",
    "--run-options",
    "--zenoh-listen",
    "--zenoh-connect",
    "--zenoh-config",
    "--tls-dir",
    "--processes",
    "--export",
    "--watch-only",
    "--import",
    "--await-hosts",
    "--await-timeout-s",
    "--graph-hosts",
    "--insecure",
    "--shared-bridge-certificate",
];

/// The launcher-owned flag `arg` sets (`--flag` or `--flag=value`), if any.
pub fn launcher_owned(arg: &str) -> Option<&'static str> {
    let flag = arg.split_once('=').map_or(arg, |(f, _)| f);
    LAUNCHER_OWNED.iter().copied().find(|f| *f == flag)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_graph_is_valid_and_starts_the_gateway_last() {
        let g = Graph::parse(DEFAULT_GRAPH).unwrap_or_else(|e| panic!("{e:#}"));
        assert_eq!(g.nodes.len(), 6);
        assert_eq!(g.nodes.first().map(|n| n.kind), Some(ProcessKind::ZenohBridge));
        assert_eq!(g.nodes.last().map(|n| n.kind), Some(ProcessKind::RobotGateway));
    }

    fn broken(from: &str, to: &str) -> String {
        let text = DEFAULT_GRAPH.replacen(from, to, 1);
        assert_ne!(text, DEFAULT_GRAPH, "{from:?} not in the default graph");
        match Graph::parse(&text) {
            Ok(_) => panic!("accepted a graph with {from:?} -> {to:?}"),
            Err(e) => format!("{e:#}"),
        }
    }

    #[test]
    fn graph_args_cannot_override_what_the_launcher_sets() {
        let with = |args: &str| broken("name = \"dopamine\"", &format!("name = \"dopamine\"\nargs = [{args}]"));
        assert!(with("\"--prefix\", \"tct_bot2_\"").contains("args sets --prefix"), "{}", with("\"--prefix\", \"x\""));
        assert!(with("\"--seed=7\"").contains("args sets --seed"));
        let own = DEFAULT_GRAPH.replacen(
            "name = \"dopamine\"",
            "name = \"dopamine\"\nargs = [\"--stats-every-ms\", \"500\"]",
            1,
        );
        assert!(Graph::parse(&own).is_ok(), "a process's own option is allowed");
    }

    #[test]
    fn bad_graphs_are_refused_with_a_reason() {
        assert!(broken("name = \"tct-brain\"", "name = \"tct-brian\"").contains("unknown process \"tct-brian\""));
        assert!(broken("key = \"spikes\"", "key = \"spikez\"").contains("unknown service \"spikez\""));
        assert!(broken("type = \"tct::MotorFrame\"", "type = \"tct::Motor\"").contains("carries tct::MotorFrame"));
        assert!(broken("subscribes = [\"spikes\"]", "subscribes = [\"reward\"]").contains("exactly [spikes]"));
        assert!(broken("[[process]]", "[[proces]]").contains("unknown field"));
    }

    #[test]
    fn a_core_is_checked_against_the_cores_this_launch_may_use_by_id() {
        let with_core = |core: usize| {
            DEFAULT_GRAPH.replacen("name = \"dopamine\"", &format!("name = \"dopamine\"\ncore = {core}"), 1)
        };
        // On a thread held to its last core only (as under `taskset -c N`): that id is
        // accepted, core 0 refused, although "one core" counts as 1.
        let last = core_affinity::get_core_ids().and_then(|c| c.last().copied()).expect("cores");
        let check = std::thread::spawn(move || {
            assert!(core_affinity::set_for_current(last), "pinning the test thread");
            let ok = Graph::parse(&with_core(last.id)).map(|_| ()).map_err(|e| format!("{e:#}"));
            let zero = Graph::parse(&with_core(0)).map(|_| ()).map_err(|e| format!("{e:#}"));
            (ok, zero)
        });
        let (ok, zero) = check.join().expect("thread");
        ok.unwrap_or_else(|e| panic!("core {} refused: {e}", last.id));
        if last.id != 0 {
            let e = zero.expect_err("core 0 accepted on a thread that may not use it");
            assert!(e.contains(&format!("core 0 is not one this launch may run on (cores {})", last.id)), "{e}");
        }
        assert!(broken("name = \"dopamine\"", "name = \"dopamine\"\ncore = 4096").contains("core 4096 is not one"));
    }

    const TWO_HOSTS: &str = include_str!("../../two_hosts.toml");

    #[test]
    fn the_two_host_graph_plans_each_host_and_its_bridge() {
        let g = Graph::parse(TWO_HOSTS).unwrap_or_else(|e| panic!("{e:#}"));
        assert!(g.multi_host());
        let robot = g.plan(g.host(Some("robot")).unwrap_or_else(|e| panic!("{e:#}")));
        assert_eq!(robot.local, [ProcessKind::RobotGateway]);
        assert_eq!(
            robot.nodes.iter().map(|n| n.kind).collect::<Vec<_>>(),
            [ProcessKind::ZenohBridge, ProcessKind::RobotGateway]
        );
        assert_eq!(robot.export, ["robot_state", "process_stats"]);
        // The other host takes the robot state: its messages wake the bridge one by one.
        assert_eq!(robot.watched, ["process_stats"]);
        assert_eq!(robot.import, [("motor", 1), ("process_stats", 0)]);
        assert_eq!(robot.await_hosts, ["pc"]);
        // No local subscriber: the gateway waits for the bridge, which waits for the PC.
        assert_eq!(robot.gateway_subscribers, 1);
        let pc = g.plan(g.host(Some("pc")).unwrap_or_else(|e| panic!("{e:#}")));
        assert_eq!(pc.local.len(), 4);
        assert_eq!(pc.export, ["reward", "spikes", "motor", "brain_stats", "process_stats"]);
        assert_eq!(pc.watched, ["reward", "spikes", "brain_stats", "process_stats"]);
        assert_eq!(pc.import, [("robot_state", 2), ("process_stats", 0)]);
        assert!(pc.await_hosts.is_empty());
        // One host: what the bridge always carried, nothing taken in, the gateway waits for two.
        let one = Graph::parse(DEFAULT_GRAPH).unwrap_or_else(|e| panic!("{e:#}"));
        let local = one.plan(one.host(None).unwrap_or_else(|e| panic!("{e:#}")));
        assert_eq!(local.export.to_vec(), tct_interfaces::zenoh_keys::MONITORED.to_vec());
        // Only monitors watch them all.
        assert_eq!(local.watched, local.export);
        assert!(local.import.is_empty() && local.await_hosts.is_empty());
        assert_eq!(local.gateway_subscribers, 2);
        assert_eq!(local.host.zenoh_listen, ["tcp/127.0.0.1:7447"]);
    }

    #[test]
    fn bad_host_placements_are_refused_with_a_reason() {
        let refused = |from: &str, to: &str| {
            let text = TWO_HOSTS.replacen(from, to, 1);
            assert_ne!(text, TWO_HOSTS, "{from:?} not in the two-host graph");
            match Graph::parse(&text) {
                Ok(_) => panic!("accepted {from:?} -> {to:?}"),
                Err(e) => format!("{e:#}"),
            }
        };
        assert!(refused("host = \"pc\"", "host = \"laptop\"").contains("does not declare"));
        assert!(refused("host = \"pc\"\n", "").contains("say which one it runs on"));
        assert!(refused("name = \"zenoh-bridge\"", "name = \"zenoh-bridge\"\nhost = \"pc\"").contains("every host"));
        assert!(refused("name = \"pc\"", "name = \"robot\"").contains("declared twice"));
        assert!(refused("name = \"pc\"", "name = \"p c\"").contains("letters, digits"));
        let no_bridge = TWO_HOSTS.replacen("name = \"zenoh-bridge\"", "name = \"zenoh-bridge-gone\"", 1);
        assert!(Graph::parse(&no_bridge).is_err());
        // A host with no process.
        let idle = format!("{TWO_HOSTS}\n[[host]]\nname = \"spare\"\n");
        let idle = idle.replacen("[[host]]\nname = \"spare\"\n", "", 1).replacen(
            "name = \"tct-two-hosts\"\n",
            "name = \"tct-two-hosts\"\n\n[[host]]\nname = \"spare\"\n",
            1,
        );
        assert!(Graph::parse(&idle).err().is_some_and(|e| format!("{e:#}").contains("host spare runs no process")));
        let g = Graph::parse(TWO_HOSTS).unwrap_or_else(|e| panic!("{e:#}"));
        assert!(g.host(None).err().is_some_and(|e| e.to_string().contains("--host NAME")));
        assert!(g.host(Some("moon")).err().is_some_and(|e| e.to_string().contains("robot, pc")));
        // A one-host graph names no host on its processes.
        let text = DEFAULT_GRAPH.replacen("name = \"tct-brain\"", "name = \"tct-brain\"\nhost = \"pc\"", 1);
        assert!(Graph::parse(&text).err().is_some_and(|e| format!("{e:#}").contains("declares no [[host]]")));
    }

    /// A process's restart policy and budget come from the graph, and a wrong value is refused.
    #[test]
    fn a_process_may_carry_its_restart_policy() {
        use crate::pipeline::options::RestartPolicy;
        let text = DEFAULT_GRAPH.replacen(
            "name = \"tct-brain\"",
            "name = \"tct-brain\"\nrestart = \"never\"\nmax_restarts = 1",
            1,
        );
        let g = Graph::parse(&text).unwrap_or_else(|e| panic!("{e:#}"));
        let brain = g.nodes.iter().find(|n| n.kind == ProcessKind::TctBrain).map(|n| &n.decl);
        assert_eq!(brain.map(|d| (d.restart, d.max_restarts)), Some((Some(RestartPolicy::Never), Some(1))));
        let bad = DEFAULT_GRAPH.replacen("name = \"tct-brain\"", "name = \"tct-brain\"\nrestart = \"sometimes\"", 1);
        assert!(Graph::parse(&bad).err().is_some_and(|e| format!("{e:#}").contains("sometimes")));
    }
}
