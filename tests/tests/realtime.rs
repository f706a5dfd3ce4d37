//! `tct launch --realtime`: the policy and priorities it reports are the ones the kernel shows
//! in /proc while the graph runs, zenoh's threads stay at normal priority, a machine that does
//! not permit real time is refused cleanly (or, when allowed, falls back and says so), and a
//! run under `--realtime` with every core loaded finishes with its report. No timing is
//! asserted: latency is measured by `tct bench latency` and `launch/realtime_bench.sh`.

use std::collections::BTreeMap;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use tct_tests::{
    bin, code, free_port, prefix, process_pids, read_json, shm_files, spawn_tct, stderr, wait_with_timeout,
};

const LIMIT: Duration = Duration::from_secs(180);

/// The default SCHED_FIFO priorities, descending along the chain.
const PRIORITIES: [(&str, u64); 6] = [
    ("robot-gateway", 45),
    ("sensor-ingest", 44),
    ("dopamine", 44),
    ("tct-brain", 43),
    ("motor-command", 42),
    ("zenoh-bridge", 40),
];

/// (policy, rt_priority) of every thread of `pid`, from /proc/PID/task/*/stat (fields 41 and
/// 40; policy 1 is SCHED_FIFO, 0 SCHED_OTHER).
fn thread_policies(pid: i32) -> Vec<(u64, u64)> {
    let mut out = Vec::new();
    let Ok(tasks) = std::fs::read_dir(format!("/proc/{pid}/task")) else { return out };
    for t in tasks.flatten() {
        let Ok(stat) = std::fs::read_to_string(t.path().join("stat")) else { continue };
        let Some((_, rest)) = stat.rsplit_once(')') else { continue };
        // After the command's closing parenthesis, field 3 (state) comes first.
        let fields: Vec<&str> = rest.split_whitespace().collect();
        let field = |n: usize| fields.get(n - 3).and_then(|f| f.parse::<u64>().ok()).expect("stat field");
        out.push((field(41), field(40)));
    }
    out
}

/// Whether this machine lets a process enter SCHED_FIFO (the check `tct launch` makes).
fn realtime_permitted() -> bool {
    tct_runtime::realtime::check_permitted(tct_runtime::realtime::MAX_PRIORITY).is_ok()
}

/// Waits until every process of the graph under `p` runs and has announced itself ready (its
/// scheduling is set by then), or panics when `launcher` exits first.
fn wait_for_graph(p: &str, launcher: &mut Child, names: &[&str]) -> BTreeMap<String, i32> {
    let start = Instant::now();
    loop {
        assert!(launcher.try_wait().expect("try_wait").is_none(), "the launcher exited before the graph ran");
        let pids: BTreeMap<String, i32> =
            names.iter().filter_map(|n| process_pids(n, p).first().map(|pid| (n.to_string(), *pid))).collect();
        // A process is scheduled as asked once one of its threads is under SCHED_FIFO.
        if pids.len() == names.len() && pids.values().all(|&pid| thread_policies(pid).iter().any(|t| t.0 == 1)) {
            return pids;
        }
        assert!(start.elapsed() < Duration::from_secs(60), "the graph under {p} did not start: {pids:?}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn realtime_runs_each_process_at_the_priority_it_reports_and_zenoh_threads_at_normal() {
    let p = prefix("rt");
    let dir = tempfile::tempdir().expect("tempdir");
    let report = dir.path().join("r.json");
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let args = [
        "launch",
        "--clock",
        "wall",
        "--duration-s",
        "6",
        "--realtime",
        "--prefix",
        &p,
        "--zenoh-listen",
        &endpoint,
        "--report",
        report.to_str().expect("utf8"),
        "-q",
    ];
    if !realtime_permitted() {
        // Not permitted here: the launch must be refused before anything starts, saying how.
        let out = wait_with_timeout(spawn_tct(&args), LIMIT);
        assert_eq!(code(out.status), 1);
        assert!(stderr(&out).contains("--allow-normal-priority"), "{}", stderr(&out));
        return;
    }
    let mut launcher = spawn_tct(&args);
    let names: Vec<&str> = PRIORITIES.iter().map(|(n, _)| *n).collect();
    let pids = wait_for_graph(&p, &mut launcher, &names);
    for (name, prio) in PRIORITIES {
        // One thread under SCHED_FIFO: the one that runs the process's loop, at its priority,
        // or at the lowest one while its pre-wake spins (sampled until its own is seen).
        let spin = u64::from(tct_runtime::event_loop::SPIN_PRIORITY);
        let mut seen = Vec::new();
        let mut threads = thread_policies(pids[name]);
        for _ in 0..200 {
            threads = thread_policies(pids[name]);
            let fifo: Vec<_> = threads.iter().filter(|t| t.0 == 1).map(|t| t.1).collect();
            assert!(fifo.len() == 1 && (fifo[0] == prio || fifo[0] == spin), "{name}: {threads:?}");
            seen.push(fifo[0]);
            if fifo[0] == prio {
                break;
            }
            std::thread::sleep(Duration::from_millis(3));
        }
        assert!(seen.contains(&prio), "{name} never seen at priority {prio}: {seen:?}");
        if name == "zenoh-bridge" {
            assert!(threads.len() > 1, "zenoh's threads: {threads:?}");
            assert!(threads.iter().filter(|t| t.0 != 1).all(|t| *t == (0, 0)), "{threads:?}");
        }
        let status = std::fs::read_to_string(format!("/proc/{}/status", pids[name])).expect("status");
        let locked = status.lines().find_map(|l| l.strip_prefix("VmLck:")).expect("VmLck");
        assert_ne!(locked.trim(), "0 kB", "{name}: memory not locked");
    }
    let out = wait_with_timeout(launcher, LIMIT);
    assert_eq!(code(out.status), 0, "{}", stderr(&out));
    let r = read_json(&report);
    assert_eq!(r["scheduling"]["requested"], "realtime");
    assert!(r["scheduling"]["fallback"].is_null());
    for (name, prio) in PRIORITIES {
        let s = &r["pipeline"]["processes"][name]["scheduling"];
        assert_eq!((s["policy"].as_str(), s["priority"].as_u64()), (Some("fifo"), Some(prio)), "{name}: {s}");
        assert_eq!(s["memory_locked"], true, "{name}");
    }
    assert!(shm_files(&p).is_empty(), "left in /dev/shm: {:?}", shm_files(&p));
}

/// `tct launch` run with CAP_SYS_NICE and CAP_IPC_LOCK taken away (`setpriv`), as a user
/// without an rtprio limit would run it; `None` when setpriv cannot drop them here.
fn without_realtime_rights(args: &[&str]) -> Option<std::process::Output> {
    let drop = "-sys_nice,-ipc_lock";
    let probe = Command::new("setpriv").args(["--bounding-set", drop, "--inh-caps", drop, "true"]).status().ok()?;
    if !probe.success() {
        return None;
    }
    let tct = bin("tct");
    let mut cmd = Command::new("setpriv");
    cmd.args(["--bounding-set", drop, "--inh-caps", drop]).arg(tct).args(args).env("TCT_NO_SAVE", "1");
    let child = cmd.stdin(Stdio::null()).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().expect("setpriv");
    Some(wait_with_timeout(child, LIMIT))
}

#[test]
fn where_real_time_is_not_permitted_it_is_refused_or_falls_back_as_asked() {
    let p = prefix("rtno");
    let dir = tempfile::tempdir().expect("tempdir");
    let report = dir.path().join("r.json");
    let base = ["launch", "--no-bridge", "--clock", "wall", "--duration-s", "2", "--realtime", "--prefix", &p, "-q"];
    let Some(out) = without_realtime_rights(&base) else {
        eprintln!("setpriv cannot drop capabilities here: nothing to check");
        return;
    };
    // setpriv takes the capabilities; the rtprio limit must be 0 as well for real time to go.
    let limits = std::fs::read_to_string("/proc/self/limits").expect("limits");
    let rtprio = limits.lines().find(|l| l.starts_with("Max realtime priority")).expect("rtprio limit");
    if rtprio.split_whitespace().nth(3) != Some("0") {
        eprintln!("this machine gives an rtprio limit ({rtprio}): setpriv cannot take real time away");
        return;
    }
    assert_eq!(code(out.status), 1, "{}", stderr(&out));
    let e = stderr(&out);
    assert!(e.contains("--realtime") && e.contains("rtprio") && e.contains("--allow-normal-priority"), "{e}");
    assert!(process_pids("robot-gateway", &p).is_empty());
    assert!(shm_files(&p).is_empty(), "a refused launch created {:?}", shm_files(&p));
    // With --allow-normal-priority: it runs at normal priority, warns, and says so.
    let r = report.to_str().expect("utf8");
    let out = without_realtime_rights(&[&base[..], &["--allow-normal-priority", "--report", r]].concat())
        .expect("setpriv ran once");
    assert_eq!(code(out.status), 0, "{}", stderr(&out));
    assert!(stderr(&out).contains("running at normal priority"), "{}", stderr(&out));
    let r = read_json(&report);
    assert_eq!(r["scheduling"]["requested"], "realtime");
    assert!(r["scheduling"]["fallback"].as_str().is_some_and(|f| f.contains("rtprio")), "{}", r["scheduling"]);
    for name in ["robot-gateway", "tct-brain", "motor-command"] {
        assert_eq!(r["pipeline"]["processes"][name]["scheduling"]["policy"], "other", "{name}");
    }
}

/// CPU hogs at normal priority, one per core, killed on drop.
struct Hogs(Vec<Child>);

impl Drop for Hogs {
    fn drop(&mut self) {
        for c in &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

#[test]
fn a_realtime_run_with_every_core_busy_finishes_with_its_report() {
    let p = prefix("rthog");
    let dir = tempfile::tempdir().expect("tempdir");
    let report = dir.path().join("r.json");
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let hogs = Hogs(
        (0..cores)
            .map(|_| {
                Command::new(bin("tct")).args(["bench", "hog"]).stdout(Stdio::null()).spawn().expect("spawn a hog")
            })
            .collect(),
    );
    let mut args = vec!["launch", "--no-bridge", "--clock", "wall", "--duration-s", "4", "--prefix", &p, "-q"];
    let r = report.to_str().expect("utf8");
    args.extend(["--realtime", "--allow-normal-priority", "--report", r]);
    let out = wait_with_timeout(spawn_tct(&args), LIMIT);
    drop(hogs);
    assert_eq!(code(out.status), 0, "{}", stderr(&out));
    let r = read_json(&report);
    assert_eq!(r["outcome"], "finished");
    let cycles = r["pipeline"]["cycles"].as_u64().expect("cycles");
    assert!(cycles > 0);
    // Every cycle either came back or was counted as missed: none is lost silently.
    let e2e = r["pipeline"]["end_to_end"]["count"].as_u64().unwrap_or(0);
    let misses = r["pipeline"]["misses"]["cycle_16ms"].as_u64().expect("misses");
    assert!(e2e + misses >= cycles && e2e <= cycles, "{e2e} back, {misses} missed, of {cycles}");
    let want = if realtime_permitted() { "fifo" } else { "other" };
    assert_eq!(r["pipeline"]["processes"]["tct-brain"]["scheduling"]["policy"], want);
    assert!(shm_files(&p).is_empty(), "left in /dev/shm: {:?}", shm_files(&p));
}
