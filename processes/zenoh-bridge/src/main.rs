//! The zenoh-bridge process.

use clap::Parser;

fn main() -> std::process::ExitCode {
    let args = zenoh_bridge::Args::parse();
    tct_runtime::stage::main_of(tct_interfaces::msg::ProcessKind::ZenohBridge, || zenoh_bridge::run(&args))
}
