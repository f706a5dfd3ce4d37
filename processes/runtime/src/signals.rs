//! SIGINT and SIGTERM, handled from a process's first instruction.
//!
//! iceoryx2 keeps its own record of termination signals: the first time anything touches its
//! `SignalHandler` singleton (a WaitSet wait, `Node::wait`, or zeroing shared memory while a
//! service is created) it installs, for SIGINT, SIGTERM and ten other signals, a handler that
//! only stores the last signal, replacing whatever handler was there. Until that moment the
//! signals keep their default action: a Ctrl-C during start-up killed a process in the middle of
//! creating its iceoryx2 files, and the half-made files poisoned the prefix for every later
//! launch. That record is no reliable stop flag either: reading it clears it, and so does
//! creating shared memory (`SignalHandler::call_and_fetch`), so a signal that came during
//! start-up could be forgotten and the process would run on.
//!
//! [`install`] makes the two cooperate: it brings iceoryx2's handler up first, then puts a
//! signal-hook flag on top. signal-hook calls the handler it found, so iceoryx2 still sees every
//! signal (its WaitSets still wake with `TerminationRequest`), and [`requested`] stays true once a
//! signal came, whatever iceoryx2 did with its own copy.
//!
//! The launcher starts each process with SIGINT and SIGTERM blocked (the mask survives `exec`),
//! so a signal sent between `fork` and [`install`] waits instead of killing; [`install`] unblocks
//! them once the handlers exist, and a signal that waited is delivered then.

use iceoryx2_bb_posix::signal::SignalHandler;
use nix::sys::signal::{SigSet, SigmaskHow, Signal, sigprocmask};
use std::sync::Arc;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, Ordering};

/// The termination signals every process stops on.
pub const TERMINATION: [Signal; 2] = [Signal::SIGINT, Signal::SIGTERM];

static REQUESTED: OnceLock<Arc<AtomicBool>> = OnceLock::new();

/// The termination signals as a set (what the launcher blocks before `exec`).
pub fn termination_set() -> SigSet {
    let mut set = SigSet::empty();
    for s in TERMINATION {
        set.add(s);
    }
    set
}

/// Installs the SIGINT/SIGTERM handlers (see the module docs) and unblocks the two signals.
/// Idempotent; call it first thing in `main`.
pub fn install() -> anyhow::Result<()> {
    let mut result = Ok(());
    REQUESTED.get_or_init(|| {
        // Instantiates iceoryx2's singleton, which installs its handlers now, under ours, rather
        // than later over them. Nothing can have been recorded yet, so nothing is lost by the read.
        let _ = SignalHandler::last_signal();
        let flag = Arc::new(AtomicBool::new(false));
        for s in TERMINATION {
            if let Err(e) = signal_hook::flag::register(s as i32, Arc::clone(&flag)) {
                result = Err(anyhow::anyhow!("installing the {s} handler: {e}"));
            }
        }
        flag
    });
    result?;
    sigprocmask(SigmaskHow::SIG_UNBLOCK, Some(&termination_set()), None)
        .map_err(|e| anyhow::anyhow!("unblocking SIGINT/SIGTERM: {e}"))?;
    Ok(())
}

/// Whether SIGINT or SIGTERM came since [`install`] (false when it was not called).
pub fn requested() -> bool {
    REQUESTED.get().is_some_and(|f| f.load(Ordering::Relaxed))
}
