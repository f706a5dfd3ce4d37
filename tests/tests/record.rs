//! Recordings (issue 15): `tct launch --record FILE.mcap` read back by the official `mcap`
//! Python package (pinned in tests/python/requirements.txt) and by `tct record info`, and a
//! truncated or corrupt file refused with a clear message. Each test has its own iceoryx2 prefix.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;
use tct_tests::{
    code, prefix, python, read_json, shm_files, spawn_tct, spawn_watched, stderr, stdout, tct, wait_with_timeout,
};

const LIMIT: Duration = Duration::from_secs(300);

/// The workspace's directory.
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("workspace").to_path_buf()
}

/// What tests/python/read_recording.py found in `file`.
fn read_in_python(args: &[&str], file: &Path) -> Value {
    let out = Command::new(python())
        .arg(root().join("tests/python/read_recording.py"))
        .args(args)
        .arg(file)
        .output()
        .expect("python");
    assert!(out.status.success(), "read_recording.py: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("its JSON")
}

/// A short lockstep training with evaluations, recorded whole; returns its report.
fn recorded_run(p: &str, dir: &Path, extra: &[&str]) -> Value {
    let file = dir.join("run.mcap");
    let report = dir.join("report.json");
    let mut args = vec![
        "launch",
        "--no-bridge",
        "--prefix",
        p,
        "--seed",
        "5",
        "--train-s",
        "30",
        "--eval-trials",
        "2",
        "--record",
        file.to_str().expect("utf8"),
        "--report",
        report.to_str().expect("utf8"),
        "-q",
    ];
    args.extend(extra);
    let child = spawn_tct(&args);
    let out = wait_with_timeout(child, LIMIT);
    assert_eq!(code(out.status), 0, "{}", stderr(&out));
    assert!(shm_files(p).is_empty(), "left in /dev/shm: {:?}", shm_files(p));
    read_json(&report)
}

const CHAIN: [&str; 5] = ["/tct/robot_state", "/tct/sensor_frame", "/tct/reward", "/tct/spikes", "/tct/motor"];

/// Every channel is there with its schema, every message validates and is exactly f32 where it
/// is a float, the chain has one message per cycle with no gap, and the counts and catches are
/// the report's.
#[test]
fn a_lockstep_recording_reads_back_in_python_whole_and_equal_to_the_report() {
    let p = prefix("rec_whole");
    let dir = tempfile::tempdir().expect("tempdir");
    let report = recorded_run(&p, dir.path(), &[]);
    let file = dir.path().join("run.mcap");
    let py = read_in_python(&[], &file);
    let topics = py["topics"].as_object().expect("topics");
    assert_eq!(topics.len(), 7, "{:?}", topics.keys().collect::<Vec<_>>());
    assert_eq!(py["invalid"], 0, "messages that do not validate against their schema");
    assert_eq!(py["not_f32"], 0, "float values that are not exactly an f32");
    assert!(py["floats_checked"].as_u64() > Some(100_000), "{}", py["floats_checked"]);
    let cycles = report["pipeline"]["cycles"].as_u64().expect("pipeline.cycles");
    assert!(cycles > 1000, "{cycles}");
    for t in CHAIN {
        let c = &topics[t];
        assert_eq!(c["schema_encoding"], "jsonschema", "{t}");
        assert_eq!(c["message_encoding"], "json", "{t}");
        assert_eq!(c["sequence_is_cycle"], true, "{t}");
        assert_eq!(c["consecutive"], true, "{t}: a gap in the cycles");
        // Every cycle the gateway counted, and the stop message after the last.
        assert_eq!(c["first"], 1, "{t}");
        assert_eq!(c["count"].as_u64(), Some(cycles + 1), "{t}");
        assert_eq!(c["last"].as_u64(), Some(cycles + 1), "{t}");
    }
    assert!(topics["/tct/brain_stats"]["count"].as_u64() > Some(0));
    assert!(topics["/tct/process_stats"]["count"].as_u64() >= Some(5), "each process says when it finished");
    assert_eq!(py["statistics_count"], topics.values().map(|t| t["count"].as_u64().expect("count")).sum::<u64>());
    // The training's robot states are its simulated time, and they show its catches (but for
    // one on its very last cycle, which the next episode's first state does not carry).
    let train_cycles = (report["train_sim_s"].as_f64().expect("train_sim_s") / 0.016).round() as u64;
    assert_eq!(py["train_cycles"].as_u64(), Some(train_cycles));
    let caught = report["catches_during_training"].as_u64().expect("catches");
    let seen = py["train_catches"].as_u64().expect("train_catches");
    assert!(seen == caught || seen + 1 == caught, "{seen} catches in the robot states, {caught} in the report");
    assert!(seen > 0);
    // Each evaluation trial lasts as many robot states as the report's trial time.
    for (phase, name) in [(1, "before"), (2, "after"), (3, "control")] {
        let times = report[name]["times_s"].as_array().unwrap_or_else(|| panic!("{name}.times_s"));
        assert_eq!(times.len(), 2, "{name}");
        for (trial, t) in times.iter().enumerate() {
            let cycles = (t.as_f64().expect("time") / 0.016).round() as u64;
            assert_eq!(py["trial_cycles"][format!("{phase}/{trial}")].as_u64(), Some(cycles), "{name} trial {trial}");
        }
    }
    // The configuration and the report are inside.
    assert!(py["attachments"]["config.toml"]["bytes"].as_u64() > Some(100));
    assert_eq!(py["report"]["seed"], 5);
    assert_eq!(py["report"]["catches_during_training"], report["catches_during_training"]);
    assert_eq!(py["metadata"]["tct.run"]["seed"], "5");
    assert_eq!(py["metadata"]["tct.run"]["clock"], "lockstep");
    let rec = &report["record"];
    assert_eq!(rec["dropped_queue_full"], 0);
    assert_eq!(rec["dropped_write_failed"], 0);
    assert_eq!(rec["messages"]["/tct/motor"].as_u64(), Some(cycles + 1));
    assert_eq!(rec["bytes"].as_u64(), std::fs::metadata(&file).ok().map(|m| m.len()));

    // `tct record info` agrees.
    let out = tct(&["record", "info", file.to_str().expect("utf8"), "--json"]);
    assert_eq!(code(out.status), 0, "{}", stderr(&out));
    let info: Value = serde_json::from_str(&stdout(&out)).expect("info JSON");
    let robot = info["channels"].as_array().expect("channels").iter().find(|c| c["topic"] == "/tct/robot_state");
    assert_eq!(robot.map(|c| c["messages"].clone()), Some(Value::from(cycles + 1)));
    assert_eq!(info["metadata"]["tct.record"]["dropped_queue_full"], "0");
    let text = tct(&["record", "info", file.to_str().expect("utf8")]);
    assert_eq!(code(text.status), 0);
    for t in CHAIN {
        assert!(stdout(&text).contains(t), "{}", stdout(&text));
    }

    // Replayed into the same brain (same seed): every motor command again, bit for bit, and the
    // same trained weights; into another (another seed): the replay says they differ.
    let replay = |seed: &str, name: &str| {
        let out_file = dir.path().join(name);
        let child = spawn_tct(&[
            "launch",
            "--no-bridge",
            "--prefix",
            &p,
            "--seed",
            seed,
            "--gateway",
            "replay",
            "--replay",
            file.to_str().expect("utf8"),
            "--report",
            out_file.to_str().expect("utf8"),
            "-q",
        ]);
        let out = wait_with_timeout(child, LIMIT);
        assert_eq!(code(out.status), 0, "{}", stderr(&out));
        (read_json(&out_file), stdout(&out), stderr(&out))
    };
    let (same, text, _) = replay("5", "replay.json");
    let r = &same["replay"];
    assert_eq!(r["motor_identical"], true, "{r}");
    assert_eq!(r["motor"]["compared"].as_u64(), Some(cycles));
    assert_eq!(r["motor"]["identical"].as_u64(), Some(cycles));
    assert_eq!(r["weights_identical"], true, "{r}");
    assert_eq!(same["weights_sha256"], report["weights_sha256"]);
    assert!(text.contains("reproduced bit for bit"), "{text}");
    let (other, text, err) = replay("6", "replay-other.json");
    assert!(err.contains("recorded with --seed 5"), "{err}");
    let r = &other["replay"];
    assert_eq!(r["motor_identical"], false, "{r}");
    assert!(r["motor"]["identical"].as_u64() < r["motor"]["compared"].as_u64(), "{r}");
    assert!(r["motor"]["first_difference"].as_u64().is_some(), "{r}");
    assert_eq!(r["weights_identical"], false);
    assert!(text.contains("the first difference at recorded cycle"), "{text}");
    assert!(shm_files(&p).is_empty());
}

/// A recording cut in the middle of its last chunk (as a crash leaves it) and one with a byte
/// changed are refused by `tct record info`, which says how many messages are readable; the
/// Python reader reads exactly those from the cut file. Decimation keeps every Nth cycle.
#[test]
fn a_truncated_or_corrupt_recording_is_refused_and_the_cut_one_readable_to_its_last_chunk() {
    let p = prefix("rec_cut");
    let dir = tempfile::tempdir().expect("tempdir");
    let report = recorded_run(&p, dir.path(), &["--record-every", "10", "--record-topics", "robot_state,motor,spikes"]);
    let file = dir.path().join("run.mcap");
    let cycles = report["pipeline"]["cycles"].as_u64().expect("cycles");
    let py = read_in_python(&[], &file);
    assert_eq!(py["topics"].as_object().map(|t| t.len()), Some(3));
    let motor = &py["topics"]["/tct/motor"];
    // Cycles 1, 11, 21, ... and the stop message (cycle `cycles + 1`).
    assert_eq!(motor["count"].as_u64(), Some(cycles.div_ceil(10) + 1));
    assert_eq!(motor["metadata"]["every"], "10");
    let chunks = py["chunks"].as_array().expect("chunks");
    assert!(!chunks.is_empty());
    let last = chunks.last().expect("a chunk");
    let cut_at = last["start"].as_u64().expect("start") + last["length"].as_u64().expect("length") / 2;
    let bytes = std::fs::read(&file).expect("read");
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &bytes[..cut_at as usize]).expect("write");
    let out = tct(&["record", "info", cut.to_str().expect("utf8")]);
    assert_eq!(code(out.status), 1);
    let err = stderr(&out);
    assert!(err.contains("truncated or corrupt"), "{err}");
    let readable: u64 = err
        .split(" complete chunk(s) with ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no count of readable messages in: {err}"));
    let total: u64 = py["topics"].as_object().expect("topics").values().map(|t| t["count"].as_u64().expect("n")).sum();
    assert!(readable < total, "{readable} of {total}");
    let streamed = read_in_python(&["--stream"], &cut);
    assert_eq!(streamed["messages"].as_u64(), Some(readable), "{streamed}");
    assert!(!streamed["error"].is_null(), "the Python reader too stops at the cut: {streamed}");
    if chunks.len() > 1 {
        assert!(readable > 0);
    }

    // One byte changed inside the first chunk's compressed data, or just after that chunk (in
    // its message index, which no message read goes through: the data section's CRC sees it).
    let first = &chunks[0];
    let (start, length) = (first["start"].as_u64().expect("start"), first["length"].as_u64().expect("length"));
    for at in [start + length * 3 / 4, start + length + 20] {
        let mut bad = bytes.clone();
        bad[at as usize] ^= 0x5a;
        let corrupt = dir.path().join("corrupt.mcap");
        std::fs::write(&corrupt, &bad).expect("write");
        let out = tct(&["record", "info", corrupt.to_str().expect("utf8")]);
        assert_eq!(code(out.status), 1, "byte {at}: {}", stdout(&out));
        assert!(stderr(&out).contains("corrupt"), "{}", stderr(&out));
    }

    // Not an MCAP file at all; and an existing file is never overwritten by --record.
    let out = tct(&["record", "info", dir.path().join("report.json").to_str().expect("utf8")]);
    assert_eq!(code(out.status), 1);
    assert!(stderr(&out).contains("not an MCAP file"), "{}", stderr(&out));
    let out = tct(&[
        "launch",
        "--no-bridge",
        "--prefix",
        &p,
        "--train-s",
        "1",
        "--eval-trials",
        "0",
        "--record",
        file.to_str().expect("utf8"),
        "-q",
    ]);
    assert_eq!(code(out.status), 1);
    assert!(stderr(&out).contains("the file exists"), "{}", stderr(&out));
    // A replay needs every cycle, and a whole file.
    for (bad, says) in [(&file, "--record-every 1"), (&cut, "truncated or corrupt")] {
        let out = tct(&[
            "launch",
            "--no-bridge",
            "--prefix",
            &p,
            "--gateway",
            "replay",
            "--replay",
            bad.to_str().expect("utf8"),
            "-q",
        ]);
        assert_eq!(code(out.status), 1, "{}", stderr(&out));
        assert!(stderr(&out).contains(says), "{}", stderr(&out));
    }
    assert_eq!(std::fs::read(&file).expect("read"), bytes, "the recording is untouched");
    let out = tct(&[
        "launch",
        "--no-bridge",
        "--prefix",
        &p,
        "--train-s",
        "1",
        "--record",
        "/tmp/x.mcap",
        "--record-topics",
        "nope",
    ]);
    assert_eq!(code(out.status), 1);
    assert!(stderr(&out).contains("no service \"nope\""), "{}", stderr(&out));
}

/// A lockstep run restarted from its checkpoints (two chaos kills) sends cycles again: the
/// recording keeps each once, has every cycle, and replays into the same brain bit for bit.
#[test]
fn a_lockstep_recording_survives_restarts_of_the_graph() {
    let p = prefix("rec_chaos");
    let dir = tempfile::tempdir().expect("tempdir");
    let file = dir.path().join("chaos.mcap");
    let report_file = dir.path().join("report.json");
    let (f, r) = (file.to_str().expect("utf8"), report_file.to_str().expect("utf8"));
    let run = |extra: &[&str]| {
        let mut args = vec!["launch", "--no-bridge", "--prefix", &p, "--seed", "8", "--eval-trials", "0", "-q"];
        args.extend(extra);
        let out = wait_with_timeout(spawn_tct(&args), LIMIT);
        assert_eq!(code(out.status), 0, "{}", stderr(&out));
    };
    run(&[
        "--train-s",
        "90",
        "--checkpoint-every-s",
        "10",
        "--chaos",
        "3",
        "--chaos-kills",
        "2",
        "--record",
        f,
        "--report",
        r,
    ]);
    let report = read_json(&report_file);
    assert_eq!(report["recovery"]["restarts"].as_array().map(Vec::len), Some(2), "{}", report["recovery"]);
    let cycles = report["pipeline"]["cycles"].as_u64().expect("cycles");
    let rec = &report["record"];
    assert!(rec["duplicates"].as_u64() > Some(0), "the restarts sent cycles again: {rec}");
    for t in CHAIN {
        assert_eq!(rec["messages"][t].as_u64(), Some(cycles + 1), "{t}: {rec}");
        assert_eq!(rec["missing_cycles"][t], 0, "{t}");
    }
    let out = tct(&["record", "info", f, "--json"]);
    assert_eq!(code(out.status), 0, "{}", stderr(&out));
    let info: Value = serde_json::from_str(&stdout(&out)).expect("info JSON");
    for c in info["channels"]
        .as_array()
        .expect("channels")
        .iter()
        .filter(|c| CHAIN.contains(&c["topic"].as_str().unwrap_or("")))
    {
        assert_eq!(c["cycles"], serde_json::json!([1, cycles + 1]), "{c}");
    }
    let replayed = dir.path().join("replay.json");
    run(&["--gateway", "replay", "--replay", f, "--report", replayed.to_str().expect("utf8")]);
    let replay = read_json(&replayed);
    assert_eq!(replay["replay"]["motor_identical"], true, "{}", replay["replay"]);
    assert_eq!(replay["weights_sha256"], report["weights_sha256"]);
}

/// `tct experiment --record` (the stages in one process) records the pipeline's channels with
/// the pipeline's messages: cycle for cycle equal to a `tct launch --record` of the same seed
/// and options (but for the times, the gateway's run-wide catch counter and its stop message),
/// and its run's result unchanged.
#[test]
fn an_experiment_recording_equals_the_pipelines_message_for_message() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = prefix("recexp");
    let pipeline = recorded_run(&p, dir.path(), &[]);
    let (file, json) = (dir.path().join("experiment.mcap"), dir.path().join("experiment.json"));
    let out = tct(&[
        "experiment",
        "--seed",
        "5",
        "--train-s",
        "30",
        "--eval-trials",
        "2",
        "--record",
        file.to_str().expect("utf8"),
        "--json",
        json.to_str().expect("utf8"),
        "--no-save",
        "-q",
    ]);
    assert_eq!(code(out.status), 0, "{}", stderr(&out));
    assert!(stdout(&out).contains("messages of 5 topic(s) into"), "{}", stdout(&out));
    let experiment = read_json(&json);
    assert_eq!(experiment["weights_sha256"], pipeline["weights_sha256"]);
    let cmp = Command::new(python())
        .arg(root().join("tests/python/compare_recordings.py"))
        .arg(&file)
        .arg(dir.path().join("run.mcap"))
        .output()
        .expect("python");
    assert!(cmp.status.success(), "compare_recordings.py: {}", String::from_utf8_lossy(&cmp.stderr));
    let cmp: Value = serde_json::from_slice(&cmp.stdout).expect("its JSON");
    for t in CHAIN {
        let c = &cmp[t];
        assert!(c["a"].as_u64().expect("n") > 2_000, "{t}: {c}");
        assert_eq!(c["a"], c["b"], "{t}: {c}");
        assert_eq!(c["first_difference"], Value::Null, "{t}: {c}");
    }
    // Statistics are the processes': asked of the experiment, refused by name.
    let out = tct(&[
        "experiment",
        "--train-s",
        "1",
        "--eval-trials",
        "1",
        "--record",
        dir.path().join("x.mcap").to_str().expect("utf8"),
        "--record-topics",
        "motor,brain_stats",
        "--no-save",
        "-q",
    ]);
    assert_eq!(code(out.status), 1);
    assert!(stderr(&out).contains("brain_stats is a statistic"), "{}", stderr(&out));
    // And an existing file is never overwritten.
    let out = tct(&[
        "experiment",
        "--train-s",
        "1",
        "--eval-trials",
        "1",
        "--record",
        file.to_str().expect("utf8"),
        "--no-save",
        "-q",
    ]);
    assert_eq!(code(out.status), 1);
    assert!(stderr(&out).contains("the file exists"), "{}", stderr(&out));
}

/// A replay on the wall clock at twice real time plays every recorded state and accounts for
/// every command (compared or missed); where the brain kept up (nothing dropped, no miss) every
/// command is the recorded one. The speed is refused where it means nothing.
#[test]
fn a_wall_clock_replay_at_twice_real_time_plays_every_state() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = prefix("recfast");
    let file = dir.path().join("short.mcap");
    let f = file.to_str().expect("utf8");
    let out = wait_with_timeout(
        spawn_tct(&[
            "launch",
            "--no-bridge",
            "--prefix",
            &p,
            "--seed",
            "5",
            "--train-s",
            "20",
            "--eval-trials",
            "0",
            "--record",
            f,
            "-q",
        ]),
        LIMIT,
    );
    assert_eq!(code(out.status), 0, "{}", stderr(&out));
    let report = dir.path().join("replay.json");
    let out = wait_with_timeout(
        spawn_tct(&[
            "launch",
            "--no-bridge",
            "--prefix",
            &p,
            "--seed",
            "5",
            "--gateway",
            "replay",
            "--replay",
            f,
            "--clock",
            "wall",
            "--replay-speed",
            "2",
            "--report",
            report.to_str().expect("utf8"),
            "-q",
        ]),
        LIMIT,
    );
    assert_eq!(code(out.status), 0, "{}", stderr(&out));
    let r = read_json(&report);
    let m = &r["replay"]["motor"];
    let n = |v: &Value| v.as_u64().expect("a count");
    assert_eq!(n(&m["played"]), n(&m["states"]), "{m}");
    assert_eq!(n(&m["compared"]) + n(&m["missed"]) + 1, n(&m["played"]), "every command but the stop's: {m}");
    assert!(n(&m["compared"]) >= 1_000, "{m}");
    let misses = &r["pipeline"]["misses"];
    if n(&misses["dropped"]) == 0 && n(&misses["cycle_16ms"]) == 0 {
        assert_eq!(r["replay"]["motor_identical"], true, "kept up, yet: {m}");
    }
    for (args, says) in [
        (vec!["--replay-speed", "2"], "on the wall clock"),
        (vec!["--clock", "wall", "--replay-speed", "0.5"], "within 1..=32"),
    ] {
        let mut a = vec!["launch", "--no-bridge", "--prefix", &p, "--gateway", "replay", "--replay", f];
        a.extend(args);
        let out = tct(&a);
        assert_eq!(code(out.status), 1);
        assert!(stderr(&out).contains(says), "{}", stderr(&out));
    }
    let out =
        tct(&["launch", "--no-bridge", "--prefix", &p, "--clock", "wall", "--duration-s", "1", "--replay-speed", "2"]);
    assert_eq!(code(out.status), 1);
    assert!(stderr(&out).contains("--replay-speed is for --gateway replay"), "{}", stderr(&out));
    assert!(shm_files(&p).is_empty());
}

/// An experiment refused after its recording was asked for (here its --run-dir is a file)
/// leaves no recording file, which the retry would find in its way.
#[test]
fn a_refused_experiment_leaves_no_recording_behind() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (mcap, file) = (dir.path().join("r.mcap"), dir.path().join("a-file"));
    std::fs::write(&file, "x").expect("write");
    let out = tct_tests::tct(&[
        "experiment",
        "--train-s",
        "1",
        "--eval-trials",
        "1",
        "--record",
        mcap.to_str().expect("utf8"),
        "--run-dir",
        file.to_str().expect("utf8"),
    ]);
    assert_eq!(out.status.code(), Some(1), "{}", tct_tests::stderr(&out));
    assert!(!mcap.exists(), "left {}", mcap.display());
}

/// The newest checkpoint under `run_dir` that every process of the pipeline completed.
fn newest_checkpoint(run_dir: &Path) -> Option<u64> {
    use tct_interfaces::msg::ProcessKind;
    use tct_runtime::checkpoint;
    let dir = run_dir.join("checkpoints");
    checkpoint::cycles(&dir).into_iter().find(|&c| checkpoint::present(&dir, c, &ProcessKind::PIPELINE))
}

/// The chain's channels of `file` as `tct record info --json` sees them: topic, messages, first
/// and last cycle.
fn chain_of(file: &Path) -> Vec<(String, u64, Value)> {
    let out = tct(&["record", "info", file.to_str().expect("utf8"), "--json"]);
    assert_eq!(code(out.status), 0, "{}", stderr(&out));
    let info: Value = serde_json::from_str(&stdout(&out)).expect("info JSON");
    let channels = info["channels"].as_array().expect("channels").clone();
    channels
        .into_iter()
        .filter(|c| CHAIN.contains(&c["topic"].as_str().unwrap_or("")))
        .map(|c| {
            (c["topic"].as_str().unwrap_or("").to_string(), c["messages"].as_u64().expect("n"), c["cycles"].clone())
        })
        .collect()
}

/// A recorded lockstep run whose launcher is killed (SIGKILL) once a checkpoint exists:
/// `tct launch --resume` starts a fresh recorder (into NAME.resumed-1.mcap) whose progress must
/// not hold the gateway, resumed at the checkpoint's cycle (far beyond its window of 32), back:
/// the resumed run finishes and records every cycle from the checkpoint's on.
#[test]
fn a_resumed_lockstep_recording_finishes_and_records_from_its_checkpoint() {
    let p = prefix("rec_resumed");
    let dir = tempfile::tempdir().expect("tempdir");
    let (file, run_dir, report) = (dir.path().join("run.mcap"), dir.path().join("run"), dir.path().join("r.json"));
    let (f, d, r) = (file.to_str().expect("utf8"), run_dir.to_str().expect("utf8"), report.to_str().expect("utf8"));
    let args = [
        "launch",
        "--no-bridge",
        "--prefix",
        &p,
        "--seed",
        "5",
        "--train-s",
        "300",
        "--eval-trials",
        "0",
        "--checkpoint-every-s",
        "10",
        "--record",
        f,
        "--run-dir",
        d,
        "--report",
        r,
        "-q",
    ];
    let mut launcher = spawn_tct(&args);
    let start = std::time::Instant::now();
    let checkpoint = loop {
        assert!(launcher.try_wait().expect("try_wait").is_none(), "the run ended before a checkpoint was taken");
        assert!(start.elapsed() < Duration::from_secs(120), "no checkpoint under {p}");
        if let Some(c) = newest_checkpoint(&run_dir) {
            break c;
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    assert!(checkpoint > 1 + 32, "checkpoint of cycle {checkpoint}: within the gateway's window");
    tct_tests::signal(launcher.id() as i32, nix::sys::signal::Signal::SIGKILL);
    let _ = launcher.wait();
    while !tct_tests::pids_with(&["--prefix", &p]).is_empty() {
        assert!(start.elapsed() < Duration::from_secs(150), "orphans of the killed launcher are still running");
        std::thread::sleep(Duration::from_millis(20));
    }
    // Stalled, the resumed graph gives up after a minute without input (and restarts).
    let out = wait_with_timeout(spawn_tct(&["launch", "--resume", d]), Duration::from_secs(100));
    let err = stderr(&out);
    assert_eq!(code(out.status), 0, "{err}");
    let from = err
        .lines()
        .find_map(|l| l.strip_prefix("resuming from the checkpoint of cycle "))
        .and_then(|l| l.split_whitespace().next())
        .and_then(|c| c.parse::<u64>().ok())
        .unwrap_or_else(|| panic!("no resuming line: {err}"));
    assert!(from > 1 + 32, "resumed from cycle {from}");
    let rec = &read_json(&report)["record"];
    assert_eq!(rec["dropped_queue_full"], 0, "{rec}");
    assert_eq!(rec["duplicates"], 0, "{rec}");
    let resumed = dir.path().join("run.resumed-1.mcap");
    // 300 s of 16 ms cycles, and the stop message.
    let last = 300 * 1000 / 16 + 1;
    for (topic, messages, cycles) in chain_of(&resumed) {
        assert_eq!(cycles, serde_json::json!([from, last]), "{topic}");
        assert_eq!(messages, last - from + 1, "{topic}: every cycle from the checkpoint's");
        assert_eq!(rec["missing_cycles"][&topic], 0, "{topic}: {rec}");
    }
    assert!(shm_files(&p).is_empty(), "left in /dev/shm: {:?}", shm_files(&p));
}

/// A wall-clock run whose gateway is killed and restarted without a checkpoint counts its cycles
/// from 1 again: the recording keeps both histories (nothing dropped as a duplicate, which only
/// a restarted lockstep graph sends), and counts the restart.
#[test]
fn a_wall_clock_recording_keeps_both_histories_of_a_restarted_gateway() {
    let p = prefix("rec_wallrestart");
    let dir = tempfile::tempdir().expect("tempdir");
    let (file, report) = (dir.path().join("wall.mcap"), dir.path().join("r.json"));
    let (f, r) = (file.to_str().expect("utf8"), report.to_str().expect("utf8"));
    let (launcher, w) = spawn_watched(&[
        "launch",
        "--no-bridge",
        "--prefix",
        &p,
        "--clock",
        "wall",
        "--duration-s",
        "6",
        "--eval-trials",
        "0",
        "--checkpoint-every-s",
        "0",
        "--restart-delay-ms",
        "20",
        "--record",
        f,
        "--report",
        r,
        "-q",
    ]);
    // Over a second of the first gateway's cycles.
    w.wait_for_sim_s(2.0);
    let gateway = tct_tests::process_pids("robot-gateway", &p);
    assert_eq!(gateway.len(), 1, "{gateway:?}");
    tct_tests::signal(gateway[0], nix::sys::signal::Signal::SIGKILL);
    let out = w.wait(launcher, LIMIT);
    assert_eq!(code(out.status), 0, "{}", stderr(&out));
    let report = read_json(&report);
    assert_eq!(report["recovery"]["restarts"].as_array().map(Vec::len), Some(1), "{}", report["recovery"]);
    let rec = &report["record"];
    assert_eq!(rec["duplicates"], 0, "{rec}");
    assert_eq!(rec["cycle_restarts"], 1, "{rec}");
    for (topic, messages, cycles) in chain_of(&file) {
        let last = cycles[1].as_u64().expect("last");
        assert_eq!(cycles[0], 1, "{topic}");
        // Over a second of the first gateway's cycles, and the second's.
        assert!(messages > last + 30, "{topic}: {messages} messages, cycles up to {last}: a history lost");
        assert_eq!(rec["messages"][&topic].as_u64(), Some(messages), "{topic}: {rec}");
    }
    let info = tct(&["record", "info", f]);
    assert!(stdout(&info).contains("cycle_restarts = 1"), "{}", stdout(&info));
    assert!(!stdout(&info).contains("bytes = "), "{}", stdout(&info));
    assert!(shm_files(&p).is_empty(), "left in /dev/shm: {:?}", shm_files(&p));
}

/// `--record DIR` says it is a directory; a `tct monitor --window-s` no duration holds is
/// refused with a message (no panic).
#[test]
fn a_record_directory_or_an_endless_monitor_window_is_refused_by_name() {
    let p = prefix("rec_dir");
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path().to_str().expect("utf8");
    let out =
        tct(&["launch", "--no-bridge", "--prefix", &p, "--train-s", "1", "--eval-trials", "0", "--record", d, "-q"]);
    assert_eq!(code(out.status), 1, "{}", stderr(&out));
    assert!(stderr(&out).contains("a directory") && !stderr(&out).contains("the file exists"), "{}", stderr(&out));
    for w in ["inf", "1e300", "NaN", "0"] {
        let out = tct(&["monitor", "--connect", "tcp/127.0.0.1:1", "--once", "--window-s", w]);
        assert_eq!(code(out.status), 1, "--window-s {w}: {}", stderr(&out));
        assert!(stderr(&out).contains("--window-s must be in (0, 1e8] s"), "{w}: {}", stderr(&out));
    }
    assert!(shm_files(&p).is_empty());
}
