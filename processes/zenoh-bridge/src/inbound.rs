//! zenoh → iceoryx2, for the services whose producer runs on another host. zenoh's callbacks
//! hand each payload on a service's own key to one thread with its own iceoryx2 node, which
//! decodes and publishes it at once (a payload that does not decode is counted and dropped), and
//! which declares this host ready (`tct/<robot>/ready/<host>`) once every imported service has
//! its local subscribers.

use crate::counters::{refuse, update};
use crate::lanes::{self, Delivery};
use crate::plan::Plan;
use crate::session::zenoh_err;
use anyhow::{Context, Result, bail};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, mpsc};
use std::thread::JoinHandle;
use std::time::Duration;
use tct_interfaces::wire::BridgeStatus;
use tct_interfaces::zenoh_keys;
use tct_runtime::Ipc;
use zenoh::Wait;
use zenoh::pubsub::Subscriber;

/// One payload for the inbound thread: the index of its import, the bytes.
type Payload = (usize, Vec<u8>);

/// The inbound subscribers and their thread.
pub struct Inbound {
    subscribers: Vec<Subscriber<()>>,
    thread: JoinHandle<Result<()>>,
    quit: Arc<AtomicBool>,
}

impl Inbound {
    /// Subscribes to every import of `plan` and starts the thread; returns once its iceoryx2 ports
    /// exist (the ready line promises them). If the thread ended instead, its error is the
    /// bridge's.
    pub fn start(
        session: &zenoh::Session,
        prefix: &str,
        robot: &str,
        host: &str,
        plan: &Plan,
        status: &Arc<Mutex<BridgeStatus>>,
    ) -> Result<Inbound> {
        let (tx, rx) = mpsc::channel::<Payload>();
        let mut subscribers = Vec::new();
        for (i, (spec, _)) in plan.import.iter().enumerate() {
            let (tx, status) = (tx.clone(), status.clone());
            let key = zenoh_keys::topic(robot, spec.key);
            subscribers.push(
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
                    .map_err(zenoh_err("subscriber"))?,
            );
        }
        let (created_tx, created) = mpsc::sync_channel::<()>(1);
        let quit = Arc::new(AtomicBool::new(false));
        let thread = {
            let cx = Thread {
                prefix: prefix.into(),
                plan: plan.clone(),
                status: status.clone(),
                quit: quit.clone(),
                session: session.clone(),
                ready_key: zenoh_keys::ready(robot, host),
            };
            std::thread::Builder::new()
                .name("inbound".into())
                .spawn(move || cx.run(&rx, &created_tx))
                .context("starting the inbound thread")?
        };
        if created.recv().is_err() {
            return match thread.join() {
                Ok(Err(e)) => Err(e),
                Ok(Ok(())) => bail!("the inbound thread ended before it created its ports"),
                Err(_) => bail!("the inbound thread panicked"),
            };
        }
        Ok(Inbound { subscribers, thread, quit })
    }

    /// Stops the thread once it has delivered what is queued; its error is the bridge's.
    pub fn stop(self) -> Result<()> {
        self.quit.store(true, Ordering::Relaxed);
        drop(self.subscribers);
        match self.thread.join() {
            Ok(r) => r,
            Err(_) => bail!("the inbound thread panicked"),
        }
    }
}

/// The inbound thread's whole context.
struct Thread {
    prefix: String,
    plan: Plan,
    status: Arc<Mutex<BridgeStatus>>,
    quit: Arc<AtomicBool>,
    session: zenoh::Session,
    ready_key: String,
}

impl Thread {
    /// Delivers payloads until told to quit (once the queue is empty) or the subscribers are gone.
    /// Sends on `created` once its iceoryx2 ports exist.
    fn run(&self, rx: &mpsc::Receiver<Payload>, created: &mpsc::SyncSender<()>) -> Result<()> {
        let ipc = Ipc::new(&self.prefix, "zenoh-bridge-in")?;
        let mut lanes: Vec<Box<dyn lanes::Inbound>> =
            self.plan.import.iter().map(|(s, _)| lanes::inbound(&ipc, s)).collect::<Result<_>>()?;
        let _ = created.send(());
        let cx = lanes::Context { local: &self.plan.local, status: &self.status };
        let mut token = None;
        loop {
            // Ready once the local subscribers are there and a link to another bridge is up: the
            // token is then a new declaration that follows this bridge's subscriber declarations
            // on the link, so the gateway's host cannot see the token before it knows where to
            // send the robot state (declared before the link, it could travel in the link's
            // initial burst ahead of them, and the first cycle would be lost).
            if token.is_none()
                && subscribed(lanes.iter().map(|l| l.subscribers()), &self.plan)
                && self.session.info().peers_zid().wait().next().is_some()
            {
                token = Some(
                    self.session
                        .liveliness()
                        .declare_token(&self.ready_key)
                        .wait()
                        .map_err(|e| anyhow::anyhow!("zenoh ready token: {}", crate::session::zenoh_message(&e)))?,
                );
                update(&self.status, |s| s.ready = true);
            }
            match rx.recv_timeout(Duration::from_millis(if token.is_some() { 100 } else { 5 })) {
                Ok((i, bytes)) => {
                    let lane = &mut lanes[i];
                    let key = lane.key();
                    let d = lane.deliver(&bytes, &cx)?;
                    update(&self.status, |s| record(s, key, d));
                }
                Err(mpsc::RecvTimeoutError::Timeout) if !self.quit.load(Ordering::Relaxed) => {}
                Err(_) => return Ok(()),
            }
        }
    }
}

/// Whether every import of `plan` has the local subscribers it waits for, given each lane's
/// subscriber count in the plan's order.
fn subscribed(have: impl Iterator<Item = usize>, plan: &Plan) -> bool {
    have.zip(&plan.import).all(|(n, (_, want))| n >= *want)
}

/// Counts what became of one payload on `key`.
fn record(s: &mut BridgeStatus, key: &str, d: Delivery) {
    match d {
        Delivery::Sent { stops } => {
            *s.imported.entry(key.into()).or_default() += 1;
            if stops {
                s.stopped.insert(key.into());
            }
        }
        Delivery::Echo => s.echoes += 1,
        Delivery::Malformed(why) => {
            *s.malformed.entry(key.into()).or_default() += 1;
            s.last_malformed = Some(format!("{key}: {why}"));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tct_interfaces::services;

    #[test]
    fn every_payload_is_counted_by_what_became_of_it() {
        let mut s = BridgeStatus::default();
        record(&mut s, "motor", Delivery::Sent { stops: false });
        record(&mut s, "motor", Delivery::Sent { stops: true });
        record(&mut s, "process_stats", Delivery::Echo);
        record(&mut s, "motor", Delivery::Malformed("empty payload".into()));
        assert_eq!(s.imported.get("motor"), Some(&2));
        assert!(s.stopped.contains("motor"));
        assert_eq!(s.echoes, 1);
        assert_eq!(s.malformed.get("motor"), Some(&1));
        assert_eq!(s.last_malformed.as_deref(), Some("motor: empty payload"));
        assert!(!s.imported.contains_key("process_stats"));
    }

    #[test]
    fn the_host_is_ready_once_every_import_has_its_subscribers() {
        let plan = Plan {
            local: vec![],
            export: vec![],
            watched: vec![],
            import: vec![(&services::ROBOT_STATE, 2), (&services::PROCESS_STATS, 0)],
            producers: vec![None, None],
            clock: tct_runtime::Clock::Wall,
        };
        assert!(!subscribed([1, 0].into_iter(), &plan));
        assert!(subscribed([2, 0].into_iter(), &plan));
        assert!(subscribed([3, 5].into_iter(), &plan));
    }
}
