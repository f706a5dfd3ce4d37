//! `tct launch --gateway replay --replay FILE.mcap`: what the gateway plays, taken out of a
//! recording, and what the replay found against it.

use super::read::Recording;
use anyhow::{Context, Result, bail};
use robot_gateway::replay_robot::ReplayInput;
use robot_gateway::result::ReplayResult;
use serde::Serialize;
use std::path::PathBuf;
use tct_interfaces::msg::{MotorFrame, RobotState};

/// The robot states and motor commands of `rec`, checked for a replay: every cycle of the robot
/// state (a recording made with `--record-every 1`). The motor commands are looked up by cycle
/// in one unbroken run: where they have gaps (a wall-clock run whose brain missed cycles), the
/// longest such run is compared, with a warning, rather than the replay refused.
pub fn input(rec: &Recording) -> Result<ReplayInput> {
    let shown = rec.path.display();
    let every = |topic: &str| {
        rec.info
            .channels
            .iter()
            .find(|c| c.topic == topic)
            .map(|c| c.metadata.get("every").cloned().unwrap_or_default())
    };
    match every("/tct/robot_state") {
        None => bail!("{shown} has no /tct/robot_state channel: a replay plays the recorded robot states"),
        Some(e) if e != "1" => {
            bail!("{shown} has every {e}th cycle of the robot state: a replay needs every cycle (--record-every 1)")
        }
        Some(_) => {}
    }
    let mut input = ReplayInput::default();
    let compare = every("/tct/motor").is_some_and(|e| e == "1");
    if !compare {
        eprintln!(
            "warning: {shown} has no /tct/motor channel of every cycle: the replay plays its robot states but \
             compares no motor command"
        );
    }
    for m in mcap::MessageStream::new(&rec.buf)? {
        let m = m.with_context(|| format!("reading {shown}"))?;
        match m.channel.topic.as_str() {
            "/tct/robot_state" => input.states.push(
                serde_json::from_slice::<RobotState>(&m.data)
                    .with_context(|| format!("{shown}: a robot state of cycle {} does not decode", m.sequence))?,
            ),
            "/tct/motor" if compare => input.motors.push(
                serde_json::from_slice::<MotorFrame>(&m.data)
                    .with_context(|| format!("{shown}: a motor command of cycle {} does not decode", m.sequence))?,
            ),
            _ => {}
        }
    }
    // Messages are in the order they were written, which is cycle order per channel.
    let recorded = input.motors.len();
    input.motors = longest_run(std::mem::take(&mut input.motors));
    if let (Some(a), Some(b)) = (input.motors.first(), input.motors.last())
        && input.motors.len() < recorded
    {
        eprintln!(
            "warning: {shown}: the recorded motor commands have gaps; only the {} of cycles {}..{} (their longest \
             unbroken run, of {recorded}) are compared",
            input.motors.len(),
            a.header.cycle,
            b.header.cycle
        );
    }
    input.check().with_context(|| format!("{shown} cannot be replayed"))?;
    Ok(input)
}

/// The longest run of `motors` in consecutive cycles (the first of equally long ones): what the
/// replay compares, looking a command up by its cycle.
fn longest_run(motors: Vec<MotorFrame>) -> Vec<MotorFrame> {
    let (mut best, mut start) = (0..0, 0);
    for i in 1..=motors.len() {
        if i == motors.len() || motors[i].header.cycle != motors[i - 1].header.cycle.wrapping_add(1) {
            if i - start > best.len() {
                best = start..i;
            }
            start = i;
        }
    }
    if best.len() == motors.len() { motors } else { motors[best].to_vec() }
}

/// What the recorded run's report (attached to the recording) says its weights were.
pub fn recorded_weights(rec: &Recording) -> Result<Option<String>> {
    let Some(bytes) = rec.attachment(super::REPORT_ATTACHMENT)? else { return Ok(None) };
    let report: serde_json::Value = serde_json::from_slice(&bytes).context("the recording's report.json")?;
    Ok(report["weights_sha256"].as_str().map(str::to_string))
}

/// The report's `replay`: the recording, and what its replay gave against it.
#[derive(Debug, Clone, Serialize)]
pub struct ReplayReport {
    /// The recording replayed.
    pub file: PathBuf,
    /// The recorded run's seed and clock, from its metadata.
    pub recorded_seed: Option<String>,
    /// Its clock.
    pub recorded_clock: Option<String>,
    /// The gateway's comparison of the motor commands.
    pub motor: ReplayResult,
    /// Every recorded state played and every recorded command came back with the same bits.
    pub motor_identical: bool,
    /// The recorded run's trained weights (from its report).
    pub recorded_weights_sha256: Option<String>,
    /// Whether the replayed brain ended with the same weights.
    pub weights_identical: Option<bool>,
    /// Whether the recording has the motor commands of every cycle to compare with (`None`
    /// before [`ReplayReport::against`]).
    pub motor_recorded: Option<bool>,
}

impl ReplayReport {
    /// The report of a replay of `file` whose gateway found `motor`; what the recording says of
    /// itself is added by [`ReplayReport::against`].
    pub fn new(file: PathBuf, motor: ReplayResult) -> ReplayReport {
        let motor_identical = motor.played == motor.states
            && motor.compared > 0
            && motor.compared + 1 >= motor.states
            && motor.identical == motor.compared;
        ReplayReport {
            file,
            recorded_seed: None,
            recorded_clock: None,
            motor,
            motor_identical,
            recorded_weights_sha256: None,
            weights_identical: None,
            motor_recorded: None,
        }
    }

    /// Adds what the recording `rec` says of its run, and compares the trained weights
    /// (`weights_sha256`, the replay's).
    pub fn against(&mut self, rec: &Recording, weights_sha256: Option<&str>) -> Result<()> {
        let meta = rec.info.metadata.get(super::RUN_METADATA);
        self.recorded_seed = meta.and_then(|m| m.get("seed").cloned());
        self.recorded_clock = meta.and_then(|m| m.get("clock").cloned());
        self.recorded_weights_sha256 = recorded_weights(rec)?;
        self.motor_recorded =
            Some(rec.info.channels.iter().any(|c| {
                c.topic == "/tct/motor" && c.metadata.get("every").is_some_and(|e| e == "1") && c.messages > 0
            }));
        self.weights_identical = self.recorded_weights_sha256.as_deref().zip(weights_sha256).map(|(a, b)| a == b);
        Ok(())
    }

    /// The verdict in one line.
    pub fn line(&self) -> String {
        let m = &self.motor;
        let weights = match self.weights_identical {
            Some(true) => ", the trained weights identical too".to_string(),
            Some(false) => ", the trained weights differ".to_string(),
            None => String::new(),
        };
        if m.compared == 0 && self.motor_recorded == Some(false) {
            // Nothing recorded to compare is not a difference: it says what was played, and why
            // no command was compared.
            return format!(
                "replay of {}: {} of {} recorded states played; no recorded motor command to compare with \
                 (the recording has no /tct/motor channel of every cycle){weights}",
                self.file.display(),
                m.played,
                m.states
            );
        }
        if self.motor_identical {
            format!(
                "replay of {}: all {} recorded motor commands reproduced bit for bit{weights}",
                self.file.display(),
                m.compared
            )
        } else {
            format!(
                "replay of {}: {} of {} motor commands identical ({} of {} states played{}){}{weights}",
                self.file.display(),
                m.identical,
                m.compared,
                m.played,
                m.states,
                if m.missed > 0 { format!(", {} of them never answered in time", m.missed) } else { String::new() },
                m.first_difference.map(|c| format!(", the first difference at recorded cycle {c}")).unwrap_or_default()
            )
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tct_interfaces::msg::Header;

    fn motors(cycles: &[u64]) -> Vec<MotorFrame> {
        cycles
            .iter()
            .map(|&cycle| MotorFrame { header: Header { cycle, ..Header::default() }, ..MotorFrame::default() })
            .collect()
    }

    fn cycles(m: &[MotorFrame]) -> Vec<u64> {
        m.iter().map(|m| m.header.cycle).collect()
    }

    /// A replay that had no recorded command to compare says so, not "0 of 0 identical".
    #[test]
    fn a_replay_with_nothing_to_compare_says_so() {
        let motor = ReplayResult { states: 50, played: 50, ..ReplayResult::default() };
        let mut r = ReplayReport::new(PathBuf::from("run.mcap"), motor);
        r.motor_recorded = Some(false);
        assert!(!r.motor_identical);
        let line = r.line();
        assert!(line.contains("50 of 50 recorded states played; no recorded motor command to compare"), "{line}");
        assert!(!line.contains("0 of 0"), "{line}");
        // Commands recorded, none came back: that is a failure, said as one.
        r.motor_recorded = Some(true);
        r.motor.missed = 50;
        let line = r.line();
        assert!(
            line.contains("0 of 0 motor commands identical (50 of 50 states played, 50 of them never answered"),
            "{line}"
        );
        let motor = ReplayResult { states: 50, played: 50, compared: 49, identical: 49, ..ReplayResult::default() };
        assert!(ReplayReport::new(PathBuf::from("run.mcap"), motor).line().contains("all 49 recorded motor commands"));
        // On the wall clock, states whose command never came back are named.
        let motor =
            ReplayResult { states: 50, played: 50, compared: 40, identical: 40, missed: 9, ..Default::default() };
        let line = ReplayReport::new(PathBuf::from("run.mcap"), motor).line();
        assert!(
            line.contains(
                "40 of 40 motor commands identical (50 of 50 states played, 9 of them never answered in time)"
            ),
            "{line}"
        );
    }

    /// Motor commands with gaps (or a restart's cycles going back) keep their longest unbroken
    /// run, which the gateway's check takes; unbroken ones are kept whole.
    #[test]
    fn motor_commands_with_gaps_keep_their_longest_run() {
        assert_eq!(cycles(&longest_run(motors(&[]))), Vec::<u64>::new());
        assert_eq!(cycles(&longest_run(motors(&[5, 6, 7]))), [5, 6, 7]);
        assert_eq!(cycles(&longest_run(motors(&[1, 2, 4, 5, 6, 8]))), [4, 5, 6]);
        assert_eq!(cycles(&longest_run(motors(&[1, 2, 3, 1, 2]))), [1, 2, 3]);
        assert_eq!(cycles(&longest_run(motors(&[1, 3, 4, 5, 5, 6]))), [3, 4, 5]);
        let input =
            ReplayInput { states: vec![RobotState::default()], motors: longest_run(motors(&[1, 2, 4, 5, 6, 8])) };
        input.check().expect("a replayable input");
    }
}
