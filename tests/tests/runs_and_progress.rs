//! What a user sees of a long run whose output goes to a file: periodic progress lines whose
//! counters are the final table's, and a run directory that keeps the report, the brain and the
//! configuration, at the path the run prints; `tct runs` lists it.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;
use tct_tests::{bin, prefix, read_json, wait_with_timeout};

/// `tct ARGS` with stdout and stderr into files of `dir` (not a terminal, as under `nohup` or
/// in CI) and run directories under `dir/runs`; returns (stdout, stderr) once it succeeded.
fn run_to_files(dir: &Path, args: &[&str]) -> (String, String) {
    let out = dir.join("out.txt");
    let err = dir.join("err.txt");
    let child = Command::new(bin("tct"))
        .args(args)
        .env_remove("TCT_NO_SAVE")
        .env("TCT_RUNS_DIR", dir.join("runs"))
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&out).expect("stdout file"))
        .stderr(std::fs::File::create(&err).expect("stderr file"))
        .spawn()
        .expect("spawn tct");
    let status = wait_with_timeout(child, Duration::from_secs(240)).status;
    let (o, e) = (read(&out), read(&err));
    assert!(status.success(), "tct {args:?}: {status}\n{o}\n{e}");
    (o, e)
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The progress lines about training: `[time] training: N/T s simulated (P %), C catches, ...`.
fn training_lines(err: &str) -> Vec<(f64, u64, &str)> {
    err.lines()
        .filter_map(|l| {
            let rest = l.split_once("] training: ")?.1;
            let done: f64 = rest.split('/').next()?.parse().ok()?;
            let catches: u64 = rest.split(", ").nth(1)?.strip_suffix(" catches")?.parse().ok()?;
            Some((done, catches, l))
        })
        .collect()
}

/// The run directory the run printed on stdout's last line: `run kept in DIR/ (...)`.
fn kept_dir(out: &str) -> PathBuf {
    let line = out.lines().rev().find(|l| l.starts_with("run kept in ")).unwrap_or_else(|| panic!("no path in\n{out}"));
    let path = line.trim_start_matches("run kept in ").split("/ (").next().expect("path");
    PathBuf::from(path)
}

/// The training catches of the experiment table's first line (`..., N catches`).
fn table_catches(out: &str) -> u64 {
    let first = out.lines().find(|l| l.contains(" catches")).expect("a table");
    first.rsplit(", ").next().and_then(|t| t.strip_suffix(" catches")).and_then(|n| n.parse().ok()).expect("count")
}

#[test]
fn an_experiment_into_a_file_reports_progress_and_keeps_its_run() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (out, err) = run_to_files(
        dir.path(),
        &["experiment", "--seed", "3", "--train-s", "900", "--eval-trials", "4", "--progress-every-s", "0.2"],
    );
    for phase in [
        "evaluating the untrained brain",
        "training",
        "evaluating the trained brain",
        "evaluating the direction control",
    ] {
        assert!(err.lines().any(|l| l.ends_with(&format!("] {phase}"))), "no phase line {phase:?} in\n{err}");
    }
    let lines = training_lines(&err);
    assert!(lines.len() >= 3, "periodic training lines expected in\n{err}");
    assert!(lines.windows(2).all(|w| w[0].0 <= w[1].0 && w[0].1 <= w[1].1), "progress goes forward:\n{err}");
    let last = lines.last().expect("a line");
    assert!(last.2.contains("900/900 s simulated (100 %)") && last.2.ends_with("; done"), "{}", last.2);
    assert_eq!(last.1, table_catches(&out), "the progress's catches are the table's:\n{err}\n{out}");
    assert!(out.contains("control: the trained brain"), "the table explains the control:\n{out}");

    let run = kept_dir(&out);
    assert!(run.starts_with(dir.path().join("runs")), "{}", run.display());
    let report = read_json(&run.join("report.json"));
    assert_eq!(report["seed"], 3);
    assert_eq!(report["catches_during_training"].as_u64(), Some(table_catches(&out)));
    assert!(std::fs::metadata(run.join("brain.tctbrain")).expect("brain").len() > 100_000);
    // The kept configuration and brain are what `--config` and `--load-brain` take.
    let again = tempfile::tempdir().expect("tempdir");
    let (out2, _) = run_to_files(
        again.path(),
        &[
            "experiment",
            "-q",
            "--no-save",
            "--config",
            run.join("config.toml").to_str().expect("utf8"),
            "--load-brain",
            run.join("brain.tctbrain").to_str().expect("utf8"),
            "--train-s",
            "0",
            "--eval-trials",
            "2",
        ],
    );
    assert!(out2.contains("TCT experiment"), "{out2}");
    assert!(!again.path().join("runs").exists(), "--no-save keeps nothing");

    let listed = tct_tests::tct(&["runs", "--runs-dir", dir.path().join("runs").to_str().expect("utf8")]);
    let table = String::from_utf8_lossy(&listed.stdout);
    let name = run.file_name().expect("name").to_string_lossy().into_owned();
    assert!(
        table.lines().any(|l| l.starts_with(&name) && l.contains("experiment") && l.contains("finished")),
        "{table}"
    );
}

#[test]
fn a_launch_into_a_file_reports_progress_and_keeps_its_run() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = prefix("runsprog");
    let (out, err) = run_to_files(
        dir.path(),
        &[
            "launch",
            "--no-bridge",
            "--prefix",
            &p,
            "--seed",
            "4",
            "--train-s",
            "300",
            "--eval-trials",
            "2",
            "--progress-every-s",
            "0.2",
        ],
    );
    for phase in
        ["starting robot-gateway", "evaluating the untrained brain", "training", "evaluating the trained brain"]
    {
        assert!(err.lines().any(|l| l.ends_with(&format!("] {phase}"))), "no phase line {phase:?} in\n{err}");
    }
    let lines = training_lines(&err);
    let last = lines.last().unwrap_or_else(|| panic!("no training lines in\n{err}"));
    assert!(last.2.contains("300/300 s simulated (100 %)") && last.2.ends_with("; done"), "{}", last.2);
    assert_eq!(last.1, table_catches(&out), "the progress's catches are the table's:\n{err}\n{out}");
    assert!(!err.contains("] train:"), "{err}");

    let run = kept_dir(&out);
    for f in ["report.json", "brain.tctbrain", "config.toml", "run.json", "tct-brain.json", "robot-gateway.json"] {
        assert!(run.join(f).is_file(), "{} has no {f}", run.display());
    }
    let report = read_json(&run.join("report.json"));
    assert_eq!(report["outcome"], "finished");
    assert_eq!(report["seed"], 4);
    assert_eq!(report["catches_during_training"].as_u64(), Some(table_catches(&out)));
    let index = read_json(&run.join("run.json"));
    assert_eq!((index["command"].as_str(), index["outcome"].as_str()), (Some("launch"), Some("finished")));
}

#[test]
fn a_run_that_cannot_start_leaves_no_run_directory() {
    let dir = tempfile::tempdir().expect("tempdir");
    // One refused before anything starts, one whose brain process fails as it starts.
    let bad = dir.path().join("bad.tctbrain");
    std::fs::write(&bad, b"not a brain").expect("write");
    for (brain, says) in [
        ("/nonexistent/brain.tctbrain", "--load-brain /nonexistent/brain.tctbrain: no such file"),
        (bad.to_str().expect("utf8"), "tct-brain exited before it was ready"),
    ] {
        let out = Command::new(bin("tct"))
            .args(["launch", "--no-bridge", "--load-brain", brain, "--prefix", &prefix("runsbad")])
            .env_remove("TCT_NO_SAVE")
            .env("TCT_RUNS_DIR", dir.path().join("runs"))
            .output()
            .expect("spawn tct");
        assert!(!out.status.success());
        assert!(String::from_utf8_lossy(&out.stderr).contains(says), "{}", String::from_utf8_lossy(&out.stderr));
        let left: Vec<_> =
            std::fs::read_dir(dir.path().join("runs")).map(|d| d.flatten().collect()).unwrap_or_default();
        assert!(left.is_empty(), "left behind: {left:?}");
    }
}

/// `tct ARGS` started with stdout and stderr into files of `dir` and run directories under
/// `dir/runs`; once `when` holds of its stderr so far, `sig` is sent. Returns (exit code, stdout,
/// stderr).
fn stop_when(
    dir: &Path,
    args: &[&str],
    when: impl Fn(&str) -> bool,
    sig: nix::sys::signal::Signal,
) -> (i32, String, String) {
    let (out, err) = (dir.join("out.txt"), dir.join("err.txt"));
    let child = Command::new(bin("tct"))
        .args(args)
        .env_remove("TCT_NO_SAVE")
        .env("TCT_RUNS_DIR", dir.join("runs"))
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&out).expect("stdout file"))
        .stderr(std::fs::File::create(&err).expect("stderr file"))
        .spawn()
        .expect("spawn tct");
    let started = std::time::Instant::now();
    while !when(&std::fs::read_to_string(&err).unwrap_or_default()) {
        assert!(started.elapsed() < Duration::from_secs(120), "not yet, after 120 s:\n{}", read(&err));
        std::thread::sleep(Duration::from_millis(20));
    }
    tct_tests::signal(child.id() as i32, sig);
    let status = wait_with_timeout(child, Duration::from_secs(120)).status;
    (tct_tests::code(status), read(&out), read(&err))
}

/// The weights hash of a brain file, from a zero-length experiment that loads it.
fn weights_of(dir: &Path, brain: &Path) -> String {
    let json = dir.join("w.json");
    let o = tct_tests::tct(&[
        "experiment",
        "-q",
        "--no-save",
        "--load-brain",
        brain.to_str().expect("utf8"),
        "--train-s",
        "0",
        "--eval-trials",
        "1",
        "--json",
        json.to_str().expect("utf8"),
    ]);
    assert!(o.status.success(), "{}", tct_tests::stderr(&o));
    read_json(&json)["weights_sha256"].as_str().expect("hash").to_string()
}

#[test]
fn an_experiment_stopped_by_ctrl_c_keeps_what_it_trained_and_says_where() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let (run, json, brain) = (d.join("a"), d.join("a.json"), d.join("a.tctbrain"));
    let p = |x: &Path| x.to_str().expect("utf8").to_string();
    let args = [
        "experiment",
        "--seed",
        "7",
        "--train-s",
        "3000",
        "--eval-trials",
        "2",
        "--progress-every-s",
        "0.2",
        "--run-dir",
        &p(&run),
        "--json",
        &p(&json),
        "--save-brain",
        &p(&brain),
    ];
    // Stopped once it caught the target a few times: the dopamine of a catch is what changes
    // weights.
    let caught = |e: &str| training_lines(e).last().is_some_and(|l| l.1 >= 3);
    let (code, out, err) = stop_when(d, &args, caught, nix::sys::signal::Signal::SIGINT);
    assert_eq!(code, 130, "exit code of an interrupted experiment\n{out}\n{err}");
    let said =
        err.lines().find(|l| l.starts_with("interrupted while training, after ")).unwrap_or_else(|| panic!("{err}"));
    let trained: f64 = said["interrupted while training, after ".len()..]
        .split(' ')
        .next()
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("{said}"));
    assert!(trained > 0.0 && trained < 3000.0, "stopped in its training: {said}");
    assert!(said.contains(&format!("{}/brain.partial.tctbrain", run.display())), "{said}");
    // The cut-short phase does not end "done".
    let last = training_lines(&err).last().map(|l| l.2.to_string()).unwrap_or_default();
    assert!(!last.ends_with("; done"), "{err}");
    let index = read_json(&run.join("run.json"));
    assert_eq!(index["outcome"], "interrupted", "{index}");
    assert!(index["result"].as_str().expect("result").contains("after"), "{index}");
    // No report of an experiment that has none; the part-trained brain is not the --save-brain.
    for absent in [json.clone(), brain.clone(), run.join("report.json"), run.join("brain.tctbrain")] {
        assert!(!absent.exists(), "{} written by an interrupted run", absent.display());
    }
    // The part-trained brain loads, and it is trained: not the fresh brain of its seed.
    let partial = weights_of(d, &run.join("brain.partial.tctbrain"));
    let fresh = d.join("fresh.json");
    let o = tct_tests::tct(&[
        "experiment",
        "-q",
        "--no-save",
        "--seed",
        "7",
        "--train-s",
        "0",
        "--eval-trials",
        "1",
        "--json",
        &p(&fresh),
    ]);
    assert!(o.status.success(), "{}", tct_tests::stderr(&o));
    assert_ne!(
        partial,
        read_json(&fresh)["weights_sha256"].as_str().expect("hash"),
        "the partial brain learned nothing:\n{err}"
    );
    let listed = tct_tests::tct(&["runs", "--runs-dir", d.to_str().expect("utf8")]);
    let table = String::from_utf8_lossy(&listed.stdout);
    assert!(table.lines().any(|l| l.starts_with("a ") && l.contains("interrupted")), "{table}");

    // SIGTERM in an evaluation after the training: the trained brain stays in the run
    // directory, still not copied to --save-brain (the run did not finish).
    let (run, brain) = (d.join("b"), d.join("b.tctbrain"));
    let args = [
        "experiment",
        "--seed",
        "7",
        "--train-s",
        "30",
        "--eval-trials",
        "50",
        "--threads",
        "1",
        "--run-dir",
        &p(&run),
        "--save-brain",
        &p(&brain),
    ];
    let (code, out, err) =
        stop_when(d, &args, |e| e.contains("] evaluating the trained brain"), nix::sys::signal::Signal::SIGTERM);
    assert_eq!(code, 130, "{out}\n{err}");
    assert!(
        err.contains(&format!("the training had ended: the trained brain is {}/brain.tctbrain", run.display())),
        "{err}"
    );
    assert!(run.join("brain.tctbrain").is_file() && !brain.exists() && !run.join("report.json").exists());
    assert_eq!(read_json(&run.join("run.json"))["outcome"], "interrupted");
}

#[test]
fn several_seeds_stopped_by_ctrl_c_keep_the_finished_ones_and_their_table() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let study = d.join("study");
    let args = [
        "experiment",
        "--seeds",
        "4-6",
        "--jobs",
        "1",
        "--train-s",
        "200",
        "--eval-trials",
        "2",
        "--progress-every-s",
        "0.2",
        "--run-dir",
        study.to_str().expect("utf8"),
    ];
    let (code, out, err) = stop_when(d, &args, |e| e.contains("] seed 4: "), nix::sys::signal::Signal::SIGINT);
    assert_eq!(code, 130, "{out}\n{err}");
    // The finished seed's row, in the table on stdout and in the study's summary.
    assert!(out.lines().any(|l| l.starts_with("| 4 |")), "{out}");
    let summary = read(&study.join("summary.md"));
    assert!(summary.lines().any(|l| l.starts_with("| 4 |")) && !summary.contains("| 6 |"), "{summary}");
    assert_eq!(read_json(&study.join("seed4/run.json"))["outcome"], "finished");
    assert!(study.join("seed4/report.json").is_file());
    assert!(err.contains("of 3 seeds finished"), "{err}");
    assert!(err.contains("seed 6: not started") || err.contains("seed 6 interrupted"), "{err}");
    // Every seed that started and did not finish says so in its run directory.
    for s in [5, 6] {
        let index = study.join(format!("seed{s}/run.json"));
        if index.exists() {
            let outcome = read_json(&index)["outcome"].clone();
            assert!(outcome == "interrupted" || outcome == "finished", "seed {s}: {outcome}");
        }
    }
}

/// Runs a short launch (prefix tag `tag`) with `args(gone)`, outputs into the directory `gone`
/// of `dir`, and the environment `env`; removes `gone` once the training started, so that the
/// outputs into it fail at the end. Returns the exit code and the stderr.
fn launch_whose_output_dir_goes(
    dir: &std::path::Path,
    tag: &str,
    args: impl Fn(&std::path::Path) -> Vec<String>,
    env: &[(&str, &std::path::Path)],
) -> (i32, String) {
    let gone = dir.join("gone");
    std::fs::create_dir(&gone).expect("mkdir");
    let err = dir.join("err.txt");
    let child = Command::new(bin("tct"))
        .args(["launch", "--no-bridge", "--prefix", &prefix(tag), "--train-s", "120", "--eval-trials", "2"])
        .args(["--progress-every-s", "0.2"])
        .args(args(&gone))
        .env_remove("TCT_NO_SAVE")
        .envs(env.iter().copied())
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(&err).expect("stderr file"))
        .spawn()
        .expect("spawn tct");
    let started = std::time::Instant::now();
    while !read(&err).contains("] training: ") {
        assert!(started.elapsed() < Duration::from_secs(120), "{}", read(&err));
        std::thread::sleep(Duration::from_millis(20));
    }
    std::fs::remove_dir(&gone).expect("rmdir");
    let status = wait_with_timeout(child, Duration::from_secs(240)).status;
    (tct_tests::code(status), read(&err))
}

/// Runs a launch with `--save-brain` into a directory that is removed once training started, so
/// that the copy at the end fails; `extra` are more arguments, `env` its environment. Returns the
/// exit code, the stderr and the `--report`.
fn launch_whose_brain_copy_fails(
    dir: &std::path::Path,
    extra: &[&str],
    env: &[(&str, &std::path::Path)],
) -> (i32, String, serde_json::Value) {
    let report = dir.join("r.json");
    let args = |gone: &std::path::Path| {
        let brain = gone.join("b.tctbrain").display().to_string();
        let mut a = vec!["--save-brain".to_string(), brain, "--report".to_string(), report.display().to_string()];
        a.extend(extra.iter().map(|x| x.to_string()));
        a
    };
    let (code, e) = launch_whose_output_dir_goes(dir, "runslate", args, env);
    // The run itself finished and its report is written, saying where the brain is instead;
    // the launch exits non-zero.
    assert_eq!(code, 1, "{e}");
    assert!(e.contains("the brain was not saved to --save-brain"), "{e}");
    let r = read_json(&report);
    assert_eq!(r["outcome"], "finished", "{r}");
    assert!(r["brain_save"]["error"].as_str().is_some_and(|m| m.contains("--save-brain")), "{r}");
    (code, e, r)
}

/// A launch that fails after its run (here: the `--save-brain` directory was removed meanwhile,
/// so the copy fails) keeps its run directory with the trained brain, its index saying why; it
/// used to remove the whole directory as if the run had never started, and then to write no
/// report.
#[test]
fn a_launch_that_fails_after_its_run_keeps_its_run_directory() {
    let dir = tempfile::tempdir().expect("tempdir");
    let runs_dir = dir.path().join("runs");
    let (_, e, r) = launch_whose_brain_copy_fails(dir.path(), &[], &[("TCT_RUNS_DIR", &runs_dir)]);
    let runs: Vec<PathBuf> = std::fs::read_dir(&runs_dir).expect("runs").flatten().map(|d| d.path()).collect();
    assert_eq!(runs.len(), 1, "{runs:?}\n{e}");
    let brain = runs[0].join("brain.tctbrain");
    assert!(std::fs::metadata(&brain).expect("the trained brain").len() > 100_000);
    assert_eq!(r["brain_save"]["kept"].as_str(), brain.to_str(), "{r}");
    let index = read_json(&runs[0].join("run.json"));
    assert_eq!(index["outcome"], "failed", "{index}");
    assert!(index["result"].as_str().expect("why").contains("--save-brain"), "{index}");
}

/// The same without a run directory: the brain, trained in a temporary directory that goes at
/// the end, is moved beside it rather than lost.
#[test]
fn a_brain_that_cannot_be_saved_is_kept_without_a_run_directory() {
    let dir = tempfile::tempdir().expect("tempdir");
    let tmp = dir.path().join("tmp");
    std::fs::create_dir(&tmp).expect("mkdir");
    let (_, e, r) = launch_whose_brain_copy_fails(dir.path(), &["--no-save"], &[("TMPDIR", &tmp)]);
    let kept = PathBuf::from(r["brain_save"]["kept"].as_str().unwrap_or_else(|| panic!("kept: {r}\n{e}")));
    assert_eq!(kept.parent(), Some(tmp.as_path()), "{r}");
    assert!(std::fs::metadata(&kept).expect("the trained brain").len() > 100_000, "{e}");
    assert!(e.contains(&kept.display().to_string()), "{e}");
    // Nothing else is left in the temporary directory: the run's own went.
    let left: Vec<PathBuf> = std::fs::read_dir(&tmp).expect("tmp").flatten().map(|d| d.path()).collect();
    assert_eq!(left, vec![kept.clone()], "{e}");
}

/// A `--report` whose directory went during the run: the run directory keeps the report, its
/// index says failed and why (it used to stay "did not end").
#[test]
fn a_report_that_cannot_be_written_leaves_the_run_kept_and_failed() {
    let dir = tempfile::tempdir().expect("tempdir");
    let runs_dir = dir.path().join("runs");
    let report = |gone: &std::path::Path| vec!["--report".to_string(), gone.join("r.json").display().to_string()];
    let (code, e) = launch_whose_output_dir_goes(dir.path(), "repgone", report, &[("TCT_RUNS_DIR", &runs_dir)]);
    assert_eq!(code, 1, "{e}");
    let runs: Vec<PathBuf> = std::fs::read_dir(&runs_dir).expect("runs").flatten().map(|d| d.path()).collect();
    assert_eq!(runs.len(), 1, "{runs:?}\n{e}");
    assert_eq!(read_json(&runs[0].join("report.json"))["outcome"], "finished");
    let index = read_json(&runs[0].join("run.json"));
    assert_eq!(index["outcome"], "failed", "{index}");
    assert!(index["result"].as_str().expect("why").contains("--report"), "{index}");
}
