use super::*;
use crate::Placement;
use crate::cycle_clock::CycleClock;
use std::time::Duration;
use tct_interfaces::msg::MotorFrame;
use tct_runtime::Clock;
use tct_runtime::stage::CYCLE_NS;

fn worlds() -> Worlds {
    Worlds { kind: WorldKind::Linear, linear: WorldConfig::PAPER, diff: DiffDriveConfig::TABRIZBOT }
}

fn trial(index: u32, robot_cm: f32, target_cm: f32, max_cycles: u64) -> EpisodeSpec {
    EpisodeSpec::Trial {
        phase: Phase::EvalBefore,
        index,
        placement: Placement { robot_cm, target_cm },
        seed: 10 + u64::from(index),
        max_cycles,
    }
}

fn answer(s: &RobotState, velocity_cm_s: f32) -> MotorFrame {
    MotorFrame { header: s.header, episode: s.episode, velocity_cm_s, ..MotorFrame::default() }
}

/// Drives `robot` in lockstep with `drive` choosing each cycle's velocity; returns the states
/// sent, up to and including the stop.
fn lockstep(robot: SimRobot, mut drive: impl FnMut(&RobotState) -> f32) -> (Vec<RobotState>, GatewayResult, Counters) {
    let t0 = Instant::now();
    let mut clock = CycleClock::new(robot, Clock::Lockstep, t0);
    let mut states = Vec::new();
    for k in 0..10_000u64 {
        let s = clock.tick(t0, k * CYCLE_NS).expect("lockstep: a cycle starts once the last is back");
        states.push(s);
        clock.receive(&answer(&s, drive(&s)), k * CYCLE_NS + 1000);
        if clock.finished() {
            break;
        }
    }
    let (result, c, _) = clock.finish();
    (states, result, c)
}

#[test]
fn a_catch_ends_a_trial_and_a_timeout_ends_the_next() {
    let episodes = vec![trial(0, 50.0, 52.0, 100), trial(1, 10.0, 90.0, 3)];
    let robot = SimRobot::new(worlds(), 1, episodes, "lockstep");
    // 200 cm/s passes over a target 2 cm away within one cycle; then the robot stands still.
    let (states, result, c) = lockstep(robot, |s| if s.episode.trial == 0 { 200.0 } else { 0.0 });
    assert_eq!(states.len(), 1 + 3 + 1, "one cycle to the catch, three to the timeout, the stop");
    let (first, second) = (states[0], states[1]);
    assert!(first.episode.starts() && first.episode.trial == 0);
    assert_eq!((first.robot_cm, first.target_cm), (50.0, 52.0));
    assert_eq!(first.reading().right_cm, Some(2.0), "the target is on the right");
    // The catch ended trial 0: the next cycle starts trial 1 at its own placement.
    assert!(second.episode.starts() && second.episode.trial == 1, "{second:?}");
    assert_eq!((second.robot_cm, second.target_cm), (10.0, 90.0));
    assert!(!states[2].episode.starts());
    assert!(states[4].episode.stops());
    let e = &result.evaluations["eval-before"];
    assert_eq!(e.timed_out, vec![false, true]);
    assert_eq!(e.times_s, vec![CYCLE_S, 3.0 * CYCLE_S]);
    assert!(result.complete);
    assert_eq!((c.cycles, c.catches), (4, 1));
}

#[test]
fn training_counts_its_catches_and_ends_at_enough_of_them() {
    let episodes = vec![EpisodeSpec::Train { cycles: 5000, until_catches: Some(2) }];
    let robot = SimRobot::new(worlds(), 3, episodes, "lockstep");
    let toward = |s: &RobotState| if s.target_cm > s.robot_cm { 50.0 } else { -50.0 };
    let (states, result, c) = lockstep(robot, toward);
    assert_eq!(result.train_catches.len(), 2, "{result:?}");
    assert_eq!(c.catches, 2);
    let cycles = states.len() as u64 - 1;
    assert!(cycles < 5000, "ended by its catches, not its length");
    assert_eq!(result.train_sim_s, cycles as f64 * CYCLE_S);
    // The catch of a cycle is in the next cycle's state, for the dopamine stage.
    let caught: Vec<usize> = (0..states.len()).filter(|&k| states[k].caught().is_some()).collect();
    assert_eq!(caught.len(), 1, "the second catch ended the training: its state is the stop");
    assert_eq!(states[caught[0]].catches, 1);
    assert!(states.last().is_some_and(|s| s.episode.stops()));
}

#[test]
fn on_a_missed_deadline_the_world_moves_with_the_last_command() {
    let robot = SimRobot::new(worlds(), 1, vec![trial(0, 10.0, 90.0, 100)], "wall");
    let t0 = Instant::now();
    let period = Duration::from_nanos(CYCLE_NS);
    let mut clock = CycleClock::new(robot, Clock::Wall, t0);
    let s1 = clock.tick(t0, 0).expect("cycle 1");
    clock.receive(&answer(&s1, 50.0), 1000);
    let s2 = clock.tick(t0 + period, CYCLE_NS).expect("cycle 2");
    // No command for cycle 2.
    let s3 = clock.tick(t0 + 2 * period, 2 * CYCLE_NS).expect("cycle 3");
    let step = 50.0 * CYCLE_S as f32;
    assert!((s2.robot_cm - (10.0 + step)).abs() < 1e-4, "{s2:?}");
    assert!((s3.robot_cm - (10.0 + 2.0 * step)).abs() < 1e-4, "kept its velocity: {s3:?}");
    assert_eq!((clock.counters.cycles, clock.counters.cycle_misses), (2, 1));
}

/// A training restored from a checkpoint times its wall clock over every launch it ran in, so
/// the real-time factor of a resumed run divides all of its training by all of its wall time
/// (it used to be the last launch's wall time alone), and the time between the launches is not
/// counted.
#[test]
fn a_restored_training_keeps_the_wall_time_it_ran_before() {
    let episodes = vec![EpisodeSpec::Train { cycles: 5000, until_catches: None }];
    let first = SimRobot::new(worlds(), 3, episodes.clone(), "lockstep");
    std::thread::sleep(Duration::from_millis(60));
    let state = first.state().expect("state");
    // The gap between the kill and the resume.
    std::thread::sleep(Duration::from_millis(120));
    let mut second = SimRobot::new(worlds(), 3, episodes, "lockstep");
    second.restore(&state).expect("restore");
    std::thread::sleep(Duration::from_millis(30));
    let r = second.finish(false, &mut Counters::default(), &mut Metrics::default());
    assert!(r.train_wall_s >= 0.09, "60 ms before and 30 ms after the restore: {}", r.train_wall_s);
    assert!(r.train_wall_s < 0.21, "the 120 ms between the launches counted: {}", r.train_wall_s);
}
