//! `tct summary`: one table over several `tct experiment --json` reports (the README's ten-seed
//! table is made with it).

use anyhow::Context;
use robot_gateway::WorldKind;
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

/// Renders the Markdown table of `files`: reports of one experiment, each seed once (see
/// [`check_comparable`]; `mixed` skips that check). A file named twice is refused.
pub fn table(files: &[PathBuf], mixed: bool) -> anyhow::Result<String> {
    let mut seen = std::collections::HashMap::new();
    for f in files {
        let id = std::fs::canonicalize(f).with_context(|| format!("reading {}", f.display()))?;
        if let Some(first) = seen.insert(id, f) {
            anyhow::bail!("{} and {} are the same file: each report once", first.display(), f.display());
        }
    }
    let reports = files
        .iter()
        .map(|f| {
            let text = std::fs::read_to_string(f).with_context(|| format!("reading {}", f.display()))?;
            let v: Value = serde_json::from_str(&text).with_context(|| format!("{} is not JSON", f.display()))?;
            Ok((f.display().to_string(), v))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    if !mixed {
        check_comparable(&reports)?;
    }
    table_of(&reports)
}

/// The table's closing line counts runs of one experiment over seeds, so the reports must be
/// that: every one the same configuration (regime, world, every parameter) and number of trials
/// as the first, each seed once, and none of a run that did not finish (a `tct launch` report's
/// `outcome`). Each refusal names the two files.
pub fn check_comparable(reports: &[(String, Value)]) -> anyhow::Result<()> {
    let Some((first, f)) = reports.first() else { return Ok(()) };
    let mut seeds: std::collections::HashMap<String, &str> = std::collections::HashMap::new();
    for (name, v) in reports {
        if let Some(o) = v.get("outcome").and_then(Value::as_str).filter(|o| *o != "finished") {
            anyhow::bail!("{name}: a run that ended {o}, not one to summarise (--allow-mixed takes it anyway)");
        }
        let seed = v.get("seed").map(Value::to_string).unwrap_or_default();
        if let Some(other) = seeds.insert(seed.clone(), name) {
            anyhow::bail!("{other} and {name} are both seed {seed}: each seed once (--allow-mixed takes them anyway)");
        }
        for (what, key) in [
            ("configuration", "config"),
            ("number of trials", "before"),
            ("training or starting brain (protocol: --train-s, --until-catches, --load-brain, --network)", "protocol"),
        ] {
            let (a, b) =
                if key == "before" { (&f["before"]["trials"], &v["before"]["trials"]) } else { (&f[key], &v[key]) };
            // (Reports from before the protocol was recorded have none: nothing to compare.)
            if a != b && !(key == "protocol" && (a.is_null() || b.is_null())) {
                let regime = |x: &Value| x["regime"].as_str().unwrap_or("?").to_string();
                let detail = if key == "config" && regime(f) != regime(v) {
                    format!(" (regime {} and {})", regime(f), regime(v))
                } else if key == "before" {
                    format!(" ({a} and {b})")
                } else if key == "protocol" {
                    let diff: Vec<String> = ["train_s", "until_catches", "loaded_brain_sha256", "network_sha256"]
                        .iter()
                        .filter(|k| a[**k] != b[**k])
                        .map(|k| format!("{k} {} and {}", a[*k], b[*k]))
                        .collect();
                    format!(" ({})", diff.join(", "))
                } else {
                    String::new()
                };
                anyhow::bail!(
                    "{first} and {name} differ in their {what}{detail}: the table summarises one experiment over \
                     seeds; summarise each on its own, or pass --allow-mixed"
                );
            }
        }
    }
    Ok(())
}

/// The world a report was run in (`config.world_kind`; reports from before the field: linear).
fn world_of(v: &Value) -> &str {
    v["config"]["world_kind"].as_str().unwrap_or(WorldKind::Linear.name())
}

/// The same table of reports already read, each with the name its errors are given under (its
/// file); `tct experiment --seeds` prints it from the reports it made.
///
/// The pathways that should win depend on the body: on the line the same-side ones (TCR_R→PY_R,
/// TCR_L→PY_L, paper Fig. 6), on the differential drive the crossed ones (a target on the right
/// is turned to with the left wheel). The weight columns and the closing line follow the world
/// of the reports; reports of different worlds are refused.
pub fn table_of(reports: &[(String, Value)]) -> anyhow::Result<String> {
    let world = reports.first().map_or(WorldKind::Linear.name(), |(_, v)| world_of(v));
    if let Some((name, v)) = reports.iter().find(|(_, v)| world_of(v) != world) {
        anyhow::bail!(
            "{name} was run in the {} world, {} in the {world} world: summarise each world on its own",
            world_of(v),
            reports[0].0
        );
    }
    let crossed = world == WorldKind::DiffDrive.name();
    let (col_r, col_l, which) = if crossed {
        ("R→L − R→R mV", "L→R − L→L mV", "crossed")
    } else {
        ("R→R − R→L mV", "L→L − L→R mV", "same-side")
    };
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| seed | untrained s | trained s | control s | reduction | p | {col_r} | {col_l} | catches | real time |"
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
        let (mut d_r, mut d_l) = (w("TCR_R->PY_R")? - w("TCR_R->PY_L")?, w("TCR_L->PY_L")? - w("TCR_L->PY_R")?);
        if crossed {
            (d_r, d_l) = (-d_r, -d_l);
        }
        let p_ctl = get(&["p_value_vs_control"])?;
        // A seed is a u64, most of which an f64 does not hold exactly.
        let seed = match v.get("seed").and_then(Value::as_u64) {
            Some(seed) => seed.to_string(),
            None => get(&["seed"])?.to_string(),
        };
        reductions.push(red);
        // Significantly faster: a significant slowing is not a success.
        significant += usize::from(p < 0.01 && red > 0.0);
        same_side += usize::from(d_r > 0.0 && d_l > 0.0);
        beats_control += usize::from(after < control && p_ctl < 0.01);
        let _ = writeln!(
            s,
            "| {seed} | {:.1} ± {:.1} ({}) | {:.1} ± {:.1} ({}) | {:.1} ({}) | {:.1} % | {:.1e} | {:+.2} | {:+.2} | {} | {:.0}× |",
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
        "{} runs: mean reduction {:.1} % (lowest {:.1} %), p < 0.01 in {}, {which} pathways stronger for both sensors in {}, trained beats its direction control (p < 0.01) in {}. Catch times: mean ± sd (timeouts).",
        reductions.len(),
        100.0 * mean,
        100.0 * min,
        significant,
        same_side,
        beats_control
    );
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    /// A report whose right sensor's TCR drives PY_R by `same` and PY_L by `crossed` mV (the
    /// left sensor's the same, mirrored).
    fn report(seed: u64, world: &str, same: f64, crossed: f64) -> (String, Value) {
        let phase = |mean: f64| json!({"mean_s": mean, "sd_s": 1.0, "timeouts": 0, "trials": 50});
        let v = json!({
            "seed": seed,
            "before": phase(60.0), "after": phase(20.0), "control": phase(58.0),
            "reduction": 0.66, "p_value": 1e-5, "p_value_vs_control": 1e-4,
            "weights_mv": {"TCR_R->PY_R": same, "TCR_R->PY_L": crossed, "TCR_L->PY_L": same, "TCR_L->PY_R": crossed},
            "catches_during_training": 700, "realtime_factor": 90.0,
            "regime": "tuned",
            "config": {"world_kind": world, "regime": "tuned"},
        });
        (format!("{seed}.json"), v)
    }

    #[test]
    fn the_pathways_that_should_win_follow_the_world() {
        let line = table_of(&[report(1, "linear", 1.3, 0.7), report(2, "linear", 0.6, 1.4)]).expect("table");
        assert!(line.contains("| R→R − R→L mV | L→L − L→R mV |"), "{line}");
        assert!(line.contains("| +0.60 | +0.60 |") && line.contains("| -0.80 | -0.80 |"), "{line}");
        assert!(line.contains("same-side pathways stronger for both sensors in 1,"), "{line}");
        let dd = table_of(&[report(1, "diff-drive", 1.3, 0.7), report(2, "diff-drive", 0.6, 1.4)]).expect("table");
        assert!(dd.contains("| R→L − R→R mV | L→R − L→L mV |"), "{dd}");
        assert!(dd.contains("| -0.60 | -0.60 |") && dd.contains("| +0.80 | +0.80 |"), "{dd}");
        assert!(dd.contains("crossed pathways stronger for both sensors in 1,"), "{dd}");
        // A report from before `config.world_kind` was written is a linear one.
        let mut old = report(3, "linear", 1.3, 0.7);
        old.1.as_object_mut().expect("object").remove("config");
        assert!(
            table_of(&[report(1, "linear", 1.3, 0.7), old]).expect("table").contains("stronger for both sensors in 2,")
        );
    }

    #[test]
    fn only_reports_of_one_experiment_each_seed_once_are_summarised() {
        let (a, b) = (report(1, "linear", 1.3, 0.7), report(2, "linear", 1.2, 0.8));
        check_comparable(&[a.clone(), b.clone()]).expect("one experiment");
        let e = check_comparable(&[a.clone(), report(1, "linear", 1.0, 1.0)]).expect_err("seed twice").to_string();
        assert!(e.contains("1.json and 1.json are both seed 1"), "{e}");
        let mut paper = b.clone();
        paper.1["config"]["regime"] = "paper".into();
        paper.1["regime"] = "paper".into();
        let e = check_comparable(&[a.clone(), paper]).expect_err("another regime").to_string();
        assert!(e.contains("differ in their configuration (regime tuned and paper)"), "{e}");
        let mut fewer = b.clone();
        fewer.1["before"]["trials"] = 10.into();
        let e = check_comparable(&[a.clone(), fewer]).expect_err("other trials").to_string();
        assert!(e.contains("number of trials (50 and 10)"), "{e}");
        let mut stopped = b;
        stopped.1["outcome"] = "interrupted".into();
        let e = check_comparable(&[a, stopped]).expect_err("unfinished").to_string();
        assert!(e.contains("ended interrupted"), "{e}");
    }

    #[test]
    fn reports_of_another_training_or_starting_brain_are_refused() {
        let protocol = |train_s: f64, loaded: Option<&str>| json!({"train_s": train_s, "until_catches": null, "loaded_brain_sha256": loaded, "network_sha256": null});
        let (mut a, mut b) = (report(1, "linear", 1.3, 0.7), report(2, "linear", 1.2, 0.8));
        a.1["protocol"] = protocol(12000.0, None);
        b.1["protocol"] = protocol(12000.0, None);
        check_comparable(&[a.clone(), b.clone()]).expect("one protocol");
        let mut short = b.clone();
        short.1["protocol"] = protocol(2.0, None);
        let e = check_comparable(&[a.clone(), short]).expect_err("other training").to_string();
        assert!(e.contains("protocol") && e.contains("train_s 12000.0 and 2.0"), "{e}");
        let mut loaded = b.clone();
        loaded.1["protocol"] = protocol(12000.0, Some("ab12"));
        let e = check_comparable(&[a.clone(), loaded]).expect_err("a loaded brain").to_string();
        assert!(e.contains("loaded_brain_sha256 null and \"ab12\""), "{e}");
        // A report from before the field is not compared on it.
        let mut old = b;
        old.1.as_object_mut().expect("object").remove("protocol");
        check_comparable(&[a, old]).expect("no protocol to compare");
    }

    #[test]
    fn a_significant_slowing_is_not_counted_as_significant() {
        let mut slower = report(2, "linear", 1.3, 0.7);
        slower.1["reduction"] = (-1.0).into();
        let t = table_of(&[report(1, "linear", 1.3, 0.7), slower]).expect("table");
        assert!(t.contains("p < 0.01 in 1,"), "{t}");
    }

    #[test]
    fn every_seed_is_printed_exactly() {
        let t = table_of(&[report(u64::MAX, "linear", 1.3, 0.7), report(9_007_199_254_740_993, "linear", 1.3, 0.7)])
            .expect("table");
        assert!(t.contains("\n| 18446744073709551615 | ") && t.contains("\n| 9007199254740993 | "), "{t}");
    }

    #[test]
    fn reports_of_two_worlds_are_refused_by_name() {
        let e = table_of(&[report(1, "linear", 1.3, 0.7), report(2, "diff-drive", 0.7, 1.3)]).expect_err("mixed");
        let e = format!("{e:#}");
        assert!(e.contains("2.json was run in the diff-drive world, 1.json in the linear world"), "{e}");
    }
}
