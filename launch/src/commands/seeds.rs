//! `tct experiment --seeds LIST [--jobs N]`: several seeds in one process, each a whole
//! experiment on a thread of its own (`--jobs` at a time), each result said as it comes, and at
//! the end the `tct summary` table of them (`tct_experiment::summary::table_of`).
//!
//! A seed's run is exactly `tct experiment --seed S` with the same options (the evaluation's
//! thread count never changes a result), so the table equals one made from separate runs.

use super::experiment::{self as exp, ExperimentArgs, training_done, training_extent};
use crate::output::{self, Extent, JsonOut, Progress};
use crate::runs::{RunDir, SaveArgs};
use anyhow::{Context, Result, bail};
use serde_json::Value;
use std::collections::HashSet;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};
use tct_experiment::config::ExperimentConfig;
use tct_experiment::experiment::{self, Event, ExperimentReport, Interrupted};
use tct_experiment::report;

/// The seeds of `--seeds`, in the order given, each once.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SeedList(pub Vec<u64>);

/// Most seeds one list may name.
const MAX_SEEDS: usize = 10_000;

/// Parses `1-10`, `1,3,5`, `101-105,120`: numbers and inclusive ranges separated by commas.
pub fn parse_list(s: &str) -> Result<SeedList, String> {
    let num =
        |x: &str| x.trim().parse::<u64>().map_err(|_| format!("`{}` is not a seed (a whole number >= 0)", x.trim()));
    let mut seen = HashSet::new();
    let mut seeds = Vec::new();
    for part in s.split(',') {
        let part = part.trim();
        if part.is_empty() {
            return Err(format!("`{s}` has an empty item (a list looks like 1-10 or 1,3,5)"));
        }
        let (lo, hi) = match part.split_once('-') {
            Some((a, b)) => (num(a)?, num(b)?),
            None => (num(part)?, num(part)?),
        };
        if lo > hi {
            return Err(format!("`{part}`: a range goes up ({hi}-{lo})"));
        }
        if hi - lo >= MAX_SEEDS as u64 || seeds.len() + (hi - lo + 1) as usize > MAX_SEEDS {
            return Err(format!("`{s}` names more than {MAX_SEEDS} seeds"));
        }
        for x in lo..=hi {
            if !seen.insert(x) {
                return Err(format!("seed {x} is named twice in `{s}`"));
            }
            seeds.push(x);
        }
    }
    Ok(SeedList(seeds))
}

/// An output path of `what` with `{seed}` in it, checked; `None` if the option is not given.
fn template(path: &Option<PathBuf>, what: &str) -> Result<Option<String>> {
    let Some(p) = path else { return Ok(None) };
    let t = p.to_str().with_context(|| format!("{what} {}: not UTF-8", p.display()))?;
    if !t.contains("{seed}") {
        bail!(
            "{what} {t}: with --seeds the path needs {{seed}}, which each seed replaces (for example out/seed{{seed}}.json)"
        );
    }
    Ok(Some(t.to_string()))
}

fn fill(template: &str, seed: u64) -> PathBuf {
    PathBuf::from(template.replace("{seed}", &seed.to_string()))
}

/// Where each seed's run is kept: its own new directory under --runs-dir, or DIR/seed<S> with
/// --run-dir DIR.
fn save_for(save: &SaveArgs, seed: u64) -> SaveArgs {
    SaveArgs { run_dir: save.run_dir.as_ref().map(|d| d.join(format!("seed{seed}"))), ..save.clone() }
}

/// What every seed's thread reports to: the one progress bar (or line) of all the seeds.
struct Board {
    progress: Progress,
    seeds: Vec<u64>,
    /// Training so far, per seed, in the unit of the bar (simulated s, or catches with
    /// `--until-catches`; the whole training once a seed is past it).
    progress_of: Vec<f64>,
    /// `--until-catches`.
    until: Option<u64>,
    /// `--train-s`.
    train_s: f64,
    /// Simulated training so far, per seed.
    trained_s: Vec<f64>,
    /// What each seed is doing.
    doing: Vec<&'static str>,
    started: Instant,
    done: usize,
}

impl Board {
    /// One seed's whole training in the bar's unit.
    fn whole(&self) -> f64 {
        self.until.map_or(self.train_s, |n| n as f64)
    }

    fn event(&mut self, i: usize, e: &Event<'_>) {
        match e {
            Event::Phase { train_s: Some(_), .. } => self.doing[i] = "training",
            Event::Phase { name, .. } => {
                if self.doing[i] == "training" {
                    self.progress_of[i] = self.whole();
                }
                self.doing[i] = if name.contains("untrained") { "evaluating" } else { "evaluating again" };
            }
            Event::Train(p) => {
                self.progress_of[i] = training_done(p, self.until);
                self.trained_s[i] = p.sim_s;
            }
            Event::Eval { .. } => {}
        }
        self.refresh();
    }

    fn refresh(&mut self) {
        let sim: f64 = self.trained_s.iter().sum();
        let done: f64 = self.progress_of.iter().sum();
        let wall = self.started.elapsed().as_secs_f64();
        let running: Vec<String> = (0..self.seeds.len())
            .filter(|&i| !matches!(self.doing[i], "queued" | "done" | "failed"))
            .map(|i| format!("seed {} {}", self.seeds[i], self.doing[i]))
            .collect();
        let rtf = if wall > 0.0 { sim / wall } else { 0.0 };
        self.progress.update(
            done,
            &format!(
                "{}/{} seeds done, {}; {rtf:.0}x real time in all",
                self.done,
                self.seeds.len(),
                running.join(", ")
            ),
        );
    }

    fn finished(&mut self, i: usize, line: &str, ok: bool) {
        self.progress_of[i] = self.whole();
        self.doing[i] = if ok { "done" } else { "failed" };
        self.done += 1;
        self.progress.say(line);
        self.refresh();
    }
}

fn lock(board: &Mutex<Board>) -> MutexGuard<'_, Board> {
    board.lock().unwrap_or_else(|e| e.into_inner())
}

/// How one seed's run ended.
enum SeedEnd {
    Finished(Box<ExperimentReport>),
    /// Stopped by a signal: what it left, said.
    Interrupted(String),
}

/// Runs `tct experiment --seeds`.
pub fn run(a: &ExperimentArgs, cfg: &ExperimentConfig, seeds: &[u64]) -> Result<ExitCode> {
    let json_t = template(&a.json, "--json")?;
    let brain_t = template(&a.save_brain, "--save-brain")?;
    // Every output checked before hours of training.
    for &s in seeds {
        save_for(&a.save, s).check_unused()?;
        let (json, brain) = (json_t.as_ref().map(|t| fill(t, s)), brain_t.as_ref().map(|t| fill(t, s)));
        output::distinct_io(
            &[("--json", json.as_deref()), ("--save-brain", brain.as_deref())],
            &[
                ("--load-brain", a.load_brain.as_deref()),
                ("--config", a.config.config.as_deref()),
                ("--network", a.network.as_deref()),
            ],
        )?;
        if let Some(t) = &json_t {
            output::check_writable(&fill(t, s), "--json")?;
        }
        if let Some(t) = &brain_t {
            output::check_writable(&fill(t, s), "--save-brain")?;
        }
    }
    if let Some(d) = &a.save.run_dir {
        std::fs::create_dir_all(d).with_context(|| format!("creating the run directory {}", d.display()))?;
    } else if !a.save.no_save {
        let d = &a.save.runs_dir;
        std::fs::create_dir_all(d).with_context(|| format!("creating the runs directory {}", d.display()))?;
    }
    let stop = exp::stop_on_signals()?;
    let cores = crate::cores();
    let jobs = a.jobs.map_or(cores, |j| j as usize).min(seeds.len()).max(1);
    let threads = a.threads.unwrap_or((cores / jobs).max(1));
    if jobs > cores && !a.quiet {
        // The same results, but the seeds take turns on the cores: each slower, none sooner.
        eprintln!(
            "warning: --jobs {jobs} runs more seeds at once than this machine has cores ({cores}): they share them, \
             which makes each slower and the whole no faster"
        );
    }
    let mut progress = Progress::new(a.quiet, Duration::from_secs_f64(a.progress_every_s));
    progress.phase(
        &format!("{} seeds, {jobs} at a time, {threads} evaluation thread(s) each", seeds.len()),
        match training_extent(a.train_s, a.until_catches) {
            Extent::Catches(n) => Extent::Catches(n * seeds.len() as u64),
            _ => Extent::SimS(a.train_s * seeds.len() as f64),
        },
    );
    if a.eval_trials > 0 {
        progress.left_note(" of training (each seed's evaluations follow its training, not counted)");
    }
    let board = Mutex::new(Board {
        progress,
        seeds: seeds.to_vec(),
        progress_of: vec![0.0; seeds.len()],
        trained_s: vec![0.0; seeds.len()],
        until: a.until_catches,
        train_s: a.train_s,
        doing: vec!["queued"; seeds.len()],
        started: Instant::now(),
        done: 0,
    });
    let mut results: Vec<Option<Result<SeedEnd>>> = (0..seeds.len()).map(|_| None).collect();
    let next = AtomicUsize::new(0);
    let common = Common { a, cfg, threads, json_t: json_t.as_deref(), brain_t: brain_t.as_deref(), stop: &stop };
    std::thread::scope(|scope| {
        // Each thread takes the next seed until none is left, and returns what its seeds gave.
        let workers: Vec<_> = (0..jobs)
            .map(|_| {
                scope.spawn(|| {
                    let mut done = Vec::new();
                    loop {
                        // Once stopped, no seed starts.
                        if stop.load(Ordering::Relaxed) {
                            break;
                        }
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        let Some(&seed) = seeds.get(i) else { break };
                        let started = Instant::now();
                        let on = |e: Event<'_>| lock(&board).event(i, &e);
                        // A seed that panics fails alone: the seeds this thread finished stay.
                        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| one(&common, seed, on)))
                            .unwrap_or_else(|p| Err(panicked(p.as_ref())));
                        let took = output::clock(started.elapsed());
                        let line = match &r {
                            Ok((SeedEnd::Finished(rep), kept)) => format!(
                                "seed {seed}: {} ({took}){}",
                                report::headline(rep),
                                kept.as_ref().map(|k| format!("; {k}")).unwrap_or_default()
                            ),
                            Ok((SeedEnd::Interrupted(what), _)) => format!("seed {seed} {what} ({took})"),
                            Err(e) => format!("seed {seed} failed after {took}: {e:#}"),
                        };
                        lock(&board).finished(i, &line, matches!(r, Ok((SeedEnd::Finished(_), _))));
                        done.push((i, r.map(|(end, _)| end)));
                    }
                    done
                })
            })
            .collect();
        for t in workers {
            // A thread that panicked loses only its seeds: they count as not run.
            for (i, r) in t.join().unwrap_or_default() {
                results[i] = Some(r);
            }
        }
    });
    let board = board.into_inner().unwrap_or_else(|e| e.into_inner());
    let mut progress = board.progress;
    if stop.load(Ordering::Relaxed) {
        progress.cut_short();
    }
    progress.finish();
    let wall = board.started.elapsed();
    let mut reports = Vec::new();
    let mut failed = Vec::new();
    let mut stopped = Vec::new();
    let interrupted = stop.load(Ordering::Relaxed);
    for (&seed, r) in seeds.iter().zip(results) {
        match r {
            // As its report.json reads back (an f32 through its shortest decimal), so that it
            // compares equal to the reports of earlier runs read from their files.
            Some(Ok(SeedEnd::Finished(rep))) => {
                reports.push((format!("seed {seed}"), serde_json::from_str(&serde_json::to_string(&rep)?)?))
            }
            Some(Ok(SeedEnd::Interrupted(what))) => stopped.push(format!("seed {seed}: {what}")),
            Some(Err(e)) => failed.push(format!("seed {seed}: {e:#}")),
            None if interrupted => stopped.push(format!("seed {seed}: not started")),
            None => failed.push(format!("seed {seed}: did not run")),
        }
    }
    if !reports.is_empty() {
        let table = tct_experiment::summary::table_of(&reports)?;
        print!("{table}");
        println!("{} seeds in {} wall, {jobs} at a time on {cores} cores", reports.len(), output::clock(wall));
        if let Some(d) = &a.save.run_dir {
            let path = d.join("summary.md");
            let all = with_earlier_seeds(d, seeds, &reports);
            let kept = if all.len() > reports.len() {
                match tct_experiment::summary::check_comparable(&all)
                    .and_then(|()| tct_experiment::summary::table_of(&all))
                {
                    Ok(t) => {
                        eprintln!(
                            "{} holds {} seeds: these {} and {} finished earlier in {}",
                            path.display(),
                            all.len(),
                            reports.len(),
                            all.len() - reports.len(),
                            d.display()
                        );
                        t
                    }
                    Err(e) => {
                        eprintln!(
                            "warning: {} holds this run's seeds only: {} also has seeds of another experiment ({e:#})",
                            path.display(),
                            d.display()
                        );
                        table.clone()
                    }
                }
            } else {
                table.clone()
            };
            std::fs::write(&path, &kept).with_context(|| format!("writing {}", path.display()))?;
        }
    }
    if !failed.is_empty() && !interrupted {
        bail!("{} of {} seeds failed:\n  {}", failed.len(), seeds.len(), failed.join("\n  "));
    }
    if interrupted {
        eprintln!(
            "interrupted: {} of {} seeds finished (their runs are kept as they are){}\n  {}",
            reports.len(),
            seeds.len(),
            if failed.is_empty() { String::new() } else { format!(", {} failed", failed.len()) },
            failed.iter().chain(&stopped).cloned().collect::<Vec<_>>().join("\n  ")
        );
        return Ok(ExitCode::from(exp::INTERRUPTED));
    }
    Ok(ExitCode::SUCCESS)
}

/// The reports of this study directory `dir`: the seeds just run (`reports`, of `seeds`), then
/// those of earlier runs into it (`dir/seed<S>/report.json` of a finished run), in seed order.
fn with_earlier_seeds(dir: &std::path::Path, seeds: &[u64], reports: &[(String, Value)]) -> Vec<(String, Value)> {
    let mut earlier: Vec<(u64, String, Value)> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            let seed: u64 = e.file_name().to_str()?.strip_prefix("seed")?.parse().ok()?;
            if seeds.contains(&seed) {
                return None;
            }
            let index = crate::runs::read_index(&e.path()).ok()?;
            if index.outcome.as_deref() != Some("finished") {
                return None;
            }
            let path = e.path().join(RunDir::REPORT);
            let v: Value = serde_json::from_str(&std::fs::read_to_string(&path).ok()?).ok()?;
            Some((seed, path.display().to_string(), v))
        })
        .collect();
    earlier.sort_by_key(|(s, _, _)| *s);
    reports.iter().cloned().chain(earlier.into_iter().map(|(_, n, v)| (n, v))).collect()
}

/// What every seed's run shares: the options, the `{seed}` paths, the stop flag.
struct Common<'a> {
    a: &'a ExperimentArgs,
    cfg: &'a ExperimentConfig,
    threads: usize,
    json_t: Option<&'a str>,
    brain_t: Option<&'a str>,
    stop: &'a Arc<AtomicBool>,
}

/// One seed's whole experiment and its outputs; how it ended and where its run is kept.
fn one(c: &Common<'_>, seed: u64, on: impl FnMut(Event<'_>)) -> Result<(SeedEnd, Option<String>)> {
    let Common { a, cfg, threads, json_t, brain_t, stop } = *c;
    let json = JsonOut::check(json_t.map(|t| fill(t, seed)), "--json")?;
    let brain = brain_t.map(|t| fill(t, seed));
    let dir = exp::start_dir(&save_for(&a.save, seed), seed, cfg)?;
    let opts = exp::options(a, seed, threads, dir.as_ref(), brain.as_deref(), Some(stop));
    // A panic of the run, or of keeping its results, is its failure: its directory says so
    // (`tct runs`: failed, and why) rather than "did not end" while the other seeds go on.
    let mut abandon = false;
    let ended = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| match experiment::run(cfg, &opts, on) {
        Ok((report, _)) => {
            let kept = exp::keep(&report, dir.as_ref(), &json, brain.as_deref())?;
            Ok((SeedEnd::Finished(Box::new(report)), kept))
        }
        Err(e) if e.is::<Interrupted>() => {
            let i = e.downcast_ref::<Interrupted>().expect("checked");
            let what = exp::keep_interrupted(i, dir.as_ref(), brain.as_deref(), seed, cfg)?;
            Ok((SeedEnd::Interrupted(what.replace('\n', "; ")), None))
        }
        Err(e) => {
            abandon = true;
            Err(e)
        }
    }))
    .unwrap_or_else(|p| {
        abandon = true;
        Err(panicked(p.as_ref()))
    });
    if let (true, Err(e), Some(d)) = (abandon, &ended, dir) {
        d.abandon(e);
    }
    ended
}

/// The error of a seed whose run panicked, with the panic's message.
fn panicked(p: &(dyn std::any::Any + Send)) -> anyhow::Error {
    let why = p
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic".into());
    anyhow::anyhow!("panicked: {why}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panic_becomes_the_seed_s_error_with_its_message() {
        let p = std::panic::catch_unwind(|| panic!("boom {}", 3)).expect_err("panics");
        assert_eq!(panicked(p.as_ref()).to_string(), "panicked: boom 3");
        let p = std::panic::catch_unwind(|| panic!("static")).expect_err("panics");
        assert_eq!(panicked(p.as_ref()).to_string(), "panicked: static");
        let p = std::panic::catch_unwind(|| std::panic::panic_any(7u8)).expect_err("panics");
        assert_eq!(panicked(p.as_ref()).to_string(), "panicked: a panic");
    }

    #[test]
    fn a_training_until_catches_is_counted_in_catches_or_by_its_time_limit() {
        use tct_experiment::training::Progress as P;
        let p = |sim_s, catches| P { sim_s, train_s: 12_000.0, catches, wall_s: 1.0 };
        assert_eq!(training_extent(12_000.0, None), Extent::SimS(12_000.0));
        assert_eq!(training_extent(12_000.0, Some(100)), Extent::Catches(100));
        assert_eq!(training_done(&p(600.0, 30), None), 600.0);
        assert_eq!(training_done(&p(600.0, 30), Some(100)), 30.0);
        // Few catches near the time limit: still the catches there are (the limit ends the
        // training short of them; the bar used to count the time as catches).
        assert_eq!(training_done(&p(9_000.0, 30), Some(100)), 30.0);
        assert_eq!(training_done(&p(12_000.0, 130), Some(100)), 100.0);
    }

    #[test]
    fn lists_of_seeds_parse_in_order_each_once() {
        assert_eq!(parse_list("1-10").expect("range").0, (1..=10).collect::<Vec<_>>());
        assert_eq!(parse_list("3, 1,5-6").expect("mixed").0, vec![3, 1, 5, 6]);
        assert_eq!(parse_list("7").expect("one").0, vec![7]);
        for bad in ["", "1,,2", "5-3", "a", "1-", "-2", "1-3,2", "0-20000"] {
            assert!(parse_list(bad).is_err(), "{bad} accepted");
        }
        assert!(parse_list("5-3").expect_err("reversed").contains("3-5"));
    }

    #[test]
    fn per_seed_paths_need_the_placeholder() {
        let t = template(&Some(PathBuf::from("out/seed{seed}.json")), "--json").expect("template");
        assert_eq!(fill(&t.expect("given"), 12), PathBuf::from("out/seed12.json"));
        let e = template(&Some(PathBuf::from("out.json")), "--json").expect_err("no placeholder").to_string();
        assert!(e.contains("{seed}"), "{e}");
        assert!(template(&None, "--json").expect("none").is_none());
        let save = SaveArgs { run_dir: Some("d".into()), runs_dir: "runs".into(), no_save: false, resuming: false };
        assert_eq!(save_for(&save, 4).run_dir, Some(PathBuf::from("d/seed4")));
    }
}
