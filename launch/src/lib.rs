//! The `tct` command-line tool.
//!
//! The experiment itself is `tct_experiment` (one process, no iceoryx2) and the robot emulator
//! `robot_emulator` (its own crate and binary); this crate is the command line and what only it
//! does: the process graph over iceoryx2 and zenoh, the benchmarks, the monitor.
//!
//! # Layout
//! From the bottom up; each module uses only those above it, so none imports one that imports it.
//! - [`output`]: JSON output files (checked first, written whole) and the progress.
//! - [`runs`]: the run directories that keep every run's results, `tct runs`.
//! - [`record`]: MCAP recordings of a run (`tct launch --record`, `tct record info`).
//! - [`live`]: the live view, a Foxglove WebSocket server of the running graph (`--foxglove`).
//! - [`pipeline`]: `tct launch`, the multi-process graph over iceoryx2.
//! - [`bench`]: `tct bench latency`, the raw iceoryx2 baseline beside the pipeline.
//! - [`bench_cross`]: `tct bench cross-host`, the hops between hosts beside raw zenoh.
//! - [`table5`]: `tct table5`, the paper's hardware experiment through the emulator.
//! - [`monitor`]: `tct monitor`, the graph seen over zenoh.
//! - [`commands`]: one module per subcommand: its options, and what it runs and prints.
//! - [`cli`]: the command line: the subcommands and their dispatch.

#![warn(missing_docs)]

pub mod bench;
pub mod bench_cross;
pub mod bench_floor;
pub mod cli;
pub mod commands;
pub mod live;
pub mod monitor;
pub mod output;
pub mod pipeline;
pub mod record;
pub mod runs;
pub mod table5;

/// Entry point of the `tct` binary.
pub fn main_entry() -> std::process::ExitCode {
    use clap::Parser;
    match cli::run(cli::Cli::parse()) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// The cores this process may run on (1 if that cannot be told).
pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}
