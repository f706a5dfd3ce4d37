//! The robot-gateway process.

use clap::Parser;

fn main() -> std::process::ExitCode {
    let args = robot_gateway::process::Args::parse();
    tct_runtime::stage::main_of(tct_interfaces::msg::ProcessKind::RobotGateway, || robot_gateway::process::run(&args))
}
