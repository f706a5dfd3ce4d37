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

// `print!` and `println!` for the whole crate (defined before its modules, so they shadow std's
// there): a closed stdout (`tct experiment ... | head`) drops the text instead of panicking, so
// a command still keeps its results and exits as it would.
macro_rules! print {
    ($($arg:tt)*) => {
        $crate::output::stdout(format_args!($($arg)*))
    };
}
macro_rules! println {
    () => {
        $crate::output::stdout(format_args!("\n"))
    };
    ($($arg:tt)*) => {
        $crate::output::stdout(format_args!("{}\n", format_args!($($arg)*)))
    };
}

// The same for `eprintln!`: progress and messages go to stderr, which is the
// same closed pipe under `tct experiment ... 2>&1 | head`; a write that fails there must not
// end a run that still has results to keep.
macro_rules! eprintln {
    () => {
        $crate::output::stderr(format_args!("\n"))
    };
    ($($arg:tt)*) => {
        $crate::output::stderr(format_args!("{}\n", format_args!($($arg)*)))
    };
}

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

/// The exit code of a command line that does not parse (sysexits' EX_USAGE).
pub const USAGE: u8 = 64;

/// Entry point of the `tct` binary.
pub fn main_entry() -> std::process::ExitCode {
    use clap::Parser;
    let cli = match cli::Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            // Help and version on stdout, exit 0; a command line that does not parse on stderr,
            // exit 64 (EX_USAGE) rather than clap's 2, which is a `degraded` run's.
            let _ = e.print();
            return if e.use_stderr() { std::process::ExitCode::from(USAGE) } else { std::process::ExitCode::SUCCESS };
        }
    };
    match cli::run(cli) {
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
