//! A recorded run played back (`--backend replay`, `tct launch --gateway replay --replay
//! FILE.mcap`): the robot states of a recording, in their order, are the robot; each motor command
//! that comes back is compared, bit for bit, with the one the recording holds for that cycle.
//!
//! The launcher reads the recording and hands the gateway a [`ReplayInput`] file; the world does
//! not move here (the states are the recorded ones whatever the brain answers), so the replay of
//! a run into the brain it had reproduces its motor commands exactly, and any difference is the
//! brain's.

use crate::result::{CatchEvent, GatewayResult, ReplayResult};
use crate::robot::Robot;
use serde::{Deserialize, Serialize};
use tct_interfaces::msg::{Header, MotorFrame, Phase, RobotState};
use tct_interfaces::{CYCLE_S, MotorCommand};
use tct_runtime::{Counters, Metrics};

/// What the launcher takes out of a recording for the gateway (a postcard file).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ReplayInput {
    /// Every robot state of the recording, in cycle order, the stop message last.
    pub states: Vec<RobotState>,
    /// The recorded motor commands, in cycle order (empty: the motor channel was not recorded).
    pub motors: Vec<MotorFrame>,
}

impl ReplayInput {
    /// Checks that the states are a whole run: at least one, in consecutive cycles; and the motor
    /// commands (if any) in consecutive cycles (each is compared by its cycle).
    pub fn check(&self) -> anyhow::Result<()> {
        anyhow::ensure!(!self.states.is_empty(), "the recording has no robot state");
        consecutive(
            self.states.iter().map(|s| s.header.cycle),
            "robot states",
            ": a replay needs every cycle (--record-every 1)",
        )?;
        consecutive(self.motors.iter().map(|m| m.header.cycle), "motor commands", "")
    }
}

/// Refuses a jump in `cycles`, naming `what` and adding `hint`.
fn consecutive(cycles: impl Iterator<Item = u64>, what: &str, hint: &str) -> anyhow::Result<()> {
    let mut last: Option<u64> = None;
    for c in cycles {
        if let Some(l) = last {
            anyhow::ensure!(c == l + 1, "the recorded {what} jump from cycle {l} to {c}{hint}");
        }
        last = Some(c);
    }
    Ok(())
}

/// The recording as the robot of the cycle clock.
#[derive(Debug)]
pub struct ReplayRobot {
    input: ReplayInput,
    at: Position,
}

/// Where a replay is: the whole of its checkpoint (the input is the launcher's file again).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
struct Position {
    /// The next state to play.
    next: usize,
    /// The recorded state of the cycle in flight.
    in_flight: Option<usize>,
    /// Training cycles played so far (for the catch times).
    train_cycles: u64,
    result: GatewayResult,
    replay: ReplayResult,
}

impl ReplayRobot {
    /// A robot that plays `input`; `clock` is the run's clock, by name, for the result.
    pub fn new(input: ReplayInput, clock: &str) -> ReplayRobot {
        let replay = ReplayResult { states: input.states.len() as u64, ..ReplayResult::default() };
        let at = Position {
            next: 0,
            in_flight: None,
            train_cycles: 0,
            result: GatewayResult { clock: clock.into(), ..GatewayResult::default() },
            replay,
        };
        ReplayRobot { input, at }
    }

    /// The recorded command of the recorded cycle `cycle`.
    fn recorded_command(&self, cycle: u64) -> Option<&MotorFrame> {
        let first = self.input.motors.first()?.header.cycle;
        self.input.motors.get(usize::try_from(cycle.checked_sub(first)?).ok()?).filter(|m| m.header.cycle == cycle)
    }
}

/// Whether two commands are the same bits.
fn same(a: &MotorCommand, b: &MotorCommand) -> bool {
    a.velocity_cm_s.to_bits() == b.velocity_cm_s.to_bits()
        && a.left_cm_s.to_bits() == b.left_cm_s.to_bits()
        && a.right_cm_s.to_bits() == b.right_cm_s.to_bits()
}

impl Robot for ReplayRobot {
    const SIMULATED: bool = true;

    fn state(&self) -> anyhow::Result<Vec<u8>> {
        Ok(postcard::to_allocvec(&self.at)?)
    }

    fn restore(&mut self, state: &[u8]) -> anyhow::Result<()> {
        self.at = postcard::from_bytes(state)?;
        Ok(())
    }

    fn next_state(&mut self, header: Header, c: &mut Counters) -> RobotState {
        let Some(recorded) = self.input.states.get(self.at.next).copied() else {
            // Past the recording's end (it had no stop message): the run ends here.
            let mut stop = self.input.states.last().copied().unwrap_or_default();
            stop.episode.stop = 1;
            return RobotState { header, episode: stop.episode, ..RobotState::default() };
        };
        self.at.in_flight = Some(self.at.next);
        self.at.next += 1;
        if recorded.caught_after_cycles > 0 && !recorded.episode.stops() {
            c.catches += 1;
            c.phase_catches += 1;
            if recorded.episode.phase() == Phase::Train {
                self.at.result.train_catches.push(CatchEvent {
                    t_s: self.at.train_cycles as f64 * CYCLE_S,
                    catch_s: f64::from(recorded.caught_after_cycles) * CYCLE_S,
                });
            }
        }
        RobotState { header, ..recorded }
    }

    fn command(&mut self, cmd: MotorCommand, c: &mut Counters) {
        let Some(i) = self.at.in_flight.take() else { return };
        let s = self.input.states[i];
        c.sim_s += CYCLE_S;
        c.phase_sim_s += CYCLE_S;
        match s.episode.phase() {
            Phase::Train => {
                self.at.train_cycles += 1;
                self.at.result.train_sim_s = self.at.train_cycles as f64 * CYCLE_S;
            }
            Phase::Run => self.at.result.run_cycles += 1,
            _ => {}
        }
        if let Some(m) = self.recorded_command(s.header.cycle).copied() {
            self.at.replay.compared += 1;
            if same(&cmd, &m.command()) {
                self.at.replay.identical += 1;
            } else if self.at.replay.first_difference.is_none() {
                self.at.replay.first_difference = Some(s.header.cycle);
            }
        }
    }

    fn missed(&mut self, _c: &mut Counters) {
        // Wall clock: the cycle's state was played; its command never came.
        self.at.replay.missed += u64::from(self.at.in_flight.take().is_some());
    }

    fn finish(mut self, complete: bool, _: &mut Counters, _: &mut Metrics) -> GatewayResult {
        self.at.result.complete = complete;
        self.at.replay.played = self.at.next as u64;
        self.at.result.replay = Some(self.at.replay);
        self.at.result
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tct_interfaces::msg::Episode;

    fn state(cycle: u64, phase: Phase, caught: u32, stop: bool) -> RobotState {
        RobotState {
            header: Header { cycle, ..Header::default() },
            episode: Episode { phase: phase as u8, stop: u8::from(stop), ..Episode::default() },
            caught_after_cycles: caught,
            ..RobotState::default()
        }
    }

    fn motor(cycle: u64, v: f32) -> MotorFrame {
        MotorFrame { header: Header { cycle, ..Header::default() }, velocity_cm_s: v, ..MotorFrame::default() }
    }

    /// The states are played in order under the clock's headers; commands are compared bit for
    /// bit with the recorded ones (the first differing cycle named); catches are counted.
    #[test]
    fn it_plays_the_states_and_compares_the_commands() {
        let input = ReplayInput {
            states: vec![
                state(10, Phase::Train, 0, false),
                state(11, Phase::Train, 5, false),
                state(12, Phase::Train, 0, false),
                state(13, Phase::Train, 0, true),
            ],
            motors: vec![motor(10, 1.0), motor(11, -0.0), motor(12, 2.5)],
        };
        input.check().expect("a whole run");
        let mut r = ReplayRobot::new(input, "lockstep");
        let mut c = Counters::default();
        let mut played = Vec::new();
        for (k, v) in [(1u64, 1.0f32), (2, 0.0), (3, 2.5)] {
            let s = r.next_state(Header { cycle: k, ..Header::default() }, &mut c);
            played.push((s.header.cycle, s.caught_after_cycles));
            r.command(MotorCommand { velocity_cm_s: v, ..MotorCommand::default() }, &mut c);
        }
        let stop = r.next_state(Header { cycle: 4, ..Header::default() }, &mut c);
        assert!(stop.episode.stops());
        assert_eq!(played, [(1, 0), (2, 5), (3, 0)]);
        assert_eq!(c.catches, 1);
        let res = r.finish(true, &mut c, &mut Metrics::default());
        let rep = res.replay.expect("a replay result");
        // 0.0 and -0.0 are different bits: the second command differs.
        assert_eq!((rep.compared, rep.identical, rep.first_difference), (3, 2, Some(11)));
        assert_eq!(res.train_catches.len(), 1);
        assert!((res.train_sim_s - 3.0 * CYCLE_S).abs() < 1e-12);
    }

    #[test]
    fn a_decimated_recording_is_refused() {
        let input = ReplayInput {
            states: vec![state(1, Phase::Train, 0, false), state(11, Phase::Train, 0, false)],
            motors: vec![],
        };
        let e = input.check().expect_err("a gap").to_string();
        assert!(e.contains("--record-every 1"), "{e}");
        assert!(ReplayInput::default().check().is_err());
    }
}
