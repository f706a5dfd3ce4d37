//! `tct`: see the library for the commands.

fn main() -> std::process::ExitCode {
    tct::main_entry()
}
