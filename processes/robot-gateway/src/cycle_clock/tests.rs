use super::*;
use tct_interfaces::MotorCommand;
use tct_interfaces::msg::Episode;

/// A robot that runs `cycles` cycles and remembers what the clock told it; `SIM` says whether
/// it counts as simulated.
#[derive(Debug, Default)]
struct Fake<const SIM: bool> {
    cycles: u64,
    commands: Vec<f32>,
    missed: u32,
    finished: Option<bool>,
}

impl<const SIM: bool> Robot for Fake<SIM> {
    const SIMULATED: bool = SIM;

    fn next_state(&mut self, header: Header, _: &mut Counters) -> RobotState {
        let stop = header.cycle > self.cycles;
        RobotState { header, episode: Episode { stop: u8::from(stop), ..Episode::default() }, ..RobotState::default() }
    }

    fn command(&mut self, cmd: MotorCommand, _: &mut Counters) {
        self.commands.push(cmd.velocity_cm_s);
    }

    fn missed(&mut self, _: &mut Counters) {
        self.missed += 1;
    }

    fn finish(mut self, complete: bool, _: &mut Counters, _: &mut Metrics) -> GatewayResult {
        self.finished = Some(complete);
        GatewayResult { complete, run_cycles: self.commands.len() as u64, ..GatewayResult::default() }
    }
}

/// The motor frame that answers `s` with `velocity`, sent back at `at_ns`.
fn answer(s: &RobotState, velocity: f32, at_ns: u64) -> MotorFrame {
    MotorFrame {
        header: Header { cycle: s.header.cycle, sample_ns: s.header.sample_ns, sent_ns: at_ns },
        episode: s.episode,
        velocity_cm_s: velocity,
        ..MotorFrame::default()
    }
}

const MS: u64 = 1_000_000;

#[test]
fn lockstep_starts_a_cycle_only_when_the_last_one_is_back_and_ends_on_the_stop_echo() {
    let t0 = Instant::now();
    let mut clock = CycleClock::new(Fake::<true> { cycles: 2, ..Fake::default() }, Clock::Lockstep, t0);
    let first = clock.tick(t0, MS).expect("the first cycle starts at once");
    assert_eq!(first.header.cycle, 1);
    assert!(clock.tick(t0, 2 * MS).is_none(), "cycle 1 is in flight");
    // A frame of another cycle is not the command of the cycle in flight.
    clock.receive(&MotorFrame { header: Header { cycle: 7, ..first.header }, ..answer(&first, 9.0, 2 * MS) }, 2 * MS);
    assert!(clock.tick(t0, 2 * MS).is_none());
    clock.receive(&answer(&first, 1.0, 3 * MS), 3 * MS);
    let second = clock.tick(t0, 4 * MS).expect("cycle 1 is back");
    assert_eq!(second.header.cycle, 2);
    clock.receive(&answer(&second, 2.0, 5 * MS), 5 * MS);
    let stop = clock.tick(t0, 6 * MS).expect("the stop message");
    assert!(stop.episode.stops());
    assert!(clock.tick(t0, 7 * MS).is_none(), "no cycle after the stop");
    assert!(!clock.finished(), "the stop has not come back yet");
    clock.receive(&answer(&stop, 0.0, 8 * MS), 8 * MS);
    assert!(clock.finished());
    let c = clock.counters;
    assert_eq!((c.cycles, c.cycle_misses, c.dropped), (2, 0, 1));
    assert_eq!(c.last.cycle, 2);
    assert_eq!(clock.metrics.get(Metric::CyclePeriod).map(|h| h.len()), Some(2));
    assert_eq!(clock.robot().commands, vec![1.0, 2.0]);
    let (result, _, _) = clock.finish();
    assert!(result.complete);
}

#[test]
fn in_lockstep_a_command_later_than_a_cycle_is_a_miss_for_the_simulated_robot_only() {
    fn late<const SIM: bool>() -> Counters {
        let t0 = Instant::now();
        let mut clock = CycleClock::new(Fake::<SIM> { cycles: 5, ..Fake::default() }, Clock::Lockstep, t0);
        let s = clock.tick(t0, MS).expect("cycle 1");
        clock.receive(&answer(&s, 1.0, 30 * MS), MS + CYCLE_NS + 1);
        assert_eq!(clock.robot().commands, vec![1.0], "a late command is still applied");
        clock.counters
    }
    let sim = late::<true>();
    assert_eq!((sim.cycles, sim.cycle_misses), (1, 1));
    let hw = late::<false>();
    assert_eq!((hw.cycles, hw.cycle_misses), (1, 0));
}

#[test]
fn the_wall_clock_ticks_every_16_ms_and_counts_a_command_not_back_as_a_miss() {
    fn run<const SIM: bool>() -> CycleClock<Fake<SIM>> {
        let t0 = Instant::now();
        let period = Duration::from_nanos(CYCLE_NS);
        let mut clock = CycleClock::new(Fake::<SIM> { cycles: 100, ..Fake::default() }, Clock::Wall, t0);
        let s1 = clock.tick(t0, 0).expect("cycle 1 at the start");
        assert_eq!(clock.wake_at(t0 + 10 * period), t0 + period, "wakes for the next tick");
        clock.receive(&answer(&s1, 1.0, 5 * MS), 5 * MS);
        assert!(clock.tick(t0 + period / 2, 8 * MS).is_none(), "the wall clock waits for its tick");
        let s2 = clock.tick(t0 + period, 16 * MS).expect("cycle 2 on its tick");
        // Cycle 2's command does not come back before cycle 3 is due.
        let s3 = clock.tick(t0 + 2 * period, 32 * MS).expect("cycle 3 on its tick, not waiting");
        assert_eq!((s2.header.cycle, s3.header.cycle), (2, 3));
        // Cycle 2's command comes after all: too late, dropped.
        clock.receive(&answer(&s2, 2.0, 33 * MS), 33 * MS);
        clock.receive(&answer(&s3, 3.0, 34 * MS), 34 * MS);
        assert_eq!(clock.robot().commands, vec![1.0, 3.0]);
        assert_eq!(clock.robot().missed, 1);
        clock
    }
    let sim = run::<true>().counters;
    // The simulated world ran cycle 2 with the last command: three cycles, one missed.
    assert_eq!((sim.cycles, sim.cycle_misses, sim.dropped), (3, 1, 1));
    // The robot on the link moved on its own: two cycles handled, one missed, never both.
    let hw = run::<false>().counters;
    assert_eq!((hw.cycles, hw.cycle_misses, hw.dropped), (2, 1, 1));
}

#[test]
fn a_stop_that_was_not_asked_for_does_not_end_the_run() {
    let t0 = Instant::now();
    let mut clock = CycleClock::new(Fake::<true> { cycles: 3, ..Fake::default() }, Clock::Lockstep, t0);
    let s = clock.tick(t0, MS).expect("cycle 1");
    let mut stray = answer(&s, 0.0, 2 * MS);
    stray.episode.stop = 1;
    clock.receive(&stray, 2 * MS);
    assert!(!clock.finished());
    let (result, _, _) = clock.finish();
    assert!(!result.complete, "a run that ends before its stop came back is not complete");
}

/// Every cycle that starts names its boundary first, with the clock as it was before it (what
/// a checkpoint of that boundary holds), and no boundary is named without a cycle starting:
/// on the wall clock at instants around each tick, and in lockstep.
#[test]
fn a_cycle_starts_only_after_its_boundary_was_named_with_the_clock_before_it() {
    let t0 = Instant::now();
    let period = Duration::from_nanos(CYCLE_NS);
    for mode in [Clock::Wall, Clock::Lockstep] {
        let mut clock = CycleClock::new(Fake::<true> { cycles: 1000, ..Fake::default() }, mode, t0);
        let mut started = Vec::new();
        // Instants a seventh of a period apart (and in lockstep the answer in between), so
        // that calls fall just before and just after every tick.
        for k in 0..70u32 {
            let (now, now_ns) = (t0 + period * k / 7, u64::from(k) * CYCLE_NS / 7);
            let mut named = None;
            let s = clock
                .tick_after_boundary(
                    now,
                    || now_ns,
                    |c, next| {
                        assert_eq!(c.cycle + 1, next, "{mode:?}: the clock before the cycle");
                        named = Some(next);
                        Ok(())
                    },
                )
                .expect("no error");
            assert_eq!(named, s.as_ref().map(|s| s.header.cycle), "{mode:?}: call {k}");
            if let Some(s) = s {
                assert_eq!(s.header.sample_ns, now_ns);
                clock.receive(&answer(&s, 1.0, now_ns), now_ns);
                started.push(s.header.cycle);
            }
        }
        let want: Vec<u64> = (1..=started.len() as u64).collect();
        assert_eq!(started, want, "{mode:?}");
        assert!(started.len() >= 10, "{mode:?}: {started:?}");
    }
}
