//! The learning curve: how long each catch during training took, with a running median.

use crate::theme::{Entry, Swatch, Theme, color, draw_legend, fmt_num, log_range, padded, with_legend_panel};
use anyhow::{Result, bail};
use plotters::coord::Shift;
use plotters::prelude::*;

/// Every catch during training.
#[derive(Debug, Clone, PartialEq)]
pub struct LearningCurve {
    /// When each catch happened, s of training.
    pub t_s: Vec<f64>,
    /// How long each catch took (from the target's appearance), s.
    pub catch_s: Vec<f64>,
    /// Catches per running-median window (odd; default 51).
    pub window: usize,
    /// Evaluation means to draw as reference lines: `(label, mean catch time in s)`.
    pub references: Vec<(String, f64)>,
}

/// The running median of `v` over `window` values centred on each (shorter at the ends).
pub(crate) fn running_median(v: &[f64], window: usize) -> Vec<f64> {
    let half = window.max(1) / 2;
    (0..v.len())
        .map(|i| {
            let lo = i.saturating_sub(half);
            let hi = (i + half + 1).min(v.len());
            let mut w: Vec<f64> = v[lo..hi].iter().copied().filter(|x| x.is_finite()).collect();
            w.sort_by(f64::total_cmp);
            if w.is_empty() { f64::NAN } else { w[w.len() / 2] }
        })
        .collect()
}

impl LearningCurve {
    pub(crate) fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, th: &Theme) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        if self.t_s.len() != self.catch_s.len() || self.t_s.is_empty() {
            bail!("learning_curve: {} catch times but {} durations", self.t_s.len(), self.catch_s.len());
        }
        let title = th.title_text(&format!("Catch duration during training ({} catches)", self.t_s.len()));
        let area = root.titled(&title, th.title_font())?;
        let (plot, side) = with_legend_panel(&area, 0.24);
        let t1 = self.t_s.iter().copied().fold(0.0, f64::max);
        let (t0, t1) = padded(0.0, t1, 0.01);
        let (y0, y1) = log_range(self.catch_s.iter().copied().chain(self.references.iter().map(|r| r.1)), 1.5)
            .unwrap_or((0.1, 100.0));
        let mut chart = ChartBuilder::on(&plot)
            .margin(th.px(16.0))
            .x_label_area_size(th.x_area())
            .y_label_area_size(th.y_area(5))
            .build_cartesian_2d(t0..t1, (y0..y1).log_scale())?;
        th.mesh(&mut chart, "training time (s)", "catch duration (s, log scale)")?;
        let dot = color(5).mix(0.55).filled();
        let r = th.px(3.0) as i32;
        chart.draw_series(
            self.t_s
                .iter()
                .zip(&self.catch_s)
                .filter(|(t, c)| t.is_finite() && **c > 0.0)
                .map(|(&t, &c)| Circle::new((t, c), r, dot)),
        )?;
        let med = running_median(&self.catch_s, self.window);
        let pts: Vec<(f64, f64)> =
            self.t_s.iter().zip(&med).filter(|(_, m)| **m > 0.0).map(|(&t, &m)| (t, m)).collect();
        chart.draw_series(crate::theme::segments(&pts, ShapeStyle::from(&color(1)).stroke_width(th.px(4.0))))?;
        let mut entries = vec![
            Entry::new("one catch", color(5), Swatch::Dot),
            Entry::new(format!("running median ({})", self.window), color(1), Swatch::Line),
        ];
        for (k, (label, mean)) in self.references.iter().enumerate() {
            let c = [color(7), color(2), color(3)][k % 3];
            chart.draw_series(DashedLineSeries::new(
                vec![(t0, *mean), (t1, *mean)],
                th.px(12.0),
                th.px(8.0),
                ShapeStyle::from(&c).stroke_width(th.px(2.0)),
            ))?;
            entries.push(Entry::new(format!("{label}: {} s", fmt_num(*mean)), c, Swatch::Dashed));
        }
        draw_legend(&side, th, &entries, th.px(40.0) as i32)?;
        Ok(())
    }
}
