//! What every process of the pipeline shares: the machinery around a process's computation,
//! never the computation itself (that is in the process's crate, plain code).
//!
//! # Layout
//! - [`args`]: the command-line options every process takes from the launcher.
//! - [`ipc`]: iceoryx2 node, typed publish/subscribe ports with an event for wake-ups.
//! - [`event_loop`]: blocking on a WaitSet (or spinning, opt-in), signals, stats ticks.
//! - [`stage`]: a one-input, one-output [`stage::Stage`] and the loop around it, the count of a
//!   processed cycle, the idle guard, a process's `main`.
//! - [`stats`]: the counters and the periodic statistics every process publishes.
//! - [`metrics`]: HDR latency histograms and their percentiles.
//! - [`summary`]: the JSON a process writes when it exits.
//! - [`prefix_files`]: the files iceoryx2 keeps for a prefix, matched exactly.
//! - [`signals`]: SIGINT/SIGTERM from a process's first instruction, alongside iceoryx2's handler.

pub mod args;
pub mod event_loop;
pub mod ipc;
pub mod metrics;
pub mod prefix_files;
pub mod signals;
pub mod stage;
pub mod stats;
pub mod summary;

pub use args::{Clock, CommonArgs};
pub use event_loop::{EventLoop, Flow};
pub use ipc::{Ipc, Receiver, Sender};
pub use metrics::Metrics;
pub use stats::{Counters, StatsPublisher};
pub use summary::Summary;

/// Tells the launcher that the process has created all its ports and is ready.
pub fn announce_ready(process: tct_interfaces::msg::ProcessKind) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{} {}", READY_LINE, process.name());
    let _ = out.flush();
}

/// The line a process prints on stdout when ready.
pub const READY_LINE: &str = "tct-ready";

/// Reads one section of the experiment configuration file the launcher wrote.
pub fn config_section<T: serde::de::DeserializeOwned>(path: &std::path::Path, section: &str) -> anyhow::Result<T> {
    use anyhow::Context;
    let text = std::fs::read_to_string(path).with_context(|| format!("reading config {}", path.display()))?;
    let table: toml::Table = toml::from_str(&text).with_context(|| format!("parsing config {}", path.display()))?;
    let value = table.get(section).with_context(|| format!("config {} has no [{section}]", path.display()))?;
    value.clone().try_into().with_context(|| format!("config {} section [{section}]", path.display()))
}
