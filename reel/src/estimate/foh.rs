//! The first-order-hold (FOH) baseline of Table 2: an estimate of Δz from the (de-rated, 4 Hz)
//! position samples alone, no accelerometers.
//!
//! Definition used here (causal, so that it can run beside the filter in real time): the linear
//! extrapolation through the last two accepted samples,
//!
//! ```text
//! ẑ(t) = z₁ + (z₁ − z₀)·(t − t₁)/(t₁ − t₀)      for t ≥ t₁ (t₀ < t₁ the two latest samples)
//! ```
//!
//! With a single sample the estimate is that sample (zero-order hold); before any sample there is
//! none. A sample whose time does not advance past the latest (`t ≤ t₁`) or that is not finite is
//! ignored (counted in [`FirstOrderHold::ignored`]). Asking for `t < t₁` returns the same line
//! evaluated there (interpolation back towards t₀), so the function is defined for every `t`.

/// The first-order-hold baseline; see the module docs.
#[derive(Debug, Clone, Default)]
pub struct FirstOrderHold {
    previous: Option<(f64, f64)>,
    latest: Option<(f64, f64)>,
    ignored: u64,
}

impl FirstOrderHold {
    /// An empty hold.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a sample `dz_m` taken at `t_s`.
    pub fn update(&mut self, t_s: f64, dz_m: f64) {
        if !t_s.is_finite() || !dz_m.is_finite() {
            self.ignored += 1;
            return;
        }
        if let Some((t1, _)) = self.latest
            && t_s <= t1
        {
            self.ignored += 1;
            return;
        }
        self.previous = self.latest;
        self.latest = Some((t_s, dz_m));
    }

    /// The estimate at `t_s` (None before the first sample).
    pub fn estimate(&self, t_s: f64) -> Option<f64> {
        let (t1, z1) = self.latest?;
        match self.previous {
            None => Some(z1),
            Some((t0, z0)) => Some(z1 + (z1 - z0) * (t_s - t1) / (t1 - t0)),
        }
    }

    /// Samples ignored (not finite, or not later than the latest).
    pub fn ignored(&self) -> u64 {
        self.ignored
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holds_then_extrapolates_linearly() {
        let mut h = FirstOrderHold::new();
        assert_eq!(h.estimate(0.0), None);
        h.update(0.0, 1.0);
        assert_eq!(h.estimate(0.1), Some(1.0));
        h.update(0.25, 1.5);
        assert!((h.estimate(0.375).unwrap() - 1.75).abs() < 1e-12);
        assert!((h.estimate(0.25).unwrap() - 1.5).abs() < 1e-12);
        h.update(0.25, 9.0);
        h.update(0.5, f64::NAN);
        assert_eq!(h.ignored(), 2);
        assert!((h.estimate(0.5).unwrap() - 2.0).abs() < 1e-12);
    }

    #[test]
    fn exact_on_a_ramp() {
        let mut h = FirstOrderHold::new();
        for k in 0..10 {
            let t = 0.25 * f64::from(k);
            h.update(t, 3.0 - 0.7 * t);
        }
        let t = 2.4;
        assert!((h.estimate(t).unwrap() - (3.0 - 0.7 * t)).abs() < 1e-12);
    }
}
