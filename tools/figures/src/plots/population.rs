//! Fig. 8 (a) from what the pipeline records: spikes of each group per 16 ms cycle, drawn as a
//! heat map (one row per group, each scaled to its own maximum, shown in the label).

use crate::theme::{KeyedAxis, Theme, fmt_num};
use anyhow::{Result, bail};
use plotters::coord::Shift;
use plotters::prelude::*;

/// Per-group spike counts per cycle.
#[derive(Debug, Clone, PartialEq)]
pub struct PopulationActivity {
    /// Cycle length, ms (16 in the pipeline).
    pub cycle_ms: f64,
    /// Group names, top row first.
    pub groups: Vec<String>,
    /// `counts[g][k]`: spikes of group `g` in cycle `k` (all rows of one length).
    pub counts: Vec<Vec<u32>>,
}

/// White (0) to dark blue (1).
fn heat(v: f64) -> RGBColor {
    let v = v.clamp(0.0, 1.0);
    let lerp = |a: f64, b: f64| (a + (b - a) * v).round() as u8;
    RGBColor(lerp(255.0, 8.0), lerp(255.0, 48.0), lerp(255.0, 107.0))
}

impl PopulationActivity {
    pub(crate) fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, th: &Theme) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let cycles = self.counts.first().map_or(0, Vec::len);
        if self.groups.len() != self.counts.len() || cycles == 0 || self.counts.iter().any(|r| r.len() != cycles) {
            bail!(
                "fig8a_population: {} groups, {} rows of counts (need one row per group, all of one non-zero length)",
                self.groups.len(),
                self.counts.len()
            );
        }
        if !(self.cycle_ms > 0.0) {
            bail!("fig8a_population: cycle_ms must be positive, not {}", self.cycle_ms);
        }
        let t1_s = cycles as f64 * self.cycle_ms / 1000.0;
        let title = th.title_text(&format!(
            "Fig. 8a: spikes per {} ms cycle of each group (row scaled to its max)",
            fmt_num(self.cycle_ms)
        ));
        let area = root.titled(&title, th.title_font())?;
        let rows = self.groups.len();
        let labels: Vec<String> = self
            .groups
            .iter()
            .zip(&self.counts)
            .map(|(g, c)| format!("{g} (max {})", c.iter().max().copied().unwrap_or(0)))
            .collect();
        let centres: Vec<f64> = (0..rows).map(|i| i as f64 + 0.5).collect();
        let y_spec = KeyedAxis::new(0.0..rows as f64, centres);
        let mut chart = ChartBuilder::on(&area)
            .margin(th.px(16.0))
            .x_label_area_size(th.x_area())
            .y_label_area_size(th.y_area(12))
            .build_cartesian_2d(0.0..t1_s, y_spec)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("time (s)")
            .y_desc("group")
            .x_label_formatter(&|v| fmt_num(*v))
            .y_label_formatter(&|v| {
                let i = (rows as f64 - 0.5 - v).round();
                if i >= 0.0 { labels.get(i as usize).cloned().unwrap_or_default() } else { String::new() }
            })
            .label_style(th.tick_font())
            .axis_desc_style(th.label_font())
            .draw()?;
        // At most one column per pixel: sum the cycles of each column.
        let (xr, _) = chart.plotting_area().get_pixel_range();
        let cols = ((xr.end - xr.start).max(1) as usize).min(cycles);
        for (g, row) in self.counts.iter().enumerate() {
            let mut binned = vec![0u64; cols];
            for (k, &c) in row.iter().enumerate() {
                binned[k * cols / cycles] += c as u64;
            }
            let max = binned.iter().copied().max().unwrap_or(0).max(1) as f64;
            let y = (rows - 1 - g) as f64;
            chart.draw_series(binned.iter().enumerate().map(|(j, &v)| {
                let x0 = j as f64 * t1_s / cols as f64;
                let x1 = (j + 1) as f64 * t1_s / cols as f64;
                Rectangle::new([(x0, y + 0.04), (x1, y + 0.96)], heat(v as f64 / max).filled())
            }))?;
        }
        Ok(())
    }
}
