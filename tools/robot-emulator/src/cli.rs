//! The emulator's command line: `robot-emulator` and `tct robot-emulator` take these options,
//! `tct table5` the sensor, motor and fault ones ([`FaultArgs`]).

use crate::emulator::{DEFAULT, Drive, Emulator, EmulatorConfig};
use anyhow::{Context, Result, bail};
use std::io::Write;
use std::path::PathBuf;
use std::time::Duration;

/// Sensor, motor and link fault settings.
#[derive(Debug, Clone, clap::Args)]
pub struct FaultArgs {
    /// Ultrasonic range, cm (out of range reads as the maximum).
    #[arg(long, default_value_t = DEFAULT.range_cm)]
    pub range_cm: f32,
    /// Sensor noise, sd in cm.
    #[arg(long, default_value_t = DEFAULT.noise_cm)]
    pub noise_cm: f32,
    /// How long the motors run after each command before they stop, ms.
    #[arg(long, default_value_t = DEFAULT.burst_ms)]
    pub burst_ms: u64,
    /// Motors off when no command came for this long, ms.
    #[arg(long, default_value_t = DEFAULT.watchdog_ms)]
    pub watchdog_ms: u64,
    /// Extra delay before each reply, ms.
    #[arg(long, default_value_t = DEFAULT.latency_ms)]
    pub latency_ms: f64,
    /// Uniform jitter on that delay, ± ms.
    #[arg(long, default_value_t = DEFAULT.jitter_ms)]
    pub jitter_ms: f64,
    /// Probability that a reply is lost.
    #[arg(long, default_value_t = DEFAULT.loss)]
    pub loss: f64,
    /// Probability that a reply is corrupted or replaced by garbage.
    #[arg(long, default_value_t = DEFAULT.corrupt)]
    pub corrupt: f64,
    /// Within this distance the robot is at the target, cm.
    #[arg(long, default_value_t = DEFAULT.target_radius_cm)]
    pub target_radius_cm: f32,
    /// Seed of the noise and the faults.
    #[arg(long, default_value_t = DEFAULT.seed)]
    pub emulator_seed: u64,
}

impl FaultArgs {
    /// The emulator's configuration for a robot with `drive`, checked.
    pub fn config(&self, drive: Drive) -> Result<EmulatorConfig> {
        for (p, name) in [(self.loss, "--loss"), (self.corrupt, "--corrupt")] {
            if !(0.0..=1.0).contains(&p) {
                bail!("{name} must be a probability in [0, 1]");
            }
        }
        if !(self.range_cm > 0.0 && self.noise_cm >= 0.0 && self.latency_ms >= 0.0 && self.jitter_ms >= 0.0) {
            bail!("--range-cm must be > 0 and --noise-cm, --latency-ms, --jitter-ms >= 0");
        }
        if !(self.target_radius_cm.is_finite() && self.target_radius_cm >= 0.0) {
            bail!("--target-radius-cm must be a finite number >= 0, got {}", self.target_radius_cm);
        }
        if self.burst_ms == 0 || self.watchdog_ms == 0 {
            bail!("--burst-ms and --watchdog-ms must be > 0");
        }
        Ok(EmulatorConfig {
            drive,
            range_cm: self.range_cm,
            noise_cm: self.noise_cm,
            burst_ms: self.burst_ms,
            watchdog_ms: self.watchdog_ms,
            latency_ms: self.latency_ms,
            jitter_ms: self.jitter_ms,
            loss: self.loss,
            corrupt: self.corrupt,
            target_radius_cm: self.target_radius_cm,
            seed: self.emulator_seed,
        })
    }
}

/// The emulator's whole command line.
#[derive(Debug, Clone, clap::Args)]
pub struct EmulatorArgs {
    /// Address to listen on.
    #[arg(long, default_value = "127.0.0.1:7878")]
    pub listen: String,
    /// The robot's body.
    #[arg(long, value_enum, default_value_t = DEFAULT.drive)]
    pub drive: Drive,
    /// Where the target is: this far to the robot's right, cm (negative: left).
    #[arg(long, default_value_t = 30.0, allow_negative_numbers = true)]
    pub target_cm: f32,
    /// Append every event as a JSON line to this file.
    #[arg(long, value_name = "PATH")]
    pub log: Option<PathBuf>,
    /// Sensor, motor and link fault settings.
    #[command(flatten)]
    pub faults: FaultArgs,
}

/// Runs the emulator until `stop` says so (the caller's signal handling), printing every event
/// (and appending it to `--log` as a JSON line).
pub fn run(a: &EmulatorArgs, stop: impl Fn() -> bool) -> Result<()> {
    let cfg = a.faults.config(a.drive)?;
    let emu = Emulator::start(&a.listen, cfg, a.target_cm)?;
    println!("robot emulator listening on {}", emu.addr);
    if !emu.addr.ip().is_loopback() {
        // The link has no authentication (docs/robot-link.md, "Who may drive the robot").
        eprintln!(
            "warning: listening on {}, not loopback: the robot link has no authentication, so any host that reaches \
             this port can drive the robot; keep it on a network only the gateway's host reaches",
            emu.addr
        );
    }
    let mut log = match &a.log {
        Some(p) => Some(
            std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(p)
                .with_context(|| format!("opening {}", p.display()))?,
        ),
        None => None,
    };
    let mut shown = 0;
    loop {
        let events: Vec<_> = {
            let s = emu.state.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
            s.events[shown..].to_vec()
        };
        shown += events.len();
        for e in events {
            println!("{:10.1} ms  {}", e.t_ms, e.what);
            if let Some(f) = log.as_mut() {
                writeln!(f, "{}", serde_json::to_string(&e)?)?;
            }
        }
        std::io::stdout().flush()?;
        if stop() {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    emu.shutdown();
    Ok(())
}
