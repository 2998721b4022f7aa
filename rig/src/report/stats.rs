//! Descriptive statistics used by the summaries: levels ([`Stats`]) and errors ([`ErrorStats`]).
//!
//! Standard deviations are population standard deviations (divide by n), as the summaries describe
//! the whole recorded window, not a sample drawn from it. Both kinds can be pooled over several runs
//! exactly (n-weighted means of the first and second moments), which is how a campaign's
//! per-profile figures are built.

use serde::{Deserialize, Serialize};

/// Mean, standard deviation and extremes of a signal's level (e.g. tension in N).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Stats {
    /// Number of values.
    pub n: usize,
    /// Mean.
    pub mean: f64,
    /// Population standard deviation.
    pub sd: f64,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
}

impl Stats {
    /// The statistics of `values`; `None` when there are none.
    pub fn of(values: impl IntoIterator<Item = f64>) -> Option<Stats> {
        let mut acc = Moments::default();
        for v in values {
            acc.push(v);
        }
        acc.stats()
    }

    /// Peak-to-peak: `max − min`.
    pub fn peak_to_peak(&self) -> f64 {
        self.max - self.min
    }

    /// The statistics of the union of the samples behind `parts` (exact pooling of the moments).
    pub fn pool<'a>(parts: impl IntoIterator<Item = &'a Stats>) -> Option<Stats> {
        let (mut n, mut sum, mut sum_sq) = (0usize, 0.0, 0.0);
        let (mut min, mut max) = (f64::INFINITY, f64::NEG_INFINITY);
        for s in parts {
            n += s.n;
            sum += s.mean * s.n as f64;
            sum_sq += (s.sd * s.sd + s.mean * s.mean) * s.n as f64;
            min = min.min(s.min);
            max = max.max(s.max);
        }
        (n > 0).then(|| {
            let mean = sum / n as f64;
            Stats {
                n,
                mean,
                sd: (sum_sq / n as f64 - mean * mean).max(0.0).sqrt(),
                min,
                max,
            }
        })
    }
}

/// Statistics of an error signal e (e.g. measured − model, in the signal's unit).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ErrorStats {
    /// Number of values.
    pub n: usize,
    /// Mean of e (signed: the bias).
    pub mean: f64,
    /// Population standard deviation of e.
    pub sd: f64,
    /// Mean of |e|.
    pub mean_abs: f64,
    /// Root mean square of e.
    pub rmse: f64,
    /// Largest |e|.
    pub max_abs: f64,
}

impl ErrorStats {
    /// The statistics of the errors `values`; `None` when there are none.
    pub fn of(values: impl IntoIterator<Item = f64>) -> Option<ErrorStats> {
        let mut acc = Moments::default();
        for v in values {
            acc.push(v);
        }
        acc.errors()
    }

    /// The statistics of the union of the errors behind `parts` (exact pooling).
    pub fn pool<'a>(parts: impl IntoIterator<Item = &'a ErrorStats>) -> Option<ErrorStats> {
        let (mut n, mut sum, mut sum_abs, mut sum_sq, mut max_abs) =
            (0usize, 0.0, 0.0, 0.0, 0.0f64);
        for e in parts {
            let w = e.n as f64;
            n += e.n;
            sum += e.mean * w;
            sum_abs += e.mean_abs * w;
            sum_sq += e.rmse * e.rmse * w;
            max_abs = max_abs.max(e.max_abs);
        }
        (n > 0).then(|| {
            let w = n as f64;
            let mean = sum / w;
            let mean_sq = sum_sq / w;
            ErrorStats {
                n,
                mean,
                sd: (mean_sq - mean * mean).max(0.0).sqrt(),
                mean_abs: sum_abs / w,
                rmse: mean_sq.sqrt(),
                max_abs,
            }
        })
    }
}

/// Running sums for [`Stats`] and [`ErrorStats`]. The variance uses Welford's update, which stays
/// accurate for signals with a large mean and a small spread (a tether length of 6 m ± 1 mm).
#[derive(Clone, Copy, Debug, Default)]
pub struct Moments {
    n: usize,
    mean: f64,
    m2: f64,
    sum_abs: f64,
    sum_sq: f64,
    min: f64,
    max: f64,
    max_abs: f64,
}

impl Moments {
    /// Adds one value.
    pub fn push(&mut self, v: f64) {
        if self.n == 0 {
            self.min = v;
            self.max = v;
        }
        self.n += 1;
        let delta = v - self.mean;
        self.mean += delta / self.n as f64;
        self.m2 += delta * (v - self.mean);
        self.sum_abs += v.abs();
        self.sum_sq += v * v;
        self.min = self.min.min(v);
        self.max = self.max.max(v);
        self.max_abs = self.max_abs.max(v.abs());
    }

    /// Level statistics, `None` when empty.
    pub fn stats(&self) -> Option<Stats> {
        (self.n > 0).then(|| Stats {
            n: self.n,
            mean: self.mean,
            sd: (self.m2 / self.n as f64).max(0.0).sqrt(),
            min: self.min,
            max: self.max,
        })
    }

    /// Error statistics, `None` when empty.
    pub fn errors(&self) -> Option<ErrorStats> {
        (self.n > 0).then(|| ErrorStats {
            n: self.n,
            mean: self.mean,
            sd: (self.m2 / self.n as f64).max(0.0).sqrt(),
            mean_abs: self.sum_abs / self.n as f64,
            rmse: (self.sum_sq / self.n as f64).sqrt(),
            max_abs: self.max_abs,
        })
    }
}

/// The nearest-rank percentile `p` (0 < p ≤ 1) of `sorted` (ascending): the smallest value with at
/// least a fraction p of the values at or below it. `None` when empty.
pub fn percentile_sorted(sorted: &[f64], p: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let rank = (p * sorted.len() as f64).ceil() as usize;
    Some(sorted[rank.clamp(1, sorted.len()) - 1])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn stats_by_hand() {
        // 1, 2, 3, 4: mean 2.5, population variance 1.25.
        let s = Stats::of([1.0, 2.0, 3.0, 4.0]).unwrap();
        assert_eq!(s.n, 4);
        assert!(close(s.mean, 2.5));
        assert!(close(s.sd, 1.25f64.sqrt()));
        assert!(close(s.peak_to_peak(), 3.0));
        assert!(Stats::of(std::iter::empty()).is_none());
    }

    #[test]
    fn errors_by_hand() {
        // -1, 3: mean 1, |e| mean 2, rms sqrt(5), sd 2.
        let e = ErrorStats::of([-1.0, 3.0]).unwrap();
        assert!(close(e.mean, 1.0));
        assert!(close(e.mean_abs, 2.0));
        assert!(close(e.rmse, 5f64.sqrt()));
        assert!(close(e.sd, 2.0));
        assert!(close(e.max_abs, 3.0));
    }

    #[test]
    fn pooling_equals_the_union() {
        let a = [1.0, 2.5, -3.0];
        let b = [4.0, 0.5];
        let all: Vec<f64> = a.iter().chain(b.iter()).copied().collect();
        let pooled = Stats::pool(&[Stats::of(a).unwrap(), Stats::of(b).unwrap()]).unwrap();
        let direct = Stats::of(all.iter().copied()).unwrap();
        assert!(close(pooled.mean, direct.mean) && close(pooled.sd, direct.sd));
        assert_eq!(
            (pooled.min, pooled.max, pooled.n),
            (direct.min, direct.max, direct.n)
        );
        let pe =
            ErrorStats::pool(&[ErrorStats::of(a).unwrap(), ErrorStats::of(b).unwrap()]).unwrap();
        let de = ErrorStats::of(all.iter().copied()).unwrap();
        assert!(close(pe.rmse, de.rmse) && close(pe.mean_abs, de.mean_abs));
        assert!(close(pe.sd, de.sd) && close(pe.mean, de.mean) && pe.max_abs == de.max_abs);
    }

    #[test]
    fn welford_keeps_small_spreads_on_large_means() {
        let s = Stats::of((0..1000).map(|i| 1e6 + if i % 2 == 0 { 1e-3 } else { -1e-3 })).unwrap();
        assert!((s.sd - 1e-3).abs() < 1e-9, "{}", s.sd);
    }

    #[test]
    fn nearest_rank_percentiles() {
        let v: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(percentile_sorted(&v, 0.5), Some(50.0));
        assert_eq!(percentile_sorted(&v, 0.99), Some(99.0));
        assert_eq!(percentile_sorted(&v, 1.0), Some(100.0));
        assert_eq!(percentile_sorted(&[7.0], 0.5), Some(7.0));
        assert_eq!(percentile_sorted(&[], 0.5), None);
    }
}
