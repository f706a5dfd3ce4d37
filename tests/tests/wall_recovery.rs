//! Surviving crashes on the wall clock (issue 14): a process killed with SIGKILL restarts alone
//! into the running graph while the gateway holds the robot stopped, and the run goes on. With
//! the robot emulator over real TCP, and with the simulated robot. Every test has its own
//! iceoryx2 prefix and its own port. Timings are printed, never asserted (the recovery times
//! are `launch/recovery_bench.sh`'s to measure).

use nix::sys::signal::Signal;
use serde_json::Value;
use std::path::Path;
use std::time::{Duration, Instant};
use tct_tests::{
    Emulator as Emu, Watched, code, hardware_launch, prefix, process_pids, read_json, shm_files, signal,
    spawn_captured, spawn_tct, stderr, tct_command, wait_for_checkpoint, wait_with_timeout, watched_args,
};

const LIMIT: Duration = Duration::from_secs(120);

/// ms since the Unix epoch.
fn unix_ms() -> f64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).expect("clock").as_secs_f64() * 1e3
}

/// The emulator's logged events `(unix_ms, what)`.
fn events(log: &Path) -> Vec<(f64, String)> {
    std::fs::read_to_string(log)
        .unwrap_or_default()
        .lines()
        .filter_map(|l| serde_json::from_str::<Value>(l).ok())
        .map(|e| (e["unix_ms"].as_f64().expect("unix_ms"), e["what"].as_str().expect("what").to_string()))
        .collect()
}

/// The only pid of `name` under prefix `p`, waiting up to 10 s for it to be a different one
/// than `not` (a restarted process).
fn pid_of(name: &str, p: &str, not: Option<i32>) -> i32 {
    let start = Instant::now();
    loop {
        let pids = process_pids(name, p);
        if pids.len() == 1 && Some(pids[0]) != not {
            return pids[0];
        }
        assert!(start.elapsed() < Duration::from_secs(10), "{name}: {pids:?} (not {not:?})");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// A 10 s hardware run driving the emulator at `addr`, a checkpoint every `every` simulated
/// seconds, its run directory `run`, its report `report`, with the environment `env` besides;
/// `watched`: without `-q`, for a [`Watched`].
fn hardware_run(
    p: &str,
    addr: &str,
    (run, report): (&Path, &Path),
    every: &str,
    env: &[(&str, &str)],
    watched: bool,
) -> std::process::Child {
    let run = run.to_str().expect("utf8");
    let args = hardware_launch(p, addr, "10", report, &["--checkpoint-every-s", every, "--run-dir", run]);
    let args = if watched { watched_args(&args) } else { args };
    spawn_captured(tct_command().envs(env.iter().copied()).args(args))
}

/// A hardware run under way (connected) against a fresh emulator that logs its events to a file.
struct Driving {
    dir: tempfile::TempDir,
    p: String,
    log: std::path::PathBuf,
    emu: Emu,
    launcher: std::process::Child,
}

impl Driving {
    /// Starts the emulator and the run under a prefix made from `tag`, and waits until the
    /// gateway has connected, the run has begun (with checkpoints: the gateway's checkpoint after
    /// its first cycle is on disk; it connects before the rest of the graph is up, which on a
    /// busy machine takes seconds) and `settle` more has passed.
    fn start(tag: &str, settle: Duration) -> Driving {
        Driving::checkpointing(tag, settle, "1")
    }

    /// The same with a checkpoint every `every` simulated seconds.
    fn checkpointing(tag: &str, settle: Duration, every: &str) -> Driving {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = prefix(tag);
        let log = dir.path().join("emu.jsonl");
        let emu = Emu::start("127.0.0.1:0", &["--log", log.to_str().expect("utf8")]);
        let run = dir.path().join("run");
        let launcher = hardware_run(&p, &emu.addr, (&run, &dir.path().join("r.json")), every, &[], false);
        emu.wait_for("host connected", Duration::from_secs(30));
        if every != "0" {
            let start = Instant::now();
            wait_for_checkpoint(&run, "robot-gateway", 0);
            eprintln!("the run began {:?} after the gateway connected", start.elapsed());
        }
        std::thread::sleep(settle);
        Driving { dir, p, log, emu, launcher }
    }

    /// Waits for the launcher: exit 0 and the report, which says the run finished; what is
    /// left to look at (the directory holds the emulator's log).
    fn finished(self) -> (Value, Emu, String, tempfile::TempDir) {
        let out = wait_with_timeout(self.launcher, LIMIT);
        assert_eq!(code(out.status), 0, "{}", stderr(&out));
        let r = read_json(&self.dir.path().join("r.json"));
        assert_eq!(r["outcome"], "finished", "{r}");
        (r, self.emu, self.p, self.dir)
    }
}

fn restarts(r: &Value) -> &Vec<Value> {
    r["recovery"]["restarts"].as_array().expect("restarts")
}

/// The brain killed during a hardware run: the robot link stops the robot within its quiet
/// period, the brain restarts alone (the gateway and its connection to the robot stay), the
/// robot is driven again, and the run ends as finished with the outage in its report.
#[test]
fn a_killed_brain_restarts_alone_and_the_robot_is_driven_again() {
    let d = Driving::start("wallhw", Duration::from_millis(2000));
    let gateway = pid_of("robot-gateway", &d.p, None);
    let brain = pid_of("tct-brain", &d.p, None);
    let stops = d.emu.count("motors stopped: host");
    let killed = unix_ms();
    signal(brain, Signal::SIGKILL);
    d.emu.wait_for_nth("motors stopped: host", stops + 1, Duration::from_secs(5));
    d.emu.wait_for("motors driven again: host", Duration::from_secs(15));
    let again = pid_of("tct-brain", &d.p, Some(brain));
    assert_eq!(pid_of("robot-gateway", &d.p, None), gateway, "the gateway was not restarted");
    let log = d.log.clone();
    let (r, emu, p, _dir) = d.finished();
    let rs = restarts(&r);
    assert_eq!(rs.len(), 1, "{rs:?}");
    assert_eq!(rs[0]["process"], "tct-brain");
    assert_eq!(rs[0]["restarted"], "process");
    assert_eq!(rs[0]["status"], "killed by SIGKILL");
    // The gateway saw the outage: cycles in a row with no command, at least the restart delay
    // long (200 ms: 12 cycles).
    let outages = r["recovery"]["outages"].as_array().expect("outages");
    assert!(outages.iter().any(|o| o["cycles"].as_u64().is_some_and(|c| c >= 12)), "{outages:?}");
    assert!(r["link"]["safety_stops"].as_u64().is_some_and(|n| n >= 1), "{r}");
    assert!(r["link"]["connects"].as_u64() == Some(1), "{r}");
    let ev = events(&log);
    let at = |what: &str| ev.iter().find(|(t, w)| *t >= killed && w == what).map(|(t, _)| t - killed);
    eprintln!(
        "brain {brain} killed; stop reached the robot after {:?} ms, driven again after {:?} ms (new brain {again}); \
         launcher's recovery {} ms; outages {outages:?}",
        at("motors stopped: host"),
        at("motors driven again: host"),
        rs[0]["recovery_ms"]
    );
    emu.wait_for("host disconnected", Duration::from_secs(5));
    emu.stop();
    assert!(shm_files(&p).is_empty(), "{:?}", shm_files(&p));
}

/// The gateway killed during a hardware run: the robot stops (its connection is gone), the
/// gateway restarts alone from its checkpoint, connects again and drives the robot, and the run
/// keeps its length: the cycle numbers went on as if the clock had not stopped.
#[test]
fn a_killed_gateway_reconnects_and_the_run_keeps_its_length() {
    let d = Driving::start("wallgw", Duration::from_millis(3000));
    let brain = pid_of("tct-brain", &d.p, None);
    let gateway = pid_of("robot-gateway", &d.p, None);
    signal(gateway, Signal::SIGKILL);
    d.emu.wait_for("host disconnected: motors stopped", Duration::from_secs(5));
    d.emu.wait_for_nth("host connected", 2, Duration::from_secs(15));
    d.emu.wait_for("motors driven again: host", Duration::from_secs(15));
    assert_ne!(pid_of("robot-gateway", &d.p, Some(gateway)), gateway);
    assert_eq!(pid_of("tct-brain", &d.p, None), brain, "the brain was not restarted");
    let (r, emu, p, _dir) = d.finished();
    let rs = restarts(&r);
    assert_eq!(rs.len(), 1, "{rs:?}");
    assert_eq!(rs[0]["process"], "robot-gateway");
    assert!(rs[0]["restored_cycle"].as_u64().is_some_and(|c| c > 1), "{rs:?}");
    // 10 s of 16 ms cycles, counted across the restart.
    assert_eq!(r["run_cycles"].as_u64(), Some(625), "{r}");
    eprintln!("gateway restarted in {} ms", rs[0]["recovery_ms"]);
    emu.stop();
    assert!(shm_files(&p).is_empty(), "{:?}", shm_files(&p));
}

/// The gateway killed before its first periodic checkpoint (one a minute, the default): it
/// restarts from the checkpoint it wrote after its first cycle, into the run's time, so the
/// robot is not driven for the whole run again (it was, from the start of the run).
#[test]
fn a_gateway_killed_before_its_first_periodic_checkpoint_goes_on_with_the_run() {
    let d = Driving::checkpointing("wallgw1", Duration::from_millis(4000), "60");
    let gateway = pid_of("robot-gateway", &d.p, None);
    signal(gateway, Signal::SIGKILL);
    d.emu.wait_for_nth("host connected", 2, Duration::from_secs(15));
    let log = d.log.clone();
    let (r, emu, p, _dir) = d.finished();
    emu.wait_for_nth("host disconnected", 2, Duration::from_secs(5));
    // The new gateway drove the robot for the rest of the 10 s run (about 6 s after a kill 4 s
    // in), not for 10 s more: a bound on what happened, with seconds of margin, not a speed.
    let ev = events(&log);
    let second = ev.iter().filter(|(_, w)| w.starts_with("host connected")).nth(1).expect("a second connection").0;
    let end = ev.iter().rfind(|(_, w)| w.starts_with("host disconnected")).expect("the end").0;
    eprintln!("the restarted gateway was connected for {:.0} ms", end - second);
    let rs = restarts(&r);
    assert_eq!(rs.len(), 1, "{rs:?}");
    assert_eq!(rs[0]["process"], "robot-gateway");
    assert_eq!(rs[0]["restored_cycle"].as_u64(), Some(2), "{rs:?}");
    assert!(end - second < 9000.0, "the restarted gateway drove the robot for {} ms", end - second);
    assert_eq!(r["run_cycles"].as_u64(), Some(625), "{r}");
    emu.stop();
    assert!(shm_files(&p).is_empty(), "{:?}", shm_files(&p));
}

/// The gateway killed after the run began but before its checkpoint after the first cycle is
/// on disk (the test hook holds every checkpoint write for 30 s, as a stalled disk would): a new
/// gateway would start the run over and drive the robot for its whole length again, so it is
/// not restarted; the run fails and says why.
#[test]
fn a_gateway_killed_before_any_checkpoint_of_its_own_is_on_disk_is_not_restarted() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = prefix("wallgw2");
    let emu = Emu::start("127.0.0.1:0", &[]);
    let run = dir.path().join("run");
    let pause = [("TCT_TEST_CHECKPOINT_WRITE_PAUSE_MS", "30000")];
    let mut launcher = hardware_run(&p, &emu.addr, (&run, &dir.path().join("r.json")), "60", &pause, true);
    let w = Watched::new(&mut launcher);
    // The launcher has the gateway's statistics of a second of the run, and the gateway's
    // write of its checkpoint after the first cycle is under way (its temporary file is there;
    // the writer thread may start late on a busy machine) and held (the file is not).
    w.wait_for_sim_s(1.0);
    let first = run.join("checkpoints/cycle-000000000002");
    let listing = || -> Vec<String> {
        std::fs::read_dir(&first)
            .into_iter()
            .flatten()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect()
    };
    let start = Instant::now();
    while !listing().iter().any(|f| f.starts_with(".robot-gateway.tmp-")) {
        assert!(start.elapsed() < Duration::from_secs(20), "no write of the gateway under way: {:?}", listing());
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(!first.join("robot-gateway.ckpt").exists(), "the write was not held: {:?}", listing());
    signal(pid_of("robot-gateway", &p, None), Signal::SIGKILL);
    let out = w.wait(launcher, LIMIT);
    let err = stderr(&out);
    assert_eq!(code(out.status), 1, "{err}");
    assert!(err.contains("robot-gateway stopped unexpectedly (killed by SIGKILL); not restarted"), "{err}");
    assert!(err.contains("no checkpoint of its own on disk"), "{err}");
    emu.wait_for("host disconnected", Duration::from_secs(5));
    assert_eq!(emu.count("host connected"), 1, "{:?}", emu.lines());
    emu.stop();
    assert!(shm_files(&p).is_empty(), "{:?}", shm_files(&p));
}

/// Without checkpoints a dead hardware gateway would start the run over: it is not restarted,
/// the run fails and says why.
#[test]
fn a_hardware_gateway_without_checkpoints_is_not_restarted() {
    let d = Driving::checkpointing("wallgw0", Duration::from_millis(1000), "0");
    signal(pid_of("robot-gateway", &d.p, None), Signal::SIGKILL);
    d.emu.wait_for("host disconnected: motors stopped", Duration::from_secs(5));
    let out = wait_with_timeout(d.launcher, LIMIT);
    assert_eq!(code(out.status), 1, "{}", stderr(&out));
    let err = stderr(&out);
    assert!(err.contains("robot-gateway stopped unexpectedly"), "{err}");
    assert!(err.contains("not restarted: checkpoints are off"), "{err}");
    assert_eq!(d.emu.count("host connected"), 1, "{err}");
    d.emu.stop();
    assert!(shm_files(&d.p).is_empty(), "{:?}", shm_files(&d.p));
}

/// Each of the five stages killed in turn during a wall-clock training with the simulated
/// robot: each restarts alone (from its own checkpoint), the others run on, and the training
/// ends as finished after its whole simulated time.
#[test]
fn each_stage_killed_on_the_wall_clock_restarts_alone() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = prefix("wallsim");
    let report = dir.path().join("r.json");
    let run = dir.path().join("run");
    let launcher = spawn_tct(&[
        "launch",
        "--no-bridge",
        "--clock",
        "wall",
        "--train-s",
        "20",
        "--checkpoint-every-s",
        "1",
        "--max-restarts",
        "1",
        "--prefix",
        &p,
        "-q",
        "--run-dir",
        run.to_str().expect("utf8"),
        "--report",
        report.to_str().expect("utf8"),
    ]);
    // The gateway first, so that the restarted one counts the four outages after it.
    let order = ["robot-gateway", "tct-brain", "sensor-ingest", "dopamine", "motor-command"];
    let mut killed: Option<(&str, u64)> = None;
    for name in order {
        // The process restarted last runs again (it wrote a checkpoint after the one it came
        // back from), and the next one has a checkpoint of its own since that restart.
        let after = killed.map_or(0, |(was, at)| wait_for_checkpoint(&run, was, at));
        let at = wait_for_checkpoint(&run, name, after.saturating_sub(1));
        let pid = pid_of(name, &p, None);
        signal(pid, Signal::SIGKILL);
        pid_of(name, &p, Some(pid));
        killed = Some((name, at));
    }
    let out = wait_with_timeout(launcher, LIMIT);
    assert_eq!(code(out.status), 0, "{}", stderr(&out));
    let r = read_json(&report);
    assert_eq!(r["outcome"], "finished", "{r}");
    // The gateway came back from its checkpoint: the world went on from there.
    assert_eq!(r["train_sim_s"].as_f64(), Some(20.0), "{r}");
    let rs = restarts(&r);
    let names: Vec<&str> = rs.iter().map(|e| e["process"].as_str().expect("process")).collect();
    assert_eq!(names, order, "{rs:?}");
    assert!(rs.iter().all(|e| e["restarted"] == "process"), "{rs:?}");
    // Each came back from its own checkpoint, not from the start.
    assert!(rs.iter().all(|e| e["restored_cycle"].as_u64().is_some_and(|c| c > 1)), "{rs:?}");
    assert!(r["recovery"]["outages_total"].as_u64().is_some_and(|n| n >= 4), "{r}");
    eprintln!("recoveries (ms): {:?}", rs.iter().map(|e| e["recovery_ms"].clone()).collect::<Vec<_>>());
    assert!(shm_files(&p).is_empty(), "{:?}", shm_files(&p));
}

/// Two stages killed at the same moment on the wall clock (both deaths seen by one look of the
/// launcher): each restarts, and the run finishes. The second used to be neither restarted nor
/// reported, and the run waited out its idle timeout.
#[test]
fn two_stages_killed_together_on_the_wall_clock_both_restart() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = prefix("wallpair");
    let report = dir.path().join("r.json");
    let run = dir.path().join("run");
    let launcher = spawn_tct(&[
        "launch",
        "--no-bridge",
        "--clock",
        "wall",
        "--train-s",
        "12",
        "--checkpoint-every-s",
        "1",
        "--prefix",
        &p,
        "-q",
        "--run-dir",
        run.to_str().expect("utf8"),
        "--report",
        report.to_str().expect("utf8"),
    ]);
    // Both have a checkpoint to come back from.
    wait_for_checkpoint(&run, "tct-brain", 0);
    wait_for_checkpoint(&run, "motor-command", 0);
    let (brain, motor) = (pid_of("tct-brain", &p, None), pid_of("motor-command", &p, None));
    signal(brain, Signal::SIGKILL);
    signal(motor, Signal::SIGKILL);
    pid_of("tct-brain", &p, Some(brain));
    pid_of("motor-command", &p, Some(motor));
    let out = wait_with_timeout(launcher, LIMIT);
    assert_eq!(code(out.status), 0, "{}", stderr(&out));
    let r = read_json(&report);
    assert_eq!(r["outcome"], "finished", "{r}");
    assert_eq!(r["train_sim_s"].as_f64(), Some(12.0), "{r}");
    let mut names: Vec<&str> = restarts(&r).iter().map(|e| e["process"].as_str().expect("process")).collect();
    names.sort_unstable();
    assert_eq!(names, ["motor-command", "tct-brain"], "{r}");
    assert!(shm_files(&p).is_empty(), "{:?}", shm_files(&p));
}
