//! The hardware backend's robot link: a TCP client of the robot (or `tct robot-emulator`)
//! speaking `tct_interfaces::robot_link` at 10 Hz.
//!
//! Every link period it sends the motor command the pipeline asked for (the mean velocity of the
//! 16 ms commands since the last send, so the robot covers the distance the brain intended) and
//! waits up to one period for the robot's report; a report later than that is a 100 ms link
//! deadline miss. It reconnects with backoff when the connection drops. Safety:
//! - when no motor command has come from the pipeline for more than one link period, or the
//!   robot's last report is older than [`STALE_AFTER`] (the gateway would drive blind), it sends
//!   Stop instead; it sends Stop when it shuts down;
//! - a pipeline command with a non-finite velocity is dropped (counted), and every velocity is
//!   held to the `[motor]` section's limits ([`Limits`]) before it reaches the robot;
//! - a robot that falls behind (answers a command [`BEHIND_BY`] or more sequence numbers older
//!   than the newest sent) gets no new command until it has answered the newest one, so at most
//!   a few commands ever wait in its input: a stale queue cannot keep it moving after the
//!   gateway is gone;
//! - every write has a timeout of one link period, and a robot that sends nothing at all for
//!   [`SILENT_PERIODS`] link periods (a half-open or dead connection) is dropped and reconnected;
//!   the robot's own watchdog covers the time in between;
//! - with a key (`--robot-key`) the link is version 2: the robot must prove it has the key
//!   before any command goes out, and every frame either way is authenticated
//!   ([`tct_interfaces::robot_link::auth`]); a robot that does not is not driven.

use anyhow::Result;
use serde::{Deserialize, Serialize};
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream, ToSocketAddrs};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tct_interfaces::SensorReading;
use tct_interfaces::msg::Metric;
use tct_interfaces::robot_link::auth::{self, LinkKey};
use tct_interfaces::robot_link::{Command, DecodeStats, Decoder, Encoder, Frame, LINK_PERIOD_MS, Mode, Report, status};
use tct_runtime::Metrics;

/// Link counters, reported in the gateway's summary.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct LinkCounters {
    /// Commands sent.
    pub sent: u64,
    /// Reports answered in time.
    pub answered: u64,
    /// 100 ms link deadline misses (no report within one link period).
    pub deadline_misses: u64,
    /// Connections made.
    pub connects: u64,
    /// Connections lost.
    pub disconnects: u64,
    /// Stop commands sent because the pipeline went quiet.
    pub safety_stops: u64,
    /// What the frame decoder threw away, over every connection of the run.
    pub decode: DecodeStats,
    /// Time without a connection after the first one was made, ms (lost until reconnected,
    /// or until the end).
    #[serde(default)]
    pub outage_ms: u64,
    /// 16 ms cycles the gateway published with no fresh report to read (the latest older than
    /// [`STALE_AFTER`]): their state says "stale" and carries no reading.
    #[serde(default)]
    pub stale_cycles: u64,
    /// Stop commands sent because the robot's last report was older than [`STALE_AFTER`].
    #[serde(default)]
    pub stale_stops: u64,
    /// Link periods in which no command was sent because the robot had fallen behind.
    #[serde(default)]
    pub held: u64,
    /// Connections dropped because the robot sent nothing for [`SILENT_PERIODS`] link periods
    /// (also counted in `disconnects`).
    #[serde(default)]
    pub silent_drops: u64,
    /// Pipeline commands dropped for a non-finite velocity.
    #[serde(default)]
    pub rejected_commands: u64,
    /// Connections closed at the handshake: the robot sent no challenge in time, one not signed
    /// with the key, or no confirming report sealed with the connection's key (version 2); or,
    /// without a key, the robot asked for one. Not counted in `connects`.
    #[serde(default)]
    pub auth_failures: u64,
    /// Whether the link was version 2 (a key: the robot and every frame authenticated).
    #[serde(default)]
    pub authenticated: bool,
}

/// The velocities a command may ask of the robot: the `[motor]` section's limits (cm/s).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
pub struct Limits {
    /// Largest velocity of the linear robot, cm/s.
    pub max_speed_cm_s: f32,
    /// Largest wheel speed of the differential-drive robot, cm/s.
    pub max_wheel_cm_s: f32,
}

impl Limits {
    /// Checks that both limits are finite and not negative.
    pub fn validate(&self) -> Result<()> {
        for (name, x) in [("max_speed_cm_s", self.max_speed_cm_s), ("max_wheel_cm_s", self.max_wheel_cm_s)] {
            anyhow::ensure!(x.is_finite() && x >= 0.0, "[motor] {name} must be finite and >= 0, got {x}");
        }
        Ok(())
    }
}

/// A robot that answers a command this many sequence numbers older than the newest one sent has
/// fallen behind: the link sends nothing more until it has answered the newest.
pub const BEHIND_BY: u32 = 2;

/// Link periods without a single byte from the robot (while connected) after which the
/// connection is taken for dead, dropped and made again.
pub const SILENT_PERIODS: u32 = 5;

/// How long the host gives the whole handshake on a new connection (version 2): from the
/// connection to the robot's confirming report.
pub const HANDSHAKE_TIMEOUT: Duration = Duration::from_secs(1);

/// A report older than this is not published as the robot's current reading: two link periods
/// without an answer.
pub const STALE_AFTER: Duration = Duration::from_millis(2 * LINK_PERIOD_MS);

/// What the link and the gateway's cycle share.
#[derive(Debug, Default)]
pub struct Shared {
    /// The latest report and when it came.
    pub latest: Option<(Report, Instant)>,
    /// Sum of the velocities (cm/s) of the pipeline's commands since the last send.
    pub velocity_sum: f64,
    /// Their number.
    pub velocity_count: u32,
    /// Sums of the left and right wheel speeds (cm/s) since the last send.
    pub wheel_sum: (f64, f64),
    /// The last wheel speeds sent.
    pub last_wheels: (f64, f64),
    /// Send wheel speeds (differential drive) instead of one velocity.
    pub wheels: bool,
    /// The last velocity sent.
    pub last_velocity: f64,
    /// When the pipeline's last command came.
    pub last_motor: Option<Instant>,
    /// Counters.
    pub counters: LinkCounters,
    /// Link round-trip histogram.
    pub metrics: Metrics,
    /// Whether connected now.
    pub connected: bool,
    /// Whether the last command sent was a Stop.
    pub stopped: bool,
    /// Why the last connection attempt failed (for the error when the robot is never reached).
    pub last_error: Option<String>,
    /// Since when the link is down, once it had been up.
    pub down_since: Option<Instant>,
    /// The decoder counts of the connections before the current one.
    pub decode_before: DecodeStats,
    /// The velocity limits of the commands sent.
    pub limits: Option<Limits>,
}

/// A running link.
#[derive(Debug)]
pub struct Link {
    /// Shared state.
    pub shared: Arc<Mutex<Shared>>,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

fn lock(s: &Mutex<Shared>) -> std::sync::MutexGuard<'_, Shared> {
    s.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

impl Link {
    /// Starts the link to the robot at `addr` ([`resolve`]); `wheels` sends each wheel's speed
    /// (differential drive) instead of one velocity; no command exceeds `limits`. With `key` the
    /// link is version 2 (authenticated); without it version 1.
    pub fn start(addr: SocketAddr, wheels: bool, limits: Limits, key: Option<LinkKey>) -> Result<Link> {
        limits.validate()?;
        let counters = LinkCounters { authenticated: key.is_some(), ..LinkCounters::default() };
        let shared = Arc::new(Mutex::new(Shared { wheels, limits: Some(limits), counters, ..Shared::default() }));
        let stop = Arc::new(AtomicBool::new(false));
        let thread = {
            let (shared, stop) = (Arc::clone(&shared), Arc::clone(&stop));
            std::thread::spawn(move || run(addr, key.as_ref(), &shared, &stop))
        };
        Ok(Link { shared, stop, thread: Some(thread) })
    }

    /// Notes one of the pipeline's 16 ms commands.
    pub fn command(&self, cmd: tct_interfaces::MotorCommand) {
        note_command(&mut lock(&self.shared), cmd, Instant::now());
    }

    /// Waits until the link is connected; fails after `limit` with the last connection error,
    /// so a run that cannot reach the robot ends before its first cycle. Returns early, with
    /// `Ok`, on SIGINT/SIGTERM.
    pub fn wait_connected(&self, robot: &str, limit: Duration) -> Result<()> {
        let start = Instant::now();
        loop {
            // SIGINT/SIGTERM (the launcher died, Ctrl-C): no robot to stop yet, and the event
            // loop that follows ends the run as interrupted at once.
            if tct_runtime::signals::requested() {
                return Ok(());
            }
            {
                let s = lock(&self.shared);
                if s.connected {
                    return Ok(());
                }
                if start.elapsed() >= limit {
                    anyhow::bail!(
                        "could not reach the robot at {robot} within {:.1} s ({}); is it on and listening?",
                        limit.as_secs_f64(),
                        s.last_error.as_deref().unwrap_or("no answer")
                    );
                }
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// Stops the link (the robot is told to stop first).
    pub fn shutdown(&mut self) -> LinkCounters {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        let mut s = lock(&self.shared);
        s.end_outage();
        s.counters
    }

    /// The robot's latest report and when it came, and the link's 100 ms deadline misses so
    /// far.
    pub fn latest(&self) -> (Option<(Report, Instant)>, u64) {
        let s = lock(&self.shared);
        (s.latest, s.counters.deadline_misses)
    }

    /// Adds the link's round-trip histogram to `metrics`.
    pub fn record_into(&self, metrics: &mut Metrics) {
        metrics.absorb(&lock(&self.shared).metrics);
    }

    /// A link with no connection thread, whose shared state a test sets by hand.
    #[cfg(test)]
    pub(crate) fn detached(wheels: bool) -> Link {
        let shared = Arc::new(Mutex::new(Shared { wheels, ..Shared::default() }));
        Link { shared, stop: Arc::new(AtomicBool::new(false)), thread: None }
    }
}

impl Shared {
    /// Closes the outage under way, if any, into the outage time.
    fn end_outage(&mut self) {
        if let Some(t) = self.down_since.take() {
            self.counters.outage_ms += t.elapsed().as_millis() as u64;
        }
    }
}

impl Drop for Link {
    fn drop(&mut self) {
        self.shutdown();
    }
}

/// The reading a report carries: a distance at (or beyond) the range is nothing in range.
pub fn reading(r: &Report, range_cm: f32) -> SensorReading {
    let cm = |mm: u16| {
        let d = f32::from(mm) / 10.0;
        (d < range_cm - 0.05).then_some(d)
    };
    SensorReading { right_cm: cm(r.right_mm), left_cm: cm(r.left_mm) }
}

/// Whether the robot reports being at its target.
pub fn at_target(r: &Report) -> bool {
    r.status & status::AT_TARGET != 0
}

/// Adds one of the pipeline's commands to the mean the next send asks for: one with a
/// non-finite velocity is dropped and counted (it does not count as a command either, so the
/// pipeline is quiet if nothing else comes), the others are held to the limits.
pub(crate) fn note_command(s: &mut Shared, cmd: tct_interfaces::MotorCommand, now: Instant) {
    let (v, l, r) = (cmd.velocity_cm_s, cmd.left_cm_s, cmd.right_cm_s);
    if !(v.is_finite() && l.is_finite() && r.is_finite()) {
        s.counters.rejected_commands += 1;
        return;
    }
    let (vmax, wmax) = s.limits.map_or((f32::INFINITY, f32::INFINITY), |m| (m.max_speed_cm_s, m.max_wheel_cm_s));
    s.velocity_sum += f64::from(v.clamp(-vmax, vmax));
    s.wheel_sum.0 += f64::from(l.clamp(-wmax, wmax));
    s.wheel_sum.1 += f64::from(r.clamp(-wmax, wmax));
    s.velocity_count += 1;
    s.last_motor = Some(now);
}

/// Forgets the commands of before a (re)connection: the first command on a new connection is the
/// pipeline's of now, not the mean of an outage.
fn forget_commands(s: &mut Shared) {
    s.velocity_sum = 0.0;
    s.wheel_sum = (0.0, 0.0);
    s.velocity_count = 0;
    s.last_velocity = 0.0;
    s.last_wheels = (0.0, 0.0);
}

pub(crate) fn next_command(s: &mut Shared, seq: u32, now: Instant) -> Command {
    let period = Duration::from_millis(LINK_PERIOD_MS);
    // More than one link period without a command (six 16 ms cycles): the next send, at most
    // one more period away, is a Stop, so the robot hears it within two link periods.
    let quiet = s.last_motor.is_none_or(|t| now.saturating_duration_since(t) > period);
    if quiet && !s.stopped && s.last_motor.is_some() {
        s.counters.safety_stops += 1;
    }
    // No report for two link periods: the pipeline's command was made without the robot's
    // reading (the gateway publishes such cycles as stale), so the robot is not driven blind.
    let blind = !quiet && s.latest.is_none_or(|(_, at)| now.saturating_duration_since(at) > STALE_AFTER);
    if blind && !s.stopped && s.latest.is_some() {
        s.counters.stale_stops += 1;
    }
    let quiet = quiet || blind;
    s.stopped = quiet;
    let (v, wl, wr) = if quiet {
        (0.0, 0.0, 0.0)
    } else if s.velocity_count > 0 {
        let n = f64::from(s.velocity_count);
        (s.velocity_sum / n, s.wheel_sum.0 / n, s.wheel_sum.1 / n)
    } else {
        (s.last_velocity, s.last_wheels.0, s.last_wheels.1)
    };
    s.velocity_sum = 0.0;
    s.wheel_sum = (0.0, 0.0);
    s.velocity_count = 0;
    s.last_velocity = v;
    s.last_wheels = (wl, wr);
    let mm = |x: f64| (x * 10.0).round().clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16;
    let mode = match (quiet, s.wheels) {
        (true, _) => Mode::Stop,
        (false, false) => Mode::Linear,
        (false, true) => Mode::Wheels,
    };
    Command { seq, mode, velocity_mm_s: mm(v), left_mm_s: mm(wl), right_mm_s: mm(wr) }
}

/// The robot's address `HOST:PORT`: its first address, the one the link connects to and
/// [`link_key`] checks (resolved once, so that the address checked is the one used).
pub fn resolve(robot: &str) -> Result<SocketAddr> {
    robot
        .to_socket_addrs()
        .map_err(|e| anyhow::anyhow!("--robot {robot}: {e} (HOST:PORT, e.g. 127.0.0.1:7878)"))?
        .next()
        .ok_or_else(|| anyhow::anyhow!("--robot {robot}: no address"))
}

/// The robot link's key from `--robot-key FILE`, checked against where the robot is (`robot` as
/// given, resolved to `addr`): without a key the link is version 1, which authenticates nothing,
/// so it may only reach a robot on loopback unless `insecure` (`--insecure-robot-link`).
pub fn link_key(
    robot: &str,
    addr: SocketAddr,
    key: Option<&std::path::Path>,
    insecure: bool,
) -> Result<Option<LinkKey>> {
    if let Some(path) = key {
        return Ok(Some(LinkKey::load(path)?));
    }
    if !insecure && !addr.ip().is_loopback() {
        anyhow::bail!(
            "--robot {robot} is not on loopback and no --robot-key was given: without a key the robot link \
             authenticates nothing (version 1), so any host that reaches the robot's port could drive it too; give \
             the key the robot has (`tct robot-key FILE` makes one; docs/robot-link.md), or \
             --insecure-robot-link to drive it without one"
        );
    }
    Ok(None)
}

/// Sleeps `d`, in short steps, waking once `stop` is set: a link that cannot reach the robot
/// still shuts down at once (the launcher died, Ctrl-C), not after its back-off of up to 2 s.
fn sleep_unless(stop: &AtomicBool, d: Duration) {
    let until = Instant::now() + d;
    while !stop.load(Ordering::Relaxed) {
        let now = Instant::now();
        if now >= until {
            break;
        }
        std::thread::sleep((until - now).min(Duration::from_millis(20)));
    }
}

/// The version 2 handshake on a new connection, within [`HANDSHAKE_TIMEOUT`] in all: the
/// robot's challenge, checked, answered, and the robot's first report (sequence number 0),
/// which only a robot with the key can seal. A challenge recorded from another connection is
/// signed, but its sender cannot seal that report: nothing but the response has been sent to it.
///
/// The confirming report's reading is not taken as the robot's current one: a robot whose answers
/// to commands never come back would otherwise look fresh after every reconnect, and be driven
/// on it.
fn handshake(stream: &mut TcpStream, key: &LinkKey) -> std::result::Result<(Encoder, Decoder), String> {
    let start = Instant::now();
    let secs = HANDSHAKE_TIMEOUT.as_secs_f64();
    let late = |what: &str, why: &str, e: std::io::Error| match e.kind() {
        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut => {
            format!("the robot sent no {what} within {secs:.1} s of the connection: {why}")
        }
        _ => format!("the robot closed the connection before its {what} ({e})"),
    };
    let mut challenge = [0u8; auth::HANDSHAKE_LEN];
    auth::read_exact_within(stream, &mut challenge, HANDSHAKE_TIMEOUT).map_err(|e| {
        late(
            "challenge",
            "it has no key (a robot without one speaks version 1), is not the robot, or is still busy with an \
             earlier connection",
            e,
        )
    })?;
    let (response, keys) = auth::respond(key, &challenge).map_err(|e| format!("robot refused: {e}"))?;
    stream.write_all(&response).map_err(|e| format!("sending the response to the robot's challenge: {e}"))?;
    let mut first = [0u8; auth::HEADER_LEN + tct_interfaces::robot_link::REPORT_LEN + auth::TAG_LEN];
    let left = HANDSHAKE_TIMEOUT.saturating_sub(start.elapsed()).max(Duration::from_millis(1));
    auth::read_exact_within(stream, &mut first, left).map_err(|e| {
        late(
            "confirming report",
            "its challenge was signed, but it did not prove it has the key (a challenge recorded from another \
             connection, replayed by a host that is not the robot?)",
            e,
        )
    })?;
    let mut decoder = Decoder::keyed(keys.opener);
    decoder.push(&first);
    match decoder.next_frame() {
        Some(Frame::Report(r)) if r.seq == 0 => Ok((Encoder::Sealed(keys.sealer), decoder)),
        _ => Err("robot refused: its first report is not sealed with this connection's key (a challenge \
                  recorded from another connection?)"
            .into()),
    }
}

/// How long a host without a key listens on a new connection for a robot that asks for one.
pub const CHALLENGE_PEEK: Duration = Duration::from_millis(30);

/// Without a key: a robot that sends a version 2 challenge at once wants one. Nothing is sent to
/// it (its refusal of version 1 commands would read as a lost link), and the error says so.
fn asks_for_a_key(stream: &TcpStream) -> std::result::Result<(), String> {
    let _ = stream.set_read_timeout(Some(CHALLENGE_PEEK));
    let mut first = [0u8; 3];
    match stream.peek(&mut first) {
        Ok(n) if n >= 3 && first[..2] == tct_interfaces::robot_link::MAGIC && first[2] == auth::VERSION => {
            Err("the robot asks for a key (robot link version 2): give the gateway the key it has, --robot-key FILE"
                .into())
        }
        _ => Ok(()),
    }
}

fn run(addr: SocketAddr, key: Option<&LinkKey>, shared: &Mutex<Shared>, stop: &AtomicBool) {
    let period = Duration::from_millis(LINK_PERIOD_MS);
    let mut backoff = Duration::from_millis(100);
    let mut seq = 0u32;
    while !stop.load(Ordering::Relaxed) {
        let mut stream = match TcpStream::connect_timeout(&addr, Duration::from_millis(500)) {
            Ok(s) => s,
            Err(e) => {
                lock(shared).last_error = Some(e.to_string());
                sleep_unless(stop, backoff);
                backoff = (backoff * 2).min(Duration::from_secs(2));
                continue;
            }
        };
        let _ = stream.set_nodelay(true);
        // A robot that stops reading cannot block the link (and its Stop on shutdown) for longer
        // than a link period: the write fails and the connection is made again.
        let _ = stream.set_write_timeout(Some(period));
        let ends = match key {
            None => asks_for_a_key(&stream).map(|()| (Encoder::Plain, Decoder::default())),
            Some(key) => handshake(&mut stream, key),
        };
        let (mut encoder, mut decoder) = match ends {
            Ok(ends) => ends,
            Err(e) => {
                // Not the robot, or not ours: nothing is sent to it.
                {
                    let mut s = lock(shared);
                    s.counters.auth_failures += 1;
                    s.last_error = Some(e);
                }
                drop(stream);
                sleep_unless(stop, backoff);
                backoff = (backoff * 2).min(Duration::from_secs(2));
                continue;
            }
        };
        backoff = Duration::from_millis(100);
        {
            let mut s = lock(shared);
            s.counters.connects += 1;
            s.connected = true;
            s.end_outage();
            forget_commands(&mut s);
        }
        let mut next = Instant::now();
        let mut buf = [0u8; 512];
        // When the robot last sent anything (a byte, garbled or not), and whether it has fallen
        // behind the commands sent.
        let mut heard = Instant::now();
        let mut behind = false;
        let stop_frame =
            |seq: u32| Frame::Command(Command { seq, mode: Mode::Stop, velocity_mm_s: 0, left_mm_s: 0, right_mm_s: 0 });
        let ok = loop {
            if stop.load(Ordering::Relaxed) {
                seq = seq.wrapping_add(1);
                let _ = stream.write_all(&encoder.encode(&stop_frame(seq)));
                break true;
            }
            let now = Instant::now();
            if now < next {
                std::thread::sleep(next - now);
            }
            next += period;
            if next < Instant::now() {
                next = Instant::now() + period;
            }
            if heard.elapsed() > period * SILENT_PERIODS {
                // Nothing from the robot for five periods: a dead or half-open connection.
                // Tell it to stop if it still reads, then drop it and connect again.
                seq = seq.wrapping_add(1);
                let _ = stream.write_all(&encoder.encode(&stop_frame(seq)));
                lock(shared).counters.silent_drops += 1;
                break false;
            }
            let t0 = Instant::now();
            let sent = if behind {
                lock(shared).counters.held += 1;
                false
            } else {
                seq = seq.wrapping_add(1);
                let cmd = next_command(&mut lock(shared), seq, Instant::now());
                if stream.write_all(&encoder.encode(&Frame::Command(cmd))).is_err() {
                    break false;
                }
                lock(shared).counters.sent += 1;
                true
            };
            // Wait up to one link period for the answer (held: read what comes meanwhile).
            let deadline = t0 + period;
            let mut answered = false;
            let mut broken = false;
            while !answered && Instant::now() < deadline {
                let left = deadline.saturating_duration_since(Instant::now()).max(Duration::from_millis(1));
                let _ = stream.set_read_timeout(Some(left));
                match stream.read(&mut buf) {
                    Ok(0) => {
                        broken = true;
                        break;
                    }
                    Ok(n) => {
                        heard = Instant::now();
                        decoder.push(&buf[..n]);
                    }
                    Err(e) if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) => {}
                    Err(_) => {
                        broken = true;
                        break;
                    }
                }
                while let Some(f) = decoder.next_frame() {
                    if let Frame::Report(r) = f {
                        let mut s = lock(shared);
                        s.latest = Some((r, Instant::now()));
                        // How many commands the robot has still to answer after this one.
                        let lag = seq.wrapping_sub(r.seq);
                        if lag == 0 {
                            behind = false;
                            if sent {
                                answered = true;
                                s.counters.answered += 1;
                                s.metrics.record(Metric::LinkRoundTrip, t0.elapsed().as_nanos() as u64);
                            }
                        } else if (BEHIND_BY..u32::MAX / 2).contains(&lag) {
                            behind = true;
                        }
                    }
                }
            }
            {
                let mut s = lock(shared);
                s.counters.decode = s.decode_before.plus(&decoder.stats);
                if sent && !answered {
                    s.counters.deadline_misses += 1;
                }
            }
            if broken {
                break false;
            }
        };
        let mut s = lock(shared);
        s.connected = false;
        s.decode_before = s.decode_before.plus(&decoder.stats);
        s.counters.decode = s.decode_before;
        if !ok {
            s.counters.disconnects += 1;
            s.down_since = Some(Instant::now());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn push(s: &mut Shared, v: f32, l: f32, r: f32, at: Instant) {
        s.velocity_sum += f64::from(v);
        s.wheel_sum.0 += f64::from(l);
        s.wheel_sum.1 += f64::from(r);
        s.velocity_count += 1;
        s.last_motor = Some(at);
    }

    fn report(seq: u32) -> Report {
        Report { seq, right_mm: 800, left_mm: 800, status: 0, robot_ms: 0 }
    }

    #[test]
    fn the_link_sends_the_mean_command_and_stops_when_the_pipeline_is_quiet() {
        let t0 = Instant::now();
        // A robot that answered just now.
        let mut s = Shared { latest: Some((report(0), t0)), ..Shared::default() };
        // Nothing from the pipeline yet: Stop, not counted as a safety stop.
        assert_eq!(next_command(&mut s, 1, t0).mode, Mode::Stop);
        assert_eq!(s.counters.safety_stops, 0);
        push(&mut s, 10.0, 0.0, 0.0, t0);
        push(&mut s, 20.0, 0.0, 0.0, t0);
        let c = next_command(&mut s, 2, t0);
        assert_eq!((c.mode, c.velocity_mm_s), (Mode::Linear, 150));
        // No new command, still within one period: the last velocity again.
        let c = next_command(&mut s, 3, t0 + Duration::from_millis(50));
        assert_eq!((c.mode, c.velocity_mm_s), (Mode::Linear, 150));
        // Quiet for more than one period: Stop, counted once.
        let late = t0 + Duration::from_millis(150);
        assert_eq!(next_command(&mut s, 4, late).mode, Mode::Stop);
        assert_eq!(next_command(&mut s, 5, late).mode, Mode::Stop);
        assert_eq!(s.counters.safety_stops, 1);
        // Differential drive: each wheel's mean.
        let mut w = Shared { wheels: true, latest: Some((report(0), t0)), ..Shared::default() };
        push(&mut w, 0.0, 4.0, 8.0, t0);
        push(&mut w, 0.0, 6.0, 12.0, t0);
        let c = next_command(&mut w, 1, t0);
        assert_eq!((c.mode, c.left_mm_s, c.right_mm_s), (Mode::Wheels, 50, 100));
    }

    fn cmd(v: f32, l: f32, r: f32) -> tct_interfaces::MotorCommand {
        tct_interfaces::MotorCommand { velocity_cm_s: v, left_cm_s: l, right_cm_s: r }
    }

    #[test]
    fn non_finite_commands_are_dropped_and_the_rest_held_to_the_limits() {
        let t0 = Instant::now();
        let limits = limits();
        let mut s = Shared { latest: Some((report(0), t0)), limits: Some(limits), ..Shared::default() };
        note_command(&mut s, cmd(f32::INFINITY, 0.0, 0.0), t0);
        note_command(&mut s, cmd(f32::NAN, 0.0, 0.0), t0);
        note_command(&mut s, cmd(0.0, f32::NEG_INFINITY, 0.0), t0);
        assert_eq!(s.counters.rejected_commands, 3);
        // Nothing valid came: the pipeline is quiet, the robot is stopped.
        assert_eq!(next_command(&mut s, 1, t0).mode, Mode::Stop);
        // Far beyond the limits: held to them (20 cm/s = 200 mm/s).
        note_command(&mut s, cmd(1.0e6, 0.0, 0.0), t0);
        let c = next_command(&mut s, 2, t0);
        assert_eq!((c.mode, c.velocity_mm_s), (Mode::Linear, 200));
        note_command(&mut s, cmd(-1.0e6, 0.0, 0.0), t0);
        assert_eq!(next_command(&mut s, 3, t0).velocity_mm_s, -200);
        let mut w = Shared { wheels: true, latest: Some((report(0), t0)), limits: Some(limits), ..Shared::default() };
        note_command(&mut w, cmd(0.0, 1.0e9, -1.0e9), t0);
        let c = next_command(&mut w, 1, t0);
        assert_eq!((c.mode, c.left_mm_s, c.right_mm_s), (Mode::Wheels, 400, -400));
        assert!(Limits { max_speed_cm_s: f32::NAN, max_wheel_cm_s: 1.0 }.validate().is_err());
        assert!(Limits { max_speed_cm_s: 1.0, max_wheel_cm_s: -1.0 }.validate().is_err());
    }

    #[test]
    fn the_robot_is_not_driven_while_its_reports_are_stale() {
        let t0 = Instant::now();
        let mut s = Shared { latest: Some((report(0), t0)), ..Shared::default() };
        note_command(&mut s, cmd(10.0, 0.0, 0.0), t0);
        assert_eq!(next_command(&mut s, 1, t0).mode, Mode::Linear);
        // The pipeline goes on, but the robot's last report is older than two link periods.
        let later = t0 + STALE_AFTER + Duration::from_millis(10);
        note_command(&mut s, cmd(10.0, 0.0, 0.0), later);
        assert_eq!(next_command(&mut s, 2, later).mode, Mode::Stop);
        note_command(&mut s, cmd(10.0, 0.0, 0.0), later);
        assert_eq!(next_command(&mut s, 3, later).mode, Mode::Stop);
        assert_eq!((s.counters.stale_stops, s.counters.safety_stops), (1, 0));
        // A report again: driven again.
        s.latest = Some((report(3), later));
        note_command(&mut s, cmd(10.0, 0.0, 0.0), later);
        assert_eq!(next_command(&mut s, 4, later).mode, Mode::Linear);
        // Never answered at all (a new connection): Stop, not counted as a stale stop.
        let mut fresh = Shared::default();
        note_command(&mut fresh, cmd(10.0, 0.0, 0.0), t0);
        assert_eq!(next_command(&mut fresh, 1, t0).mode, Mode::Stop);
        assert_eq!(fresh.counters.stale_stops, 0);
    }

    fn limits() -> Limits {
        Limits { max_speed_cm_s: 20.0, max_wheel_cm_s: 40.0 }
    }

    fn wait_until(what: &str, limit: Duration, mut f: impl FnMut() -> bool) {
        let start = Instant::now();
        while !f() {
            assert!(start.elapsed() < limit, "{what} within {limit:?}");
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// A robot on a real socket that sends each connection a challenge of `key` and counts
    /// the bytes the host sent it after the handshake's response, until the host closes.
    fn challenging_robot(key: LinkKey, connections: usize) -> (String, std::thread::JoinHandle<Vec<usize>>) {
        let listener = std::net::TcpListener::bind("127.0.0.1:0").expect("bind");
        let addr = listener.local_addr().expect("addr").to_string();
        let robot = std::thread::spawn(move || {
            let mut got = Vec::new();
            for c in listener.incoming().take(connections) {
                let mut c = c.expect("accept");
                let (_, challenge) = auth::Challenge::new(&key).expect("challenge");
                let _ = c.write_all(&challenge);
                let mut bytes = Vec::new();
                let _ = c.read_to_end(&mut bytes);
                got.push(bytes.len());
            }
            got
        });
        (addr, robot)
    }

    #[test]
    fn nothing_is_sent_to_a_robot_that_does_not_prove_it_has_the_key() {
        // A robot with another key (or a host answering on the robot's address), then a host
        // without a key at a robot that asks for one: neither gets a byte of a command.
        let (a, b) = (LinkKey::generate().expect("key"), LinkKey::generate().expect("key"));
        for (host_key, why) in [(Some(b), "not signed with this key"), (None, "asks for a key")] {
            let (addr, robot) = challenging_robot(a.clone(), 2);
            let mut link = Link::start(addr.parse().expect("addr"), false, limits(), host_key).expect("link");
            wait_until("two connections refused", Duration::from_secs(20), || {
                lock(&link.shared).counters.auth_failures >= 2
            });
            let e = lock(&link.shared).last_error.clone().unwrap_or_default();
            assert!(e.contains(why), "{e}");
            let c = link.shutdown();
            assert!(c.auth_failures >= 2 && c.connects == 0 && c.sent == 0, "{c:?}");
            assert_eq!(robot.join().expect("robot"), [0, 0], "the host sent the robot something");
        }
    }

    #[test]
    fn an_impostor_replaying_a_recorded_challenge_gets_no_command() {
        // The challenge of an earlier connection is signed with the key; an impostor on the
        // robot's address replays it and answers the response with anything but a report sealed
        // with the new connection's key (which it cannot make).
        let key = LinkKey::generate().expect("key");
        let (_, recorded) = auth::Challenge::new(&key).expect("challenge");
        let listener = std::net::TcpListener::bind("127.0.0.1:0").expect("bind");
        let addr = listener.local_addr().expect("addr").to_string();
        let impostor = std::thread::spawn(move || {
            let mut got = Vec::new();
            for c in listener.incoming().take(2) {
                let mut c = c.expect("accept");
                let _ = c.write_all(&recorded);
                let mut response = [0u8; auth::HANDSHAKE_LEN];
                let _ = c.read_exact(&mut response);
                // A report of the earlier connection's shape, sealed with nothing it knows.
                let _ = c.write_all(&[0x54, 0x52, 2, 2, 0, 0, 0, 0, 1, 0, 0, 0, 12, 0]);
                let _ = c.write_all(&[0u8; 12 + auth::TAG_LEN]);
                let mut rest = Vec::new();
                let _ = c.read_to_end(&mut rest);
                got.push(rest.len());
            }
            got
        });
        let mut link = Link::start(addr.parse().expect("addr"), false, limits(), Some(key)).expect("link");
        wait_until("two impostor connections refused", Duration::from_secs(20), || {
            lock(&link.shared).counters.auth_failures >= 2
        });
        let e = lock(&link.shared).last_error.clone().unwrap_or_default();
        assert!(e.contains("first report is not sealed"), "{e}");
        let c = link.shutdown();
        assert!(c.connects == 0 && c.sent == 0, "{c:?}");
        assert_eq!(impostor.join().expect("impostor"), [0, 0], "the impostor got bytes after the response");
    }

    #[test]
    fn a_robot_whose_answers_never_come_back_is_not_driven_on_its_confirming_report() {
        // A robot with the key that confirms every connection and then never answers a command
        // (its replies lost): the link drops it after five silent periods and connects again.
        // The confirming report's reading is no current reading, so every command it gets is
        // Stop.
        let key = LinkKey::generate().expect("key");
        let listener = std::net::TcpListener::bind("127.0.0.1:0").expect("bind");
        let addr = listener.local_addr().expect("addr").to_string();
        let robot_key = key.clone();
        let robot = std::thread::spawn(move || {
            let mut modes = Vec::new();
            for c in listener.incoming().take(2) {
                let mut c = c.expect("accept");
                let (challenge, bytes) = auth::Challenge::new(&robot_key).expect("challenge");
                c.write_all(&bytes).expect("challenge");
                let mut response = [0u8; auth::HANDSHAKE_LEN];
                c.read_exact(&mut response).expect("response");
                let keys = challenge.check_response(&robot_key, &response).expect("response");
                let mut tx = Encoder::Sealed(keys.sealer);
                let mut rx = Decoder::keyed(keys.opener);
                c.write_all(&tx.encode(&Frame::Report(report(0)))).expect("confirm");
                let mut buf = [0u8; 512];
                while let Ok(n) = c.read(&mut buf) {
                    if n == 0 {
                        break;
                    }
                    rx.push(&buf[..n]);
                    while let Some(Frame::Command(cmd)) = rx.next_frame() {
                        modes.push(cmd.mode);
                    }
                }
            }
            modes
        });
        let mut link = Link::start(addr.parse().expect("addr"), false, limits(), Some(key)).expect("link");
        let start = Instant::now();
        while lock(&link.shared).counters.connects < 2 || lock(&link.shared).counters.silent_drops < 2 {
            assert!(start.elapsed() < Duration::from_secs(20), "{:?}", lock(&link.shared).counters);
            link.command(cmd(20.0, 0.0, 0.0));
            std::thread::sleep(Duration::from_millis(16));
        }
        link.shutdown();
        let modes = robot.join().expect("robot");
        assert!(modes.len() >= 4, "{modes:?}");
        assert!(modes.iter().all(|m| *m == Mode::Stop), "driven blind: {modes:?}");
    }

    #[test]
    fn without_a_key_only_a_robot_on_loopback_is_driven() {
        let check = |robot: &str, key: Option<&str>, insecure: bool| {
            link_key(robot, robot.parse().expect("addr"), key.map(std::path::Path::new), insecure)
        };
        assert!(check("127.0.0.1:7878", None, false).expect("loopback").is_none());
        assert!(check("[::1]:7878", None, false).expect("loopback").is_none());
        let e = format!("{:#}", check("192.0.2.1:7878", None, false).expect_err("off loopback"));
        assert!(e.contains("not on loopback") && e.contains("--insecure-robot-link"), "{e}");
        assert!(check("192.0.2.1:7878", None, true).expect("insecure").is_none());
        let e = format!("{:#}", check("127.0.0.1:7878", Some("/nonexistent/k"), false).expect_err("no file"));
        assert!(e.contains("/nonexistent/k"), "{e}");
    }

    #[test]
    fn a_robot_that_never_answers_is_dropped_and_reconnected() {
        // A real socket whose peer accepts and then neither reads nor writes (a hung robot, or a
        // half-open connection): the link gives it up after SILENT_PERIODS and connects again.
        let listener = std::net::TcpListener::bind("127.0.0.1:0").expect("bind");
        let addr = listener.local_addr().expect("addr").to_string();
        let held = std::thread::spawn(move || {
            let mut kept = Vec::new();
            for c in listener.incoming().take(2) {
                kept.push(c.expect("accept"));
            }
            // Keep the connections open (unread) until the link is shut down.
            std::thread::sleep(Duration::from_millis(500));
            kept.len()
        });
        let mut link = Link::start(addr.parse().expect("addr"), false, limits(), None).expect("link");
        let limit = Duration::from_secs(20);
        wait_until("a silent robot dropped and a second connection made", limit, || {
            let s = lock(&link.shared);
            s.counters.silent_drops >= 1 && s.counters.connects >= 2
        });
        let t = Instant::now();
        let c = link.shutdown();
        assert!(t.elapsed() < Duration::from_secs(5), "shutdown took {:?}", t.elapsed());
        assert_eq!(c.answered, 0);
        assert!(c.disconnects >= 1, "{c:?}");
        assert_eq!(held.join().expect("peer"), 2);
    }

    #[test]
    fn a_robot_that_falls_behind_gets_no_more_than_a_few_commands_queued() {
        // A real socket whose peer answers each command 300 ms after reading it, one at a time
        // (a robot three times slower than the link): the commands waiting in its input stay
        // few, so none of them can keep it moving long after the gateway is gone.
        let listener = std::net::TcpListener::bind("127.0.0.1:0").expect("bind");
        let addr = listener.local_addr().expect("addr").to_string();
        let peer = std::thread::spawn(move || {
            let (mut stream, _) = listener.accept().expect("accept");
            stream.set_read_timeout(Some(Duration::from_millis(20))).expect("timeout");
            let mut decoder = Decoder::default();
            let mut queue = std::collections::VecDeque::new();
            let (mut buf, mut most, mut answered) = ([0u8; 512], 0usize, 0u32);
            let mut busy_until: Option<Instant> = None;
            let end = Instant::now() + Duration::from_secs(4);
            while Instant::now() < end {
                match stream.read(&mut buf) {
                    Ok(0) => break,
                    Ok(n) => decoder.push(&buf[..n]),
                    Err(_) => {}
                }
                while let Some(f) = decoder.next_frame() {
                    if let Frame::Command(c) = f {
                        queue.push_back(c.seq);
                    }
                }
                most = most.max(queue.len());
                let now = Instant::now();
                if busy_until.is_none() && !queue.is_empty() {
                    busy_until = Some(now + Duration::from_millis(300));
                }
                if busy_until.is_some_and(|t| now >= t) {
                    let seq = queue.pop_front().expect("a command in work");
                    stream.write_all(&Frame::Report(report(seq)).encode()).expect("write");
                    answered += 1;
                    busy_until = (!queue.is_empty()).then(|| now + Duration::from_millis(300));
                }
            }
            // The connection stays open until the link has shut down.
            (most, answered, stream)
        });
        let mut link = Link::start(addr.parse().expect("addr"), false, limits(), None).expect("link");
        let (most, answered, stream) = peer.join().expect("peer");
        let c = link.shutdown();
        drop(stream);
        // Waiting, plus the one in work: without the hold, 4 s of 10 Hz into a 3.3 Hz robot
        // would have left some 25 commands queued.
        assert!(most <= usize::try_from(BEHIND_BY).expect("small") + 2, "{most} commands queued: {c:?}");
        assert!(answered >= 8, "{answered} answered: {c:?}");
        assert!(c.held > 0, "{c:?}");
        assert_eq!(c.disconnects, 0, "{c:?}");
    }

    #[test]
    fn a_reading_at_the_range_is_nothing_in_range() {
        let r = Report { seq: 1, right_mm: 800, left_mm: 253, status: status::AT_TARGET, robot_ms: 0 };
        assert_eq!(reading(&r, 80.0), SensorReading { right_cm: None, left_cm: Some(25.3) });
        assert!(at_target(&r));
    }
}
