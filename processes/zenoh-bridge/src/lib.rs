//! The zenoh bridge: the pipeline's hot path stays on iceoryx2; this process carries it to zenoh
//! so it can be watched from another host.
//!
//! - Every exported iceoryx2 service is published on `tct/<robot>/<topic>`, postcard-encoded
//!   behind a version byte (`tct_interfaces::wire`, keys in `tct_interfaces::zenoh_keys`).
//!   An export another host takes wakes the bridge on each message; the ones only monitors
//!   watch (`--watch-only`) go out together, on the wall clock a little after the cycle chain's
//!   end (timed from the chain's last of them), in lockstep when that last one comes in, so the
//!   bridge does not wake at every hop of the cycle ([`Plan::wakes_on`]).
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
//!
//! # Layout
//! Each module does one job; none imports this file, and [`run`] puts them together.
//! - [`args`]: the command line. [`plan`]: what this host's bridge does, checked from it.
//! - [`session`]: the zenoh configuration (also `tct monitor`'s and `tct launch`'s) and the
//!   bridge's own, checked for exposure; [`security`]: TLS certificates and access control.
//! - [`lanes`]: one lane per bridged service and direction; [`inbound`]: the thread that takes
//!   the imports into iceoryx2 and declares this host ready.
//! - [`queries`]: the status and bridge queryables; [`liveliness`]: the `alive` tokens;
//!   [`ping`]: the raw round trip between hosts.
//! - [`rendezvous`]: the gateway's host waits for the other hosts and checks their run options;
//!   [`control`]: ready tokens and refusals from the other hosts while the run goes on.
//! - [`counters`]: the shared [`BridgeStatus`].

// `eprintln!` for the whole crate that a stderr that is gone does not panic
// ([`tct_runtime::warn`]).
macro_rules! eprintln {
    ($($arg:tt)*) => {
        tct_runtime::warn(format_args!($($arg)*))
    };
}

pub mod args;
pub mod control;
pub mod counters;
pub mod inbound;
pub mod lanes;
pub mod liveliness;
pub mod ping;
pub mod plan;
pub mod queries;
pub mod rendezvous;
pub mod security;
pub mod session;

pub use args::Args;
pub use plan::Plan;
pub use session::zenoh_config;

use anyhow::Result;
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tct_interfaces::msg::{ProcessKind, now_ns};
use tct_interfaces::wire::BridgeStatus;
use tct_runtime::Ipc;
use tct_runtime::event_loop::{Ended, EventLoop, Flow};
use zenoh::Wait;

/// Runs the bridge.
pub fn run(args: &Args) -> Result<()> {
    let plan = Plan::of(args)?;
    let common = &args.common;
    common.pin()?;
    let cfg = session::bridge_config(args, &plan)?;
    let ipc = Ipc::new(&common.prefix, ProcessKind::ZenohBridge.name())?;
    let session = session::open(cfg)?;
    let (robot, host) = (args.robot.as_str(), args.host.as_str());
    let status = Arc::new(Mutex::new(BridgeStatus {
        host: host.into(),
        run_options: args.run_options.clone(),
        ..BridgeStatus::default()
    }));
    let mut queries = queries::Queries::declare(&session, robot, host)?;
    let inbound = if plan.import.is_empty() {
        counters::update(&status, |s| s.ready = true);
        None
    } else {
        Some(inbound::Inbound::start(&session, &common.prefix, robot, host, &plan, &status)?)
    };
    let echo = ping::Echo::declare(&session, robot, host, &status)?;
    let mut pinger = ping::Pinger::declare(&session, robot, &args.await_hosts, &status)?;
    let outbound = || -> Result<Vec<Box<dyn lanes::Outbound>>> {
        plan.export.iter().map(|s| lanes::outbound(&ipc, &session, robot, s, plan.wakes_on(s.key))).collect()
    };
    // The outbound lanes subscribe to local services. On the gateway's host those subscriptions
    // are what the gateway waits for before its first cycle (they stand for the other hosts), so
    // they are made only once every other host is ready, which comes after this bridge's ready
    // line: the launcher starts the gateway after the bridge, and the other hosts may take
    // longer (`--host-wait-s`) than the launcher waits for a ready line. Everything else exists
    // by now. Every other bridge makes its lanes before it says it is ready.
    let early_outs = if args.await_hosts.is_empty() { Some(outbound()?) } else { None };
    // Only this thread, the one that forwards between iceoryx2 and zenoh: zenoh's own threads
    // exist by now and stay at normal priority, as does any it starts later.
    common.enter_realtime()?;
    tct_runtime::announce_ready(ProcessKind::ZenohBridge);
    let ended = if !args.await_hosts.is_empty() && !rendezvous::await_hosts(&session, &ipc, args, &status, &queries)? {
        Ended::Interrupted
    } else {
        let outs = match early_outs {
            Some(outs) => outs,
            None => outbound()?,
        };
        forward(&session, &ipc, args, &plan, &status, &outs, &mut queries, &mut pinger)?
    };
    if let Some(inbound) = inbound {
        inbound.stop()?;
    }
    // Let the last puts leave before the links close.
    std::thread::sleep(Duration::from_millis(100));
    drop(echo);
    let round_trips = pinger.finish();
    let _ = session.close().wait();
    if let Some(path) = &common.summary {
        let metrics = round_trips.lock().map_err(|_| anyhow::anyhow!("metrics lock"))?.clone();
        let mut s = tct_runtime::Summary::new(ProcessKind::ZenohBridge.name(), ended.name(), &metrics);
        s.result = serde_json::to_value(&*status.lock().map_err(|_| anyhow::anyhow!("status lock"))?)?;
        s.write(path)?;
    }
    Ok(())
}

/// The bridge at work: forwards the outbound lanes' messages, answers queries, pings, keeps the
/// liveliness tokens and watches the other hosts, until the stop message has passed on every
/// chain service it carries (or a signal, or an error). What is still queued goes out before it
/// returns.
#[allow(clippy::too_many_arguments)] // the pieces `run` made, each doing its own job here
fn forward(
    session: &zenoh::Session,
    ipc: &Ipc,
    args: &Args,
    plan: &Plan,
    status: &Mutex<BridgeStatus>,
    outs: &[Box<dyn lanes::Outbound>],
    queries: &mut queries::Queries,
    pinger: &mut ping::Pinger,
) -> Result<Ended> {
    let mut hosts = control::Hosts::declare(session, args)?;
    let listeners: Vec<_> = outs.iter().filter_map(|o| o.input()).collect();
    // Watched lanes without a listener are read at every wake-up; on the wall clock a little
    // after the cycle chain's end (the pace lane's messages time it), and with nothing else to
    // wake the bridge, at least every WATCH_DRAIN.
    let drain = outs.iter().any(|o| o.input().is_none()).then_some(lanes::WATCH_DRAIN);
    let pace = plan.pace_lane().and_then(|k| outs.iter().find(|o| o.key() == k));
    let chain = plan.carried_chain();
    let cx = lanes::Context { local: &plan.local, status };
    let mut tokens = liveliness::Tokens::new(&args.robot);
    let mut statuses = Vec::new();
    let el = EventLoop::BLOCKING;
    let ended = el.run(ipc, &listeners, &mut || -> Result<Flow> {
        let mut got = false;
        for o in outs {
            got |= o.pump(&cx, &mut statuses)?;
        }
        for st in statuses.drain(..) {
            queries.latest.insert(st.process.clone(), st);
        }
        queries.answer(status)?;
        pinger.tick(got);
        tokens.poll(session, &args.common.prefix, &plan.local, &mut queries.latest)?;
        if counters::all_stopped(status, &chain) {
            return Ok(Flow::Stop);
        }
        hosts.check(status)?;
        let now = std::time::Instant::now();
        let mut wake_at = match drain {
            Some(d) => tokens.next_poll().min(now + d),
            None => tokens.next_poll(),
        };
        if let Some(after) = pace.and_then(|o| lanes::read_watched_in(o.newest_sent_ns(), now_ns())) {
            wake_at = wake_at.min(now + after);
        }
        Ok(Flow::Continue { wake_at: Some(wake_at), got_input: got })
    })?;
    for o in outs {
        o.pump(&cx, &mut Vec::new())?;
    }
    drop(tokens);
    Ok(ended)
}
