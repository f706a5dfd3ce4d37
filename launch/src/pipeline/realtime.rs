//! `tct launch --realtime`: the priority each process of the graph runs at, whether this
//! machine permits it, and what the report says about it.
//!
//! Priorities descend along the chain, from the gateway, which keeps the cycle clock, to the
//! motor command, with the bridge below them all. A process that wakes early and spins for its
//! input (`--prewake-us`, a bounded spin that falls back to blocking) spins at the lowest
//! real-time priority (`tct_runtime::event_loop::SPIN_PRIORITY`) and goes back to its own once
//! its input is due: it never holds a core another stage needs, its producer's or one whose own
//! pre-wake is due, and normal-priority work cannot take the core from it. Threads of a process
//! other than the one that runs its loop (zenoh's, the robot link's) stay at normal priority.
//! Placement is the graph's (`core = N`); unplaced, the kernel puts each woken real-time
//! process on the core running the lowest priority (what was measured against other
//! placements on 2 cores is in the README).

use super::options::{LaunchOptions, Realtime};
use anyhow::{Result, bail};
use serde::Serialize;
use tct_interfaces::msg::ProcessKind;
use tct_runtime::realtime::{MAX_PRIORITY, check_permitted};

/// The SCHED_FIFO priority of `kind` under `--realtime` unless the graph gives one.
pub fn default_priority(kind: ProcessKind) -> u8 {
    match kind {
        ProcessKind::RobotGateway => 45,
        ProcessKind::SensorIngest | ProcessKind::Dopamine => 44,
        ProcessKind::TctBrain => 43,
        ProcessKind::MotorCommand => 42,
        ProcessKind::ZenohBridge => 40,
    }
}

/// The priority a process runs at in this launch: 0 (normal) without `--realtime`, else the
/// graph's `priority` (0 keeps that process at normal priority) or the default.
pub fn priority_of(o: &LaunchOptions, kind: ProcessKind, graph_priority: Option<u8>) -> u8 {
    if o.realtime == Realtime::Off { 0 } else { graph_priority.unwrap_or_else(|| default_priority(kind)) }
}

/// Keeps every core of the machine from going idle while the value lives: one thread per core,
/// pinned to it, under SCHED_IDLE, spinning (with the CPU's pause hint). Anything else that
/// wakes on the core preempts it at once, so it takes no time from any process; what it saves
/// is the wake-up of a halted core, which on a VM costs an exit to the hypervisor (measured in
/// the README: the timer floor and the end to end with and without it). It burns the cores'
/// idle time: power, and the hyperthread siblings' share.
#[derive(Debug)]
pub struct KeepAwake {
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    threads: Vec<std::thread::JoinHandle<()>>,
}

impl KeepAwake {
    /// One spinner per core.
    pub fn start() -> Result<KeepAwake> {
        use std::sync::atomic::{AtomicBool, Ordering};
        let stop = std::sync::Arc::new(AtomicBool::new(false));
        let mut threads = Vec::new();
        for core in core_affinity::get_core_ids().unwrap_or_default() {
            let flag = stop.clone();
            let (tx, rx) = std::sync::mpsc::channel();
            threads.push(std::thread::spawn(move || {
                let set =
                    tct_runtime::realtime::enter_idle_policy().and_then(|()| {
                        match core_affinity::set_for_current(core) {
                            true => Ok(()),
                            false => Err(anyhow::anyhow!("could not pin to core {}", core.id)),
                        }
                    });
                let ok = set.is_ok();
                let _ = tx.send(set);
                while ok && !flag.load(Ordering::Relaxed) {
                    for _ in 0..1024 {
                        std::hint::spin_loop();
                    }
                }
            }));
            rx.recv().map_err(|_| anyhow::anyhow!("a keep-awake thread died"))??;
        }
        Ok(KeepAwake { stop, threads })
    }
}

impl Drop for KeepAwake {
    fn drop(&mut self) {
        self.stop.store(true, std::sync::atomic::Ordering::Relaxed);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

/// What the report says about the scheduling.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct SchedulingReport {
    /// `realtime` (`--realtime`) or `normal`.
    pub requested: String,
    /// Why real time was asked for and not used (`--allow-normal-priority` on a machine that
    /// refuses it); each process's own scheduling is in its summary.
    pub fallback: Option<String>,
    /// Whether every core was kept from going idle (`--keep-cores-awake`).
    pub keep_cores_awake: bool,
}

/// Decides the scheduling of a launch before anything starts: with `--realtime` on a machine
/// that refuses real-time scheduling, an error that says how to permit it, or with
/// `--allow-normal-priority` a warning and normal priority. Returns the options to run with.
pub fn resolve(o: &LaunchOptions) -> Result<(LaunchOptions, SchedulingReport)> {
    let requested = if o.realtime == Realtime::Off { "normal" } else { "realtime" };
    let mut report =
        SchedulingReport { requested: requested.into(), fallback: None, keep_cores_awake: o.keep_cores_awake };
    if o.realtime == Realtime::Off {
        return Ok((o.clone(), report));
    }
    if o.spin {
        bail!(
            "--spin with --realtime: processes polling at a real-time priority starve every process below \
             them; --prewake-us (a bounded spin that falls back to blocking) is the option for latency"
        );
    }
    match check_permitted(MAX_PRIORITY) {
        Ok(()) => Ok((o.clone(), report)),
        Err(e) if o.realtime == Realtime::OrNormal => {
            eprintln!("warning: --realtime refused, running at normal priority (--allow-normal-priority): {e:#}");
            report.fallback = Some(format!("{e:#}"));
            Ok((LaunchOptions { realtime: Realtime::Off, ..o.clone() }, report))
        }
        Err(e) => bail!("--realtime: {e:#}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn priorities_descend_along_the_chain_and_stay_below_the_interrupt_threads() {
        use ProcessKind::*;
        let p = default_priority;
        assert!(p(RobotGateway) > p(SensorIngest) && p(SensorIngest) == p(Dopamine));
        assert!(p(Dopamine) > p(TctBrain) && p(TctBrain) > p(MotorCommand) && p(MotorCommand) > p(ZenohBridge));
        assert!(ProcessKind::ALL.iter().all(|&k| (1..=MAX_PRIORITY).contains(&p(k))));
    }

    #[test]
    fn the_graph_chooses_the_priority_only_under_realtime() {
        let mut o = LaunchOptions::wall_run(1, 1.0, "tct_".into());
        assert_eq!(priority_of(&o, ProcessKind::TctBrain, Some(30)), 0);
        o.realtime = Realtime::On;
        assert_eq!(priority_of(&o, ProcessKind::TctBrain, Some(30)), 30);
        assert_eq!(priority_of(&o, ProcessKind::TctBrain, Some(0)), 0);
        assert_eq!(priority_of(&o, ProcessKind::TctBrain, None), default_priority(ProcessKind::TctBrain));
    }

    #[test]
    fn spinning_at_a_real_time_priority_is_refused() {
        let o = LaunchOptions { realtime: Realtime::On, spin: true, ..LaunchOptions::wall_run(1, 1.0, "tct_".into()) };
        let e = resolve(&o).expect_err("--spin --realtime");
        assert!(e.to_string().contains("--prewake-us"), "{e}");
        let (same, r) = resolve(&LaunchOptions::wall_run(1, 1.0, "tct_".into())).expect("normal");
        assert_eq!((same.realtime, r.requested.as_str(), r.fallback), (Realtime::Off, "normal", None));
    }
}
