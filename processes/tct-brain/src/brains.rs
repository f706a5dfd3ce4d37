//! Which brain a cycle of the pipeline runs on, and the cycle itself: the brain process's
//! computation, plain code that a unit test drives without iceoryx2.
//!
//! The episode tag of each cycle says which brain runs: the brain being trained, or, for an
//! evaluation trial, a frozen copy of the untrained brain, the trained brain or its direction
//! control, reset and reseeded for the trial exactly as the one-process experiment does.

use crate::Brain;
use crate::series::{ActivityWindow, SeriesRecorder};
use std::time::Instant;
use tct_interfaces::msg::{BrainStats, Header, Phase, RewardSignal, SensorFrame};
use tct_interfaces::{CycleSpikes, stream_seed, streams};

/// The brain being trained, the frozen copies the evaluations run on, and what the training
/// records.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Brains {
    seed: u64,
    main: Brain,
    control: Option<Brain>,
    eval: Option<Brain>,
    phase: Phase,
    series: Option<SeriesRecorder>,
    sample_every_s: f64,
    trained_cycles: u64,
    train_wall_s: f64,
    /// Not in a checkpoint: a restored training times itself from its restart, on top of the
    /// `train_wall_s` the checkpoint carries ([`Brains::fold_train_wall`] before each).
    #[serde(skip)]
    train_started: Option<Instant>,
    /// Activity since the last periodic statistics.
    window: ActivityWindow,
}

impl Brains {
    /// Starting from `main`; `seed` is the experiment's (the direction control's shuffle),
    /// `sample_every_s` the training time series' period, simulated s.
    pub fn new(main: Brain, seed: u64, sample_every_s: f64) -> Brains {
        Brains {
            seed,
            main,
            control: None,
            eval: None,
            phase: Phase::Train,
            series: None,
            sample_every_s,
            trained_cycles: 0,
            train_wall_s: 0.0,
            train_started: None,
            window: ActivityWindow::default(),
        }
    }

    /// The brain being trained.
    pub fn main(&self) -> &Brain {
        &self.main
    }

    /// Cycles trained so far.
    pub fn trained_cycles(&self) -> u64 {
        self.trained_cycles
    }

    /// Wall time of the training so far, s (up to the last end of a training phase).
    pub fn train_wall_s(&self) -> f64 {
        self.train_wall_s
    }

    /// Adds the training's wall time since it started or was last folded to `train_wall_s`
    /// and goes on timing from now: before a checkpoint, so that it carries the training's wall
    /// time so far (a resumed run's `train_wall_s` used to be that of its last launch alone, or 0).
    pub fn fold_train_wall(&mut self) {
        if let Some(t) = self.train_started.replace(Instant::now()) {
            self.train_wall_s += t.elapsed().as_secs_f64();
        } else {
            self.train_started = None;
        }
    }

    /// After a restore from a checkpoint: a training in progress goes on timing from now.
    pub fn restored(&mut self) {
        self.train_started = (self.phase == Phase::Train).then(Instant::now);
    }

    /// The training's time series so far.
    pub fn samples(&self) -> &[crate::series::Sample] {
        self.series.as_ref().map_or(&[], |s| &s.samples)
    }

    /// [`Brain::warm_caches`] of the brain the next cycle runs on.
    pub fn warm_caches(&self) -> u64 {
        self.next_brain().warm_caches()
    }

    /// The brain the next cycle runs on (in this phase).
    pub fn next_brain(&self) -> &Brain {
        match (self.phase.is_evaluation(), self.eval.as_ref()) {
            (true, Some(b)) => b,
            _ => &self.main,
        }
    }

    /// The brain the next cycle runs on, to change (the pre-wake's rehearsal in place).
    pub(crate) fn next_brain_mut(&mut self) -> &mut Brain {
        self.active()
    }

    fn active(&mut self) -> &mut Brain {
        match (self.phase.is_evaluation(), self.eval.as_mut()) {
            (true, Some(b)) => b,
            _ => &mut self.main,
        }
    }

    fn end_training(&mut self) {
        if let Some(s) = self.series.as_mut() {
            s.finish(&self.main, 0);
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

    /// Runs the cycle of a sensor frame and the reward of the same cycle on the brain its
    /// episode names; `None` for the stop message, which runs nothing.
    pub fn step(&mut self, frame: &SensorFrame, reward: &RewardSignal) -> Option<CycleSpikes> {
        let ep = frame.episode;
        if ep.stops() {
            return None;
        }
        if ep.starts() {
            self.start(ep.phase(), ep.seed);
        }
        Some(self.active().run_cycle(&frame.tcr_currents(), reward.release()))
    }

    /// The bookkeeping of a cycle [`Brains::step`] ran, once its spikes are on their way: the
    /// training's count and time series, the window of the periodic statistics.
    pub fn record(&mut self, spikes: &CycleSpikes) {
        if self.phase == Phase::Train {
            self.trained_cycles += 1;
            if let Some(s) = self.series.as_mut() {
                s.push(&self.main, spikes, 0);
            }
        }
        let dopamine = self.active().dopamine();
        self.window.push(spikes, dopamine);
    }

    /// The periodic statistics of the cycles since the last ones (none if there were none);
    /// `last` is the header of the last cycle, `sim_s` the simulated time, `phase` the phase
    /// now.
    pub fn take_stats(&mut self, last: Header, sim_s: f64, phase: u8) -> Option<BrainStats> {
        if self.window.cycles() == 0 {
            return None;
        }
        let w = std::mem::take(&mut self.window);
        Some(BrainStats {
            header: last,
            sim_s,
            weights_mv: self.active().pathway_weights(),
            rates_hz: w.rates_hz(),
            dopamine: w.mean_dopamine(),
            phase,
            plastic: u8::from(self.phase == Phase::Train),
            reserved: [0; 2],
        })
    }

    /// Ends the run: closes a training in progress and freezes the brain.
    pub fn finish(&mut self) {
        if self.phase == Phase::Train {
            self.end_training();
        }
        self.main.set_plastic(false);
    }
}

#[cfg(test)]
pub(crate) mod tests;
