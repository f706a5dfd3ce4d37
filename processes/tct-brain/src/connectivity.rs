//! The network description (groups and projections, the decoded Table III) and the synapse
//! lists built from it.

use crate::error::BrainError;
use crate::neuron::IzhikevichParams;
use crate::weights::{DEFAULT_W_MAX_MV, Weights};
use rand::Rng;
use serde::{Deserialize, Serialize};
use tct_interfaces::{GROUPS, Group, N_NEURONS};

/// The network description shipped with the brain (`data/tct_network.toml`).
pub const DEFAULT_NETWORK_TOML: &str = include_str!("../data/tct_network.toml");

/// Format tag the data file must carry.
pub const NETWORK_FORMAT: &str = "tct-network/1";

/// One neuron group as the data file describes it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GroupSpec {
    /// Group name (`TCR_R`, `PY_L`, ...).
    pub name: String,
    /// Number of neurons.
    pub count: usize,
    /// Izhikevich `a`.
    pub a: f32,
    /// Izhikevich `b`.
    pub b: f32,
    /// Izhikevich `c`, mV.
    pub c: f32,
    /// Izhikevich `d`.
    pub d: f32,
}

/// One projection: every neuron of `from` makes `fanout` synapses into `to`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProjectionSpec {
    /// Source group name.
    pub from: String,
    /// Target group name.
    pub to: String,
    /// Synapses per source neuron.
    pub fanout: usize,
    /// Initial weight, mV (negative for inhibitory sources).
    pub weight_mv: f32,
    /// Whether DA-modulated STDP changes these synapses.
    pub plastic: bool,
}

/// The whole network description, validated.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NetworkSpec {
    /// Must be [`NETWORK_FORMAT`].
    pub format: String,
    /// The nine groups, in index order.
    #[serde(rename = "group")]
    pub groups: Vec<GroupSpec>,
    /// The projections.
    #[serde(rename = "projection")]
    pub projections: Vec<ProjectionSpec>,
}

/// A projection with its groups resolved.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projection {
    /// Source group.
    pub from: Group,
    /// Target group.
    pub to: Group,
    /// Synapses per source neuron.
    pub fanout: usize,
    /// Initial weight, mV.
    pub weight_mv: f32,
    /// Plastic or fixed.
    pub plastic: bool,
}

impl NetworkSpec {
    /// The description shipped with the brain.
    pub fn default_spec() -> NetworkSpec {
        // The shipped file is checked by a test; failing here would be a build defect.
        NetworkSpec::parse(DEFAULT_NETWORK_TOML).unwrap_or_else(|e| panic!("shipped network file: {e}"))
    }

    /// Parses and validates a description.
    pub fn parse(text: &str) -> Result<NetworkSpec, BrainError> {
        let spec: NetworkSpec = toml::from_str(text).map_err(|e| BrainError::Network(e.to_string()))?;
        spec.validate(DEFAULT_W_MAX_MV)?;
        Ok(spec)
    }

    /// Checks the groups against the fixed layout and every projection for sense.
    pub fn validate(&self, w_max_mv: f32) -> Result<(), BrainError> {
        let bad = |m: String| Err(BrainError::Network(m));
        if self.format != NETWORK_FORMAT {
            return bad(format!("format is {:?}, expected {NETWORK_FORMAT:?}", self.format));
        }
        if self.groups.len() != GROUPS.len() {
            return bad(format!("{} groups, expected {}", self.groups.len(), GROUPS.len()));
        }
        for (spec, g) in self.groups.iter().zip(GROUPS) {
            if spec.name != g.name() || spec.count != g.count() {
                return bad(format!(
                    "group {:?} with {} neurons where the layout has {} with {}",
                    spec.name,
                    spec.count,
                    g.name(),
                    g.count()
                ));
            }
            if ![spec.a, spec.b, spec.c, spec.d].iter().all(|x| x.is_finite()) {
                return bad(format!("group {}: non-finite parameter", spec.name));
            }
        }
        let mut seen = std::collections::HashSet::new();
        for p in &self.projections {
            let proj = resolve(p)?;
            let here = format!("projection {} -> {}", p.from, p.to);
            if !seen.insert((proj.from, proj.to)) {
                return bad(format!("{here} listed twice (sum the fan-outs into one entry)"));
            }
            let room = proj.to.count() - usize::from(proj.from == proj.to);
            if proj.fanout == 0 || proj.fanout > room {
                return bad(format!("{here}: fanout {} not in 1..={room}", proj.fanout));
            }
            if !proj.weight_mv.is_finite() {
                return bad(format!("{here}: weight is not finite"));
            }
            if proj.from.is_excitatory() {
                if !(0.0..=w_max_mv).contains(&proj.weight_mv) {
                    return bad(format!("{here}: excitatory weight {} outside [0, {w_max_mv}] mV", proj.weight_mv));
                }
            } else {
                if proj.weight_mv > 0.0 {
                    return bad(format!("{here}: inhibitory weight {} must be <= 0", proj.weight_mv));
                }
                if proj.plastic {
                    return bad(format!("{here}: inhibitory synapses are fixed"));
                }
            }
        }
        Ok(())
    }

    /// The projections with groups resolved (the spec is valid, so this cannot fail).
    pub fn projections(&self) -> Vec<Projection> {
        self.projections.iter().filter_map(|p| resolve(p).ok()).collect()
    }

    /// Izhikevich parameters of every neuron, by index.
    pub fn neuron_params(&self) -> Vec<IzhikevichParams> {
        self.groups
            .iter()
            .flat_map(|g| std::iter::repeat_n(IzhikevichParams { a: g.a, b: g.b, c: g.c, d: g.d }, g.count))
            .collect()
    }

    /// Synapse count the description makes.
    pub fn synapse_count(&self) -> usize {
        self.projections().iter().map(|p| p.from.count() * p.fanout).sum()
    }
}

fn resolve(p: &ProjectionSpec) -> Result<Projection, BrainError> {
    let group = |n: &str| Group::from_name(n).ok_or_else(|| BrainError::Network(format!("unknown group {n:?}")));
    Ok(Projection {
        from: group(&p.from)?,
        to: group(&p.to)?,
        fanout: p.fanout,
        weight_mv: p.weight_mv,
        plastic: p.plastic,
    })
}

/// The synapses of the network in compressed rows by presynaptic neuron.
///
/// Row `i` is `row_start[i]..row_start[i + 1]`; its plastic synapses come first, up to
/// `plastic_end[i]`. Rows are in neuron order, so all synapses of excitatory sources (neurons
/// `0..830`) come before those of inhibitory ones: `0..n_excitatory` indexes both the weights and
/// the eligibility traces.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Synapses {
    /// Start of each row, length `N_NEURONS + 1`.
    pub row_start: Vec<u32>,
    /// End of the plastic part of each row.
    pub plastic_end: Vec<u32>,
    /// Postsynaptic neuron of each synapse.
    pub post: Vec<u16>,
    /// Weight of each synapse, mV (and the eligibility of the excitatory ones).
    pub weight: Weights,
    /// Number of synapses whose source is excitatory.
    pub n_excitatory: usize,
    /// Incoming plastic synapses per postsynaptic neuron: `in_start[j]..in_start[j + 1]` indexes
    /// `incoming`.
    pub in_start: Vec<u32>,
    /// Each incoming plastic synapse, in source order per target: its index and its source in
    /// one word ([`Incoming`]; one array instead of two, so that potentiation streams 4 bytes
    /// a pairing instead of 6).
    pub incoming: Vec<Incoming>,
}

/// An incoming plastic synapse: the synapse index in the low [`Incoming::SYNAPSE_BITS`] bits,
/// its source neuron above them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Incoming(u32);

impl Incoming {
    /// Bits of the synapse index: room for every synapse of a network of `N_NEURONS` neurons
    /// wired all to all (the source needs the other 11 bits).
    pub const SYNAPSE_BITS: u32 = 21;

    fn new(synapse: usize, pre: usize) -> Incoming {
        Incoming(synapse as u32 | (pre as u32) << Incoming::SYNAPSE_BITS)
    }

    /// The synapse's index.
    #[inline(always)]
    pub fn synapse(self) -> usize {
        (self.0 & ((1 << Incoming::SYNAPSE_BITS) - 1)) as usize
    }

    /// Its source neuron.
    #[inline(always)]
    pub fn pre(self) -> usize {
        (self.0 >> Incoming::SYNAPSE_BITS) as usize
    }
}

/// The most synapses a network can have here: every synapse index fits [`Incoming`].
pub const MAX_SYNAPSES: usize = 1 << Incoming::SYNAPSE_BITS;

const _: () = assert!(N_NEURONS * (N_NEURONS - 1) <= MAX_SYNAPSES);
const _: () = assert!(N_NEURONS <= 1 << (32 - Incoming::SYNAPSE_BITS));

impl Synapses {
    /// Draws the wiring of `spec` with `rng`.
    pub fn build(spec: &NetworkSpec, rng: &mut impl Rng) -> Synapses {
        let projections = spec.projections();
        let mut row_start = Vec::with_capacity(N_NEURONS + 1);
        let mut plastic_end = Vec::with_capacity(N_NEURONS);
        let mut post = Vec::new();
        let mut weight = Vec::new();
        for pre in 0..N_NEURONS {
            row_start.push(post.len() as u32);
            let Some(src) = Group::of_neuron(pre) else { continue };
            let mut row: Vec<(bool, u16, f32)> = Vec::new();
            for p in projections.iter().filter(|p| p.from == src) {
                let targets = p.to.range();
                // Sample without replacement among the target group, skipping the neuron itself.
                let skip = targets.contains(&pre).then(|| pre - targets.start);
                let room = targets.len() - usize::from(skip.is_some());
                for k in rand::seq::index::sample(rng, room, p.fanout) {
                    let k = match skip {
                        Some(s) if k >= s => k + 1,
                        _ => k,
                    };
                    row.push((p.plastic, (targets.start + k) as u16, p.weight_mv));
                }
            }
            // Plastic first, then by target for locality.
            row.sort_by_key(|&(plastic, t, _)| (!plastic, t));
            let n_plastic = row.iter().filter(|r| r.0).count();
            plastic_end.push((post.len() + n_plastic) as u32);
            for (_, t, w) in row {
                post.push(t);
                weight.push(w);
            }
        }
        row_start.push(post.len() as u32);
        let n_excitatory = row_start[Group::ExIn.range().end] as usize;
        Synapses::with_incoming(row_start, plastic_end, post, weight, n_excitatory)
    }

    /// Assembles the synapse lists from rows, deriving the incoming index.
    pub fn with_incoming(
        row_start: Vec<u32>,
        plastic_end: Vec<u32>,
        post: Vec<u16>,
        weight: Vec<f32>,
        n_excitatory: usize,
    ) -> Synapses {
        let mut count = vec![0u32; N_NEURONS + 1];
        for pre in 0..plastic_end.len() {
            for s in row_start[pre]..plastic_end[pre] {
                count[post[s as usize] as usize + 1] += 1;
            }
        }
        for j in 0..N_NEURONS {
            count[j + 1] += count[j];
        }
        // A description cannot exceed it (no neuron has more targets than all the others); a
        // brain file that claims more is refused by its reader.
        assert!(post.len() <= MAX_SYNAPSES, "{} synapses, at most {MAX_SYNAPSES}", post.len());
        let in_start = count.clone();
        let total = in_start[N_NEURONS] as usize;
        let mut incoming = vec![Incoming(0); total];
        let mut fill = count;
        for pre in 0..plastic_end.len() {
            for s in row_start[pre]..plastic_end[pre] {
                let j = post[s as usize] as usize;
                let at = fill[j] as usize;
                incoming[at] = Incoming::new(s as usize, pre);
                fill[j] += 1;
            }
        }
        let weight = Weights::new(weight, n_excitatory);
        Synapses { row_start, plastic_end, post, weight, n_excitatory, in_start, incoming }
    }

    /// Total synapse count.
    pub fn len(&self) -> usize {
        self.post.len()
    }

    /// Whether there are no synapses.
    pub fn is_empty(&self) -> bool {
        self.post.is_empty()
    }

    /// Number of plastic synapses.
    pub fn plastic_count(&self) -> usize {
        self.incoming.len()
    }

    /// Synapse indices of row `pre`.
    pub fn row(&self, pre: usize) -> std::ops::Range<usize> {
        self.row_start[pre] as usize..self.row_start[pre + 1] as usize
    }

    /// Plastic synapse indices of row `pre`.
    pub fn plastic_row(&self, pre: usize) -> std::ops::Range<usize> {
        self.row_start[pre] as usize..self.plastic_end[pre] as usize
    }

    /// Whether synapse `s` (of source `pre`) is plastic.
    pub fn is_plastic(&self, pre: usize, s: usize) -> bool {
        self.plastic_row(pre).contains(&s)
    }

    /// Calls `f(pre, synapse)` for every synapse from group `from` to group `to`.
    pub fn for_each_between(&self, from: Group, to: Group, mut f: impl FnMut(usize, usize)) {
        let targets = to.range();
        for pre in from.range() {
            for s in self.row(pre) {
                if targets.contains(&(self.post[s] as usize)) {
                    f(pre, s);
                }
            }
        }
    }

    /// Mean weight from group `from` to group `to`, mV (0 if there are none).
    pub fn mean_weight(&self, from: Group, to: Group) -> f32 {
        let (mut sum, mut n) = (0.0f64, 0usize);
        self.for_each_between(from, to, |_, s| {
            sum += self.weight[s] as f64;
            n += 1;
        });
        if n == 0 { 0.0 } else { (sum / n as f64) as f32 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    /// SPEC section 1: per source neuron fan-out into each target group.
    const TABLE: &[(&str, &[(&str, usize)])] = &[
        ("TCR_R", &[("PY_R", 75), ("PY_L", 75), ("TRN", 6)]),
        ("TCR_L", &[("PY_R", 75), ("PY_L", 75), ("TRN", 6)]),
        ("PY_R", &[("TCR_R", 6), ("TCR_L", 6), ("ExIN", 22), ("IN", 2), ("TRN", 6), ("FastIN", 26), ("SlowIN", 12)]),
        ("PY_L", &[("TCR_R", 6), ("TCR_L", 6), ("ExIN", 22), ("IN", 2), ("TRN", 6), ("FastIN", 26), ("SlowIN", 12)]),
        ("ExIN", &[("PY_R", 75), ("PY_L", 75)]),
        ("IN", &[("TCR_R", 6), ("TCR_L", 6), ("IN", 2)]),
        ("TRN", &[("TCR_R", 6), ("TCR_L", 6), ("TRN", 12)]),
        ("FastIN", &[("PY_R", 75), ("PY_L", 75)]),
        ("SlowIN", &[("PY_R", 75), ("PY_L", 75), ("FastIN", 13)]),
    ];

    fn built(seed: u64) -> Synapses {
        Synapses::build(&NetworkSpec::default_spec(), &mut Xoshiro256PlusPlus::seed_from_u64(seed))
    }

    #[test]
    fn wiring_has_the_spec_counts_per_pair_and_in_total() {
        let syn = built(7);
        assert_eq!(syn.len(), 115_310);
        assert_eq!(NetworkSpec::default_spec().synapse_count(), 115_310);
        for from in GROUPS {
            let fanouts = TABLE.iter().find(|(n, _)| *n == from.name()).map(|(_, f)| *f).unwrap_or(&[]);
            for to in GROUPS {
                let want = fanouts.iter().find(|(n, _)| *n == to.name()).map_or(0, |(_, k)| *k);
                // Every single source neuron has exactly the fan-out.
                for pre in from.range() {
                    let got = syn.row(pre).filter(|&s| to.range().contains(&(syn.post[s] as usize))).count();
                    assert_eq!(got, want, "{} neuron {pre} -> {}", from.name(), to.name());
                }
            }
        }
    }

    #[test]
    fn no_self_synapses_and_no_duplicate_pairs() {
        let syn = built(3);
        for pre in 0..N_NEURONS {
            let mut targets: Vec<u16> = syn.row(pre).map(|s| syn.post[s]).collect();
            assert!(!targets.contains(&(pre as u16)), "self synapse at {pre}");
            let n = targets.len();
            targets.sort_unstable();
            targets.dedup();
            assert_eq!(targets.len(), n, "duplicate pair from {pre}");
        }
    }

    #[test]
    fn plastic_synapses_are_excitatory_and_indexed_both_ways() {
        let syn = built(1);
        assert_eq!(syn.n_excitatory, syn.row_start[830] as usize);
        // PY->TCR is fixed, everything else excitatory is plastic in the shipped file.
        let py_tcr = 2 * 300 * 12;
        assert_eq!(syn.plastic_count(), syn.n_excitatory - py_tcr);
        for j in 0..N_NEURONS {
            for k in syn.in_start[j] as usize..syn.in_start[j + 1] as usize {
                let (s, pre) = (syn.incoming[k].synapse(), syn.incoming[k].pre());
                assert_eq!(syn.post[s] as usize, j);
                assert!(syn.is_plastic(pre, s));
            }
        }
        for pre in 830..N_NEURONS {
            assert!(syn.plastic_row(pre).is_empty());
            assert!(syn.row(pre).all(|s| syn.weight[s] < 0.0));
        }
    }

    #[test]
    fn an_incoming_synapse_keeps_its_index_and_source_at_their_largest() {
        let all_to_all = N_NEURONS * (N_NEURONS - 1);
        for (s, pre) in [(0, 0), (all_to_all - 1, N_NEURONS - 1), ((1 << Incoming::SYNAPSE_BITS) - 1, 0), (5, 1089)] {
            let x = Incoming::new(s, pre);
            assert_eq!((x.synapse(), x.pre()), (s, pre));
        }
    }

    #[test]
    fn wiring_depends_on_the_seed_only() {
        assert_eq!(built(5), built(5));
        assert_ne!(built(5).post, built(6).post);
    }

    #[test]
    fn bad_descriptions_are_refused_with_the_reason() {
        let base = DEFAULT_NETWORK_TOML;
        let cases = [
            (base.replace("name = \"TRN\"", "name = \"XYZ\""), "XYZ"),
            (base.replacen("fanout = 75", "fanout = 400", 1), "fanout 400"),
            (base.replacen("weight_mv = -1.0\nplastic = false", "weight_mv = -1.0\nplastic = true", 1), "fixed"),
            (base.replacen("weight_mv = 1.0", "weight_mv = 4.0", 1), "outside"),
            (base.replace("tct-network/1", "tct-network/9"), "format"),
            (base.replacen("to = \"PY_L\"", "to = \"PY_R\"", 1), "twice"),
            (base.replacen("count = 25", "count = 26", 1), "layout"),
            (base.replacen("to = \"PY_R\"", "to = \"Cortex\"", 1), "unknown group"),
            ("not toml [".to_string(), ""),
        ];
        for (text, needle) in cases {
            let err = NetworkSpec::parse(&text).expect_err(needle).to_string();
            assert!(err.contains(needle), "{err:?} should mention {needle:?}");
        }
    }
}
