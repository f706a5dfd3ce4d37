//! Joining the brain's two inputs: the sensor frame and the dopamine release of the same
//! cycle arrive separately, by two paths through the pipeline, and a cycle runs once both are
//! there.

use tct_interfaces::msg::{RewardSignal, SensorFrame};

/// The inputs waiting for their partner, each with when it arrived (ns).
#[derive(Debug, Clone, Copy, Default)]
pub struct Pairing {
    frame: Option<(SensorFrame, u64)>,
    reward: Option<(RewardSignal, u64)>,
}

impl Pairing {
    /// Holds a sensor frame received at `at_ns`; returns whether it replaced one that never
    /// found its reward (a dropped input).
    pub fn frame(&mut self, f: SensorFrame, at_ns: u64) -> bool {
        self.frame.replace((f, at_ns)).is_some()
    }

    /// Holds a reward received at `at_ns`; returns whether it replaced one that never found its
    /// frame.
    pub fn reward(&mut self, r: RewardSignal, at_ns: u64) -> bool {
        self.reward.replace((r, at_ns)).is_some()
    }

    /// The frame and reward of one cycle, with when the later of the two arrived; `None` while
    /// one is missing. Of two that belong to different cycles the older can never get its
    /// partner: it is dropped and counted in `dropped`.
    pub fn take(&mut self, dropped: &mut u64) -> Option<(SensorFrame, RewardSignal, u64)> {
        loop {
            let (Some((f, tf)), Some((r, tr))) = (self.frame, self.reward) else { return None };
            if f.header.cycle == r.header.cycle {
                self.frame = None;
                self.reward = None;
                return Some((f, r, tf.max(tr)));
            }
            *dropped += 1;
            if f.header.cycle < r.header.cycle {
                self.frame = None;
            } else {
                self.reward = None;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tct_interfaces::msg::Header;

    fn frame(cycle: u64) -> SensorFrame {
        SensorFrame { header: Header { cycle, ..Header::default() }, ..SensorFrame::default() }
    }

    fn reward(cycle: u64) -> RewardSignal {
        RewardSignal { header: Header { cycle, ..Header::default() }, ..RewardSignal::default() }
    }

    #[test]
    fn a_cycle_runs_when_both_of_its_inputs_are_there_and_an_orphan_is_dropped() {
        let mut p = Pairing::default();
        let mut dropped = 0;
        assert!(!p.frame(frame(1), 10));
        assert!(p.take(&mut dropped).is_none(), "the reward of cycle 1 is missing");
        assert!(!p.reward(reward(1), 30));
        let (f, r, at) = p.take(&mut dropped).expect("cycle 1 is complete");
        assert_eq!((f.header.cycle, r.header.cycle, at), (1, 1, 30), "it runs from the later arrival");
        // The reward of cycle 2 was lost: the frame of cycle 2 never gets its partner.
        assert!(!p.frame(frame(2), 40));
        assert!(!p.reward(reward(3), 50));
        assert!(p.take(&mut dropped).is_none());
        assert_eq!(dropped, 1);
        assert!(!p.frame(frame(3), 60));
        assert_eq!(p.take(&mut dropped).map(|(f, _, at)| (f.header.cycle, at)), Some((3, 60)));
        // A frame that replaces an unpaired one is a drop the caller counts.
        assert!(!p.frame(frame(4), 70));
        assert!(p.frame(frame(5), 80));
        assert_eq!(dropped, 1);
    }
}
