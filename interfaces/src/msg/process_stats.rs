use super::{Header, message};
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// The processes of the graph.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[repr(u8)]
pub enum ProcessKind {
    /// The robot gateway (sim or hardware backend).
    RobotGateway = 0,
    /// Sensor-ingest.
    SensorIngest = 1,
    /// Dopamine.
    Dopamine = 2,
    /// The TCT brain.
    TctBrain = 3,
    /// Motor-command.
    MotorCommand = 4,
    /// The zenoh bridge (optional in a graph).
    ZenohBridge = 5,
}

impl ProcessKind {
    /// The five processes every graph needs.
    pub const PIPELINE: [ProcessKind; 5] = [
        ProcessKind::RobotGateway,
        ProcessKind::SensorIngest,
        ProcessKind::Dopamine,
        ProcessKind::TctBrain,
        ProcessKind::MotorCommand,
    ];

    /// Every process a graph can have.
    pub const ALL: [ProcessKind; 6] = [
        ProcessKind::RobotGateway,
        ProcessKind::SensorIngest,
        ProcessKind::Dopamine,
        ProcessKind::TctBrain,
        ProcessKind::MotorCommand,
        ProcessKind::ZenohBridge,
    ];

    /// Its binary and graph name.
    pub fn name(self) -> &'static str {
        match self {
            ProcessKind::RobotGateway => "robot-gateway",
            ProcessKind::SensorIngest => "sensor-ingest",
            ProcessKind::Dopamine => "dopamine",
            ProcessKind::TctBrain => "tct-brain",
            ProcessKind::MotorCommand => "motor-command",
            ProcessKind::ZenohBridge => "zenoh-bridge",
        }
    }

    /// By name.
    pub fn from_name(s: &str) -> Option<ProcessKind> {
        ProcessKind::ALL.into_iter().find(|p| p.name() == s)
    }

    /// From its wire value.
    pub fn from_u8(v: u8) -> Option<ProcessKind> {
        ProcessKind::ALL.get(v as usize).copied()
    }
}

/// Every latency or duration a process measures, with one histogram each.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[repr(u8)]
pub enum Metric {
    /// Hop: gateway → sensor-ingest (robot state).
    HopGatewaySensor = 0,
    /// Hop: gateway → dopamine (robot state).
    HopGatewayDopamine = 1,
    /// Hop: sensor-ingest → brain (sensor frame).
    HopSensorBrain = 2,
    /// Hop: dopamine → brain (reward signal).
    HopDopamineBrain = 3,
    /// Hop: brain → motor-command (spike counts).
    HopBrainMotor = 4,
    /// Hop: motor-command → gateway (motor frame).
    HopMotorGateway = 5,
    /// End to end: sensor sample → motor command applied at the gateway.
    EndToEnd = 6,
    /// Period between sensor samples at the gateway.
    CyclePeriod = 7,
    /// Processing time of the stage, input received → output sent.
    Processing = 8,
    /// Round trip of the robot link (hardware backend).
    LinkRoundTrip = 9,
    /// Raw zenoh ping-pong between the bridges of two hosts, round trip.
    ZenohRoundTrip = 10,
    /// The brain's network cycle alone (`Brain::run_cycle`), the part of its processing that is
    /// not receiving and sending.
    BrainCycle = 11,
}

impl Metric {
    /// Every metric.
    pub const ALL: [Metric; 12] = [
        Metric::HopGatewaySensor,
        Metric::HopGatewayDopamine,
        Metric::HopSensorBrain,
        Metric::HopDopamineBrain,
        Metric::HopBrainMotor,
        Metric::HopMotorGateway,
        Metric::EndToEnd,
        Metric::CyclePeriod,
        Metric::Processing,
        Metric::LinkRoundTrip,
        Metric::ZenohRoundTrip,
        Metric::BrainCycle,
    ];

    /// Report name.
    pub fn name(self) -> &'static str {
        match self {
            Metric::HopGatewaySensor => "robot-gateway->sensor-ingest",
            Metric::HopGatewayDopamine => "robot-gateway->dopamine",
            Metric::HopSensorBrain => "sensor-ingest->tct-brain",
            Metric::HopDopamineBrain => "dopamine->tct-brain",
            Metric::HopBrainMotor => "tct-brain->motor-command",
            Metric::HopMotorGateway => "motor-command->robot-gateway",
            Metric::EndToEnd => "end-to-end",
            Metric::CyclePeriod => "cycle-period",
            Metric::Processing => "processing",
            Metric::LinkRoundTrip => "link-round-trip",
            Metric::ZenohRoundTrip => "zenoh-round-trip",
            Metric::BrainCycle => "brain-cycle",
        }
    }

    /// From its wire value.
    pub fn from_u8(v: u8) -> Option<Metric> {
        Metric::ALL.get(v as usize).copied()
    }

    /// Whether this is a hop between two processes.
    pub fn is_hop(self) -> bool {
        (self as u8) <= Metric::HopMotorGateway as u8
    }
}

/// Percentiles of one histogram, ns.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend, Serialize, Deserialize)]
pub struct MetricStats {
    /// Values recorded.
    pub count: u64,
    /// Median.
    pub p50_ns: u64,
    /// 90th percentile.
    pub p90_ns: u64,
    /// 99th percentile.
    pub p99_ns: u64,
    /// 99.9th percentile.
    pub p999_ns: u64,
    /// Largest.
    pub max_ns: u64,
    /// [`Metric`] as `u8` (255: unused slot).
    pub metric: u8,
    /// Padding.
    pub reserved: [u8; 7],
}

/// A process's state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[repr(u8)]
pub enum RunState {
    /// Running.
    Running = 0,
    /// Finished its work and about to exit.
    Finished = 1,
}

/// What a process reports about its timing, periodically and once at the end.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("tct::ProcessStats")]
pub struct ProcessStats {
    /// Header of the last cycle handled.
    pub header: Header,
    /// Cycles handled.
    pub cycles: u64,
    /// Deadline misses: the 16 ms cycle (gateway: a motor command later than its cycle; other
    /// stages: processing longer than a cycle).
    pub cycle_misses: u64,
    /// 100 ms robot-link deadline misses (hardware backend).
    pub link_misses: u64,
    /// Inputs dropped because a newer one had already arrived (wall clock).
    pub dropped: u64,
    /// Catches so far (gateway).
    pub catches: u64,
    /// Simulated seconds so far.
    pub sim_s: f64,
    /// Up to six histograms.
    pub metrics: [MetricStats; 6],
    /// [`ProcessKind`] as `u8`.
    pub process: u8,
    /// [`RunState`] as `u8`.
    pub state: u8,
    /// [`super::Phase`] as `u8`.
    pub phase: u8,
    /// Padding.
    pub reserved: [u8; 5],
    /// Catches in the current phase (gateway): during training, the training's catches.
    pub phase_catches: u64,
    /// Simulated seconds in the current phase (gateway): during training, the time trained.
    pub phase_sim_s: f64,
}

message!(ProcessStats, "tct::ProcessStats", 432, 8);
