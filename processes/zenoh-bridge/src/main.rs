//! The zenoh-bridge process.

use clap::Parser;

fn main() -> std::process::ExitCode {
    tct_runtime::stage::main_of(tct_interfaces::msg::ProcessKind::ZenohBridge, || {
        zenoh_bridge::run(&zenoh_bridge::Args::parse())
    })
}
