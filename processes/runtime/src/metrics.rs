//! HDR latency histograms, one per [`Metric`], in ns.

use hdrhistogram::Histogram;
use serde::Serialize;
use std::collections::BTreeMap;
use tct_interfaces::msg::{Metric, MetricStats};

/// Largest value a histogram holds, ns (60 s); larger values are clamped to it.
pub const MAX_NS: u64 = 60_000_000_000;

/// The histograms of one process.
#[derive(Debug, Clone, Default)]
pub struct Metrics {
    hist: BTreeMap<Metric, Histogram<u64>>,
}

/// Percentiles of one histogram in µs, for reports.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct Percentiles {
    /// Values recorded.
    pub count: u64,
    /// Median, µs.
    pub p50_us: f64,
    /// 90th percentile, µs.
    pub p90_us: f64,
    /// 99th percentile, µs.
    pub p99_us: f64,
    /// 99.9th percentile, µs.
    pub p999_us: f64,
    /// Largest, µs.
    pub max_us: f64,
    /// Mean, µs.
    pub mean_us: f64,
}

impl Metrics {
    /// Records `ns` under `metric`.
    pub fn record(&mut self, metric: Metric, ns: u64) {
        let h = self.hist.entry(metric).or_insert_with(|| {
            // Three significant digits from 1 ns to 60 s: the bounds are valid constants.
            Histogram::new_with_bounds(1, MAX_NS, 3).unwrap_or_else(|_| unreachable!())
        });
        h.saturating_record(ns.clamp(1, MAX_NS));
    }

    /// Records the time from `from_ns` to `to_ns` (0 when the clock went backwards).
    pub fn record_span(&mut self, metric: Metric, from_ns: u64, to_ns: u64) {
        self.record(metric, to_ns.saturating_sub(from_ns));
    }

    /// Adds every histogram of `other` to this one.
    pub fn absorb(&mut self, other: &Metrics) {
        for (m, h) in &other.hist {
            match self.hist.get_mut(m) {
                Some(mine) => {
                    let _ = mine.add(h);
                }
                None => {
                    self.hist.insert(*m, h.clone());
                }
            }
        }
    }

    /// The histogram of `metric`, if anything was recorded.
    pub fn get(&self, metric: Metric) -> Option<&Histogram<u64>> {
        self.hist.get(&metric)
    }

    /// Percentiles of every recorded metric.
    pub fn percentiles(&self) -> BTreeMap<&'static str, Percentiles> {
        self.hist.iter().map(|(m, h)| (m.name(), percentiles(h))).collect()
    }

    /// The fixed-size form for the stats message (up to six metrics).
    pub fn stats(&self) -> [MetricStats; 6] {
        let mut out = [MetricStats { metric: u8::MAX, ..MetricStats::default() }; 6];
        for (slot, (m, h)) in out.iter_mut().zip(self.hist.iter()) {
            *slot = MetricStats {
                count: h.len(),
                p50_ns: h.value_at_quantile(0.5),
                p90_ns: h.value_at_quantile(0.9),
                p99_ns: h.value_at_quantile(0.99),
                p999_ns: h.value_at_quantile(0.999),
                max_ns: h.max(),
                metric: *m as u8,
                reserved: [0; 7],
            };
        }
        out
    }
}

/// Percentiles of a histogram in µs.
pub fn percentiles(h: &Histogram<u64>) -> Percentiles {
    let us = |ns: u64| ns as f64 / 1000.0;
    Percentiles {
        count: h.len(),
        p50_us: us(h.value_at_quantile(0.5)),
        p90_us: us(h.value_at_quantile(0.9)),
        p99_us: us(h.value_at_quantile(0.99)),
        p999_us: us(h.value_at_quantile(0.999)),
        max_us: us(h.max()),
        mean_us: h.mean() / 1000.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_follow_the_recorded_values() {
        let mut m = Metrics::default();
        for v in 1..=1000u64 {
            m.record(Metric::EndToEnd, v * 1000);
        }
        m.record_span(Metric::CyclePeriod, 10, 5);
        let p = m.percentiles();
        let e = p["end-to-end"];
        assert_eq!(e.count, 1000);
        assert!((e.p50_us - 500.0).abs() < 1.0, "{e:?}");
        assert!((e.p999_us - 999.0).abs() < 1.5, "{e:?}");
        assert!((e.max_us - 1000.0).abs() < 1.0, "{e:?}");
        assert_eq!(p["cycle-period"].count, 1);
        let s = m.stats();
        assert_eq!(s.iter().filter(|x| x.metric != u8::MAX).count(), 2);
    }
}
