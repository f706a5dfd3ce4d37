//! The rendezvous of the gateway's host: its bridge makes the subscriber the gateway waits for
//! (the robot state, standing for the other hosts) only once every host in `--await-hosts`
//! holds its ready token and was launched with the same run options (the handshake: each such
//! host's bridge status carries its `--run-options`). A host with other options is refused: it
//! is told so on `tct/<robot>/refused/<host>` and both halves stop.

use crate::args::Args;
use crate::control::host_of;
use crate::counters::refuse;
use crate::queries::Queries;
use crate::session::zenoh_err;
use anyhow::{Result, bail};
use std::collections::BTreeSet;
use std::sync::Mutex;
use std::time::{Duration, Instant};
use tct_interfaces::wire::BridgeStatus;
use tct_interfaces::zenoh_keys;
use tct_runtime::Ipc;
use zenoh::Wait;

/// How long one query waits for its replies.
const QUERY: Duration = Duration::from_millis(500);
/// After this long, the bridge says whom it waits for.
const SAY_AFTER: Duration = Duration::from_secs(2);

/// Waits until every host in `--await-hosts` is ready with this bridge's run options, answering
/// queries meanwhile. `false`: interrupted (a signal, or the node is going) before that.
pub fn await_hosts(
    session: &zenoh::Session,
    ipc: &Ipc,
    args: &Args,
    status: &Mutex<BridgeStatus>,
    queries: &Queries,
) -> Result<bool> {
    let robot = &args.robot;
    let start = Instant::now();
    let mut said = false;
    loop {
        let mut ready = BTreeSet::new();
        let replies = session
            .liveliness()
            .get(zenoh_keys::ready(robot, "*"))
            .timeout(QUERY)
            .wait()
            .map_err(zenoh_err("liveliness get"))?;
        while let Ok(reply) = replies.recv() {
            if let Ok(s) = reply.result() {
                ready.extend(host_of(s.key_expr().as_str(), robot, "ready"));
            }
        }
        let missing = missing(&args.await_hosts, &ready);
        if missing.is_empty() && same_run_options(session, robot, args, status)? {
            return Ok(true);
        }
        if !said && start.elapsed() > SAY_AFTER {
            said = true;
            eprintln!("zenoh-bridge: waiting for host(s) {:?} (tct launch --host on each)", missing);
        }
        if start.elapsed().as_secs_f64() > args.await_timeout_s {
            bail!("host(s) {missing:?} not ready after {:.0} s", args.await_timeout_s);
        }
        queries.answer(status)?;
        if ipc.node.wait(Duration::from_millis(50)).is_err() || tct_runtime::signals::requested() {
            return Ok(false);
        }
    }
}

/// The hosts awaited that are not ready yet, in the order given.
fn missing<'a>(awaited: &'a [String], ready: &BTreeSet<String>) -> Vec<&'a String> {
    awaited.iter().filter(|h| !ready.contains(*h)).collect()
}

/// The run options in a reply on `reply_key` to a query of host `host`'s bridge status on `key`:
/// only a reply on that host's own key that is a bridge status of that host counts.
fn options_of(reply_key: &str, payload: &[u8], key: &str, host: &str) -> Option<String> {
    (reply_key == key)
        .then(|| serde_json::from_slice::<BridgeStatus>(payload).ok())
        .flatten()
        .filter(|b| b.host == host)
        .map(|b| b.run_options)
}

/// Whether every host in `--await-hosts` answers with this bridge's run options; an error names
/// the first host whose options differ. `false` while a host has not answered yet.
///
/// Replies that are not that host's own bridge status are refused and counted. The error names
/// the options that differ, with this host's values: what the other host sent is never shown
/// (its own output names its options).
fn same_run_options(session: &zenoh::Session, robot: &str, args: &Args, status: &Mutex<BridgeStatus>) -> Result<bool> {
    if args.run_options.is_empty() {
        return Ok(true);
    }
    for h in &args.await_hosts {
        let key = zenoh_keys::bridge(robot, h);
        let replies = session.get(&key).timeout(QUERY).wait().map_err(zenoh_err("get"))?;
        let mut answers = Vec::new();
        while let Ok(reply) = replies.recv() {
            let Ok(sample) = reply.into_result() else { continue };
            match options_of(sample.key_expr().as_str(), &sample.payload().to_bytes(), &key, h) {
                Some(options) => answers.push(options),
                None => refuse(status, "run_options", sample.key_expr().as_str()),
            }
        }
        if answers.is_empty() {
            return Ok(false);
        }
        if let Some(t) = differing_answer(&answers, &args.run_options) {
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

/// The first answer whose run options are not `ours`; a bridge that gives none (not started by
/// `tct launch`) differs in all of them.
fn differing_answer<'a>(answers: &'a [String], ours: &str) -> Option<&'a String> {
    answers.iter().find(|t| *t != ours)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn differing_options_are_named_as_this_host_spells_them() {
        let ours = "seed=6 train-s=40 clock=lockstep";
        assert_eq!(differing_options(ours, "seed=7 train-s=40 clock=lockstep"), ["seed"]);
        assert_eq!(differing_options(ours, "train-s=41 clock=lockstep"), ["seed", "train-s"]);
        assert_eq!(differing_options(ours, "bye bye"), ["seed", "train-s", "clock"]);
        assert_eq!(differing_options(ours, "seed=6 train-s=40 clock=lockstep x=1"), ["options"]);
    }

    #[test]
    fn a_host_without_run_options_differs() {
        let ours = "seed=6 train-s=40";
        let answers = |a: &[&str]| a.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        assert_eq!(differing_answer(&answers(&[ours, ours]), ours), None);
        assert_eq!(differing_answer(&answers(&[ours, ""]), ours).map(String::as_str), Some(""));
        assert_eq!(
            differing_answer(&answers(&["seed=7 train-s=40"]), ours).map(String::as_str),
            Some("seed=7 train-s=40")
        );
    }

    #[test]
    fn the_hosts_not_ready_are_named_in_order() {
        let awaited = ["pc".to_string(), "arm".to_string(), "cam".to_string()];
        let ready: BTreeSet<String> = ["arm".to_string(), "elsewhere".to_string()].into();
        assert_eq!(missing(&awaited, &ready), [&awaited[0], &awaited[2]]);
        assert!(missing(&awaited[1..2], &ready).is_empty());
    }

    #[test]
    fn only_the_asked_hosts_own_bridge_status_gives_run_options() {
        let key = "tct/r/bridge/pc";
        let of = |host: &str, options: &str| {
            let b = BridgeStatus { host: host.into(), run_options: options.into(), ..BridgeStatus::default() };
            serde_json::to_vec(&b).unwrap_or_else(|e| panic!("{e}"))
        };
        assert_eq!(options_of(key, &of("pc", "seed=1"), key, "pc").as_deref(), Some("seed=1"));
        // Another host's status, a reply on another key, not a bridge status at all.
        assert_eq!(options_of(key, &of("robot", "seed=1"), key, "pc"), None);
        assert_eq!(options_of("tct/r/bridge/robot", &of("pc", "seed=1"), key, "pc"), None);
        assert_eq!(options_of(key, b"seed=1", key, "pc"), None);
    }
}
