//! The Izhikevich (2003) neuron and its integration step, shared by the network and by the
//! single-neuron tool.
//!
//! # Integration order
//! Forward Euler at `dt = 0.25 ms`. Within one step, in this order:
//! 1. synaptic input that arrives this step is added to `v` as a jump of its weight in mV
//!    (a delta synapse: a weight is "how many mV one presynaptic spike moves the membrane");
//! 2. `v' = 0.04v² + 5v + 140 − u + I` and `u' = a(bv − u)` are both evaluated at the *old*
//!    `(v, u)`, then both are advanced;
//! 3. the threshold is tested *after* the update: if `v ≥ 30 mV` the neuron spikes in this step,
//!    `v ← c`, `u ← u + d`.
//!
//! Results of Izhikevich networks are sensitive to this order (Pauli et al. 2018), which is why
//! it is written down here and used unchanged everywhere.

use serde::{Deserialize, Serialize};

/// Spike threshold / peak, mV.
pub const V_PEAK_MV: f32 = 30.0;
/// Resting potential every neuron starts from, mV.
pub const V_INIT_MV: f32 = -65.0;

/// The four parameters of one Izhikevich neuron.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct IzhikevichParams {
    /// Time scale of the recovery variable `u`.
    pub a: f32,
    /// Sensitivity of `u` to `v`.
    pub b: f32,
    /// After-spike reset of `v`, mV.
    pub c: f32,
    /// After-spike increment of `u`.
    pub d: f32,
}

/// The classic firing types of Izhikevich (2003), Fig. 2, with his parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum NeuronType {
    /// Regular spiking (excitatory cortical): tonic firing with adaptation.
    Rs,
    /// Intrinsically bursting: an initial burst, then tonic spikes.
    Ib,
    /// Chattering: repetitive high-frequency bursts.
    Ch,
    /// Fast spiking (inhibitory): high rate, no adaptation.
    Fs,
    /// Low-threshold spiking (inhibitory): high rate with adaptation, low threshold.
    Lts,
    /// Thalamo-cortical.
    Tc,
    /// Resonator.
    Rz,
}

impl NeuronType {
    /// Every type, for help texts and tests.
    pub const ALL: [NeuronType; 7] = [
        NeuronType::Rs,
        NeuronType::Ib,
        NeuronType::Ch,
        NeuronType::Fs,
        NeuronType::Lts,
        NeuronType::Tc,
        NeuronType::Rz,
    ];

    /// Izhikevich's parameters for the type.
    pub const fn params(self) -> IzhikevichParams {
        let (a, b, c, d) = match self {
            NeuronType::Rs => (0.02, 0.2, -65.0, 8.0),
            NeuronType::Ib => (0.02, 0.2, -55.0, 4.0),
            NeuronType::Ch => (0.02, 0.2, -50.0, 2.0),
            NeuronType::Fs => (0.1, 0.2, -65.0, 2.0),
            NeuronType::Lts => (0.02, 0.25, -65.0, 2.0),
            NeuronType::Tc => (0.02, 0.25, -65.0, 0.05),
            NeuronType::Rz => (0.1, 0.26, -65.0, 2.0),
        };
        IzhikevichParams { a, b, c, d }
    }

    /// Short upper-case name (`RS`, `FS`, ...).
    pub const fn name(self) -> &'static str {
        match self {
            NeuronType::Rs => "RS",
            NeuronType::Ib => "IB",
            NeuronType::Ch => "CH",
            NeuronType::Fs => "FS",
            NeuronType::Lts => "LTS",
            NeuronType::Tc => "TC",
            NeuronType::Rz => "RZ",
        }
    }

    /// Parses a name, case-insensitively.
    pub fn from_name(name: &str) -> Option<NeuronType> {
        NeuronType::ALL.into_iter().find(|t| t.name().eq_ignore_ascii_case(name))
    }
}

/// Advances one neuron by one step; returns whether it spiked. See the module docs for the order.
///
/// Written without branches (the reset is a select) so that the network's loop over all neurons
/// vectorises.
#[inline(always)]
pub fn step(v: &mut f32, u: &mut f32, p: &IzhikevichParams, syn_mv: f32, current: f32, dt_ms: f32) -> bool {
    step_lane(v, u, dt_ms * p.a, p.b, p.c, p.d, syn_mv, current, dt_ms)
}

/// [`step`] with the parameters passed one by one and `a` premultiplied by the step, `da =
/// dt_ms · a` (the same product `step` forms first), for loops that take each parameter from its
/// own array.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn step_lane(
    v: &mut f32,
    u: &mut f32,
    da: f32,
    b: f32,
    c: f32,
    d: f32,
    syn_mv: f32,
    current: f32,
    dt_ms: f32,
) -> bool {
    let v0 = *v + syn_mv;
    let u0 = *u;
    let v1 = v0 + dt_ms * (0.04 * v0 * v0 + 5.0 * v0 + 140.0 - u0 + current);
    let u1 = u0 + da * (b * v0 - u0);
    let fired = v1 >= V_PEAK_MV;
    *v = if fired { c } else { v1 };
    *u = if fired { u1 + d } else { u1 };
    fired
}

/// Simulates one neuron at a constant input current from rest and returns its spike times, ms.
pub fn spike_times(p: &IzhikevichParams, current: f32, duration_ms: f64, dt_ms: f32) -> Vec<f64> {
    let mut v = V_INIT_MV;
    let mut u = p.b * v;
    let steps = (duration_ms / dt_ms as f64).round() as u64;
    let mut out = Vec::new();
    for k in 0..steps {
        if step(&mut v, &mut u, p, 0.0, current, dt_ms) {
            out.push((k + 1) as f64 * dt_ms as f64);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f32 = 0.25;

    fn isis(t: &[f64]) -> Vec<f64> {
        t.windows(2).map(|w| w[1] - w[0]).collect()
    }

    #[test]
    fn silent_without_input_and_fires_with_strong_input() {
        // (TC and RZ start away from their resting point at v = -65, u = b·v; not checked.)
        for ty in [NeuronType::Rs, NeuronType::Ib, NeuronType::Ch, NeuronType::Fs, NeuronType::Lts] {
            let p = ty.params();
            assert!(spike_times(&p, 0.0, 1000.0, DT).is_empty(), "{} fired at rest", ty.name());
            assert!(spike_times(&p, 10.0, 1000.0, DT).len() > 3, "{} silent at I=10", ty.name());
        }
    }

    #[test]
    fn regular_spiking_adapts() {
        let t = spike_times(&NeuronType::Rs.params(), 10.0, 1000.0, DT);
        let isi = isis(&t);
        assert!(isi.len() > 5);
        // Spike-frequency adaptation: the first interval is clearly shorter than the steady one.
        assert!(isi[0] < 0.6 * isi[isi.len() - 1], "RS isi {isi:?}");
        // Tonic, not bursting: steady intervals are regular.
        let tail = &isi[isi.len() / 2..];
        let (lo, hi) = tail.iter().fold((f64::MAX, 0.0f64), |(l, h), &x| (l.min(x), h.max(x)));
        assert!(hi - lo < 2.0, "RS tail {tail:?}");
    }

    #[test]
    fn fast_spiking_is_fast_and_does_not_adapt() {
        let rs = spike_times(&NeuronType::Rs.params(), 10.0, 1000.0, DT).len();
        let fs = spike_times(&NeuronType::Fs.params(), 10.0, 1000.0, DT);
        assert!(fs.len() > 3 * rs, "FS {} vs RS {rs}", fs.len());
        let fs_isi = isis(&fs);
        // Settles within two intervals into a periodic train.
        let tail = &fs_isi[2..];
        let (lo, hi) = tail.iter().fold((f64::MAX, 0.0f64), |(l, h), &x| (l.min(x), h.max(x)));
        assert!(hi - lo <= 1.0, "FS tail {tail:?}");
    }

    #[test]
    fn intrinsically_bursting_bursts_first_then_fires_tonically() {
        let isi = isis(&spike_times(&NeuronType::Ib.params(), 10.0, 1000.0, DT));
        let tail = isi[isi.len() - 1];
        // The burst: the first interval(s) far shorter than the later tonic ones.
        assert!(isi[0] < 0.3 * tail, "IB isi {isi:?}");
        // After the burst the neuron settles to regular single spikes.
        assert!(isi[isi.len() / 2..].iter().all(|&x| x > 0.5 * tail), "IB isi {isi:?}");
    }

    #[test]
    fn low_threshold_spiking_fires_at_lower_current_than_regular_spiking() {
        let p_lts = NeuronType::Lts.params();
        let p_rs = NeuronType::Rs.params();
        let rheobase = |p: &IzhikevichParams| {
            (0..200).map(|k| k as f32 * 0.05).find(|&i| !spike_times(p, i, 1000.0, DT).is_empty()).unwrap_or(f32::MAX)
        };
        assert!(rheobase(&p_lts) < rheobase(&p_rs));
        let isi = isis(&spike_times(&p_lts, 10.0, 1000.0, DT));
        assert!(isi[0] < isi[isi.len() - 1], "LTS adapts: {isi:?}");
    }

    #[test]
    fn names_round_trip() {
        for ty in NeuronType::ALL {
            assert_eq!(NeuronType::from_name(&ty.name().to_lowercase()), Some(ty));
        }
        assert_eq!(NeuronType::from_name("XX"), None);
    }
}
