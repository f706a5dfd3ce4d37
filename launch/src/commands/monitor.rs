//! `tct monitor`: watch a running graph over zenoh ([`crate::monitor`]), read-only.

use crate::pipeline::graph::LOCAL_ZENOH_ENDPOINT;
use anyhow::bail;
use clap::Args;
use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use tct_interfaces::defaults;

/// The options of `tct monitor`.
#[derive(Debug, Args)]
pub struct MonitorArgs {
    /// The graph's zenoh endpoint (repeatable).
    #[arg(long, value_name = "ENDPOINT", default_value = LOCAL_ZENOH_ENDPOINT)]
    connect: Vec<String>,
    /// Robot id (`tct launch --robot-id`).
    #[arg(long, default_value = defaults::ROBOT_ID, value_parser = crate::commands::common::robot_id_arg)]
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

/// `--window-s`: finite, in (0, [`defaults::MAX_RUN_S`]] s like the CLI's other durations
/// (beyond, a number is a typo, and no `Duration` holds infinity).
fn window(s: f64) -> anyhow::Result<std::time::Duration> {
    let max = defaults::MAX_RUN_S;
    if !(s > 0.0 && s <= max) {
        bail!("--window-s must be in (0, {max:e}] s, got {s}");
    }
    Ok(std::time::Duration::from_secs_f64(s))
}

/// Runs `tct monitor`: a snapshot at a time until Ctrl-C (or one, `--once`).
pub fn run(a: MonitorArgs) -> anyhow::Result<()> {
    let window = window(a.window_s)?;
    let session = crate::monitor::session(&a.connect, a.zenoh_config.as_deref(), a.tls_dir.as_deref())?;
    tct_runtime::signals::install()?;
    // The screen is cleared between snapshots on a terminal only; into a file or a pipe they
    // follow one another, a blank line apart, with no control codes.
    let terminal = std::io::stdout().is_terminal();
    let mut first = true;
    loop {
        let snap = crate::monitor::snapshot(&session, &a.robot, window)?;
        if a.json {
            println!("{}", serde_json::to_string_pretty(&snap)?);
        } else {
            if !a.once && terminal {
                print!("\x1b[2J\x1b[H");
            } else if !first {
                println!();
            }
            print!("{}", crate::monitor::render(&snap));
        }
        first = false;
        std::io::stdout().flush()?;
        if a.once {
            // A snapshot of nothing says so by its exit code too: a wrong --robot or --connect
            // is not a graph that runs.
            if nothing_answered(&snap) {
                bail!(
                    "nothing of robot {:?} answered within {} s at {}: is `tct launch --robot-id {}` running there?",
                    a.robot,
                    a.window_s,
                    if a.connect.is_empty() { LOCAL_ZENOH_ENDPOINT.to_string() } else { a.connect.join(", ") },
                    a.robot
                );
            }
            return Ok(());
        }
        if tct_runtime::signals::requested() {
            return Ok(());
        }
    }
}

/// No process, bridge or robot state of the robot was seen.
fn nothing_answered(s: &crate::monitor::Snapshot) -> bool {
    s.alive.is_empty() && s.processes.is_empty() && s.bridges.is_empty() && s.robot_state.is_none() && s.brain.is_none()
}

#[cfg(test)]
mod tests {
    /// --window-s is bounded: 0, negative, NaN, infinite and absurd values are refused with a
    /// message, never a panic.
    #[test]
    fn the_window_is_bounded() {
        assert_eq!(super::window(1.5).expect("valid"), std::time::Duration::from_millis(1500));
        assert!(super::window(1e8).is_ok());
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e300, 1.0e8 + 1.0] {
            let e = super::window(bad).expect_err("refused").to_string();
            assert!(e.contains("--window-s must be in (0, 1e8] s"), "{bad}: {e}");
        }
    }
}
