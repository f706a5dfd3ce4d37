//! The trace figures (raster, population activity, sensors, summary) and the bootstrap CI.

mod common;

use common::{assert_png, assert_svg, coloured_pixels};
use tct_figures::{
    Figure, Options, PopulationActivity, Raster, SeedRow, SensorTrace, SensorTraces, Summary, reduction_ci, render,
};

fn draw(fig: &Figure, name: &str, w: u32, h: u32) -> tempfile::TempDir {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = render(fig, name, dir.path(), &Options { width: w, height: h, ..Options::default() }).expect("renders");
    assert_eq!(out.len(), 2);
    assert_png(&dir.path().join(format!("{name}.png")), w, h);
    dir
}

#[test]
fn raster_renders_with_group_labels() {
    let spikes = (0..2000u32).map(|k| ((k * 37 % 1000) as f64, k % 300)).collect();
    let raster =
        Raster { t0_ms: 0.0, t1_ms: 1000.0, spikes, groups: vec![("TCR_R".into(), 0, 100), ("PY_R".into(), 100, 200)] };
    let dir = draw(&Figure::Raster(raster), "fig8a_raster", 1200, 800);
    assert_svg(&dir.path().join("fig8a_raster.svg"), "PY_R");
}

#[test]
fn population_activity_renders_and_rejects_ragged_counts() {
    let counts: Vec<Vec<u32>> = (0..3).map(|g| (0..500).map(|k| (k * (g + 1)) % 7).collect()).collect();
    let pop = PopulationActivity { cycle_ms: 16.0, groups: vec!["A".into(), "B".into(), "C".into()], counts };
    draw(&Figure::Population(pop.clone()), "fig8a_population", 1000, 700);
    let mut ragged = pop;
    ragged.counts[1].pop();
    let dir = tempfile::tempdir().expect("tempdir");
    assert!(render(&Figure::Population(ragged), "x", dir.path(), &Options::default()).is_err());
}

#[test]
fn sensor_traces_render_with_gaps() {
    let t_s: Vec<f64> = (0..200).map(|k| k as f64 * 0.1).collect();
    let near: Vec<f64> = t_s.iter().map(|t| 30.0 - t).collect();
    let far: Vec<f64> = t_s.iter().map(|&t| if t < 5.0 { 70.0 } else { f64::NAN }).collect();
    let traces = SensorTraces {
        traces: vec![
            SensorTrace {
                title: "(a) target on the left".into(),
                t_s: t_s.clone(),
                right_cm: far.clone(),
                left_cm: near.clone(),
            },
            SensorTrace { title: "(b) target on the right".into(), t_s, right_cm: near, left_cm: far },
        ],
        range_cm: Some(100.0),
    };
    let dir = draw(&Figure::Sensors(traces), "fig10_sensors", 1200, 800);
    assert_svg(&dir.path().join("fig10_sensors.svg"), "target on the right");
}

/// Noisy readings (a sensor flickering between near and nothing seen, every cycle) reverse the
/// line sharply at every sample; drawn as one thick polyline, plotters' miter joins shoot
/// spikes out of the plot, through the panel captions and the figure's title.
#[test]
fn noisy_sensor_traces_stay_inside_their_plots() {
    let t_s: Vec<f64> = (0..400).map(|k| k as f64 * 0.016).collect();
    let mut x = 0x2545_f491_4f6c_dd1du64;
    let mut noisy = |near: f64| -> Vec<f64> {
        t_s.iter()
            .enumerate()
            .map(|(k, _)| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                if k % 2 == 0 { 80.0 } else { near + (x % 1000) as f64 / 100.0 }
            })
            .collect()
    };
    let (right, left) = (noisy(5.0), noisy(20.0));
    let traces = SensorTraces {
        traces: vec![
            SensorTrace { title: "(a) left".into(), t_s: t_s.clone(), right_cm: right.clone(), left_cm: left.clone() },
            SensorTrace { title: "(b) right".into(), t_s, right_cm: left, left_cm: right },
        ],
        range_cm: Some(80.0),
    };
    let (w, h) = (1200, 800);
    let dir = draw(&Figure::Sensors(traces), "fig10_sensors", w, h);
    // The title and the panels' captions take the top 80 px at 800 px high; all of it black.
    let ink = coloured_pixels(&dir.path().join("fig10_sensors.png"), 0..80);
    assert!(ink.is_empty(), "{} coloured pixels above the plots, e.g. {:?}", ink.len(), &ink[..ink.len().min(5)]);
}

#[test]
fn summary_renders() {
    let rows = (1..=5)
        .map(|s| SeedRow { seed: s, reduction: 0.3 + 0.05 * s as f64, ci_low: 0.2, ci_high: 0.6, p: 0.01 })
        .collect();
    let dir = draw(&Figure::Summary(Summary { rows }), "summary", 800, 600);
    assert_svg(&dir.path().join("summary.svg"), "paper: 36 %");
}

/// `n` paired trials: `before` around 20 s, `after` around 12 s, with noise of relative size `noise`.
fn trials(n: usize, noise: f64) -> (Vec<f64>, Vec<f64>) {
    let mut x = 0x1234_5678_9abc_def0u64;
    let mut u = || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let before: Vec<f64> = (0..n).map(|_| 20.0 * (1.0 + 2.0 * noise * u())).collect();
    let after: Vec<f64> = (0..n).map(|_| 12.0 * (1.0 + 2.0 * noise * u())).collect();
    (before, after)
}

#[test]
fn reduction_ci_brackets_the_estimate_is_deterministic_and_narrows_with_less_noise() {
    let (b, a) = trials(50, 0.8);
    let point = 1.0 - a.iter().sum::<f64>() / b.iter().sum::<f64>();
    let (lo, hi) = reduction_ci(&b, &a);
    assert!(lo < point && point < hi, "{lo} < {point} < {hi}");
    assert!(hi - lo > 0.05 && hi - lo < 0.5, "plausible width: {lo}..{hi}");
    assert_eq!(reduction_ci(&b, &a), (lo, hi), "same data, same interval");

    let (b2, a2) = trials(50, 0.1);
    let (lo2, hi2) = reduction_ci(&b2, &a2);
    assert!(hi2 - lo2 < (hi - lo) / 3.0, "less noise, narrower: {lo2}..{hi2} vs {lo}..{hi}");
    let point2 = 1.0 - a2.iter().sum::<f64>() / b2.iter().sum::<f64>();
    assert!(lo2 < point2 && point2 < hi2);

    // Pairing matters: trial-by-trial correlated noise cancels in a paired resample.
    let shared: Vec<f64> = (0..50).map(|i| 5.0 + 40.0 * ((i * 7919) % 50) as f64 / 50.0).collect();
    let after: Vec<f64> = shared.iter().map(|s| s * 0.6).collect();
    let (lo3, hi3) = reduction_ci(&shared, &after);
    assert!((lo3 - 0.4).abs() < 1e-9 && (hi3 - 0.4).abs() < 1e-9, "exactly 40 % in every resample: {lo3}..{hi3}");

    assert!(reduction_ci(&[1.0], &[0.5]).0.is_nan(), "one pair is too few");
}

#[test]
fn too_small_an_image_or_no_format_is_an_error() {
    let dir = tempfile::tempdir().expect("tempdir");
    let fig =
        Figure::Summary(Summary { rows: vec![SeedRow { seed: 1, reduction: 0.4, ci_low: 0.3, ci_high: 0.5, p: 0.1 }] });
    assert!(render(&fig, "s", dir.path(), &Options { width: 50, height: 40, ..Options::default() }).is_err());
    assert!(render(&fig, "s", dir.path(), &Options { formats: vec![], ..Options::default() }).is_err());
}
