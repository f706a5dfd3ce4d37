//! The tct-brain process: sensor frame and reward in, spike counts out.
//!
//! It joins the sensor frame and the dopamine release of the same cycle ([`crate::pairing`]),
//! runs one 16 ms cycle on the brain the episode names ([`crate::brains`]) and publishes the
//! spike counts. This file holds the command line, the starting brain, the result and the ports
//! around that computation.

use crate::brain_file::BrainFile;
use crate::brains::Brains;
use crate::pairing::Pairing;
use crate::rehearsal::{Rehearsal, WarmUp};
use crate::series::weight_histogram;
use crate::{Brain, BrainConfig, NetworkSpec};
use anyhow::{Context, Result};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;
use tct_interfaces::msg::{
    BrainStats, Message, Metric, ProcessKind, RewardSignal, RunState, SensorFrame, SpikeCounts, now_ns,
};
use tct_interfaces::{CYCLE_S, Pathway, services};
use tct_runtime::event_loop::{Ended, Flow};
use tct_runtime::stage::{IdleGuard, count_processed, event_loop};
use tct_runtime::stats::summary;
use tct_runtime::{CommonArgs, Counters, Ipc, Metrics, StatsPublisher, config_section};

/// Command line of the process (the launcher starts it).
#[derive(Debug, clap::Parser)]
#[command(
    name = "tct-brain",
    version,
    args_override_self = true,
    about = "Pipeline stage: the TCT spiking network (1090 neurons, DA-STDP)"
)]
pub struct Args {
    /// Options every process takes.
    #[command(flatten)]
    pub common: CommonArgs,
    /// Experiment seed (wiring, babbling, the direction control's shuffle).
    #[arg(long, default_value_t = tct_interfaces::defaults::SEED)]
    pub seed: u64,
    /// Start from a saved brain instead of a freshly wired one.
    #[arg(long)]
    pub load_brain: Option<PathBuf>,
    /// Save the brain here when the run ends; a run stopped by a signal (Ctrl-C, SIGTERM, its
    /// launcher's death) saves it beside, as NAME.partial.EXT (`brain.partial.tctbrain`), so a
    /// part-trained brain never takes the trained one's name.
    #[arg(long)]
    pub save_brain: Option<PathBuf>,
    /// Network description instead of the shipped Table III file.
    #[arg(long)]
    pub network: Option<PathBuf>,
    /// Sampling period of the training time series, simulated s.
    #[arg(long, default_value_t = tct_interfaces::defaults::SAMPLE_EVERY_S)]
    pub sample_every_s: f64,
    /// What the wall clock's pre-wake does before the next cycle (with --prewake-us): a cycle
    /// on the last input taken back (`rehearse`: a frozen brain's own cycle with everything it
    /// changed put back, a plastic brain's on a scratch copy, then its own state read through),
    /// the read alone (`caches`), or nothing. Never changes the results.
    #[arg(long, value_enum, default_value_t = WarmUp::Rehearse)]
    pub warm_up: WarmUp,
}

/// The starting brain: loaded from a file or freshly wired from the seed.
pub fn initial_brain(
    cfg: BrainConfig,
    seed: u64,
    load: Option<&std::path::Path>,
    network: Option<&std::path::Path>,
) -> Result<Brain> {
    if let Some(path) = load {
        return Ok(BrainFile::load(path, cfg.plasticity.w_max_mv)?.into_brain(cfg, seed)?);
    }
    let spec = match network {
        Some(path) => {
            let text =
                std::fs::read_to_string(path).with_context(|| format!("reading network file {}", path.display()))?;
            NetworkSpec::parse(&text).with_context(|| format!("network file {}", path.display()))?
        }
        None => NetworkSpec::default_spec(),
    };
    Ok(Brain::new(cfg, &spec, seed)?)
}

/// The four pathway weights by name.
pub fn pathway_map(w: [f32; 4]) -> BTreeMap<String, f32> {
    Pathway::ALL.map(|p| p.name().to_string()).into_iter().zip(w).collect()
}

/// What the brain process reports at the end (its summary's `result`), read back strictly by
/// the launcher: a renamed or missing field is an error there, never a silent default.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BrainResult {
    /// SHA-256 of the weights at the end, hex.
    pub weights_sha256: String,
    /// Mean weight per pathway before the run, mV.
    pub weights_before_mv: BTreeMap<String, f32>,
    /// Mean weight per pathway at the end, mV.
    pub weights_mv: BTreeMap<String, f32>,
    /// Histogram of the plastic weights at the end.
    pub weight_histogram: crate::series::Histogram,
    /// Cycles trained.
    pub trained_cycles: u64,
    /// Wall time of the training, s.
    pub train_wall_s: f64,
    /// The training's time series (empty unless sampled).
    pub samples: Vec<crate::series::Sample>,
    /// Cycles the pre-wake rehearsed, in place or on the scratch copy (`--warm-up rehearse` on
    /// the wall clock; they change nothing above).
    pub rehearsed_cycles: u64,
    /// Rehearsals in place the input stopped part way (the pre-wake rehearses again while it
    /// waits; the input does not wait for a rehearsal to end).
    #[serde(default)]
    pub rehearsals_stopped: u64,
}

/// A rehearsal yields the core at every this many of its checks for the input (one every
/// [`crate::brain::STOP_EVERY_STEPS`] steps).
const YIELD_EVERY_STOP_CHECKS: u32 = 4;

/// Runs the process.
pub fn run(args: &Args) -> Result<()> {
    let common = &args.common;
    let cfg: BrainConfig = config_section(&common.config, "brain")?;
    cfg.validate()?;
    let brain = initial_brain(cfg, args.seed, args.load_brain.as_deref(), args.network.as_deref())?;
    anyhow::ensure!(args.sample_every_s > 0.0, "--sample-every-s must be > 0");
    let mut weights_before = brain.pathway_weights();
    common.pin()?;
    let kind = ProcessKind::TctBrain;
    let ipc = Ipc::new(&common.prefix, kind.name())?;
    let frames = ipc.receiver::<SensorFrame>(&services::SENSOR_FRAME)?;
    let rewards = ipc.receiver::<RewardSignal>(&services::REWARD)?;
    let tx = std::cell::RefCell::new(ipc.sender::<SpikeCounts>(&services::SPIKES)?);
    let mut brain_stats = ipc.sender::<BrainStats>(&services::BRAIN_STATS)?;
    let mut stats = StatsPublisher::new(&ipc, kind, common.stats_every_ms)?;
    let mut metrics = Metrics::default();
    let mut c = Counters::default();
    let mut idle = IdleGuard::new(common);
    let mut brains = Brains::new(brain, args.seed, args.sample_every_s);
    // A checkpoint holds the counters, every brain and what the result compares against.
    let mut ck = common.checkpoint.writer(kind)?;
    if let Some((_, (counters, restored, before))) = common.checkpoint.restore::<(Counters, Brains, [f32; 4])>(kind)? {
        (c, brains, weights_before) = (counters, restored, before);
        brains.restored();
    }
    let brains = std::cell::RefCell::new(brains);
    let mut pairing = Pairing::default();
    let mut stopped = false;
    common.enter_realtime()?;
    tct_runtime::announce_ready(kind);
    let warmth = std::cell::Cell::new(0u64);
    // A rehearsal is for the wall clock's pre-wake; in lockstep the next frame comes as soon as
    // the cycle is done (the pre-wake of the timed statistics reads the state, as before).
    let prewakes = common.clock == tct_runtime::Clock::Wall && common.prewake_us > 0;
    let warm_up = if !prewakes && args.warm_up == WarmUp::Rehearse { WarmUp::Caches } else { args.warm_up };
    let rehearsal = std::cell::RefCell::new(Rehearsal::new(warm_up));
    // A rehearsal stops where the real input comes, and lets any other process waiting at its
    // priority have the core every 16 steps (about 14 µs; the stages' pre-wakes spin at the
    // same lowest priority, on the same cores).
    let asked = std::cell::Cell::new(0u32);
    let input_came = || {
        asked.set(asked.get().wrapping_add(1));
        if asked.get().is_multiple_of(YIELD_EVERY_STOP_CHECKS) {
            std::thread::yield_now();
        }
        frames.has_pending() || rewards.has_pending()
    };
    let ended = event_loop(common).run_with_spin(
        &ipc,
        &[&frames, &rewards],
        || {
            let (mut brains, mut tx) = (brains.borrow_mut(), tx.borrow_mut());
            let mut got_input = false;
            loop {
                while let Some(f) = frames.try_recv()? {
                    let now = now_ns();
                    metrics.record_span(Metric::HopSensorBrain, f.header.sent_ns, now);
                    c.dropped += u64::from(pairing.frame(f, now));
                    got_input = true;
                }
                while let Some(r) = rewards.try_recv()? {
                    let now = now_ns();
                    metrics.record_span(Metric::HopDopamineBrain, r.header.sent_ns, now);
                    c.dropped += u64::from(pairing.reward(r, now));
                    got_input = true;
                }
                let Some((f, r, mut t0)) = pairing.take(&mut c.dropped) else { break };
                if ck.due(f.header.cycle) {
                    // (Its write is not the cycle's processing time.)
                    brains.fold_train_wall();
                    ck.write(f.header.cycle, || Ok((c, brains.clone(), weights_before)))?;
                    t0 = now_ns();
                }
                let mut out =
                    SpikeCounts { header: f.header().forward(), episode: f.episode, ..SpikeCounts::default() };
                let cycle_start = now_ns();
                let stepped = brains.step(&f, &r);
                let cycle_end = now_ns();
                let Some(spikes) = stepped else {
                    tx.send(out)?;
                    stopped = true;
                    break;
                };
                out.groups = spikes.0;
                tx.send(out)?;
                count_processed(&mut c, &mut metrics, &f, t0, now_ns());
                metrics.record_span(Metric::BrainCycle, cycle_start, cycle_end);
                c.sim_s += CYCLE_S;
                brains.record(&spikes);
                // Outside the processing time: a new copy now and then is no part of the cycle.
                rehearsal.borrow_mut().after_cycle(&brains, &f.tcr_currents(), r.release());
            }
            idle.check(got_input, "sensor frame or reward")?;
            if Instant::now() >= stats.due()
                && let Some(s) = brains.take_stats(c.last, c.sim_s, c.phase)
            {
                brain_stats.send(s)?;
            }
            stats.tick(&c, &metrics)?;
            Ok(if stopped { Flow::Stop } else { Flow::Continue { wake_at: Some(stats.due()), got_input } })
        },
        || {
            warmth.set(warmth.get() ^ rehearsal.borrow_mut().run(&mut brains.borrow_mut(), input_came));
            if warm_up == WarmUp::Rehearse {
                // The send path too: a sample loaned and handed back unsent.
                tx.borrow_mut().rehearse();
            }
        },
        || warmth.set(warmth.get() ^ rehearsal.borrow_mut().run_again(&mut brains.borrow_mut(), input_came)),
    )?;
    std::hint::black_box(warmth.get());
    let checkpoints = ck.finish()?;
    let mut brains = brains.into_inner();
    brains.finish();
    let main = brains.main();
    if let Some(path) = &args.save_brain {
        let config: toml::Table =
            toml::from_str(&std::fs::read_to_string(&common.config)?).context("re-reading the configuration")?;
        let meta = serde_json::json!({
            "seed": args.seed,
            "train_sim_s": brains.trained_cycles() as f64 * CYCLE_S,
            "config": config,
            "ended": ended.name(),
        });
        let path = match ended {
            Ended::Finished => path.clone(),
            Ended::Interrupted => partial_path(path),
        };
        BrainFile::of(main, meta).save(&path)?;
    }
    stats.publish(&c, &metrics, RunState::Finished)?;
    if let Some(path) = &common.summary {
        let result = BrainResult {
            weights_sha256: main.weights_sha256(),
            weights_before_mv: pathway_map(weights_before),
            weights_mv: pathway_map(main.pathway_weights()),
            weight_histogram: weight_histogram(main),
            trained_cycles: brains.trained_cycles(),
            train_wall_s: brains.train_wall_s(),
            samples: brains.samples().to_vec(),
            rehearsed_cycles: rehearsal.borrow().rehearsed,
            rehearsals_stopped: rehearsal.borrow().stopped,
        };
        let result = serde_json::to_value(result).context("encoding the brain's result")?;
        tct_runtime::Summary { checkpoints, ..summary(kind, ended.name(), &c, &metrics, result) }.write(path)?;
    }
    Ok(())
}

/// Where a run stopped by a signal saves the brain asked for at `path`: `NAME.partial.EXT`
/// beside it (`brain.tctbrain` → `brain.partial.tctbrain`).
pub fn partial_path(path: &std::path::Path) -> PathBuf {
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let name = match path.extension() {
        Some(ext) => format!("{stem}.partial.{}", ext.to_string_lossy()),
        None => format!("{stem}.partial"),
    };
    path.with_file_name(name)
}
