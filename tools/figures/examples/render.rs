//! Renders a report's figures, and the trace figures from small synthetic data:
//! `cargo run -p tct-figures --example render -- REPORT OUTDIR` (add `--synthetic` for the
//! raster, population, sensor and summary figures too).

use anyhow::{Context, Result};
use std::path::PathBuf;
use tct_figures::{
    Figure, Options, PopulationActivity, Raster, SeedRow, SensorTrace, SensorTraces, Summary, reduction_ci, render,
    render_report,
};

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (report, out) = match (args.first(), args.get(1)) {
        (Some(r), Some(o)) => (PathBuf::from(r), PathBuf::from(o)),
        _ => anyhow::bail!("usage: render REPORT OUTDIR [--synthetic]"),
    };
    std::fs::create_dir_all(&out)?;
    let text = std::fs::read_to_string(&report).with_context(|| format!("reading {}", report.display()))?;
    let json: serde_json::Value = serde_json::from_str(&text)?;
    let opts = Options::default();
    let done = render_report(&json, &out, &opts, None).with_context(|| format!("{}", report.display()))?;
    for r in &done.rendered {
        println!("{}: {} ({})", r.name, r.path.display(), r.what);
    }
    for s in &done.skipped {
        println!("skipped {}: {}", s.name, s.why);
    }
    if args.iter().any(|a| a == "--synthetic") {
        for (name, fig) in synthetic(&json) {
            for r in render(&fig, name, &out, &Options { label: Some("synthetic data".into()), ..opts.clone() })? {
                println!("{}: {}", r.name, r.path.display());
            }
        }
    }
    Ok(())
}

/// A small xorshift for the synthetic traces.
struct Rng(u64);
impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn synthetic(report: &serde_json::Value) -> Vec<(&'static str, Figure)> {
    let mut rng = Rng(0x9e3779b97f4a7c15);
    let groups = [("TCR_R", 0, 50, 40.0), ("TCR_L", 50, 50, 40.0), ("PY_R", 100, 200, 9.0), ("PY_L", 300, 200, 9.0)];
    let mut spikes = Vec::new();
    for &(_, first, n, rate) in &groups {
        for k in first..first + n {
            let mut t = 0.0;
            loop {
                t += -(1.0 - rng.uniform()).ln() * 1000.0 / rate;
                if t > 1000.0 {
                    break;
                }
                spikes.push((t, k));
            }
        }
    }
    let raster = Raster {
        t0_ms: 0.0,
        t1_ms: 1000.0,
        spikes,
        groups: groups.iter().map(|g| (g.0.to_string(), g.1, g.2)).collect(),
    };
    let names = ["TCR_R", "TCR_L", "PY_R", "PY_L", "ExIN", "IN", "TRN", "FastIN", "SlowIN"];
    let counts = (0..names.len())
        .map(|g| {
            (0..625).map(|k| ((rng.uniform() * 6.0) * (1.0 + ((k as f64 / 60.0) + g as f64).sin())) as u32).collect()
        })
        .collect();
    let population =
        PopulationActivity { cycle_ms: 16.0, groups: names.iter().map(|s| s.to_string()).collect(), counts };
    let trace = |title: &str, right_first: bool| {
        let t_s: Vec<f64> = (0..400).map(|k| k as f64 * 0.05).collect();
        let near: Vec<f64> = t_s.iter().map(|t| 30.0 - 1.4 * t + 3.0 * (t * 2.0).sin()).map(|d| d.max(0.0)).collect();
        let far: Vec<f64> = t_s.iter().map(|&t| if (t * 0.7).sin() > 0.6 { 60.0 } else { f64::NAN }).collect();
        let (right_cm, left_cm) = if right_first { (near, far) } else { (far, near) };
        SensorTrace { title: title.to_string(), t_s, right_cm, left_cm }
    };
    let sensors = SensorTraces {
        traces: vec![trace("(a) target on the left", false), trace("(b) target on the right", true)],
        range_cm: Some(100.0),
    };
    let times = |k: &str| -> Vec<f64> {
        report[k]["times_s"].as_array().map(|a| a.iter().filter_map(|v| v.as_f64()).collect()).unwrap_or_default()
    };
    let (before, after) = (times("before"), times("after"));
    let rows = (1..=6)
        .map(|seed| {
            let scale = 0.6 + 0.15 * seed as f64;
            let a: Vec<f64> = after.iter().map(|x| x * scale).collect();
            let (ci_low, ci_high) = reduction_ci(&before, &a);
            let red = 1.0 - a.iter().sum::<f64>() / before.iter().sum::<f64>();
            SeedRow { seed, reduction: red, ci_low, ci_high, p: 10f64.powi(-(seed as i32)) }
        })
        .collect();
    vec![
        ("fig8a_raster", Figure::Raster(raster)),
        ("fig8a_population", Figure::Population(population)),
        ("fig10_sensors", Figure::Sensors(sensors)),
        ("summary", Figure::Summary(Summary { rows })),
    ]
}
