//! Benchmarks of the TCT pipeline: see `benches/`.
