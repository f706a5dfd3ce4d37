use super::*;
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use tct_interfaces::N_NEURONS;

const CYCLE: usize = 64;

/// Synapse lists with the given (pre, post) pairs, all plastic.
fn synapses(pairs: &[(usize, usize)], w: f32) -> Synapses {
    let mut pairs = pairs.to_vec();
    pairs.sort();
    let mut row_start = vec![0u32; N_NEURONS + 1];
    for &(pre, _) in &pairs {
        row_start[pre + 1] += 1;
    }
    for i in 0..N_NEURONS {
        row_start[i + 1] += row_start[i];
    }
    let plastic_end = row_start[1..].to_vec();
    let post = pairs.iter().map(|&(_, j)| j as u16).collect();
    let n = pairs.len();
    Synapses::with_incoming(row_start, plastic_end, post, vec![w; n], n)
}

fn cfg() -> PlasticityConfig {
    PlasticityConfig { w_max_mv: 100.0, ..PlasticityConfig::PAPER }
}

/// Drives `p` through `steps` steps, spikes from `spikes_at(step)`, dopamine `d0` at each cycle
/// start.
fn drive(
    p: &mut Plasticity,
    syn: &mut Synapses,
    steps: usize,
    d0: impl Fn(usize) -> f32,
    spikes_at: impl Fn(usize) -> Vec<u16>,
) {
    for t in 0..steps {
        if t % CYCLE == 0 {
            p.begin_cycle(d0(t / CYCLE), syn);
        }
        p.on_spikes(&spikes_at(t), syn);
        if t % CYCLE == CYCLE - 1 {
            p.end_cycle(syn);
        }
    }
}

/// Eligibility after one pre spike and one post spike `lag_ms` later (negative: post first),
/// with no dopamine.
fn pairing(lag_ms: f32) -> f32 {
    let mut syn = synapses(&[(0, 60)], 1.0);
    let c = PlasticityConfig { tonic_dopamine: 0.0, tau_c_ms: 1e9, ..cfg() };
    let mut p = Plasticity::new(c, &syn, CYCLE);
    let lag = (lag_ms / DT_MS).round() as i64;
    let (t_pre, t_post) = if lag >= 0 { (10usize, 10 + lag as usize) } else { (10 + (-lag) as usize, 10) };
    drive(
        &mut p,
        &mut syn,
        t_pre.max(t_post) + 1,
        |_| 0.0,
        |t| {
            let mut v = Vec::new();
            if t == t_pre {
                v.push(0);
            }
            if t == t_post {
                v.push(60);
            }
            v
        },
    );
    assert_eq!(syn.weight[0], 1.0, "no dopamine, no weight change");
    syn.weight.eligibility(0)
}

#[test]
fn stdp_window_has_the_right_signs_and_time_course() {
    let c = cfg();
    for lag in [0.25f32, 5.0, 20.0, 40.0] {
        let pot = pairing(lag);
        let dep = pairing(-lag);
        let want_pot = c.a_plus * (-lag / c.tau_plus_ms).exp();
        let want_dep = -c.a_minus * (-lag / c.tau_minus_ms).exp();
        assert!((pot - want_pot).abs() < 1e-4 * want_pot.abs().max(1.0), "lag {lag}: {pot} vs {want_pot}");
        assert!((dep - want_dep).abs() < 1e-4 * want_dep.abs().max(1.0), "lag {lag}: {dep} vs {want_dep}");
        assert!(pot > 0.0 && dep < 0.0);
    }
    // Simultaneous spikes do not pair.
    assert_eq!(pairing(0.0), 0.0);
    // Effective for about 100 ms (paper Fig. 9): below 2 % of the peak past 80 ms, nothing at 100.
    assert!(pairing(80.0) < 0.02 * pairing(0.25));
    assert!(pairing(80.0) > 0.0);
    assert_eq!(pairing(100.0), 0.0);
    assert_eq!(pairing(-100.0), 0.0);
    // And still clearly there at one time constant.
    assert!(pairing(20.0) > 0.3 * pairing(0.25));
}

#[test]
fn eligibility_decays_with_tau_c_and_moves_weights_only_with_dopamine() {
    let mut syn = synapses(&[(0, 60)], 1.0);
    let mut p = Plasticity::new(PlasticityConfig { tonic_dopamine: 0.0, ..cfg() }, &syn, CYCLE);
    let spikes = |t: usize| match t {
        1 => vec![0],
        5 => vec![60],
        _ => vec![],
    };
    drive(&mut p, &mut syn, CYCLE, |_| 0.0, spikes);
    let c0 = syn.weight.eligibility(0);
    // One more second with no dopamine: no weight change, c decays by e^-1.
    let cycles_per_s = (1000.0 / (CYCLE as f32 * DT_MS)) as usize;
    drive(&mut p, &mut syn, CYCLE * cycles_per_s, |_| 0.0, |_| vec![]);
    assert_eq!(syn.weight[0], 1.0);
    let ratio = syn.weight.eligibility(0) / c0;
    let elapsed_ms = (CYCLE * cycles_per_s) as f32 * DT_MS;
    assert!((ratio - (-elapsed_ms / 1000.0).exp()).abs() < 1e-4, "decay ratio {ratio}");
    // Positive dopamine with positive c raises the weight, negative lowers it.
    drive(&mut p, &mut syn, CYCLE, |_| 1.0, |_| vec![]);
    assert!(syn.weight[0] > 1.0);
    let w = syn.weight[0];
    drive(&mut p, &mut syn, CYCLE, |_| -1.0, |_| vec![]);
    assert!(syn.weight[0] < w);
}

/// The cycle-wise closed form against the per-step reference on random spike trains and
/// dopamine, over 20 s: at every cycle end every weight agrees within 1e-4 of the largest weight
/// change (f32 rounding; no bound is reached).
#[test]
fn exact_update_matches_the_per_step_reference() {
    matches_the_per_step_reference(1, None);
}

#[test]
fn a_four_cycle_period_matches_the_per_step_reference_with_dopamine_held_to_period_starts() {
    matches_the_per_step_reference(4, None);
}

/// An annealed rate (four times the final rate at the start, τ = 5 s over the 20 s) against the
/// reference integrated with the same rate per period.
#[test]
fn a_scheduled_learning_rate_matches_the_per_step_reference() {
    let schedule = Some(RateSchedule { initial: 4.0 * cfg().learning_rate, tau_s: 5.0 });
    matches_the_per_step_reference(1, schedule);
    matches_the_per_step_reference(4, schedule);
}

#[test]
fn the_scheduled_rate_starts_at_its_initial_value_and_decays_to_the_learning_rate() {
    let c =
        PlasticityConfig { learning_rate: 0.125, schedule: Some(RateSchedule { initial: 1.0, tau_s: 100.0 }), ..cfg() };
    assert_eq!(c.rate_at(0.0), 1.0);
    let at_tau = 0.125 + 0.875 * (-1.0f64).exp();
    assert!((c.rate_at(100.0) - at_tau).abs() < 1e-12, "{}", c.rate_at(100.0));
    assert!((c.rate_at(1e5) - 0.125).abs() < 1e-12);
    assert!(c.rate_at(50.0) > c.rate_at(60.0));
    // Without a schedule the rate is the configured one at any time.
    let constant = PlasticityConfig { learning_rate: 0.125, ..cfg() };
    assert_eq!(constant.rate_at(0.0), 0.125);
    assert_eq!(constant.rate_at(1e4), 0.125);
    // A decay toward a higher rate is allowed (warm-up); nonsense is refused by name.
    for bad in [RateSchedule { initial: -1.0, tau_s: 1.0 }, RateSchedule { initial: 1.0, tau_s: 0.0 }] {
        let e = PlasticityConfig { schedule: Some(bad), ..cfg() }.validate().expect_err("refused");
        assert!(e.contains("schedule."), "{e}");
    }
}

/// The clock advances by one period per `begin_cycle` and the rate a period uses is the one
/// at its start: a period's weight change equals that of a constant rate of the same value.
#[test]
fn each_period_uses_the_rate_at_its_start_and_advances_the_clock() {
    let spikes = |t: usize| match t % CYCLE {
        1 => vec![0],
        5 => vec![60],
        _ => vec![],
    };
    let schedule = Some(RateSchedule { initial: 1.0, tau_s: 0.5 });
    let scheduled = PlasticityConfig { learning_rate: 0.25, tonic_dopamine: 0.0, schedule, ..cfg() };
    let mut syn = synapses(&[(0, 60)], 1.0);
    let mut p = Plasticity::new(scheduled, &syn, CYCLE);
    let period_s = CYCLE as f64 * DT_MS as f64 * 1e-3;
    for cycle in 0..40 {
        let t = cycle as f64 * period_s;
        assert!((p.trained_s() - t).abs() < 1e-9, "cycle {cycle}: clock {}", p.trained_s());
        assert_eq!(p.learning_rate(), scheduled.rate_at(p.trained_s()));
        // The same cycle from the same state at the constant rate of this period.
        let rate = p.learning_rate() as f32;
        let mut twin_syn = syn.clone();
        let mut twin = p.clone();
        twin.cfg = PlasticityConfig { learning_rate: rate, schedule: None, ..scheduled };
        drive(&mut p, &mut syn, CYCLE, |_| 1.0, spikes);
        drive(&mut twin, &mut twin_syn, CYCLE, |_| 1.0, spikes);
        // (The twin's rate is the f32 of the schedule's f64 rate: equal up to that rounding.)
        let (w, twin_w) = (syn.weight[0], twin_syn.weight[0]);
        assert!((w - twin_w).abs() <= 1e-6 * w.abs(), "cycle {cycle}: {w} vs {twin_w}");
    }
    assert!(syn.weight[0] > 1.0, "the test moved no weight");
}

/// Random spikes and dopamine for 20 s against the per-step reference, the update run in
/// periods of `period` cycles: dopamine released every cycle is held to the next period start
/// (for both), and the weights are compared at every period end.
fn matches_the_per_step_reference(period: usize, schedule: Option<RateSchedule>) {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
    let pres: Vec<usize> = (0..10).collect();
    let posts: Vec<usize> = (60..70).collect();
    let pairs: Vec<(usize, usize)> = pres.iter().flat_map(|&i| posts.iter().map(move |&j| (i, j))).collect();
    let cfg = PlasticityConfig { tonic_dopamine: 0.01, a_minus: 1.2, schedule, ..cfg() };
    let w0 = 50.0; // far from both bounds (w_max 100)
    let mut syn = synapses(&pairs, w0);
    let mut p = Plasticity::new(cfg, &syn, CYCLE * period);
    let mut reference: Vec<reference::Synapse> =
        (0..syn.len()).map(|_| reference::Synapse { c: 0.0, s: w0 as f64 }).collect();
    let index: Vec<(usize, usize)> = (0..N_NEURONS)
        .flat_map(|pre| syn.row(pre).map(move |s| (pre, s)))
        .map(|(pre, s)| (pre, syn.post[s] as usize))
        .collect();
    // Independent trace bookkeeping for the reference: exact exponentials from spike times.
    let mut last_spike: Vec<Option<u64>> = vec![None; N_NEURONS];
    let mut tr_plus = vec![0.0f64; N_NEURONS];
    let mut tr_minus = vec![0.0f64; N_NEURONS];
    let dt = DT_MS as f64;
    let floor = TRACE_FLOOR as f64;
    let decayed = |tr: f64, last: Option<u64>, now: u64, tau: f32| match last {
        Some(l) => Some(tr * (-((now - l) as f64) * dt / tau as f64).exp()).filter(|&x| x >= floor).unwrap_or(0.0),
        None => 0.0,
    };
    let d_decay = (-(dt / cfg.tau_d_ms as f64)).exp();
    let mut d = 0.0f64;
    let mut held = 0.0f64;
    let cycles = (20_000.0 / (CYCLE as f32 * DT_MS)) as usize;
    let mut now = 0u64;
    let mut worst = 0.0f64;
    let mut compared = 0;
    let mut lr = cfg.rate_at(0.0);
    for cycle in 0..cycles {
        if rng.random::<f32>() < 0.02 {
            held += 0.5;
        }
        held -= 0.002; // a reward baseline makes d negative between bursts
        if cycle % period == 0 {
            d += std::mem::take(&mut held);
            lr = cfg.rate_at(now as f64 * dt * 1e-3);
            p.begin_cycle(d as f32, &mut syn);
        }
        for _ in 0..CYCLE {
            let spikes: Vec<u16> =
                pres.iter().chain(&posts).filter(|_| rng.random::<f32>() < 0.02 * DT_MS).map(|&i| i as u16).collect();
            let mut dc = vec![0.0f64; syn.len()];
            for &i in &spikes {
                let i = i as usize;
                for (s, &(pre, post)) in index.iter().enumerate() {
                    if pre == i {
                        dc[s] -= cfg.a_minus as f64 * decayed(tr_minus[post], last_spike[post], now, cfg.tau_minus_ms);
                    }
                    if post == i {
                        dc[s] += cfg.a_plus as f64 * decayed(tr_plus[pre], last_spike[pre], now, cfg.tau_plus_ms);
                    }
                }
            }
            for &i in &spikes {
                let i = i as usize;
                tr_plus[i] = decayed(tr_plus[i], last_spike[i], now, cfg.tau_plus_ms) + 1.0;
                tr_minus[i] = decayed(tr_minus[i], last_spike[i], now, cfg.tau_minus_ms) + 1.0;
                last_spike[i] = Some(now);
            }
            for (r, &dci) in reference.iter_mut().zip(&dc) {
                r.step(&cfg, lr, dci, d);
            }
            p.on_spikes(&spikes, &mut syn);
            d *= d_decay;
            now += 1;
        }
        p.end_cycle(&mut syn);
        // Within a period a weight already holds its end-of-period value.
        if cycle % period == period - 1 {
            for (s, r) in reference.iter().enumerate() {
                worst = worst.max((syn.weight[s] as f64 - r.s).abs());
            }
            compared += 1;
        }
    }
    assert!(compared >= cycles / period);
    let max_change = reference.iter().map(|r| (r.s - w0 as f64).abs()).fold(0.0, f64::max);
    assert!(max_change > 0.05, "test too weak: reference changed weights by {max_change} mV at most");
    assert!(
        worst < 1e-4 * max_change,
        "worst deviation from the per-step reference {worst} mV (max change {max_change})"
    );
}

#[test]
fn weights_stay_within_bounds() {
    let mut syn = synapses(&[(0, 60), (1, 60)], 2.9);
    let mut p = Plasticity::new(PlasticityConfig { w_max_mv: 3.0, ..cfg() }, &syn, CYCLE);
    let spikes = |t: usize| match t {
        1 => vec![0],
        3 => vec![60],
        5 => vec![1],
        _ => vec![],
    };
    drive(&mut p, &mut syn, CYCLE, |_| 0.0, spikes);
    drive(&mut p, &mut syn, CYCLE, |_| 1000.0, |_| vec![]);
    assert_eq!(syn.weight[0], 3.0);
    drive(&mut p, &mut syn, CYCLE, |_| -2000.0, |_| vec![]);
    assert_eq!(syn.weight[0], 0.0);
}

#[test]
fn normalization_holds_each_tcr_neurons_sum_onto_py() {
    use crate::connectivity::NetworkSpec;
    let spec = NetworkSpec::default_spec();
    let mut syn = Synapses::build(&spec, &mut Xoshiro256PlusPlus::seed_from_u64(2));
    let mut p = Plasticity::new(
        PlasticityConfig { normalization: Normalization::TcrOutgoing, ..PlasticityConfig::PAPER },
        &syn,
        CYCLE,
    );
    let before = tcr_py_sums(&syn);
    // TCR_R neuron 0 pairs with one PY_R target; reward: that synapse grows, its siblings pay.
    let s = syn.plastic_row(0).start;
    let j = syn.post[s];
    drive(
        &mut p,
        &mut syn,
        CYCLE,
        |_| 0.0,
        |t| match t {
            1 => vec![0],
            3 => vec![j],
            _ => vec![],
        },
    );
    drive(&mut p, &mut syn, CYCLE, |_| 50.0, |_| vec![]);
    assert!(syn.weight[s] > 1.0);
    assert!(syn.weight[s + 1] < 1.0);
    for ((_, a), (_, b)) in before.iter().zip(tcr_py_sums(&syn)) {
        assert!((a - b).abs() < 1e-3, "{a} vs {b}");
    }
}

#[test]
fn interleaved_sums_equal_sequential_sums_bit_for_bit() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(4);
    let mut pairs: Vec<f32> = (0..2 * 8 * 150).map(|_| rng.random_range(0.0..3.0)).collect();
    pairs[2 * 150] = -0.0;
    for len in [150, 149] {
        // Eight equal ranges take the interleaved path, a short block the sequential one.
        for lanes in [8, 3] {
            let block: Vec<_> = (0..lanes).map(|l| (l * 150..l * 150 + len, 0.0)).collect();
            let sums = interleaved_sums(&pairs, &block);
            for (l, (range, _)) in block.iter().enumerate() {
                let want: f32 = range.clone().map(|s| pairs[2 * s]).sum();
                assert_eq!(sums[l].to_bits(), want.to_bits(), "lane {l} of {lanes}, len {len}");
            }
        }
    }
}
