//! The launcher's recorder (`tct launch --record FILE.mcap`).
//!
//! Two threads of the launcher, outside the pipeline's processes:
//! - the *drain* subscribes to the services (its own iceoryx2 node, subscribers without
//!   listeners, polled: no sender spends a notification on it), takes every message off, skips what `--record-every` leaves out and what
//!   a restarted lockstep graph sends again, and hands the rest to a bounded queue; when the
//!   queue is full, the message is dropped and counted, so nothing in the pipeline ever waits
//!   for the disk on the wall clock. In lockstep it waits for the writer instead, and publishes
//!   how far it has come ([`RecordProgress`]); the gateway, told `--record-window`, keeps the
//!   graph within that many cycles of it, so that a lockstep recording loses nothing (the
//!   recorder's iceoryx2 queues hold 64 messages) and the training goes as fast as the recording
//!   can.
//! - the *writer* turns each message into JSON and writes it into the MCAP file (zstd chunks),
//!   ending the chunk under way every second, so that a crash loses at most the last second.
//!
//! Around a restart of the whole graph the drain stops (its node must go before the prefix is
//! cleaned) and starts again; the writer and the file go on.

use super::channels::{CHANNELS, Payload, schema};
use super::taps::{Tap, tap};
use anyhow::{Context, Result, bail};
use serde::Serialize;
use std::collections::BTreeMap;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver as QueueRx, RecvTimeoutError, SyncSender, TrySendError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use tct_interfaces::msg::{Header, ProcessKind, RecordProgress, now_ns};
use tct_interfaces::services;
use tct_runtime::{Ipc, Sender};

/// Messages the queue between the two threads holds (about 7 MB): minutes of a wall-clock run.
pub const QUEUE: usize = 16_384;

/// The writer ends the chunk under way this often, so a crash loses at most this much.
pub const FLUSH_EVERY: Duration = Duration::from_secs(1);

/// Chunks are ended at this size too (uncompressed bytes).
pub const CHUNK_BYTES: u64 = 4 << 20;

/// The gateway's window in lockstep: it starts a cycle only while it is at most this many cycles
/// ahead of the recorder (`--record-window`; within `robot_gateway`'s limit).
pub const LOCKSTEP_WINDOW: u64 = robot_gateway::process::RECORD_WINDOW_MAX;

/// What to record, and where.
#[derive(Debug, Clone)]
pub struct RecordOptions {
    /// The MCAP file (must not exist).
    pub path: PathBuf,
    /// The channels to record (indexes into [`CHANNELS`]).
    pub channels: Vec<usize>,
    /// Of the per-cycle channels, every this many cycles (1: all).
    pub every: u64,
    /// The run is on the lockstep clock: pace it, lose nothing.
    pub lockstep: bool,
    /// iceoryx2 prefix of the graph.
    pub prefix: String,
    /// What the `tct.run` metadata record says of the run.
    pub run: BTreeMap<String, String>,
    /// The experiment configuration (attached).
    pub config_toml: String,
}

impl RecordOptions {
    fn subscribed(&self) -> Vec<usize> {
        subscribed(&self.channels, self.lockstep)
    }
}

/// The channels the recorder of `channels` subscribes to: those and, in lockstep, the whole
/// chain (its progress is the chain's) and the processes' statistics (the gateway's say at which
/// cycle a resumed run starts, before its first cycle). The gateway waits for one more subscriber
/// of the robot state when they include it.
pub fn subscribed(channels: &[usize], lockstep: bool) -> Vec<usize> {
    (0..CHANNELS.len())
        .filter(|i| {
            channels.contains(i)
                || lockstep && (CHANNELS[*i].per_cycle || CHANNELS[*i].spec.key == services::PROCESS_STATS.key)
        })
        .collect()
}

/// What a recording holds and lost (the report's `record`).
#[derive(Debug, Clone, Default, Serialize)]
pub struct RecordReport {
    /// The file.
    pub file: PathBuf,
    /// Its size, bytes.
    pub bytes: u64,
    /// The recorded channels' topics.
    pub topics: Vec<String>,
    /// Of the per-cycle channels, every this many cycles.
    pub every: u64,
    /// Messages written, per topic.
    pub messages: BTreeMap<String, u64>,
    /// Messages taken off iceoryx2 (every subscribed channel).
    pub received: u64,
    /// Left out by `--record-every`.
    pub decimated: u64,
    /// Sent again by a graph restarted from a checkpoint, already recorded: skipped (lockstep).
    pub duplicates: u64,
    /// On the wall clock, how often the cycles of the chain started again at a lower number (a
    /// gateway restarted without its checkpoint counts from 1 again): the recording holds both
    /// histories, its MCAP sequences going back at each.
    pub cycle_restarts: u64,
    /// Per per-cycle topic, cycles that never came (on the wall clock: a deadline miss, an
    /// outage, a restart; in lockstep, nothing).
    pub missing_cycles: BTreeMap<String, u64>,
    /// Dropped because the writer was behind (its queue full).
    pub dropped_queue_full: u64,
    /// Dropped after writing failed.
    pub dropped_write_failed: u64,
    /// Written bytes of JSON per second of the run, MB/s.
    pub json_mb_per_s: f64,
    /// Why writing failed, if it did.
    pub error: Option<String>,
}

impl RecordReport {
    /// The line `tct launch` and `tct experiment` print after a recording.
    pub fn line(&self) -> String {
        format!(
            "recorded {} messages of {} topic(s) into {} ({:.1} MB{}), {} dropped{}{}",
            self.messages.values().sum::<u64>(),
            self.topics.len(),
            self.file.display(),
            self.bytes as f64 / 1e6,
            if self.every > 1 { format!(", every {}th cycle", self.every) } else { String::new() },
            self.dropped_queue_full + self.dropped_write_failed,
            match self.cycle_restarts {
                0 => String::new(),
                n => format!(", the cycles started again {n} time(s) (a restarted gateway)"),
            },
            self.error.as_ref().map(|e| format!("; writing failed: {e}")).unwrap_or_default()
        )
    }
}

/// What the drain thread counts; handed from one drain to the next.
#[derive(Debug, Clone, Default)]
struct Tally {
    last: [Option<u64>; CHANNELS.len()],
    received: u64,
    decimated: u64,
    duplicates: u64,
    /// Per channel, how often its cycles started again (wall clock).
    restarts: [u64; CHANNELS.len()],
    missing: [u64; CHANNELS.len()],
    dropped_full: u64,
    dropped_failed: u64,
}

impl Tally {
    /// Takes one message: counts it, and queues it unless it is left out. `lockstep`: when the
    /// queue is full, wait for the writer (the graph then waits for the recorder) rather than
    /// drop the message.
    fn take(&mut self, p: Payload, record: &[bool], every: u64, queue: &SyncSender<Payload>, lockstep: bool) {
        let ch = p.channel();
        let cycle = p.header().cycle;
        self.received += 1;
        // The chain's and the brain's statistics come in cycle order: one that is not newer
        // (the brain's statistics may come twice for a cycle, at the end of a phase) was, in
        // lockstep, sent again by a graph restarted from a checkpoint, identical to the one
        // recorded. On the wall clock nothing is sent again: a cycle going back is a gateway
        // that started counting again (restarted without its checkpoint), whose messages are
        // another history, recorded, and the gaps are counted from its first cycle.
        let per_cycle = CHANNELS[ch].per_cycle;
        if per_cycle || CHANNELS[ch].spec.key == services::BRAIN_STATS.key {
            if let Some(last) = self.last[ch] {
                let back = cycle < last || per_cycle && cycle == last;
                if back && lockstep {
                    self.duplicates += 1;
                    return;
                }
                if back {
                    self.restarts[ch] += u64::from(per_cycle);
                } else if per_cycle {
                    self.missing[ch] += cycle - last - 1;
                }
            }
            self.last[ch] = Some(cycle);
        }
        if !record[ch] {
            return;
        }
        let stops = p.episode().is_some_and(|e| e.stops());
        if CHANNELS[ch].per_cycle && every > 1 && !cycle.saturating_sub(1).is_multiple_of(every) && !stops {
            self.decimated += 1;
            return;
        }
        if lockstep {
            if queue.send(p).is_err() {
                self.dropped_failed += 1;
            }
            return;
        }
        match queue.try_send(p) {
            Ok(()) => {}
            Err(TrySendError::Full(_)) => self.dropped_full += 1,
            Err(TrySendError::Disconnected(_)) => self.dropped_failed += 1,
        }
    }

    /// The last cycle of which every channel of the chain has come (lockstep's progress): at
    /// least `start`, the cycle before the first this graph sends ([`Start::floor`]), of which
    /// nothing can come.
    fn progress(&self, start: u64) -> u64 {
        let chain = (0..CHANNELS.len()).filter(|i| CHANNELS[*i].per_cycle);
        chain.map(|i| self.last[i].unwrap_or(0)).min().unwrap_or(0).max(start)
    }

    /// The restarts of the cycles (wall clock): each channel of the chain sees each restart.
    fn cycle_restarts(&self) -> u64 {
        (0..CHANNELS.len()).filter(|i| CHANNELS[*i].per_cycle).map(|i| self.restarts[i]).max().unwrap_or(0)
    }
}

/// Where the graph a drain records (lockstep) starts: a run resumed from a checkpoint of cycle
/// K (`tct launch --resume`, whose recorder starts afresh) starts at K, and its gateway waits
/// for the recorder's progress to come within its window of K before it sends anything; so the
/// progress starts at the cycle before the first the gateway sends. That is what the gateway's
/// statistics say it did last until its first cycle comes (they are taken before the chain's
/// messages in each pass, so every state they count has come by the end of the pass), and the
/// cycle before the first message of the chain.
#[derive(Debug, Clone, Copy, Default)]
struct Start {
    /// The cycle the gateway's statistics said it did last, before any message of the chain.
    gateway: Option<u64>,
    /// The lowest cycle of the chain's messages so far.
    first: Option<u64>,
}

impl Start {
    /// Takes in one message, before the tally does.
    fn take(&mut self, p: &Payload) {
        match p {
            Payload::ProcessStats(s) if s.process == ProcessKind::RobotGateway as u8 && self.first.is_none() => {
                self.gateway = Some(s.header.cycle);
            }
            _ if CHANNELS[p.channel()].per_cycle => {
                let c = p.header().cycle;
                self.first = Some(self.first.map_or(c, |f| f.min(c)));
            }
            _ => {}
        }
    }

    /// The cycle before the first the graph sends, as far as the drain knows (0: from the start).
    fn floor(&self) -> u64 {
        let first = self.first.map(|f| f.saturating_sub(1));
        match (self.gateway, first) {
            (Some(g), Some(f)) => g.min(f),
            (g, f) => g.or(f).unwrap_or(0),
        }
    }
}

/// The drain's node, its subscribers, and (lockstep) its progress publisher.
type Ports = (Ipc, Vec<Box<dyn Tap>>, Option<Sender<RecordProgress>>);

/// A running drain thread.
struct Drain {
    stop: Arc<AtomicBool>,
    thread: JoinHandle<Result<Tally>>,
}

/// How often the lockstep progress is published even when it has not moved (a gateway started
/// again after a restart has missed the earlier ones).
const PROGRESS_REPEAT: Duration = Duration::from_millis(50);

fn start_drain(o: &RecordOptions, queue: SyncSender<Payload>, tally: Tally) -> Result<Drain> {
    let stop = Arc::new(AtomicBool::new(false));
    let (ready_tx, ready_rx) = std::sync::mpsc::channel::<Result<()>>();
    let subscribed = o.subscribed();
    let mut record = [false; CHANNELS.len()];
    for &c in &o.channels {
        record[c] = true;
    }
    let (prefix, every, lockstep, flag) = (o.prefix.clone(), o.every, o.lockstep, stop.clone());
    let thread = std::thread::Builder::new()
        .name("tct-record-drain".into())
        .spawn(move || {
            let ports = (|| -> Result<Ports> {
                let ipc = Ipc::new(&prefix, "tct-record")?;
                let taps = subscribed.iter().map(|&c| tap(&ipc, c)).collect::<Result<Vec<_>>>()?;
                let progress =
                    lockstep.then(|| ipc.sender::<RecordProgress>(&services::RECORD_PROGRESS)).transpose()?;
                Ok((ipc, taps, progress))
            })();
            let (ipc, taps, mut progress) = match ports {
                Ok(p) => {
                    let _ = ready_tx.send(Ok(()));
                    p
                }
                Err(e) => {
                    let _ = ready_tx.send(Err(e));
                    return Ok(tally);
                }
            };
            let r = drain(&taps, progress.as_mut(), &record, every, &queue, &flag, tally);
            // The ports before their node.
            drop((taps, progress));
            drop(ipc);
            r
        })
        .context("starting the recorder's thread")?;
    match ready_rx.recv() {
        Ok(Ok(())) => Ok(Drain { stop, thread }),
        Ok(Err(e)) => {
            let _ = thread.join();
            Err(e.context("the recorder's iceoryx2 ports"))
        }
        Err(_) => bail!("the recorder's thread ended before its ports were made"),
    }
}

/// How often the drain polls its subscribers. It has no listener, so that no sender in the
/// pipeline spends a notification on it and it never wakes with each message: in lockstep every
/// half millisecond (the gateway's window is 32 cycles, each over 0.25 ms), on the wall clock
/// every 50 ms (its subscribers queue 64 cycles, about a second).
const POLL_LOCKSTEP: Duration = Duration::from_micros(500);
const POLL_WALL: Duration = Duration::from_millis(50);

/// The lockstep progress is published when it has moved this many cycles (a quarter of the
/// gateway's window), so that the gateway wakes for it a few times per window only.
const PROGRESS_STEP: u64 = LOCKSTEP_WINDOW / 4;

/// Takes the messages off `taps` until `stop`; with `progress` (lockstep) it publishes how far it
/// came, and waits for the writer rather than drop a message.
fn drain(
    taps: &[Box<dyn Tap>],
    mut progress: Option<&mut Sender<RecordProgress>>,
    record: &[bool],
    every: u64,
    queue: &SyncSender<Payload>,
    stop: &AtomicBool,
    mut tally: Tally,
) -> Result<Tally> {
    let lockstep = progress.is_some();
    let poll = if lockstep { POLL_LOCKSTEP } else { POLL_WALL };
    let mut sent: Option<(u64, Instant)> = None;
    let mut start = Start::default();
    loop {
        // Read before the pass: a stop asked for during the pass gets one more pass.
        let stopping = stop.load(Ordering::Acquire);
        // The statistics first (the taps are in channel order, the chain first): see [`Start`].
        for t in taps.iter().rev() {
            while let Some(p) = t.next()? {
                start.take(&p);
                tally.take(p, record, every, queue, lockstep);
            }
        }
        if let Some(tx) = progress.as_deref_mut() {
            let at = tally.progress(start.floor());
            if sent.is_none_or(|(c, t)| {
                at >= c + PROGRESS_STEP
                    || at != c && t.elapsed() >= PROGRESS_REPEAT / 10
                    || t.elapsed() >= PROGRESS_REPEAT
            }) {
                let header = Header { cycle: at, sample_ns: 0, sent_ns: now_ns() };
                tx.send(RecordProgress { header })?;
                sent = Some((at, Instant::now()));
            }
        }
        if stopping {
            return Ok(tally);
        }
        std::thread::sleep(poll);
    }
}

type McapWriter = mcap::Writer<BufWriter<std::fs::File>>;

/// What the writer thread ends with.
struct Written {
    writer: Option<McapWriter>,
    messages: [u64; CHANNELS.len()],
    json_bytes: u64,
    dropped_failed: u64,
    error: Option<String>,
}

fn write_all(mut w: McapWriter, ids: [u16; CHANNELS.len()], queue: QueueRx<Payload>) -> Written {
    let mut out =
        Written { writer: None, messages: [0; CHANNELS.len()], json_bytes: 0, dropped_failed: 0, error: None };
    let mut last_flush = Instant::now();
    let mut unflushed = false;
    let mut failed = false;
    loop {
        let p = match queue.recv_timeout(FLUSH_EVERY) {
            Ok(p) => Some(p),
            Err(RecvTimeoutError::Timeout) => None,
            Err(RecvTimeoutError::Disconnected) => break,
        };
        if failed {
            out.dropped_failed += u64::from(p.is_some());
            continue;
        }
        let r = (|| -> Result<()> {
            if let Some(p) = p {
                let h = p.header();
                let data = p.json()?;
                let header = mcap::records::MessageHeader {
                    channel_id: ids[p.channel()],
                    // The cycle (the MCAP sequence is 32 bits: 2 years of 16 ms cycles).
                    sequence: h.cycle as u32,
                    log_time: if h.sample_ns > 0 { h.sample_ns } else { h.sent_ns },
                    publish_time: h.sent_ns,
                };
                w.write_to_known_channel(&header, &data)?;
                out.messages[p.channel()] += 1;
                out.json_bytes += data.len() as u64;
                unflushed = true;
            }
            if unflushed && last_flush.elapsed() >= FLUSH_EVERY {
                w.flush()?;
                last_flush = Instant::now();
                unflushed = false;
            }
            Ok(())
        })();
        if let Err(e) = r {
            out.error = Some(format!("{e:#}"));
            out.dropped_failed += u64::from(p.is_some());
            failed = true;
        }
    }
    if !failed {
        out.writer = Some(w);
    }
    out
}

/// A recording under way.
pub struct Recorder {
    options: RecordOptions,
    queue: Option<SyncSender<Payload>>,
    drain: Option<Drain>,
    tally: Tally,
    writer: Option<JoinHandle<Written>>,
    written: Option<Written>,
    started: Instant,
}

impl Recorder {
    /// Creates the file (refused if it exists), writes its header, schemas, channels, the run's
    /// metadata and configuration, and starts taking messages off the services, before the
    /// graph starts (so that nothing of its first cycle is missed).
    pub fn start(o: RecordOptions) -> Result<Recorder> {
        let (mut r, tx) = Recorder::create(o)?;
        match start_drain(&r.options, tx, Tally::default()) {
            Ok(d) => {
                r.drain = Some(d);
                Ok(r)
            }
            Err(e) => {
                r.abandon();
                Err(e)
            }
        }
    }

    /// Ends the writer and removes the file it created: a recording refused before anything
    /// was recorded leaves no headers-only file behind, which a retry would find in its way.
    fn abandon(mut self) {
        let _ = self.stop_drain();
        self.queue = None;
        if let Some(w) = self.writer.take() {
            // The writer ends once every sender of its queue is gone, and closes the file.
            let _ = w.join();
        }
        let _ = std::fs::remove_file(&self.options.path);
    }

    /// Creates the file as [`Recorder::start`] does, but takes no messages off iceoryx2: they
    /// come through the returned queue (`tct experiment --record`, whose stages run in one
    /// process). A full queue makes its sender wait.
    pub fn start_direct(o: RecordOptions) -> Result<(Recorder, SyncSender<Payload>)> {
        let (mut r, tx) = Recorder::create(o)?;
        r.queue = None;
        Ok((r, tx))
    }

    fn create(o: RecordOptions) -> Result<(Recorder, SyncSender<Payload>)> {
        let file = create_new(&o.path)?;
        let opts = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .profile(super::PROFILE)
            .library(format!("tct {}", env!("CARGO_PKG_VERSION")))
            .chunk_size(Some(CHUNK_BYTES));
        let mut w = opts.create(BufWriter::new(file)).with_context(|| format!("writing {}", o.path.display()))?;
        let mut ids = [0u16; CHANNELS.len()];
        for &c in &o.channels {
            let ch = &CHANNELS[c];
            let schema = serde_json::to_vec(&schema(ch))?;
            let sid = w.add_schema(ch.spec.type_name, "jsonschema", &schema)?;
            let meta = BTreeMap::from([
                ("service".to_string(), ch.spec.name.to_string()),
                ("per_cycle".to_string(), ch.per_cycle.to_string()),
                ("every".to_string(), if ch.per_cycle { o.every } else { 1 }.to_string()),
            ]);
            ids[c] = w.add_channel(sid, ch.topic, "json", &meta)?;
        }
        w.write_metadata(&mcap::records::Metadata { name: super::RUN_METADATA.into(), metadata: o.run.clone() })?;
        attach(&mut w, super::CONFIG_ATTACHMENT, "application/toml", o.config_toml.as_bytes())?;
        w.flush()?;
        let (tx, rx) = std::sync::mpsc::sync_channel::<Payload>(QUEUE);
        let writer = std::thread::Builder::new()
            .name("tct-record-write".into())
            .spawn(move || write_all(w, ids, rx))
            .context("starting the recorder's writer thread")?;
        let r = Recorder {
            options: o,
            queue: Some(tx.clone()),
            drain: None,
            tally: Tally::default(),
            writer: Some(writer),
            written: None,
            started: Instant::now(),
        };
        Ok((r, tx))
    }

    /// The options it records with.
    pub fn options(&self) -> &RecordOptions {
        &self.options
    }

    fn stop_drain(&mut self) -> Result<()> {
        if let Some(d) = self.drain.take() {
            d.stop.store(true, Ordering::Release);
            self.tally = d.thread.join().map_err(|_| anyhow::anyhow!("the recorder's thread panicked"))??;
        }
        Ok(())
    }

    /// Stops taking messages (its iceoryx2 node goes): before the prefix is cleaned for a
    /// restart of the whole graph.
    pub fn pause(&mut self) -> Result<()> {
        self.stop_drain()
    }

    /// Takes messages again, with the counts so far (after a restart of the whole graph).
    pub fn resume(&mut self) -> Result<()> {
        if self.drain.is_none()
            && let Some(q) = &self.queue
        {
            self.drain = Some(start_drain(&self.options, q.clone(), self.tally.clone())?);
        }
        Ok(())
    }

    /// Stops taking messages, lets the writer write what it has, and says what the recording
    /// holds (`bytes` is known after [`Recorder::finish`]).
    pub fn stop(&mut self) -> Result<RecordReport> {
        self.stop_drain()?;
        self.queue = None;
        if let Some(w) = self.writer.take() {
            self.written = Some(w.join().map_err(|_| anyhow::anyhow!("the recorder's writer thread panicked"))?);
        }
        let written = self.written.as_ref().context("the recorder was stopped before")?;
        let t = &self.tally;
        let topic = |i: usize| CHANNELS[i].topic.to_string();
        Ok(RecordReport {
            file: self.options.path.clone(),
            bytes: 0,
            topics: self.options.channels.iter().map(|&i| topic(i)).collect(),
            every: self.options.every,
            messages: self.options.channels.iter().map(|&i| (topic(i), written.messages[i])).collect(),
            received: t.received,
            decimated: t.decimated,
            duplicates: t.duplicates,
            cycle_restarts: t.cycle_restarts(),
            missing_cycles: self
                .options
                .channels
                .iter()
                .filter(|&&i| CHANNELS[i].per_cycle)
                .map(|&i| (topic(i), t.missing[i]))
                .collect(),
            dropped_queue_full: t.dropped_full,
            dropped_write_failed: t.dropped_failed + written.dropped_failed,
            json_mb_per_s: written.json_bytes as f64 / 1e6 / self.started.elapsed().as_secs_f64().max(1e-9),
            error: written.error.clone(),
        })
    }

    /// Ends the file: the run's report attached, the recorder's counts as metadata, the summary
    /// (statistics, chunk indexes) and the footer. Returns the file's size.
    pub fn finish(mut self, report: &RecordReport, report_json: &[u8]) -> Result<u64> {
        let path = self.options.path.clone();
        let mut w =
            self.written.as_mut().and_then(|w| w.writer.take()).with_context(|| {
                format!("{}: writing failed earlier, the file ends where it failed", path.display())
            })?;
        attach(&mut w, super::REPORT_ATTACHMENT, "application/json", report_json)?;
        let counts = serde_json::to_value(report)?;
        // Not the file's size, which is known only once it is finished (after this record).
        let metadata = counts
            .as_object()
            .map(|m| m.iter().filter(|(k, _)| *k != "bytes").map(|(k, v)| (k.clone(), v.to_string())).collect())
            .unwrap_or_default();
        w.write_metadata(&mcap::records::Metadata { name: super::RECORD_METADATA.into(), metadata })?;
        w.finish().with_context(|| format!("finishing {}", path.display()))?;
        let mut file = w.into_inner();
        file.flush()?;
        file.get_ref().sync_all().with_context(|| format!("syncing {}", path.display()))?;
        Ok(std::fs::metadata(&path)?.len())
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        let _ = self.stop_drain();
    }
}

/// Attaches `data` as `name`, stamped now.
fn attach(w: &mut McapWriter, name: &str, media_type: &str, data: &[u8]) -> Result<()> {
    let now = now_ns();
    w.attach(&mcap::Attachment {
        log_time: now,
        create_time: now,
        name: name.into(),
        media_type: media_type.into(),
        data: std::borrow::Cow::Borrowed(data),
    })?;
    Ok(())
}

/// Creates `path` for writing; refused if it exists, so that no recording is overwritten.
fn create_new(path: &Path) -> Result<std::fs::File> {
    std::fs::OpenOptions::new().write(true).create_new(true).open(path).map_err(|e| {
        if path.is_dir() {
            anyhow::anyhow!("--record {}: a directory; give the path of a file to create (FILE.mcap)", path.display())
        } else if e.kind() == std::io::ErrorKind::AlreadyExists {
            anyhow::anyhow!("--record {}: the file exists; remove it or choose another name", path.display())
        } else {
            anyhow::anyhow!("--record {}: {e}", path.display())
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use tct_interfaces::msg::{Episode, MotorFrame, ProcessStats, RewardSignal, RobotState, SensorFrame, SpikeCounts};

    fn motor(cycle: u64) -> Payload {
        Payload::Motor(MotorFrame { header: Header { cycle, ..Header::default() }, ..MotorFrame::default() })
    }

    /// Duplicates after a restart are skipped (lockstep), gaps counted, decimation keeps every
    /// Nth cycle and the stop message, and a full queue drops and counts instead of waiting
    /// (wall clock).
    #[test]
    fn the_tally_skips_counts_and_never_blocks() {
        let (tx, rx) = std::sync::mpsc::sync_channel::<Payload>(4);
        let mut t = Tally::default();
        let record = [true; CHANNELS.len()];
        for c in [1, 2, 3, 2, 3, 6] {
            t.take(motor(c), &record, 1, &tx, true);
        }
        assert_eq!((t.duplicates, t.missing[4], t.dropped_full, t.cycle_restarts()), (2, 2, 0, 0));
        let got: Vec<u64> = rx.try_iter().map(|p| p.header().cycle).collect();
        assert_eq!(got, [1, 2, 3, 6]);
        let mut t = Tally::default();
        for c in 1..=10 {
            t.take(motor(c), &record, 4, &tx, false);
        }
        let stop = Episode { stop: 1, ..Episode::default() };
        t.take(
            Payload::Motor(MotorFrame {
                header: Header { cycle: 11, ..Header::default() },
                episode: stop,
                ..MotorFrame::default()
            }),
            &record,
            4,
            &tx,
            false,
        );
        let got: Vec<u64> = rx.try_iter().map(|p| p.header().cycle).collect();
        assert_eq!(got, [1, 5, 9, 11]);
        assert_eq!(t.decimated, 7);
        for c in 12..=20 {
            t.take(motor(c), &record, 1, &tx, false);
        }
        assert_eq!(t.dropped_full, 5);
        assert_eq!(t.progress(0), 0, "only the motor channel came");
    }

    /// On the wall clock a cycle going back is a restarted gateway counting again: its
    /// messages are recorded (not skipped as duplicates), the restart counted once per restart
    /// (each channel sees it), and the gaps counted within each history.
    #[test]
    fn a_wall_clock_restart_is_recorded_and_counted() {
        let (tx, rx) = std::sync::mpsc::sync_channel::<Payload>(64);
        let mut t = Tally::default();
        let record = [true; CHANNELS.len()];
        let state = |cycle| {
            Payload::RobotState(RobotState { header: Header { cycle, ..Header::default() }, ..RobotState::default() })
        };
        for c in [1, 2, 3, 5, 1, 2, 4, 4, 2] {
            t.take(motor(c), &record, 1, &tx, false);
            t.take(state(c), &record, 1, &tx, false);
        }
        assert_eq!(t.duplicates, 0);
        assert_eq!(t.restarts[4], 3, "5 -> 1, 4 -> 4, 4 -> 2");
        assert_eq!(t.cycle_restarts(), 3, "each restart once, though two channels saw it");
        // 4 after 3, 3 after 2: one each.
        assert_eq!(t.missing[4], 2);
        let got: Vec<u64> = rx.try_iter().filter(|p| p.channel() == 4).map(|p| p.header().cycle).collect();
        assert_eq!(got, [1, 2, 3, 5, 1, 2, 4, 4, 2], "every message recorded");
        let report = RecordReport { cycle_restarts: 3, ..RecordReport::default() };
        assert!(report.line().contains("started again 3 time(s)"), "{}", report.line());
        // In lockstep the same cycles are duplicates, skipped.
        let mut t = Tally::default();
        for c in [1, 2, 3, 5, 1, 2, 4] {
            t.take(motor(c), &record, 1, &tx, true);
        }
        assert_eq!((t.duplicates, t.cycle_restarts()), (3, 0));
    }

    fn gateway_stats(cycle: u64) -> Payload {
        Payload::ProcessStats(ProcessStats {
            header: Header { cycle, ..Header::default() },
            process: ProcessKind::RobotGateway as u8,
            ..ProcessStats::default()
        })
    }

    /// A graph resumed from a checkpoint of cycle K (a fresh recorder) starts its progress at
    /// K - 1, what the gateway's statistics say it did last before its first cycle, so that the
    /// gateway, waiting for the recorder's progress to come within its window, starts; the
    /// progress then follows the chain. A fresh run's starts at 0.
    #[test]
    fn the_progress_of_a_resumed_run_starts_at_its_checkpoint() {
        let (tx, _rx) = std::sync::mpsc::sync_channel::<Payload>(1024);
        let record = [true; CHANNELS.len()];
        let mut t = Tally::default();
        let mut start = Start::default();
        assert_eq!(t.progress(start.floor()), 0);
        // Another process's statistics say nothing of the gateway's start.
        let brain = Payload::ProcessStats(ProcessStats {
            header: Header { cycle: 9_000, ..Header::default() },
            process: ProcessKind::TctBrain as u8,
            ..ProcessStats::default()
        });
        start.take(&brain);
        assert_eq!(t.progress(start.floor()), 0);
        let k = 7_501;
        start.take(&gateway_stats(k - 1));
        let at = t.progress(start.floor());
        assert_eq!(at, k - 1);
        assert!(k <= at + LOCKSTEP_WINDOW, "the gateway may start cycle {k}");
        // Its first cycles come, the motor commands behind.
        for c in k..k + 10 {
            let s = Payload::RobotState(RobotState {
                header: Header { cycle: c, ..Header::default() },
                ..RobotState::default()
            });
            start.take(&s);
            t.take(s, &record, 1, &tx, true);
        }
        // Statistics of later cycles do not move the start any more.
        start.take(&gateway_stats(k + 9));
        assert_eq!(t.progress(start.floor()), k - 1);
        for c in k..k + 10 {
            for ch in 1..5 {
                let h = Header { cycle: c, ..Header::default() };
                let p = match ch {
                    1 => Payload::SensorFrame(SensorFrame { header: h, ..SensorFrame::default() }),
                    2 => Payload::Reward(RewardSignal { header: h, ..RewardSignal::default() }),
                    3 => Payload::Spikes(SpikeCounts { header: h, ..SpikeCounts::default() }),
                    _ => motor(c),
                };
                start.take(&p);
                t.take(p, &record, 1, &tx, true);
            }
        }
        assert_eq!(t.progress(start.floor()), k + 9);
        // Statistics that came late (the gateway ran before the recorder saw a message): the
        // start is the cycle before the first message.
        let mut late = Start::default();
        late.take(&motor(40));
        late.take(&gateway_stats(45));
        assert_eq!(late.floor(), 39);
        let mut late = Start::default();
        late.take(&gateway_stats(45));
        late.take(&motor(40));
        assert_eq!(late.floor(), 39);
        // A fresh run: the first cycle is 1.
        let mut fresh = Start::default();
        fresh.take(&gateway_stats(0));
        fresh.take(&motor(1));
        assert_eq!(fresh.floor(), 0);
        // In lockstep the recorder subscribes to the statistics whatever it records.
        assert!(subscribed(&[4], true).contains(&6));
        assert!(!subscribed(&[4], false).contains(&6));
    }

    fn options(path: &Path, prefix: &str) -> RecordOptions {
        RecordOptions {
            path: path.to_path_buf(),
            channels: vec![0, 4],
            every: 1,
            lockstep: true,
            prefix: prefix.into(),
            run: BTreeMap::new(),
            config_toml: String::new(),
        }
    }

    /// A directory given to --record is said to be one; a recorder whose drain cannot start
    /// leaves no file behind.
    #[test]
    fn a_refused_recorder_says_why_and_leaves_no_file() {
        let dir = tempfile::tempdir().expect("tempdir");
        let e = format!("{:#}", Recorder::start(options(dir.path(), "tct_unit_rec_dir_")).err().expect("refused"));
        assert!(e.contains("a directory") && !e.contains("exists"), "{e}");
        let file = dir.path().join("r.mcap");
        // A prefix iceoryx2 refuses: the drain's node fails after the file was created.
        let e = format!("{:#}", Recorder::start(options(&file, "no/such/prefix_")).err().expect("refused"));
        assert!(e.contains("prefix"), "{e}");
        assert!(!file.exists(), "a headers-only file was left behind");
        std::fs::write(&file, "x").expect("write");
        let e = format!("{:#}", Recorder::start(options(&file, "tct_unit_rec_exists_")).err().expect("refused"));
        assert!(e.contains("the file exists"), "{e}");
    }

    /// The recorder's counts in the file say nothing of its size (not known when they are
    /// written); `tct record info` names the size itself.
    #[test]
    fn the_in_file_counts_have_no_size() {
        let dir = tempfile::tempdir().expect("tempdir");
        let file = dir.path().join("r.mcap");
        let (mut r, tx) = Recorder::start_direct(options(&file, "tct_unit_rec_direct_")).expect("recorder");
        for c in 1..=3 {
            tx.send(motor(c)).expect("send");
        }
        drop(tx);
        let counts = r.stop().expect("stop");
        let bytes = r.finish(&counts, b"{}").expect("finish");
        let rec = super::super::read::Recording::open(&file).expect("reads");
        assert_eq!(rec.info.bytes, bytes);
        let m = &rec.info.metadata[super::super::RECORD_METADATA];
        assert!(!m.contains_key("bytes"), "{m:?}");
        assert_eq!(m.get("cycle_restarts").map(String::as_str), Some("0"), "{m:?}");
        assert!(!super::super::read::describe(&rec.info).contains("bytes = "));
    }
}
