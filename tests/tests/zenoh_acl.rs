//! The zenoh access-control policy and mutual TLS (`launch/zenoh/*.json5`,
//! `zenoh_bridge::security`), over real zenoh sessions on real TLS sockets on 127.0.0.1.
//!
//! A "host" session plays the bridge of the graph: it listens with `bridge.json5` and the bridge
//! certificate, subscribes to `tct/r/motor` (what would go into the graph), answers
//! `tct/r/status/*`, holds the liveliness token `tct/r/alive/tct-brain` and publishes
//! `tct/r/spikes` all the time. Then:
//! - a remote bridge (bridge certificate) is part of the graph: its motor commands arrive. This is
//!   also the positive control the negative checks lean on: right before and after a window in
//!   which something must not arrive, the same path is shown to carry a remote bridge's message;
//! - a monitor (`monitor.json5`, monitor certificate) watches everything, but what it publishes,
//!   declares or answers never reaches the host, whatever zenoh mode it opens in;
//! - a session without a certificate from the pipeline's CA gets nothing at all.
//!
//! Every test has its own certificate directory, its own ports and a hard time limit; waits for
//! what must happen are bounded and generous, and nothing asserts on timing.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use tct_tests::free_port;
use zenoh::Wait;
use zenoh::pubsub::Subscriber;
use zenoh::sample::Sample;
use zenoh_bridge::security::{Role, apply_tls, generate};

/// Hard limit of one test.
const LIMIT: Duration = Duration::from_secs(180);
/// The bound on waiting for something that must happen.
const WAIT: Duration = Duration::from_secs(20);
/// How long something that must not happen is given to happen anyway.
const QUIET: Duration = Duration::from_secs(2);
/// Timeout of one zenoh get.
const GET: Duration = Duration::from_secs(3);

type Channel<T> = zenoh::handlers::FifoChannelHandler<T>;

/// Runs `test` on its own thread and fails if it takes longer than [`LIMIT`].
fn with_limit(test: impl FnOnce() + Send + 'static) {
    let (tx, rx) = std::sync::mpsc::channel();
    let t = std::thread::spawn(move || {
        test();
        let _ = tx.send(());
    });
    match rx.recv_timeout(LIMIT) {
        Ok(()) => t.join().expect("test thread"),
        // The test panicked: join to report its panic.
        Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
            if let Err(e) = t.join() {
                std::panic::resume_unwind(e);
            }
        }
        Err(std::sync::mpsc::RecvTimeoutError::Timeout) => panic!("test exceeded {LIMIT:?}"),
    }
}

fn config_file(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../launch/zenoh").join(name)
}

/// A session's configuration as the processes make it (`zenoh_config`: the file, which keeps
/// its own mode if it names one, else peer; the endpoints), then `mode` if given (a session may
/// open in any mode it likes), then the role's TLS files from `tls`.
fn config(
    file: &Path,
    mode: Option<&str>,
    listen: &[String],
    connect: &[String],
    tls: Option<(&Path, Role)>,
) -> zenoh::Config {
    let mut cfg = zenoh_bridge::zenoh_config(Some(file), "peer", listen, connect).expect("zenoh config");
    if let Some(mode) = mode {
        cfg.insert_json5("mode", &format!("{mode:?}")).expect("mode");
    }
    if let Some((dir, role)) = tls {
        apply_tls(&mut cfg, dir, role).expect("apply_tls");
    }
    cfg
}

fn open(cfg: zenoh::Config) -> zenoh::Session {
    zenoh::open(cfg).wait().expect("open a zenoh session")
}

/// A new certificate directory.
fn certs() -> tempfile::TempDir {
    let dir = tempfile::tempdir().expect("tempdir");
    generate(dir.path(), &[], &[], false).expect("generate certificates");
    dir
}

fn text(s: &Sample) -> String {
    String::from_utf8_lossy(&s.payload().to_bytes()).into_owned()
}

/// Polls `f` until it gives a value; fails after [`WAIT`].
fn wait_for<T>(what: &str, mut f: impl FnMut() -> Option<T>) -> T {
    let start = Instant::now();
    loop {
        if let Some(v) = f() {
            return v;
        }
        assert!(start.elapsed() < WAIT, "{what}: not within {WAIT:?}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The keys of the liveliness tokens `s` can see under `selector`.
fn alive(s: &zenoh::Session, selector: &str) -> BTreeSet<String> {
    let replies = s.liveliness().get(selector).timeout(GET).wait().expect("liveliness get");
    std::iter::from_fn(|| replies.recv().ok())
        .filter_map(|r| r.result().ok().map(|s| s.key_expr().to_string()))
        .collect()
}

/// The payloads of the replies `s` gets for `selector`.
fn replies(s: &zenoh::Session, selector: &str) -> BTreeSet<String> {
    let replies = s.get(selector).timeout(GET).wait().expect("get");
    std::iter::from_fn(|| replies.recv().ok()).filter_map(|r| r.result().ok().map(text)).collect()
}

fn set(items: &[&str]) -> BTreeSet<String> {
    items.iter().map(|s| s.to_string()).collect()
}

/// The bridge of the graph, listening on `tls/127.0.0.1:<port>` (and `extra_listen`).
struct Host {
    session: zenoh::Session,
    endpoint: String,
    motor: Subscriber<Channel<Sample>>,
    _status: zenoh::query::Queryable<()>,
    _alive: zenoh::liveliness::LivelinessToken,
    stop: Arc<AtomicBool>,
    spikes: Option<std::thread::JoinHandle<()>>,
}

impl Host {
    fn start(certs: &Path, policy: &Path, extra_listen: &[String]) -> Host {
        let endpoint = format!("tls/127.0.0.1:{}", free_port());
        let listen: Vec<String> = std::iter::once(endpoint.clone()).chain(extra_listen.iter().cloned()).collect();
        let session = open(config(policy, None, &listen, &[], Some((certs, Role::Bridge))));
        let motor = session.declare_subscriber("tct/r/motor").wait().expect("subscriber");
        let status = session
            .declare_queryable("tct/r/status/*")
            .callback(|q| {
                let _ = q.reply("tct/r/status/tct-brain", "host status").wait();
            })
            .wait()
            .expect("queryable");
        let alive = session.liveliness().declare_token("tct/r/alive/tct-brain").wait().expect("token");
        let stop = Arc::new(AtomicBool::new(false));
        let spikes = {
            let (session, stop) = (session.clone(), stop.clone());
            std::thread::spawn(move || {
                for i in 0u64.. {
                    if stop.load(Ordering::Relaxed) {
                        break;
                    }
                    let _ = session.put("tct/r/spikes", format!("spikes {i}")).wait();
                    std::thread::sleep(Duration::from_millis(20));
                }
            })
        };
        Host { session, endpoint, motor, _status: status, _alive: alive, stop, spikes: Some(spikes) }
    }

    /// Motor commands that arrived, in order.
    fn motor_received(&self) -> Vec<String> {
        std::iter::from_fn(|| self.motor.try_recv().ok().flatten())
            .map(|s| {
                format!("{}{}", text(&s), if s.kind() == zenoh::sample::SampleKind::Delete { "(delete)" } else { "" })
            })
            .collect()
    }

    /// Runs `attempt` every 50 ms for [`QUIET`] and returns the motor commands that arrived
    /// other than a bridge's.
    fn motor_during_quiet(&self, mut attempt: impl FnMut()) -> Vec<String> {
        let mut got = self.motor_received();
        let start = Instant::now();
        while start.elapsed() < QUIET {
            attempt();
            std::thread::sleep(Duration::from_millis(50));
            got.extend(self.motor_received());
        }
        got.extend(self.motor_received());
        got.retain(|p| !p.starts_with(BRIDGE_MOTOR));
        got
    }
}

impl Drop for Host {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.spikes.take() {
            let _ = t.join();
        }
    }
}

fn none_arrived(got: &[String], whose: &str) {
    assert!(
        got.is_empty(),
        "{whose} motor commands reached the graph: {} of them, {:?}...",
        got.len(),
        &got[..got.len().min(3)]
    );
}

/// How a remote bridge's motor commands begin.
const BRIDGE_MOTOR: &str = "from bridge";

/// The positive control: `bridge`'s motor command reaches the host's subscriber. Puts until one
/// arrives, so it also waits for the subscription to have reached `bridge`. Whatever else
/// arrives meanwhile (a latecomer from a window that had to stay quiet) fails the test.
fn bridge_motor_arrives(host: &Host, bridge: &zenoh::Session, tag: &str) {
    let payload = format!("{BRIDGE_MOTOR} {tag}");
    let mut got = host.motor_received();
    wait_for(&format!("the remote bridge's motor command ({tag})"), || {
        bridge.put("tct/r/motor", payload.as_str()).wait().expect("put");
        std::thread::sleep(Duration::from_millis(50));
        got.extend(host.motor_received());
        got.contains(&payload).then_some(())
    });
    got.retain(|p| !p.starts_with(BRIDGE_MOTOR));
    none_arrived(&got, "other sessions'");
}

fn remote_bridge(certs: &Path, host: &Host) -> zenoh::Session {
    open(config(
        &config_file("bridge.json5"),
        None,
        &[],
        std::slice::from_ref(&host.endpoint),
        Some((certs, Role::Bridge)),
    ))
}

/// A monitor with `monitor.json5` and the monitor certificate, in `mode` or the file's.
fn monitor(certs: &Path, host: &Host, mode: Option<&str>) -> zenoh::Session {
    let file = config_file("monitor.json5");
    open(config(&file, mode, &[], std::slice::from_ref(&host.endpoint), Some((certs, Role::Monitor))))
}

/// Waits until `s` receives the host's spikes: its link to the host carries data.
fn receives_spikes(s: &zenoh::Session, who: &str) {
    let spikes = s.declare_subscriber("tct/r/spikes").wait().expect("subscriber");
    wait_for(&format!("{who} receiving tct/r/spikes"), || {
        spikes.recv_timeout(Duration::from_millis(200)).ok().flatten()
    });
}

/// Everything a monitor might try to put into the graph, once.
fn monitor_attempts(m: &zenoh::Session, publisher: &zenoh::pubsub::Publisher<'_>) {
    let _ = m.put("tct/r/motor", "from monitor").wait();
    let _ = publisher.put("from monitor's publisher").wait();
    let _ = m.delete("tct/r/motor").wait();
}

#[test]
fn a_remote_bridge_publishes_into_the_graph_and_a_monitor_only_watches() {
    with_limit(|| {
        let certs = certs();
        let host = Host::start(certs.path(), &config_file("bridge.json5"), &[]);
        // The ACL filters links, not the host's own session.
        host.session.put("tct/r/motor", "local").wait().expect("put");
        let own = host.motor.recv_timeout(WAIT).ok().flatten().map(|s| text(&s));
        assert_eq!(own.as_deref(), Some("local"));

        let remote = remote_bridge(certs.path(), &host);
        let _remote_alive = remote.liveliness().declare_token("tct/r/alive/robot-gateway").wait().expect("token");
        let _remote_status = remote
            .declare_queryable("tct/r/status/*")
            .callback(|q| {
                let _ = q.reply("tct/r/status/robot-gateway", "remote status").wait();
            })
            .wait()
            .expect("queryable");
        bridge_motor_arrives(&host, &remote, "before");
        receives_spikes(&remote, "the remote bridge");
        wait_for("the host seeing the remote bridge's token", || {
            alive(&host.session, "tct/r/alive/*").contains("tct/r/alive/robot-gateway").then_some(())
        });
        wait_for("the host getting the remote bridge's status", || {
            replies(&host.session, "tct/r/status/*").contains("remote status").then_some(())
        });

        // The monitor watches: data, status replies and liveliness, its host's and (routed by the
        // host) the other bridge's.
        let mon = monitor(certs.path(), &host, None);
        receives_spikes(&mon, "the monitor");
        let both = set(&["host status", "remote status"]);
        wait_for("the monitor's status replies", || (replies(&mon, "tct/r/status/*") == both).then_some(()));
        let tokens = set(&["tct/r/alive/robot-gateway", "tct/r/alive/tct-brain"]);
        wait_for("the monitor's liveliness get", || (alive(&mon, "tct/r/alive/*") == tokens).then_some(()));
        let watch = mon.liveliness().declare_subscriber("tct/r/alive/*").history(true).wait().expect("subscriber");
        let mut seen = BTreeSet::new();
        while seen != tokens {
            let s = wait_for("the monitor's liveliness subscriber", || watch.recv_timeout(GET).ok().flatten());
            seen.insert(s.key_expr().to_string());
        }
        // A process appears and goes.
        let motor_alive = host.session.liveliness().declare_token("tct/r/alive/motor-command").wait().expect("token");
        let s = wait_for("a new token at the monitor", || watch.recv_timeout(GET).ok().flatten());
        assert_eq!((s.key_expr().as_str(), s.kind()), ("tct/r/alive/motor-command", zenoh::sample::SampleKind::Put));
        motor_alive.undeclare().wait().expect("undeclare");
        let s = wait_for("a token's end at the monitor", || watch.recv_timeout(GET).ok().flatten());
        assert_eq!((s.key_expr().as_str(), s.kind()), ("tct/r/alive/motor-command", zenoh::sample::SampleKind::Delete));

        // A watcher's key expressions must lie inside tct/**: a wider one is refused, not narrowed.
        let everything = mon.declare_subscriber("*/r/spikes").wait().expect("subscriber");
        assert!(everything.recv_timeout(QUIET).ok().flatten().is_none(), "*/r/spikes reached the monitor");
        assert_eq!(replies(&mon, "**"), BTreeSet::new());
        drop(everything);

        // The monitor cannot publish a motor command, nor pose as a process or answer for one.
        let _fake_alive = mon.liveliness().declare_token("tct/r/alive/intruder").wait().expect("token");
        let _fake_status = mon
            .declare_queryable("tct/r/status/*")
            .callback(|q| {
                let _ = q.reply("tct/r/status/intruder", "fake status").wait();
            })
            .wait()
            .expect("queryable");
        let publisher = mon.declare_publisher("tct/r/motor").wait().expect("publisher");
        let got = host.motor_during_quiet(|| monitor_attempts(&mon, &publisher));
        none_arrived(&got, "the monitor's");
        // Declarations made after the monitor's do reach the host...
        let _late = remote.liveliness().declare_token("tct/r/alive/dopamine").wait().expect("token");
        wait_for("the host seeing a later token of the remote bridge", || {
            alive(&host.session, "tct/r/alive/*").contains("tct/r/alive/dopamine").then_some(())
        });
        bridge_motor_arrives(&host, &remote, "after");
        // ... the monitor's never do.
        std::thread::sleep(QUIET);
        assert_eq!(
            alive(&host.session, "tct/r/alive/*"),
            set(&["tct/r/alive/dopamine", "tct/r/alive/robot-gateway", "tct/r/alive/tct-brain"])
        );
        assert_eq!(replies(&host.session, "tct/r/status/*"), both);
        assert_eq!(alive(&remote, "tct/r/alive/intruder"), BTreeSet::new());
    });
}

#[test]
fn a_monitor_cannot_publish_in_any_mode_even_when_told_of_the_subscriber() {
    with_limit(|| {
        let certs = certs();
        // The shipped policy keeps the subscriptions from the monitor, so a well-behaved zenoh
        // publisher does not even send. To show that the ingress rule alone stops one that does,
        // a second host also lets declare_subscriber out to monitors.
        let shipped = config_file("bridge.json5");
        let told = certs.path().join("bridge-tells-subscribers.json5");
        let policy = std::fs::read_to_string(&shipped).expect("bridge.json5");
        let egress = r#"messages: ["put", "delete", "reply", "declare_queryable", "liveliness_token"]"#;
        assert!(policy.contains(egress), "bridge.json5's monitor egress rule changed: update this test");
        std::fs::write(&told, policy.replace(egress, &egress.replace("]", ", \"declare_subscriber\"]")))
            .expect("write");
        for (policy, tells) in [(&shipped, false), (&told, true)] {
            let host = Host::start(certs.path(), policy, &[]);
            let remote = remote_bridge(certs.path(), &host);
            for mode in ["client", "peer", "router"] {
                let mon = monitor(certs.path(), &host, Some(mode));
                receives_spikes(&mon, &format!("a {mode} monitor"));
                let publisher = mon.declare_publisher("tct/r/motor").wait().expect("publisher");
                let matching = || publisher.matching_status().wait().expect("matching").matching();
                bridge_motor_arrives(&host, &remote, &format!("{mode}, before"));
                if tells {
                    // It knows of the host's subscriber, so it does send its puts.
                    wait_for(&format!("a {mode} monitor's publisher matching"), || matching().then_some(()));
                } else {
                    // By now the host's subscription has reached the bridge; it never reaches
                    // the monitor.
                    assert!(!matching(), "a {mode} monitor learnt of the host's subscriber");
                }
                let got = host.motor_during_quiet(|| monitor_attempts(&mon, &publisher));
                none_arrived(&got, &format!("a {mode} monitor's (told of the subscriber: {tells})"));
                bridge_motor_arrives(&host, &remote, &format!("{mode}, after"));
                mon.close().wait().expect("close");
            }
        }
    });
}

#[test]
fn a_session_without_a_pipeline_certificate_gets_nothing() {
    with_limit(|| {
        let certs = certs();
        let tcp = format!("tcp/127.0.0.1:{}", free_port());
        let host = Host::start(certs.path(), &config_file("bridge.json5"), std::slice::from_ref(&tcp));
        let remote = remote_bridge(certs.path(), &host);
        bridge_motor_arrives(&host, &remote, "before");
        let file = config_file("monitor.json5");
        let ca = serde_json::to_string(&certs.path().join("ca.pem")).expect("path");
        // Trusts the host's CA but presents no certificate.
        let no_cert = |mode: &str, endpoint: &str| {
            let mut cfg = config(&file, Some(mode), &[], &[endpoint.to_string()], None);
            cfg.insert_json5("transport/link/tls/root_ca_certificate", &ca).expect("ca");
            cfg.insert_json5("transport/link/tls/enable_mtls", "false").expect("mtls");
            cfg
        };
        // A bridge certificate of another CA.
        let forged_dir = self::certs();
        let mut forged = config(
            &file,
            Some("client"),
            &[],
            std::slice::from_ref(&host.endpoint),
            Some((forged_dir.path(), Role::Bridge)),
        );
        forged.insert_json5("transport/link/tls/root_ca_certificate", &ca).expect("ca");
        let plain_to_tls = host.endpoint.replace("tls/", "tcp/");
        // A client must reach its first endpoint: each of these is refused at the handshake.
        for (what, cfg) in [
            ("without a client certificate", no_cert("client", &host.endpoint)),
            ("with a certificate of another CA", forged),
            (
                "in plain TCP to the TLS port",
                config(&file, Some("client"), &[], std::slice::from_ref(&plain_to_tls), None),
            ),
        ] {
            assert!(zenoh::open(cfg).wait().is_err(), "a client {what} opened a session to the host");
        }

        // A peer may open anyway and keep trying (or fail, when the refusal comes after the TLS
        // handshake completed on its side); a plain TCP link to the host's TCP port is even
        // accepted, but matches no subject of the policy, so the default (deny) applies to it.
        let peer_no_cert = zenoh::open(no_cert("peer", &host.endpoint)).wait().ok();
        let plain = open(config(&file, Some("peer"), &[], std::slice::from_ref(&tcp), None));
        let plain_zid = plain.info().zid().wait();
        wait_for("the plain TCP link", || host.session.info().peers_zid().wait().any(|z| z == plain_zid).then_some(()));
        let sessions = peer_no_cert
            .iter()
            .map(|s| ("a peer without a client certificate", s))
            .chain([("a plain TCP session", &plain)]);
        for (what, s) in sessions {
            let spikes = s.declare_subscriber("tct/r/spikes").wait().expect("subscriber");
            let _fake = s.liveliness().declare_token("tct/r/alive/intruder").wait().expect("token");
            let got = host.motor_during_quiet(|| {
                let _ = s.put("tct/r/motor", "from nobody").wait();
            });
            none_arrived(&got, &format!("{what}'s"));
            assert!(spikes.try_recv().ok().flatten().is_none(), "{what} received tct/r/spikes");
            // Its own token is all it sees.
            assert_eq!(alive(s, "tct/r/alive/*"), set(&["tct/r/alive/intruder"]), "{what} saw the host's tokens");
            assert_eq!(replies(s, "tct/r/status/*"), BTreeSet::new(), "{what} got status replies");
        }
        if let Some(s) = &peer_no_cert {
            let zid = s.info().zid().wait();
            assert!(
                !host.session.info().peers_zid().wait().any(|z| z == zid),
                "the host has a link to the peer without a certificate"
            );
        }
        assert_eq!(alive(&host.session, "tct/r/alive/*"), set(&["tct/r/alive/tct-brain"]));
        // And the host was reachable all along for those with the right certificate.
        bridge_motor_arrives(&host, &remote, "after");
        receives_spikes(&monitor(certs.path(), &host, None), "the monitor");
    });
}
