//! The paper's figures (Figs. 6-10) and the project's own (learning curve, catch times, pipeline
//! latency, the seeds' summary), drawn as PNG and/or SVG from a run's JSON report or from plain
//! data traces.
//!
//! Pure Rust: plotters with its bitmap and SVG backends and a vendored DejaVu Sans registered
//! through ab_glyph (no fontconfig or freetype). The only I/O is writing the output files.
//!
//! # Layout
//! - [`options`]: [`Format`], [`Options`] (size, formats, run label) and [`Rendered`].
//! - [`figure`]: [`Figure`], every figure as plain data, and [`render`], which draws one.
//! - [`report`]: the figures a report holds ([`from_report`]) and [`render_report`].
//! - [`bootstrap`]: [`reduction_ci`], the paired-bootstrap CI of the catch-time reduction.
//! - [`plots`]: one file per figure, each with its data struct and its drawing code.
//! - `theme` and `font` (private): text sizes, colours, the legend panel, the embedded font.

#![warn(missing_docs)]

pub mod bootstrap;
pub mod figure;
mod font;
pub mod options;
pub mod plots;
pub mod report;
mod theme;

pub use bootstrap::reduction_ci;
pub use figure::{Figure, render};
pub use options::{Format, Options, Rendered};
pub use plots::catch_times::{CatchGroup, CatchTimes};
pub use plots::latency::{Latency, LatencyPoints};
pub use plots::learning_curve::LearningCurve;
pub use plots::population::PopulationActivity;
pub use plots::raster::Raster;
pub use plots::rates::RateSeries;
pub use plots::sensors::{SensorTrace, SensorTraces};
pub use plots::stdp::StdpModel;
pub use plots::summary::{SeedRow, Summary};
pub use plots::weight_distribution::WeightHistogram;
pub use plots::weights::WeightSeries;
pub use report::{REPORT_FIGURES, ReportFigures, ReportRendering, Skipped, from_report, render_report};
