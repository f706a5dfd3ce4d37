//! `tct launch`: the five processes over iceoryx2, started from a graph file.
//!
//! - [`graph`]: the graph file and its checks.
//! - [`supervisor`]: starting, reaping and stopping the processes.
//! - [`timing`]: the latency and deadline report.
//! - [`launch`]: the whole run, from the graph to the report.

pub mod graph;
pub mod launch;
pub mod supervisor;
pub mod timing;
