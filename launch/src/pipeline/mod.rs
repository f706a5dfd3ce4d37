//! `tct launch`: the five processes over iceoryx2, started from a graph file.
//!
//! From the bottom up (each module uses only those above it):
//! - [`graph`]: the graph file and its checks, and what each host of it runs.
//! - [`options`]: what a launch is asked to do, its defaults and their checks.
//! - [`process_settings`]: the launcher ↔ process contract: each process's settings, typed, and
//!   the one place they become its command line.
//! - [`realtime`]: `--realtime`: each process's priority, and whether the machine permits it.
//! - [`timing`]: the latency and deadline report from the processes' summaries.
//! - [`report`]: the `--report` JSON: outcome, the experiment's part, timing.
//! - [`cleanup`]: what dead processes and launchers left, removed.
//! - [`supervisor`]: starting, reaping and stopping one process.
//! - [`recovery`]: checkpoints, restarts from them, the chaos test.
//! - [`supervise`]: the whole run, from the graph to the report ([`run`]).

pub mod cleanup;
pub mod graph;
pub mod options;
pub mod process_settings;
pub mod realtime;
pub mod recovery;
pub mod report;
pub mod supervise;
pub mod supervisor;
pub mod timing;

pub use options::{GatewayBackend, LaunchOptions, Realtime};
pub use report::{LaunchReport, Outcome, RunPart};
pub use supervise::run;
