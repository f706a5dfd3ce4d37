//! Consistent checkpoints of a lockstep graph: every stateful process writes its whole state at
//! the same cycle boundary, and a crashed graph restarts from the latest cycle every process
//! wrote.
//!
//! Checkpoint `C` is each process's state *before* it handles cycle `C` (the gateway's before it
//! starts that cycle, every other process's before it handles that cycle's input). In lockstep
//! only one cycle is in flight, so at that boundary no message is on the way and the states of
//! the five processes fit together: restoring all of them and letting the gateway start cycle
//! `C` again continues the run exactly as if it had never stopped. Checkpoints fall every
//! `--checkpoint-every-cycles` cycles (cycles `N + 1`, `2N + 1`, ...); on the wall clock the
//! gateway also writes its own of cycle 2, so that it restarts into the run's time before the
//! first of those.
//!
//! # Files
//! `DIR/cycle-<C>/<process>.ckpt`, written to a temporary file, fsynced, renamed, and the
//! directory fsynced: a file is either absent or whole (a test stops a write halfway with
//! [`WRITE_PAUSE_ENV`] to kill the process in it). Each file is
//!
//! | bytes | field |
//! |---|---|
//! | 8 | magic `TCTCKPT1` |
//! | 4 | format version, u32 LE |
//! | 1 | process kind |
//! | 3 | zero |
//! | 8 | cycle `C`, u64 LE |
//! | 32 | SHA-256 of the run key (the launcher's hash of the run's options and configuration) |
//! | 8 | payload length, u64 LE |
//! | 32 | SHA-256 of the payload |
//! | n | payload: the process's state, postcard |
//!
//! A checkpoint counts ([`latest_complete`]) only when every process of the graph wrote a file
//! for that cycle that passes [`verify`]: magic, version, process, cycle, run key, length and
//! checksum. A truncated, corrupted or foreign file is refused with a message naming it, and the
//! previous complete checkpoint is used instead, never a mix of cycles.

use anyhow::{Context, Result, bail};
use serde::Serialize;
use serde::de::DeserializeOwned;
use sha2::{Digest, Sha256};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Duration;
use tct_interfaces::msg::ProcessKind;

/// The first bytes of a checkpoint file.
pub const MAGIC: &[u8; 8] = b"TCTCKPT1";
/// The format version this build writes and reads.
pub const VERSION: u32 = 6; // 2: the brain's delay ring in power-of-two slots; 3: the plastic training clock; 4: the dopamine stage's last distance (shaping); 5: the brain's incoming synapses packed in one word; 6: the simulated robot's episode wall time
/// Bytes before the payload.
pub const HEADER_LEN: usize = 8 + 4 + 4 + 8 + 32 + 8 + 32;
/// The extension of a process's checkpoint file.
const EXT: &str = "ckpt";

/// The checkpoint options every process takes (the launcher passes them).
#[derive(Debug, Clone, Default, clap::Args)]
pub struct CheckpointArgs {
    /// Write consistent checkpoints of the lockstep run under this directory.
    #[arg(long, value_name = "DIR")]
    pub checkpoint_dir: Option<PathBuf>,
    /// A checkpoint every this many cycles (0: none).
    #[arg(long, default_value_t = 0)]
    pub checkpoint_every_cycles: u64,
    /// The run's key, which every checkpoint file carries (a checkpoint of another run is
    /// refused).
    #[arg(long, default_value = "")]
    pub checkpoint_key: String,
    /// Start from the checkpoint of this cycle under --checkpoint-dir instead of the beginning.
    #[arg(long, value_name = "CYCLE")]
    pub restore_cycle: Option<u64>,
}

impl CheckpointArgs {
    /// Whether the process writes its state before handling cycle `cycle` (not the cycle it was
    /// restored at: that checkpoint exists).
    pub fn due(&self, cycle: u64) -> bool {
        let n = self.checkpoint_every_cycles;
        self.checkpoint_dir.is_some()
            && n > 0
            && cycle > 1
            && (cycle - 1).is_multiple_of(n)
            && self.restore_cycle != Some(cycle)
    }

    /// The process's writer of checkpoints, with its thread when checkpoints are written
    /// ([`Writer`]: made before the process enters real time).
    pub fn writer(&self, kind: ProcessKind) -> Result<Writer> {
        let thread = self.checkpoint_dir.is_some().then(WriterThread::start).transpose()?;
        Ok(Writer { args: self.clone(), kind, thread, busy: false, stats: CheckpointStats::default() })
    }

    /// `kind`'s state of the checkpoint to restore, with its cycle; `None` when the process
    /// starts from the beginning.
    pub fn restore<T: DeserializeOwned>(&self, kind: ProcessKind) -> Result<Option<(u64, T)>> {
        let Some(cycle) = self.restore_cycle else { return Ok(None) };
        let dir = self.checkpoint_dir.as_deref().context("--restore-cycle needs --checkpoint-dir")?;
        let path = file(dir, cycle, kind);
        let payload = read_file(&path, kind, cycle, &self.checkpoint_key)?;
        let state = postcard::from_bytes(&payload)
            .with_context(|| format!("checkpoint {}: its state does not decode", path.display()))?;
        Ok(Some((cycle, state)))
    }
}

/// Writes a process's checkpoints: the state is copied at the cycle boundary, and encoded,
/// written, fsynced and renamed on a thread of its own while the process goes on, so a
/// checkpoint costs the pipeline the copy, not the disk. One write at a time: the next
/// checkpoint waits for the one before (memory stays bounded), and [`Writer::finish`] waits for
/// the last. A write's error is the process's error at the next checkpoint or at the end.
///
/// The thread is started with the writer (before the process enters real time, which is where
/// every caller makes it), not at each checkpoint: so it runs at the process's normal priority,
/// never above a stage of the pipeline, and no checkpoint pays for creating a thread. Under
/// `--realtime`'s `mlockall` that was the whole of a stage's first checkpoint (its new stack
/// made resident: about 1 ms of each stage's cycle once a run, measured in the README).
#[derive(Debug)]
pub struct Writer {
    args: CheckpointArgs,
    kind: ProcessKind,
    /// The writer thread: its jobs, and their results (a file's size and its time, ms).
    thread: Option<WriterThread>,
    /// A write under way (its result not taken yet).
    busy: bool,
    stats: CheckpointStats,
}

/// A write for the writer thread: encodes, writes and renames one file.
type Job = Box<dyn FnOnce() -> Result<(u64, f64)> + Send>;

#[derive(Debug)]
struct WriterThread {
    jobs: std::sync::mpsc::Sender<Job>,
    results: std::sync::mpsc::Receiver<Result<(u64, f64)>>,
}

impl WriterThread {
    fn start() -> Result<WriterThread> {
        let (jobs, job_rx) = std::sync::mpsc::channel::<Job>();
        let (result_tx, results) = std::sync::mpsc::channel();
        std::thread::Builder::new()
            .name("checkpoint".into())
            .spawn(move || {
                // Ends when the writer is dropped (its sender with it).
                for job in job_rx {
                    if result_tx.send(job()).is_err() {
                        return;
                    }
                }
            })
            .context("starting the checkpoint writer")?;
        Ok(WriterThread { jobs, results })
    }
}

/// What a process's checkpoints cost it (its summary's `checkpoints`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct CheckpointStats {
    /// Checkpoints written.
    pub written: u64,
    /// Size of the last one's file, bytes.
    pub bytes: u64,
    /// Copying the state at the cycle boundary (what the pipeline waits for), ms: the longest.
    pub snapshot_ms_max: f64,
    /// Encoding and writing the file on the writer thread (encode, checksum, write, fsync,
    /// rename), ms: the mean.
    pub write_ms_mean: f64,
    /// The same, the longest.
    pub write_ms_max: f64,
}

impl Writer {
    /// Whether a checkpoint falls before cycle `cycle` ([`CheckpointArgs::due`]).
    pub fn due(&self, cycle: u64) -> bool {
        self.args.due(cycle)
    }

    /// Takes the state `snapshot` returns (a copy of the process's state, taken now, at the
    /// cycle boundary) as this process's checkpoint of `cycle`; encodes and writes it on the
    /// writer thread, so the pipeline waits only for the copy (and for the previous write, when
    /// it is still under way). The copy's time is the summary's `snapshot_ms_max`.
    pub fn write<T: Serialize + Send + 'static>(
        &mut self,
        cycle: u64,
        snapshot: impl FnOnce() -> Result<T>,
    ) -> Result<()> {
        let Some(dir) = self.args.checkpoint_dir.clone() else { return Ok(()) };
        self.wait()?;
        let t0 = std::time::Instant::now();
        let state = snapshot()?;
        let s = &mut self.stats;
        s.snapshot_ms_max = s.snapshot_ms_max.max(t0.elapsed().as_secs_f64() * 1e3);
        let (path, kind, key) = (file(&dir, cycle, self.kind), self.kind, self.args.checkpoint_key.clone());
        let job: Job = Box::new(move || {
            let t0 = std::time::Instant::now();
            let payload = postcard::to_allocvec(&state).context("encoding the checkpoint")?;
            write_file(&path, kind, cycle, &key, &payload)?;
            Ok(((HEADER_LEN + payload.len()) as u64, t0.elapsed().as_secs_f64() * 1e3))
        });
        let thread = self.thread.as_ref().context("the checkpoint writer has no thread")?;
        thread.jobs.send(job).map_err(|_| anyhow::anyhow!("the checkpoint writer is gone"))?;
        self.busy = true;
        Ok(())
    }

    /// Waits for the write under way.
    fn wait(&mut self) -> Result<()> {
        let (true, Some(t)) = (self.busy, &self.thread) else { return Ok(()) };
        self.busy = false;
        let (bytes, ms) = t.results.recv().map_err(|_| anyhow::anyhow!("the checkpoint writer panicked"))??;
        let s = &mut self.stats;
        s.bytes = bytes;
        s.write_ms_mean = (s.write_ms_mean * s.written as f64 + ms) / (s.written + 1) as f64;
        s.write_ms_max = s.write_ms_max.max(ms);
        s.written += 1;
        Ok(())
    }

    /// Waits for the last write; what the checkpoints cost (`None`: none was written).
    pub fn finish(mut self) -> Result<Option<CheckpointStats>> {
        self.wait()?;
        Ok((self.stats.written > 0).then_some(self.stats))
    }
}

/// The directory of checkpoint `cycle`.
pub fn cycle_dir(dir: &Path, cycle: u64) -> PathBuf {
    dir.join(format!("cycle-{cycle:012}"))
}

/// `kind`'s file of checkpoint `cycle`.
pub fn file(dir: &Path, cycle: u64, kind: ProcessKind) -> PathBuf {
    cycle_dir(dir, cycle).join(format!("{}.{EXT}", kind.name()))
}

fn key_hash(key: &str) -> [u8; 32] {
    Sha256::digest(key.as_bytes()).into()
}

/// The bytes of a checkpoint file.
pub fn encode(kind: ProcessKind, cycle: u64, key: &str, payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER_LEN + payload.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.extend_from_slice(&[kind as u8, 0, 0, 0]);
    out.extend_from_slice(&cycle.to_le_bytes());
    out.extend_from_slice(&key_hash(key));
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&Sha256::digest(payload));
    out.extend_from_slice(payload);
    out
}

/// The payload of a checkpoint file's bytes, checked against what it must be: `kind`'s state
/// of `cycle` in the run with key `key`. The error says what is wrong (without the path).
pub fn decode<'a>(bytes: &'a [u8], kind: ProcessKind, cycle: u64, key: &str) -> Result<&'a [u8]> {
    if bytes.len() < HEADER_LEN {
        if !bytes.starts_with(&MAGIC[..bytes.len().min(8)]) {
            bail!("not a checkpoint file");
        }
        bail!("truncated: {} bytes, shorter than the {HEADER_LEN}-byte header", bytes.len());
    }
    let (h, payload) = bytes.split_at(HEADER_LEN);
    let u64_at = |at: usize| u64::from_le_bytes(h[at..at + 8].try_into().unwrap_or_default());
    if &h[..8] != MAGIC {
        bail!("not a checkpoint file");
    }
    let version = u32::from_le_bytes(h[8..12].try_into().unwrap_or_default());
    if version != VERSION {
        bail!("format version {version}, this build reads version {VERSION}");
    }
    let file_kind = h[12];
    if file_kind != kind as u8 {
        let name = ProcessKind::from_u8(file_kind).map_or("an unknown process", |k| k.name());
        bail!("the state of {name}, not of {}", kind.name());
    }
    let file_cycle = u64_at(16);
    if file_cycle != cycle {
        bail!("written at cycle {file_cycle}, not {cycle}");
    }
    if h[24..56] != key_hash(key) {
        bail!("written by another run (its seed, schedule or configuration differ)");
    }
    let len = u64_at(56);
    if payload.len() as u64 != len {
        bail!("truncated or extended: {} payload bytes, the header says {len}", payload.len());
    }
    if h[64..96] != *Sha256::digest(payload) {
        bail!("corrupted: its checksum does not match");
    }
    Ok(payload)
}

/// Writes a checkpoint file atomically: a temporary file beside it, fsync, rename, fsync of the
/// directory. A crash at any point leaves either no file or the whole file.
///
/// A test hook: with [`WRITE_PAUSE_ENV`] (`TCT_TEST_CHECKPOINT_WRITE_PAUSE_MS`) set to `N > 0`,
/// the write stops for `N` ms halfway through the temporary file (its first half written and
/// flushed), so a test can kill the process in the middle of a write. The variable is read at
/// each write; unset (or 0), nothing changes.
pub fn write_file(path: &Path, kind: ProcessKind, cycle: u64, key: &str, payload: &[u8]) -> Result<()> {
    write_file_paused(path, kind, cycle, key, payload, write_pause()?)
}

/// The environment variable of [`write_file`]'s test hook: a pause of this many ms halfway
/// through every checkpoint write.
pub const WRITE_PAUSE_ENV: &str = "TCT_TEST_CHECKPOINT_WRITE_PAUSE_MS";

/// The pause [`WRITE_PAUSE_ENV`] asks for (`None`: unset or 0).
fn write_pause() -> Result<Option<Duration>> {
    let Ok(v) = std::env::var(WRITE_PAUSE_ENV) else { return Ok(None) };
    let ms: u64 =
        v.trim().parse().with_context(|| format!("{WRITE_PAUSE_ENV} must be a whole number of ms, not {v:?}"))?;
    Ok((ms > 0).then(|| Duration::from_millis(ms)))
}

/// [`write_file`], stopping for `pause` (when given) after the first half of the temporary file
/// is written and flushed.
pub fn write_file_paused(
    path: &Path,
    kind: ProcessKind,
    cycle: u64,
    key: &str,
    payload: &[u8],
    pause: Option<Duration>,
) -> Result<()> {
    let dir = path.parent().context("a checkpoint file has a directory")?;
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let tmp = temp_file(dir, kind);
    let bytes = encode(kind, cycle, key, payload);
    let write = || -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        match pause {
            Some(pause) => {
                let (first, rest) = bytes.split_at(bytes.len() / 2);
                f.write_all(first)?;
                f.sync_data()?;
                std::thread::sleep(pause);
                f.write_all(rest)?;
            }
            None => f.write_all(&bytes)?,
        }
        f.sync_all()?;
        std::fs::rename(&tmp, path)?;
        std::fs::File::open(dir)?.sync_all()
    };
    write().with_context(|| format!("writing checkpoint {}", path.display()))
}

/// The temporary file this process writes `kind`'s checkpoint file to in `dir` before renaming it
/// (`.<process>.tmp-<pid>`).
fn temp_file(dir: &Path, kind: ProcessKind) -> PathBuf {
    dir.join(format!(".{}.tmp-{}", kind.name(), std::process::id()))
}

/// The payload of `kind`'s checkpoint file of `cycle` at `path`, verified.
pub fn read_file(path: &Path, kind: ProcessKind, cycle: u64, key: &str) -> Result<Vec<u8>> {
    let bytes = std::fs::read(path).with_context(|| format!("reading checkpoint {}", path.display()))?;
    let payload = decode(&bytes, kind, cycle, key).with_context(|| format!("checkpoint {} refused", path.display()))?;
    Ok(payload.to_vec())
}

/// Checks `kind`'s checkpoint file of `cycle` under `dir` whole.
pub fn verify(dir: &Path, cycle: u64, kind: ProcessKind, key: &str) -> Result<()> {
    read_file(&file(dir, cycle, kind), kind, cycle, key).map(drop)
}

/// The cycles that have a checkpoint directory under `dir`, newest first.
pub fn cycles(dir: &Path) -> Vec<u64> {
    let mut out: Vec<u64> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| e.file_name().to_str()?.strip_prefix("cycle-")?.parse().ok())
        .collect();
    out.sort_unstable_by(|a, b| b.cmp(a));
    out
}

/// Whether every one of `kinds` has written its file of checkpoint `cycle` (present, not
/// checked).
pub fn present(dir: &Path, cycle: u64, kinds: &[ProcessKind]) -> bool {
    kinds.iter().all(|&k| file(dir, cycle, k).is_file())
}

/// The latest checkpoint under `dir` that every one of `kinds` wrote whole, and the reasons the
/// newer ones were refused (each naming its file). Incomplete newer checkpoints (a process had
/// not written its file yet) are passed over without a reason.
pub fn latest_complete(dir: &Path, kinds: &[ProcessKind], key: &str) -> (Option<u64>, Vec<String>) {
    let mut refused = Vec::new();
    for cycle in cycles(dir) {
        if !present(dir, cycle, kinds) {
            continue;
        }
        let problems: Vec<String> =
            kinds.iter().filter_map(|&k| verify(dir, cycle, k, key).err().map(|e| format!("{e:#}"))).collect();
        if problems.is_empty() {
            return (Some(cycle), refused);
        }
        refused.extend(problems);
    }
    (None, refused)
}

/// Where [`set_aside_newer`] puts the checkpoints a restart passed over, under the checkpoint
/// directory ([`cycles`] does not see them there).
pub const SET_ASIDE_DIR: &str = "set-aside";

/// Moves every checkpoint newer than `from` (every one with `None`) into [`SET_ASIDE_DIR`], and
/// returns the cycles it moved. Call it when a whole graph restarts from `from`: the newer ones
/// were refused (damaged) or never completed, and the restarted run writes checkpoints with
/// lower cycle numbers, which [`prune`] would otherwise delete, while they are written, as
/// older than them.
pub fn set_aside_newer(dir: &Path, from: Option<u64>) -> std::io::Result<Vec<u64>> {
    let newer: Vec<u64> = cycles(dir).into_iter().filter(|&c| from.is_none_or(|f| c > f)).collect();
    if newer.is_empty() {
        return Ok(newer);
    }
    let aside = dir.join(SET_ASIDE_DIR);
    std::fs::create_dir_all(&aside)?;
    for &c in &newer {
        let from = cycle_dir(dir, c);
        let Some(name) = from.file_name() else { continue };
        let to = aside.join(name);
        // One set aside before under the same cycle (an earlier restart): the newer copy wins.
        if to.exists() {
            std::fs::remove_dir_all(&to)?;
        }
        std::fs::rename(&from, &to)?;
    }
    Ok(newer)
}

/// Removes every checkpoint older than the `keep` newest complete ones (of `kinds`); returns how
/// many it removed. Newer incomplete ones are being written and stay.
pub fn prune(dir: &Path, kinds: &[ProcessKind], keep: usize) -> usize {
    let all = cycles(dir);
    let complete: Vec<u64> = all.iter().copied().filter(|&c| present(dir, c, kinds)).take(keep).collect();
    let Some(&oldest_kept) = complete.last() else { return 0 };
    if complete.len() < keep {
        return 0;
    }
    all.into_iter().filter(|&c| c < oldest_kept).filter(|&c| std::fs::remove_dir_all(cycle_dir(dir, c)).is_ok()).count()
}

#[cfg(test)]
mod tests {
    use super::*;

    const K: ProcessKind = ProcessKind::Dopamine;

    #[test]
    fn a_checkpoint_reads_back_and_every_damage_is_refused_by_name() {
        let payload = postcard::to_allocvec(&(7u64, vec![1.5f32, f32::MIN_POSITIVE])).expect("test setup");
        let good = encode(K, 101, "run", &payload);
        assert_eq!(decode(&good, K, 101, "run").expect("test setup"), &payload[..]);
        let err =
            |bytes: &[u8], kind, cycle, key| format!("{:#}", decode(bytes, kind, cycle, key).expect_err("refused"));
        assert!(err(&good[..good.len() - 1], K, 101, "run").contains("truncated"));
        assert!(err(&good[..40], K, 101, "run").contains("truncated"));
        let mut flipped = good.clone();
        *flipped.last_mut().expect("test setup") ^= 1;
        assert!(err(&flipped, K, 101, "run").contains("corrupted"));
        assert!(err(b"{\"not\": 1}", K, 101, "run").contains("not a checkpoint"));
        assert!(err(&good, ProcessKind::TctBrain, 101, "run").contains("of dopamine, not of tct-brain"));
        assert!(err(&good, K, 201, "run").contains("at cycle 101"));
        assert!(err(&good, K, 101, "other").contains("another run"));
        // A file of another format version (written by an older or newer build).
        let mut other = good.clone();
        other[8..12].copy_from_slice(&(VERSION + 1).to_le_bytes());
        assert!(err(&other, K, 101, "run").contains(&format!("version {}", VERSION + 1)));
    }

    /// One writer, its thread made with it, writes checkpoint after checkpoint (each waits for
    /// the one before), and a write that fails is the error of the next checkpoint or of the end.
    #[test]
    fn one_writer_thread_writes_every_checkpoint_and_a_failed_write_is_the_next_error() {
        let dir = std::env::temp_dir().join(format!("tct-ckpt-writer-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let args = CheckpointArgs {
            checkpoint_dir: Some(dir.clone()),
            checkpoint_every_cycles: 10,
            checkpoint_key: "run".into(),
            restore_cycle: None,
        };
        let mut w = args.writer(K).expect("a writer");
        for cycle in [11u64, 21, 31] {
            w.write(cycle, || Ok((cycle, vec![0.5f32; 1000]))).expect("a write");
        }
        let stats = w.finish().expect("the last write").expect("written");
        assert_eq!(stats.written, 3);
        for cycle in [11u64, 21, 31] {
            let payload = read_file(&file(&dir, cycle, K), K, cycle, "run").expect("reads back");
            let (c, v): (u64, Vec<f32>) = postcard::from_bytes(&payload).expect("decodes");
            assert_eq!((c, v.len()), (cycle, 1000));
        }
        // The directory of the next checkpoint is a file: its write fails.
        std::fs::write(cycle_dir(&dir, 41), b"not a directory").expect("test setup");
        let mut w = args.writer(K).expect("a writer");
        w.write(41, || Ok(41u64)).expect("handed to the thread");
        let err = format!("{:#}", w.write(51, || Ok(51u64)).expect_err("the failed write"));
        assert!(err.contains("cycle-000000000041"), "{err}");
        assert!(w.finish().is_ok_and(|s| s.is_none()), "nothing more was written");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_paused_write_shows_only_a_half_written_temporary_file_until_it_ends_whole() {
        let dir = std::env::temp_dir().join(format!("tct-ckpt-pause-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let (path, payload) = (file(&dir, 101, K), vec![7u8; 1000]);
        let whole = encode(K, 101, "run", &payload).len() as u64;
        let writer = {
            let (path, payload) = (path.clone(), payload.clone());
            std::thread::spawn(move || {
                write_file_paused(&path, K, 101, "run", &payload, Some(Duration::from_millis(1000)))
            })
        };
        let tmp = temp_file(&cycle_dir(&dir, 101), K);
        let start = std::time::Instant::now();
        while !std::fs::metadata(&tmp).is_ok_and(|m| m.len() > 0) {
            assert!(start.elapsed() < Duration::from_secs(10), "no half-written {}", tmp.display());
            std::thread::sleep(Duration::from_millis(1));
        }
        // In the pause: half of the file in the temporary one, no checkpoint file yet.
        assert_eq!(std::fs::metadata(&tmp).expect("the temporary file").len(), whole / 2);
        assert!(!path.exists(), "{} exists before the write ended", path.display());
        assert_eq!(latest_complete(&dir, &[K], "run").0, None);
        writer.join().expect("the writer").expect("the paused write");
        assert!(!tmp.exists(), "{} left behind", tmp.display());
        assert_eq!(read_file(&path, K, 101, "run").expect("the checkpoint reads back"), payload);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn checkpoints_fall_every_n_cycles_but_not_at_the_restored_one() {
        let mut a = CheckpointArgs {
            checkpoint_dir: Some(PathBuf::from("/nonexistent")),
            checkpoint_every_cycles: 100,
            ..CheckpointArgs::default()
        };
        let due: Vec<u64> = (0..=402).filter(|&c| a.due(c)).collect();
        assert_eq!(due, vec![101, 201, 301, 401]);
        a.restore_cycle = Some(201);
        assert!(!a.due(201) && a.due(301));
        a.checkpoint_every_cycles = 0;
        assert!(!a.due(101));
    }

    #[test]
    fn the_latest_complete_checkpoint_wins_and_a_damaged_one_falls_back_to_the_previous() {
        let dir = std::env::temp_dir().join(format!("tct-ckpt-unit-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let kinds = [ProcessKind::Dopamine, ProcessKind::MotorCommand];
        for cycle in [101, 201, 301] {
            for k in kinds {
                write_file(&file(&dir, cycle, k), k, cycle, "run", &[cycle as u8; 10]).expect("test setup");
            }
        }
        // 401 is being written: one process has not written yet.
        write_file(&file(&dir, 401, K), K, 401, "run", b"x").expect("test setup");
        assert_eq!(latest_complete(&dir, &kinds, "run").0, Some(301));
        // Damage 301: refused by name, 201 is used.
        let victim = file(&dir, 301, ProcessKind::MotorCommand);
        let mut bytes = std::fs::read(&victim).expect("test setup");
        bytes.truncate(bytes.len() - 3);
        std::fs::write(&victim, bytes).expect("test setup");
        let (latest, refused) = latest_complete(&dir, &kinds, "run");
        assert_eq!(latest, Some(201));
        assert_eq!(refused.len(), 1);
        assert!(refused[0].contains(&victim.display().to_string()) && refused[0].contains("truncated"), "{refused:?}");
        // Another run's key: nothing is complete.
        assert_eq!(latest_complete(&dir, &kinds, "other").0, None);
        // Pruning keeps the two newest complete ones (301, damaged, still counts as present) and 401.
        assert_eq!(prune(&dir, &kinds, 2), 1);
        assert_eq!(cycles(&dir), vec![401, 301, 201]);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_restart_sets_the_passed_over_checkpoints_aside_so_pruning_keeps_the_new_ones() {
        let dir = std::env::temp_dir().join(format!("tct-ckpt-aside-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let kinds = [ProcessKind::Dopamine, ProcessKind::MotorCommand];
        let write = |cycle: u64| {
            for k in kinds {
                write_file(&file(&dir, cycle, k), k, cycle, "run", &[cycle as u8; 10]).expect("test setup");
            }
        };
        // Two damaged checkpoints (present, refused) above the one the run restarts from.
        for cycle in [101, 901, 1001] {
            write(cycle);
        }
        for cycle in [901, 1001] {
            std::fs::write(file(&dir, cycle, K), b"garbage").expect("test setup");
        }
        let (latest, refused) = latest_complete(&dir, &kinds, "run");
        assert_eq!((latest, refused.len()), (Some(101), 2));
        // Without setting them aside, the restarted run's first new checkpoints would be pruned.
        assert_eq!(set_aside_newer(&dir, latest).expect("set aside"), vec![1001, 901]);
        assert_eq!(cycles(&dir), vec![101]);
        assert!(cycle_dir(&dir.join(SET_ASIDE_DIR), 1001).is_dir());
        write(201);
        write(301);
        assert_eq!(prune(&dir, &kinds, 2), 1);
        assert_eq!(cycles(&dir), vec![301, 201]);
        // Starting over (nothing usable): every checkpoint goes aside, and again under the same
        // name replaces the copy set aside before.
        write(901);
        assert_eq!(set_aside_newer(&dir, None).expect("set aside"), vec![901, 301, 201]);
        assert!(cycles(&dir).is_empty());
        assert_eq!(cycles(&dir.join(SET_ASIDE_DIR)), vec![1001, 901, 301, 201]);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
