//! The dopamine process.

use clap::Parser;

fn main() -> std::process::ExitCode {
    tct_runtime::stage::main_of(tct_interfaces::msg::ProcessKind::Dopamine, || {
        dopamine::process::run(&dopamine::process::Args::parse())
    })
}
