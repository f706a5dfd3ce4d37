//! `robot-emulator`: the emulated Tabrizbot on TCP until Ctrl-C (the same as `tct robot-emulator`).

use clap::Parser;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// A TCP server that behaves like the Tabrizbot's firmware (Algorithm A1): ultrasonic sensors,
/// motors, watchdog, and injectable link faults; runs until Ctrl-C.
#[derive(Debug, Parser)]
#[command(name = "robot-emulator", version)]
struct Cli {
    #[command(flatten)]
    args: robot_emulator::EmulatorArgs,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        if let Err(e) = signal_hook::flag::register(sig, Arc::clone(&stop)) {
            eprintln!("error: installing the signal handler: {e}");
            return ExitCode::FAILURE;
        }
    }
    match robot_emulator::cli::run(&cli.args, || stop.load(Ordering::Relaxed)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
