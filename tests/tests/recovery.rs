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
    spawn_captured, spawn_tct, stderr, tct_command, wait_with_timeout,
};

const LIMIT: Duration = Duration::from_secs(300);

/// The run every test repeats: long enough for several checkpoints and kills between them, with
/// an evaluation of each condition.
const RUN: [&str; 5] = ["--train-s", "200", "--eval-trials", "1", "-q"];

/// A checkpoint every 10 simulated s.
const CHECKPOINT_EVERY_S: &str = "10";

/// The pause halfway through every checkpoint write of the test that kills the brain in one,
/// ms ([`checkpoint::WRITE_PAUSE_ENV`]): ample time to see the half-written file and kill.
const WRITE_PAUSE_MS: &str = "1500";

/// That test's checkpoint period, simulated s: 4 checkpoints in the run, about 2 s of wall time
/// apart, so a paused write ends before the next checkpoint falls and the pipeline never waits
/// for it (with [`CHECKPOINT_EVERY_S`] every checkpoint would wait a second or more).
const SLOW_CHECKPOINT_EVERY_S: &str = "50";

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

/// The arguments of `tct launch` of [`RUN`] under `p`, keeping its files in `run_dir`, a
/// checkpoint every `every_s` simulated s, with `extra` options.
fn run_args<'a>(p: &'a str, run_dir: &'a Path, report: &'a Path, every_s: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let (d, r) = (run_dir.to_str().expect("utf8"), report.to_str().expect("utf8"));
    let mut args = vec!["launch", "--no-bridge", "--prefix", p, "--run-dir", d, "--report", r];
    args.extend(RUN);
    args.extend(["--checkpoint-every-s", every_s]);
    args.extend(extra);
    args
}

/// `tct launch` of [`RUN`] under `p`, keeping its files in `run_dir`, a checkpoint every
/// [`CHECKPOINT_EVERY_S`], with `extra` options.
fn spawn_run(p: &str, run_dir: &Path, report: &Path, extra: &[&str]) -> std::process::Child {
    spawn_tct(&run_args(p, run_dir, report, CHECKPOINT_EVERY_S, extra))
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

/// Waits until the brain under `run_dir` is in the middle of writing a checkpoint newer than
/// `after`: its temporary file half written, in the pause of [`checkpoint::WRITE_PAUSE_ENV`].
/// Returns that checkpoint's cycle and the temporary file.
fn wait_for_a_paused_brain_write(run_dir: &Path, after: u64, launcher: &mut std::process::Child) -> (u64, PathBuf) {
    let dir = run_dir.join("checkpoints");
    let temp = format!(".{}.tmp-", ProcessKind::TctBrain.name());
    let start = Instant::now();
    loop {
        assert!(launcher.try_wait().expect("try_wait").is_none(), "the launcher ended before the brain's next write");
        assert!(start.elapsed() < Duration::from_secs(120), "the brain wrote no checkpoint after cycle {after}");
        for cycle in checkpoint::cycles(&dir).into_iter().filter(|&c| c > after) {
            let files = std::fs::read_dir(checkpoint::cycle_dir(&dir, cycle)).into_iter().flatten().flatten();
            let half_written = files.map(|e| e.path()).find(|f| {
                f.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.starts_with(&temp))
                    && std::fs::metadata(f).is_ok_and(|m| m.len() > 0)
            });
            if let Some(tmp) = half_written {
                return (cycle, tmp);
            }
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Runs [`RUN`] under `p` until it has completed two checkpoints, then kills its launcher with
/// SIGKILL and waits until the processes, which die with it, are gone.
fn kill_the_launcher_after_two_checkpoints(p: &str, run_dir: &Path, report: &Path) {
    let mut launcher = spawn_run(p, run_dir, report, &[]);
    let first = wait_for_progress(p, run_dir, &[], None, &mut launcher);
    wait_for_progress(p, run_dir, &[], Some(first), &mut launcher);
    signal(launcher.id() as i32, Signal::SIGKILL);
    let _ = launcher.wait();
    let start = Instant::now();
    while !pids_with(&["--prefix", p]).is_empty() {
        assert!(start.elapsed() < Duration::from_secs(20), "orphans of the killed launcher are still running");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Asserts that nothing of the graph under `p` is left: no process, no shared memory.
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
    kill_the_launcher_after_two_checkpoints(&p, &run_dir, &report);
    // Damage the newest complete checkpoint: flip a byte of the brain's state.
    let newest = latest(&run_dir).expect("a complete checkpoint");
    let victim: PathBuf = checkpoint::file(&run_dir.join("checkpoints"), newest, ProcessKind::TctBrain);
    let mut bytes = std::fs::read(&victim).expect("the brain's checkpoint");
    let at = bytes.len() / 2;
    bytes[at] ^= 0x40;
    std::fs::write(&victim, bytes).expect("damaging it");
    let index = read_json(&run_dir.join("run.json"));
    assert_eq!(index["outcome"], Value::Null, "the killed run has no outcome: {index}");
    // The brain, stopped by its launcher's death, saved what it had under the part-trained name
    // (it used to take the trained one's, brain.tctbrain, with nobody left to rename it).
    assert!(run_dir.join("brain.partial.tctbrain").is_file(), "{:?}", std::fs::read_dir(&run_dir).map(|d| d.count()));
    assert!(!run_dir.join("brain.tctbrain").exists());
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
    // Finished: the trained brain, and no stale part-trained one beside it.
    assert!(run_dir.join("brain.tctbrain").is_file() && !run_dir.join("brain.partial.tctbrain").exists());
    // A finished run cannot be resumed again.
    let again = tct_tests::tct(&["launch", "--resume", run_dir.to_str().expect("utf8")]);
    assert_eq!(code(again.status), 1);
    assert!(stderr(&again).contains("nothing to continue"), "{}", stderr(&again));
    // A directory that holds no run is named as such.
    let none = tct_tests::tct(&["launch", "--resume", dir.path().to_str().expect("utf8")]);
    assert_eq!(code(none.status), 1);
    assert!(stderr(&none).contains("not a run directory (it has no run.json"), "{}", stderr(&none));
    assert_nothing_left(&p);
}

/// Every checkpoint of a killed run damaged: `--resume` names each, starts the run over, and
/// sets them aside, so that pruning does not delete the new checkpoints (lower cycles) as older
/// than them while they are written; the run ends with the undisturbed result.
#[test]
fn a_resume_whose_every_checkpoint_is_damaged_starts_over_and_finishes() {
    let dir = tempfile::tempdir().expect("tempdir");
    let want = reference("rec_ref5", dir.path());
    let p = prefix("rec_allbad");
    let (run_dir, report) = (dir.path().join("run"), dir.path().join("r.json"));
    kill_the_launcher_after_two_checkpoints(&p, &run_dir, &report);
    let ck = run_dir.join("checkpoints");
    let mut damaged = 0;
    for cycle in checkpoint::cycles(&ck) {
        for kind in ProcessKind::PIPELINE {
            let f = checkpoint::file(&ck, cycle, kind);
            if f.is_file() {
                let bytes = std::fs::read(&f).expect("a checkpoint file");
                std::fs::write(&f, &bytes[..10]).expect("truncating it");
                damaged += 1;
            }
        }
    }
    assert!(damaged >= 2 * ProcessKind::PIPELINE.len(), "{damaged} files damaged");
    let (got, err) = finished(spawn_tct(&["launch", "--resume", run_dir.to_str().expect("utf8")]), &report);
    assert!(err.contains("truncated") && err.contains("the run starts from its beginning"), "{err}");
    assert!(err.contains("set aside"), "{err}");
    assert_same_result(&got, &want);
    assert_nothing_left(&p);
}

/// The brain killed with SIGKILL halfway through writing a checkpoint (held there by
/// [`checkpoint::WRITE_PAUSE_ENV`]): the half-written file never counts, the graph restarts from
/// the complete checkpoint before it, and the run ends with the undisturbed result.
#[test]
fn a_kill_during_a_checkpoint_write_leaves_the_previous_checkpoint_usable() {
    let dir = tempfile::tempdir().expect("tempdir");
    let want = reference("rec_ref4", dir.path());
    let p = prefix("rec_midwrite");
    let (run_dir, report) = (dir.path().join("run"), dir.path().join("r.json"));
    let args = run_args(&p, &run_dir, &report, SLOW_CHECKPOINT_EVERY_S, &["--restart-delay-ms", "20"]);
    // The launcher's processes inherit its environment.
    let mut launcher = spawn_captured(tct_command().args(&args).env(checkpoint::WRITE_PAUSE_ENV, WRITE_PAUSE_MS));
    let first = wait_for_progress(&p, &run_dir, &[], None, &mut launcher);
    // Its pid first: the kill must come within the write's pause.
    let pid = process_pids(ProcessKind::TctBrain.name(), &p).into_iter().find(|pid| is_running(*pid)).expect("its pid");
    let (interrupted, tmp) = wait_for_a_paused_brain_write(&run_dir, first, &mut launcher);
    signal(pid, Signal::SIGKILL);
    let start = Instant::now();
    while is_running(pid) {
        assert!(start.elapsed() < Duration::from_secs(20), "the brain ({pid}) still runs after SIGKILL");
        std::thread::sleep(Duration::from_millis(5));
    }
    // It died in the write: the half-written temporary file stays, the brain's file of that
    // checkpoint never appeared, and the latest complete checkpoint is an earlier one.
    let ckpt_dir = run_dir.join("checkpoints");
    let brain_file = checkpoint::file(&ckpt_dir, interrupted, ProcessKind::TctBrain);
    assert!(tmp.is_file(), "{} is gone", tmp.display());
    assert!(!brain_file.exists(), "the kill came after the write of {} ended", brain_file.display());
    let previous = latest(&run_dir).expect("a complete checkpoint");
    assert!(previous < interrupted, "the latest complete checkpoint {previous}, the interrupted one {interrupted}");
    let (got, err) = finished(launcher, &report);
    let restarts = got["recovery"]["restarts"].as_array().expect("restarts");
    assert_eq!(restarts.len(), 1, "{restarts:?}\n{err}");
    let r = &restarts[0];
    assert_eq!(r["process"], ProcessKind::TctBrain.name(), "{r}");
    assert_eq!(r["status"], "killed by SIGKILL", "{r}");
    assert_eq!(r["restored_cycle"].as_u64(), Some(previous), "interrupted at {interrupted}: {r}\n{err}");
    assert!(!err.contains("refused"), "an interrupted write left a file that counts: {err}");
    assert_same_result(&got, &want);
    assert_nothing_left(&p);
}
