use super::*;
use crate::{BrainConfig, NetworkSpec};
use tct_interfaces::msg::{Episode, Header};
use tct_interfaces::{Side, TcrCurrents};

pub(crate) fn brains() -> Brains {
    let brain = Brain::new(BrainConfig::PAPER, &NetworkSpec::default_spec(), 5).expect("brain");
    Brains::new(brain, 5, 1.0)
}

/// The inputs of one cycle of `phase`, the target on the right, with `dopamine` released.
pub(crate) fn inputs(cycle: u64, phase: Phase, start: bool, seed: u64, dopamine: f32) -> (SensorFrame, RewardSignal) {
    let header = Header { cycle, ..Header::default() };
    let episode = Episode { seed, phase: phase as u8, start: u8::from(start), ..Episode::default() };
    let mut currents = TcrCurrents::default();
    for i in Side::Right.tcr().range() {
        currents.0[i] = 30.0;
    }
    let frame = SensorFrame { header, episode, currents: currents.0, ..SensorFrame::default() };
    (frame, RewardSignal { header, episode, amount: dopamine, reward: dopamine })
}

/// Runs `n` cycles of an episode of `phase` (the first one starts it); returns the spikes.
fn episode(b: &mut Brains, phase: Phase, seed: u64, n: u64) -> Vec<CycleSpikes> {
    (0..n)
        .map(|k| {
            let (f, r) = inputs(k + 1, phase, k == 0, seed, if k % 10 == 9 { 0.5 } else { 0.0 });
            let spikes = b.step(&f, &r).expect("not a stop");
            b.record(&spikes);
            spikes
        })
        .collect()
}

#[test]
fn training_changes_the_brain_and_an_evaluation_runs_on_a_frozen_copy() {
    let mut b = brains();
    let untrained = b.main().weights_sha256();
    episode(&mut b, Phase::Train, 1, 100);
    assert_eq!(b.trained_cycles(), 100);
    let trained = b.main().weights_sha256();
    assert_ne!(trained, untrained, "dopamine-modulated STDP changed the weights");
    // Two trials with the same seed run the same: each is a fresh, reseeded copy.
    let first = episode(&mut b, Phase::EvalAfter, 9, 30);
    let again = episode(&mut b, Phase::EvalAfter, 9, 30);
    assert_eq!(first, again);
    assert!(first.iter().any(|s| s.0.iter().any(|&n| n > 0)), "the evaluated brain fires");
    assert_eq!(b.main().weights_sha256(), trained, "an evaluation does not train");
    assert_eq!(b.trained_cycles(), 100);
    // The training's series was closed when the evaluation began: 100 cycles at 1 s a sample.
    assert_eq!(b.samples().len(), 2, "{:?}", b.samples());
}

#[test]
fn the_stop_runs_nothing_and_the_statistics_cover_the_cycles_since_the_last() {
    let mut b = brains();
    assert!(b.take_stats(Header::default(), 0.0, 0).is_none(), "no cycle yet");
    episode(&mut b, Phase::Run, 1, 20);
    let s = b.take_stats(Header { cycle: 20, ..Header::default() }, 0.32, Phase::Run as u8).expect("stats");
    assert_eq!((s.header.cycle, s.plastic), (20, 0));
    assert!(s.rates_hz.iter().any(|&r| r > 0.0), "{s:?}");
    assert!(b.take_stats(Header::default(), 0.0, 0).is_none(), "the window starts again");
    let (mut f, r) = inputs(21, Phase::Run, false, 1, 0.0);
    f.episode.stop = 1;
    let before = b.main().clone();
    assert!(b.step(&f, &r).is_none());
    assert_eq!(b.main().weights_sha256(), before.weights_sha256());
    assert_eq!(b.main().time_s(), before.time_s(), "the stop ran no cycle");
}

/// A training checkpointed halfway and restored (a resumed or restarted run) keeps the wall time
/// it trained before the checkpoint: `train_wall_s` counts both launches' training, not the
/// time between them (it was 0 after a restore in the middle of the training).
#[test]
fn a_checkpointed_training_carries_its_wall_time() {
    let mut b = brains();
    episode(&mut b, Phase::Train, 1, 2);
    std::thread::sleep(std::time::Duration::from_millis(60));
    b.fold_train_wall();
    let saved: Brains = serde_json::from_value(serde_json::to_value(&b).expect("save")).expect("load");
    // The gap between the death and the restart.
    std::thread::sleep(std::time::Duration::from_millis(120));
    let mut again = saved;
    again.restored();
    std::thread::sleep(std::time::Duration::from_millis(30));
    again.end_training();
    let wall = again.train_wall_s();
    assert!(wall >= 0.09, "60 ms before the checkpoint and 30 ms after the restore: {wall}");
    assert!(wall < 0.21, "the 120 ms between them counted: {wall}");
}
