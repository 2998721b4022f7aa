//! Wave spectra: the JONSWAP density, spectral moments and Welch's power spectral density.
//!
//! Units: frequency in Hz (not rad/s), heave in m, spectral density in m²/Hz (one-sided), so that
//! the zeroth moment m0 = ∫ S(f) df is the variance of the elevation (m²) and the significant
//! height is Hs = 4·√m0.
//!
//! [`jonswap_density`] is the IEC TS 62600-2 (Ed. 2, Annex C.2) form that MHKiT implements,
//! including its normalising factor C = 1 − 0.287·ln γ. With that factor 4·√m0 differs from the
//! nominal Hs by up to about 1 %; the generators rescale their components to the exact Hs
//! separately (see [`super::waves`]), the density itself is left exactly as the standard gives it.

use realfft::RealFftPlanner;

/// The parameters of a JONSWAP spectrum.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Jonswap {
    /// Nominal significant wave height (m).
    pub hs_m: f64,
    /// Peak period (s).
    pub tp_s: f64,
    /// Peak enhancement factor γ (1 gives Pierson–Moskowitz); 3.3 is the usual North Sea value.
    pub gamma: f64,
}

/// Spectral width below the peak (f ≤ fp).
pub const SIGMA_BELOW: f64 = 0.07;
/// Spectral width above the peak (f > fp).
pub const SIGMA_ABOVE: f64 = 0.09;

impl Jonswap {
    /// The peak frequency fp = 1/Tp (Hz).
    pub fn peak_hz(&self) -> f64 {
        1.0 / self.tp_s
    }

    /// The spectral density S(f) (m²/Hz) at `f_hz`; zero for f ≤ 0.
    pub fn density(&self, f_hz: f64) -> f64 {
        jonswap_density(self, f_hz)
    }
}

/// JONSWAP spectral density S(f) in m²/Hz, IEC TS 62600-2 form (as MHKiT 1.1.2):
///
/// S(f) = C · (5/16) Hs² fp⁴ f⁻⁵ exp(−(5/4)(fp/f)⁴) · γ^exp(−(f − fp)² / (2σ²fp²)),
/// C = 1 − 0.287 ln γ, σ = 0.07 for f ≤ fp and 0.09 above. Zero for f ≤ 0.
pub fn jonswap_density(spec: &Jonswap, f_hz: f64) -> f64 {
    if f_hz <= 0.0 {
        return 0.0;
    }
    let fp = spec.peak_hz();
    let b_pm = 1.25 * fp.powi(4);
    let a_pm = b_pm * (spec.hs_m / 2.0).powi(2);
    let pierson_moskowitz = a_pm * f_hz.powi(-5) * (-b_pm * f_hz.powi(-4)).exp();
    let sigma = if f_hz <= fp { SIGMA_BELOW } else { SIGMA_ABOVE };
    let peak_shape = spec
        .gamma
        .powf((-(f_hz - fp).powi(2) / (2.0 * sigma * sigma * fp * fp)).exp());
    let normalising = 1.0 - 0.287 * spec.gamma.ln();
    normalising * pierson_moskowitz * peak_shape
}

/// A one-sided power spectral density on a uniform frequency grid.
#[derive(Clone, Debug, PartialEq)]
pub struct Psd {
    /// Frequency spacing (Hz); bin k is at k·df_hz.
    pub df_hz: f64,
    /// Density per bin (unit²/Hz), from 0 Hz to the Nyquist frequency.
    pub density: Vec<f64>,
}

impl Psd {
    /// The frequency of bin `k` (Hz).
    pub fn freq_hz(&self, k: usize) -> f64 {
        k as f64 * self.df_hz
    }

    /// The zeroth moment m0 = Σ S df (unit²), the variance.
    pub fn m0(&self) -> f64 {
        self.density.iter().sum::<f64>() * self.df_hz
    }

    /// The frequency of the highest bin above 0 Hz, refined by a parabola through it and its two
    /// neighbours (Hz). `None` when the spectrum is all zero or too short.
    pub fn peak_hz(&self) -> Option<f64> {
        let (k, &peak) = self
            .density
            .iter()
            .enumerate()
            .skip(1)
            .max_by(|a, b| a.1.total_cmp(b.1))?;
        if peak <= 0.0 {
            return None;
        }
        let offset = match (self.density.get(k - 1), self.density.get(k + 1)) {
            (Some(&lo), Some(&hi)) if k > 1 => {
                let curvature = lo - 2.0 * peak + hi;
                if curvature < 0.0 {
                    0.5 * (lo - hi) / curvature
                } else {
                    0.0
                }
            }
            _ => 0.0,
        };
        Some((k as f64 + offset) * self.df_hz)
    }
}

/// Welch's PSD estimate: Hann-windowed segments of `segment_len` samples overlapping by half,
/// each with its mean removed, averaged periodograms scaled to a one-sided density (as
/// `scipy.signal.welch` with its defaults). A series shorter than one segment is analysed as one
/// segment of its own length. Returns `None` for fewer than 4 samples or a non-positive rate.
pub fn welch(series: &[f64], rate_hz: f64, segment_len: usize) -> Option<Psd> {
    let n = segment_len.min(series.len());
    if n < 4 || rate_hz <= 0.0 || !rate_hz.is_finite() {
        return None;
    }
    let window: Vec<f64> = (0..n)
        .map(|i| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / n as f64).cos())
        .collect();
    let window_power: f64 = window.iter().map(|w| w * w).sum();
    let fft = RealFftPlanner::<f64>::new().plan_fft_forward(n);
    let mut input = fft.make_input_vec();
    let mut output = fft.make_output_vec();
    let mut density = vec![0.0; n / 2 + 1];
    let step = (n / 2).max(1);
    let mut segments = 0usize;
    let mut start = 0;
    while start + n <= series.len() {
        let segment = &series[start..start + n];
        let mean = segment.iter().sum::<f64>() / n as f64;
        for ((x, &s), &w) in input.iter_mut().zip(segment).zip(&window) {
            *x = (s - mean) * w;
        }
        fft.process(&mut input, &mut output).ok()?;
        for (d, c) in density.iter_mut().zip(&output) {
            *d += c.norm_sqr();
        }
        segments += 1;
        start += step;
    }
    let scale = 1.0 / (rate_hz * window_power * segments as f64);
    let last = density.len() - 1;
    for (k, d) in density.iter_mut().enumerate() {
        let one_sided = if k == 0 || (n.is_multiple_of(2) && k == last) {
            1.0
        } else {
            2.0
        };
        *d *= scale * one_sided;
    }
    Some(Psd {
        df_hz: rate_hz / n as f64,
        density,
    })
}

/// The segment length used for profile statistics: the largest power of two that is at most half
/// the series (so at least three half-overlapping segments), capped at 2¹⁶, at least 16 (or the
/// whole series when shorter).
pub fn default_segment_len(len: usize) -> usize {
    let mut n = 16usize;
    while n * 2 <= 1 << 16 && n * 4 <= len {
        n *= 2;
    }
    n.min(len)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every row of the MHKiT fixture, to 1e-9 relative (or 1e-300 absolute for underflow).
    #[test]
    fn jonswap_density_matches_mhkit_fixture() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/fixtures/jonswap.csv");
        let text = std::fs::read_to_string(path).expect("fixture jonswap.csv");
        let mut rows = 0;
        let mut worst = 0.0f64;
        for line in text.lines().filter(|l| !l.starts_with('#')).skip(1) {
            let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
            let spec = Jonswap {
                hs_m: v[0],
                tp_s: v[1],
                gamma: v[2],
            };
            let ours = jonswap_density(&spec, v[3]);
            let theirs = v[4];
            let err = (ours - theirs).abs();
            assert!(
                err <= 1e-9 * theirs.abs() || err < 1e-300,
                "Hs {} Tp {} γ {} f {}: ours {ours:e}, MHKiT {theirs:e}",
                v[0],
                v[1],
                v[2],
                v[3]
            );
            if theirs > 1e-12 {
                worst = worst.max(err / theirs);
            }
            rows += 1;
        }
        assert!(rows > 500, "only {rows} rows read");
        eprintln!("jonswap fixture: {rows} rows, worst relative error {worst:e}");
    }

    #[test]
    fn density_is_zero_at_and_below_zero_frequency() {
        let spec = Jonswap {
            hs_m: 1.0,
            tp_s: 10.0,
            gamma: 3.3,
        };
        assert_eq!(jonswap_density(&spec, 0.0), 0.0);
        assert_eq!(jonswap_density(&spec, -1.0), 0.0);
    }

    #[test]
    fn welch_of_a_sinusoid_has_its_variance_and_frequency() {
        let rate_hz = 20.0;
        let f0 = 0.7;
        let amplitude = 1.5;
        let x: Vec<f64> = (0..40_000)
            .map(|i| amplitude * (2.0 * std::f64::consts::PI * f0 * i as f64 / rate_hz).sin())
            .collect();
        let psd = welch(&x, rate_hz, 4096).unwrap();
        let variance = amplitude * amplitude / 2.0;
        assert!(
            (psd.m0() - variance).abs() < 0.01 * variance,
            "{}",
            psd.m0()
        );
        assert!((psd.peak_hz().unwrap() - f0).abs() < psd.df_hz / 2.0);
    }

    #[test]
    fn welch_of_white_noise_is_flat_at_its_variance_over_nyquist() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let x: Vec<f64> = (0..65_536).map(|_| rng.random_range(-1.0..1.0)).collect();
        let psd = welch(&x, 10.0, 1024).unwrap();
        // Uniform(-1,1) has variance 1/3, spread over 0..5 Hz.
        assert!((psd.m0() - 1.0 / 3.0).abs() < 0.01, "{}", psd.m0());
        let level = psd.density[100..400].iter().sum::<f64>() / 300.0;
        assert!((level - 1.0 / 15.0).abs() < 0.003, "{level}");
    }

    #[test]
    fn welch_rejects_degenerate_input() {
        assert!(welch(&[1.0, 2.0], 10.0, 256).is_none());
        assert!(welch(&[0.0; 100], 0.0, 64).is_none());
        assert!(welch(&[0.0; 100], 10.0, 64).unwrap().peak_hz().is_none());
    }
}
