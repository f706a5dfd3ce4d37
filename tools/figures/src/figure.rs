//! [`Figure`]: every figure as plain data, and [`render`], which writes it in each format.

use crate::options::{Format, Options, Rendered};
use crate::plots::{
    catch_times::CatchTimes, latency::Latency, learning_curve::LearningCurve, population::PopulationActivity,
    raster::Raster, rates::RateSeries, sensors::SensorTraces, stdp::StdpModel, summary::Summary,
    weight_distribution::WeightHistogram, weights::WeightSeries,
};
use crate::theme::Theme;
use anyhow::{Context, Result, bail};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// One figure's data. The report figures come from [`crate::from_report`]; the trace figures
/// (raster, population activity, sensors, summary) are built by the caller.
#[derive(Debug, Clone, PartialEq)]
pub enum Figure {
    /// Fig. 6: the four TCR→PY mean weights over training.
    Weights(WeightSeries),
    /// Fig. 7: the distribution of all plastic weights at the end of training.
    WeightDistribution(WeightHistogram),
    /// Fig. 8 (b): per-group firing rates over training.
    Rates(RateSeries),
    /// Fig. 9: the STDP window and the eligibility/dopamine traces around one reward.
    Stdp(StdpModel),
    /// Catch duration over training.
    LearningCurve(LearningCurve),
    /// Evaluation catch times: untrained, trained, control.
    CatchTimes(CatchTimes),
    /// Per-hop and end-to-end latency percentiles of a pipeline run.
    Latency(Latency),
    /// Fig. 8 (a): a per-neuron spike raster.
    Raster(Raster),
    /// Fig. 8 (a), from per-group spike counts per cycle.
    Population(PopulationActivity),
    /// Fig. 10: left and right sensor distances, one panel per trace.
    Sensors(SensorTraces),
    /// Reduction of the catch time per seed with 95 % CIs.
    Summary(Summary),
}

impl Figure {
    /// One line saying what the figure shows.
    pub fn what(&self) -> String {
        match self {
            Figure::Weights(_) => "Fig. 6: mean TCR→PY weight per pathway over training".into(),
            Figure::WeightDistribution(_) => "Fig. 7: histogram of all plastic weights at the end of training".into(),
            Figure::Rates(_) => "Fig. 8b: firing rate of each neuron group over training".into(),
            Figure::Stdp(_) => "Fig. 9: STDP window and eligibility/dopamine around a reward (from the config)".into(),
            Figure::LearningCurve(_) => "catch duration of every training catch, with a running median".into(),
            Figure::CatchTimes(_) => "evaluation catch times: untrained, trained, direction control".into(),
            Figure::Latency(_) => "pipeline latency percentiles per hop and end to end".into(),
            Figure::Raster(_) => "Fig. 8a: spike raster by neuron group".into(),
            Figure::Population(_) => "Fig. 8a: spikes per cycle of each neuron group".into(),
            Figure::Sensors(_) => "Fig. 10: left and right sensor distance during catches".into(),
            Figure::Summary(_) => "catch-time reduction per seed with 95 % bootstrap CI".into(),
        }
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, th: &Theme) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        match self {
            Figure::Weights(f) => f.draw(root, th),
            Figure::WeightDistribution(f) => f.draw(root, th),
            Figure::Rates(f) => f.draw(root, th),
            Figure::Stdp(f) => f.draw(root, th),
            Figure::LearningCurve(f) => f.draw(root, th),
            Figure::CatchTimes(f) => f.draw(root, th),
            Figure::Latency(f) => f.draw(root, th),
            Figure::Raster(f) => f.draw(root, th),
            Figure::Population(f) => f.draw(root, th),
            Figure::Sensors(f) => f.draw(root, th),
            Figure::Summary(f) => f.draw(root, th),
        }
    }
}

/// Draws `figure` as `out_dir/<name>.<ext>` for each of `opts.formats` (the directory must
/// exist). Returns one [`Rendered`] per file.
pub fn render(figure: &Figure, name: &str, out_dir: &Path, opts: &Options) -> Result<Vec<Rendered>> {
    crate::font::ensure_registered()?;
    if opts.width < 200 || opts.height < 150 {
        bail!("figure size {}x{} px is too small (at least 200x150)", opts.width, opts.height);
    }
    if opts.formats.is_empty() {
        bail!("no output format given (png and/or svg)");
    }
    let th = Theme::new(opts.width, opts.height, opts.label.as_deref());
    let size = (opts.width, opts.height);
    let mut out = Vec::new();
    for &format in &opts.formats {
        let path = out_dir.join(format!("{name}.{}", format.extension()));
        // Drawn beside it and renamed over it once whole: a drawing that fails (plotters writes
        // its canvas out even then) leaves the figure that was there, not a blank one. The
        // temporary name keeps the extension, by which the bitmap backend picks its encoder.
        let temp = out_dir.join(format!(".{name}.partial-{}.{}", std::process::id(), format.extension()));
        let drawn = match format {
            Format::Png => draw_on(&BitMapBackend::new(&temp, size).into_drawing_area(), figure, &th),
            Format::Svg => draw_on(&SVGBackend::new(&temp, size).into_drawing_area(), figure, &th),
        };
        let kept = drawn.and_then(|()| {
            std::fs::rename(&temp, &path).with_context(|| format!("renaming {} to {}", temp.display(), path.display()))
        });
        if kept.is_err() {
            let _ = std::fs::remove_file(&temp);
        }
        kept.with_context(|| format!("drawing {name} into {}", path.display()))?;
        out.push(Rendered { name: name.to_string(), path, what: figure.what() });
    }
    Ok(out)
}

fn draw_on<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, figure: &Figure, th: &Theme) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    figure.draw(root, th)?;
    root.present()?;
    Ok(())
}
