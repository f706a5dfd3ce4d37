//! The schedule of a run: which episodes the gateway plays, in order. The gateway drives it and
//! tags every cycle with its episode, so every stage knows when to reset and what to do.

use crate::{Placement, WorldConfig};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use tct_interfaces::msg::Phase;
use tct_interfaces::{CYCLE_S, stream_seed, streams};

/// The fixed trials of an experiment: the same start positions and noise seeds for the brain
/// before training, after it and for the direction control (a paired comparison).
#[derive(Debug, Clone, PartialEq)]
pub struct TrialSet {
    /// Start positions.
    pub placements: Vec<Placement>,
    /// Per-trial seed of babbling and sensor noise.
    pub seeds: Vec<u64>,
}

impl TrialSet {
    /// `n` trials drawn from `seed`.
    pub fn new(world: &WorldConfig, seed: u64, n: usize) -> TrialSet {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(stream_seed(seed, streams::EVAL_PLACEMENTS));
        TrialSet {
            placements: (0..n).map(|_| Placement::random(world, &mut rng)).collect(),
            seeds: (0..n as u64).map(|k| stream_seed(stream_seed(seed, streams::EVAL_TRIALS), k)).collect(),
        }
    }
}

/// One episode.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum EpisodeSpec {
    /// Training for `cycles` cycles (or until `until_catches` catches).
    Train {
        /// Length in cycles.
        cycles: u64,
        /// Stop after this many catches.
        until_catches: Option<u64>,
    },
    /// One evaluation trial: from `placement` until the catch or `max_cycles`.
    Trial {
        /// Which evaluation.
        phase: Phase,
        /// Trial number.
        index: u32,
        /// Start position.
        placement: Placement,
        /// Seed of the trial's noise.
        seed: u64,
        /// Timeout in cycles.
        max_cycles: u64,
    },
    /// The frozen brain driving the robot, targets respawning, for `cycles` cycles.
    Run {
        /// Length in cycles.
        cycles: u64,
    },
}

/// What to run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScheduleOptions {
    /// Experiment seed.
    pub seed: u64,
    /// Evaluation trials per condition (0: no evaluation).
    pub eval_trials: usize,
    /// Trial timeout, s.
    pub eval_timeout_s: f64,
    /// Training, simulated s.
    pub train_s: f64,
    /// Stop training after this many catches.
    pub until_catches: Option<u64>,
    /// Frozen run after everything else, simulated s.
    pub duration_s: f64,
}

/// Cycles in `s` seconds.
pub fn cycles_in(s: f64) -> u64 {
    (s / CYCLE_S).round() as u64
}

/// The episodes of a run, in order: evaluation before training, training, evaluation after
/// training, the direction control, the frozen run; each part only when asked for.
pub fn schedule(world: &WorldConfig, o: &ScheduleOptions) -> Vec<EpisodeSpec> {
    let set = TrialSet::new(world, o.seed, o.eval_trials);
    let max_cycles = cycles_in(o.eval_timeout_s).max(1);
    let trials = |phase: Phase| {
        set.placements.iter().zip(&set.seeds).enumerate().map(move |(i, (&placement, &seed))| EpisodeSpec::Trial {
            phase,
            index: i as u32,
            placement,
            seed,
            max_cycles,
        })
    };
    let mut out: Vec<EpisodeSpec> = trials(Phase::EvalBefore).collect();
    let train = cycles_in(o.train_s);
    if train > 0 {
        out.push(EpisodeSpec::Train { cycles: train, until_catches: o.until_catches });
    }
    out.extend(trials(Phase::EvalAfter));
    out.extend(trials(Phase::EvalControl));
    let run = cycles_in(o.duration_s);
    if run > 0 {
        out.push(EpisodeSpec::Run { cycles: run });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schedule_orders_and_pairs_the_evaluations() {
        let o = ScheduleOptions {
            seed: 3,
            eval_trials: 4,
            eval_timeout_s: 1.6,
            train_s: 16.0,
            until_catches: None,
            duration_s: 0.0,
        };
        let s = schedule(&WorldConfig::PAPER, &o);
        assert_eq!(s.len(), 13);
        assert!(matches!(s[4], EpisodeSpec::Train { cycles: 1000, .. }));
        let trial = |e: &EpisodeSpec| match *e {
            EpisodeSpec::Trial { phase, index, placement, seed, max_cycles } => {
                (phase, index, placement, seed, max_cycles)
            }
            _ => panic!("not a trial: {e:?}"),
        };
        for i in 0..4 {
            let (b, a, c) = (trial(&s[i]), trial(&s[5 + i]), trial(&s[9 + i]));
            assert_eq!((b.0, a.0, c.0), (Phase::EvalBefore, Phase::EvalAfter, Phase::EvalControl));
            assert_eq!((b.2, b.3), (a.2, a.3));
            assert_eq!((b.2, b.3), (c.2, c.3));
            assert_eq!(b.4, 100);
        }
        let none = ScheduleOptions { eval_trials: 0, train_s: 0.0, duration_s: 0.5, ..o };
        assert_eq!(schedule(&WorldConfig::PAPER, &none), vec![EpisodeSpec::Run { cycles: 31 }]);
    }
}
