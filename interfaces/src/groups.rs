//! The nine neuron groups of the TCT network and their fixed index ranges (SPEC section 1).
//!
//! The counts are the paper's (they sum to 1090); the index ranges follow from the counts in
//! this order. The connectivity data file must list the same groups in the same order.

use serde::{Deserialize, Serialize};
use std::ops::Range;

/// One neuron group.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Group {
    /// Right thalamic relay cells (sensor input, right).
    TcrR,
    /// Left thalamic relay cells (sensor input, left).
    TcrL,
    /// Right pyramidal cells (motor output, right).
    PyR,
    /// Left pyramidal cells (motor output, left).
    PyL,
    /// Cortical excitatory interneurons.
    ExIn,
    /// Thalamic inhibitory interneurons.
    In,
    /// Thalamic reticular nucleus.
    Trn,
    /// Fast-spiking cortical inhibitory interneurons.
    FastIn,
    /// Low-threshold-spiking cortical inhibitory interneurons.
    SlowIn,
}

/// All groups in index order.
pub const GROUPS: [Group; 9] = [
    Group::TcrR,
    Group::TcrL,
    Group::PyR,
    Group::PyL,
    Group::ExIn,
    Group::In,
    Group::Trn,
    Group::FastIn,
    Group::SlowIn,
];

const COUNTS: [usize; 9] = [25, 25, 300, 300, 180, 10, 50, 110, 90];

/// Total number of neurons.
pub const N_NEURONS: usize = 1090;
/// Number of TCR neurons (both sides); the sensor input has one current per TCR neuron.
pub const N_TCR: usize = 50;

const _: () = {
    let mut sum = 0;
    let mut i = 0;
    while i < COUNTS.len() {
        sum += COUNTS[i];
        i += 1;
    }
    assert!(sum == N_NEURONS);
    assert!(COUNTS[0] + COUNTS[1] == N_TCR);
};

impl Group {
    /// Position of the group in [`GROUPS`].
    pub const fn index(self) -> usize {
        self as usize
    }

    /// Number of neurons in the group.
    pub const fn count(self) -> usize {
        COUNTS[self as usize]
    }

    /// Index range of the group's neurons.
    pub const fn range(self) -> Range<usize> {
        let mut start = 0;
        let mut i = 0;
        while i < self as usize {
            start += COUNTS[i];
            i += 1;
        }
        start..start + COUNTS[self as usize]
    }

    /// The name used in the data file, the JSON output and the tables.
    pub const fn name(self) -> &'static str {
        match self {
            Group::TcrR => "TCR_R",
            Group::TcrL => "TCR_L",
            Group::PyR => "PY_R",
            Group::PyL => "PY_L",
            Group::ExIn => "ExIN",
            Group::In => "IN",
            Group::Trn => "TRN",
            Group::FastIn => "FastIN",
            Group::SlowIn => "SlowIN",
        }
    }

    /// Looks a group up by its name.
    pub fn from_name(name: &str) -> Option<Group> {
        GROUPS.into_iter().find(|g| g.name() == name)
    }

    /// Whether the group's synapses are excitatory (and so plastic by default).
    pub const fn is_excitatory(self) -> bool {
        matches!(self, Group::TcrR | Group::TcrL | Group::PyR | Group::PyL | Group::ExIn)
    }

    /// The group a neuron index belongs to.
    pub fn of_neuron(neuron: usize) -> Option<Group> {
        GROUPS.into_iter().find(|g| g.range().contains(&neuron))
    }
}

/// Left or right: a sensor, a TCR half, a PY half.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Side {
    /// Right.
    Right,
    /// Left.
    Left,
}

impl Side {
    /// The TCR group relaying this side's sensor.
    pub const fn tcr(self) -> Group {
        match self {
            Side::Right => Group::TcrR,
            Side::Left => Group::TcrL,
        }
    }

    /// The PY group driving this side.
    pub const fn py(self) -> Group {
        match self {
            Side::Right => Group::PyR,
            Side::Left => Group::PyL,
        }
    }

    /// The other side.
    pub const fn opposite(self) -> Side {
        match self {
            Side::Right => Side::Left,
            Side::Left => Side::Right,
        }
    }
}

/// One of the four sensor→motor pathways whose mean weight tells what was learned.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Pathway {
    /// Sensor side (source TCR group).
    pub from: Side,
    /// Motor side (target PY group).
    pub to: Side,
}

impl Pathway {
    /// The four pathways in report order: R→R, R→L, L→R, L→L.
    pub const ALL: [Pathway; 4] = [
        Pathway { from: Side::Right, to: Side::Right },
        Pathway { from: Side::Right, to: Side::Left },
        Pathway { from: Side::Left, to: Side::Right },
        Pathway { from: Side::Left, to: Side::Left },
    ];

    /// Report name, e.g. `"TCR_R->PY_L"`.
    pub const fn name(self) -> &'static str {
        match (self.from, self.to) {
            (Side::Right, Side::Right) => "TCR_R->PY_R",
            (Side::Right, Side::Left) => "TCR_R->PY_L",
            (Side::Left, Side::Right) => "TCR_L->PY_R",
            (Side::Left, Side::Left) => "TCR_L->PY_L",
        }
    }

    /// Whether sensor and motor are on the same side (the pathways the linear robot must grow).
    pub const fn is_same_side(self) -> bool {
        matches!((self.from, self.to), (Side::Right, Side::Right) | (Side::Left, Side::Left))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_tile_the_network_in_order() {
        let mut next = 0;
        for g in GROUPS {
            assert_eq!(g.range().start, next, "{}", g.name());
            next = g.range().end;
            assert_eq!(Group::from_name(g.name()), Some(g));
        }
        assert_eq!(next, N_NEURONS);
        assert_eq!(Group::PyR.range(), 50..350);
        assert_eq!(Group::SlowIn.range(), 1000..1090);
        assert_eq!(Group::of_neuron(839), Some(Group::In));
        assert_eq!(Group::of_neuron(1090), None);
    }

    #[test]
    fn excitatory_groups_are_the_first_830_neurons() {
        let exc: Vec<_> = GROUPS.iter().filter(|g| g.is_excitatory()).collect();
        assert_eq!(exc.len(), 5);
        assert_eq!(Group::ExIn.range().end, 830);
    }
}
