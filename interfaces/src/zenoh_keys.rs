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
