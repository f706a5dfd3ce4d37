use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// What the pipeline is doing in a cycle. The gateway drives the schedule; every stage reacts
/// to it, so no side channel is needed and a lockstep run is exactly reproducible.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[repr(u8)]
pub enum Phase {
    /// Training: plasticity on, targets respawn.
    Train = 0,
    /// Evaluation of the brain before training.
    EvalBefore = 1,
    /// Evaluation of the trained brain.
    EvalAfter = 2,
    /// Evaluation of the direction control.
    EvalControl = 3,
    /// Running the brain frozen, targets respawn (wall-clock demonstrations).
    Run = 4,
}

impl Phase {
    /// The wire value of no phase yet: a gateway before its first cycle.
    pub const NONE: u8 = u8::MAX;

    /// From its wire value.
    pub fn from_u8(v: u8) -> Option<Phase> {
        Some(match v {
            0 => Phase::Train,
            1 => Phase::EvalBefore,
            2 => Phase::EvalAfter,
            3 => Phase::EvalControl,
            4 => Phase::Run,
            _ => return None,
        })
    }

    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Train => "train",
            Phase::EvalBefore => "eval-before",
            Phase::EvalAfter => "eval-after",
            Phase::EvalControl => "eval-control",
            Phase::Run => "run",
        }
    }

    /// Whether this is one of the evaluations.
    pub fn is_evaluation(self) -> bool {
        matches!(self, Phase::EvalBefore | Phase::EvalAfter | Phase::EvalControl)
    }
}

/// The episode a cycle belongs to.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend, Serialize, Deserialize)]
pub struct Episode {
    /// Seed of the episode's sensor noise and brain babbling (a trial seed in evaluations, the
    /// experiment seed in training).
    pub seed: u64,
    /// Trial number within an evaluation (0 in training).
    pub trial: u32,
    /// [`Phase`] as `u8`.
    pub phase: u8,
    /// 1 on the first cycle of an episode: stages reset their per-episode state.
    pub start: u8,
    /// 1 when the schedule is over: no more cycles follow; stages finish and exit.
    pub stop: u8,
    /// Padding.
    pub reserved: u8,
}

impl Episode {
    /// The phase (training when the wire value is unknown).
    pub fn phase(&self) -> Phase {
        Phase::from_u8(self.phase).unwrap_or(Phase::Train)
    }

    /// Whether this cycle starts an episode.
    pub fn starts(&self) -> bool {
        self.start != 0
    }

    /// Whether the schedule is over.
    pub fn stops(&self) -> bool {
        self.stop != 0
    }
}

const _: () = assert!(core::mem::size_of::<Episode>() == 16);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phases_round_trip_and_unknown_is_refused() {
        for p in [Phase::Train, Phase::EvalBefore, Phase::EvalAfter, Phase::EvalControl, Phase::Run] {
            assert_eq!(Phase::from_u8(p as u8), Some(p));
        }
        assert_eq!(Phase::from_u8(9), None);
    }
}
