//! The heave-only generator: a JONSWAP sea as a sum of random-phase sinusoids (see [`super::waves`]).
//!
//! Heave in m about the neutral height; pitch and roll are zero. The series is either left at the
//! exact Hs of its components, or scaled so that its largest |heave| equals a target peak amplitude
//! (the spectrum it follows is then the rescaled target times the square of that factor).

use super::spectrum::Jonswap;
use super::stats::ProfileStats;
use super::waves::{
    Band, ComponentResponse, Components, GenerateError, Timing, require, scale_to_peak,
    scale_to_range, synthesize,
};
use super::{Profile, ProfileSample};

/// How a heave series is scaled after synthesis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum HeaveScaling {
    /// Keep the components' exact Hs.
    ExactHs,
    /// Scale so that the largest |heave| is this (m).
    PeakAmplitude(f64),
    /// Scale so that max − min of heave is this (m).
    PeakToPeak(f64),
}

/// The options of the heave-only generator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JonswapOptions {
    /// The sea (Hs is the components' exact significant height before any peak scaling).
    pub spectrum: Jonswap,
    /// How the series is scaled after the ramps.
    pub scaling: HeaveScaling,
    /// Duration, rate, ramps.
    pub timing: Timing,
    /// Frequency band and number of sinusoids.
    pub band: Band,
    /// The seed of the phases and in-bin frequency offsets.
    pub seed: u64,
}

/// A generated heave profile and what it was made from.
#[derive(Clone, Debug, PartialEq)]
pub struct GeneratedHeave {
    /// The profile, with generator, parameter and statistics metadata.
    pub profile: Profile,
    /// The sinusoids (before peak scaling).
    pub components: Components,
    /// The factor applied to the series for the peak amplitude (1 without).
    pub heave_scale: f64,
    /// The profile's statistics.
    pub stats: ProfileStats,
}

impl GeneratedHeave {
    /// The spectral density the series follows (m²/Hz): the rescaled IEC target times the square
    /// of the peak-amplitude factor.
    pub fn target_density(&self, f_hz: f64) -> f64 {
        self.heave_scale * self.heave_scale * self.components.target_density(f_hz)
    }
}

/// Generates a heave-only profile.
pub fn generate(options: &JonswapOptions) -> Result<GeneratedHeave, GenerateError> {
    options.timing.validate()?;
    options.band.validate(options.timing.rate_hz)?;
    match options.scaling {
        HeaveScaling::ExactHs => {}
        HeaveScaling::PeakAmplitude(peak) => require(
            peak.is_finite() && peak > 0.0 && peak <= 10.0,
            "peak-amplitude",
            peak,
            "must be above 0 and at most 10 m",
        )?,
        HeaveScaling::PeakToPeak(height) => require(
            height.is_finite() && height > 0.0 && height <= 20.0,
            "peak-to-peak",
            height,
            "must be above 0 and at most 20 m",
        )?,
    }
    let components = Components::jonswap(&options.spectrum, &options.band, options.seed)?;
    let identity = ComponentResponse::identity(options.band.components);
    let mut heave = synthesize(&components, &[identity], &options.timing).remove(0);
    let heave_scale = match options.scaling {
        HeaveScaling::ExactHs => 1.0,
        HeaveScaling::PeakAmplitude(peak) => scale_to_peak(&mut heave, peak),
        HeaveScaling::PeakToPeak(height) => scale_to_range(&mut heave, height),
    };
    let samples = heave
        .iter()
        .enumerate()
        .map(|(k, &heave_m)| ProfileSample {
            t_s: options.timing.time_s(k),
            heave_m,
            pitch_rad: 0.0,
            roll_rad: 0.0,
        })
        .collect();
    let (mut profile, stats) = stored_with_stats(samples);
    profile.metadata = metadata(options, &components, heave_scale, &stats);
    Ok(GeneratedHeave {
        profile,
        components,
        heave_scale,
        stats,
    })
}

/// The generated samples as the file will store them (rounded as written, no metadata yet) and
/// the statistics of that stored profile, so that the statistics a generator writes into the
/// header are those of the file (shared by the wave generators).
pub(crate) fn stored_with_stats(samples: Vec<ProfileSample>) -> (Profile, ProfileStats) {
    let profile = Profile {
        metadata: Vec::new(),
        samples,
    }
    .as_stored();
    let stats = ProfileStats::of(&profile);
    (profile, stats)
}

/// The sea, band and timing lines shared by the wave generators.
pub fn sea_lines(components: &Components, timing: &Timing, seed: u64) -> Vec<String> {
    let s = &components.spectrum;
    let b = &components.band;
    vec![
        format!(
            "spectrum: JONSWAP, IEC TS 62600-2 form, hs {} m, tp {} s, gamma {}, sigma 0.07 below / 0.09 above the peak",
            s.hs_m, s.tp_s, s.gamma
        ),
        format!(
            "components: {} sinusoids over {} to {} Hz, one per {:.6} Hz bin at a random offset inside it",
            b.components, b.f_min_hz, b.f_max_hz, components.df_hz
        ),
        format!(
            "exact-Hs rescale: IEC density times {:.6} so that 4 sqrt(sum a^2/2) = hs",
            components.variance_scale
        ),
        format!(
            "timing: duration {} s, rate {} Hz, cosine ramps {} s in and out",
            timing.duration_s, timing.rate_hz, timing.ramp_s
        ),
        format!("seed: {seed} (ChaCha8Rng::seed_from_u64; in-bin offset then phase, bin by bin)"),
    ]
}

fn metadata(
    options: &JonswapOptions,
    components: &Components,
    heave_scale: f64,
    stats: &ProfileStats,
) -> Vec<String> {
    let mut lines = vec!["generator: jonswap (heave only; pitch and roll zero)".to_owned()];
    lines.extend(sea_lines(components, &options.timing, options.seed));
    lines.push(match options.scaling {
        HeaveScaling::PeakAmplitude(peak) => {
            format!("scaling: heave times {heave_scale:.6} so that max |heave| = {peak} m")
        }
        HeaveScaling::PeakToPeak(height) => {
            format!("scaling: heave times {heave_scale:.6} so that max - min of heave = {height} m")
        }
        HeaveScaling::ExactHs => "scaling: none (exact hs)".to_owned(),
    });
    lines.extend(stats.lines().into_iter().map(|l| format!("stats {l}")));
    lines
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::profile::spectrum::welch;

    fn options(seed: u64, scaling: HeaveScaling) -> JonswapOptions {
        JonswapOptions {
            spectrum: Jonswap {
                hs_m: 1.2,
                tp_s: 10.0,
                gamma: 3.3,
            },
            scaling,
            timing: Timing {
                duration_s: 14_400.0,
                rate_hz: 2.0,
                ramp_s: 0.0,
            },
            band: Band::default_for(10.0, 600),
            seed,
        }
    }

    /// m0 of the Welch spectrum within 3 % of the target's, the peak frequency within 5 %, for
    /// several seeds, with and without peak-amplitude scaling.
    #[test]
    fn series_spectrum_matches_its_target() {
        use HeaveScaling::*;
        for (seed, scaling) in [
            (1, ExactHs),
            (2, ExactHs),
            (3, PeakAmplitude(1.6)),
            (4, PeakToPeak(0.5)),
        ] {
            let g = generate(&options(seed, scaling)).unwrap();
            let heave: Vec<f64> = g.profile.samples.iter().map(|s| s.heave_m).collect();
            let psd = welch(&heave, 2.0, 1024).unwrap();
            let target_m0: f64 = (0..psd.density.len())
                .map(|k| g.target_density(psd.freq_hz(k)) * psd.df_hz)
                .sum();
            let m0 = psd.m0();
            assert!(
                (m0 - target_m0).abs() < 0.03 * target_m0,
                "seed {seed}: m0 {m0} vs target {target_m0}"
            );
            let fp = psd.peak_hz().unwrap();
            eprintln!("seed {seed}: m0 {m0:.6} vs target {target_m0:.6}, peak {fp:.5} Hz");
            assert!((fp - 0.1).abs() < 0.005, "seed {seed}: peak {fp} Hz");
            match scaling {
                PeakAmplitude(peak) => assert!((g.stats.heave.max_abs() - peak).abs() < 1e-12),
                // Each stored value is rounded to 1 µm.
                PeakToPeak(height) => assert!((g.stats.heave.range() - height).abs() <= 1e-6),
                ExactHs => assert_eq!(g.heave_scale, 1.0),
            }
        }
    }

    #[test]
    fn generation_is_deterministic_per_seed() {
        let mut o = options(5, HeaveScaling::PeakAmplitude(1.0));
        o.timing.duration_s = 120.0;
        o.band.components = 300;
        let a = generate(&o).unwrap().profile.to_csv();
        let b = generate(&o).unwrap().profile.to_csv();
        o.seed = 6;
        let c = generate(&o).unwrap().profile.to_csv();
        assert_eq!(a, b);
        assert_ne!(a, c);
    }

    #[test]
    fn ramped_profile_starts_and_ends_at_rest() {
        let mut o = options(8, HeaveScaling::PeakToPeak(1.6));
        o.timing = Timing {
            duration_s: 240.0,
            rate_hz: 100.0,
            ramp_s: 10.0,
        };
        o.band.components = 400;
        let g = generate(&o).unwrap();
        let s = &g.profile.samples;
        assert_eq!(s.len(), 24_001);
        assert_eq!(s[0].heave_m, 0.0);
        assert!(s[s.len() - 1].heave_m.abs() < 1e-12);
        assert!((s[s.len() - 1].t_s - 240.0).abs() < 1e-9);
        let v0 = (s[1].heave_m - s[0].heave_m) / 0.01;
        let v1 = (s[s.len() - 1].heave_m - s[s.len() - 2].heave_m) / 0.01;
        assert!(v0.abs() < 1e-3 && v1.abs() < 1e-3, "{v0} {v1}");
    }

    #[test]
    fn bad_peak_amplitude_is_rejected() {
        let err = generate(&options(1, HeaveScaling::PeakAmplitude(-2.0))).unwrap_err();
        assert!(err.to_string().contains("--peak-amplitude -2"), "{err}");
    }
}
