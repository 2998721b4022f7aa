//! Random-phase wave synthesis: a JONSWAP spectrum as a sum of sinusoids on the record's own
//! frequency grid, passed through per-DOF responses, with cosine ramps in and out.
//!
//! **The grid.** Let P be the *non-ramp span*: the time from the first sample at or after the end
//! of the in-ramp to the last sample at or before the start of the out-ramp (duration − 2·ramp when
//! both are whole numbers of samples; [`Timing::period_samples`]). The components sit at the
//! frequencies k/P (Hz) for the integers k with k/P in [f_min, f_max], so the unramped series is
//! exactly periodic with period P and the non-ramp part of the record is exactly one period of it.
//! When the band holds more than `components` grid frequencies, every m-th is used (k = m·j, m the
//! smallest integer that brings the count within `components`): the series then repeats m times
//! over the non-ramp part, which is still a whole number of its periods.
//!
//! **Amplitudes and phases.** Component j at f_j has amplitude a_j = √(2 S(f_j) Δf) with
//! Δf = m/P (deterministic, no random scatter) and a phase φ_j uniform in [0, 2π) from
//! `ChaCha8Rng::seed_from_u64(seed)`, drawn in ascending frequency, so a seed fixes the series on
//! every platform. Over one period the sinusoids are orthogonal, also on the samples (the period is
//! a whole number of samples and every f_j is below a quarter of the rate), so the variance of the
//! non-ramp part is Σ a_j²/2 and its periodogram is the a_j²/2 themselves: the record holds exactly
//! the spectrum asked for, for any duration and seed, instead of a random realisation of it.
//!
//! **Exact-Hs rescale.** The IEC density with its normalising factor does not integrate to Hs²/16
//! exactly, and a finite band loses a little of the tail. After the amplitudes are computed, every
//! one is multiplied by √(Hs²/16 / Σ a_j²/2), so the components' variance, and with it the variance
//! of the non-ramp part, is exactly (Hs/4)². The factor is reported
//! ([`Components::variance_scale`]); the *target* spectrum of the series is then
//! `variance_scale · S_IEC(f)` inside the band and zero outside.
//!
//! A degree of freedom d responds as x_d(t) = Σ_j a_j G_j cos(2π f_j t + φ_j + θ_j) with gain G_j
//! and phase θ_j from its response table. The series is then multiplied by a cosine ramp
//! w(t) = ½(1 − cos(π t / T_ramp)) over the first and last T_ramp seconds, so that it starts and
//! ends at zero with zero velocity. The ramps lie outside the period, so the whole record's
//! variance differs from the non-ramp part's by what the ramps hold (w² averages 3/8 over a ramp).

use std::f64::consts::PI;
use std::ops::Range;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::spectrum::Jonswap;

/// Why a generator's options are unusable.
#[derive(Debug, thiserror::Error)]
pub enum GenerateError {
    /// An option is out of range.
    #[error("--{option} {value}: {reason}")]
    InvalidOption {
        /// The option's name as on the command line, without the dashes.
        option: &'static str,
        /// The value given.
        value: String,
        /// Why it is unusable.
        reason: String,
    },
    /// A response table is malformed.
    #[error("{0}")]
    Response(String),
}

/// Returns an [`GenerateError::InvalidOption`] unless `ok`.
pub fn require(
    ok: bool,
    option: &'static str,
    value: impl std::fmt::Display,
    reason: &str,
) -> Result<(), GenerateError> {
    if ok {
        Ok(())
    } else {
        Err(GenerateError::InvalidOption {
            option,
            value: value.to_string(),
            reason: reason.to_owned(),
        })
    }
}

/// The frequency band and the most sinusoids to place in it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Band {
    /// Lowest frequency (Hz).
    pub f_min_hz: f64,
    /// Highest frequency (Hz).
    pub f_max_hz: f64,
    /// The most sinusoids: when the record's grid holds more inside the band, every m-th grid
    /// frequency is used (see the module documentation).
    pub components: usize,
}

impl Band {
    /// The default band for a peak period: 0.5·fp to 3·fp.
    pub fn default_for(tp_s: f64, components: usize) -> Band {
        Band {
            f_min_hz: 0.5 / tp_s,
            f_max_hz: 3.0 / tp_s,
            components,
        }
    }

    /// Checks the band for a sampling rate.
    pub fn validate(&self, rate_hz: f64) -> Result<(), GenerateError> {
        require(
            self.f_min_hz.is_finite() && self.f_min_hz > 0.0,
            "f-min",
            self.f_min_hz,
            "must be a positive frequency (Hz)",
        )?;
        require(
            self.f_max_hz.is_finite() && self.f_max_hz > self.f_min_hz,
            "f-max",
            self.f_max_hz,
            "must be above --f-min",
        )?;
        require(
            self.f_max_hz <= rate_hz / 4.0,
            "f-max",
            self.f_max_hz,
            "must be at most a quarter of --rate so that every component is well sampled",
        )?;
        require(
            (1..=100_000).contains(&self.components),
            "components",
            self.components,
            "must be 1 to 100000",
        )
    }
}

/// The sampling of a series: duration, rate and ramps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timing {
    /// Duration (s); the last sample is at this time.
    pub duration_s: f64,
    /// Sampling rate (Hz).
    pub rate_hz: f64,
    /// Length of each cosine ramp (s), in and out.
    pub ramp_s: f64,
}

impl Timing {
    /// Checks the timing.
    pub fn validate(&self) -> Result<(), GenerateError> {
        require(
            self.rate_hz.is_finite() && self.rate_hz > 0.0 && self.rate_hz <= 10_000.0,
            "rate",
            self.rate_hz,
            "must be a rate in Hz, above 0 and at most 10000",
        )?;
        require(
            self.duration_s.is_finite() && self.duration_s > 0.0,
            "duration",
            self.duration_s,
            "must be a positive duration (s)",
        )?;
        require(
            self.duration_s * self.rate_hz <= 2.0e7,
            "duration",
            self.duration_s,
            "gives more than 20 million samples at this --rate",
        )?;
        require(
            self.ramp_s.is_finite() && self.ramp_s >= 0.0 && 2.0 * self.ramp_s <= self.duration_s,
            "ramp",
            self.ramp_s,
            "must be at least 0 and at most half the --duration",
        )
    }

    /// The number of samples: t = 0, 1/rate, … up to and including the duration.
    pub fn sample_count(&self) -> usize {
        (self.duration_s * self.rate_hz + 1e-9).floor() as usize + 1
    }

    /// The time of sample `k` (s).
    pub fn time_s(&self, k: usize) -> f64 {
        k as f64 / self.rate_hz
    }

    /// Samples inside each ramp: the first non-ramp sample is the first at or after `ramp_s`.
    fn ramp_samples(&self) -> usize {
        (self.ramp_s * self.rate_hz - 1e-9).ceil().max(0.0) as usize
    }

    /// The non-ramp span P in samples: from the first sample at or after the end of the in-ramp
    /// to its mirror, the last sample at or before the start of the out-ramp (0 when the ramps
    /// leave nothing between them).
    pub fn period_samples(&self) -> usize {
        (self.sample_count() - 1).saturating_sub(2 * self.ramp_samples())
    }

    /// The non-ramp span P (s), the period of the synthesised series.
    pub fn period_s(&self) -> f64 {
        self.period_samples() as f64 / self.rate_hz
    }

    /// The samples of one period of the non-ramp part: from the first non-ramp sample, P·rate of
    /// them (the sample after the last of these, one period later, repeats the first).
    pub fn non_ramp(&self) -> Range<usize> {
        let first = self.ramp_samples();
        first..first + self.period_samples()
    }

    /// The ramp weight at sample `k`: 0 at both ends, 1 in the middle, smooth (zero slope) at the
    /// ends of each ramp.
    pub fn ramp_weight(&self, k: usize) -> f64 {
        if self.ramp_s <= 0.0 {
            return 1.0;
        }
        let t = self.time_s(k);
        let end = self.time_s(self.sample_count() - 1);
        let edge = t.min(end - t).max(0.0);
        if edge >= self.ramp_s {
            1.0
        } else {
            0.5 - 0.5 * (PI * edge / self.ramp_s).cos()
        }
    }
}

/// Where the components sit on the record's grid: f = k/P for k = stride·j, j in `harmonics`.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    /// The period P (s): the non-ramp span.
    pub period_s: f64,
    /// Every `stride`-th grid frequency is used (1 unless the band holds more than the cap).
    pub stride: usize,
    /// The multiples j of stride/P that are used, lowest to highest.
    pub harmonics: std::ops::RangeInclusive<usize>,
}

impl Grid {
    /// The grid of `band` over `timing`'s non-ramp span, thinned to at most `band.components`.
    pub fn new(band: &Band, timing: &Timing) -> Result<Grid, GenerateError> {
        let period_s = timing.period_s();
        let harmonics = |stride: usize| {
            let step = stride as f64 / period_s;
            let lo = (band.f_min_hz / step - 1e-9).ceil().max(1.0) as usize;
            let hi = (band.f_max_hz / step + 1e-9).floor() as usize;
            lo..=hi
        };
        let all = harmonics(1);
        if period_s <= 0.0 || all.is_empty() {
            return Err(GenerateError::InvalidOption {
                option: "duration",
                value: timing.duration_s.to_string(),
                reason: format!(
                    "its non-ramp span (duration - 2 x --ramp {} s = {period_s} s) is the period \
                     of the series and holds no frequency k/{period_s} Hz between --f-min {} and \
                     --f-max {} Hz; lengthen the record or shorten the ramps",
                    timing.ramp_s, band.f_min_hz, band.f_max_hz
                ),
            });
        }
        let cap = band.components.max(1);
        let mut stride = all.clone().count().div_ceil(cap).max(1);
        while harmonics(stride).count() > cap {
            stride += 1;
        }
        Ok(Grid {
            period_s,
            stride,
            harmonics: harmonics(stride),
        })
    }

    /// The spacing of the used frequencies, Δf = stride/P (Hz).
    pub fn df_hz(&self) -> f64 {
        self.stride as f64 / self.period_s
    }

    /// The used frequencies (Hz), ascending.
    pub fn frequencies_hz(&self) -> impl Iterator<Item = f64> + '_ {
        self.harmonics
            .clone()
            .map(|j| (j * self.stride) as f64 / self.period_s)
    }
}

/// Random-phase wave components on the record's grid.
#[derive(Clone, Debug, PartialEq)]
pub struct Components {
    /// Frequency of each sinusoid (Hz).
    pub freq_hz: Vec<f64>,
    /// Amplitude of each sinusoid (m), after the exact-Hs rescale.
    pub amplitude_m: Vec<f64>,
    /// Phase of each sinusoid (rad).
    pub phase_rad: Vec<f64>,
    /// Frequency spacing Δf (Hz).
    pub df_hz: f64,
    /// Where the frequencies sit.
    pub grid: Grid,
    /// The exact-Hs rescale: the factor applied to the IEC density (variance ratio).
    pub variance_scale: f64,
    /// The spectrum drawn from.
    pub spectrum: Jonswap,
    /// The band drawn over.
    pub band: Band,
}

impl Components {
    /// Components of `spectrum` on the grid of `band` over `timing`'s non-ramp span, with phases
    /// from `seed`.
    pub fn jonswap(
        spectrum: &Jonswap,
        band: &Band,
        timing: &Timing,
        seed: u64,
    ) -> Result<Components, GenerateError> {
        validate_spectrum(spectrum)?;
        let grid = Grid::new(band, timing)?;
        let df_hz = grid.df_hz();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let freq_hz: Vec<f64> = grid.frequencies_hz().collect();
        let mut amplitude_m: Vec<f64> = freq_hz
            .iter()
            .map(|&f| (2.0 * spectrum.density(f) * df_hz).sqrt())
            .collect();
        let phase_rad = freq_hz
            .iter()
            .map(|_| 2.0 * PI * rng.random::<f64>())
            .collect();
        let drawn: f64 = amplitude_m.iter().map(|a| a * a / 2.0).sum();
        let wanted = (spectrum.hs_m / 4.0).powi(2);
        if !(drawn > 0.0 && drawn.is_finite()) {
            return Err(GenerateError::InvalidOption {
                option: "f-min",
                value: format!("{}..{} Hz", band.f_min_hz, band.f_max_hz),
                reason: "the band holds no energy of the spectrum".into(),
            });
        }
        let variance_scale = wanted / drawn;
        let amplitude_scale = variance_scale.sqrt();
        for a in &mut amplitude_m {
            *a *= amplitude_scale;
        }
        Ok(Components {
            freq_hz,
            amplitude_m,
            phase_rad,
            df_hz,
            grid,
            variance_scale,
            spectrum: *spectrum,
            band: *band,
        })
    }

    /// The number of sinusoids.
    pub fn len(&self) -> usize {
        self.freq_hz.len()
    }

    /// Whether there are none (never, for components built by [`Components::jonswap`]).
    pub fn is_empty(&self) -> bool {
        self.freq_hz.is_empty()
    }

    /// The target spectral density of the heave series (m²/Hz): the rescaled IEC density inside
    /// the band, zero outside.
    pub fn target_density(&self, f_hz: f64) -> f64 {
        if f_hz < self.band.f_min_hz || f_hz > self.band.f_max_hz {
            0.0
        } else {
            self.variance_scale * self.spectrum.density(f_hz)
        }
    }

    /// The components' variance Σ aᵢ²/2 (m²).
    pub fn variance_m2(&self) -> f64 {
        self.amplitude_m.iter().map(|a| a * a / 2.0).sum()
    }
}

/// The variance of `series` over one period of its non-ramp part (m² for heave): the realised m0
/// of what the generators promise. 0 when that span is empty.
pub fn non_ramp_variance(series: &[f64], timing: &Timing) -> f64 {
    let range = timing.non_ramp();
    series.get(range).map_or(0.0, super::stats::variance)
}

/// Checks Hs, Tp and γ.
pub fn validate_spectrum(spectrum: &Jonswap) -> Result<(), GenerateError> {
    require(
        spectrum.hs_m.is_finite() && spectrum.hs_m > 0.0 && spectrum.hs_m <= 30.0,
        "hs",
        spectrum.hs_m,
        "must be a significant height above 0 and at most 30 m",
    )?;
    require(
        spectrum.tp_s.is_finite() && spectrum.tp_s > 0.0 && spectrum.tp_s <= 100.0,
        "tp",
        spectrum.tp_s,
        "must be a positive peak period in seconds, at most 100 s",
    )?;
    require(
        spectrum.gamma.is_finite() && (1.0..=10.0).contains(&spectrum.gamma),
        "gamma",
        spectrum.gamma,
        "must be between 1 and 10 (the IEC normalisation is meant for 1 to 7)",
    )
}

/// How one degree of freedom responds to each component: gain and phase (rad), one per component.
#[derive(Clone, Debug, PartialEq)]
pub struct ComponentResponse {
    /// Gain per component (output unit per metre of wave amplitude).
    pub gain: Vec<f64>,
    /// Phase lead per component (rad).
    pub phase_rad: Vec<f64>,
}

impl ComponentResponse {
    /// The identity response (gain 1, phase 0): the wave elevation itself.
    pub fn identity(count: usize) -> ComponentResponse {
        ComponentResponse {
            gain: vec![1.0; count],
            phase_rad: vec![0.0; count],
        }
    }
}

/// Samples each degree of freedom at `timing` and applies the ramps. Returns one series per
/// response, each of `timing.sample_count()` samples.
///
/// Each sinusoid is advanced by complex rotation and re-anchored with an exact `sin_cos` every
/// 1024 samples, so the rounding drift stays below 1e-12 of its amplitude.
pub fn synthesize(
    components: &Components,
    responses: &[ComponentResponse],
    timing: &Timing,
) -> Vec<Vec<f64>> {
    let n = timing.sample_count();
    let mut out = vec![vec![0.0; n]; responses.len()];
    let mut oscillators: Vec<Oscillator> = (0..components.freq_hz.len())
        .map(|i| Oscillator::new(components, responses, i, timing.rate_hz))
        .collect();
    // Four independent rotations per sample keep the processor busy; every output sample still
    // receives the components' terms in ascending order, so the result does not depend on this.
    for block in oscillators.chunks_mut(4) {
        for k in 0..n {
            if k % ANCHOR == 0 {
                for o in block.iter_mut() {
                    o.anchor(timing.time_s(k));
                }
            }
            for o in block.iter_mut() {
                for (series, &(c_re, c_im)) in out.iter_mut().zip(&o.coefficients) {
                    series[k] += c_re * o.z_re - c_im * o.z_im;
                }
                o.advance();
            }
        }
    }
    for series in &mut out {
        for (k, x) in series.iter_mut().enumerate() {
            // `+ 0.0` turns the −0 of a negative value times a zero weight into +0.
            *x = *x * timing.ramp_weight(k) + 0.0;
        }
    }
    out
}

/// Samples between exact re-anchorings of each rotating phasor.
const ANCHOR: usize = 1024;

/// One sinusoid as a rotating phasor z = exp(i(ωt + φ)) and its per-DOF complex coefficients.
struct Oscillator {
    omega: f64,
    phase_rad: f64,
    rot_re: f64,
    rot_im: f64,
    z_re: f64,
    z_im: f64,
    coefficients: Vec<(f64, f64)>,
}

impl Oscillator {
    fn new(
        components: &Components,
        responses: &[ComponentResponse],
        i: usize,
        rate_hz: f64,
    ) -> Oscillator {
        let omega = 2.0 * PI * components.freq_hz[i];
        let dt = 1.0 / rate_hz;
        let (rot_im, rot_re) = (omega * dt).sin_cos();
        let coefficients = responses
            .iter()
            .map(|r| {
                let (s, c) = r.phase_rad[i].sin_cos();
                let g = components.amplitude_m[i] * r.gain[i];
                (g * c, g * s)
            })
            .collect();
        Oscillator {
            omega,
            phase_rad: components.phase_rad[i],
            rot_re,
            rot_im,
            z_re: 1.0,
            z_im: 0.0,
            coefficients,
        }
    }

    fn anchor(&mut self, t_s: f64) {
        (self.z_im, self.z_re) = (self.omega * t_s + self.phase_rad).sin_cos();
    }

    fn advance(&mut self) {
        (self.z_re, self.z_im) = (
            self.z_re * self.rot_re - self.z_im * self.rot_im,
            self.z_re * self.rot_im + self.z_im * self.rot_re,
        );
    }
}

/// The largest absolute value of a series (0 for an empty one).
pub fn max_abs(series: &[f64]) -> f64 {
    series.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// Multiplies a series so that its largest absolute value is `target`; returns the factor.
pub fn scale_to_peak(series: &mut [f64], target: f64) -> f64 {
    let peak = max_abs(series);
    let factor = if peak > 0.0 { target / peak } else { 1.0 };
    for x in series.iter_mut() {
        *x *= factor;
    }
    factor
}

/// Multiplies a series so that max − min is `target`; returns the factor.
pub fn scale_to_range(series: &mut [f64], target: f64) -> f64 {
    let (lo, hi) = series
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
            (lo.min(x), hi.max(x))
        });
    let factor = if hi > lo { target / (hi - lo) } else { 1.0 };
    for x in series.iter_mut() {
        *x *= factor;
    }
    factor
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sea() -> Jonswap {
        Jonswap {
            hs_m: 1.0,
            tp_s: 10.0,
            gamma: 3.3,
        }
    }

    fn timing(duration_s: f64, rate_hz: f64, ramp_s: f64) -> Timing {
        Timing {
            duration_s,
            rate_hz,
            ramp_s,
        }
    }

    #[test]
    fn components_sit_on_the_grid_with_the_exact_hs() {
        let t = timing(240.0, 100.0, 10.0);
        assert_eq!(t.period_samples(), 22_000);
        assert_eq!(t.non_ramp(), 1000..23_000);
        let c = Components::jonswap(&sea(), &Band::default_for(10.0, 500), &t, 3).unwrap();
        assert!((4.0 * c.variance_m2().sqrt() - 1.0).abs() < 1e-12);
        // The IEC normalisation is within about 1 % of Hs²/16 over a wide band.
        assert!(
            (c.variance_scale - 1.0).abs() < 0.05,
            "{}",
            c.variance_scale
        );
        // 0.05 … 0.3 Hz on the 1/220 s grid: k = 11 … 66.
        assert_eq!(c.grid.harmonics, 11..=66);
        assert_eq!((c.len(), c.grid.stride), (56, 1));
        for (j, f) in c.freq_hz.iter().enumerate() {
            assert!((f * 220.0 - (11 + j) as f64).abs() < 1e-9, "{f}");
        }
        // Deterministic amplitudes: each is √(2 S Δf) times the one rescale.
        for (f, a) in c.freq_hz.iter().zip(&c.amplitude_m) {
            let expected = (2.0 * c.variance_scale * sea().density(*f) * c.df_hz).sqrt();
            assert!((a - expected).abs() < 1e-12 * expected.max(1e-300));
        }
    }

    #[test]
    fn more_grid_frequencies_than_the_cap_take_every_mth() {
        let t = timing(3600.0, 10.0, 0.0);
        // 0.05 … 0.3 Hz over 3600 s: k = 180 … 1080, 901 frequencies; at most 300: every 4th.
        let c = Components::jonswap(&sea(), &Band::default_for(10.0, 300), &t, 3).unwrap();
        assert_eq!(c.grid.stride, 4);
        assert_eq!(c.grid.harmonics, 45..=270);
        assert!(c.len() <= 300);
        assert!((c.df_hz - 4.0 / 3600.0).abs() < 1e-15);
        let x = &synthesize(&c, &[ComponentResponse::identity(c.len())], &t)[0];
        let m0 = non_ramp_variance(x, &t);
        assert!((m0 - 1.0 / 16.0).abs() < 1e-9, "{m0}");
        // The series repeats every 900 s.
        assert!((x[100] - x[100 + 9000]).abs() < 1e-9);
    }

    #[test]
    fn a_span_without_grid_frequencies_is_refused_naming_the_duration() {
        let t = timing(20.0, 10.0, 10.0);
        let err = Components::jonswap(&sea(), &Band::default_for(10.0, 100), &t, 1).unwrap_err();
        assert!(err.to_string().starts_with("--duration 20:"), "{err}");
        let t = timing(12.0, 10.0, 0.0);
        // 0.05 … 0.3 Hz over 12 s: k/12 for k = 1 … 3 fits.
        let c = Components::jonswap(&sea(), &Band::default_for(10.0, 100), &t, 1).unwrap();
        assert_eq!(c.grid.harmonics, 1..=3);
    }

    /// Over one period the samples of the grid sinusoids are orthogonal: the non-ramp variance is
    /// Σa²/2 to rounding, whatever the ramps, durations and rates.
    #[test]
    fn the_non_ramp_part_holds_exactly_the_components_variance() {
        for (d, rate, ramp) in [(240.0, 100.0, 10.0), (301.0, 7.0, 13.3), (1000.0, 2.0, 0.0)] {
            let t = timing(d, rate, ramp);
            let c = Components::jonswap(&sea(), &Band::default_for(10.0, 1000), &t, 9).unwrap();
            let x = &synthesize(&c, &[ComponentResponse::identity(c.len())], &t)[0];
            let m0 = non_ramp_variance(x, &t);
            assert!((m0 - c.variance_m2()).abs() < 1e-9, "{d} s: {m0}");
            let range = t.non_ramp();
            assert!((x[range.start] - x[range.end]).abs() < 1e-9, "{d} s");
        }
    }

    #[test]
    fn the_same_seed_gives_the_same_components_and_another_does_not() {
        let band = Band::default_for(10.0, 64);
        let t = timing(240.0, 10.0, 10.0);
        let a = Components::jonswap(&sea(), &band, &t, 11).unwrap();
        let b = Components::jonswap(&sea(), &band, &t, 11).unwrap();
        let c = Components::jonswap(&sea(), &band, &t, 12).unwrap();
        assert_eq!(a, b);
        assert_eq!(a.amplitude_m, c.amplitude_m);
        assert_ne!(a.phase_rad, c.phase_rad);
    }

    #[test]
    fn synthesis_by_rotation_matches_direct_cosines() {
        let timing = timing(60.0, 50.0, 0.0);
        let c = Components::jonswap(&sea(), &Band::default_for(10.0, 40), &timing, 5).unwrap();
        let series = synthesize(&c, &[ComponentResponse::identity(c.len())], &timing);
        for k in (0..timing.sample_count()).step_by(97) {
            let t = timing.time_s(k);
            let direct: f64 = (0..c.len())
                .map(|i| c.amplitude_m[i] * (2.0 * PI * c.freq_hz[i] * t + c.phase_rad[i]).cos())
                .sum();
            assert!((series[0][k] - direct).abs() < 1e-12, "t {t}");
        }
    }

    #[test]
    fn ramps_start_and_end_at_rest() {
        let timing = timing(120.0, 100.0, 10.0);
        let c = Components::jonswap(&sea(), &Band::default_for(10.0, 200), &timing, 9).unwrap();
        let x = &synthesize(&c, &[ComponentResponse::identity(c.len())], &timing)[0];
        let n = x.len();
        assert_eq!(n, 12_001);
        assert_eq!(x[0], 0.0);
        assert!(x[n - 1].abs() < 1e-15);
        let dt = 0.01;
        // Velocity at the ends, one-sided: of order dt (the ramp's slope is zero there).
        assert!(((x[1] - x[0]) / dt).abs() < 1e-3);
        assert!(((x[n - 1] - x[n - 2]) / dt).abs() < 1e-3);
        assert!(max_abs(&x[n / 3..2 * n / 3]) > 0.3);
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(24))]
        /// Any valid sea, band and timing: exact Hs, rest at both ends, finite samples.
        #[test]
        fn any_valid_options_give_a_ramped_finite_series(
            hs_m in 0.1f64..5.0,
            tp_s in 3.0f64..15.0,
            gamma in 1.0f64..7.0,
            components in 1usize..200,
            seed in proptest::prelude::any::<u64>(),
            duration_s in 40.0f64..90.0,
            ramp_fraction in 0.01f64..0.3,
        ) {
            let spectrum = Jonswap { hs_m, tp_s, gamma };
            let band = Band::default_for(tp_s, components);
            let timing = Timing { duration_s, rate_hz: 20.0, ramp_s: ramp_fraction * duration_s };
            timing.validate().unwrap();
            let c = Components::jonswap(&spectrum, &band, &timing, seed).unwrap();
            proptest::prop_assert!(c.len() <= components);
            proptest::prop_assert!((4.0 * c.variance_m2().sqrt() - hs_m).abs() < 1e-9 * hs_m);
            let x = &synthesize(&c, &[ComponentResponse::identity(c.len())], &timing)[0];
            proptest::prop_assert_eq!(x.len(), timing.sample_count());
            proptest::prop_assert!(x.iter().all(|v| v.is_finite()));
            proptest::prop_assert_eq!(x[0], 0.0);
            proptest::prop_assert!(x[x.len() - 1].abs() < 1e-9 * hs_m);
            let m0 = non_ramp_variance(x, &timing);
            proptest::prop_assert!((m0 - c.variance_m2()).abs() < 1e-9 * c.variance_m2());
        }
    }

    #[test]
    fn bad_options_are_named() {
        let bad = Jonswap {
            hs_m: -1.0,
            ..sea()
        };
        let t = timing(240.0, 10.0, 10.0);
        let err = Components::jonswap(&bad, &Band::default_for(10.0, 10), &t, 1).unwrap_err();
        assert!(err.to_string().starts_with("--hs -1"), "{err}");
        for tp_s in [0.0, -3.0, f64::NAN] {
            let bad = Jonswap { tp_s, ..sea() };
            let err = validate_spectrum(&bad).unwrap_err().to_string();
            assert!(
                err.starts_with(&format!("--tp {tp_s}: must be a positive")),
                "{err}"
            );
        }
        let timing = timing(10.0, 100.0, 6.0);
        assert!(
            timing
                .validate()
                .unwrap_err()
                .to_string()
                .contains("--ramp")
        );
        let band = Band::default_for(10.0, 10);
        assert!(
            band.validate(0.5)
                .unwrap_err()
                .to_string()
                .contains("--f-max")
        );
    }
}
