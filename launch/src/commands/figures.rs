//! `tct figures`: the paper's figures and the project's own, as PNG and SVG (`tct_figures`),
//! from a run's report, its run directory, or a recording (whose attached report gives the
//! training figures and whose messages give the trained catches of Figs. 8 (a) and 10).

use crate::record::read::Recording;
use crate::record::traces;
use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use serde_json::Value;
use std::path::{Path, PathBuf};
use tct_figures::{Figure, Format, Options, REPORT_FIGURES, SensorTraces};

/// The figures only a recording has the data for.
pub const RECORDING_FIGURES: [&str; 2] = ["fig8a_population", "fig10_sensors"];

/// The figure that needs the trained brain (a run directory's, or --brain): a trained catch
/// run again with every spike kept.
pub const BRAIN_FIGURE: &str = "fig8a_raster";

/// The image formats to write.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Formats {
    /// PNG and SVG.
    Both,
    /// PNG only.
    Png,
    /// SVG only.
    Svg,
}

/// The options of `tct figures`.
#[derive(Debug, Args)]
pub struct FiguresArgs {
    /// A report (`tct experiment --json`, `tct launch --report`), a run directory (its
    /// report.json), or a recording (FILE.mcap of `tct launch --record`).
    input: PathBuf,
    /// Where to write the figures (made if missing).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Only these figures, separated by commas (an error if the input lacks what one needs);
    /// default: every figure the input has the data for. The figures: fig6_weights,
    /// fig7_weight_distribution, fig8b_rates, fig9_stdp, learning_curve, catch_times, latency
    /// (a pipeline run), from a recording fig8a_population, fig10_sensors, and with the trained
    /// brain fig8a_raster.
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    only: Option<Vec<String>>,
    /// The trained brain of the run, for fig8a_raster (a trained catch run again in this
    /// process with every spike kept) [default: a run directory's brain.tctbrain].
    #[arg(long, value_name = "FILE")]
    brain: Option<PathBuf>,
    /// Image formats.
    #[arg(long, value_enum, default_value_t = Formats::Both)]
    format: Formats,
    /// Image width, px.
    #[arg(long, default_value_t = 1200, value_parser = clap::value_parser!(u32).range(400..=8000))]
    width: u32,
    /// Image height, px.
    #[arg(long, default_value_t = 800, value_parser = clap::value_parser!(u32).range(300..=8000))]
    height: u32,
}

/// What was read.
enum Input {
    Report(Value),
    Recording(Box<Recording>, Option<Value>),
}

fn read_report(path: &Path) -> Result<Value> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{} is not a JSON report", path.display()))
}

fn read_input(path: &Path) -> Result<Input> {
    if path.is_dir() {
        let r = path.join("report.json");
        if !r.is_file() {
            bail!("{} has no report.json (a run directory of a run that ended)", path.display());
        }
        return Ok(Input::Report(read_report(&r)?));
    }
    if path.extension().is_some_and(|e| e == "mcap") {
        let rec = Recording::open(path)?;
        let report = match rec.attachment(crate::record::REPORT_ATTACHMENT)? {
            Some(bytes) => Some(
                serde_json::from_slice::<Value>(&bytes)
                    .with_context(|| format!("{}: its attached report is not JSON", path.display()))?,
            )
            .filter(|v| !v.is_null()),
            None => None,
        };
        return Ok(Input::Recording(Box::new(rec), report));
    }
    Ok(Input::Report(read_report(path)?))
}

/// Fig. 8 (a): the brain at `path` (trained under `report`'s configuration) catches the first
/// target of its evaluation seen on the right, every spike kept.
fn raster(path: &Path, report: &Value) -> Result<Figure> {
    let cfg: tct_experiment::config::ExperimentConfig =
        serde_json::from_value(report["config"].clone()).context("the report's configuration")?;
    let seed = report["seed"].as_u64().context("the report has no seed")?;
    let trials = report["after"]["trials"].as_u64().unwrap_or(50) as usize;
    let file = tct_brain::brain_file::BrainFile::load(path, cfg.brain.plasticity.w_max_mv)?;
    let brain = tct_brain::Brain::from_parts(cfg.brain, file.params, file.synapses, seed)?;
    let trial = [true, false]
        .into_iter()
        .find_map(|right| tct_experiment::evaluation::raster_trial(&brain, &cfg, seed, trials, right))
        .context("no evaluation trial starts with the target in a sensor's range")?;
    let groups =
        tct_interfaces::GROUPS.iter().map(|g| (g.name().to_string(), g.range().start as u32, g.count() as u32));
    Ok(Figure::Raster(tct_figures::Raster {
        t0_ms: 0.0,
        t1_ms: trial.length_ms,
        spikes: trial.spikes,
        groups: groups.collect(),
    }))
}

/// The sensors' range of the run's world (what a sensor that sees nothing reads in Fig. 10):
/// the linear world's or the differential drive's; 100 cm without a configuration.
fn sensor_range_cm(report: Option<&Value>) -> f64 {
    report
        .and_then(|r| {
            let c = &r["config"];
            let diff_drive = c["world_kind"].as_str() == Some(robot_gateway::WorldKind::DiffDrive.name());
            let world = if diff_drive { &c["diff_drive"] } else { &c["world"] };
            world["sensor_range_cm"].as_f64()
        })
        .unwrap_or(100.0)
}

/// What every title says of the run: its seed, regime and, when not the line, its world.
fn run_label(r: &Value) -> Option<String> {
    let world = r["config"]["world_kind"].as_str().filter(|w| *w != "linear");
    Some(format!(
        "seed {}, {}{}",
        r["seed"].as_u64()?,
        r["regime"].as_str()?,
        world.map(|w| format!(", {w}")).unwrap_or_default()
    ))
}

/// Runs `tct figures`.
pub fn run(a: FiguresArgs) -> Result<()> {
    let names: Vec<&str> = REPORT_FIGURES.iter().copied().chain(RECORDING_FIGURES).chain([BRAIN_FIGURE]).collect();
    if let Some(only) = &a.only
        && let Some(bad) = only.iter().find(|n| !names.contains(&n.as_str()))
    {
        bail!("--only: no figure {bad:?}; the figures are: {}", names.join(", "));
    }
    let input = read_input(&a.input)?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let opts = Options {
        width: a.width,
        height: a.height,
        formats: match a.format {
            Formats::Both => vec![Format::Png, Format::Svg],
            Formats::Png => vec![Format::Png],
            Formats::Svg => vec![Format::Svg],
        },
        label: None,
    };
    let asked = |n: &str| a.only.as_ref().is_none_or(|o| o.iter().any(|x| x == n));
    let only_report: Option<Vec<String>> =
        a.only.as_ref().map(|o| o.iter().filter(|n| REPORT_FIGURES.contains(&n.as_str())).cloned().collect());
    let shown = a.input.display();
    let (report, recording) = match &input {
        Input::Report(r) => (Some(r), None),
        Input::Recording(rec, r) => (r.as_ref(), Some(rec.as_ref())),
    };
    let opts = Options { label: report.and_then(run_label), ..opts };
    let mut rendered = Vec::new();
    let mut skipped: Vec<(String, String)> = Vec::new();
    match report {
        Some(r) if only_report.as_ref().is_none_or(|o| !o.is_empty()) => {
            let got = tct_figures::render_report(r, &a.out, &opts, only_report.as_deref())
                .with_context(|| format!("{shown}"));
            match got {
                Ok(g) => {
                    rendered.extend(g.rendered);
                    skipped.extend(g.skipped.into_iter().map(|s| (s.name, s.why)));
                }
                // Without --only, a recording whose report has no figure still has its catches.
                Err(e) if a.only.is_none() && recording.is_some() => skipped.push(("report".into(), format!("{e:#}"))),
                Err(e) => return Err(e),
            }
        }
        Some(_) => {}
        None => {
            let why = format!("{shown} has no report attached (its run did not end)");
            if let Some(o) = &only_report
                && let Some(n) = o.first()
            {
                bail!("{n}: {why}");
            }
            skipped.extend(REPORT_FIGURES.iter().map(|n| (n.to_string(), why.clone())));
        }
    }
    match recording {
        Some(rec) => {
            let catches = traces::trained_catches(rec)?;
            let [left, right] = traces::one_per_side(&catches);
            let range = sensor_range_cm(report);
            let every =
                rec.info.channels.iter().find(|c| c.topic == "/tct/spikes").and_then(|c| c.metadata.get("every"));
            for name in RECORDING_FIGURES.iter().filter(|n| asked(n)) {
                let figure = match *name {
                    "fig10_sensors" if left.is_some() || right.is_some() => {
                        let mut t = Vec::new();
                        if let Some(c) = left {
                            t.push(traces::sensor_trace(
                                c,
                                &format!("(a) target on the left (trial {})", c.trial),
                                range,
                            ));
                        }
                        if let Some(c) = right {
                            t.push(traces::sensor_trace(
                                c,
                                &format!("(b) target on the right (trial {})", c.trial),
                                range,
                            ));
                        }
                        Ok(Figure::Sensors(SensorTraces { traces: t, range_cm: Some(range) }))
                    }
                    "fig8a_population" if every.is_some_and(|e| e != "1") => Err(format!(
                        "the recording has every {}th cycle of /tct/spikes; it needs every cycle",
                        every.map_or("", |e| e)
                    )),
                    "fig8a_population" if let Some(c) = right.or(left).filter(|c| !c.spikes.is_empty()) => {
                        Ok(Figure::Population(traces::population(c)))
                    }
                    _ => Err(format!(
                        "{shown} has no trained catch with {} (record a run with a trained evaluation, or a hardware run)",
                        if *name == "fig10_sensors" { "/tct/robot_state" } else { "/tct/spikes" }
                    )),
                };
                match figure {
                    Ok(f) => rendered.extend(tct_figures::render(&f, name, &a.out, &opts)?),
                    Err(why) if a.only.is_some() => bail!("{name}: {why}"),
                    Err(why) => skipped.push((name.to_string(), why)),
                }
            }
        }
        None => {
            if let Some(n) = a.only.iter().flatten().find(|n| RECORDING_FIGURES.contains(&n.as_str())) {
                bail!(
                    "{n} needs a recording (FILE.mcap of `tct launch --record` with a trained evaluation), not a report"
                );
            }
        }
    }
    if asked(BRAIN_FIGURE) {
        let brain = a.brain.clone().or_else(|| Some(a.input.join("brain.tctbrain")).filter(|p| p.is_file()));
        match (brain, report) {
            (Some(path), Some(r)) => {
                let f = raster(&path, r).with_context(|| format!("{BRAIN_FIGURE} from {}", path.display()))?;
                rendered.extend(tct_figures::render(&f, BRAIN_FIGURE, &a.out, &opts)?);
            }
            (b, _) => {
                let why = if b.is_none() {
                    "needs the trained brain: a run directory with its brain.tctbrain, or --brain FILE".to_string()
                } else {
                    format!("{shown} has no report (the brain's configuration and seed)")
                };
                if a.only.is_some() {
                    bail!("{BRAIN_FIGURE} {why}");
                }
                skipped.push((BRAIN_FIGURE.to_string(), why));
            }
        }
    }
    for r in &rendered {
        println!("{}  {}", r.path.display(), r.what);
    }
    for (name, why) in &skipped {
        eprintln!("skipped {name}: {why}");
    }
    if rendered.is_empty() {
        bail!("{shown}: no figure could be drawn");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn fig10_reads_the_range_of_the_runs_world() {
        let config = |kind: &str| json!({"config": {"world_kind": kind, "world": {"sensor_range_cm": 100.0}, "diff_drive": {"sensor_range_cm": 80.0}}});
        assert_eq!(sensor_range_cm(Some(&config("linear"))), 100.0);
        assert_eq!(sensor_range_cm(Some(&config("diff-drive"))), 80.0);
        assert_eq!(sensor_range_cm(Some(&json!({}))), 100.0);
        assert_eq!(sensor_range_cm(None), 100.0);
    }
}
