//! What the commands write: JSON files (checked before any work, written whole or not at all)
//! and the progress bar.

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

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

/// Writes `args` to stdout; a stdout that is gone (a closed pipe) drops them (the crate's
/// `print!` and `println!`).
pub fn stdout(args: std::fmt::Arguments<'_>) {
    let _ = std::io::stdout().lock().write_fmt(args);
}

/// Writes `args` to stderr; a stderr that is gone drops them (the crate's `eprintln!`).
pub fn stderr(args: std::fmt::Arguments<'_>) {
    let _ = std::io::stderr().lock().write_fmt(args);
}

/// Refuses two outputs given the same path (`--json` and `--save-brain` both `out`, say: one
/// would overwrite the other at the end of the run), and an output that is one of the run's
/// `inputs` (`--json` the `--load-brain` file would destroy the brain). Each is an (option,
/// path) pair.
pub fn distinct_io(outputs: &[(&str, Option<&Path>)], inputs: &[(&str, Option<&Path>)]) -> Result<()> {
    distinct(outputs)?;
    let key = |p: &Path| std::fs::canonicalize(p).ok();
    for (wi, pi) in inputs.iter().filter_map(|(w, p)| p.map(|p| (*w, p))) {
        let Some(ki) = key(pi) else { continue };
        if let Some((wo, po)) =
            outputs.iter().filter_map(|(w, p)| p.map(|p| (*w, p))).find(|(_, po)| key(po).as_ref() == Some(&ki))
        {
            bail!("{wo} {} is the {wi} file {}: the run would overwrite its own input", po.display(), pi.display());
        }
    }
    Ok(())
}

/// Refuses two outputs given the same path (see [`distinct_io`]).
pub fn distinct(outputs: &[(&str, Option<&Path>)]) -> Result<()> {
    let key = |p: &Path| {
        // The file need not exist: its directory's real path and its name.
        let abs = std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
        match (abs.parent().and_then(|d| std::fs::canonicalize(d).ok()), abs.file_name()) {
            (Some(d), Some(n)) => d.join(n),
            _ => abs,
        }
    };
    let given: Vec<(&str, &Path, PathBuf)> = outputs.iter().filter_map(|(w, p)| p.map(|p| (*w, p, key(p)))).collect();
    for (i, (w1, p1, k1)) in given.iter().enumerate() {
        if let Some((w2, p2, _)) = given[i + 1..].iter().find(|(_, _, k2)| k2 == k1) {
            bail!("{w1} {} and {w2} {} are the same file: one would overwrite the other", p1.display(), p2.display());
        }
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

/// Copies `from` to `to` ([`replace_file`]: `to` is the old file or the whole copy); errors name
/// the paths.
pub fn copy_file(from: &Path, to: &Path) -> Result<()> {
    let bytes = std::fs::read(from).with_context(|| format!("reading {}", from.display()))?;
    replace_file(to, |f| Ok(f.write_all(&bytes)?)).with_context(|| format!("writing {}", to.display()))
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

/// How far a phase of a long command goes: its length and what it counts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Extent {
    /// So many simulated seconds.
    SimS(f64),
    /// So many evaluation trials.
    Trials(usize),
    /// So many catches (a training `--until-catches`).
    Catches(u64),
    /// Not known ahead (an evaluation in the graph, a run until stopped).
    Open,
}

impl Extent {
    fn unit(self) -> &'static str {
        match self {
            Extent::Trials(_) => "trials",
            Extent::Catches(_) => "catches",
            Extent::SimS(_) | Extent::Open => "s simulated",
        }
    }
}

/// Progress of a long command on stderr: a bar on a terminal; anywhere else (a file, a pipe,
/// `nohup`) a plain line when a phase starts and every `every` while it runs, with the same
/// figures; nothing with `quiet`.
#[derive(Debug)]
pub struct Progress {
    bar: ProgressBar,
    /// The plain lines' period (`None`: a terminal, or quiet).
    plain: Option<Duration>,
    started: Instant,
    phase: String,
    extent: Extent,
    phase_started: Instant,
    last_line: Instant,
    /// The phase's latest figures: said once more when it ends.
    last: Option<(f64, String)>,
    /// Said after the time left: what that time does not cover.
    left_note: String,
}

impl Progress {
    /// Progress on stderr: a bar when stderr is a terminal, otherwise plain lines every `every`.
    pub fn new(quiet: bool, every: Duration) -> Progress {
        let terminal = std::io::stderr().is_terminal();
        let bar = if quiet || !terminal {
            ProgressBar::hidden()
        } else {
            let b = ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr());
            b.enable_steady_tick(Duration::from_millis(200));
            b
        };
        let now = Instant::now();
        Progress {
            bar,
            plain: (!quiet && !terminal).then_some(every),
            started: now,
            phase: String::new(),
            extent: Extent::Open,
            phase_started: now,
            last_line: now,
            last: None,
            left_note: String::new(),
        }
    }

    /// What the time left of the plain lines does not cover (for example, work that follows
    /// what the bar counts), said after it: `"about 2m05s left{note}"`.
    pub fn left_note(&mut self, note: &str) {
        self.left_note = note.to_string();
    }

    /// A new phase starts: `name` says what it does (the bar's label, the lines' subject).
    pub fn phase(&mut self, name: &str, extent: Extent) {
        if name == self.phase && extent == self.extent {
            return;
        }
        self.end_phase();
        self.phase = name.to_string();
        self.extent = extent;
        self.phase_started = Instant::now();
        let unit = extent.unit();
        let template = match extent {
            Extent::SimS(_) | Extent::Trials(_) | Extent::Catches(_) => {
                format!("{{spinner}} {{prefix}} [{{bar:30}}] {{pos}}/{{len}} {unit}  {{msg}}")
            }
            Extent::Open => format!("{{spinner}} {{prefix}} {{pos}} {unit}  {{msg}}"),
        };
        self.bar.set_style(
            ProgressStyle::with_template(&template)
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        self.bar.set_length(match extent {
            Extent::SimS(s) => s.round() as u64,
            Extent::Trials(n) => n as u64,
            Extent::Catches(n) => n,
            Extent::Open => 0,
        });
        self.bar.set_position(0);
        self.bar.set_message("");
        self.bar.set_prefix(name.to_string());
        if self.plain.is_some() {
            eprintln!("[{}] {name}", clock(self.started.elapsed()));
            self.last_line = Instant::now();
        }
    }

    /// How far the phase is (`done`, in its unit) and what else to say (`what`: catches, speed).
    pub fn update(&mut self, done: f64, what: &str) {
        self.last = Some((done, what.to_string()));
        self.bar.set_position(done.max(0.0).round() as u64);
        self.bar.set_message(what.to_string());
        if let Some(every) = self.plain
            && self.last_line.elapsed() >= every
        {
            self.last_line = Instant::now();
            eprintln!("[{}] {}", clock(self.started.elapsed()), self.line(done, what));
        }
    }

    /// The plain line of `done` and `what`: phase, how far, what else, and the time left.
    fn line(&self, done: f64, what: &str) -> String {
        let unit = self.extent.unit();
        let total = match self.extent {
            Extent::SimS(s) => Some(s),
            Extent::Trials(n) => Some(n as f64),
            Extent::Catches(n) => Some(n as f64),
            Extent::Open => None,
        };
        let mut s = match total {
            Some(t) if t > 0.0 => format!("{}: {done:.0}/{t:.0} {unit} ({:.0} %)", self.phase, 100.0 * done / t),
            _ => format!("{}: {done:.0} {unit}", self.phase),
        };
        if !what.is_empty() {
            s.push_str(", ");
            s.push_str(what);
        }
        let spent = self.phase_started.elapsed().as_secs_f64();
        if let Some(t) = total
            && done > 0.0
            && t - done >= 1.0
            && let Ok(left) = Duration::try_from_secs_f64((t - done) * spent / done)
        {
            s.push_str(&format!(", about {} left{}", clock(left), self.left_note));
        }
        s
    }

    /// The plain lines: the ending phase's last figures, once more.
    fn end_phase(&mut self) {
        if let (Some(_), Some((done, what))) = (self.plain, self.last.take()) {
            eprintln!("[{}] {}; done", clock(self.started.elapsed()), self.line(done, &what));
        }
    }

    /// Something happened that cut the phase short (a crash): `message` on its own line (also
    /// when quiet), and the phase ends without its "done".
    pub fn interrupt(&mut self, message: &str) {
        self.last = None;
        self.print(message);
    }

    /// The phase was stopped (Ctrl-C): it ends without its "done", and its caller says why.
    pub fn cut_short(&mut self) {
        self.last = None;
    }

    /// `message` on its own line (unless quiet), above the bar: a result as it comes.
    pub fn say(&mut self, message: &str) {
        if self.plain.is_some() || !self.bar.is_hidden() {
            self.print(message);
        }
    }

    fn print(&self, message: &str) {
        self.bar.suspend(|| eprintln!("[{}] {message}", clock(self.started.elapsed())));
    }

    /// Ends the progress: clears the bar, or says the last phase's figures.
    pub fn finish(&mut self) {
        self.end_phase();
        self.bar.finish_and_clear();
    }
}

/// `d` as `1h02m03s`, `2m03s` or `3s`.
pub fn clock(d: Duration) -> String {
    let t = d.as_secs();
    let (h, m, s) = (t / 3600, t / 60 % 60, t % 60);
    if h > 0 {
        format!("{h}h{m:02}m{s:02}s")
    } else if m > 0 {
        format!("{m}m{s:02}s")
    } else {
        format!("{s}s")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outputs_are_distinct_from_each_other_and_from_the_inputs() {
        let dir = tempfile::tempdir().expect("tempdir");
        let (a, b, input) = (dir.path().join("a"), dir.path().join("b"), dir.path().join("in"));
        std::fs::write(&input, "x").expect("write");
        let o = |p: &Path| Some(p.to_path_buf());
        let (pa, pb, pi) = (o(&a), o(&b), o(&input));
        distinct_io(&[("--json", pa.as_deref()), ("--save-brain", pb.as_deref())], &[("--load-brain", pi.as_deref())])
            .expect("three files");
        let e = distinct(&[("--json", pa.as_deref()), ("--save-brain", Some(&dir.path().join(".").join("a")))])
            .expect_err("one file");
        assert!(e.to_string().contains("are the same file"), "{e}");
        let e = distinct_io(&[("--json", pi.as_deref())], &[("--load-brain", pi.as_deref())]).expect_err("input");
        assert!(e.to_string().contains("is the --load-brain file"), "{e}");
        // Nothing given, nothing refused.
        distinct_io(&[("--json", None), ("--record", None)], &[("--config", None)]).expect("none");
    }

    #[test]
    fn clock_reads_as_hours_minutes_seconds() {
        assert_eq!(clock(Duration::from_secs(7)), "7s");
        assert_eq!(clock(Duration::from_secs(127)), "2m07s");
        assert_eq!(clock(Duration::from_secs(3723)), "1h02m03s");
    }

    #[test]
    fn a_plain_line_names_the_phase_how_far_and_the_time_left() {
        let mut p = Progress::new(true, Duration::from_secs(1));
        p.phase("training", Extent::SimS(1000.0));
        p.phase_started = Instant::now() - Duration::from_secs(10);
        let l = p.line(250.0, "12 catches");
        assert!(l.starts_with("training: 250/1000 s simulated (25 %), 12 catches, about "), "{l}");
        // 250 s took 10 s: 750 more take about 30 s.
        assert!(l.ends_with(" left") && (l.contains("30s") || l.contains("29s") || l.contains("31s")), "{l}");
        p.phase("evaluating the trained brain", Extent::Open);
        assert_eq!(p.line(40.0, ""), "evaluating the trained brain: 40 s simulated");
        // What the time left leaves out is said after it.
        p.left_note(" of training");
        p.phase("training", Extent::SimS(1000.0));
        p.phase_started = Instant::now() - Duration::from_secs(10);
        assert!(p.line(500.0, "").ends_with(" left of training"), "{}", p.line(500.0, ""));
    }
}
