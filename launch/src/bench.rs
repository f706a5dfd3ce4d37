//! `tct bench latency`: the floors first, a timer wake-up (`crate::bench_floor`) and a raw
//! iceoryx2 ping-pong between two processes, then the pipeline's per-hop and end-to-end latency
//! in wall-clock mode, all in one run, at the same scheduling, optionally under CPU load.

use crate::bench_floor::{Hogs, TimerFloor, cpu_model, steal_ms};
use crate::pipeline::cleanup::clean_prefix;
use crate::pipeline::realtime::{default_priority, resolve};
use crate::pipeline::timing::TimingReport;
use crate::pipeline::{self, LaunchOptions, Outcome, Realtime};
use anyhow::{Context, Result, bail};
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use serde::Serialize;
use std::fmt::Write as _;
use std::io::BufRead;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use tct_experiment::config::ExperimentConfig;
use tct_interfaces::msg::{BenchPing, Header, ProcessKind, now_ns};
use tct_interfaces::services::{BENCH_PING, BENCH_PONG};
use tct_runtime::event_loop::{EventLoop, Flow};
use tct_runtime::metrics::{Metrics, Percentiles, percentiles};
use tct_runtime::{Ipc, READY_LINE};

/// What to measure.
#[derive(Debug, Clone)]
pub struct BenchOptions {
    /// Ping-pong samples.
    pub samples: usize,
    /// Period between pings, ms (16: the sensor cycle).
    pub period_ms: f64,
    /// Wall-clock pipeline run, s.
    pub duration_s: f64,
    /// Brain for the pipeline run (default: a fresh one).
    pub load_brain: Option<PathBuf>,
    /// Prefix base; the baseline and the pipeline each get their own.
    pub prefix: String,
    /// Spin instead of blocking (both parts).
    pub spin: bool,
    /// Pre-wake of the pipeline processes, µs.
    pub prewake_us: u64,
    /// Seed of the pipeline run.
    pub seed: u64,
    /// Real-time scheduling of every part.
    pub realtime: Realtime,
    /// CPU hogs at normal priority on every core for the whole benchmark.
    pub load: bool,
    /// Keep every core from going idle for the whole benchmark.
    pub keep_cores_awake: bool,
    /// The pipeline with its zenoh bridge, listening here (loopback), and a `tct monitor`
    /// attached (`None`: no bridge).
    pub bridge: Option<String>,
    /// No progress output.
    pub quiet: bool,
}

/// The raw baselines.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct Baseline {
    /// Samples.
    pub samples: usize,
    /// Period between pings, ms.
    pub period_ms: f64,
    /// How late a thread at the gateway's scheduling woke from sleeping to absolute deadlines
    /// `period_ms` apart, µs (`cyclictest`'s measure), during the whole benchmark: beside the
    /// ping-pong and the pipeline.
    pub timer_lateness: Percentiles,
    /// CPU time the hypervisor gave to other guests during the pipeline run (`steal` in
    /// /proc/stat, all cores), ms: a stall no scheduling inside this machine can prevent.
    #[serde(default)]
    pub host_steal_ms: f64,
    /// Ping sent → ping received in the other process, µs.
    pub one_way: Percentiles,
    /// Ping sent → pong received back, µs.
    pub round_trip: Percentiles,
}

/// Ratios of the pipeline to the baseline.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct Ratios {
    /// Median over the hops of each hop's median latency, µs.
    pub median_hop_p50_us: f64,
    /// That median over the baseline's one-way median.
    pub median_hop_over_one_way: f64,
    /// Pipeline end-to-end median over the baseline's round-trip median.
    pub end_to_end_p50_over_round_trip_p50: f64,
    /// Pipeline end-to-end p99.9 over the baseline's round-trip p99.9.
    pub end_to_end_p999_over_round_trip_p999: f64,
}

/// The `--json` of `tct bench latency`.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct LatencyBench {
    /// The CPU it ran on.
    pub cpu: String,
    /// `realtime` or `normal` (every part ran so, the baselines at the gateway's priority).
    pub scheduling: String,
    /// CPU hogs at normal priority during the whole benchmark (0: none).
    pub load_hogs: usize,
    /// Whether the pipeline ran with its zenoh bridge and a monitor attached.
    pub bridge: bool,
    /// Whether every core was kept from going idle.
    #[serde(default)]
    pub keep_cores_awake: bool,
    /// The baseline.
    pub baseline: Baseline,
    /// Length of the wall-clock pipeline run, s.
    pub pipeline_duration_s: f64,
    /// The pipeline.
    pub pipeline: TimingReport,
    /// Ratios.
    pub ratios: Ratios,
}

/// `tct bench pong`: answers every ping until the last one, at `rt_priority` (0: normal).
pub fn pong(prefix: &str, spin: bool, rt_priority: u8) -> Result<()> {
    let ipc = Ipc::new(prefix, "bench-pong")?;
    let rx = ipc.receiver::<BenchPing>(&BENCH_PING)?;
    let mut tx = ipc.sender::<BenchPing>(&BENCH_PONG)?;
    if rt_priority > 0 {
        tct_runtime::realtime::enter(rt_priority)?;
    }
    tct_runtime::announce_ready(tct_interfaces::msg::ProcessKind::MotorCommand);
    let el = EventLoop { spin, ..EventLoop::BLOCKING };
    el.run(&ipc, &[&rx], || {
        let mut got_input = false;
        while let Some(p) = rx.try_recv()? {
            let received = now_ns();
            got_input = true;
            if p.header.cycle == u64::MAX {
                return Ok(Flow::Stop);
            }
            tx.send(BenchPing { received_ns: received, ..p })?;
        }
        Ok(Flow::Continue { wake_at: None, got_input })
    })?;
    Ok(())
}

/// The priorities of the baselines: the gateway's for the timer and the ping, the next stage's
/// for the pong (0, 0: normal).
fn baseline_priorities(realtime: Realtime) -> (u8, u8) {
    match realtime {
        Realtime::Off => (0, 0),
        _ => (default_priority(ProcessKind::RobotGateway), default_priority(ProcessKind::SensorIngest)),
    }
}

fn baseline(o: &BenchOptions) -> Result<Baseline> {
    let (ping_priority, pong_priority) = baseline_priorities(o.realtime);
    // The ping side runs on a thread of its own, which enters real time when asked: the
    // launcher's own thread stays at normal priority for the pipeline run.
    let o = o.clone();
    let b = std::thread::spawn(move || -> Result<Baseline> {
        if ping_priority > 0 {
            tct_runtime::realtime::enter(ping_priority)?;
        }
        ping_pong(&o, pong_priority)
    })
    .join()
    .map_err(|_| anyhow::anyhow!("the ping thread panicked"))??;
    Ok(b)
}

fn ping_pong(o: &BenchOptions, pong_priority: u8) -> Result<Baseline> {
    let prefix = format!("{}ping_", o.prefix);
    clean_prefix(&prefix)?;
    let ipc = Ipc::new(&prefix, "bench-ping")?;
    let mut tx = ipc.sender::<BenchPing>(&BENCH_PING)?;
    let rx = ipc.receiver::<BenchPing>(&BENCH_PONG)?;
    let exe = std::env::current_exe().context("locating tct")?;
    let mut cmd = Command::new(exe);
    cmd.args(["bench", "pong", "--prefix", &prefix]);
    if o.spin {
        cmd.arg("--spin");
    }
    if pong_priority > 0 {
        cmd.args(["--rt-priority", &pong_priority.to_string()]);
    }
    let mut child = cmd.stdout(Stdio::piped()).stdin(Stdio::null()).spawn().context("starting the pong process")?;
    let mut lines = std::io::BufReader::new(child.stdout.take().context("pong stdout")?).lines();
    match lines.next() {
        Some(Ok(l)) if l.starts_with(READY_LINE) => {}
        other => bail!("the pong process did not start: {other:?}"),
    }
    let waitset = WaitSetBuilder::new().create::<ipc::Service>().map_err(|e| anyhow::anyhow!("WaitSet: {e:?}"))?;
    let _guard = waitset.attach_notification(&rx.listener).map_err(|e| anyhow::anyhow!("attach: {e:?}"))?;
    let mut m = Metrics::default();
    let period = Duration::from_secs_f64(o.period_ms / 1000.0);
    let mut next = Instant::now() + period;
    let one_way = tct_interfaces::msg::Metric::HopGatewaySensor;
    let round_trip = tct_interfaces::msg::Metric::EndToEnd;
    let result = (|| -> Result<()> {
        for seq in 1..=o.samples as u64 {
            let now = Instant::now();
            if next > now {
                std::thread::sleep(next - now);
            }
            next += period;
            let t0 = now_ns();
            tx.send(BenchPing { header: Header { cycle: seq, sample_ns: t0, sent_ns: t0 }, ..BenchPing::default() })?;
            let deadline = Instant::now() + Duration::from_secs(2);
            'wait: loop {
                while let Some(p) = rx.try_recv()? {
                    if p.header.cycle == seq {
                        let t1 = now_ns();
                        m.record_span(round_trip, t0, t1);
                        m.record_span(one_way, t0, p.received_ns);
                        break 'wait;
                    }
                }
                if Instant::now() > deadline {
                    bail!("no pong for ping {seq} within 2 s");
                }
                if o.spin {
                    std::hint::spin_loop();
                    continue;
                }
                let r = waitset
                    .wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, Duration::from_millis(100))
                    .map_err(|e| anyhow::anyhow!("waiting: {e:?}"))?;
                if matches!(r, WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt) {
                    bail!("interrupted");
                }
                let _ = rx.listener.try_wait(|_| {});
            }
        }
        Ok(())
    })();
    let _ = tx.send(BenchPing { header: Header { cycle: u64::MAX, ..Header::default() }, ..BenchPing::default() });
    let start = Instant::now();
    while child.try_wait()?.is_none() {
        if start.elapsed() > Duration::from_secs(5) {
            let _ = child.kill();
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    drop(_guard);
    drop(waitset);
    drop(tx);
    drop(rx);
    drop(ipc);
    clean_prefix(&prefix)?;
    result?;
    let get = |metric| m.get(metric).map(percentiles).context("no samples");
    Ok(Baseline {
        samples: o.samples,
        period_ms: o.period_ms,
        timer_lateness: Percentiles::default(),
        host_steal_ms: 0.0,
        one_way: get(one_way)?,
        round_trip: get(round_trip)?,
    })
}

/// Runs the benchmark.
pub fn latency(cfg: &ExperimentConfig, o: &BenchOptions) -> Result<LatencyBench> {
    if o.samples == 0 || !(o.period_ms > 0.0) || !(o.duration_s > 0.0) {
        bail!("--samples, --period-ms and --duration-s must be > 0");
    }
    let mut opts = LaunchOptions {
        load_brain: o.load_brain.clone(),
        spin: o.spin,
        realtime: o.realtime,
        prewake_us: o.prewake_us,
        quiet: o.quiet,
        ..LaunchOptions::wall_run(o.seed, o.duration_s, format!("{}pipe_", o.prefix))
    };
    if let Some(endpoint) = &o.bridge {
        opts.bridge = true;
        opts.zenoh_listen = vec![endpoint.clone()];
    }
    // Refused here, before anything runs, where the machine does not permit real time.
    let (resolved, _) = resolve(&opts)?;
    let o = &BenchOptions { realtime: resolved.realtime, ..o.clone() };
    let hogs = if o.load { Some(Hogs::start()?) } else { None };
    // For the whole benchmark, floors included; the pipeline run itself is told not to start
    // its own.
    let awake = if o.keep_cores_awake { Some(crate::pipeline::realtime::KeepAwake::start()?) } else { None };
    let resolved = LaunchOptions { keep_cores_awake: false, ..resolved };
    let load_hogs = hogs.as_ref().map_or(0, Hogs::count);
    if !o.quiet {
        eprintln!(
            "baseline: a raw iceoryx2 ping-pong, {} pings every {} ms, beside timer wake-ups{} ...",
            o.samples,
            o.period_ms,
            if load_hogs > 0 { format!(", {load_hogs} CPU hogs running") } else { String::new() }
        );
    }
    let floor = TimerFloor::start(Duration::from_secs_f64(o.period_ms / 1000.0), baseline_priorities(o.realtime).0)?;
    let mut baseline = baseline(o)?;
    if !o.quiet {
        eprintln!("pipeline: wall clock for {} s ...", o.duration_s);
    }
    let monitor = o.bridge.as_deref().map(crate::bench_floor::Monitor::start).transpose()?;
    let steal_before = steal_ms();
    let ran = pipeline::run(cfg, &resolved);
    baseline.host_steal_ms = steal_ms() - steal_before;
    drop(monitor);
    baseline.timer_lateness = floor.stop()?;
    drop(awake);
    drop(hogs);
    let (report, outcome) = ran?;
    let report = report.context("the pipeline run produced no report")?;
    if outcome != Outcome::Finished {
        bail!("the pipeline run did not finish ({outcome:?})");
    }
    let timing = report.pipeline;
    let mut hop_p50: Vec<f64> = timing.hops.values().map(|p| p.p50_us).collect();
    hop_p50.sort_by(f64::total_cmp);
    let median_hop = if hop_p50.is_empty() {
        0.0
    } else if hop_p50.len() % 2 == 1 {
        hop_p50[hop_p50.len() / 2]
    } else {
        (hop_p50[hop_p50.len() / 2 - 1] + hop_p50[hop_p50.len() / 2]) / 2.0
    };
    let e2e = timing.end_to_end.map_or(0.0, |p| p.p50_us);
    let e2e_p999 = timing.end_to_end.map_or(0.0, |p| p.p999_us);
    let ratios = Ratios {
        median_hop_p50_us: median_hop,
        median_hop_over_one_way: median_hop / baseline.one_way.p50_us,
        end_to_end_p50_over_round_trip_p50: e2e / baseline.round_trip.p50_us,
        end_to_end_p999_over_round_trip_p999: e2e_p999 / baseline.round_trip.p999_us,
    };
    Ok(LatencyBench {
        cpu: cpu_model(),
        scheduling: if o.realtime == Realtime::Off { "normal" } else { "realtime" }.into(),
        load_hogs,
        bridge: o.bridge.is_some(),
        keep_cores_awake: o.keep_cores_awake,
        baseline,
        pipeline_duration_s: o.duration_s,
        pipeline: timing,
        ratios,
    })
}

/// Renders the result.
pub fn table(b: &LatencyBench) -> String {
    let mut s = String::new();
    let row = |s: &mut String, name: &str, p: &Percentiles| {
        let _ = writeln!(
            s,
            "  {:34} {:9.1} {:9.1} {:9.1} {:9.1} {:9.1} {:8}",
            name, p.p50_us, p.p90_us, p.p99_us, p.p999_us, p.max_us, p.count
        );
    };
    let _ = writeln!(
        s,
        "latency benchmark on {}: {} priority{}, {}{}",
        b.cpu,
        b.scheduling,
        if b.keep_cores_awake { ", cores kept awake" } else { "" },
        if b.load_hogs > 0 { format!("{} CPU hogs at normal priority", b.load_hogs) } else { "no load".into() },
        if b.bridge { ", zenoh bridge and a monitor attached" } else { "" }
    );
    let _ =
        writeln!(s, "  µs                                     p50       p90       p99     p99.9       max    count");
    let _ = writeln!(
        s,
        "timer wake-up lateness, sleeping to absolute deadlines {} ms apart, for the whole benchmark:",
        b.baseline.period_ms
    );
    row(&mut s, "late by", &b.baseline.timer_lateness);
    let _ = writeln!(s, "CPU time the hypervisor took during the pipeline run: {:.0} ms", b.baseline.host_steal_ms);
    let _ = writeln!(s, "raw iceoryx2 ping-pong between two processes, one ping every {} ms:", b.baseline.period_ms);
    row(&mut s, "one way", &b.baseline.one_way);
    row(&mut s, "round trip", &b.baseline.round_trip);
    let _ = writeln!(s, "pipeline, wall clock, {} s:", b.pipeline_duration_s);
    for (name, p) in b.pipeline.ordered_hops() {
        row(&mut s, &format!("hop {name}"), &p);
    }
    if let Some(p) = &b.pipeline.end_to_end {
        row(&mut s, "end to end (sample → motor applied)", p);
    }
    if let Some(p) = &b.pipeline.cycle_period {
        row(&mut s, "cycle period", p);
    }
    if let Some(p) = b.pipeline.processing.get(ProcessKind::TctBrain.name()) {
        row(&mut s, "brain processing (inputs in → sent)", p);
    }
    if let Some(p) = &b.pipeline.brain_cycle {
        row(&mut s, "  of it the network cycle", p);
    }
    let _ = writeln!(
        s,
        "median hop p50 {:.1} µs = {:.2}x the raw one-way p50; end-to-end p50 = {:.2}x the raw round trip p50, \
         p99.9 = {:.2}x its p99.9",
        b.ratios.median_hop_p50_us,
        b.ratios.median_hop_over_one_way,
        b.ratios.end_to_end_p50_over_round_trip_p50,
        b.ratios.end_to_end_p999_over_round_trip_p999
    );
    let _ = writeln!(s, "scheduling: {}", b.pipeline.scheduling_line());
    let _ = writeln!(
        s,
        "deadline misses: 16 ms cycle {}, 100 ms robot link {}",
        b.pipeline.misses.cycle_16ms, b.pipeline.misses.link_100ms
    );
    s
}

/// A `--json` result read back (`tct bench table`).
pub fn read_result(path: &std::path::Path) -> Result<LatencyBench> {
    let text = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_slice(&text)
        .with_context(|| format!("{} is not a `tct bench latency --json` result", path.display()))
}

/// Several results side by side, one row each, named (the file's name: what the row ran beside
/// it, which the result cannot know, such as a build): the conditions, the floors measured in
/// the same run, the pipeline, and the deadline misses.
pub fn comparison(rows: &[(String, LatencyBench)]) -> String {
    let mut s = String::new();
    let name_width = rows.iter().map(|(n, _)| n.chars().count()).max().unwrap_or(0).max(3);
    let mut cpus: Vec<&str> = rows.iter().map(|(_, r)| r.cpu.as_str()).collect();
    cpus.dedup();
    let _ = writeln!(s, "latency, µs, on {}", cpus.join(" / "));
    let _ = writeln!(
        s,
        "{:name_width$} | {:14} {:6} {:6} {:>5} | {:>23} | {:>6} | {:>17} | {:>23} | {:>15} | {:>11}",
        "row",
        "priority",
        "load",
        "bridge",
        "run s",
        "timer late p50/p99.9/max",
        "steal",
        "raw RT p50/p99.9",
        "end to end p50/p99.9/max",
        "brain p50/cycle",
        "miss 16/100"
    );
    for (name, r) in rows {
        let t = &r.baseline.timer_lateness;
        let rt = &r.baseline.round_trip;
        let e2e = r.pipeline.end_to_end.unwrap_or_default();
        let brain = r.pipeline.processing.get(ProcessKind::TctBrain.name()).map_or(0.0, |p| p.p50_us);
        // Older results have no cycle of their own: "-".
        let cycle = r.pipeline.brain_cycle.map_or("-".to_string(), |p| format!("{:.0}", p.p50_us));
        let _ = writeln!(
            s,
            "{name:name_width$} | {:14} {:6} {:6} {:5.0} | {:7.0} {:7.0} {:7.0} | {:4.0}ms | {:8.0} {:8.0} | {:7.0} {:7.0} {:7.0} | {:7.0} {:>7} | {:5} {:5}",
            format!("{}{}", r.scheduling, if r.keep_cores_awake { "+awake" } else { "" }),
            if r.load_hogs > 0 { format!("{}hogs", r.load_hogs) } else { "none".into() },
            if r.bridge { "yes" } else { "no" },
            r.pipeline_duration_s,
            t.p50_us,
            t.p999_us,
            t.max_us,
            r.baseline.host_steal_ms,
            rt.p50_us,
            rt.p999_us,
            e2e.p50_us,
            e2e.p999_us,
            e2e.max_us,
            brain,
            cycle,
            r.pipeline.misses.cycle_16ms,
            r.pipeline.misses.link_100ms
        );
    }
    s
}
