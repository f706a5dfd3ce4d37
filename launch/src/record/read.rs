//! A recording read back (`tct record info`): every chunk checked (its CRC, its compression),
//! every message counted per channel; a file that does not end as an MCAP file does (a crash
//! cut it, or a byte of it changed) is refused, saying how much of it is still readable.

use anyhow::{Context, Result, bail};
use mcap::read::Options;
use mcap::records::{MessageHeader, Record};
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
    /// First and last log time, ns: since the Unix epoch, or of simulated time since the run
    /// started in a recording of the in-process experiment (run metadata `clock` =
    /// [`IN_PROCESS_CLOCK`]).
    pub time_ns: Option<(u64, u64)>,
    /// The channels, by topic.
    pub channels: Vec<ChannelInfo>,
    /// The metadata records, by name.
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// The attachments: name and size, bytes.
    pub attachments: Vec<(String, u64)>,
}

/// The run metadata's `clock` in a recording of `tct experiment --record`: its log times are
/// simulated time (cycles of 16 ms from the run's start), not the wall clock.
pub const IN_PROCESS_CLOCK: &str = "in-process";

impl Info {
    /// Whether the log times are simulated time (the in-process experiment's) rather than ns
    /// since the Unix epoch (a pipeline run's sample times).
    pub fn simulated_time(&self) -> bool {
        self.metadata.get(super::RUN_METADATA).and_then(|m| m.get("clock")).is_some_and(|c| c == IN_PROCESS_CLOCK)
    }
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
    let mut seen = Seen::default();
    // Record by record; a chunk's messages count only once it is whole and decodes to its CRC.
    // (The streaming readers hand out a chunk's messages as its bytes decompress, so those of a
    // chunk a crash cut in half would be counted too.) Nothing is counted after a damaged
    // chunk, so the channels it declared may stay in `seen`.
    for rec in mcap::read::LinearReader::new_with_options(buf, Options::IgnoreEndMagic.into())? {
        match rec {
            Ok(Record::Chunk { header, data }) => {
                let index = info.chunks + 1;
                let mut messages = Vec::new();
                let read = mcap::read::ChunkReader::new(header, &data).and_then(|records| {
                    for r in records {
                        if let Some(m) = seen.take(r?)? {
                            messages.push(m);
                        }
                    }
                    Ok(())
                });
                if let Err(e) = read {
                    damage = Some(format!("chunk {index} does not decode ({e})"));
                    break;
                }
                info.chunks += 1;
                for m in &messages {
                    count(&mut info, &mut by_topic, &seen, m);
                }
            }
            Ok(Record::Header(h)) => info.library = h.library,
            Ok(r) => match seen.take(r) {
                Ok(Some(m)) => count(&mut info, &mut by_topic, &seen, &m),
                Ok(None) => {}
                Err(e) => {
                    damage = Some(format!("{e}"));
                    break;
                }
            },
            // A record longer than the file is what a cut leaves as well.
            Err(mcap::McapError::RecordTooLarge { .. } | mcap::McapError::UnexpectedEof) => {
                damage = Some("the file ends in the middle of a record".into());
                break;
            }
            Err(e) => {
                damage = Some(format!("{e}"));
                break;
            }
        }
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
        let mut m = mcap::read::metadata(buf, idx).with_context(|| format!("{shown}: metadata {}", idx.name))?;
        if m.name == super::RECORD_METADATA {
            // Older recordings wrote `bytes = 0` there: the size was not known yet (it is
            // `bytes` of the info).
            m.metadata.remove("bytes");
        }
        info.metadata.insert(m.name, m.metadata);
    }
    for idx in &summary.attachment_indexes {
        info.attachments.push((idx.name.clone(), idx.data_size));
    }
    info.channels = by_topic.into_values().collect();
    Ok(info)
}

/// The schemas and channels read so far, by id.
#[derive(Default)]
struct Seen {
    schemas: BTreeMap<u16, String>,
    channels: BTreeMap<u16, mcap::records::Channel>,
}

impl Seen {
    /// Takes in one record: a schema or a channel is kept, a message is returned (its channel
    /// must have come before it), anything else is passed over.
    fn take(&mut self, r: Record<'_>) -> mcap::McapResult<Option<MessageHeader>> {
        match r {
            Record::Schema { header, .. } => {
                self.schemas.insert(header.id, header.name);
            }
            Record::Channel(c) => {
                self.channels.insert(c.id, c);
            }
            Record::Message { header, .. } => {
                if !self.channels.contains_key(&header.channel_id) {
                    return Err(mcap::McapError::UnknownChannel(header.sequence, header.channel_id));
                }
                return Ok(Some(header));
            }
            _ => {}
        }
        Ok(None)
    }
}

/// Counts one message of a whole chunk (or outside any chunk) under its channel.
fn count(info: &mut Info, by_topic: &mut BTreeMap<String, ChannelInfo>, seen: &Seen, m: &MessageHeader) {
    let Some(channel) = seen.channels.get(&m.channel_id) else { return };
    info.messages += 1;
    let c = by_topic.entry(channel.topic.clone()).or_insert_with(|| ChannelInfo {
        topic: channel.topic.clone(),
        schema: seen.schemas.get(&channel.schema_id).cloned().unwrap_or_default(),
        encoding: channel.message_encoding.clone(),
        metadata: channel.metadata.clone(),
        ..ChannelInfo::default()
    });
    c.messages += 1;
    c.cycles = Some(c.cycles.map_or((m.sequence, m.sequence), |(a, b)| (a.min(m.sequence), b.max(m.sequence))));
    info.time_ns = Some(info.time_ns.map_or((m.log_time, m.log_time), |(a, b)| (a.min(m.log_time), b.max(m.log_time))));
}

/// Checks the CRCs of the data section (every byte before the summary: chunks, their message
/// indexes, metadata, attachments) and of the summary, where the writer put them (0: none).
fn check_crcs(buf: &[u8]) -> std::result::Result<(), String> {
    let footer = mcap::read::footer(buf).map_err(|e| format!("no valid footer at its end ({e})"))?;
    let len = buf.len();
    // The footer record: opcode, length, summary start, summary offset start, summary CRC; then
    // the magic bytes.
    let footer_start = len
        .checked_sub(mcap::MAGIC.len() + (1 + 8 + 8 + 8 + 4))
        .filter(|&f| f >= mcap::MAGIC.len())
        .ok_or("it is too short to hold a header and a footer")?;
    let summary_start = match usize::try_from(footer.summary_start) {
        Ok(0) => footer_start,
        Ok(s) if s <= footer_start => s,
        _ => {
            return Err(format!(
                "its footer says the summary starts at byte {}, beyond the footer (byte {footer_start})",
                footer.summary_start
            ));
        }
    };
    // The data end record (opcode, length, CRC) ends the data section, just before the summary
    // (and after the header's magic bytes).
    const DATA_END: usize = 1 + 8 + 4;
    let data_end = summary_start
        .checked_sub(DATA_END)
        .filter(|&d| d >= mcap::MAGIC.len() && buf.get(d) == Some(&0x0F))
        .ok_or("its data section does not end with a data end record where its footer says the summary starts")?;
    let crc = buf.get(data_end + 9..data_end + DATA_END).ok_or("a short data end record")?;
    let stored = u32::from_le_bytes(crc.try_into().map_err(|_| "a short data end record")?);
    if stored != 0 && crc32fast::hash(&buf[..data_end]) != stored {
        return Err("the CRC of its data section does not match: bytes were changed".into());
    }
    // The summary CRC covers the summary and the footer up to the CRC itself.
    let summary =
        buf.get(summary_start..len - mcap::MAGIC.len() - 4).ok_or("its summary section ends before it starts")?;
    if footer.summary_crc != 0 && crc32fast::hash(summary) != footer.summary_crc {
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
        let clock = if i.simulated_time() {
            "of simulated time since the run started (`tct experiment --record`)"
        } else {
            "since the Unix epoch"
        };
        let _ = writeln!(s, "time span: {:.3} s (log times {a} .. {b} ns {clock})", (b - a) as f64 / 1e9);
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

#[cfg(test)]
mod tests {
    use super::*;

    /// An MCAP file of `n` messages in zstd chunks of about `chunk` bytes; the payloads are
    /// pseudo-random, so chunks stay large after compression.
    fn file(n: u32, chunk: u64) -> Vec<u8> {
        let mut out = std::io::Cursor::new(Vec::new());
        let mut w = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .chunk_size(Some(chunk))
            .create(&mut out)
            .expect("writer");
        let sid = w.add_schema("T", "jsonschema", b"{}").expect("schema");
        let id = w.add_channel(sid, "/t", "json", &BTreeMap::new()).expect("channel");
        let mut x = 0x9e37_79b9_u64;
        for seq in 1..=n {
            let data: String = (0..200)
                .map(|_| {
                    x ^= x << 13;
                    x ^= x >> 7;
                    x ^= x << 17;
                    char::from(b'a' + (x % 26) as u8)
                })
                .collect();
            let header =
                mcap::records::MessageHeader { channel_id: id, sequence: seq, log_time: seq.into(), publish_time: 0 };
            w.write_to_known_channel(&header, format!("\"{data}\"").as_bytes()).expect("write");
        }
        w.finish().expect("finish");
        drop(w);
        out.into_inner()
    }

    fn readable(err: &str) -> (u64, u64) {
        let after = err.split("Up to the damage, ").nth(1).unwrap_or_else(|| panic!("{err}"));
        let mut words = after.split(' ');
        let chunks = words.next().and_then(|c| c.parse().ok()).unwrap_or_else(|| panic!("{err}"));
        let messages =
            after.split(" chunk(s) with ").nth(1).and_then(|m| m.split(' ').next()).and_then(|m| m.parse().ok());
        (chunks, messages.unwrap_or_else(|| panic!("{err}")))
    }

    /// The log times of the in-process experiment are simulated time and say so; a pipeline
    /// run's are the wall clock's.
    #[test]
    fn info_names_the_clock_of_the_log_times() {
        let run = |clock: &str| {
            BTreeMap::from([(
                crate::record::RUN_METADATA.to_string(),
                BTreeMap::from([("clock".to_string(), clock.to_string())]),
            )])
        };
        let info =
            |clock: &str| Info { time_ns: Some((16_000_000, 32_000_000)), metadata: run(clock), ..Info::default() };
        let text = describe(&info(IN_PROCESS_CLOCK));
        assert!(text.contains("ns of simulated time since the run started"), "{text}");
        assert!(!text.contains("Unix epoch"), "{text}");
        for clock in ["lockstep", "wall"] {
            let text = describe(&info(clock));
            assert!(text.contains("ns since the Unix epoch") && !text.contains("simulated"), "{text}");
        }
        assert!(describe(&Info { time_ns: Some((1, 2)), ..Info::default() }).contains("Unix epoch"));
    }

    /// Cut anywhere inside a chunk, the file is refused, and what it calls readable is exactly
    /// the messages of the chunks before it: none of the cut chunk's, though its first part
    /// decompresses (the streaming readers would hand those out).
    #[test]
    fn a_cut_chunk_contributes_no_message() {
        let buf = file(12_000, 512 * 1024);
        let whole = check(Path::new("t.mcap"), &buf).expect("the whole file reads");
        assert_eq!(whole.messages, 12_000);
        let summary = mcap::Summary::read(&buf).expect("summary").expect("a summary");
        let chunks = &summary.chunk_indexes;
        assert!(chunks.len() >= 4, "{} chunks", chunks.len());
        let mut before = 0;
        for (i, c) in chunks.iter().enumerate() {
            let start = c.chunk_start_offset as usize;
            for cut in [start + 30, start + c.chunk_length as usize / 2, start + c.chunk_length as usize - 1] {
                let err = format!("{:#}", check(Path::new("t.mcap"), &buf[..cut]).expect_err("a cut file"));
                assert!(err.contains("truncated or corrupt: the file ends in the middle of a record"), "{err}");
                assert_eq!(readable(&err), (i as u64, before), "cut at {cut} in chunk {i}: {err}");
            }
            before += summary.stream_chunk(&buf, c).expect("chunk").count() as u64;
        }
    }

    /// A footer whose summary start (or summary offset start) points anywhere (beyond the
    /// footer, into it, before the data end record, past the file's end) is refused, saying
    /// what is wrong, and reading never goes out of the file.
    #[test]
    fn a_crafted_footer_is_refused_without_a_panic() {
        let buf = file(50, 4096);
        check(Path::new("t.mcap"), &buf).expect("the whole file reads");
        let len = buf.len();
        let footer = len - mcap::MAGIC.len() - 29;
        assert_eq!(buf[footer], 0x02, "the footer record's opcode");
        let real = u64::from_le_bytes(buf[footer + 9..footer + 17].try_into().expect("8 bytes"));
        let lens = len as u64;
        // Around the footer, where the bytes before a summary start (its data end record) may be
        // the footer's own (a CRC byte of 0x0F looks like a data end opcode), and far off.
        let starts = (lens - 45..=lens + 13).chain([real - 1, real + 1, 13, 12, 1, u64::MAX, u64::MAX - 8]);
        let mut refused = 0;
        for start in starts {
            for crc in [None, Some(0u32), Some(0x0F), Some(0x0F0F_0F0F), Some(0x0F00_0000)] {
                for offsets in [None, Some(0u64), Some(0x0F0F_0F0F_0F0F_0F0F)] {
                    let mut bad = buf.clone();
                    bad[footer + 9..footer + 17].copy_from_slice(&start.to_le_bytes());
                    if let Some(o) = offsets {
                        bad[footer + 17..footer + 25].copy_from_slice(&o.to_le_bytes());
                    }
                    if let Some(c) = crc {
                        bad[footer + 25..footer + 29].copy_from_slice(&c.to_le_bytes());
                    }
                    let _ = check_crcs(&bad);
                    if let Err(e) = check(Path::new("t.mcap"), &bad) {
                        let err = format!("{e:#}");
                        assert!(err.contains("corrupt"), "summary start {start}, crc {crc:?}: {err}");
                        refused += 1;
                    }
                }
            }
        }
        assert!(refused > 800, "{refused} refused");
        // Summary start beyond the footer: said so.
        let mut bad = buf.clone();
        bad[footer + 9..footer + 17].copy_from_slice(&(lens - 5).to_le_bytes());
        bad[footer + 25..footer + 29].copy_from_slice(&0u32.to_le_bytes());
        let why = check_crcs(&bad).expect_err("refused");
        assert!(why.contains("beyond the footer"), "{why}");
        // Too short for a footer: refused before anything is read.
        let mut tiny = mcap::MAGIC.to_vec();
        tiny.extend_from_slice(&buf[footer..]);
        assert!(check_crcs(&tiny).is_err());
        assert!(check(Path::new("t.mcap"), &tiny).is_err());
    }

    /// A byte changed inside a chunk's compressed data: that chunk and every later one are
    /// unreadable, the earlier ones readable.
    #[test]
    fn a_changed_byte_stops_the_count_at_its_chunk() {
        let buf = file(12_000, 512 * 1024);
        let summary = mcap::Summary::read(&buf).expect("summary").expect("a summary");
        let c = &summary.chunk_indexes[2];
        let before: u64 = summary.chunk_indexes[..2]
            .iter()
            .map(|c| summary.stream_chunk(&buf, c).expect("chunk").count() as u64)
            .sum();
        let mut bad = buf.clone();
        bad[(c.chunk_start_offset + c.chunk_length * 3 / 4) as usize] ^= 0x5a;
        let err = format!("{:#}", check(Path::new("t.mcap"), &bad).expect_err("a corrupt file"));
        assert!(err.contains("chunk 3 does not decode"), "{err}");
        assert_eq!(readable(&err), (2, before), "{err}");
    }
}
