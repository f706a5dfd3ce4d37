//! The tct-brain process.

use clap::Parser;

fn main() -> std::process::ExitCode {
    tct_runtime::stage::main_of(tct_interfaces::msg::ProcessKind::TctBrain, || {
        tct_brain::process::run(&tct_brain::process::Args::parse())
    })
}
