//! The TCT experiment in one process, and the report the pipeline's results make.
//!
//! The five stage libraries wired directly (no iceoryx2, no zenoh: this crate depends on neither),
//! so `tct experiment`, the benches and the launcher's reports share one definition of the
//! experiment.
//!
//! # Layout
//! - [`config`]: the experiment's configuration, its named regimes, its TOML form.
//! - [`closed_loop`]: world → sensor-ingest → brain → motor-command → world, dopamine on catches.
//! - [`training`], [`evaluation`], [`experiment`]: the experiment of `tct experiment`.
//! - [`trace`]: what a recording of the experiment takes from each cycle (`--record`).
//! - [`report`]: the result table beside the paper's figures.
//! - [`stats`]: mean, standard deviation, the paired t-test.
//! - [`summary`]: `tct summary`, many runs in one table.
//! - [`pipeline_result`]: the experiment's report from the processes' results of a pipeline run:
//!   one host's (`tct launch`), or every host's of a graph across hosts (`tct merge-hosts`).

pub mod closed_loop;
pub mod config;
pub mod evaluation;
pub mod experiment;
pub mod pipeline_result;
pub mod report;
pub mod stats;
pub mod summary;
pub mod trace;
pub mod training;
