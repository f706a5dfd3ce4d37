//! Pipeline latency: each hop's and the end-to-end percentiles on an HDR-style axis
//! (x = 1/(1−q), log scale), exactly the percentile points the report holds (no full histogram).

use crate::theme::{Entry, KeyedAxis, Swatch, Theme, color, draw_legend, fmt_num, log_range, with_legend_panel};
use anyhow::{Result, bail};
use plotters::coord::Shift;
use plotters::prelude::*;

/// One latency's percentile points, µs.
#[derive(Debug, Clone, PartialEq)]
pub struct LatencyPoints {
    /// e.g. `robot-gateway->sensor-ingest` or `end to end`.
    pub name: String,
    /// Samples behind the percentiles (places the max at x = count).
    pub count: u64,
    /// Median, µs.
    pub p50_us: f64,
    /// 90th percentile, µs.
    pub p90_us: f64,
    /// 99th percentile, µs.
    pub p99_us: f64,
    /// 99.9th percentile, µs.
    pub p999_us: f64,
    /// Largest, µs.
    pub max_us: f64,
}

/// The latencies of one pipeline run.
#[derive(Debug, Clone, PartialEq)]
pub struct Latency {
    /// Hops first, the end-to-end latency last (drawn thicker, in black).
    pub series: Vec<LatencyPoints>,
    /// How the run was clocked, shown in the title (e.g. `lockstep`), if known.
    pub clock: Option<String>,
}

impl LatencyPoints {
    /// `(log10(1/(1−q)), µs)`: p50 at log10 2, …, p99.9 at 3, max at log10(count) (at least 3.3).
    fn points(&self) -> [(f64, f64); 5] {
        [
            (2f64.log10(), self.p50_us),
            (1.0, self.p90_us),
            (2.0, self.p99_us),
            (3.0, self.p999_us),
            (max_x(self.count), self.max_us),
        ]
    }
}

fn max_x(count: u64) -> f64 {
    (count.max(1) as f64).log10().max(3.3)
}

impl Latency {
    pub(crate) fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, th: &Theme) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        if self.series.is_empty() {
            bail!("latency: no latency series");
        }
        let clock = self.clock.as_deref().map(|c| format!(", {c} clock")).unwrap_or_default();
        let title = th.title_text(&format!("Pipeline latency: the report's percentile points{clock}"));
        let area = root.titled(&title, th.title_font())?;
        let (plot, side) = with_legend_panel(&area, 0.30);
        let xmax = self.series.iter().map(|s| max_x(s.count)).fold(3.3, f64::max);
        let (y0, y1) = log_range(self.series.iter().flat_map(|s| s.points().map(|p| p.1)), 1.5).unwrap_or((1.0, 1e4));
        let count = self.series.iter().map(|s| s.count).max().unwrap_or(0);
        let keys = vec![2f64.log10(), 1.0, 2.0, 3.0, xmax];
        let x_spec = KeyedAxis::new(0.1..xmax + 0.25, keys);
        let mut chart = ChartBuilder::on(&plot)
            .margin(th.px(16.0))
            .margin_right(th.px(40.0))
            .x_label_area_size(th.x_area())
            .y_label_area_size(th.y_area(6))
            .build_cartesian_2d(x_spec, (y0..y1).log_scale())?;
        chart
            .configure_mesh()
            .x_desc(format!("percentile (axis 1/(1−q), log; max of {count} samples)"))
            .y_desc("latency (µs, log scale)")
            .x_label_formatter(&|v| {
                let near = |a: f64| (v - a).abs() < 1e-6;
                if near(2f64.log10()) {
                    "50 %".into()
                } else if near(1.0) {
                    "90 %".into()
                } else if near(2.0) {
                    "99 %".into()
                } else if near(3.0) {
                    "99.9 %".into()
                } else if near(xmax) {
                    "max".into()
                } else {
                    String::new()
                }
            })
            .y_label_formatter(&|v| fmt_num(*v))
            .label_style(th.tick_font())
            .axis_desc_style(th.label_font())
            .light_line_style(th.grid())
            .draw()?;
        let mut entries = Vec::new();
        let last = self.series.len() - 1;
        for (i, s) in self.series.iter().enumerate() {
            let end_to_end = i == last && self.series.len() > 1;
            let c = if end_to_end { BLACK } else { color(if i >= 7 { i + 1 } else { i }) };
            let style = ShapeStyle::from(&c).stroke_width(th.px(if end_to_end { 4.0 } else { 2.5 }));
            let pts = s.points();
            chart.draw_series(LineSeries::new(pts, style))?;
            chart.draw_series(pts.iter().map(|&p| Circle::new(p, th.px(5.0) as i32, c.filled())))?;
            entries.push(Entry::new(s.name.clone(), c, Swatch::Line));
        }
        draw_legend(&side, th, &entries, th.px(40.0) as i32)?;
        Ok(())
    }
}
