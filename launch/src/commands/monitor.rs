//! `tct monitor`: watch a running graph over zenoh ([`crate::monitor`]), read-only.

use crate::pipeline::graph::LOCAL_ZENOH_ENDPOINT;
use anyhow::bail;
use clap::Args;
use std::io::Write;
use std::path::PathBuf;
use tct_interfaces::defaults;

/// The options of `tct monitor`.
#[derive(Debug, Args)]
pub struct MonitorArgs {
    /// The graph's zenoh endpoint (repeatable).
    #[arg(long, value_name = "ENDPOINT", default_value = LOCAL_ZENOH_ENDPOINT)]
    connect: Vec<String>,
    /// Robot id (`tct launch --robot-id`).
    #[arg(long, default_value = defaults::ROBOT_ID)]
    robot: String,
    /// One snapshot, then exit.
    #[arg(long)]
    once: bool,
    /// Print the snapshot as JSON.
    #[arg(long)]
    json: bool,
    /// How long each snapshot watches the data keys, s.
    #[arg(long, default_value_t = 1.5)]
    window_s: f64,
    /// A zenoh configuration (JSON5) to start from, e.g. launch/zenoh/monitor.json5.
    #[arg(long, value_name = "PATH")]
    zenoh_config: Option<PathBuf>,
    /// Mutual TLS as a monitor with the certificates in this directory (`tct tls-certs`);
    /// connect to a tls/HOST:PORT endpoint.
    #[arg(long, value_name = "DIR")]
    tls_dir: Option<PathBuf>,
}

/// Runs `tct monitor`: a snapshot at a time until Ctrl-C (or one, `--once`).
pub fn run(a: MonitorArgs) -> anyhow::Result<()> {
    if !tct_interfaces::zenoh_keys::valid_robot(&a.robot) {
        bail!("--robot {:?}: letters, digits, '-' and '_' only", a.robot);
    }
    if !(a.window_s > 0.0) {
        bail!("--window-s must be > 0");
    }
    let window = std::time::Duration::from_secs_f64(a.window_s);
    let session = crate::monitor::session(&a.connect, a.zenoh_config.as_deref(), a.tls_dir.as_deref())?;
    tct_runtime::signals::install()?;
    loop {
        let snap = crate::monitor::snapshot(&session, &a.robot, window)?;
        if a.json {
            println!("{}", serde_json::to_string_pretty(&snap)?);
        } else {
            if !a.once {
                print!("\x1b[2J\x1b[H");
            }
            print!("{}", crate::monitor::render(&snap));
        }
        std::io::stdout().flush()?;
        if a.once || tct_runtime::signals::requested() {
            return Ok(());
        }
    }
}
