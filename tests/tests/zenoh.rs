//! The zenoh bridge and `tct monitor`, over real zenoh sessions on loopback TCP. Every test has
//! its own iceoryx2 prefix, its own zenoh port and a hard timeout.

use nix::sys::signal::Signal;
use serde_json::Value;
use std::time::Duration;
use tct_tests::{
    alive, assert_the_pipeline_trains, code, free_port, pids_with, prefix, process_pids, read_json, signal, spawn_tct,
    spawn_watched, stderr, tct_timeout, wait_with_timeout,
};

const LIMIT: Duration = Duration::from_secs(120);

fn monitor(endpoint: &str, robot: &str) -> Value {
    tct_tests::monitor_snapshot(&tct_timeout(&tct_tests::monitor_once(endpoint, robot), LIMIT))
}

#[test]
fn the_monitor_sees_every_process_and_a_killed_one_disappears() {
    let p = prefix("zmon");
    let port = free_port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let (launcher, w) = spawn_watched(&[
        "launch",
        "--prefix",
        &p,
        "--robot-id",
        "bot7",
        "--zenoh-listen",
        &endpoint,
        "--train-s",
        "100000",
        "--eval-trials",
        "0",
        "--restart",
        "never",
    ]);
    // It trains: the launcher has its gateway's statistics of 10 simulated s (every process
    // publishes its own once a second).
    w.wait_for_sim_s(10.0);
    let snap = monitor(&endpoint, "bot7");
    assert_the_pipeline_trains(&snap);
    assert_eq!(snap["brain"]["weights_mv"].as_object().map(|o| o.len()), Some(4));
    assert!(snap["robot_state"]["cycle"].as_u64().is_some_and(|c| c > 0));
    assert_eq!(snap["undecodable"].as_u64(), Some(0));
    // Watched into a pipe, the snapshots follow one another with no terminal control codes
    // (clear screen, cursor home), and Ctrl-C ends it with exit 0.
    let watch = spawn_tct(&["monitor", "--connect", &endpoint, "--robot", "bot7", "--window-s", "0.3"]);
    std::thread::sleep(Duration::from_millis(2500));
    signal(watch.id() as i32, Signal::SIGINT);
    let out = wait_with_timeout(watch, LIMIT);
    assert_eq!(code(out.status), 0, "{}", stderr(&out));
    let text = tct_tests::stdout(&out);
    assert!(text.matches("tct monitor  robot bot7  alive: ").count() >= 2, "{text}");
    assert!(!text.contains('\x1b'), "control codes in a pipe: {text:?}");
    // Another robot id sees nothing, and says so by its exit code (the snapshot still printed).
    let out = tct_timeout(&tct_tests::monitor_once(&endpoint, "other"), LIMIT);
    assert_eq!(code(out.status), 1, "{}", stderr(&out));
    assert!(stderr(&out).contains("nothing of robot \"other\" answered"), "{}", stderr(&out));
    let empty: Value = serde_json::from_str(&tct_tests::stdout(&out)).expect("the snapshot, as JSON");
    assert!(alive(&empty).is_empty());
    // Hold the launcher so it cannot react, kill one process, look again.
    signal(launcher.id() as i32, Signal::SIGSTOP);
    let motor = process_pids("motor-command", &p);
    assert_eq!(motor.len(), 1);
    signal(motor[0], Signal::SIGKILL);
    std::thread::sleep(Duration::from_millis(1000));
    let names = alive(&monitor(&endpoint, "bot7"));
    assert!(!names.iter().any(|n| n == "motor-command"), "{names:?}");
    assert!(names.iter().any(|n| n == "tct-brain"), "{names:?}");
    signal(launcher.id() as i32, Signal::SIGCONT);
    let out = w.wait(launcher, LIMIT);
    assert_eq!(code(out.status), 1, "{}", stderr(&out));
}

#[test]
fn a_run_with_the_bridge_ends_by_itself() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = prefix("zend");
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let report = dir.path().join("r.json");
    let mut args =
        vec!["launch", "--prefix", &p, "--zenoh-listen", &endpoint, "--report", report.to_str().expect("utf8")];
    args.extend(["--seed", "3", "--train-s", "30", "--eval-trials", "1", "-q"]);
    let out = tct_timeout(&args, LIMIT);
    assert_eq!(code(out.status), 0, "{}", stderr(&out));
    let r = read_json(&report);
    assert_eq!(r["outcome"], "finished");
    assert_eq!(r["pipeline"]["processes"]["zenoh-bridge"]["ended"], "finished");
    // Woken once a cycle (by the motor command), the bridge still put every message of every
    // chain service it exports on zenoh: one a cycle, and the stop message.
    let processes = &r["pipeline"]["processes"];
    let cycles = processes["robot-gateway"]["cycles"].as_u64().expect("gateway cycles");
    assert!(cycles > 1000, "{processes}");
    for key in ["robot_state", "reward", "spikes", "motor"] {
        assert_eq!(
            processes["zenoh-bridge"]["result"]["exported"][key].as_u64(),
            Some(cycles + 1),
            "{key}: {processes}"
        );
    }
    assert!(pids_with(&["--prefix", &p]).is_empty(), "processes left running");
}
