//! `tct bench cross-host`: the gateway's half of a graph across hosts on the wall clock, with
//! the latency of the hops that cross hosts next to a raw zenoh ping-pong between the same two
//! bridges over the same link, measured in the same run, and the run's deadline report.
//!
//! The other host runs its half with `tct launch GRAPH --host NAME --clock wall` as usual; the
//! hops into it are measured there and reach this host with its processes' statistics.

use crate::pipeline::graph::Graph;
use crate::pipeline::timing::{Misses, TimingReport};
use crate::pipeline::{self, LaunchOptions, Outcome};
use anyhow::{Context, Result, bail};
use serde::Serialize;
use std::fmt::Write as _;
use tct_experiment::config::ExperimentConfig;
use tct_interfaces::msg::{Metric, ProcessKind};
use tct_runtime::metrics::Percentiles;

/// One hop between hosts.
#[derive(Debug, Clone, Serialize)]
pub struct CrossingHop {
    /// `from->to`.
    pub name: String,
    /// The host it was measured on (where it arrives).
    pub measured_on: String,
    /// p50, p90, p99, p99.9, max, µs.
    pub p50_us: f64,
    /// p90.
    pub p90_us: f64,
    /// p99.
    pub p99_us: f64,
    /// p99.9.
    pub p999_us: f64,
    /// Largest.
    pub max_us: f64,
    /// Samples.
    pub count: u64,
}

/// The result.
#[derive(Debug, Clone, Serialize)]
pub struct CrossHostBench {
    /// Graph.
    pub graph: String,
    /// This host.
    pub host: String,
    /// Wall-clock run, s.
    pub duration_s: f64,
    /// Raw zenoh ping-pong between the bridges, round trip, µs.
    pub raw_round_trip: Percentiles,
    /// The hops that cross hosts.
    pub crossing_hops: Vec<CrossingHop>,
    /// Crossing hop p50 over half the raw round trip p50, per hop.
    pub hop_p50_over_raw_one_way_p50: Vec<(String, f64)>,
    /// Sample → motor command applied at the gateway, µs.
    pub end_to_end: Option<Percentiles>,
    /// Deadline misses of this host's processes.
    pub misses: Misses,
    /// 16 ms misses the other hosts' processes counted.
    pub remote_cycle_misses: u64,
    /// The whole timing report of this host.
    pub pipeline: TimingReport,
}

/// Runs this host's half (it must be the gateway's) for `o.duration_s` on the wall clock.
pub fn cross_host(cfg: &ExperimentConfig, o: &LaunchOptions) -> Result<CrossHostBench> {
    let graph = Graph::load(o.graph.as_deref())?;
    if !graph.multi_host() {
        bail!("graph {} runs on one host: `tct bench latency` measures it", graph.name);
    }
    let host = graph.host(o.host.as_deref())?.clone();
    let plan = graph.plan(&host);
    if !plan.local.contains(&ProcessKind::RobotGateway) {
        bail!("run `tct bench cross-host` on the gateway's host; start host {} with `tct launch --host`", host.name);
    }
    let host_of = |name: &str| {
        graph.nodes.iter().find(|n| n.kind.name() == name).and_then(|n| n.host.clone()).unwrap_or_default()
    };
    let (report, outcome) = pipeline::run(cfg, o)?;
    let report = report.context("the run produced no report")?;
    if outcome != Outcome::Finished {
        bail!("the run did not finish ({outcome:?})");
    }
    let t = report.pipeline;
    let raw = t.zenoh_round_trip.context("no zenoh ping-pong was measured (did the other host run?)")?;
    let mut crossing = Vec::new();
    for m in Metric::ALL.into_iter().filter(|m| m.is_hop()) {
        let Some((from, to)) = m.name().split_once("->") else { continue };
        if host_of(from) == host_of(to) {
            continue;
        }
        let hop = |measured_on: &str, v: [f64; 6]| CrossingHop {
            name: m.name().into(),
            measured_on: measured_on.into(),
            p50_us: v[0],
            p90_us: v[1],
            p99_us: v[2],
            p999_us: v[3],
            max_us: v[4],
            count: v[5] as u64,
        };
        if let Some(p) = t.hops.get(m.name()) {
            crossing.push(hop(&host.name, [p.p50_us, p.p90_us, p.p99_us, p.p999_us, p.max_us, p.count as f64]));
        } else if let Some(v) = t.remote.get(to).and_then(|s| s.metrics.get(m.name())) {
            crossing.push(hop(&host_of(to), *v));
        }
    }
    let ratios = crossing.iter().map(|h| (h.name.clone(), h.p50_us / (raw.p50_us / 2.0))).collect();
    Ok(CrossHostBench {
        graph: graph.name.clone(),
        host: host.name,
        duration_s: o.duration_s,
        raw_round_trip: raw,
        crossing_hops: crossing,
        hop_p50_over_raw_one_way_p50: ratios,
        end_to_end: t.end_to_end,
        misses: t.misses,
        remote_cycle_misses: t.remote.values().map(|s| s.cycle_misses).sum(),
        pipeline: t,
    })
}

/// Renders the result.
pub fn table(b: &CrossHostBench) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "cross-host latency  graph {}  host {}  wall clock {} s\n  {:44} {:>9} {:>9} {:>9} {:>9} {:>9} {:>8}",
        b.graph, b.host, b.duration_s, "µs", "p50", "p90", "p99", "p99.9", "max", "count"
    );
    let row = |s: &mut String, name: &str, v: [f64; 5], n: u64| {
        let _ = writeln!(s, "  {:44} {:9.1} {:9.1} {:9.1} {:9.1} {:9.1} {:8}", name, v[0], v[1], v[2], v[3], v[4], n);
    };
    let r = &b.raw_round_trip;
    row(
        &mut s,
        "raw zenoh ping-pong, round trip (10 Hz)",
        [r.p50_us, r.p90_us, r.p99_us, r.p999_us, r.max_us],
        r.count,
    );
    for h in &b.crossing_hops {
        row(
            &mut s,
            &format!("hop {} (at {})", h.name, h.measured_on),
            [h.p50_us, h.p90_us, h.p99_us, h.p999_us, h.max_us],
            h.count,
        );
    }
    if let Some(p) = &b.end_to_end {
        row(
            &mut s,
            "end to end (sample → motor applied)",
            [p.p50_us, p.p90_us, p.p99_us, p.p999_us, p.max_us],
            p.count,
        );
    }
    for (name, x) in &b.hop_p50_over_raw_one_way_p50 {
        let _ = writeln!(s, "  {name}: p50 = {x:.2}x half the raw round trip p50");
    }
    let _ = writeln!(
        s,
        "  deadline misses: 16 ms cycle {} here, {} on the other host(s); inputs dropped {}",
        b.misses.cycle_16ms, b.remote_cycle_misses, b.misses.dropped
    );
    s
}
