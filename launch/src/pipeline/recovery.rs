//! Surviving a crash: where the checkpoints go, what a dead process restarts (the graph, or the
//! process alone), from which checkpoint, how long it waits first, the chaos test's kills, and
//! what the report says about it.
//!
//! Lockstep ([`Mode::Whole`]): the run is deterministic, so a graph restarted from a consistent
//! checkpoint (`tct_runtime::checkpoint`) computes exactly what it would have computed without
//! the crash: the same weights, catches and evaluation table. The recovery restarts every process
//! of the graph from the latest checkpoint that all five wrote whole (the prefix cleaned in
//! between as for a new launch), not only the dead one: the living ones have run past that
//! checkpoint.
//!
//! Wall clock ([`Mode::Alone`]): time does not wait, so nothing rolls back. The dead process
//! restarts alone from its own latest checkpoint into the running graph (its dead node's
//! iceoryx2 resources removed first); the gateway meanwhile counts the missed cycles and holds
//! the robot stopped (the link's safety stop, the simulated robot's own), and the run goes on
//! once the new process answers. A dead gateway leaves the robot to its watchdog; the new one
//! connects again and goes on with the cycle numbers the clock would have reached. In a graph
//! across hosts each host's launcher restarts its own processes so (a lockstep graph across
//! hosts does not restart: its rollback would have to span the hosts).

use super::graph::{CheckedGraph, HostPlan};
use super::options::{GatewayBackend, LaunchOptions, RESTART_DELAY_CAP, RestartPolicy};
use super::process_settings::CheckpointSettings;
use super::supervise::RunFiles;
use super::supervisor::{Running, describe};
use crate::output::{Extent, Progress};
use anyhow::{Context, Result, bail};
use nix::sys::signal::Signal;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitStatus;
use std::time::{Duration, Instant};
use tct_interfaces::CYCLE_S;
use tct_interfaces::msg::ProcessKind;
use tct_runtime::{Clock, checkpoint};

/// The checkpoint directory of a run directory.
pub const CHECKPOINT_DIR: &str = "checkpoints";

/// Complete checkpoints kept on disk (older ones are removed as newer ones complete).
const KEEP: usize = 2;

/// A process that ran this long since its last start restarts after the first delay again (the
/// doubling is for a process that keeps dying).
pub const BACKOFF_RESET: Duration = Duration::from_secs(10);

/// One restart of the graph, in the report.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct RestartEvent {
    /// The process that died.
    pub process: String,
    /// How it ended.
    pub status: String,
    /// Whether the chaos test killed it.
    pub chaos: bool,
    /// When, s since the launch.
    pub wall_s: f64,
    /// The gateway's cycle count in its last statistics before the crash (they come once a
    /// second: in lockstep it may lie up to a second's cycles below `restored_cycle`).
    pub at_cycle: Option<u64>,
    /// What restarted: `graph` (lockstep: every process, from a complete checkpoint) or
    /// `process` (wall clock: the dead one alone, from its own checkpoint).
    pub restarted: String,
    /// The checkpoint it restarted from (`None`: the start of the run).
    pub restored_cycle: Option<u64>,
    /// From the crash to every process ready again, ms (including the restart delay).
    pub recovery_ms: f64,
}

/// What a crash restarts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Lockstep: the whole graph, from its latest complete checkpoint.
    Whole,
    /// Wall clock: the dead process alone, from its own latest checkpoint, into the running
    /// graph.
    Alone,
}

/// What the report says about checkpoints and restarts.
#[derive(Debug, Clone, Serialize, PartialEq, Default)]
pub struct RecoveryReport {
    /// A checkpoint every this many cycles (0: none).
    pub checkpoint_every_cycles: u64,
    /// The cycle of the latest complete checkpoint the launcher saw.
    pub latest_checkpoint: Option<u64>,
    /// Its size, bytes (every process's file).
    pub checkpoint_bytes: Option<u64>,
    /// Why the run cannot restart after a crash, when it cannot.
    pub no_restarts: Option<String>,
    /// Every restart.
    pub restarts: Vec<RestartEvent>,
    /// Wall clock: every stretch of cycles the pipeline did not answer, as the gateway counted
    /// it (a restart's outage, or a stall), at most 1000.
    pub outages: Vec<robot_gateway::result::Outage>,
    /// Outages in all.
    pub outages_total: u64,
}

/// The chaos test's kills (`--chaos SEED --chaos-kills N`): after each start of the graph, once
/// it has completed a checkpoint beyond the one it started from (so every kill comes after
/// progress), a random process dies at a random moment within the next one and a half
/// checkpoint periods (as measured between the last two checkpoints; 400 ms before two were
/// seen): between checkpoints, or while the next one is being written.
#[derive(Debug)]
struct Chaos {
    rng: u64,
    left: u32,
    /// The checkpoint the graph started from: the next kill waits for a newer one.
    after: Option<u64>,
    next: Option<Instant>,
}

impl Chaos {
    /// splitmix64.
    fn next_u64(&mut self) -> u64 {
        self.rng = self.rng.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.rng;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
}

/// The recovery of one launch.
#[derive(Debug)]
pub struct Recoverer {
    /// Where and how the processes write checkpoints, and the one they start from next.
    pub checkpoint: Option<CheckpointSettings>,
    /// Why a crash cannot restart this run (`None`: it can).
    no_restarts: Option<String>,
    /// Each process's policy and budget: the graph's, else the command line's.
    policy: BTreeMap<ProcessKind, (RestartPolicy, u32)>,
    delay: Duration,
    restarts: BTreeMap<ProcessKind, u32>,
    /// Each process's restarts since it last ran [`BACKOFF_RESET`] (the doubling of the delay).
    backoff: BTreeMap<ProcessKind, u32>,
    /// When each process last started.
    up_since: BTreeMap<ProcessKind, Instant>,
    report: RecoveryReport,
    /// The restart under way: its event, and when the process died.
    pending: Option<(RestartEvent, Instant)>,
    chaos: Option<Chaos>,
    /// The victim of the last chaos kill, until its death is seen.
    chaos_victim: Option<ProcessKind>,
    /// What a crash restarts.
    pub mode: Mode,
    /// The processes that write checkpoints (a checkpoint is complete when each wrote its file).
    kinds: Vec<ProcessKind>,
    launched: Instant,
    last_scan: Instant,
    newest: Option<u64>,
    /// When the newest complete checkpoint was seen, and the wall time since the one before.
    newest_seen: Option<Instant>,
    period: Option<Duration>,
    /// The run directory is temporary (no `--run-dir`, e.g. `--no-save`): removed with the run,
    /// checkpoints and all.
    temporary: bool,
    /// Processes whose death ends the run although restarts are on, and why.
    never: BTreeMap<ProcessKind, &'static str>,
    /// The gateway drives a robot (`--gateway hardware`).
    hardware: bool,
}

impl Recoverer {
    /// The recovery of the run `o` of `graph` on this host (`plan`), keeping its checkpoints in
    /// the run directory; for `--resume`, the latest complete checkpoint there is the start.
    pub(super) fn new(
        o: &LaunchOptions,
        graph: &CheckedGraph,
        plan: &HostPlan,
        files: &RunFiles<'_>,
    ) -> Result<Recoverer> {
        let r = &o.recovery;
        let whole_graph_here = ProcessKind::PIPELINE.iter().all(|k| plan.local.contains(k)) && !graph.multi_host();
        let every_process_never = plan
            .nodes
            .iter()
            .filter(|n| ProcessKind::PIPELINE.contains(&n.kind))
            .all(|n| n.decl.restart.unwrap_or(r.restart) == RestartPolicy::Never);
        let no_restarts = if every_process_never {
            Some("--restart never".to_string())
        } else if !whole_graph_here && o.clock == Clock::Lockstep {
            Some("lockstep restarts are for a graph on one host (its rollback would span the hosts)".into())
        } else {
            None
        };
        let mode = if o.clock == Clock::Lockstep { Mode::Whole } else { Mode::Alone };
        // The pipeline's processes on this host (on the wall clock a graph across hosts restarts
        // each host's own).
        let kinds: Vec<ProcessKind> = ProcessKind::PIPELINE.into_iter().filter(|k| plan.local.contains(k)).collect();
        let every_cycles = (r.checkpoint_every_s / CYCLE_S).round() as u64;
        let checkpointing = no_restarts.is_none() && every_cycles > 0;
        if r.resume && (!checkpointing || mode == Mode::Alone) {
            bail!(
                "--resume: this run cannot have checkpoints ({})",
                no_restarts.as_deref().unwrap_or("--checkpoint-every-s 0")
            );
        }
        let dir: PathBuf = files.dir.join(CHECKPOINT_DIR);
        let key = format!(
            "{} load-brain={:?} network={:?} checkpoint-every={every_cycles}",
            files.options, o.load_brain, o.network
        );
        let mut restore = None;
        if r.resume {
            let (latest, refused) = checkpoint::latest_complete(&dir, &kinds, &key);
            for why in &refused {
                eprintln!("warning: {why}; an earlier checkpoint is used");
            }
            match latest {
                Some(c) => {
                    eprintln!("resuming from the checkpoint of cycle {c} ({:.0} simulated s)", (c - 1) as f64 * CYCLE_S)
                }
                None => eprintln!("no complete checkpoint in {}: the run starts from its beginning", dir.display()),
            }
            set_aside(&dir, latest)?;
            restore = latest;
        } else if checkpointing {
            // Another run's checkpoints in a reused --run-dir are not this run's.
            let _ = std::fs::remove_dir_all(&dir);
        }
        let mut never = BTreeMap::new();
        if graph.multi_host() {
            // A restarted bridge waits for the other hosts again and takes whichever half of the
            // graph turns up, a new launch included: the robot would be driven again unattended.
            never.insert(
                ProcessKind::ZenohBridge,
                "in a graph across hosts a restarted bridge could join a new launch of another host to this \
                 run, so the run ends here",
            );
        }
        if o.gateway == GatewayBackend::Hardware && !checkpointing {
            // Without a checkpoint a new gateway starts the hardware run from its beginning and
            // drives the robot for the whole --duration-s again.
            never.insert(
                ProcessKind::RobotGateway,
                "checkpoints are off (--checkpoint-every-s rounds to 0 cycles), so a new gateway would \
                 drive the robot for the whole run again",
            );
        }
        Ok(Recoverer {
            never,
            checkpoint: checkpointing.then_some(CheckpointSettings { dir, every_cycles, key, restore }),
            report: RecoveryReport {
                checkpoint_every_cycles: if checkpointing { every_cycles } else { 0 },
                no_restarts: no_restarts.clone(),
                ..RecoveryReport::default()
            },
            no_restarts,
            policy: plan
                .nodes
                .iter()
                .map(|n| (n.kind, (n.decl.restart.unwrap_or(r.restart), n.decl.max_restarts.unwrap_or(r.max_restarts))))
                .collect(),
            delay: r.restart_delay,
            restarts: BTreeMap::new(),
            backoff: BTreeMap::new(),
            up_since: BTreeMap::new(),
            pending: None,
            chaos: r.chaos.map(|(seed, kills)| Chaos { rng: seed, left: kills, after: restore, next: None }),
            chaos_victim: None,
            mode,
            kinds,
            launched: Instant::now(),
            last_scan: Instant::now(),
            newest: restore,
            newest_seen: None,
            period: None,
            temporary: o.run_dir.is_none(),
            hardware: o.gateway == GatewayBackend::Hardware,
        })
    }

    /// Why the dead `kind` is not restarted although this run restarts it: on the wall clock a
    /// hardware gateway that died after the run began (its statistics counted `at_cycle`
    /// cycles) with no checkpoint of its own on disk (the one it writes after its first cycle
    /// had not landed, as when the disk stalls) would start the run over.
    pub fn starts_over(&self, kind: ProcessKind, at_cycle: Option<u64>) -> Option<String> {
        let ck = self.checkpoint.as_ref()?;
        if self.mode != Mode::Alone || !self.hardware || kind != ProcessKind::RobotGateway {
            return None;
        }
        gateway_starts_over(&ck.dir, &ck.key, at_cycle)
    }

    /// `kind`'s restarts so far and its budget, when its death restarts the graph in this run
    /// (`None`: it never does).
    fn budget(&self, kind: ProcessKind) -> Option<(u32, u32)> {
        let (policy, max) = self.policy.get(&kind).copied()?;
        (self.no_restarts.is_none() && policy != RestartPolicy::Never && !self.never.contains_key(&kind))
            .then(|| (self.restarts.get(&kind).copied().unwrap_or(0), max))
    }

    /// Whether the death of `kind` (a pipeline process, or the bridge, whose restart the graph's
    /// restart includes) restarts the graph (within its budget).
    pub fn may_restart(&self, kind: ProcessKind) -> bool {
        self.budget(kind).is_some_and(|(n, max)| n < max) && !tct_runtime::signals::requested()
    }

    /// Why the death of `kind` does not restart it although restarts are on: its budget is
    /// spent, or this run never restarts it.
    pub fn spent(&self, kind: ProcessKind) -> Option<String> {
        let policy_restarts = self.policy.get(&kind).is_some_and(|(p, _)| *p != RestartPolicy::Never);
        if self.no_restarts.is_none()
            && policy_restarts
            && let Some(why) = self.never.get(&kind)
        {
            return Some(format!("not restarted: {why}"));
        }
        let (n, max) = self.budget(kind).filter(|(n, max)| n >= max)?;
        Some(format!("its restarts are spent ({n} of {max}, --max-restarts)"))
    }

    /// The graph has stopped after `kind` died (`status`) with the gateway at `at_cycle`: picks
    /// the checkpoint to restart from (a damaged one is refused by name and the one before it
    /// used), says what happens, and waits the restart delay (doubling with each restart of the
    /// same process, capped).
    pub fn prepare(&mut self, kind: ProcessKind, status: ExitStatus, at_cycle: Option<u64>, progress: &mut Progress) {
        let died = Instant::now();
        let n = self.restarts.entry(kind).or_insert(0);
        *n += 1;
        let n = *n;
        // Lockstep: the latest checkpoint every process wrote; wall clock: the dead process's
        // own latest (none for the bridge, which keeps no state).
        let kinds: &[ProcessKind] = match self.mode {
            Mode::Whole => &self.kinds,
            Mode::Alone if self.kinds.contains(&kind) => std::slice::from_ref(&kind),
            Mode::Alone => &[],
        };
        let restored = match &mut self.checkpoint {
            Some(ck) if !kinds.is_empty() => {
                let (latest, refused) = checkpoint::latest_complete(&ck.dir, kinds, &ck.key);
                for why in &refused {
                    eprintln!("warning: {why}; an earlier checkpoint is used");
                }
                // The whole graph restarts from `latest`: what lies beyond it is never resumed.
                // (On the wall clock the others run on, writing newer checkpoints of their own.)
                if self.mode == Mode::Whole
                    && let Err(e) = set_aside(&ck.dir, latest)
                {
                    eprintln!("warning: {e:#}");
                }
                ck.restore = latest;
                latest
            }
            Some(ck) => {
                ck.restore = None;
                None
            }
            None => None,
        };
        let chaos = self.chaos_victim.take() == Some(kind);
        let from = match restored {
            Some(c) => format!(" from the checkpoint of cycle {c}"),
            // (The bridge keeps no state.)
            None if kind == ProcessKind::ZenohBridge => String::new(),
            None => " from the start of the run".to_string(),
        };
        let what = match self.mode {
            Mode::Whole => "the graph".to_string(),
            Mode::Alone if kind == ProcessKind::ZenohBridge => "zenoh-bridge alone (the pipeline runs on)".to_string(),
            Mode::Alone if kind == ProcessKind::RobotGateway => {
                "robot-gateway alone (the others run on, the robot stopped by its watchdog)".to_string()
            }
            Mode::Alone => format!("{} alone (the others run on, the robot held stopped)", kind.name()),
        };
        progress.interrupt(&format!(
            "{} {}{}; restarting {what}{from} (restart {n} of {} for {})",
            kind.name(),
            describe(status),
            if chaos { " (chaos test)" } else { "" },
            self.budget(kind).map_or(0, |(_, max)| max),
            kind.name()
        ));
        progress.phase("restarting", Extent::Open);
        let ran = self.up_since.get(&kind).map_or(Duration::MAX, Instant::elapsed);
        let delay = backoff(self.delay, self.backoff.entry(kind).or_insert(0), ran);
        let until = Instant::now() + delay;
        while Instant::now() < until && !tct_runtime::signals::requested() {
            std::thread::sleep(Duration::from_millis(10).min(until - Instant::now()));
        }
        let event = RestartEvent {
            process: kind.name().into(),
            status: describe(status),
            chaos,
            wall_s: self.launched.elapsed().as_secs_f64(),
            at_cycle,
            restarted: match self.mode {
                Mode::Whole => "graph".into(),
                Mode::Alone => "process".into(),
            },
            restored_cycle: restored,
            recovery_ms: 0.0,
        };
        self.pending = Some((event, died));
    }

    /// Every process is ready (at the launch, or after a restart).
    pub fn started(&mut self) {
        let now = Instant::now();
        match (&self.pending, self.mode) {
            (Some((e, _)), Mode::Alone) => {
                if let Some(k) = ProcessKind::from_name(&e.process) {
                    self.up_since.insert(k, now);
                }
            }
            _ => self.up_since = self.policy.keys().map(|&k| (k, now)).collect(),
        }
        if let Some((mut e, died)) = self.pending.take() {
            e.recovery_ms = died.elapsed().as_secs_f64() * 1e3;
            self.report.restarts.push(e);
        }
        let from = self.checkpoint.as_ref().and_then(|c| c.restore);
        // The first checkpoint after a start comes after the start-up, not a period.
        self.newest_seen = None;
        if let Some(c) = &mut self.chaos {
            c.after = from;
            c.next = None;
            if self.mode == Mode::Alone {
                // Nothing rolls back on the wall clock: a kill 1-3 s after each start.
                c.next = Some(Instant::now() + Duration::from_millis(1000 + c.next_u64() % 2000));
            }
        }
    }

    /// Runs every loop of the launcher: notes and prunes checkpoints (every 100 ms), and kills
    /// the chaos test's next victim when it is due (only while the run goes on undisturbed).
    pub fn tick(&mut self, procs: &mut [Running], undisturbed: bool) {
        if let Some(ck) = &self.checkpoint
            && self.last_scan.elapsed() >= Duration::from_millis(100)
        {
            self.last_scan = Instant::now();
            let kinds = &self.kinds;
            if let Some(&c) = checkpoint::cycles(&ck.dir).iter().find(|&&c| checkpoint::present(&ck.dir, c, kinds)) {
                if self.newest.is_none_or(|n| c > n) {
                    let now = Instant::now();
                    self.period = self.newest_seen.map(|t| now - t).or(self.period);
                    self.newest_seen = Some(now);
                    self.newest = Some(c);
                    self.report.latest_checkpoint = Some(c);
                    self.report.checkpoint_bytes = Some(size_of(&checkpoint::cycle_dir(&ck.dir, c)));
                }
                checkpoint::prune(&ck.dir, kinds, KEEP);
            }
        }
        let (newest, mode) = (self.newest, self.mode);
        let window_ms = self.period.map_or(400, |p| (p.as_millis() as u64 * 3 / 2).max(1));
        let Some(chaos) = &mut self.chaos else { return };
        if !undisturbed || chaos.left == 0 {
            return;
        }
        if chaos.next.is_none() && mode == Mode::Whole && newest.is_some_and(|n| chaos.after.is_none_or(|a| n > a)) {
            // Progress since the start: the kill falls at a random moment of the window.
            chaos.next = Some(Instant::now() + Duration::from_millis(chaos.next_u64() % window_ms));
        }
        if chaos.next.is_none_or(|t| Instant::now() < t) {
            return;
        }
        let running: Vec<usize> = (0..procs.len())
            .filter(|&i| procs[i].status.is_none() && ProcessKind::PIPELINE.contains(&procs[i].kind))
            .collect();
        // A process this run never restarts is no victim: its death would end the run.
        let never = &self.never;
        let victims: Vec<usize> = running.iter().copied().filter(|&i| !never.contains_key(&procs[i].kind)).collect();
        if running.len() < self.kinds.len() || victims.is_empty() {
            return;
        }
        let victim = &procs[victims[(chaos.next_u64() % victims.len() as u64) as usize]];
        chaos.left -= 1;
        chaos.next = None;
        chaos.after = newest;
        self.chaos_victim = Some(victim.kind);
        super::supervisor::signal(victim, Signal::SIGKILL);
    }

    /// The run is over: its report; a finished run's checkpoints are removed (nothing can resume
    /// it), as are a wall-clock run's; a lockstep run's that did not finish are kept for
    /// `--resume`.
    pub fn finish(self, finished: bool) -> RecoveryReport {
        if let Some(ck) = &self.checkpoint {
            // (Nothing resumes a wall-clock run.)
            if finished || self.mode == Mode::Alone {
                let _ = std::fs::remove_dir_all(&ck.dir);
            } else if self.mode == Mode::Whole && checkpoint::latest_complete(&ck.dir, &self.kinds, &ck.key).0.is_some()
            {
                if self.temporary {
                    eprintln!(
                        "the run's checkpoints go with its temporary directory (--no-save): give --run-dir DIR to \
                         keep them for `tct launch --resume`"
                    );
                } else {
                    eprintln!(
                        "checkpoints kept in {} (`tct launch --resume RUN_DIR` continues the run)",
                        ck.dir.display()
                    );
                }
            }
        }
        self.report
    }
}

/// Sets the checkpoints newer than `from` aside (refused or incomplete ones, which pruning would
/// otherwise keep over the restarted run's new ones), saying so.
fn set_aside(dir: &Path, from: Option<u64>) -> Result<()> {
    let moved = checkpoint::set_aside_newer(dir, from)
        .with_context(|| format!("setting the unused checkpoints in {} aside", dir.display()))?;
    if !moved.is_empty() {
        eprintln!(
            "{} checkpoint(s) newer than the one used set aside in {}",
            moved.len(),
            dir.join(checkpoint::SET_ASIDE_DIR).display()
        );
    }
    Ok(())
}

/// The wait before a restart of a process that ran `ran` since its last start, after `base`:
/// doubled for each restart in a row (`in_row`, counted here), at most [`RESTART_DELAY_CAP`],
/// and `base` again once the process ran [`BACKOFF_RESET`].
fn backoff(base: Duration, in_row: &mut u32, ran: Duration) -> Duration {
    if ran >= BACKOFF_RESET {
        *in_row = 0;
    }
    let delay = base.saturating_mul(1 << (*in_row).min(16)).min(RESTART_DELAY_CAP);
    *in_row += 1;
    delay
}

/// Why a new gateway would start a run that had begun over: its statistics counted `at_cycle`
/// cycles and `dir` holds no checkpoint of the gateway's under `key`.
fn gateway_starts_over(dir: &Path, key: &str, at_cycle: Option<u64>) -> Option<String> {
    let began = at_cycle.filter(|&c| c > 0)?;
    let (latest, _) = checkpoint::latest_complete(dir, &[ProcessKind::RobotGateway], key);
    latest.is_none().then(|| {
        format!(
            "it died {began} cycles into the run with no checkpoint of its own on disk yet, so a new gateway \
             would drive the robot for the whole run again"
        )
    })
}

/// Bytes of the files in `dir`.
fn size_of(dir: &std::path::Path) -> u64 {
    std::fs::read_dir(dir).into_iter().flatten().flatten().filter_map(|e| e.metadata().ok()).map(|m| m.len()).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_restart_delay_doubles_for_a_process_that_keeps_dying_and_resets_once_it_ran() {
        let (base, short, long) = (Duration::from_millis(200), Duration::from_secs(1), BACKOFF_RESET);
        let mut k = 0;
        let waits: Vec<u128> = (0..7).map(|_| backoff(base, &mut k, short).as_millis()).collect();
        assert_eq!(waits, [200, 400, 800, 1600, 3200, 5000, 5000]);
        assert_eq!(backoff(base, &mut k, long), base);
        assert_eq!(backoff(base, &mut k, short), 2 * base);
        let mut k = 0;
        assert_eq!(backoff(Duration::ZERO, &mut k, short), Duration::ZERO);
    }

    #[test]
    fn a_gateway_that_died_into_the_run_without_a_checkpoint_on_disk_would_start_it_over() {
        let d = tempfile::tempdir().expect("tempdir");
        let key = "options";
        // Before the run began (no statistics yet, or none counting a cycle) it starts from
        // the beginning, as it should.
        assert_eq!(gateway_starts_over(d.path(), key, None), None);
        assert_eq!(gateway_starts_over(d.path(), key, Some(0)), None);
        let why = gateway_starts_over(d.path(), key, Some(62)).expect("refused");
        assert!(why.contains("62 cycles into the run") && why.contains("whole run again"), "{why}");
        // A checkpoint of another process, or of the gateway under another run's options, is
        // not the gateway's.
        let write = |kind: ProcessKind, cycle: u64, key: &str| {
            let path = checkpoint::file(d.path(), cycle, kind);
            std::fs::create_dir_all(path.parent().expect("parent")).expect("mkdir");
            checkpoint::write_file(&path, kind, cycle, key, b"state").expect("write");
        };
        write(ProcessKind::TctBrain, 2, key);
        write(ProcessKind::RobotGateway, 3, "other options");
        assert!(gateway_starts_over(d.path(), key, Some(62)).is_some());
        write(ProcessKind::RobotGateway, 2, key);
        assert_eq!(gateway_starts_over(d.path(), key, Some(62)), None);
    }

    #[test]
    fn the_chaos_generator_is_reproducible_and_spreads() {
        let mut a = Chaos { rng: 7, left: 5, after: None, next: None };
        let mut b = Chaos { rng: 7, left: 5, after: None, next: None };
        let xs: Vec<u64> = (0..100).map(|_| a.next_u64() % 5).collect();
        let ys: Vec<u64> = (0..100).map(|_| b.next_u64() % 5).collect();
        assert_eq!(xs, ys);
        for k in 0..5 {
            assert!(xs.iter().filter(|&&x| x == k).count() >= 8, "{xs:?}");
        }
    }
}
