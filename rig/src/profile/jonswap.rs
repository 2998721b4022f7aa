//! The heave-only generator: a JONSWAP sea as a sum of random-phase sinusoids (see [`super::waves`]).
//!
//! Heave in m about the neutral height; pitch and roll are zero. The series is either left at the
//! exact Hs of its components (which, on the record's grid, is the Hs of its non-ramp part), or
//! scaled so that its largest |heave| (or max − min) equals a target: both are quantities of the
//! realised, stored series, and the spectrum it follows is then the rescaled target times the
//! square of that factor. The header's `realised:` line states the Hs the record holds.

use super::spectrum::Jonswap;
use super::stats::ProfileStats;
use super::waves::{
    Band, ComponentResponse, Components, GenerateError, Timing, non_ramp_variance, require,
    scale_to_peak, scale_to_range, synthesize, validate_spectrum,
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
    /// The seed of the phases.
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
    /// The stored heave's 4·√m0 over one period of the non-ramp part (m): the requested Hs
    /// without scaling, Hs times `heave_scale` with it.
    pub realised_hs_m: f64,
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
    // The sea first: the band's defaults derive from --tp, so a bad --tp must be named as such.
    validate_spectrum(&options.spectrum)?;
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
    let components = Components::jonswap(
        &options.spectrum,
        &options.band,
        &options.timing,
        options.seed,
    )?;
    let identity = ComponentResponse::identity(components.len());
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
    let realised_hs_m = realised_heave_hs(&profile, &options.timing);
    profile.metadata = metadata(options, &components, heave_scale, realised_hs_m, &stats);
    Ok(GeneratedHeave {
        profile,
        components,
        heave_scale,
        realised_hs_m,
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

/// The stored heave's significant height over one period of the non-ramp part (m):
/// 4·√(variance), the realised Hs the generators promise (see [`super::waves`]).
pub fn realised_heave_hs(profile: &Profile, timing: &Timing) -> f64 {
    let heave: Vec<f64> = profile.samples.iter().map(|s| s.heave_m).collect();
    4.0 * non_ramp_variance(&heave, timing).sqrt()
}

/// The header line stating the realised heave Hs and the span it is measured over.
pub fn realised_line(timing: &Timing, realised_hs_m: f64) -> String {
    let range = timing.non_ramp();
    format!(
        "realised: heave Hs = 4 sqrt(m0) over the non-ramp part (one period, t = {} to {} s) {:.4} m",
        timing.time_s(range.start),
        timing.time_s(range.end),
        realised_hs_m
    )
}

/// The sea, band and timing lines shared by the wave generators.
pub fn sea_lines(components: &Components, timing: &Timing, seed: u64) -> Vec<String> {
    let s = &components.spectrum;
    let b = &components.band;
    let g = &components.grid;
    vec![
        format!(
            "spectrum: JONSWAP, IEC TS 62600-2 form, hs {} m, tp {} s, gamma {}, sigma 0.07 below / 0.09 above the peak",
            s.hs_m, s.tp_s, s.gamma
        ),
        format!(
            "components: {} sinusoids at k/{} Hz for k = {} to {} step {} (the non-ramp span's own grid, spacing {:.6} Hz) inside {} to {} Hz, at most {}",
            components.len(),
            g.period_s,
            g.harmonics.start() * g.stride,
            g.harmonics.end() * g.stride,
            g.stride,
            components.df_hz,
            b.f_min_hz,
            b.f_max_hz,
            b.components
        ),
        format!(
            "amplitudes: sqrt(2 S(f) df), IEC density times {:.6} so that 4 sqrt(sum a^2/2) = hs",
            components.variance_scale
        ),
        format!(
            "timing: duration {} s, rate {} Hz, cosine ramps {} s in and out",
            timing.duration_s, timing.rate_hz, timing.ramp_s
        ),
        format!(
            "seed: {seed} (ChaCha8Rng::seed_from_u64; one phase per component, ascending frequency)"
        ),
    ]
}

fn metadata(
    options: &JonswapOptions,
    components: &Components,
    heave_scale: f64,
    realised_hs_m: f64,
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
    lines.push(realised_line(&options.timing, realised_hs_m));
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

    /// The variance of the stored heave over the non-ramp part: the samples from the first at or
    /// after the in-ramp's end up to (not including) the first of the out-ramp's last sample
    /// mirror, i.e. one period of the grid series.
    fn non_ramp_variance(g: &GeneratedHeave, timing: &Timing) -> f64 {
        let ramp = (timing.ramp_s * timing.rate_hz - 1e-9).ceil() as usize;
        let last = g.profile.samples.len() - 1;
        let x: Vec<f64> = g.profile.samples[ramp..last - ramp]
            .iter()
            .map(|s| s.heave_m)
            .collect();
        let mean = x.iter().sum::<f64>() / x.len() as f64;
        x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / x.len() as f64
    }

    /// The issue's example: `--hs 0.9 --tp 12 --gamma 5 --duration 1800 --seed 13` used to give
    /// a header Hs of 1.0037 m, and 0.942 m (+9.6 % in m0) over its non-ramp part, because its
    /// 1000 components sat closer than 1/duration (at 10 Hz here: the rate does not matter).
    #[test]
    fn the_issue_example_gets_the_hs_it_asks_for() {
        let timing = Timing {
            duration_s: 1800.0,
            rate_hz: 10.0,
            ramp_s: 10.0,
        };
        let options = JonswapOptions {
            spectrum: Jonswap {
                hs_m: 0.9,
                tp_s: 12.0,
                gamma: 5.0,
            },
            scaling: HeaveScaling::ExactHs,
            timing,
            band: Band::default_for(12.0, 1000),
            seed: 13,
        };
        let g = generate(&options).unwrap();
        let hs = 4.0 * non_ramp_variance(&g, &timing).sqrt();
        // Exact by construction (the non-ramp part is one period of the grid): far inside the
        // issue's 2 %, so a drift of a percent fails.
        assert!((hs - 0.9).abs() < 1e-3 * 0.9, "realised Hs {hs} m");
    }

    /// The Welch peak (Hz) of the non-ramp part, from one Hann segment over two of its periods.
    ///
    /// The series is exactly periodic over the non-ramp part, so two copies of it are the unramped
    /// series over two periods. A Hann segment of two whole periods puts component k in bin 2k
    /// with a quarter of its power and nothing of its neighbours (the Hann kernel vanishes two
    /// bins away): the estimate is the target itself. A segment that is not a whole number of
    /// periods (the record's default, or one 220 s segment) mixes neighbouring components with
    /// their random phases: over 300 random cases one segment of the non-ramp part missed 1/Tp by
    /// up to 16 % (37 beyond 5 %), the whole-record default by up to 9.5 % (15 beyond 5 %); that
    /// is the estimator's scatter on one realisation, not the series' spectrum.
    fn welch_peak_hz(g: &GeneratedHeave, timing: &Timing) -> f64 {
        let range = timing.non_ramp();
        let period: Vec<f64> = g.profile.samples[range].iter().map(|s| s.heave_m).collect();
        let two: Vec<f64> = period.iter().chain(&period).copied().collect();
        let psd = welch(&two, timing.rate_hz, two.len()).unwrap();
        // Bin width 1/(2P) ≤ 1/360 Hz (P ≥ 180 s): under 4 % of 1/Tp for Tp ≤ 14 s, and the
        // parabola through the top three bins refines the peak well inside a bin.
        psd.peak_hz().unwrap()
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(32))]
        /// Any duration 240–3600 s, γ 1–7, seed, Tp and Hs: the non-ramp part's m0 is within 2 %
        /// of (Hs/4)², its Welch peak within 5 % of 1/Tp, and the header says the realised Hs.
        #[test]
        fn realised_m0_and_peak_match_the_request(
            duration in 240u32..=3600,
            gamma in 1.0f64..=7.0,
            seed in proptest::prelude::any::<u64>(),
            tp_s in 4.0f64..=14.0,
            hs_m in 0.2f64..=4.0,
            ramp in 0u32..=30,
        ) {
            let timing = Timing {
                duration_s: f64::from(duration),
                rate_hz: 4.0,
                ramp_s: f64::from(ramp),
            };
            let options = JonswapOptions {
                spectrum: Jonswap { hs_m, tp_s, gamma },
                scaling: HeaveScaling::ExactHs,
                timing,
                band: Band::default_for(tp_s, 1000),
                seed,
            };
            let g = generate(&options).unwrap();
            let m0 = non_ramp_variance(&g, &timing);
            let wanted = (hs_m / 4.0).powi(2);
            proptest::prop_assert!(
                (m0 - wanted).abs() <= 1e-3 * wanted,
                "m0 {m0} vs {wanted} ({:+.2} %)", 100.0 * (m0 / wanted - 1.0)
            );
            proptest::prop_assert!((g.realised_hs_m - 4.0 * m0.sqrt()).abs() < 1e-9);
            let fp = welch_peak_hz(&g, &timing);
            proptest::prop_assert!(
                (fp * tp_s - 1.0).abs() <= 0.05,
                "Welch peak {fp} Hz vs 1/Tp {} Hz", 1.0 / tp_s
            );
        }
    }
}
