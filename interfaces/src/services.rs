//! The services of the pipeline, declared once: name, message type, who publishes and who
//! subscribes. The graph file is checked against this table, and every process opens its
//! services from it.

use crate::msg::{
    BenchPing, BrainStats, Message, MotorFrame, ProcessKind, ProcessStats, RecordProgress, RewardSignal, RobotState,
    SensorFrame, SpikeCounts,
};

/// One service.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ServiceSpec {
    /// Key in the graph file.
    pub key: &'static str,
    /// iceoryx2 service name (under the run's prefix).
    pub name: &'static str,
    /// Message type name.
    pub type_name: &'static str,
    /// The publisher (`None`: every pipeline process publishes).
    pub publisher: Option<ProcessKind>,
    /// The subscribing processes (the launcher also subscribes to the stats services).
    pub subscribers: &'static [ProcessKind],
}

use ProcessKind::{Dopamine, MotorCommand, RobotGateway, SensorIngest, TctBrain, ZenohBridge};

/// Robot state from the gateway.
pub const ROBOT_STATE: ServiceSpec = ServiceSpec {
    key: "robot_state",
    name: "tct/robot_state",
    type_name: RobotState::TYPE_NAME,
    publisher: Some(RobotGateway),
    subscribers: &[SensorIngest, Dopamine, ZenohBridge],
};
/// TCR currents from sensor-ingest.
pub const SENSOR_FRAME: ServiceSpec = ServiceSpec {
    key: "sensor_frame",
    name: "tct/sensor_frame",
    type_name: SensorFrame::TYPE_NAME,
    publisher: Some(SensorIngest),
    subscribers: &[TctBrain],
};
/// Dopamine release.
pub const REWARD: ServiceSpec = ServiceSpec {
    key: "reward",
    name: "tct/reward",
    type_name: RewardSignal::TYPE_NAME,
    publisher: Some(Dopamine),
    subscribers: &[TctBrain, ZenohBridge],
};
/// Spike counts from the brain.
pub const SPIKES: ServiceSpec = ServiceSpec {
    key: "spikes",
    name: "tct/spikes",
    type_name: SpikeCounts::TYPE_NAME,
    publisher: Some(TctBrain),
    subscribers: &[MotorCommand, ZenohBridge],
};
/// Motor command to the gateway.
pub const MOTOR: ServiceSpec = ServiceSpec {
    key: "motor",
    name: "tct/motor",
    type_name: MotorFrame::TYPE_NAME,
    publisher: Some(MotorCommand),
    subscribers: &[RobotGateway, ZenohBridge],
};
/// Brain statistics.
pub const BRAIN_STATS: ServiceSpec = ServiceSpec {
    key: "brain_stats",
    name: "tct/brain_stats",
    type_name: BrainStats::TYPE_NAME,
    publisher: Some(TctBrain),
    subscribers: &[ZenohBridge],
};
/// Per-process timing statistics.
pub const PROCESS_STATS: ServiceSpec = ServiceSpec {
    key: "process_stats",
    name: "tct/process_stats",
    type_name: ProcessStats::TYPE_NAME,
    publisher: None,
    subscribers: &[ZenohBridge],
};

/// `tct bench latency`: the ping of the raw iceoryx2 baseline (not part of the graph).
pub const BENCH_PING: ServiceSpec = ServiceSpec {
    key: "bench_ping",
    name: "tct/bench/ping",
    type_name: BenchPing::TYPE_NAME,
    publisher: None,
    subscribers: &[],
};
/// `tct bench latency`: the pong of the raw iceoryx2 baseline (not part of the graph).
pub const BENCH_PONG: ServiceSpec = ServiceSpec {
    key: "bench_pong",
    name: "tct/bench/pong",
    type_name: BenchPing::TYPE_NAME,
    publisher: None,
    subscribers: &[],
};

/// `tct launch --record`: how far the launcher's recorder has come (not part of the graph: the
/// launcher publishes it, a lockstep gateway told `--record-window` waits on it).
pub const RECORD_PROGRESS: ServiceSpec = ServiceSpec {
    key: "record_progress",
    name: "tct/record/progress",
    type_name: RecordProgress::TYPE_NAME,
    publisher: None,
    subscribers: &[],
};

/// Every service of the graph.
pub const SERVICES: [ServiceSpec; 7] = [ROBOT_STATE, SENSOR_FRAME, REWARD, SPIKES, MOTOR, BRAIN_STATS, PROCESS_STATS];

/// A service by graph key.
pub fn by_key(key: &str) -> Option<&'static ServiceSpec> {
    SERVICES.iter().find(|s| s.key == key)
}

/// The services a process publishes.
pub fn published_by(p: ProcessKind) -> Vec<&'static ServiceSpec> {
    SERVICES
        .iter()
        .filter(|s| match s.publisher {
            Some(x) => x == p,
            None => ProcessKind::PIPELINE.contains(&p),
        })
        .collect()
}

/// The services a process subscribes to.
pub fn subscribed_by(p: ProcessKind) -> Vec<&'static ServiceSpec> {
    SERVICES.iter().filter(|s| s.subscribers.contains(&p)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_process_has_inputs_and_outputs_and_keys_are_unique() {
        for p in ProcessKind::PIPELINE {
            assert!(!subscribed_by(p).is_empty(), "{p:?}");
            assert!(published_by(p).len() >= 2, "{p:?}");
        }
        // The bridge listens to every service and publishes none of them.
        assert_eq!(subscribed_by(ProcessKind::ZenohBridge).len(), SERVICES.len() - 1);
        assert!(published_by(ProcessKind::ZenohBridge).is_empty());
        let mut keys: Vec<_> = SERVICES.iter().map(|s| s.key).collect();
        keys.sort();
        keys.dedup();
        assert_eq!(keys.len(), SERVICES.len());
        assert_eq!(by_key("spikes"), Some(&SPIKES));
        assert_eq!(by_key("nope"), None);
    }
}
