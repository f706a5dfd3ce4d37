//! The JSON a process writes when it exits; the launcher gathers them into one report.

use crate::metrics::{Metrics, Percentiles};
use anyhow::Context;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// A process's final summary.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Summary {
    /// Process name.
    pub process: String,
    /// How it ended: `finished` (the schedule's end), `interrupted` (SIGINT/SIGTERM).
    pub ended: String,
    /// Cycles handled.
    pub cycles: u64,
    /// 16 ms cycle deadline misses.
    pub cycle_misses: u64,
    /// 100 ms robot-link deadline misses.
    pub link_misses: u64,
    /// Inputs dropped because a newer one had arrived.
    pub dropped: u64,
    /// Latency percentiles per metric.
    pub metrics: BTreeMap<String, Percentiles>,
    /// The scheduling its main thread ran under at the end, as the kernel reports it.
    pub scheduling: crate::realtime::Scheduling,
    /// Process-specific results.
    pub result: serde_json::Value,
    /// What its checkpoints cost (a lockstep run that wrote some).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub checkpoints: Option<crate::checkpoint::CheckpointStats>,
}

impl Summary {
    /// A summary from a process's counters and histograms.
    pub fn new(process: &str, ended: &str, metrics: &Metrics) -> Summary {
        Summary {
            process: process.into(),
            ended: ended.into(),
            cycles: 0,
            cycle_misses: 0,
            link_misses: 0,
            dropped: 0,
            metrics: metrics.percentiles().into_iter().map(|(k, v)| (k.to_string(), v)).collect(),
            scheduling: crate::realtime::Scheduling::of_this_thread(),
            result: serde_json::Value::Null,
            checkpoints: None,
        }
    }

    /// Writes it (atomically: a temporary file renamed into place).
    pub fn write(&self, path: &Path) -> anyhow::Result<()> {
        let tmp = path.with_extension("json.tmp");
        std::fs::write(&tmp, serde_json::to_vec_pretty(self)?).with_context(|| format!("writing {}", tmp.display()))?;
        std::fs::rename(&tmp, path).with_context(|| format!("renaming to {}", path.display()))?;
        Ok(())
    }

    /// Reads one.
    pub fn read(path: &Path) -> anyhow::Result<Summary> {
        let text = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
        serde_json::from_slice(&text).with_context(|| format!("parsing {}", path.display()))
    }
}
