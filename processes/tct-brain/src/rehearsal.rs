//! The brain process's rehearsal: in its pre-wake, before the next sensor frame is due, the
//! brain runs one cycle of a copy of itself on the last frame's input, then reads its own state
//! through once ([`Brain::warm_caches`]), so that the real cycle starts with its code, its branch
//! history and its data in the core's caches.
//!
//! After 16 ms asleep (or spinning in place) on a VM a frozen cycle costs 2-3x its back-to-back
//! time: reading the state back alone ([`Brain::warm_caches`]) recovers part of it, the code and
//! the branch predictors stay cold (`cycle_time --brain`, README "Deadlines"). The copy is
//! scratch: the real brain is never touched, so the run's results do not depend on it; the
//! copy is taken again when the next cycle's brain changes plasticity (training, evaluation) and
//! every [`REFRESH_CYCLES`], so that it never strays far from the brain it stands for.

use crate::Brain;
use crate::brains::Brains;
use tct_interfaces::{DopamineRelease, TcrCurrents};

/// The copy is taken again after this many cycles (about a minute): a plastic copy learns from
/// inputs without their rewards' timing and would drift away from the brain it stands for.
pub const REFRESH_CYCLES: u64 = 3750;

/// What the pre-wake does before the brain's cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum WarmUp {
    /// A cycle of a copy of the brain on the last input, then its own state read through.
    #[default]
    Rehearse,
    /// Its own state read through ([`Brain::warm_caches`]) only.
    Caches,
    /// Nothing.
    None,
}

/// The copy the pre-wake runs, and the input it runs it on.
#[derive(Debug)]
pub struct Rehearsal {
    how: WarmUp,
    copy: Option<Brain>,
    /// Cycles since the copy was taken.
    age: u64,
    tcr: TcrCurrents,
    release: DopamineRelease,
    /// Cycles the copy ran (the process's summary).
    pub rehearsed: u64,
}

impl Rehearsal {
    /// A rehearsal doing `how`.
    pub fn new(how: WarmUp) -> Rehearsal {
        Rehearsal {
            how,
            copy: None,
            age: 0,
            tcr: TcrCurrents::default(),
            release: DopamineRelease::default(),
            rehearsed: 0,
        }
    }

    /// After a cycle on `tcr` and `release`, its output sent: keeps the input for the next
    /// rehearsal and, when the brain the next cycle runs on is plastic where the copy is not (or
    /// the other way), or the copy is [`REFRESH_CYCLES`] old, takes the copy again (here, with
    /// the cycle's spikes on their way, not in the pre-wake).
    pub fn after_cycle(&mut self, brains: &Brains, tcr: &TcrCurrents, release: DopamineRelease) {
        if self.how != WarmUp::Rehearse {
            return;
        }
        self.tcr = *tcr;
        self.release = release;
        self.age += 1;
        let next = brains.next_brain();
        let stale = self.copy.as_ref().is_none_or(|c| c.is_plastic() != next.is_plastic());
        if stale || self.age >= REFRESH_CYCLES {
            let mut copy = next.clone();
            // Scratch: it keeps no raster of its spikes.
            copy.take_raster();
            self.copy = Some(copy);
            self.age = 0;
        }
    }

    /// The pre-wake: the copy's cycle, then `brains`' next brain's state read through; a value
    /// of both for the caller to keep (so that neither is optimised away).
    pub fn run(&mut self, brains: &Brains) -> u64 {
        let mut seen = 0;
        if let Some(copy) = self.copy.as_mut() {
            seen = copy.run_cycle(&self.tcr, self.release).0.iter().fold(0u64, |a, &n| a ^ u64::from(n));
            self.rehearsed += 1;
        }
        if self.how == WarmUp::None {
            return seen;
        }
        seen ^ brains.warm_caches()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::brains::tests::brains;
    use tct_interfaces::CycleSpikes;
    use tct_interfaces::msg::{Phase, RewardSignal, SensorFrame};

    /// Cycle `cycle` of an episode of `phase` ([`crate::brains::tests::inputs`]), dopamine
    /// released every seventh cycle.
    fn inputs(cycle: u64, phase: Phase, start: bool) -> (SensorFrame, RewardSignal) {
        let dopamine = if cycle.is_multiple_of(7) { 0.5 } else { 0.0 };
        crate::brains::tests::inputs(cycle, phase, start, 3, dopamine)
    }

    /// `n` cycles of training then `n` of an evaluation, each cycle preceded by `how`'s
    /// pre-wake (as the brain process runs them); the spikes, the weights' hash, and the
    /// rehearsal.
    fn run(how: WarmUp, n: u64) -> (Vec<CycleSpikes>, String, Rehearsal) {
        let mut b = brains();
        let mut r = Rehearsal::new(how);
        let mut spikes = Vec::new();
        for (phase, from) in [(Phase::Train, 0), (Phase::EvalAfter, n)] {
            for k in 0..n {
                std::hint::black_box(r.run(&b));
                let (f, d) = inputs(from + k + 1, phase, k == 0);
                let s = b.step(&f, &d).expect("not a stop");
                r.after_cycle(&b, &f.tcr_currents(), d.release());
                b.record(&s);
                spikes.push(s);
            }
        }
        (spikes, b.main().weights_sha256(), r)
    }

    #[test]
    fn rehearsing_changes_nothing_of_the_brain_and_runs_a_copy_before_every_cycle_but_the_first() {
        let (plain, plain_sha, none) = run(WarmUp::None, 40);
        let (cached, cached_sha, caches) = run(WarmUp::Caches, 40);
        let (rehearsed, rehearsed_sha, r) = run(WarmUp::Rehearse, 40);
        assert!(plain.iter().any(|s| s.0.iter().any(|&n| n > 0)), "the brain fires");
        assert_eq!(rehearsed, plain, "the same spikes in every cycle");
        assert_eq!(cached, plain);
        assert_eq!(rehearsed_sha, plain_sha, "the same weights");
        assert_eq!(cached_sha, plain_sha);
        // Before the first cycle there is no input to rehearse on yet.
        assert_eq!(r.rehearsed, 79);
        assert_eq!((none.rehearsed, caches.rehearsed), (0, 0));
    }

    #[test]
    fn the_copy_follows_the_next_brains_plasticity_and_is_taken_again_when_old() {
        let mut b = brains();
        let mut r = Rehearsal::new(WarmUp::Rehearse);
        let mut cycle = 0;
        let mut step = |b: &mut Brains, r: &mut Rehearsal, phase: Phase, start: bool| {
            cycle += 1;
            let (f, d) = inputs(cycle, phase, start);
            b.step(&f, &d).expect("not a stop");
            r.after_cycle(b, &f.tcr_currents(), d.release());
        };
        step(&mut b, &mut r, Phase::Train, true);
        assert!(r.copy.as_ref().expect("a copy").is_plastic(), "a copy of the brain in training");
        step(&mut b, &mut r, Phase::EvalAfter, true);
        assert!(!r.copy.as_ref().expect("a copy").is_plastic(), "a frozen copy for the evaluation");
        assert_eq!(r.age, 0);
        // The copy drifts from what it stands for: taken again after REFRESH_CYCLES.
        r.age = REFRESH_CYCLES - 2;
        step(&mut b, &mut r, Phase::EvalAfter, false);
        assert_eq!(r.age, REFRESH_CYCLES - 1);
        step(&mut b, &mut r, Phase::EvalAfter, false);
        assert_eq!(r.age, 0, "taken again");
        step(&mut b, &mut r, Phase::Train, true);
        assert!(r.copy.as_ref().expect("a copy").is_plastic());
    }
}
