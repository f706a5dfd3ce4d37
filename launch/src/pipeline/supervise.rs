//! One run of the graph: check, start, watch, stop, report.

use super::cleanup::{clean_prefix, remove_dead_run_dirs, temp_run_dir};
use super::graph::{CheckedGraph, Graph, HostPlan};
use super::options::GatewayBackend;
use super::options::LaunchOptions;
use super::process_settings::{BridgeSession, ProcessSettings, RunContext, run_options};
use super::recovery::{Mode, Recoverer};
use super::report::{BrainSaveFailure, FailedFields, Finished, LaunchReport, Outcome, RunPart, result_of};
use super::supervisor::{self, Running, describe};
use super::timing::TimingReport;
use crate::live::{LiveOptions, LiveView};
use crate::output::{self, Extent, Progress};
use crate::record::read::Recording;
use crate::record::replay::ReplayReport;
use crate::record::{RecordOptions, RecordReport, Recorder};
use anyhow::{Context, Result, bail};
use nix::sys::signal::Signal;
use robot_gateway::process::GatewayResult;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use tct_experiment::config::ExperimentConfig;
use tct_interfaces::msg::{Phase, ProcessKind, ProcessStats};
use tct_interfaces::services;
use tct_runtime::summary::Summary;
use tct_runtime::{Ipc, ipc, prefix_files};

/// Runs the graph. Returns the report (when the processes got far enough to write one) and
/// how the run ended.
pub fn run(cfg: &ExperimentConfig, o: &LaunchOptions) -> Result<(Option<LaunchReport>, Outcome)> {
    cfg.validate()?;
    let graph = Graph::load(o.graph.as_deref())?;
    let plan = graph.plan(graph.host(o.host.as_deref())?);
    if graph.multi_host() && !o.bridge {
        bail!(
            "graph {} spans hosts: its bridges carry the edges between them, so --no-bridge cannot be used",
            graph.name
        );
    }
    if o.bridge {
        let hosts: Vec<String> = graph.hosts.iter().map(|h| h.name.clone()).collect();
        BridgeSession::of(o, &plan).check(&plan.host.name, &hosts, o.insecure, o.shared_bridge_certificate)?;
    }
    o.check()?;
    for node in &plan.nodes {
        supervisor::binary_of(node)?;
        // The robot's address resolves on the host whose gateway will use it, before anything
        // starts (the gateway used to find a typo once the rest of the graph was up).
        if node.kind == ProcessKind::RobotGateway
            && o.gateway == GatewayBackend::Hardware
            && let Some(robot) = &o.robot
        {
            let addr = robot_gateway::hardware::resolve(robot)?;
            // The key file (readable by its owner only), or a robot on loopback: the link
            // without a key authenticates nothing. (The gateway checks again, on the address
            // it connects to.)
            robot_gateway::hardware::link_key(robot, addr, o.robot_key.as_deref(), o.insecure_robot_link)?;
        }
    }
    prefix_files::check_prefix(&o.prefix).context("--prefix")?;
    let (mut resolved, scheduling) = super::realtime::resolve(o)?;
    // A replay plays the recording's schedule: its lengths, for the progress.
    let replaying = match (&o.replay, o.gateway) {
        (Some(path), GatewayBackend::Replay) => {
            let rec = Recording::open(path).context("--replay")?;
            if let Some(m) = rec.info.metadata.get(crate::record::RUN_METADATA) {
                let num = |k: &str| m.get(k).and_then(|v| v.parse::<f64>().ok());
                resolved.train_s = num("train_s").unwrap_or(resolved.train_s);
                resolved.duration_s = num("duration_s").unwrap_or(resolved.duration_s);
                resolved.eval_trials = num("eval_trials").map_or(resolved.eval_trials, |n| n as usize);
            }
            Some(rec)
        }
        _ => None,
    };
    let o = &resolved;
    // SIGINT/SIGTERM are the launcher's from here on, under iceoryx2's own handler rather than
    // replaced by it later (see `tct_runtime::signals`); the run watches
    // `tct_runtime::signals::requested`.
    tct_runtime::signals::install()?;
    let alive = ipc::alive_nodes(&o.prefix)?;
    if !alive.is_empty() {
        bail!(
            "another graph is running under the iceoryx2 prefix {:?} (nodes: {}); stop it or use --prefix",
            o.prefix,
            alive.join(", ")
        );
    }
    // What a launch that died or was killed left behind. Said even with -q: it means an earlier
    // run did not end cleanly.
    let stale = clean_prefix(&o.prefix)?;
    if stale.any() {
        eprintln!("removed stale iceoryx2 resources under {:?}: {stale}", o.prefix);
    }
    for dir in remove_dead_run_dirs(&o.prefix) {
        eprintln!("removed the run directory of a launcher that died: {}", dir.display());
    }
    let (run_dir, temp) = match &o.run_dir {
        Some(d) => {
            std::fs::create_dir_all(d).with_context(|| format!("creating {}", d.display()))?;
            (d.clone(), false)
        }
        None => {
            // Removed at the end of the run; if the launcher is killed first, by the next launch.
            let d = temp_run_dir(std::process::id(), &o.prefix);
            std::fs::create_dir_all(&d).with_context(|| format!("creating {}", d.display()))?;
            (d, true)
        }
    };
    // A run refused after this point (a recording that exists, a taken port) takes its temporary
    // directory with it too.
    let _temp_dir = RemoveOnDrop(temp.then(|| run_dir.clone()));
    let config_path = run_dir.join("config.toml");
    let config = cfg.to_toml()?;
    std::fs::write(&config_path, &config).with_context(|| format!("writing {}", config_path.display()))?;
    // The brain process always saves into the run directory; the launcher copies it to
    // --save-brain only when the run finished, so a failed or interrupted run never replaces a
    // good brain with a part-trained one unless asked (--save-partial-brain).
    let brain_path = run_dir.join("brain.tctbrain");
    let _ = std::fs::remove_file(&brain_path);
    let _awake = if o.keep_cores_awake { Some(super::realtime::KeepAwake::start()?) } else { None };
    // A replay: the recording's robot states, for the gateway, in the run directory.
    let replayed = match replaying {
        Some(rec) => {
            let path = &rec.path;
            if graph.multi_host() {
                bail!("--gateway replay replays into a graph on one host; {} spans hosts", graph.name);
            }
            let input = crate::record::replay::input(&rec)?;
            if let Some(seed) = rec.info.metadata.get(crate::record::RUN_METADATA).and_then(|m| m.get("seed"))
                && *seed != o.seed.to_string()
            {
                eprintln!(
                    "warning: {} was recorded with --seed {seed}, this replay runs --seed {}: another brain, \
                     so other motor commands",
                    path.display(),
                    o.seed
                );
            }
            if rec.attachment(crate::record::CONFIG_ATTACHMENT)?.is_some_and(|c| c != config.as_bytes()) {
                eprintln!(
                    "warning: {} was recorded with another configuration than this replay's (its config.toml is \
                     attached: `tct record info` names it); the brain may answer otherwise",
                    path.display()
                );
            }
            let file = run_dir.join("replay-input.bin");
            std::fs::write(&file, postcard::to_allocvec(&input)?)
                .with_context(|| format!("writing {}", file.display()))?;
            Some((rec, file))
        }
        None => None,
    };
    let files = RunFiles {
        dir: &run_dir,
        config: &config_path,
        brain: &brain_path,
        options: run_options(o, &config),
        replay_input: replayed.as_ref().map(|(_, f)| f.clone()),
    };
    // The live view first: a refused one leaves no recording file behind.
    let live = match o.foxglove {
        Some(addr) => {
            if graph.multi_host() {
                bail!("--foxglove serves a graph on one host; {} spans hosts", graph.name);
            }
            let view = LiveView::start(LiveOptions {
                addr,
                prefix: o.prefix.clone(),
                lockstep: o.clock == tct_runtime::Clock::Lockstep,
                name: format!("tct {} ({})", graph.name, env!("CARGO_PKG_VERSION")),
                metadata: live_metadata(o, &graph),
            })?;
            if !o.quiet {
                eprintln!(
                    "live view on ws://{} (Foxglove: Open connection, Foxglove WebSocket; read-only)",
                    view.addr()
                );
            }
            Some(view)
        }
        None => None,
    };
    let recorder = match &o.record {
        Some(r) => {
            if graph.multi_host() {
                bail!("--record records a graph on one host; {} spans hosts", graph.name);
            }
            Some(Recorder::start(RecordOptions {
                path: r.path.clone(),
                channels: r.channels.clone(),
                every: r.every,
                lockstep: o.clock == tct_runtime::Clock::Lockstep,
                prefix: o.prefix.clone(),
                run: run_metadata(o, &graph, &files.options),
                config_toml: config.clone(),
            })?)
        }
        None => None,
    };
    let mut observers = Observers { recorder, live };
    let mut result = supervise(cfg, o, &graph, &plan, &files, &mut observers);
    // The recorder's and the live view's nodes go before the prefix is cleaned; the recording
    // ends once the report is complete, below.
    let recorded = observers.recorder.as_mut().map(Recorder::stop);
    let served = observers.live.as_mut().map(LiveView::stop);
    if let (Ok((report, outcome)), Some(dest)) = (&mut result, &o.save_brain)
        && plan.local.contains(&ProcessKind::TctBrain)
    {
        let saved = keep_brain(&brain_path, dest, *outcome, o.save_partial_brain);
        if let Some(r) = report
            && let RunPart::Host(h) = &mut r.run
            && !matches!(saved, Ok(true))
        {
            h.brain_file = None;
        }
        match (saved, report) {
            (Err(e), Some(r)) => {
                // The run is done and its report stands: the brain stays where the launcher can
                // keep it (the run directory, or beside the temporary one, which goes), the
                // report says where, and the launch exits non-zero.
                let kept = if temp { unsaved_brain(&brain_path) } else { Some(brain_path.clone()) };
                let e = format!("{e:#}");
                eprintln!(
                    "error: {e}; {}",
                    match &kept {
                        Some(p) => format!("the brain is kept in {}", p.display()),
                        None => "the brain could not be kept anywhere".into(),
                    }
                );
                r.brain_save = Some(BrainSaveFailure { error: e, kept });
            }
            (Err(e), None) => result = Err(e),
            (Ok(_), _) => {}
        }
    }
    let cleaned = clean_prefix(&o.prefix);
    if temp {
        let _ = std::fs::remove_dir_all(&run_dir);
    }
    if let Ok((Some(r), _)) = &mut result {
        r.scheduling = scheduling;
        if let (Some(rp), Some((rec, _))) = (&mut r.replay, &replayed) {
            let weights = r.run.weights_sha256().map(str::to_string);
            rp.against(rec, weights.as_deref())?;
        }
    }
    // A live view that failed has cost its clients only: the run's report and recording stay.
    match served {
        Some(Ok(served)) => {
            if let Ok((Some(r), _)) = &mut result {
                r.live = Some(served);
            }
        }
        Some(Err(e)) => eprintln!("warning: the live view failed: {e:#}"),
        None => {}
    }
    // A recording that failed (the disk full) costs the recording only: the run's report stands
    // and says so (`record.error`), and the launch exits non-zero.
    if let (Some(rec), Some(counts)) = (observers.recorder.take(), recorded) {
        match counts {
            Err(e) => {
                let file = o.record.as_ref().map(|r| r.path.display().to_string()).unwrap_or_default();
                eprintln!("warning: the recording {file} failed: {e:#}");
                if let Ok((Some(r), _)) = &mut result {
                    r.record_error = Some(format!("{e:#}"));
                }
            }
            Ok(counts) => {
                if let Some(e) = &counts.error {
                    eprintln!("warning: the recording {} failed: {e}", counts.file.display());
                }
                let report = result.as_ref().ok().and_then(|(r, _)| r.as_ref());
                let json = serde_json::to_vec_pretty(&report)?;
                let file = counts.file.clone();
                let (bytes, error) = match rec.finish(&counts, &json) {
                    Ok(bytes) => (bytes, counts.error.clone()),
                    Err(e) => {
                        eprintln!("warning: the recording {} could not be finished: {e:#}", file.display());
                        let bytes = std::fs::metadata(&file).map(|m| m.len()).unwrap_or(0);
                        (bytes, Some(counts.error.clone().unwrap_or_else(|| format!("{e:#}"))))
                    }
                };
                if let Ok((Some(r), _)) = &mut result {
                    r.record_error = error.clone();
                    r.record = Some(RecordReport { bytes, error, ..counts });
                }
            }
        }
    }
    let (report, outcome) = result?;
    cleaned?;
    Ok((report, outcome))
}

/// What the live view's server info says of the run.
fn live_metadata(o: &LaunchOptions, graph: &CheckedGraph) -> BTreeMap<String, String> {
    BTreeMap::from([
        ("graph".to_string(), graph.name.clone()),
        ("clock".to_string(), o.clock.name().to_string()),
        ("gateway".to_string(), o.gateway.name().to_string()),
        ("seed".to_string(), o.seed.to_string()),
        ("prefix".to_string(), o.prefix.clone()),
    ])
}

/// The launcher's own subscribers of the graph's services: the recorder (`--record`) and the
/// live view (`--foxglove`). Both stop around a restart of the whole graph, whose prefix is
/// cleaned, and start again after.
struct Observers {
    recorder: Option<Recorder>,
    live: Option<LiveView>,
}

impl Observers {
    fn pause(&mut self) -> Result<()> {
        if let Some(r) = &mut self.recorder {
            r.pause()?;
        }
        if let Some(l) = &mut self.live {
            l.pause()?;
        }
        Ok(())
    }

    fn resume(&mut self) -> Result<()> {
        if let Some(r) = &mut self.recorder {
            r.resume()?;
        }
        if let Some(l) = &mut self.live {
            l.resume()?;
        }
        Ok(())
    }
}

/// What the recording's `tct.run` metadata says of the run.
fn run_metadata(o: &LaunchOptions, graph: &CheckedGraph, run_options: &str) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    let mut put = |k: &str, v: String| {
        m.insert(k.to_string(), v);
    };
    put("command", std::env::args().collect::<Vec<_>>().join(" "));
    put("version", env!("CARGO_PKG_VERSION").into());
    put("graph", graph.name.clone());
    put("clock", o.clock.name().into());
    put("gateway", o.gateway.name().into());
    put("seed", o.seed.to_string());
    put("train_s", o.train_s.to_string());
    put("eval_trials", o.eval_trials.to_string());
    put("duration_s", o.duration_s.to_string());
    put("load_brain", o.load_brain.as_ref().map(|p| p.display().to_string()).unwrap_or_default());
    put("prefix", o.prefix.clone());
    put("run_options", run_options.into());
    put("started_unix_ns", tct_interfaces::msg::now_ns().to_string());
    if let Some(r) = &o.record {
        put("record_every", r.every.to_string());
    }
    m
}

/// Copies the brain the brain process saved to `dest` (via a temporary file and a rename, so
/// `dest` is either the old file or the whole new one) when the run finished, or when `partial`
/// asks for it; says what it did. Returns whether it copied.
fn keep_brain(saved: &Path, dest: &Path, outcome: Outcome, partial: bool) -> Result<bool> {
    let done = matches!(outcome, Outcome::Finished | Outcome::Degraded);
    // A brain process stopped by a signal saved its brain as `brain.partial.tctbrain`.
    let stopped = tct_brain::process::partial_path(saved);
    let saved = if !done && !saved.is_file() && stopped.is_file() { stopped.as_path() } else { saved };
    if !saved.is_file() {
        eprintln!("no brain saved to {}: the brain process wrote none", dest.display());
        return Ok(false);
    }
    if !done && !partial {
        eprintln!(
            "the brain was not saved to {}: the run did not finish (--save-partial-brain keeps a part-trained brain)",
            dest.display()
        );
        return Ok(false);
    }
    output::copy_file(saved, dest).context("saving the brain (--save-brain)")?;
    if !done {
        eprintln!("saved the part-trained brain to {} (--save-partial-brain)", dest.display());
    }
    Ok(true)
}

/// Moves the brain a run saved into its temporary directory, which is removed at the end of
/// the run, to `tct-unsaved-brain-<pid>.tctbrain` beside it (a rename: no space needed); `None`
/// when that fails too.
fn unsaved_brain(saved: &Path) -> Option<PathBuf> {
    let dest = saved.parent()?.parent()?.join(format!("tct-unsaved-brain-{}.tctbrain", std::process::id()));
    std::fs::rename(saved, &dest).ok().map(|()| dest)
}

/// Where a launch keeps its files, and the run options every host of the graph must share.
pub(super) struct RunFiles<'a> {
    /// The run directory.
    pub dir: &'a Path,
    /// The configuration the processes read.
    pub config: &'a Path,
    /// Where the brain process saves the brain.
    pub brain: &'a Path,
    /// The run options ([`run_options`]).
    pub options: String,
    /// The replay backend's input (`--gateway replay`).
    pub replay_input: Option<std::path::PathBuf>,
}

fn supervise(
    cfg: &ExperimentConfig,
    o: &LaunchOptions,
    graph: &CheckedGraph,
    plan: &HostPlan,
    files: &RunFiles<'_>,
    observers: &mut Observers,
) -> Result<(Option<LaunchReport>, Outcome)> {
    let start = Instant::now();
    // Set by the handlers `run` installed.
    let stop = tct_runtime::signals::requested;
    let mut listener = Listener::new(&o.prefix)?;
    let mut progress = Progress::new(o.quiet, o.progress_every);
    let mut rec = Recoverer::new(o, graph, plan, files)?;
    // What every start of the graph tells the processes, but for the checkpoint to start from.
    let context = RunContext {
        options: o,
        graph,
        plan,
        config: files.config,
        brain: files.brain,
        run_options: &files.options,
        checkpoint: None,
        replay_input: files.replay_input.as_deref(),
    };
    let ck = rec.checkpoint.clone();
    let first = RunContext { checkpoint: ck.as_ref(), ..context };
    let mut procs = match start_graph(o, plan, &first, files.dir, &mut progress) {
        Ok(Some(p)) => p,
        Ok(None) => {
            progress.finish();
            return Ok((None, Outcome::Interrupted));
        }
        Err(e) => {
            progress.finish();
            return Err(e);
        }
    };
    rec.started();
    let mut outcome = Outcome::Finished;
    let mut failure: Option<String> = None;
    let mut last_phase = u8::MAX;
    let mut aux_stopped = false;
    let mut remote: BTreeMap<String, tct_interfaces::wire::Status> = BTreeMap::new();
    // When each local pipeline process last showed a sign of life (its statistics, every
    // second even when idle): a process that stops publishing while it runs is stalled. A
    // process is watched from its first statistics on: before them it may rightly wait (the
    // gateway of a graph across hosts waits for the other hosts before its first cycle).
    let mut seen: BTreeMap<ProcessKind, Instant> = BTreeMap::new();
    let mut last_gateway: Option<ProcessStats> = None;
    let mut stopping_since: Option<Instant> = None;
    while procs.iter().any(|p| p.status.is_none()) {
        // The bridge serves the pipeline: once the five are gone, it is told to stop too.
        if !aux_stopped && procs.iter().filter(|p| ProcessKind::PIPELINE.contains(&p.kind)).all(|p| p.status.is_some())
        {
            aux_stopped = true;
            for p in procs.iter().filter(|p| p.status.is_none()) {
                supervisor::signal(p, Signal::SIGINT);
            }
        }
        if stop() && outcome == Outcome::Finished {
            outcome = Outcome::Interrupted;
            progress.phase("stopping", Extent::Open);
            stop_graph(&mut procs, &mut stopping_since);
        }
        // Every process of this tick that died and may be restarted: on the wall clock each is
        // restarted; in lockstep the first restarts the whole graph (the others usually died of it).
        let mut crashed = Vec::new();
        for (kind, status) in supervisor::reap(&mut procs)? {
            // Auxiliary processes (the bridge) are stopped by the launcher itself once the
            // pipeline is done, so for them a clean exit is enough.
            let finished_ok = status.success()
                && (!ProcessKind::PIPELINE.contains(&kind)
                    || Summary::read(&procs[procs.iter().position(|p| p.kind == kind).unwrap_or(0)].summary)
                        .is_ok_and(|s| s.ended == "finished"));
            if !finished_ok
                && !aux_stopped
                && outcome == Outcome::Finished
                && failure.is_none()
                && stopping_since.is_none()
                && (crashed.is_empty() || rec.mode == Mode::Alone)
                && rec.may_restart(kind)
            {
                crashed.push((kind, status));
            } else if !finished_ok
                && outcome != Outcome::Interrupted
                && failure.is_none()
                && (crashed.is_empty() || rec.mode == Mode::Alone)
            {
                let mut why = format!("{} stopped unexpectedly ({})", kind.name(), describe(status));
                if let Some(spent) = rec.spent(kind) {
                    why = format!("{why}; {spent}");
                }
                // A process that gives up waiting for its input is seldom the culprit: name the
                // one that went quiet first.
                if let Some(stalled) = stalled(&procs, &seen, STALL_HINT, Some(kind)) {
                    why = format!("{stalled}; then {why}");
                }
                failure = Some(why);
                outcome = Outcome::Failed;
                stop_graph(&mut procs, &mut stopping_since);
            }
        }
        if !crashed.is_empty() && rec.mode == Mode::Alone {
            // Wall clock: each dead process alone, into the running graph, once its dead node's
            // resources are gone; the gateway holds the robot stopped meanwhile.
            for (kind, status) in crashed {
                if failure.is_some() || outcome == Outcome::Interrupted {
                    break;
                }
                let gateway_cycle = last_gateway.as_ref().map(|g| g.cycles);
                // What the dead process started goes with it (a graph `binary` script's child).
                if let Some(dead) = procs.iter().find(|p| p.kind == kind) {
                    supervisor::signal(dead, Signal::SIGKILL);
                }
                if let Some(why) = rec.starts_over(kind, gateway_cycle) {
                    failure = Some(format!(
                        "{} stopped unexpectedly ({}); not restarted: {why}",
                        kind.name(),
                        describe(status)
                    ));
                    outcome = Outcome::Failed;
                    stop_graph(&mut procs, &mut stopping_since);
                    break;
                }
                rec.prepare(kind, status, gateway_cycle, &mut progress);
                let ck = rec.checkpoint.clone();
                let again = RunContext { checkpoint: ck.as_ref(), ..context };
                match restart_one(o, plan, &again, kind, files.dir) {
                    Ok(Some(p)) => {
                        if let Some(slot) = procs.iter_mut().find(|p| p.kind == kind) {
                            *slot = p;
                        }
                        rec.started();
                        seen.remove(&kind);
                        last_phase = u8::MAX;
                    }
                    Ok(None) => {
                        outcome = Outcome::Interrupted;
                        stop_graph(&mut procs, &mut stopping_since);
                    }
                    Err(e) => {
                        failure = Some(format!("{} stopped unexpectedly ({}); {e:#}", kind.name(), describe(status)));
                        outcome = Outcome::Failed;
                        stop_graph(&mut procs, &mut stopping_since);
                    }
                }
            }
            continue;
        }
        if let Some(&(kind, status)) = crashed.first() {
            // Back to the latest complete checkpoint: everything stops, the prefix is cleaned as
            // for a new launch, and every process starts again from that checkpoint.
            let gateway_cycle = last_gateway.as_ref().map(|g| g.cycles);
            drop(listener);
            observers.pause()?;
            // Every group, the dead process's too: what it started goes with it.
            for p in &procs {
                supervisor::signal(p, Signal::SIGKILL);
            }
            for p in procs.iter_mut().filter(|p| p.status.is_none()) {
                p.status = Some(p.child.wait()?);
            }
            clean_prefix(&o.prefix)?;
            rec.prepare(kind, status, gateway_cycle, &mut progress);
            listener = Listener::new(&o.prefix)?;
            observers.resume()?;
            let ck = rec.checkpoint.clone();
            let again = RunContext { checkpoint: ck.as_ref(), ..context };
            procs = match start_graph(o, plan, &again, files.dir, &mut progress)? {
                Some(p) => p,
                None => {
                    progress.finish();
                    return Ok((None, Outcome::Interrupted));
                }
            };
            rec.started();
            seen.clear();
            last_phase = u8::MAX;
            continue;
        }
        rec.tick(&mut procs, outcome == Outcome::Finished && failure.is_none() && stopping_since.is_none());
        while let Some(s) = listener.stats.try_recv()? {
            let Some(kind) = ProcessKind::from_u8(s.process) else { continue };
            if !plan.local.contains(&kind) {
                let st = tct_interfaces::wire::Status::of(&s);
                remote.insert(st.process.clone(), st);
            } else if ProcessKind::PIPELINE.contains(&kind) {
                seen.insert(kind, Instant::now());
            }
            if kind == ProcessKind::RobotGateway
                && let Some(phase) = Phase::from_u8(s.phase)
            {
                if s.phase != last_phase {
                    last_phase = s.phase;
                    progress.phase(phase_label(phase), phase_extent(phase, o));
                }
                let rtf = s.sim_s / start.elapsed().as_secs_f64().max(1e-9);
                let late = match s.cycle_misses {
                    0 => String::new(),
                    n => format!(", {n} cycles over 16 ms"),
                };
                progress.update(s.phase_sim_s, &format!("{} catches, {rtf:.0}x real time{late}", s.phase_catches));
            }
            if kind == ProcessKind::RobotGateway {
                last_gateway = Some(s);
            }
        }
        if o.stall_timeout_s > 0.0
            && failure.is_none()
            && outcome == Outcome::Finished
            && let Some(why) = stalled(&procs, &seen, Duration::from_secs_f64(o.stall_timeout_s), None)
        {
            failure = Some(why);
            outcome = Outcome::Failed;
            stop_graph(&mut procs, &mut stopping_since);
        }
        // A process that does not stop within the grace period (stopped, hung) is killed, so
        // the launcher never waits forever on it.
        if stopping_since.is_some_and(|t| t.elapsed() > STOP_GRACE) {
            supervisor::signal_all(&mut procs, Signal::SIGKILL);
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    // What the processes started and left behind (a graph `binary` script's child) goes too.
    supervisor::drain_groups(&procs, STOP_GRACE);
    progress.finish();
    drop(listener);
    let recovery = rec.finish(outcome == Outcome::Finished && failure.is_none());
    if let Some(f) = &failure {
        eprintln!("error: {f}");
    }
    let summaries: Vec<Summary> = procs.iter().filter_map(|p| Summary::read(&p.summary).ok()).collect();
    if summaries.len() < procs.len() {
        // Somebody was killed or failed before writing its summary: the report says what is
        // known, marked failed.
        let missing = procs
            .iter()
            .filter(|p| !summaries.iter().any(|s| s.process == p.kind.name()))
            .map(|p| p.kind.name().to_string())
            .collect();
        let gw = last_gateway.as_ref();
        let run = RunPart::Failed(Box::new(FailedFields {
            seed: o.seed,
            missing_summaries: missing,
            last_phase: gw.and_then(|g| Phase::from_u8(g.phase)).map(|p| p.name().to_string()),
            train_sim_s: gw.filter(|g| g.phase == Phase::Train as u8).map(|g| g.phase_sim_s),
            catches: gw.map(|g| g.catches),
            wall_s: start.elapsed().as_secs_f64(),
        }));
        let failure = failure.or_else(|| Some("a process wrote no summary".into()));
        let timing = TimingReport::gather(o.clock.name(), &summaries);
        let report = LaunchReport { failure, recovery, ..LaunchReport::new(o, plan, run, Outcome::Failed, timing) };
        return Ok((Some(report), Outcome::Failed));
    }
    let outcome = if failure.is_some() { Outcome::Failed } else { outcome };
    let run = Finished {
        cfg,
        options: o,
        plan,
        summaries: &summaries,
        brain: files.brain,
        run_options: &files.options,
        wall_s: start.elapsed().as_secs_f64(),
    }
    .run_part()?;
    let timing = TimingReport::gather(o.clock.name(), &summaries);
    let mut report = LaunchReport { failure, recovery, ..LaunchReport::new(o, plan, run, outcome, timing) };
    if report.pipeline.cycles == 0
        && let Some(gw) = remote.get(ProcessKind::RobotGateway.name())
    {
        // The gateway runs on another host: its count, as it last reported it.
        report.pipeline.cycles = gw.cycles;
    }
    report.pipeline.remote = remote;
    let gateway = result_of::<GatewayResult>(&summaries, ProcessKind::RobotGateway).ok().flatten();
    let degraded = gateway.as_ref().and_then(|g| g.degraded.clone());
    if let Some(g) = gateway {
        report.recovery.outages = g.outages;
        report.recovery.outages_total = g.outages_total;
        report.replay = g.replay.map(|m| ReplayReport::new(o.replay.clone().unwrap_or_default(), m));
    }
    if let Some(why) = degraded
        && outcome == Outcome::Finished
    {
        eprintln!("warning: degraded run: {why}");
        report.outcome = Outcome::Degraded.name().into();
        report.failure = Some(why);
        return Ok((Some(report), Outcome::Degraded));
    }
    Ok((Some(report), outcome))
}

/// The launcher's own iceoryx2 node and its subscriber to the processes' statistics (dropped
/// and made again around a recovery, so that the prefix can be cleaned as for a new launch).
struct Listener {
    /// The statistics (dropped before the node).
    stats: tct_runtime::Receiver<ProcessStats>,
    _node: Ipc,
}

impl Listener {
    fn new(prefix: &str) -> Result<Listener> {
        let node = Ipc::new(prefix, "tct-launch")?;
        Ok(Listener { stats: node.receiver::<ProcessStats>(&services::PROCESS_STATS)?, _node: node })
    }
}

/// Starts the processes of `plan` in order, each once the one before is ready; `None` when
/// Ctrl-C came during the start (what was started is stopped).
fn start_graph(
    o: &LaunchOptions,
    plan: &HostPlan,
    context: &RunContext<'_>,
    dir: &Path,
    progress: &mut Progress,
) -> Result<Option<Vec<Running>>> {
    let stop = tct_runtime::signals::requested;
    let mut procs: Vec<Running> = Vec::new();
    for node in plan.nodes.iter().filter(|n| o.bridge || n.kind != ProcessKind::ZenohBridge) {
        let summary = dir.join(format!("{}.json", node.kind.name()));
        let _ = std::fs::remove_file(&summary);
        let args = ProcessSettings::of(node, context, summary.clone()).argv();
        // Ctrl-C during the start: start nothing more, stop what runs.
        if stop() {
            supervisor::stop_all(&mut procs, STOP_GRACE)?;
            return Ok(None);
        }
        progress.phase(&format!("starting {}", node.kind.name()), Extent::Open);
        match supervisor::start(node, args, summary, o.ready_timeout) {
            Ok(r) => procs.push(r),
            Err(e) => {
                supervisor::stop_all(&mut procs, STOP_GRACE)?;
                if stop() {
                    return Ok(None);
                }
                return Err(e.context("starting the graph"));
            }
        }
    }
    Ok(Some(procs))
}

/// Starts `kind` again into the running graph (wall clock, after it died) and waits until it is
/// ready; `None` when Ctrl-C came first.
fn restart_one(
    o: &LaunchOptions,
    plan: &HostPlan,
    context: &RunContext<'_>,
    kind: ProcessKind,
    dir: &Path,
) -> Result<Option<Running>> {
    let node = plan.nodes.iter().find(|n| n.kind == kind).context("the dead process is one of the plan's")?;
    // The dead node's ports still hold their places in the services (and the samples they had
    // loaned): iceoryx2 removes them, then the new process takes their place.
    let dead = ipc::clean_dead_nodes(&o.prefix).context("removing the dead process's iceoryx2 resources")?;
    if !dead.failed.is_empty() {
        bail!("iceoryx2 could not remove the dead process's resources: {}", dead.failed.join("; "));
    }
    let summary = dir.join(format!("{}.json", kind.name()));
    let _ = std::fs::remove_file(&summary);
    if tct_runtime::signals::requested() {
        return Ok(None);
    }
    let args = ProcessSettings::of(node, context, summary.clone()).argv();
    let r =
        supervisor::start(node, args, summary, o.ready_timeout).with_context(|| format!("restarting {}", kind.name()));
    if r.is_err() && tct_runtime::signals::requested() {
        return Ok(None);
    }
    r.map(Some)
}

/// What the progress says the graph is doing in `phase`.
fn phase_label(phase: Phase) -> &'static str {
    match phase {
        Phase::EvalBefore => "evaluating the untrained brain",
        Phase::Train => "training",
        Phase::EvalAfter => "evaluating the trained brain",
        Phase::EvalControl => "evaluating the direction control",
        Phase::Run => "running the brain frozen",
    }
}

/// How long `phase` is, where the options say it.
fn phase_extent(phase: Phase, o: &LaunchOptions) -> Extent {
    match phase {
        Phase::Train => Extent::SimS(o.train_s),
        Phase::Run if o.duration_s > 0.0 => Extent::SimS(o.duration_s),
        _ => Extent::Open,
    }
}

/// How long the processes have to stop after SIGINT before they are killed.
const STOP_GRACE: Duration = Duration::from_secs(10);

/// When another process fails, one whose statistics are this much older than a second (their
/// period) is named as the stalled one.
const STALL_HINT: Duration = Duration::from_millis(1600);

/// Tells every running process to stop (once); SIGCONT too, so a stopped one can hear it.
fn stop_graph(procs: &mut [Running], since: &mut Option<Instant>) {
    if since.is_none() {
        *since = Some(Instant::now());
        supervisor::signal_all(procs, Signal::SIGINT);
        supervisor::signal_all(procs, Signal::SIGCONT);
    }
}

/// The running pipeline process that has shown no sign of life for longer than `limit` (the
/// quietest), other than `except`, described: stopped by a signal, or hung.
fn stalled(
    procs: &[Running],
    seen: &BTreeMap<ProcessKind, Instant>,
    limit: Duration,
    except: Option<ProcessKind>,
) -> Option<String> {
    let (p, quiet) = procs
        .iter()
        .filter(|p| p.status.is_none() && Some(p.kind) != except)
        .filter_map(|p| seen.get(&p.kind).map(|t| (p, t.elapsed())))
        .filter(|(_, quiet)| *quiet > limit)
        .max_by_key(|(_, quiet)| *quiet)?;
    let state = match supervisor::proc_state(p.child.id()) {
        Some('T' | 't') => "stopped by a signal (SIGSTOP or a debugger)",
        Some('D') => "blocked in the kernel (uninterruptible sleep)",
        Some('Z') => "exited",
        _ => "hung: running but not making progress",
    };
    Some(format!("{} stalled: no statistics for {:.1} s, {state}", p.kind.name(), quiet.as_secs_f64()))
}

/// Removes its directory, if any, when dropped.
struct RemoveOnDrop(Option<std::path::PathBuf>);

impl Drop for RemoveOnDrop {
    fn drop(&mut self) {
        if let Some(d) = &self.0 {
            let _ = std::fs::remove_dir_all(d);
        }
    }
}
