//! `tct summary`: one table over several `tct experiment --json` reports (the README's ten-seed
//! table is made with it).

use anyhow::Context;
use serde_json::Value;
use std::fmt::Write;
use std::path::PathBuf;

fn num(v: &Value, path: &[&str]) -> anyhow::Result<f64> {
    let mut x = v;
    for p in path {
        x = &x[*p];
    }
    x.as_f64().with_context(|| format!("field {} missing or not a number", path.join(".")))
}

/// Renders the Markdown table of `files`.
pub fn table(files: &[PathBuf]) -> anyhow::Result<String> {
    let reports = files
        .iter()
        .map(|f| {
            let text = std::fs::read_to_string(f).with_context(|| format!("reading {}", f.display()))?;
            let v: Value = serde_json::from_str(&text).with_context(|| format!("{} is not JSON", f.display()))?;
            Ok((f.display().to_string(), v))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    table_of(&reports)
}

/// The same table of reports already read, each with the name its errors are given under (its
/// file); `tct experiment --seeds` prints it from the reports it made.
pub fn table_of(reports: &[(String, Value)]) -> anyhow::Result<String> {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| seed | untrained s | trained s | control s | reduction | p | R→R − R→L mV | L→L − L→R mV | catches | real time |"
    );
    let _ = writeln!(s, "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    let (mut reductions, mut significant, mut same_side, mut beats_control) = (Vec::new(), 0, 0, 0);
    for (name, v) in reports {
        let ctx = |e: anyhow::Error| e.context(name.clone());
        let get = |p: &[&str]| num(v, p).map_err(ctx);
        let (before, after, control) =
            (get(&["before", "mean_s"])?, get(&["after", "mean_s"])?, get(&["control", "mean_s"])?);
        let (red, p) = (get(&["reduction"])?, get(&["p_value"])?);
        let w = |k: &str| get(&["weights_mv", k]);
        let d_r = w("TCR_R->PY_R")? - w("TCR_R->PY_L")?;
        let d_l = w("TCR_L->PY_L")? - w("TCR_L->PY_R")?;
        let p_ctl = get(&["p_value_vs_control"])?;
        reductions.push(red);
        significant += usize::from(p < 0.01);
        same_side += usize::from(d_r > 0.0 && d_l > 0.0);
        beats_control += usize::from(after < control && p_ctl < 0.01);
        let _ = writeln!(
            s,
            "| {} | {:.1} ± {:.1} ({}) | {:.1} ± {:.1} ({}) | {:.1} ({}) | {:.1} % | {:.1e} | {:+.2} | {:+.2} | {} | {:.0}× |",
            get(&["seed"])?,
            before,
            get(&["before", "sd_s"])?,
            get(&["before", "timeouts"])?,
            after,
            get(&["after", "sd_s"])?,
            get(&["after", "timeouts"])?,
            control,
            get(&["control", "timeouts"])?,
            100.0 * red,
            p,
            d_r,
            d_l,
            get(&["catches_during_training"])?,
            get(&["realtime_factor"])?,
        );
    }
    let n = reductions.len().max(1) as f64;
    let mean = reductions.iter().sum::<f64>() / n;
    let min = reductions.iter().copied().fold(f64::INFINITY, f64::min);
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "{} runs: mean reduction {:.1} % (lowest {:.1} %), p < 0.01 in {}, same-side pathways stronger for both sensors in {}, trained beats its direction control (p < 0.01) in {}. Catch times: mean ± sd (timeouts).",
        reductions.len(),
        100.0 * mean,
        100.0 * min,
        significant,
        same_side,
        beats_control
    );
    Ok(s)
}
