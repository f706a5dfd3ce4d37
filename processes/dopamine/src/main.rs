//! The dopamine process.

use clap::Parser;

fn main() -> std::process::ExitCode {
    let args = dopamine::process::Args::parse();
    tct_runtime::stage::main_of(tct_interfaces::msg::ProcessKind::Dopamine, || dopamine::process::run(&args))
}
