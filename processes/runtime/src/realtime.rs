//! Real-time scheduling of a process (`--rt-priority N`, set by `tct launch --realtime`): the
//! calling thread under SCHED_FIFO at priority N, its memory locked and its stack pre-faulted,
//! and what ran read back from the kernel for the summary ([`Scheduling::of_this_thread`]).
//!
//! Threads the process starts afterwards (zenoh's runtime in the bridge) run at normal
//! priority: the policy is set with SCHED_RESET_ON_FORK, which the kernel applies to every
//! thread and process the thread creates. A machine that refuses (no CAP_SYS_NICE and an
//! `rtprio` limit below N, or a cgroup without real-time budget) is an error that says how to
//! permit it, never a silent fall back: [`check_permitted`] lets the launcher find out before
//! anything starts.

use anyhow::{Result, bail};
use serde::{Deserialize, Serialize};

/// Highest priority a pipeline process may ask for: above it run the kernel's interrupt
/// threads (priority 50 on PREEMPT_RT kernels), which the robot link's network needs.
pub const MAX_PRIORITY: u8 = 49;

/// Stack the thread touches once so that its first deep call does not fault, bytes.
const PREFAULT_STACK: usize = 256 * 1024;

/// The scheduling a thread ran under, as the kernel reports it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Scheduling {
    /// `fifo`, `rr`, `other` (normal), `batch`, `idle` or `deadline`.
    pub policy: String,
    /// Real-time priority (0 under the normal policies).
    pub priority: u8,
    /// Whether the process's memory is locked (`VmLck` in /proc/self/status is not 0).
    pub memory_locked: bool,
    /// The cores the thread may run on (`Cpus_allowed_list`).
    pub cores: String,
}

impl Scheduling {
    /// The calling thread's scheduling, read back from the kernel.
    pub fn of_this_thread() -> Scheduling {
        let (policy, priority) = sys::current();
        let status = std::fs::read_to_string("/proc/thread-self/status").unwrap_or_default();
        let field = |name: &str| {
            status.lines().find_map(|l| l.strip_prefix(name)).map(|v| v.trim().to_string()).unwrap_or_default()
        };
        let locked_kb: u64 = field("VmLck:").trim_end_matches("kB").trim().parse().unwrap_or(0);
        Scheduling {
            policy: policy_name(policy).into(),
            priority,
            memory_locked: locked_kb > 0,
            cores: field("Cpus_allowed_list:"),
        }
    }

    /// Whether it ran under a real-time policy.
    pub fn is_realtime(&self) -> bool {
        matches!(self.policy.as_str(), "fifo" | "rr")
    }
}

fn policy_name(policy: i32) -> &'static str {
    match policy {
        libc::SCHED_OTHER => "other",
        libc::SCHED_FIFO => "fifo",
        libc::SCHED_RR => "rr",
        libc::SCHED_BATCH => "batch",
        libc::SCHED_IDLE => "idle",
        6 => "deadline",
        _ => "unknown",
    }
}

/// How to permit real-time scheduling, for the error messages.
pub const HOW_TO_PERMIT: &str = "permit it with an rtprio limit for the user (a file in /etc/security/limits.d \
     with `USER - rtprio 49` and `USER - memlock unlimited`, then log in again), or run as root; \
     in a container, start it with --cap-add SYS_NICE --cap-add IPC_LOCK (and a real-time budget \
     in its cgroup). Or pass --allow-normal-priority to run at normal priority, said in the report";

/// Puts the calling thread under SCHED_FIFO at `priority` (threads it starts later run at normal
/// priority), locks the process's memory, present and future, and pre-faults the stack.
pub fn enter(priority: u8) -> Result<Scheduling> {
    if priority == 0 || priority > MAX_PRIORITY {
        bail!("real-time priority {priority}: must be 1..={MAX_PRIORITY}");
    }
    sys::set_fifo(priority)
        .map_err(|e| anyhow::anyhow!("real-time priority {priority} (SCHED_FIFO) refused: {e}; {HOW_TO_PERMIT}"))?;
    if let Err(e) = memory_lock_permitted().and_then(|()| {
        nix::sys::mman::mlockall(nix::sys::mman::MlockAllFlags::MCL_CURRENT | nix::sys::mman::MlockAllFlags::MCL_FUTURE)
            .map_err(|e| anyhow::anyhow!("mlockall: {e}"))
    }) {
        sys::set_normal();
        bail!("locking the memory of a real-time process refused: {e:#}; {HOW_TO_PERMIT}");
    }
    prefault_stack();
    Ok(Scheduling::of_this_thread())
}

/// Puts the calling thread under SCHED_FIFO at `priority`, without [`enter`]'s checks, memory
/// lock and pre-faulting: what the event loop's pre-wake does around its spin in a process that
/// has entered real time ([`crate::event_loop::SPIN_PRIORITY`]).
pub fn set_fifo_priority(priority: u8) -> std::io::Result<()> {
    sys::set_fifo(priority)
}

/// Whether this process may lock all its memory without running out of its limit later: with
/// CAP_IPC_LOCK or an unlimited `memlock` limit. (A finite limit would let `mlockall` succeed
/// now and make a later allocation fail in the middle of the run.)
fn memory_lock_permitted() -> Result<()> {
    let (soft, _) = nix::sys::resource::getrlimit(nix::sys::resource::Resource::RLIMIT_MEMLOCK)
        .map_err(|e| anyhow::anyhow!("reading the memlock limit: {e}"))?;
    if soft == nix::sys::resource::RLIM_INFINITY || has_capability(CAP_IPC_LOCK) {
        return Ok(());
    }
    bail!("the memlock limit is {} KiB, not unlimited, and the process lacks CAP_IPC_LOCK", soft / 1024)
}

const CAP_IPC_LOCK: u32 = 14;

fn has_capability(bit: u32) -> bool {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("CapEff:"))
        .and_then(|v| u64::from_str_radix(v.trim(), 16).ok())
        .is_some_and(|caps| caps & (1 << bit) != 0)
}

/// Puts the calling thread under SCHED_IDLE: it runs only when nothing else wants its core
/// (any other thread that wakes there preempts it at once). Needs no permission.
pub fn enter_idle_policy() -> Result<()> {
    sys::set_idle().map_err(|e| anyhow::anyhow!("SCHED_IDLE refused: {e}"))
}

/// Whether a process started from here may enter real time at `priority`: tried on a scratch
/// thread, which ends right after. The error says why not and how to permit it.
pub fn check_permitted(priority: u8) -> Result<()> {
    let tried = std::thread::spawn(move || -> Result<()> {
        sys::set_fifo(priority).map_err(|e| anyhow::anyhow!("SCHED_FIFO at priority {priority} refused: {e}"))?;
        memory_lock_permitted()
    })
    .join()
    .map_err(|_| anyhow::anyhow!("the real-time check panicked"))?;
    tried.map_err(|e| anyhow::anyhow!("{e:#}; {HOW_TO_PERMIT}"))
}

#[inline(never)]
fn prefault_stack() {
    // One write per page; black_box keeps the compiler from dropping them.
    let mut stack = [0u8; PREFAULT_STACK];
    for i in (0..PREFAULT_STACK).step_by(4096) {
        stack[i] = 1;
    }
    std::hint::black_box(&mut stack);
}

/// The two system calls nix does not wrap.
#[allow(unsafe_code)]
mod sys {
    /// SCHED_FIFO at `priority` for the calling thread, reset to normal in what it creates.
    pub fn set_fifo(priority: u8) -> std::io::Result<()> {
        let param = libc::sched_param { sched_priority: i32::from(priority) };
        // SAFETY: `param` is a valid sched_param for the call's duration; pid 0 is this thread.
        let r = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO | libc::SCHED_RESET_ON_FORK, &param) };
        if r == 0 { Ok(()) } else { Err(std::io::Error::last_os_error()) }
    }

    /// SCHED_IDLE for the calling thread.
    pub fn set_idle() -> std::io::Result<()> {
        let param = libc::sched_param { sched_priority: 0 };
        // SAFETY: as above.
        let r = unsafe { libc::sched_setscheduler(0, libc::SCHED_IDLE, &param) };
        if r == 0 { Ok(()) } else { Err(std::io::Error::last_os_error()) }
    }

    /// Back to the normal policy (after a refused memory lock).
    pub fn set_normal() {
        let param = libc::sched_param { sched_priority: 0 };
        // SAFETY: as above.
        unsafe { libc::sched_setscheduler(0, libc::SCHED_OTHER, &param) };
    }

    /// The calling thread's policy (without the reset-on-fork flag) and real-time priority.
    pub fn current() -> (i32, u8) {
        // SAFETY: pid 0 is this thread; `param` is written by the kernel.
        let policy = unsafe { libc::sched_getscheduler(0) } & !libc::SCHED_RESET_ON_FORK;
        let mut param = libc::sched_param { sched_priority: 0 };
        // SAFETY: as above.
        unsafe { libc::sched_getparam(0, &mut param) };
        (policy, u8::try_from(param.sched_priority).unwrap_or(0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_priority_out_of_range_is_refused_and_nothing_changes() {
        for p in [0, MAX_PRIORITY + 1] {
            let e = enter(p).expect_err("out of range");
            assert!(e.to_string().contains(&format!("1..={MAX_PRIORITY}")), "{e}");
        }
        assert_eq!(Scheduling::of_this_thread().policy, "other");
    }

    #[test]
    fn a_thread_entering_real_time_reports_it_and_its_new_threads_run_normally() {
        let r = std::thread::spawn(|| {
            let s = match enter(10) {
                Ok(s) => s,
                // Not permitted here: the error must say how to permit it.
                Err(e) => return Err(e.to_string()),
            };
            let child = std::thread::spawn(Scheduling::of_this_thread).join().expect("child thread");
            Ok((s, Scheduling::of_this_thread(), child))
        })
        .join()
        .expect("thread");
        match r {
            Ok((entered, now, child)) => {
                assert_eq!((entered.policy.as_str(), entered.priority, entered.memory_locked), ("fifo", 10, true));
                assert_eq!(now, entered);
                assert_eq!((child.policy.as_str(), child.priority), ("other", 0));
                assert!(check_permitted(10).is_ok());
            }
            Err(e) => {
                assert!(e.contains("rtprio") && e.contains("--allow-normal-priority"), "{e}");
                assert!(check_permitted(10).is_err());
            }
        }
    }
}
