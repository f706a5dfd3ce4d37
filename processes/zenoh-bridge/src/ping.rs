//! The raw zenoh round trip between hosts, measured beside the pipeline: every bridge echoes
//! pings of exactly [`PING_BYTES`] on its own key at once, from zenoh's thread; the gateway's host
//! pings the others at 10 Hz (the robot link's rate) for the whole run.
//!
//! Only a ping is echoed (anything else would make a bridge a reflector), and only an echo of one
//! of this bridge's own pings is measured; the rest is counted as refused (`ping`, `pong`).

use crate::counters::refuse;
use crate::session::zenoh_err;
use anyhow::Result;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tct_interfaces::msg::{Metric, now_ns};
use tct_interfaces::wire::BridgeStatus;
use tct_interfaces::zenoh_keys::{self, PING_BYTES};
use tct_runtime::Metrics;
use zenoh::Wait;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::sample::SampleKind;

/// An echo older than this is not one of this run's pings.
const MAX_ROUND_TRIP_NS: u64 = 10_000_000_000;
/// The pings follow the cycle's messages, at most this often...
const PING_AFTER_TRAFFIC: Duration = Duration::from_millis(100);
/// ...and at least this often when nothing flows.
const PING_IDLE: Duration = Duration::from_millis(200);

/// A ping sent at `sent_ns`: the send time (ns since the Unix epoch, little-endian), then zeros
/// up to [`PING_BYTES`].
pub fn ping_payload(sent_ns: u64) -> Vec<u8> {
    let mut b = vec![0u8; PING_BYTES];
    b[..8].copy_from_slice(&sent_ns.to_le_bytes());
    b
}

/// Whether a sample on this bridge's ping key is echoed: a put of exactly [`PING_BYTES`].
pub fn echoes(kind: SampleKind, len: usize) -> bool {
    kind == SampleKind::Put && len == PING_BYTES
}

/// When the ping this echo answers was sent, if it is an echo of one of this bridge's pings
/// received at `now_ns`: a ping's size, sent at most [`MAX_ROUND_TRIP_NS`] ago, not in the future.
pub fn sent_ns(echo: &[u8], now_ns: u64) -> Option<u64> {
    if echo.len() != PING_BYTES {
        return None;
    }
    let t = u64::from_le_bytes(echo.get(..8)?.try_into().ok()?);
    (t <= now_ns && now_ns - t < MAX_ROUND_TRIP_NS).then_some(t)
}

/// Holds the echo of this bridge's ping key for as long as it lives.
pub struct Echo {
    _subscriber: Subscriber<()>,
}

impl Echo {
    /// Echoes every ping put on `tct/<robot>/ping/<host>` on `tct/<robot>/pong/<host>`.
    pub fn declare(
        session: &zenoh::Session,
        robot: &str,
        host: &str,
        status: &Arc<Mutex<BridgeStatus>>,
    ) -> Result<Echo> {
        let publisher = session
            .declare_publisher(zenoh_keys::pong(robot, host))
            .express(true)
            .wait()
            .map_err(zenoh_err("publisher"))?;
        let status = status.clone();
        let subscriber = session
            .declare_subscriber(zenoh_keys::ping(robot, host))
            .callback(move |s| {
                if echoes(s.kind(), s.payload().len()) {
                    let _ = publisher.put(s.payload().clone()).wait();
                } else {
                    refuse(&status, "ping", s.key_expr().as_str());
                }
            })
            .wait()
            .map_err(zenoh_err("subscriber"))?;
        Ok(Echo { _subscriber: subscriber })
    }
}

/// Pings the bridges of other hosts and records the round trips of their echoes.
pub struct Pinger {
    hosts: Vec<(Publisher<'static>, Subscriber<()>)>,
    round_trips: Arc<Mutex<Metrics>>,
    last: Instant,
}

impl Pinger {
    /// A ping publisher and an echo subscriber for each of `hosts` (none: the pinger does nothing).
    pub fn declare(
        session: &zenoh::Session,
        robot: &str,
        hosts: &[String],
        status: &Arc<Mutex<BridgeStatus>>,
    ) -> Result<Pinger> {
        let round_trips = Arc::new(Mutex::new(Metrics::default()));
        let mut lines = Vec::new();
        for h in hosts {
            let (rt, status) = (round_trips.clone(), status.clone());
            let pong = session
                .declare_subscriber(zenoh_keys::pong(robot, h))
                .callback(move |s| {
                    let now = now_ns();
                    match sent_ns(&s.payload().to_bytes(), now) {
                        Some(t) => {
                            if let Ok(mut m) = rt.lock() {
                                m.record_span(Metric::ZenohRoundTrip, t, now);
                            }
                        }
                        None => refuse(&status, "pong", s.key_expr().as_str()),
                    }
                })
                .wait()
                .map_err(zenoh_err("subscriber"))?;
            let ping = session
                .declare_publisher(zenoh_keys::ping(robot, h))
                .express(true)
                .wait()
                .map_err(zenoh_err("publisher"))?;
            lines.push((ping, pong));
        }
        Ok(Pinger { hosts: lines, round_trips, last: Instant::now() })
    }

    /// Pings every host if one is due: right after the cycle's messages went out (`got`), at most
    /// every 100 ms, so a ping crosses the link when the hops do; every 200 ms when nothing flows.
    pub fn tick(&mut self, got: bool) {
        if ping_due(self.last.elapsed(), got) {
            self.last = Instant::now();
            for (p, _) in &self.hosts {
                let _ = p.put(ping_payload(now_ns())).wait();
            }
        }
    }

    /// Stops pinging and measuring; the round trips measured, final once the session is closed.
    pub fn finish(self) -> Arc<Mutex<Metrics>> {
        self.round_trips
    }
}

/// Whether a ping is due `since` the last one, `got` telling whether the cycle's messages just
/// went out.
pub fn ping_due(since: Duration, got: bool) -> bool {
    (got && since >= PING_AFTER_TRAFFIC) || since >= PING_IDLE
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_echo_of_a_recent_ping_gives_its_send_time() {
        let now = 50_000_000_000;
        let sent = now - 3_000_000;
        let ping = ping_payload(sent);
        assert_eq!(ping.len(), PING_BYTES);
        assert_eq!(sent_ns(&ping, now), Some(sent));
        assert!(echoes(SampleKind::Put, ping.len()));
    }

    #[test]
    fn anything_but_an_echo_of_a_recent_ping_is_refused() {
        let now = 50_000_000_000;
        let ping = ping_payload(now - 1);
        // Another size, a time in the future, too old.
        assert_eq!(sent_ns(&ping[..PING_BYTES - 1], now), None);
        assert_eq!(sent_ns(&[ping.clone(), vec![0]].concat(), now), None);
        assert_eq!(sent_ns(&ping_payload(now + 1), now), None);
        assert_eq!(sent_ns(&ping_payload(now - MAX_ROUND_TRIP_NS), now), None);
        assert_eq!(sent_ns(&ping_payload(now - MAX_ROUND_TRIP_NS + 1), now), Some(now - MAX_ROUND_TRIP_NS + 1));
        // The bridge echoes only a put of a ping's size.
        assert!(!echoes(SampleKind::Delete, PING_BYTES));
        assert!(!echoes(SampleKind::Put, PING_BYTES + 1));
        assert!(!echoes(SampleKind::Put, 0));
    }

    #[test]
    fn pings_follow_the_traffic_and_keep_going_without_it() {
        let ms = Duration::from_millis;
        assert!(!ping_due(ms(99), true));
        assert!(ping_due(ms(100), true));
        assert!(!ping_due(ms(199), false));
        assert!(ping_due(ms(200), false));
    }
}
