//! What every process of the pipeline shares: the machinery around a process's computation,
//! never the computation itself (that is in the process's crate, plain code).
//!
//! # Layout
//! - [`args`]: the command-line options every process takes from the launcher.
//! - [`checkpoint`]: consistent checkpoints of a lockstep run, written and verified.
//! - [`handshake`]: what else a process and its launcher agree on: the ready line, the
//!   configuration file.
//! - [`ipc`]: iceoryx2 node, typed publish/subscribe ports with an event for wake-ups.
//! - [`event_loop`]: blocking on a WaitSet (or spinning, opt-in), signals, stats ticks.
//! - [`stage`]: a one-input, one-output [`stage::Stage`] and the loop around it, the count of a
//!   processed cycle, the idle guard, a process's `main`.
//! - [`stats`]: the counters and the periodic statistics every process publishes.
//! - [`metrics`]: HDR latency histograms and their percentiles.
//! - [`summary`]: the JSON a process writes when it exits.
//! - [`prefix_files`]: the files iceoryx2 keeps for a prefix, matched exactly.
//! - [`realtime`]: SCHED_FIFO, locked memory, and the scheduling read back for the summary.
//! - [`signals`]: SIGINT/SIGTERM from a process's first instruction, alongside iceoryx2's handler.

// `eprintln!` for the whole crate (before its modules, so it shadows std's there): a process's
// stderr is its launcher's, which may be a pipe that is gone (`tct launch ... 2>&1 | head`); a
// warning written there must not panic a process that drives the robot.
macro_rules! eprintln {
    ($($arg:tt)*) => {
        $crate::warn(format_args!($($arg)*))
    };
}

/// Writes one line to stderr; a stderr that is gone drops it (this crate's and the processes'
/// `eprintln!`).
pub fn warn(args: std::fmt::Arguments<'_>) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr().lock(), "{args}");
}

pub mod args;
pub mod checkpoint;
pub mod event_loop;
pub mod handshake;
pub mod ipc;
pub mod metrics;
pub mod prefix_files;
pub mod realtime;
pub mod signals;
pub mod stage;
pub mod stats;
pub mod summary;

pub use args::{Clock, CommonArgs};
pub use event_loop::{EventLoop, Flow};
pub use handshake::{READY_LINE, announce_ready, config_section};
pub use ipc::{Input, Ipc, Poller, Receiver, Sender};
pub use metrics::Metrics;
pub use stats::{Counters, StatsPublisher};
pub use summary::Summary;
