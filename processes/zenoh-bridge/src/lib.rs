//! The zenoh bridge: the pipeline's hot path stays on iceoryx2; this process carries it to zenoh
//! so it can be watched from another host.
//!
//! - Every forwarded iceoryx2 service is published on `tct/<robot>/<topic>`, postcard-encoded
//!   behind a version byte (`tct_interfaces::zenoh_keys`).
//! - For every process of the graph whose iceoryx2 node is alive it holds a liveliness token
//!   `tct/<robot>/alive/<process>`, dropped when the node goes.
//! - `tct/<robot>/status/<process>` answers with the process's latest statistics (JSON):
//!   counters and latency percentiles.

use anyhow::{Context, Result};
use serde::Serialize;
use std::collections::BTreeMap;
use std::time::{Duration, Instant};
use tct_interfaces::msg::{
    BrainStats, Message, Metric, MotorFrame, ProcessKind, ProcessStats, RewardSignal, RobotState, SpikeCounts,
};
use tct_interfaces::zenoh_keys;
use tct_runtime::event_loop::{EventLoop, Flow};
use tct_runtime::{CommonArgs, Ipc, Receiver};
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
}

/// A zenoh configuration: from a file or the defaults, peer mode, no multicast scouting, with
/// the given endpoints.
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
    set(&mut cfg, "mode", format!("{mode:?}"))?;
    set(&mut cfg, "scouting/multicast/enabled", "false".into())?;
    if !listen.is_empty() {
        set(&mut cfg, "listen/endpoints", serde_json::to_string(listen)?)?;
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

struct Forward<T: Message> {
    rx: Receiver<T>,
    publisher: zenoh::pubsub::Publisher<'static>,
}

impl<T: Message + Serialize> Forward<T> {
    fn drain(&self, mut also: impl FnMut(&T)) -> Result<bool> {
        let mut any = false;
        while let Some(m) = self.rx.try_recv()? {
            any = true;
            also(&m);
            self.publisher.put(encode(&m)?).wait().map_err(|e| anyhow::anyhow!("zenoh put: {e}"))?;
        }
        Ok(any)
    }
}

/// Runs the bridge.
pub fn run(args: &Args) -> Result<()> {
    anyhow::ensure!(
        zenoh_keys::valid_robot(&args.robot),
        "--robot {:?}: letters, digits, '-' and '_' only",
        args.robot
    );
    let common = &args.common;
    common.pin()?;
    let ipc = Ipc::new(&common.prefix, "zenoh-bridge")?;
    let session = zenoh::open(zenoh_config(args.zenoh_config.as_deref(), "peer", &args.listen, &args.connect)?)
        .wait()
        .map_err(|e| anyhow::anyhow!("opening the zenoh session: {e}"))?;
    let robot = args.robot.clone();
    let publisher = |topic: &str| -> Result<zenoh::pubsub::Publisher<'static>> {
        session
            .declare_publisher(zenoh_keys::topic(&robot, topic))
            .wait()
            .map_err(|e| anyhow::anyhow!("zenoh publisher {topic}: {e}"))
    };
    let robot_state = Forward::<RobotState> {
        rx: ipc.receiver(&tct_interfaces::services::ROBOT_STATE)?,
        publisher: publisher("robot_state")?,
    };
    let reward = Forward::<RewardSignal> {
        rx: ipc.receiver(&tct_interfaces::services::REWARD)?,
        publisher: publisher("reward")?,
    };
    let spikes = Forward::<SpikeCounts> {
        rx: ipc.receiver(&tct_interfaces::services::SPIKES)?,
        publisher: publisher("spikes")?,
    };
    let motor =
        Forward::<MotorFrame> { rx: ipc.receiver(&tct_interfaces::services::MOTOR)?, publisher: publisher("motor")? };
    let brain = Forward::<BrainStats> {
        rx: ipc.receiver(&tct_interfaces::services::BRAIN_STATS)?,
        publisher: publisher("brain_stats")?,
    };
    let stats = Forward::<ProcessStats> {
        rx: ipc.receiver(&tct_interfaces::services::PROCESS_STATS)?,
        publisher: publisher("process_stats")?,
    };
    let queryable = session
        .declare_queryable(format!("tct/{robot}/status/*"))
        .wait()
        .map_err(|e| anyhow::anyhow!("zenoh queryable: {e}"))?;
    let mut latest: BTreeMap<String, Status> = BTreeMap::new();
    let mut tokens: BTreeMap<String, zenoh::liveliness::LivelinessToken> = BTreeMap::new();
    let mut next_poll = Instant::now();
    tct_runtime::announce_ready(ProcessKind::ZenohBridge);
    let listeners = [
        &robot_state.rx.listener,
        &reward.rx.listener,
        &spikes.rx.listener,
        &motor.rx.listener,
        &brain.rx.listener,
        &stats.rx.listener,
    ];
    let el = EventLoop { spin: false, prewake: Duration::ZERO, input_period: None };
    let mut stopped = false;
    let mut step = || -> Result<Flow> {
        // The schedule's stop message ends the bridge with the graph.
        let mut got = robot_state.drain(|s| stopped |= s.episode.stops())?;
        got |= reward.drain(|_| {})?;
        got |= spikes.drain(|_| {})?;
        got |= motor.drain(|_| {})?;
        got |= brain.drain(|_| {})?;
        got |= stats.drain(|s| {
            let st = Status::of(s);
            latest.insert(st.process.clone(), st);
        })?;
        while let Ok(Some(q)) = queryable.try_recv() {
            let name = q.key_expr().as_str().rsplit('/').next().unwrap_or_default().to_string();
            for (process, st) in latest.iter().filter(|(p, _)| name == "*" || **p == name) {
                let _ = q.reply(zenoh_keys::status(&robot, process), serde_json::to_vec(st)?).wait();
            }
        }
        if Instant::now() >= next_poll {
            next_poll = Instant::now() + Duration::from_millis(100);
            let alive = tct_runtime::ipc::alive_nodes(&common.prefix)?;
            for kind in ProcessKind::PIPELINE {
                let name = kind.name();
                let up = alive.iter().any(|n| n == name);
                if up && !tokens.contains_key(name) {
                    let t = session
                        .liveliness()
                        .declare_token(zenoh_keys::alive(&robot, name))
                        .wait()
                        .map_err(|e| anyhow::anyhow!("liveliness token: {e}"))?;
                    tokens.insert(name.to_string(), t);
                } else if !up {
                    if let Some(t) = tokens.remove(name) {
                        let _ = t.undeclare().wait();
                    }
                    latest.remove(name);
                }
            }
        }
        if stopped {
            return Ok(Flow::Stop);
        }
        Ok(Flow::Continue { wake_at: Some(next_poll), got_input: got })
    };
    let ended = el.run(&ipc, &listeners, &mut step)?;
    drop(tokens);
    let _ = session.close().wait();
    if let Some(path) = &common.summary {
        tct_runtime::Summary::new(ProcessKind::ZenohBridge.name(), ended.name(), &tct_runtime::Metrics::default())
            .write(path)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
