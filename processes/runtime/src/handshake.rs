//! What a process and its launcher agree on besides the command line: the line a process
//! prints once its ports exist, and the experiment configuration file it reads.

/// Tells the launcher that the process has created all its ports and is ready.
pub fn announce_ready(process: tct_interfaces::msg::ProcessKind) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{} {}", READY_LINE, process.name());
    let _ = out.flush();
}

/// The line a process prints on stdout when ready.
pub const READY_LINE: &str = "tct-ready";

/// Reads one section of the experiment configuration file the launcher wrote.
pub fn config_section<T: serde::de::DeserializeOwned>(path: &std::path::Path, section: &str) -> anyhow::Result<T> {
    use anyhow::Context;
    let text = std::fs::read_to_string(path).with_context(|| format!("reading config {}", path.display()))?;
    let table: toml::Table = toml::from_str(&text).with_context(|| format!("parsing config {}", path.display()))?;
    let value = table.get(section).with_context(|| format!("config {} has no [{section}]", path.display()))?;
    value.clone().try_into().with_context(|| format!("config {} section [{section}]", path.display()))
}
