//! Synaptic weights, with each excitatory synapse's eligibility trace stored beside its weight.
//!
//! STDP pairings land on random synapses and change both the eligibility and the weight of the
//! synapse; side by side they share one cache line, which halves the memory traffic of the
//! brain's most expensive loop. Index a `Weights` like a slice of weights (`w[s]`); the
//! eligibility is reached through [`Weights::eligibility`] and the crate's plasticity code.

use std::ops::{Index, IndexMut};

/// Upper weight bound of plastic synapses, mV (paper: "maximum strength … 3 mV"): the default
/// of the plasticity's bound, and the bound a network file's excitatory weights are checked
/// against.
pub const DEFAULT_W_MAX_MV: f32 = 3.0;

/// Weights of all synapses, in synapse order, mV.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Weights {
    /// `[w₀, c₀, w₁, c₁, …]` for the `n_excitatory` first synapses, then the other weights.
    data: Vec<f32>,
    n_excitatory: usize,
    len: usize,
}

impl Weights {
    /// Weights `w` (synapse order) whose first `n_excitatory` synapses carry an eligibility,
    /// all zero.
    pub fn new(w: Vec<f32>, n_excitatory: usize) -> Weights {
        let n_excitatory = n_excitatory.min(w.len());
        let mut data = Vec::with_capacity(w.len() + n_excitatory);
        for &x in &w[..n_excitatory] {
            data.extend([x, 0.0]);
        }
        data.extend_from_slice(&w[n_excitatory..]);
        Weights { data, n_excitatory, len: w.len() }
    }

    #[inline(always)]
    fn pos(&self, s: usize) -> usize {
        if s < self.n_excitatory { 2 * s } else { self.n_excitatory + s }
    }

    /// Number of synapses.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The stored array (weights interleaved with the eligibilities), for [`crate::Brain::warm_caches`].
    pub fn raw(&self) -> &[f32] {
        &self.data
    }

    /// The weights in synapse order.
    pub fn iter(&self) -> impl Iterator<Item = f32> + '_ {
        (0..self.len).map(|s| self[s])
    }

    /// Eligibility of excitatory synapse `s` (0 for others).
    pub fn eligibility(&self, s: usize) -> f32 {
        if s < self.n_excitatory { self.data[2 * s + 1] } else { 0.0 }
    }

    /// Sets every eligibility to zero.
    pub fn clear_eligibility(&mut self) {
        self.data[..2 * self.n_excitatory].iter_mut().skip(1).step_by(2).for_each(|c| *c = 0.0);
    }

    /// `[w, c]` pairs of the excitatory synapses, flattened.
    #[inline(always)]
    pub(crate) fn excitatory_pairs_mut(&mut self) -> &mut [f32] {
        &mut self.data[..2 * self.n_excitatory]
    }

    /// `[w, c]` pairs of excitatory synapses `range`, flattened.
    #[inline(always)]
    pub(crate) fn pairs(&self, range: std::ops::Range<usize>) -> &[f32] {
        &self.data[2 * range.start..2 * range.end]
    }

    /// The weights of inhibitory synapses `range` (all at or past `n_excitatory`).
    #[inline(always)]
    pub(crate) fn inhibitory(&self, range: std::ops::Range<usize>) -> &[f32] {
        &self.data[self.n_excitatory + range.start..self.n_excitatory + range.end]
    }
}

impl Index<usize> for Weights {
    type Output = f32;
    #[inline(always)]
    fn index(&self, s: usize) -> &f32 {
        &self.data[self.pos(s)]
    }
}

impl IndexMut<usize> for Weights {
    #[inline(always)]
    fn index_mut(&mut self, s: usize) -> &mut f32 {
        let p = self.pos(s);
        &mut self.data[p]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn indexes_like_a_slice_and_keeps_eligibility_apart() {
        let mut w = Weights::new(vec![1.0, 2.0, 3.0, -1.0, -2.0], 3);
        assert_eq!(w.iter().collect::<Vec<_>>(), vec![1.0, 2.0, 3.0, -1.0, -2.0]);
        w[1] = 5.0;
        w[4] = -7.0;
        w.excitatory_pairs_mut()[3] = 0.5; // eligibility of synapse 1
        assert_eq!(w.iter().collect::<Vec<_>>(), vec![1.0, 5.0, 3.0, -1.0, -7.0]);
        assert_eq!(w.eligibility(1), 0.5);
        assert_eq!(w.eligibility(4), 0.0);
        assert_eq!(w.inhibitory(3..5), &[-1.0, -7.0]);
        w.clear_eligibility();
        assert_eq!(w.eligibility(1), 0.0);
        assert_eq!(w[1], 5.0);
    }
}
