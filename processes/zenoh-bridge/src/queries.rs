//! The bridge's queryables: `tct/<robot>/status/<process>` (or `/*`) answers with the latest
//! statistics of this host's processes, `tct/<robot>/bridge/<host>` with the bridge's counters.
//! Both are answered from the bridge's own loop, so an answer never waits for a lock held by
//! zenoh's threads.

use crate::session::zenoh_err;
use anyhow::Result;
use std::collections::BTreeMap;
use std::sync::Mutex;
use tct_interfaces::wire::{BridgeStatus, Status};
use tct_interfaces::zenoh_keys;
use zenoh::Wait;
use zenoh::handlers::FifoChannelHandler;
use zenoh::query::{Query, Queryable};

/// The two queryables and what they answer with.
pub struct Queries {
    status: Queryable<FifoChannelHandler<Query>>,
    bridge: Queryable<FifoChannelHandler<Query>>,
    robot: String,
    host: String,
    /// The latest statistics of each live process of this host, by name.
    pub latest: BTreeMap<String, Status>,
}

impl Queries {
    /// Declares both for robot `robot` and host `host`.
    pub fn declare(session: &zenoh::Session, robot: &str, host: &str) -> Result<Queries> {
        let status =
            session.declare_queryable(zenoh_keys::status(robot, "*")).wait().map_err(zenoh_err("queryable"))?;
        let bridge =
            session.declare_queryable(zenoh_keys::bridge(robot, host)).wait().map_err(zenoh_err("queryable"))?;
        Ok(Queries { status, bridge, robot: robot.into(), host: host.into(), latest: BTreeMap::new() })
    }

    /// Answers every query waiting.
    pub fn answer(&self, counters: &Mutex<BridgeStatus>) -> Result<()> {
        while let Ok(Some(q)) = self.status.try_recv() {
            for (process, st) in asked(&self.latest, q.key_expr().as_str()) {
                let _ = q.reply(zenoh_keys::status(&self.robot, process), serde_json::to_vec(st)?).wait();
            }
        }
        while let Ok(Some(q)) = self.bridge.try_recv() {
            let body =
                counters.lock().map(|s| serde_json::to_vec(&*s)).map_err(|_| anyhow::anyhow!("status lock"))??;
            let _ = q.reply(zenoh_keys::bridge(&self.robot, &self.host), body).wait();
        }
        Ok(())
    }
}

/// The statistics a status query on `key` asks for: its last chunk names the process, `*` all.
fn asked<'a>(latest: &'a BTreeMap<String, Status>, key: &str) -> impl Iterator<Item = (&'a String, &'a Status)> {
    let name = key.rsplit('/').next().unwrap_or_default().to_string();
    latest.iter().filter(move |(p, _)| name == "*" || **p == name)
}

#[cfg(test)]
mod tests {
    use super::*;
    use tct_interfaces::msg::{ProcessKind, ProcessStats};

    #[test]
    fn a_status_query_names_one_process_or_all() {
        let latest: BTreeMap<String, Status> = [ProcessKind::TctBrain, ProcessKind::Dopamine]
            .into_iter()
            .map(|k| (k.name().to_string(), Status::of(&ProcessStats { process: k as u8, ..ProcessStats::default() })))
            .collect();
        let names = |key: &str| asked(&latest, key).map(|(p, _)| p.clone()).collect::<Vec<_>>();
        assert_eq!(names("tct/r/status/*"), ["dopamine", "tct-brain"]);
        assert_eq!(names("tct/r/status/tct-brain"), ["tct-brain"]);
        assert!(names("tct/r/status/motor-command").is_empty());
    }
}
