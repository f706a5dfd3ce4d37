//! The figures a run's JSON report holds: [`from_report`] extracts their data (or says which
//! field is missing), [`render_report`] draws them.
//!
//! A report is read as a `serde_json::Value` rather than through `tct_experiment`'s types so that
//! reports of every version can be drawn, each figure needing only its own fields; a missing
//! field refuses that figure alone, naming the field.

use crate::figure::{Figure, render};
use crate::options::{Options, Rendered};
use crate::plots::{
    catch_times::{CatchGroup, CatchTimes},
    latency::{Latency, LatencyPoints},
    learning_curve::LearningCurve,
    rates::RateSeries,
    stdp::StdpModel,
    weight_distribution::WeightHistogram,
    weights::WeightSeries,
};
use anyhow::{Result, anyhow, bail};
use serde_json::Value;
use std::path::Path;

/// The figures drawn from a report, in drawing order.
pub const REPORT_FIGURES: [&str; 7] = [
    "fig6_weights",
    "fig7_weight_distribution",
    "fig8b_rates",
    "fig9_stdp",
    "learning_curve",
    "catch_times",
    "latency",
];

/// The 16 ms sensor cycle, s: the unit of `tms` in the reward `γ/tms`.
const CYCLE_S: f64 = 0.016;

/// A figure the report cannot give, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Skipped {
    /// The figure's name.
    pub name: String,
    /// Which field is missing (a complete sentence).
    pub why: String,
}

/// What [`from_report`] found: the figures it can draw and those it cannot.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportFigures {
    /// `(name, data)` in [`REPORT_FIGURES`] order.
    pub figures: Vec<(String, Figure)>,
    /// The others, with the reason.
    pub skipped: Vec<Skipped>,
    /// "seed N · regime" from the report, for titles, if it has them.
    pub label: Option<String>,
}

/// What [`render_report`] wrote and skipped.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportRendering {
    /// One entry per file written.
    pub rendered: Vec<Rendered>,
    /// Figures left out for want of data (only without `only`).
    pub skipped: Vec<Skipped>,
}

/// Reads the fields of one figure, so that every error names the figure and the field.
struct Fields<'a> {
    report: &'a Value,
    figure: &'static str,
}

fn hint(path: &str) -> &'static str {
    if path.starts_with("series") {
        " (a report of a version before the series were added?)"
    } else if path.starts_with("pipeline") {
        " (only pipeline runs, `tct launch`, report latencies; `tct experiment` runs do not)"
    } else {
        ""
    }
}

impl<'a> Fields<'a> {
    fn missing(&self, path: &str) -> anyhow::Error {
        anyhow!("{} needs {path}, which this report does not have{}", self.figure, hint(path))
    }

    fn bad(&self, path: &str, what: &str) -> anyhow::Error {
        anyhow!("{} needs {path} to be {what}, and in this report it is not", self.figure)
    }

    /// The value at a dotted path (keys may contain `-` and `>`, not `.`).
    fn get(&self, path: &str) -> Result<&'a Value> {
        let mut v = self.report;
        for key in path.split('.') {
            v = v.get(key).filter(|x| !x.is_null()).ok_or_else(|| self.missing(path))?;
        }
        Ok(v)
    }

    fn opt(&self, path: &str) -> Option<&'a Value> {
        self.get(path).ok()
    }

    fn num(&self, path: &str) -> Result<f64> {
        self.get(path)?.as_f64().ok_or_else(|| self.bad(path, "a number"))
    }

    fn array(&self, path: &str) -> Result<&'a Vec<Value>> {
        let a = self.get(path)?.as_array().ok_or_else(|| self.bad(path, "a list"))?;
        if a.is_empty() {
            bail!("{} needs {path}, which is empty in this report", self.figure);
        }
        Ok(a)
    }

    fn strings(&self, path: &str) -> Result<Vec<String>> {
        self.array(path)?
            .iter()
            .map(|v| v.as_str().map(str::to_string).ok_or_else(|| self.bad(path, "a list of names")))
            .collect()
    }

    fn numbers(&self, path: &str) -> Result<Vec<f64>> {
        numbers_of(self.array(path)?).ok_or_else(|| self.bad(path, "a list of numbers"))
    }

    /// Field `key` of every element of the list at `list`, named `list[].key` in errors.
    fn each<T>(&self, list: &str, key: &str, f: impl Fn(&Value) -> Option<T>) -> Result<Vec<T>> {
        let name = format!("{list}[].{key}");
        self.array(list)?
            .iter()
            .map(|e| {
                let v = e.get(key).filter(|x| !x.is_null()).ok_or_else(|| self.missing(&name))?;
                f(v).ok_or_else(|| self.bad(&name, "of the right type"))
            })
            .collect()
    }
}

fn numbers_of(a: &[Value]) -> Option<Vec<f64>> {
    a.iter().map(Value::as_f64).collect()
}

fn w_max(report: &Value) -> Option<f64> {
    report.pointer("/config/brain/plasticity/w_max_mv").and_then(Value::as_f64)
}

fn weights(report: &Value) -> Result<Figure> {
    let f = Fields { report, figure: "fig6_weights" };
    let pathways = f.strings("series.pathways")?;
    let t_s = f.each("series.samples", "t_s", Value::as_f64)?;
    let weights_mv = f.each("series.samples", "weights_mv", |v| v.as_array().and_then(|a| numbers_of(a)))?;
    if let Some(w) = weights_mv.iter().find(|w| w.len() != pathways.len()) {
        bail!(
            "fig6_weights: a sample of series.samples[].weights_mv has {} values for {} pathways",
            w.len(),
            pathways.len()
        );
    }
    Ok(Figure::Weights(WeightSeries { pathways, t_s, weights_mv, w_max_mv: w_max(report) }))
}

fn weight_distribution(report: &Value) -> Result<Figure> {
    let f = Fields { report, figure: "fig7_weight_distribution" };
    let edges_mv = f.numbers("weight_histogram.edges_mv")?;
    let counts = f
        .array("weight_histogram.counts")?
        .iter()
        .map(Value::as_u64)
        .collect::<Option<Vec<u64>>>()
        .ok_or_else(|| f.bad("weight_histogram.counts", "a list of counts"))?;
    if edges_mv.len() != counts.len() + 1 {
        bail!(
            "fig7_weight_distribution: weight_histogram has {} edges for {} counts (need counts + 1)",
            edges_mv.len(),
            counts.len()
        );
    }
    Ok(Figure::WeightDistribution(WeightHistogram { edges_mv, counts, w_max_mv: w_max(report) }))
}

fn rates(report: &Value) -> Result<Figure> {
    let f = Fields { report, figure: "fig8b_rates" };
    let groups = f.strings("series.groups")?;
    let t_s = f.each("series.samples", "t_s", Value::as_f64)?;
    let rates_hz = f.each("series.samples", "rates_hz", |v| v.as_array().and_then(|a| numbers_of(a)))?;
    if let Some(r) = rates_hz.iter().find(|r| r.len() != groups.len()) {
        bail!("fig8b_rates: a sample of series.samples[].rates_hz has {} values for {} groups", r.len(), groups.len());
    }
    Ok(Figure::Rates(RateSeries { groups, t_s, rates_hz }))
}

fn stdp(report: &Value) -> Result<Figure> {
    let f = Fields { report, figure: "fig9_stdp" };
    let p = "config.brain.plasticity";
    let gamma = f.num("config.dopamine.gamma")?;
    let max_release = f.num("config.dopamine.max_release")?;
    // A typical catch: the median of the training catches, else the trained evaluation's mean.
    let typical = match f.opt("series.catches").and_then(Value::as_array) {
        Some(c) if !c.is_empty() => {
            let mut d: Vec<f64> = c.iter().filter_map(|e| e.get("catch_s").and_then(Value::as_f64)).collect();
            d.sort_by(f64::total_cmp);
            d.get(d.len() / 2).map(|m| (*m, "median training catch"))
        }
        _ => None,
    };
    let (catch_s, which) = typical
        .or_else(|| f.num("after.mean_s").ok().map(|m| (m, "trained mean catch")))
        .unwrap_or((20.0, "a 20 s catch"));
    let release = (gamma / (catch_s / CYCLE_S).max(1.0)).min(max_release);
    let capped = if release >= max_release { ", capped" } else { "" };
    Ok(Figure::Stdp(StdpModel {
        a_plus: f.num(&format!("{p}.a_plus"))?,
        a_minus: f.num(&format!("{p}.a_minus"))?,
        tau_plus_ms: f.num(&format!("{p}.tau_plus_ms"))?,
        tau_minus_ms: f.num(&format!("{p}.tau_minus_ms"))?,
        tau_c_ms: f.num(&format!("{p}.tau_c_ms"))?,
        tau_d_ms: f.num(&format!("{p}.tau_d_ms"))?,
        tonic_dopamine: f.num(&format!("{p}.tonic_dopamine")).unwrap_or(0.0),
        learning_rate: f.num(&format!("{p}.learning_rate"))?,
        pairing_lag_ms: 10.0,
        reward_at_s: 1.0,
        release,
        release_note: format!(
            "γ/tms = {}{capped}\n({which}: {} s)",
            crate::theme::fmt_num((release * 100.0).round() / 100.0),
            crate::theme::fmt_num((catch_s * 10.0).round() / 10.0)
        ),
    }))
}

fn learning_curve(report: &Value) -> Result<Figure> {
    let f = Fields { report, figure: "learning_curve" };
    let t_s = f.each("series.catches", "t_s", Value::as_f64)?;
    let catch_s = f.each("series.catches", "catch_s", Value::as_f64)?;
    let mut references = Vec::new();
    for (key, label) in [("before", "eval. before"), ("after", "eval. after")] {
        if let Ok(m) = f.num(&format!("{key}.mean_s")) {
            references.push((label.to_string(), (m * 10.0).round() / 10.0));
        }
    }
    Ok(Figure::LearningCurve(LearningCurve { t_s, catch_s, window: 51, references }))
}

fn catch_times(report: &Value) -> Result<Figure> {
    let f = Fields { report, figure: "catch_times" };
    let mut groups = Vec::new();
    for (key, label) in [("before", "untrained"), ("after", "trained"), ("control", "control")] {
        // `control` is optional: older reports have no direction control.
        if key == "control" && f.opt(key).is_none() {
            continue;
        }
        groups.push(CatchGroup { label: label.into(), times_s: f.numbers(&format!("{key}.times_s"))? });
    }
    let timeout_s = f.num("config.eval.timeout_s").ok();
    Ok(Figure::CatchTimes(CatchTimes { groups, timeout_s }))
}

/// The pipeline's hops in the order a cycle runs through them; others follow alphabetically.
const HOP_ORDER: [&str; 6] = [
    "robot-gateway->sensor-ingest",
    "sensor-ingest->tct-brain",
    "tct-brain->motor-command",
    "motor-command->robot-gateway",
    "robot-gateway->dopamine",
    "dopamine->tct-brain",
];

fn latency(report: &Value) -> Result<Figure> {
    let f = Fields { report, figure: "latency" };
    let hops = f.get("pipeline.hops")?.as_object().ok_or_else(|| f.bad("pipeline.hops", "an object"))?;
    let points = |path: &str, name: &str, v: &Value| -> Result<LatencyPoints> {
        let n = |k: &str| v.get(k).and_then(Value::as_f64).ok_or_else(|| f.missing(&format!("{path}.{k}")));
        Ok(LatencyPoints {
            name: name.to_string(),
            count: v.get("count").and_then(Value::as_u64).ok_or_else(|| f.missing(&format!("{path}.count")))?,
            p50_us: n("p50_us")?,
            p90_us: n("p90_us")?,
            p99_us: n("p99_us")?,
            p999_us: n("p999_us")?,
            max_us: n("max_us")?,
        })
    };
    let mut names: Vec<&String> = hops.keys().collect();
    names.sort_by_key(|k| (HOP_ORDER.iter().position(|h| h == k).unwrap_or(HOP_ORDER.len()), (*k).clone()));
    let mut series = Vec::new();
    for name in names {
        series.push(points(&format!("pipeline.hops.{name}"), name, &hops[name])?);
    }
    series.push(points("pipeline.end_to_end", "end to end", f.get("pipeline.end_to_end")?)?);
    let clock = f.opt("pipeline.clock").and_then(Value::as_str).map(str::to_string);
    Ok(Figure::Latency(Latency { series, clock }))
}

fn extract(name: &str, report: &Value) -> Result<Figure> {
    match name {
        "fig6_weights" => weights(report),
        "fig7_weight_distribution" => weight_distribution(report),
        "fig8b_rates" => rates(report),
        "fig9_stdp" => stdp(report),
        "learning_curve" => learning_curve(report),
        "catch_times" => catch_times(report),
        "latency" => latency(report),
        other => Err(unknown(other)),
    }
}

fn unknown(name: &str) -> anyhow::Error {
    anyhow!("unknown figure {name:?}; the figures of a report are: {}", REPORT_FIGURES.join(", "))
}

/// The data of every figure the report holds, and the reason for each it does not.
pub fn from_report(report: &Value) -> ReportFigures {
    let mut figures = Vec::new();
    let mut skipped = Vec::new();
    for name in REPORT_FIGURES {
        match extract(name, report) {
            Ok(fig) => figures.push((name.to_string(), fig)),
            Err(e) => skipped.push(Skipped { name: name.to_string(), why: format!("{e:#}") }),
        }
    }
    let seed = report.get("seed").and_then(Value::as_u64);
    let regime = report.get("regime").and_then(Value::as_str);
    let label = match (seed, regime) {
        (Some(s), Some(r)) => Some(format!("seed {s}, {r}")),
        (Some(s), None) => Some(format!("seed {s}")),
        (None, Some(r)) => Some(r.to_string()),
        (None, None) => None,
    };
    ReportFigures { figures, skipped, label }
}

/// Draws the report's figures into `out_dir` (which must exist).
///
/// Without `only`, every figure the report has data for, the others listed in
/// [`ReportRendering::skipped`]; an error if none can be drawn. With `only`, exactly the named
/// figures: an unknown name or a missing field is an error. `opts.label`, if `None`, is filled
/// with the report's seed and regime.
pub fn render_report(
    report: &Value,
    out_dir: &Path,
    opts: &Options,
    only: Option<&[String]>,
) -> Result<ReportRendering> {
    let mut opts = opts.clone();
    let found = from_report(report);
    if opts.label.is_none() {
        opts.label = found.label.clone();
    }
    let mut rendered = Vec::new();
    match only {
        Some(names) => {
            if names.is_empty() {
                bail!("no figure named; the figures of a report are: {}", REPORT_FIGURES.join(", "));
            }
            if let Some(bad) = names.iter().find(|n| !REPORT_FIGURES.contains(&n.as_str())) {
                return Err(unknown(bad));
            }
            for name in names {
                let fig = extract(name, report)?;
                rendered.extend(render(&fig, name, out_dir, &opts)?);
            }
            Ok(ReportRendering { rendered, skipped: Vec::new() })
        }
        None => {
            if found.figures.is_empty() {
                let why: Vec<String> = found.skipped.iter().map(|s| s.why.clone()).collect();
                bail!("this report has the data of no figure:\n  {}", why.join("\n  "));
            }
            for (name, fig) in &found.figures {
                rendered.extend(render(fig, name, out_dir, &opts)?);
            }
            Ok(ReportRendering { rendered, skipped: found.skipped })
        }
    }
}
