//! The motor-command process.

use clap::Parser;

fn main() -> std::process::ExitCode {
    tct_runtime::stage::main_of(tct_interfaces::msg::ProcessKind::MotorCommand, || {
        motor_command::process::run(&motor_command::process::Args::parse())
    })
}
