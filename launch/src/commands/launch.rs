//! `tct launch`: the graph of processes over iceoryx2 ([`crate::pipeline`]), its result table
//! and timing, the exit code of its outcome.

use super::common::{BridgeArgs, ConfigArgs};
use crate::output::{self, JsonOut};
use crate::pipeline::options::RecordChoice;
use crate::pipeline::options::{
    CHECKPOINT_EVERY_S, IDLE_TIMEOUT_S, MAX_RESTARTS, READY_TIMEOUT_S, RESTART_DELAY_MS, Recovery, RestartPolicy,
    STALL_TIMEOUT_S,
};
use crate::pipeline::{self, GatewayBackend, LaunchOptions, LaunchReport, Outcome, Realtime, RunPart};
use crate::runs::{RunDir, SaveArgs};
use anyhow::{Context, bail};
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;
use tct_experiment::experiment::{DEFAULT_EVAL_TRIALS, DEFAULT_TRAIN_S};
use tct_experiment::report;
use tct_interfaces::defaults;
use tct_runtime::Clock;

/// The options of `tct launch`.
#[derive(Debug, Args)]
pub struct LaunchArgs {
    /// Process graph file (default: the built-in copy of launch/graph.toml); a graph across
    /// hosts (launch/two_hosts.toml) also needs --host.
    graph: Option<PathBuf>,
    /// Robot backend of the gateway: sim, the simulated world (linear, or --world diff-drive);
    /// hardware, a robot over TCP (--robot); replay, a recording's robot states (--replay).
    #[arg(long, value_enum, default_value_t = GatewayBackend::Sim)]
    gateway: GatewayBackend,
    /// The robot's address for `--gateway hardware` (the Tabrizbot, or `tct robot-emulator`).
    #[arg(long, value_name = "HOST:PORT")]
    robot: Option<String>,
    /// With --gateway hardware: the key the robot shares (`tct robot-key FILE`), so that the
    /// link is version 2: the robot proves it has the key before it is driven, and every frame
    /// is authenticated. Without it the link authenticates nothing and may only reach a robot on
    /// loopback (`tct robot-emulator`), unless --insecure-robot-link.
    #[arg(long, value_name = "FILE")]
    robot_key: Option<PathBuf>,
    /// With --gateway hardware and no --robot-key: drive a robot that is not on loopback all the
    /// same (any host that reaches the robot's port can drive it too).
    #[arg(long)]
    insecure_robot_link: bool,
    /// lockstep: the world advances when the cycle's motor command arrives (fast, exactly
    /// reproducible); wall: a 16 ms cycle in real time, late messages counted.
    #[arg(long, value_enum, default_value_t = Clock::Lockstep)]
    clock: Clock,
    /// Seed of every random draw.
    #[arg(long, default_value_t = defaults::SEED)]
    seed: u64,
    #[arg(
        long,
        help = format!(
            "Simulated training time, s [default: {DEFAULT_TRAIN_S} with the lockstep clock, 0 with the wall clock]"
        )
    )]
    train_s: Option<f64>,
    /// Stop training early after this many catches.
    #[arg(long)]
    until_catches: Option<u64>,
    #[arg(
        long,
        help = format!(
            "Evaluation trials per condition, before and after training and for the direction control \
             [default: {DEFAULT_EVAL_TRIALS} with the lockstep clock, 0 with the wall clock]"
        )
    )]
    eval_trials: Option<usize>,
    /// After everything else, drive the robot with the frozen brain this long, s: simulated
    /// time on the lockstep clock, real time on the wall clock.
    #[arg(long, default_value_t = 0.0)]
    duration_s: f64,
    /// Start from a saved brain.
    #[arg(long, value_name = "PATH")]
    load_brain: Option<PathBuf>,
    /// Save the brain here when the run finishes (a failed or interrupted run leaves the file
    /// as it was, unless --save-partial-brain).
    #[arg(long, value_name = "PATH")]
    save_brain: Option<PathBuf>,
    /// With --save-brain: save the brain also when the run fails or is interrupted.
    #[arg(long, requires = "save_brain")]
    save_partial_brain: bool,
    /// With --gateway hardware and no --load-brain: drive the robot with a freshly wired,
    /// untrained brain (refused without this).
    #[arg(long, conflicts_with = "load_brain")]
    untrained_brain: bool,
    /// Write the report (experiment fields and latency percentiles) as JSON here; a failed run
    /// writes one too, with its outcome and what is known.
    #[arg(long, value_name = "PATH")]
    report: Option<PathBuf>,
    /// The configuration.
    #[command(flatten)]
    config: ConfigArgs,
    /// Network description instead of the shipped Table III file.
    #[arg(long, value_name = "PATH")]
    network: Option<PathBuf>,
    /// Start the part of a graph across hosts that runs on this host (its `[[host]]` name).
    #[arg(long, value_name = "NAME")]
    host: Option<String>,
    /// The zenoh bridge.
    #[command(flatten)]
    bridge: BridgeArgs,
    /// Do not start the graph's zenoh bridge.
    #[arg(long)]
    no_bridge: bool,
    /// iceoryx2 prefix of the run: graphs under different prefixes never see each other.
    #[arg(long, value_parser = super::common::prefix_arg, default_value = defaults::PREFIX)]
    prefix: String,
    /// Where the run's files are kept: the report, the trained brain, the configuration, the
    /// processes' summaries.
    #[command(flatten)]
    save: SaveArgs,
    /// Processes poll their inputs continuously (yielding the core between polls) instead of
    /// blocking: the lowest latency, at the price of every core the machine has.
    #[arg(long)]
    spin: bool,
    /// Run the processes under SCHED_FIFO, priorities descending along the chain (the graph's
    /// `priority = N` per process), memory locked and pre-faulted; threads other than each
    /// process's loop (zenoh's) stay at normal priority. Refused, with how to permit it, where
    /// the machine does not allow it. The report and the timing table say what ran.
    #[arg(long, conflicts_with = "spin")]
    realtime: bool,
    /// With --realtime: where the machine refuses real-time scheduling, run at normal priority
    /// instead (a warning, and the report's `scheduling.fallback`, say so).
    #[arg(long, requires = "realtime")]
    allow_normal_priority: bool,
    /// Keep every core from going idle during the run: a spinning thread per core at the
    /// lowest priority (SCHED_IDLE), which anything else preempts at once. On a VM it saves
    /// each wake-up of a halted core an exit to the hypervisor (see the README's latency
    /// section); it burns the cores' idle time.
    #[arg(long)]
    keep_cores_awake: bool,
    #[arg(
        long,
        help = format!(
            "Wall clock: processes wake this long before their next input is due and poll (yielding) until it \
             arrives, µs, at most one 16 ms cycle (--spin polls all the time); 0: always block [default: {} with \
             the wall clock, 0 with lockstep]",
            defaults::WALL_PREWAKE_US
        ),
        value_parser = clap::value_parser!(u64).range(0..=defaults::MAX_PREWAKE_US)
    )]
    prewake_us: Option<u64>,
    /// Sampling period of the training time series, s.
    #[arg(long, default_value_t = defaults::SAMPLE_EVERY_S)]
    sample_every_s: f64,
    /// A process not ready after this long is a failure, s.
    #[arg(long, default_value_t = READY_TIMEOUT_S)]
    ready_timeout_s: f64,
    /// A process that receives nothing for this long gives up, s.
    #[arg(long, default_value_t = IDLE_TIMEOUT_S)]
    idle_timeout_s: f64,
    /// A running process that publishes no statistics for this long (they come every second)
    /// is stalled: the run stops and names it, s (0: never).
    #[arg(long, default_value_t = STALL_TIMEOUT_S)]
    stall_timeout_s: f64,
    /// No progress on stderr (a bar on a terminal, otherwise a line every --progress-every-s).
    #[arg(long, short)]
    quiet: bool,
    /// Where stderr is not a terminal (a file, a pipe): a progress line this often, s.
    #[arg(long, default_value_t = defaults::PROGRESS_EVERY_S, value_name = "S")]
    progress_every_s: f64,
    /// Every process writes a checkpoint of its whole state this often, simulated s, into the
    /// run directory's checkpoints/ (lockstep: consistent across the graph; 0: none).
    #[arg(long, default_value_t = CHECKPOINT_EVERY_S, value_name = "S")]
    checkpoint_every_s: f64,
    /// When a pipeline process dies: on-failure (or always, the same) restarts, in lockstep on
    /// one host, the whole graph from its latest complete checkpoint, which ends with the result
    /// of a run that never crashed; on the wall clock, the dead process alone from its own latest
    /// checkpoint while the robot is held stopped (each host its own); never ends the run.
    #[arg(long, value_enum, default_value_t = RestartPolicy::OnFailure)]
    restart: RestartPolicy,
    /// Restarts allowed per process before its failure ends the run.
    #[arg(long, default_value_t = MAX_RESTARTS, value_name = "N")]
    max_restarts: u32,
    /// Wait before a process's first restart, ms; doubled at each further restart of it, at most
    /// 5 s, and back to this once it ran 10 s.
    #[arg(long, default_value_t = RESTART_DELAY_MS, value_name = "MS",
          value_parser = clap::value_parser!(u64).range(0..=crate::pipeline::options::RESTART_DELAY_CAP.as_millis() as u64))]
    restart_delay_ms: u64,
    /// Continue the run kept in RUN_DIR (its launcher was killed, or the machine rebooted) from
    /// its latest complete checkpoint, with the command line it was started with (run it from the
    /// same directory); no other option may be given.
    #[arg(long, value_name = "RUN_DIR")]
    resume: Option<PathBuf>,
    /// Chaos test: kill (SIGKILL) a random pipeline process at a random moment, --chaos-kills
    /// times, from this seed; a lockstep run must still end with the result of an undisturbed
    /// one (on the wall clock: a kill 1-3 s after each start).
    #[arg(long, value_name = "SEED")]
    chaos: Option<u64>,
    /// With --chaos: how many kills.
    #[arg(long, default_value_t = 5, requires = "chaos", value_name = "N")]
    chaos_kills: u32,
    /// Record every message the graph's services carry into this MCAP file (JSON messages with
    /// JSON Schemas, zstd chunks, the run's configuration and report inside; Foxglove and the
    /// `mcap` Python package read it). Refused if the file exists. In lockstep nothing is lost
    /// (the graph waits for the recorder); on the wall clock a message the disk cannot take in
    /// time is dropped and counted, never a deadline.
    #[arg(long, value_name = "FILE.mcap")]
    record: Option<PathBuf>,
    /// With --gateway replay: the recording (of `--record`, every cycle) whose robot states the
    /// gateway plays into the graph; the motor commands that come back are compared bit for
    /// bit with the recorded ones. Give the recorded run's --seed (and --load-brain, --config)
    /// to replay into the same brain.
    #[arg(long, value_name = "FILE.mcap")]
    replay: Option<PathBuf>,
    /// With --gateway replay --clock wall: play the recording this many times faster than real
    /// time (a cycle every 16 ms / N, up to 32; a command not back within it counts as a
    /// deadline miss).
    #[arg(long, default_value_t = 1.0, value_name = "N")]
    replay_speed: f64,
    /// With --record: which services, `all` or keys separated by commas (robot_state,
    /// sensor_frame, reward, spikes, motor, brain_stats, process_stats).
    #[arg(long, default_value = "all", requires = "record", value_name = "LIST")]
    record_topics: String,
    /// With --record: of the per-cycle services, only every Nth cycle (and the last message);
    /// the statistics always whole. For long trainings.
    #[arg(long, default_value_t = 1, requires = "record", value_name = "N",
          value_parser = clap::value_parser!(u64).range(1..))]
    record_every: u64,
    /// Serve the graph's services live to Foxglove (its "Foxglove WebSocket" connection, or any
    /// `foxglove.websocket.v1` client) on this address [default when given without a value:
    /// 127.0.0.1:8765]: the recording's JSON channels and schemas, read-only (no client can
    /// publish into the graph). Beyond loopback only with --insecure; from another machine use
    /// `ssh -L 8765:127.0.0.1:8765 HOST`. In lockstep each channel is sampled (its newest
    /// message every 20 ms).
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = crate::live::DEFAULT_ADDR)]
    foxglove: Option<String>,
}

/// Runs `tct launch`; the exit code tells the outcome (0 finished, 2 degraded, 130 interrupted,
/// 1 failed).
pub fn run(a: LaunchArgs) -> anyhow::Result<ExitCode> {
    let Some(dir) = &a.resume else { return launch(a, None) };
    // (Not clap's `exclusive`: it counts the options the environment sets, TCT_NO_SAVE and
    // TCT_RUNS_DIR, as given.)
    let given: Vec<String> = std::env::args().skip(2).collect();
    if !(given.len() == 2 && given[0] == "--resume" || given.len() == 1 && given[0].starts_with("--resume=")) {
        bail!("--resume takes no other option or graph: the run continues with the command line it was started with");
    }
    if !dir.join(crate::runs::RunDir::INDEX).is_file() {
        bail!(
            "--resume {}: not a run directory (it has no {}; `tct runs` lists the runs)",
            dir.display(),
            crate::runs::RunDir::INDEX
        );
    }
    let index = crate::runs::read_index(dir).with_context(|| format!("--resume {}", dir.display()))?;
    if index.command != "launch" {
        bail!("--resume {}: a run of `tct {}`, not of `tct launch`", dir.display(), index.command);
    }
    if index.outcome.as_deref() == Some("finished") {
        bail!("--resume {}: the run finished; there is nothing to continue", dir.display());
    }
    let mut b = crate::cli::launch_args_of(&index.args)
        .map_err(|e| anyhow::anyhow!("--resume {}: its command line does not parse again: {e}", dir.display()))?;
    b.save.run_dir = Some(dir.clone());
    b.save.resuming = true;
    b.save.no_save = false;
    launch(b, Some(index.args))
}

/// Where a resumed run records its continuation: beside the first recording, `NAME.resumed-K.mcap`
/// with the first K not taken (the first recording ends where its launcher died).
fn resumed_record_path(first: &std::path::Path) -> PathBuf {
    let stem = first.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    (1..)
        .map(|k| first.with_file_name(format!("{stem}.resumed-{k}.mcap")))
        .find(|p| !p.exists())
        .unwrap_or_else(|| first.to_path_buf())
}

/// Runs `tct launch` with the options `a`; `resumed` is the command line of the run it resumes.
fn launch(a: LaunchArgs, resumed: Option<Vec<String>>) -> anyhow::Result<ExitCode> {
    let cfg = a.config.load()?;
    let wall = a.clock == Clock::Wall;
    crate::output::distinct_io(
        &[
            ("--report", a.report.as_deref()),
            ("--save-brain", a.save_brain.as_deref()),
            ("--record", a.record.as_deref()),
        ],
        &[
            ("--load-brain", a.load_brain.as_deref()),
            ("--config", a.config.config.as_deref()),
            ("--network", a.network.as_deref()),
            ("--replay", a.replay.as_deref()),
        ],
    )?;
    // Inputs read by the processes once they start: a missing one is said before anything runs
    // (on one host; across hosts the file is the brain's host's).
    for (what, p) in [("--load-brain", &a.load_brain), ("--network", &a.network)] {
        if let Some(p) = p
            && a.host.is_none()
            && !p.is_file()
        {
            bail!("{what} {}: no such file", p.display());
        }
    }
    let report_out = JsonOut::check(a.report, "--report")?;
    if let Some(p) = &a.save_brain {
        output::check_writable(p, "--save-brain")?;
    }
    // Bounded as a run's length is: each becomes a `Duration`, which holds no 1e20 s.
    let max = defaults::MAX_RUN_S;
    for (name, v, zero) in [
        ("--progress-every-s", a.progress_every_s, false),
        ("--ready-timeout-s", a.ready_timeout_s, false),
        ("--idle-timeout-s", a.idle_timeout_s, true),
        ("--stall-timeout-s", a.stall_timeout_s, true),
    ] {
        if !(v <= max && (v > 0.0 || zero && v == 0.0)) {
            bail!("{name} must be in {}(0, {max:e}] s, got {v}", if zero { "{0} or " } else { "" });
        }
    }
    // (Before the run directory exists: a bad address leaves no run behind.)
    let foxglove = match &a.foxglove {
        Some(addr) => Some(crate::live::resolve(addr, a.bridge.insecure)?),
        None => None,
    };
    let dir = a.save.create("launch", a.seed)?;
    if let (Some(d), Some(args)) = (&dir, &resumed) {
        d.keep_args(args.clone())?;
    }
    let opts = a.bridge.apply(LaunchOptions {
        graph: a.graph,
        gateway: a.gateway,
        robot: a.robot,
        robot_key: a.robot_key,
        insecure_robot_link: a.insecure_robot_link,
        stop_at_target: false,
        bridge: !a.no_bridge,
        host: a.host,
        clock: a.clock,
        train_s: a.train_s.unwrap_or(if wall { 0.0 } else { DEFAULT_TRAIN_S }),
        until_catches: a.until_catches,
        eval_trials: a.eval_trials.unwrap_or(if wall { 0 } else { DEFAULT_EVAL_TRIALS }),
        load_brain: a.load_brain,
        save_brain: a.save_brain,
        network: a.network,
        run_dir: dir.as_ref().map(|d| d.path.clone()),
        spin: a.spin,
        realtime: realtime_of(a.realtime, a.allow_normal_priority),
        keep_cores_awake: a.keep_cores_awake,
        prewake_us: a.prewake_us.unwrap_or(if wall { defaults::WALL_PREWAKE_US } else { 0 }),
        sample_every_s: a.sample_every_s,
        quiet: a.quiet,
        progress_every: std::time::Duration::from_secs_f64(a.progress_every_s),
        ready_timeout: std::time::Duration::from_secs_f64(a.ready_timeout_s),
        idle_timeout_s: a.idle_timeout_s,
        stall_timeout_s: a.stall_timeout_s,
        save_partial_brain: a.save_partial_brain,
        untrained_brain: a.untrained_brain,
        recovery: Recovery {
            checkpoint_every_s: a.checkpoint_every_s,
            restart: a.restart,
            max_restarts: a.max_restarts,
            restart_delay: std::time::Duration::from_millis(a.restart_delay_ms),
            resume: resumed.is_some(),
            chaos: a.chaos.map(|seed| (seed, a.chaos_kills)),
        },
        replay: a.replay,
        replay_speed: a.replay_speed,
        record: match a.record {
            Some(path) => Some(RecordChoice {
                path: if resumed.is_some() { resumed_record_path(&path) } else { path },
                channels: crate::record::channels::parse_topics(&a.record_topics)?,
                every: a.record_every,
            }),
            None => None,
        },
        foxglove,
        // The bridge options come from `a.bridge`; seed, length and prefix from here.
        ..LaunchOptions::wall_run(a.seed, a.duration_s, a.prefix)
    });
    let (report, outcome) = match pipeline::run(&cfg, &opts) {
        Ok(r) => r,
        Err(e) => {
            if let Some(d) = dir {
                d.abandon(&e);
            }
            return Err(e);
        }
    };
    // The run directory first: a --report that cannot be written (its directory removed, the
    // disk full) leaves the run kept, its index saying so.
    let kept = match &dir {
        Some(d) => Some(keep(d, report.as_ref(), outcome)?),
        None => None,
    };
    if let Some(r) = &report
        && let Err(e) = report_out.write(r)
    {
        if let Some(d) = &dir {
            let _ = d.close(
                Outcome::Failed.name(),
                &format!("the --report could not be written ({e:#}); it is report.json here"),
            );
            return Err(e.context(format!("the run is kept in {}", d.path.display())));
        }
        return Err(e);
    }
    // Printed once everything is kept; where the run is kept comes last.
    if let Some(r) = &report {
        print_report(r);
    }
    if let Some(line) = kept {
        println!("{line}");
    }
    // The run and its report stand; what it was asked to keep besides is not all there.
    let lost = report.as_ref().map(after_run_failures).unwrap_or_default();
    for what in &lost {
        eprintln!("error: {what}");
    }
    if !lost.is_empty() {
        return Ok(ExitCode::FAILURE);
    }
    Ok(match outcome {
        Outcome::Finished => ExitCode::SUCCESS,
        Outcome::Degraded => {
            eprintln!("degraded: every process finished, but the robot link was lost during the run (exit code 2)");
            ExitCode::from(2)
        }
        Outcome::Interrupted => {
            eprintln!("interrupted: every process stopped cleanly");
            ExitCode::from(130)
        }
        Outcome::Failed => {
            eprintln!("error: the pipeline failed (see the messages above)");
            ExitCode::FAILURE
        }
    })
}

/// Completes the run directory: the report, the brain marked partial when the run did not
/// finish, the index's outcome and result; returns the line saying where the run is kept.
fn keep(d: &RunDir, report: Option<&LaunchReport>, outcome: Outcome) -> anyhow::Result<String> {
    if let Some(r) = report {
        output::write_json(&d.file(RunDir::REPORT), r)?;
    }
    let brain = d.file(RunDir::BRAIN);
    if !matches!(outcome, Outcome::Finished | Outcome::Degraded) && brain.is_file() {
        std::fs::rename(&brain, d.file(RunDir::PARTIAL_BRAIN))?;
    } else if brain.is_file() {
        // A resumed run that finished: the part-trained brain its first launch left is stale.
        let _ = std::fs::remove_file(d.file(RunDir::PARTIAL_BRAIN));
    }
    let result = match report.map(|r| &r.run) {
        Some(RunPart::Experiment(e)) => report::headline(e),
        Some(RunPart::Run(f)) => format!(
            "trained {:.0} s ({} catches), frozen run {:.0} s ({} catches)",
            f.train_sim_s,
            f.catches_during_training,
            f.run_cycles as f64 * tct_interfaces::CYCLE_S,
            f.run_catches
        ),
        Some(RunPart::Host(h)) => format!("host {} ({})", h.host, h.processes.join(", ")),
        Some(RunPart::Failed(_)) | None => report.and_then(|r| r.failure.clone()).unwrap_or_default(),
    };
    // The run finished, the launch did not: what it could not keep, said.
    let lost = report.map(after_run_failures).unwrap_or_default();
    if !lost.is_empty() {
        return d.close(Outcome::Failed.name(), &format!("{result}; {}", lost.join("; ")));
    }
    d.close(outcome.name(), &result)
}

/// What a run that ended could not keep: the recording that failed, the brain that could not be
/// copied to `--save-brain` (and where it is instead).
fn after_run_failures(r: &LaunchReport) -> Vec<String> {
    let mut lost = Vec::new();
    if let Some(e) = &r.record_error {
        lost.push(format!("the recording failed ({e}); the run's report is complete"));
    }
    if let Some(f) = &r.brain_save {
        lost.push(format!(
            "the brain was not saved to --save-brain ({}){}",
            f.error,
            f.kept.as_ref().map(|p| format!("; it is in {}", p.display())).unwrap_or_default()
        ));
    }
    lost
}

/// The scheduling `--realtime` and `--allow-normal-priority` ask for.
pub fn realtime_of(realtime: bool, allow_normal: bool) -> Realtime {
    match (realtime, allow_normal) {
        (false, _) => Realtime::Off,
        (true, false) => Realtime::On,
        (true, true) => Realtime::OrNormal,
    }
}

/// Prints what the run gave: the experiment table, the run's or the host's figures, or what a
/// failed run knows; then the timing table.
fn print_report(r: &LaunchReport) {
    match &r.run {
        RunPart::Failed(f) => println!(
            "TCT pipeline  seed {}  FAILED{}  (no summary from {})",
            f.seed,
            match (&f.last_phase, f.train_sim_s, f.catches) {
                (Some(p), Some(t), Some(c)) => format!(" in {p} after {t:.0} s trained, {c} catches"),
                (Some(p), None, Some(c)) => format!(" in {p}, {c} catches"),
                _ => String::new(),
            },
            f.missing_summaries.join(", ")
        ),
        RunPart::Experiment(e) => print!("{}", report::table(e)),
        RunPart::Run(f) => {
            println!(
                "TCT pipeline  seed {}  trained {:.0} s ({} catches)  frozen run {:.0} s ({} catches)  weights {}",
                f.seed,
                f.train_sim_s,
                f.catches_during_training,
                f.run_cycles as f64 * tct_interfaces::CYCLE_S,
                f.run_catches,
                f.weights_sha256
            );
            if let Some(l) = &f.link {
                println!(
                    "robot link ({}): {} commands, {} answered in time, {} deadline misses (100 ms), {} connects, {} disconnects, {:.1} s without a connection, {} stale cycles, {} safety stops, {} bad frames ({} bytes skipped){}",
                    if l.authenticated { "version 2, authenticated" } else { "version 1, no key" },
                    l.sent,
                    l.answered,
                    l.deadline_misses,
                    l.connects,
                    l.disconnects,
                    l.outage_ms as f64 / 1000.0,
                    l.stale_cycles,
                    l.safety_stops,
                    l.decode.rejected(),
                    l.decode.skipped_bytes,
                    if l.auth_failures > 0 {
                        format!(", {} connections refused at the handshake", l.auth_failures)
                    } else {
                        String::new()
                    }
                );
            }
        }
        RunPart::Host(h) => {
            println!("TCT pipeline, host {}  ({})  seed {}", h.host, h.processes.join(", "), h.seed);
            if let (Some(t), Some(c)) = (h.train_sim_s, h.catches_during_training) {
                println!("trained {t:.0} s, {c} catches, {:.0}x real time", h.realtime_factor.unwrap_or(0.0));
            }
            for (phase, e) in h.evaluations.iter().flatten() {
                println!(
                    "{phase}: {} trials, mean catch time {:.1} s (sd {:.1}), {} timeouts",
                    e.trials, e.mean_s, e.sd_s, e.timeouts
                );
            }
            if let Some(sha) = &h.weights_sha256 {
                println!(
                    "weights {sha}  {}",
                    h.weights_mv.as_ref().map(|w| serde_json::json!(w).to_string()).unwrap_or_default()
                );
            }
        }
    }
    println!();
    print!("{}", r.pipeline.table());
    if let Some(rep) = &r.replay {
        println!("{}", rep.line());
    }
    if let Some(l) = &r.live {
        println!(
            "live view ws://{}: {} client(s), {} messages sent, {} dropped for slow clients, {} requests refused",
            l.address, l.clients, l.messages_sent, l.dropped_slow_clients, l.refused_requests
        );
    }
    if let Some(rec) = &r.record {
        println!("{}", rec.line());
    }
}
