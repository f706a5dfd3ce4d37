//! The report figures: rendered from the real (trimmed) seed-1 report, refused with the missing
//! field named, skipped without `only`.

mod common;

use common::{assert_png, assert_svg, fixture};
use tct_figures::{Format, Options, REPORT_FIGURES, render_report};

/// A word of each figure's title, to find in its SVG.
const TITLE_WORDS: [(&str, &str); 7] = [
    ("fig6_weights", "Fig. 6"),
    ("fig7_weight_distribution", "Fig. 7"),
    ("fig8b_rates", "Fig. 8b"),
    ("fig9_stdp", "Fig. 9"),
    ("learning_curve", "Catch duration during training"),
    ("catch_times", "Evaluation catch times"),
    ("latency", "percentile points"),
];

#[test]
fn every_figure_of_the_real_report_renders_at_the_configured_size() {
    let dir = tempfile::tempdir().expect("tempdir");
    let opts = Options { width: 900, height: 600, ..Options::default() };
    let out = render_report(&fixture(), dir.path(), &opts, None).expect("renders");
    assert!(out.skipped.is_empty(), "nothing skipped: {:?}", out.skipped);
    assert_eq!(out.rendered.len(), 2 * REPORT_FIGURES.len());
    for (name, word) in TITLE_WORDS {
        assert_png(&dir.path().join(format!("{name}.png")), 900, 600);
        assert_svg(&dir.path().join(format!("{name}.svg")), word);
        assert!(out.rendered.iter().any(|r| r.name == name && !r.what.is_empty()));
    }
    // The run label from the report is in the titles.
    assert_svg(&dir.path().join("fig6_weights.svg"), "seed 1, tuned");
}

#[test]
fn a_drawing_that_fails_leaves_the_figure_that_was_there() {
    let dir = tempfile::tempdir().expect("tempdir");
    let only = vec!["fig7_weight_distribution".to_string()];
    let opts = Options { formats: vec![Format::Png, Format::Svg], ..Options::default() };
    render_report(&fixture(), dir.path(), &opts, Some(&only)).expect("renders");
    let (png, svg) = (dir.path().join("fig7_weight_distribution.png"), dir.path().join("fig7_weight_distribution.svg"));
    let before = (std::fs::read(&png).expect("png"), std::fs::read(&svg).expect("svg"));
    // Bin edges that do not go up: refused while drawing, after the canvas was made.
    let mut bad = fixture();
    let edges = bad["weight_histogram"]["edges_mv"].as_array_mut().expect("edges");
    edges[3] = edges[2].clone();
    let Err(e) = render_report(&bad, dir.path(), &opts, Some(&only)) else { panic!("refused") };
    assert!(format!("{e:#}").contains("not increasing"), "{e:#}");
    assert_eq!((std::fs::read(&png).expect("png"), std::fs::read(&svg).expect("svg")), before, "figure replaced");
    let left: Vec<_> = std::fs::read_dir(dir.path()).expect("dir").flatten().map(|e| e.file_name()).collect();
    assert_eq!(left.len(), 2, "no temporary file left: {left:?}");
}

#[test]
fn default_size_is_1200_by_800_and_only_renders_the_named_figures() {
    let dir = tempfile::tempdir().expect("tempdir");
    let only = vec!["fig7_weight_distribution".to_string()];
    let opts = Options { formats: vec![Format::Png], ..Options::default() };
    let out = render_report(&fixture(), dir.path(), &opts, Some(&only)).expect("renders");
    assert_eq!(out.rendered.len(), 1);
    assert_png(&dir.path().join("fig7_weight_distribution.png"), 1200, 800);
    assert!(!dir.path().join("fig6_weights.png").exists());
    assert!(!dir.path().join("fig7_weight_distribution.svg").exists());
}

#[test]
fn a_report_without_series_is_refused_for_fig6_naming_the_field() {
    let mut report = fixture();
    report.as_object_mut().expect("object").remove("series");
    let dir = tempfile::tempdir().expect("tempdir");
    let only = vec!["fig6_weights".to_string()];
    let err = render_report(&report, dir.path(), &Options::default(), Some(&only)).expect_err("refused");
    let msg = format!("{err:#}");
    assert!(msg.contains("fig6_weights needs series.pathways"), "{msg}");
    assert!(msg.contains("before the series were added"), "{msg}");

    // Samples present but without weights: the per-sample field is named.
    let mut report = fixture();
    for s in report["series"]["samples"].as_array_mut().expect("samples") {
        s.as_object_mut().expect("sample").remove("weights_mv");
    }
    let err = render_report(&report, dir.path(), &Options::default(), Some(&only)).expect_err("refused");
    assert!(format!("{err:#}").contains("series.samples[].weights_mv"), "{err:#}");
}

#[test]
fn without_only_the_drawable_figures_render_and_the_others_are_listed_as_skipped() {
    let mut report = fixture();
    report.as_object_mut().expect("object").remove("series");
    report.as_object_mut().expect("object").remove("pipeline");
    let dir = tempfile::tempdir().expect("tempdir");
    let opts = Options { formats: vec![Format::Png], ..Options::default() };
    let out = render_report(&report, dir.path(), &opts, None).expect("renders the rest");
    let skipped: Vec<&str> = out.skipped.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(skipped, ["fig6_weights", "fig8b_rates", "learning_curve", "latency"]);
    assert!(out.skipped[0].why.contains("series."), "{:?}", out.skipped[0]);
    assert!(out.skipped[3].why.contains("pipeline.hops"), "{:?}", out.skipped[3]);
    let names: Vec<&str> = out.rendered.iter().map(|r| r.name.as_str()).collect();
    assert_eq!(names, ["fig7_weight_distribution", "fig9_stdp", "catch_times"]);
    for n in names {
        assert_png(&dir.path().join(format!("{n}.png")), 1200, 800);
    }
    assert!(!dir.path().join("fig6_weights.png").exists());
}

#[test]
fn a_report_with_no_figure_data_is_an_error() {
    let report = serde_json::json!({ "seed": 3 });
    let dir = tempfile::tempdir().expect("tempdir");
    let err = render_report(&report, dir.path(), &Options::default(), None).expect_err("nothing to draw");
    assert!(format!("{err:#}").contains("no figure"), "{err:#}");
}

#[test]
fn an_unknown_figure_name_lists_the_valid_names() {
    let dir = tempfile::tempdir().expect("tempdir");
    let only = vec!["fig6_weights".to_string(), "fig11".to_string()];
    let err = render_report(&fixture(), dir.path(), &Options::default(), Some(&only)).expect_err("unknown");
    let msg = format!("{err:#}");
    assert!(msg.contains("\"fig11\""), "{msg}");
    for name in REPORT_FIGURES {
        assert!(msg.contains(name), "{msg} lacks {name}");
    }
    // Nothing was drawn before the name was checked.
    assert!(!dir.path().join("fig6_weights.png").exists());
}
