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
    /// report.json), or a recording (FILE.mcap of `tct launch --record`; known by its MCAP
    /// magic bytes under any name).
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

/// Whether `path` is an MCAP file: named `.mcap`, or starting with the MCAP magic bytes (a
/// recording copied under another name is still one, and read as JSON it would only fail with
/// "stream did not contain valid UTF-8").
fn is_mcap(path: &Path) -> Result<bool> {
    use std::io::Read as _;
    if path.extension().is_some_and(|e| e == "mcap") {
        return Ok(true);
    }
    let mut head = Vec::with_capacity(mcap::MAGIC.len());
    std::fs::File::open(path)
        .and_then(|f| f.take(mcap::MAGIC.len() as u64).read_to_end(&mut head))
        .with_context(|| format!("reading {}", path.display()))?;
    Ok(head == mcap::MAGIC)
}

fn read_input(path: &Path) -> Result<Input> {
    if path.is_dir() {
        let r = path.join("report.json");
        if !r.is_file() {
            bail!("{} has no report.json (a run directory of a run that ended)", path.display());
        }
        return Ok(Input::Report(read_report(&r)?));
    }
    if is_mcap(path)? {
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
    check_brain_is_reports(path, &brain, report)?;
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

/// Refuses a brain whose weights are not those the report's run ended with: the raster would
/// show another run's brain under this run's title. A report without `weights_sha256` (an
/// older one) cannot be checked and is taken at its word.
fn check_brain_is_reports(path: &Path, brain: &tct_brain::Brain, report: &Value) -> Result<()> {
    let Some(want) = report["weights_sha256"].as_str() else { return Ok(()) };
    let got = brain.weights_sha256();
    if got != want {
        bail!(
            "{} is not the brain of this report's run: its weights hash to {got}, the report's run ended with \
             {want} (pass the --save-brain file of the same run as --brain)",
            path.display()
        );
    }
    Ok(())
}

/// The sensors' range of the run's world (what a sensor that sees nothing reads in Fig. 10):
/// the linear world's or the differential drive's, from the report's configuration, else (a
/// recording whose run did not end) from the recording's attached config.toml; 100 cm with
/// neither. An attached config.toml that does not parse is an error, not a silent 100 cm.
fn sensor_range_cm(report: Option<&Value>, config_toml: Option<&[u8]>, file: &Path) -> Result<f64> {
    let from_report = report.and_then(|r| {
        let c = &r["config"];
        let diff_drive = c["world_kind"].as_str() == Some(robot_gateway::WorldKind::DiffDrive.name());
        let world = if diff_drive { &c["diff_drive"] } else { &c["world"] };
        world["sensor_range_cm"].as_f64()
    });
    if let Some(r) = from_report {
        return Ok(r);
    }
    let Some(bytes) = config_toml else { return Ok(100.0) };
    let why = || {
        format!(
            "{}: its attached {} is not an experiment configuration (see `tct record info --config {}`)",
            file.display(),
            crate::record::CONFIG_ATTACHMENT,
            file.display()
        )
    };
    let text = std::str::from_utf8(bytes).with_context(why)?;
    let cfg: tct_experiment::config::ExperimentConfig = toml::from_str(text).with_context(why)?;
    let range = match cfg.world_kind {
        robot_gateway::WorldKind::DiffDrive => cfg.diff_drive.sensor_range_cm,
        robot_gateway::WorldKind::Linear => cfg.world.sensor_range_cm,
    };
    Ok(f64::from(range))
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

/// What `tct figures` drew, and what it passed over with why.
struct Drawn {
    rendered: Vec<tct_figures::Rendered>,
    skipped: Vec<(String, String)>,
}

/// The file in `--out` that says which input each of its figures was drawn from.
pub const MANIFEST: &str = "figures.json";

/// `--out`'s [`MANIFEST`]: every figure `tct figures` drew there, newest drawing first kept.
#[derive(Debug, Default, serde::Serialize, serde::Deserialize)]
struct Manifest {
    /// One entry a file.
    figures: Vec<ManifestEntry>,
}

/// A figure file of `--out` and what it was drawn from.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
struct ManifestEntry {
    /// Its file name in `--out`.
    file: String,
    /// The input it was drawn from, absolute.
    input: PathBuf,
    /// What it shows.
    what: String,
}

impl Manifest {
    /// `out`'s manifest: none (empty) when there is no such file; one that cannot be read is
    /// replaced, with a warning.
    fn read(out: &Path) -> Manifest {
        let path = out.join(MANIFEST);
        match std::fs::read_to_string(&path) {
            Err(_) => Manifest::default(),
            Ok(text) => serde_json::from_str(&text).unwrap_or_else(|e| {
                eprintln!("warning: {} is not a figures manifest ({e}); it is replaced", path.display());
                Manifest::default()
            }),
        }
    }

    /// This drawing's figures from `input`, and the earlier ones still in `out` that it did
    /// not draw again; returns those of the earlier ones that came from another input.
    fn update(&mut self, out: &Path, input: &Path, rendered: &[tct_figures::Rendered]) -> Vec<ManifestEntry> {
        let mut now: Vec<ManifestEntry> = rendered
            .iter()
            .filter_map(|r| {
                Some(ManifestEntry {
                    file: r.path.file_name()?.to_string_lossy().into_owned(),
                    input: input.to_path_buf(),
                    what: r.what.clone(),
                })
            })
            .collect();
        let kept: Vec<ManifestEntry> = std::mem::take(&mut self.figures)
            .into_iter()
            .filter(|e| !now.iter().any(|n| n.file == e.file) && out.join(&e.file).is_file())
            .collect();
        let other = kept.iter().filter(|e| e.input != input).cloned().collect();
        now.extend(kept);
        self.figures = now;
        other
    }
}

/// Runs `tct figures`.
pub fn run(a: FiguresArgs) -> Result<()> {
    let Drawn { rendered, skipped } = draw(&a)?;
    for r in &rendered {
        println!("{}  {}", r.path.display(), r.what);
    }
    for (name, why) in &skipped {
        eprintln!("skipped {name}: {why}");
    }
    if rendered.is_empty() {
        bail!("{}: no figure could be drawn", a.input.display());
    }
    // Which input each figure in --out is from: a directory drawn into twice from two runs
    // holds figures of both, and says so.
    let input = std::path::absolute(&a.input).unwrap_or_else(|_| a.input.clone());
    let mut manifest = Manifest::read(&a.out);
    let other = manifest.update(&a.out, &input, &rendered);
    crate::output::write_json(&a.out.join(MANIFEST), &manifest)?;
    if !other.is_empty() {
        let inputs: std::collections::BTreeSet<String> = other.iter().map(|e| e.input.display().to_string()).collect();
        eprintln!(
            "warning: {} also holds {} figure file(s) drawn earlier from {} ({}); {} says which is whose",
            a.out.display(),
            other.len(),
            inputs.into_iter().collect::<Vec<_>>().join(", "),
            other.iter().map(|e| e.file.as_str()).collect::<Vec<_>>().join(", "),
            MANIFEST
        );
    }
    Ok(())
}

/// Draws the figures `a` asks for (all the input has the data for, without `--only`).
fn draw(a: &FiguresArgs) -> Result<Drawn> {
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
            // Only the figures asked for: `--only fig10_sensors` lists no report figure.
            skipped.extend(REPORT_FIGURES.iter().filter(|n| asked(n)).map(|n| (n.to_string(), why.clone())));
        }
    }
    match recording {
        Some(rec) => {
            let catches = traces::trained_catches(rec)?;
            let [left, right] = traces::one_per_side(&catches);
            let config = rec.attachment(crate::record::CONFIG_ATTACHMENT)?;
            let range = sensor_range_cm(report, config.as_deref(), &a.input).map_err(|e| format!("{e:#}"));
            let every =
                rec.info.channels.iter().find(|c| c.topic == "/tct/spikes").and_then(|c| c.metadata.get("every"));
            for name in RECORDING_FIGURES.iter().filter(|n| asked(n)) {
                let figure = match *name {
                    "fig10_sensors" if left.is_some() || right.is_some() => match range.clone() {
                        Err(why) => Err(why),
                        Ok(range) => {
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
                    },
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
            let why = "needs a recording (FILE.mcap of `tct launch --record` with a trained evaluation), not a report";
            if let Some(n) = a.only.iter().flatten().find(|n| RECORDING_FIGURES.contains(&n.as_str())) {
                bail!("{n} {why}");
            }
            skipped.extend(RECORDING_FIGURES.iter().filter(|n| asked(n)).map(|n| (n.to_string(), why.to_string())));
        }
    }
    if asked(BRAIN_FIGURE) {
        let brain = a.brain.clone().or_else(|| Some(a.input.join("brain.tctbrain")).filter(|p| p.is_file()));
        match (brain, report) {
            (Some(path), Some(r)) => {
                match raster(&path, r).with_context(|| format!("{BRAIN_FIGURE} from {}", path.display())) {
                    Ok(f) => rendered.extend(tct_figures::render(&f, BRAIN_FIGURE, &a.out, &opts)?),
                    // Without --only the other figures stand (and are listed in figures.json).
                    Err(e) if a.only.is_none() => skipped.push((BRAIN_FIGURE.to_string(), format!("{e:#}"))),
                    Err(e) => return Err(e),
                }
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
    Ok(Drawn { rendered, skipped })
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;
    use tct_experiment::config::{ExperimentConfig, Regime};
    use tct_interfaces::msg::{Phase, RobotState};

    #[test]
    fn fig10_reads_the_range_of_the_runs_world() {
        let file = Path::new("run.mcap");
        let config = |kind: &str| json!({"config": {"world_kind": kind, "world": {"sensor_range_cm": 100.0}, "diff_drive": {"sensor_range_cm": 80.0}}});
        let range = |r: Option<&Value>, c: Option<&[u8]>| sensor_range_cm(r, c, file).expect("a range");
        assert_eq!(range(Some(&config("linear")), None), 100.0);
        assert_eq!(range(Some(&config("diff-drive")), None), 80.0);
        assert_eq!(range(Some(&json!({})), None), 100.0);
        assert_eq!(range(None, None), 100.0);
        // A recording whose run did not end has no report, but its config.toml says the world.
        let diff_drive = Regime::Tuned.config().for_world(robot_gateway::WorldKind::DiffDrive);
        let toml = diff_drive.to_toml().expect("toml");
        assert_eq!(range(None, Some(toml.as_bytes())), f64::from(diff_drive.diff_drive.sensor_range_cm));
        assert_eq!(range(None, Some(toml.as_bytes())), 80.0);
        let linear = Regime::Tuned.config();
        let toml = linear.to_toml().expect("toml");
        assert_eq!(range(None, Some(toml.as_bytes())), f64::from(linear.world.sensor_range_cm));
        // The report, when there is one, says it first.
        assert_eq!(range(Some(&config("linear")), Some(diff_drive.to_toml().expect("toml").as_bytes())), 100.0);
        // A config.toml that does not parse is not taken as 100 cm.
        let err = format!("{:#}", sensor_range_cm(None, Some(b"world_kind = 3"), file).expect_err("refused"));
        assert!(err.contains("run.mcap") && err.contains("config.toml"), "{err}");
    }

    /// An untrained brain of the tuned regime, saved at `path`.
    fn saved_brain(path: &Path, seed: u64) -> tct_brain::Brain {
        let cfg = Regime::Tuned.config();
        let brain = tct_brain::Brain::new(cfg.brain, &tct_brain::NetworkSpec::default_spec(), seed).expect("a brain");
        tct_brain::brain_file::BrainFile::of(&brain, json!({})).save(path).expect("saved");
        brain
    }

    #[test]
    fn a_brain_that_is_not_the_reports_is_refused_naming_both_hashes() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("other.tctbrain");
        let brain = saved_brain(&path, 3);
        let other = "ab".repeat(32);
        let report = json!({"config": Regime::Tuned.config(), "seed": 3, "weights_sha256": other});
        let err = format!("{:#}", raster(&path, &report).expect_err("another run's brain"));
        assert!(err.contains("other.tctbrain") && err.contains("not the brain of this report's run"), "{err}");
        assert!(err.contains(&other) && err.contains(&brain.weights_sha256()), "{err}");
        // The brain loaded back hashes as saved, so the run's own brain passes; a report
        // without the hash cannot be checked.
        let loaded = tct_brain::brain_file::BrainFile::load(&path, Regime::Tuned.config().brain.plasticity.w_max_mv)
            .expect("loads")
            .into_brain(Regime::Tuned.config().brain, 3)
            .expect("a brain");
        let own = json!({"weights_sha256": brain.weights_sha256()});
        check_brain_is_reports(&path, &loaded, &own).expect("the run's own brain");
        check_brain_is_reports(&path, &loaded, &json!({})).expect("no hash to check");
    }

    /// A recording without a report: one trained catch with the target on the right (in the
    /// world of `cfg`) and `cfg` attached as config.toml.
    fn recording_without_report(path: &Path, cfg: &ExperimentConfig) {
        let file = std::fs::File::create(path).expect("create");
        let mut w = mcap::WriteOptions::new().create(std::io::BufWriter::new(file)).expect("writer");
        let sid = w.add_schema("tct::RobotState", "jsonschema", b"{}").expect("schema");
        let id = w.add_channel(sid, "/tct/robot_state", "json", &std::collections::BTreeMap::new()).expect("channel");
        for cycle in 1..=60u64 {
            let mut s = RobotState::default();
            s.header.cycle = cycle;
            s.episode.phase = Phase::EvalAfter as u8;
            s.set_reading(tct_interfaces::SensorReading { right_cm: Some(70.0 - cycle as f32), left_cm: None });
            let header = mcap::records::MessageHeader {
                channel_id: id,
                sequence: cycle as u32,
                log_time: cycle,
                publish_time: cycle,
            };
            w.write_to_known_channel(&header, &serde_json::to_vec(&s).expect("json")).expect("write");
        }
        let toml = cfg.to_toml().expect("toml");
        w.attach(&mcap::Attachment {
            log_time: 0,
            create_time: 0,
            name: crate::record::CONFIG_ATTACHMENT.into(),
            media_type: "application/toml".into(),
            data: std::borrow::Cow::Borrowed(toml.as_bytes()),
        })
        .expect("attach");
        w.finish().expect("finish");
    }

    fn args(input: &Path, out: &Path, only: &[&str]) -> FiguresArgs {
        FiguresArgs {
            input: input.to_path_buf(),
            out: out.to_path_buf(),
            only: Some(only.iter().map(|s| s.to_string()).collect()),
            brain: None,
            format: Formats::Svg,
            width: 800,
            height: 600,
        }
    }

    /// A recording not named .mcap is still read as one (by its magic bytes); its Fig. 10 takes
    /// the range from the attached config.toml; and `--only fig10_sensors` lists no report
    /// figure as skipped.
    #[test]
    fn fig10_of_a_recording_without_report_under_another_name() {
        let dir = tempfile::tempdir().expect("tempdir");
        let input = dir.path().join("run-copy.bin");
        let cfg = Regime::Tuned.config().for_world(robot_gateway::WorldKind::DiffDrive);
        recording_without_report(&input, &cfg);
        let out = dir.path().join("figs");
        let drawn = draw(&args(&input, &out, &["fig10_sensors"])).expect("fig10 drawn");
        assert_eq!(drawn.rendered.iter().map(|r| r.name.as_str()).collect::<Vec<_>>(), ["fig10_sensors"]);
        assert!(drawn.skipped.is_empty(), "nothing else was asked for: {:?}", drawn.skipped);
        let svg = std::fs::read_to_string(out.join("fig10_sensors.svg")).expect("svg");
        assert!(svg.contains("range 80 cm"), "the diff-drive world's range in the legend");
        // Without --only, the report's figures are the ones skipped, each by name.
        let all = draw(&FiguresArgs { only: None, ..args(&input, &out, &[]) }).expect("drawn");
        assert!(all.skipped.iter().any(|(n, _)| n == "fig6_weights"), "{:?}", all.skipped);
        // A file that is neither is still read as a report, and refused as one.
        let text = dir.path().join("notes.bin");
        std::fs::write(&text, "not json").expect("write");
        let err = format!("{:#}", draw(&args(&text, &out, &["fig6_weights"])).err().expect("refused"));
        assert!(err.contains("is not a JSON report"), "{err}");
    }
}
