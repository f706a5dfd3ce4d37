//! The files iceoryx2 keeps for one prefix, matched exactly, so that the stale ones can be
//! removed once no node of the prefix is alive.
//!
//! # Layout (iceoryx2 0.10, default configuration)
//!
//! Every name starts with the prefix; what follows it is an id iceoryx2 made:
//!
//! | where                       | name after the prefix                                   |
//! |-----------------------------|---------------------------------------------------------|
//! | `/dev/shm`                  | `<hash>_<id>.data`, `<hash>_<id>.dynamic`, `<hash>_<id>.event_mgmt`, `<hash>_<id>_<id>.connection`, `<hash>_node.0_10_0.global_mgmt` |
//! | `/tmp/iceoryx2/services`    | `<hash>.service`                                        |
//! | `/tmp/iceoryx2`             | `<id>.event` (the event sockets)                        |
//! | `/tmp/iceoryx2/nodes`       | `<id>.node_monitor`, `<id>.node_monitor_context`, `<id>.node_monitor_owner_lock` |
//! | `/tmp/iceoryx2/nodes/<id>/` | `node.details`, `<id>.port_tag`, `<hash>.service_tag`   |
//!
//! `<hash>` is 40 hex digits, `<id>` a decimal number. A name is the prefix's only when what
//! follows the prefix has one of these shapes: either its first `_`-separated part, before any
//! `.`, is 40 hex digits, or everything before the first `.` is digits. That tells `tct_` from
//! `tct_bot2_` (or any longer prefix ending in `_` and made of letters, digits, `-` and `_`, as
//! [`check_prefix`] demands): under `tct_`, a `tct_bot2_` name continues with `bot2_`, which has
//! an `_` before its first `.` and is shorter than 40 characters. A plain `starts_with`, as
//! before, took the other graph's files for its own.

use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

/// Where POSIX shared memory lives on Linux.
const SHM_DIR: &str = "/dev/shm";
/// Hex digits of a service hash in a file name.
const HASH_LEN: usize = 40;

/// Checks that `prefix` can be told apart from every other prefix by its file names (see the
/// module docs): 1-32 letters, digits, `-` or `_`, ending in `_`.
pub fn check_prefix(prefix: &str) -> Result<()> {
    let chars_ok = prefix.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
    anyhow::ensure!(
        (1..=32).contains(&prefix.len()) && chars_ok && prefix.ends_with('_'),
        "iceoryx2 prefix {prefix:?}: 1-32 letters, digits, '-' or '_', ending in '_' (so that no prefix is the \
         start of another one's file names)"
    );
    Ok(())
}

/// Whether the file `name` is one of `prefix`'s (exactly, see the module docs).
pub fn belongs(prefix: &str, name: &str) -> bool {
    let Some(rest) = name.strip_prefix(prefix) else { return false };
    if rest == "node.details" {
        return true;
    }
    let head = rest.split('.').next().unwrap_or_default();
    let first = head.split('_').next().unwrap_or_default();
    let hash = first.len() == HASH_LEN && first.bytes().all(|b| b.is_ascii_hexdigit());
    let id = !head.is_empty() && head.bytes().all(|b| b.is_ascii_digit()) && rest.len() > head.len();
    hash || id
}

/// The directories iceoryx2 keeps `prefix`'s files in (the node directories come separately).
fn dirs(prefix: &str) -> Result<(Vec<PathBuf>, PathBuf)> {
    let cfg = crate::ipc::config(prefix)?;
    let nodes = PathBuf::from(cfg.global.node_dir().to_string());
    let root = PathBuf::from(cfg.global.root_path().to_string());
    let services = PathBuf::from(cfg.global.service_dir().to_string());
    Ok((vec![PathBuf::from(SHM_DIR), root, services, nodes.clone()], nodes))
}

fn remove(path: &Path, removed: &mut usize) -> Result<()> {
    match std::fs::remove_file(path) {
        Ok(()) => {
            *removed += 1;
            Ok(())
        }
        // Already gone (a process of the prefix removed it as it exited): what we wanted.
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(e).with_context(|| format!("removing {}", path.display())),
    }
}

/// Removes every file of `prefix` (see the module docs) and the node directories that hold only
/// its files; returns how many files it removed. Only for when no node of the prefix is alive:
/// then each of them is left over from a process that died, however far it had got.
pub fn remove_all(prefix: &str) -> Result<usize> {
    let (dirs, node_dir) = dirs(prefix)?;
    let mut removed = 0;
    for dir in dirs {
        let Ok(entries) = std::fs::read_dir(&dir) else { continue };
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if !e.file_type().is_ok_and(|t| t.is_dir()) && belongs(prefix, &name) {
                remove(&e.path(), &mut removed)?;
            }
        }
    }
    // A node's own directory is named by its id alone; it is the prefix's when every file in it
    // is. An empty one may be another prefix's node being created: left alone.
    let Ok(entries) = std::fs::read_dir(&node_dir) else { return Ok(removed) };
    for e in entries.flatten() {
        let is_node_dir = e.file_type().is_ok_and(|t| t.is_dir())
            && e.file_name().to_string_lossy().bytes().all(|b| b.is_ascii_digit());
        if !is_node_dir {
            continue;
        }
        let Ok(files) = std::fs::read_dir(e.path()) else { continue };
        let files: Vec<_> = files.flatten().collect();
        if !files.is_empty() && files.iter().all(|f| belongs(prefix, &f.file_name().to_string_lossy())) {
            for f in &files {
                remove(&f.path(), &mut removed)?;
            }
            match std::fs::remove_dir(e.path()) {
                Ok(()) => {}
                Err(err) if err.kind() == std::io::ErrorKind::NotFound => {}
                Err(err) => return Err(err).with_context(|| format!("removing {}", e.path().display())),
            }
        }
    }
    Ok(removed)
}

#[cfg(test)]
mod tests {
    use super::*;

    const HASH: &str = "9204dd183d1c4d8e1ff592a30766ffa6765aa8b5";

    #[test]
    fn a_prefix_owns_its_files_and_not_a_longer_prefixs() {
        for name in [
            format!("tct_{HASH}_node.0_10_0.global_mgmt"),
            format!("tct_{HASH}_237684724510956731525826085436.data"),
            format!("tct_{HASH}_1_2.connection"),
            format!("tct_{HASH}.service"),
            format!("tct_{HASH}.service_tag"),
            "tct_316912886987900906521195708988.event".into(),
            "tct_316912886987900906521195708988.node_monitor_owner_lock".into(),
            "tct_node.details".into(),
        ] {
            assert!(belongs("tct_", &name), "{name}");
            let other = name.replacen("tct_", "tct_bot2_", 1);
            assert!(!belongs("tct_", &other), "{other}");
            assert!(belongs("tct_bot2_", &other), "{other}");
            // Digits or hex right after the shorter prefix do not fool it either.
            for ext in ["12_", "beef_", "0123456789abcdef0123456789ab_"] {
                let other = name.replacen("tct_", &format!("tct_{ext}"), 1);
                assert!(!belongs("tct_", &other), "{other}");
            }
        }
        assert!(!belongs("tct_", "tct_"));
        assert!(!belongs("tct_", "tct_123"));
        assert!(!belongs("tct_", "other_123.event"));
    }

    #[test]
    fn prefixes_must_end_in_an_underscore() {
        assert!(check_prefix("tct_").is_ok());
        assert!(check_prefix("tt123hw_").is_ok());
        for bad in ["", "tct", "tct_1", "a/b_", "a.b_", &"x_".repeat(17)] {
            assert!(check_prefix(bad).is_err(), "{bad}");
        }
    }
}
