//! A fixed-size lateness histogram: recording never allocates, so it can run inside a tick.
//!
//! Bins are 1 µs wide from 0 to [`LatenessHistogram::RANGE_NS`] (10 ms, 10 000 bins); anything
//! later goes to one overflow bin. The exact maximum, the sum and the count are kept beside the
//! bins. A percentile is reported as the upper edge of its bin (so it is never below the true
//! value and at most 1 µs above it); a percentile that falls in the overflow bin is reported as
//! the exact maximum.

use serde::{Deserialize, Serialize};

use super::clock::{NANOS_PER_S, Nanos};

/// Width of one bin, ns.
const BIN_NS: u64 = 1_000;
/// Number of 1 µs bins.
const BINS: usize = 10_000;

/// Lateness of the ticks of a loop (wake-up time − deadline), ns.
#[derive(Debug, Clone)]
pub struct LatenessHistogram {
    bins: Box<[u64]>,
    overflow: u64,
    count: u64,
    sum_ns: u128,
    max_ns: Nanos,
}

impl Default for LatenessHistogram {
    fn default() -> Self {
        Self::new()
    }
}

impl LatenessHistogram {
    /// Latenesses up to this many ns get their own 1 µs bin.
    pub const RANGE_NS: Nanos = BIN_NS * BINS as u64;

    /// An empty histogram (the only allocation: 10 000 counters, here).
    pub fn new() -> Self {
        Self {
            bins: vec![0; BINS].into_boxed_slice(),
            overflow: 0,
            count: 0,
            sum_ns: 0,
            max_ns: 0,
        }
    }

    /// Records one lateness. No allocation.
    pub fn record(&mut self, lateness_ns: Nanos) {
        let bin = (lateness_ns / BIN_NS) as usize;
        match self.bins.get_mut(bin) {
            Some(c) => *c += 1,
            None => self.overflow += 1,
        }
        self.count += 1;
        self.sum_ns += u128::from(lateness_ns);
        self.max_ns = self.max_ns.max(lateness_ns);
    }

    /// Number of recorded values.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// The largest recorded value, ns (0 when empty).
    pub fn max_ns(&self) -> Nanos {
        self.max_ns
    }

    /// The mean, ns (0 when empty).
    pub fn mean_ns(&self) -> f64 {
        if self.count == 0 {
            0.0
        } else {
            self.sum_ns as f64 / self.count as f64
        }
    }

    /// The `q`-quantile (0 < q ≤ 1), ns: the upper edge of the bin that holds the value of rank
    /// ⌈q·n⌉, capped at the maximum; 0 when empty.
    pub fn quantile_ns(&self, q: f64) -> Nanos {
        if self.count == 0 {
            return 0;
        }
        let rank = ((q.clamp(0.0, 1.0) * self.count as f64).ceil() as u64).max(1);
        let mut seen = 0;
        for (i, &c) in self.bins.iter().enumerate() {
            seen += c;
            if seen >= rank {
                return ((i as u64 + 1) * BIN_NS).min(self.max_ns);
            }
        }
        self.max_ns
    }

    /// The summary figures (seconds), for reports.
    pub fn summary(&self) -> LatencySummary {
        let s = |ns: Nanos| ns as f64 / NANOS_PER_S as f64;
        LatencySummary {
            count: self.count,
            mean_s: self.mean_ns() / NANOS_PER_S as f64,
            p50_s: s(self.quantile_ns(0.5)),
            p99_s: s(self.quantile_ns(0.99)),
            max_s: s(self.max_ns),
        }
    }

    /// Adds another histogram's counts to this one.
    pub fn merge(&mut self, other: &LatenessHistogram) {
        for (a, b) in self.bins.iter_mut().zip(other.bins.iter()) {
            *a += b;
        }
        self.overflow += other.overflow;
        self.count += other.count;
        self.sum_ns += other.sum_ns;
        self.max_ns = self.max_ns.max(other.max_ns);
    }
}

/// A latency distribution in a report: count, mean and percentiles (s).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct LatencySummary {
    /// Values recorded.
    pub count: u64,
    /// Mean (s).
    pub mean_s: f64,
    /// Median (s).
    pub p50_s: f64,
    /// 99th percentile (s).
    pub p99_s: f64,
    /// Largest (s).
    pub max_s: f64,
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn empty_histogram_reports_zeros() {
        let h = LatenessHistogram::new();
        assert_eq!(h.count(), 0);
        assert_eq!(h.quantile_ns(0.99), 0);
        assert_eq!(h.max_ns(), 0);
        assert_eq!(h.mean_ns(), 0.0);
        assert_eq!(h.summary(), LatencySummary::default());
    }

    #[test]
    fn the_summary_is_in_seconds() {
        let mut h = LatenessHistogram::new();
        for us in 1..=100u64 {
            h.record(us * 1_000 - 500);
        }
        let s = h.summary();
        assert_eq!(s.count, 100);
        assert_eq!(s.p50_s, 50e-6);
        assert_eq!(s.p99_s, 99e-6);
        assert_eq!(s.max_s, 99.5e-6);
    }

    #[test]
    fn quantiles_of_a_known_distribution() {
        let mut h = LatenessHistogram::new();
        // 1..=100 µs, one each: p50 = 50 µs, p99 = 99 µs, max 100 µs.
        for us in 1..=100u64 {
            h.record(us * 1_000 - 1);
        }
        assert_eq!(h.quantile_ns(0.5), 50_000);
        assert_eq!(h.quantile_ns(0.99), 99_000);
        assert_eq!(h.quantile_ns(1.0), 99_999);
        assert_eq!(h.max_ns(), 99_999);
    }

    #[test]
    fn overflow_reports_the_exact_maximum() {
        let mut h = LatenessHistogram::new();
        h.record(5_000);
        h.record(50_000_000);
        h.record(70_000_000);
        assert_eq!(h.quantile_ns(0.99), 70_000_000);
        assert_eq!(h.quantile_ns(0.3), 6_000);
    }

    proptest! {
        #[test]
        fn quantile_brackets_the_sorted_value(values in proptest::collection::vec(0u64..20_000_000, 1..300), q in 0.01f64..1.0) {
            let mut h = LatenessHistogram::new();
            for &v in &values { h.record(v); }
            let mut sorted = values.clone();
            sorted.sort_unstable();
            let rank = ((q * values.len() as f64).ceil() as usize).max(1);
            let exact = sorted[rank - 1];
            let got = h.quantile_ns(q);
            prop_assert!(got >= exact, "{got} < exact {exact}");
            if exact < LatenessHistogram::RANGE_NS {
                prop_assert!(got <= exact + BIN_NS, "{got} > exact {exact} + 1 µs");
            } else {
                prop_assert_eq!(got, *sorted.last().unwrap());
            }
            prop_assert_eq!(h.max_ns(), *sorted.last().unwrap());
        }
    }
}
