//! What another zenoh session can do to a graph across hosts: malformed payloads on the keys the
//! bridges take into iceoryx2 are counted and dropped, and never reach a process; with the
//! access-control policy of `launch/zenoh/bridge.json5` over mutual TLS, a monitoring session's
//! motor commands never enter the graph, while a bridge's would. Each run is the shipped
//! two-host graph with both hosts on loopback (own iceoryx2 prefix and zenoh port each), in
//! lockstep, compared with the same run on one host.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;
use tct_interfaces::msg::{MotorFrame, RobotState};
use tct_tests::{
    code, free_port, full_speed_ahead, one_host_run, prefix, read_json, spawn_tct, stderr, wait_with_timeout,
};
use zenoh::Wait;

const LIMIT: Duration = Duration::from_secs(300);
const RUN: [&str; 7] = ["--seed", "6", "--train-s", "40", "--eval-trials", "0", "-q"];

/// The one-host answer of `RUN`.
fn one_host(dir: &Path) -> Value {
    one_host_run(&prefix("ione"), &RUN, &dir.join("one.json"))
}

/// Both halves of a graph across two hosts on loopback, started (robot first).
struct Pair {
    robot: std::process::Child,
    pc: std::process::Child,
    endpoint: String,
    reports: (PathBuf, PathBuf),
}

/// Starts a run across two hosts on loopback with run options `run` (the robot's) and `pc_run`
/// (the PC's), `extra` added to both halves.
fn start_two_hosts(dir: &Path, tag: &str, scheme: &str, run: &[&str], pc_run: &[&str], extra: &[&str]) -> Pair {
    let endpoint = format!("{scheme}/127.0.0.1:{}", free_port());
    let g = tct_tests::two_hosts_graph().display().to_string();
    let (pa, pb) = (prefix(&format!("{tag}a")), prefix(&format!("{tag}b")));
    let (ra, rb) = (dir.join(format!("{tag}-robot.json")), dir.join(format!("{tag}-pc.json")));
    let (ra_s, rb_s) = (ra.display().to_string(), rb.display().to_string());
    let mut robot_args =
        vec!["launch", g.as_str(), "--host", "robot", "--prefix", &pa, "--zenoh-listen", &endpoint, "--report", &ra_s];
    let mut pc_args =
        vec!["launch", g.as_str(), "--host", "pc", "--prefix", &pb, "--zenoh-connect", &endpoint, "--report", &rb_s];
    robot_args.extend(run);
    pc_args.extend(pc_run);
    for a in [&mut robot_args, &mut pc_args] {
        a.extend(extra);
        // The robot id of these tests, so nothing else on the machine is addressed.
        a.extend(["--robot-id", tag]);
    }
    let robot = spawn_tct(&robot_args);
    std::thread::sleep(Duration::from_millis(300));
    let pc = spawn_tct(&pc_args);
    Pair { robot, pc, endpoint, reports: (ra, rb) }
}

/// Runs `run` across two hosts on loopback, `extra` added to both, while `during` runs; returns
/// the robot's and the PC's reports.
fn two_hosts(
    dir: &Path,
    tag: &str,
    scheme: &str,
    run: &[&str],
    extra: &[&str],
    during: impl FnOnce(&str),
) -> (Value, Value) {
    let pair = start_two_hosts(dir, tag, scheme, run, run, extra);
    during(&pair.endpoint);
    let robot_out = wait_with_timeout(pair.robot, LIMIT);
    let pc_out = wait_with_timeout(pair.pc, LIMIT);
    let both = format!("robot: {}\npc: {}", stderr(&robot_out), stderr(&pc_out));
    assert_eq!(code(robot_out.status), 0, "{both}");
    assert_eq!(code(pc_out.status), 0, "{both}");
    (read_json(&pair.reports.0), read_json(&pair.reports.1))
}

fn bridge(report: &Value) -> &Value {
    &report["pipeline"]["processes"]["zenoh-bridge"]["result"]
}

fn count(v: &Value, field: &str, key: &str) -> u64 {
    v[field][key].as_u64().unwrap_or(0)
}

/// Puts on `keys` of robot `robot` through a session connected to `endpoint` until `stop`.
fn injector(
    cfg: zenoh::Config,
    robot: &str,
    payloads: Vec<(&'static str, Vec<u8>)>,
    stop: Arc<AtomicBool>,
    sent: Arc<AtomicU64>,
) -> std::thread::JoinHandle<()> {
    let robot = robot.to_string();
    std::thread::spawn(move || {
        let s = zenoh::open(cfg).wait().expect("injector session");
        while !stop.load(Ordering::Relaxed) {
            for (key, bytes) in &payloads {
                s.put(tct_interfaces::zenoh_keys::topic(&robot, key), bytes.clone()).wait().expect("put");
                sent.fetch_add(1, Ordering::Relaxed);
            }
            // About 1 800 garbage messages a second: every kind on every key many times over
            // in a run, without taking the two cores from the graph the test watches.
            std::thread::sleep(Duration::from_millis(10));
        }
        let _ = s.close().wait();
    })
}

#[test]
fn malformed_payloads_on_every_bridged_key_are_counted_and_dropped() {
    let dir = tempfile::tempdir().expect("tempdir");
    let one = one_host(dir.path());
    // The keys the two bridges take in: robot_state (PC), motor (robot), process_stats (both).
    let mut valid = tct_interfaces::wire::encode(&RobotState::default()).expect("encode");
    let mut payloads: Vec<(&str, Vec<u8>)> = Vec::new();
    for key in ["robot_state", "motor", "process_stats"] {
        if key == "motor" {
            valid = tct_interfaces::wire::encode(&MotorFrame::default()).expect("encode");
        }
        let mut wrong_version = valid.clone();
        wrong_version[0] = 7;
        let mut trailing = valid.clone();
        trailing.extend([0, 0, 0]);
        payloads.extend([
            (key, Vec::new()),
            (key, valid[..valid.len() / 2].to_vec()),
            (key, wrong_version),
            (key, trailing),
            (key, vec![1, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF]),
            (key, b"not a pipeline message at all".to_vec()),
        ]);
    }
    let stop = Arc::new(AtomicBool::new(false));
    let sent = Arc::new(AtomicU64::new(0));
    // Plain TCP on loopback: without the graph's TLS and policy (`--insecure`). The PC's bridge
    // listens too (a bridge listens only where told), so the injector, a peer, reaches both
    // bridges: zenoh peers do not relay one peer's puts to another.
    let pc_endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let mut pc_run = RUN.to_vec();
    pc_run.extend(["--zenoh-listen", &pc_endpoint]);
    let pair = start_two_hosts(dir.path(), "inj", "tcp", &RUN, &pc_run, &["--insecure"]);
    let cfg =
        zenoh_bridge::zenoh_config(None, "peer", &[], &[pair.endpoint.clone(), pc_endpoint.clone()]).expect("config");
    let _ = injector(cfg, "inj", payloads, stop.clone(), sent.clone());
    let robot_out = wait_with_timeout(pair.robot, LIMIT);
    let pc_out = wait_with_timeout(pair.pc, LIMIT);
    let both = format!("robot: {}\npc: {}", stderr(&robot_out), stderr(&pc_out));
    assert_eq!(code(robot_out.status), 0, "{both}");
    assert_eq!(code(pc_out.status), 0, "{both}");
    let (robot, pc) = (read_json(&pair.reports.0), read_json(&pair.reports.1));
    stop.store(true, Ordering::Relaxed);
    assert!(sent.load(Ordering::Relaxed) > 100, "the injector sent {}", sent.load(Ordering::Relaxed));
    // Nothing reached a process: the run is the one-host run, nothing was dropped.
    assert_eq!(pc["weights_sha256"], one["weights_sha256"], "{pc}");
    assert_eq!(robot["catches_during_training"], one["catches_during_training"]);
    for r in [&robot, &pc] {
        assert_eq!(r["pipeline"]["misses"]["dropped"], 0, "{}", r["pipeline"]["misses"]);
    }
    // Every garbage payload on an imported key was counted, and only the real messages got in.
    let (rb, pb) = (bridge(&robot), bridge(&pc));
    for (b, key) in [(pb, "robot_state"), (rb, "motor"), (rb, "process_stats"), (pb, "process_stats")] {
        assert!(count(b, "malformed", key) >= 6, "{key}: {b}");
    }
    assert_eq!(count(pb, "imported", "robot_state"), count(rb, "exported", "robot_state"), "{pb}\n{rb}");
    assert_eq!(count(rb, "imported", "motor"), count(pb, "exported", "motor"), "{pb}\n{rb}");
    let cycles = one["pipeline"]["cycles"].as_u64().expect("cycles");
    assert_eq!(count(rb, "imported", "motor"), cycles + 1, "every cycle's command and the stop message");
}

/// A run over mutual TLS with the access-control policy: certificates made in a fresh directory,
/// the shipped bridge and monitor configurations.
struct Tls {
    dir: tempfile::TempDir,
    certs: PathBuf,
    bridge_cfg: PathBuf,
    monitor_cfg: PathBuf,
}

impl Tls {
    fn new() -> Tls {
        let dir = tempfile::tempdir().expect("tempdir");
        let certs = dir.path().join("certs");
        zenoh_bridge::security::generate(&certs, &[], &[], false).expect("certificates");
        let zenoh_dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../launch/zenoh");
        Tls { dir, certs, bridge_cfg: zenoh_dir.join("bridge.json5"), monitor_cfg: zenoh_dir.join("monitor.json5") }
    }

    /// The options both halves of the graph get: the shared bridge certificate on both hosts
    /// (the bridge-certificate intruder's commands get in only then), which a graph across hosts
    /// takes only when told.
    fn launch_args(&self) -> Vec<String> {
        let (b, c) = (self.bridge_cfg.display().to_string(), self.certs.display().to_string());
        vec!["--zenoh-config".into(), b, "--tls-dir".into(), c, "--shared-bridge-certificate".into()]
    }

    /// [`two_hosts`] over mutual TLS with the access-control policy: `run` on both halves.
    fn two_hosts(&self, tag: &str, run: &[&str], during: impl FnOnce(&str)) -> (Value, Value) {
        let launch_args = self.launch_args();
        let extra: Vec<&str> = launch_args.iter().map(String::as_str).collect();
        two_hosts(self.dir.path(), tag, "tls", run, &extra, during)
    }

    /// A peer session's config from `file`, with `role`'s certificate, connected to `endpoint`.
    fn session_config(&self, file: &Path, role: zenoh_bridge::security::Role, endpoint: &str) -> zenoh::Config {
        let mut cfg = zenoh_bridge::zenoh_config(Some(file), "peer", &[], &[endpoint.to_string()]).expect("config");
        zenoh_bridge::security::apply_tls(&mut cfg, &self.certs, role).expect("tls");
        cfg
    }
}

/// Each host with only what the README gives it, ca.pem and its own `bridge-HOST` pair (made by
/// `tct tls-certs --host robot --host pc`, each half in a directory of its own), runs its half of
/// the shipped two-host graph over mutual TLS with the policy, and every motor command the PC
/// sent reached the robot. A host given only the shared pair is refused before anything starts,
/// naming the certificate it expected.
#[test]
fn each_host_runs_with_only_the_ca_and_its_own_certificate() {
    let dir = tempfile::tempdir().expect("tempdir");
    let made = dir.path().join("made");
    let out = tct_tests::tct(&["tls-certs", "--out", made.to_str().expect("utf8"), "--host", "robot", "--host", "pc"]);
    assert_eq!(code(out.status), 0, "{}", stderr(&out));
    let give = |name: &str, files: &[&str]| -> String {
        let to = dir.path().join(name);
        std::fs::create_dir_all(&to).expect("mkdir");
        for f in files {
            std::fs::copy(made.join(f), to.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        }
        to.display().to_string()
    };
    let robot_dir = give("robot", &["ca.pem", "bridge-robot.pem", "bridge-robot-key.pem"]);
    let pc_dir = give("pc", &["ca.pem", "bridge-pc.pem", "bridge-pc-key.pem"]);
    let shared_dir = give("shared", &["ca.pem", "bridge.pem", "bridge-key.pem"]);

    let g = tct_tests::two_hosts_graph().display().to_string();
    let (p, endpoint) = (prefix("ownx"), format!("tls/127.0.0.1:{}", free_port()));
    let mut args = vec!["launch", &g, "--host", "robot", "--prefix", &p, "--zenoh-listen", &endpoint];
    args.extend(["--tls-dir", &shared_dir]);
    args.extend(RUN);
    let out = tct_tests::tct_timeout(&args, LIMIT);
    let e = stderr(&out);
    assert_eq!(code(out.status), 1, "{e}");
    assert!(e.contains("bridge-robot.pem is missing") && e.contains("--shared-bridge-certificate"), "{e}");
    assert!(tct_tests::pids_with(&["--prefix", &p]).is_empty(), "nothing started");

    let robot_run: Vec<&str> = RUN.iter().copied().chain(["--tls-dir", robot_dir.as_str()]).collect();
    let pc_run: Vec<&str> = RUN.iter().copied().chain(["--tls-dir", pc_dir.as_str()]).collect();
    let pair = start_two_hosts(dir.path(), "own", "tls", &robot_run, &pc_run, &[]);
    let robot_out = wait_with_timeout(pair.robot, LIMIT);
    let pc_out = wait_with_timeout(pair.pc, LIMIT);
    let both = format!("robot: {}\npc: {}", stderr(&robot_out), stderr(&pc_out));
    assert_eq!(code(robot_out.status), 0, "{both}");
    assert_eq!(code(pc_out.status), 0, "{both}");
    assert!(!both.contains("--shared-bridge-certificate"), "{both}");
    let (robot, pc) = (read_json(&pair.reports.0), read_json(&pair.reports.1));
    assert_eq!(robot["outcome"], "finished", "{both}");
    let (rb, pb) = (bridge(&robot), bridge(&pc));
    assert!(count(pb, "exported", "motor") > 0, "{pb}");
    assert_eq!(count(rb, "imported", "motor"), count(pb, "exported", "motor"), "{rb}\n{pb}");
    assert_eq!(count(pb, "imported", "robot_state"), count(rb, "exported", "robot_state"), "{rb}\n{pb}");
}

/// A session with the monitor's (or a bridge's) certificate puts valid motor commands for
/// every cycle on the graph's motor key while a run across two hosts uses the access-control
/// policy over mutual TLS; returns the two reports and how many it put and received.
fn intruder(tag: &str, role: zenoh_bridge::security::Role) -> (Value, Value, u64, u64) {
    let tls = Tls::new();
    let run = ["--seed", "7", "--train-s", "60", "--eval-trials", "0", "-q"];
    let (sent, seen) = (Arc::new(AtomicU64::new(0)), Arc::new(AtomicU64::new(0)));
    let (sent2, seen2) = (sent.clone(), seen.clone());
    let (robot, pc) = tls.two_hosts(tag, &run, |endpoint| {
        let file = if role == zenoh_bridge::security::Role::Monitor { &tls.monitor_cfg } else { &tls.bridge_cfg };
        let s = zenoh::open(tls.session_config(file, role, endpoint)).wait().expect("session");
        // It watches the robot state (allowed to a monitor) and answers each cycle with a
        // command for that cycle, full speed ahead.
        let robot_state =
            s.declare_subscriber(tct_interfaces::zenoh_keys::topic(tag, "robot_state")).wait().expect("sub");
        let motor = s.declare_publisher(tct_interfaces::zenoh_keys::topic(tag, "motor")).wait().expect("pub");
        let start = std::time::Instant::now();
        while start.elapsed() < Duration::from_secs(120) {
            match robot_state.recv_timeout(Duration::from_millis(500)) {
                Ok(Some(sample)) => {
                    let Ok(state) = tct_interfaces::wire::decode::<RobotState>(&sample.payload().to_bytes()) else {
                        continue;
                    };
                    seen2.fetch_add(1, Ordering::Relaxed);
                    if state.episode.stops() {
                        break;
                    }
                    let m = full_speed_ahead(&state);
                    motor.put(tct_interfaces::wire::encode(&m).expect("encode")).wait().expect("put");
                    sent2.fetch_add(1, Ordering::Relaxed);
                }
                Ok(None) => {}
                Err(_) if seen2.load(Ordering::Relaxed) > 0 => break,
                Err(_) => {}
            }
        }
        let _ = s.close().wait();
    });
    (robot, pc, sent.load(Ordering::Relaxed), seen.load(Ordering::Relaxed))
}

#[test]
fn a_monitoring_sessions_motor_commands_never_enter_the_graph_but_a_bridges_would() {
    use zenoh_bridge::security::Role;
    let (robot, pc, sent, seen) = intruder("aclm", Role::Monitor);
    // The monitor watched the run and answered every cycle it saw.
    assert!(seen > 1000 && sent > 1000, "saw {seen}, sent {sent}");
    let (rb, pb) = (bridge(&robot), bridge(&pc));
    // Only the PC's commands came in; the gateway took each cycle's one command and dropped none.
    assert_eq!(count(rb, "imported", "motor"), count(pb, "exported", "motor"), "{rb}\n{pb}");
    assert_eq!(robot["pipeline"]["misses"]["dropped"], 0, "{}", robot["pipeline"]["misses"]);
    // The control: the same session with a bridge's certificate does get its commands in.
    let (robot, pc, sent, _) = intruder("aclb", Role::Bridge);
    assert!(sent > 1000, "sent {sent}");
    let (rb, pb) = (bridge(&robot), bridge(&pc));
    assert!(count(rb, "imported", "motor") > count(pb, "exported", "motor"), "{rb}\n{pb}");
}

/// Regression (eclipse-zenoh/zenoh#2557, third_party/README.md): zenoh's TLS link used one
/// rustls connection from its reading and writing tasks at once, and a TLS session leaving while
/// a bridge was writing to it could crash that bridge with SIGSEGV. Monitoring sessions come and
/// go over mutual TLS for a whole run across two hosts; both halves must finish it cleanly, and
/// nothing may be lost between them.
#[test]
fn tls_monitors_coming_and_going_never_take_a_bridge_down() {
    use zenoh_bridge::security::Role;
    let tls = Tls::new();
    let run = ["--seed", "8", "--train-s", "150", "--eval-trials", "0", "-q"];
    let (sessions, samples) = (Arc::new(AtomicU64::new(0)), Arc::new(AtomicU64::new(0)));
    let (sessions2, samples2) = (sessions.clone(), samples.clone());
    let tag = "tlsgo";
    let (robot, pc) = tls.two_hosts(tag, &run, |endpoint| {
        let start = std::time::Instant::now();
        let mut quiet = 0;
        // Alternately as a peer (it also links to the PC's bridge, learnt by gossip) and as a
        // client; each session takes a few samples and leaves while the bridges keep sending.
        while start.elapsed() < Duration::from_secs(150) && quiet < 3 {
            let mode = if sessions2.load(Ordering::Relaxed) % 2 == 0 { "peer" } else { "client" };
            let mut cfg = tls.session_config(&tls.monitor_cfg, Role::Monitor, endpoint);
            cfg.insert_json5("mode", &format!("{mode:?}")).expect("mode");
            // Refused once the run has ended and the bridges are gone.
            let Ok(s) = zenoh::open(cfg).wait() else {
                quiet += 1;
                std::thread::sleep(Duration::from_millis(100));
                continue;
            };
            sessions2.fetch_add(1, Ordering::Relaxed);
            let sub = s.declare_subscriber(tct_interfaces::zenoh_keys::topic(tag, "**")).wait().expect("sub");
            let mut got = 0;
            while got < 50 {
                match sub.recv_timeout(Duration::from_millis(1000)) {
                    Ok(Some(_)) => got += 1,
                    _ => break,
                }
            }
            samples2.fetch_add(got, Ordering::Relaxed);
            // A run that has ended sends nothing more.
            quiet = if got == 0 { quiet + 1 } else { 0 };
            let _ = s.close().wait();
        }
    });
    let (sessions, samples) = (sessions.load(Ordering::Relaxed), samples.load(Ordering::Relaxed));
    eprintln!("{sessions} monitoring sessions came and went, {samples} samples");
    assert!(sessions >= 10 && samples > 200, "{sessions} sessions, {samples} samples");
    let (rb, pb) = (bridge(&robot), bridge(&pc));
    assert_eq!(count(pb, "imported", "robot_state"), count(rb, "exported", "robot_state"), "{pb}\n{rb}");
    assert_eq!(count(rb, "imported", "motor"), count(pb, "exported", "motor"), "{rb}\n{pb}");
    for r in [&robot, &pc] {
        assert_eq!(r["pipeline"]["misses"]["dropped"], 0, "{}", r["pipeline"]["misses"]);
    }
}

/// The halves of a graph must be launched with the same run options: a PC half given another
/// seed (or training length) would not compute the one-host answer, so the gateway's host
/// refuses to start, names both sets of options, and both halves stop.
#[test]
fn halves_launched_with_different_run_options_refuse_to_run() {
    let dir = tempfile::tempdir().expect("tempdir");
    for (tag, option, value, differs) in
        [("optseed", "--seed", "7", "seed=7 "), ("opttrain", "--train-s", "41", "train-s=41 ")]
    {
        let name = &option[2..];
        let mut pc_run = RUN.to_vec();
        let at = pc_run.iter().position(|a| *a == option).expect("option") + 1;
        pc_run[at] = value;
        let pair = start_two_hosts(dir.path(), tag, "tcp", &RUN, &pc_run, &["--insecure"]);
        let robot_out = wait_with_timeout(pair.robot, LIMIT);
        let pc_out = wait_with_timeout(pair.pc, LIMIT);
        let (re, pe) = (stderr(&robot_out), stderr(&pc_out));
        let both = format!("robot: {re}\npc: {pe}");
        assert_eq!(code(robot_out.status), 1, "{both}");
        // The robot's half names what differs with its own values; what the PC's bridge sent is
        // never shown (the PC's half names its own options).
        assert!(re.contains("host pc was launched with other run options"), "{both}");
        assert!(re.contains(&format!("they differ in {name}")) && !re.contains(differs), "{both}");
        assert!(re.contains("host robot: seed=6 train-s=40 "), "{both}");
        assert_eq!(code(pc_out.status), 1, "{both}");
        // The PC's half says why too.
        assert!(pe.contains("host robot refused this host's run options") && pe.contains(differs), "{both}");
        assert!(pe.contains("see host robot's output"), "{both}");
        // Nothing ran: the gateway never started its cycles.
        assert!(
            !pair.reports.0.exists() || read_json(&pair.reports.0)["pipeline"]["cycles"].as_u64() == Some(0),
            "{both}"
        );
    }
}
