//! Fig. 6: the mean weight of each TCR→PY pathway over training.

use crate::theme::{Entry, Swatch, Theme, draw_legend, finite_range, fmt_num, padded, with_legend_panel};
use anyhow::{Result, bail};
use plotters::coord::Shift;
use plotters::prelude::*;

/// Mean TCR→PY weights sampled during training.
#[derive(Debug, Clone, PartialEq)]
pub struct WeightSeries {
    /// Pathway names, e.g. `TCR_R->PY_R`; a name `TCR_X->PY_Y` with `X == Y` is drawn as a
    /// same-side pathway (solid), otherwise as a crossed one (dashed). Colour follows the sensor.
    pub pathways: Vec<String>,
    /// Sample times, s of training.
    pub t_s: Vec<f64>,
    /// `weights_mv[k][p]`: mean weight of pathway `p` at sample `k`, mV.
    pub weights_mv: Vec<Vec<f64>>,
    /// Upper weight bound, mV, if known (sets the y range).
    pub w_max_mv: Option<f64>,
}

/// `(sensor side, motor side)` of `TCR_X->PY_Y`.
fn sides(name: &str) -> Option<(String, String)> {
    let (from, to) = name.split_once("->")?;
    let side = |s: &str| s.rsplit('_').next().map(str::to_string);
    Some((side(from)?, side(to)?))
}

impl WeightSeries {
    pub(crate) fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, th: &Theme) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        if self.t_s.is_empty() || self.weights_mv.len() != self.t_s.len() {
            bail!("fig6_weights: {} sample times but {} weight samples", self.t_s.len(), self.weights_mv.len());
        }
        let area = root.titled(&th.title_text("Fig. 6: mean TCR→PY weight during training"), th.title_font())?;
        let (plot, side) = with_legend_panel(&area, 0.26);
        let (t0, t1) = padded(self.t_s[0].min(0.0), self.t_s[self.t_s.len() - 1], 0.0);
        let data_hi = finite_range(self.weights_mv.iter().flatten().copied()).map_or(1.0, |r| r.1);
        let y_hi = self.w_max_mv.unwrap_or(data_hi).max(data_hi) * 1.04;
        let mut chart = ChartBuilder::on(&plot)
            .margin(th.px(16.0))
            .x_label_area_size(th.x_area())
            .y_label_area_size(th.y_area(4))
            .build_cartesian_2d(t0..t1, 0.0..y_hi)?;
        th.mesh(&mut chart, "training time (s)", "mean weight (mV)")?;
        let mut entries = Vec::new();
        let mut sensors: Vec<String> = Vec::new();
        for (s, _) in self.pathways.iter().filter_map(|p| sides(p)) {
            if !sensors.contains(&s) {
                sensors.push(s);
            }
        }
        for (p, name) in self.pathways.iter().enumerate() {
            let (same, sensor_ix) = match sides(name) {
                Some((s, m)) => (s == m, sensors.iter().position(|x| *x == s).unwrap_or(p)),
                None => (true, p),
            };
            // Colour per sensor side in the order met; same-side solid and thicker, crossed dashed.
            let base = crate::theme::color(sensor_ix);
            let style = ShapeStyle::from(&base).stroke_width(th.px(if same { 4.0 } else { 3.0 }));
            let pts: Vec<(f64, f64)> =
                self.t_s.iter().zip(&self.weights_mv).filter_map(|(&t, w)| w.get(p).map(|&v| (t, v))).collect();
            if same {
                chart.draw_series(crate::theme::segments(&pts, style))?;
            } else {
                chart.draw_series(DashedLineSeries::new(pts, th.px(14.0), th.px(8.0), style))?;
            }
            let kind = if same { "same side" } else { "crossed" };
            entries.push(Entry::new(
                format!("{name} ({kind})"),
                base,
                if same { Swatch::Line } else { Swatch::Dashed },
            ));
        }
        if let Some(w) = self.w_max_mv {
            chart.draw_series(DashedLineSeries::new(
                vec![(t0, w), (t1, w)],
                th.px(6.0),
                th.px(6.0),
                ShapeStyle::from(&RGBColor(150, 150, 150)).stroke_width(th.px(2.0)),
            ))?;
            entries.push(Entry::new(format!("w_max = {} mV", fmt_num(w)), RGBColor(150, 150, 150), Swatch::Dashed));
        }
        draw_legend(&side, th, &entries, th.px(40.0) as i32)?;
        Ok(())
    }
}
