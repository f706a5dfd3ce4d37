//! Starting, watching and stopping the processes of a graph.

use super::graph::Node;
use anyhow::{Context, Result, bail};
use nix::sys::signal::{Signal, kill};
use nix::unistd::Pid;
use std::io::BufRead;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};
use tct_interfaces::msg::ProcessKind;
use tct_runtime::READY_LINE;

/// A running process of the graph.
#[derive(Debug)]
pub struct Running {
    /// Which process.
    pub kind: ProcessKind,
    /// The child.
    pub child: Child,
    /// Its exit status once it exited.
    pub status: Option<ExitStatus>,
    /// Where it writes its summary.
    pub summary: PathBuf,
    /// It runs in a session and process group of its own (a graph's `binary`, which may be a
    /// script that starts the process it wraps): signalled as a group.
    pub grouped: bool,
}

/// Where the process binaries are: next to the running `tct`.
pub fn binary_dir() -> Result<PathBuf> {
    let exe = std::env::current_exe().context("locating the tct executable")?;
    Ok(exe.parent().map(Path::to_path_buf).unwrap_or_default())
}

/// Makes the child die with the launcher: the kernel sends it SIGTERM when the launcher dies
/// (even by SIGKILL), and every process stops on SIGTERM as on Ctrl-C, the gateway telling the
/// robot to stop (what the child started itself is not told, so a graph's `binary` should `exec`
/// the process it wraps). `hold_signals` starts the child with SIGINT and SIGTERM blocked, so that a
/// signal before its handlers exist waits for them (`tct_runtime::signals`) instead of killing it
/// halfway through creating its iceoryx2 files.
///
/// The death signal is tied to the thread that forks, not to the process: the thread that calls
/// [`start`] must outlive the children, which [`stop_all`] and the launch loop guarantee by
/// waiting for every child before they return.
#[allow(unsafe_code)]
fn die_with_launcher(cmd: &mut Command, hold_signals: bool, own_group: bool) {
    use std::os::unix::process::CommandExt;
    let launcher = nix::unistd::getpid();
    let blocked = tct_runtime::signals::termination_set();
    let errno = |e: nix::errno::Errno| std::io::Error::from_raw_os_error(e as i32);
    // SAFETY: the closure runs in the forked child before `exec`, where only async-signal-safe
    // calls are allowed. It makes at most four plain system calls (setsid, prctl, getppid,
    // sigprocmask) on
    // values prepared before the fork, and builds its errors from raw errno values, without
    // allocating or taking a lock.
    unsafe {
        cmd.pre_exec(move || {
            // A graph's `binary` gets a session and process group of its own, so that what it
            // starts in turn (a script that does not `exec`) is signalled and stopped with it;
            // without a controlling terminal, its writes to the launcher's terminal never stop
            // it (`stty tostop`), and Ctrl-C reaches the launcher, which stops it. Our own
            // binaries stay in the launcher's group, where Ctrl-C reaches them directly too.
            if own_group {
                nix::unistd::setsid().map_err(errno)?;
            }
            nix::sys::prctl::set_pdeathsig(Signal::SIGTERM).map_err(errno)?;
            // The launcher may have died between the fork and the prctl: the child has then been
            // re-parented and the death signal will never come, so it must not run at all.
            if nix::unistd::getppid() != launcher {
                return Err(errno(nix::errno::Errno::ESRCH));
            }
            if hold_signals {
                nix::sys::signal::sigprocmask(nix::sys::signal::SigmaskHow::SIG_BLOCK, Some(&blocked), None)
                    .map_err(errno)?;
            }
            Ok(())
        });
    }
}

/// The executable of `node`: the graph's `binary =` (relative to the graph file), or ours next
/// to `tct`; an error naming it if it is not there. `tct launch` checks every process's before
/// it starts any.
pub fn binary_of(node: &Node) -> Result<PathBuf> {
    let bin = match &node.decl.binary {
        Some(b) => b.clone(),
        None => binary_dir()?.join(node.kind.name()),
    };
    if !bin.is_file() {
        match &node.decl.binary {
            Some(_) => bail!("the graph's binary for {} is not a file: {}", node.kind.name(), bin.display()),
            None => bail!(
                "the {} binary is not at {} (build it with `cargo build --release --workspace --bins`)",
                node.kind.name(),
                bin.display()
            ),
        }
    }
    Ok(bin)
}

/// Starts one process and waits until it reports ready.
pub fn start(node: &Node, args: Vec<String>, summary: PathBuf, ready_timeout: Duration) -> Result<Running> {
    let bin = binary_of(node)?;
    let mut cmd = Command::new(&bin);
    cmd.args(&args).args(&node.decl.args).stdin(Stdio::null()).stdout(Stdio::piped()).stderr(Stdio::inherit());
    cmd.env(tct_runtime::stage::LAUNCHER_PID_ENV, std::process::id().to_string());
    // Our own binaries unblock the signals once their handlers exist; another executable named
    // by the graph would keep them blocked for good.
    let grouped = node.decl.binary.is_some();
    die_with_launcher(&mut cmd, !grouped, grouped);
    let mut child = cmd.spawn().with_context(|| format!("starting {}", bin.display()))?;
    let stdout = child.stdout.take().context("child stdout")?;
    let (tx, rx) = mpsc::channel();
    let name = node.kind.name();
    std::thread::spawn(move || {
        let mut ready = false;
        for line in std::io::BufReader::new(stdout).lines() {
            let Ok(line) = line else { break };
            if !ready && line.starts_with(READY_LINE) {
                ready = true;
                let _ = tx.send(());
            } else {
                eprintln!("[{name}] {line}");
            }
        }
    });
    let start = Instant::now();
    let mut running = Running { kind: node.kind, child, status: None, summary, grouped };
    loop {
        match rx.recv_timeout(Duration::from_millis(20)) {
            Ok(()) => return Ok(running),
            Err(mpsc::RecvTimeoutError::Disconnected) | Err(mpsc::RecvTimeoutError::Timeout) => {
                if let Some(status) = running.child.try_wait()? {
                    bail!("{} exited before it was ready ({})", name, describe(status));
                }
                if start.elapsed() > ready_timeout {
                    signal(&running, Signal::SIGKILL);
                    let _ = running.child.wait();
                    bail!("{} was not ready after {:.0} s", name, ready_timeout.as_secs_f64());
                }
                // Ctrl-C or SIGTERM while it starts: no waiting out the ready timeout.
                if tct_runtime::signals::requested() {
                    signal(&running, Signal::SIGKILL);
                    let _ = running.child.wait();
                    bail!("interrupted while {name} was starting");
                }
            }
        }
    }
}

/// A readable exit status.
pub fn describe(status: ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    match (status.code(), status.signal()) {
        (Some(c), _) => format!("exit code {c}"),
        (None, Some(s)) => match Signal::try_from(s) {
            Ok(sig) => format!("killed by {sig}"),
            Err(_) => format!("killed by signal {s}"),
        },
        _ => "unknown status".into(),
    }
}

/// The state letter of process `pid` in `/proc/<pid>/stat` (R, S, D, T, Z, ...), if readable.
pub fn proc_state(pid: u32) -> Option<char> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // The command name is in parentheses and may contain spaces: the state follows the last ')'.
    stat.rsplit_once(')').and_then(|(_, rest)| rest.trim_start().chars().next())
}

/// Sends `sig` to `p`, and when it runs in a group of its own to whatever it started (see
/// `die_with_launcher`).
pub fn signal(p: &Running, sig: Signal) {
    // A reaped process's id may be another's by now; its own group's id is not while the group
    // has a process.
    if !p.grouped && p.status.is_some() {
        return;
    }
    let pid = p.child.id() as i32;
    let _ = kill(Pid::from_raw(if p.grouped { -pid } else { pid }), sig);
}

/// Whether `p`'s own process group still has a process: `p` itself until it is reaped, then
/// what it started and left running (false for a process in the launcher's group).
pub fn group_alive(p: &Running) -> bool {
    p.grouped && kill(Pid::from_raw(-(p.child.id() as i32)), None).is_ok()
}

/// Sends `sig` to every process still running, with what each started.
pub fn signal_all(procs: &mut [Running], sig: Signal) {
    for p in procs.iter().filter(|p| p.status.is_none()) {
        signal(p, sig);
    }
}

/// Once every process has exited: waits up to `grace` for what they started and left running
/// (a graph `binary` script's child still stopping), then kills it, saying so. Returns the
/// processes whose groups had to be killed.
pub fn drain_groups(procs: &[Running], grace: Duration) -> Vec<ProcessKind> {
    let start = Instant::now();
    while procs.iter().any(group_alive) && start.elapsed() < grace {
        std::thread::sleep(Duration::from_millis(10));
    }
    let left: Vec<ProcessKind> = procs.iter().filter(|p| group_alive(p)).map(|p| p.kind).collect();
    for p in procs.iter().filter(|p| group_alive(p)) {
        eprintln!(
            "warning: {} exited and left processes it started running for {:.0} s: killed",
            p.kind.name(),
            grace.as_secs_f64()
        );
        signal(p, Signal::SIGKILL);
    }
    left
}

/// Reaps exited processes; returns the ones that exited now.
pub fn reap(procs: &mut [Running]) -> Result<Vec<(ProcessKind, ExitStatus)>> {
    let mut out = Vec::new();
    for p in procs.iter_mut().filter(|p| p.status.is_none()) {
        if let Some(s) = p.child.try_wait()? {
            p.status = Some(s);
            out.push((p.kind, s));
        }
    }
    Ok(out)
}

/// Stops everything still running, with what each started: SIGINT, then SIGKILL after `grace`.
pub fn stop_all(procs: &mut [Running], grace: Duration) -> Result<()> {
    signal_all(procs, Signal::SIGINT);
    let start = Instant::now();
    while procs.iter().any(|p| p.status.is_none()) {
        reap(procs)?;
        if start.elapsed() > grace {
            signal_all(procs, Signal::SIGKILL);
            for p in procs.iter_mut().filter(|p| p.status.is_none()) {
                p.status = Some(p.child.wait()?);
            }
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    drain_groups(procs, grace.saturating_sub(start.elapsed()));
    Ok(())
}
