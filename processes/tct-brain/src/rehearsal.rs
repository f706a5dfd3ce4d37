//! The brain process's rehearsal: in its pre-wake, before the next sensor frame is due, the
//! brain runs one cycle on the last frame's input and takes it back, so that the real cycle
//! starts with its code, its branch history and its data in the core's caches.
//!
//! After 16 ms asleep (or spinning in place) on a VM a frozen cycle costs 2-3x its back-to-back
//! time: reading the state back alone ([`Brain::warm_caches`]) recovers part of it, the code and
//! the branch predictors stay cold (`cycle_time --brain`, README "Deadlines"). A frozen brain
//! (every wall-clock run of a trained brain) rehearses in place ([`Brain::rehearse_in_place`]):
//! its own cycle, then everything the cycle changed put back, so that the arrays warmed are the
//! ones the real cycle reads; it rehearses again while it waits whenever its last rehearsal is
//! [`REPEAT_AFTER`] old (the spin's system calls wear the warmth off), and the input stops a
//! rehearsal part way ([`Rehearsal::run`]'s `stop`). A plastic one rehearses on a copy of
//! itself, then reads its own state through once: the copy is scratch, taken again when the
//! next cycle's brain becomes plastic and every [`REFRESH_CYCLES`], so that it never strays far
//! from the brain it stands for. Either way the run's results do not depend on it.

use crate::Brain;
use crate::brain::CycleState;
use crate::brains::Brains;
use std::time::{Duration, Instant};
use tct_interfaces::{DopamineRelease, TcrCurrents};

/// The copy is taken again after this many cycles (about a minute): a plastic copy learns from
/// inputs without their rewards' timing and would drift away from the brain it stands for.
pub const REFRESH_CYCLES: u64 = 3750;

/// What the pre-wake does before the brain's cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum WarmUp {
    /// A cycle on the last input taken back (a frozen brain's own, a plastic brain's copy's,
    /// then its own state read through).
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
    /// A plastic brain's copy (none while the next brain is frozen).
    copy: Option<Brain>,
    /// What a frozen brain's rehearsal puts back.
    saved: Option<CycleState>,
    /// Cycles since the copy was taken.
    age: u64,
    /// The last cycle's input (none before the first cycle: nothing to rehearse on yet).
    input: Option<(TcrCurrents, DopamineRelease)>,
    /// Cycles rehearsed to their end, in place or on the copy (the process's summary).
    pub rehearsed: u64,
    /// Rehearsals in place stopped part way by the input.
    pub stopped: u64,
    /// When the last rehearsal ended.
    last: Option<Instant>,
}

impl Rehearsal {
    /// A rehearsal doing `how`.
    pub fn new(how: WarmUp) -> Rehearsal {
        Rehearsal { how, copy: None, saved: None, age: 0, input: None, rehearsed: 0, stopped: 0, last: None }
    }

    /// After a cycle on `tcr` and `release`, its output sent: keeps the input for the next
    /// rehearsal and, when the brain the next cycle runs on is plastic (a frozen one rehearses
    /// in place) and the copy is not, or the copy is [`REFRESH_CYCLES`] old, takes the copy
    /// again (here, with the cycle's spikes on their way, not in the pre-wake).
    pub fn after_cycle(&mut self, brains: &Brains, tcr: &TcrCurrents, release: DopamineRelease) {
        if self.how != WarmUp::Rehearse {
            return;
        }
        self.input = Some((*tcr, release));
        self.age += 1;
        let next = brains.next_brain();
        if next.can_rehearse_in_place() {
            self.copy = None;
            return;
        }
        let stale = self.copy.as_ref().is_none_or(|c| c.is_plastic() != next.is_plastic());
        if stale || self.age >= REFRESH_CYCLES {
            let mut copy = next.clone();
            // Scratch: it keeps no raster of its spikes.
            copy.take_raster();
            self.copy = Some(copy);
            self.age = 0;
        }
    }

    /// The pre-wake: the rehearsal (in place, stopped part way when `stop` says the input
    /// came, or the copy's cycle and then `brains`' next brain's state read through); a value
    /// of what it computed for the caller to keep (so that none of it is optimised away).
    pub fn run(&mut self, brains: &mut Brains, stop: impl FnMut() -> bool) -> u64 {
        let mut seen = 0;
        if self.how == WarmUp::Rehearse {
            if let Some(v) = self.in_place(brains, stop) {
                return v;
            }
            if let (Some(copy), Some((tcr, release))) = (self.copy.as_mut(), self.input.as_ref()) {
                seen = fold(copy.run_cycle(tcr, *release));
                self.rehearsed += 1;
            }
        }
        self.last = Some(Instant::now());
        if self.how == WarmUp::None {
            return seen;
        }
        seen ^ brains.warm_caches()
    }

    /// At a further turn of the pre-wake's spin: when the last rehearsal is [`REPEAT_AFTER`]
    /// old and the brain rehearses in place, another (what the spin's system calls wore off).
    pub fn run_again(&mut self, brains: &mut Brains, stop: impl FnMut() -> bool) -> u64 {
        if self.how != WarmUp::Rehearse || self.last.is_none_or(|t| t.elapsed() < REPEAT_AFTER) {
            return 0;
        }
        self.in_place(brains, stop).unwrap_or(0)
    }

    /// The rehearsal in place, where there is an input to rehearse on and the next brain can.
    fn in_place(&mut self, brains: &mut Brains, stop: impl FnMut() -> bool) -> Option<u64> {
        let (tcr, release) = self.input.as_ref()?;
        let (s, whole) = brains.next_brain_mut().rehearse_in_place(tcr, *release, &mut self.saved, stop)?;
        self.last = Some(Instant::now());
        if whole {
            self.rehearsed += 1;
        } else {
            self.stopped += 1;
        }
        Some(fold(s))
    }
}

/// A checksum of spike counts.
fn fold(s: tct_interfaces::CycleSpikes) -> u64 {
    s.0.iter().fold(0u64, |a, &n| a ^ u64::from(n))
}

/// How old the last rehearsal may be before the spin runs another. Measured in the graph
/// (README, "The brain rehearses in place"): once at the start of the pre-wake, the brain's
/// network cycle p50 was 83-93 µs; again every 200 µs, 60-74; every 100 µs or all the time,
/// the same within the noise.
pub const REPEAT_AFTER: Duration = Duration::from_micros(200);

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
                std::hint::black_box(r.run(&mut b, || false));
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
    fn a_copy_is_kept_only_for_a_plastic_brain_and_taken_again_when_old() {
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
        assert!(r.copy.is_none(), "a frozen brain rehearses in place");
        r.run(&mut b, || false);
        assert!(r.saved.is_some(), "in place");
        step(&mut b, &mut r, Phase::Train, true);
        assert!(r.copy.as_ref().expect("a copy").is_plastic());
        assert_eq!(r.age, 0);
        // The copy drifts from what it stands for: taken again after REFRESH_CYCLES.
        r.age = REFRESH_CYCLES - 2;
        step(&mut b, &mut r, Phase::Train, false);
        assert_eq!(r.age, REFRESH_CYCLES - 1);
        step(&mut b, &mut r, Phase::Train, false);
        assert_eq!(r.age, 0, "taken again");
    }
}
