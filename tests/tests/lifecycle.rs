//! How a launch starts and ends when something goes wrong: the launcher killed, a start that
//! fails or is interrupted, a process killed while it starts, two prefixes side by side. After
//! each, the next launch under the same prefix must work. Real binaries; every test has its own
//! iceoryx2 prefix, its own ports and hard timeouts.

use nix::sys::signal::Signal;
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};
use tct_tests::{
    Emulator, code, free_port, is_running, prefix, process_pids, shm_files, signal, spawn_tct, spawn_watched, stderr,
    tct_timeout, wait_with_timeout,
};

const LIMIT: Duration = Duration::from_secs(120);
/// The bound on the processes' going once their launcher was killed: well below the 60 s after
/// which they would stop by themselves.
const AFTER_THE_LAUNCHER: Duration = Duration::from_secs(20);

/// Every binary a launch starts.
const PROCESSES: [&str; 6] =
    ["zenoh-bridge", "motor-command", "tct-brain", "dopamine", "sensor-ingest", "robot-gateway"];

/// The processes of the graph under exactly `p`, by name and pid.
fn processes_of(p: &str) -> Vec<(&'static str, i32)> {
    PROCESSES
        .iter()
        .flat_map(|n| process_pids(n, p).into_iter().filter(|pid| is_running(*pid)).map(|pid| (*n, pid)))
        .collect()
}

/// A zenoh endpoint of this test alone, so the bridge runs without meeting another test's.
fn endpoint() -> String {
    format!("tcp/127.0.0.1:{}", free_port())
}

/// The launch arguments of a lockstep run with the bridge that trains `train_s` simulated s.
fn lockstep<'a>(p: &'a str, endpoint: &'a str, train_s: &'a str) -> Vec<&'a str> {
    vec!["launch", "--prefix", p, "--zenoh-listen", endpoint, "--train-s", train_s, "--eval-trials", "0", "-q"]
}

/// The prefix is usable: a short launch under it finishes, and leaves nothing behind.
fn assert_usable(p: &str) -> String {
    let ep = endpoint();
    let out = tct_timeout(&lockstep(p, &ep, "2"), LIMIT);
    assert_eq!(code(out.status), 0, "the next launch under {p} failed: {}", stderr(&out));
    assert!(processes_of(p).is_empty(), "left running: {:?}", processes_of(p));
    assert!(shm_files(p).is_empty(), "left in /dev/shm: {:?}", shm_files(p));
    stderr(&out)
}

/// Waits until every process in `procs` has exited, at most `limit`; returns those still running.
fn wait_gone(procs: &[(&'static str, i32)], limit: Duration) -> Vec<(&'static str, i32)> {
    let start = Instant::now();
    loop {
        let alive: Vec<_> = procs.iter().copied().filter(|(_, pid)| is_running(*pid)).collect();
        if alive.is_empty() || start.elapsed() > limit {
            return alive;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn killing_the_launcher_stops_every_process_and_the_robot() {
    let p = prefix("k9");
    let ep = endpoint();
    let emu = Emulator::start("127.0.0.1:0", &[]);
    let (mut launcher, w) = spawn_watched(&[
        "launch",
        "--gateway",
        "hardware",
        "--robot",
        &emu.addr,
        "--untrained-brain",
        "--clock",
        "wall",
        "--duration-s",
        "60",
        "--prefix",
        &p,
        "--zenoh-listen",
        &ep,
        "-q",
    ]);
    emu.wait_for("host connected", Duration::from_secs(30));
    // Commands flow for a while (the run is 1.5 s in), so the robot is being driven when the
    // launcher dies.
    w.wait_for_sim_s(1.5);
    let procs = processes_of(&p);
    assert_eq!(procs.len(), 6, "{procs:?}");
    let run_dir = std::env::temp_dir().join(format!("tct-run-{}-{p}", launcher.id()));
    assert!(run_dir.is_dir(), "{}", run_dir.display());
    let stops = emu.count("motors stopped: host");
    signal(launcher.id() as i32, Signal::SIGKILL);
    let _ = launcher.wait();
    // Nothing else stops them before the run's 60 s or the stages' idle limit (60 s): gone well
    // before that, they went because their launcher did (its parent-death signal), however slow
    // the machine is to deliver it.
    let left = wait_gone(&procs, AFTER_THE_LAUNCHER);
    assert!(left.is_empty(), "still running {AFTER_THE_LAUNCHER:?} after the launcher was killed: {left:?}");
    // The gateway's own shutdown told the robot to stop (not just the dropped connection, which
    // the emulator words "host disconnected: motors stopped").
    emu.wait_for_nth("motors stopped: host", stops + 1, AFTER_THE_LAUNCHER);
    // The killed launcher could not remove its run directory or its iceoryx2 node: the next
    // launch does, and says so.
    assert!(run_dir.is_dir());
    let err = assert_usable(&p);
    assert!(!run_dir.exists(), "{} is still there", run_dir.display());
    assert!(
        err.contains(&format!("removed the run directory of a launcher that died: {}", run_dir.display())),
        "{err}"
    );
    assert!(err.contains(&format!("removed stale iceoryx2 resources under {p:?}")), "{err}");
}

#[test]
fn a_failed_start_leaves_the_prefix_usable() {
    let p = prefix("bad");
    let ep = endpoint();
    // A brain file that is there but is not one: the brain process fails as it starts.
    let dir = tempfile::tempdir().expect("tempdir");
    let bad = dir.path().join("brain.tctbrain");
    std::fs::write(&bad, b"not a brain").expect("write");
    let mut args = lockstep(&p, &ep, "2");
    args.extend(["--load-brain", bad.to_str().expect("utf8")]);
    let out = tct_timeout(&args, LIMIT);
    assert_eq!(code(out.status), 1, "{}", stderr(&out));
    assert!(stderr(&out).contains("tct-brain exited before it was ready"), "{}", stderr(&out));
    assert!(processes_of(&p).is_empty(), "left running: {:?}", processes_of(&p));
    // Once was enough to poison the prefix for every later launch.
    for _ in 0..2 {
        assert_usable(&p);
    }
}

#[test]
fn ctrl_c_early_in_a_start_leaves_the_prefix_usable() {
    for (i, delay_ms) in [100u64, 300, 1000].into_iter().enumerate() {
        let p = prefix(&format!("int{i}"));
        let ep = endpoint();
        // Its own process group, which Ctrl-C signals as a whole: the children get the SIGINT
        // too, wherever they are in their start-up.
        let launcher = tct_tests::tct_command()
            .args(lockstep(&p, &ep, "100000"))
            .process_group(0)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn tct");
        std::thread::sleep(Duration::from_millis(delay_ms));
        nix::sys::signal::killpg(nix::unistd::Pid::from_raw(launcher.id() as i32), Signal::SIGINT).expect("killpg");
        let out = wait_with_timeout(launcher, LIMIT);
        match out.status.code() {
            Some(c) => assert_eq!(c, 130, "SIGINT after {delay_ms} ms: {}", stderr(&out)),
            // A launcher too slow to have reached its handler dies of the signal, before it
            // started anything.
            None => assert_eq!(out.status.signal(), Some(Signal::SIGINT as i32)),
        }
        assert!(processes_of(&p).is_empty(), "left running: {:?}", processes_of(&p));
        assert_usable(&p);
    }
}

/// Starts a long launch and SIGKILLs `name` as soon as it appears (in its start-up).
fn kill_during_start_up(p: &str, ep: &str, name: &str) -> Child {
    let mut launcher = spawn_tct(&lockstep(p, ep, "100000"));
    let start = Instant::now();
    loop {
        if let Some(pid) = process_pids(name, p).first() {
            signal(*pid, Signal::SIGKILL);
            return launcher;
        }
        assert!(launcher.try_wait().expect("try_wait").is_none(), "the launcher ended before {name} started");
        assert!(start.elapsed() < Duration::from_secs(60), "{name} never started");
        std::thread::sleep(Duration::from_millis(1));
    }
}

#[test]
fn a_process_killed_during_start_up_leaves_the_prefix_usable() {
    for (i, name) in PROCESSES.iter().enumerate() {
        let p = prefix(&format!("sk{i}"));
        let ep = endpoint();
        let out = wait_with_timeout(kill_during_start_up(&p, &ep, name), LIMIT);
        assert_eq!(code(out.status), 1, "{name} killed: {}", stderr(&out));
        assert!(stderr(&out).contains(&format!("{name} ")), "{name}: {}", stderr(&out));
        assert!(processes_of(&p).is_empty(), "left running: {:?}", processes_of(&p));
        assert_usable(&p);
    }
}

/// The node counter iceoryx2 keeps in `/dev/shm` for exactly `p` (no longer prefix extends it in
/// these tests, so the name's start and end say whose it is).
fn global_mgmt(p: &str, longer: &str) -> Vec<String> {
    shm_files(p).into_iter().filter(|n| n.ends_with(".global_mgmt") && !n.starts_with(longer)).collect()
}

#[test]
fn a_prefix_and_a_longer_one_do_not_touch_each_other() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = prefix("side");
    let p2 = format!("{p}bot2_");
    let report = dir.path().join("r.json");
    let long = spawn_tct(&[
        "launch",
        "--no-bridge",
        "--clock",
        "wall",
        "--duration-s",
        "8",
        "--prefix",
        &p2,
        "-q",
        "--report",
        report.to_str().expect("utf8"),
    ]);
    let start = Instant::now();
    while processes_of(&p2).len() < 5 {
        assert!(start.elapsed() < Duration::from_secs(30), "the long graph did not start");
        std::thread::sleep(Duration::from_millis(20));
    }
    let counter = global_mgmt(&p2, "\0");
    assert_eq!(counter.len(), 1, "{:?}", shm_files(&p2));
    let running = processes_of(&p2);
    // The shorter prefix starts, runs and cleans up twice while the longer one's graph runs.
    for _ in 0..2 {
        let out = tct_timeout(
            &["launch", "--no-bridge", "--prefix", &p, "--train-s", "2", "--eval-trials", "0", "-q"],
            LIMIT,
        );
        assert_eq!(code(out.status), 0, "{}", stderr(&out));
        assert!(global_mgmt(&p, &p2).is_empty(), "{:?}", shm_files(&p));
        assert_eq!(global_mgmt(&p2, "\0"), counter, "the other graph's node counter was removed");
        assert_eq!(processes_of(&p2), running);
    }
    let out = wait_with_timeout(long, LIMIT);
    assert_eq!(code(out.status), 0, "{}", stderr(&out));
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report).expect("report")).expect("json");
    assert_eq!(r["outcome"], "finished");
    assert!(shm_files(&p2).is_empty(), "{:?}", shm_files(&p2));
}
