//! `tct table5`: the paper's hardware experiment (Table V) through the hardware gateway against
//! the robot emulator: targets 20/30/40 cm away on the right and on the left, several trials
//! each, the trained brain frozen, everything on the wall clock.

use crate::pipeline::{self, GatewayBackend, LaunchOptions, Outcome, RunPart};
use anyhow::{Context, Result, bail};
use robot_emulator::{Emulator, EmulatorConfig};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::PathBuf;
use tct_experiment::config::ExperimentConfig;
use tct_experiment::stats;
use tct_interfaces::robot_link::auth::LinkKey;

/// The paper's Table V: (side, distance cm, mean s, sd s).
pub const PAPER: [(&str, f32, f64, f64); 6] = [
    ("right", 20.0, 51.0, 9.0),
    ("right", 30.0, 55.0, 13.0),
    ("right", 40.0, 69.0, 16.0),
    ("left", 20.0, 89.0, 12.0),
    ("left", 30.0, 81.0, 16.0),
    ("left", 40.0, 92.0, 19.0),
];

/// What to run.
#[derive(Debug, Clone)]
pub struct Table5Options {
    /// The trained brain.
    pub brain: PathBuf,
    /// Trials per side and distance.
    pub trials: usize,
    /// Distances, cm.
    pub distances: Vec<f32>,
    /// A trial that has not reached the target after this long is stopped and counted at this
    /// time, s.
    pub timeout_s: f64,
    /// Emulator settings.
    pub emulator: EmulatorConfig,
    /// Base seed (each trial gets its own babbling seed).
    pub seed: u64,
    /// iceoryx2 prefix.
    pub prefix: String,
    /// No progress messages.
    pub quiet: bool,
}

/// One condition's result.
#[derive(Debug, Clone, Serialize)]
pub struct Condition {
    /// Which side the target is on.
    pub side: String,
    /// Distance, cm.
    pub distance_cm: f32,
    /// Accomplishment time per trial, s (a timeout counts as the timeout).
    pub times_s: Vec<f64>,
    /// Trials that timed out.
    pub timeouts: usize,
    /// Mean, s.
    pub mean_s: f64,
    /// Sample sd, s.
    pub sd_s: f64,
    /// The paper's mean and sd, s.
    pub paper_mean_s: Option<f64>,
    /// The paper's sd, s.
    pub paper_sd_s: Option<f64>,
    /// 100 ms link deadline misses over the condition's trials.
    pub link_deadline_misses: u64,
    /// 16 ms cycle deadline misses over the condition's trials.
    pub cycle_misses: u64,
}

/// The `--json` of `tct table5`.
#[derive(Debug, Clone, Serialize)]
pub struct Table5 {
    /// The brain used.
    pub brain: String,
    /// Trials per condition.
    pub trials: usize,
    /// Timeout, s.
    pub timeout_s: f64,
    /// Conditions.
    pub conditions: Vec<Condition>,
}

/// Runs every trial.
pub fn run(cfg: &ExperimentConfig, o: &Table5Options) -> Result<Table5> {
    if o.trials == 0 || o.distances.is_empty() || !(o.timeout_s > 0.0) {
        bail!("--trials, --distances and --timeout-s must be non-empty and > 0");
    }
    // A target the robot starts at, or one its sensors never see, gives a trial that measures
    // nothing (0 s, or every trial a timeout). The gateway reads what lies at its own range
    // (`robot-gateway --robot-range-cm`, 80 cm) or beyond as nothing in range, whatever the
    // emulator's.
    let near = o.emulator.target_radius_cm;
    let far = o.emulator.range_cm.min(tct_interfaces::defaults::ROBOT_RANGE_CM);
    if let Some(d) = o.distances.iter().find(|&&d| !(d > near && d < far)) {
        bail!(
            "--distances {d}: each must be beyond the target radius ({near} cm) and nearer than the sensors' range ({far} cm)"
        );
    }
    let max = tct_interfaces::defaults::MAX_RUN_S;
    if !(o.timeout_s <= max) || o.trials > 10_000 {
        bail!("--timeout-s must be at most {max:e} s and --trials at most 10000");
    }
    if !o.brain.is_file() {
        bail!("--load-brain {}: no such file", o.brain.display());
    }
    // The trials drive the robot over the authenticated link (version 2), as a real robot
    // should be driven: a key of this run's own, in a directory only this user may read.
    let key_dir = tempfile::Builder::new().prefix("tct-table5-").tempdir().context("a directory for the link key")?;
    let key_file = key_dir.path().join("robot.key");
    let key = LinkKey::generate()?;
    key.write_new(&key_file)?;
    let emu = Emulator::start("127.0.0.1:0", EmulatorConfig { key: Some(key), ..o.emulator.clone() }, 0.0)?;
    let mut conditions = Vec::new();
    for side in ["right", "left"] {
        for &d in &o.distances {
            let mut times = Vec::new();
            let mut timeouts = 0;
            let (mut link_misses, mut cycle_misses) = (0, 0);
            for trial in 0..o.trials {
                emu.place(if side == "right" { d } else { -d });
                let opts = LaunchOptions {
                    gateway: GatewayBackend::Hardware,
                    robot: Some(emu.addr.to_string()),
                    robot_key: Some(key_file.clone()),
                    stop_at_target: true,
                    load_brain: Some(o.brain.clone()),
                    ..LaunchOptions::wall_run(o.seed + trial as u64, o.timeout_s, o.prefix.clone())
                };
                let (report, outcome) = pipeline::run(cfg, &opts)?;
                let report = report.context("the pipeline run produced no report")?;
                if outcome != Outcome::Finished {
                    bail!("trial {side} {d} cm #{trial} did not finish ({outcome:?})");
                }
                let RunPart::Run(f) = &report.run else { bail!("unexpected report") };
                link_misses += f.link.map_or(0, |l| l.deadline_misses);
                cycle_misses += report.pipeline.misses.cycle_16ms;
                let t = match (f.at_target_s, emu.reached_after()) {
                    (Some(_), Some(r)) => r.as_secs_f64(),
                    _ => {
                        timeouts += 1;
                        o.timeout_s
                    }
                };
                if !o.quiet {
                    eprintln!("target {d} cm {side}, trial {}: {t:.1} s", trial + 1);
                }
                times.push(t);
            }
            let paper = PAPER.iter().find(|p| p.0 == side && p.1 == d);
            conditions.push(Condition {
                side: side.into(),
                distance_cm: d,
                mean_s: stats::mean(&times),
                sd_s: stats::sd(&times),
                times_s: times,
                timeouts,
                paper_mean_s: paper.map(|p| p.2),
                paper_sd_s: paper.map(|p| p.3),
                link_deadline_misses: link_misses,
                cycle_misses,
            });
        }
    }
    emu.shutdown();
    Ok(Table5 { brain: o.brain.display().to_string(), trials: o.trials, timeout_s: o.timeout_s, conditions })
}

/// Renders the table.
pub fn table(t: &Table5) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Table V through the hardware gateway and the robot emulator ({} trials each, timeout {:.0} s)",
        t.trials, t.timeout_s
    );
    let _ = writeln!(
        s,
        "target          accomplishment time, s     timeouts | paper (Tabrizbot)   | link misses  cycle misses"
    );
    for c in &t.conditions {
        let paper = match (c.paper_mean_s, c.paper_sd_s) {
            (Some(m), Some(sd)) => format!("{m:4.0} ± {sd:2.0}"),
            _ => "    -   ".into(),
        };
        let _ = writeln!(
            s,
            "{:5} {:4.0} cm     {:7.1} ± {:5.1}         {:8} | {:>11}         | {:11}  {:12}",
            c.side, c.distance_cm, c.mean_s, c.sd_s, c.timeouts, paper, c.link_deadline_misses, c.cycle_misses
        );
    }
    s
}
