//! Fig. 9: dopamine-modulated STDP, computed from the model's equations and the run's
//! configuration (not measured): (a) the STDP window, (b) the eligibility `c` and dopamine `d`
//! around one reward, (c) the weight change `Δs = learning_rate·∫c·d dt` they make.
//!
//! The model (SPEC "Synapses and plasticity", `tct_brain::stdp`): a pairing with
//! `Δt = t_post − t_pre > 0` adds `A+·e^(−Δt/τ+)` to `c`, one with `Δt < 0` adds
//! `−A−·e^(Δt/τ−)`; `c' = −c/τc`; `d' = −d/τd + release`, plus the tonic level; the weight
//! moves by `s' = learning_rate·c·d` per second.

use crate::theme::{Theme, color, fmt_num};
use anyhow::{Result, bail};
use plotters::coord::Shift;
use plotters::prelude::*;

/// The plasticity parameters and one example pairing and reward.
#[derive(Debug, Clone, PartialEq)]
pub struct StdpModel {
    /// Potentiation amplitude per pre-before-post pairing.
    pub a_plus: f64,
    /// Depression amplitude per post-before-pre pairing.
    pub a_minus: f64,
    /// Potentiation window, ms.
    pub tau_plus_ms: f64,
    /// Depression window, ms.
    pub tau_minus_ms: f64,
    /// Eligibility time constant, ms.
    pub tau_c_ms: f64,
    /// Dopamine time constant, ms.
    pub tau_d_ms: f64,
    /// Tonic dopamine added to `d` in the weight equation.
    pub tonic_dopamine: f64,
    /// Scale of `s' = c·d`, mV per (eligibility · dopamine · s).
    pub learning_rate: f64,
    /// Lag of the example pairing, `t_post − t_pre`, ms (the pairing happens at t = 0).
    pub pairing_lag_ms: f64,
    /// Time of the example reward after the pairing, s.
    pub reward_at_s: f64,
    /// Dopamine released by the example reward.
    pub release: f64,
    /// Where `release` comes from, shown on the figure (lines split at `\n`).
    pub release_note: String,
}

impl StdpModel {
    /// The eligibility added by one pairing with lag `dt_ms = t_post − t_pre`.
    pub fn window(&self, dt_ms: f64) -> f64 {
        if dt_ms > 0.0 {
            self.a_plus * (-dt_ms / self.tau_plus_ms).exp()
        } else if dt_ms < 0.0 {
            -self.a_minus * (dt_ms / self.tau_minus_ms).exp()
        } else {
            0.0
        }
    }

    /// `(t_s, c, d, Δs_mV)` sampled every `step_s` from `t_start` to `t_end`: the pairing at 0,
    /// the reward at `reward_at_s`, `Δs` integrated from 0 (trapezoids of `c·d`).
    pub fn traces(&self, t_start: f64, t_end: f64, step_s: f64) -> Vec<(f64, f64, f64, f64)> {
        let c0 = self.window(self.pairing_lag_ms);
        let tau_c = self.tau_c_ms / 1000.0;
        let tau_d = self.tau_d_ms / 1000.0;
        let c = |t: f64| if t >= 0.0 { c0 * (-t / tau_c).exp() } else { 0.0 };
        let d = |t: f64| {
            let phasic =
                if t >= self.reward_at_s { self.release * (-(t - self.reward_at_s) / tau_d).exp() } else { 0.0 };
            phasic + self.tonic_dopamine
        };
        let n = ((t_end - t_start) / step_s).ceil().max(1.0) as usize;
        let mut out = Vec::with_capacity(n + 1);
        let mut s = 0.0;
        let mut prev: Option<(f64, f64)> = None;
        for k in 0..=n {
            let t = t_start + k as f64 * step_s;
            let cd = c(t) * d(t);
            if let Some((pt, pcd)) = prev {
                s += self.learning_rate * 0.5 * (cd + pcd) * (t - pt);
            }
            prev = Some((t, cd));
            out.push((t, c(t), d(t), s));
        }
        out
    }

    pub(crate) fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, th: &Theme) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        if !(self.tau_plus_ms > 0.0 && self.tau_minus_ms > 0.0 && self.tau_c_ms > 0.0 && self.tau_d_ms > 0.0) {
            bail!("fig9_stdp: time constants must be positive: {self:?}");
        }
        let title = th.title_text("Fig. 9: STDP computed from the config, not measured");
        let area = root.titled(&title, th.title_font())?;
        let (w, _) = area.dim_in_pixel();
        let (left, right) = area.split_horizontally((w / 2) as i32);
        let (top, bottom) = right.split_vertically(right.dim_in_pixel().1 as i32 / 2);
        self.draw_window(&left, th)?;
        self.draw_traces(&top, &bottom, th)?;
        Ok(())
    }

    fn draw_window<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>, th: &Theme) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let hi = self.a_plus.abs().max(self.a_minus.abs()).max(1e-9) * 1.15;
        let mut chart = ChartBuilder::on(area)
            .caption(
                format!("(a) STDP window: A+ = {}, A− = {}", fmt_num(self.a_plus), fmt_num(self.a_minus)),
                th.panel_font(),
            )
            .margin(th.px(12.0))
            .x_label_area_size(th.x_area())
            .y_label_area_size(th.y_area(4))
            .build_cartesian_2d(-100.0..100.0, -hi..hi)?;
        th.mesh(&mut chart, "Δt = t_post − t_pre (ms)", "eligibility change Δc")?;
        let axis = ShapeStyle::from(&RGBColor(90, 90, 90)).stroke_width(1);
        chart.draw_series(std::iter::once(PathElement::new(vec![(-100.0, 0.0), (100.0, 0.0)], axis)))?;
        chart.draw_series(std::iter::once(PathElement::new(vec![(0.0, -hi), (0.0, hi)], axis)))?;
        let stroke = th.px(4.0);
        let pos: Vec<(f64, f64)> = (1..=1000).map(|k| k as f64 * 0.1).map(|t| (t, self.window(t))).collect();
        let neg: Vec<(f64, f64)> = (1..=1000).map(|k| -(k as f64) * 0.1).map(|t| (t, self.window(t))).collect();
        chart.draw_series(LineSeries::new(pos, ShapeStyle::from(&color(0)).stroke_width(stroke)))?;
        chart.draw_series(LineSeries::new(neg, ShapeStyle::from(&color(1)).stroke_width(stroke)))?;
        let font = th.legend_font();
        chart.draw_series(std::iter::once(Text::new(
            format!("pre→post: +A+·e^(−Δt/{} ms)", fmt_num(self.tau_plus_ms)),
            (6.0, hi * 0.88),
            font.clone().color(&color(0)),
        )))?;
        chart.draw_series(std::iter::once(Text::new(
            format!("post→pre: −A−·e^(Δt/{} ms)", fmt_num(self.tau_minus_ms)),
            (-96.0, -hi * 0.80),
            font.color(&color(1)),
        )))?;
        Ok(())
    }

    fn draw_traces<DB: DrawingBackend>(
        &self,
        top: &DrawingArea<DB, Shift>,
        bottom: &DrawingArea<DB, Shift>,
        th: &Theme,
    ) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let t_end = (self.reward_at_s + 5.0 * self.tau_d_ms / 1000.0).max(3.0 * self.tau_c_ms / 1000.0);
        let t_start = -0.1 * t_end;
        let tr = self.traces(t_start, t_end, t_end / 2000.0);
        let hi = tr.iter().map(|p| p.1.abs().max(p.2.abs())).fold(1e-9, f64::max) * 1.15;
        let lo = tr.iter().map(|p| p.1.min(p.2)).fold(0.0, f64::min) * 1.15;
        let mut chart = ChartBuilder::on(top)
            .caption(
                format!(
                    "(b) pairing (Δt = {} ms) at 0, reward at {} s",
                    fmt_num(self.pairing_lag_ms),
                    fmt_num(self.reward_at_s)
                ),
                th.panel_font(),
            )
            .margin(th.px(12.0))
            .x_label_area_size(th.tick * 2)
            .y_label_area_size(th.y_area(4))
            .build_cartesian_2d(t_start..t_end, lo..hi)?;
        chart
            .configure_mesh()
            .y_desc("c, d")
            .x_label_formatter(&|v| fmt_num(*v))
            .y_label_formatter(&|v| fmt_num(*v))
            .label_style(th.tick_font())
            .axis_desc_style(th.label_font())
            .light_line_style(th.grid())
            .draw()?;
        let stroke = th.px(3.0);
        chart
            .draw_series(LineSeries::new(
                tr.iter().map(|p| (p.0, p.1)),
                ShapeStyle::from(&color(0)).stroke_width(stroke),
            ))?
            .label(format!("eligibility c (τc = {} s)", fmt_num(self.tau_c_ms / 1000.0)))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 24, y)], ShapeStyle::from(&color(0)).stroke_width(3))
            });
        chart
            .draw_series(LineSeries::new(
                tr.iter().map(|p| (p.0, p.2)),
                ShapeStyle::from(&color(1)).stroke_width(stroke),
            ))?
            .label(format!("dopamine d (τd = {} s)", fmt_num(self.tau_d_ms / 1000.0)))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 24, y)], ShapeStyle::from(&color(1)).stroke_width(3))
            });
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .label_font(th.legend_font())
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(180, 180, 180))
            .draw()?;

        let s_hi = tr.iter().map(|p| p.3 * 1000.0).fold(0.0, f64::max);
        let s_lo = tr.iter().map(|p| p.3 * 1000.0).fold(0.0, f64::min);
        let (s_lo, s_hi) = crate::theme::padded(s_lo, s_hi, 0.1);
        let mut chart = ChartBuilder::on(bottom)
            .caption("(c) weight change Δs = learning_rate·∫c·d dt", th.panel_font())
            .margin(th.px(12.0))
            .x_label_area_size(th.x_area())
            .y_label_area_size(th.y_area(4))
            .build_cartesian_2d(t_start..t_end, s_lo..s_hi)?;
        th.mesh(&mut chart, "time after the pairing (s)", "Δs (µV)")?;
        chart.draw_series(LineSeries::new(
            tr.iter().map(|p| (p.0, p.3 * 1000.0)),
            ShapeStyle::from(&color(2)).stroke_width(stroke),
        ))?;
        for (k, line) in format!("release {}", self.release_note).lines().enumerate() {
            chart.draw_series(std::iter::once(Text::new(
                line.to_string(),
                (t_start + 0.47 * (t_end - t_start), s_lo + (0.32 - 0.12 * k as f64) * (s_hi - s_lo)),
                th.legend_font(),
            )))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> StdpModel {
        StdpModel {
            a_plus: 1.0,
            a_minus: 0.8,
            tau_plus_ms: 20.0,
            tau_minus_ms: 20.0,
            tau_c_ms: 1000.0,
            tau_d_ms: 200.0,
            tonic_dopamine: 0.0,
            learning_rate: 0.03125,
            pairing_lag_ms: 10.0,
            reward_at_s: 1.0,
            release: 0.5,
            release_note: String::new(),
        }
    }

    #[test]
    fn window_potentiates_pre_before_post_and_depresses_the_reverse() {
        let m = model();
        assert!((m.window(20.0) - (-1.0f64).exp()).abs() < 1e-12);
        assert!((m.window(-20.0) + 0.8 * (-1.0f64).exp()).abs() < 1e-12);
        assert_eq!(m.window(0.0), 0.0);
    }

    #[test]
    fn weight_change_matches_the_closed_form_of_the_spec() {
        // After the reward, Δs = lr·c(t_r)·d0·τs·(1 − e^(−T/τs)), τs = τc·τd/(τc + τd).
        let m = model();
        let tr = m.traces(0.0, 3.0, 1e-4);
        let (tc, td) = (1.0, 0.2);
        let ts = tc * td / (tc + td);
        let c_at_reward = m.window(10.0) * (-1.0f64 / tc).exp();
        let want = m.learning_rate * c_at_reward * 0.5 * ts * (1.0 - (-2.0f64 / ts).exp());
        let got = tr.last().map(|p| p.3).unwrap_or(f64::NAN);
        assert!((got - want).abs() < 1e-3 * want, "{got} vs {want}");
        assert!(tr.iter().filter(|p| p.0 < 1.0).all(|p| p.3 == 0.0), "no change before the reward");
    }
}
