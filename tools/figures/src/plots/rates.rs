//! Fig. 8 (b): the firing rate of each neuron group over training.

use crate::theme::{Entry, Swatch, Theme, color, draw_legend, finite_range, fmt_num, padded, with_legend_panel};
use anyhow::{Result, bail};
use plotters::coord::Shift;
use plotters::prelude::*;

/// Per-group firing rates sampled during training.
#[derive(Debug, Clone, PartialEq)]
pub struct RateSeries {
    /// Group names, e.g. `TCR_R`, `PY_L`, `FastIN`.
    pub groups: Vec<String>,
    /// Sample times, s of training.
    pub t_s: Vec<f64>,
    /// `rates_hz[k][g]`: mean rate of group `g` over the interval ending at sample `k`, Hz.
    pub rates_hz: Vec<Vec<f64>>,
}

impl RateSeries {
    pub(crate) fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, th: &Theme) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        if self.t_s.is_empty() || self.rates_hz.len() != self.t_s.len() {
            bail!("fig8b_rates: {} sample times but {} rate samples", self.t_s.len(), self.rates_hz.len());
        }
        // Rates sampled every few seconds swing with the target's side (TCR: 0 or ~80 Hz): show
        // means over about 150 windows so that nine groups stay readable.
        let bin = self.t_s.len().div_ceil(150);
        let (t_s, rates_hz) = crate::theme::bin_means(&self.t_s, &self.rates_hz, bin);
        let window_s = if self.t_s.len() > 1 {
            (self.t_s[self.t_s.len() - 1] - self.t_s[0]) / (self.t_s.len() - 1) as f64 * bin as f64
        } else {
            0.0
        };
        let title = format!("Fig. 8b: firing rate of each group (means over {} s)", fmt_num(window_s.round()));
        let area = root.titled(&th.title_text(&title), th.title_font())?;
        let (plot, side) = with_legend_panel(&area, 0.14);
        let (t0, t1) = padded(self.t_s[0].min(0.0), self.t_s[self.t_s.len() - 1], 0.0);
        let hi = finite_range(rates_hz.iter().flatten().copied()).map_or(1.0, |r| r.1.max(1.0));
        let mut chart = ChartBuilder::on(&plot)
            .margin(th.px(16.0))
            .x_label_area_size(th.x_area())
            .y_label_area_size(th.y_area(4))
            .build_cartesian_2d(t0..t1, 0.0..hi * 1.05)?;
        th.mesh(&mut chart, "training time (s)", "firing rate (Hz)")?;
        let mut entries = Vec::new();
        for (g, name) in self.groups.iter().enumerate() {
            let pts: Vec<(f64, f64)> = t_s
                .iter()
                .zip(&rates_hz)
                .filter_map(|(&t, r)| r.get(g).copied().filter(|v| v.is_finite()).map(|v| (t, v)))
                .collect();
            chart.draw_series(crate::theme::segments(&pts, ShapeStyle::from(&color(g)).stroke_width(th.px(3.0))))?;
            entries.push(Entry::new(name.clone(), color(g), Swatch::Line));
        }
        draw_legend(&side, th, &entries, th.px(40.0) as i32)?;
        Ok(())
    }
}
