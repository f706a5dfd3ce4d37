//! `tct robot-key FILE`: a new key for the robot link's version 2 (docs/robot-link.md).

use anyhow::Result;
use std::path::PathBuf;
use tct_interfaces::robot_link::auth::LinkKey;

/// The options of `tct robot-key`.
#[derive(Debug, clap::Args)]
pub struct RobotKeyArgs {
    /// The new key file (never overwritten; only its owner may read it).
    #[arg(value_name = "FILE")]
    path: PathBuf,
}

/// Writes a new key and says where it goes.
pub fn run(a: RobotKeyArgs) -> Result<()> {
    LinkKey::generate()?.write_new(&a.path)?;
    let p = a.path.display();
    println!("wrote a new robot link key to {p} (mode 600)");
    println!(
        "give the same key to the robot (its firmware, or `tct robot-emulator --key {p}`) and to the gateway's host"
    );
    println!(
        "(`tct launch --gateway hardware --robot HOST:PORT --robot-key {p} ...`); whoever has it can drive the robot"
    );
    Ok(())
}
