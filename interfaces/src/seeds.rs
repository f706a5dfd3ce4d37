//! Seeds: every random draw in the system descends from one experiment seed through named
//! streams, so each process can own its generators and still reproduce the one-process run.

/// Derives independent generator seeds from one seed (SplitMix64 over `seed ^ stream`).
pub fn stream_seed(seed: u64, stream: u64) -> u64 {
    let mut z = seed ^ stream.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Generator streams of the experiment (the brain's own are private to the brain).
pub mod streams {
    /// The training world's placements.
    pub const WORLD: u64 = 101;
    /// Sensor-ingest's Poisson draws.
    pub const SENSOR: u64 = 102;
    /// Evaluation start positions.
    pub const EVAL_PLACEMENTS: u64 = 103;
    /// Evaluation trial seeds.
    pub const EVAL_TRIALS: u64 = 104;
    /// The direction control's shuffle.
    pub const CONTROL: u64 = 105;
}
