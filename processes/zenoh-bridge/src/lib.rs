//! The zenoh bridge: the pipeline's hot path stays on iceoryx2; this process carries it to zenoh
//! so it can be watched from another host.
//!
//! - Every exported iceoryx2 service is published on `tct/<robot>/<topic>`, postcard-encoded
//!   behind a version byte (`tct_interfaces::zenoh_keys`).
//! - Every imported key (a service whose producer runs on another host) is decoded and
//!   published into iceoryx2; a payload that does not decode is counted and dropped.
//! - For every process of this host whose iceoryx2 node is alive it holds a liveliness token
//!   `tct/<robot>/alive/<process>`, dropped when the node goes.
//! - `tct/<robot>/status/<process>` answers with the process's latest statistics (JSON):
//!   counters and latency percentiles; `tct/<robot>/bridge/<host>` with the bridge's own
//!   counters.
//! - In a graph across hosts, `tct/<robot>/ready/<host>` says that every process of this host
//!   that takes an input from another host is subscribed; the bridge of the gateway's host
//!   waits for the other hosts' tokens before it lets the gateway start the clock.

pub mod lanes;
pub mod security;

use anyhow::{Context, Result, bail};
use serde::Serialize;
use std::collections::{BTreeMap, BTreeSet};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, mpsc};
use std::time::{Duration, Instant};
use tct_interfaces::msg::{Message, Metric, ProcessKind, ProcessStats};
use tct_interfaces::{services, zenoh_keys};
use tct_runtime::event_loop::{EventLoop, Flow};
use tct_runtime::{CommonArgs, Ipc};
use zenoh::Wait;

/// Command line of the process.
#[derive(Debug, clap::Parser)]
#[command(
    name = "zenoh-bridge",
    version,
    args_override_self = true,
    about = "Pipeline bridge: iceoryx2 services to zenoh, liveliness and status"
)]
pub struct Args {
    /// Options every process takes.
    #[command(flatten)]
    pub common: CommonArgs,
    /// Robot id: the second chunk of every key (`tct/<robot>/...`).
    #[arg(long, default_value = "tct")]
    pub robot: String,
    /// Where the zenoh session listens (repeatable), e.g. tcp/0.0.0.0:7447.
    #[arg(long = "zenoh-listen", value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// Whom the zenoh session connects to (repeatable).
    #[arg(long = "zenoh-connect", value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// A zenoh configuration file (JSON5: access control, TLS) to start from.
    #[arg(long = "zenoh-config", value_name = "PATH")]
    pub zenoh_config: Option<std::path::PathBuf>,
    /// Mutual TLS with the certificates in this directory (`tct tls-certs`), as a bridge.
    #[arg(long = "tls-dir", value_name = "DIR")]
    pub tls_dir: Option<std::path::PathBuf>,
    /// This host's name in the graph.
    #[arg(long, default_value = "local")]
    pub host: String,
    /// The pipeline processes of this host [default: all five].
    #[arg(long, value_delimiter = ',', value_name = "PROCESS,...")]
    pub processes: Vec<String>,
    /// Services to forward to zenoh [default: what `tct monitor` shows].
    #[arg(long, value_delimiter = ',', value_name = "SERVICE,...")]
    pub export: Option<Vec<String>>,
    /// Services to take from zenoh into iceoryx2, each `SERVICE=N` or `SERVICE=N@HOST`: N
    /// processes of this host subscribe to it (the host is ready once they are), and HOST
    /// produces it (with per-host certificates, only HOST's bridge may put it).
    #[arg(long = "import", value_delimiter = ',', value_name = "SERVICE=N[@HOST],...")]
    pub imports: Vec<String>,
    /// The gateway's host: forward nothing (so the gateway does not start) until these hosts
    /// are ready.
    #[arg(long, value_delimiter = ',', value_name = "HOST,...")]
    pub await_hosts: Vec<String>,
    /// How long to wait for `--await-hosts`, s.
    #[arg(long, default_value_t = 120.0)]
    pub await_timeout_s: f64,
    /// The run options of this half of the graph (`tct launch` passes them). The gateway's host
    /// refuses to start with a host whose options differ; empty: no check.
    #[arg(long, default_value = "")]
    pub run_options: String,
    /// Every host of the graph. Control messages (ready tokens, refusals, run options) are
    /// taken only from these hosts' bridges; [default: this host alone, so a one-host graph takes
    /// none from the network].
    #[arg(long, value_delimiter = ',', value_name = "HOST,...")]
    pub graph_hosts: Vec<String>,
    /// Open the zenoh session even when an endpoint reaches beyond loopback without mutual TLS
    /// and the access-control policy (a warning says so on every start).
    #[arg(long)]
    pub insecure: bool,
}

impl Args {
    /// The hosts whose bridges may send this bridge control messages: `--graph-hosts` but this
    /// host.
    pub fn other_hosts(&self) -> Vec<String> {
        self.graph_hosts.iter().filter(|h| **h != self.host).cloned().collect()
    }
}

/// Every host of the graph: `--graph-hosts`, or this host alone.
fn graph_hosts(args: &Args) -> Vec<String> {
    if args.graph_hosts.is_empty() { vec![args.host.clone()] } else { args.graph_hosts.clone() }
}

/// The host named by a key `tct/<robot>/<kind>/<host>` exactly (no wildcard, no other chunk).
fn host_of(key: &str, robot: &str, kind: &str) -> Option<String> {
    let host = key.strip_prefix(&format!("tct/{robot}/{kind}/"))?;
    zenoh_keys::valid_host(host).then(|| host.to_string())
}

/// A zenoh configuration: from a file or the defaults, in `mode` unless the file names one, no
/// multicast scouting, with the given endpoints.
pub fn zenoh_config(
    file: Option<&std::path::Path>,
    mode: &str,
    listen: &[String],
    connect: &[String],
) -> Result<zenoh::Config> {
    let mut cfg = match file {
        Some(p) => zenoh::Config::from_file(p).map_err(|e| anyhow::anyhow!("zenoh config {}: {e}", p.display()))?,
        None => zenoh::Config::default(),
    };
    let set = |cfg: &mut zenoh::Config, k: &str, v: String| {
        cfg.insert_json5(k, &v).map_err(|e| anyhow::anyhow!("zenoh config {k} = {v}: {e}"))
    };
    // A file that names its mode (launch/zenoh/monitor.json5: client) keeps it.
    if file.is_none() || cfg.get_json("mode").map_or(true, |m| m == "null") {
        set(&mut cfg, "mode", format!("{mode:?}"))?;
    }
    set(&mut cfg, "scouting/multicast/enabled", "false".into())?;
    // zenoh's admin space (`@/**`: the session's links, peers and configuration) stays off,
    // whatever a file says: nothing in the pipeline reads it.
    set(&mut cfg, "adminspace/enabled", "false".into())?;
    let default_listen = zenoh::Config::default().get_json("listen/endpoints").ok();
    if !listen.is_empty() {
        set(&mut cfg, "listen/endpoints", serde_json::to_string(listen)?)?;
    } else if cfg.get_json("listen/endpoints").ok() == default_listen {
        // zenoh's peer default, tcp/[::]:0, would open a plain-TCP port on every interface:
        // listen only where told.
        set(&mut cfg, "listen/endpoints", "[]".into())?;
    }
    if !connect.is_empty() {
        set(&mut cfg, "connect/endpoints", serde_json::to_string(connect)?)?;
    }
    Ok(cfg)
}

/// A process's statistics as the status queryable answers them.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct Status {
    /// Process name.
    pub process: String,
    /// Cycles handled.
    pub cycles: u64,
    /// 16 ms deadline misses.
    pub cycle_misses: u64,
    /// 100 ms link deadline misses.
    pub link_misses: u64,
    /// Inputs dropped.
    pub dropped: u64,
    /// Catches.
    pub catches: u64,
    /// Simulated time, s.
    pub sim_s: f64,
    /// Phase.
    pub phase: String,
    /// Latency percentiles by metric, µs: p50, p90, p99, p99.9, max, count.
    pub metrics: BTreeMap<String, [f64; 6]>,
    /// When the bridge received these statistics, ns since the Unix epoch.
    pub received_ns: u64,
}

impl Status {
    /// From a stats message.
    pub fn of(s: &ProcessStats) -> Status {
        let us = |ns: u64| ns as f64 / 1000.0;
        Status {
            process: ProcessKind::from_u8(s.process).map_or("unknown", ProcessKind::name).into(),
            cycles: s.cycles,
            cycle_misses: s.cycle_misses,
            link_misses: s.link_misses,
            dropped: s.dropped,
            catches: s.catches,
            sim_s: s.sim_s,
            phase: tct_interfaces::msg::Phase::from_u8(s.phase).map_or("unknown", |p| p.name()).into(),
            metrics: s
                .metrics
                .iter()
                .filter_map(|m| {
                    Metric::from_u8(m.metric).map(|k| {
                        (
                            k.name().to_string(),
                            [us(m.p50_ns), us(m.p90_ns), us(m.p99_ns), us(m.p999_ns), us(m.max_ns), m.count as f64],
                        )
                    })
                })
                .collect(),
            received_ns: tct_interfaces::msg::now_ns(),
        }
    }
}

/// Encodes a message for zenoh: the version byte, then postcard.
pub fn encode<T: Message + Serialize>(m: &T) -> Result<Vec<u8>> {
    let mut out = vec![zenoh_keys::PAYLOAD_VERSION];
    out.extend(postcard::to_allocvec(m)?);
    Ok(out)
}

/// Decodes a bridged payload; anything but a whole message of this version is an error.
pub fn decode<T: Message + serde::de::DeserializeOwned>(bytes: &[u8]) -> Result<T> {
    let (&v, rest) = bytes.split_first().context("empty payload")?;
    anyhow::ensure!(v == zenoh_keys::PAYLOAD_VERSION, "payload version {v}, not {}", zenoh_keys::PAYLOAD_VERSION);
    let (m, tail) = postcard::take_from_bytes::<T>(rest).map_err(|e| anyhow::anyhow!("payload: {e}"))?;
    anyhow::ensure!(tail.is_empty(), "{} bytes after the message", tail.len());
    Ok(m)
}

/// The bridge's own counters (`tct/<robot>/bridge/<host>`).
#[derive(Debug, Clone, Default, Serialize, serde::Deserialize)]
pub struct BridgeStatus {
    /// Host.
    pub host: String,
    /// Every process of this host that takes an input from another host is subscribed.
    pub ready: bool,
    /// Messages put on zenoh, by service.
    pub exported: BTreeMap<String, u64>,
    /// Payloads taken from zenoh and published into iceoryx2, by service.
    pub imported: BTreeMap<String, u64>,
    /// Payloads that did not decode, dropped, by service.
    pub malformed: BTreeMap<String, u64>,
    /// The last reason a payload was refused.
    pub last_malformed: Option<String>,
    /// Statistics of this host's processes that came back from zenoh (ignored).
    pub echoes: u64,
    /// Services whose stop message has passed.
    pub stopped: BTreeSet<String>,
    /// The run options this half was launched with (`--run-options`).
    #[serde(default)]
    pub run_options: String,
    /// Messages refused by kind: `ready` (a token of a host not in the graph), `refused` (a
    /// refusal from no host of the graph, or after the run started), `run_options` (a reply
    /// that is not a bridge status of the host asked), `ping` (not a ping of `PING_BYTES`),
    /// `pong` (not an echo of one of this bridge's pings), `key` (an input on a key expression
    /// other than its service's own, such as a wildcard).
    #[serde(default)]
    pub refused: BTreeMap<String, u64>,
    /// The key of the last refused message (never its payload).
    #[serde(default)]
    pub last_refused: Option<String>,
}

impl BridgeStatus {
    /// Counts a refused message of `kind` on `key`.
    pub fn refuse(&mut self, kind: &str, key: &str) {
        *self.refused.entry(kind.into()).or_default() += 1;
        self.last_refused = Some(key.into());
    }
}

/// Counts a refused message in the shared status.
fn refuse(status: &Mutex<BridgeStatus>, kind: &str, key: &str) {
    if let Ok(mut s) = status.lock() {
        s.refuse(kind, key);
    }
}

/// What the bridge of one host does, from its arguments.
#[derive(Debug, Clone)]
pub struct Plan {
    /// This host's pipeline processes.
    pub local: Vec<ProcessKind>,
    /// Services to zenoh.
    pub export: Vec<&'static services::ServiceSpec>,
    /// Services from zenoh, with the number of local subscribers to wait for.
    pub import: Vec<(&'static services::ServiceSpec, usize)>,
    /// The producing host of each import, where `--import` names it (`SERVICE=N@HOST`).
    pub producers: Vec<Option<String>>,
}

impl Plan {
    /// The imports bound to their producing host (service key, host), for
    /// [`security::bind_hosts`]; a service every host produces (statistics) is left out. An import
    /// of a service with a producer that does not name its host is an error.
    pub fn bound_imports(&self) -> Result<Vec<(String, String)>> {
        let mut out = Vec::new();
        for ((spec, _), producer) in self.import.iter().zip(&self.producers) {
            if spec.publisher.is_none() {
                continue;
            }
            match producer {
                Some(h) => out.push((spec.key.to_string(), h.clone())),
                None => bail!(
                    "--import {}: with this host's own certificate, the producing host is needed ({}=N@HOST; tct \
                     launch passes it)",
                    spec.key,
                    spec.key
                ),
            }
        }
        Ok(out)
    }

    /// Checks the arguments.
    pub fn of(args: &Args) -> Result<Plan> {
        let spec = |k: &str| services::by_key(k).with_context(|| format!("unknown service {k:?}"));
        let local = if args.processes.is_empty() {
            ProcessKind::PIPELINE.to_vec()
        } else {
            args.processes
                .iter()
                .map(|p| {
                    ProcessKind::from_name(p)
                        .filter(|k| ProcessKind::PIPELINE.contains(k))
                        .with_context(|| format!("--processes: {p:?} is not a pipeline process"))
                })
                .collect::<Result<_>>()?
        };
        let export = match &args.export {
            Some(keys) => keys.iter().map(|k| spec(k)).collect::<Result<Vec<_>>>()?,
            None => zenoh_keys::MONITORED.iter().map(|k| spec(k)).collect::<Result<Vec<_>>>()?,
        };
        let mut import = Vec::new();
        let mut producers = Vec::new();
        for i in &args.imports {
            let (k, n) = i.split_once('=').unwrap_or((i, "0"));
            let (n, producer) = match n.split_once('@') {
                Some((n, h)) => {
                    anyhow::ensure!(zenoh_keys::valid_host(h), "--import {i}: {h:?} is not a host name");
                    (n, Some(h.to_string()))
                }
                None => (n, None),
            };
            let n: usize = n.parse().with_context(|| format!("--import {i}: N must be a number"))?;
            let s = spec(k)?;
            // Only the stats service (one publisher per process) can go both ways: each
            // bridge sends its own host's statistics and takes the others'.
            if export.contains(&s) && s.publisher.is_some() {
                bail!("--import {k}: it is exported too; a service is produced on one host");
            }
            if let Some(p) = s.publisher
                && local.contains(&p)
            {
                bail!("--import {k}: its producer {} runs on this host", p.name());
            }
            if producer.as_deref() == Some(args.host.as_str()) {
                bail!("--import {i}: this host cannot be its producer");
            }
            import.push((s, n));
            producers.push(producer);
        }
        Ok(Plan { local, export, import, producers })
    }
}

/// Runs the bridge.
pub fn run(args: &Args) -> Result<()> {
    anyhow::ensure!(
        zenoh_keys::valid_robot(&args.robot),
        "--robot {:?}: letters, digits, '-' and '_' only",
        args.robot
    );
    anyhow::ensure!(zenoh_keys::valid_host(&args.host), "--host {:?}: letters, digits, '-' and '_' only", args.host);
    let plan = Plan::of(args)?;
    let common = &args.common;
    common.pin()?;
    // Checked before anything else exists: a bridge reachable from other machines needs mutual
    // TLS and the access-control policy, or --insecure.
    let mut cfg = zenoh_config(args.zenoh_config.as_deref(), "peer", &args.listen, &args.connect)?;
    if let Some(dir) = &args.tls_dir
        && security::apply_bridge_tls(&mut cfg, dir, &args.host)?
    {
        // This host's own certificate: its links take each input only from its producing host.
        security::bind_hosts(&mut cfg, &args.robot, &graph_hosts(args), &plan.bound_imports()?)?;
    }
    if let security::Exposure::Insecure { exposed, missing } = security::check_exposure(&cfg, args.insecure)? {
        eprintln!("zenoh-bridge: {}", security::insecure_warning(&exposed, &missing));
    }
    let ipc = Ipc::new(&common.prefix, ProcessKind::ZenohBridge.name())?;
    let session = zenoh::open(cfg).wait().map_err(|e| anyhow::anyhow!("opening the zenoh session: {e}"))?;
    let robot = args.robot.clone();
    let status = Arc::new(Mutex::new(BridgeStatus {
        host: args.host.clone(),
        run_options: args.run_options.clone(),
        ..BridgeStatus::default()
    }));
    let err = |what: &'static str| move |e: zenoh::Error| anyhow::anyhow!("zenoh {what}: {e}");
    let queryable = session.declare_queryable(format!("tct/{robot}/status/*")).wait().map_err(err("queryable"))?;
    let bridge_q =
        session.declare_queryable(zenoh_keys::bridge(&robot, &args.host)).wait().map_err(err("queryable"))?;
    // Inbound: one thread with its own iceoryx2 node publishes what the zenoh subscribers
    // hand it, so a payload from another host reaches its process at once.
    let quit = Arc::new(AtomicBool::new(false));
    let inbound = if plan.import.is_empty() {
        None
    } else {
        let (tx, rx) = mpsc::channel::<(usize, Vec<u8>)>();
        let mut subs = Vec::new();
        for (i, (spec, _)) in plan.import.iter().enumerate() {
            let (tx, status) = (tx.clone(), status.clone());
            let key = zenoh_keys::topic(&robot, spec.key);
            subs.push(
                session
                    .declare_subscriber(key.clone())
                    .callback(move |s| {
                        // Only a put on the service's own key: one on a wildcard that covers it
                        // would pass an access-control rule written for the key.
                        if s.key_expr().as_str() == key {
                            let _ = tx.send((i, s.payload().to_bytes().into_owned()));
                        } else {
                            refuse(&status, "key", s.key_expr().as_str());
                        }
                    })
                    .wait()
                    .map_err(err("subscriber"))?,
            );
        }
        let (created_tx, created) = mpsc::sync_channel::<()>(1);
        let thread = {
            let (prefix, plan, status, quit) = (common.prefix.clone(), plan.clone(), status.clone(), quit.clone());
            let (session, key) = (session.clone(), zenoh_keys::ready(&robot, &args.host));
            std::thread::Builder::new()
                .name("inbound".into())
                .spawn(move || inbound_loop(&prefix, &plan, &status, &quit, &session, &key, &rx, &created_tx))
                .context("starting the inbound thread")?
        };
        // The ready line promises that this bridge's iceoryx2 ports exist: wait for the inbound
        // thread's. If it ended instead, its error is the bridge's.
        if created.recv().is_err() {
            return match thread.join() {
                Ok(Err(e)) => Err(e),
                Ok(Ok(())) => bail!("the inbound thread ended before it created its ports"),
                Err(_) => bail!("the inbound thread panicked"),
            };
        }
        Some((subs, thread))
    };
    if plan.import.is_empty()
        && let Ok(mut s) = status.lock()
    {
        s.ready = true;
    }
    // Every bridge echoes pings at once, from zenoh's own thread; the gateway's host pings the
    // others at 10 Hz (the robot link's rate) for the whole run.
    let echo = {
        let publisher = session
            .declare_publisher(zenoh_keys::pong(&robot, &args.host))
            .express(true)
            .wait()
            .map_err(err("publisher"))?;
        let status = status.clone();
        session
            .declare_subscriber(zenoh_keys::ping(&robot, &args.host))
            .callback(move |s| {
                // Only a ping is echoed: anything else would make this bridge a reflector.
                if s.kind() == zenoh::sample::SampleKind::Put && s.payload().len() == zenoh_keys::PING_BYTES {
                    let _ = publisher.put(s.payload().clone()).wait();
                } else {
                    refuse(&status, "ping", s.key_expr().as_str());
                }
            })
            .wait()
            .map_err(err("subscriber"))?
    };
    let round_trips = Arc::new(Mutex::new(tct_runtime::Metrics::default()));
    let mut pingers = Vec::new();
    for h in &args.await_hosts {
        let (rt, status) = (round_trips.clone(), status.clone());
        let pong = session
            .declare_subscriber(zenoh_keys::pong(&robot, h))
            .callback(move |s| {
                let b = s.payload().to_bytes();
                let now = tct_interfaces::msg::now_ns();
                // An echo of one of this bridge's pings: a ping's size, sent at most 10 s ago.
                let sent = (b.len() == zenoh_keys::PING_BYTES)
                    .then(|| b.get(..8).and_then(|t| <[u8; 8]>::try_from(t).ok()).map(u64::from_le_bytes))
                    .flatten()
                    .filter(|t| *t <= now && now - t < 10_000_000_000);
                match sent {
                    Some(t) => {
                        if let Ok(mut m) = rt.lock() {
                            m.record_span(Metric::ZenohRoundTrip, t, now);
                        }
                    }
                    None => refuse(&status, "pong", s.key_expr().as_str()),
                }
            })
            .wait()
            .map_err(err("subscriber"))?;
        let ping =
            session.declare_publisher(zenoh_keys::ping(&robot, h)).express(true).wait().map_err(err("publisher"))?;
        pingers.push((ping, pong));
    }
    let ping_all = || {
        for (p, _) in &pingers {
            let mut b = vec![0u8; zenoh_keys::PING_BYTES];
            b[..8].copy_from_slice(&tct_interfaces::msg::now_ns().to_le_bytes());
            let _ = p.put(b).wait();
        }
    };
    let outbound = || -> Result<Vec<Box<dyn lanes::Outbound>>> {
        plan.export.iter().map(|s| lanes::outbound(&ipc, &session, &robot, s)).collect()
    };
    // The outbound lanes subscribe to local services. On the gateway's host those subscriptions
    // are what the gateway waits for before its first cycle (they stand for the other hosts), so
    // they are made only once every other host is ready, which comes after this bridge's ready
    // line: the launcher starts the gateway after the bridge, and the other hosts may take
    // longer (`--host-wait-s`) than the launcher waits for a ready line. Everything else exists
    // by now. Every other bridge makes its lanes before it says it is ready.
    let mut early_outs = if args.await_hosts.is_empty() { Some(outbound()?) } else { None };
    tct_runtime::announce_ready(ProcessKind::ZenohBridge);
    let cx = lanes::Context { local: &plan.local, status: &status };
    let mut latest: BTreeMap<String, Status> = BTreeMap::new();
    let answer = |latest: &BTreeMap<String, Status>| -> Result<()> {
        while let Ok(Some(q)) = queryable.try_recv() {
            let name = q.key_expr().as_str().rsplit('/').next().unwrap_or_default().to_string();
            for (process, st) in latest.iter().filter(|(p, _)| name == "*" || **p == name) {
                let _ = q.reply(zenoh_keys::status(&robot, process), serde_json::to_vec(st)?).wait();
            }
        }
        while let Ok(Some(q)) = bridge_q.try_recv() {
            let body = status.lock().map(|s| serde_json::to_vec(&*s)).map_err(|_| anyhow::anyhow!("status lock"))??;
            let _ = q.reply(zenoh_keys::bridge(&robot, &args.host), body).wait();
        }
        Ok(())
    };
    let ended = 'run: {
        // The gateway's host: the gateway waits for this bridge's subscriber on the robot
        // state, which exists only once every other host is ready.
        if !args.await_hosts.is_empty() {
            let start = Instant::now();
            let mut said = false;
            loop {
                let mut ready = BTreeSet::new();
                let replies = session
                    .liveliness()
                    .get(zenoh_keys::ready(&robot, "*"))
                    .timeout(Duration::from_millis(500))
                    .wait()
                    .map_err(err("liveliness get"))?;
                while let Ok(reply) = replies.recv() {
                    if let Ok(s) = reply.result() {
                        ready.extend(host_of(s.key_expr().as_str(), &robot, "ready"));
                    }
                }
                let missing: Vec<&String> = args.await_hosts.iter().filter(|h| !ready.contains(*h)).collect();
                if missing.is_empty() && same_run_options(&session, &robot, args, &status)? {
                    break;
                }
                if !said && start.elapsed() > Duration::from_secs(2) {
                    said = true;
                    eprintln!("zenoh-bridge: waiting for host(s) {:?} (tct launch --host on each)", missing);
                }
                if start.elapsed().as_secs_f64() > args.await_timeout_s {
                    bail!("host(s) {missing:?} not ready after {:.0} s", args.await_timeout_s);
                }
                answer(&latest)?;
                if ipc.node.wait(Duration::from_millis(50)).is_err() || tct_runtime::signals::requested() {
                    break 'run tct_runtime::event_loop::Ended::Interrupted;
                }
            }
        }
        let outs = match early_outs.take() {
            Some(outs) => outs,
            None => outbound()?,
        };
        let listeners: Vec<_> = outs.iter().map(|o| o.listener()).collect();
        // The services whose stop message ends the bridge: the chain services it carries.
        let chain: Vec<&str> = plan
            .export
            .iter()
            .map(|s| s.key)
            .chain(plan.import.iter().map(|(s, _)| s.key))
            .filter(|k| lanes::CHAIN.contains(k))
            .collect();
        let mut tokens: BTreeMap<String, zenoh::liveliness::LivelinessToken> = BTreeMap::new();
        let mut next_poll = Instant::now();
        // Across hosts: a host whose bridge goes away before the run's end takes its half of the
        // graph with it, so this half stops too (after a grace period: at the end the other
        // bridge may leave just before its last messages are counted here).
        let hosts_sub = session
            .liveliness()
            .declare_subscriber(zenoh_keys::ready(&robot, "*"))
            .history(true)
            .wait()
            .map_err(err("liveliness subscriber"))?;
        let mut lost: BTreeMap<String, Instant> = BTreeMap::new();
        let others = args.other_hosts();
        let refused =
            session.declare_subscriber(zenoh_keys::refused(&robot, &args.host)).wait().map_err(err("subscriber"))?;
        let mut last_ping = Instant::now();
        let el = EventLoop { spin: false, prewake: Duration::ZERO, input_period: None };
        let mut statuses = Vec::new();
        let mut step = || -> Result<Flow> {
            let mut got = false;
            for o in &outs {
                got |= o.pump(&cx, &mut statuses)?;
            }
            for st in statuses.drain(..) {
                latest.insert(st.process.clone(), st);
            }
            answer(&latest)?;
            // A ping right after the cycle's messages went out, at most every 100 ms: it crosses
            // the link when the hops do (every 200 ms when nothing flows).
            let since = last_ping.elapsed();
            if (got && since >= Duration::from_millis(100)) || since >= Duration::from_millis(200) {
                last_ping = Instant::now();
                ping_all();
            }
            if Instant::now() >= next_poll {
                next_poll = Instant::now() + Duration::from_millis(100);
                let alive = tct_runtime::ipc::alive_nodes(&common.prefix)?;
                for kind in &plan.local {
                    let name = kind.name();
                    let up = alive.iter().any(|n| n == name);
                    if up && !tokens.contains_key(name) {
                        let t = session
                            .liveliness()
                            .declare_token(zenoh_keys::alive(&robot, name))
                            .wait()
                            .map_err(err("liveliness token"))?;
                        tokens.insert(name.to_string(), t);
                    } else if !up {
                        if let Some(t) = tokens.remove(name) {
                            let _ = t.undeclare().wait();
                        }
                        latest.remove(name);
                    }
                }
            }
            let done = status.lock().is_ok_and(|s| !chain.is_empty() && chain.iter().all(|k| s.stopped.contains(*k)));
            if done {
                return Ok(Flow::Stop);
            }
            while let Ok(Some(t)) = hosts_sub.try_recv() {
                // Only a token on a graph host's own key (not a wildcard that covers it); only the
                // graph's own hosts can leave it.
                let host = host_of(t.key_expr().as_str(), &robot, "ready").unwrap_or_default();
                if host == args.host {
                    continue;
                }
                if !others.contains(&host) {
                    refuse(&status, "ready", t.key_expr().as_str());
                    continue;
                }
                match t.kind() {
                    zenoh::sample::SampleKind::Delete => lost.insert(host, Instant::now()),
                    zenoh::sample::SampleKind::Put => lost.remove(&host),
                };
            }
            while let Ok(Some(why)) = refused.try_recv() {
                // A refusal names the refusing host and nothing else; it is taken only from a
                // host of the graph, only by a host that does not hold the clock itself, and only
                // before the run started (the gateway's host refuses while it holds the clock).
                // The reason shown is this host's own.
                let from = String::from_utf8_lossy(&why.payload().to_bytes()).into_owned();
                let started = status
                    .lock()
                    .map(|s| s.imported.keys().any(|k| lanes::CHAIN.contains(&k.as_str())))
                    .unwrap_or(true);
                match others.iter().find(|h| **h == from) {
                    Some(host)
                        if why.kind() == zenoh::sample::SampleKind::Put
                            && !started
                            && args.await_hosts.is_empty()
                            && why.key_expr().as_str() == zenoh_keys::refused(&robot, &args.host) =>
                    {
                        bail!(
                            "host {host} refused this host's run options ({}): give every host's `tct launch` the same \
                         run options; see host {host}'s output",
                            args.run_options
                        )
                    }
                    _ => refuse(&status, "refused", why.key_expr().as_str()),
                }
            }
            if let Some((host, _)) = lost.iter().find(|(_, t)| t.elapsed() > Duration::from_secs(2)) {
                bail!("host {host} left the graph before the run's end (its bridge is gone)");
            }
            Ok(Flow::Continue { wake_at: Some(next_poll), got_input: got })
        };
        let ended = el.run(&ipc, &listeners, &mut step)?;
        // What is still queued goes out before the session closes.
        for o in &outs {
            o.pump(&cx, &mut Vec::new())?;
        }
        drop(tokens);
        ended
    };
    quit.store(true, Ordering::Relaxed);
    if let Some((subs, thread)) = inbound {
        drop(subs);
        match thread.join() {
            Ok(r) => r?,
            Err(_) => bail!("the inbound thread panicked"),
        }
    }
    // Let the last puts leave before the links close.
    std::thread::sleep(Duration::from_millis(100));
    drop((echo, pingers));
    let _ = session.close().wait();
    if let Some(path) = &common.summary {
        let metrics = round_trips.lock().map_err(|_| anyhow::anyhow!("metrics lock"))?.clone();
        let mut s = tct_runtime::Summary::new(ProcessKind::ZenohBridge.name(), ended.name(), &metrics);
        s.result = serde_json::to_value(&*status.lock().map_err(|_| anyhow::anyhow!("status lock"))?)?;
        s.write(path)?;
    }
    Ok(())
}

/// Whether every host in `--await-hosts` answers with this bridge's run options; an error names
/// the first host whose options differ. `false` while a host has not answered yet.
///
/// Only a reply on that host's own key that is a bridge status of that host counts (others are
/// refused and counted). The error names the options that differ, with this host's values: what
/// the other host sent is never shown (its own output names its options).
fn same_run_options(session: &zenoh::Session, robot: &str, args: &Args, status: &Mutex<BridgeStatus>) -> Result<bool> {
    if args.run_options.is_empty() {
        return Ok(true);
    }
    for h in &args.await_hosts {
        let key = zenoh_keys::bridge(robot, h);
        let replies = session
            .get(&key)
            .timeout(Duration::from_millis(500))
            .wait()
            .map_err(|e| anyhow::anyhow!("zenoh get: {e}"))?;
        let mut answers = Vec::new();
        while let Ok(reply) = replies.recv() {
            let Ok(sample) = reply.into_result() else { continue };
            let theirs = (sample.key_expr().as_str() == key)
                .then(|| serde_json::from_slice::<BridgeStatus>(&sample.payload().to_bytes()).ok())
                .flatten()
                .filter(|b| b.host == *h);
            match theirs {
                Some(b) => answers.push(b.run_options),
                None => refuse(status, "run_options", sample.key_expr().as_str()),
            }
        }
        if answers.is_empty() {
            return Ok(false);
        }
        if let Some(t) = answers.iter().find(|t| !t.is_empty() && **t != args.run_options) {
            let differ = differing_options(&args.run_options, t);
            let (me, ours) = (&args.host, &args.run_options);
            // That host stops too (it shows its own options); the put needs a moment to leave.
            let _ = session.put(zenoh_keys::refused(robot, h), me.as_bytes()).wait();
            std::thread::sleep(Duration::from_millis(300));
            bail!(
                "host {h} was launched with other run options: they differ in {} (host {me}: {ours}); give every \
                 host's `tct launch` the same run options (host {h}'s output names its own)",
                differ.join(", ")
            );
        }
    }
    Ok(true)
}

/// The names of the options of `ours` (`name=value ...`) whose value `theirs` does not share,
/// as this host spells them; `["options"]` if none of them differs by name (the text does).
fn differing_options<'a>(ours: &'a str, theirs: &str) -> Vec<&'a str> {
    let pairs = |s: &str| -> Vec<(String, String)> {
        s.split_whitespace().filter_map(|p| p.split_once('=').map(|(k, v)| (k.to_string(), v.to_string()))).collect()
    };
    let theirs = pairs(theirs);
    let differ: Vec<&str> = ours
        .split_whitespace()
        .filter_map(|p| p.split_once('='))
        .filter(|(k, v)| !theirs.iter().any(|(tk, tv)| tk == k && tv == v))
        .map(|(k, _)| k)
        .collect();
    if differ.is_empty() { vec!["options"] } else { differ }
}

/// The inbound thread: decodes what the zenoh subscribers received and publishes it into
/// iceoryx2; declares this host ready once every imported service has its subscribers. Sends on
/// `created` once its iceoryx2 ports exist.
#[allow(clippy::too_many_arguments)] // one thread's whole context; a struct would only rename it
fn inbound_loop(
    prefix: &str,
    plan: &Plan,
    status: &Mutex<BridgeStatus>,
    quit: &AtomicBool,
    session: &zenoh::Session,
    ready_key: &str,
    rx: &mpsc::Receiver<(usize, Vec<u8>)>,
    created: &mpsc::SyncSender<()>,
) -> Result<()> {
    let ipc = Ipc::new(prefix, "zenoh-bridge-in")?;
    let mut lanes: Vec<Box<dyn lanes::Inbound>> =
        plan.import.iter().map(|(s, _)| lanes::inbound(&ipc, s)).collect::<Result<_>>()?;
    let _ = created.send(());
    let cx = lanes::Context { local: &plan.local, status };
    let mut token = None;
    loop {
        // Ready once the local subscribers are there and a link to another bridge is up: the
        // token is then a new declaration that follows this bridge's subscriber declarations
        // on the link, so the gateway's host cannot see the token before it knows where to
        // send the robot state (declared before the link, it could travel in the link's
        // initial burst ahead of them, and the first cycle would be lost).
        if token.is_none()
            && lanes.iter().zip(&plan.import).all(|(l, (_, want))| l.subscribers() >= *want)
            && session.info().peers_zid().wait().next().is_some()
        {
            token = Some(
                session
                    .liveliness()
                    .declare_token(ready_key)
                    .wait()
                    .map_err(|e| anyhow::anyhow!("zenoh ready token: {e}"))?,
            );
            if let Ok(mut s) = status.lock() {
                s.ready = true;
            }
        }
        match rx.recv_timeout(Duration::from_millis(if token.is_some() { 100 } else { 5 })) {
            Ok((i, bytes)) => {
                let lane = &mut lanes[i];
                let key = lane.key();
                let d = lane.deliver(&bytes, &cx)?;
                if let Ok(mut s) = status.lock() {
                    match d {
                        lanes::Delivery::Sent { stops } => {
                            *s.imported.entry(key.into()).or_default() += 1;
                            if stops {
                                s.stopped.insert(key.into());
                            }
                        }
                        lanes::Delivery::Echo => s.echoes += 1,
                        lanes::Delivery::Malformed(why) => {
                            *s.malformed.entry(key.into()).or_default() += 1;
                            s.last_malformed = Some(format!("{key}: {why}"));
                        }
                    }
                }
            }
            Err(mpsc::RecvTimeoutError::Timeout) if !quit.load(Ordering::Relaxed) => {}
            Err(_) => return Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tct_interfaces::msg::{BrainStats, RobotState, SpikeCounts};

    #[test]
    fn payloads_round_trip_and_malformed_ones_are_refused() {
        let mut m = RobotState::default();
        m.header.cycle = 42;
        m.robot_cm = 12.5;
        m.catches = 3;
        let bytes = encode(&m).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(bytes[0], zenoh_keys::PAYLOAD_VERSION);
        assert_eq!(decode::<RobotState>(&bytes).ok(), Some(m));
        // Every truncation, another version, trailing bytes, garbage, empty.
        for n in 0..bytes.len() {
            assert!(decode::<RobotState>(&bytes[..n]).is_err(), "truncated to {n}");
        }
        let mut v2 = bytes.clone();
        v2[0] = 2;
        assert!(decode::<RobotState>(&v2).is_err());
        let mut long = bytes.clone();
        long.push(0);
        assert!(decode::<RobotState>(&long).is_err());
        assert!(decode::<RobotState>(&[1, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0x7F]).is_err());
        // A valid payload of another type is not this type.
        let spikes = encode(&SpikeCounts::default()).unwrap_or_else(|e| panic!("{e}"));
        assert!(decode::<BrainStats>(&spikes).is_err());
    }

    #[test]
    fn differing_options_are_named_as_this_host_spells_them() {
        let ours = "seed=6 train-s=40 clock=lockstep";
        assert_eq!(differing_options(ours, "seed=7 train-s=40 clock=lockstep"), ["seed"]);
        assert_eq!(differing_options(ours, "train-s=41 clock=lockstep"), ["seed", "train-s"]);
        assert_eq!(differing_options(ours, "bye bye"), ["seed", "train-s", "clock"]);
        assert_eq!(differing_options(ours, "seed=6 train-s=40 clock=lockstep x=1"), ["options"]);
    }
}
