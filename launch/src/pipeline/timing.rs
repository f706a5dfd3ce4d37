//! The timing report of a pipeline run: every process's histograms and deadline counters.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write;
use tct_interfaces::msg::{Metric, ProcessKind};
use tct_runtime::metrics::Percentiles;
use tct_runtime::summary::Summary;

/// Deadline misses.
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize)]
pub struct Misses {
    /// 16 ms sensor-cycle deadline misses: motor commands that reached the gateway more than
    /// one cycle after their sensor sample (wall clock: the cycle went on without them), plus
    /// stage computations longer than a cycle.
    pub cycle_16ms: u64,
    /// 100 ms robot-link deadline misses (hardware backend).
    pub link_100ms: u64,
    /// Inputs dropped because a newer one had arrived.
    pub dropped: u64,
}

/// The timing part of a launch report.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TimingReport {
    /// Clock of the run.
    pub clock: String,
    /// Cycles the gateway ran.
    pub cycles: u64,
    /// Latency of each hop (measured by its receiver), µs.
    pub hops: BTreeMap<String, Percentiles>,
    /// Sensor sample → motor command applied at the gateway, µs.
    pub end_to_end: Option<Percentiles>,
    /// Period between sensor samples, µs.
    pub cycle_period: Option<Percentiles>,
    /// Processing time per stage, µs.
    pub processing: BTreeMap<String, Percentiles>,
    /// The brain's network cycle alone, the part of its processing that is neither receiving
    /// nor sending, µs (absent in reports of older builds).
    #[serde(default)]
    pub brain_cycle: Option<Percentiles>,
    /// Robot link round trip (hardware backend), µs.
    pub link_round_trip: Option<Percentiles>,
    /// Across hosts: the raw zenoh ping-pong between this host's bridge and the others', round
    /// trip, µs (10 Hz, measured during the run).
    pub zenoh_round_trip: Option<Percentiles>,
    /// Across hosts: the latest statistics of the other hosts' processes, as their bridges
    /// forwarded them (hops are measured where they arrive, so the hops into the other host
    /// are here).
    pub remote: BTreeMap<String, tct_interfaces::wire::Status>,
    /// Deadline misses.
    pub misses: Misses,
    /// Every process's summary.
    pub processes: BTreeMap<String, Summary>,
}

impl TimingReport {
    /// Gathers the summaries.
    pub fn gather(clock: &str, summaries: &[Summary]) -> TimingReport {
        let mut r = TimingReport {
            clock: clock.into(),
            cycles: 0,
            hops: BTreeMap::new(),
            end_to_end: None,
            cycle_period: None,
            processing: BTreeMap::new(),
            brain_cycle: None,
            link_round_trip: None,
            zenoh_round_trip: None,
            remote: BTreeMap::new(),
            misses: Misses::default(),
            processes: BTreeMap::new(),
        };
        for s in summaries {
            let gateway = s.process == ProcessKind::RobotGateway.name();
            for (name, p) in &s.metrics {
                let metric = Metric::ALL.into_iter().find(|m| m.name() == name);
                match metric {
                    Some(m) if m.is_hop() => {
                        r.hops.insert(name.clone(), *p);
                    }
                    Some(Metric::EndToEnd) => r.end_to_end = Some(*p),
                    Some(Metric::CyclePeriod) => r.cycle_period = Some(*p),
                    Some(Metric::LinkRoundTrip) => r.link_round_trip = Some(*p),
                    Some(Metric::ZenohRoundTrip) => r.zenoh_round_trip = Some(*p),
                    Some(Metric::BrainCycle) => r.brain_cycle = Some(*p),
                    Some(Metric::Processing) => {
                        r.processing.insert(s.process.clone(), *p);
                    }
                    _ => {}
                }
            }
            if gateway {
                r.cycles = s.cycles;
            }
            r.misses.cycle_16ms += s.cycle_misses;
            r.misses.link_100ms += s.link_misses;
            r.misses.dropped += s.dropped;
            r.processes.insert(s.process.clone(), s.clone());
        }
        r
    }

    /// The hops in pipeline order.
    pub fn ordered_hops(&self) -> Vec<(&'static str, Percentiles)> {
        Metric::ALL
            .into_iter()
            .filter(|m| m.is_hop())
            .filter_map(|m| self.hops.get(m.name()).map(|p| (m.name(), *p)))
            .collect()
    }

    /// Each process's scheduling as it reported it: `normal` when none ran under a real-time
    /// policy, else the policy and priority of each.
    pub fn scheduling_line(&self) -> String {
        let procs: Vec<_> = self.processes.values().collect();
        if procs.iter().all(|p| !p.scheduling.is_realtime()) {
            return "normal priority".into();
        }
        let each: Vec<String> = procs
            .iter()
            .map(|p| match p.scheduling.is_realtime() {
                true => format!("{} {} {}", p.process, p.scheduling.policy, p.scheduling.priority),
                false => format!("{} normal", p.process),
            })
            .collect();
        let locked = procs.iter().filter(|p| p.scheduling.memory_locked).count();
        format!("{}; memory locked in {locked} of {}", each.join(", "), procs.len())
    }

    /// Renders the table.
    pub fn table(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "pipeline timing  clock {}  {} cycles", self.clock, self.cycles);
        let _ = writeln!(
            s,
            "  {:34} {:>9} {:>9} {:>9} {:>9} {:>9} {:>10}",
            "µs", "p50", "p90", "p99", "p99.9", "max", "count"
        );
        let mut row = |name: &str, p: &Percentiles| {
            let _ = writeln!(
                s,
                "  {:34} {:9.1} {:9.1} {:9.1} {:9.1} {:9.1} {:10}",
                name, p.p50_us, p.p90_us, p.p99_us, p.p999_us, p.max_us, p.count
            );
        };
        for (name, p) in self.ordered_hops() {
            row(&format!("hop {name}"), &p);
        }
        if let Some(p) = &self.end_to_end {
            row("end to end (sample → motor applied)", p);
        }
        if let Some(p) = &self.cycle_period {
            row("cycle period", p);
        }
        for (name, p) in &self.processing {
            row(&format!("processing {name}"), p);
        }
        if let Some(p) = &self.brain_cycle {
            row("  of it the brain's network cycle", p);
        }
        if let Some(p) = &self.link_round_trip {
            row("robot link round trip (10 Hz)", p);
        }
        if let Some(p) = &self.zenoh_round_trip {
            row("raw zenoh round trip between hosts", p);
        }
        for (process, st) in &self.remote {
            for (metric, v) in st.metrics.iter().filter(|(m, _)| m.contains("->")) {
                let _ = writeln!(
                    s,
                    "  {:34} {:9.1} {:9.1} {:9.1} {:9.1} {:9.1} {:10}",
                    format!("hop {metric} (at {process}, other host)"),
                    v[0],
                    v[1],
                    v[2],
                    v[3],
                    v[4],
                    v[5]
                );
            }
        }
        let _ = writeln!(s, "  scheduling: {}", self.scheduling_line());
        let _ = writeln!(
            s,
            "  deadline misses: 16 ms cycle {}, 100 ms robot link {}; inputs dropped {}",
            self.misses.cycle_16ms, self.misses.link_100ms, self.misses.dropped
        );
        if self.clock == tct_runtime::Clock::Lockstep.name() && self.misses.cycle_16ms > 0 {
            let _ = writeln!(
                s,
                "  (lockstep: a 16 ms miss is a cycle whose motor command took longer than 16 ms of wall time to come back;\n   the world waited for it, so the results do not change, but a robot in real time would have had it late)"
            );
        }
        s
    }
}
