//! The Schmitt-trigger gain scheduler of the reference low-pass (sec. 2.2, Fig. 15 text).
//!
//! The scheduler keeps a *threshold memory* T ∈ {T_high = 0.3 m/s, T_low = 0.1 m/s} and looks at
//! the relative speed s = |Δż| each tick:
//!
//! 1. if s < T_low the memory becomes T_low; if s > T_high it becomes T_high; otherwise it keeps
//!    its value;
//! 2. the low-pass is active (α = 0.2) iff s < T, else α = 1.
//!
//! That gives four states:
//!
//! | state | T | α | leaves when | to |
//! |---|---|---|---|---|
//! | [`LowPassMode::PassHigh`] | 0.3 | 1 | s < 0.1 / s < 0.3 | FilterLow / FilterHigh |
//! | [`LowPassMode::FilterHigh`] | 0.3 | 0.2 | s > 0.3 / s < 0.1 | PassHigh / FilterLow |
//! | [`LowPassMode::FilterLow`] | 0.1 | 0.2 | s > 0.3 / s > 0.1 | PassHigh / PassLow |
//! | [`LowPassMode::PassLow`] | 0.1 | 1 | s > 0.3 / s < 0.1 | PassHigh / FilterLow |
//!
//! Reading of the paper: "α = 0.2 when the relative velocity dropped below 0.3 m/s; if it dropped
//! below 0.1 m/s the threshold would also drop to 0.1 m/s" — slowing down, the filter switches on
//! early at 0.3 m/s; speeding up, it switches off abruptly as soon as s exceeds the current
//! threshold (0.1 m/s if the speed had fallen that low). Fig. 15: "the lower magnitude threshold
//! activates if the relative velocity has not gone above the higher magnitude threshold" — after
//! leaving the filter at 0.1 m/s the memory stays at 0.1 m/s (PassLow) until the speed exceeds
//! 0.3 m/s, so a new slow-down re-activates the filter only at 0.1 m/s (the HPR #2 activation at
//! 0.1 m/s at 32.5 s, while heave-only activated at 0.3 m/s at 124.2 s). Comparisons are strict;
//! the initial state is PassHigh.

/// The scheduler's state; see the module docs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum LowPassMode {
    /// Threshold 0.3 m/s, filter off (α = 1).
    PassHigh,
    /// Threshold 0.3 m/s, filter on (α = α_low).
    FilterHigh,
    /// Threshold 0.1 m/s, filter on.
    FilterLow,
    /// Threshold 0.1 m/s, filter off.
    PassLow,
}

impl LowPassMode {
    /// True when the low-pass is active.
    pub fn is_filtering(self) -> bool {
        matches!(self, LowPassMode::FilterHigh | LowPassMode::FilterLow)
    }

    /// True when the threshold memory is the low threshold.
    pub fn is_low_threshold(self) -> bool {
        matches!(self, LowPassMode::FilterLow | LowPassMode::PassLow)
    }
}

/// The Schmitt-trigger scheduler of α; see the module docs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LowPassScheduler {
    threshold_high_mps: f64,
    threshold_low_mps: f64,
    mode: LowPassMode,
}

impl LowPassScheduler {
    /// A scheduler in [`LowPassMode::PassHigh`]. The caller guarantees 0 < low < high.
    pub fn new(threshold_low_mps: f64, threshold_high_mps: f64) -> Self {
        LowPassScheduler {
            threshold_high_mps,
            threshold_low_mps,
            mode: LowPassMode::PassHigh,
        }
    }

    /// Advances with the relative speed `speed_mps` (its magnitude is used) and returns the mode.
    /// A non-finite speed leaves the state unchanged.
    pub fn update(&mut self, speed_mps: f64) -> LowPassMode {
        let s = speed_mps.abs();
        if !s.is_finite() {
            return self.mode;
        }
        let low_memory = if s < self.threshold_low_mps {
            true
        } else if s > self.threshold_high_mps {
            false
        } else {
            self.mode.is_low_threshold()
        };
        let threshold = if low_memory {
            self.threshold_low_mps
        } else {
            self.threshold_high_mps
        };
        let filtering = s < threshold;
        self.mode = match (low_memory, filtering) {
            (false, false) => LowPassMode::PassHigh,
            (false, true) => LowPassMode::FilterHigh,
            (true, true) => LowPassMode::FilterLow,
            (true, false) => LowPassMode::PassLow,
        };
        self.mode
    }

    /// The current mode.
    pub fn mode(&self) -> LowPassMode {
        self.mode
    }

    /// The current threshold (m/s).
    pub fn threshold_mps(&self) -> f64 {
        if self.mode.is_low_threshold() {
            self.threshold_low_mps
        } else {
            self.threshold_high_mps
        }
    }
}

#[cfg(test)]
mod tests {
    use super::LowPassMode::*;
    use super::*;

    fn run(speeds: &[f64]) -> Vec<LowPassMode> {
        let mut s = LowPassScheduler::new(0.1, 0.3);
        speeds.iter().map(|&v| s.update(v)).collect()
    }

    #[test]
    fn slowing_down_activates_at_the_high_threshold() {
        assert_eq!(
            run(&[1.0, 0.31, 0.29, 0.2, -0.25, 0.31]),
            [
                PassHigh, PassHigh, FilterHigh, FilterHigh, FilterHigh, PassHigh
            ]
        );
    }

    #[test]
    fn speeding_up_from_rest_deactivates_at_the_low_threshold() {
        assert_eq!(
            run(&[0.5, 0.2, 0.05, 0.09, 0.11, 0.2]),
            [PassHigh, FilterHigh, FilterLow, FilterLow, PassLow, PassLow]
        );
    }

    #[test]
    fn low_threshold_is_remembered_until_the_speed_exceeds_the_high_one() {
        // After leaving at 0.1 without exceeding 0.3, a slow-down re-activates only below 0.1.
        assert_eq!(
            run(&[0.05, 0.2, 0.15, 0.12, 0.08, 0.2, 0.35, 0.25]),
            [
                FilterLow, PassLow, PassLow, PassLow, FilterLow, PassLow, PassHigh, FilterHigh
            ]
        );
    }

    #[test]
    fn non_finite_speed_keeps_the_state() {
        let mut s = LowPassScheduler::new(0.1, 0.3);
        s.update(0.2);
        assert_eq!(s.update(f64::NAN), FilterHigh);
        assert_eq!(s.threshold_mps(), 0.3);
    }
}
