use super::*;
use crate::cycle_clock::CycleClock;
use crate::hardware::next_command;
use std::time::Duration;
use tct_interfaces::msg::MotorFrame;
use tct_interfaces::robot_link::{Mode, Report, status};
use tct_runtime::Clock;
use tct_runtime::stage::CYCLE_NS;

fn robot(cycles: u64, stop_at_target: bool) -> HardwareRobot {
    let run = HardwareRun { cycles, seed: 4, range_cm: 80.0, stop_at_target };
    HardwareRobot::new(Link::detached(false), run, "wall")
}

fn report(right_mm: u16, at_target: bool) -> Report {
    Report { seq: 1, right_mm, left_mm: 800, status: if at_target { status::AT_TARGET } else { 0 }, robot_ms: 0 }
}

/// Makes `r` the robot's latest report, received `age` ago.
fn latest(robot: &HardwareRobot, r: Report, age: Duration) {
    let at = Instant::now().checked_sub(age).expect("a machine up for longer than a second");
    robot.link().shared.lock().expect("lock").latest = Some((r, at));
}

fn header(cycle: u64) -> Header {
    Header { cycle, sample_ns: cycle * CYCLE_NS, sent_ns: cycle * CYCLE_NS }
}

#[test]
fn a_stale_report_is_marked_and_carries_no_reading() {
    let mut r = robot(100, false);
    let mut c = Counters::default();
    let first = r.next_state(header(1), &mut c);
    assert!(first.episode.starts());
    assert!(!first.is_stale(), "no report yet is not a stale report");
    latest(&r, report(253, false), Duration::ZERO);
    let fresh = r.next_state(header(2), &mut c);
    assert!(!fresh.is_stale());
    assert_eq!(fresh.reading().right_cm, Some(25.3));
    latest(&r, report(253, false), STALE_AFTER + Duration::from_millis(50));
    let stale = r.next_state(header(3), &mut c);
    assert!(stale.is_stale(), "{stale:?}");
    assert_eq!(stale.reading().right_cm, None);
    let result = r.finish(true, &mut c, &mut Metrics::default());
    let link = result.link.expect("link counters");
    assert_eq!(link.stale_cycles, 1);
    assert_eq!(result.degraded, None, "the link was never lost");
    assert_eq!(result.run_cycles, 3);
}

#[test]
fn a_robot_that_never_answered_is_stale_two_link_periods_in() {
    let mut r = robot(100, false);
    let mut c = Counters::default();
    assert!(!r.next_state(header(1), &mut c).is_stale(), "the first report cannot be back yet");
    r.start = Instant::now().checked_sub(STALE_AFTER + Duration::from_millis(50));
    let silent = r.next_state(header(2), &mut c);
    assert!(silent.is_stale(), "no report two link periods into the run is no reading: {silent:?}");
    assert_eq!(silent.reading().right_cm, None);
    latest(&r, report(253, false), Duration::ZERO);
    assert!(!r.next_state(header(3), &mut c).is_stale());
    let link = r.finish(true, &mut c, &mut Metrics::default()).link.expect("link counters");
    assert_eq!(link.stale_cycles, 1);
}

#[test]
fn arriving_at_the_target_is_one_catch_and_can_end_the_run() {
    let mut r = robot(100, true);
    let mut c = Counters::default();
    latest(&r, report(300, true), Duration::ZERO);
    let at = r.next_state(header(1), &mut c);
    assert!(at.caught().is_some());
    assert_eq!(c.catches, 1);
    // At the target, the run stops at the next cycle.
    let next = r.next_state(header(2), &mut c);
    assert!(next.episode.stops());
    assert_eq!(c.catches, 1, "staying at the target is not another catch");
    let result = r.finish(true, &mut c, &mut Metrics::default());
    assert_eq!(result.run_catches, 1);
    assert!(result.at_target_s.is_some());
}

#[test]
fn a_lost_link_makes_the_run_degraded() {
    let r = robot(10, false);
    r.link().shared.lock().expect("lock").counters.disconnects = 1;
    let result = r.finish(false, &mut Counters::default(), &mut Metrics::default());
    assert!(result.degraded.as_deref().is_some_and(|d| d.contains("lost 1 time")), "{result:?}");
    assert!(!result.complete);
}

#[test]
fn the_cycle_commands_go_to_the_link_and_a_missing_command_stops_the_motors() {
    let t0 = Instant::now();
    let period = Duration::from_nanos(CYCLE_NS);
    let mut clock = CycleClock::new(robot(100, false), Clock::Wall, t0);
    for k in 0..3u32 {
        let s = clock.tick(t0 + period * k, u64::from(k) * CYCLE_NS).expect("a cycle on every tick");
        let m = MotorFrame { header: s.header, episode: s.episode, velocity_cm_s: 10.0, ..MotorFrame::default() };
        clock.receive(&m, s.header.sample_ns + 1000);
    }
    let link = &clock.robot().link().shared;
    let now = Instant::now();
    // The robot answered just now (without a fresh report the link would send Stop).
    link.lock().expect("lock").latest = Some((report(800, false), now));
    let sent = next_command(&mut link.lock().expect("lock"), 1, now);
    assert_eq!((sent.mode, sent.velocity_mm_s), (Mode::Linear, 100), "the mean of the cycles' commands");
    // The pipeline goes quiet for longer than a link period: the link sends Stop.
    let quiet = next_command(&mut link.lock().expect("lock"), 2, now + Duration::from_millis(150));
    assert_eq!(quiet.mode, Mode::Stop);
    assert_eq!(clock.counters.cycles, 3);
}
