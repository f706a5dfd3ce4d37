//! House look of the figures: text sizes scaled to the image, colours, a legend panel beside
//! the plot (so that no legend hides data), and number formatting for axis ticks.

use anyhow::Result;
use plotters::coord::Shift;
use plotters::coord::ranged1d::ValueFormatter;
use plotters::prelude::*;
use plotters::style::text_anchor;

/// Text sizes (px) for one image, and the label appended to titles.
pub(crate) struct Theme {
    pub title: u32,
    pub label: u32,
    pub tick: u32,
    pub legend: u32,
    pub scale: f64,
    pub suffix: String,
}

impl Theme {
    /// Sizes for a `width`×`height` image: 30/24/20/20 px at 1200×800.
    pub fn new(width: u32, height: u32, label: Option<&str>) -> Theme {
        let scale = (width as f64 / 1200.0).min(height as f64 / 800.0).max(0.25);
        let px = |base: f64| ((base * scale).round() as u32).max(8);
        Theme {
            title: px(30.0),
            label: px(24.0),
            tick: px(20.0),
            legend: px(20.0),
            scale,
            suffix: label.map(|l| format!(" · {l}")).unwrap_or_default(),
        }
    }

    /// `base` px scaled to this image.
    pub fn px(&self, base: f64) -> u32 {
        ((base * self.scale).round() as u32).max(1)
    }

    /// A figure title with the run label.
    pub fn title_text(&self, title: &str) -> String {
        format!("{title}{}", self.suffix)
    }

    pub fn title_font(&self) -> TextStyle<'static> {
        ("sans-serif", self.title).into_font().color(&BLACK)
    }

    pub fn panel_font(&self) -> TextStyle<'static> {
        ("sans-serif", self.label).into_font().color(&BLACK)
    }

    pub fn label_font(&self) -> TextStyle<'static> {
        ("sans-serif", self.label).into_font().color(&BLACK)
    }

    pub fn tick_font(&self) -> TextStyle<'static> {
        ("sans-serif", self.tick).into_font().color(&BLACK)
    }

    pub fn legend_font(&self) -> TextStyle<'static> {
        ("sans-serif", self.legend).into_font().color(&BLACK)
    }

    /// Width of the y label area: room for `chars` tick characters plus the rotated axis label.
    pub fn y_area(&self, chars: u32) -> u32 {
        self.tick * chars * 6 / 10 + self.label * 2
    }

    /// Height of the x label area: tick labels plus the axis label.
    pub fn x_area(&self) -> u32 {
        self.tick * 2 + self.label * 2
    }

    /// Draws `chart`'s mesh: the axis descriptions, every number as [`fmt_num`] writes it, the
    /// theme's fonts and grid.
    pub fn mesh<DB: DrawingBackend, X, Y>(
        &self,
        chart: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
        x_desc: &str,
        y_desc: &str,
    ) -> Result<()>
    where
        DB::ErrorType: 'static,
        X: Ranged<ValueType = f64> + ValueFormatter<f64>,
        Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
    {
        chart
            .configure_mesh()
            .x_desc(x_desc)
            .y_desc(y_desc)
            .x_label_formatter(&|v| fmt_num(*v))
            .y_label_formatter(&|v| fmt_num(*v))
            .label_style(self.tick_font())
            .axis_desc_style(self.label_font())
            .light_line_style(self.grid())
            .draw()?;
        Ok(())
    }

    /// The light grid colour.
    pub fn grid(&self) -> RGBColor {
        RGBColor(232, 232, 232)
    }
}

/// Distinguishable colours (Okabe-Ito, then a few more), for series in a fixed order.
pub(crate) const PALETTE: [RGBColor; 10] = [
    RGBColor(0, 114, 178),   // blue
    RGBColor(213, 94, 0),    // vermillion
    RGBColor(0, 158, 115),   // bluish green
    RGBColor(204, 121, 167), // reddish purple
    RGBColor(230, 159, 0),   // orange
    RGBColor(86, 180, 233),  // sky blue
    RGBColor(120, 120, 120), // grey
    RGBColor(0, 0, 0),       // black
    RGBColor(140, 86, 75),   // brown
    RGBColor(188, 189, 34),  // olive
];

/// Colour of series `i`.
pub(crate) fn color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// How a legend entry's swatch is drawn.
#[derive(Clone, Copy)]
pub(crate) enum Swatch {
    Line,
    Dashed,
    Dot,
    Cross,
    Bar,
}

/// One legend entry.
pub(crate) struct Entry {
    pub label: String,
    pub color: RGBColor,
    pub swatch: Swatch,
}

impl Entry {
    pub fn new(label: impl Into<String>, color: RGBColor, swatch: Swatch) -> Entry {
        Entry { label: label.into(), color, swatch }
    }
}

/// Splits `area` into the plot (left) and a legend panel (right, `fraction` of the width).
pub(crate) fn with_legend_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    fraction: f64,
) -> (DrawingArea<DB, Shift>, DrawingArea<DB, Shift>) {
    let (w, _) = area.dim_in_pixel();
    area.split_horizontally(((w as f64) * (1.0 - fraction)).round() as i32)
}

/// Draws the entries top-down in `panel`, starting below `top` px.
pub(crate) fn draw_legend<DB: DrawingBackend>(
    panel: &DrawingArea<DB, Shift>,
    th: &Theme,
    entries: &[Entry],
    top: i32,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let line_h = (th.legend as f64 * 1.6).round() as i32;
    let sw = th.px(36.0) as i32;
    let x0 = th.px(8.0) as i32;
    let stroke = th.px(3.0);
    for (k, e) in entries.iter().enumerate() {
        let y = top + k as i32 * line_h + line_h / 2;
        let style = ShapeStyle::from(&e.color).stroke_width(stroke);
        match e.swatch {
            Swatch::Line => panel.draw(&PathElement::new(vec![(x0, y), (x0 + sw, y)], style))?,
            Swatch::Dashed => {
                let d = sw / 5;
                for s in [0, 2, 4] {
                    panel.draw(&PathElement::new(vec![(x0 + s * d, y), (x0 + (s + 1) * d, y)], style))?;
                }
            }
            Swatch::Dot => panel.draw(&Circle::new((x0 + sw / 2, y), th.px(6.0) as i32, e.color.filled()))?,
            Swatch::Cross => panel.draw(&Cross::new((x0 + sw / 2, y), th.px(7.0) as i32, style))?,
            Swatch::Bar => panel
                .draw(&Rectangle::new([(x0, y - line_h / 4), (x0 + sw, y + line_h / 4)], e.color.mix(0.6).filled()))?,
        }
        panel.draw(&Text::new(
            e.label.clone(),
            (x0 + sw + th.px(10.0) as i32, y),
            th.legend_font().pos(text_anchor::Pos::new(text_anchor::HPos::Left, text_anchor::VPos::Center)),
        ))?;
    }
    Ok(())
}

/// A tick label: no trailing zeros, thousands without decimals, small numbers with enough digits.
pub(crate) fn fmt_num(v: f64) -> String {
    let a = v.abs();
    if a < 1e-9 {
        return "0".to_string();
    }
    let s = if a >= 100.0 {
        format!("{v:.0}")
    } else if a >= 1.0 {
        format!("{v:.2}")
    } else if a >= 0.001 {
        format!("{v:.4}")
    } else {
        return format!("{v:.0e}");
    };
    if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s }
}

/// Splits a trace into runs of finite points (a NaN breaks the line).
pub(crate) fn finite_runs(x: &[f64], y: &[f64]) -> Vec<Vec<(f64, f64)>> {
    let mut runs = Vec::new();
    let mut cur = Vec::new();
    for (&a, &b) in x.iter().zip(y) {
        if a.is_finite() && b.is_finite() {
            cur.push((a, b));
        } else if !cur.is_empty() {
            runs.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        runs.push(cur);
    }
    runs
}

/// `(min, max)` of the finite values, `None` if there are none.
pub(crate) fn finite_range(v: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    v.into_iter().filter(|x| x.is_finite()).fold(None, |acc, x| match acc {
        None => Some((x, x)),
        Some((lo, hi)) => Some((lo.min(x), hi.max(x))),
    })
}

/// A range that is never empty: widens a degenerate `(lo, hi)` a little.
pub(crate) fn padded(lo: f64, hi: f64, pad: f64) -> (f64, f64) {
    if hi > lo {
        let p = (hi - lo) * pad;
        (lo - p, hi + p)
    } else {
        let p = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
        (lo - p, hi + p)
    }
}

/// A log-axis range enclosing the positive values, by factors of `pad`.
pub(crate) fn log_range(v: impl IntoIterator<Item = f64>, pad: f64) -> Option<(f64, f64)> {
    let (lo, hi) = finite_range(v.into_iter().filter(|x| *x > 0.0))?;
    Some((lo / pad, hi * pad))
}

/// A linear f64 axis whose ticks sit exactly at `keys` (category axes, percentile axes).
pub(crate) struct KeyedAxis {
    pub lo: f64,
    pub hi: f64,
    pub keys: Vec<f64>,
}

impl KeyedAxis {
    pub fn new(range: std::ops::Range<f64>, keys: Vec<f64>) -> KeyedAxis {
        KeyedAxis { lo: range.start, hi: range.end, keys }
    }
}

impl plotters::coord::ranged1d::Ranged for KeyedAxis {
    type FormatOption = plotters::coord::ranged1d::DefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        if self.hi == self.lo {
            return (limit.0 + limit.1) / 2;
        }
        let f = (v - self.lo) / (self.hi - self.lo);
        limit.0 + ((limit.1 - limit.0) as f64 * f + 1e-3).floor() as i32
    }

    fn key_points<H: plotters::coord::ranged1d::KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() { Vec::new() } else { self.keys.clone() }
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }
}

/// A thick polyline as separate two-point segments: plotters' bitmap backend joins a thick
/// polyline with miters, which on noisy data (sharp reversals) shoot spikes across the image.
pub(crate) fn segments(pts: &[(f64, f64)], style: ShapeStyle) -> Vec<PathElement<(f64, f64)>> {
    pts.windows(2).map(|w| PathElement::new(vec![w[0], w[1]], style)).collect()
}

/// Means of consecutive groups of `bin` samples: `(mean time, mean of each column)`.
pub(crate) fn bin_means(t: &[f64], rows: &[Vec<f64>], bin: usize) -> (Vec<f64>, Vec<Vec<f64>>) {
    let bin = bin.max(1);
    let mut ts = Vec::new();
    let mut out = Vec::new();
    for (tc, rc) in t.chunks(bin).zip(rows.chunks(bin)) {
        ts.push(tc.iter().sum::<f64>() / tc.len() as f64);
        let width = rc.iter().map(Vec::len).max().unwrap_or(0);
        out.push(
            (0..width)
                .map(|j| {
                    let v: Vec<f64> = rc.iter().filter_map(|r| r.get(j).copied()).filter(|x| x.is_finite()).collect();
                    if v.is_empty() { f64::NAN } else { v.iter().sum::<f64>() / v.len() as f64 }
                })
                .collect(),
        );
    }
    (ts, out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(fmt_num(12000.0), "12000");
        assert_eq!(fmt_num(2.5), "2.5");
        assert_eq!(fmt_num(0.1), "0.1");
        assert_eq!(fmt_num(-2e-16), "0");
        assert_eq!(fmt_num(3.0), "3");
    }

    #[test]
    fn nan_breaks_a_trace() {
        let runs = finite_runs(&[0.0, 1.0, 2.0, 3.0, 4.0], &[1.0, f64::NAN, 2.0, 3.0, f64::NAN]);
        assert_eq!(runs, vec![vec![(0.0, 1.0)], vec![(2.0, 2.0), (3.0, 3.0)]]);
    }
}
