//! Run directories: every `tct experiment` and `tct launch` keeps what it made in one, by
//! default a new `runs/<date>-<time>-seed<S>-<id>/` (its report, its trained brain, its
//! configuration, the processes' summaries), and `tct runs` lists them.

use anyhow::{Context, Result, bail};
use clap::Args;
use serde::{Deserialize, Serialize};
use std::hash::{BuildHasher, Hasher};
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

/// What a run directory says about its run ([`RunDir::INDEX`]).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct RunIndex {
    /// `experiment` or `launch`.
    pub command: String,
    /// The run's seed.
    pub seed: u64,
    /// When it started, UTC (`2026-12-16 17:05:02`).
    pub started: String,
    /// The process that ran it.
    pub pid: u32,
    /// The command line.
    pub args: Vec<String>,
    /// How it ended (`finished`, `degraded`, `failed`, `interrupted`); `None` while it runs or
    /// when it was killed.
    pub outcome: Option<String>,
    /// Its result in one line.
    pub result: Option<String>,
}

/// Where a run keeps its files (`tct experiment`, `tct launch`).
#[derive(Debug, Clone, Args)]
pub struct SaveArgs {
    /// Keep the run's files in this directory (created if missing) instead of a new one under
    /// --runs-dir (even with --no-save).
    #[arg(long, value_name = "DIR")]
    pub run_dir: Option<PathBuf>,
    /// Where new run directories are made.
    #[arg(long, value_name = "DIR", env = "TCT_RUNS_DIR", default_value = "runs")]
    pub runs_dir: PathBuf,
    /// Keep nothing unless --run-dir: no new run directory (--report, --json and --save-brain
    /// are still written).
    #[arg(long, env = "TCT_NO_SAVE", value_parser = clap::builder::FalseyValueParser::new())]
    pub no_save: bool,
    /// The run continues the one in --run-dir (`tct launch --resume`), which may hold a run.
    #[arg(skip)]
    pub resuming: bool,
}

impl SaveArgs {
    /// The run's directory, made now, with its index saying the run started; `None` with
    /// --no-save.
    pub fn create(&self, command: &str, seed: u64) -> Result<Option<RunDir>> {
        if self.no_save && self.run_dir.is_none() {
            return Ok(None);
        }
        self.check_unused()?;
        let (path, made) = match &self.run_dir {
            Some(d) => {
                let existed = d.exists();
                std::fs::create_dir_all(d).with_context(|| format!("creating the run directory {}", d.display()))?;
                (d.clone(), !existed)
            }
            None => (new_dir(&self.runs_dir, seed)?, true),
        };
        let before = if made { Vec::new() } else { entries(&path) };
        let dir = RunDir { path, made, before };
        let index = RunIndex {
            command: command.into(),
            seed,
            started: utc(SystemTime::now()),
            pid: std::process::id(),
            args: std::env::args().collect(),
            outcome: None,
            result: None,
        };
        dir.write_index(&index)?;
        Ok(Some(dir))
    }

    /// A --run-dir that already holds a run (its `run.json`) is refused, unless this run
    /// continues it: the two runs' reports, brains and indexes would be mixed, and what the
    /// directory says of the new run would name the old one's files.
    pub fn check_unused(&self) -> Result<()> {
        let Some(d) = self.run_dir.as_ref().filter(|_| !self.resuming) else { return Ok(()) };
        if !d.join(RunDir::INDEX).exists() {
            // Files by the names a run writes would be replaced or removed (a brain given as
            // --load-brain DIR/brain.tctbrain among them).
            // (And each process's summary, `<process>.json`, and a replay's input.)
            let summaries = tct_interfaces::msg::ProcessKind::ALL.map(|k| format!("{}.json", k.name()));
            let taken: Vec<&str> = [
                RunDir::REPORT,
                RunDir::BRAIN,
                RunDir::PARTIAL_BRAIN,
                RunDir::CONFIG,
                crate::pipeline::recovery::CHECKPOINT_DIR,
                "replay-input.bin",
            ]
            .into_iter()
            .chain(summaries.iter().map(String::as_str))
            .filter(|f| d.join(f).symlink_metadata().is_ok())
            .collect();
            if !taken.is_empty() {
                bail!(
                    "--run-dir {} holds {}, which a run writes there: give a new directory, or move them away",
                    d.display(),
                    taken.join(", ")
                );
            }
            return Ok(());
        }
        let what = match read_index(d) {
            Ok(i) => format!(
                "`tct {}` seed {}, started {}, {}",
                i.command,
                i.seed,
                i.started,
                i.outcome.as_deref().unwrap_or(if pid_alive(i.pid) { "running" } else { "did not end" })
            ),
            Err(e) => format!("{e:#}"),
        };
        let resume = if what.starts_with("`tct launch`") {
            format!(", or continue a lockstep launch with `tct launch --resume {}`", d.display())
        } else {
            String::new()
        };
        bail!(
            "--run-dir {} already holds a run ({what}): this run's files would be mixed with its; give a new \
             directory, or move that one away{resume}",
            d.display()
        )
    }
}

/// A new directory `<date>-<time>-seed<seed>-<id>` under `base` (made if missing), never one
/// that exists.
fn new_dir(base: &Path, seed: u64) -> Result<PathBuf> {
    std::fs::create_dir_all(base).with_context(|| format!("creating the runs directory {}", base.display()))?;
    let stamp = utc(SystemTime::now()).replace(['-', ':'], "").replace(' ', "-");
    for _ in 0..16 {
        let mut h = std::collections::hash_map::RandomState::new().build_hasher();
        h.write_u32(std::process::id());
        let id = h.finish() & 0xff_ffff;
        let path = base.join(format!("{stamp}-seed{seed}-{id:06x}"));
        match std::fs::create_dir(&path) {
            Ok(()) => return Ok(path),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e).with_context(|| format!("creating the run directory {}", path.display())),
        }
    }
    bail!("no new run directory could be made under {}", base.display())
}

/// A run's directory.
#[derive(Debug, Clone)]
pub struct RunDir {
    /// Where it is.
    pub path: PathBuf,
    /// Made for this run (not a --run-dir).
    made: bool,
    /// What a --run-dir held before the run (left alone whatever happens).
    before: Vec<std::ffi::OsString>,
}

/// The names in `dir`.
fn entries(dir: &Path) -> Vec<std::ffi::OsString> {
    std::fs::read_dir(dir).map(|d| d.flatten().map(|e| e.file_name()).collect()).unwrap_or_default()
}

impl RunDir {
    /// The index file of a run directory.
    pub const INDEX: &'static str = "run.json";
    /// The report (`tct experiment --json`, `tct launch --report`).
    pub const REPORT: &'static str = "report.json";
    /// The trained brain.
    pub const BRAIN: &'static str = "brain.tctbrain";
    /// The brain of a run that did not finish.
    pub const PARTIAL_BRAIN: &'static str = "brain.partial.tctbrain";
    /// The configuration, as `--config` reads it.
    pub const CONFIG: &'static str = "config.toml";

    /// `name` in the directory.
    pub fn file(&self, name: &str) -> PathBuf {
        self.path.join(name)
    }

    /// A resumed run keeps the command line it was started with (`tct launch --resume`).
    pub fn keep_args(&self, args: Vec<String>) -> Result<()> {
        let mut index = read_index(&self.path)?;
        index.args = args;
        self.write_index(&index)
    }

    fn write_index(&self, index: &RunIndex) -> Result<()> {
        crate::output::write_json(&self.file(Self::INDEX), index)
    }

    /// Records how the run ended and its result; says where the run is kept (stdout) and what
    /// is in it.
    pub fn finish(&self, outcome: &str, result: &str) -> Result<()> {
        println!("{}", self.close(outcome, result)?);
        Ok(())
    }

    /// [`RunDir::finish`] without the printing: the line it would print.
    pub fn close(&self, outcome: &str, result: &str) -> Result<String> {
        let mut index = read_index(&self.path)?;
        index.outcome = Some(outcome.into());
        index.result = Some(result.into());
        self.write_index(&index)?;
        let kept: Vec<&str> = [Self::REPORT, Self::BRAIN, Self::PARTIAL_BRAIN, Self::CONFIG]
            .into_iter()
            .filter(|f| self.file(f).is_file())
            .collect();
        Ok(format!("run kept in {}/ ({}); `tct runs` lists the runs", self.path.display(), kept.join(", ")))
    }
}

impl RunDir {
    /// The run failed (`why`). If it produced nothing worth keeping (no brain, report or
    /// checkpoint: a mistyped option, a missing file, a process that could not start), what it
    /// wrote goes: a directory made for it, or in a --run-dir what was not there before, so the
    /// directory is as it was. A run that produced something keeps it all, and its index says
    /// it failed and why.
    pub fn abandon(self, why: &anyhow::Error) {
        let checkpoints = self.file(crate::pipeline::recovery::CHECKPOINT_DIR);
        let produced = [Self::BRAIN, Self::PARTIAL_BRAIN, Self::REPORT].iter().any(|f| self.file(f).exists())
            || std::fs::read_dir(&checkpoints).is_ok_and(|mut d| d.next().is_some());
        if !produced {
            if self.made {
                let _ = std::fs::remove_dir_all(&self.path);
            } else {
                for n in entries(&self.path).into_iter().filter(|n| !self.before.contains(n)) {
                    let p = self.path.join(n);
                    let _ = if p.is_dir() { std::fs::remove_dir_all(&p) } else { std::fs::remove_file(&p) };
                }
            }
        } else if let Ok(mut index) = read_index(&self.path) {
            index.outcome = Some("failed".into());
            index.result = Some(format!("{why:#}"));
            let _ = self.write_index(&index);
        }
    }
}

/// The index of the run directory `dir`.
pub fn read_index(dir: &Path) -> Result<RunIndex> {
    let path = dir.join(RunDir::INDEX);
    let text = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{}: not a run index", path.display()))
}

/// `tct runs`: the run directories under `base`, oldest first, as a table.
pub fn list(base: &Path) -> Result<String> {
    use std::fmt::Write;
    let entries = match std::fs::read_dir(base) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Ok(format!("no runs under {} yet\n", base.display()));
        }
        Err(e) => return Err(e).with_context(|| format!("reading {}", base.display())),
    };
    let mut dirs: Vec<PathBuf> = entries.filter_map(|e| e.ok()).map(|e| e.path()).filter(|p| p.is_dir()).collect();
    dirs.sort();
    let mut s = String::new();
    let _ = writeln!(s, "{:<40} {:<10} {:>5} {:<23} result", "run", "command", "seed", "outcome");
    let mut n = 0;
    for d in &dirs {
        let name = d.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        match read_index(d) {
            Ok(i) => {
                // A lockstep launch that stopped short (killed, interrupted, failed) with
                // checkpoints on disk can go on (`tct launch --resume`); a wall-clock one cannot.
                // (A checkpoint directory with nothing in it has nothing to resume from.)
                let resumable = std::fs::read_dir(d.join(crate::pipeline::recovery::CHECKPOINT_DIR))
                    .is_ok_and(|mut e| e.next().is_some())
                    && i.command == "launch"
                    && !on_the_wall_clock(&i.args);
                let outcome = match &i.outcome {
                    Some(o) if resumable && o != "finished" => format!("{o}, resumable"),
                    Some(o) => o.clone(),
                    None if pid_alive(i.pid) => "running".into(),
                    None if resumable => "resumable".into(),
                    None => "did not end".into(),
                };
                let _ = writeln!(
                    s,
                    "{name:<40} {:<10} {:>5} {outcome:<23} {}",
                    i.command,
                    i.seed,
                    i.result.as_deref().unwrap_or("")
                );
                n += 1;
            }
            Err(_) => continue,
        }
    }
    if n == 0 {
        return Ok(format!("no runs under {} yet\n", base.display()));
    }
    let _ = writeln!(s, "{n} runs under {}", base.display());
    Ok(s)
}

/// Whether a process `pid` runs (a run whose index has no outcome is running or was killed).
fn pid_alive(pid: u32) -> bool {
    Path::new(&format!("/proc/{pid}")).exists()
}

/// `t` as `YYYY-MM-DD HH:MM:SS`, UTC.
pub fn utc(t: SystemTime) -> String {
    let secs = t.duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs());
    let (days, rem) = (secs / 86_400, secs % 86_400);
    let (y, m, d) = civil_from_days(days as i64);
    format!("{y:04}-{m:02}-{d:02} {:02}:{:02}:{:02}", rem / 3600, rem / 60 % 60, rem % 60)
}

/// The proleptic Gregorian date of `z` days since 1970-01-01 (H. Hinnant's `civil_from_days`).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let y = yoe + era * 400 + i64::from(m <= 2);
    (y, m, d)
}

/// Whether a kept `tct launch` command line ran on the wall clock.
fn on_the_wall_clock(args: &[String]) -> bool {
    args.windows(2).any(|w| w[0] == "--clock" && w[1] == "wall") || args.iter().any(|a| a == "--clock=wall")
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn a_wall_clock_launch_is_told_from_its_command_line() {
        let args = |a: &[&str]| a.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        assert!(on_the_wall_clock(&args(&["tct", "launch", "--clock", "wall", "--duration-s", "9"])));
        assert!(on_the_wall_clock(&args(&["tct", "launch", "--clock=wall"])));
        assert!(!on_the_wall_clock(&args(&["tct", "launch", "--clock", "lockstep", "--train-s", "60"])));
        assert!(!on_the_wall_clock(&args(&["tct", "launch", "--train-s", "60"])));
    }

    #[test]
    fn a_lockstep_launch_that_stopped_short_with_checkpoints_is_listed_as_resumable() {
        let base = tempfile::tempdir().expect("tempdir");
        let runs = base.path().join("runs");
        let args = SaveArgs { run_dir: None, runs_dir: runs.clone(), no_save: false, resuming: false };
        let index = |cmd: &str, seed: u64, outcome: &str, line: &[&str], checkpoints: bool| {
            let d = args.create(cmd, seed).expect("create").expect("a directory");
            d.keep_args(line.iter().map(|s| s.to_string()).collect()).expect("args");
            let ck = d.file(crate::pipeline::recovery::CHECKPOINT_DIR);
            std::fs::create_dir(&ck).expect("mkdir");
            if checkpoints {
                std::fs::write(ck.join("cycle-00000100.tct-brain.ckpt"), "x").expect("a checkpoint");
            }
            d.finish(outcome, "r").expect("finish");
        };
        index("launch", 1, "interrupted", &["tct", "launch"], true);
        index("launch", 2, "failed", &["tct", "launch", "--train-s", "60"], true);
        index("launch", 3, "interrupted", &["tct", "launch", "--clock", "wall"], true);
        index("launch", 4, "interrupted", &["tct", "launch"], false);
        index("experiment", 5, "interrupted", &["tct", "experiment"], true);
        let table = list(&runs).expect("list");
        let row = |seed: u64| {
            let line = table.lines().find(|l| l.split_whitespace().nth(2) == Some(&seed.to_string()));
            line.unwrap_or_else(|| panic!("seed {seed}: {table}")).to_string()
        };
        assert!(row(1).contains("interrupted, resumable"), "{table}");
        assert!(row(2).contains("failed, resumable"), "{table}");
        for seed in [3, 4, 5] {
            assert!(!row(seed).contains("resumable") && row(seed).contains("interrupted"), "{table}");
        }
    }

    #[test]
    fn utc_dates_are_the_calendars() {
        assert_eq!(utc(UNIX_EPOCH), "1970-01-01 00:00:00");
        // 2000-02-29 (a leap day of a century year) and 2026-12-16 17:05:02.
        assert_eq!(utc(UNIX_EPOCH + Duration::from_secs(951_782_400)), "2000-02-29 00:00:00");
        assert_eq!(utc(UNIX_EPOCH + Duration::from_secs(1_797_440_702)), "2026-12-16 17:05:02");
    }

    #[test]
    fn a_run_directory_is_new_indexed_and_listed() {
        let base = tempfile::tempdir().expect("tempdir");
        let args = SaveArgs { run_dir: None, runs_dir: base.path().join("runs"), no_save: false, resuming: false };
        let a = args.create("experiment", 7).expect("create").expect("a directory");
        let b = args.create("launch", 7).expect("create").expect("a directory");
        assert_ne!(a.path, b.path, "two runs in the same second get two directories");
        let name = a.path.file_name().expect("name").to_string_lossy().into_owned();
        assert!(name.contains("-seed7-"), "{name}");
        a.finish("finished", "83.0 % faster, p 1.6e-4").expect("finish");
        let i = read_index(&a.path).expect("index");
        assert_eq!((i.command.as_str(), i.seed, i.outcome.as_deref()), ("experiment", 7, Some("finished")));
        let table = list(&base.path().join("runs")).expect("list");
        assert!(table.contains("83.0 % faster"), "{table}");
        // b's process (this one) is alive and b has no outcome yet.
        assert!(table.lines().any(|l| l.contains("launch") && l.contains("running")), "{table}");
        assert!(table.contains("2 runs under"), "{table}");
        let c = args.create("experiment", 8).expect("create").expect("a directory");
        let c_path = c.path.clone();
        c.abandon(&anyhow::anyhow!("bad option"));
        assert!(!c_path.exists(), "a run that did not start leaves no directory");
        let none = SaveArgs { no_save: true, ..args };
        assert!(none.create("experiment", 1).expect("create").is_none());
    }

    #[test]
    fn a_run_directory_given_twice_is_refused_unless_the_run_continues() {
        let base = tempfile::tempdir().expect("tempdir");
        let d = base.path().join("mine");
        let args =
            SaveArgs { run_dir: Some(d.clone()), runs_dir: base.path().join("runs"), no_save: false, resuming: false };
        // A directory of other files, or an empty one, is the run's.
        std::fs::create_dir_all(&d).expect("mkdir");
        std::fs::write(d.join("notes.txt"), "mine").expect("write");
        let first = args.create("launch", 3).expect("first").expect("a directory");
        first.finish("interrupted", "stopped").expect("finish");
        let e = format!("{:#}", args.create("experiment", 4).expect_err("a second run in it"));
        assert!(e.contains("already holds a run (`tct launch` seed 3") && e.contains("interrupted"), "{e}");
        assert!(e.contains(&format!("tct launch --resume {}", d.display())), "{e}");
        assert_eq!(read_index(&d).expect("index").outcome.as_deref(), Some("interrupted"), "left as it was");
        // `tct launch --resume` takes it up again.
        SaveArgs { resuming: true, ..args.clone() }.create("launch", 3).expect("resumed").expect("a directory");
        // Even an index that does not parse is not overwritten.
        std::fs::write(d.join(RunDir::INDEX), "{").expect("write");
        assert!(args.create("experiment", 4).is_err());
        assert_eq!(std::fs::read_to_string(d.join(RunDir::INDEX)).expect("read"), "{");
    }

    #[test]
    fn a_run_that_failed_keeps_what_it_produced_and_one_that_never_started_leaves_nothing() {
        let base = tempfile::tempdir().expect("tempdir");
        let d = base.path().join("mine");
        std::fs::create_dir_all(&d).expect("mkdir");
        std::fs::write(d.join("notes.txt"), "mine").expect("write");
        let args =
            SaveArgs { run_dir: Some(d.clone()), runs_dir: base.path().join("runs"), no_save: false, resuming: false };
        let why = anyhow::anyhow!("it went wrong");
        // Refused at its start: the --run-dir is as it was, and can be used again.
        let run = args.create("launch", 1).expect("create").expect("a directory");
        std::fs::write(run.file(RunDir::CONFIG), "x").expect("write");
        std::fs::write(run.file("motor-command.json"), "{}").expect("write");
        std::fs::create_dir(run.file("checkpoints")).expect("mkdir");
        run.abandon(&why);
        assert_eq!(entries(&d), vec![std::ffi::OsString::from("notes.txt")]);
        // Failed late, after it made a brain and checkpoints: all kept, the index says why.
        let run = args.create("launch", 1).expect("the directory is free again").expect("a directory");
        std::fs::write(run.file(RunDir::BRAIN), "brain").expect("write");
        std::fs::create_dir(run.file("checkpoints")).expect("mkdir");
        run.abandon(&why);
        assert!(d.join(RunDir::BRAIN).is_file() && d.join("checkpoints").is_dir() && d.join("notes.txt").is_file());
        let i = read_index(&d).expect("index");
        assert_eq!((i.outcome.as_deref(), i.result.as_deref()), (Some("failed"), Some("it went wrong")));
        // A new run directory that failed late is kept too, and one that never started goes.
        let fresh = SaveArgs { run_dir: None, ..args.clone() };
        let run = fresh.create("experiment", 2).expect("create").expect("a directory");
        let path = run.path.clone();
        std::fs::write(run.file(RunDir::PARTIAL_BRAIN), "b").expect("write");
        run.abandon(&why);
        assert!(path.join(RunDir::PARTIAL_BRAIN).is_file());
        let run = fresh.create("experiment", 3).expect("create").expect("a directory");
        let path = run.path.clone();
        run.abandon(&why);
        assert!(!path.exists());
        // A directory holding a brain (but no run) would have it replaced: refused.
        let other = base.path().join("other");
        std::fs::create_dir_all(&other).expect("mkdir");
        std::fs::write(other.join(RunDir::BRAIN), "mine").expect("write");
        let e = format!(
            "{:#}",
            SaveArgs { run_dir: Some(other.clone()), ..args }.create("launch", 1).expect_err("refused")
        );
        assert!(e.contains("holds brain.tctbrain, which a run writes there"), "{e}");
        assert_eq!(std::fs::read_to_string(other.join(RunDir::BRAIN)).expect("read"), "mine");
    }

    #[test]
    fn no_runs_yet_is_said() {
        let base = tempfile::tempdir().expect("tempdir");
        assert!(list(&base.path().join("absent")).expect("list").starts_with("no runs under"));
    }
}
