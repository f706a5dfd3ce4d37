//! Fig. 10: the right and left sensor readings during catches, one panel per trace (the paper's
//! (a) target on the left, (b) target on the right).

use crate::theme::{Entry, Swatch, Theme, color, draw_legend, finite_range, finite_runs, fmt_num, padded, segments};
use anyhow::{Result, bail};
use plotters::coord::Shift;
use plotters::prelude::*;

/// One catch's sensor readings.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorTrace {
    /// Panel title, e.g. "(a) target on the left".
    pub title: String,
    /// Sample times, s.
    pub t_s: Vec<f64>,
    /// Right sensor distance, cm (NaN, or the range, when nothing is seen; NaN breaks the line).
    pub right_cm: Vec<f64>,
    /// Left sensor distance, cm (as `right_cm`).
    pub left_cm: Vec<f64>,
}

/// The panels of Fig. 10, side by side.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorTraces {
    /// One panel per trace.
    pub traces: Vec<SensorTrace>,
    /// Sensor range, cm, drawn as a dotted line if known.
    pub range_cm: Option<f64>,
}

impl SensorTraces {
    pub(crate) fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, th: &Theme) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        if self.traces.is_empty() {
            bail!("fig10_sensors: no trace");
        }
        for t in &self.traces {
            if t.right_cm.len() != t.t_s.len() || t.left_cm.len() != t.t_s.len() {
                bail!(
                    "fig10_sensors: trace {:?} has {} times, {} right and {} left readings",
                    t.title,
                    t.t_s.len(),
                    t.right_cm.len(),
                    t.left_cm.len()
                );
            }
        }
        let area = root.titled(&th.title_text("Fig. 10: right and left sensor readings"), th.title_font())?;
        let (body, legend) = area.split_vertically(area.dim_in_pixel().1 as i32 - (th.legend as f64 * 2.2) as i32);
        let panels = body.split_evenly((1, self.traces.len()));
        let y_hi = finite_range(self.traces.iter().flat_map(|t| t.right_cm.iter().chain(&t.left_cm).copied()))
            .map_or(100.0, |r| r.1)
            .max(self.range_cm.unwrap_or(0.0))
            * 1.06;
        for (panel, t) in panels.iter().zip(&self.traces) {
            let (t0, t1) = padded(
                t.t_s.iter().copied().fold(f64::INFINITY, f64::min).min(0.0),
                t.t_s.iter().copied().fold(0.0, f64::max),
                0.0,
            );
            let mut chart = ChartBuilder::on(panel)
                .caption(&t.title, th.panel_font())
                .margin(th.px(14.0))
                .x_label_area_size(th.x_area())
                .y_label_area_size(th.y_area(4))
                .build_cartesian_2d(t0..t1, 0.0..y_hi)?;
            th.mesh(&mut chart, "time (s)", "distance seen (cm)")?;
            if let Some(r) = self.range_cm {
                chart.draw_series(DashedLineSeries::new(
                    vec![(t0, r), (t1, r)],
                    th.px(4.0),
                    th.px(6.0),
                    ShapeStyle::from(&color(6)).stroke_width(th.px(2.0)),
                ))?;
            }
            for (k, ys) in [&t.right_cm, &t.left_cm].into_iter().enumerate() {
                let style = ShapeStyle::from(&color(k)).stroke_width(th.px(3.0));
                // Segment by segment: a sensor that flickers between near and nothing seen
                // reverses the line at every sample, and a thick polyline's miter joins there
                // would shoot spikes through the captions and the title.
                for run in finite_runs(&t.t_s, ys) {
                    chart.draw_series(segments(&run, style))?;
                }
            }
        }
        let mut entries =
            vec![Entry::new("right sensor", color(0), Swatch::Line), Entry::new("left sensor", color(1), Swatch::Line)];
        if let Some(r) = self.range_cm {
            entries.push(Entry::new(format!("range {} cm", fmt_num(r)), color(6), Swatch::Dashed));
        }
        // One row of entries, centred under the panels.
        let (w, _) = legend.dim_in_pixel();
        let cols = legend.split_evenly((1, entries.len().max(1) + 2));
        let _ = w;
        for (cell, e) in cols.iter().skip(1).zip(entries) {
            draw_legend(cell, th, &[e], 0)?;
        }
        Ok(())
    }
}
