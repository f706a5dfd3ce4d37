//! The emulator's command line: `robot-emulator` and `tct robot-emulator` take these options,
//! `tct table5` the sensor, motor and fault ones ([`FaultArgs`]).

use crate::emulator::{DEFAULT, Drive, Emulator, EmulatorConfig};
use anyhow::{Context, Result, bail};
use std::io::Write;
use std::net::ToSocketAddrs;
use std::path::PathBuf;
use std::time::Duration;
use tct_interfaces::robot_link::auth::LinkKey;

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
            key: None,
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
    /// The key shared with the gateway (`tct robot-key FILE`): the link is version 2, and
    /// only a host that proves it has the key is served. Without it, version 1 (nothing
    /// authenticated), on loopback only unless --insecure.
    #[arg(long, value_name = "FILE")]
    pub key: Option<PathBuf>,
    /// Listen off loopback without a key (version 1: any host that reaches the port can drive the
    /// robot).
    #[arg(long)]
    pub insecure: bool,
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
    let mut cfg = a.faults.config(a.drive)?;
    cfg.key = a.key.as_deref().map(LinkKey::load).transpose()?;
    let listen = a
        .listen
        .to_socket_addrs()
        .with_context(|| format!("--listen {}", a.listen))?
        .next()
        .with_context(|| format!("--listen {}: no address", a.listen))?;
    if cfg.key.is_none() && !listen.ip().is_loopback() {
        // docs/robot-link.md, "Who may drive the robot".
        if !a.insecure {
            bail!(
                "--listen {} is not loopback and no --key was given: without a key the robot link authenticates \
                 nothing (version 1), so any host that reaches this port could drive the robot; give the key the \
                 gateway has (`tct robot-key FILE` makes one), or --insecure to listen without one",
                a.listen
            );
        }
        eprintln!(
            "warning: listening on {listen} without a key (--insecure): any host that reaches this port can drive the \
             robot; keep it on a network only the gateway's host reaches"
        );
    }
    // Exactly the address checked (a name may resolve to others too).
    let emu = Emulator::start(&listen.to_string(), cfg, a.target_cm)?;
    println!("robot emulator listening on {}", emu.addr);
    match &a.key {
        Some(path) => println!("robot link version 2: only a host with the key of {} is served", path.display()),
        None => println!("robot link version 1: no key, nothing authenticated"),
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
