//! Benchmarks of the TCT pipeline (see `benches/`): one brain cycle in the closed loop of
//! `tct_experiment`, the one-process experiment, without the `tct` command line.
