//! `tct record info`: what a recording (`tct launch --record`) holds ([`crate::record::read`]).

use clap::{Args, Subcommand};
use std::path::PathBuf;

/// The subcommands of `tct record`.
#[derive(Debug, Subcommand)]
pub enum RecordCommand {
    /// Check a recording whole (every chunk's CRC and compression) and print its channels,
    /// message counts, cycles, time span, the run's configuration and the attachments; a
    /// truncated or corrupt file is refused (exit 1), saying how much of it is readable.
    Info(InfoArgs),
}

/// The options of `tct record info`.
#[derive(Debug, Args)]
pub struct InfoArgs {
    /// The MCAP file.
    file: PathBuf,
    /// Print it as JSON instead.
    #[arg(long)]
    json: bool,
    /// Print only the recorded run's configuration (its config.toml, for `--config` of a
    /// replay into the same brain).
    #[arg(long, conflicts_with = "json")]
    config: bool,
}

/// Runs `tct record ...`.
pub fn run(c: RecordCommand) -> anyhow::Result<()> {
    match c {
        RecordCommand::Info(a) => {
            let r = crate::record::read::Recording::open(&a.file)?;
            if a.config {
                let c = r
                    .attachment(crate::record::CONFIG_ATTACHMENT)?
                    .ok_or_else(|| anyhow::anyhow!("{} has no config.toml attached", a.file.display()))?;
                print!("{}", String::from_utf8_lossy(&c));
            } else if a.json {
                println!("{}", serde_json::to_string_pretty(&r.info)?);
            } else {
                print!("{}", crate::record::read::describe(&r.info));
            }
            Ok(())
        }
    }
}
