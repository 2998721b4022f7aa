//! The stationary and minimal-motion generators.
//!
//! Stationary: every sample zero (the platform holds its neutral pose). Minimal motion: the
//! heave-pitch-roll generator ([`super::hpr`]) with small targets — by default ±2 cm heave and
//! ±0.3° pitch and roll with a 10 s peak period, like the paper's minimal-motion trials (enough to
//! excite the estimator, too little to matter for the tether).

use super::hpr::{self, HprOptions, HprTargets};
use super::response::ResponseTable;
use super::spectrum::Jonswap;
use super::waves::{Band, GenerateError, Timing, require};
use super::{Profile, ProfileSample};

/// A stationary profile: zeros at `timing` (the ramp is ignored).
pub fn stationary(timing: &Timing) -> Result<Profile, GenerateError> {
    timing.validate()?;
    let samples = (0..timing.sample_count())
        .map(|k| ProfileSample {
            t_s: timing.time_s(k),
            heave_m: 0.0,
            pitch_rad: 0.0,
            roll_rad: 0.0,
        })
        .collect();
    Ok(Profile {
        metadata: vec![
            "generator: still (stationary: the platform holds its neutral pose)".to_owned(),
            format!(
                "timing: duration {} s, rate {} Hz",
                timing.duration_s, timing.rate_hz
            ),
            format!("stats samples: {}", timing.sample_count()),
        ],
        samples,
    })
}

/// The options of the minimal-motion generator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MinimalMotionOptions {
    /// Duration, rate, ramps.
    pub timing: Timing,
    /// Largest |heave| (m).
    pub heave_amplitude_m: f64,
    /// Largest |pitch| and |roll| (rad).
    pub angle_amplitude_rad: f64,
    /// Peak period of the underlying sea (s).
    pub tp_s: f64,
    /// Number of sinusoids.
    pub components: usize,
    /// The seed.
    pub seed: u64,
}

/// A minimal-motion profile.
pub fn minimal_motion(options: &MinimalMotionOptions) -> Result<Profile, GenerateError> {
    require(
        options.heave_amplitude_m.is_finite() && (0.0..=0.2).contains(&options.heave_amplitude_m),
        "heave-amplitude",
        options.heave_amplitude_m,
        "must be 0 to 0.2 m (minimal motion)",
    )?;
    require(
        options.angle_amplitude_rad.is_finite()
            && (0.0..=2f64.to_radians()).contains(&options.angle_amplitude_rad),
        "angle-amplitude",
        options.angle_amplitude_rad.to_degrees(),
        "must be 0 to 2 degrees (minimal motion)",
    )?;
    let spectrum = Jonswap {
        hs_m: 1.0,
        tp_s: options.tp_s,
        gamma: 3.3,
    };
    let hpr_options = HprOptions {
        spectrum,
        timing: options.timing,
        band: Band::default_for(options.tp_s, options.components),
        seed: options.seed,
        targets: HprTargets {
            max_heave_range_m: 2.0 * options.heave_amplitude_m,
            max_pitch_rad: options.angle_amplitude_rad,
            max_roll_rad: options.angle_amplitude_rad,
        },
        response: ResponseTable::default_table(),
        response_name: super::response::DEFAULT_NAME.to_owned(),
    };
    let mut profile = hpr::generate(&hpr_options)?.profile;
    profile.metadata[0] = "generator: still --minimal-motion (small slow motion through the hpr generator and the default response)".to_owned();
    Ok(profile)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn timing() -> Timing {
        Timing {
            duration_s: 60.0,
            rate_hz: 100.0,
            ramp_s: 5.0,
        }
    }

    #[test]
    fn stationary_is_all_zero() {
        let p = stationary(&timing()).unwrap();
        assert_eq!(p.samples.len(), 6001);
        assert!(
            p.samples
                .iter()
                .all(|s| s.heave_m == 0.0 && s.pitch_rad == 0.0 && s.roll_rad == 0.0)
        );
    }

    #[test]
    fn minimal_motion_is_small_and_moves() {
        let o = MinimalMotionOptions {
            timing: timing(),
            heave_amplitude_m: 0.02,
            angle_amplitude_rad: 0.3f64.to_radians(),
            tp_s: 10.0,
            components: 200,
            seed: 1,
        };
        let p = minimal_motion(&o).unwrap();
        let max =
            |f: fn(&ProfileSample) -> f64| p.samples.iter().fold(0.0f64, |m, s| m.max(f(s).abs()));
        assert!((max(|s| s.heave_m) - 0.02).abs() < 1e-12);
        assert!((max(|s| s.pitch_rad) - 0.3f64.to_radians()).abs() < 1e-12);
        assert!((max(|s| s.roll_rad) - 0.3f64.to_radians()).abs() < 1e-12);
        let bad = MinimalMotionOptions {
            heave_amplitude_m: 1.0,
            ..o
        };
        assert!(
            minimal_motion(&bad)
                .unwrap_err()
                .to_string()
                .contains("--heave-amplitude")
        );
    }
}
