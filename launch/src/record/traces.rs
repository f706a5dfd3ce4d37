//! What the figures take out of a recording: the sensor readings (Fig. 10) and the per-group
//! spike counts (Fig. 8 (a)) of trained catches, one with the target on each side.

use super::read::Recording;
use anyhow::{Context, Result};
use std::collections::BTreeMap;
use tct_interfaces::groups::GROUPS;
use tct_interfaces::msg::{Phase, RobotState, SpikeCounts};

/// One catch of the recording: its robot states and spike counts, in cycle order.
#[derive(Debug, Clone, Default)]
pub struct Catch {
    /// Its phase (a trained evaluation, or a run of a trained brain).
    pub phase: Option<Phase>,
    /// Its trial within the evaluation.
    pub trial: u32,
    /// Its robot states.
    pub states: Vec<RobotState>,
    /// Its spike counts.
    pub spikes: Vec<SpikeCounts>,
}

impl Catch {
    /// The side the target was first seen on: `Some(true)` right, `Some(false)` left.
    pub fn right_side(&self) -> Option<bool> {
        self.states.iter().map(RobotState::reading).find_map(|r| match (r.right_cm, r.left_cm) {
            (Some(_), None) => Some(true),
            (None, Some(_)) => Some(false),
            _ => None,
        })
    }
}

/// The phases whose episodes are a trained brain catching, best first: the trained evaluation,
/// then a frozen run (a hardware session, `tct table5`).
const TRAINED: [Phase; 2] = [Phase::EvalAfter, Phase::Run];

/// The catches of the trained brain in `rec`: its trained evaluation's trials, or (a recording
/// without one) its frozen run; empty when it has neither.
pub fn trained_catches(rec: &Recording) -> Result<Vec<Catch>> {
    let shown = rec.path.display();
    let mut by: BTreeMap<(u8, u32), Catch> = BTreeMap::new();
    for m in mcap::MessageStream::new(&rec.buf)? {
        let m = m.with_context(|| format!("reading {shown}"))?;
        match m.channel.topic.as_str() {
            "/tct/robot_state" => {
                let s: RobotState = serde_json::from_slice(&m.data)
                    .with_context(|| format!("{shown}: a robot state of cycle {} does not decode", m.sequence))?;
                let e = s.episode;
                if TRAINED.contains(&e.phase()) {
                    let c = by.entry((e.phase, e.trial)).or_default();
                    c.phase = Some(e.phase());
                    c.trial = e.trial;
                    c.states.push(s);
                }
            }
            "/tct/spikes" => {
                let s: SpikeCounts = serde_json::from_slice(&m.data)
                    .with_context(|| format!("{shown}: spike counts of cycle {} do not decode", m.sequence))?;
                if TRAINED.contains(&s.episode.phase()) {
                    by.entry((s.episode.phase, s.episode.trial)).or_default().spikes.push(s);
                }
            }
            _ => {}
        }
    }
    let phase = TRAINED.iter().find(|p| by.keys().any(|k| k.0 == **p as u8));
    Ok(by.into_iter().filter(|(k, _)| phase.is_some_and(|p| k.0 == *p as u8)).map(|(_, c)| c).collect())
}

/// The first catch with the target on the left and the first on the right (either may be
/// missing).
pub fn one_per_side(catches: &[Catch]) -> [Option<&Catch>; 2] {
    [catches.iter().find(|c| c.right_side() == Some(false)), catches.iter().find(|c| c.right_side() == Some(true))]
}

/// Fig. 10's panel of `c`: both sensors' readings over the catch, `range_cm` where a sensor
/// sees nothing (as the paper draws it).
pub fn sensor_trace(c: &Catch, title: &str, range_cm: f64) -> tct_figures::SensorTrace {
    let c0 = c.states.first().map_or(0, |s| s.header.cycle);
    let t_s = c.states.iter().map(|s| (s.header.cycle - c0) as f64 * tct_interfaces::CYCLE_S).collect();
    let side = |f: fn(&RobotState) -> Option<f32>| c.states.iter().map(|s| f(s).map_or(range_cm, f64::from)).collect();
    tct_figures::SensorTrace {
        title: title.to_string(),
        t_s,
        right_cm: side(|s| s.reading().right_cm),
        left_cm: side(|s| s.reading().left_cm),
    }
}

/// Fig. 8 (a) from `c`: spikes per group per 16 ms cycle.
pub fn population(c: &Catch) -> tct_figures::PopulationActivity {
    tct_figures::PopulationActivity {
        cycle_ms: f64::from(tct_interfaces::CYCLE_MS),
        groups: GROUPS.iter().map(|g| g.name().to_string()).collect(),
        counts: (0..GROUPS.len()).map(|g| c.spikes.iter().map(|s| s.groups[g]).collect()).collect(),
    }
}
