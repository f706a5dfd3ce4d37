//! The emulated robot: a TCP server that behaves like the Tabrizbot's firmware (paper
//! Algorithm A1), so the hardware path runs without the robot.
//!
//! Its tasks, as on the robot: read the two ultrasonic sensors (80 cm range, out of range
//! reported as the maximum, Gaussian noise), talk to the host (each command is answered at once
//! with a report), and drive the motors: both wheels alike in linear mode (Algorithm A1 drives
//! both motors with one speed), each on its own in wheels mode (differential drive, Table IV:
//! 15 cm wheel base, 560 RPM). It moves discontinuously, as the paper's robot does to absorb the
//! link latency: each command drives the motors for a burst and then stops them, covering the
//! distance the command asks for in one link period. A watchdog stops the motors when commands
//! stop coming. Faults can be injected on the link: latency, jitter, lost replies, corrupted
//! frames.

use anyhow::{Context, Result};
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::Serialize;
use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tct_interfaces::robot_link::auth::{self, Challenge, LinkKey};
use tct_interfaces::robot_link::{Command, Decoder, Encoder, Frame, LINK_PERIOD_MS, Mode, Report, status};

/// Table IV: distance between the wheels, cm.
pub const WHEEL_BASE_CM: f32 = 15.0;
/// Table IV: motor speed, RPM.
pub const MOTOR_RPM: f32 = 560.0;
/// Wheel diameter, cm (not in Table IV; an assumption of ours, a common 65 mm wheel).
pub const WHEEL_DIAMETER_CM: f32 = 6.5;

/// A host that sends nothing for this long is taken for gone and its connection closed (the
/// gateway sends a command every 100 ms, and at most a few periods none while the robot catches
/// up).
pub const HOST_SILENT: Duration = Duration::from_secs(2);
/// Top wheel speed, cm/s (560 RPM on a 6.5 cm wheel).
pub fn top_speed_cm_s() -> f32 {
    MOTOR_RPM / 60.0 * std::f32::consts::PI * WHEEL_DIAMETER_CM
}

/// The robot's body.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Drive {
    /// The linear robot: it moves along its right-left axis, where its two sensors look
    /// (Algorithm A1: one speed for both motors).
    Linear,
    /// Differential drive: it moves along its heading and turns with the wheel-speed
    /// difference; the sensors look to its right and left sides.
    DiffDrive,
}

/// How the emulator behaves.
#[derive(Debug, Clone)]
pub struct EmulatorConfig {
    /// The body.
    pub drive: Drive,
    /// Ultrasonic range, cm (SRF-04 on the robot: 80).
    pub range_cm: f32,
    /// Sensor noise, sd in cm.
    pub noise_cm: f32,
    /// How long the motors run after each command, ms (then they stop until the next one).
    pub burst_ms: u64,
    /// Motors off when no command came for this long, ms.
    pub watchdog_ms: u64,
    /// Extra delay before each reply, ms.
    pub latency_ms: f64,
    /// Uniform jitter added to the delay, ± ms.
    pub jitter_ms: f64,
    /// Probability that a reply is lost.
    pub loss: f64,
    /// Probability that a reply is corrupted (one byte flipped) or replaced by garbage.
    pub corrupt: f64,
    /// Within this distance of the target the robot is at the target, cm.
    pub target_radius_cm: f32,
    /// Seed of the noise and the faults.
    pub seed: u64,
    /// The key shared with the host: the link is version 2, and a host must prove it has the key
    /// before any of its commands is taken. Without it, version 1 (nothing authenticated).
    pub key: Option<LinkKey>,
}

/// The emulator's defaults: the Tabrizbot as the paper describes it, a clean link.
pub const DEFAULT: EmulatorConfig = EmulatorConfig {
    drive: Drive::Linear,
    range_cm: tct_interfaces::defaults::ROBOT_RANGE_CM,
    noise_cm: 0.3,
    burst_ms: 60,
    watchdog_ms: 200,
    latency_ms: 0.0,
    jitter_ms: 0.0,
    loss: 0.0,
    corrupt: 0.0,
    target_radius_cm: 2.0,
    seed: 1,
    key: None,
};

impl Default for EmulatorConfig {
    fn default() -> Self {
        DEFAULT
    }
}

/// The robot's body and surroundings.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Body {
    /// Position along the line (linear) or x, cm.
    pub x_cm: f32,
    /// y, cm (differential drive).
    pub y_cm: f32,
    /// Heading, rad (differential drive; it starts facing +y, so its right side is +x).
    pub heading: f32,
    /// Target x, cm.
    pub target_x_cm: f32,
    /// Target y, cm.
    pub target_y_cm: f32,
    /// Left and right wheel speeds now, cm/s.
    pub wheels_cm_s: (f32, f32),
    /// Whether the motors are driving.
    pub moving: bool,
}

impl Body {
    /// At rest at the origin, facing +y, with the target `target_x_cm` to its right (negative:
    /// left).
    fn at_origin(target_x_cm: f32) -> Body {
        Body {
            x_cm: 0.0,
            y_cm: 0.0,
            heading: std::f32::consts::FRAC_PI_2,
            target_x_cm,
            target_y_cm: 0.0,
            wheels_cm_s: (0.0, 0.0),
            moving: false,
        }
    }
}

/// Something that happened, for the event log and the tests.
#[derive(Debug, Clone, Serialize)]
pub struct Event {
    /// ms since the emulator started.
    pub t_ms: f64,
    /// ms since the Unix epoch (to line events up with other programs' clocks).
    pub unix_ms: f64,
    /// What.
    pub what: String,
}

/// Shared state of the emulator.
#[derive(Debug)]
pub struct State {
    /// The body.
    pub body: Body,
    /// When the last command arrived.
    pub last_command: Option<Instant>,
    /// When the current burst ends.
    pub burst_until: Option<Instant>,
    /// Whether the watchdog stopped the motors.
    pub watchdog_tripped: bool,
    /// When the robot first reached the target since the last placement.
    pub reached: Option<Instant>,
    /// When the target was placed.
    pub placed: Instant,
    /// Commands received.
    pub commands: u64,
    /// Replies sent.
    pub replies: u64,
    /// Connections accepted.
    pub connections: u64,
    /// Events.
    pub events: Vec<Event>,
    /// Whether the last command was Stop.
    pub host_stopped: bool,
    /// Whether the host stopped the robot (or went away) and has not driven it since.
    pub stopped_by_host: bool,
    start: Instant,
}

impl State {
    fn event(&mut self, what: String) {
        let t_ms = self.start.elapsed().as_secs_f64() * 1000.0;
        let unix_ms = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0.0, |d| d.as_secs_f64() * 1000.0);
        self.events.push(Event { t_ms, unix_ms, what });
    }
}

/// A running emulator.
#[derive(Debug, Clone)]
pub struct Emulator {
    /// Its state.
    pub state: Arc<Mutex<State>>,
    /// Where it listens.
    pub addr: std::net::SocketAddr,
    stop: Arc<AtomicBool>,
}

fn lock(s: &Mutex<State>) -> std::sync::MutexGuard<'_, State> {
    s.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

impl Emulator {
    /// Starts listening on `addr` (port 0: any free port) with the target `target_x_cm` away on
    /// the robot's right (negative: left).
    pub fn start(addr: &str, cfg: EmulatorConfig, target_x_cm: f32) -> Result<Emulator> {
        let listener = TcpListener::bind(addr).with_context(|| format!("listening on {addr}"))?;
        let addr = listener.local_addr()?;
        listener.set_nonblocking(true)?;
        let now = Instant::now();
        let state = Arc::new(Mutex::new(State {
            body: Body::at_origin(target_x_cm),
            last_command: None,
            burst_until: None,
            watchdog_tripped: false,
            reached: None,
            placed: now,
            commands: 0,
            replies: 0,
            connections: 0,
            events: Vec::new(),
            host_stopped: true,
            stopped_by_host: false,
            start: now,
        }));
        let stop = Arc::new(AtomicBool::new(false));
        let emu = Emulator { state, addr, stop };
        {
            let emu = emu.clone();
            let cfg = cfg.clone();
            std::thread::spawn(move || emu.motor_task(&cfg));
        }
        {
            let emu = emu.clone();
            std::thread::spawn(move || emu.accept_task(listener, cfg));
        }
        Ok(emu)
    }

    /// Stops it (closes the connection and the listener).
    pub fn shutdown(&self) {
        self.stop.store(true, Ordering::Relaxed);
    }

    /// Puts the robot at the origin and the target `target_x_cm` to its right (negative: left).
    pub fn place(&self, target_x_cm: f32) {
        let mut s = lock(&self.state);
        s.body = Body::at_origin(target_x_cm);
        s.burst_until = None;
        s.reached = None;
        s.placed = Instant::now();
        s.event(format!("placed target at {target_x_cm} cm"));
    }

    /// Time from placement to reaching the target, if it was reached.
    pub fn reached_after(&self) -> Option<Duration> {
        let s = lock(&self.state);
        s.reached.map(|r| r - s.placed)
    }

    /// The motor task: integrates the motion every 2 ms, ends bursts, runs the watchdog.
    fn motor_task(&self, cfg: &EmulatorConfig) {
        let dt = Duration::from_millis(2);
        let mut last = Instant::now();
        while !self.stop.load(Ordering::Relaxed) {
            std::thread::sleep(dt);
            let now = Instant::now();
            let h = (now - last).as_secs_f32();
            last = now;
            let mut s = lock(&self.state);
            let silent = s.last_command.is_none_or(|t| now - t > Duration::from_millis(cfg.watchdog_ms));
            if silent && s.body.moving && !s.watchdog_tripped {
                s.watchdog_tripped = true;
                s.burst_until = None;
                s.event("motors stopped: watchdog".into());
            }
            let driving = !silent && s.burst_until.is_some_and(|t| now < t);
            if !driving {
                if s.body.moving {
                    s.body.moving = false;
                }
                continue;
            }
            s.body.moving = true;
            let (vl, vr) = s.body.wheels_cm_s;
            let b = &mut s.body;
            let v = (vl + vr) / 2.0;
            match cfg.drive {
                // Along the right-left axis (+x is its right), as the linear world does.
                Drive::Linear => b.x_cm += v * h,
                Drive::DiffDrive => {
                    let w = (vr - vl) / WHEEL_BASE_CM;
                    let (sin, cos) = (b.heading + w * h / 2.0).sin_cos();
                    b.x_cm += v * h * cos;
                    b.y_cm += v * h * sin;
                    b.heading += w * h;
                }
            }
            let d = ((b.target_x_cm - b.x_cm).powi(2) + (b.target_y_cm - b.y_cm).powi(2)).sqrt();
            if d < cfg.target_radius_cm && s.reached.is_none() {
                s.reached = Some(now);
                let t = (now - s.placed).as_secs_f64();
                s.event(format!("at target after {t:.2} s"));
            }
        }
    }

    fn accept_task(&self, listener: TcpListener, cfg: EmulatorConfig) {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(cfg.seed);
        while !self.stop.load(Ordering::Relaxed) {
            match listener.accept() {
                Ok((stream, peer)) => {
                    {
                        let mut s = lock(&self.state);
                        s.connections += 1;
                        s.event(format!("host connected from {peer}"));
                    }
                    let _ = self.serve(stream, &cfg, &mut rng);
                    let mut s = lock(&self.state);
                    // Safety: no host, no motion.
                    s.burst_until = None;
                    s.host_stopped = true;
                    s.stopped_by_host = s.commands > 0;
                    s.event("host disconnected: motors stopped".into());
                }
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => std::thread::sleep(Duration::from_millis(5)),
                Err(_) => std::thread::sleep(Duration::from_millis(50)),
            }
        }
    }

    /// The communication task for one host connection: with a key, nothing the host sends is
    /// taken before it answered the challenge.
    fn serve(&self, mut stream: TcpStream, cfg: &EmulatorConfig, rng: &mut Xoshiro256PlusPlus) -> Result<()> {
        stream.set_nodelay(true)?;
        let noise = Normal::new(0.0f32, cfg.noise_cm.max(0.0)).context("noise")?;
        let (mut encoder, mut decoder) = match &cfg.key {
            None => (Encoder::Plain, Decoder::default()),
            Some(key) => match handshake(&mut stream, key) {
                Ok((mut encoder, decoder)) => {
                    // The robot confirms with its first report (sequence number 0), which only
                    // a robot with the key can seal: the host drives nothing before it.
                    // (Its noise from a copy of the generator: the faults and readings that
                    // follow are those of the seed, key or not.)
                    let report = sense(&lock(&self.state), 0, cfg, &noise, &mut rng.clone(), Instant::now());
                    stream.write_all(&encoder.encode(&Frame::Report(report)))?;
                    lock(&self.state).event("host authenticated".into());
                    (encoder, decoder)
                }
                Err(e) => {
                    lock(&self.state).event(format!("host refused: {e}; connection closed"));
                    return Ok(());
                }
            },
        };
        stream.set_read_timeout(Some(Duration::from_millis(20)))?;
        let mut buf = [0u8; 512];
        let top = top_speed_cm_s();
        let mut heard = Instant::now();
        while !self.stop.load(Ordering::Relaxed) {
            let n = match stream.read(&mut buf) {
                Ok(0) => return Ok(()),
                Ok(n) => n,
                Err(e) if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) => {
                    // A host that sends nothing is gone (a half-open connection would otherwise
                    // keep the next host from being served): close it.
                    if heard.elapsed() > HOST_SILENT {
                        lock(&self.state)
                            .event(format!("host silent for {} s: connection closed", HOST_SILENT.as_secs()));
                        return Ok(());
                    }
                    continue;
                }
                Err(e) => return Err(e.into()),
            };
            heard = Instant::now();
            decoder.push(&buf[..n]);
            while let Some(frame) = decoder.next_frame() {
                let Frame::Command(c) = frame else { continue };
                let report = self.apply(&c, cfg, top, &noise, rng);
                let delay = cfg.latency_ms
                    + if cfg.jitter_ms > 0.0 { rng.random_range(-cfg.jitter_ms..=cfg.jitter_ms) } else { 0.0 };
                if delay > 0.0 {
                    std::thread::sleep(Duration::from_secs_f64(delay / 1000.0));
                }
                if rng.random::<f64>() < cfg.loss {
                    continue;
                }
                let mut bytes = encoder.encode(&Frame::Report(report));
                if rng.random::<f64>() < cfg.corrupt {
                    if rng.random::<bool>() {
                        let i = rng.random_range(0..bytes.len());
                        bytes[i] ^= 1 << rng.random_range(0..8);
                    } else {
                        bytes = (0..rng.random_range(1..40)).map(|_| rng.random()).collect();
                    }
                }
                stream.write_all(&bytes)?;
                lock(&self.state).replies += 1;
            }
        }
        Ok(())
    }

    /// Takes a command (starts a burst) and reads the sensors for the reply. Only ever called
    /// for a command of an authenticated host when the emulator has a key.
    fn apply(
        &self,
        c: &Command,
        cfg: &EmulatorConfig,
        top: f32,
        noise: &Normal<f32>,
        rng: &mut Xoshiro256PlusPlus,
    ) -> Report {
        let now = Instant::now();
        let mut s = lock(&self.state);
        s.commands += 1;
        s.last_command = Some(now);
        if s.watchdog_tripped {
            s.watchdog_tripped = false;
            s.event("motors re-armed".into());
        }
        // The burst covers in `burst_ms` what the command asks for in one link period.
        let scale = LINK_PERIOD_MS as f32 / cfg.burst_ms.max(1) as f32;
        let cm = |mm: i16| (f32::from(mm) / 10.0 * scale).clamp(-top, top);
        let wheels = match c.mode {
            Mode::Stop => (0.0, 0.0),
            Mode::Linear => (cm(c.velocity_mm_s), cm(c.velocity_mm_s)),
            Mode::Wheels => (cm(c.left_mm_s), cm(c.right_mm_s)),
        };
        if c.mode == Mode::Stop && !s.host_stopped {
            s.event("motors stopped: host".into());
            s.stopped_by_host = true;
        } else if c.mode != Mode::Stop && s.stopped_by_host {
            s.event("motors driven again: host".into());
            s.stopped_by_host = false;
        }
        s.host_stopped = c.mode == Mode::Stop;
        s.body.wheels_cm_s = wheels;
        s.burst_until = (wheels != (0.0, 0.0)).then(|| now + Duration::from_millis(cfg.burst_ms));
        sense(&s, c.seq, cfg, noise, rng, now)
    }
}

/// The robot's report now: its two ultrasonic sensors (on the right and left sides) and its
/// status, answering the command `seq`.
fn sense(
    s: &State,
    seq: u32,
    cfg: &EmulatorConfig,
    noise: &Normal<f32>,
    rng: &mut Xoshiro256PlusPlus,
    now: Instant,
) -> Report {
    let b = s.body;
    let (dx, dy) = (b.target_x_cm - b.x_cm, b.target_y_cm - b.y_cm);
    let lateral = match cfg.drive {
        Drive::Linear => dx,
        // The right side of a robot heading (cos h, sin h) is (sin h, −cos h).
        Drive::DiffDrive => dx * b.heading.sin() - dy * b.heading.cos(),
    };
    let d = (dx * dx + dy * dy).sqrt();
    let read = |on_side: bool, rng: &mut Xoshiro256PlusPlus| -> u16 {
        let v =
            if on_side && d <= cfg.range_cm { (d + noise.sample(rng)).clamp(0.0, cfg.range_cm) } else { cfg.range_cm };
        (v * 10.0).round() as u16
    };
    let right_mm = read(lateral >= 0.0, rng);
    let left_mm = read(lateral <= 0.0, rng);
    let mut st = 0;
    if b.moving || s.burst_until.is_some() {
        st |= status::MOVING;
    }
    if s.watchdog_tripped {
        st |= status::WATCHDOG;
    }
    if d < cfg.target_radius_cm {
        st |= status::AT_TARGET;
    }
    Report { seq, right_mm, left_mm, status: st, robot_ms: (now - s.start).as_millis() as u32 }
}

/// The robot's side of the version 2 handshake: a challenge, and the host's response checked,
/// all within [`HOST_SILENT`] (however the host paces its bytes).
fn handshake(stream: &mut TcpStream, key: &LinkKey) -> Result<(Encoder, Decoder), String> {
    let (challenge, bytes) = Challenge::new(key).map_err(|e| e.to_string())?;
    stream.write_all(&bytes).map_err(|e| format!("sending the challenge: {e}"))?;
    let mut response = [0u8; auth::HANDSHAKE_LEN];
    auth::read_exact_within(stream, &mut response, HOST_SILENT).map_err(|e| match e.kind() {
        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut => {
            format!("no response to the challenge within {} s", HOST_SILENT.as_secs())
        }
        _ => format!("the host left before answering the challenge ({e})"),
    })?;
    let keys = challenge.check_response(key, &response).map_err(|e| e.to_string())?;
    Ok((Encoder::Sealed(keys.sealer), Decoder::keyed(keys.opener)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn saw(emu: &Emulator, what: &str) -> bool {
        lock(&emu.state).events.iter().any(|e| e.what.contains(what))
    }

    #[test]
    fn a_host_without_the_key_is_closed_within_the_handshake_limit_however_it_paces_its_bytes() {
        let key = LinkKey::generate().expect("key");
        let emu = Emulator::start("127.0.0.1:0", EmulatorConfig { key: Some(key), ..DEFAULT }, 30.0).expect("emulator");
        // A byte every 300 ms: 62 of them would take 18.6 s, each read well within 2 s.
        let mut host = TcpStream::connect(emu.addr).expect("connect");
        let start = Instant::now();
        while !saw(&emu, "host refused") {
            assert!(start.elapsed() < Duration::from_secs(10), "a trickling host held the robot");
            let _ = host.write_all(&[0x54]);
            std::thread::sleep(Duration::from_millis(300));
        }
        assert!(saw(&emu, "no response to the challenge within 2 s"));
        assert_eq!(lock(&emu.state).commands, 0);
        emu.shutdown();
    }

    #[test]
    fn a_silent_host_is_dropped_and_the_next_one_served() {
        let emu = Emulator::start("127.0.0.1:0", DEFAULT, 30.0).expect("emulator");
        // A host that connects and then says nothing (or whose connection is half-open).
        let silent = TcpStream::connect(emu.addr).expect("connect");
        let start = Instant::now();
        while !saw(&emu, "host silent") {
            assert!(start.elapsed() < Duration::from_secs(20), "the silent host was never dropped");
            std::thread::sleep(Duration::from_millis(20));
        }
        assert!(start.elapsed() >= HOST_SILENT, "dropped after {:?}", start.elapsed());
        // The next host is served: its command is answered.
        let mut host = TcpStream::connect(emu.addr).expect("connect");
        host.set_read_timeout(Some(Duration::from_secs(10))).expect("timeout");
        let c = Command { seq: 7, mode: Mode::Stop, velocity_mm_s: 0, left_mm_s: 0, right_mm_s: 0 };
        host.write_all(&Frame::Command(c).encode()).expect("write");
        let mut decoder = Decoder::default();
        let mut buf = [0u8; 512];
        let report = loop {
            let n = host.read(&mut buf).expect("an answer");
            assert!(n > 0, "closed");
            decoder.push(&buf[..n]);
            if let Some(Frame::Report(r)) = decoder.next_frame() {
                break r;
            }
        };
        assert_eq!(report.seq, 7);
        drop(silent);
        emu.shutdown();
    }
}
