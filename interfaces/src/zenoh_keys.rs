//! The zenoh key expressions of the pipeline, declared once: `tct/<robot>/<topic>` for the
//! bridged services, `tct/<robot>/alive/<process>` for the liveliness tokens and
//! `tct/<robot>/status/<process>` for the status queryables.

/// The first byte of every bridged payload: the encoding version (postcard of the message).
pub const PAYLOAD_VERSION: u8 = 1;

/// `tct/<robot>/<topic>`.
pub fn topic(robot: &str, topic: &str) -> String {
    format!("tct/{robot}/{topic}")
}

/// `tct/<robot>/alive/<process>`.
pub fn alive(robot: &str, process: &str) -> String {
    format!("tct/{robot}/alive/{process}")
}

/// `tct/<robot>/status/<process>`.
pub fn status(robot: &str, process: &str) -> String {
    format!("tct/{robot}/status/{process}")
}

/// Checks a robot id: it becomes one key chunk.
pub fn valid_robot(robot: &str) -> bool {
    !robot.is_empty() && robot.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
}

/// `tct/<robot>/ready/<host>`: the bridge of `host` holds this liveliness token once every
/// process of that host that takes an input from another host is subscribed, so the gateway's
/// host knows it can start the clock.
pub fn ready(robot: &str, host: &str) -> String {
    format!("tct/{robot}/ready/{host}")
}

/// `tct/<robot>/bridge/<host>`: the queryable of the bridge of `host`, answering with its
/// counters (forwarded, received, malformed per key).
pub fn bridge(robot: &str, host: &str) -> String {
    format!("tct/{robot}/bridge/{host}")
}

/// The services a bridge forwards to zenoh when nothing else is asked: what `tct monitor`
/// shows. (The sensor frame, 248 bytes a cycle, is only bridged when it crosses hosts.)
pub const MONITORED: [&str; 6] = ["robot_state", "reward", "spikes", "motor", "brain_stats", "process_stats"];

/// Checks a host name of a graph: it becomes one key chunk.
pub fn valid_host(host: &str) -> bool {
    valid_robot(host)
}

/// `tct/<robot>/refused/<host>`: the gateway's host puts its own host name here when it will not
/// run with `host` (other run options), so that host's bridge stops too. The payload is only
/// that name: the bridge of `host` takes it from a host of its graph before the run starts, and
/// words the reason itself.
pub fn refused(robot: &str, host: &str) -> String {
    format!("tct/{robot}/refused/{host}")
}

/// `tct/<robot>/ping/<host>`: the bridge of `host` echoes every payload of exactly
/// [`PING_BYTES`] put here on [`pong`] at once (and counts the rest): the raw zenoh round trip
/// between hosts, measured beside the pipeline.
pub fn ping(robot: &str, host: &str) -> String {
    format!("tct/{robot}/ping/{host}")
}

/// `tct/<robot>/pong/<host>`: the echoes of the bridge of `host`.
pub fn pong(robot: &str, host: &str) -> String {
    format!("tct/{robot}/pong/{host}")
}

/// Size of a ping, bytes: about a robot-state message.
pub const PING_BYTES: usize = 80;
