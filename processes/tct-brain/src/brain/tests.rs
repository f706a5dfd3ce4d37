use super::*;
use tct_interfaces::Side;

fn brain(seed: u64) -> Brain {
    Brain::new(BrainConfig::PAPER, &NetworkSpec::default_spec(), seed).expect("brain")
}

fn sensing(side: Side, current: f32) -> TcrCurrents {
    let mut t = TcrCurrents::default();
    for i in side.tcr().range() {
        t.0[i] = current;
    }
    t
}

#[test]
fn same_seed_same_weights_different_seed_different_weights() {
    let run = |seed| {
        let mut b = brain(seed);
        for k in 0..200 {
            let release = DopamineRelease { amount: if k % 50 == 49 { 0.5 } else { 0.0 } };
            b.run_cycle(&sensing(Side::Right, 20.0), release);
        }
        b.weights_sha256()
    };
    assert_eq!(run(1), run(1));
    assert_ne!(run(1), run(2));
}

#[test]
fn every_group_fires_at_a_plausible_rate_while_sensing() {
    let mut b = brain(3);
    b.set_plastic(false);
    let mut total = [0u64; 9];
    let cycles = 250; // 4 s
    for k in 0..cycles {
        let side = if k < cycles / 2 { Side::Right } else { Side::Left };
        let s = b.run_cycle(&sensing(side, 30.0), DopamineRelease::default());
        for (t, c) in total.iter_mut().zip(s.0) {
            *t += c as u64;
        }
    }
    let secs = cycles as f64 * 0.016;
    for g in GROUPS {
        let hz = total[g.index()] as f64 / secs / g.count() as f64;
        assert!((0.5..200.0).contains(&hz), "{} fires at {hz:.2} Hz", g.name());
    }
}

#[test]
fn the_sensed_side_drives_its_tcr_group() {
    let mut b = brain(4);
    let mut r = 0;
    let mut l = 0;
    for _ in 0..100 {
        let s = b.run_cycle(&sensing(Side::Right, 30.0), DopamineRelease::default());
        r += s.of(Group::TcrR);
        l += s.of(Group::TcrL);
    }
    assert!(r > 10 * l.max(1), "TCR_R {r} vs TCR_L {l}");
}

#[test]
fn frozen_plasticity_keeps_weights() {
    let mut b = brain(5);
    b.set_plastic(false);
    let before = b.weights_sha256();
    for _ in 0..100 {
        b.run_cycle(&sensing(Side::Left, 30.0), DopamineRelease { amount: 1.0 });
    }
    assert_eq!(b.weights_sha256(), before);
}

/// A brain's state goes into checkpoints as postcard, which has no field names: with and
/// without a schedule it must read back whole (a skipped `None` would shift every later field).
#[test]
fn a_brain_with_or_without_a_schedule_survives_a_checkpoint_encoding() {
    use crate::stdp::RateSchedule;
    for schedule in [None, Some(RateSchedule { initial: 0.25, tau_s: 1000.0 })] {
        let mut cfg = BrainConfig::TUNED;
        cfg.plasticity.schedule = schedule;
        let mut b = Brain::new(cfg, &NetworkSpec::default_spec(), 8).expect("brain");
        for _ in 0..20 {
            b.run_cycle(&sensing(Side::Left, 30.0), DopamineRelease { amount: 0.3 });
        }
        let bytes = postcard::to_allocvec(&b).expect("encodes");
        let mut back: Brain = postcard::from_bytes(&bytes).expect("decodes");
        assert_eq!(back.config(), b.config());
        assert_eq!((back.trained_s(), back.weights_sha256()), (b.trained_s(), b.weights_sha256()));
        // And it runs on exactly as the original.
        for _ in 0..5 {
            b.run_cycle(&sensing(Side::Left, 30.0), DopamineRelease { amount: 0.3 });
            back.run_cycle(&sensing(Side::Left, 30.0), DopamineRelease { amount: 0.3 });
        }
        assert_eq!(back.weights_sha256(), b.weights_sha256(), "schedule {schedule:?}");
    }
}

/// The learning-rate schedule's clock counts plastic training only, survives a brain file, and
/// a file without it starts the schedule from its beginning.
#[test]
fn the_schedule_clock_counts_plastic_cycles_and_travels_with_a_saved_brain() {
    use crate::brain_file::BrainFile;
    use crate::stdp::RateSchedule;
    let mut cfg = BrainConfig::TUNED;
    cfg.plasticity.schedule = Some(RateSchedule { initial: 0.25, tau_s: 1.0 });
    let mut b = Brain::new(cfg, &NetworkSpec::default_spec(), 3).expect("brain");
    assert_eq!(b.learning_rate(), 0.25);
    for _ in 0..50 {
        b.run_cycle(&sensing(Side::Right, 30.0), DopamineRelease { amount: 0.0 });
    }
    let trained = 50.0 * STEPS_PER_CYCLE as f64 * DT_MS as f64 * 1e-3;
    assert!((b.trained_s() - trained).abs() < 1e-9, "{}", b.trained_s());
    b.set_plastic(false);
    for _ in 0..50 {
        b.run_cycle(&sensing(Side::Right, 30.0), DopamineRelease { amount: 0.0 });
    }
    assert!((b.trained_s() - trained).abs() < 1e-9, "evaluation moved the clock to {}", b.trained_s());
    assert!(b.learning_rate() < 0.25 && b.learning_rate() > 1.0 / 32.0);
    let file = BrainFile::of(&b, serde_json::json!({ "seed": 3 }));
    let loaded = BrainFile::from_bytes(&file.to_bytes(), cfg.plasticity.w_max_mv).expect("reads back");
    assert_eq!(loaded.plastic_s(), b.trained_s());
    let again = loaded.into_brain(cfg, 3).expect("brain");
    assert_eq!((again.trained_s(), again.learning_rate()), (b.trained_s(), b.learning_rate()));
    let old = BrainFile { meta: r#"{"seed":3}"#.into(), ..file };
    assert_eq!(old.into_brain(cfg, 3).expect("brain").learning_rate(), 0.25);
}

#[test]
fn shuffle_control_keeps_each_tcr_neurons_weights_and_mixes_sides() {
    let mut b = brain(6);
    // Make TCR_R -> PY_R strong and TCR_R -> PY_L weak, then shuffle.
    let py_r = Group::PyR.range();
    let row: Vec<usize> = b.syn.row(0).collect();
    for &s in &row {
        let j = b.syn.post[s] as usize;
        if py_r.contains(&j) {
            b.syn.weight[s] = 3.0;
        } else if Group::PyL.range().contains(&j) {
            b.syn.weight[s] = 0.0;
        }
    }
    let sum_before: f32 = row.iter().map(|&s| b.syn.weight[s]).sum();
    b.shuffle_tcr_to_py(9);
    let sum_after: f32 = row.iter().map(|&s| b.syn.weight[s]).sum();
    assert!((sum_before - sum_after).abs() < 1e-3);
    let to_r: Vec<f32> =
        row.iter().filter(|&&s| py_r.contains(&(b.syn.post[s] as usize))).map(|&s| b.syn.weight[s]).collect();
    let mean_r = to_r.iter().sum::<f32>() / to_r.len() as f32;
    assert!((0.8..2.2).contains(&mean_r), "mean to PY_R after shuffle {mean_r}");
}

#[test]
fn with_a_longer_plasticity_period_dopamine_waits_for_the_next_period_start() {
    let mut cfg = BrainConfig::TUNED;
    cfg.plasticity.period_cycles = 4;
    let mut b = Brain::new(cfg, &NetworkSpec::default_spec(), 5).expect("brain");
    let none = DopamineRelease::default();
    let sense = sensing(Side::Right, 20.0);
    b.run_cycle(&sense, none); // cycle 0 starts a period
    b.run_cycle(&sense, DopamineRelease { amount: 1.0 }); // cycle 1: held
    assert_eq!(b.dopamine(), 0.0);
    b.run_cycle(&sense, DopamineRelease { amount: 0.5 }); // cycle 2: held
    b.run_cycle(&sense, none);
    assert_eq!(b.dopamine(), 0.0);
    b.run_cycle(&sense, none); // cycle 4: the next period takes both
    let decay = (-(STEPS_PER_CYCLE as f64) * DT_MS as f64 / cfg.plasticity.tau_d_ms as f64).exp();
    assert!((b.dopamine() as f64 - 1.5 * decay).abs() < 1e-4, "dopamine {}", b.dopamine());
    // With the default period every release acts at once.
    let mut b = Brain::new(BrainConfig::TUNED, &NetworkSpec::default_spec(), 5).expect("brain");
    b.run_cycle(&sense, none);
    b.run_cycle(&sense, DopamineRelease { amount: 1.0 });
    assert!((b.dopamine() as f64 - decay).abs() < 1e-4, "dopamine {}", b.dopamine());
}

#[test]
fn a_plasticity_period_outside_1_to_16_cycles_is_refused() {
    for bad in [0, 17] {
        let mut cfg = BrainConfig::TUNED;
        cfg.plasticity.period_cycles = bad;
        let err = Brain::new(cfg, &NetworkSpec::default_spec(), 1).expect_err("refused");
        assert!(err.to_string().contains("period_cycles"), "{err}");
    }
}

/// A frozen brain delivers its spikes from a copy of the weights without the eligibilities:
/// every cycle's spikes and the membrane state at the end are those of the interleaved array's
/// delivery, bit for bit, also after the direction control's shuffle changed the weights.
#[test]
fn frozen_delivery_from_the_weight_copy_is_exact() {
    let mut trained = brain(6);
    for k in 0..300 {
        let side = if k / 40 % 2 == 0 { Side::Right } else { Side::Left };
        let release = DopamineRelease { amount: if k % 30 == 29 { 0.5 } else { 0.0 } };
        trained.run_cycle(&sensing(side, 25.0), release);
    }
    for shuffle in [false, true] {
        let mut copy = trained.clone();
        let mut interleaved = trained.clone();
        // One weight is not one per synapse: delivery keeps to the interleaved array.
        interleaved.frozen_weights = vec![f32::NAN];
        for b in [&mut copy, &mut interleaved] {
            b.set_plastic(false);
            if shuffle {
                // After the copy was made: the shuffle must not leave it stale.
                b.run_cycle(&sensing(Side::Right, 20.0), DopamineRelease::default());
                b.shuffle_tcr_to_py(11);
            }
        }
        interleaved.frozen_weights = vec![f32::NAN];
        for k in 0..200 {
            let tcr = sensing(if k / 25 % 2 == 0 { Side::Left } else { Side::Right }, 10.0 + (k % 7) as f32 * 4.0);
            let a = copy.run_cycle(&tcr, DopamineRelease::default());
            let b = interleaved.run_cycle(&tcr, DopamineRelease::default());
            assert_eq!(a.0, b.0, "cycle {k}, shuffled {shuffle}");
        }
        assert_eq!(copy.frozen_weights.len(), copy.syn.weight.len(), "the copy was used");
        assert_eq!(interleaved.frozen_weights.len(), 1, "the interleaved array was used");
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&copy.v), bits(&interleaved.v));
        assert_eq!(copy.weights_sha256(), interleaved.weights_sha256());
    }
    // Plastic again: the copy is gone (delivery reads the interleaved array again).
    let mut b = trained.clone();
    b.set_plastic(false);
    b.run_cycle(&sensing(Side::Right, 20.0), DopamineRelease::default());
    assert!(!b.frozen_weights.is_empty());
    b.set_plastic(true);
    assert!(b.frozen_weights.is_empty());
}

#[test]
fn spikes_are_found_in_neuron_order_in_every_block_word_and_the_tail() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(5);
    let mut found = Vec::new();
    // Empty, full, each neuron alone (block and word edges, the tail past the last block), and
    // random patterns from sparse to dense.
    let mut patterns = vec![vec![0u8; N_NEURONS], vec![1u8; N_NEURONS]];
    for i in 0..N_NEURONS {
        let mut f = vec![0u8; N_NEURONS];
        f[i] = 1;
        patterns.push(f);
    }
    for density in [0.001, 0.01, 0.1, 0.5] {
        for _ in 0..50 {
            patterns.push((0..N_NEURONS).map(|_| u8::from(rng.random::<f64>() < density)).collect());
        }
    }
    for fired in &patterns {
        found.push(9999); // cleared first
        find_spikes(fired, &mut found);
        let expected: Vec<u16> = (0..N_NEURONS).filter(|&i| fired[i] != 0).map(|i| i as u16).collect();
        assert_eq!(found, expected);
    }
}

/// A frozen brain's rehearsal in place leaves it exactly as it was: every byte of its state (a
/// checkpoint's encoding holds every field but the weight copy and the raster) and the weight
/// copy, before and after, across babbling redraws, a held dopamine release and a shift of
/// the delay ring, also after rehearsals stopped part way; the next real cycle's spikes are
/// those without the rehearsal. A plastic brain or one keeping a raster is not rehearsed in
/// place.
#[test]
fn a_rehearsal_in_place_puts_back_everything_a_frozen_cycle_changes() {
    let mut plain = brain(8);
    for k in 0..200 {
        let side = if k / 30 % 2 == 0 { Side::Left } else { Side::Right };
        let release = DopamineRelease { amount: if k % 25 == 24 { 0.5 } else { 0.0 } };
        plain.run_cycle(&sensing(side, 25.0), release);
    }
    let mut keep = None;
    assert!(
        plain.rehearse_in_place(&sensing(Side::Left, 25.0), DopamineRelease::default(), &mut keep, || false).is_none()
    );
    assert!(keep.is_none(), "nothing run while plastic");
    plain.set_plastic(false);
    let mut rehearsed = plain.clone();
    let state = |b: &Brain| (postcard::to_allocvec(b).expect("encodes"), b.frozen_weights.clone());
    let mut spiked = false;
    for k in 0..120 {
        let tcr = sensing(if k / 20 % 2 == 0 { Side::Right } else { Side::Left }, 8.0 + (k % 9) as f32 * 3.0);
        // A release held or not, and a rehearsal on an input other than the real one.
        let release = DopamineRelease { amount: if k % 11 == 3 { 0.4 } else { 0.0 } };
        let other = sensing(if k % 2 == 0 { Side::Left } else { Side::Right }, 30.0);
        let before = state(&rehearsed);
        // Every third rehearsal stopped early, after a number of steps that varies.
        let mut asked = 0;
        let stop_after = if k % 3 == 1 { 1 + k % 13 } else { usize::MAX };
        let (s, whole) = rehearsed
            .rehearse_in_place(&other, DopamineRelease { amount: 0.3 }, &mut keep, || {
                asked += 1;
                asked >= stop_after
            })
            .expect("frozen");
        assert_eq!(whole, stop_after == usize::MAX, "cycle {k}");
        assert_eq!(asked, if whole { STEPS_PER_CYCLE / STOP_EVERY_STEPS - 1 } else { stop_after });
        spiked |= s.0.iter().any(|&n| n > 0);
        let (after, mut expected) = (state(&rehearsed), before);
        if expected.1.is_empty() {
            // The first frozen cycle makes the weight copy (the real one would have).
            expected.1 = rehearsed.syn.weight.iter().collect();
            assert_eq!(k, 0);
        }
        assert!(after == expected, "cycle {k}: the brain is what it was");
        let a = plain.run_cycle(&tcr, release);
        let b = rehearsed.run_cycle(&tcr, release);
        assert_eq!(a.0, b.0, "cycle {k}: the same spikes");
    }
    assert!(spiked, "the rehearsals ran a network that fires");
    assert_eq!(state(&plain), state(&rehearsed));
    rehearsed.record_raster();
    assert!(
        rehearsed
            .rehearse_in_place(&sensing(Side::Left, 25.0), DopamineRelease::default(), &mut keep, || false)
            .is_none()
    );
}
