//! Surviving crashes (issue 14): a lockstep training whose processes are killed with SIGKILL,
//! one after the other, by the chaos test, or whose launcher itself is killed and then resumed,
//! ends with the result of a run that was never disturbed: the same weights, catches and
//! evaluation table. Real processes, real iceoryx2, real files; every test has its own prefix
//! and run directory.

use nix::sys::signal::Signal;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use tct_interfaces::msg::ProcessKind;
use tct_runtime::checkpoint;
use tct_tests::{
    assert_same_result, code, is_running, one_host_run, pids_with, prefix, process_pids, read_json, shm_files, signal,
    spawn_tct, stderr, wait_with_timeout,
};

const LIMIT: Duration = Duration::from_secs(300);

/// The run every test repeats: long enough for several checkpoints and kills between them, with
/// an evaluation of each condition.
const RUN: [&str; 5] = ["--train-s", "200", "--eval-trials", "1", "-q"];

/// A checkpoint every 10 simulated s.
const CHECKPOINTS: [&str; 2] = ["--checkpoint-every-s", "10"];

/// The undisturbed run's report.
fn reference(tag: &str, dir: &Path) -> Value {
    let mut args = RUN.to_vec();
    args.extend(["--checkpoint-every-s", "0"]);
    one_host_run(&prefix(tag), &args, &dir.join("reference.json"))
}

/// Waits for `launcher` to end; it must exit 0. Its report and stderr.
fn finished(launcher: std::process::Child, report: &Path) -> (Value, String) {
    let out = wait_with_timeout(launcher, LIMIT);
    let err = stderr(&out);
    assert_eq!(code(out.status), 0, "{err}");
    (read_json(report), err)
}

/// `tct launch` of [`RUN`] under `p`, keeping its files in `run_dir`, with `extra` options.
fn spawn_run(p: &str, run_dir: &Path, report: &Path, extra: &[&str]) -> std::process::Child {
    let (d, r) = (run_dir.to_str().expect("utf8"), report.to_str().expect("utf8"));
    let mut args = vec!["launch", "--no-bridge", "--prefix", p, "--run-dir", d, "--report", r];
    args.extend(RUN);
    args.extend(CHECKPOINTS);
    args.extend(extra);
    spawn_tct(&args)
}

/// The latest checkpoint under `run_dir` that all five processes wrote.
fn latest(run_dir: &Path) -> Option<u64> {
    let dir = run_dir.join("checkpoints");
    checkpoint::cycles(&dir).into_iter().find(|&c| checkpoint::present(&dir, c, &ProcessKind::PIPELINE))
}

/// Waits until the graph under `p` runs all five processes, none of them in `dead`, and has
/// completed a checkpoint after `after`; returns that checkpoint.
fn wait_for_progress(
    p: &str,
    run_dir: &Path,
    dead: &[i32],
    after: Option<u64>,
    launcher: &mut std::process::Child,
) -> u64 {
    let start = Instant::now();
    loop {
        assert!(launcher.try_wait().expect("try_wait").is_none(), "the launcher ended before the kills were done");
        assert!(start.elapsed() < Duration::from_secs(120), "no progress under {p}");
        let all = ProcessKind::PIPELINE
            .iter()
            .all(|k| process_pids(k.name(), p).iter().any(|pid| is_running(*pid) && !dead.contains(pid)));
        if all && let Some(c) = latest(run_dir).filter(|&c| after.is_none_or(|a| c > a)) {
            return c;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn assert_nothing_left(p: &str) {
    assert!(pids_with(&["--prefix", p]).is_empty(), "processes left running under {p}");
    assert!(shm_files(p).is_empty(), "left in /dev/shm: {:?}", shm_files(p));
}

#[test]
fn each_stage_killed_in_turn_during_training_changes_nothing_in_the_result() {
    let dir = tempfile::tempdir().expect("tempdir");
    let want = reference("rec_ref1", dir.path());
    let p = prefix("rec_each");
    let (run_dir, report) = (dir.path().join("run"), dir.path().join("r.json"));
    let mut launcher = spawn_run(&p, &run_dir, &report, &["--restart-delay-ms", "20"]);
    let mut dead = Vec::new();
    let mut after = None;
    for kind in ProcessKind::PIPELINE {
        after = Some(wait_for_progress(&p, &run_dir, &dead, after, &mut launcher));
        let pid = process_pids(kind.name(), &p).into_iter().find(|pid| is_running(*pid)).expect("its pid");
        signal(pid, Signal::SIGKILL);
        dead.push(pid);
    }
    let (got, err) = finished(launcher, &report);
    assert_same_result(&got, &want);
    let restarts = got["recovery"]["restarts"].as_array().expect("restarts");
    let killed: Vec<&str> = restarts.iter().filter_map(|r| r["process"].as_str()).collect();
    assert_eq!(killed, ProcessKind::PIPELINE.map(|k| k.name()), "{err}");
    for r in restarts {
        assert_eq!(r["status"], "killed by SIGKILL", "{r}");
        assert!(r["restored_cycle"].as_u64().is_some(), "each kill came after a checkpoint: {r}");
    }
    assert!(err.contains("restarting the graph from the checkpoint of cycle"), "{err}");
    // A finished run's checkpoints are of no more use.
    assert!(!run_dir.join("checkpoints").exists());
    assert_nothing_left(&p);
}

#[test]
fn a_chaos_run_with_five_kills_ends_as_the_undisturbed_run() {
    let dir = tempfile::tempdir().expect("tempdir");
    let want = reference("rec_ref2", dir.path());
    let p = prefix("rec_chaos");
    let (run_dir, report) = (dir.path().join("run"), dir.path().join("r.json"));
    let launcher = spawn_run(
        &p,
        &run_dir,
        &report,
        &["--chaos", "20261216", "--chaos-kills", "5", "--max-restarts", "5", "--restart-delay-ms", "20"],
    );
    let (got, err) = finished(launcher, &report);
    assert_same_result(&got, &want);
    let restarts = got["recovery"]["restarts"].as_array().expect("restarts");
    assert_eq!(restarts.len(), 5, "{err}");
    assert!(restarts.iter().all(|r| r["chaos"] == true), "{restarts:?}");
    assert_nothing_left(&p);
}

/// The launcher killed with SIGKILL: its processes go (they die with it), the next launch finds
/// nothing of them, and `--resume` finishes the run from its latest complete checkpoint with the
/// undisturbed result. That checkpoint damaged, the one before is used and the damaged file is
/// named.
#[test]
fn a_killed_launcher_resumes_from_its_checkpoints_and_a_damaged_one_is_refused_by_name() {
    let dir = tempfile::tempdir().expect("tempdir");
    let want = reference("rec_ref3", dir.path());
    let p = prefix("rec_resume");
    let (run_dir, report) = (dir.path().join("run"), dir.path().join("r.json"));
    let mut launcher = spawn_run(&p, &run_dir, &report, &[]);
    let first = wait_for_progress(&p, &run_dir, &[], None, &mut launcher);
    wait_for_progress(&p, &run_dir, &[], Some(first), &mut launcher);
    signal(launcher.id() as i32, Signal::SIGKILL);
    let _ = launcher.wait();
    let start = Instant::now();
    while !pids_with(&["--prefix", &p]).is_empty() {
        assert!(start.elapsed() < Duration::from_secs(20), "orphans of the killed launcher are still running");
        std::thread::sleep(Duration::from_millis(20));
    }
    // Damage the newest complete checkpoint: flip a byte of the brain's state.
    let newest = latest(&run_dir).expect("a complete checkpoint");
    let victim: PathBuf = checkpoint::file(&run_dir.join("checkpoints"), newest, ProcessKind::TctBrain);
    let mut bytes = std::fs::read(&victim).expect("the brain's checkpoint");
    let at = bytes.len() / 2;
    bytes[at] ^= 0x40;
    std::fs::write(&victim, bytes).expect("damaging it");
    let index = read_json(&run_dir.join("run.json"));
    assert_eq!(index["outcome"], Value::Null, "the killed run has no outcome: {index}");
    let listed = tct_tests::tct(&["runs", "--runs-dir", dir.path().to_str().expect("utf8")]);
    // (The header line starts with "run" too.)
    let line = tct_tests::stdout(&listed).lines().skip(1).find(|l| l.starts_with("run ")).map(str::to_string);
    assert!(line.as_deref().is_some_and(|l| l.contains("resumable")), "{line:?}");
    let (got, err) = finished(spawn_tct(&["launch", "--resume", run_dir.to_str().expect("utf8")]), &report);
    assert!(err.contains(&format!("checkpoint {} refused", victim.display())) && err.contains("corrupted"), "{err}");
    let resumed_from = err
        .lines()
        .find_map(|l| l.strip_prefix("resuming from the checkpoint of cycle "))
        .and_then(|l| l.split_whitespace().next())
        .and_then(|c| c.parse::<u64>().ok())
        .unwrap_or_else(|| panic!("no resuming line: {err}"));
    assert!(resumed_from < newest, "resumed from {resumed_from}, the damaged one is {newest}");
    assert_same_result(&got, &want);
    let index = read_json(&run_dir.join("run.json"));
    assert_eq!(index["outcome"], "finished", "{index}");
    assert!(index["args"].as_array().is_some_and(|a| !a.iter().any(|x| x == "--resume")), "{index}");
    // A finished run cannot be resumed again.
    let again = tct_tests::tct(&["launch", "--resume", run_dir.to_str().expect("utf8")]);
    assert_eq!(code(again.status), 1);
    assert!(stderr(&again).contains("nothing to continue"), "{}", stderr(&again));
    assert_nothing_left(&p);
}
