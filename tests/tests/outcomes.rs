//! Honest outcomes of `tct launch`: a stalled process is named as stalled, a failed or killed run
//! still writes its report (marked failed) and leaves `--save-brain` alone, an interrupted run
//! reports the training it did, outputs that cannot be written are refused before any work, and
//! a graph file cannot override what the launcher sets. Real processes, real shared memory; each
//! test has its own iceoryx2 prefix and a hard timeout.

use nix::sys::signal::Signal;
use std::time::{Duration, Instant};
use tct_tests::{
    Watched, code, long_training, pids_with, prefix, process_pids, read_json, signal, spawn_tct, spawn_watched, stderr,
    tct_timeout, wait_with_timeout,
};

const LIMIT: Duration = Duration::from_secs(180);
/// How far a run trains before a test disturbs it, simulated s (in the launcher's progress:
/// every process was ready and training was under way).
const TRAINED_S: f64 = 20.0;

/// A long lockstep training run under prefix `p`, with a report and the extra arguments,
/// watched.
fn long_run(p: &str, report: &std::path::Path, extra: &[&str]) -> (std::process::Child, Watched) {
    let mut args = long_training(p);
    args.extend(["--report", report.to_str().expect("utf8")]);
    args.extend(extra);
    spawn_watched(&args)
}

fn one_pid(name: &str, p: &str) -> i32 {
    let pids = process_pids(name, p);
    assert_eq!(pids.len(), 1, "{name}: {pids:?}");
    pids[0]
}

#[test]
fn a_stopped_brain_is_named_as_stalled_and_the_run_fails_with_a_report() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = prefix("stall");
    let report = dir.path().join("r.json");
    // The idle timeout stays at its default (60 s): the stall is found by the launcher.
    let (child, w) = long_run(&p, &report, &["--restart", "never"]);
    w.wait_for_sim_s(TRAINED_S);
    signal(one_pid("tct-brain", &p), Signal::SIGSTOP);
    let out = w.wait(child, LIMIT);
    assert_eq!(code(out.status), 1, "{}", stderr(&out));
    let err = stderr(&out);
    assert!(err.contains("tct-brain stalled"), "{err}");
    assert!(err.contains("stopped by a signal"), "{err}");
    let r = read_json(&report);
    assert_eq!(r["outcome"], "failed", "{r}");
    assert!(r["failure"].as_str().is_some_and(|f| f.contains("tct-brain stalled")), "{r}");
    assert!(pids_with(&["--prefix", &p]).is_empty(), "processes left running");
}

#[test]
fn when_a_stage_gives_up_waiting_the_stalled_brain_is_blamed() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = prefix("blame");
    let report = dir.path().join("r.json");
    // The stages give up after 2 s without input, before the 5 s stall limit: the launcher
    // still names the brain, which went quiet first, not the stage that gave up.
    let (child, w) = long_run(&p, &report, &["--idle-timeout-s", "2", "--restart", "never"]);
    w.wait_for_sim_s(TRAINED_S);
    signal(one_pid("tct-brain", &p), Signal::SIGSTOP);
    let out = w.wait(child, LIMIT);
    assert_eq!(code(out.status), 1, "{}", stderr(&out));
    let err = stderr(&out);
    let verdict = err.lines().find(|l| l.starts_with("error: ")).unwrap_or_default().to_string();
    assert!(verdict.contains("tct-brain stalled"), "{err}");
    assert!(verdict.contains("stopped unexpectedly"), "the stage that gave up is named too: {err}");
    assert!(pids_with(&["--prefix", &p]).is_empty(), "processes left running");
}

#[test]
fn a_killed_stage_writes_a_failed_report_and_leaves_the_saved_brain_alone() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = prefix("keep");
    let report = dir.path().join("r.json");
    let brain = dir.path().join("good.tctbrain");
    std::fs::write(&brain, b"the brain of an earlier, finished run").expect("write");
    // No restart allowed: the first death ends the run.
    let (child, w) = long_run(&p, &report, &["--save-brain", brain.to_str().expect("utf8"), "--max-restarts", "0"]);
    w.wait_for_sim_s(TRAINED_S);
    signal(one_pid("dopamine", &p), Signal::SIGKILL);
    let out = w.wait(child, LIMIT);
    assert_eq!(code(out.status), 1, "{}", stderr(&out));
    let err = stderr(&out);
    assert!(err.contains("dopamine stopped unexpectedly (killed by SIGKILL)"), "{err}");
    assert!(err.contains("its restarts are spent (0 of 0, --max-restarts)"), "{err}");
    assert!(err.contains("the brain was not saved"), "{err}");
    assert_eq!(std::fs::read(&brain).expect("brain"), b"the brain of an earlier, finished run");
    let r = read_json(&report);
    assert_eq!(r["outcome"], "failed", "{r}");
    assert_eq!(r["missing_summaries"], serde_json::json!(["dopamine"]), "{r}");
    assert_eq!(r["last_phase"], "train", "{r}");
    assert!(r["train_sim_s"].as_f64().is_some_and(|t| t > 0.0), "{r}");
    assert!(r["failure"].as_str().is_some_and(|f| f.contains("dopamine")), "{r}");
}

#[test]
fn a_partial_brain_is_saved_only_when_asked() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = prefix("part");
    let report = dir.path().join("r.json");
    let brain = dir.path().join("partial.tctbrain");
    let (child, w) = long_run(&p, &report, &["--save-brain", brain.to_str().expect("utf8"), "--save-partial-brain"]);
    w.wait_for_sim_s(TRAINED_S);
    signal(child.id() as i32, Signal::SIGINT);
    let out = w.wait(child, LIMIT);
    assert_eq!(code(out.status), 130, "{}", stderr(&out));
    assert!(stderr(&out).contains("saved the part-trained brain"), "{}", stderr(&out));
    // A real brain file: `tct experiment` loads it.
    let check = tct_timeout(
        &["experiment", "--load-brain", brain.to_str().expect("utf8"), "--train-s", "0", "--eval-trials", "1", "-q"],
        LIMIT,
    );
    assert_eq!(code(check.status), 0, "{}", stderr(&check));
}

#[test]
fn an_interrupted_run_reports_the_training_it_did() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = prefix("term");
    let report = dir.path().join("r.json");
    let (child, w) = long_run(&p, &report, &[]);
    w.wait_for_sim_s(TRAINED_S);
    std::thread::sleep(Duration::from_secs(2));
    signal(child.id() as i32, Signal::SIGTERM);
    let out = w.wait(child, LIMIT);
    assert_eq!(code(out.status), 130, "{}", stderr(&out));
    let r = read_json(&report);
    assert_eq!(r["outcome"], "interrupted", "{r}");
    let trained = r["train_sim_s"].as_f64().expect("train_sim_s");
    let catches = r["catches_during_training"].as_u64().expect("catches");
    // It trained (the gateway had run for seconds when it was stopped; how fast it trains is
    // `tct bench`'s to measure), and the catches were made within that training (at most one
    // per 16 ms cycle).
    assert!(trained > 0.0, "{r}");
    assert!(catches as f64 <= trained / 0.016, "{r}");
    let cycles = r["pipeline"]["cycles"].as_u64().expect("cycles") as f64;
    assert!((cycles * 0.016 - trained).abs() < 1.0, "train_sim_s {trained} against {cycles} cycles: {r}");
}

#[test]
fn outputs_that_cannot_be_written_are_refused_before_anything_starts() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = prefix("unwr");
    for (flag, path) in [
        ("--report", "/proc/version"),
        ("--save-brain", "/proc/version"),
        ("--report", "/proc/self/nonexistent/r.json"),
    ] {
        let start = Instant::now();
        let out = tct_timeout(&["launch", "--no-bridge", "--prefix", &p, "--train-s", "100000", flag, path], LIMIT);
        assert_eq!(out.status.code(), Some(1), "{flag} {path}: {}", stderr(&out));
        assert!(stderr(&out).contains(path), "{flag} {path}: {}", stderr(&out));
        // Refused up front: no process was started, so nothing of the prefix is alive.
        assert!(process_pids("tct-brain", &p).is_empty());
        eprintln!("{flag} {path}: refused after {:?}", start.elapsed());
    }
    // A writable report next to them still works.
    let ok = dir.path().join("ok.json");
    let out = tct_timeout(
        &["launch", "--no-bridge", "--prefix", &p, "--train-s", "2", "--eval-trials", "0", "-q", "--report"]
            .iter()
            .copied()
            .chain([ok.to_str().expect("utf8")])
            .collect::<Vec<_>>(),
        LIMIT,
    );
    assert_eq!(code(out.status), 0, "{}", stderr(&out));
    assert_eq!(read_json(&ok)["outcome"], "finished");
}

#[test]
fn graph_args_cannot_override_the_launchers_options() {
    let dir = tempfile::tempdir().expect("tempdir");
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../launch/graph.toml")).expect("graph");
    for args in ["\"--prefix\", \"tct_\"", "\"--seed=9\"", "\"--save-brain\", \"/tmp/x\""] {
        let graph = dir.path().join("g.toml");
        let changed = text.replacen("name = \"dopamine\"\n", &format!("name = \"dopamine\"\nargs = [{args}]\n"), 1);
        assert_ne!(changed, text);
        std::fs::write(&graph, changed).expect("write");
        let p = prefix("args");
        let out = tct_timeout(&["launch", graph.to_str().expect("utf8"), "--no-bridge", "--prefix", &p], LIMIT);
        assert_eq!(out.status.code(), Some(1), "{args}: {}", stderr(&out));
        assert!(stderr(&out).contains("which tct launch sets itself"), "{args}: {}", stderr(&out));
    }
}

/// A run without a run directory of its own (`--no-save`) keeps its checkpoints in a temporary
/// one, removed when the launcher ends: interrupted, it does not point at them for `--resume`,
/// and says how to keep them instead. Lengths beyond `MAX_RUN_S` are refused before anything
/// starts (1e30 s used to crash the progress line's estimate).
#[test]
fn an_interrupted_temporary_run_promises_no_checkpoints_and_absurd_lengths_are_refused() {
    let p = prefix("nosave");
    let mut args = long_training(&p);
    args.extend(["--no-save", "--checkpoint-every-s", "10"]);
    let (child, w) = spawn_watched(&args);
    // Interrupted once a checkpoint is complete (every process's file of one cycle) in the
    // temporary run directory: the launcher would otherwise have none to speak of.
    let ck = std::env::temp_dir().join(format!("tct-run-{}-{p}", child.id())).join("checkpoints");
    let files = |d: &std::path::Path| std::fs::read_dir(d).into_iter().flatten().flatten().map(|e| e.path());
    let complete = || files(&ck).any(|c| files(&c).filter(|f| f.extension().is_some_and(|x| x == "ckpt")).count() == 5);
    let started = Instant::now();
    while !complete() {
        assert!(started.elapsed() < Duration::from_secs(120), "no complete checkpoint in {}", ck.display());
        std::thread::sleep(Duration::from_millis(20));
    }
    signal(child.id() as i32, Signal::SIGINT);
    let out = w.wait(child, LIMIT);
    assert_eq!(code(out.status), 130, "{}", stderr(&out));
    let err = stderr(&out);
    assert!(!err.contains("checkpoints kept in"), "{err}");
    assert!(err.contains("go with its temporary directory") && err.contains("--run-dir"), "{err}");
    for cmd in [
        vec!["launch", "--no-bridge", "--prefix", &p, "--train-s", "1e30"],
        vec!["launch", "--no-bridge", "--prefix", &p, "--duration-s", "1e12", "--clock", "wall"],
        vec!["experiment", "--no-save", "--train-s", "1e30"],
        // Every time that becomes a `Duration` (these panicked, one after the graph had started).
        vec!["launch", "--no-bridge", "--prefix", &p, "--ready-timeout-s", "1e20"],
        vec!["launch", "--no-bridge", "--prefix", &p, "--progress-every-s", "1e20"],
        vec!["launch", "--no-bridge", "--prefix", &p, "--stall-timeout-s", "1e20"],
        vec!["launch", "--no-bridge", "--prefix", &p, "--idle-timeout-s", "1e20"],
        vec!["experiment", "--no-save", "--progress-every-s", "1e20"],
    ] {
        let out = tct_timeout(&cmd, LIMIT);
        assert_eq!(code(out.status), 1, "{cmd:?}: {}", stderr(&out));
        assert!(stderr(&out).contains("1e8"), "{cmd:?}: {}", stderr(&out));
        assert!(process_pids("tct-brain", &p).is_empty());
    }
}

/// A graph file beside which the gateway's `binary =` is `rel`, in a directory of its own.
fn graph_with_gateway_binary(dir: &std::path::Path, rel: &str) -> std::path::PathBuf {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../launch/graph.toml")).expect("graph");
    let text = text.replacen("name = \"robot-gateway\"", &format!("name = \"robot-gateway\"\nbinary = \"{rel}\""), 1);
    let path = dir.join("g.toml");
    std::fs::write(&path, text).expect("write graph");
    path
}

/// A graph's `binary =` is relative to the graph file, and one that is not there is refused
/// before any process starts (it used to be looked for in the working directory, when the four
/// processes before the gateway were already up).
#[test]
fn a_graph_binary_is_found_beside_the_graph_and_a_missing_one_starts_nothing() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = prefix("binmiss");
    let graph = graph_with_gateway_binary(dir.path(), "bin/robot-gateway");
    let out =
        tct_timeout(&["launch", graph.to_str().expect("utf8"), "--no-bridge", "--no-save", "--prefix", &p], LIMIT);
    assert_eq!(code(out.status), 1, "{}", stderr(&out));
    let e = stderr(&out);
    let expected = dir.path().join("bin/robot-gateway");
    assert!(e.contains(&format!("the graph's binary for robot-gateway is not a file: {}", expected.display())), "{e}");
    assert!(!e.contains("[sensor-ingest]") && !e.contains("starting"), "a process started: {e}");
    assert!(tct_tests::shm_files(&p).is_empty(), "{:?}", tct_tests::shm_files(&p));

    // There, it is the one that runs: a gateway that never says it is ready, and a SIGTERM while
    // the launcher waits for it ends the launch at once (not after --ready-timeout-s).
    std::fs::create_dir(dir.path().join("bin")).expect("mkdir");
    std::fs::write(&expected, "#!/bin/sh\nexec sleep 600\n").expect("script");
    std::fs::set_permissions(&expected, std::os::unix::fs::PermissionsExt::from_mode(0o755)).expect("chmod");
    let launcher = spawn_tct(&[
        "launch",
        graph.to_str().expect("utf8"),
        "--no-bridge",
        "--no-save",
        "--prefix",
        &p,
        "--ready-timeout-s",
        "3600",
    ]);
    let started = Instant::now();
    while pids_with(&["sleep 600"]).is_empty() {
        assert!(started.elapsed() < Duration::from_secs(60), "the graph's gateway did not start");
        std::thread::sleep(Duration::from_millis(20));
    }
    signal(launcher.id() as i32, Signal::SIGTERM);
    let out = wait_with_timeout(launcher, Duration::from_secs(60));
    assert_eq!(code(out.status), 130, "{}", stderr(&out));
    assert!(process_pids("sensor-ingest", &p).is_empty() && tct_tests::shm_files(&p).is_empty());
}

/// A graph's `binary` that is a script starting the process without `exec`: Ctrl-C (here
/// SIGINT to the launcher) stops the process it started too, and nothing of it is left
/// running when the launcher exits (the launcher used to signal the script alone, whose child
/// went on without its graph).
#[test]
fn what_a_graph_binary_starts_is_stopped_with_it() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = prefix("binwrap");
    let graph = graph_with_gateway_binary(dir.path(), "bin/robot-gateway");
    std::fs::create_dir(dir.path().join("bin")).expect("mkdir");
    let script = dir.path().join("bin/robot-gateway");
    let gateway = tct_tests::bin("robot-gateway");
    std::fs::write(&script, format!("#!/bin/sh\n\"{}\" \"$@\"\necho the gateway ended\n", gateway.display()))
        .expect("script");
    std::fs::set_permissions(&script, std::os::unix::fs::PermissionsExt::from_mode(0o755)).expect("chmod");
    let mut args = long_training(&p);
    args.insert(1, graph.to_str().expect("utf8"));
    let (launcher, w) = spawn_watched(&args);
    w.wait_for_sim_s(TRAINED_S);
    // The script and the gateway it started: two processes, the gateway a child of the script.
    let real = one_pid("robot-gateway", &p);
    assert!(std::fs::read_to_string(format!("/proc/{real}/stat")).is_ok_and(|s| !s.contains("(sh)")));
    signal(launcher.id() as i32, Signal::SIGINT);
    let out = w.wait(launcher, LIMIT);
    assert_eq!(code(out.status), 130, "{}", stderr(&out));
    assert!(process_pids("robot-gateway", &p).is_empty(), "the script's gateway is left running: {}", stderr(&out));
    assert!(!tct_tests::is_running(real), "{}", stderr(&out));
    assert!(pids_with(&["--prefix", &p]).is_empty(), "processes left running");

    // The launcher killed outright, which can stop nothing: the script dies of its death signal,
    // and the gateway it started, re-parented, is stopped by a signal too, and cleanly, with its
    // summary (it used to run on until its inputs' idle timeout failed it, with none).
    let p = prefix("binwrapk");
    let run = dir.path().join("run");
    let mut args = long_training(&p);
    args.insert(1, graph.to_str().expect("utf8"));
    args.extend(["--run-dir", run.to_str().expect("utf8")]);
    let (launcher, w) = spawn_watched(&args);
    w.wait_for_sim_s(TRAINED_S);
    let real = one_pid("robot-gateway", &p);
    signal(launcher.id() as i32, Signal::SIGKILL);
    let _ = w.wait(launcher, LIMIT);
    let started = Instant::now();
    while tct_tests::is_running(real) || !pids_with(&["--prefix", &p]).is_empty() {
        assert!(started.elapsed() < Duration::from_secs(120), "left running after the launcher's death: {real}");
        std::thread::sleep(Duration::from_millis(50));
    }
    let summary = read_json(&run.join("robot-gateway.json"));
    assert_eq!(summary["ended"], "interrupted", "{summary}");
    // A killed launcher cleans nothing: what iceoryx2 keeps of the prefix goes here.
    tct_runtime::prefix_files::remove_all(&p).expect("removing the killed run's files");
}
