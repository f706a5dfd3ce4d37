//! The physical floor under `tct bench latency`, measured in the same run as the pipeline: how
//! late a thread at the pipeline's policy and priority wakes from a sleep to an absolute 16 ms
//! deadline (what `cyclictest` measures), the CPU time the hypervisor took, and the CPU hogs of
//! `--load`.

use anyhow::{Context, Result};
use hdrhistogram::Histogram;
use nix::time::{ClockId, ClockNanosleepFlags, clock_gettime, clock_nanosleep};
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;
use tct_runtime::metrics::{Percentiles, percentiles};

/// A thread at `priority` (SCHED_FIFO; 0: normal) that sleeps to absolute deadlines `period`
/// apart on CLOCK_MONOTONIC and records how late each wake-up comes, until [`TimerFloor::stop`]:
/// what `cyclictest` measures, run beside the rest of the benchmark.
#[derive(Debug)]
pub struct TimerFloor {
    stop: Arc<AtomicBool>,
    thread: std::thread::JoinHandle<Result<Percentiles>>,
}

impl TimerFloor {
    /// Starts the thread.
    pub fn start(period: Duration, priority: u8) -> Result<TimerFloor> {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let step = i64::try_from(period.as_nanos()).context("period")?;
        let thread = std::thread::spawn(move || -> Result<Percentiles> {
            if priority > 0 {
                tct_runtime::realtime::enter(priority)?;
            }
            let mut h = Histogram::<u64>::new_with_bounds(1, 60_000_000_000, 3).context("histogram")?;
            let clock = ClockId::CLOCK_MONOTONIC;
            let now = || clock_gettime(clock).map_err(|e| anyhow::anyhow!("clock_gettime: {e}"));
            let ns = |t: nix::sys::time::TimeSpec| t.tv_sec() * 1_000_000_000 + t.tv_nsec();
            let mut deadline = ns(now()?) + step;
            while !flag.load(Ordering::Relaxed) {
                let at = nix::sys::time::TimeSpec::new(deadline / 1_000_000_000, deadline % 1_000_000_000);
                match clock_nanosleep(clock, ClockNanosleepFlags::TIMER_ABSTIME, &at) {
                    Ok(_) => {}
                    // A signal (Ctrl-C) woke it: the benchmark ends.
                    Err(nix::errno::Errno::EINTR) => break,
                    Err(e) => anyhow::bail!("clock_nanosleep: {e}"),
                }
                let late = ns(now()?) - deadline;
                h.saturating_record(u64::try_from(late.max(1)).unwrap_or(1));
                deadline += step;
            }
            Ok(percentiles(&h))
        });
        Ok(TimerFloor { stop, thread })
    }

    /// Stops it; how late its wake-ups came, µs.
    pub fn stop(self) -> Result<Percentiles> {
        self.stop.store(true, Ordering::Relaxed);
        self.thread.join().map_err(|_| anyhow::anyhow!("the timer thread panicked"))?
    }
}

/// CPU time the hypervisor gave to other guests while this one had work (`steal` in
/// /proc/stat, all cores), ms since boot; 0 on a machine that does not report it.
pub fn steal_ms() -> f64 {
    let stat = std::fs::read_to_string("/proc/stat").unwrap_or_default();
    let ticks = stat
        .lines()
        .find(|l| l.starts_with("cpu "))
        .and_then(|l| l.split_whitespace().nth(8))
        .and_then(|t| t.parse::<f64>().ok())
        .unwrap_or(0.0);
    // USER_HZ is 100 on Linux.
    ticks * 10.0
}

/// The machine's CPU, as /proc/cpuinfo names it, and how many cores it has.
pub fn cpu_model() -> String {
    let info = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let model = info
        .lines()
        .find_map(|l| l.strip_prefix("model name").and_then(|v| v.split_once(':')).map(|(_, m)| m.trim().to_string()))
        .unwrap_or_else(|| "unknown CPU".into());
    format!("{model}, {} cores", crate::cores())
}

/// CPU hogs at normal priority, one process per core, each spinning on arithmetic until the
/// value is dropped (or the `tct` that started them dies: they ask the kernel for SIGKILL then).
#[derive(Debug)]
pub struct Hogs {
    children: Vec<Child>,
}

impl Hogs {
    /// One hog per core of the machine.
    pub fn start() -> Result<Hogs> {
        let n = crate::cores();
        let exe = std::env::current_exe().context("locating tct")?;
        let mut hogs = Hogs { children: Vec::new() };
        for _ in 0..n {
            let child = Command::new(&exe)
                .args(["bench", "hog"])
                .stdin(Stdio::null())
                .stdout(Stdio::null())
                .spawn()
                .context("starting a CPU hog")?;
            hogs.children.push(child);
        }
        Ok(hogs)
    }

    /// How many run.
    pub fn count(&self) -> usize {
        self.children.len()
    }
}

impl Drop for Hogs {
    fn drop(&mut self) {
        for c in &mut self.children {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// A `tct monitor` watching the graph over zenoh for as long as the value lives: started again
/// until the graph's bridge accepts it (it may not listen yet), its output discarded.
#[derive(Debug)]
pub struct Monitor {
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Monitor {
    /// Watches the bridge at `endpoint`.
    pub fn start(endpoint: &str) -> Result<Monitor> {
        let exe = std::env::current_exe().context("locating tct")?;
        let stop = Arc::new(AtomicBool::new(false));
        let (flag, endpoint) = (stop.clone(), endpoint.to_string());
        let thread = std::thread::spawn(move || {
            while !flag.load(Ordering::Relaxed) {
                let Ok(mut child) = Command::new(&exe)
                    .args(["monitor", "--connect", &endpoint])
                    .stdin(Stdio::null())
                    .stdout(Stdio::null())
                    .stderr(Stdio::null())
                    .spawn()
                else {
                    return;
                };
                while !flag.load(Ordering::Relaxed) && matches!(child.try_wait(), Ok(None)) {
                    std::thread::sleep(Duration::from_millis(100));
                }
                let _ = child.kill();
                let _ = child.wait();
                std::thread::sleep(Duration::from_millis(400));
            }
        });
        Ok(Monitor { stop, thread: Some(thread) })
    }
}

impl Drop for Monitor {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// `tct bench hog`: spins until killed, or until its parent dies.
pub fn hog() -> Result<()> {
    nix::sys::prctl::set_pdeathsig(nix::sys::signal::Signal::SIGKILL).context("PR_SET_PDEATHSIG")?;
    // The parent may have died before the call: then nobody would kill this one.
    if nix::unistd::getppid() == nix::unistd::Pid::from_raw(1) {
        return Ok(());
    }
    let mut x = 0x9E37_79B9_7F4A_7C15_u64;
    loop {
        for _ in 0..1_000_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
        }
        std::hint::black_box(x);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_timer_floor_records_its_wake_ups_until_stopped() {
        let t0 = std::time::Instant::now();
        let floor = TimerFloor::start(Duration::from_millis(2), 0).expect("timer");
        std::thread::sleep(Duration::from_millis(100));
        let p = floor.stop().expect("stopped");
        // One wake-up per 2 ms at most over the time it really ran (a loaded machine oversleeps
        // the 100 ms), and at least a few on any machine.
        let most = t0.elapsed().as_millis() as u64 / 2 + 1;
        assert!(p.count >= 5 && p.count <= most, "{p:?}, at most {most}");
        assert!(p.p50_us > 0.0 && p.max_us >= p.p50_us, "{p:?}");
        assert!(steal_ms() >= 0.0);
    }
}
