//! The tct-brain process: sensor frame and reward in, spike counts out.
//!
//! It joins the sensor frame and the dopamine release of the same cycle, runs one 16 ms cycle
//! and publishes the spike counts. The episode tag of each cycle says which brain runs: the
//! brain being trained, or, for an evaluation trial, a frozen copy of the untrained brain, the
//! trained brain or its direction control, reset and reseeded for the trial exactly as the
//! one-process experiment does.

use crate::brain_file::BrainFile;
use crate::series::{SeriesRecorder, weight_histogram};
use crate::{Brain, BrainConfig, NetworkSpec};
use anyhow::{Context, Result};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;
use tct_interfaces::msg::{
    BrainStats, Episodic, Message, Metric, Phase, ProcessKind, RewardSignal, RunState, SensorFrame, SpikeCounts, now_ns,
};
use tct_interfaces::{CYCLE_S, GROUPS, Pathway, services, stream_seed, streams};
use tct_runtime::event_loop::Flow;
use tct_runtime::stage::{CYCLE_NS, IdleGuard, event_loop};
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
    /// Save the brain here when the run ends.
    #[arg(long)]
    pub save_brain: Option<PathBuf>,
    /// Network description instead of the shipped Table III file.
    #[arg(long)]
    pub network: Option<PathBuf>,
    /// Sampling period of the training time series, simulated s.
    #[arg(long, default_value_t = tct_interfaces::defaults::SAMPLE_EVERY_S)]
    pub sample_every_s: f64,
}

/// The starting brain: loaded from a file or freshly wired from the seed.
pub fn initial_brain(
    cfg: BrainConfig,
    seed: u64,
    load: Option<&std::path::Path>,
    network: Option<&std::path::Path>,
) -> Result<Brain> {
    if let Some(path) = load {
        let file = BrainFile::load(path, cfg.plasticity.w_max_mv)?;
        return Ok(Brain::from_parts(cfg, file.params, file.synapses, seed)?);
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
}

/// Which brain a cycle runs on.
struct Brains {
    seed: u64,
    main: Brain,
    control: Option<Brain>,
    eval: Option<Brain>,
    phase: Phase,
    series: Option<SeriesRecorder>,
    sample_every_s: f64,
    trained_cycles: u64,
    train_wall_s: f64,
    train_started: Option<Instant>,
}

impl Brains {
    fn active(&mut self) -> &mut Brain {
        match (self.phase.is_evaluation(), self.eval.as_mut()) {
            (true, Some(b)) => b,
            _ => &mut self.main,
        }
    }

    fn end_training(&mut self) {
        if let Some(mut s) = self.series.take() {
            s.finish(&self.main, 0);
            self.series = Some(s);
        }
        if let Some(t) = self.train_started.take() {
            self.train_wall_s += t.elapsed().as_secs_f64();
        }
    }

    /// Reacts to an episode start.
    fn start(&mut self, phase: Phase, trial_seed: u64) {
        if self.phase == Phase::Train && phase != Phase::Train {
            self.end_training();
        }
        self.phase = phase;
        match phase {
            Phase::Train => {
                self.main.set_plastic(true);
                if self.series.is_none() {
                    self.series = Some(SeriesRecorder::new(self.sample_every_s));
                }
                self.train_started = Some(Instant::now());
            }
            Phase::Run => self.main.set_plastic(false),
            Phase::EvalBefore | Phase::EvalAfter | Phase::EvalControl => {
                self.main.set_plastic(false);
                let source = if phase == Phase::EvalControl {
                    let seed = self.seed;
                    let main = &self.main;
                    self.control.get_or_insert_with(|| {
                        let mut c = main.clone();
                        c.shuffle_tcr_to_py(stream_seed(seed, streams::CONTROL));
                        c
                    })
                } else {
                    &self.main
                };
                let mut b = source.clone();
                b.set_plastic(false);
                b.reset_state();
                b.reseed(trial_seed);
                self.eval = Some(b);
            }
        }
    }
}

/// Runs the process.
pub fn run(args: &Args) -> Result<()> {
    let common = &args.common;
    let cfg: BrainConfig = config_section(&common.config, "brain")?;
    cfg.validate()?;
    let brain = initial_brain(cfg, args.seed, args.load_brain.as_deref(), args.network.as_deref())?;
    anyhow::ensure!(args.sample_every_s > 0.0, "--sample-every-s must be > 0");
    let weights_before = brain.pathway_weights();
    common.pin()?;
    let kind = ProcessKind::TctBrain;
    let ipc = Ipc::new(&common.prefix, kind.name())?;
    let frames = ipc.receiver::<SensorFrame>(&services::SENSOR_FRAME)?;
    let rewards = ipc.receiver::<RewardSignal>(&services::REWARD)?;
    let mut tx = ipc.sender::<SpikeCounts>(&services::SPIKES)?;
    let mut brain_stats = ipc.sender::<BrainStats>(&services::BRAIN_STATS)?;
    let mut stats = StatsPublisher::new(&ipc, kind, common.stats_every_ms)?;
    let mut metrics = Metrics::default();
    let mut c = Counters::default();
    let mut idle = IdleGuard::new(common);
    let mut brains = Brains {
        seed: args.seed,
        main: brain,
        control: None,
        eval: None,
        phase: Phase::Train,
        series: None,
        sample_every_s: args.sample_every_s,
        trained_cycles: 0,
        train_wall_s: 0.0,
        train_started: None,
    };
    let mut frame: Option<(SensorFrame, u64)> = None;
    let mut reward: Option<(RewardSignal, u64)> = None;
    let mut window = ([0u64; 9], 0.0f64, 0u64);
    let mut stopped = false;
    tct_runtime::announce_ready(kind);
    let ended = event_loop(common).run(&ipc, &[&frames.listener, &rewards.listener], || {
        let mut got_input = false;
        loop {
            let mut any = false;
            while let Some(f) = frames.try_recv()? {
                let now = now_ns();
                metrics.record_span(Metric::HopSensorBrain, f.header.sent_ns, now);
                if frame.is_some() {
                    c.dropped += 1;
                }
                frame = Some((f, now));
                any = true;
            }
            while let Some(r) = rewards.try_recv()? {
                let now = now_ns();
                metrics.record_span(Metric::HopDopamineBrain, r.header.sent_ns, now);
                if reward.is_some() {
                    c.dropped += 1;
                }
                reward = Some((r, now));
                any = true;
            }
            got_input |= any;
            let (Some((f, tf)), Some((r, tr))) = (frame, reward) else { break };
            if f.header.cycle != r.header.cycle {
                // The older of the two will never get its partner: drop it.
                c.dropped += 1;
                if f.header.cycle < r.header.cycle {
                    frame = None;
                } else {
                    reward = None;
                }
                continue;
            }
            frame = None;
            reward = None;
            let t0 = tf.max(tr);
            let ep = *f.episode();
            let mut out = SpikeCounts { header: f.header().forward(), episode: ep, ..SpikeCounts::default() };
            if ep.stops() {
                tx.send(out)?;
                stopped = true;
                break;
            }
            if ep.starts() {
                brains.start(ep.phase(), ep.seed);
            }
            let spikes = brains.active().run_cycle(&f.tcr_currents(), r.release());
            out.groups = spikes.0;
            tx.send(out)?;
            let t1 = now_ns();
            metrics.record_span(Metric::Processing, t0, t1);
            if t1.saturating_sub(t0) > CYCLE_NS {
                c.cycle_misses += 1;
            }
            c.cycles += 1;
            c.last = f.header;
            c.phase = ep.phase;
            c.sim_s += CYCLE_S;
            if brains.phase == Phase::Train {
                brains.trained_cycles += 1;
                let main = &brains.main;
                if let Some(s) = brains.series.as_mut() {
                    s.push(main, &spikes, 0);
                }
            }
            for (w, s) in window.0.iter_mut().zip(spikes.0) {
                *w += u64::from(s);
            }
            window.1 += f64::from(brains.active().dopamine());
            window.2 += 1;
        }
        idle.check(got_input, "sensor frame or reward")?;
        if Instant::now() >= stats.due() && window.2 > 0 {
            let secs = window.2 as f64 * CYCLE_S;
            let mut rates = [0.0f32; 9];
            for (g, r) in GROUPS.iter().zip(rates.iter_mut()) {
                *r = (window.0[g.index()] as f64 / secs / g.count() as f64) as f32;
            }
            let b = brains.active();
            brain_stats.send(BrainStats {
                header: c.last,
                sim_s: c.sim_s,
                weights_mv: b.pathway_weights(),
                rates_hz: rates,
                dopamine: (window.1 / window.2 as f64) as f32,
                phase: c.phase,
                plastic: u8::from(brains.phase == Phase::Train),
                reserved: [0; 2],
            })?;
            window = ([0; 9], 0.0, 0);
        }
        stats.tick(&c, &metrics)?;
        Ok(if stopped { Flow::Stop } else { Flow::Continue { wake_at: Some(stats.due()), got_input } })
    })?;
    if brains.phase == Phase::Train {
        brains.end_training();
    }
    brains.main.set_plastic(false);
    let main = &brains.main;
    if let Some(path) = &args.save_brain {
        let config: toml::Table =
            toml::from_str(&std::fs::read_to_string(&common.config)?).context("re-reading the configuration")?;
        let meta = serde_json::json!({
            "seed": args.seed,
            "train_sim_s": brains.trained_cycles as f64 * CYCLE_S,
            "config": config,
            "ended": ended.name(),
        });
        BrainFile { meta: meta.to_string(), params: main.neuron_params(), synapses: main.synapses().clone() }
            .save(path)?;
    }
    stats.publish(&c, &metrics, RunState::Finished)?;
    if let Some(path) = &common.summary {
        let result = BrainResult {
            weights_sha256: main.weights_sha256(),
            weights_before_mv: pathway_map(weights_before),
            weights_mv: pathway_map(main.pathway_weights()),
            weight_histogram: weight_histogram(main),
            trained_cycles: brains.trained_cycles,
            train_wall_s: brains.train_wall_s,
            samples: brains.series.as_ref().map(|s| s.samples.clone()).unwrap_or_default(),
        };
        let result = serde_json::to_value(result).context("encoding the brain's result")?;
        summary(kind, ended.name(), &c, &metrics, result).write(path)?;
    }
    Ok(())
}
