//! Control messages between the bridges of a graph across hosts, taken only from the graph's own
//! hosts (`--graph-hosts`); everything else is refused and counted:
//!
//! - the ready token `tct/<robot>/ready/<host>` of each other host: a host whose bridge goes
//!   away before the run's end takes its half of the graph with it, so this half stops too
//!   (after a grace period: at the end the other bridge may leave just before its last messages
//!   are counted here);
//! - a refusal on `tct/<robot>/refused/<this host>`: the gateway's host will not run with this
//!   host's run options, so this host stops, with its own words.

use crate::args::Args;
use crate::counters::{self, refuse};
use crate::lanes;
use crate::session::zenoh_err;
use anyhow::{Result, bail};
use std::collections::BTreeMap;
use std::sync::Mutex;
use std::time::{Duration, Instant};
use tct_interfaces::wire::BridgeStatus;
use tct_interfaces::zenoh_keys;
use zenoh::Wait;
use zenoh::handlers::FifoChannelHandler;
use zenoh::pubsub::Subscriber;
use zenoh::sample::{Sample, SampleKind};

/// How long another host's ready token may be gone before its half counts as lost.
const GRACE: Duration = Duration::from_secs(2);

/// The host named by a key `tct/<robot>/<kind>/<host>` exactly (no wildcard, no other chunk).
pub fn host_of(key: &str, robot: &str, kind: &str) -> Option<String> {
    let host = key.strip_prefix(&format!("tct/{robot}/{kind}/"))?;
    zenoh_keys::valid_host(host).then(|| host.to_string())
}

/// What a ready token on `key` is to this bridge.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Token {
    /// This host's own.
    Own,
    /// Of a host of the graph.
    Of(String),
    /// Of no host of the graph, or on a key that is not one host's own (a wildcard): refused.
    Refused,
}

/// Tells a ready token on `key` apart: only a token on a graph host's own key counts (not a
/// wildcard that covers it), so only the graph's own hosts can leave it.
pub fn token(key: &str, robot: &str, me: &str, others: &[String]) -> Token {
    match host_of(key, robot, "ready") {
        Some(h) if h == me => Token::Own,
        Some(h) if others.contains(&h) => Token::Of(h),
        _ => Token::Refused,
    }
}

/// A refusal, as this bridge sees it.
#[derive(Debug, Clone, Copy)]
pub struct Refusal<'a> {
    /// The payload: the refusing host's name, as it says.
    pub from: &'a str,
    /// A put (not a delete).
    pub put: bool,
    /// On exactly this host's refusal key.
    pub on_own_key: bool,
    /// The run has started here.
    pub started: bool,
    /// This host holds the clock (`--await-hosts`): it refuses others, it is never refused.
    pub holds_clock: bool,
}

/// The graph host whose refusal this is, if it is taken: from a host of the graph, put on this
/// host's own key, only by a host that does not hold the clock itself, and only before the run
/// started (the gateway's host refuses while it holds the clock).
pub fn refused_by<'a>(r: &Refusal<'_>, others: &'a [String]) -> Option<&'a String> {
    others.iter().find(|h| **h == r.from).filter(|_| r.put && r.on_own_key && !r.started && !r.holds_clock)
}

/// The other hosts' ready tokens and the refusals addressed to this host.
pub struct Hosts {
    tokens: Subscriber<FifoChannelHandler<Sample>>,
    refusals: Subscriber<FifoChannelHandler<Sample>>,
    /// Since when each other host's ready token is gone.
    lost: BTreeMap<String, Instant>,
    others: Vec<String>,
    robot: String,
    host: String,
    refused_key: String,
    holds_clock: bool,
    run_options: String,
}

impl Hosts {
    /// Subscribes to the ready tokens (with their history) and to this host's refusal key.
    pub fn declare(session: &zenoh::Session, args: &Args) -> Result<Hosts> {
        let robot = &args.robot;
        let tokens = session
            .liveliness()
            .declare_subscriber(zenoh_keys::ready(robot, "*"))
            .history(true)
            .wait()
            .map_err(zenoh_err("liveliness subscriber"))?;
        let refused_key = zenoh_keys::refused(robot, &args.host);
        let refusals = session.declare_subscriber(&refused_key).wait().map_err(zenoh_err("subscriber"))?;
        Ok(Hosts {
            tokens,
            refusals,
            lost: BTreeMap::new(),
            others: args.other_hosts(),
            robot: robot.clone(),
            host: args.host.clone(),
            refused_key,
            holds_clock: !args.await_hosts.is_empty(),
            run_options: args.run_options.clone(),
        })
    }

    /// Takes what came in; an error when another host refused this host's run options, or left
    /// the graph more than [`GRACE`] ago.
    pub fn check(&mut self, status: &Mutex<BridgeStatus>) -> Result<()> {
        while let Ok(Some(t)) = self.tokens.try_recv() {
            let key = t.key_expr().as_str();
            match token(key, &self.robot, &self.host, &self.others) {
                Token::Own => {}
                Token::Refused => refuse(status, "ready", key),
                Token::Of(host) if t.kind() == SampleKind::Delete => _ = self.lost.insert(host, Instant::now()),
                Token::Of(host) => _ = self.lost.remove(&host),
            }
        }
        while let Ok(Some(why)) = self.refusals.try_recv() {
            // The payload names the refusing host and nothing else; the reason shown is this
            // host's own.
            let from = String::from_utf8_lossy(&why.payload().to_bytes()).into_owned();
            let refusal = Refusal {
                from: &from,
                put: why.kind() == SampleKind::Put,
                on_own_key: why.key_expr().as_str() == self.refused_key,
                started: counters::started(status, &lanes::CHAIN),
                holds_clock: self.holds_clock,
            };
            match refused_by(&refusal, &self.others) {
                Some(host) => bail!(
                    "host {host} refused this host's run options ({}): give every host's `tct launch` the same run \
                     options; see host {host}'s output",
                    self.run_options
                ),
                None => refuse(status, "refused", why.key_expr().as_str()),
            }
        }
        if let Some((host, _)) = self.lost.iter().find(|(_, t)| t.elapsed() > GRACE) {
            bail!("host {host} left the graph before the run's end (its bridge is gone)");
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn others() -> Vec<String> {
        vec!["pc".to_string()]
    }

    #[test]
    fn a_host_is_read_only_from_its_own_key() {
        assert_eq!(host_of("tct/r/ready/pc", "r", "ready").as_deref(), Some("pc"));
        assert_eq!(host_of("tct/r/ready/*", "r", "ready"), None);
        assert_eq!(host_of("tct/r/ready/pc/x", "r", "ready"), None);
        assert_eq!(host_of("tct/other/ready/pc", "r", "ready"), None);
        assert_eq!(host_of("tct/r/bridge/pc", "r", "ready"), None);
    }

    #[test]
    fn only_the_graph_hosts_ready_tokens_count() {
        let o = others();
        assert_eq!(token("tct/r/ready/robot", "r", "robot", &o), Token::Own);
        assert_eq!(token("tct/r/ready/pc", "r", "robot", &o), Token::Of("pc".into()));
        assert_eq!(token("tct/r/ready/intruder1", "r", "robot", &o), Token::Refused);
        assert_eq!(token("tct/r/ready/*", "r", "robot", &o), Token::Refused);
        assert_eq!(token("tct/r/ready/**", "r", "robot", &o), Token::Refused);
    }

    #[test]
    fn a_refusal_is_taken_only_from_a_graph_host_before_the_run_by_a_host_without_the_clock() {
        let o = others();
        let taken = Refusal { from: "pc", put: true, on_own_key: true, started: false, holds_clock: false };
        assert_eq!(refused_by(&taken, &o).map(String::as_str), Some("pc"));
        for r in [
            Refusal { from: "intruder", ..taken },
            Refusal { from: "", ..taken },
            Refusal { put: false, ..taken },
            Refusal { on_own_key: false, ..taken },
            Refusal { started: true, ..taken },
            Refusal { holds_clock: true, ..taken },
        ] {
            assert_eq!(refused_by(&r, &o), None, "{r:?}");
        }
    }
}
