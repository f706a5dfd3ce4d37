//! Evaluation catch times: the untrained, trained and control brains side by side (a strip
//! plot over a box of the quartiles, the mean marked, timed-out trials drawn as crosses).

use crate::theme::{Entry, KeyedAxis, Swatch, Theme, color, draw_legend, fmt_num, log_range, with_legend_panel};
use anyhow::{Result, bail};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor;

/// One evaluation.
#[derive(Debug, Clone, PartialEq)]
pub struct CatchGroup {
    /// Shown under the group, e.g. "untrained (before)".
    pub label: String,
    /// Catch time of each trial, s (a timed-out trial holds the timeout).
    pub times_s: Vec<f64>,
}

/// Several evaluations of the same placements.
#[derive(Debug, Clone, PartialEq)]
pub struct CatchTimes {
    /// The evaluations, drawn left to right.
    pub groups: Vec<CatchGroup>,
    /// The evaluation timeout, s: trials at or above it are drawn as timed out.
    pub timeout_s: Option<f64>,
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    let pos = q * (sorted.len() - 1) as f64;
    let (i, f) = (pos.floor() as usize, pos.fract());
    if i + 1 < sorted.len() { sorted[i] * (1.0 - f) + sorted[i + 1] * f } else { sorted[i] }
}

/// A deterministic jitter in [-1, 1] for trial `i` (no randomness in the figures).
fn jitter(i: usize) -> f64 {
    let x = (i as f64 * 0.618_033_988_749_895).fract();
    2.0 * x - 1.0
}

impl CatchTimes {
    pub(crate) fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, th: &Theme) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        if self.groups.is_empty() || self.groups.iter().any(|g| g.times_s.is_empty()) {
            bail!("catch_times: every evaluation needs at least one trial");
        }
        let timed_out = |t: f64| self.timeout_s.is_some_and(|to| t >= to - 1e-9);
        let n = self.groups[0].times_s.len();
        let title = match self.timeout_s {
            Some(to) => format!("Evaluation catch times, {n} trials each (timeout {} s)", fmt_num(to)),
            None => format!("Evaluation catch times, {n} trials each"),
        };
        let area = root.titled(&th.title_text(&title), th.title_font())?;
        let (plot, side) = with_legend_panel(&area, 0.2);
        let all = self.groups.iter().flat_map(|g| g.times_s.iter().copied());
        let (y0, y1) = log_range(all.chain(self.timeout_s), 1.6).unwrap_or((0.1, 100.0));
        let k = self.groups.len();
        let labels: Vec<String> = self
            .groups
            .iter()
            .map(|g| {
                let to = g.times_s.iter().filter(|t| timed_out(**t)).count();
                if self.timeout_s.is_some() { format!("{} ({to} timed out)", g.label) } else { g.label.clone() }
            })
            .collect();
        let keys: Vec<f64> = (0..k).map(|i| i as f64).collect();
        let x_spec = KeyedAxis::new(-0.5..(k as f64 - 0.2), keys);
        let mut chart = ChartBuilder::on(&plot)
            .margin(th.px(16.0))
            .x_label_area_size(th.x_area())
            .y_label_area_size(th.y_area(5))
            .build_cartesian_2d(x_spec, (y0..y1).log_scale())?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_desc("evaluation")
            .y_desc("catch time (s, log scale)")
            .x_label_formatter(&|v| {
                let i = v.round();
                if (v - i).abs() < 1e-6 && i >= 0.0 {
                    labels.get(i as usize).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .y_label_formatter(&|v| fmt_num(*v))
            .label_style(th.tick_font())
            .axis_desc_style(th.label_font())
            .light_line_style(th.grid())
            .draw()?;
        if let Some(to) = self.timeout_s {
            chart.draw_series(DashedLineSeries::new(
                vec![(-0.5, to), (k as f64 - 0.2, to)],
                th.px(10.0),
                th.px(8.0),
                ShapeStyle::from(&color(6)).stroke_width(th.px(2.0)),
            ))?;
        }
        let r = th.px(5.0) as i32;
        for (gi, g) in self.groups.iter().enumerate() {
            let x = gi as f64;
            let c = color(gi);
            let mut sorted: Vec<f64> = g.times_s.iter().copied().filter(|t| t.is_finite()).collect();
            sorted.sort_by(f64::total_cmp);
            if sorted.is_empty() {
                continue;
            }
            let (q1, med, q3) = (quantile(&sorted, 0.25), quantile(&sorted, 0.5), quantile(&sorted, 0.75));
            let bw = 0.28;
            chart.draw_series(std::iter::once(Rectangle::new([(x - bw, q1), (x + bw, q3)], c.mix(0.15).filled())))?;
            chart.draw_series(std::iter::once(Rectangle::new(
                [(x - bw, q1), (x + bw, q3)],
                ShapeStyle::from(&c).stroke_width(th.px(2.0)),
            )))?;
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(x - bw, med), (x + bw, med)],
                ShapeStyle::from(&c).stroke_width(th.px(4.0)),
            )))?;
            for (i, &t) in g.times_s.iter().enumerate() {
                if !(t > 0.0) {
                    continue;
                }
                let xi = x + 0.2 * jitter(i);
                if timed_out(t) {
                    chart.draw_series(std::iter::once(Cross::new(
                        (xi, t),
                        r + 2,
                        ShapeStyle::from(&BLACK).stroke_width(th.px(3.0)),
                    )))?;
                } else {
                    chart.draw_series(std::iter::once(Circle::new((xi, t), r, c.mix(0.7).filled())))?;
                }
            }
            let mean = g.times_s.iter().sum::<f64>() / g.times_s.len() as f64;
            let red = RGBColor(200, 0, 0);
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(x - bw - 0.06, mean), (x + bw + 0.06, mean)],
                ShapeStyle::from(&red).stroke_width(th.px(4.0)),
            )))?;
            chart.draw_series(std::iter::once(Text::new(
                format!(" mean {} s", fmt_num((mean * 10.0).round() / 10.0)),
                (x + bw + 0.06, mean),
                th.legend_font()
                    .color(&red)
                    .pos(text_anchor::Pos::new(text_anchor::HPos::Left, text_anchor::VPos::Center)),
            )))?;
        }
        let mut entries = vec![
            Entry::new("one trial", color(0), Swatch::Dot),
            Entry::new("quartiles", color(0), Swatch::Bar),
            Entry::new("median", color(0), Swatch::Line),
            Entry::new("mean", RGBColor(200, 0, 0), Swatch::Line),
        ];
        if self.timeout_s.is_some() {
            entries.push(Entry::new("timed out", BLACK, Swatch::Cross));
            entries.push(Entry::new("timeout", color(6), Swatch::Dashed));
        }
        draw_legend(&side, th, &entries, th.px(40.0) as i32)?;
        Ok(())
    }
}
