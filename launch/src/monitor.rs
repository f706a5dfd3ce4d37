//! `tct monitor`: watch a running graph over zenoh, from this host or another. Read-only: it
//! declares no publisher, only queries and subscribers.

use anyhow::Result;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::time::{Duration, Instant};
use tct_interfaces::msg::{BrainStats, Phase, RobotState};
use tct_interfaces::wire::{BridgeStatus, Status, decode};
use tct_interfaces::{GROUPS, Pathway, zenoh_keys};
use zenoh::Wait;
use zenoh_bridge::zenoh_config;

/// What the brain reported last.
#[derive(Debug, Clone, Serialize)]
pub struct BrainView {
    /// Simulated time, s.
    pub sim_s: f64,
    /// Phase.
    pub phase: String,
    /// The four pathway weights, mV.
    pub weights_mv: BTreeMap<&'static str, f32>,
    /// Firing rate per group, Hz.
    pub rates_hz: BTreeMap<&'static str, f32>,
    /// Mean phasic dopamine.
    pub dopamine: f32,
}

/// What the robot reported last.
#[derive(Debug, Clone, Serialize)]
pub struct RobotView {
    /// Cycle.
    pub cycle: u64,
    /// Robot position, cm.
    pub robot_cm: f32,
    /// Target position, cm.
    pub target_cm: f32,
    /// Right and left readings, cm (null: nothing in range).
    pub right_cm: Option<f32>,
    /// Left reading.
    pub left_cm: Option<f32>,
    /// Catches so far.
    pub catches: u64,
}

/// One look at the graph.
#[derive(Debug, Clone, Serialize)]
pub struct Snapshot {
    /// Robot id.
    pub robot: String,
    /// Processes with a liveliness token.
    pub alive: Vec<String>,
    /// Their status.
    pub processes: BTreeMap<String, Status>,
    /// Cycles per second seen on the robot state.
    pub cycle_rate_hz: Option<f64>,
    /// The brain.
    pub brain: Option<BrainView>,
    /// The robot.
    pub robot_state: Option<RobotView>,
    /// Payloads on the watched keys that did not decode.
    pub undecodable: u64,
    /// The bridges by host: what they forwarded, received and dropped.
    pub bridges: BTreeMap<String, BridgeStatus>,
}

/// Opens a read-only session to `connect`, from a configuration file (e.g.
/// launch/zenoh/monitor.json5) and with mutual TLS as a monitor when given.
pub fn session(
    connect: &[String],
    file: Option<&std::path::Path>,
    tls_dir: Option<&std::path::Path>,
) -> Result<zenoh::Session> {
    // A client: the bridge it connects to routes everything of the graph to it, other hosts'
    // bridges included (a peer would only hear from the peers it reaches itself).
    let mut cfg = zenoh_config(file, "client", &[], connect)?;
    // It reaches the graph through the bridges it is told of, and takes no part in gossip.
    zenoh_bridge::session::without_gossip(&mut cfg)?;
    if let Some(dir) = tls_dir {
        zenoh_bridge::security::apply_tls(&mut cfg, dir, zenoh_bridge::security::Role::Monitor)?;
    }
    zenoh::open(cfg).wait().map_err(|e| {
        let m = zenoh_bridge::session::zenoh_message(&e);
        // Nothing at the endpoint: say where a graph would be (not for a TLS or configuration
        // error, which has its own reason).
        let hint = if m.contains("Unable to connect") {
            format!(
                " (is a graph's bridge listening at {}? `tct launch` listens at {} by default)",
                connect.join(", "),
                crate::pipeline::graph::LOCAL_ZENOH_ENDPOINT
            )
        } else {
            String::new()
        };
        anyhow::anyhow!("opening the zenoh session: {m}{hint}")
    })
}

/// Takes one snapshot, watching the data keys for `window`.
pub fn snapshot(s: &zenoh::Session, robot: &str, window: Duration) -> Result<Snapshot> {
    let err = |e: zenoh::Error| anyhow::anyhow!("zenoh: {}", zenoh_bridge::session::zenoh_message(&e));
    let brain_sub = s.declare_subscriber(zenoh_keys::topic(robot, "brain_stats")).wait().map_err(err)?;
    let robot_sub = s.declare_subscriber(zenoh_keys::topic(robot, "robot_state")).wait().map_err(err)?;
    let start = Instant::now();
    let mut brain: Option<BrainStats> = None;
    let mut rate = CycleRate::default();
    let mut last: Option<RobotState> = None;
    let mut undecodable = 0;
    while start.elapsed() < window {
        if let Ok(Some(sample)) = brain_sub.recv_timeout(Duration::from_millis(5)) {
            match decode::<BrainStats>(&sample.payload().to_bytes()) {
                Ok(b) => brain = Some(b),
                Err(_) => undecodable += 1,
            }
        }
        while let Ok(Some(sample)) = robot_sub.try_recv() {
            match decode::<RobotState>(&sample.payload().to_bytes()) {
                Ok(r) => {
                    rate.saw(r.header.cycle, Instant::now());
                    last = Some(r);
                }
                Err(_) => undecodable += 1,
            }
        }
    }
    let mut alive: Vec<String> = Vec::new();
    let replies =
        s.liveliness().get(format!("tct/{robot}/alive/*")).timeout(Duration::from_secs(2)).wait().map_err(err)?;
    while let Ok(reply) = replies.recv() {
        if let Ok(sample) = reply.result() {
            alive.push(sample.key_expr().as_str().rsplit('/').next().unwrap_or_default().to_string());
        }
    }
    alive.sort();
    let mut processes = BTreeMap::new();
    let replies = s.get(format!("tct/{robot}/status/*")).timeout(Duration::from_secs(2)).wait().map_err(err)?;
    while let Ok(reply) = replies.recv() {
        if let Ok(sample) = reply.result()
            && let Ok(st) = serde_json::from_slice::<Status>(&sample.payload().to_bytes())
        {
            processes.insert(st.process.clone(), st);
        }
    }
    let mut bridges = BTreeMap::new();
    let replies = s.get(zenoh_keys::bridge(robot, "*")).timeout(Duration::from_secs(2)).wait().map_err(err)?;
    while let Ok(reply) = replies.recv() {
        if let Ok(sample) = reply.result()
            && let Ok(b) = serde_json::from_slice::<BridgeStatus>(&sample.payload().to_bytes())
        {
            bridges.insert(b.host.clone(), b);
        }
    }
    let cycle_rate_hz = rate.hz();
    Ok(Snapshot {
        robot: robot.into(),
        alive,
        processes,
        cycle_rate_hz,
        brain: brain.map(|b| BrainView {
            sim_s: b.sim_s,
            phase: Phase::from_u8(b.phase).map_or("unknown", Phase::name).into(),
            weights_mv: Pathway::ALL.iter().map(|p| p.name()).zip(b.weights_mv).collect(),
            rates_hz: GROUPS.iter().map(|g| g.name()).zip(b.rates_hz).collect(),
            dopamine: b.dopamine,
        }),
        robot_state: last.map(|r| {
            let reading = r.reading();
            RobotView {
                cycle: r.header.cycle,
                robot_cm: r.robot_cm,
                target_cm: r.target_cm,
                right_cm: reading.right_cm,
                left_cm: reading.left_cm,
                catches: r.catches,
            }
        }),
        undecodable,
        bridges,
    })
}

/// The cycle rate seen on the robot state: cycles from the first seen to the last, over the
/// time between. A cycle that goes back (a restarted gateway counting again) starts the window
/// again there.
#[derive(Debug, Clone, Copy, Default)]
struct CycleRate {
    /// The window's first cycle and when it came.
    first: Option<(u64, Instant)>,
    /// The last cycle and when it came.
    last: Option<(u64, Instant)>,
}

impl CycleRate {
    fn saw(&mut self, cycle: u64, at: Instant) {
        if self.last.is_none_or(|(c, _)| cycle < c) {
            self.first = Some((cycle, at));
        }
        self.last = Some((cycle, at));
    }

    /// Cycles per second, once two have come at different times.
    fn hz(&self) -> Option<f64> {
        let ((c0, t0), (c1, t1)) = (self.first?, self.last?);
        let cycles = c1.checked_sub(c0)?;
        let s = t1.checked_duration_since(t0)?.as_secs_f64();
        (s > 0.0).then(|| cycles as f64 / s)
    }
}

/// A reading for the terminal: its distance, or `-` (nothing in range).
fn reading(cm: Option<f32>) -> String {
    cm.map_or("-".to_string(), |v| format!("{v:.1} cm"))
}

/// Renders a snapshot for the terminal.
pub fn render(s: &Snapshot) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "tct monitor  robot {}  alive: {}",
        s.robot,
        if s.alive.is_empty() { "none".into() } else { s.alive.join(", ") }
    );
    if let Some(r) = s.cycle_rate_hz {
        let _ = writeln!(o, "cycle rate {r:.1} Hz");
    }
    let _ = writeln!(
        o,
        "{:15} {:>10} {:>8} {:>8} {:>8}  latency µs p50/p99/p99.9",
        "process", "cycles", "misses", "link", "dropped"
    );
    for (name, st) in &s.processes {
        let lat: Vec<String> =
            st.metrics.iter().map(|(m, v)| format!("{m} {:.0}/{:.0}/{:.0}", v[0], v[2], v[3])).collect();
        let _ = writeln!(
            o,
            "{:15} {:>10} {:>8} {:>8} {:>8}  {}",
            name,
            st.cycles,
            st.cycle_misses,
            st.link_misses,
            st.dropped,
            lat.join("; ")
        );
    }
    if let Some(b) = &s.brain {
        let w: Vec<String> = b.weights_mv.iter().map(|(k, v)| format!("{k} {v:.3}")).collect();
        let r: Vec<String> = b.rates_hz.iter().map(|(k, v)| format!("{k} {v:.1}")).collect();
        let _ = writeln!(o, "brain  {} {:.0} s  dopamine {:.4}", b.phase, b.sim_s, b.dopamine);
        let _ = writeln!(o, "  weights mV: {}", w.join(", "));
        let _ = writeln!(o, "  rates Hz: {}", r.join(", "));
    }
    if let Some(r) = &s.robot_state {
        let _ = writeln!(
            o,
            "robot  cycle {}  at {:.1} cm, target {:.1} cm, right {}, left {}, {} catches",
            r.cycle,
            r.robot_cm,
            r.target_cm,
            reading(r.right_cm),
            reading(r.left_cm),
            r.catches
        );
    }
    for (host, b) in &s.bridges {
        let sum = |m: &BTreeMap<String, u64>| m.values().sum::<u64>();
        let _ = writeln!(
            o,
            "bridge {host}{}  out {}  in {}  malformed {}",
            if b.ready { "" } else { " (not ready)" },
            sum(&b.exported),
            sum(&b.imported),
            sum(&b.malformed)
        );
    }
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rate counts the cycles since the first seen; a cycle that goes back (a restarted
    /// gateway) starts the window again rather than wrap to an absurd rate.
    #[test]
    fn the_cycle_rate_starts_again_when_the_cycle_goes_back() {
        let t0 = Instant::now();
        let at = |ms: u64| t0 + Duration::from_millis(ms);
        let mut r = CycleRate::default();
        assert_eq!(r.hz(), None);
        r.saw(100, at(0));
        assert_eq!(r.hz(), None, "one cycle is no rate");
        r.saw(150, at(1000));
        assert_eq!(r.hz(), Some(50.0));
        // The gateway restarted: cycles from 1 again.
        r.saw(1, at(1100));
        assert_eq!(r.hz(), None);
        r.saw(31, at(1600));
        let hz = r.hz().expect("a rate");
        assert!((hz - 60.0).abs() < 1e-9, "{hz}");
    }

    /// Readings print as distances or `-`, never as Rust's debug text.
    #[test]
    fn the_robot_line_is_plain_text() {
        let s = Snapshot {
            robot: "r".into(),
            alive: vec![],
            processes: BTreeMap::new(),
            cycle_rate_hz: None,
            brain: None,
            robot_state: Some(RobotView {
                cycle: 7,
                robot_cm: 1.0,
                target_cm: 2.0,
                right_cm: None,
                left_cm: Some(16.351_915),
                catches: 3,
            }),
            undecodable: 0,
            bridges: BTreeMap::new(),
        };
        let text = render(&s);
        assert!(text.contains("right -, left 16.4 cm, 3 catches"), "{text}");
        assert!(!text.contains("Some") && !text.contains("None"), "{text}");
    }
}
