//! Errors of the brain library.

use thiserror::Error;

/// Everything that can go wrong building, loading or configuring a brain.
#[derive(Debug, Error)]
pub enum BrainError {
    /// The network description is malformed or inconsistent.
    #[error("network description: {0}")]
    Network(String),
    /// A configuration value is out of its valid range.
    #[error("brain configuration: {0}")]
    Config(String),
    /// A saved brain file could not be read.
    #[error("brain file {path}: {problem}")]
    File {
        /// The file.
        path: String,
        /// What is wrong with it.
        problem: BrainFileProblem,
    },
}

/// What is wrong with a saved brain file.
#[derive(Debug, Error, PartialEq, Eq)]
pub enum BrainFileProblem {
    /// Could not be opened, read or written.
    #[error("I/O error: {0}")]
    Io(String),
    /// Not a brain file at all.
    #[error("not a TCT brain file (bad magic bytes)")]
    BadMagic,
    /// Written by an incompatible version of the format.
    #[error("format version {found} is not supported (this build reads version {supported})")]
    UnsupportedVersion {
        /// Version in the file.
        found: u32,
        /// Version this build reads.
        supported: u32,
    },
    /// Shorter than its header says.
    #[error("truncated: {expected} bytes expected, {found} present")]
    Truncated {
        /// Bytes the header announces.
        expected: u64,
        /// Bytes present.
        found: u64,
    },
    /// The checksum does not match the content.
    #[error("checksum mismatch: the file is corrupted")]
    Checksum,
    /// Well-formed but not a brain this build can run.
    #[error("incompatible: {0}")]
    Incompatible(String),
}
