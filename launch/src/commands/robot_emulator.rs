//! `tct robot-emulator`: the emulated Tabrizbot on TCP until Ctrl-C, the same as the
//! `robot-emulator` binary (`robot_emulator::cli`).

/// Runs `tct robot-emulator` until SIGINT or SIGTERM.
pub fn run(a: robot_emulator::EmulatorArgs) -> anyhow::Result<()> {
    tct_runtime::signals::install()?;
    robot_emulator::cli::run(&a, tct_runtime::signals::requested)
}
