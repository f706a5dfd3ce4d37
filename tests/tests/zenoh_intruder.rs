//! An intruder on the graph's zenoh port: a third-party zenoh session (the `zenoh-intruder`
//! fixture, the zenoh crate configured by hand) sweeps every key the graph uses under
//! `tct/<robot>/**` for the whole run, with puts, deletes, liveliness tokens, queryables and
//! queries. It must not stop, pause or steer the run: the run ends "finished" with the weights of
//! the same run undisturbed, and the bridge counts what it refused. With the default
//! configuration, another host cannot even connect.
//!
//! Every test has its own iceoryx2 prefix, zenoh port (or network namespaces) and a hard timeout;
//! nothing asserts timing.

use serde_json::Value;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::Duration;
use tct_tests::{
    HOST_A, TwoHosts, bin, code, free_port, one_host_run, pids_with, prefix, read_json, stderr, stdout, tct_timeout,
    wait_until_running, wait_with_timeout,
};

const LIMIT: Duration = Duration::from_secs(300);
/// A lockstep training long enough for the intruder to sweep many times.
const RUN: [&str; 9] = ["--seed", "4", "--train-s", "100", "--eval-trials", "0", "--duration-s", "0", "-q"];

fn as_strs(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

/// The weights of `RUN` on one host without a bridge: the undisturbed answer (its report is
/// `undisturbed.json` in `dir`).
fn undisturbed(dir: &Path) -> String {
    let r = one_host_run(&prefix("iref"), &RUN, &dir.join("undisturbed.json"));
    let sha = r["weights_sha256"].as_str().expect("weights").to_string();
    assert_eq!(sha.len(), 64);
    sha
}

/// Starts the intruder (in network namespace `ns`, if given) with `args`; it sweeps until its
/// standard input closes.
fn spawn_intruder(ns: Option<&str>, args: &[&str]) -> Child {
    let mut cmd = match ns {
        Some(ns) => {
            let mut c = Command::new("ip");
            c.args(["netns", "exec", ns]).arg(bin("zenoh-intruder"));
            c
        }
        None => Command::new(bin("zenoh-intruder")),
    };
    cmd.args(args).stdin(Stdio::piped()).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().expect("spawn intruder")
}

/// Stops the intruder (closes its standard input) and returns what it did.
fn stop_intruder(mut child: Child) -> Value {
    drop(child.stdin.take());
    let out = wait_with_timeout(child, Duration::from_secs(60));
    assert_eq!(code(out.status), 0, "intruder: {}", stderr(&out));
    serde_json::from_str(stdout(&out).trim()).unwrap_or_else(|e| panic!("intruder output {e}: {}", stdout(&out)))
}

fn bridge(report: &Value) -> &Value {
    &report["pipeline"]["processes"]["zenoh-bridge"]["result"]
}

fn refused_total(bridge: &Value) -> u64 {
    bridge["refused"].as_object().map_or(0, |m| m.values().filter_map(Value::as_u64).sum())
}

/// Waits until `child` has started the graph's gateway (so the bridge is up), or panics.
fn wait_for_gateway(child: &mut Child, prefix: &str) {
    wait_until_running(prefix, &mut [child], Duration::ZERO);
}

/// Both halves of the shipped two-host graph over mutual TLS (its zenoh_config,
/// `launch/zenoh/bridge.json5`; the certificates given here) running `RUN`: the robot's on host
/// a, listening, the PC's on host b; robot id `intr<n>`, prefixes `i<n>a` and `i<n>b`.
struct TlsRun {
    robot: Child,
    pc: Child,
    endpoint: String,
    robot_id: String,
    prefixes: [String; 2],
    reports: [std::path::PathBuf; 2],
}

impl TlsRun {
    /// Starts both halves with the certificates in `certs`; returns once the robot's gateway runs.
    fn start(dir: &Path, hosts: &TwoHosts, certs: &Path, n: u8) -> TlsRun {
        let endpoint = format!("tls/{HOST_A}:7447");
        let g = tct_tests::two_hosts_graph().display().to_string();
        let robot_id = format!("intr{n}");
        let prefixes = [prefix(&format!("i{n}a")), prefix(&format!("i{n}b"))];
        let reports = [dir.join("robot.json"), dir.join("pc.json")];
        let certs = certs.display().to_string();
        let half = |i: usize, host: &str, side: &str| -> Vec<String> {
            let (p, report) = (prefixes[i].as_str(), reports[i].to_str().expect("utf8"));
            let args = ["launch", &g, "--host", host, "--prefix", p, side, &endpoint, "--tls-dir", &certs];
            let args = args.into_iter().chain(["--robot-id", &robot_id, "--report", report]).chain(RUN);
            args.map(String::from).collect()
        };
        let (robot_args, pc_args) = (half(0, "robot", "--zenoh-listen"), half(1, "pc", "--zenoh-connect"));
        let mut robot = hosts.spawn_tct(&hosts.a, &as_strs(&robot_args));
        let pc = hosts.spawn_tct(&hosts.b, &as_strs(&pc_args));
        wait_for_gateway(&mut robot, &prefixes[0]);
        TlsRun { robot, pc, endpoint, robot_id, prefixes, reports }
    }

    /// Waits for both halves, which must finish and leave no process running; returns the
    /// robot's and the PC's reports.
    fn finish(self) -> (Value, Value) {
        let robot_out = wait_with_timeout(self.robot, LIMIT);
        let pc_out = wait_with_timeout(self.pc, LIMIT);
        let both = format!("robot: {}\npc: {}", stderr(&robot_out), stderr(&pc_out));
        assert_eq!(code(robot_out.status), 0, "{both}");
        assert_eq!(code(pc_out.status), 0, "{both}");
        let (ra, rb) = (read_json(&self.reports[0]), read_json(&self.reports[1]));
        assert_eq!(ra["outcome"], "finished", "{both}");
        assert_eq!(rb["outcome"], "finished", "{both}");
        for p in &self.prefixes {
            assert!(pids_with(&["--prefix", p]).is_empty(), "processes left running under {p}");
        }
        (ra, rb)
    }
}

/// Only the graph's own messages crossed between the robot's half (report `ra`) and the PC's
/// (`rb`): every motor command the robot took was the PC's, every robot state the PC took the
/// robot's, and the robot dropped none.
fn assert_only_the_graphs_own_messages_crossed(ra: &Value, rb: &Value) {
    let (rbr, pbr) = (bridge(ra), bridge(rb));
    assert_eq!(rbr["imported"]["motor"], pbr["exported"]["motor"], "{rbr}\n{pbr}");
    assert_eq!(pbr["imported"]["robot_state"], rbr["exported"]["robot_state"], "{rbr}\n{pbr}");
    assert_eq!(ra["pipeline"]["misses"]["dropped"], 0, "{}", ra["pipeline"]["misses"]);
}

#[test]
fn an_intruder_on_a_one_host_graph_cannot_stop_or_steer_it() {
    let dir = tempfile::tempdir().expect("tempdir");
    let want = undisturbed(dir.path());
    let p = prefix("i1h");
    let port = free_port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let report = dir.path().join("disturbed.json").display().to_string();
    let robot = "intr1";
    let mut args =
        vec!["launch", "--prefix", &p, "--zenoh-listen", &endpoint, "--robot-id", robot, "--report", &report];
    args.extend(RUN);
    let mut launcher = tct_tests::spawn_tct(&args);
    wait_for_gateway(&mut launcher, &p);
    let intruder = spawn_intruder(None, &["--robot", robot, "--connect", &endpoint, "--host", "local"]);
    let out = wait_with_timeout(launcher, LIMIT);
    let did = stop_intruder(intruder);
    eprintln!("intruder: {did}");
    assert_eq!(code(out.status), 0, "{}", stderr(&out));
    let r = read_json(Path::new(&report));
    assert_eq!(r["outcome"], "finished", "{r}");
    assert_eq!(r["weights_sha256"], want.as_str(), "the intruder changed the run");
    // It was in: linked, its puts, tokens and queries went out, the graph answered its queries.
    assert!(did["linked_rounds"].as_u64() > Some(0), "{did}");
    assert!(did["puts"].as_u64() > Some(0) && did["tokens"].as_u64() > Some(0), "{did}");
    assert!(did["replies"].as_u64() > Some(0), "{did}");
    // zenoh's admin space is off.
    assert_eq!(did["admin_replies"].as_u64(), Some(0), "{did}");
    // The bridge refused and counted its control messages and pings, and shows no payload text.
    let b = bridge(&r);
    assert!(refused_total(b) > 0, "{b}");
    for kind in ["ready", "refused", "ping"] {
        assert!(b["refused"][kind].as_u64() > Some(0), "{kind}: {b}");
    }
    assert!(b["last_refused"].as_str().is_some_and(|k| k.starts_with(&format!("tct/{robot}/"))), "{b}");
    assert!(!b.to_string().contains("bye"), "{b}");
    assert!(!stderr(&out).contains("bye"), "{}", stderr(&out));
    assert!(pids_with(&["--prefix", &p]).is_empty(), "processes left running");
}

/// Certificates for the two-host graph in a fresh directory, for the address the PC connects to,
/// with each host's own (a graph across hosts takes the shared one only when told).
fn certificates(dir: &Path) -> std::path::PathBuf {
    let certs = dir.join("certs");
    let hosts = ["robot".to_string(), "pc".to_string()];
    zenoh_bridge::security::generate(&certs, &[HOST_A.to_string()], &hosts, false).expect("certificates");
    certs
}

#[test]
fn intruders_on_a_two_host_graph_over_tls_cannot_stop_or_steer_it() {
    let dir = tempfile::tempdir().expect("tempdir");
    let want = undisturbed(dir.path());
    let certs = certificates(dir.path());
    let hosts = TwoHosts::new("i");
    let run = TlsRun::start(dir.path(), &hosts, &certs, 2);
    let (robot, endpoint) = (run.robot_id.as_str(), run.endpoint.as_str());
    // On the PC's network: one intruder with the monitor's certificate (a client, routed by the
    // robot's bridge), one with no certificate at all (a peer: it trusts the CA, has none).
    let file = |n: &str| certs.join(n).display().to_string();
    let (ca, cert, key) = (file("ca.pem"), file("monitor.pem"), file("monitor-key.pem"));
    let sweep = ["--robot", robot, "--connect", endpoint, "--host", "robot", "--host", "pc"];
    let mut monitor_args = sweep.to_vec();
    monitor_args.extend(["--mode", "client", "--ca", &ca, "--cert", &cert, "--key", &key]);
    let monitor = spawn_intruder(Some(&hosts.b), &monitor_args);
    let mut anonymous_args = sweep.to_vec();
    anonymous_args.extend(["--mode", "peer", "--ca", &ca]);
    let anonymous = spawn_intruder(Some(&hosts.b), &anonymous_args);
    let (ra, rb) = run.finish();
    let (monitor, anonymous) = (stop_intruder(monitor), stop_intruder(anonymous));
    eprintln!("monitor intruder: {monitor}\nanonymous intruder: {anonymous}");
    assert_eq!(rb["weights_sha256"], want.as_str(), "the intruders changed the run");
    // The monitor was in and could watch (the graph answered its queries), and swept.
    assert!(monitor["linked_rounds"].as_u64() > Some(0), "{monitor}");
    assert!(monitor["replies"].as_u64() > Some(0) && monitor["puts"].as_u64() > Some(0), "{monitor}");
    assert_eq!(monitor["admin_replies"].as_u64(), Some(0), "{monitor}");
    // The one without a certificate never got a link, nor a reply (or could not even open).
    assert_eq!(anonymous["linked_rounds"].as_u64().unwrap_or(0), 0, "{anonymous}");
    assert_eq!(anonymous["replies"].as_u64().unwrap_or(0), 0, "{anonymous}");
    assert_only_the_graphs_own_messages_crossed(&ra, &rb);
}

#[test]
fn by_default_another_host_cannot_connect_to_the_graph() {
    let hosts = TwoHosts::new("d");
    let p = prefix("idef");
    // The default graph with every default: its bridge listens on tcp/127.0.0.1:7447 (the
    // namespace's own loopback).
    let mut args = vec!["launch", "--prefix", &p];
    args.extend(["--seed", "4", "--train-s", "100000", "--eval-trials", "0", "-q"]);
    let mut launcher = hosts.spawn_tct(&hosts.a, &args);
    wait_for_gateway(&mut launcher, &p);
    let probe = |ns: &str, address: &str| {
        let out = wait_with_timeout(spawn_intruder(Some(ns), &["--probe", address]), Duration::from_secs(30));
        (code(out.status), stdout(&out))
    };
    // The control: on the graph's own host the port is open.
    let (local, said) = probe(&hosts.a, "127.0.0.1:7447");
    // From the other host, neither the host's address nor anything else reaches it.
    let (remote, said_remote) = probe(&hosts.b, &format!("{HOST_A}:7447"));
    let (remote_a, said_a) = probe(&hosts.a, &format!("{HOST_A}:7447"));
    // `ip netns exec` runs tct in its own process: SIGINT stops the graph cleanly.
    tct_tests::signal(launcher.id() as i32, nix::sys::signal::Signal::SIGINT);
    let out = wait_with_timeout(launcher, LIMIT);
    assert!(pids_with(&["--prefix", &p]).is_empty(), "processes left running: {}", stderr(&out));
    assert_eq!(local, 0, "{said}");
    assert_eq!(remote, 3, "{said_remote}");
    assert_eq!(remote_a, 3, "not even the host's own non-loopback address: {said_a}");
}

#[test]
fn a_bridge_beyond_loopback_runs_only_with_tls_and_the_policy_or_insecure() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = prefix("iexp");
    let port = free_port();
    let open = format!("tcp/0.0.0.0:{port}");
    let run = ["--seed", "4", "--train-s", "10", "--eval-trials", "0", "-q"];
    // `tct launch` refuses before anything starts, and says what to do.
    let mut args = vec!["launch", "--prefix", &p, "--zenoh-listen", &open];
    args.extend(run);
    let out = tct_timeout(&args, LIMIT);
    let e = stderr(&out);
    assert_eq!(code(out.status), 1, "{e}");
    for what in ["tct tls-certs", "--tls-dir", "--zenoh-config launch/zenoh/bridge.json5", "--insecure", &open] {
        assert!(e.contains(what), "{what}: {e}");
    }
    assert!(pids_with(&["--prefix", &p]).is_empty());
    // So does the bridge itself, however it is started.
    let config = dir.path().join("config.toml");
    std::fs::write(&config, "").expect("config");
    let bridge_alone = Command::new(bin("zenoh-bridge"))
        .args(["--prefix", &p, "--zenoh-listen", &open, "--processes", "robot-gateway"])
        .arg("--config")
        .arg(&config)
        .output()
        .expect("zenoh-bridge");
    assert_ne!(bridge_alone.status.code(), Some(0));
    assert!(stderr(&bridge_alone).contains("--insecure"), "{}", stderr(&bridge_alone));
    // The shipped two-host graph uses TLS and the policy; without certificates it says how to
    // make them.
    let g = tct_tests::two_hosts_graph().display().to_string();
    let mut args = vec!["launch", &g, "--host", "robot", "--prefix", &p];
    args.extend(run);
    let out = tct_timeout(&args, LIMIT);
    assert_eq!(code(out.status), 1, "{}", stderr(&out));
    assert!(stderr(&out).contains("tct tls-certs --out"), "{}", stderr(&out));
    // With --insecure it runs, and the bridge warns.
    let report = dir.path().join("r.json").display().to_string();
    let mut args = vec!["launch", "--prefix", &p, "--zenoh-listen", &open, "--insecure", "--report", &report];
    args.extend(run);
    let mut child = tct_tests::spawn_tct(&args);
    drop(child.stdin.take());
    let out = wait_with_timeout(child, LIMIT);
    assert_eq!(code(out.status), 0, "{}", stderr(&out));
    assert!(stderr(&out).contains("WARNING: --insecure"), "{}", stderr(&out));
    assert_eq!(read_json(Path::new(&report))["outcome"], "finished");
}

/// Issue 11: across hosts, a motor command is taken only from the graph's own motor-command (the
/// bridge of its host, by that host's own certificate), never first-come. With per-host
/// certificates (`tct tls-certs --host robot --host pc`), an intruder holding the *robot's* own
/// bridge certificate and key connects to the robot's bridge and answers every robot state with a
/// motor command for that cycle, for the whole lockstep run. It is linked and watches the run
/// (the certificate is a graph host's), but none of its commands gets in: the PC's weights and the
/// robot's catches are the undisturbed run's, and the robot took exactly the PC's commands. The
/// PC's bridge, with its own certificate, still delivers every one (the run is that control).
#[test]
fn an_intruder_with_the_robot_hosts_own_certificate_cannot_steer_it() {
    let dir = tempfile::tempdir().expect("tempdir");
    let want = undisturbed(dir.path());
    let one = read_json(&dir.path().join("undisturbed.json"));
    let certs = dir.path().join("certs");
    let hosts_named = ["robot".to_string(), "pc".to_string()];
    zenoh_bridge::security::generate(&certs, &[HOST_A.to_string()], &hosts_named, false).expect("certificates");
    let hosts = TwoHosts::new("h");
    let run = TlsRun::start(dir.path(), &hosts, &certs, 3);
    let (robot, endpoint) = (run.robot_id.as_str(), run.endpoint.as_str());
    // On the PC's network, with the robot host's own bridge certificate and key.
    let file = |n: &str| certs.join(n).display().to_string();
    let (ca, cert, key) = (file("ca.pem"), file("bridge-robot.pem"), file("bridge-robot-key.pem"));
    let with_robots_key =
        ["--robot", robot, "--connect", endpoint, "--mode", "peer", "--ca", &ca, "--cert", &cert, "--key", &key];
    let steer_args: Vec<&str> = with_robots_key.iter().copied().chain(["--steer"]).collect();
    let intruder = spawn_intruder(Some(&hosts.b), &steer_args);
    // And one that sweeps every key with the same certificate: the PC's ready token, forged
    // answers to the robot's run-options query on the PC's key, refusals, garbage on every input.
    let sweep_args: Vec<&str> = with_robots_key.iter().copied().chain(["--host", "robot", "--host", "pc"]).collect();
    let sweeper = spawn_intruder(Some(&hosts.b), &sweep_args);
    let (ra, rb) = run.finish();
    let did = stop_intruder(intruder);
    let swept = stop_intruder(sweeper);
    eprintln!("intruder with the robot's certificate: {did}\nsweeper with it: {swept}");
    // It was in, watched the run and answered many cycles.
    assert!(did["linked_rounds"].as_u64() > Some(0), "{did}");
    assert!(did["states_seen"].as_u64() > Some(100) && did["motor_sent"].as_u64() > Some(100), "{did}");
    assert!(swept["linked_rounds"].as_u64() > Some(0) && swept["puts"].as_u64() > Some(0), "{swept}");
    // Nothing of it reached the robot.
    assert_eq!(rb["weights_sha256"], want.as_str(), "the intruder changed the run");
    assert_eq!(ra["catches_during_training"], one["catches_during_training"], "the intruder steered the robot");
    assert_only_the_graphs_own_messages_crossed(&ra, &rb);
}
