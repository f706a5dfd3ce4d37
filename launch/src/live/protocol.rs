//! The Foxglove WebSocket protocol (`foxglove.websocket.v1`), the part a read-only server
//! speaks: what it sends (server info, advertise, status, message data) and what it makes of a
//! client's messages (subscribe and unsubscribe; everything that would publish, set or call is
//! refused). Pure: no sockets here.

use crate::record::channels::{CHANNELS, schema};
use serde_json::{Value, json};
use std::collections::BTreeMap;

/// The WebSocket subprotocol a client must offer.
pub const SUBPROTOCOL: &str = "foxglove.websocket.v1";

/// Binary opcode of a message the server sends on a subscription.
pub const MESSAGE_DATA: u8 = 0x01;

/// The Foxglove channel id of the channel `ch` (an index into [`CHANNELS`]): ids start at 1.
pub fn channel_id(ch: usize) -> u32 {
    ch as u32 + 1
}

/// The server info every client gets first: no capabilities (no client publishing, no
/// parameters, no services), so a conforming client never tries to write.
pub fn server_info(name: &str, metadata: &BTreeMap<String, String>, session_id: &str) -> String {
    json!({
        "op": "serverInfo",
        "name": name,
        "capabilities": [],
        "metadata": metadata,
        "sessionId": session_id,
    })
    .to_string()
}

/// The advertisement of every channel: JSON messages, their JSON Schema (the recording's).
pub fn advertise() -> String {
    let channels: Vec<Value> = CHANNELS
        .iter()
        .enumerate()
        .map(|(i, c)| {
            json!({
                "id": channel_id(i),
                "topic": c.topic,
                "encoding": "json",
                "schemaName": c.spec.type_name,
                "schema": schema(c).to_string(),
                "schemaEncoding": "jsonschema",
            })
        })
        .collect();
    json!({"op": "advertise", "channels": channels}).to_string()
}

/// How serious a status message is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    /// Information.
    Info = 0,
    /// A warning (a request the server ignored).
    Warning = 1,
    /// An error (a request the server refused).
    Error = 2,
}

/// A status message.
pub fn status(level: Level, message: &str) -> String {
    json!({"op": "status", "level": level as u8, "message": message}).to_string()
}

/// The binary frame of one message on subscription `subscription`: opcode, subscription id
/// (u32 LE), timestamp ns (u64 LE), the JSON.
pub fn message_data(subscription: u32, timestamp_ns: u64, payload: &[u8]) -> Vec<u8> {
    let mut f = Vec::with_capacity(13 + payload.len());
    f.push(MESSAGE_DATA);
    f.extend_from_slice(&subscription.to_le_bytes());
    f.extend_from_slice(&timestamp_ns.to_le_bytes());
    f.extend_from_slice(payload);
    f
}

/// What a client's message asks for.
#[derive(Debug, Clone, PartialEq)]
pub enum Request {
    /// Subscriptions: (subscription id, channel id).
    Subscribe(Vec<(u32, u32)>),
    /// Ends subscriptions (their ids).
    Unsubscribe(Vec<u32>),
    /// Something this read-only server does not do, with the reason told to the client: an
    /// attempt to publish into the graph, set a parameter, call a service, or a malformed
    /// message.
    Refused(String),
}

/// Reads a client's text message.
pub fn parse_text(text: &str) -> Request {
    let Ok(v) = serde_json::from_str::<Value>(text) else {
        return Request::Refused("not a JSON message".into());
    };
    let op = v["op"].as_str().unwrap_or("");
    let ids = |key: &str| -> Option<Vec<u32>> {
        v[key].as_array()?.iter().map(|x| x.as_u64().and_then(|n| u32::try_from(n).ok())).collect()
    };
    match op {
        "subscribe" => {
            let subs: Option<Vec<(u32, u32)>> = v["subscriptions"].as_array().and_then(|a| {
                a.iter()
                    .map(|s| {
                        let n = |k: &str| s[k].as_u64().and_then(|n| u32::try_from(n).ok());
                        Some((n("id")?, n("channelId")?))
                    })
                    .collect()
            });
            subs.map_or_else(|| Request::Refused("subscribe: malformed subscriptions".into()), Request::Subscribe)
        }
        "unsubscribe" => ids("subscriptionIds")
            .map_or_else(|| Request::Refused("unsubscribe: malformed subscriptionIds".into()), Request::Unsubscribe),
        "advertise" | "unadvertise" => Request::Refused(format!(
            "{op}: this server is read-only (no clientPublish capability): nothing can be published into the graph"
        )),
        "" => Request::Refused("a message without an op".into()),
        other => Request::Refused(format!("{other}: not supported by this read-only server")),
    }
}

/// Reads a client's binary message: every binary opcode a client may send (message data,
/// service call request) writes into the server, so all are refused.
pub fn parse_binary(data: &[u8]) -> Request {
    match data.first() {
        Some(0x01) => Request::Refused(
            "client message data: this server is read-only: nothing can be published into the graph".into(),
        ),
        Some(0x02) => Request::Refused("service call: this server offers no services".into()),
        Some(op) => Request::Refused(format!("binary opcode {op:#04x}: not supported")),
        None => Request::Refused("an empty binary message".into()),
    }
}

/// A client's subscriptions: at most one per channel, ids unique.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Subscriptions {
    /// Per channel, the subscription id on it.
    pub by_channel: [Option<u32>; CHANNELS.len()],
}

impl Subscriptions {
    /// Applies a request; returns what the client is told about the parts it could not have
    /// (unknown channels, ids in use, a second subscription of a channel).
    pub fn apply(&mut self, r: &Request) -> Vec<String> {
        let mut refused = Vec::new();
        match r {
            Request::Subscribe(subs) => {
                for &(id, channel) in subs {
                    let ch = (channel as usize).checked_sub(1).filter(|&c| c < CHANNELS.len());
                    match ch {
                        None => refused.push(format!("subscribe {id}: no channel {channel}")),
                        Some(_) if self.by_channel.contains(&Some(id)) => {
                            refused.push(format!("subscribe {id}: the id is in use"))
                        }
                        Some(c) if self.by_channel[c].is_some() => {
                            refused.push(format!("subscribe {id}: channel {channel} is subscribed already"))
                        }
                        Some(c) => self.by_channel[c] = Some(id),
                    }
                }
            }
            Request::Unsubscribe(ids) => {
                for id in ids {
                    match self.by_channel.iter_mut().find(|s| **s == Some(*id)) {
                        Some(s) => *s = None,
                        None => refused.push(format!("unsubscribe {id}: no such subscription")),
                    }
                }
            }
            Request::Refused(_) => {}
        }
        refused
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_advertisement_names_every_channel_with_its_schema() {
        let v: Value = serde_json::from_str(&advertise()).expect("json");
        let chans = v["channels"].as_array().expect("channels");
        assert_eq!(chans.len(), CHANNELS.len());
        assert_eq!(chans[4]["topic"], "/tct/motor");
        assert_eq!(chans[4]["id"], 5);
        let schema: Value = serde_json::from_str(chans[4]["schema"].as_str().expect("a string")).expect("schema json");
        assert_eq!(schema["title"], "tct::MotorFrame");
        let info: Value = serde_json::from_str(&server_info("x", &BTreeMap::new(), "1")).expect("json");
        assert_eq!(info["capabilities"], json!([]), "no capability that writes");
    }

    #[test]
    fn message_data_is_opcode_subscription_time_payload() {
        let f = message_data(7, 0x0102030405060708, b"{}");
        assert_eq!(f, [1, 7, 0, 0, 0, 8, 7, 6, 5, 4, 3, 2, 1, b'{', b'}']);
    }

    #[test]
    fn subscriptions_are_checked_and_writes_refused() {
        let mut s = Subscriptions::default();
        let r = parse_text(r#"{"op":"subscribe","subscriptions":[{"id":0,"channelId":1},{"id":1,"channelId":5}]}"#);
        assert!(s.apply(&r).is_empty());
        assert_eq!((s.by_channel[0], s.by_channel[4]), (Some(0), Some(1)));
        let bad = parse_text(
            r#"{"op":"subscribe","subscriptions":[{"id":0,"channelId":2},{"id":9,"channelId":1},{"id":3,"channelId":99}]}"#,
        );
        assert_eq!(s.apply(&bad).len(), 3, "id in use, channel taken, unknown channel");
        assert!(s.apply(&parse_text(r#"{"op":"unsubscribe","subscriptionIds":[1]}"#)).is_empty());
        assert_eq!(s.by_channel[4], None);
        assert_eq!(s.apply(&parse_text(r#"{"op":"unsubscribe","subscriptionIds":[1]}"#)).len(), 1);
        for text in [
            r#"{"op":"advertise","channels":[{"id":1,"topic":"/tct/motor","encoding":"json","schemaName":"x"}]}"#,
            r#"{"op":"setParameters","parameters":[]}"#,
            r#"{"op":"subscribe","subscriptions":[{"id":-1,"channelId":1}]}"#,
            "not json",
            r#"{"no":"op"}"#,
        ] {
            assert!(matches!(parse_text(text), Request::Refused(_)), "{text}");
        }
        assert!(
            matches!(parse_text(r#"{"op":"advertise","channels":[]}"#), Request::Refused(m) if m.contains("read-only"))
        );
        for data in [&[0x01u8, 1, 0, 0, 0, b'{'][..], &[0x02], &[0x7f], &[]] {
            assert!(matches!(parse_binary(data), Request::Refused(_)));
        }
    }
}
