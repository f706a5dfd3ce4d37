//! `tct figures` and `tct summary --figures` through the real command line: every figure of a
//! recorded lockstep run is a PNG of the asked size with something drawn on it, and a report
//! without the series a figure needs is refused with a message that names it.

use serde_json::{Value, json};
use std::path::Path;
use std::time::Duration;
use tct_tests::{code, prefix, shm_files, spawn_tct, stderr, stdout, tct, wait_with_timeout};

const LIMIT: Duration = Duration::from_secs(300);

/// A PNG's width and height (its IHDR chunk) and size in bytes.
fn png_size(path: &Path) -> (u32, u32, usize) {
    let b = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(b.starts_with(b"\x89PNG\r\n\x1a\n") && &b[12..16] == b"IHDR", "{} is not a PNG", path.display());
    let be = |i: usize| u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    (be(16), be(20), b.len())
}

#[test]
fn every_figure_of_a_recorded_run_is_drawn_and_missing_series_are_refused() {
    let p = prefix("figs");
    let dir = tempfile::tempdir().expect("tempdir");
    let (rec, report) = (dir.path().join("run.mcap"), dir.path().join("report.json"));
    let brain = dir.path().join("trained.tctbrain");
    let child = spawn_tct(&[
        "launch",
        "--no-bridge",
        "--prefix",
        &p,
        "--seed",
        "9",
        "--train-s",
        "60",
        "--eval-trials",
        "4",
        "--record",
        rec.to_str().expect("utf8"),
        "--report",
        report.to_str().expect("utf8"),
        "--save-brain",
        brain.to_str().expect("utf8"),
        "-q",
    ]);
    let out = wait_with_timeout(child, LIMIT);
    assert_eq!(code(out.status), 0, "{}", stderr(&out));
    assert!(shm_files(&p).is_empty());

    // From the recording: the report's figures (attached) and the trained catches'.
    let figs = dir.path().join("figs");
    let out = tct(&[
        "figures",
        rec.to_str().expect("utf8"),
        "--out",
        figs.to_str().expect("utf8"),
        "--width",
        "900",
        "--height",
        "600",
        "--format",
        "png",
    ]);
    assert_eq!(code(out.status), 0, "{}", stderr(&out));
    for name in [
        "fig6_weights",
        "fig7_weight_distribution",
        "fig8a_population",
        "fig8b_rates",
        "fig9_stdp",
        "fig10_sensors",
        "learning_curve",
        "catch_times",
        "latency",
    ] {
        let (w, h, bytes) = png_size(&figs.join(format!("{name}.png")));
        assert_eq!((w, h), (900, 600), "{name}");
        // A blank 900x600 PNG compresses to well under 10 KB; a drawn figure does not.
        assert!(bytes > 15_000, "{name}: {bytes} bytes");
        assert!(stdout(&out).contains(&format!("{name}.png")), "{}", stdout(&out));
        assert!(!figs.join(format!("{name}.svg")).exists(), "--format png writes no SVG");
    }

    // The raster: the trained brain catches again in this process, every spike kept.
    let out = tct(&[
        "figures",
        report.to_str().expect("utf8"),
        "--brain",
        brain.to_str().expect("utf8"),
        "--only",
        "fig8a_raster",
        "--out",
        figs.to_str().expect("utf8"),
        "--format",
        "png",
    ]);
    assert_eq!(code(out.status), 0, "{}", stderr(&out));
    let (w, h, bytes) = png_size(&figs.join("fig8a_raster.png"));
    assert_eq!((w, h), (1200, 800));
    assert!(bytes > 15_000, "fig8a_raster: {bytes} bytes");
    let out = tct(&[
        "figures",
        report.to_str().expect("utf8"),
        "--only",
        "fig8a_raster",
        "--out",
        figs.to_str().expect("utf8"),
    ]);
    assert_eq!(code(out.status), 1);
    assert!(stderr(&out).contains("needs the trained brain"), "{}", stderr(&out));

    // A report without the training series: fig6 refused by name; without --only the figures
    // it can have are drawn and the rest said to be skipped.
    let mut v: Value = serde_json::from_str(&std::fs::read_to_string(&report).expect("report")).expect("json");
    v.as_object_mut().expect("object").remove("series");
    let bare = dir.path().join("bare.json");
    std::fs::write(&bare, v.to_string()).expect("write");
    let other = dir.path().join("other");
    let out = tct(&[
        "figures",
        bare.to_str().expect("utf8"),
        "--out",
        other.to_str().expect("utf8"),
        "--only",
        "fig6_weights",
    ]);
    assert_eq!(code(out.status), 1, "{}", stderr(&out));
    assert!(stderr(&out).contains("fig6_weights needs series"), "{}", stderr(&out));
    let out = tct(&["figures", bare.to_str().expect("utf8"), "--out", other.to_str().expect("utf8")]);
    assert_eq!(code(out.status), 0, "{}", stderr(&out));
    assert!(other.join("catch_times.png").is_file() && !other.join("fig6_weights.png").exists());
    assert!(stderr(&out).contains("skipped fig6_weights"), "{}", stderr(&out));
    // Drawn into again from another input: figures.json says which file is whose, and the
    // drawing warns that the directory now holds both runs' figures.
    let out = tct(&[
        "figures",
        report.to_str().expect("utf8"),
        "--out",
        other.to_str().expect("utf8"),
        "--only",
        "fig6_weights",
    ]);
    assert_eq!(code(out.status), 0, "{}", stderr(&out));
    let e = stderr(&out);
    assert!(e.contains("drawn earlier from") && e.contains("bare.json") && e.contains("catch_times.png"), "{e}");
    let manifest: Value =
        serde_json::from_str(&std::fs::read_to_string(other.join("figures.json")).expect("manifest")).expect("json");
    let whose = |file: &str| {
        manifest["figures"].as_array().expect("figures").iter().find(|f| f["file"] == file).map(|f| f["input"].clone())
    };
    assert_eq!(whose("fig6_weights.png"), Some(json!(report.to_str().expect("utf8"))), "{manifest}");
    assert_eq!(whose("catch_times.png"), Some(json!(bare.to_str().expect("utf8"))), "{manifest}");
    let out = tct(&[
        "figures",
        bare.to_str().expect("utf8"),
        "--out",
        other.to_str().expect("utf8"),
        "--only",
        "fig10_sensors",
    ]);
    assert_eq!(code(out.status), 1);
    assert!(stderr(&out).contains("needs a recording"), "{}", stderr(&out));
    let out =
        tct(&["figures", bare.to_str().expect("utf8"), "--out", other.to_str().expect("utf8"), "--only", "fig11"]);
    assert_eq!(code(out.status), 1);
    assert!(stderr(&out).contains("no figure \"fig11\"") && stderr(&out).contains("fig9_stdp"), "{}", stderr(&out));

    // The seeds' summary with its intervals; a report without per-trial times is refused.
    let sum = dir.path().join("sum");
    // (The two are one run, seed 9 twice: refused unless --allow-mixed.)
    let out = tct(&["summary", report.to_str().expect("utf8"), bare.to_str().expect("utf8")]);
    assert_eq!(code(out.status), 1);
    assert!(stderr(&out).contains("are both seed 9"), "{}", stderr(&out));
    let out = tct(&[
        "summary",
        "--allow-mixed",
        report.to_str().expect("utf8"),
        bare.to_str().expect("utf8"),
        "--figures",
        sum.to_str().expect("utf8"),
    ]);
    assert_eq!(code(out.status), 0, "{}", stderr(&out));
    assert_eq!(png_size(&sum.join("summary.png")).0, 1200);
    assert!(sum.join("summary.svg").is_file());
    v["before"].as_object_mut().expect("before").insert("times_s".into(), json!(null));
    std::fs::write(&bare, v.to_string()).expect("write");
    let out = tct(&["summary", bare.to_str().expect("utf8"), "--figures", sum.to_str().expect("utf8")]);
    assert_eq!(code(out.status), 1);
    assert!(stderr(&out).contains("before.times_s"), "{}", stderr(&out));
}
