//! The sensor-ingest process.

use clap::Parser;

fn main() -> std::process::ExitCode {
    tct_runtime::stage::main_of(tct_interfaces::msg::ProcessKind::SensorIngest, || {
        sensor_ingest::process::run(&sensor_ingest::process::Args::parse())
    })
}
