//! The seeds' summary: the catch-time reduction of each seed with its 95 % CI, the mean over
//! seeds and the paper's 36 %.

use crate::theme::{Entry, KeyedAxis, Swatch, Theme, color, draw_legend, fmt_num, with_legend_panel};
use anyhow::{Result, bail};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor;

/// The paper's reduction of the mean catch time (22.1 s → 14.3 s, "about 36 %").
pub const PAPER_REDUCTION: f64 = 0.36;

/// One seed's result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeedRow {
    /// The seed.
    pub seed: u64,
    /// `1 − mean(after)/mean(before)`, a fraction (0.36 is 36 %).
    pub reduction: f64,
    /// Lower end of the 95 % CI, a fraction (see [`crate::reduction_ci`]).
    pub ci_low: f64,
    /// Upper end of the 95 % CI, a fraction.
    pub ci_high: f64,
    /// p-value of the paired t-test (shown above the seed).
    pub p: f64,
}

/// The rows of a multi-seed run.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// One row per seed, drawn in this order.
    pub rows: Vec<SeedRow>,
}

fn fmt_p(p: f64) -> String {
    if !p.is_finite() {
        "p = ?".into()
    } else if p >= 0.01 {
        format!("p={p:.2}")
    } else {
        format!("p={p:.0e}")
    }
}

impl Summary {
    pub(crate) fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, th: &Theme) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        if self.rows.is_empty() {
            bail!("summary: no seed");
        }
        let k = self.rows.len();
        let pct = |f: f64| f * 100.0;
        let mean = self.rows.iter().map(|r| r.reduction).sum::<f64>() / k as f64;
        let title = th.title_text(&format!("Catch-time reduction per seed ({k} seeds, 95 % bootstrap CI)"));
        let area = root.titled(&title, th.title_font())?;
        let (plot, side) = with_legend_panel(&area, 0.24);
        let vals = self.rows.iter().flat_map(|r| [r.reduction, r.ci_low, r.ci_high]).filter(|v| v.is_finite());
        let (lo, hi) = vals.chain([PAPER_REDUCTION, 0.0]).fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(v), b.max(v)));
        let span = (hi - lo).max(0.1);
        let (y0, y1) = (pct(lo - 0.08 * span), pct(hi + 0.14 * span));
        let keys: Vec<f64> = (0..k).map(|i| i as f64).collect();
        let seeds: Vec<u64> = self.rows.iter().map(|r| r.seed).collect();
        let mut chart = ChartBuilder::on(&plot)
            .margin(th.px(16.0))
            .x_label_area_size(th.x_area())
            .y_label_area_size(th.y_area(5))
            .build_cartesian_2d(KeyedAxis::new(-0.6..(k as f64 - 0.4), keys), y0..y1)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_desc("seed")
            .y_desc("reduction of the mean catch time (%)")
            .x_label_formatter(&|v| {
                let i = v.round();
                if (v - i).abs() < 1e-6 && i >= 0.0 {
                    seeds.get(i as usize).map(u64::to_string).unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .y_label_formatter(&|v| fmt_num(*v))
            .label_style(th.tick_font())
            .axis_desc_style(th.label_font())
            .light_line_style(th.grid())
            .draw()?;
        let x_end = (-0.6, k as f64 - 0.4);
        let line = |y: f64, c: RGBColor| {
            PathElement::new(vec![(x_end.0, y), (x_end.1, y)], ShapeStyle::from(&c).stroke_width(th.px(2.0)))
        };
        chart.draw_series(std::iter::once(line(0.0, RGBColor(120, 120, 120))))?;
        chart.draw_series(DashedLineSeries::new(
            vec![(x_end.0, pct(PAPER_REDUCTION)), (x_end.1, pct(PAPER_REDUCTION))],
            th.px(12.0),
            th.px(8.0),
            ShapeStyle::from(&color(1)).stroke_width(th.px(3.0)),
        ))?;
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(x_end.0, pct(mean)), (x_end.1, pct(mean))],
            ShapeStyle::from(&color(2)).stroke_width(th.px(3.0)),
        )))?;
        let c = color(0);
        let stroke = ShapeStyle::from(&c).stroke_width(th.px(3.0));
        let cap = 0.12;
        for (i, r) in self.rows.iter().enumerate() {
            let x = i as f64;
            if r.ci_low.is_finite() && r.ci_high.is_finite() {
                let (a, b) = (pct(r.ci_low), pct(r.ci_high));
                chart.draw_series([
                    PathElement::new(vec![(x, a), (x, b)], stroke),
                    PathElement::new(vec![(x - cap, a), (x + cap, a)], stroke),
                    PathElement::new(vec![(x - cap, b), (x + cap, b)], stroke),
                ])?;
            }
            chart.draw_series(std::iter::once(Circle::new((x, pct(r.reduction)), th.px(7.0) as i32, c.filled())))?;
            let top = if r.ci_high.is_finite() { pct(r.ci_high) } else { pct(r.reduction) };
            chart.draw_series(std::iter::once(Text::new(
                fmt_p(r.p),
                (x, top + 0.03 * (y1 - y0)),
                th.legend_font().pos(text_anchor::Pos::new(text_anchor::HPos::Center, text_anchor::VPos::Bottom)),
            )))?;
        }
        let entries = vec![
            Entry::new("seed: reduction", c, Swatch::Dot),
            Entry::new("95 % CI (bootstrap)", c, Swatch::Line),
            Entry::new(format!("mean of seeds: {:.0} %", pct(mean)), color(2), Swatch::Line),
            Entry::new("paper: 36 %", color(1), Swatch::Dashed),
        ];
        draw_legend(&side, th, &entries, th.px(40.0) as i32)?;
        Ok(())
    }
}
