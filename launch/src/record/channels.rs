//! The channels of a recording: one per service of the graph, its JSON Schema, and a message
//! as the JSON the channel carries.

use anyhow::{Result, bail};
use serde::Serialize;
use serde_json::{Map, Value, json};
use tct_interfaces::msg::{
    BrainStats, Episode, Header, Message, MotorFrame, ProcessStats, RewardSignal, RobotState, SensorFrame, SpikeCounts,
};
use tct_interfaces::services::{self, ServiceSpec};

/// One channel of a recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Channel {
    /// The service it records.
    pub spec: &'static ServiceSpec,
    /// Its MCAP topic.
    pub topic: &'static str,
    /// One message a cycle, in cycle order (the chain), rather than statistics now and then.
    pub per_cycle: bool,
}

/// Every channel, in the order of [`services::SERVICES`].
pub const CHANNELS: [Channel; 7] = [
    Channel { spec: &services::ROBOT_STATE, topic: "/tct/robot_state", per_cycle: true },
    Channel { spec: &services::SENSOR_FRAME, topic: "/tct/sensor_frame", per_cycle: true },
    Channel { spec: &services::REWARD, topic: "/tct/reward", per_cycle: true },
    Channel { spec: &services::SPIKES, topic: "/tct/spikes", per_cycle: true },
    Channel { spec: &services::MOTOR, topic: "/tct/motor", per_cycle: true },
    Channel { spec: &services::BRAIN_STATS, topic: "/tct/brain_stats", per_cycle: false },
    Channel { spec: &services::PROCESS_STATS, topic: "/tct/process_stats", per_cycle: false },
];

/// The channel of the service `key`.
pub fn by_key(key: &str) -> Option<usize> {
    CHANNELS.iter().position(|c| c.spec.key == key)
}

/// The channel of MCAP topic `topic`.
pub fn by_topic(topic: &str) -> Option<usize> {
    CHANNELS.iter().position(|c| c.topic == topic)
}

/// `--record-topics`: `all`, or service keys separated by commas; returns channel indexes in
/// channel order.
pub fn parse_topics(list: &str) -> Result<Vec<usize>> {
    let keys = || CHANNELS.iter().map(|c| c.spec.key).collect::<Vec<_>>().join(", ");
    if list.trim() == "all" {
        return Ok((0..CHANNELS.len()).collect());
    }
    let mut out = Vec::new();
    for k in list.split(',').map(str::trim) {
        if k.is_empty() {
            bail!("--record-topics {list:?}: an empty topic; give `all` or some of: {}", keys());
        }
        match by_key(k) {
            Some(i) if !out.contains(&i) => out.push(i),
            Some(_) => bail!("--record-topics {list:?}: {k} is given twice"),
            None => bail!("--record-topics {list:?}: no service {k:?}; the services are: {}", keys()),
        }
    }
    out.sort_unstable();
    Ok(out)
}

/// A message of one of the channels, as it came off iceoryx2.
#[derive(Debug, Clone, Copy)]
pub enum Payload {
    /// `/tct/robot_state`.
    RobotState(RobotState),
    /// `/tct/sensor_frame`.
    SensorFrame(SensorFrame),
    /// `/tct/reward`.
    Reward(RewardSignal),
    /// `/tct/spikes`.
    Spikes(SpikeCounts),
    /// `/tct/motor`.
    Motor(MotorFrame),
    /// `/tct/brain_stats`.
    BrainStats(BrainStats),
    /// `/tct/process_stats`.
    ProcessStats(ProcessStats),
}

/// Calls `$f(&msg)` with the message inside `$p`.
macro_rules! with_message {
    ($p:expr, $m:ident => $e:expr) => {
        match $p {
            Payload::RobotState($m) => $e,
            Payload::SensorFrame($m) => $e,
            Payload::Reward($m) => $e,
            Payload::Spikes($m) => $e,
            Payload::Motor($m) => $e,
            Payload::BrainStats($m) => $e,
            Payload::ProcessStats($m) => $e,
        }
    };
}

impl Payload {
    /// Its channel (an index into [`CHANNELS`]).
    pub fn channel(&self) -> usize {
        match self {
            Payload::RobotState(_) => 0,
            Payload::SensorFrame(_) => 1,
            Payload::Reward(_) => 2,
            Payload::Spikes(_) => 3,
            Payload::Motor(_) => 4,
            Payload::BrainStats(_) => 5,
            Payload::ProcessStats(_) => 6,
        }
    }

    /// Its header.
    pub fn header(&self) -> Header {
        with_message!(self, m => *m.header())
    }

    /// The episode of its cycle (the chain's messages).
    pub fn episode(&self) -> Option<Episode> {
        match self {
            Payload::RobotState(m) => Some(m.episode),
            Payload::SensorFrame(m) => Some(m.episode),
            Payload::Reward(m) => Some(m.episode),
            Payload::Spikes(m) => Some(m.episode),
            Payload::Motor(m) => Some(m.episode),
            Payload::BrainStats(_) | Payload::ProcessStats(_) => None,
        }
    }

    /// The JSON the channel carries.
    pub fn json(&self) -> serde_json::Result<Vec<u8>> {
        with_message!(self, m => to_json(m))
    }
}

/// `msg` as JSON, every `f32` as the exact decimal of its value (serde_json's `Value` holds an
/// `f32` as the `f64` it converts to exactly; printing that `f64` round-trips).
pub fn to_json<T: Serialize>(msg: &T) -> serde_json::Result<Vec<u8>> {
    serde_json::to_vec(&serde_json::to_value(msg)?)
}

/// The JSON Schema of the channel `c`, derived from what its messages look like, so that it
/// cannot drift from them: objects with every field required and no other, arrays of their
/// fixed length, integers and numbers as serde writes them.
pub fn schema(c: &Channel) -> Value {
    let example = match c.spec.key {
        k if k == services::ROBOT_STATE.key => example::<RobotState>(),
        k if k == services::SENSOR_FRAME.key => example::<SensorFrame>(),
        k if k == services::REWARD.key => example::<RewardSignal>(),
        k if k == services::SPIKES.key => example::<SpikeCounts>(),
        k if k == services::MOTOR.key => example::<MotorFrame>(),
        k if k == services::BRAIN_STATS.key => example::<BrainStats>(),
        _ => example::<ProcessStats>(),
    };
    let mut s = schema_of(&example);
    if let Value::Object(m) = &mut s {
        m.insert("$schema".into(), json!("https://json-schema.org/draft/2020-12/schema"));
        m.insert("title".into(), json!(c.spec.type_name));
        m.insert(
            "description".into(),
            json!(format!("{} (the iceoryx2 service {} of the TCT pipeline)", c.spec.type_name, c.spec.name)),
        );
    }
    s
}

fn example<T: Message + Serialize>() -> Value {
    serde_json::to_value(T::default()).unwrap_or(Value::Null)
}

fn schema_of(v: &Value) -> Value {
    match v {
        Value::Object(m) => {
            let props: Map<String, Value> = m.iter().map(|(k, v)| (k.clone(), schema_of(v))).collect();
            let required: Vec<&String> = m.keys().collect();
            json!({"type": "object", "properties": props, "required": required, "additionalProperties": false})
        }
        Value::Array(a) => {
            let items = a.first().map_or(json!({}), schema_of);
            json!({"type": "array", "items": items, "minItems": a.len(), "maxItems": a.len()})
        }
        Value::Number(n) if n.is_f64() => json!({"type": "number"}),
        Value::Number(_) => json!({"type": "integer"}),
        Value::Bool(_) => json!({"type": "boolean"}),
        Value::String(_) => json!({"type": "string"}),
        Value::Null => json!({}),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn topics_parse_and_bad_ones_are_named() {
        assert_eq!(parse_topics("all").expect("all"), (0..7).collect::<Vec<_>>());
        assert_eq!(parse_topics("motor, robot_state").expect("two"), vec![0, 4]);
        let e = parse_topics("motor,nope").expect_err("unknown").to_string();
        assert!(e.contains("\"nope\"") && e.contains("robot_state, sensor_frame"), "{e}");
        assert!(parse_topics("motor,motor").is_err());
        assert!(parse_topics("motor,").is_err());
        for (i, c) in CHANNELS.iter().enumerate() {
            assert_eq!(services::SERVICES[i], *c.spec);
            assert_eq!(by_topic(c.topic), Some(i));
        }
    }

    /// An f32 goes out as the exact decimal of its value: parsed as f64 and rounded to f32 it is
    /// the same bits (the `mcap` Python reader's path).
    #[test]
    fn f32_fields_read_back_bit_for_bit() {
        let mut m = MotorFrame::default();
        for x in [0.1f32, -3.3e-7, 16_777_217.0, f32::MIN_POSITIVE, 1.0 / 3.0, 123.456] {
            m.velocity_cm_s = x;
            let v: Value = serde_json::from_slice(&to_json(&m).expect("json")).expect("parses");
            let back = v["velocity_cm_s"].as_f64().expect("a number") as f32;
            assert_eq!(back.to_bits(), x.to_bits(), "{x}");
        }
    }

    #[test]
    fn schemas_describe_every_field() {
        let s = schema(&CHANNELS[1]);
        assert_eq!(s["title"], "tct::SensorFrame");
        assert_eq!(s["properties"]["currents"]["type"], "array");
        assert_eq!(s["properties"]["currents"]["items"]["type"], "number");
        assert_eq!(s["properties"]["header"]["properties"]["cycle"]["type"], "integer");
        let m = schema(&CHANNELS[4]);
        assert_eq!(m["properties"]["spike_difference"]["type"], "integer");
        assert_eq!(m["required"].as_array().map(Vec::len), Some(6));
    }
}
