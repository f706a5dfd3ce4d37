//! Fig. 7: the distribution of all plastic synaptic weights at the end of training.

use crate::theme::{Theme, fmt_num};
use anyhow::{Result, bail};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor;

/// A histogram of weights.
#[derive(Debug, Clone, PartialEq)]
pub struct WeightHistogram {
    /// Bin edges, mV (`counts.len() + 1` of them, increasing).
    pub edges_mv: Vec<f64>,
    /// Synapses per bin.
    pub counts: Vec<u64>,
    /// Upper weight bound, mV, marked if known.
    pub w_max_mv: Option<f64>,
}

impl WeightHistogram {
    pub(crate) fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, th: &Theme) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let n = self.counts.len();
        if n == 0 || self.edges_mv.len() != n + 1 {
            bail!("fig7_weight_distribution: {} edges for {} counts (need counts + 1)", self.edges_mv.len(), n);
        }
        if self.edges_mv.windows(2).any(|w| !(w[1] > w[0])) {
            bail!("fig7_weight_distribution: the bin edges are not increasing");
        }
        let total: u64 = self.counts.iter().sum();
        let below_half: u64 =
            self.counts.iter().zip(self.edges_mv.windows(2)).filter(|(_, e)| e[1] <= 0.5 + 1e-9).map(|(c, _)| *c).sum();
        let title = th.title_text(&format!("Fig. 7: weights of all {total} plastic synapses after training"));
        let area = root.titled(&title, th.title_font())?;
        let x0 = self.edges_mv[0];
        let x1 = self.edges_mv[n].max(self.w_max_mv.unwrap_or(f64::MIN));
        let pad = (x1 - x0) * 0.02;
        let y_hi = (self.counts.iter().copied().max().unwrap_or(1).max(1) as f64) * 3.0;
        let mut chart = ChartBuilder::on(&area)
            .margin(th.px(16.0))
            .x_label_area_size(th.x_area())
            .y_label_area_size(th.y_area(6))
            .build_cartesian_2d((x0 - pad)..(x1 + pad), (0.5f64..y_hi).log_scale())?;
        th.mesh(&mut chart, "weight (mV)", "synapses per bin (log scale)")?;
        let fill = crate::theme::color(0).mix(0.75).filled();
        chart.draw_series(
            self.counts
                .iter()
                .zip(self.edges_mv.windows(2))
                .filter(|(c, _)| **c > 0)
                .map(|(&c, e)| Rectangle::new([(e[0], 0.5), (e[1], c as f64)], fill)),
        )?;
        chart.draw_series(self.counts.iter().zip(self.edges_mv.windows(2)).filter(|(c, _)| **c > 0).map(
            |(&c, e)| Rectangle::new([(e[0], 0.5), (e[1], c as f64)], ShapeStyle::from(&WHITE).stroke_width(1)),
        ))?;
        if let Some(w) = self.w_max_mv {
            let red = crate::theme::color(1);
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(w, 0.5), (w, y_hi)],
                ShapeStyle::from(&red).stroke_width(th.px(3.0)),
            )))?;
            chart.draw_series(std::iter::once(Text::new(
                format!("w_max = {} mV ", fmt_num(w)),
                (w, y_hi / 1.4),
                th.legend_font()
                    .color(&red)
                    .pos(text_anchor::Pos::new(text_anchor::HPos::Right, text_anchor::VPos::Center)),
            )))?;
        }
        if total > 0 {
            let (_, yb) = chart.plotting_area().get_pixel_range();
            let note = format!(
                "{:.0} % below 0.5 mV; bins of {} mV",
                100.0 * below_half as f64 / total as f64,
                fmt_num(self.edges_mv[1] - self.edges_mv[0])
            );
            let (xa, _) = chart.plotting_area().get_pixel_range();
            area.draw(&Text::new(
                note,
                (xa.start + th.px(0.0) as i32 + (xa.end - xa.start) / 2, yb.start + th.px(20.0) as i32),
                th.legend_font().pos(text_anchor::Pos::new(text_anchor::HPos::Center, text_anchor::VPos::Top)),
            ))?;
        }
        Ok(())
    }
}
