//! The sensor-ingest process.

use clap::Parser;

fn main() -> std::process::ExitCode {
    let args = sensor_ingest::process::Args::parse();
    tct_runtime::stage::main_of(tct_interfaces::msg::ProcessKind::SensorIngest, || sensor_ingest::process::run(&args))
}
