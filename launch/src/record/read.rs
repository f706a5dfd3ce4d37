//! A recording read back (`tct record info`): every chunk checked (its CRC, its compression),
//! every message counted per channel; a file that does not end as an MCAP file does (a crash
//! cut it, or a byte of it changed) is refused, saying how much of it is still readable.

use anyhow::{Context, Result, bail};
use mcap::read::Options;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One channel of a recording.
#[derive(Debug, Clone, Default, Serialize)]
pub struct ChannelInfo {
    /// Its topic.
    pub topic: String,
    /// Its schema's name (the message type).
    pub schema: String,
    /// Its message encoding.
    pub encoding: String,
    /// Messages.
    pub messages: u64,
    /// First and last MCAP sequence (the cycle).
    pub cycles: Option<(u32, u32)>,
    /// Its channel metadata (the service, every how many cycles).
    pub metadata: BTreeMap<String, String>,
}

/// What `tct record info` prints.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Info {
    /// The file.
    pub file: PathBuf,
    /// Its size, bytes.
    pub bytes: u64,
    /// The writing library.
    pub library: String,
    /// Messages in all.
    pub messages: u64,
    /// Chunks.
    pub chunks: u64,
    /// First and last log time, ns since the Unix epoch.
    pub time_ns: Option<(u64, u64)>,
    /// The channels, by topic.
    pub channels: Vec<ChannelInfo>,
    /// The metadata records, by name.
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// The attachments: name and size, bytes.
    pub attachments: Vec<(String, u64)>,
}

/// A recording in memory, whole and checked.
pub struct Recording {
    /// The file.
    pub path: PathBuf,
    /// Its bytes.
    pub buf: Vec<u8>,
    /// What it holds.
    pub info: Info,
}

impl Recording {
    /// Reads and checks `path`: an MCAP file that ends with its summary and footer, whose every
    /// chunk decodes. Anything else is refused with what is wrong and how much is readable.
    pub fn open(path: &Path) -> Result<Recording> {
        let buf = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
        let info = check(path, &buf)?;
        Ok(Recording { path: path.to_path_buf(), buf, info })
    }

    /// An attachment's bytes by name.
    pub fn attachment(&self, name: &str) -> Result<Option<Vec<u8>>> {
        let Some(summary) = mcap::Summary::read(&self.buf)? else { return Ok(None) };
        match summary.attachment_indexes.iter().find(|a| a.name == name) {
            Some(idx) => Ok(Some(mcap::read::attachment(&self.buf, idx)?.data.into_owned())),
            None => Ok(None),
        }
    }
}

fn check(path: &Path, buf: &[u8]) -> Result<Info> {
    let shown = path.display();
    if buf.len() < mcap::MAGIC.len() || !buf.starts_with(mcap::MAGIC) {
        bail!("{shown} is not an MCAP file (it does not start with the MCAP magic bytes)");
    }
    let mut info = Info { file: path.to_path_buf(), bytes: buf.len() as u64, ..Info::default() };
    let mut by_topic: BTreeMap<String, ChannelInfo> = BTreeMap::new();
    let mut damage: Option<String> = None;
    for rec in mcap::read::LinearReader::new_with_options(buf, Options::IgnoreEndMagic.into())? {
        match rec {
            Ok(mcap::records::Record::Chunk { .. }) => info.chunks += 1,
            Ok(mcap::records::Record::Header(h)) => info.library = h.library,
            Ok(_) => {}
            Err(e) => {
                damage = Some(format!("{e}"));
                break;
            }
        }
    }
    let stream = mcap::MessageStream::new_with_options(buf, Options::IgnoreEndMagic | Options::ValidateChunkCrcs)?;
    for m in stream {
        let m = match m {
            Ok(m) => m,
            Err(e) => {
                damage.get_or_insert_with(|| format!("{e}"));
                break;
            }
        };
        info.messages += 1;
        let c = by_topic.entry(m.channel.topic.clone()).or_insert_with(|| ChannelInfo {
            topic: m.channel.topic.clone(),
            schema: m.channel.schema.as_ref().map(|s| s.name.clone()).unwrap_or_default(),
            encoding: m.channel.message_encoding.clone(),
            metadata: m.channel.metadata.clone(),
            ..ChannelInfo::default()
        });
        c.messages += 1;
        c.cycles = Some(c.cycles.map_or((m.sequence, m.sequence), |(a, b)| (a.min(m.sequence), b.max(m.sequence))));
        info.time_ns =
            Some(info.time_ns.map_or((m.log_time, m.log_time), |(a, b)| (a.min(m.log_time), b.max(m.log_time))));
    }
    if damage.is_none()
        && let Err(why) = check_crcs(buf)
    {
        damage = Some(why);
    }
    let summary = match mcap::Summary::read(buf) {
        Ok(Some(s)) => Some(s),
        Ok(None) => {
            damage.get_or_insert_with(|| "it has no summary section".into());
            None
        }
        Err(e) => {
            damage.get_or_insert_with(|| format!("no valid footer and summary at its end ({e})"));
            None
        }
    };
    if let Some(why) = damage {
        let through = by_topic
            .values()
            .filter_map(|c| c.cycles.map(|(_, last)| format!("{} through cycle {last}", c.topic)))
            .collect::<Vec<_>>();
        bail!(
            "{shown} is truncated or corrupt: {why}. Up to the damage, {} complete chunk(s) with {} message(s) \
             are readable ({}); a recording cut by a crash ends this way (MCAP tools such as `mcap recover` \
             rewrite the readable part as a whole file)",
            info.chunks,
            info.messages,
            if through.is_empty() { "none of a channel".to_string() } else { through.join(", ") }
        );
    }
    let summary = summary.context("no summary")?;
    // Channels with no message are in the summary only.
    for c in summary.channels.values() {
        by_topic.entry(c.topic.clone()).or_insert_with(|| ChannelInfo {
            topic: c.topic.clone(),
            schema: c.schema.as_ref().map(|s| s.name.clone()).unwrap_or_default(),
            encoding: c.message_encoding.clone(),
            metadata: c.metadata.clone(),
            ..ChannelInfo::default()
        });
    }
    if let Some(stats) = &summary.stats
        && stats.message_count != info.messages
    {
        bail!(
            "{shown} is corrupt: its statistics count {} messages, its chunks hold {}",
            stats.message_count,
            info.messages
        );
    }
    for idx in &summary.metadata_indexes {
        let m = mcap::read::metadata(buf, idx).with_context(|| format!("{shown}: metadata {}", idx.name))?;
        info.metadata.insert(m.name, m.metadata);
    }
    for idx in &summary.attachment_indexes {
        info.attachments.push((idx.name.clone(), idx.data_size));
    }
    info.channels = by_topic.into_values().collect();
    Ok(info)
}

/// Checks the CRCs of the data section (every byte before the summary: chunks, their message
/// indexes, metadata, attachments) and of the summary, where the writer put them (0: none).
fn check_crcs(buf: &[u8]) -> std::result::Result<(), String> {
    let footer = mcap::read::footer(buf).map_err(|e| format!("no valid footer at its end ({e})"))?;
    let len = buf.len();
    // The footer record: opcode, length, summary start, summary offset start, summary CRC; then
    // the magic bytes.
    let footer_start = len - mcap::MAGIC.len() - (1 + 8 + 8 + 8 + 4);
    let summary_start = if footer.summary_start == 0 { footer_start } else { footer.summary_start as usize };
    // The data end record (opcode, length, CRC) ends the data section, just before the summary.
    let data_end = summary_start.checked_sub(1 + 8 + 4).filter(|&d| buf.get(d) == Some(&0x0F));
    let data_end = data_end.ok_or("its data section does not end with a data end record")?;
    let stored =
        u32::from_le_bytes(buf[data_end + 9..data_end + 13].try_into().map_err(|_| "a short data end record")?);
    if stored != 0 && crc32fast::hash(&buf[..data_end]) != stored {
        return Err("the CRC of its data section does not match: bytes were changed".into());
    }
    if footer.summary_crc != 0
        && crc32fast::hash(&buf[summary_start..len - mcap::MAGIC.len() - 4]) != footer.summary_crc
    {
        return Err("the CRC of its summary section does not match: bytes were changed".into());
    }
    Ok(())
}

/// The text `tct record info` prints.
pub fn describe(i: &Info) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{}: {:.1} MB, {} messages in {} chunks, written by {}",
        i.file.display(),
        i.bytes as f64 / 1e6,
        i.messages,
        i.chunks,
        i.library
    );
    if let Some((a, b)) = i.time_ns {
        let _ = writeln!(s, "time span: {:.3} s (log times {a} .. {b} ns since the Unix epoch)", (b - a) as f64 / 1e9);
    }
    let _ = writeln!(s, "{:<20} {:<20} {:>10} {:>19}  every", "topic", "type", "messages", "cycles");
    for c in &i.channels {
        let cycles = c.cycles.map_or("-".to_string(), |(a, b)| format!("{a}..{b}"));
        let every = c.metadata.get("every").map_or("", String::as_str);
        let _ = writeln!(s, "{:<20} {:<20} {:>10} {:>19}  {every}", c.topic, c.schema, c.messages, cycles);
    }
    for (name, m) in &i.metadata {
        let _ = writeln!(s, "metadata {name}:");
        for (k, v) in m {
            let v = if v.len() > 200 {
                format!("{}... ({} bytes)", &v[..v.floor_char_boundary(200)], v.len())
            } else {
                v.clone()
            };
            let _ = writeln!(s, "  {k} = {v}");
        }
    }
    for (name, size) in &i.attachments {
        let _ = writeln!(s, "attachment {name}: {size} bytes");
    }
    s
}
