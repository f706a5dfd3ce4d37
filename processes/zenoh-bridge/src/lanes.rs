//! The lanes of the bridge: one per bridged service and direction.
//!
//! - Out: an iceoryx2 subscriber whose messages are put on `tct/<robot>/<topic>`; with a
//!   listener that wakes the bridge on each message, or, for a service only monitors watch
//!   ([`crate::Plan::wakes_on`]), without one: read whenever the bridge wakes, on the wall clock
//!   [`AFTER_CHAIN`] after the cycle chain's end ([`read_watched_in`]), and at least every
//!   [`WATCH_DRAIN`].
//! - In: a zenoh subscriber whose payloads are decoded and published into iceoryx2, for a
//!   service whose producer runs on another host. A payload that does not decode is counted
//!   and dropped; it never reaches a process.

use crate::counters::update;
use anyhow::Result;
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::sync::Mutex;
use tct_interfaces::msg::{
    BrainStats, Episodic, Message, MotorFrame, ProcessKind, ProcessStats, RewardSignal, RobotState, SensorFrame,
    SpikeCounts,
};
use tct_interfaces::services::ServiceSpec;
use tct_interfaces::wire::{BridgeStatus, Status, decode, encode};
use tct_runtime::stage::CYCLE_NS;
use tct_runtime::{Input, Ipc, Poller, Receiver, Sender};
use zenoh::Wait;

/// Calls `make::<T>(args)` with the message type of `spec`.
macro_rules! dispatch {
    ($spec:expr, $make:ident, $($arg:expr),*) => {{
        use tct_interfaces::services as s;
        match $spec.key {
            k if k == s::ROBOT_STATE.key => $make::<RobotState>($($arg),*),
            k if k == s::SENSOR_FRAME.key => $make::<SensorFrame>($($arg),*),
            k if k == s::REWARD.key => $make::<RewardSignal>($($arg),*),
            k if k == s::SPIKES.key => $make::<SpikeCounts>($($arg),*),
            k if k == s::MOTOR.key => $make::<MotorFrame>($($arg),*),
            k if k == s::BRAIN_STATS.key => $make::<BrainStats>($($arg),*),
            k if k == s::PROCESS_STATS.key => $make::<ProcessStats>($($arg),*),
            k => anyhow::bail!("service {k} cannot be bridged"),
        }
    }};
}

/// The longest a watched lane without a listener waits to be read while nothing else wakes
/// the bridge (its subscriber holds [`tct_runtime::ipc::RECORD_BUFFER`] messages).
pub const WATCH_DRAIN: std::time::Duration = std::time::Duration::from_millis(20);

/// On the wall clock, how long after a cycle's last chain message is due the bridge reads the
/// watched exports: the chain's hops are over by then (a few hundred µs after its first), and
/// the next cycle's pre-wakes (1 ms before its start) are far.
pub const AFTER_CHAIN: std::time::Duration = std::time::Duration::from_millis(2);

/// How long from `now_ns` until the bridge reads the watched exports on the wall clock:
/// [`AFTER_CHAIN`] after the next cycle's last chain message is due, counted in whole cycles
/// from the newest one read (sent at `newest_ns`), the first such time still ahead. `None`
/// before any (times are the messages' `sent_ns` clock).
pub fn read_watched_in(newest_ns: u64, now_ns: u64) -> Option<std::time::Duration> {
    if newest_ns == 0 {
        return None;
    }
    let first = newest_ns + AFTER_CHAIN.as_nanos() as u64;
    let due = if now_ns < first { first } else { first + ((now_ns - first) / CYCLE_NS + 1) * CYCLE_NS };
    Some(std::time::Duration::from_nanos(due - now_ns))
}

/// The services of the cycle chain, each ending with the schedule's stop message.
pub const CHAIN: [&str; 5] = ["robot_state", "sensor_frame", "reward", "spikes", "motor"];

/// A message the bridge carries.
pub trait Bridgeable: Message + Serialize + DeserializeOwned {
    /// The schedule's stop message.
    fn stops(&self) -> bool {
        false
    }
    /// The process that produced it, for services every process publishes.
    fn origin(&self) -> Option<ProcessKind> {
        None
    }
    /// What the status queryable answers for it.
    fn status(&self) -> Option<Status> {
        None
    }
}

macro_rules! episodic_bridgeable {
    ($($t:ty),*) => {
        $(impl Bridgeable for $t {
            fn stops(&self) -> bool {
                self.episode().stops()
            }
        })*
    };
}
episodic_bridgeable!(RobotState, SensorFrame, RewardSignal, SpikeCounts, MotorFrame);
impl Bridgeable for BrainStats {}
impl Bridgeable for ProcessStats {
    fn origin(&self) -> Option<ProcessKind> {
        ProcessKind::from_u8(self.process)
    }
    fn status(&self) -> Option<Status> {
        Some(Status::of(self))
    }
}

/// What a lane sees of the bridge.
pub struct Context<'a> {
    /// The processes of this host.
    pub local: &'a [ProcessKind],
    /// Counters, shared with the inbound thread and the status queryable.
    pub status: &'a Mutex<BridgeStatus>,
}

impl Context<'_> {
    fn is_local(&self, origin: Option<ProcessKind>) -> bool {
        origin.is_none_or(|o| self.local.contains(&o))
    }

    fn count(&self, f: impl FnOnce(&mut BridgeStatus)) {
        update(self.status, f);
    }
}

/// iceoryx2 → zenoh.
pub trait Outbound {
    /// The service key.
    fn key(&self) -> &'static str;
    /// The `sent_ns` of the newest message forwarded (0: none yet).
    fn newest_sent_ns(&self) -> u64;
    /// Its subscriber with a wake-up listener, if it wakes the bridge.
    fn input(&self) -> Option<&dyn Input>;
    /// Forwards everything waiting; returns whether anything came, and the statistics seen.
    fn pump(&self, cx: &Context<'_>, statuses: &mut Vec<Status>) -> Result<bool>;
}

/// An outbound lane's subscriber.
enum Rx<T: Message> {
    /// Wakes the bridge on each message.
    Woken(Box<Receiver<T>>),
    /// Read when the bridge wakes for something else: no sender spends a notification on it.
    Polled(Poller<T>),
}

impl<T: Message> Rx<T> {
    fn try_recv(&self) -> Result<Option<T>> {
        match self {
            Rx::Woken(r) => r.try_recv(),
            Rx::Polled(p) => p.try_recv(),
        }
    }
}

struct Out<T: Message> {
    key: &'static str,
    rx: Rx<T>,
    publisher: zenoh::pubsub::Publisher<'static>,
    newest_sent_ns: std::cell::Cell<u64>,
}

impl<T: Bridgeable> Outbound for Out<T> {
    fn key(&self) -> &'static str {
        self.key
    }

    fn newest_sent_ns(&self) -> u64 {
        self.newest_sent_ns.get()
    }

    fn input(&self) -> Option<&dyn Input> {
        match &self.rx {
            Rx::Woken(r) => Some(r.as_ref()),
            Rx::Polled(_) => None,
        }
    }

    fn pump(&self, cx: &Context<'_>, statuses: &mut Vec<Status>) -> Result<bool> {
        let mut any = false;
        while let Some(m) = self.rx.try_recv()? {
            any = true;
            self.newest_sent_ns.set(self.newest_sent_ns.get().max(m.header().sent_ns));
            // Statistics of another host's processes came in through this bridge: not ours
            // to send back.
            if !cx.is_local(m.origin()) {
                continue;
            }
            statuses.extend(m.status());
            self.publisher
                .put(encode(&m)?)
                .wait()
                .map_err(|e| anyhow::anyhow!("zenoh put on {}: {}", self.key, crate::session::zenoh_message(&e)))?;
            cx.count(|s| {
                *s.exported.entry(self.key.into()).or_default() += 1;
                if m.stops() {
                    s.stopped.insert(self.key.into());
                }
            });
        }
        Ok(any)
    }
}

/// An outbound lane for `spec`; with a listener if it `wakes` the bridge.
pub fn outbound(
    ipc: &Ipc,
    session: &zenoh::Session,
    robot: &str,
    spec: &ServiceSpec,
    wakes: bool,
) -> Result<Box<dyn Outbound>> {
    fn make<T: Bridgeable>(
        ipc: &Ipc,
        session: &zenoh::Session,
        robot: &str,
        spec: &ServiceSpec,
        wakes: bool,
    ) -> Result<Box<dyn Outbound>> {
        let publisher = session
            .declare_publisher(tct_interfaces::zenoh_keys::topic(robot, spec.key))
            // Lossless: a lockstep run across hosts needs every message, in order.
            .congestion_control(zenoh::qos::CongestionControl::Block)
            .express(true)
            .wait()
            .map_err(|e| anyhow::anyhow!("zenoh publisher {}: {}", spec.key, crate::session::zenoh_message(&e)))?;
        // As deep as the polled lanes: the lane that wakes the bridge (the motor command) must
        // not be the first to overflow when the bridge falls behind a fast lockstep graph.
        let rx = if wakes { Rx::Woken(Box::new(ipc.deep_receiver(spec)?)) } else { Rx::Polled(ipc.poller(spec)?) };
        Ok(Box::new(Out::<T> { key: spec.key, rx, publisher, newest_sent_ns: std::cell::Cell::new(0) }))
    }
    dispatch!(spec, make, ipc, session, robot, spec, wakes)
}

/// What became of one inbound payload.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Delivery {
    /// Published into iceoryx2; whether it was the stop message.
    Sent {
        /// The schedule's stop message.
        stops: bool,
    },
    /// Statistics of a process of this host, coming back: ignored.
    Echo,
    /// Did not decode: dropped.
    Malformed(String),
}

/// zenoh → iceoryx2.
pub trait Inbound {
    /// The service key.
    fn key(&self) -> &'static str;
    /// Decodes and publishes one payload.
    fn deliver(&mut self, bytes: &[u8], cx: &Context<'_>) -> Result<Delivery>;
    /// Subscribers on this host now.
    fn subscribers(&self) -> usize;
}

struct In<T: Message> {
    key: &'static str,
    tx: Sender<T>,
}

impl<T: Bridgeable> Inbound for In<T> {
    fn key(&self) -> &'static str {
        self.key
    }

    fn deliver(&mut self, bytes: &[u8], cx: &Context<'_>) -> Result<Delivery> {
        let m = match decode::<T>(bytes) {
            Ok(m) => m,
            Err(e) => return Ok(Delivery::Malformed(format!("{e:#}"))),
        };
        if cx.is_local(m.origin()) && m.origin().is_some() {
            return Ok(Delivery::Echo);
        }
        let stops = m.stops();
        self.tx.forward(m)?;
        Ok(Delivery::Sent { stops })
    }

    fn subscribers(&self) -> usize {
        self.tx.subscribers()
    }
}

/// An inbound lane for `spec` (its iceoryx2 publisher).
pub fn inbound(ipc: &Ipc, spec: &ServiceSpec) -> Result<Box<dyn Inbound>> {
    fn make<T: Bridgeable>(ipc: &Ipc, spec: &ServiceSpec) -> Result<Box<dyn Inbound>> {
        Ok(Box::new(In::<T> { key: spec.key, tx: ipc.sender(spec)? }))
    }
    dispatch!(spec, make, ipc, spec)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_watched_exports_are_read_after_each_cycle_chain_end_in_the_phase_of_the_newest() {
        const MS: u64 = 1_000_000;
        let after = AFTER_CHAIN.as_nanos() as u64;
        let t = 1_000 * MS;
        assert_eq!(read_watched_in(0, t), None, "nothing read yet: nothing to time by");
        let read = |now| read_watched_in(t, now).map(|d| d.as_nanos() as u64);
        // Read right after the newest came: AFTER_CHAIN after it.
        assert_eq!(read(t + MS / 10), Some(after - MS / 10));
        // Read then, or later in the cycle: the next cycle's end, AFTER_CHAIN after it.
        assert_eq!(read(t + after), Some(CYCLE_NS));
        assert_eq!(read(t + after + 5 * MS), Some(CYCLE_NS - 5 * MS));
        // The next cycle's message did not come (a late chain, the run's end): the same phase,
        // the cycles already past skipped, never a time behind now.
        assert_eq!(read(t + after + 3 * CYCLE_NS + MS), Some(CYCLE_NS - MS));
        assert_eq!(read(t + after + 2 * CYCLE_NS), Some(CYCLE_NS));
        for now in (t..t + 5 * CYCLE_NS).step_by(997_003) {
            let d = read(now).expect("due");
            assert!(d > 0 && d <= CYCLE_NS, "{now}: {d}");
            assert_eq!((now + d - t - after) % CYCLE_NS, 0, "in phase with the newest");
        }
    }
}
