//! What the commands write: JSON files (checked before any work, written whole or not at all)
//! and the progress bar.

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Checks before any work that `path` can be written, so that a bad path fails at once, not
/// after hours of training: its directory exists and takes a new file (a probe file, created and
/// removed: this is what refuses /proc and read-only mounts), the path is not a directory, and
/// an existing file opens for writing. Nothing at `path` changes. `what` is the option it came
/// from, for the message.
pub fn check_writable(path: &Path, what: &str) -> Result<()> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if !dir.is_dir() {
        bail!("{what} {}: directory {} does not exist", path.display(), dir.display());
    }
    if path.is_dir() {
        bail!("{what} {} is a directory", path.display());
    }
    let probe = dir.join(format!(".tct-write-probe-{}", std::process::id()));
    match std::fs::File::create(&probe) {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
        }
        Err(e) => bail!("{what} {}: cannot write in {}: {e}", path.display(), dir.display()),
    }
    if path.exists() {
        std::fs::OpenOptions::new()
            .append(true)
            .open(path)
            .with_context(|| format!("{what} {}: cannot be written", path.display()))?;
    }
    Ok(())
}

/// Writes `path` with `write` through a temporary file beside it and a rename, so a reader sees
/// the old file or the whole new one, never half of one. A device or a pipe (`/dev/stdout`,
/// `/dev/null`) is written as it is, never replaced.
pub fn replace_file(path: &Path, write: impl Fn(&mut std::fs::File) -> Result<()>) -> Result<()> {
    if std::fs::metadata(path).is_ok_and(|m| !m.is_file()) {
        let mut f = std::fs::OpenOptions::new().write(true).open(path)?;
        return write(&mut f);
    }
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.tct-tmp-{}", std::process::id()));
    let result = (|| -> Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        write(&mut f)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)?;
        Ok(())
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Writes `value` as pretty JSON to `path` ([`replace_file`]); errors name the path.
pub fn write_json(path: &Path, value: &impl serde::Serialize) -> Result<()> {
    replace_file(path, |f| {
        serde_json::to_writer_pretty(&mut *f, value)?;
        writeln!(f)?;
        Ok(())
    })
    .with_context(|| format!("writing {}", path.display()))
}

/// A JSON file a command writes at the end, if it was asked for: checked when the command
/// starts ([`check_writable`]), written whole when it ends ([`write_json`]).
#[derive(Debug, Clone, Default)]
pub struct JsonOut(Option<PathBuf>);

impl JsonOut {
    /// The output `path` of the option `what`, checked.
    pub fn check(path: Option<PathBuf>, what: &str) -> Result<JsonOut> {
        if let Some(p) = &path {
            check_writable(p, what)?;
        }
        Ok(JsonOut(path))
    }

    /// Writes `value`, if an output was asked for.
    pub fn write(&self, value: &impl serde::Serialize) -> Result<()> {
        match &self.0 {
            Some(p) => write_json(p, value),
            None => Ok(()),
        }
    }
}

/// The progress bar of a training of `len_s` simulated seconds (`unit` names them), on stderr;
/// hidden when `quiet`.
pub fn progress_bar(quiet: bool, len_s: f64, unit: &str) -> ProgressBar {
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::with_draw_target(Some(len_s.round() as u64), ProgressDrawTarget::stderr())
    };
    bar.set_style(
        ProgressStyle::with_template(&format!("{{spinner}} {{prefix}} [{{bar:30}}] {{pos}}/{{len}} {unit}  {{msg}}"))
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.enable_steady_tick(Duration::from_millis(200));
    bar
}
