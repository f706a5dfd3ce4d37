//! The zenoh wire format: what a bridged payload is, and the status documents the bridge answers
//! queries with. Bytes in, types out: no zenoh here, so a reader of the graph (`tct monitor`, the
//! launcher, the tests, a third-party tool) needs only this crate to understand what it gets.
//!
//! - A bridged message is [`PAYLOAD_VERSION`] followed by the postcard encoding of the
//!   message, and nothing after it ([`encode`], [`decode`]).
//! - `tct/<robot>/status/<process>` answers with a [`Status`] as JSON, and
//!   `tct/<robot>/bridge/<host>` with a [`BridgeStatus`] as JSON.

use crate::msg::{Message, Metric, Phase, ProcessKind, ProcessStats, now_ns};
use crate::zenoh_keys::PAYLOAD_VERSION;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};

/// Why a payload is not a message of the expected type and version.
#[derive(Debug, thiserror::Error)]
pub enum WireError {
    /// Not even the version byte.
    #[error("empty payload")]
    Empty,
    /// Another encoding version.
    #[error("payload version {0}, not {PAYLOAD_VERSION}")]
    Version(u8),
    /// The bytes after the version byte are not a message of the type.
    #[error("payload: {0}")]
    Postcard(#[from] postcard::Error),
    /// A whole message, then more.
    #[error("{0} bytes after the message")]
    Trailing(usize),
}

/// Encodes a message for zenoh: the version byte, then postcard.
pub fn encode<T: Message + Serialize>(m: &T) -> Result<Vec<u8>, WireError> {
    let mut out = vec![PAYLOAD_VERSION];
    out.extend(postcard::to_allocvec(m)?);
    Ok(out)
}

/// Decodes a bridged payload; anything but one whole message of this version is an error.
pub fn decode<T: Message + DeserializeOwned>(bytes: &[u8]) -> Result<T, WireError> {
    let (&v, rest) = bytes.split_first().ok_or(WireError::Empty)?;
    if v != PAYLOAD_VERSION {
        return Err(WireError::Version(v));
    }
    let (m, tail) = postcard::take_from_bytes::<T>(rest)?;
    if !tail.is_empty() {
        return Err(WireError::Trailing(tail.len()));
    }
    Ok(m)
}

/// A process's statistics as the status queryable answers them: the counters of
/// [`ProcessStats`] under the same names, the process and phase by name (`unknown` for one this
/// build does not know), and the histograms by metric name as p50, p90, p99, p99.9 and max in µs,
/// then the count.
#[allow(missing_docs)] // the counters are ProcessStats's
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Status {
    pub process: String,
    pub cycles: u64,
    pub cycle_misses: u64,
    pub link_misses: u64,
    pub dropped: u64,
    pub catches: u64,
    pub sim_s: f64,
    pub phase: String,
    pub metrics: BTreeMap<String, [f64; 6]>,
    /// When the bridge received these statistics, ns since the Unix epoch.
    pub received_ns: u64,
}

impl Status {
    /// From a stats message, received now.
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
            phase: Phase::from_u8(s.phase)
                .map_or(if s.phase == Phase::NONE { "starting" } else { "unknown" }, |p| p.name())
                .into(),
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
            received_ns: now_ns(),
        }
    }
}

/// The bridge's own counters (`tct/<robot>/bridge/<host>`).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct BridgeStatus {
    /// The bridge's host in the graph.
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::{BrainStats, RobotState, SpikeCounts};

    #[test]
    fn payloads_round_trip_and_malformed_ones_are_refused() {
        let mut m = RobotState::default();
        m.header.cycle = 42;
        m.robot_cm = 12.5;
        m.catches = 3;
        let bytes = encode(&m).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(bytes[0], PAYLOAD_VERSION);
        assert_eq!(decode::<RobotState>(&bytes).ok(), Some(m));
        // Every truncation, another version, trailing bytes, garbage, empty.
        for n in 0..bytes.len() {
            assert!(decode::<RobotState>(&bytes[..n]).is_err(), "truncated to {n}");
        }
        assert!(matches!(decode::<RobotState>(&[]), Err(WireError::Empty)));
        let mut v2 = bytes.clone();
        v2[0] = 2;
        assert!(matches!(decode::<RobotState>(&v2), Err(WireError::Version(2))));
        let mut long = bytes.clone();
        long.push(0);
        assert!(matches!(decode::<RobotState>(&long), Err(WireError::Trailing(1))));
        assert!(decode::<RobotState>(&[1, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0x7F]).is_err());
        // A valid payload of another type is not this type.
        let spikes = encode(&SpikeCounts::default()).unwrap_or_else(|e| panic!("{e}"));
        assert!(decode::<BrainStats>(&spikes).is_err());
    }

    #[test]
    fn the_reasons_read_as_before() {
        assert_eq!(WireError::Empty.to_string(), "empty payload");
        assert_eq!(WireError::Version(7).to_string(), format!("payload version 7, not {PAYLOAD_VERSION}"));
        assert_eq!(WireError::Trailing(3).to_string(), "3 bytes after the message");
    }

    #[test]
    fn a_status_names_its_process_and_phase_and_keeps_known_metrics_only() {
        let mut s = ProcessStats { process: ProcessKind::TctBrain as u8, cycles: 9, ..ProcessStats::default() };
        for m in &mut s.metrics {
            m.metric = 255; // an unused slot
        }
        s.metrics[0].metric = Metric::EndToEnd as u8;
        s.metrics[0].p50_ns = 1500;
        s.metrics[0].count = 4;
        let st = Status::of(&s);
        assert_eq!(st.process, "tct-brain");
        assert_eq!(st.cycles, 9);
        assert_eq!(st.metrics.len(), 1, "{:?}", st.metrics);
        let [p50, .., count] = st.metrics[Metric::EndToEnd.name()];
        assert_eq!((p50, count), (1.5, 4.0));
        assert!(st.received_ns > 0);
        let unknown = Status::of(&ProcessStats { process: 250, ..ProcessStats::default() });
        assert_eq!(unknown.process, "unknown");
    }

    #[test]
    fn a_refusal_is_counted_by_kind_and_keeps_only_its_key() {
        let mut b = BridgeStatus::default();
        b.refuse("ping", "tct/r/ping/pc");
        b.refuse("ping", "tct/r/ping/robot");
        b.refuse("key", "tct/r/*");
        assert_eq!(b.refused.get("ping"), Some(&2));
        assert_eq!(b.refused.get("key"), Some(&1));
        assert_eq!(b.last_refused.as_deref(), Some("tct/r/*"));
    }
}
