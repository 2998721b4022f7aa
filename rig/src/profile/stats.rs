//! Statistics of a profile: ranges, rates, and the heave spectrum's peak period and Hs.
//!
//! Rates are finite differences of the samples (central differences inside, one-sided at the
//! ends): velocity (x[k+1] − x[k−1]) / (t[k+1] − t[k−1]) and acceleration from the three-point
//! second difference on the (possibly non-uniform) time grid. Heave in m, m/s, m/s²; pitch and roll
//! in rad, rad/s, rad/s² (the printed forms convert to degrees). The spectrum is Welch's estimate
//! of heave with [`spectrum::default_segment_len`] on a uniform grid: the samples themselves when
//! their intervals are uniform ([`Sampling`]), otherwise the profile interpolated linearly (as the
//! rig plays it, [`Profile::at`]) every median interval from the first sample. The significant
//! height is 4·√m0 with m0 the variance of heave on that grid, the whole profile.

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

/// The most samples a profile is resampled to for its spectrum (the cap `rig profile check` and
/// the generators also apply).
pub const MAX_RESAMPLED: usize = 20_000_000;

/// Intervals within this of the median (s), or within [`UNIFORM_FRACTION`] of it, count as
/// uniform: the file's 1 µs time resolution, twice.
const UNIFORM_ABS_S: f64 = 2e-6;
/// Intervals within this fraction of the median count as uniform.
const UNIFORM_FRACTION: f64 = 1e-3;

/// The largest interval between consecutive samples.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gap {
    /// The time of the sample before the gap (s).
    pub from_s: f64,
    /// The time of the sample after it (s).
    pub to_s: f64,
    /// The index of the sample before the gap (0-based among the samples).
    pub index: usize,
}

impl Gap {
    /// Its length (s).
    pub fn length_s(&self) -> f64 {
        self.to_s - self.from_s
    }
}

/// How a profile's samples are spaced in time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sampling {
    /// The median interval between samples (s); 0 for fewer than two samples.
    pub median_s: f64,
    /// The largest interval; `None` for fewer than two samples.
    pub largest_gap: Option<Gap>,
    /// Whether every interval is within 2 µs or 0.1 % of the median.
    pub uniform: bool,
    /// The first sample's time (s).
    pub start_s: f64,
    /// First to last sample (s).
    pub duration_s: f64,
}

impl Sampling {
    /// The spacing of `profile`'s samples.
    pub fn of(profile: &Profile) -> Sampling {
        let s = &profile.samples;
        let mut intervals: Vec<f64> = s.windows(2).map(|w| w[1].t_s - w[0].t_s).collect();
        let largest_gap = s
            .windows(2)
            .enumerate()
            .max_by(|a, b| (a.1[1].t_s - a.1[0].t_s).total_cmp(&(b.1[1].t_s - b.1[0].t_s)))
            .map(|(index, w)| Gap {
                from_s: w[0].t_s,
                to_s: w[1].t_s,
                index,
            });
        let median_s = if intervals.is_empty() {
            0.0
        } else {
            let mid = intervals.len() / 2;
            *intervals.select_nth_unstable_by(mid, f64::total_cmp).1
        };
        let tolerance = UNIFORM_ABS_S.max(UNIFORM_FRACTION * median_s);
        let uniform = intervals.iter().all(|d| (d - median_s).abs() <= tolerance);
        Sampling {
            median_s,
            largest_gap,
            uniform,
            start_s: s.first().map_or(0.0, |x| x.t_s),
            duration_s: profile.duration_s(),
        }
    }

    /// How many samples the uniform grid at the median interval holds (the samples themselves
    /// when uniform).
    pub fn grid_len(&self, samples: usize) -> f64 {
        if self.uniform || self.median_s <= 0.0 {
            samples as f64
        } else {
            (self.duration_s / self.median_s + 1e-6).floor() + 1.0
        }
    }

    /// The heave on the uniform grid the spectrum is taken on, and that grid's rate (Hz). `None`
    /// when that grid would exceed [`MAX_RESAMPLED`] samples.
    fn uniform_heave(&self, profile: &Profile) -> Option<(Vec<f64>, f64)> {
        let s = &profile.samples;
        if self.uniform || s.len() < 2 {
            let rate = if self.duration_s > 0.0 {
                (s.len() - 1) as f64 / self.duration_s
            } else {
                0.0
            };
            return Some((s.iter().map(|x| x.heave_m).collect(), rate));
        }
        let n = self.grid_len(s.len());
        if n > MAX_RESAMPLED as f64 {
            return None;
        }
        let heave = (0..n as usize)
            .filter_map(|k| profile.at(self.start_s + k as f64 * self.median_s))
            .map(|x| x.heave_m)
            .collect();
        Some((heave, 1.0 / self.median_s))
    }

    /// The line `rig profile show` prints for a non-uniform profile; `None` when uniform.
    pub fn line(&self) -> Option<String> {
        let gap = self.largest_gap.filter(|_| !self.uniform)?;
        Some(format!(
            "sampling: not uniform; median interval {} s, largest gap {} s from t = {} s to {} s (after sample {}); the spectrum and Hs are of the profile interpolated linearly every {} s, as the rig plays it",
            to_us(self.median_s),
            to_us(gap.length_s()),
            to_us(gap.from_s),
            to_us(gap.to_s),
            gap.index + 1,
            to_us(self.median_s)
        ))
    }
}

/// A time rounded to the file format's 1 µs, for messages (`0.01`, not `0.010000000000000009`).
pub fn to_us(t_s: f64) -> f64 {
    (t_s * 1e6).round() / 1e6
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
    /// Significant height of heave (m): 4·√m0 with m0 the variance of the heave over the whole
    /// profile on the uniform grid of [`Sampling`] (by Parseval, the integral of its periodogram).
    /// Not Welch's m0: its Hann segments weight the record unevenly and need not reach its end,
    /// which on one deterministic record moves m0 by tens of per cent.
    pub heave_hs_m: f64,
    /// Peak period of the heave spectrum (s); `None` when the heave does not move.
    pub heave_peak_period_s: Option<f64>,
    /// The heave spectrum (m²/Hz) on the uniform grid of [`Sampling`]; `None` for fewer than 4
    /// samples or a grid over [`MAX_RESAMPLED`] samples.
    pub heave_psd: Option<Psd>,
    /// How the samples are spaced.
    pub sampling: Sampling,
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
        let sampling = Sampling::of(profile);
        let uniform = sampling.uniform_heave(profile);
        let heave_psd = uniform.as_ref().and_then(|(heave, rate)| {
            spectrum::welch(heave, *rate, spectrum::default_segment_len(heave.len()))
        });
        let heave_hs_m = 4.0
            * match &uniform {
                Some((heave, _)) => variance(heave),
                None => variance(&s.iter().map(|x| x.heave_m).collect::<Vec<f64>>()),
            }
            .sqrt();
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
            sampling,
        }
    }

    /// The statistics as `key: value` lines (degrees for angles), as the generators write them
    /// into the metadata and `rig profile show` prints them.
    pub fn lines(&self) -> Vec<String> {
        let deg = f64::to_degrees;
        let peak = self
            .heave_peak_period_s
            .map_or("none (no heave)".to_owned(), |t| format!("{t:.2} s"));
        let mut lines = vec![
            format!("samples: {}", self.samples),
            format!("duration: {:.3} s", self.duration_s),
            format!("rate: {:.3} Hz", self.rate_hz),
        ];
        lines.extend(self.sampling.line());
        lines.extend([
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
        ]);
        lines
    }
}

/// The variance of a series about its mean (0 when empty).
pub(crate) fn variance(x: &[f64]) -> f64 {
    if x.is_empty() {
        return 0.0;
    }
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n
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

    /// Hs is the whole record's: Welch's default segments of a 240 s record at 100 Hz stop at
    /// 204.8 s, so motion only after that used to give Hs 0.
    #[test]
    fn hs_is_the_variance_of_the_whole_record() {
        let mut p = sinusoid(1.0, 0.1, 100.0, 240.0);
        for x in &mut p.samples {
            if x.t_s < 210.0 {
                x.heave_m = 0.0;
            }
        }
        let s = ProfileStats::of(&p);
        let heave: Vec<f64> = p.samples.iter().map(|x| x.heave_m).collect();
        let expected = 4.0 * variance(&heave).sqrt();
        assert!(expected > 0.5, "{expected}");
        assert!(
            (s.heave_hs_m - expected).abs() < 1e-12,
            "{} vs {expected}",
            s.heave_hs_m
        );
    }

    /// Irregular rows: the spectrum is of the profile as played, resampled every median interval;
    /// a lone row 1 s before a 1.28 s sine at 100 Hz used to give a peak period of 1.53 s.
    #[test]
    fn irregular_rows_are_resampled_for_the_spectrum() {
        let mut p = sinusoid(1.0, 1.0 / 1.28, 100.0, 5.0);
        p.samples.insert(
            0,
            ProfileSample {
                t_s: -1.0,
                heave_m: 0.0,
                pitch_rad: 0.0,
                roll_rad: 0.0,
            },
        );
        let s = ProfileStats::of(&p);
        assert!(!s.sampling.uniform);
        assert!((s.sampling.median_s - 0.01).abs() < 1e-12);
        let gap = s.sampling.largest_gap.unwrap();
        assert_eq!((gap.from_s, gap.to_s, gap.index), (-1.0, 0.0, 0));
        assert_eq!(s.sampling.grid_len(s.samples), 601.0);
        let tp = s.heave_peak_period_s.unwrap();
        assert!((tp - 1.28).abs() < 0.01, "{tp}");
        assert!(
            s.lines()
                .iter()
                .any(|l| l.starts_with("sampling: not uniform"))
        );
        assert!(
            ProfileStats::of(&sinusoid(1.0, 0.1, 100.0, 5.0))
                .sampling
                .uniform
        );
    }
}
