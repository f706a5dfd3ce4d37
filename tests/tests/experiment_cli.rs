//! `tct experiment` and `tct neuron`, run as the real binary.

use serde_json::Value;
use tct_tests::{read_json, stderr, stdout, tct};

/// Runs `tct experiment -q --json DIR/NAME ARGS…`, which must succeed, and returns the report.
fn experiment(dir: &std::path::Path, name: &str, args: &[&str]) -> (Value, std::process::Output) {
    let json = dir.join(name);
    let mut all = vec!["experiment", "-q", "--json", json.to_str().expect("utf8")];
    all.extend_from_slice(args);
    let out = tct(&all);
    assert!(out.status.success(), "tct {all:?}: {}", stderr(&out));
    (read_json(&json), out)
}

fn weight(v: &Value, key: &str) -> f64 {
    v["weights_mv"][key].as_f64().unwrap_or_else(|| panic!("weights_mv.{key}"))
}

#[test]
fn short_training_pulls_the_same_side_pathways_ahead() {
    let dir = tempfile::tempdir().expect("tempdir");
    let json = dir.path().join("out.json");
    let out = tct(&[
        "experiment",
        "--seed",
        "7",
        "--train-s",
        "600",
        "--eval-trials",
        "4",
        "--json",
        json.to_str().expect("utf8"),
        "-q",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v = read_json(&json);
    // With the default learning rate (1/32) the same-side lead grows steadily, about 0.1 mV per
    // 1000 s early on (seed 7: +0.06 mV right, +0.08 mV left at 600 s); all four start at 1 mV.
    let right = weight(&v, "TCR_R->PY_R") - weight(&v, "TCR_R->PY_L");
    let left = weight(&v, "TCR_L->PY_L") - weight(&v, "TCR_L->PY_R");
    assert!(right > 0.03 && left > 0.03, "same-side lead after 600 s: right sensor {right:+.3} mV, left {left:+.3} mV");
    assert!(v["catches_during_training"].as_u64().expect("catches") > 20);
    // The table is on stdout and names the paper's figures.
    let table = stdout(&out);
    assert!(table.contains("paper") && table.contains("TCR_R->PY_R"), "{table}");
}

#[test]
fn json_has_every_documented_field() {
    let dir = tempfile::tempdir().expect("tempdir");
    let args = ["--seed", "3", "--train-s", "40", "--eval-trials", "3", "--sample-every-s", "5"];
    let (v, _) = experiment(dir.path(), "out.json", &args);
    for key in [
        "seed",
        "train_sim_s",
        "catches_during_training",
        "reduction",
        "p_value",
        "weights_sha256",
        "wall_s",
        "realtime_factor",
    ] {
        assert!(!v[key].is_null(), "missing {key}");
    }
    for cond in ["before", "after", "control"] {
        for key in ["trials", "mean_s", "sd_s", "timeouts"] {
            assert!(!v[cond][key].is_null(), "missing {cond}.{key}");
        }
        assert_eq!(v[cond]["trials"], 3);
    }
    for key in ["TCR_R->PY_R", "TCR_R->PY_L", "TCR_L->PY_R", "TCR_L->PY_L"] {
        weight(&v, key);
    }
    let h = &v["weight_histogram"];
    assert_eq!(h["edges_mv"].as_array().expect("edges").len(), h["counts"].as_array().expect("counts").len() + 1);
    let samples = v["series"]["samples"].as_array().expect("samples");
    assert_eq!(samples.len(), 8, "40 s sampled every 5 s");
    for key in ["t_s", "weights_mv", "rates_hz", "dopamine", "catches"] {
        assert!(!samples[0][key].is_null(), "sample misses {key}");
    }
    let reduction = v["reduction"].as_f64().expect("reduction");
    let (b, a) = (v["before"]["mean_s"].as_f64().expect("b"), v["after"]["mean_s"].as_f64().expect("a"));
    assert!((reduction - (1.0 - a / b)).abs() < 1e-9);
    assert_eq!(v["train_sim_s"], 40.0);
}

#[test]
fn same_seed_same_weights() {
    let dir = tempfile::tempdir().expect("tempdir");
    let run = |name: &str, seed: &str, threads: &str| {
        experiment(dir.path(), name, &["--seed", seed, "--train-s", "30", "--eval-trials", "2", "--threads", threads]).0
    };
    let (a, b, c) = (run("a.json", "11", "1"), run("b.json", "11", "2"), run("c.json", "11", "1"));
    assert_eq!(a["weights_sha256"], b["weights_sha256"]);
    assert_eq!(a["weights_sha256"], c["weights_sha256"]);
    assert_eq!(a["before"]["times_s"], b["before"]["times_s"], "evaluation does not depend on threads");
    assert_ne!(a["weights_sha256"], run("d.json", "12", "1")["weights_sha256"]);
}

#[test]
fn a_saved_brain_loads_and_damaged_files_are_clear_errors() {
    let dir = tempfile::tempdir().expect("tempdir");
    let brain = dir.path().join("b.brain");
    let b = brain.to_str().expect("utf8");
    let (saved, _) =
        experiment(dir.path(), "1.json", &["--seed", "5", "--train-s", "20", "--eval-trials", "2", "--save-brain", b]);
    // Loading without training evaluates the very weights that were saved.
    let (loaded, _) =
        experiment(dir.path(), "2.json", &["--seed", "5", "--train-s", "0", "--eval-trials", "2", "--load-brain", b]);
    assert_eq!(saved["weights_sha256"], loaded["weights_sha256"]);
    assert_eq!(saved["after"]["times_s"], loaded["before"]["times_s"], "the loaded brain behaves as the saved one");

    let bytes = std::fs::read(&brain).expect("brain file");
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("truncated", bytes[..bytes.len() / 3].to_vec(), "truncated"),
        (
            "corrupted",
            {
                let mut x = bytes.clone();
                x[bytes.len() / 2] ^= 0xff;
                x
            },
            "checksum",
        ),
        (
            "version",
            {
                let mut x = bytes.clone();
                x[8] = 77;
                x
            },
            "version 77",
        ),
        ("garbage", b"definitely not a brain".to_vec(), "not a TCT brain file"),
        ("empty", Vec::new(), "truncated"),
    ];
    for (name, content, needle) in cases {
        let path = dir.path().join(name);
        std::fs::write(&path, content).expect("write");
        let out = tct(&[
            "experiment",
            "--train-s",
            "0",
            "--eval-trials",
            "1",
            "--load-brain",
            path.to_str().expect("utf8"),
            "-q",
        ]);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(1), "{name}: exit {:?}, {err}", out.status);
        assert!(err.contains(needle) && err.contains(name), "{name}: {err:?} should name the file and {needle:?}");
        assert!(!err.contains("panicked"), "{name}: {err}");
    }
    let out = tct(&["experiment", "--load-brain", dir.path().join("missing").to_str().expect("utf8"), "-q"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains("missing"));
}

#[test]
fn outputs_that_cannot_be_written_fail_before_training() {
    let out = tct(&["experiment", "--json", "/nonexistent-dir/x.json"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains("does not exist"), "{}", stderr(&out));
    let out = tct(&["experiment", "--eval-trials", "0"]);
    assert_eq!(out.status.code(), Some(1));
    let out = tct(&["experiment", "--train-s", "-5"]);
    assert_ne!(out.status.code(), Some(0));
    // Bounds that used to pass: a count that allocates without bound, a training that ends
    // at once, a sampling period past any run.
    for (args, says) in [
        (vec!["--eval-trials", "100000000000"], "--eval-trials must be in [1, 100000]"),
        (vec!["--until-catches", "0"], "--until-catches must be at least 1"),
        (vec!["--sample-every-s", "inf"], "--sample-every-s must be in"),
    ] {
        let out = tct(&[&["experiment", "-q"][..], &args].concat());
        assert_eq!(out.status.code(), Some(1), "{args:?}: {}", stderr(&out));
        assert!(stderr(&out).contains(says), "{args:?}: {}", stderr(&out));
    }
}

/// Two outputs that are one file, or an output that is an input, are refused before anything
/// runs, and the input is left as it was (`--json` the `--load-brain` file replaced the brain).
#[test]
fn an_output_that_is_another_or_an_input_is_refused() {
    let dir = tempfile::tempdir().expect("tempdir");
    let brain = dir.path().join("in.tctbrain");
    std::fs::write(&brain, b"a brain, as far as this test goes").expect("write");
    let b = brain.to_str().expect("utf8");
    let same = dir.path().join("same.out");
    let s = same.to_str().expect("utf8");
    // The same file under another spelling is the same file.
    let dotted = format!("{}/./in.tctbrain", dir.path().display());
    for (args, says) in [
        (vec!["--load-brain", b, "--json", &dotted], "is the --load-brain file"),
        (vec!["--json", s, "--save-brain", s], "are the same file"),
        (vec!["--json", s, "--record", s], "are the same file"),
        (vec!["--seeds", "1-2", "--json", "x{seed}", "--save-brain", "x{seed}"], "are the same file"),
    ] {
        let out =
            tct(&[&["experiment", "-q", "--no-save", "--train-s", "1", "--eval-trials", "1"][..], &args].concat());
        assert_eq!(out.status.code(), Some(1), "{args:?}: {}", stderr(&out));
        assert!(stderr(&out).contains(says), "{args:?}: {}", stderr(&out));
    }
    assert_eq!(std::fs::read(&brain).expect("brain"), b"a brain, as far as this test goes");
    assert!(!same.exists());
    let out =
        tct(&["launch", "--no-bridge", "--prefix", &tct_tests::prefix("sameio"), "--report", s, "--save-brain", s]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(stderr(&out).contains("are the same file"), "{}", stderr(&out));
}

/// A closed stdout (`tct experiment ... | head`) costs the printing only: the run's outputs
/// are written and it exits 0 (it used to panic on the first line of its table, before them).
/// The same with stderr closed too (`2>&1 | head`), where the progress lines go: it used to
/// panic at the first one after the pipe went, leaving its run directory marked as never ended.
#[test]
fn a_closed_stdout_or_stderr_loses_nothing() {
    for close_stderr in [false, true] {
        let dir = tempfile::tempdir().expect("tempdir");
        let (json, run) = (dir.path().join("r.json"), dir.path().join("run"));
        let mut cmd = tct_tests::tct_command();
        cmd.args(["experiment", "--train-s", "2", "--eval-trials", "1"]).args([
            "--json",
            json.to_str().expect("utf8"),
            "--run-dir",
            run.to_str().expect("utf8"),
        ]);
        if !close_stderr {
            cmd.arg("-q");
        }
        let mut child = cmd
            .stdin(std::process::Stdio::null())
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .expect("spawn tct");
        drop(child.stdout.take());
        if close_stderr {
            drop(child.stderr.take());
        }
        let out = child.wait_with_output().expect("wait");
        assert_eq!(out.status.code(), Some(0), "stderr closed {close_stderr}: {}", stderr(&out));
        assert_eq!(read_json(&json)["seed"], 1);
        assert_eq!(read_json(&run.join("run.json"))["outcome"], "finished", "stderr closed {close_stderr}");
    }
}

#[test]
fn config_round_trips_through_print_config() {
    let dir = tempfile::tempdir().expect("tempdir");
    for regime in ["paper", "tuned", "tuned-constant", "tuned-fast"] {
        let out = tct(&["experiment", "--regime", regime, "--print-config"]);
        assert!(out.status.success());
        let path = dir.path().join(format!("{regime}.toml"));
        std::fs::write(&path, stdout(&out)).expect("write");
        let again = tct(&["experiment", "--config", path.to_str().expect("utf8"), "--print-config"]);
        assert!(again.status.success(), "{}", stderr(&again));
        assert_eq!(stdout(&out), stdout(&again));
    }
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, stdout(&tct(&["experiment", "--print-config"])).replace("a_minus = 0.8", "a_minus = -3.0"))
        .expect("write");
    let out = tct(&["experiment", "--config", bad.to_str().expect("utf8")]);
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains("a_minus"), "{}", stderr(&out));
    // Each value out of range is named, with what it must be (these were taken: an infinite
    // reward, a negative tonic level; or refused with the whole section printed).
    let good = stdout(&tct(&["experiment", "--print-config"]));
    for (from, to, says) in [
        ("gamma = 625.0", "gamma = inf", "[dopamine] gamma must be a finite number >= 0, got inf"),
        ("max_release = 2.0", "max_release = 1e39", "[dopamine] max_release must be a finite number >= 0, got inf"),
        ("tonic_dopamine = 0.0", "tonic_dopamine = -0.5", "tonic_dopamine must be a finite number >= 0, got -0.5"),
        (
            "max_speed_cm_s = 20.0",
            "max_speed_cm_s = -3.0",
            "[motor] max_speed_cm_s must be a finite number >= 0, got -3",
        ),
        ("k_in = 2000.0", "k_in = nan", "[sensor] k_in must be a finite number >= 0, got NaN"),
        (
            "track_cm = 100.0",
            "track_cm = 3.0",
            "[world] track_cm must be a finite number above twice min_distance_cm (4)",
        ),
        ("sd = 3.0", "sd = inf", "babbling sd must be a finite number >= 0, got inf"),
    ] {
        assert!(good.contains(from), "{from}");
        std::fs::write(&bad, good.replace(from, to)).expect("write");
        let out = tct(&["experiment", "--config", bad.to_str().expect("utf8"), "--train-s", "1"]);
        assert_eq!(out.status.code(), Some(1), "{to}: {}", stderr(&out));
        assert!(stderr(&out).contains(says), "{to}: {}", stderr(&out));
        assert!(!stderr(&out).contains("Config {"), "{to}: no dump of the section: {}", stderr(&out));
    }
}

#[test]
fn neuron_prints_spike_times_of_the_classic_types() {
    let times = |ty: &str| -> Vec<f64> {
        let out = tct(&["neuron", "--type", ty, "--current", "10", "--ms", "500"]);
        assert!(out.status.success(), "{}", stderr(&out));
        stdout(&out).lines().map(|l| l.parse().expect("a time per line")).collect()
    };
    let (rs, fs, ib) = (times("RS"), times("fs"), times("IB"));
    assert!(rs.len() > 5 && fs.len() > 3 * rs.len());
    assert!(rs.windows(2).all(|w| w[1] > w[0]) && rs.iter().all(|&t| t > 0.0 && t <= 500.0));
    // IB opens with a burst: its first interval is far shorter than its last.
    assert!(ib[1] - ib[0] < 0.3 * (ib[ib.len() - 1] - ib[ib.len() - 2]));
    let out = tct(&["neuron", "--type", "XYZ"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains("unknown neuron type"));
    assert!(tct(&["neuron", "--type", "RS", "--current", "0"]).stdout.is_empty());
    // A reset at or above the peak fires at every step: refused, not printed as spike times.
    let out = tct(&["neuron", "--c", "30"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains("the reset must lie below the 30 mV spike peak"), "{}", stderr(&out));
}

/// `tct table5` refuses a target distance that measures nothing (the robot already at it, or
/// beyond the sensors), before it starts an emulator or a pipeline.
#[test]
fn table5_refuses_a_distance_the_robot_starts_at_or_never_senses() {
    // (80: at the range itself the gateway reads nothing; 100 with a longer-range emulator: the
    // gateway's range is still 80 cm.)
    for (d, range) in [("0", "80"), ("500", "80"), ("20,nan", "80"), ("80", "80"), ("100", "120")] {
        let out = tct(&["table5", "--load-brain", "no-such.tctbrain", "--distances", d, "--range-cm", range]);
        assert_eq!(out.status.code(), Some(1), "{d}: {}", stderr(&out));
        assert!(stderr(&out).contains("each must be beyond the target radius"), "{d}: {}", stderr(&out));
    }
    let out = tct(&["table5", "--load-brain", "no-such.tctbrain", "--distances", "20"]);
    assert!(stderr(&out).contains("no-such.tctbrain: no such file"), "{}", stderr(&out));
}

#[test]
fn help_is_there_for_every_command() {
    for args in [&["--help"][..], &["experiment", "--help"], &["neuron", "--help"]] {
        let out = tct(args);
        assert!(out.status.success());
        assert!(stdout(&out).contains("Usage"));
    }
    // A mistyped command line exits 64, not 2 (a degraded launch's code), and says what is wrong.
    for args in [
        &["launch", "--no-such-option"][..],
        &["experiment", "--seed", "x"],
        &["no-such-command"],
        // Values past their bounds: a pre-wake longer than a cycle, a restart delay past its cap.
        &["launch", "--prewake-us", "16001"],
        &["launch", "--restart-delay-ms", "5001"],
        // A prefix that another's file names could start with.
        &["launch", "--prefix", "rvC"],
        &["table5", "--prefix", "a/b_"],
        // A robot id that is not one zenoh key chunk (the bridge used to refuse it after the
        // other processes had started).
        &["launch", "--robot-id", "a/*", "--train-s", "1"],
        &["monitor", "--robot", "x y", "--once"],
    ] {
        let out = tct(args);
        assert_eq!(out.status.code(), Some(64), "tct {args:?}: {}", stderr(&out));
        assert!(stderr(&out).contains("error:") && stdout(&out).is_empty(), "{}", stderr(&out));
    }
    assert_eq!(tct(&["--version"]).status.code(), Some(0));
    // A robot address without a port, or that does not resolve, is refused before any process
    // starts (the gateway used to find it once the rest of the graph was up).
    for robot in ["127.0.0.1", "no-such-host.invalid:7878"] {
        let p = tct_tests::prefix("badrobot");
        let args = ["launch", "--no-bridge", "--no-save", "--prefix", &p, "--gateway", "hardware", "--clock", "wall"];
        let out = tct(&[&args[..], &["--untrained-brain", "--duration-s", "5", "--robot", robot]].concat());
        assert_eq!(out.status.code(), Some(1), "{robot}: {}", stderr(&out));
        assert!(stderr(&out).contains(&format!("--robot {robot}: ")), "{robot}: {}", stderr(&out));
        assert!(!stderr(&out).contains("starting"), "a process started: {}", stderr(&out));
        assert!(tct_tests::shm_files(&p).is_empty());
    }
}

#[test]
fn several_seeds_in_one_process_equal_the_same_seeds_run_alone() {
    let dir = tempfile::tempdir().expect("tempdir");
    let runs = dir.path().join("runs");
    let template = dir.path().join("seed{seed}.json");
    let short = ["--train-s", "30", "--eval-trials", "2"];
    let mut args =
        vec!["experiment", "-q", "--seeds", "11,5", "--jobs", "2", "--run-dir", runs.to_str().expect("utf8")];
    args.extend(["--json", template.to_str().expect("utf8")]);
    args.extend(short);
    let out = tct(&args);
    assert!(out.status.success(), "{}", stderr(&out));
    // Each seed as its own process, one evaluation thread (--seeds gave each one of two cores, or
    // one): the thread count must not matter, nor the other seed running beside it.
    for seed in ["5", "11"] {
        let mut alone = vec!["--seed", seed, "--threads", "2", "--no-save"];
        alone.extend(short);
        let (single, _) = experiment(dir.path(), &format!("alone{seed}.json"), &alone);
        let many = read_json(&dir.path().join(format!("seed{seed}.json")));
        for key in ["weights_sha256", "reduction", "p_value", "catches_during_training"] {
            assert_eq!(many[key], single[key], "seed {seed}: {key}");
        }
        let kept = read_json(&runs.join(format!("seed{seed}")).join("report.json"));
        assert_eq!(kept["weights_sha256"], single["weights_sha256"], "seed {seed}: the run directory's report");
    }
    // The summary table, seeds in the order given, on stdout and in the run directory.
    let table = stdout(&out);
    let rows: Vec<&str> = table.lines().filter(|l| l.starts_with("| 11 ") || l.starts_with("| 5 ")).collect();
    assert_eq!(rows.len(), 2, "{table}");
    assert!(rows[0].starts_with("| 11 "), "{table}");
    assert!(table.contains("2 runs: mean reduction"), "{table}");
    let kept = std::fs::read_to_string(runs.join("summary.md")).expect("summary.md");
    assert!(table.starts_with(&kept), "{kept}\n---\n{table}");
}

#[test]
fn several_seeds_refuse_bad_lists_and_shared_outputs_before_training() {
    let dir = tempfile::tempdir().expect("tempdir");
    let one = dir.path().join("out.json");
    let cases: [(&[&str], &str); 5] = [
        (&["--seeds", "5-3"], "3-5"),
        (&["--seeds", "1,x"], "not a seed"),
        (&["--seeds", "1-3,2"], "named twice"),
        (&["--seeds", "1-2", "--json", one.to_str().expect("utf8")], "{seed}"),
        (&["--seeds", "1-2", "--seed", "4"], "cannot be used with"),
    ];
    for (args, says) in cases {
        let mut all = vec!["experiment", "-q", "--no-save", "--train-s", "1"];
        all.extend_from_slice(args);
        let out = tct(&all);
        assert!(!out.status.success(), "{all:?} accepted");
        assert!(stderr(&out).contains(says), "{all:?}: {}", stderr(&out));
    }
    assert!(!one.exists());
    let out = tct(&["experiment", "--jobs", "2", "--no-save"]);
    assert!(!out.status.success() && stderr(&out).contains("--seeds"), "{}", stderr(&out));
    // More seeds at once than cores: it runs, and says what that costs.
    let n = std::thread::available_parallelism().map_or(1, |n| n.get()) + 1;
    let (seeds, jobs) = (format!("1-{n}"), n.to_string());
    let out =
        tct(&["experiment", "--no-save", "--train-s", "1", "--eval-trials", "1", "--seeds", &seeds, "--jobs", &jobs]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        stderr(&out).contains(&format!("--jobs {n} runs more seeds at once than this machine has cores")),
        "{}",
        stderr(&out)
    );
}

/// A study directory grown by a second `--seeds` run: its summary.md holds the seeds of both
/// (it used to hold the last run's only), and a run of another experiment into it keeps its own
/// table, with a warning.
#[test]
fn a_study_directory_summarises_every_finished_seed_of_one_experiment() {
    let dir = tempfile::tempdir().expect("tempdir");
    let study = dir.path().join("study");
    let s = study.to_str().expect("utf8");
    let run = |seeds: &str, extra: &[&str]| {
        let out = tct(&[
            &["experiment", "-q", "--seeds", seeds, "--train-s", "2", "--eval-trials", "2", "--run-dir", s][..],
            extra,
        ]
        .concat());
        assert!(out.status.success(), "{}", stderr(&out));
        (std::fs::read_to_string(study.join("summary.md")).expect("summary.md"), stderr(&out))
    };
    let rows = |t: &str| t.lines().filter(|l| l.starts_with("| ") && !l.starts_with("| seed")).count();
    let (first, _) = run("1", &[]);
    assert_eq!(rows(&first), 1, "{first}");
    let (both, err) = run("2", &[]);
    assert_eq!(rows(&both), 2, "{both}");
    assert!(both.contains("\n| 1 | ") && both.contains("\n| 2 | "), "{both}");
    assert!(err.contains("holds 2 seeds"), "{err}");
    let (other, err) = run("3", &["--regime", "paper"]);
    assert_eq!(rows(&other), 1, "{other}");
    assert!(err.contains("holds this run's seeds only"), "{err}");
}
