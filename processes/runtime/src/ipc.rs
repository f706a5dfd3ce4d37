//! iceoryx2 ports: every service is a publish/subscribe service plus an event service of the
//! same name that wakes the subscribers.

use anyhow::Result;
use iceoryx2::node::NodeView;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use tct_interfaces::msg::{Message, now_ns};
use tct_interfaces::services::ServiceSpec;

/// Queue depth of every subscriber: lockstep has one message in flight per service; the wall
/// clock keeps the newest.
pub const BUFFER: usize = 16;
/// Queue depth a subscriber may ask for: the launcher's recorder polls with this one
/// ([`Ipc::poller`]), so that a lockstep graph may run [`RECORD_BUFFER`]` / 2` cycles ahead of
/// it, and the zenoh bridge's subscribers have it ([`Ipc::poller`], [`Ipc::deep_receiver`]):
/// nothing waits for the bridge of a one-host graph, whose lockstep cycles can come a few
/// thousand a second; every other subscriber keeps [`BUFFER`].
pub const RECORD_BUFFER: usize = 64;
/// Publishers per service (the stats service has one per process).
pub const MAX_PUBLISHERS: usize = 16;
/// Subscribers per service.
pub const MAX_SUBSCRIBERS: usize = 16;

/// The iceoryx2 configuration for a prefix.
pub fn config(prefix: &str) -> Result<Config> {
    let mut cfg = Config::default();
    cfg.global.prefix =
        FileName::new(prefix.as_bytes()).map_err(|e| anyhow::anyhow!("bad iceoryx2 prefix {prefix:?}: {e:?}"))?;
    Ok(cfg)
}

/// A process's iceoryx2 node.
#[derive(Debug)]
pub struct Ipc {
    /// The node.
    pub node: Node<ipc::Service>,
}

impl Ipc {
    /// A node named `name` under `prefix`.
    pub fn new(prefix: &str, name: &str) -> Result<Ipc> {
        let cfg = config(prefix)?;
        let node_name: NodeName = name.try_into().map_err(|e| anyhow::anyhow!("node name {name}: {e:?}"))?;
        let node = NodeBuilder::new()
            .name(&node_name)
            .config(&cfg)
            .create::<ipc::Service>()
            .map_err(|e| anyhow::anyhow!("creating iceoryx2 node {name}: {e:?}"))?;
        Ok(Ipc { node })
    }

    fn service_name(spec: &ServiceSpec) -> Result<ServiceName> {
        spec.name.try_into().map_err(|e| anyhow::anyhow!("service name {}: {e:?}", spec.name))
    }

    fn pubsub<T: Message>(
        &self,
        spec: &ServiceSpec,
    ) -> Result<iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>> {
        anyhow::ensure!(
            spec.type_name == T::TYPE_NAME,
            "service {} carries {}, not {}",
            spec.name,
            spec.type_name,
            T::TYPE_NAME
        );
        self.node
            .service_builder(&Self::service_name(spec)?)
            .publish_subscribe::<T>()
            .subscriber_max_buffer_size(RECORD_BUFFER)
            .history_size(0)
            .max_publishers(MAX_PUBLISHERS)
            .max_subscribers(MAX_SUBSCRIBERS)
            .max_nodes(32)
            .open_or_create()
            .map_err(|e| anyhow::anyhow!("opening service {}: {e:?}", spec.name))
    }

    fn event(&self, spec: &ServiceSpec) -> Result<iceoryx2::service::port_factory::event::PortFactory<ipc::Service>> {
        self.node
            .service_builder(&Self::service_name(spec)?)
            .event()
            .max_notifiers(MAX_PUBLISHERS)
            .max_listeners(MAX_SUBSCRIBERS)
            .max_nodes(32)
            .open_or_create()
            .map_err(|e| anyhow::anyhow!("opening event service {}: {e:?}", spec.name))
    }

    /// A sender on `spec`.
    pub fn sender<T: Message>(&self, spec: &ServiceSpec) -> Result<Sender<T>> {
        let service = self.pubsub::<T>(spec)?;
        let publisher = service
            .publisher_builder()
            .max_loaned_samples(2)
            .create()
            .map_err(|e| anyhow::anyhow!("publisher on {}: {e:?}", spec.name))?;
        let notifier = self
            .event(spec)?
            .notifier_builder()
            .create()
            .map_err(|e| anyhow::anyhow!("notifier on {}: {e:?}", spec.name))?;
        Ok(Sender { publisher, notifier, service: spec.name, service_factory: service })
    }

    /// A receiver on `spec`.
    pub fn receiver<T: Message>(&self, spec: &ServiceSpec) -> Result<Receiver<T>> {
        self.receiver_of_depth(spec, BUFFER)
    }

    /// A receiver on `spec` that may fall [`RECORD_BUFFER`] messages behind before it loses one:
    /// for a process off the cycle chain that nothing waits for (the zenoh bridge).
    pub fn deep_receiver<T: Message>(&self, spec: &ServiceSpec) -> Result<Receiver<T>> {
        self.receiver_of_depth(spec, RECORD_BUFFER)
    }

    fn receiver_of_depth<T: Message>(&self, spec: &ServiceSpec, depth: usize) -> Result<Receiver<T>> {
        let poller = self.subscriber::<T>(spec, depth)?;
        let event = self.event(spec)?;
        let listener =
            event.listener_builder().create().map_err(|e| anyhow::anyhow!("listener on {}: {e:?}", spec.name))?;
        let holder =
            event.notifier_builder().create().map_err(|e| anyhow::anyhow!("notifier on {}: {e:?}", spec.name))?;
        Ok(Receiver { poller, listener, holder })
    }

    /// A subscriber on `spec` without a wake-up listener: its owner polls it, and no sender
    /// spends a notification on it (the launcher's recorder).
    pub fn poller<T: Message>(&self, spec: &ServiceSpec) -> Result<Poller<T>> {
        self.subscriber::<T>(spec, RECORD_BUFFER)
    }

    fn subscriber<T: Message>(&self, spec: &ServiceSpec, depth: usize) -> Result<Poller<T>> {
        let subscriber = self
            .pubsub::<T>(spec)?
            .subscriber_builder()
            .buffer_size(depth)
            .create()
            .map_err(|e| anyhow::anyhow!("subscriber on {}: {e:?}", spec.name))?;
        Ok(Poller { subscriber, service: spec.name })
    }
}

/// Receives one message type by polling (no listener).
#[derive(Debug)]
pub struct Poller<T: Message> {
    subscriber: Subscriber<ipc::Service, T, ()>,
    service: &'static str,
}

impl<T: Message> Poller<T> {
    /// The next message, copied out of shared memory, if any.
    pub fn try_recv(&self) -> Result<Option<T>> {
        match self.subscriber.receive() {
            Ok(Some(sample)) => Ok(Some(*sample.payload())),
            Ok(None) => Ok(None),
            Err(e) => Err(anyhow::anyhow!("receive on {}: {e:?}", self.service)),
        }
    }

    /// Whether a message is waiting: a read of shared memory, no system call (a pre-wake's
    /// rehearsal asks it between steps). An error counts as a message (the caller stops what
    /// it does to receive it, and sees the error there).
    #[inline]
    pub fn has_pending(&self) -> bool {
        self.subscriber.has_samples().unwrap_or(true)
    }
}

/// Publishes one message type and wakes its subscribers.
#[derive(Debug)]
pub struct Sender<T: Message> {
    publisher: Publisher<ipc::Service, T, ()>,
    notifier: Notifier<ipc::Service>,
    service_factory: iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>,
    service: &'static str,
}

impl<T: Message> Sender<T> {
    /// Stamps `sent_ns`, writes `msg` into shared memory and wakes the subscribers. Returns
    /// how many subscribers it reached.
    pub fn send(&mut self, mut msg: T) -> Result<usize> {
        msg.header_mut().sent_ns = now_ns();
        self.forward(msg)
    }

    /// Writes `msg` as it is, keeping its `sent_ns`: a bridge relaying a message from another
    /// host, so the receiver's hop latency covers the whole way from the original sender.
    pub fn forward(&mut self, msg: T) -> Result<usize> {
        let sample = self.publisher.loan_uninit().map_err(|e| anyhow::anyhow!("loan on {}: {e:?}", self.service))?;
        let n = sample.write_payload(msg).send().map_err(|e| anyhow::anyhow!("send on {}: {e:?}", self.service))?;
        // The message is in the subscribers' queues before the listeners' state is read: a
        // listener whose wake-ups are held ([`Input::hold_wakeups`]) sees it when it looks
        // after releasing them (its own fence there), or is woken.
        std::sync::atomic::fence(std::sync::atomic::Ordering::SeqCst);
        self.notifier.notify().map_err(|e| anyhow::anyhow!("notify on {}: {e:?}", self.service))?;
        Ok(n)
    }

    /// Loans a sample, writes a default message into it and hands it back unsent: the send
    /// path's code and the sample memory are warm for the next real send, and no subscriber
    /// sees anything. A pre-wake calls it; a loan refused (every sample out) is no error here.
    pub fn rehearse(&mut self) {
        if let Ok(sample) = self.publisher.loan_uninit() {
            drop(std::hint::black_box(sample.write_payload(T::default())));
        }
    }

    /// Subscribers connected now.
    pub fn subscribers(&self) -> usize {
        self.service_factory.dynamic_config().number_of_subscribers()
    }

    /// Waits until at least `n` subscribers are connected, so a first message is not lost.
    /// Returns early, with `Ok`, on SIGINT/SIGTERM: the caller's event loop then ends at once
    /// as interrupted, through the same shutdown path as a signal later in the run (for the
    /// gateway that path tells the robot to stop).
    pub fn wait_for_subscribers(&self, n: usize, limit: std::time::Duration) -> Result<()> {
        let start = std::time::Instant::now();
        while self.subscribers() < n && !crate::signals::requested() {
            anyhow::ensure!(
                start.elapsed() < limit,
                "only {} of {n} subscribers on {} after {:.0} s",
                self.subscribers(),
                self.service,
                limit.as_secs_f64()
            );
            std::thread::sleep(std::time::Duration::from_millis(2));
        }
        Ok(())
    }
}

/// Receives one message type: a subscriber and its wake-up listener.
#[derive(Debug)]
pub struct Receiver<T: Message> {
    poller: Poller<T>,
    /// The wake-up listener (attach it to a WaitSet).
    pub listener: Listener<ipc::Service>,
    /// A notifier of the receiver's own service, for [`Input::hold_wakeups`].
    holder: Notifier<ipc::Service>,
}

/// What an event loop waits on ([`crate::event_loop`]).
///
/// A sender's wake-up is a system call to every listener of its service (iceoryx2's event, a
/// datagram), about 6 µs of the sender's cycle measured in the graph, unless the listener is
/// still notified from an earlier one it has not taken: iceoryx2 then skips the call. A loop
/// that polls its inputs for a while (the pre-wake's spin) can make its listeners notified
/// itself beforehand ([`Input::hold_wakeups`]) and poll [`Input::has_pending`] without taking
/// the notifications: its senders then skip their system calls, and it sees their messages
/// in shared memory. Before it blocks, it takes them ([`Input::release_wakeups`]) and looks at
/// its subscribers once more: a message sent before that had no wake-up.
pub trait Input {
    /// The wake-up listener (attached to the loop's WaitSet).
    fn listener(&self) -> &Listener<ipc::Service>;
    /// Whether a message is waiting (shared memory, no system call).
    fn has_pending(&self) -> bool;
    /// Leaves the listener notified (one notification of its own service), so that its senders
    /// skip their wake-up while the owner polls; it also reaches the service's other listeners,
    /// as a spurious wake-up.
    fn hold_wakeups(&self) -> Result<()>;
    /// Takes every notification waiting: the next message's sender wakes the listener again.
    fn release_wakeups(&self) -> Result<()> {
        self.listener().try_wait(|_| {}).map_err(|e| anyhow::anyhow!("taking the notifications: {e:?}"))?;
        Ok(())
    }
}

impl<T: Message> Input for Receiver<T> {
    fn listener(&self) -> &Listener<ipc::Service> {
        &self.listener
    }

    #[inline]
    fn has_pending(&self) -> bool {
        self.poller.has_pending()
    }

    fn hold_wakeups(&self) -> Result<()> {
        self.holder.notify().map_err(|e| anyhow::anyhow!("notify on {}: {e:?}", self.poller.service))?;
        Ok(())
    }
}

impl<T: Message> Receiver<T> {
    /// The next message, copied out of shared memory, if any.
    #[inline]
    pub fn try_recv(&self) -> Result<Option<T>> {
        self.poller.try_recv()
    }

    /// [`Poller::has_pending`].
    #[inline]
    pub fn has_pending(&self) -> bool {
        self.poller.has_pending()
    }
}

/// What [`clean_dead_nodes`] did.
#[derive(Debug, Clone, Default)]
pub struct DeadNodes {
    /// Dead nodes whose resources are gone now (iceoryx2 removed them, or found them removed).
    pub cleaned: usize,
    /// Dead nodes iceoryx2 could not clean, with its reason: typically a process killed while it
    /// created its node or a service, whose files are half-made.
    pub failed: Vec<String>,
}

/// Removes the resources of dead nodes under `prefix` through iceoryx2. A node another
/// process cleaned meanwhile (`ResourcesAlreadyCleanedUp`) counts as cleaned; a node iceoryx2
/// cannot clean is reported, not an error: the caller decides what else to remove.
pub fn clean_dead_nodes(prefix: &str) -> Result<DeadNodes> {
    use iceoryx2::node::NodeCleanupFailure;
    quiet_global_config();
    let cfg = config(prefix)?;
    let mut dead = Vec::new();
    Node::<ipc::Service>::list(&cfg, |state| {
        if let NodeState::Dead(view) = state {
            dead.push(view);
        }
        CallbackProgression::Continue
    })
    .map_err(|e| anyhow::anyhow!("listing iceoryx2 nodes: {e:?}"))?;
    let mut out = DeadNodes::default();
    for view in dead {
        let name = view.details().as_ref().map_or("(unnamed)".to_string(), |d| d.name().as_str().to_string());
        match view.try_remove_stale_resources() {
            Ok(()) | Err(NodeCleanupFailure::ResourcesAlreadyCleanedUp) => out.cleaned += 1,
            Err(e) => out.failed.push(format!("{name}: {e:?}")),
        }
    }
    Ok(out)
}

/// iceoryx2 reads its global configuration on its first use (the removal of a dead node's
/// resources uses it) and warns that no configuration file exists: our ports get their
/// configuration from [`config`], so that first read is made here once, without the warning.
fn quiet_global_config() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        set_log_level(LogLevel::Error);
        let _ = Config::global_config();
        set_log_level_from_env_or_default();
    });
}

/// Nodes alive under `prefix`, by name; a node alive but still being created (its details not
/// written yet) is listed as `(starting)`, so that "nothing alive" means nothing is.
pub fn alive_nodes(prefix: &str) -> Result<Vec<String>> {
    let cfg = config(prefix)?;
    let mut names = Vec::new();
    Node::<ipc::Service>::list(&cfg, |state| {
        if let NodeState::Alive(view) = state {
            names.push(view.details().as_ref().map_or("(starting)".to_string(), |d| d.name().as_str().to_string()));
        }
        CallbackProgression::Continue
    })
    .map_err(|e| anyhow::anyhow!("listing iceoryx2 nodes: {e:?}"))?;
    Ok(names)
}

#[cfg(test)]
mod tests {
    use super::*;
    use tct_interfaces::msg::{Header, MotorFrame};
    use tct_interfaces::services;

    /// A node of its own prefix (`tct_test_TAG_PID_`), with a sender and a receiver of the
    /// motor service on it.
    fn motor_ports(tag: &str) -> (String, Ipc, Sender<MotorFrame>, Receiver<MotorFrame>) {
        let prefix = format!("tct_test_{tag}_{}_", std::process::id());
        let ipc = Ipc::new(&prefix, &format!("{tag}-test")).expect("node");
        let tx = ipc.sender::<MotorFrame>(&services::MOTOR).expect("sender");
        let rx = ipc.receiver::<MotorFrame>(&services::MOTOR).expect("receiver");
        (prefix, ipc, tx, rx)
    }

    fn frame(cycle: u64) -> MotorFrame {
        MotorFrame { header: Header { cycle, ..Header::default() }, ..MotorFrame::default() }
    }

    #[test]
    fn a_rehearsed_send_reaches_nobody_and_keeps_no_sample() {
        let (prefix, ipc, mut tx, rx) = motor_ports("rehearse");
        for cycle in 1..=5 {
            // More rehearsals than the sender may hold samples (2): one kept would fail the send.
            for _ in 0..4 {
                tx.rehearse();
            }
            assert!(rx.try_recv().expect("receive").is_none(), "a rehearsal sent nothing");
            assert_eq!(rx.listener.try_wait(|_| {}).expect("events"), 0, "and woke nobody");
            assert_eq!(tx.send(frame(cycle)).expect("a real send after rehearsals"), 1);
            assert_eq!(rx.try_recv().expect("receive").map(|m| m.header.cycle), Some(cycle));
            assert!(rx.try_recv().expect("receive").is_none(), "exactly the one message");
            assert_eq!(rx.listener.try_wait(|_| {}).expect("events"), 1, "one wake-up for it");
        }
        drop((tx, rx, ipc));
        // What iceoryx2 keeps of a prefix after its last node (its global segment) goes too.
        crate::prefix_files::remove_all(&prefix).expect("removing the test's files");
    }

    #[test]
    fn a_message_sent_while_the_wake_ups_are_held_is_there_after_their_release_and_later_ones_wake() {
        let (prefix, ipc, mut tx, rx) = motor_ports("hold");
        let other = ipc.receiver::<MotorFrame>(&services::MOTOR).expect("a second receiver");
        for cycle in 1..=5 {
            rx.hold_wakeups().expect("hold");
            assert!(!rx.has_pending(), "holding sends no message");
            // The other listener of the service gets the hold's notification (a spurious wake-up).
            assert_eq!(other.listener.try_wait(|_| {}).expect("events"), 1);
            assert_eq!(tx.send(frame(cycle)).expect("send"), 2);
            assert!(rx.has_pending(), "seen in shared memory while held");
            // A listener that holds nothing is woken by the sender.
            assert_eq!(other.listener.try_wait(|_| {}).expect("events"), 1);
            rx.release_wakeups().expect("release");
            assert_eq!(rx.listener.try_wait(|_| {}).expect("events"), 0, "all taken");
            assert!(rx.has_pending(), "a message sent while held is there after the release");
            assert_eq!(rx.try_recv().expect("receive").map(|m| m.header.cycle), Some(cycle));
            assert!(!rx.has_pending());
            // Released, the next message wakes the listener.
            assert_eq!(tx.send(frame(100 + cycle)).expect("send"), 2);
            assert_eq!(rx.listener.try_wait(|_| {}).expect("events"), 1, "woken once released");
            assert_eq!(rx.try_recv().expect("receive").map(|m| m.header.cycle), Some(100 + cycle));
            assert_eq!(other.listener.try_wait(|_| {}).expect("events"), 1, "the other is woken by the sender");
            while other.try_recv().expect("receive").is_some() {}
        }
        drop((tx, rx, other, ipc));
        crate::prefix_files::remove_all(&prefix).expect("removing the test's files");
    }
}
