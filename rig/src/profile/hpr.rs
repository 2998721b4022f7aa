//! The heave-pitch-roll generator: a small boat's coupled motion in a JONSWAP sea.
//!
//! The same random-phase wave components (see [`super::waves`]) drive all three degrees of freedom
//! through the boat's response table ([`super::response`]): component i contributes
//! aᵢ·|H_d(fᵢ)|·cos(2π fᵢ t + φᵢ + θ_d(fᵢ)) to DOF d. After the cosine ramps each DOF is scaled on
//! its own so that its largest absolute value hits its target: |heave| ≤ range/2 (heave is about
//! the neutral height, so the range stays within the mechanism's ±range/2), |pitch| = max pitch,
//! |roll| = max roll. The per-DOF scaling keeps each DOF's spectrum shape and the phase relations
//! between the DOFs; it changes their amplitude ratios, which the mechanism's limits set instead.
//! Heave in m, angles in rad inside (degrees in files and options).

use super::jonswap::{realised_heave_hs, realised_line, sea_lines, stored_with_stats};
use super::response::{Dof, ResponseTable};
use super::spectrum::Jonswap;
use super::stats::ProfileStats;
use super::waves::{
    Band, ComponentResponse, Components, GenerateError, Timing, require, scale_to_peak, synthesize,
    validate_spectrum,
};
use super::{Profile, ProfileSample};

/// Targets for the largest motion of each degree of freedom.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HprTargets {
    /// Heave range (m); heave is scaled to max |heave| = range / 2.
    pub max_heave_range_m: f64,
    /// Largest |pitch| (rad).
    pub max_pitch_rad: f64,
    /// Largest |roll| (rad).
    pub max_roll_rad: f64,
}

/// The options of the heave-pitch-roll generator.
#[derive(Clone, Debug, PartialEq)]
pub struct HprOptions {
    /// The sea.
    pub spectrum: Jonswap,
    /// Duration, rate, ramps.
    pub timing: Timing,
    /// Frequency band and number of sinusoids.
    pub band: Band,
    /// The seed of the phases.
    pub seed: u64,
    /// The targets the DOFs are scaled to.
    pub targets: HprTargets,
    /// The boat's response.
    pub response: ResponseTable,
    /// Where the response table came from (for the metadata).
    pub response_name: String,
}

/// A generated heave-pitch-roll profile.
#[derive(Clone, Debug, PartialEq)]
pub struct GeneratedHpr {
    /// The profile, with metadata.
    pub profile: Profile,
    /// The factors applied to heave, pitch and roll to hit the targets.
    pub scales: [f64; 3],
    /// The profile's statistics.
    pub stats: ProfileStats,
}

impl HprTargets {
    fn validate(&self) -> Result<(), GenerateError> {
        require(
            self.max_heave_range_m.is_finite() && (0.0..=10.0).contains(&self.max_heave_range_m),
            "max-heave-range",
            self.max_heave_range_m,
            "must be 0 to 10 m",
        )?;
        for (option, value) in [
            ("max-pitch", self.max_pitch_rad),
            ("max-roll", self.max_roll_rad),
        ] {
            require(
                value.is_finite() && (0.0..=60f64.to_radians()).contains(&value),
                option,
                value.to_degrees(),
                "must be 0 to 60 degrees",
            )?;
        }
        Ok(())
    }
}

/// Generates a heave-pitch-roll profile.
pub fn generate(options: &HprOptions) -> Result<GeneratedHpr, GenerateError> {
    // The sea first: the band's defaults derive from --tp, so a bad --tp must be named as such.
    validate_spectrum(&options.spectrum)?;
    options.timing.validate()?;
    options.band.validate(options.timing.rate_hz)?;
    options.targets.validate()?;
    let components = Components::jonswap(
        &options.spectrum,
        &options.band,
        &options.timing,
        options.seed,
    )?;
    let responses: Vec<ComponentResponse> = [Dof::Heave, Dof::Pitch, Dof::Roll]
        .iter()
        .map(|&dof| {
            let raos = components
                .freq_hz
                .iter()
                .map(|&f| options.response.at(dof, f));
            let (gain, phase_rad) = raos.map(|r| (r.gain, r.phase_deg.to_radians())).unzip();
            ComponentResponse { gain, phase_rad }
        })
        .collect();
    let mut series = synthesize(&components, &responses, &options.timing);
    let t = &options.targets;
    let peaks = [
        t.max_heave_range_m / 2.0,
        t.max_pitch_rad.to_degrees(),
        t.max_roll_rad.to_degrees(),
    ];
    let mut scales = [0.0; 3];
    for ((s, x), peak) in scales.iter_mut().zip(&mut series).zip(peaks) {
        *s = scale_to_peak(x, peak);
    }
    let samples = (0..options.timing.sample_count())
        .map(|k| ProfileSample {
            t_s: options.timing.time_s(k),
            heave_m: series[0][k],
            pitch_rad: series[1][k].to_radians(),
            roll_rad: series[2][k].to_radians(),
        })
        .collect();
    let (mut profile, stats) = stored_with_stats(samples);
    let mut lines = vec!["generator: hpr (heave, pitch and roll of a small boat)".to_owned()];
    lines.extend(sea_lines(&components, &options.timing, options.seed));
    lines.push(format!("response: {}", options.response_name));
    lines.push(format!(
        "scaling: heave x{:.6} to max |heave| {:.4} m (range target {} m), pitch x{:.6} to {:.4} deg, roll x{:.6} to {:.4} deg",
        scales[0],
        peaks[0],
        t.max_heave_range_m,
        scales[1],
        peaks[1],
        scales[2],
        peaks[2]
    ));
    let realised_hs_m = realised_heave_hs(&profile, &options.timing);
    lines.push(realised_line(&options.timing, realised_hs_m));
    lines.extend(stats.lines().into_iter().map(|l| format!("stats {l}")));
    profile.metadata = lines;
    Ok(GeneratedHpr {
        profile,
        scales,
        stats,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) fn options(seed: u64) -> HprOptions {
        HprOptions {
            spectrum: Jonswap {
                hs_m: 1.9,
                tp_s: 8.5,
                gamma: 3.3,
            },
            timing: Timing {
                duration_s: 120.0,
                rate_hz: 50.0,
                ramp_s: 10.0,
            },
            band: Band::default_for(8.5, 300),
            seed,
            targets: HprTargets {
                max_heave_range_m: 2.2,
                max_pitch_rad: 18f64.to_radians(),
                max_roll_rad: 21f64.to_radians(),
            },
            response: ResponseTable::default_table(),
            response_name: "default".into(),
        }
    }

    #[test]
    fn hits_its_targets_and_rests_at_the_ends() {
        let g = generate(&options(1)).unwrap();
        let s = &g.stats;
        assert!((s.heave.max_abs() - 1.1).abs() < 1e-12);
        assert!(s.heave.range() <= 2.2 + 1e-12);
        assert!((s.pitch.max_abs() - 18f64.to_radians()).abs() < 1e-12);
        assert!((s.roll.max_abs() - 21f64.to_radians()).abs() < 1e-12);
        let first = g.profile.samples[0];
        let last = *g.profile.samples.last().unwrap();
        for x in [first, last] {
            assert!(
                x.heave_m.abs() < 1e-12 && x.pitch_rad.abs() < 1e-12 && x.roll_rad.abs() < 1e-12
            );
        }
    }

    #[test]
    fn roll_follows_its_resonance_and_pitch_leads_heave() {
        let mut o = options(2);
        o.timing.duration_s = 1200.0;
        o.timing.ramp_s = 0.0;
        let g = generate(&o).unwrap();
        let rate = o.timing.rate_hz;
        let series = |f: fn(&ProfileSample) -> f64| -> Vec<f64> {
            g.profile.samples.iter().map(f).collect()
        };
        let roll = series(|s| s.roll_rad);
        let psd = crate::profile::spectrum::welch(&roll, rate, 8192).unwrap();
        let peak = psd.peak_hz().unwrap();
        // The roll spectrum peaks between the wave peak (0.118 Hz) and the resonance (0.16 Hz).
        assert!(peak > 0.12 && peak < 0.17, "roll peak {peak} Hz");
        // Pitch ~ slope leads heave by roughly a quarter period: correlation near zero at lag 0.
        let heave = series(|s| s.heave_m);
        let pitch = series(|s| s.pitch_rad);
        let corr = correlation(&heave, &pitch);
        assert!(corr.abs() < 0.6, "corr {corr}");
    }

    fn correlation(a: &[f64], b: &[f64]) -> f64 {
        let dot = |x: &[f64], y: &[f64]| x.iter().zip(y).map(|(p, q)| p * q).sum::<f64>();
        dot(a, b) / (dot(a, a) * dot(b, b)).sqrt()
    }

    #[test]
    fn seeds_differ_and_repeat() {
        let a = generate(&options(3)).unwrap().profile.to_csv();
        assert_eq!(a, generate(&options(3)).unwrap().profile.to_csv());
        assert_ne!(a, generate(&options(4)).unwrap().profile.to_csv());
    }

    #[test]
    fn bad_targets_are_named() {
        let mut o = options(1);
        o.targets.max_roll_rad = 90f64.to_radians();
        let e = generate(&o).unwrap_err().to_string();
        assert!(e.starts_with("--max-roll 90"), "{e}");
    }
}
