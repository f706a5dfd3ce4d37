//! Helpers of the figure tests: the fixture report and PNG/SVG checks.

#![allow(dead_code)]

use std::path::Path;

/// The trimmed seed-1 report (see `data/README.md`).
pub fn fixture() -> serde_json::Value {
    let text =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/report-seed1-trimmed.json"))
            .expect("fixture readable");
    serde_json::from_str(&text).expect("fixture is JSON")
}

/// Decodes a PNG: `(width, height, fraction of pixels that differ from the top-left pixel)`.
pub fn png_stats(path: &Path) -> (u32, u32, f64) {
    let file = std::fs::File::open(path).expect("png exists");
    let mut decoder = png::Decoder::new(std::io::BufReader::new(file));
    decoder.set_transformations(png::Transformations::EXPAND);
    let mut reader = decoder.read_info().expect("png header");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("png frame");
    let channels = info.color_type.samples();
    let pixels: Vec<&[u8]> = buf[..info.buffer_size()].chunks(channels).collect();
    let background = pixels[0];
    let differ = pixels.iter().filter(|p| **p != background).count();
    (info.width, info.height, differ as f64 / pixels.len() as f64)
}

/// Asserts a PNG of exactly `w`×`h` with at least 1 % of its pixels off the background.
pub fn assert_png(path: &Path, w: u32, h: u32) {
    let (pw, ph, ink) = png_stats(path);
    assert_eq!((pw, ph), (w, h), "{} has the wrong size", path.display());
    assert!(ink > 0.01, "{} is nearly blank: {:.2} % ink", path.display(), ink * 100.0);
    assert!(ink < 0.95, "{} is nearly one colour: {:.2} % ink", path.display(), ink * 100.0);
}

/// Asserts an SVG document that holds `text`.
pub fn assert_svg(path: &Path, text: &str) {
    let svg = std::fs::read_to_string(path).expect("svg exists");
    assert!(svg.trim_start().starts_with("<svg"), "{} does not start with <svg", path.display());
    assert!(svg.trim_end().ends_with("</svg>"), "{} does not end with </svg>", path.display());
    assert!(svg.contains(text), "{} does not contain {text:?}", path.display());
}

/// Decodes a PNG to `(width, height, RGB of every pixel, row by row)`.
pub fn png_rgb(path: &Path) -> (u32, u32, Vec<[u8; 3]>) {
    let file = std::fs::File::open(path).expect("png exists");
    let mut decoder = png::Decoder::new(std::io::BufReader::new(file));
    decoder.set_transformations(png::Transformations::EXPAND);
    let mut reader = decoder.read_info().expect("png header");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("png frame");
    let channels = info.color_type.samples();
    let pixels = buf[..info.buffer_size()].chunks(channels).map(|p| [p[0], p[1], p[2]]).collect();
    (info.width, info.height, pixels)
}

/// The pixels of rows `rows` that are coloured (not white, grey or black: the titles and axes
/// are drawn in black, the data in the palette's colours), as `(x, y)`.
pub fn coloured_pixels(path: &Path, rows: std::ops::Range<u32>) -> Vec<(u32, u32)> {
    let (w, _, pixels) = png_rgb(path);
    let mut out = Vec::new();
    for y in rows {
        for x in 0..w {
            let [r, g, b] = pixels[(y * w + x) as usize];
            if r.max(g).max(b) - r.min(g).min(b) > 60 {
                out.push((x, y));
            }
        }
    }
    out
}
