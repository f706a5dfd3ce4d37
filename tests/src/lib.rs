//! Helpers for the integration tests: find and run the workspace's real binaries.
//!
//! The binaries are the ones cargo built next to the test executables (`target/<profile>/`), so
//! the tests exercise exactly what a user runs.

#![warn(missing_docs)]

use std::path::PathBuf;
use std::process::{Child, Command, ExitStatus, Output, Stdio};
use std::time::{Duration, Instant};

/// Path of the workspace binary `name` in the same target directory as this test.
pub fn bin(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    // target/<profile>/deps/<test> -> target/<profile>/<name>
    let dir = exe.parent().and_then(|d| d.parent()).expect("target dir");
    let path = dir.join(name);
    assert!(
        path.exists(),
        "{} not built: run the tests through the README's test command, which builds every binary first",
        path.display()
    );
    path
}

/// `tct`, keeping no run directory (`TCT_NO_SAVE`): a test that checks the run directories
/// removes the variable and names its own --runs-dir.
pub fn tct_command() -> Command {
    let mut c = Command::new(bin("tct"));
    c.env("TCT_NO_SAVE", "1");
    c
}

/// Runs `tct` with `args`, returning its output.
pub fn tct(args: &[&str]) -> Output {
    tct_command().args(args).output().expect("spawn tct")
}

/// Standard error as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Standard output as text.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// An iceoryx2 prefix of this test alone (process id and a tag), so tests run in parallel and
/// never see each other's shared memory.
pub fn prefix(tag: &str) -> String {
    format!("tt{}{}_", std::process::id(), tag)
}

/// Files in `/dev/shm` that belong to `prefix`.
pub fn shm_files(prefix: &str) -> Vec<String> {
    std::fs::read_dir("/dev/shm")
        .map(|d| {
            d.flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.starts_with(prefix))
                .collect()
        })
        .unwrap_or_default()
}

/// Starts `tct` with `args`, output captured.
pub fn spawn_tct(args: &[&str]) -> Child {
    spawn_captured(tct_command().args(args))
}

/// Starts `cmd` with no standard input and its output captured.
pub fn spawn_captured(cmd: &mut Command) -> Child {
    let child = cmd.stdin(Stdio::null()).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn();
    child.unwrap_or_else(|e| panic!("spawn {cmd:?}: {e}"))
}

/// Waits for `child` at most `limit` (`wait-timeout`), reading its piped output meanwhile so a
/// chatty child never blocks on a full pipe; kills it and panics when the limit passes (the hard
/// timeout of every pipeline test).
pub fn wait_with_timeout(mut child: Child, limit: Duration) -> Output {
    use wait_timeout::ChildExt;
    let stdout = child.stdout.take().map(read_all);
    let stderr = child.stderr.take().map(read_all);
    let collect = |r: Option<std::thread::JoinHandle<Vec<u8>>>| r.map_or_else(Vec::new, |t| t.join().expect("reader"));
    match child.wait_timeout(limit).expect("wait") {
        Some(status) => Output { status, stdout: collect(stdout), stderr: collect(stderr) },
        None => {
            let _ = child.kill();
            let _ = child.wait();
            panic!("timed out after {limit:?}; stderr:\n{}", String::from_utf8_lossy(&collect(stderr)));
        }
    }
}

/// Reads `from` to its end on a thread of its own.
fn read_all(mut from: impl std::io::Read + Send + 'static) -> std::thread::JoinHandle<Vec<u8>> {
    std::thread::spawn(move || {
        let mut all = Vec::new();
        let _ = from.read_to_end(&mut all);
        all
    })
}

/// A launcher's stderr, read line by line as it comes, so that a test can wait until the run
/// has got somewhere (the launcher's progress lines) before it disturbs it: a fixed sleep after
/// a process appeared is no proof that the run began on a machine busy enough to hold a process
/// up for seconds. Launch without `-q` and with [`WATCHED`].
pub struct Watched {
    lines: std::sync::Arc<std::sync::Mutex<Vec<String>>>,
    reader: std::thread::JoinHandle<()>,
}

/// The launch options a [`Watched`] launcher needs: a progress line every 0.2 s.
pub const WATCHED: [&str; 2] = ["--progress-every-s", "0.2"];

/// The simulated seconds a plain progress line says are done (`[00:03] training: 60/100000 s
/// simulated (0 %), ...`, `[00:02] running the brain frozen: 1/10 s simulated ...`).
pub fn progress_sim_s(line: &str) -> Option<f64> {
    let (_, rest) = line.strip_prefix('[')?.split_once("] ")?;
    let (_, rest) = rest.split_once(": ")?;
    let end = rest.find(|c: char| !(c.is_ascii_digit() || c == '.')).unwrap_or(rest.len());
    let done: f64 = rest[..end].parse().ok()?;
    let unit = rest[end..].trim_start_matches(|c: char| c == '/' || c.is_ascii_digit() || c == '.');
    unit.starts_with(" s simulated").then_some(done)
}

impl Watched {
    /// Takes `child`'s piped stderr.
    pub fn new(child: &mut Child) -> Watched {
        use std::io::BufRead;
        let err = child.stderr.take().expect("a piped stderr");
        let lines = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
        let l = std::sync::Arc::clone(&lines);
        let reader = std::thread::spawn(move || {
            for line in std::io::BufReader::new(err).lines().map_while(Result::ok) {
                l.lock().expect("lock").push(line);
            }
        });
        Watched { lines, reader }
    }

    /// Waits until a progress line says at least `sim_s` simulated seconds of the current
    /// phase are done (every process was ready, and the gateway's statistics, which come once a
    /// second, reached the launcher), at most 120 s; panics with what it printed otherwise.
    pub fn wait_for_sim_s(&self, sim_s: f64) {
        let start = Instant::now();
        loop {
            let lines = self.lines.lock().expect("lock").clone();
            if lines.iter().filter_map(|l| progress_sim_s(l)).any(|done| done >= sim_s) {
                return;
            }
            assert!(start.elapsed() < Duration::from_secs(120), "no progress to {sim_s} s simulated: {lines:#?}");
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Waits for `child` as [`wait_with_timeout`] does, its stderr the lines read here.
    pub fn wait(self, mut child: Child, limit: Duration) -> Output {
        use wait_timeout::ChildExt;
        let stdout = child.stdout.take().map(read_all);
        let all = |lines: &std::sync::Mutex<Vec<String>>| lines.lock().expect("lock").join("\n");
        let Some(status) = child.wait_timeout(limit).expect("wait") else {
            let _ = child.kill();
            let _ = child.wait();
            panic!("timed out after {limit:?}; stderr:\n{}", all(&self.lines));
        };
        self.reader.join().expect("reader");
        let stdout = stdout.map_or_else(Vec::new, |t| t.join().expect("reader"));
        Output { status, stdout, stderr: format!("{}\n", all(&self.lines)).into_bytes() }
    }
}

#[cfg(test)]
mod tests {
    use super::progress_sim_s;

    #[test]
    fn a_progress_line_gives_the_simulated_seconds_done_and_nothing_else_does() {
        let line = "[00:03] training: 60/100000 s simulated (0 %), 3 catches, 61x real time, about 27:12 left";
        assert_eq!(progress_sim_s(line), Some(60.0));
        assert_eq!(progress_sim_s("[00:02] running the brain frozen: 1/10 s simulated (10 %), 0 catches"), Some(1.0));
        assert_eq!(progress_sim_s("[01:02] evaluating the untrained brain: 12 s simulated, 2 catches"), Some(12.0));
        assert_eq!(progress_sim_s("[00:01] training"), None);
        assert_eq!(progress_sim_s("[00:09] evaluating: 3/50 trials (6 %)"), None);
        assert_eq!(progress_sim_s("warning: 5 cycles over 16 ms: 3/4 s simulated"), None);
    }
}

/// `args` of a launch to be watched: without `-q`, with [`WATCHED`].
pub fn watched_args<'a>(args: &[&'a str]) -> Vec<&'a str> {
    let mut args: Vec<&str> = args.iter().copied().filter(|a| *a != "-q").collect();
    args.extend(WATCHED);
    args
}

/// Starts `tct args` to be watched ([`watched_args`]).
pub fn spawn_watched(args: &[&str]) -> (Child, Watched) {
    let mut child = spawn_tct(&watched_args(args));
    let watched = Watched::new(&mut child);
    (child, watched)
}

/// The arguments of a quiet (`-q`) wall-clock hardware launch without the bridge under prefix
/// `p`: an untrained brain driving the robot at `addr` for `seconds`, its report `report`, then
/// `extra`.
pub fn hardware_launch<'a>(
    p: &'a str,
    addr: &'a str,
    seconds: &'a str,
    report: &'a std::path::Path,
    extra: &[&'a str],
) -> Vec<&'a str> {
    let mut args = vec![
        "launch",
        "--no-bridge",
        "--gateway",
        "hardware",
        "--robot",
        addr,
        "--untrained-brain",
        "--clock",
        "wall",
        "--duration-s",
        seconds,
        "--prefix",
        p,
        "-q",
        "--report",
        report.to_str().expect("utf8"),
    ];
    args.extend(extra);
    args
}

/// The newest cycle of the run directory `run`'s checkpoints that holds `name`'s file.
pub fn newest_checkpoint(run: &std::path::Path, name: &str) -> Option<u64> {
    let cycles = std::fs::read_dir(run.join("checkpoints")).into_iter().flatten().flatten();
    cycles
        .filter(|c| c.path().join(format!("{name}.ckpt")).is_file())
        .filter_map(|c| c.file_name().to_str()?.strip_prefix("cycle-")?.parse().ok())
        .max()
}

/// Waits until `name` has a checkpoint of a cycle after `after` on disk (it ran that far, and
/// a restart of it goes on from there), at most 60 s; its cycle.
pub fn wait_for_checkpoint(run: &std::path::Path, name: &str, after: u64) -> u64 {
    let start = Instant::now();
    loop {
        if let Some(c) = newest_checkpoint(run, name).filter(|&c| c > after) {
            return c;
        }
        assert!(start.elapsed() < Duration::from_secs(60), "no checkpoint of {name} after cycle {after}");
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Runs `tct` with a hard timeout.
pub fn tct_timeout(args: &[&str], limit: Duration) -> Output {
    wait_with_timeout(spawn_tct(args), limit)
}

/// Process ids whose command line contains every one of `needles`.
pub fn pids_with(needles: &[&str]) -> Vec<i32> {
    let mut out = Vec::new();
    let Ok(dir) = std::fs::read_dir("/proc") else { return out };
    for e in dir.flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<i32>() else { continue };
        let Ok(cmd) = std::fs::read(e.path().join("cmdline")) else { continue };
        let cmd = String::from_utf8_lossy(&cmd).replace('\0', " ");
        if needles.iter().all(|n| cmd.contains(n)) {
            out.push(pid);
        }
    }
    out
}

/// Sends `sig` to `pid`.
pub fn signal(pid: i32, sig: nix::sys::signal::Signal) {
    nix::sys::signal::kill(nix::unistd::Pid::from_raw(pid), sig).expect("kill");
}

/// The exit code, or panics when it was killed by a signal.
pub fn code(s: ExitStatus) -> i32 {
    s.code().unwrap_or_else(|| panic!("killed by a signal: {s:?}"))
}

/// Two hosts made of network namespaces joined by a veth pair: `a` at 10.77.0.1, `b` at
/// 10.77.0.2, each with its own loopback. Traffic between them never leaves the machine.
/// Removed on drop.
#[derive(Debug)]
pub struct TwoHosts {
    /// Namespace of host a.
    pub a: String,
    /// Namespace of host b.
    pub b: String,
}

/// Host a's address.
pub const HOST_A: &str = "10.77.0.1";
/// Host b's address.
pub const HOST_B: &str = "10.77.0.2";

fn ip(args: &[&str]) {
    let out = Command::new("ip").args(args).output().expect("running ip (iproute2)");
    assert!(
        out.status.success(),
        "ip {}: {} (the two-host tests need root and iproute2)",
        args.join(" "),
        String::from_utf8_lossy(&out.stderr)
    );
}

impl TwoHosts {
    /// Makes the two namespaces; `tag` tells this test's apart from others running at once.
    pub fn new(tag: &str) -> TwoHosts {
        let id = format!("{}{tag}", std::process::id() % 100_000);
        let hosts = TwoHosts { a: format!("tct{id}a"), b: format!("tct{id}b") };
        let (va, vb) = (format!("v{id}a"), format!("v{id}b"));
        assert!(va.len() <= 15, "interface name {va} too long: use a shorter tag");
        ip(&["netns", "add", &hosts.a]);
        ip(&["netns", "add", &hosts.b]);
        ip(&["link", "add", &va, "type", "veth", "peer", "name", &vb]);
        ip(&["link", "set", &va, "netns", &hosts.a]);
        ip(&["link", "set", &vb, "netns", &hosts.b]);
        for (ns, dev, addr) in [(&hosts.a, &va, HOST_A), (&hosts.b, &vb, HOST_B)] {
            ip(&["-n", ns, "addr", "add", &format!("{addr}/24"), "dev", dev]);
            ip(&["-n", ns, "link", "set", dev, "up"]);
            ip(&["-n", ns, "link", "set", "lo", "up"]);
        }
        hosts
    }

    /// Starts `tct args` on host `ns`, output captured.
    pub fn spawn_tct(&self, ns: &str, args: &[&str]) -> Child {
        spawn_captured(
            Command::new("ip").args(["netns", "exec", ns]).arg(bin("tct")).args(args).env("TCT_NO_SAVE", "1"),
        )
    }

    /// Runs `tct args` on host `ns` with a hard timeout.
    pub fn tct(&self, ns: &str, args: &[&str], limit: Duration) -> Output {
        wait_with_timeout(self.spawn_tct(ns, args), limit)
    }
}

impl Drop for TwoHosts {
    fn drop(&mut self) {
        for ns in [&self.a, &self.b] {
            let _ = Command::new("ip").args(["netns", "del", ns]).output();
        }
    }
}

/// The two-host graph shipped in `launch/`.
pub fn two_hosts_graph() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../launch/two_hosts.toml"))
}

/// Process ids of the pipeline process `name` (its binary) running under the iceoryx2 prefix
/// `prefix`.
pub fn process_pids(name: &str, prefix: &str) -> Vec<i32> {
    let mut out = Vec::new();
    let Ok(dir) = std::fs::read_dir("/proc") else { return out };
    for e in dir.flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<i32>() else { continue };
        let Ok(cmd) = std::fs::read(e.path().join("cmdline")) else { continue };
        let args: Vec<String> = cmd.split(|b| *b == 0).map(|a| String::from_utf8_lossy(a).into_owned()).collect();
        let is_it = args.first().is_some_and(|a0| std::path::Path::new(a0).file_name().is_some_and(|f| f == name));
        if is_it && args.windows(2).any(|w| w[0] == "--prefix" && w[1] == prefix) {
            out.push(pid);
        }
    }
    out
}

/// The arguments of `tct monitor --once --json` (1 s window) for robot id `robot` at `endpoint`.
pub fn monitor_once<'a>(endpoint: &'a str, robot: &'a str) -> [&'a str; 9] {
    ["monitor", "--connect", endpoint, "--robot", robot, "--once", "--json", "--window-s", "1.0"]
}

/// The snapshot a `tct monitor --once --json` printed; it must have exited 0.
pub fn monitor_snapshot(out: &Output) -> serde_json::Value {
    assert_eq!(code(out.status), 0, "{}", stderr(out));
    serde_json::from_str(&stdout(out)).expect("monitor json")
}

/// The processes a monitor snapshot lists as alive.
pub fn alive(snapshot: &serde_json::Value) -> Vec<String> {
    let names = snapshot["alive"].as_array().expect("alive");
    names.iter().map(|x| x.as_str().expect("name").to_string()).collect()
}

/// A free TCP port on the loopback interface (for a zenoh listener of this test alone).
///
/// Taken below the kernel's ephemeral range: a port the kernel hands out for `:0` stays in
/// that range, where any connection another test opens meanwhile (an emulator's listener, a
/// gateway's or a zenoh session's outgoing socket) may take it before this test's server binds
/// it. Below the range only another test's `free_port` could; each test process starts at its
/// own place (its pid) and checks that the port binds.
pub fn free_port() -> u16 {
    use std::sync::atomic::{AtomicU32, Ordering};
    static NEXT: AtomicU32 = AtomicU32::new(0);
    let low = std::fs::read_to_string("/proc/sys/net/ipv4/ip_local_port_range")
        .ok()
        .and_then(|s| s.split_whitespace().next().and_then(|p| p.parse::<u32>().ok()))
        .unwrap_or(32768);
    // The ports [low - span, low); a range that starts low leaves too few below it: the
    // kernel's choice then.
    let span = low.saturating_sub(1024).min(12_000);
    if span >= 1000 {
        let start = std::process::id().wrapping_mul(97);
        for _ in 0..span {
            let step = NEXT.fetch_add(1, Ordering::Relaxed).wrapping_mul(7919);
            if let Ok(port) = u16::try_from(low - span + start.wrapping_add(step) % span)
                && std::net::TcpListener::bind(("127.0.0.1", port)).is_ok()
            {
                return port;
            }
        }
    }
    std::net::TcpListener::bind("127.0.0.1:0").expect("bind").local_addr().expect("addr").port()
}

/// Whether process `pid` is still running (a zombie waiting to be reaped is not).
pub fn is_running(pid: i32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .ok()
        .and_then(|s| s.rsplit_once(')').map(|(_, rest)| rest.trim_start().starts_with('Z')))
        .is_some_and(|zombie| !zombie)
}

/// A running `tct robot-emulator`: its address and the lines it printed. Killed on drop.
#[derive(Debug)]
pub struct Emulator {
    child: Child,
    /// Where it listens.
    pub addr: String,
    lines: std::sync::Arc<std::sync::Mutex<Vec<String>>>,
}

impl Emulator {
    /// Starts one on `listen` (`127.0.0.1:0`: a free port) with `extra` options.
    pub fn start(listen: &str, extra: &[&str]) -> Emulator {
        use std::io::BufRead;
        let mut child = Command::new(bin("tct"))
            .args(["robot-emulator", "--listen", listen, "--target-cm", "25"])
            .args(extra)
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("spawn emulator");
        let mut out = std::io::BufReader::new(child.stdout.take().expect("stdout")).lines();
        let first = out.next().expect("a line").expect("utf8");
        assert!(first.starts_with("robot emulator listening on"), "{first}");
        let addr = first.rsplit(' ').next().expect("address").to_string();
        let lines = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
        let l = std::sync::Arc::clone(&lines);
        std::thread::spawn(move || {
            for line in out.map_while(Result::ok) {
                l.lock().expect("lock").push(line);
            }
        });
        Emulator { child, addr, lines }
    }

    /// How many of its lines contain `what`.
    pub fn count(&self, what: &str) -> usize {
        self.lines.lock().expect("lock").iter().filter(|l| l.contains(what)).count()
    }

    /// Whether one of its lines contains `what`.
    pub fn saw(&self, what: &str) -> bool {
        self.count(what) > 0
    }

    /// Waits until it printed `what`, at most `limit`; panics with what it printed otherwise.
    pub fn wait_for(&self, what: &str, limit: Duration) {
        self.wait_for_nth(what, 1, limit);
    }

    /// Waits until `n` of its lines contain `what`, at most `limit`.
    pub fn wait_for_nth(&self, what: &str, n: usize, limit: Duration) {
        let start = Instant::now();
        while self.count(what) < n {
            assert!(start.elapsed() < limit, "emulator never printed {what:?}: {:?}", self.lines.lock().expect("lock"));
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// Stops it with SIGINT, as a user would, and waits for it (at most 30 s, then it is killed).
    pub fn stop(mut self) {
        use wait_timeout::ChildExt;
        signal(self.child.id() as i32, nix::sys::signal::Signal::SIGINT);
        let stopped = self.child.wait_timeout(Duration::from_secs(30)).expect("wait");
        assert!(stopped.is_some(), "the emulator did not stop on SIGINT within 30 s");
    }

    /// Everything it printed so far.
    pub fn lines(&self) -> Vec<String> {
        self.lines.lock().expect("lock").clone()
    }
}

impl Drop for Emulator {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A JSON file a run wrote.
pub fn read_json(path: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("json written")).expect("valid json")
}

/// Waits until the graph under `prefix` runs (its gateway exists), then `settle` more; panics,
/// with what the launchers said, if one of `launchers` exits first or nothing starts within 120 s.
pub fn wait_until_running(prefix: &str, launchers: &mut [&mut Child], settle: Duration) {
    let start = Instant::now();
    while process_pids("robot-gateway", prefix).is_empty() {
        for l in launchers.iter_mut() {
            if l.try_wait().expect("try_wait").is_some() {
                let mut e = String::new();
                let _ = l.stderr.take().map(|mut s| std::io::Read::read_to_string(&mut s, &mut e));
                panic!("a launcher exited before the graph under {prefix} ran: {e}");
            }
        }
        assert!(start.elapsed() < Duration::from_secs(120), "the graph under {prefix} did not start");
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(settle);
}

/// The launch arguments of a lockstep training under prefix `p` that runs until it is stopped
/// (100 000 simulated s, no evaluation), without the bridge.
pub fn long_training(p: &str) -> Vec<&str> {
    vec!["launch", "--no-bridge", "--prefix", p, "--train-s", "100000", "--eval-trials", "0", "-q"]
}

/// Runs `tct launch --no-bridge` under prefix `p` with the run options `run`, reporting to
/// `report`; it must finish (exit 0). Returns the report.
pub fn one_host_run(p: &str, run: &[&str], report: &std::path::Path) -> serde_json::Value {
    let r = report.to_str().expect("utf8");
    let mut args = vec!["launch", "--no-bridge", "--prefix", p, "--report", r];
    args.extend(run);
    let out = tct_timeout(&args, Duration::from_secs(300));
    assert_eq!(code(out.status), 0, "tct {args:?}: {}", stderr(&out));
    read_json(report)
}

/// Runs `tct experiment` with the run options `run`, writing its JSON to `json`; it must exit 0.
/// Returns the JSON.
pub fn experiment_run(run: &[&str], json: &std::path::Path) -> serde_json::Value {
    let mut args = vec!["experiment", "--json", json.to_str().expect("utf8")];
    args.extend(run);
    let out = tct_timeout(&args, Duration::from_secs(300));
    assert_eq!(code(out.status), 0, "tct {args:?}: {}", stderr(&out));
    read_json(json)
}

/// Checks a monitor snapshot of a graph that is training: the five pipeline processes are alive
/// and have handled cycles, the cycle counter moved during the window, the brain trains.
pub fn assert_the_pipeline_trains(snap: &serde_json::Value) {
    let names = alive(snap);
    for p in ["robot-gateway", "sensor-ingest", "dopamine", "tct-brain", "motor-command"] {
        assert!(names.iter().any(|n| n == p), "{p} not alive: {names:?}");
        let st = &snap["processes"][p];
        assert!(st["cycles"].as_u64().is_some_and(|c| c > 0), "{p}: {st}");
    }
    assert!(snap["cycle_rate_hz"].as_f64().is_some_and(|r| r > 0.0), "{snap}");
    assert_eq!(snap["brain"]["phase"], "train");
}

/// What an intruder steering the robot answers a robot state with: a valid motor command for
/// that cycle, full speed ahead.
pub fn full_speed_ahead(state: &tct_interfaces::msg::RobotState) -> tct_interfaces::msg::MotorFrame {
    let mut m = tct_interfaces::msg::MotorFrame {
        header: state.header,
        episode: state.episode,
        ..tct_interfaces::msg::MotorFrame::default()
    };
    m.velocity_cm_s = 40.0;
    m.left_cm_s = 40.0;
    m.right_cm_s = 40.0;
    m
}

/// The fields of an experiment's result (`tct experiment --json`, a lockstep `tct launch
/// --report`) that a run giving "the same answer" must reproduce exactly: everything but the
/// wall times and the time series.
pub const RESULT_FIELDS: [&str; 13] = [
    "train_sim_s",
    "catches_during_training",
    "before",
    "after",
    "control",
    "reduction",
    "p_value",
    "reduction_vs_control",
    "weights_before_mv",
    "weights_mv",
    "weight_histogram",
    "weights_sha256",
    "final_rates_hz",
];

/// Asserts that the result `got` is `want`'s in every one of [`RESULT_FIELDS`].
pub fn assert_same_result(got: &serde_json::Value, want: &serde_json::Value) {
    for k in RESULT_FIELDS {
        assert_eq!(got[k], want[k], "{k} differs");
    }
}

/// The workspace's directory.
pub fn workspace() -> PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("workspace").to_path_buf()
}

/// A Python with the pinned packages of tests/python/requirements.txt (`mcap`, `jsonschema`,
/// `websockets`): target/py-mcap, which
/// launch/test.sh makes; made here when missing (in a directory of its own, then renamed into
/// place, so two tests making it at once do not collide).
pub fn python() -> PathBuf {
    let venv = workspace().join("target/py-mcap");
    let py = venv.join("bin/python");
    let ok = |py: &std::path::Path| {
        Command::new(py).args(["-c", "import mcap, jsonschema, websockets"]).output().is_ok_and(|o| o.status.success())
    };
    if ok(&py) {
        return py;
    }
    let tmp = workspace().join(format!("target/py-mcap.{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    let made = Command::new("python3").args(["-m", "venv"]).arg(&tmp).status().expect("python3 -m venv");
    assert!(made.success(), "python3 -m venv failed");
    let req = workspace().join("tests/python/requirements.txt");
    let pip = Command::new(tmp.join("bin/python"))
        .args(["-m", "pip", "install", "-q", "-r"])
        .arg(&req)
        .status()
        .expect("pip install");
    assert!(pip.success(), "pip install -r {} failed", req.display());
    if std::fs::rename(&tmp, &venv).is_err() {
        let _ = std::fs::remove_dir_all(&tmp);
    }
    assert!(ok(&py), "{} cannot import mcap, jsonschema and websockets", py.display());
    py
}
