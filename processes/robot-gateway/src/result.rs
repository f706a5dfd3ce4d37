//! What the gateway reports at the end, read back strictly by the launcher and by `tct
//! merge-hosts`.

use crate::hardware::LinkCounters;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One catch during training.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CatchEvent {
    /// Simulated time into training, s.
    pub t_s: f64,
    /// How long the target had been there, s.
    pub catch_s: f64,
}

/// Catch times of one evaluation, in trial order.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PhaseTimes {
    /// Catch time per trial, s (a timeout counts as the timeout).
    pub times_s: Vec<f64>,
    /// Whether each trial timed out.
    pub timed_out: Vec<bool>,
}

/// A stretch of at least [`OUTAGE_CYCLES`] consecutive cycles the pipeline did not answer in
/// time (wall clock): a process that crashed and was restarted, or a stall.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Outage {
    /// The first cycle not answered.
    pub first_cycle: u64,
    /// Cycles not answered in a row.
    pub cycles: u64,
    /// From the start of the first of them to the answer that ended the outage (or the end of
    /// the run), ms.
    pub ms: f64,
}

/// Consecutive missed cycles that make an [`Outage`] (48 ms): fewer are deadline misses only.
pub const OUTAGE_CYCLES: u64 = 3;

/// What the gateway reports at the end (its summary's `result`), read back strictly by the
/// launcher and by `tct merge-hosts`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GatewayResult {
    /// Clock of the run.
    pub clock: String,
    /// Evaluations by phase name.
    pub evaluations: BTreeMap<String, PhaseTimes>,
    /// Training catches.
    pub train_catches: Vec<CatchEvent>,
    /// Simulated training time, s.
    pub train_sim_s: f64,
    /// Wall time of the training, s.
    pub train_wall_s: f64,
    /// Cycles of the frozen run.
    pub run_cycles: u64,
    /// Catches in the frozen run.
    pub run_catches: u64,
    /// Wall time of the frozen run, s.
    pub run_wall_s: f64,
    /// Whether the schedule ran to its end.
    pub complete: bool,
    /// Hardware: the robot link's counters.
    pub link: Option<LinkCounters>,
    /// Hardware: seconds from the start of the run until the robot reported being at its
    /// target.
    pub at_target_s: Option<f64>,
    /// Hardware: why the run is degraded (the robot link was lost during it); `None`: it was not.
    #[serde(default)]
    pub degraded: Option<String>,
    /// Wall clock: every outage, in order (at most [`MAX_OUTAGES`]; `outages_total` counts all).
    #[serde(default)]
    pub outages: Vec<Outage>,
    /// Outages in all.
    #[serde(default)]
    pub outages_total: u64,
    /// Replay (`--backend replay`): the recorded motor commands against those that came back.
    #[serde(default)]
    pub replay: Option<ReplayResult>,
}

/// What a replay of a recording found (`--backend replay`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ReplayResult {
    /// Robot states in the recording.
    pub states: u64,
    /// Robot states played.
    pub played: u64,
    /// Motor commands compared with a recorded one.
    pub compared: u64,
    /// Of them, the same bits (velocity and both wheels).
    pub identical: u64,
    /// The first recorded cycle whose command differed.
    pub first_difference: Option<u64>,
    /// Wall clock: played states whose command never came back.
    pub missed: u64,
}

/// Outages listed in a result (the rest are counted only).
pub const MAX_OUTAGES: usize = 1000;
