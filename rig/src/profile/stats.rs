//! Statistics of a profile: ranges, rates, and the heave spectrum's peak period and Hs.
//!
//! Rates are finite differences of the samples (central differences inside, one-sided at the
//! ends): velocity (x[k+1] − x[k−1]) / (t[k+1] − t[k−1]) and acceleration from the three-point
//! second difference on the (possibly non-uniform) time grid. Heave in m, m/s, m/s²; pitch and roll
//! in rad, rad/s, rad/s² (the printed forms convert to degrees). The spectrum is Welch's estimate
//! of heave with [`spectrum::default_segment_len`] at the mean sampling rate.

use super::spectrum::{self, Psd};
use super::{Profile, ProfileSample};

/// Extremes and rates of one degree of freedom.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct DofStats {
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// Largest absolute first derivative (per second).
    pub max_rate: f64,
    /// Largest absolute second derivative (per second squared).
    pub max_accel: f64,
}

impl DofStats {
    /// The largest absolute value.
    pub fn max_abs(&self) -> f64 {
        self.min.abs().max(self.max.abs())
    }

    /// max − min.
    pub fn range(&self) -> f64 {
        self.max - self.min
    }
}

/// The statistics of a whole profile.
#[derive(Clone, Debug, PartialEq)]
pub struct ProfileStats {
    /// Number of samples.
    pub samples: usize,
    /// Duration (s).
    pub duration_s: f64,
    /// Mean sampling rate (Hz): (samples − 1) / duration.
    pub rate_hz: f64,
    /// Heave (m).
    pub heave: DofStats,
    /// Pitch (rad).
    pub pitch: DofStats,
    /// Roll (rad).
    pub roll: DofStats,
    /// Significant height of heave, 4·√m0 from the Welch spectrum (m).
    pub heave_hs_m: f64,
    /// Peak period of the heave spectrum (s); `None` when the heave does not move.
    pub heave_peak_period_s: Option<f64>,
    /// The heave spectrum (m²/Hz); `None` for fewer than 4 samples.
    pub heave_psd: Option<Psd>,
}

impl ProfileStats {
    /// Computes the statistics of a profile.
    pub fn of(profile: &Profile) -> ProfileStats {
        let s = &profile.samples;
        let duration_s = profile.duration_s();
        let rate_hz = if duration_s > 0.0 {
            (s.len() - 1) as f64 / duration_s
        } else {
            0.0
        };
        let heave: Vec<f64> = s.iter().map(|x| x.heave_m).collect();
        let heave_psd = spectrum::welch(&heave, rate_hz, spectrum::default_segment_len(s.len()));
        let heave_hs_m = heave_psd.as_ref().map_or(0.0, |p| 4.0 * p.m0().sqrt());
        let heave_peak_period_s = heave_psd
            .as_ref()
            .and_then(Psd::peak_hz)
            .filter(|f| *f > 0.0)
            .map(|f| 1.0 / f);
        ProfileStats {
            samples: s.len(),
            duration_s,
            rate_hz,
            heave: dof_stats(s, |x| x.heave_m),
            pitch: dof_stats(s, |x| x.pitch_rad),
            roll: dof_stats(s, |x| x.roll_rad),
            heave_hs_m,
            heave_peak_period_s,
            heave_psd,
        }
    }

    /// The statistics as `key: value` lines (degrees for angles), as the generators write them
    /// into the metadata and `rig profile show` prints them.
    pub fn lines(&self) -> Vec<String> {
        let deg = f64::to_degrees;
        let peak = self
            .heave_peak_period_s
            .map_or("none (no heave)".to_owned(), |t| format!("{t:.2} s"));
        vec![
            format!("samples: {}", self.samples),
            format!("duration: {:.3} s", self.duration_s),
            format!("rate: {:.3} Hz", self.rate_hz),
            format!(
                "heave: min {:.4} m, max {:.4} m, range {:.4} m",
                self.heave.min,
                self.heave.max,
                self.heave.range()
            ),
            format!(
                "pitch: min {:.3} deg, max {:.3} deg",
                deg(self.pitch.min),
                deg(self.pitch.max)
            ),
            format!(
                "roll: min {:.3} deg, max {:.3} deg",
                deg(self.roll.min),
                deg(self.roll.max)
            ),
            format!(
                "heave spectrum: significant height Hs = 4 sqrt(m0) {:.4} m, peak period {peak}",
                self.heave_hs_m
            ),
            format!(
                "max rates: heave {:.4} m/s, {:.4} m/s^2; pitch {:.3} deg/s, {:.3} deg/s^2; roll {:.3} deg/s, {:.3} deg/s^2",
                self.heave.max_rate,
                self.heave.max_accel,
                deg(self.pitch.max_rate),
                deg(self.pitch.max_accel),
                deg(self.roll.max_rate),
                deg(self.roll.max_accel)
            ),
        ]
    }
}

fn dof_stats(samples: &[ProfileSample], value: impl Fn(&ProfileSample) -> f64) -> DofStats {
    let mut stats = DofStats {
        min: f64::INFINITY,
        max: f64::NEG_INFINITY,
        ..DofStats::default()
    };
    for x in samples {
        stats.min = stats.min.min(value(x));
        stats.max = stats.max.max(value(x));
    }
    if samples.is_empty() {
        return DofStats::default();
    }
    let n = samples.len();
    let rate = |a: usize, b: usize| {
        (value(&samples[b]) - value(&samples[a])) / (samples[b].t_s - samples[a].t_s)
    };
    for k in 0..n {
        let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
        if a != b {
            stats.max_rate = stats.max_rate.max(rate(a, b).abs());
        }
        if k >= 1 && k + 1 < n {
            let accel = (rate(k, k + 1) - rate(k - 1, k))
                / (0.5 * (samples[k + 1].t_s - samples[k - 1].t_s));
            stats.max_accel = stats.max_accel.max(accel.abs());
        }
    }
    stats
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sinusoid(amplitude_m: f64, freq_hz: f64, rate_hz: f64, seconds: f64) -> Profile {
        let n = (seconds * rate_hz) as usize + 1;
        let w = 2.0 * std::f64::consts::PI * freq_hz;
        Profile {
            metadata: vec![],
            samples: (0..n)
                .map(|k| {
                    let t = k as f64 / rate_hz;
                    ProfileSample {
                        t_s: t,
                        heave_m: amplitude_m * (w * t).sin(),
                        pitch_rad: 0.1 * (w * t).cos(),
                        roll_rad: -0.05,
                    }
                })
                .collect(),
        }
    }

    #[test]
    fn a_sinusoid_has_its_rates_period_and_height() {
        let p = sinusoid(1.0, 0.125, 100.0, 400.0);
        let s = ProfileStats::of(&p);
        let w = 2.0 * std::f64::consts::PI * 0.125;
        assert_eq!(s.samples, 40_001);
        assert!((s.rate_hz - 100.0).abs() < 1e-9);
        assert!((s.heave.max - 1.0).abs() < 1e-6 && (s.heave.min + 1.0).abs() < 1e-6);
        assert!(
            (s.heave.max_rate - w).abs() < 1e-3 * w,
            "{}",
            s.heave.max_rate
        );
        assert!((s.heave.max_accel - w * w).abs() < 1e-3 * w * w);
        assert!((s.pitch.max_rate - 0.1 * w).abs() < 1e-3 * w);
        assert_eq!(s.roll.max_rate, 0.0);
        assert!((s.roll.min + 0.05).abs() < 1e-15);
        // A sinusoid of amplitude A has m0 = A²/2, so Hs = 4·A/√2.
        assert!(
            (s.heave_hs_m - 4.0 / 2f64.sqrt()).abs() < 0.02,
            "{}",
            s.heave_hs_m
        );
        let tp = s.heave_peak_period_s.unwrap();
        assert!((tp - 8.0).abs() < 0.1, "{tp}");
    }

    #[test]
    fn still_profile_has_no_peak_period() {
        let mut p = sinusoid(0.0, 0.1, 10.0, 20.0);
        for x in &mut p.samples {
            x.pitch_rad = 0.0;
        }
        let s = ProfileStats::of(&p);
        assert_eq!(s.heave_peak_period_s, None);
        assert_eq!(s.heave_hs_m, 0.0);
        assert!(s.lines().iter().any(|l| l.contains("none (no heave)")));
    }
}
