//! Dopamine-modulated STDP (paper Eqs. 5-7, Izhikevich 2007), updated exactly once per cycle (or
//! once per period of several cycles, an option: see "Longer periods").
//!
//! # Units
//! Time constants are in ms, as in the SPEC. The weight equation `s' = c·d` is taken **per
//! second** (SPEC "Known pitfalls": per millisecond every weight hits a bound within 0.1 s):
//! over one step `Δs = learning_rate · c · d · dt_s`. `c` is dimensionless (`A± ` per pairing),
//! `d` is the dopamine level (phasic + tonic), `s` is in mV.
//!
//! # Exact update, one cycle at a time
//! STDP pairings add to the eligibility `c` of a synapse at the step they happen (all-to-all
//! pairing through exponential spike traces; conduction delays are not part of the pairing).
//! Dopamine is released only at cycle starts, so within a cycle `d` is a known pure decay from
//! its value `d₀` at the start. That makes the per-step integration of `s' = c·d` closed-form:
//! at the cycle start every plastic synapse gets `Δs = c₀·K(0)` and `c ← c₀·e^(−T/τc)` (one pass),
//! and a pairing `Δc` at step `k` adds `Δc·K(k)` to `s` and `Δc·e^(−(T−k·dt)/τc)` to `c` at once,
//! where `K(k) = Σ_{m≥k} e^(−(m−k)·dt/τc)·(d_m + tonic)·dt` is computed once per cycle for all
//! synapses. At every cycle end the weights equal the per-step reference ([`reference`]) up to
//! float rounding and clamping at the bounds; within a cycle a weight already holds its
//! end-of-cycle value. A test checks this against the reference.
//!
//! # Longer periods (an option)
//! The same holds for any period in which dopamine only decays. With
//! [`PlasticityConfig::period_cycles`] `= n` the brain calls [`Plasticity::begin_cycle`] once
//! every `n` cycles (this module's "cycle" is then the period of `n·64` steps) and holds back the
//! dopamine released in between until the next period start. The weight pass, the one cost that
//! grows with the number of synapses rather than with spikes, then runs `n` times less often.

use crate::connectivity::Synapses;
use crate::weights::DEFAULT_W_MAX_MV;
use serde::{Deserialize, Serialize};
use tct_interfaces::DT_MS;

/// Parameters of DA-modulated STDP.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlasticityConfig {
    /// Potentiation amplitude per pre-before-post pairing.
    pub a_plus: f32,
    /// Depression amplitude per post-before-pre pairing.
    pub a_minus: f32,
    /// Potentiation window time constant, ms.
    pub tau_plus_ms: f32,
    /// Depression window time constant, ms.
    pub tau_minus_ms: f32,
    /// Eligibility trace time constant, ms.
    pub tau_c_ms: f32,
    /// Dopamine time constant, ms.
    pub tau_d_ms: f32,
    /// Tonic dopamine level added to `d` in the weight equation.
    pub tonic_dopamine: f32,
    /// Scale of `s' = c·d`, mV per (eligibility · dopamine · second).
    pub learning_rate: f32,
    /// Upper weight bound, mV (the lower bound is 0).
    pub w_max_mv: f32,
    /// Optional synaptic normalisation of the sensory pathways.
    pub normalization: Normalization,
    /// Length of a plasticity period in 16 ms cycles (1: every cycle, the exact form). With
    /// `n > 1` the weight pass over every synapse runs once per `n` cycles, and dopamine released
    /// within a period takes effect at the next period start (up to `n − 1` cycles late), so that
    /// the closed form over the period stays exact for that dopamine. An option for speed, with
    /// its own ten-seed table in the README.
    #[serde(default = "one_cycle")]
    pub period_cycles: u32,
    /// An optional annealed learning rate: training starts at a higher rate that decays toward
    /// [`PlasticityConfig::learning_rate`] (see [`RateSchedule`]). None: the rate is constant.
    /// (Always serialised: checkpoints are postcard, which has no field names to miss; TOML
    /// leaves a `None` out by itself.)
    #[serde(default)]
    pub schedule: Option<RateSchedule>,
}

fn one_cycle() -> u32 {
    1
}

/// A learning rate annealed over plastic training ("search then converge", Darken & Moody
/// 1992; annealed step sizes as in stochastic approximation, Robbins & Monro 1951): early
/// catches move the weights fast, later ones at the final rate average the eligibility noise
/// over many catches. At `t` seconds of plastic training (evaluation does not count) the rate
/// is `learning_rate + (initial − learning_rate)·e^(−t/τ)`, taken at each plasticity period's
/// start.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RateSchedule {
    /// Learning rate at the start of training (`t = 0`).
    pub initial: f32,
    /// Time constant of the decay toward `learning_rate`, s of plastic training.
    pub tau_s: f32,
}

/// Synaptic normalisation (an addition to the paper, off in the paper-literal regime).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Normalization {
    /// None: the paper's mechanism alone.
    None,
    /// Each TCR neuron's summed weight onto PY is held at its initial value after every cycle
    /// (by an equal shift of its plastic TCR→PY weights): heterosynaptic competition between
    /// PY_R and PY_L for one sensor neuron (synaptic normalisation, von der Malsburg 1973;
    /// Lazar et al. 2009).
    TcrOutgoing,
}

impl PlasticityConfig {
    /// The SPEC's literal numbers: `A+ = 1.0`, `A− = 1.5`, `τ± = 20 ms`, `τc = 1 s`,
    /// `τd = 0.2 s`, tonic 0.01, bound 3 mV.
    pub const PAPER: PlasticityConfig = PlasticityConfig {
        a_plus: 1.0,
        a_minus: 1.5,
        tau_plus_ms: 20.0,
        tau_minus_ms: 20.0,
        tau_c_ms: 1000.0,
        tau_d_ms: 200.0,
        tonic_dopamine: 0.01,
        learning_rate: 1.0,
        w_max_mv: DEFAULT_W_MAX_MV,
        normalization: Normalization::None,
        period_cycles: 1,
        schedule: None,
    };

    /// The learning rate after `trained_s` seconds of plastic training.
    pub fn rate_at(&self, trained_s: f64) -> f64 {
        let last = f64::from(self.learning_rate);
        match self.schedule {
            None => last,
            Some(RateSchedule { initial, tau_s }) => {
                last + (f64::from(initial) - last) * (-trained_s / f64::from(tau_s)).exp()
            }
        }
    }

    /// Checks ranges.
    pub fn validate(&self) -> Result<(), String> {
        let pos = [
            ("tau_plus_ms", self.tau_plus_ms),
            ("tau_minus_ms", self.tau_minus_ms),
            ("tau_c_ms", self.tau_c_ms),
            ("tau_d_ms", self.tau_d_ms),
            ("w_max_mv", self.w_max_mv),
        ];
        for (name, x) in pos {
            if !(x.is_finite() && x > 0.0) {
                return Err(format!("{name} must be > 0, got {x}"));
            }
        }
        for (name, x) in [("a_plus", self.a_plus), ("a_minus", self.a_minus), ("learning_rate", self.learning_rate)] {
            if !(x.is_finite() && x >= 0.0) {
                return Err(format!("{name} must be >= 0, got {x}"));
            }
        }
        // A concentration: never below zero (the tuned regimes' dopamine goes below zero by the
        // reward baseline, not by the tonic level).
        if !(self.tonic_dopamine.is_finite() && self.tonic_dopamine >= 0.0) {
            return Err(format!("tonic_dopamine must be a finite number >= 0, got {}", self.tonic_dopamine));
        }
        if !(1..=16).contains(&self.period_cycles) {
            return Err(format!("period_cycles must be in [1, 16], got {}", self.period_cycles));
        }
        if let Some(RateSchedule { initial, tau_s }) = self.schedule {
            if !(initial.is_finite() && initial >= 0.0) {
                return Err(format!("schedule.initial must be >= 0, got {initial}"));
            }
            if !(tau_s.is_finite() && tau_s > 0.0) {
                return Err(format!("schedule.tau_s must be > 0, got {tau_s}"));
            }
        }
        Ok(())
    }
}

/// Trace values below this are set to zero: the STDP window is cut where it has fallen to 1 % of
/// its peak (92 ms at τ = 20 ms; the paper's Fig. 9: "effective for about 100 ms"). Zero traces
/// let the pairing loops skip synapses whose partner has been silent, most of them.
pub const TRACE_FLOOR: f32 = 0.01;

/// Exponential spike traces of every neuron, decayed every step and cut at [`TRACE_FLOOR`].
///
/// With `τ+ = τ−` (the default) the potentiation and depression traces are the same numbers, so
/// one array serves both.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct SpikeTraces {
    plus: Vec<f32>,
    /// Empty when the two time constants are equal.
    minus: Vec<f32>,
    decay_plus: f32,
    decay_minus: f32,
}

impl SpikeTraces {
    /// Traces of `n` neurons, all zero.
    pub fn new(n: usize, cfg: &PlasticityConfig) -> SpikeTraces {
        let decay = |tau: f32| (-(DT_MS as f64) / tau as f64).exp() as f32;
        let shared = cfg.tau_plus_ms == cfg.tau_minus_ms;
        SpikeTraces {
            plus: vec![0.0; n],
            minus: if shared { Vec::new() } else { vec![0.0; n] },
            decay_plus: decay(cfg.tau_plus_ms),
            decay_minus: decay(cfg.tau_minus_ms),
        }
    }

    /// Clears every trace.
    pub fn clear(&mut self) {
        self.plus.fill(0.0);
        self.minus.fill(0.0);
    }

    /// The potentiation (presynaptic) traces, by neuron.
    #[inline(always)]
    pub fn plus(&self) -> &[f32] {
        &self.plus
    }

    /// The depression (postsynaptic) traces, by neuron.
    #[inline(always)]
    pub fn minus(&self) -> &[f32] {
        if self.minus.is_empty() { &self.plus } else { &self.minus }
    }

    /// Adds this step's spikes, then decays every trace by one step.
    pub fn advance(&mut self, spikes: &[u16]) {
        let cut = |x: f32| if x < TRACE_FLOOR { 0.0 } else { x };
        for (trace, decay) in [(&mut self.plus, self.decay_plus), (&mut self.minus, self.decay_minus)] {
            if trace.is_empty() {
                continue;
            }
            for &i in spikes {
                trace[i as usize] += 1.0;
            }
            trace.iter_mut().for_each(|x| *x = cut(*x * decay));
        }
    }
}

/// Eligibility traces and the exact per-cycle weight update.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Plasticity {
    cfg: PlasticityConfig,
    traces: SpikeTraces,
    /// `K(k)·learning_rate` for the steps of the current cycle.
    k_rest: Vec<f32>,
    /// `e^(−(T−k·dt)/τc)` for the steps of the current cycle.
    c_to_end: Vec<f32>,
    c_step_decay: f64,
    /// `e^(−k·dt/τd)` for the steps of a cycle.
    d_pow: Vec<f64>,
    /// Step of the cycle, counted by [`Plasticity::on_spikes`].
    k: usize,
    /// The plastic TCR→PY synapses of each TCR neuron and the summed weight normalisation holds.
    norm_targets: Vec<(std::ops::Range<usize>, f32)>,
    /// Plastic training so far, s (the clock of [`PlasticityConfig::schedule`]): each
    /// [`Plasticity::begin_cycle`] adds its period.
    trained_s: f64,
}

impl Plasticity {
    /// Plasticity for `syn` with cycles (periods of [`Plasticity::begin_cycle`]) of `cycle_steps`
    /// steps.
    pub fn new(cfg: PlasticityConfig, syn: &Synapses, cycle_steps: usize) -> Plasticity {
        let dt = DT_MS as f64;
        let c_step_decay = (-dt / cfg.tau_c_ms as f64).exp();
        let mut p = Plasticity {
            cfg,
            traces: SpikeTraces::new(syn.row_start.len() - 1, &cfg),
            k_rest: vec![0.0; cycle_steps],
            c_to_end: (0..cycle_steps).map(|k| c_step_decay.powi((cycle_steps - k) as i32) as f32).collect(),
            c_step_decay,
            d_pow: (0..cycle_steps).map(|k| (-(k as f64) * dt / cfg.tau_d_ms as f64).exp()).collect(),
            k: 0,
            norm_targets: Vec::new(),
            trained_s: 0.0,
        };
        p.reset_normalization(syn);
        p
    }

    /// Takes the current TCR→PY sums as the values normalisation holds.
    pub fn reset_normalization(&mut self, syn: &Synapses) {
        self.norm_targets = tcr_py_sums(syn);
    }

    /// The configuration.
    pub fn config(&self) -> &PlasticityConfig {
        &self.cfg
    }

    /// Plastic training so far, s.
    pub fn trained_s(&self) -> f64 {
        self.trained_s
    }

    /// Sets the plastic training so far (a brain loaded from a file continues its schedule).
    pub fn set_trained_s(&mut self, s: f64) {
        self.trained_s = s;
    }

    /// The learning rate the next period starts with.
    pub fn learning_rate(&self) -> f64 {
        self.cfg.rate_at(self.trained_s)
    }

    /// Clears traces and eligibility (weights are kept).
    pub fn clear(&mut self, syn: &mut Synapses) {
        self.traces.clear();
        syn.weight.clear_eligibility();
        self.k_rest.fill(0.0);
        self.k = 0;
    }

    /// Starts a cycle whose dopamine level (phasic, without tonic) is `d0` at its first step and
    /// decays from there: applies the whole cycle's weight change of the eligibility carried in.
    pub fn begin_cycle(&mut self, d0: f32, syn: &mut Synapses) {
        let n = self.k_rest.len();
        let dt_s = DT_MS as f64 * 1e-3;
        let lr = self.learning_rate();
        self.trained_s += n as f64 * dt_s;
        let mut acc = 0.0f64;
        for k in (0..n).rev() {
            let d = d0 as f64 * self.d_pow[k];
            acc = (d + self.cfg.tonic_dopamine as f64) * dt_s + self.c_step_decay * acc;
            self.k_rest[k] = (acc * lr) as f32;
        }
        let k0 = self.k_rest[0];
        let dec = self.c_step_decay.powi(n as i32) as f32;
        let w_max = self.cfg.w_max_mv;
        // Fixed excitatory synapses never pair, so c = 0 leaves them unchanged.
        for wc in syn.weight.excitatory_pairs_mut().chunks_exact_mut(2) {
            wc[0] = (wc[0] + wc[1] * k0).clamp(0.0, w_max);
            wc[1] *= dec;
        }
        self.k = 0;
    }

    /// Applies the STDP pairings of the neurons that spiked this step, then advances the traces.
    /// Pairs of spikes in the same step cancel out by construction: both sides see the other's
    /// trace before this step's spikes are added. A pairing changes the weight at once by what
    /// it contributes over the rest of the cycle.
    pub fn on_spikes(&mut self, spikes: &[u16], syn: &mut Synapses) {
        let k = self.k.min(self.k_rest.len() - 1);
        let (ks, kc) = (self.k_rest[k], self.c_to_end[k]);
        let w_max = self.cfg.w_max_mv;
        let a_minus = self.cfg.a_minus;
        let a_plus = self.cfg.a_plus;
        let (x_plus, y_minus) = (self.traces.plus(), self.traces.minus());
        // One `[w, c]` pair a synapse: one bounds check a pairing, not one a value.
        let (wc, _) = syn.weight.excitatory_pairs_mut().as_chunks_mut::<2>();
        for &i in spikes {
            let i = i as usize;
            // i as presynaptic: post-before-pre pairings depress.
            // (Inhibitory neurons have no plastic row; their rows lie past the pairs.)
            let row = syn.row_start[i] as usize..syn.plastic_end[i] as usize;
            let pairs = if row.is_empty() { &mut [][..] } else { &mut wc[row.clone()] };
            for (&j, p) in syn.post[row].iter().zip(pairs) {
                let dc = -a_minus * y_minus[j as usize];
                p[1] += dc * kc;
                p[0] = (p[0] + dc * ks).clamp(0.0, w_max);
            }
            // i as postsynaptic: pre-before-post pairings potentiate.
            let (lo, hi) = (syn.in_start[i] as usize, syn.in_start[i + 1] as usize);
            for s in &syn.incoming[lo..hi] {
                let dc = a_plus * x_plus[s.pre()];
                let p = &mut wc[s.synapse()];
                p[1] += dc * kc;
                p[0] = (p[0] + dc * ks).clamp(0.0, w_max);
            }
        }
        self.traces.advance(spikes);
        self.k += 1;
    }

    /// Ends a cycle: applies the optional normalisation.
    pub fn end_cycle(&mut self, syn: &mut Synapses) {
        if self.cfg.normalization == Normalization::TcrOutgoing {
            self.normalize(syn);
        }
    }

    fn normalize(&self, syn: &mut Synapses) {
        let w_max = self.cfg.w_max_mv;
        let pairs = syn.weight.excitatory_pairs_mut();
        // Each TCR neuron's sum is a sequential float sum, latency-bound when done one neuron
        // after the other; NORM_LANES neurons summed side by side give the same sums, faster.
        for block in self.norm_targets.chunks(NORM_LANES) {
            let mut open = [false; NORM_LANES];
            open[..block.len()].fill(true);
            // An equal shift; repeated only when a bound absorbed part of it.
            for _ in 0..4 {
                let sums = interleaved_sums(pairs, block);
                for (lane, (range, target)) in block.iter().enumerate() {
                    if !open[lane] {
                        continue;
                    }
                    let shift = (target - sums[lane]) / range.len() as f32;
                    if shift.abs() < 1e-6 {
                        open[lane] = false;
                        continue;
                    }
                    let mut clamped = false;
                    for wc in pairs[2 * range.start..2 * range.end].chunks_exact_mut(2) {
                        let x = wc[0] + shift;
                        wc[0] = x.clamp(0.0, w_max);
                        clamped |= wc[0] != x;
                    }
                    open[lane] = clamped;
                }
                if !open.contains(&true) {
                    break;
                }
            }
        }
    }
}

/// TCR neurons whose normalisation sums are computed side by side.
const NORM_LANES: usize = 8;

/// The weight sums of `block`'s ranges of `pairs` (`[w, c]` pairs), each summed in synapse order
/// from −0 (as `Iterator::sum` does), so each equals `range.map(|s| w[s]).sum::<f32>()` bit for
/// bit.
fn interleaved_sums(pairs: &[f32], block: &[(std::ops::Range<usize>, f32)]) -> [f32; NORM_LANES] {
    let mut sums = [-0.0f32; NORM_LANES];
    let len = block.first().map_or(0, |(r, _)| r.len());
    if block.len() == NORM_LANES && block.iter().all(|(r, _)| r.len() == len) {
        let lanes: [&[f32]; NORM_LANES] = std::array::from_fn(|l| &pairs[2 * block[l].0.start..][..2 * len]);
        for k in 0..len {
            for (sum, lane) in sums.iter_mut().zip(&lanes) {
                *sum += lane[2 * k];
            }
        }
    } else {
        for (sum, (range, _)) in sums.iter_mut().zip(block) {
            *sum = pairs[2 * range.start..2 * range.end].iter().step_by(2).sum();
        }
    }
    sums
}

/// The plastic synapses of TCR neuron `pre` onto PY (rows are sorted by target and PY follows
/// TCR, so they are one contiguous run).
fn tcr_py_plastic(syn: &Synapses, pre: usize) -> std::ops::Range<usize> {
    use tct_interfaces::Group;
    let py = Group::PyR.range().start..Group::PyL.range().end;
    let row = syn.plastic_row(pre);
    let start = row.clone().find(|&s| py.contains(&(syn.post[s] as usize))).unwrap_or(row.end);
    let end = (start..row.end).find(|&s| !py.contains(&(syn.post[s] as usize))).unwrap_or(row.end);
    start..end
}

fn tcr_py_sums(syn: &Synapses) -> Vec<(std::ops::Range<usize>, f32)> {
    use tct_interfaces::Group;
    (Group::TcrR.range().start..Group::TcrL.range().end)
        .map(|pre| tcr_py_plastic(syn, pre))
        .filter(|r| !r.is_empty())
        .map(|r| (r.clone(), r.map(|s| syn.weight[s]).sum()))
        .collect()
}

/// Per-step reference integration of the same equations, for tests and for checking the per-cycle
/// form: every step `c` gets its pairings, `s += lr·c·(d + tonic)·dt`, then `c` and `d` decay.
pub mod reference {
    use super::PlasticityConfig;
    use tct_interfaces::DT_MS;

    /// One synapse integrated step by step.
    #[derive(Debug, Clone, Copy)]
    pub struct Synapse {
        /// Eligibility.
        pub c: f64,
        /// Weight, mV.
        pub s: f64,
    }

    impl Synapse {
        /// Advances one step with the pairing increment `dc` of this step, dopamine `d` and
        /// learning rate `lr` (`cfg.learning_rate`, or the schedule's rate of the period).
        pub fn step(&mut self, cfg: &PlasticityConfig, lr: f64, dc: f64, d: f64) {
            let dt = DT_MS as f64;
            self.c += dc;
            self.s += lr * self.c * (d + cfg.tonic_dopamine as f64) * dt * 1e-3;
            self.s = self.s.clamp(0.0, cfg.w_max_mv as f64);
            self.c *= (-dt / cfg.tau_c_ms as f64).exp();
        }
    }
}

#[cfg(test)]
mod tests;
