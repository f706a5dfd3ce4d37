//! What a launch leaves and the next one removes: the iceoryx2 resources of a prefix's dead
//! processes, and the temporary run directories of launchers that died.

use anyhow::Result;
use std::path::{Path, PathBuf};
use tct_runtime::{ipc, prefix_files};

/// What [`clean_prefix`] removed.
#[derive(Debug, Clone, Default)]
pub struct Cleaned {
    /// Dead nodes iceoryx2 cleaned.
    pub nodes: usize,
    /// Files removed by name once no node of the prefix was alive.
    pub files: usize,
    /// Dead nodes iceoryx2 could not clean, with its reason (their files were removed by name
    /// when no node of the prefix was alive).
    pub uncleanable: Vec<String>,
}

impl Cleaned {
    /// Whether anything was there to clean.
    pub fn any(&self) -> bool {
        self.nodes > 0 || self.files > 0 || !self.uncleanable.is_empty()
    }
}

impl std::fmt::Display for Cleaned {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} dead node(s) cleaned by iceoryx2, {} leftover file(s) removed", self.nodes, self.files)?;
        if !self.uncleanable.is_empty() {
            write!(f, " (iceoryx2 could not clean {})", self.uncleanable.join(", "))?;
        }
        Ok(())
    }
}

/// Removes what iceoryx2 leaves under `prefix`, and only `prefix`'s
/// ([`tct_runtime::prefix_files`]): the resources of dead nodes, through iceoryx2; then, once no
/// node of the prefix is alive, every file of the prefix that is still there. Those are the
/// prefix's node counter in `/dev/shm`, which iceoryx2 keeps for good, and what a process killed
/// while it created its node or a service leaves half-made: iceoryx2 can neither clean those
/// (`ResourcesAlreadyCleanedUp`, `InternalError`) nor open the service again
/// (`HangsInCreation`), so before they made every later launch under the prefix fail.
pub fn clean_prefix(prefix: &str) -> Result<Cleaned> {
    prefix_files::check_prefix(prefix)?;
    let dead = ipc::clean_dead_nodes(prefix)?;
    let mut cleaned = Cleaned { nodes: dead.cleaned, files: 0, uncleanable: dead.failed };
    if ipc::alive_nodes(prefix)?.is_empty() {
        cleaned.files = prefix_files::remove_all(prefix)?;
    }
    Ok(cleaned)
}

/// The temporary run directory of the launcher with process id `pid` under `prefix`.
pub fn temp_run_dir(pid: u32, prefix: &str) -> PathBuf {
    std::env::temp_dir().join(format!("{RUN_DIR_PREFIX}{pid}-{prefix}"))
}

/// How the temporary run directories start (`tct-run-<pid>-<prefix>`).
const RUN_DIR_PREFIX: &str = "tct-run-";

/// Removes the temporary run directories that launchers under `prefix` left when they died
/// without removing theirs (a launcher killed by SIGKILL cannot); returns what it removed. Only
/// this prefix's: another prefix is another graph, whose own next launch cleans up after it (and
/// a graph running under it may be between checks). A directory whose launcher's process id is
/// in use is left alone, even when the id was reused by another process: that costs a
/// directory, while removing a live launcher's would break its run.
pub fn remove_dead_run_dirs(prefix: &str) -> Vec<PathBuf> {
    let mut removed = Vec::new();
    let Ok(entries) = std::fs::read_dir(std::env::temp_dir()) else { return removed };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some((pid, rest)) = name.strip_prefix(RUN_DIR_PREFIX).and_then(|r| r.split_once('-')) else { continue };
        if rest != prefix {
            continue;
        }
        let Ok(pid) = pid.parse::<u32>() else { continue };
        if pid == std::process::id()
            || Path::new(&format!("/proc/{pid}")).exists()
            || !e.file_type().is_ok_and(|t| t.is_dir())
        {
            continue;
        }
        match std::fs::remove_dir_all(e.path()) {
            Ok(()) => removed.push(e.path()),
            Err(err) => eprintln!("warning: could not remove {} of a launcher that died: {err}", e.path().display()),
        }
    }
    removed
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A dead launcher's run directory is removed by the next launch under its prefix only;
    /// a live launcher's never.
    #[test]
    fn only_this_prefixs_dead_run_dirs_are_removed() {
        // Above any pid_max Linux allows (4 194 304), so never a live process.
        let dead = 4_194_305 + std::process::id();
        let tag = format!("unit{}_", std::process::id());
        let mine = temp_run_dir(dead, &tag);
        let longer = temp_run_dir(dead, &format!("{tag}x_"));
        let live = temp_run_dir(1, &tag);
        for d in [&mine, &longer, &live] {
            std::fs::create_dir_all(d).expect("creating a run directory");
        }
        let removed = remove_dead_run_dirs(&tag);
        let left = [longer.is_dir(), live.is_dir(), mine.exists()];
        for d in [&mine, &longer, &live] {
            let _ = std::fs::remove_dir_all(d);
        }
        assert_eq!(removed, vec![mine]);
        assert_eq!(left, [true, true, false]);
    }
}
