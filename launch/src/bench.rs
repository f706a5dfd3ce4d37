//! `tct bench latency`: a raw iceoryx2 ping-pong between two processes as the baseline, then the
//! pipeline's per-hop and end-to-end latency in wall-clock mode, in one run.

use crate::pipeline::cleanup::clean_prefix;
use crate::pipeline::timing::TimingReport;
use crate::pipeline::{self, LaunchOptions, Outcome};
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
use tct_interfaces::msg::{BenchPing, Header, now_ns};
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
    /// No progress output.
    pub quiet: bool,
}

/// The raw iceoryx2 baseline.
#[derive(Debug, Clone, Serialize)]
pub struct Baseline {
    /// Samples.
    pub samples: usize,
    /// Period between pings, ms.
    pub period_ms: f64,
    /// Ping sent → ping received in the other process, µs.
    pub one_way: Percentiles,
    /// Ping sent → pong received back, µs.
    pub round_trip: Percentiles,
}

/// Ratios of the pipeline to the baseline.
#[derive(Debug, Clone, Serialize)]
pub struct Ratios {
    /// Median over the hops of each hop's median latency, µs.
    pub median_hop_p50_us: f64,
    /// That median over the baseline's one-way median.
    pub median_hop_over_one_way: f64,
    /// Pipeline end-to-end median over the baseline's round-trip median.
    pub end_to_end_p50_over_round_trip_p50: f64,
}

/// The `--json` of `tct bench latency`.
#[derive(Debug, Clone, Serialize)]
pub struct LatencyBench {
    /// The baseline.
    pub baseline: Baseline,
    /// Length of the wall-clock pipeline run, s.
    pub pipeline_duration_s: f64,
    /// The pipeline.
    pub pipeline: TimingReport,
    /// Ratios.
    pub ratios: Ratios,
}

/// `tct bench pong`: answers every ping until the last one.
pub fn pong(prefix: &str, spin: bool) -> Result<()> {
    let ipc = Ipc::new(prefix, "bench-pong")?;
    let rx = ipc.receiver::<BenchPing>(&BENCH_PING)?;
    let mut tx = ipc.sender::<BenchPing>(&BENCH_PONG)?;
    tct_runtime::announce_ready(tct_interfaces::msg::ProcessKind::MotorCommand);
    let el = EventLoop { spin, prewake: Duration::ZERO, input_period: None };
    el.run(&ipc, &[&rx.listener], || {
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

fn baseline(o: &BenchOptions) -> Result<Baseline> {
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
    Ok(Baseline { samples: o.samples, period_ms: o.period_ms, one_way: get(one_way)?, round_trip: get(round_trip)? })
}

/// Runs the benchmark.
pub fn latency(cfg: &ExperimentConfig, o: &BenchOptions) -> Result<LatencyBench> {
    if o.samples == 0 || !(o.period_ms > 0.0) || !(o.duration_s > 0.0) {
        bail!("--samples, --period-ms and --duration-s must be > 0");
    }
    if !o.quiet {
        eprintln!("baseline: raw iceoryx2 ping-pong, {} pings every {} ms ...", o.samples, o.period_ms);
    }
    let baseline = baseline(o)?;
    if !o.quiet {
        eprintln!("pipeline: wall clock for {} s ...", o.duration_s);
    }
    let opts = LaunchOptions {
        load_brain: o.load_brain.clone(),
        spin: o.spin,
        prewake_us: o.prewake_us,
        quiet: o.quiet,
        ..LaunchOptions::wall_run(o.seed, o.duration_s, format!("{}pipe_", o.prefix))
    };
    let (report, outcome) = pipeline::run(cfg, &opts)?;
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
    let ratios = Ratios {
        median_hop_p50_us: median_hop,
        median_hop_over_one_way: median_hop / baseline.one_way.p50_us,
        end_to_end_p50_over_round_trip_p50: e2e / baseline.round_trip.p50_us,
    };
    Ok(LatencyBench { baseline, pipeline_duration_s: o.duration_s, pipeline: timing, ratios })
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
    let _ =
        writeln!(s, "latency benchmark (µs)                   p50       p90       p99     p99.9       max    count");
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
    let _ = writeln!(
        s,
        "median hop p50 {:.1} µs = {:.2}x the raw one-way p50; end-to-end p50 = {:.2}x the raw round trip p50",
        b.ratios.median_hop_p50_us, b.ratios.median_hop_over_one_way, b.ratios.end_to_end_p50_over_round_trip_p50
    );
    let _ = writeln!(
        s,
        "deadline misses: 16 ms cycle {}, 100 ms robot link {}",
        b.pipeline.misses.cycle_16ms, b.pipeline.misses.link_100ms
    );
    s
}
