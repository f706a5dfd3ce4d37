//! Fig. 8 (a): a spike raster, one row per neuron, the groups as labelled bands.

use crate::theme::{KeyedAxis, Theme, color, fmt_num};
use anyhow::{Result, bail};
use plotters::coord::Shift;
use plotters::prelude::*;

/// Spikes of a window of time.
#[derive(Debug, Clone, PartialEq)]
pub struct Raster {
    /// Start of the window, ms.
    pub t0_ms: f64,
    /// End of the window, ms.
    pub t1_ms: f64,
    /// `(time in ms, neuron index)` of each spike; spikes outside the window are not drawn.
    pub spikes: Vec<(f64, u32)>,
    /// `(name, first neuron, neuron count)` of each group, in any order.
    pub groups: Vec<(String, u32, u32)>,
}

impl Raster {
    pub(crate) fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, th: &Theme) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        if !(self.t1_ms > self.t0_ms) {
            bail!("fig8a_raster: the window {}..{} ms is empty", self.t0_ms, self.t1_ms);
        }
        let n =
            self.groups.iter().map(|g| g.1 + g.2).chain(self.spikes.iter().map(|s| s.1 + 1)).max().unwrap_or(1).max(1)
                as f64;
        let shown = self.spikes.iter().filter(|s| s.0 >= self.t0_ms && s.0 <= self.t1_ms).count();
        let title = th.title_text(&format!("Fig. 8a: spike raster ({shown} spikes)"));
        let area = root.titled(&title, th.title_font())?;
        let centres: Vec<f64> = self.groups.iter().map(|g| g.1 as f64 + g.2 as f64 / 2.0).collect();
        let names: Vec<(f64, String)> = self.groups.iter().zip(&centres).map(|(g, &c)| (c, g.0.clone())).collect();
        let y_spec = KeyedAxis::new(0.0..n, centres);
        let mut chart = ChartBuilder::on(&area)
            .margin(th.px(16.0))
            .x_label_area_size(th.x_area())
            .y_label_area_size(th.y_area(7))
            .build_cartesian_2d(self.t0_ms..self.t1_ms, y_spec)?;
        chart
            .configure_mesh()
            .disable_y_mesh()
            .x_desc("time (ms)")
            .y_desc("neuron (by group)")
            .x_label_formatter(&|v| fmt_num(*v))
            .y_label_formatter(&|v| {
                names.iter().find(|(c, _)| (c - v).abs() < 1e-6).map(|(_, s)| s.clone()).unwrap_or_default()
            })
            .label_style(th.tick_font())
            .axis_desc_style(th.label_font())
            .light_line_style(th.grid())
            .draw()?;
        for (i, g) in self.groups.iter().enumerate() {
            let (a, b) = (g.1 as f64, (g.1 + g.2) as f64);
            chart.draw_series(std::iter::once(Rectangle::new(
                [(self.t0_ms, a), (self.t1_ms, b)],
                color(i).mix(if i % 2 == 0 { 0.06 } else { 0.12 }).filled(),
            )))?;
        }
        let group_of = |neuron: u32| self.groups.iter().position(|g| neuron >= g.1 && neuron < g.1 + g.2);
        let r = th.px(1.5).max(1) as i32;
        chart.draw_series(self.spikes.iter().filter(|s| s.0 >= self.t0_ms && s.0 <= self.t1_ms).map(|&(t, k)| {
            let c = group_of(k).map_or(BLACK, color);
            Circle::new((t, k as f64 + 0.5), r, c.filled())
        }))?;
        Ok(())
    }
}
