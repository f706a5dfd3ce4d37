//! The embedded font: DejaVu Sans (Bitstream Vera license, `fonts/DejaVuSans-LICENSE.txt`),
//! registered once as plotters' "sans-serif" so no system font library is needed.

use anyhow::{Result, anyhow};
use plotters::style::{FontStyle, register_font};
use std::sync::OnceLock;

static DEJAVU_SANS: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");
static REGISTERED: OnceLock<bool> = OnceLock::new();

/// Registers the font (idempotent; every render calls it).
pub(crate) fn ensure_registered() -> Result<()> {
    let ok = *REGISTERED.get_or_init(|| register_font("sans-serif", FontStyle::Normal, DEJAVU_SANS).is_ok());
    if ok { Ok(()) } else { Err(anyhow!("the embedded DejaVu Sans font could not be parsed")) }
}
