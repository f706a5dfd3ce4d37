//! The hardware backend's robot link: a TCP client of the robot (or `tct robot-emulator`)
//! speaking `tct_interfaces::robot_link` at 10 Hz.
//!
//! Every link period it sends the motor command the pipeline asked for (the mean velocity of the
//! 16 ms commands since the last send, so the robot covers the distance the brain intended) and
//! waits up to one period for the robot's report; a report later than that is a 100 ms link
//! deadline miss. It reconnects with backoff when the connection drops. Safety: when no motor
//! command has come from the pipeline for two link periods it sends Stop instead, and it sends
//! Stop when it shuts down; the robot's own watchdog covers a stalled link.

use anyhow::Result;
use serde::{Deserialize, Serialize};
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream, ToSocketAddrs};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tct_interfaces::SensorReading;
use tct_interfaces::msg::Metric;
use tct_interfaces::robot_link::{Command, DecodeStats, Decoder, Frame, LINK_PERIOD_MS, Mode, Report, status};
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
}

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
    /// Starts the link to `robot` (`HOST:PORT`); `wheels` sends each wheel's speed
    /// (differential drive) instead of one velocity.
    pub fn start(robot: &str, wheels: bool) -> Result<Link> {
        let addr: SocketAddr = robot
            .to_socket_addrs()
            .map_err(|e| anyhow::anyhow!("--robot {robot}: {e}"))?
            .next()
            .ok_or_else(|| anyhow::anyhow!("--robot {robot}: no address"))?;
        let shared = Arc::new(Mutex::new(Shared { wheels, ..Shared::default() }));
        let stop = Arc::new(AtomicBool::new(false));
        let thread = {
            let (shared, stop) = (Arc::clone(&shared), Arc::clone(&stop));
            std::thread::spawn(move || run(addr, &shared, &stop))
        };
        Ok(Link { shared, stop, thread: Some(thread) })
    }

    /// Notes one of the pipeline's 16 ms commands.
    pub fn command(&self, cmd: tct_interfaces::MotorCommand) {
        let mut s = lock(&self.shared);
        s.velocity_sum += f64::from(cmd.velocity_cm_s);
        s.wheel_sum.0 += f64::from(cmd.left_cm_s);
        s.wheel_sum.1 += f64::from(cmd.right_cm_s);
        s.velocity_count += 1;
        s.last_motor = Some(Instant::now());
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

pub(crate) fn next_command(s: &mut Shared, seq: u32, now: Instant) -> Command {
    let period = Duration::from_millis(LINK_PERIOD_MS);
    // More than one link period without a command (six 16 ms cycles): the next send, at most
    // one more period away, is a Stop, so the robot hears it within two link periods.
    let quiet = s.last_motor.is_none_or(|t| now - t > period);
    if quiet && !s.stopped && s.last_motor.is_some() {
        s.counters.safety_stops += 1;
    }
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

fn run(addr: SocketAddr, shared: &Mutex<Shared>, stop: &AtomicBool) {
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
        backoff = Duration::from_millis(100);
        let _ = stream.set_nodelay(true);
        {
            let mut s = lock(shared);
            s.counters.connects += 1;
            s.connected = true;
            s.end_outage();
        }
        let mut decoder = Decoder::default();
        let mut next = Instant::now();
        let mut buf = [0u8; 512];
        let ok = loop {
            if stop.load(Ordering::Relaxed) {
                seq = seq.wrapping_add(1);
                let bye = Command { seq, mode: Mode::Stop, velocity_mm_s: 0, left_mm_s: 0, right_mm_s: 0 };
                let _ = stream.write_all(&Frame::Command(bye).encode());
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
            seq = seq.wrapping_add(1);
            let cmd = next_command(&mut lock(shared), seq, Instant::now());
            let t0 = Instant::now();
            if stream.write_all(&Frame::Command(cmd).encode()).is_err() {
                break false;
            }
            lock(shared).counters.sent += 1;
            // Wait up to one link period for the answer.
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
                    Ok(n) => decoder.push(&buf[..n]),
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
                        if r.seq == seq {
                            answered = true;
                            s.counters.answered += 1;
                            s.metrics.record(Metric::LinkRoundTrip, t0.elapsed().as_nanos() as u64);
                        }
                    }
                }
            }
            {
                let mut s = lock(shared);
                s.counters.decode = s.decode_before.plus(&decoder.stats);
                if !answered {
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

    #[test]
    fn the_link_sends_the_mean_command_and_stops_when_the_pipeline_is_quiet() {
        let t0 = Instant::now();
        let mut s = Shared::default();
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
        let mut w = Shared { wheels: true, ..Shared::default() };
        push(&mut w, 0.0, 4.0, 8.0, t0);
        push(&mut w, 0.0, 6.0, 12.0, t0);
        let c = next_command(&mut w, 1, t0);
        assert_eq!((c.mode, c.left_mm_s, c.right_mm_s), (Mode::Wheels, 50, 100));
    }

    #[test]
    fn a_reading_at_the_range_is_nothing_in_range() {
        let r = Report { seq: 1, right_mm: 800, left_mm: 253, status: status::AT_TARGET, robot_ms: 0 };
        assert_eq!(reading(&r, 80.0), SensorReading { right_cm: None, left_cm: Some(25.3) });
        assert!(at_target(&r));
    }
}
