//! The robot-gateway process.

use clap::Parser;

fn main() -> std::process::ExitCode {
    tct_runtime::stage::main_of(tct_interfaces::msg::ProcessKind::RobotGateway, || {
        robot_gateway::process::run(&robot_gateway::process::Args::parse())
    })
}
