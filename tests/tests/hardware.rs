//! The hardware path: the real pipeline with `--gateway hardware` talking over a real TCP socket
//! to `tct robot-emulator`. Every test has its own iceoryx2 prefix, its own port and a hard
//! timeout.

use nix::sys::signal::Signal;
use serde_json::Value;
use std::process::Child;
use std::time::{Duration, Instant};
use tct_tests::{
    Emulator as Emu, Watched, code, hardware_launch, prefix, process_pids, read_json, shm_files, signal, spawn_tct,
    spawn_watched, stderr, wait_with_timeout,
};

const LIMIT: Duration = Duration::from_secs(120);

fn hardware_run(p: &str, addr: &str, seconds: &str, report: &std::path::Path) -> Child {
    hardware_run_with(p, addr, seconds, report, &[])
}

fn hardware_run_with(p: &str, addr: &str, seconds: &str, report: &std::path::Path, extra: &[&str]) -> Child {
    spawn_tct(&hardware_launch(p, addr, seconds, report, extra))
}

/// The same, watched (without `-q`, its progress read as it comes).
fn watched_hardware_run(
    p: &str,
    addr: &str,
    seconds: &str,
    report: &std::path::Path,
    extra: &[&str],
) -> (Child, Watched) {
    spawn_watched(&hardware_launch(p, addr, seconds, report, extra))
}

fn link(r: &Value) -> &Value {
    &r["link"]
}

#[test]
fn the_graph_drives_the_emulator_over_tcp_and_reports_the_link() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = prefix("hw");
    let emu = Emu::start("127.0.0.1:0", &[]);
    let report = dir.path().join("r.json");
    let out = wait_with_timeout(hardware_run(&p, &emu.addr, "3", &report), LIMIT);
    assert_eq!(code(out.status), 0, "{}", stderr(&out));
    let r = read_json(&report);
    let l = link(&r);
    // Commands went out (at 10 Hz: how regularly is `tct bench`'s to measure, not a test's), and
    // each one was either answered within its link period or counted as a deadline miss.
    let (sent, answered) = (l["sent"].as_u64().expect("sent"), l["answered"].as_u64().expect("answered"));
    assert!(answered > 0, "{l}");
    assert_eq!(answered + l["deadline_misses"].as_u64().expect("deadline_misses"), sent, "{l}");
    assert_eq!(l["connects"].as_u64(), Some(1));
    assert_eq!(l["authenticated"].as_bool(), Some(false), "no key: version 1");
    let rtt = &r["pipeline"]["link_round_trip"];
    assert!(rtt["p99_us"].as_f64().is_some_and(|x| x > 0.0), "{rtt}");
    assert!(r["pipeline"]["misses"]["link_100ms"].as_u64().is_some());
    // 3 s of 16 ms cycles, each either answered in time or counted as a miss (the machine may
    // be busy with other tests).
    assert_eq!(r["run_cycles"].as_u64(), Some(188));
    let gw = &r["pipeline"]["processes"]["robot-gateway"];
    assert_eq!(gw["cycles"].as_u64().zip(gw["cycle_misses"].as_u64()).map(|(a, b)| a + b), Some(188), "{gw}");
    assert!(emu.saw("host connected"));
    emu.wait_for("host disconnected", Duration::from_secs(5));
    emu.stop();
    assert!(shm_files(&p).is_empty());
}

#[test]
fn the_robot_is_told_to_stop_when_the_pipeline_stalls() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = prefix("stall");
    let emu = Emu::start("127.0.0.1:0", &[]);
    let report = dir.path().join("r.json");
    let (launcher, w) = watched_hardware_run(&p, &emu.addr, "60", &report, &[]);
    emu.wait_for("host connected", Duration::from_secs(30));
    // Let commands flow (1.5 s of the run), then freeze the brain: the pipeline stops producing
    // commands.
    w.wait_for_sim_s(1.5);
    let brain = process_pids("tct-brain", &p);
    assert_eq!(brain.len(), 1);
    let before = emu.count("motors stopped: host");
    signal(brain[0], Signal::SIGSTOP);
    let frozen = Instant::now();
    emu.wait_for_nth("motors stopped: host", before + 1, Duration::from_secs(5));
    let waited = frozen.elapsed();
    signal(brain[0], Signal::SIGCONT);
    signal(launcher.id() as i32, Signal::SIGINT);
    let out = w.wait(launcher, LIMIT);
    assert_eq!(code(out.status), 130, "{}", stderr(&out));
    let r = read_json(&report);
    assert!(link(&r)["safety_stops"].as_u64().expect("safety_stops") >= 1, "{r}");
    eprintln!("stop reached the robot {waited:?} after the brain froze");
    emu.stop();
    assert!(shm_files(&p).is_empty());
}

#[test]
fn the_robot_stops_when_the_pipeline_is_killed() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = prefix("dead");
    let emu = Emu::start("127.0.0.1:0", &[]);
    let report = dir.path().join("r.json");
    // No restarts: the gateway's death ends the run (wall_recovery.rs restarts it).
    let (launcher, w) = watched_hardware_run(&p, &emu.addr, "60", &report, &["--restart", "never"]);
    emu.wait_for("host connected", Duration::from_secs(30));
    w.wait_for_sim_s(1.0);
    // Kill the whole graph without warning, the gateway first.
    for pid in process_pids("robot-gateway", &p) {
        signal(pid, Signal::SIGKILL);
    }
    emu.wait_for("host disconnected: motors stopped", Duration::from_secs(5));
    let out = w.wait(launcher, LIMIT);
    assert_eq!(code(out.status), 1);
    assert!(stderr(&out).contains("robot-gateway stopped unexpectedly"), "{}", stderr(&out));
    emu.stop();
    assert!(shm_files(&p).is_empty(), "{:?}", shm_files(&p));
}

#[test]
fn a_slow_robot_has_little_left_to_play_when_the_gateway_freezes() {
    // The robot answers each command 300 ms after reading it, a third of the link's rate. The
    // gateway holds its commands back while the robot is behind, so when the gateway freezes
    // (SIGSTOP: its socket stays open, as when its computer hangs or the network path breaks,
    // so the robot sees no disconnection) the robot has only a few queued commands left to
    // play. Without the hold, 4 s at 10 Hz into 3.3 Hz would queue some 27 of them: 8 s of
    // motion after the gateway is gone. The robot's end of the queue is seen when the emulator
    // drops the host as silent, 2 s after the last command it read.
    let dir = tempfile::tempdir().expect("tempdir");
    let p = prefix("slow");
    let emu = Emu::start("127.0.0.1:0", &["--latency-ms", "300"]);
    let report = dir.path().join("r.json");
    let launcher = hardware_run_with(&p, &emu.addr, "60", &report, &["--restart", "never"]);
    emu.wait_for("host connected", Duration::from_secs(30));
    std::thread::sleep(Duration::from_secs(4));
    let gateway = process_pids("robot-gateway", &p);
    assert_eq!(gateway.len(), 1);
    signal(gateway[0], Signal::SIGSTOP);
    let frozen = Instant::now();
    emu.wait_for("host silent", Duration::from_secs(6));
    eprintln!(
        "the slow robot's queue ran out {:?} after the gateway froze (2 s of it the emulator's wait)",
        frozen.elapsed()
    );
    signal(gateway[0], Signal::SIGKILL);
    let out = wait_with_timeout(launcher, LIMIT);
    assert_ne!(code(out.status), 0, "{}", stderr(&out));
    emu.stop();
    assert!(shm_files(&p).is_empty(), "{:?}", shm_files(&p));
}

#[test]
fn the_gateway_reconnects_after_the_emulator_restarts() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = prefix("recon");
    let emu = Emu::start("127.0.0.1:0", &[]);
    let addr = emu.addr.clone();
    let report = dir.path().join("r.json");
    let launcher = hardware_run(&p, &addr, "8", &report);
    emu.wait_for("host connected", Duration::from_secs(30));
    std::thread::sleep(Duration::from_millis(1000));
    emu.stop();
    std::thread::sleep(Duration::from_millis(500));
    let emu = Emu::start(&addr, &[]);
    emu.wait_for("host connected", Duration::from_secs(10));
    let out = wait_with_timeout(launcher, LIMIT);
    // Every process finished, but the run lost its robot for a while: it says so.
    assert_eq!(code(out.status), 2, "{}", stderr(&out));
    assert!(stderr(&out).contains("degraded run: the robot link was lost"), "{}", stderr(&out));
    let r = read_json(&report);
    assert_eq!(r["outcome"], "degraded", "{r}");
    let l = link(&r);
    assert!(l["connects"].as_u64().expect("connects") >= 2, "{l}");
    assert!(l["disconnects"].as_u64().expect("disconnects") >= 1, "{l}");
    let answered = l["answered"].as_u64().expect("answered");
    assert!(answered > 0);
    // The outage is counted: 500 ms without the emulator at least, and its cycles were not
    // published with the last reading as if it were fresh.
    assert!(l["outage_ms"].as_u64().expect("outage_ms") >= 400, "{l}");
    assert!(l["stale_cycles"].as_u64().expect("stale_cycles") >= 10, "{l}");
    // The decoder's counts cover both connections: every answered report was a decoded frame.
    assert!(l["decode"]["frames"].as_u64().expect("frames") >= answered, "{l}");
    emu.stop();
}

#[test]
fn a_robot_that_cannot_be_reached_fails_the_run_before_it_starts() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = prefix("norobot");
    // A port nothing listens on: bound, then released.
    let addr = std::net::TcpListener::bind("127.0.0.1:0").expect("bind").local_addr().expect("addr").to_string();
    let report = dir.path().join("r.json");
    let out = wait_with_timeout(hardware_run(&p, &addr, "5", &report), LIMIT);
    assert_eq!(code(out.status), 1, "{}", stderr(&out));
    let err = stderr(&out);
    assert!(err.contains(&format!("could not reach the robot at {addr}")), "{err}");
    assert!(err.contains("refused"), "the reason is given: {err}");
    assert!(shm_files(&p).is_empty(), "{:?}", shm_files(&p));
}

/// The report's `link` of a hardware run of `seconds` (finished) against an emulator started
/// with `emu_args`, the launch given `launch_args` too.
fn link_of_a_run(tag: &str, emu_args: &[&str], launch_args: &[&str], seconds: &str) -> Value {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = prefix(tag);
    let emu = Emu::start("127.0.0.1:0", emu_args);
    let report = dir.path().join("r.json");
    let out = wait_with_timeout(hardware_run_with(&p, &emu.addr, seconds, &report, launch_args), LIMIT);
    assert_eq!(code(out.status), 0, "{}", stderr(&out));
    emu.stop();
    link(&read_json(&report)).clone()
}

#[test]
fn corrupted_and_lost_frames_are_counted_and_skipped() {
    let faults = ["--corrupt", "0.3", "--loss", "0.1", "--jitter-ms", "5", "--latency-ms", "5"];
    let l = link_of_a_run("junk", &faults, &[], "5");
    let d = &l["decode"];
    let rejected = ["bad_version", "bad_header", "bad_checksum"].iter().map(|k| d[k].as_u64().expect(k)).sum::<u64>();
    assert!(rejected + d["skipped_bytes"].as_u64().expect("skipped") > 0, "{l}");
    let (sent, answered) = (l["sent"].as_u64().expect("sent"), l["answered"].as_u64().expect("answered"));
    let misses = l["deadline_misses"].as_u64().expect("misses");
    // Lost and garbled answers are misses; the rest came through.
    assert!(misses > 0 && answered > 0, "{l}");
    assert_eq!(answered + misses, sent, "{l}");
    assert_eq!(l["connects"].as_u64(), Some(1), "garbage must not break the connection: {l}");
}

/// The robot is driven by a trained brain: without `--load-brain` a hardware launch is refused
/// before anything starts, unless `--untrained-brain` says a fresh one is meant.
#[test]
fn a_hardware_launch_without_a_brain_is_refused() {
    let p = prefix("hwnobrain");
    let out = tct_tests::tct_timeout(
        &["launch", "--no-bridge", "--gateway", "hardware", "--robot", "127.0.0.1:9", "--clock", "wall"]
            .into_iter()
            .chain(["--duration-s", "5", "--prefix", &p])
            .collect::<Vec<_>>(),
        Duration::from_secs(60),
    );
    assert_eq!(out.status.code(), Some(1), "{}", tct_tests::stderr(&out));
    assert!(tct_tests::stderr(&out).contains("give --load-brain FILE"), "{}", tct_tests::stderr(&out));
    assert!(tct_tests::shm_files(&p).is_empty());
}

/// A new robot link key in `dir` (`tct robot-key`).
fn new_key(dir: &std::path::Path, name: &str) -> String {
    let path = dir.join(name);
    let path = path.to_str().expect("utf8").to_string();
    let out = tct_tests::tct(&["robot-key", &path]);
    assert_eq!(code(out.status), 0, "{}", stderr(&out));
    path
}

/// With a key (version 2) the gateway drives the robot; without it, or with another key, it is
/// refused before anything is sent, and a host that sends commands without the key does not move
/// the robot.
#[test]
fn only_a_gateway_with_the_robots_key_drives_it() {
    use std::io::Write;
    let dir = tempfile::tempdir().expect("tempdir");
    let key = new_key(dir.path(), "robot.key");
    let other = new_key(dir.path(), "other.key");
    let emu = Emu::start("127.0.0.1:0", &["--key", &key]);
    let report = dir.path().join("r.json");
    let p = prefix("hwkey");
    let out = wait_with_timeout(hardware_run_with(&p, &emu.addr, "3", &report, &["--robot-key", &key]), LIMIT);
    assert_eq!(code(out.status), 0, "{}", stderr(&out));
    let l = read_json(&report)["link"].clone();
    assert!(l["answered"].as_u64().is_some_and(|a| a > 0), "{l}");
    assert_eq!((l["connects"].as_u64(), l["auth_failures"].as_u64()), (Some(1), Some(0)), "{l}");
    assert_eq!(l["decode"]["bad_tag"].as_u64(), Some(0), "{l}");
    assert_eq!(l["authenticated"].as_bool(), Some(true), "{l}");
    emu.wait_for("host authenticated", Duration::from_secs(5));
    emu.wait_for("host disconnected", Duration::from_secs(5));
    let driven = emu.count("motors driven again") + emu.count("motors re-armed");
    // Without the key: the robot asked for one, and nothing was sent to it.
    for (extra, why) in
        [(vec![], "the robot asks for a key"), (vec!["--robot-key", &other], "not signed with this key")]
    {
        let p = prefix("hwnokey");
        let report = dir.path().join("refused.json");
        let out = wait_with_timeout(hardware_run_with(&p, &emu.addr, "3", &report, &extra), LIMIT);
        let err = stderr(&out);
        assert_eq!(code(out.status), 1, "{err}");
        assert!(err.contains("could not reach the robot") && err.contains(why), "{err}");
        assert!(shm_files(&p).is_empty(), "{:?}", shm_files(&p));
    }
    // A host without the key that sends version 1 commands at once (full speed ahead) is refused
    // at the handshake: no command of it is taken.
    let (refused, left) = (emu.count("host refused"), emu.count("host disconnected"));
    let mut intruder = std::net::TcpStream::connect(&emu.addr).expect("connect");
    for seq in 1..=10u32 {
        let c = tct_interfaces::robot_link::Command {
            seq,
            mode: tct_interfaces::robot_link::Mode::Linear,
            velocity_mm_s: 500,
            left_mm_s: 0,
            right_mm_s: 0,
        };
        if intruder.write_all(&tct_interfaces::robot_link::Frame::Command(c).encode()).is_err() {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    emu.wait_for_nth("host refused", refused + 1, Duration::from_secs(10));
    drop(intruder);
    emu.wait_for_nth("host disconnected", left + 1, Duration::from_secs(10));
    assert_eq!(emu.count("motors driven again") + emu.count("motors re-armed"), driven, "the intruder moved the robot");
    assert!(!emu.saw("at target"), "the intruder moved the robot");
    emu.stop();
}

/// The authenticated link skips a corrupted frame as the plain one does (its tag does not match)
/// and goes on with the next: garbage does not break the connection.
#[test]
fn the_authenticated_link_counts_and_skips_corrupted_frames() {
    let dir = tempfile::tempdir().expect("tempdir");
    let key = new_key(dir.path(), "robot.key");
    let l =
        link_of_a_run("junkkey", &["--key", &key, "--corrupt", "0.3", "--loss", "0.1"], &["--robot-key", &key], "4");
    let d = &l["decode"];
    assert!(d["bad_tag"].as_u64().expect("bad_tag") + d["skipped_bytes"].as_u64().expect("skipped") > 0, "{l}");
    assert!(l["answered"].as_u64().is_some_and(|a| a > 0), "{l}");
    assert_eq!(l["connects"].as_u64(), Some(1), "garbage must not break the connection: {l}");
}

/// Without a key nothing on the link is authenticated, so neither end goes off loopback unless
/// told to: refused before anything starts (no traffic: the address is not even tried).
#[test]
fn without_a_key_neither_end_leaves_loopback() {
    let p = prefix("hwoff");
    let out = tct_tests::tct_timeout(
        &["launch", "--no-bridge", "--gateway", "hardware", "--robot", "192.0.2.1:7878", "--clock", "wall"]
            .into_iter()
            .chain(["--untrained-brain", "--duration-s", "5", "--prefix", &p, "--no-save"])
            .collect::<Vec<_>>(),
        Duration::from_secs(60),
    );
    let err = stderr(&out);
    assert_eq!(code(out.status), 1, "{err}");
    assert!(
        err.contains("not on loopback") && err.contains("--robot-key") && err.contains("--insecure-robot-link"),
        "{err}"
    );
    assert!(!err.contains("starting"), "refused before anything started: {err}");
    let out = tct_tests::tct_timeout(&["robot-emulator", "--listen", "0.0.0.0:0"], Duration::from_secs(30));
    let err = stderr(&out);
    assert_eq!(code(out.status), 1, "{err}");
    assert!(err.contains("not loopback") && err.contains("--key") && err.contains("--insecure"), "{err}");
}
