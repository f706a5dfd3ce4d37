//! The tct-brain process.

use clap::Parser;

fn main() -> std::process::ExitCode {
    let args = tct_brain::process::Args::parse();
    tct_runtime::stage::main_of(tct_interfaces::msg::ProcessKind::TctBrain, || tct_brain::process::run(&args))
}
