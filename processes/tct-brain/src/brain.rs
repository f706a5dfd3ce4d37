//! The brain: the network, its inputs, plasticity and dopamine, advanced one 16 ms cycle at a
//! time. Pure computation: no I/O, no threads, all randomness from the seed given to [`Brain::new`].

use crate::babbling::{Babbling, BabblingConfig};
use crate::connectivity::{NetworkSpec, Synapses};
use crate::error::BrainError;
use crate::neuron::{self, IzhikevichParams, V_INIT_MV};
use crate::stdp::{Plasticity, PlasticityConfig, RateSchedule};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use tct_interfaces::{
    CycleSpikes, DT_MS, DopamineRelease, GROUPS, Group, N_NEURONS, Pathway, STEPS_PER_CYCLE, TcrCurrents,
};

/// Everything about the brain's dynamics that is not the wiring.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BrainConfig {
    /// Conduction delay of every synapse, ms (a multiple of 0.25 ms, at least one step).
    pub delay_ms: f32,
    /// DA-modulated STDP.
    pub plasticity: PlasticityConfig,
    /// Motor babbling.
    pub babbling: BabblingConfig,
}

impl BrainConfig {
    /// Checks every value.
    pub fn validate(&self) -> Result<(), BrainError> {
        if !(self.delay_ms >= DT_MS && self.delay_ms <= 20.0) {
            return Err(BrainError::Config(format!("delay_ms must be in [{DT_MS}, 20], got {}", self.delay_ms)));
        }
        self.plasticity.validate().map_err(BrainError::Config)?;
        self.babbling.validate().map_err(BrainError::Config)
    }

    fn delay_steps(&self) -> usize {
        ((self.delay_ms / DT_MS).round() as usize).max(1)
    }
}

pub use tct_interfaces::stream_seed;

/// A rehearsal's cycle asks whether to stop before every this many steps (so that the real
/// input waits at most this many steps of it, about 3 µs).
pub const STOP_EVERY_STEPS: usize = 4;

/// Generator streams of the brain.
const STREAM_WIRING: u64 = 1;
const STREAM_BABBLING: u64 = 2;

/// The TCT brain.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Brain {
    cfg: BrainConfig,
    /// Parameters of each neuron.
    params: Vec<IzhikevichParams>,
    v: Vec<f32>,
    u: Vec<f32>,
    syn: Synapses,
    /// Synaptic input arriving in the coming steps, `delay` slots of [`SLOT`] floats, the first
    /// `N_NEURONS` of each used.
    ring: Vec<f32>,
    delay: usize,
    current: Vec<f32>,
    babbling: Babbling,
    noise_steps: usize,
    rng: Xoshiro256PlusPlus,
    plasticity: Plasticity,
    plastic: bool,
    /// While plasticity is off, every weight on its own (synapse order, no eligibility beside
    /// it): what delivery reads then, half the bytes of the interleaved array. Empty while
    /// plastic or not yet made; made from `syn.weight` at the first frozen cycle, emptied by
    /// anything that changes a weight. Delivery reads it only when it has one weight per
    /// synapse (otherwise the interleaved array). Never saved.
    #[serde(skip)]
    frozen_weights: Vec<f32>,
    dopamine: f32,
    /// Released within the current plasticity period, not yet added to `dopamine`.
    held_release: f32,
    /// Cycle within the plasticity period.
    period_cycle: u32,
    dopamine_decay: f32,
    step: u64,
    /// The neuron parameters, one array per parameter.
    lanes: Lanes,
    /// 1 where the neuron spiked this step, 0 elsewhere: one byte a neuron, so that the spikes
    /// are found eight neurons to a 64-bit word.
    fired: Vec<u8>,
    spikes: Vec<u16>,
    /// While a raster is kept ([`Brain::record_raster`]): every spike as (step, neuron). Never
    /// saved; off in every run but a figure's.
    #[serde(skip)]
    raster: Option<Vec<(u64, u16)>>,
}

impl Brain {
    /// A brain wired from `spec` with generator seed `seed`.
    pub fn new(cfg: BrainConfig, spec: &NetworkSpec, seed: u64) -> Result<Brain, BrainError> {
        cfg.validate()?;
        spec.validate(cfg.plasticity.w_max_mv)?;
        let syn = Synapses::build(spec, &mut Xoshiro256PlusPlus::seed_from_u64(stream_seed(seed, STREAM_WIRING)));
        Brain::from_parts(cfg, spec.neuron_params(), syn, seed)
    }

    /// A brain from given neuron parameters and synapses (a loaded brain file).
    pub fn from_parts(
        cfg: BrainConfig,
        params: Vec<IzhikevichParams>,
        syn: Synapses,
        seed: u64,
    ) -> Result<Brain, BrainError> {
        cfg.validate()?;
        if params.len() != N_NEURONS {
            return Err(BrainError::Config(format!("{} neuron parameter sets, expected {N_NEURONS}", params.len())));
        }
        let delay = cfg.delay_steps();
        let period_steps = STEPS_PER_CYCLE * cfg.plasticity.period_cycles as usize;
        let plasticity = Plasticity::new(cfg.plasticity, &syn, period_steps);
        let mut brain = Brain {
            cfg,
            v: vec![0.0; N_NEURONS],
            u: vec![0.0; N_NEURONS],
            syn,
            ring: vec![0.0; delay * SLOT],
            delay,
            current: vec![0.0; N_NEURONS],
            babbling: Babbling::new(cfg.babbling),
            noise_steps: cfg.babbling.noise_steps(),
            rng: Xoshiro256PlusPlus::seed_from_u64(stream_seed(seed, STREAM_BABBLING)),
            plasticity,
            plastic: true,
            frozen_weights: Vec::new(),
            dopamine: 0.0,
            held_release: 0.0,
            period_cycle: 0,
            dopamine_decay: (-(DT_MS as f64) / cfg.plasticity.tau_d_ms as f64).exp() as f32,
            step: 0,
            lanes: Lanes::new(&params),
            params,
            fired: vec![0; N_NEURONS],
            spikes: Vec::with_capacity(N_NEURONS),
            raster: None,
        };
        brain.reset_state();
        Ok(brain)
    }

    /// Back to rest: membrane state, pending synaptic input, traces, eligibility and dopamine are
    /// cleared; weights are kept.
    pub fn reset_state(&mut self) {
        self.v.fill(V_INIT_MV);
        for (u, p) in self.u.iter_mut().zip(&self.params) {
            *u = p.b * V_INIT_MV;
        }
        self.ring.fill(0.0);
        self.current.fill(0.0);
        self.plasticity.clear(&mut self.syn);
        self.dopamine = 0.0;
        self.held_release = 0.0;
        self.period_cycle = 0;
    }

    /// Reseeds the babbling generator and restarts its biased side (evaluation replays the same
    /// babbling before and after training).
    pub fn reseed(&mut self, seed: u64) {
        self.rng = Xoshiro256PlusPlus::seed_from_u64(stream_seed(seed, STREAM_BABBLING));
        self.babbling.reset();
    }

    /// Turns plasticity on or off (off: weights and eligibility are frozen).
    pub fn set_plastic(&mut self, on: bool) {
        if on && !self.plastic {
            // The next cycle starts a plasticity period.
            self.period_cycle = 0;
        }
        if on {
            self.frozen_weights = Vec::new();
        }
        self.plastic = on;
    }

    /// Whether plasticity is on.
    pub fn is_plastic(&self) -> bool {
        self.plastic
    }

    /// The configuration.
    pub fn config(&self) -> &BrainConfig {
        &self.cfg
    }

    /// Plastic training so far, s (the clock of the learning-rate schedule).
    pub fn trained_s(&self) -> f64 {
        self.plasticity.trained_s()
    }

    /// Sets the plastic training so far (see [`Brain::trained_s`]).
    pub fn set_trained_s(&mut self, s: f64) {
        self.plasticity.set_trained_s(s);
    }

    /// The learning rate the next plasticity period starts with.
    pub fn learning_rate(&self) -> f64 {
        self.plasticity.learning_rate()
    }

    /// Runs one 16 ms cycle: the TCR currents are held for the cycle, `release` is added to the
    /// phasic dopamine at its start (with a plasticity period of `n > 1` cycles, at the start of
    /// the next period). Returns the spikes counted per group.
    pub fn run_cycle(&mut self, tcr: &TcrCurrents, release: DopamineRelease) -> CycleSpikes {
        self.cycle_until(tcr, release, || false).0
    }

    /// [`Brain::run_cycle`], asking `stop` before every [`STOP_EVERY_STEPS`]th step after the
    /// first and leaving the cycle half done when it says so (the rehearsal, whose changes are
    /// put back, stops when the real input comes); whether the cycle ran to its end.
    #[inline(always)]
    fn cycle_until(
        &mut self,
        tcr: &TcrCurrents,
        release: DopamineRelease,
        mut stop: impl FnMut() -> bool,
    ) -> (CycleSpikes, bool) {
        self.current[..tcr.0.len()].copy_from_slice(&tcr.0);
        // With the default period of one cycle every cycle starts a period and nothing is held.
        let period_start = self.period_cycle == 0;
        self.held_release += release.amount;
        if period_start {
            self.dopamine += std::mem::take(&mut self.held_release);
        }
        self.period_cycle = (self.period_cycle + 1) % self.cfg.plasticity.period_cycles;
        self.babbling.start_cycle(&mut self.rng);
        if self.plastic && period_start {
            self.plasticity.begin_cycle(self.dopamine, &mut self.syn);
        }
        if !self.plastic && self.frozen_weights.is_empty() {
            self.frozen_weights = self.syn.weight.iter().collect();
        }
        let mut counts = [0u32; GROUPS.len()];
        for k in 0..STEPS_PER_CYCLE {
            if k > 0 && k % STOP_EVERY_STEPS == 0 && stop() {
                return (CycleSpikes(counts), false);
            }
            if k % self.noise_steps == 0 {
                self.babbling.draw(&mut self.current, &mut self.rng);
            }
            self.integrate_step();
            for &i in &self.spikes {
                counts[group_index(i as usize)] += 1;
            }
            if let Some(r) = &mut self.raster {
                r.extend(self.spikes.iter().map(|&i| (self.step, i)));
            }
            self.deliver_spikes();
            if self.plastic {
                self.plasticity.on_spikes(&self.spikes, &mut self.syn);
            }
            self.dopamine *= self.dopamine_decay;
            self.step += 1;
        }
        if self.plastic {
            self.plasticity.end_cycle(&mut self.syn);
        }
        (CycleSpikes(counts), true)
    }

    fn integrate_step(&mut self) {
        let n = N_NEURONS;
        let slot = (self.step as usize % self.delay) * SLOT;
        let arriving = &mut self.ring[slot..slot + n];
        // One loop over every neuron, each parameter from its own array: it vectorises, with no
        // remainder loop per group (one loop per group of equal parameters was 2 % slower).
        let l = &self.lanes;
        let (v, u, cur, fired, arr) =
            (&mut self.v[..n], &mut self.u[..n], &self.current[..n], &mut self.fired[..n], &mut arriving[..n]);
        let (da, b, c, d) = (&l.da[..n], &l.b[..n], &l.c[..n], &l.d[..n]);
        for j in 0..n {
            fired[j] =
                u8::from(neuron::step_lane(&mut v[j], &mut u[j], da[j], b[j], c[j], d[j], arr[j], cur[j], DT_MS));
            arr[j] = 0.0;
        }
        find_spikes(&self.fired, &mut self.spikes);
    }

    fn deliver_spikes(&mut self) {
        // Arrives `delay` steps later: the slot just read is the one `delay` steps ahead.
        let slot = ((self.step as usize + self.delay) % self.delay) * SLOT;
        // A whole power-of-two slot, indexed by the target masked to it: every target is below
        // N_NEURONS, so the mask changes nothing, and the scatter-add needs no bounds check.
        let Ok(target) = <&mut [f32; SLOT]>::try_from(&mut self.ring[slot..slot + SLOT]) else {
            unreachable!("the ring holds whole slots")
        };
        let at = |j: u16| j as usize & (SLOT - 1);
        if !self.plastic && self.frozen_weights.len() == self.syn.weight.len() {
            // Frozen: the weights alone, in synapse order (the same values, the same sums).
            for &i in &self.spikes {
                let row = self.syn.row(i as usize);
                for (&j, &w) in self.syn.post[row.clone()].iter().zip(&self.frozen_weights[row]) {
                    target[at(j)] += w;
                }
            }
            return;
        }
        for &i in &self.spikes {
            let row = self.syn.row(i as usize);
            let post = &self.syn.post[row.clone()];
            // Excitatory rows hold [w, c] pairs, inhibitory rows plain weights.
            if row.end <= self.syn.n_excitatory {
                for (&j, wc) in post.iter().zip(self.syn.weight.pairs(row).chunks_exact(2)) {
                    target[at(j)] += wc[0];
                }
            } else {
                for (&j, &w) in post.iter().zip(self.syn.weight.inhibitory(row)) {
                    target[at(j)] += w;
                }
            }
        }
    }

    /// Whether [`Brain::rehearse_in_place`] can run: plasticity off (nothing but the
    /// [`CycleState`] changes in a cycle then) and no raster kept.
    pub fn can_rehearse_in_place(&self) -> bool {
        !self.plastic && self.raster.is_none()
    }

    /// Runs one frozen cycle on `tcr` and `release` and then puts back everything it changed
    /// ([`CycleState`], kept in `keep` so that its buffers are reused): afterwards the brain is
    /// what it was, bit for bit, but the cycle's code, its branch history and the very arrays
    /// the next real cycle reads (this brain's wiring and weights, not a copy's) are in the
    /// core's caches. The brain process's pre-wake ([`crate::rehearsal`]). The cycle stops
    /// early when `stop` says so (asked every [`STOP_EVERY_STEPS`] steps: the real input came).
    /// The spikes counted and whether the cycle ran to its end; `None`, and nothing run, where
    /// it cannot ([`Brain::can_rehearse_in_place`]).
    pub fn rehearse_in_place(
        &mut self,
        tcr: &TcrCurrents,
        release: DopamineRelease,
        keep: &mut Option<CycleState>,
        stop: impl FnMut() -> bool,
    ) -> Option<(CycleSpikes, bool)> {
        if !self.can_rehearse_in_place() {
            return None;
        }
        CycleState::save(self, keep);
        let ran = self.cycle_until(tcr, release, stop);
        if let Some(saved) = keep.as_ref() {
            saved.restore(self);
        }
        Some(ran)
    }

    /// Keeps every spike from now on, until [`Brain::take_raster`] (Fig. 8 (a)'s raster; it
    /// changes nothing in the run).
    pub fn record_raster(&mut self) {
        self.raster = Some(Vec::new());
    }

    /// The spikes kept since [`Brain::record_raster`], as (step of `DT_MS`, neuron), and stops
    /// keeping them.
    pub fn take_raster(&mut self) -> Vec<(u64, u16)> {
        self.raster.take().unwrap_or_default()
    }

    /// Phasic dopamine level now.
    pub fn dopamine(&self) -> f32 {
        self.dopamine
    }

    /// Simulated time so far, s.
    pub fn time_s(&self) -> f64 {
        self.step as f64 * DT_MS as f64 * 1e-3
    }

    /// The synapses: wiring and current weights.
    pub fn synapses(&self) -> &Synapses {
        &self.syn
    }

    /// Neuron parameters, by index.
    pub fn neuron_params(&self) -> Vec<IzhikevichParams> {
        self.params.clone()
    }

    /// Reads one word of every cache line of the state a cycle uses (neurons, delay ring,
    /// wiring, weights), changing nothing, and returns a checksum of what it read. A process
    /// that waits for its next cycle calls it shortly before the cycle is due: after the core
    /// slept, the cycle then finds its data in the cache and its pages in the TLB (measured by
    /// the `brain_cycle_frozen_after_16ms_sleep` bench).
    pub fn warm_caches(&self) -> u64 {
        fn f32s(s: &[f32]) -> u64 {
            s.iter().step_by(16).fold(0, |a, x| a ^ u64::from(x.to_bits()))
        }
        fn u32s(s: &[u32]) -> u64 {
            s.iter().step_by(16).fold(0, |a, &x| a ^ u64::from(x))
        }
        fn u16s(s: &[u16]) -> u64 {
            s.iter().step_by(32).fold(0, |a, &x| a ^ u64::from(x))
        }
        let l = &self.lanes;
        let syn = &self.syn;
        // Of the weights, the array delivery reads (the same test as `deliver_spikes`).
        let frozen = !self.plastic && self.frozen_weights.len() == syn.weight.len();
        let weights = if frozen { &self.frozen_weights } else { syn.weight.raw() };
        [&self.v, &self.u, &self.current, &l.da, &l.b, &l.c, &l.d, weights]
            .into_iter()
            .map(f32s)
            // Of the ring, the part of each slot in use.
            .chain(self.ring.chunks_exact(SLOT).map(|s| f32s(&s[..N_NEURONS])))
            .chain([&syn.row_start, &syn.plastic_end].map(|s| u32s(s)))
            .chain([&syn.post, &self.spikes].map(|s| u16s(s)))
            .chain(self.fired.iter().step_by(64).map(|&f| u64::from(f)))
            .fold(0, |a, x| a ^ x)
    }

    /// Mean weight of the four TCR→PY pathways in [`Pathway::ALL`] order, mV.
    pub fn pathway_weights(&self) -> [f32; 4] {
        Pathway::ALL.map(|p| self.syn.mean_weight(p.from.tcr(), p.to.py()))
    }

    /// SHA-256 of every weight (little-endian f32, synapse order), hex.
    pub fn weights_sha256(&self) -> String {
        let mut h = Sha256::new();
        for w in self.syn.weight.iter() {
            h.update(w.to_le_bytes());
        }
        h.finalize().iter().map(|b| format!("{b:02x}")).collect()
    }

    /// Weights of all plastic synapses, mV.
    pub fn plastic_weights(&self) -> Vec<f32> {
        self.syn.incoming.iter().map(|s| self.syn.weight[s.synapse()]).collect()
    }

    /// The direction control: every TCR neuron's weights onto PY_R and PY_L are shuffled among
    /// its own PY synapses, which keeps each neuron's weight distribution and destroys any
    /// left/right preference it learned.
    pub fn shuffle_tcr_to_py(&mut self, seed: u64) {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let py = Group::PyR.range().start..Group::PyL.range().end;
        for pre in Group::TcrR.range().start..Group::TcrL.range().end {
            let idx: Vec<usize> = self.syn.row(pre).filter(|&s| py.contains(&(self.syn.post[s] as usize))).collect();
            let mut ws: Vec<f32> = idx.iter().map(|&s| self.syn.weight[s]).collect();
            for k in (1..ws.len()).rev() {
                ws.swap(k, rng.random_range(0..=k));
            }
            for (&s, w) in idx.iter().zip(ws) {
                self.syn.weight[s] = w;
            }
        }
        self.frozen_weights = Vec::new();
        self.plasticity.reset_normalization(&self.syn);
    }
}

/// Floats per slot of the delay ring: the power of two at or above `N_NEURONS`.
const SLOT: usize = N_NEURONS.next_power_of_two();

/// Neuron parameters as one array per parameter, `a` premultiplied by the step.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
struct Lanes {
    da: Vec<f32>,
    b: Vec<f32>,
    c: Vec<f32>,
    d: Vec<f32>,
}

impl Lanes {
    fn new(params: &[IzhikevichParams]) -> Lanes {
        Lanes {
            da: params.iter().map(|p| DT_MS * p.a).collect(),
            b: params.iter().map(|p| p.b).collect(),
            c: params.iter().map(|p| p.c).collect(),
            d: params.iter().map(|p| p.d).collect(),
        }
    }
}

/// The neurons whose `fired` byte is non-zero (every byte 0 or 1), in neuron order, into `out`
/// (cleared first). Spikes are rare: 64 silent neurons are skipped at a time, then each word of
/// eight neurons is read by its set bits.
#[inline(always)]
fn find_spikes(fired: &[u8], out: &mut Vec<u16>) {
    out.clear();
    let (blocks, tail) = fired.as_chunks::<64>();
    for (b, block) in blocks.iter().enumerate() {
        if block.iter().fold(0, |a, &f| a | f) == 0 {
            continue;
        }
        for (k, word) in block.as_chunks::<8>().0.iter().enumerate() {
            let mut bits = u64::from_le_bytes(*word);
            while bits != 0 {
                out.push((b * 64 + k * 8 + bits.trailing_zeros() as usize / 8) as u16);
                bits &= bits - 1;
            }
        }
    }
    let base = fired.len() - tail.len();
    for (j, &f) in tail.iter().enumerate() {
        if f != 0 {
            out.push((base + j) as u16);
        }
    }
}

#[inline(always)]
fn group_index(neuron: usize) -> usize {
    // Group boundaries in index order, from the shared layout.
    const ENDS: [usize; 9] = {
        let mut ends = [0; 9];
        let mut k = 0;
        while k < GROUPS.len() {
            ends[k] = GROUPS[k].range().end;
            k += 1;
        }
        ends
    };
    ENDS.iter().position(|&e| neuron < e).unwrap_or(8)
}

/// What a cycle of a frozen brain changes, and nothing else: its neurons, the delay ring, the
/// input current, this step's spikes, the babbling's generator and side, the dopamine and the
/// clocks (the weights, the eligibilities and the traces change only while plastic). Saved
/// before and restored after [`Brain::rehearse_in_place`]'s cycle; the benches and
/// `cycle_time` use the two halves around a cycle of their own.
#[derive(Debug, Clone)]
pub struct CycleState {
    v: Vec<f32>,
    u: Vec<f32>,
    ring: Vec<f32>,
    current: Vec<f32>,
    fired: Vec<u8>,
    spikes: Vec<u16>,
    rng: Xoshiro256PlusPlus,
    biased: tct_interfaces::Side,
    dopamine: f32,
    held_release: f32,
    period_cycle: u32,
    step: u64,
}

impl CycleState {
    /// `brain`'s state into `keep` (its buffers reused when it holds one already).
    pub fn save(brain: &Brain, keep: &mut Option<CycleState>) {
        let Some(s) = keep.as_mut() else {
            *keep = Some(CycleState {
                v: brain.v.clone(),
                u: brain.u.clone(),
                ring: brain.ring.clone(),
                current: brain.current.clone(),
                fired: brain.fired.clone(),
                spikes: brain.spikes.clone(),
                rng: brain.rng.clone(),
                biased: brain.babbling.biased_side(),
                dopamine: brain.dopamine,
                held_release: brain.held_release,
                period_cycle: brain.period_cycle,
                step: brain.step,
            });
            return;
        };
        s.v.clone_from(&brain.v);
        s.u.clone_from(&brain.u);
        s.ring.clone_from(&brain.ring);
        s.current.clone_from(&brain.current);
        s.fired.clone_from(&brain.fired);
        s.spikes.clone_from(&brain.spikes);
        s.rng.clone_from(&brain.rng);
        s.biased = brain.babbling.biased_side();
        (s.dopamine, s.held_release, s.period_cycle, s.step) =
            (brain.dopamine, brain.held_release, brain.period_cycle, brain.step);
    }

    /// Puts the saved state back into `brain` (the one it was saved from).
    pub fn restore(&self, brain: &mut Brain) {
        brain.v.clone_from(&self.v);
        brain.u.clone_from(&self.u);
        brain.ring.clone_from(&self.ring);
        brain.current.clone_from(&self.current);
        brain.fired.clone_from(&self.fired);
        brain.spikes.clone_from(&self.spikes);
        brain.rng.clone_from(&self.rng);
        brain.babbling.set_biased_side(self.biased);
        (brain.dopamine, brain.held_release, brain.period_cycle, brain.step) =
            (self.dopamine, self.held_release, self.period_cycle, self.step);
    }
}

#[cfg(test)]
mod tests;

/// The tuned regime's learning-rate schedule: 1/4 at the start of training, decaying toward the
/// final 1/32 with τ = 1000 s of training (README, "What moved", item 5). On the tuning seeds
/// 101-110 the paper's protocol (training until 100 catches, 700-1300 s) gave 29.4 % at a
/// constant 1/32 and 68.4 % with this schedule.
pub const RATE_SCHEDULE: RateSchedule = RateSchedule { initial: 0.25, tau_s: 1000.0 };

impl BrainConfig {
    /// The babbling every regime uses (the paper gives no numbers; SPEC "A regime known to
    /// learn", item 3).
    pub const BABBLING: BabblingConfig =
        BabblingConfig { mean: 3.0, sd: 3.0, noise_ms: 1.0, side_bias: 0.75, bias_switch_s: 1.0 };

    /// The paper's literal plasticity numbers (SPEC section 1).
    pub const PAPER: BrainConfig =
        BrainConfig { delay_ms: 1.0, plasticity: PlasticityConfig::PAPER, babbling: BrainConfig::BABBLING };

    /// The regime this project measured to learn (README, "What moved"): A−/A+ = 0.8, no tonic
    /// dopamine (the dopamine stage subtracts a reward baseline instead), each TCR neuron's
    /// weights onto PY normalised, learning rate annealed from 1/4 to 1/32 ([`RATE_SCHEDULE`]).
    pub const TUNED: BrainConfig = BrainConfig {
        plasticity: PlasticityConfig { schedule: Some(RATE_SCHEDULE), ..BrainConfig::TUNED_CONSTANT.plasticity },
        ..BrainConfig::PAPER
    };

    /// [`BrainConfig::TUNED`] at the constant learning rate 1/32 (the default before the
    /// schedule; the `tuned-constant` and `tuned-fast` regimes).
    pub const TUNED_CONSTANT: BrainConfig = BrainConfig {
        plasticity: PlasticityConfig {
            a_minus: 0.8,
            tonic_dopamine: 0.0,
            learning_rate: 1.0 / 32.0,
            normalization: crate::stdp::Normalization::TcrOutgoing,
            ..PlasticityConfig::PAPER
        },
        ..BrainConfig::PAPER
    };
}
