//! `tct summary`: one Markdown table over several `tct experiment --json` reports
//! (`tct_experiment::summary`), and with `--figures DIR` the reduction per seed with its 95 %
//! confidence interval (a paired bootstrap over the evaluation's trials, `tct_figures`).

use anyhow::{Context, Result, bail};
use clap::Args;
use std::path::{Path, PathBuf};
use tct_figures::{Figure, Format, Options, SeedRow, Summary};

/// The options of `tct summary`.
#[derive(Debug, Args)]
pub struct SummaryArgs {
    /// The JSON reports.
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Also draw the reduction of every seed with its 95 % confidence interval into this
    /// directory (summary.png, summary.svg).
    #[arg(long, value_name = "DIR")]
    figures: Option<PathBuf>,
    /// Take reports of different configurations or trial counts, a seed more than once, and
    /// runs that did not finish (refused otherwise: the closing line counts one experiment over
    /// seeds).
    #[arg(long)]
    allow_mixed: bool,
}

/// Runs `tct summary`.
pub fn run(a: SummaryArgs) -> Result<()> {
    print!("{}", tct_experiment::summary::table(&a.files, a.allow_mixed)?);
    if let Some(dir) = &a.figures {
        let rows = a.files.iter().map(|f| seed_row(f)).collect::<Result<Vec<_>>>()?;
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let opts = Options { formats: vec![Format::Png, Format::Svg], ..Options::default() };
        for r in tct_figures::render(&Figure::Summary(Summary { rows }), "summary", dir, &opts)? {
            eprintln!("{}  {}", r.path.display(), r.what);
        }
    }
    Ok(())
}

/// A report's seed, reduction, its confidence interval and p.
fn seed_row(f: &Path) -> Result<SeedRow> {
    let text = std::fs::read_to_string(f).with_context(|| format!("reading {}", f.display()))?;
    let v: serde_json::Value = serde_json::from_str(&text).with_context(|| format!("{} is not JSON", f.display()))?;
    let times = |phase: &str| -> Result<Vec<f64>> {
        v[phase]["times_s"].as_array().and_then(|a| a.iter().map(serde_json::Value::as_f64).collect()).with_context(
            || format!("{}: no {phase}.times_s (the per-trial catch times the interval needs)", f.display()),
        )
    };
    let (before, after) = (times("before")?, times("after")?);
    if before.len() != after.len() || before.is_empty() {
        bail!(
            "{}: before and after have {} and {} trials; the interval pairs them",
            f.display(),
            before.len(),
            after.len()
        );
    }
    let (ci_low, ci_high) = tct_figures::reduction_ci(&before, &after);
    let num = |k: &str| v[k].as_f64().with_context(|| format!("{}: no {k}", f.display()));
    Ok(SeedRow {
        seed: v["seed"].as_u64().with_context(|| format!("{}: no seed", f.display()))?,
        reduction: num("reduction")?,
        ci_low,
        ci_high,
        p: num("p_value")?,
    })
}
