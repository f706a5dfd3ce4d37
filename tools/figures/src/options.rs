//! What to draw into: file formats, image size, the run label in titles; what was written.

use std::path::PathBuf;

/// An output file format. Every figure is written as `DIR/<name>.png` and/or `DIR/<name>.svg`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Format {
    /// An RGB PNG bitmap.
    Png,
    /// A standalone SVG document (text as `<text>` elements in font-family sans-serif).
    Svg,
}

impl Format {
    /// The file extension, without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Png => "png",
            Format::Svg => "svg",
        }
    }
}

/// How to render: size in pixels, formats, and an optional label appended to every title.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// Image width, px (default 1200). Text scales with `min(width/1200, height/800)`.
    pub width: u32,
    /// Image height, px (default 800).
    pub height: u32,
    /// The formats to write (default PNG and SVG).
    pub formats: Vec<Format>,
    /// Appended to each title after " · ", e.g. "seed 1"; [`crate::render_report`] fills it
    /// from the report when it is `None`.
    pub label: Option<String>,
}

impl Default for Options {
    fn default() -> Self {
        Options { width: 1200, height: 800, formats: vec![Format::Png, Format::Svg], label: None }
    }
}

/// One file written.
#[derive(Debug, Clone, PartialEq)]
pub struct Rendered {
    /// The figure's name (the file stem), e.g. `fig6_weights`.
    pub name: String,
    /// The file written.
    pub path: PathBuf,
    /// One line saying what the figure shows.
    pub what: String,
}
