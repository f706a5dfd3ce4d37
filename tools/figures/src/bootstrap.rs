//! The 95 % confidence interval of the catch-time reduction `1 − mean(after)/mean(before)` by a
//! paired bootstrap: trials are resampled by index (trial `i` of both evaluations has the same
//! start placement), 10 000 times, with a fixed seed so the interval is reproducible.

/// Resamples behind [`reduction_ci`].
pub const RESAMPLES: usize = 10_000;

/// The bootstrap's fixed seed.
const SEED: u64 = 0x007c_7f16_5eed;

/// SplitMix64 (Steele, Lea & Flood 2014): enough for resampling indices, no dependency.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in `0..n` (Lemire's multiply-shift; the bias is below 2^-32 for our `n`).
    fn below(&mut self, n: usize) -> usize {
        (((self.next() >> 32) * n as u64) >> 32) as usize
    }
}

/// The reduction `1 − mean(after)/mean(before)`, NaN if `before` sums to 0 or is empty.
pub fn reduction(before: &[f64], after: &[f64]) -> f64 {
    let n = before.len().min(after.len());
    let b: f64 = before[..n].iter().sum();
    let a: f64 = after[..n].iter().sum();
    if n == 0 || b == 0.0 { f64::NAN } else { 1.0 - a / b }
}

/// `(low, high)`: the 2.5 % and 97.5 % percentiles of the reduction over [`RESAMPLES`] paired
/// bootstrap resamples (trial `i` of `before` goes with trial `i` of `after`; extra trials of
/// the longer slice are ignored). Deterministic. `(NaN, NaN)` with fewer than two pairs.
pub fn reduction_ci(before: &[f64], after: &[f64]) -> (f64, f64) {
    let n = before.len().min(after.len());
    if n < 2 {
        return (f64::NAN, f64::NAN);
    }
    let mut rng = SplitMix64(SEED);
    let mut stats = Vec::with_capacity(RESAMPLES);
    for _ in 0..RESAMPLES {
        let (mut b, mut a) = (0.0, 0.0);
        for _ in 0..n {
            let i = rng.below(n);
            b += before[i];
            a += after[i];
        }
        if b != 0.0 {
            stats.push(1.0 - a / b);
        }
    }
    if stats.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    stats.sort_by(f64::total_cmp);
    let at = |q: f64| stats[((q * (stats.len() - 1) as f64).round() as usize).min(stats.len() - 1)];
    (at(0.025), at(0.975))
}
