//! The plain-text result table of `tct experiment`, beside the paper's figures (SPEC section 3).

use crate::experiment::ExperimentReport;
use std::fmt::Write;
use tct_interfaces::Pathway;

/// The paper's simulation results: untrained and trained catch time (mean, sd), reduction.
const PAPER_BEFORE: (f64, f64) = (22.1, 14.8);
const PAPER_AFTER: (f64, f64) = (14.3, 13.4);

/// The result in one line (`tct runs`).
pub fn headline(r: &ExperimentReport) -> String {
    format!(
        "{:.1} % {} (p {:.1e}), {:.1} % vs control; {} catches in {:.0} s",
        100.0 * r.reduction.abs(),
        if r.reduction < 0.0 { "slower" } else { "faster" },
        r.p_value,
        100.0 * r.reduction_vs_control,
        r.catches_during_training,
        r.train_sim_s
    )
}

/// The experiment's result as the table `tct experiment` prints.
pub fn table(r: &ExperimentReport) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "TCT experiment  seed {}  regime {}  trained {:.0} s simulated in {:.1} s ({:.0}x real time), {} catches",
        r.seed, r.regime, r.train_sim_s, r.train_wall_s, r.realtime_factor, r.catches_during_training
    );
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "catch time ({} paired trials)   untrained   trained   control |  paper untrained  trained",
        r.before.trials
    );
    let _ = writeln!(
        s,
        "  mean, s                       {:9.1} {:9.1} {:9.1} | {:16.1} {:8.1}",
        r.before.mean_s, r.after.mean_s, r.control.mean_s, PAPER_BEFORE.0, PAPER_AFTER.0
    );
    let _ = writeln!(
        s,
        "  sd, s                         {:9.1} {:9.1} {:9.1} | {:16.1} {:8.1}",
        r.before.sd_s, r.after.sd_s, r.control.sd_s, PAPER_BEFORE.1, PAPER_AFTER.1
    );
    let _ = writeln!(
        s,
        "  timeouts ({:.0} s)             {:9} {:9} {:9} |",
        r.config.eval.timeout_s, r.before.timeouts, r.after.timeouts, r.control.timeouts
    );
    let _ = writeln!(
        s,
        "  reduction vs untrained                  {:8.1} %          | {:25.1} % (\"about 36 %\")",
        100.0 * r.reduction,
        100.0 * (1.0 - PAPER_AFTER.0 / PAPER_BEFORE.0)
    );
    let _ = writeln!(s, "  p (paired t, two-tailed)                {:10.2e}          | {:>27}", r.p_value, "< 0.25");
    let _ = writeln!(
        s,
        "  reduction vs control                    {:8.1} %  (p {:.2e})",
        100.0 * r.reduction_vs_control,
        r.p_value_vs_control
    );
    let _ = writeln!(
        s,
        "  (control: the trained brain with each TCR neuron's weights onto PY_R and PY_L shuffled, which keeps"
    );
    let _ = writeln!(
        s,
        "  how much it learned and destroys which side it learned; trained beating it is direction learned)"
    );
    let _ = writeln!(s);
    // The paper: same-side pathways win for the linear robot (Fig. 6), crossed ones for a
    // differential-drive robot (its left wheel must turn it towards a target on the right).
    let crossed = r.config.world_kind == robot_gateway::WorldKind::DiffDrive;
    let (robot, winner) = if crossed { ("diff-drive robot", "crossed") } else { ("linear robot", "same side") };
    let _ = writeln!(s, "pathway mean weight, mV   before   after | paper ({robot})");
    for p in Pathway::ALL {
        let name = p.name();
        let after = r.weights_mv.get(name).copied().unwrap_or(f32::NAN);
        let before = r.weights_before_mv.get(name).copied().unwrap_or(f32::NAN);
        let wins = p.is_same_side() != crossed;
        let _ = writeln!(
            s,
            "  {name:<22} {before:7.3} {after:7.3} | {}",
            if wins { format!("{winner}: ends stronger") } else { "ends weaker".to_string() }
        );
    }
    let w = &r.weights_mv;
    let get = |k: &str| w.get(k).copied().unwrap_or(f32::NAN);
    let (right_ok, left_ok) = if crossed {
        (get("TCR_R->PY_L") > get("TCR_R->PY_R"), get("TCR_L->PY_R") > get("TCR_L->PY_L"))
    } else {
        (get("TCR_R->PY_R") > get("TCR_R->PY_L"), get("TCR_L->PY_L") > get("TCR_L->PY_R"))
    };
    let _ = writeln!(
        s,
        "  {winner} stronger: right sensor {}, left sensor {}",
        if right_ok { "yes" } else { "no" },
        if left_ok { "yes" } else { "no" }
    );
    let h = &r.weight_histogram;
    let total: u64 = h.counts.iter().sum();
    let below_half: u64 =
        h.edges_mv.windows(2).zip(&h.counts).filter(|(e, _)| e[1] <= 0.5 + 1e-6).map(|(_, c)| c).sum();
    let top = h.counts.last().copied().unwrap_or(0);
    let _ = writeln!(
        s,
        "plastic weights: {:.0} % below 0.5 mV, {:.1} % in the top bin (paper Fig. 7: most below 0.5, a tail at 3)",
        100.0 * below_half as f64 / total.max(1) as f64,
        100.0 * top as f64 / total.max(1) as f64
    );
    let rates: Vec<String> = r.final_rates_hz.iter().map(|(g, hz)| format!("{g} {hz:.1}")).collect();
    let _ = writeln!(s, "firing rates at the end of training, Hz: {}", rates.join(", "));
    let _ = writeln!(s, "weights sha256 {}", r.weights_sha256);
    let _ = writeln!(s, "wall time {:.1} s", r.wall_s);
    s
}
