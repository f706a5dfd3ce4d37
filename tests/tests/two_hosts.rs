//! The graph across two real hosts, made of network namespaces joined by a veth pair: the
//! robot gateway on one, the rest of the pipeline on the other, the shipped
//! `launch/two_hosts.toml`, real zenoh sessions between the two bridges. Each host has its own
//! iceoryx2 prefix, so nothing passes between them but the zenoh link. These runs use plain TCP
//! between the namespaces (`--insecure`); `zenoh_intruder.rs` runs the graph over mutual TLS.

use nix::sys::signal::Signal;
use serde_json::Value;
use std::time::Duration;
use tct_tests::{
    HOST_A, TwoHosts, alive, assert_the_pipeline_trains, code, one_host_run, pids_with, prefix, process_pids,
    read_json, shm_files, signal, stderr, stdout, tct_timeout,
};

const LIMIT: Duration = Duration::from_secs(300);

fn graph() -> String {
    tct_tests::two_hosts_graph().display().to_string()
}

/// The launch arguments of one half of graph `g`: host `host` under prefix `p`, its bridge at
/// `endpoint` (the robot listens, the PC connects), plain TCP between the namespaces.
fn half<'a>(g: &'a str, host: &'a str, p: &'a str, endpoint: &'a str) -> Vec<&'a str> {
    let side = if host == "robot" { "--zenoh-listen" } else { "--zenoh-connect" };
    vec!["launch", g, "--host", host, "--prefix", p, side, endpoint, "--insecure"]
}

/// Both halves of graph `g` on `hosts`, the PC's first: `run` for both, then each half's own
/// `pc_extra` and `robot_extra`; returns `(robot, pc)`.
fn spawn_halves(
    hosts: &TwoHosts,
    (pa, pb): (&str, &str),
    run: &[&str],
    robot_extra: &[&str],
    pc_extra: &[&str],
) -> (std::process::Child, std::process::Child) {
    let (endpoint, g) = (format!("tcp/{HOST_A}:7447"), graph());
    let mut pc_args = half(&g, "pc", pb, &endpoint);
    pc_args.extend(run.iter().chain(pc_extra));
    let pc = hosts.spawn_tct(&hosts.b, &pc_args);
    let mut robot_args = half(&g, "robot", pa, &endpoint);
    robot_args.extend(run.iter().chain(robot_extra));
    (hosts.spawn_tct(&hosts.a, &robot_args), pc)
}

#[test]
fn a_lockstep_training_across_two_hosts_gives_the_one_host_answer() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = |n: &str| dir.path().join(n).display().to_string();
    let run = ["--seed", "5", "--train-s", "60", "--eval-trials", "2", "-q"];
    // One host, no bridge.
    let one = one_host_run(&prefix("th1"), &run, &dir.path().join("one.json"));
    // Two hosts: the PC half starts first, the robot's bridge holds the clock until it is ready.
    let hosts = TwoHosts::new("l");
    let (pa, pb) = (prefix("tha"), prefix("thb"));
    let (ra, rb) = (path("robot.json"), path("pc.json"));
    let endpoint = format!("tcp/{HOST_A}:7447");
    let g = graph();
    let mut pc_args = half(&g, "pc", &pb, &endpoint);
    pc_args.extend(run);
    let brain = path("pc.tctbrain");
    pc_args.extend(["--report", rb.as_str(), "--save-brain", brain.as_str()]);
    let pc = hosts.spawn_tct(&hosts.b, &pc_args);
    std::thread::sleep(Duration::from_millis(1500));
    let mut robot_args = half(&g, "robot", &pa, &endpoint);
    robot_args.extend(run);
    robot_args.extend(["--report", ra.as_str()]);
    let robot = hosts.spawn_tct(&hosts.a, &robot_args);
    let robot_out = tct_tests::wait_with_timeout(robot, LIMIT);
    let pc_out = tct_tests::wait_with_timeout(pc, LIMIT);
    assert_eq!(code(robot_out.status), 0, "robot: {}", stderr(&robot_out));
    assert_eq!(code(pc_out.status), 0, "pc: {}", stderr(&pc_out));
    let (ra_path, rb_path) = (ra, rb);
    let (ra, rb) = (read_json(std::path::Path::new(&ra_path)), read_json(std::path::Path::new(&rb_path)));
    // The brain's host has the weights: the same as on one host.
    assert!(one["weights_sha256"].as_str().is_some_and(|s| s.len() == 64), "{one}");
    assert_eq!(rb["weights_sha256"], one["weights_sha256"], "pc report: {rb}");
    assert_eq!(rb["host"], "pc");
    // The gateway's host has the world: the same catches and evaluation trials.
    assert_eq!(ra["host"], "robot");
    assert_eq!(ra["catches_during_training"], one["catches_during_training"]);
    for (phase, field) in [("eval-before", "before"), ("eval-after", "after"), ("eval-control", "control")] {
        assert_eq!(ra["evaluations"][phase]["mean_s"], one[field]["mean_s"], "{phase}");
    }
    // The hops that crossed hosts were measured where they arrived, every cycle.
    let cycles = one["pipeline"]["processes"]["robot-gateway"]["cycles"].as_u64().expect("cycles");
    assert!(cycles > 3000, "{cycles}");
    let hops = &rb["pipeline"]["hops"];
    assert!(hops["robot-gateway->sensor-ingest"]["count"].as_u64() >= Some(cycles), "{hops}");
    let hops = &ra["pipeline"]["hops"];
    assert!(hops["motor-command->robot-gateway"]["count"].as_u64() >= Some(cycles), "{hops}");
    assert_eq!(ra["pipeline"]["processes"]["zenoh-bridge"]["ended"], "finished");
    assert_eq!(rb["pipeline"]["processes"]["zenoh-bridge"]["ended"], "finished");
    // `tct merge-hosts` makes the one-host experiment report out of the two.
    let merged = path("merged.json");
    let out = tct_timeout(&["merge-hosts", ra_path.as_str(), rb_path.as_str(), "--json", merged.as_str()], LIMIT);
    assert_eq!(code(out.status), 0, "{}", stderr(&out));
    assert!(stdout(&out).contains("reduction vs untrained"), "{}", stdout(&out));
    let merged = read_json(std::path::Path::new(&merged));
    tct_tests::assert_same_result(&merged, &one);
    // Either half alone is not a whole run.
    let out = tct_timeout(&["merge-hosts", ra_path.as_str()], LIMIT);
    assert_eq!(code(out.status), 1);
    assert!(stderr(&out).contains("none of the reports has a brain_result"), "{}", stderr(&out));
    for p in [&pa, &pb] {
        assert!(pids_with(&["--prefix", p]).is_empty(), "processes left running under {p}");
        assert!(shm_files(p).is_empty(), "{:?}", shm_files(p));
    }
}

fn monitor(hosts: &TwoHosts) -> Value {
    let endpoint = format!("tcp/{HOST_A}:7447");
    tct_tests::monitor_snapshot(&hosts.tct(
        &hosts.a,
        &tct_tests::monitor_once(&endpoint, "bot2"),
        Duration::from_secs(60),
    ))
}

#[test]
fn the_monitor_on_the_gateways_host_sees_both_hosts_and_a_killed_process_disappears() {
    let hosts = TwoHosts::new("m");
    let (pa, pb) = (prefix("tma"), prefix("tmb"));
    let endpoint = format!("tcp/{HOST_A}:7447");
    let g = graph();
    let long = ["--robot-id", "bot2", "--train-s", "100000", "--eval-trials", "0"];
    let mut robot_args = half(&g, "robot", &pa, &endpoint);
    robot_args.extend(long);
    robot_args.extend(tct_tests::WATCHED);
    let mut pc_args = half(&g, "pc", &pb, &endpoint);
    pc_args.extend(long);
    pc_args.push("-q");
    let mut robot = hosts.spawn_tct(&hosts.a, &robot_args);
    let pc = hosts.spawn_tct(&hosts.b, &pc_args);
    // Both halves train: the robot's launcher has its gateway's statistics of 10 simulated s
    // (every process publishes its own once a second).
    let w = tct_tests::Watched::new(&mut robot);
    w.wait_for_sim_s(10.0);
    let snap = monitor(&hosts);
    assert_the_pipeline_trains(&snap);
    for h in ["robot", "pc"] {
        let b = &snap["bridges"][h];
        assert_eq!(b["ready"], true, "{h}: {b}");
        assert!(b["imported"].as_object().is_some_and(|m| !m.is_empty()), "{h}: {b}");
        assert_eq!(b["malformed"].as_object().map(|m| m.len()), Some(0), "{h}: {b}");
    }
    // Hold the PC's launcher so it cannot react, kill its brain, look again from the robot.
    signal(pc.id() as i32, Signal::SIGSTOP);
    let brain = process_pids("tct-brain", &pb);
    assert_eq!(brain.len(), 1);
    signal(brain[0], Signal::SIGKILL);
    std::thread::sleep(Duration::from_millis(1000));
    let names = alive(&monitor(&hosts));
    assert!(!names.iter().any(|n| n == "tct-brain"), "{names:?}");
    assert!(names.iter().any(|n| n == "robot-gateway"), "{names:?}");
    assert!(names.iter().any(|n| n == "motor-command"), "{names:?}");
    signal(pc.id() as i32, Signal::SIGCONT);
    let pc_out = tct_tests::wait_with_timeout(pc, LIMIT);
    assert_eq!(code(pc_out.status), 1, "{}", stderr(&pc_out));
    assert!(stderr(&pc_out).contains("tct-brain stopped unexpectedly"), "{}", stderr(&pc_out));
    // The PC's half is gone, so the robot's half stops by itself.
    let robot_out = w.wait(robot, LIMIT);
    assert_eq!(code(robot_out.status), 1, "{}", stderr(&robot_out));
    assert!(stderr(&robot_out).contains("host pc left the graph"), "{}", stderr(&robot_out));
    for p in [&pa, &pb] {
        assert!(pids_with(&["--prefix", p]).is_empty(), "processes left running under {p}");
    }
}

#[test]
fn the_cross_host_bench_measures_the_crossing_hops_beside_a_raw_zenoh_ping_pong() {
    let dir = tempfile::tempdir().expect("tempdir");
    let json = dir.path().join("cross.json").display().to_string();
    let hosts = TwoHosts::new("b");
    let (pa, pb) = (prefix("tba"), prefix("tbb"));
    let endpoint = format!("tcp/{HOST_A}:7447");
    let g = graph();
    let wall = ["--clock", "wall", "--duration-s", "4", "-q"];
    let mut pc_args = half(&g, "pc", &pb, &endpoint);
    pc_args.extend(wall);
    let pc = hosts.spawn_tct(&hosts.b, &pc_args);
    let mut bench_args = half(&g, "robot", &pa, &endpoint);
    bench_args.splice(0..1, ["bench", "cross-host"]);
    bench_args.extend(["--duration-s", "4", "--json", &json, "-q"]);
    let out = hosts.tct(&hosts.a, &bench_args, LIMIT);
    assert_eq!(code(out.status), 0, "{}", stderr(&out));
    let pc_out = tct_tests::wait_with_timeout(pc, LIMIT);
    assert_eq!(code(pc_out.status), 0, "pc: {}", stderr(&pc_out));
    let b = read_json(std::path::Path::new(&json));
    // Pings were echoed and measured, and every crossing hop was measured where it arrived, in
    // the cycles of the run and no more (how many a second is the bench's measurement, not a
    // test's: 10 Hz pings, 62.5 Hz cycles when the machine keeps up).
    let cycles = b["pipeline"]["cycles"].as_u64().expect("cycles");
    assert!(cycles > 0, "{b}");
    assert!(b["raw_round_trip"]["count"].as_u64().is_some_and(|n| n > 0), "{}", b["raw_round_trip"]);
    let hops = b["crossing_hops"].as_array().expect("hops");
    let names: Vec<&str> = hops.iter().map(|h| h["name"].as_str().expect("name")).collect();
    assert_eq!(names, ["robot-gateway->sensor-ingest", "robot-gateway->dopamine", "motor-command->robot-gateway"]);
    for h in hops {
        assert!(h["count"].as_u64().is_some_and(|n| n > 0 && n <= cycles + 1), "{h}");
        assert!(h["p50_us"].as_f64().is_some_and(|p| p > 0.0), "{h}");
    }
    assert_eq!(hops[0]["measured_on"], "pc");
    assert_eq!(hops[2]["measured_on"], "robot");
    assert!(b["end_to_end"]["count"].as_u64().is_some_and(|n| n > 0 && n <= cycles), "{}", b["end_to_end"]);
    assert!(stdout(&out).contains("raw zenoh ping-pong"), "{}", stdout(&out));
}

#[test]
fn the_gateways_host_may_wait_for_the_other_longer_than_the_stall_limit() {
    // The robot half starts first and waits for the PC longer than `--stall-timeout-s`: its
    // gateway publishes nothing before its first cycle, which is waiting, not a stall.
    let hosts = TwoHosts::new("w");
    let (pa, pb) = (prefix("twa"), prefix("twb"));
    let endpoint = format!("tcp/{HOST_A}:7447");
    let g = graph();
    let run = ["--seed", "2", "--train-s", "20", "--eval-trials", "0", "-q", "--stall-timeout-s", "2"];
    let mut robot_args = half(&g, "robot", &pa, &endpoint);
    robot_args.extend(run);
    let robot = hosts.spawn_tct(&hosts.a, &robot_args);
    std::thread::sleep(Duration::from_secs(5));
    let mut pc_args = half(&g, "pc", &pb, &endpoint);
    pc_args.extend(run);
    let pc = hosts.spawn_tct(&hosts.b, &pc_args);
    let robot_out = tct_tests::wait_with_timeout(robot, LIMIT);
    let pc_out = tct_tests::wait_with_timeout(pc, LIMIT);
    assert_eq!(code(robot_out.status), 0, "robot: {}", stderr(&robot_out));
    assert_eq!(code(pc_out.status), 0, "pc: {}", stderr(&pc_out));
    assert!(!stderr(&robot_out).contains("stalled"), "{}", stderr(&robot_out));
}

/// A wall-clock run across the two hosts: the brain killed on the PC restarts there alone (its
/// launcher's), the robot's half runs on and counts the outage, and both halves finish.
#[test]
fn a_brain_killed_on_the_pc_of_a_wall_clock_run_restarts_there_and_both_halves_finish() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = |n: &str| dir.path().join(n).display().to_string();
    let hosts = TwoHosts::new("w");
    let (pa, pb) = (prefix("twa"), prefix("twb"));
    let (ra, rb) = (path("robot.json"), path("pc.json"));
    let wall = ["--clock", "wall", "--train-s", "12", "--eval-trials", "0", "--checkpoint-every-s", "1", "-q"];
    let pc_run = dir.path().join("pc-run");
    let pc_extra = ["--report", rb.as_str(), "--run-dir", pc_run.to_str().expect("utf8")];
    let (robot, pc) = spawn_halves(&hosts, (&pa, &pb), &wall, &["--report", ra.as_str()], &pc_extra);
    // The PC's brain has a checkpoint to come back from.
    tct_tests::wait_for_checkpoint(&pc_run, "tct-brain", 0);
    let brain = process_pids("tct-brain", &pb);
    assert_eq!(brain.len(), 1, "{brain:?}");
    signal(brain[0], Signal::SIGKILL);
    let robot_out = tct_tests::wait_with_timeout(robot, LIMIT);
    let pc_out = tct_tests::wait_with_timeout(pc, LIMIT);
    assert_eq!(code(pc_out.status), 0, "pc: {}", stderr(&pc_out));
    assert_eq!(code(robot_out.status), 0, "robot: {}", stderr(&robot_out));
    let (ra, rb) = (read_json(std::path::Path::new(&ra)), read_json(std::path::Path::new(&rb)));
    let restarts = rb["recovery"]["restarts"].as_array().expect("restarts");
    assert_eq!(restarts.len(), 1, "{restarts:?}");
    assert_eq!(restarts[0]["process"], "tct-brain");
    assert_eq!(restarts[0]["restarted"], "process");
    assert!(restarts[0]["restored_cycle"].as_u64().is_some_and(|c| c > 1), "{restarts:?}");
    assert_eq!(ra["recovery"]["restarts"].as_array().map(Vec::len), Some(0), "{ra}");
    // The robot's gateway saw the cycles nobody answered.
    assert!(ra["recovery"]["outages_total"].as_u64().is_some_and(|n| n >= 1), "{}", ra["recovery"]);
    eprintln!(
        "brain restarted on the pc in {} ms; robot outages {}",
        restarts[0]["recovery_ms"], ra["recovery"]["outages"]
    );
    for p in [&pa, &pb] {
        assert!(pids_with(&["--prefix", p]).is_empty(), "processes left running under {p}");
        assert!(shm_files(p).is_empty(), "{:?}", shm_files(p));
    }
}

/// The PC's launcher killed during a wall-clock run across the two hosts: the robot's bridge
/// sees the PC leave and is not restarted (a new bridge would take whichever PC half turned up
/// next, a new launch included, and drive the robot again), so the robot's half ends, failed,
/// and says why.
#[test]
fn the_robots_half_ends_when_the_pc_leaves_a_wall_clock_run() {
    let hosts = TwoHosts::new("x");
    let (pa, pb) = (prefix("txa"), prefix("txb"));
    let wall = ["--clock", "wall", "--train-s", "600", "--eval-trials", "0", "--checkpoint-every-s", "1"];
    let (mut robot, mut pc) = spawn_halves(&hosts, (&pa, &pb), &wall, &tct_tests::WATCHED, &["-q"]);
    // The run is under way across both hosts (the robot's gateway waits for the PC's stages).
    let w = tct_tests::Watched::new(&mut robot);
    w.wait_for_sim_s(1.0);
    signal(pc.id() as i32, Signal::SIGKILL);
    let _ = pc.wait();
    let robot_out = w.wait(robot, LIMIT);
    let err = stderr(&robot_out);
    assert_eq!(code(robot_out.status), 1, "{err}");
    assert!(err.contains("host pc left the graph"), "{err}");
    assert!(err.contains("not restarted: in a graph across hosts"), "{err}");
    assert!(pids_with(&["--prefix", &pa]).is_empty(), "processes left running under {pa}");
    assert!(shm_files(&pa).is_empty(), "{:?}", shm_files(&pa));
    // The PC's processes stop with their killed launcher (they ask for SIGTERM when it dies).
    let t0 = std::time::Instant::now();
    while !pids_with(&["--prefix", &pb]).is_empty() && t0.elapsed() < Duration::from_secs(20) {
        std::thread::sleep(Duration::from_millis(100));
    }
    assert!(pids_with(&["--prefix", &pb]).is_empty(), "processes left running under {pb}");
    // Its killed launcher cleaned nothing: what iceoryx2 keeps of the prefix goes here.
    tct_runtime::prefix_files::remove_all(&pb).expect("removing the killed half's files");
}
