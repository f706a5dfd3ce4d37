//! The liveliness tokens `tct/<robot>/alive/<process>`: every 100 ms the bridge looks which
//! iceoryx2 nodes of this host's processes are alive; it holds a token for each one that is,
//! and drops the token (and the process's latest statistics) of each one that is not.

use crate::session::zenoh_err;
use anyhow::Result;
use std::collections::BTreeMap;
use std::time::{Duration, Instant};
use tct_interfaces::msg::ProcessKind;
use tct_interfaces::wire::Status;
use tct_interfaces::zenoh_keys;
use zenoh::Wait;
use zenoh::liveliness::LivelinessToken;

/// How often the nodes are looked at.
const POLL: Duration = Duration::from_millis(100);

/// What becomes of a process's token.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Change {
    /// Its node came up: declare the token.
    Up,
    /// Its node is not alive: drop the token if there is one, and its statistics.
    Down,
}

/// The changes for this host's processes `local`, given the names of the live nodes and whether
/// a token is `held` for a name. A live process whose token is held needs nothing.
pub fn changes(local: &[ProcessKind], alive: &[String], held: impl Fn(&str) -> bool) -> Vec<(&'static str, Change)> {
    local
        .iter()
        .map(|k| k.name())
        .filter_map(|name| match alive.iter().any(|n| n == name) {
            true if !held(name) => Some((name, Change::Up)),
            true => None,
            false => Some((name, Change::Down)),
        })
        .collect()
}

/// The tokens held for this host's live processes.
pub struct Tokens {
    robot: String,
    held: BTreeMap<&'static str, LivelinessToken>,
    next_poll: Instant,
}

impl Tokens {
    /// None yet; the first poll is due at once.
    pub fn new(robot: &str) -> Tokens {
        Tokens { robot: robot.into(), held: BTreeMap::new(), next_poll: Instant::now() }
    }

    /// When the next poll is due.
    pub fn next_poll(&self) -> Instant {
        self.next_poll
    }

    /// If a poll is due: looks at the nodes under `prefix`, declares and drops tokens, and forgets
    /// the statistics in `latest` of every process that is not alive.
    pub fn poll(
        &mut self,
        session: &zenoh::Session,
        prefix: &str,
        local: &[ProcessKind],
        latest: &mut BTreeMap<String, Status>,
    ) -> Result<()> {
        if Instant::now() < self.next_poll {
            return Ok(());
        }
        self.next_poll = Instant::now() + POLL;
        let alive = tct_runtime::ipc::alive_nodes(prefix)?;
        for (name, change) in changes(local, &alive, |n| self.held.contains_key(n)) {
            match change {
                Change::Up => {
                    let t = session
                        .liveliness()
                        .declare_token(zenoh_keys::alive(&self.robot, name))
                        .wait()
                        .map_err(zenoh_err("liveliness token"))?;
                    self.held.insert(name, t);
                }
                Change::Down => {
                    if let Some(t) = self.held.remove(name) {
                        let _ = t.undeclare().wait();
                    }
                    latest.remove(name);
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ProcessKind::*;

    #[test]
    fn a_token_is_declared_once_per_live_process_and_dropped_when_it_is_gone() {
        let local = [RobotGateway, TctBrain, MotorCommand];
        let alive = ["robot-gateway".to_string(), "tct-brain".to_string(), "dopamine".to_string()];
        // Nothing held: the live local processes come up (dopamine is not this host's).
        assert_eq!(
            changes(&local, &alive, |_| false),
            [("robot-gateway", Change::Up), ("tct-brain", Change::Up), ("motor-command", Change::Down)]
        );
        // Held already: nothing to do but for the one that is not alive.
        assert_eq!(changes(&local, &alive, |n| n != "motor-command"), [("motor-command", Change::Down)]);
        // The brain died.
        assert_eq!(
            changes(&local, &alive[..1], |_| true),
            [("tct-brain", Change::Down), ("motor-command", Change::Down)]
        );
    }
}
