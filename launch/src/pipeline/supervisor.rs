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
}

/// Where the process binaries are: next to the running `tct`.
pub fn binary_dir() -> Result<PathBuf> {
    let exe = std::env::current_exe().context("locating the tct executable")?;
    Ok(exe.parent().map(Path::to_path_buf).unwrap_or_default())
}

/// Starts one process and waits until it reports ready.
pub fn start(node: &Node, args: Vec<String>, summary: PathBuf, ready_timeout: Duration) -> Result<Running> {
    let bin = match &node.decl.binary {
        Some(b) => b.clone(),
        None => binary_dir()?.join(node.kind.name()),
    };
    if !bin.is_file() {
        bail!(
            "the {} binary is not at {} (build it with `cargo build --release --workspace --bins`)",
            node.kind.name(),
            bin.display()
        );
    }
    let mut child = Command::new(&bin)
        .args(&args)
        .args(&node.decl.args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .with_context(|| format!("starting {}", bin.display()))?;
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
    let mut running = Running { kind: node.kind, child, status: None, summary };
    loop {
        match rx.recv_timeout(Duration::from_millis(20)) {
            Ok(()) => return Ok(running),
            Err(mpsc::RecvTimeoutError::Disconnected) | Err(mpsc::RecvTimeoutError::Timeout) => {
                if let Some(status) = running.child.try_wait()? {
                    bail!("{} exited before it was ready ({})", name, describe(status));
                }
                if start.elapsed() > ready_timeout {
                    let _ = running.child.kill();
                    let _ = running.child.wait();
                    bail!("{} was not ready after {:.0} s", name, ready_timeout.as_secs_f64());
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

/// Sends `sig` to every process still running.
pub fn signal_all(procs: &mut [Running], sig: Signal) {
    for p in procs.iter_mut().filter(|p| p.status.is_none()) {
        let _ = kill(Pid::from_raw(p.child.id() as i32), sig);
    }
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

/// Stops everything still running: SIGINT, then SIGKILL after `grace`.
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
    Ok(())
}
