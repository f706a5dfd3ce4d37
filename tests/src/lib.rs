//! Helpers for the integration tests: find and run the workspace's real binaries.
//!
//! The binaries are the ones cargo built next to the test executables (`target/<profile>/`), so
//! the tests exercise exactly what a user runs.

#![warn(missing_docs)]

use std::path::PathBuf;
use std::process::{Command, Output};

/// Path of the workspace binary `name` in the same target directory as this test.
pub fn bin(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    // target/<profile>/deps/<test> -> target/<profile>/<name>
    let dir = exe.parent().and_then(|d| d.parent()).expect("target dir");
    let path = dir.join(name);
    assert!(
        path.exists(),
        "{} not built: run the tests through the README's test command, which builds every binary first",
        path.display()
    );
    path
}

/// Runs `tct` with `args`, returning its output.
pub fn tct(args: &[&str]) -> Output {
    Command::new(bin("tct")).args(args).output().expect("spawn tct")
}

/// Standard error as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Standard output as text.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}
