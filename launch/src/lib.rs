//! The `tct` command-line tool.
//!
//! # Layout
//! - [`cli`]: argument parsing and the subcommands.
//! - [`config`]: the experiment's configuration and its named regimes.
//! - [`closed_loop`]: the five stage libraries wired directly in one process.
//! - [`training`], [`evaluation`], [`experiment`]: `tct experiment`.
//! - [`pipeline`]: `tct launch`, the multi-process graph over iceoryx2.
//! - [`emulator`]: `tct robot-emulator`, the Tabrizbot's firmware over TCP.
//! - [`table5`]: `tct table5`, the paper's hardware experiment through the emulator.
//! - [`monitor`]: `tct monitor`, the graph seen over zenoh.
//! - [`bench`]: `tct bench latency`, the raw iceoryx2 baseline beside the pipeline.
//! - [`report`]: the result table; [`stats`]: the paired t-test; [`summary`]: many runs in one
//!   table.

#![warn(missing_docs)]

pub mod bench;
pub mod bench_cross;
pub mod cli;
pub mod closed_loop;
pub mod config;
pub mod emulator;
pub mod evaluation;
pub mod experiment;
pub mod monitor;
pub mod pipeline;
pub mod report;
pub mod stats;
pub mod summary;
pub mod table5;
pub mod training;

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
