//! `tct launch`: the real five processes over real iceoryx2 shared memory. Every test has its own
//! iceoryx2 prefix and a hard timeout.

use nix::sys::signal::Signal;
use std::time::{Duration, Instant};
use tct_tests::{
    code, experiment_run, long_training, one_host_run, pids_with, prefix, process_pids, read_json, shm_files, signal,
    spawn_watched, stderr, tct_timeout,
};

const LIMIT: Duration = Duration::from_secs(240);

/// The reports of `tct launch` (no bridge, under prefix `p`) and of `tct experiment`, both run
/// with the run options `run`.
fn launch_and_experiment(p: &str, run: &[&str]) -> (serde_json::Value, serde_json::Value) {
    let dir = tempfile::tempdir().expect("tempdir");
    (one_host_run(p, run, &dir.path().join("launch.json")), experiment_run(run, &dir.path().join("exp.json")))
}

#[test]
fn lockstep_pipeline_gives_the_one_process_answer() {
    let p = prefix("same");
    let (l, e) = launch_and_experiment(&p, &["--seed", "11", "--train-s", "300", "--eval-trials", "3", "-q"]);
    assert_eq!(l["weights_sha256"], e["weights_sha256"]);
    assert!(e["weights_sha256"].as_str().is_some_and(|s| s.len() == 64));
    for key in ["catches_during_training", "train_sim_s", "weights_mv", "weight_histogram"] {
        assert_eq!(l[key], e[key], "{key}");
    }
    for phase in ["before", "after", "control"] {
        assert_eq!(l[phase]["times_s"], e[phase]["times_s"], "{phase}");
    }
    assert_eq!(l["outcome"], "finished");
    let t = &l["pipeline"];
    // Every cycle went through every hop exactly once: nothing lost or duplicated.
    let cycles = t["cycles"].as_u64().expect("cycles");
    assert!(cycles > 300 * 62, "{cycles}");
    for hop in [
        "robot-gateway->sensor-ingest",
        "robot-gateway->dopamine",
        "sensor-ingest->tct-brain",
        "dopamine->tct-brain",
        "tct-brain->motor-command",
        "motor-command->robot-gateway",
    ] {
        let n = t["hops"][hop]["count"].as_u64().unwrap_or_else(|| panic!("hop {hop}"));
        assert!(n == cycles || n == cycles + 1, "{hop}: {n} of {cycles}");
    }
    assert_eq!(t["end_to_end"]["count"].as_u64(), Some(cycles));
    assert_eq!(t["misses"]["dropped"].as_u64(), Some(0));
    // The brain's network cycle is timed on its own, once a cycle, inside its processing: as
    // many values, none larger, so no percentile larger.
    let (cycle, processing) = (&t["brain_cycle"], &t["processing"]["tct-brain"]);
    assert!(cycle["count"].as_u64().is_some_and(|n| n + 1 >= cycles), "{cycle}");
    assert_eq!(cycle["count"], processing["count"], "{cycle} {processing}");
    for key in ["p50_us", "p99_us", "max_us"] {
        let (c, whole) = (cycle[key].as_f64(), processing[key].as_f64());
        assert!(c.is_some_and(|c| c > 0.0) && c <= whole, "{key}: cycle {c:?}, processing {whole:?}");
    }
    assert!(shm_files(&p).is_empty(), "left in /dev/shm: {:?}", shm_files(&p));
}

#[test]
fn the_diff_drive_world_also_gives_the_one_process_answer() {
    let p = prefix("dd");
    let run = ["--seed", "4", "--train-s", "120", "--eval-trials", "2", "-q"];
    let (l, e) = launch_and_experiment(&p, &[&["--world", "diff-drive"][..], &run].concat());
    assert_eq!(e["config"]["world_kind"], "diff-drive");
    assert_eq!(l["weights_sha256"], e["weights_sha256"]);
    for phase in ["before", "after", "control"] {
        assert_eq!(l[phase]["times_s"], e[phase]["times_s"], "{phase}");
    }
    // A different world is a different run.
    let dir = tempfile::tempdir().expect("tempdir");
    let linear = experiment_run(&run, &dir.path().join("lin.json"));
    assert_ne!(linear["weights_sha256"], e["weights_sha256"]);
}

#[test]
fn sigint_stops_every_process_cleanly_and_leaves_no_shared_memory() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = prefix("int");
    let report = dir.path().join("r.json");
    // A graph that pins the brain to core 1.
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../launch/graph.toml")).expect("graph");
    let graph = dir.path().join("pinned.toml");
    let pinned = text.replacen("name = \"tct-brain\"\n", "name = \"tct-brain\"\ncore = 1\n", 1);
    assert_ne!(pinned, text);
    std::fs::write(&graph, pinned).expect("write");
    let mut args = long_training(&p);
    args.extend([graph.to_str().expect("utf8"), "--report", report.to_str().expect("utf8")]);
    let (child, w) = spawn_watched(&args);
    w.wait_for_sim_s(10.0);
    assert!(!shm_files(&p).is_empty(), "the running graph has shared memory");
    let brain = process_pids("tct-brain", &p);
    assert_eq!(brain.len(), 1);
    let status = std::fs::read_to_string(format!("/proc/{}/status", brain[0])).expect("status");
    let allowed = status.lines().find(|l| l.starts_with("Cpus_allowed_list:")).expect("affinity line");
    assert_eq!(allowed.split_whitespace().nth(1), Some("1"), "{allowed}");
    signal(child.id() as i32, Signal::SIGINT);
    let out = w.wait(child, Duration::from_secs(60));
    assert_eq!(code(out.status), 130, "{}", stderr(&out));
    let r = read_json(&report);
    assert_eq!(r["outcome"], "interrupted");
    for (name, s) in r["pipeline"]["processes"].as_object().expect("processes") {
        assert_eq!(s["ended"], "interrupted", "{name}");
    }
    assert_eq!(r["pipeline"]["processes"].as_object().map(|o| o.len()), Some(5));
    assert!(pids_with(&["--prefix", &p]).is_empty(), "processes left running");
    assert!(shm_files(&p).is_empty(), "left in /dev/shm: {:?}", shm_files(&p));
}

#[test]
fn a_killed_process_is_reported_and_the_rest_are_stopped() {
    let p = prefix("kill");
    let mut args = long_training(&p);
    args.extend(["--restart", "never"]);
    let (child, w) = spawn_watched(&args);
    w.wait_for_sim_s(10.0);
    let brain = process_pids("tct-brain", &p);
    assert_eq!(brain.len(), 1, "{brain:?}");
    signal(brain[0], Signal::SIGKILL);
    let out = w.wait(child, Duration::from_secs(90));
    assert_eq!(code(out.status), 1);
    let err = stderr(&out);
    assert!(err.contains("tct-brain stopped unexpectedly (killed by SIGKILL)"), "{err}");
    assert!(pids_with(&["--prefix", &p]).is_empty(), "processes left running");
    // The dead brain's resources were cleaned up by the launcher.
    assert!(shm_files(&p).is_empty(), "left in /dev/shm: {:?}", shm_files(&p));
}

#[test]
fn a_bad_graph_is_refused_before_anything_starts() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = prefix("bad");
    let good = tct_tests::bin("tct");
    assert!(good.exists());
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../launch/graph.toml")).expect("graph");
    for (from, to, message) in [
        ("name = \"dopamine\"", "name = \"serotonin\"", "unknown process \"serotonin\""),
        ("key = \"reward\"", "key = \"rewards\"", "unknown service \"rewards\""),
        ("type = \"tct::SpikeCounts\"", "type = \"tct::Spikes\"", "carries tct::SpikeCounts"),
        (
            "publishes = [\"motor\", \"process_stats\"]",
            "publishes = [\"process_stats\"]",
            "exactly [motor, process_stats]",
        ),
    ] {
        let bad = dir.path().join("bad.toml");
        std::fs::write(&bad, text.replacen(from, to, 1)).expect("write");
        let out = tct_timeout(
            &["launch", "--no-bridge", bad.to_str().expect("utf8"), "--prefix", &p, "--train-s", "10", "-q"],
            LIMIT,
        );
        assert_eq!(code(out.status), 1);
        assert!(stderr(&out).contains(message), "{from} -> {to}: {}", stderr(&out));
        assert!(pids_with(&["--prefix", &p]).is_empty());
        assert!(shm_files(&p).is_empty());
    }
    let out = tct_timeout(&["launch", "--no-bridge", "/nonexistent/graph.toml", "--prefix", &p, "-q"], LIMIT);
    assert_eq!(code(out.status), 1);
    assert!(stderr(&out).contains("reading graph /nonexistent/graph.toml"), "{}", stderr(&out));
}

#[test]
fn wall_clock_run_with_a_saved_brain_reports_deadlines() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = prefix("wall");
    let brain = dir.path().join("b.tctbrain");
    let run =
        ["--seed", "5", "--train-s", "60", "--eval-trials", "0", "-q", "--save-brain", brain.to_str().expect("utf8")];
    let trained = one_host_run(&p, &run, &dir.path().join("trained.json"));
    // In lockstep the next frame comes as soon as a cycle is done: nothing is rehearsed.
    let rehearsed =
        |r: &serde_json::Value| r["pipeline"]["processes"]["tct-brain"]["result"]["rehearsed_cycles"].as_u64();
    assert_eq!(rehearsed(&trained), Some(0), "{}", trained["pipeline"]["processes"]["tct-brain"]);
    let report = dir.path().join("wall.json");
    let started = Instant::now();
    let mut args = vec!["launch", "--no-bridge", "--prefix", &p, "--clock", "wall", "--duration-s", "3", "-q"];
    args.extend(["--load-brain", brain.to_str().expect("utf8"), "--report", report.to_str().expect("utf8")]);
    let out = tct_timeout(&args, LIMIT);
    let took = started.elapsed();
    assert_eq!(code(out.status), 0, "{}", stderr(&out));
    let r = read_json(&report);
    let t = &r["pipeline"];
    assert_eq!(t["clock"], "wall");
    // 3 s at 16 ms per cycle.
    assert_eq!(t["cycles"].as_u64(), Some(188));
    assert_eq!(r["run_cycles"].as_u64(), Some(188));
    for key in ["p50_us", "p90_us", "p99_us", "p999_us", "max_us"] {
        assert!(t["end_to_end"][key].as_f64().is_some_and(|x| x > 0.0), "{key}");
    }
    // The wall clock really is a clock: cycle k is never due earlier than k periods of 16 ms
    // after cycle 0, so the 188 cycles cannot have taken less than 187 periods, however slow the
    // machine. (How close each period is to 16 ms is `tct bench latency`'s to measure.)
    assert!(took >= Duration::from_millis(16) * 187, "188 wall-clock cycles in {took:?}");
    // Every cycle after the first measured its period, and the percentiles are in order.
    let period = &t["cycle_period"];
    assert!(period["count"].as_u64().is_some_and(|n| n >= 187), "{period}");
    let ps: Vec<f64> = ["p50_us", "p90_us", "p99_us", "p999_us", "max_us"]
        .iter()
        .map(|k| period[k].as_f64().unwrap_or_else(|| panic!("cycle_period.{k}")))
        .collect();
    assert!(ps[0] > 0.0 && ps.windows(2).all(|w| w[0] <= w[1]), "{period}");
    assert!(t["misses"]["cycle_16ms"].as_u64().is_some());
    // The brain's pre-wake ran its scratch copy (`--warm-up rehearse`, the default). Not before
    // every cycle: where the timed wake is late the input wakes the brain first and there is no
    // pre-wake (a CI machine running two tests at a time: 84 of 188).
    assert!(rehearsed(&r).is_some_and(|n| n >= 1), "{}", t["processes"]["tct-brain"]["result"]["rehearsed_cycles"]);
    assert!(shm_files(&p).is_empty());
}
