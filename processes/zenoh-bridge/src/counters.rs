//! The bridge's counters ([`BridgeStatus`]), shared by the lanes, the inbound thread, zenoh's
//! callbacks and the bridge queryable. A poisoned lock (a panicked holder) only stops counting:
//! the bridge goes on carrying messages.

use std::sync::Mutex;
use tct_interfaces::wire::BridgeStatus;

/// Changes the shared counters.
pub fn update(status: &Mutex<BridgeStatus>, f: impl FnOnce(&mut BridgeStatus)) {
    if let Ok(mut s) = status.lock() {
        f(&mut s);
    }
}

/// Counts a refused message of `kind` on `key` in the shared counters.
pub fn refuse(status: &Mutex<BridgeStatus>, kind: &str, key: &str) {
    update(status, |s| s.refuse(kind, key));
}

/// Whether the run has started on this host: a message of the cycle chain came in from another
/// host. A poisoned lock counts as started (control messages are then refused).
pub fn started(status: &Mutex<BridgeStatus>, chain: &[&str]) -> bool {
    status.lock().map(|s| s.imported.keys().any(|k| chain.contains(&k.as_str()))).unwrap_or(true)
}

/// Whether the stop message has passed on every one of `chain` (false for an empty chain: a
/// bridge that carries no chain service runs until it is stopped).
pub fn all_stopped(status: &Mutex<BridgeStatus>, chain: &[&str]) -> bool {
    status.lock().is_ok_and(|s| !chain.is_empty() && chain.iter().all(|k| s.stopped.contains(*k)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_run_starts_with_the_first_chain_import_and_ends_when_every_chain_service_stopped() {
        let chain = ["robot_state", "motor"];
        let status = Mutex::new(BridgeStatus::default());
        assert!(!started(&status, &chain));
        update(&status, |s| *s.imported.entry("process_stats".into()).or_default() += 1);
        assert!(!started(&status, &chain), "statistics are not the run");
        update(&status, |s| *s.imported.entry("motor".into()).or_default() += 1);
        assert!(started(&status, &chain));
        assert!(!all_stopped(&status, &chain));
        update(&status, |s| _ = s.stopped.insert("motor".into()));
        assert!(!all_stopped(&status, &chain));
        update(&status, |s| _ = s.stopped.insert("robot_state".into()));
        assert!(all_stopped(&status, &chain));
        assert!(!all_stopped(&status, &[]), "no chain: never done by itself");
    }
}
