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
/// state (a recording made with `--record-every 1`).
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
    input.check().with_context(|| format!("{shown} cannot be replayed"))?;
    Ok(input)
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
        }
    }

    /// Adds what the recording `rec` says of its run, and compares the trained weights
    /// (`weights_sha256`, the replay's).
    pub fn against(&mut self, rec: &Recording, weights_sha256: Option<&str>) -> Result<()> {
        let meta = rec.info.metadata.get(super::RUN_METADATA);
        self.recorded_seed = meta.and_then(|m| m.get("seed").cloned());
        self.recorded_clock = meta.and_then(|m| m.get("clock").cloned());
        self.recorded_weights_sha256 = recorded_weights(rec)?;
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
        if self.motor_identical {
            format!(
                "replay of {}: all {} recorded motor commands reproduced bit for bit{weights}",
                self.file.display(),
                m.compared
            )
        } else {
            format!(
                "replay of {}: {} of {} motor commands identical ({} of {} states played){}{weights}",
                self.file.display(),
                m.identical,
                m.compared,
                m.played,
                m.states,
                m.first_difference.map(|c| format!(", the first difference at recorded cycle {c}")).unwrap_or_default()
            )
        }
    }
}
