//! Where the surrogate hangs: its attachment is fixed in the world, placed from the mechanism so
//! that Δr/Δz has the configured ratio (0.46) when the platform is at the bottom of its heave range
//! and level (the paper's placement, sec. 3.1).
//!
//! The attachment is at height `attachment_height_m`, at horizontal distance Δr = ratio·Δz from the
//! reel exit of the bottom pose, in the direction `azimuth_rad` (from world +x towards +y), where
//! Δz = attachment height − reel exit height at the bottom pose.

use super::config::SiteConfig;
use super::types::PlantError;
use crate::psr::{Mechanism, PlatformTarget};

/// The surrogate's placement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Site {
    /// The surrogate's tether attachment, world [m].
    pub attachment_m: [f64; 3],
    /// The reel exit at the bottom of the heave range (level), world [m].
    pub bottom_reel_exit_m: [f64; 3],
    /// Δz at the bottom of the range [m].
    pub bottom_dz_m: f64,
    /// Δr at the bottom of the range [m].
    pub bottom_dr_m: f64,
    /// Direction of the attachment from the reel exit [rad].
    pub azimuth_rad: f64,
}

impl Site {
    /// Places the surrogate for `mechanism`.
    pub fn place(mechanism: &Mechanism, config: &SiteConfig) -> Result<Site, PlantError> {
        let bottom = PlatformTarget {
            heave_m: config.bottom_heave_m,
            pitch_rad: 0.0,
            roll_rad: 0.0,
        };
        let ik = mechanism.inverse(&bottom).map_err(|e| {
            PlantError::Setup(format!(
                "bottom of the heave range {bottom:?} is unreachable: {e}"
            ))
        })?;
        let exit = mechanism.reel_exit_world_m(&ik.pose);
        let dz = config.attachment_height_m - exit.z;
        if dz <= 0.0 {
            return Err(PlantError::Setup(format!(
                "the attachment ({} m) must be above the reel exit at the bottom of the range ({:.3} m)",
                config.attachment_height_m, exit.z
            )));
        }
        let dr = config.dr_over_dz_at_bottom * dz;
        let (sin, cos) = config.azimuth_rad.sin_cos();
        Ok(Site {
            attachment_m: [
                exit.x + dr * cos,
                exit.y + dr * sin,
                config.attachment_height_m,
            ],
            bottom_reel_exit_m: [exit.x, exit.y, exit.z],
            bottom_dz_m: dz,
            bottom_dr_m: dr,
            azimuth_rad: config.azimuth_rad,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn test_mechanism() -> Mechanism {
        crate::plant::tests::mechanism()
    }

    #[test]
    fn ratio_is_0_46_at_the_bottom_of_the_range() {
        let m = test_mechanism();
        let c = SiteConfig::default();
        let site = Site::place(&m, &c).unwrap();
        // Recompute independently from the bottom pose's reel exit.
        let ik = m
            .inverse(&PlatformTarget {
                heave_m: -1.1,
                pitch_rad: 0.0,
                roll_rad: 0.0,
            })
            .unwrap();
        let exit = m.reel_exit_world_m(&ik.pose);
        let dz = site.attachment_m[2] - exit.z;
        let dr = (site.attachment_m[0] - exit.x).hypot(site.attachment_m[1] - exit.y);
        assert!((dr / dz - 0.46).abs() < 1e-12, "{}", dr / dz);
        assert_eq!(site.attachment_m[2], 6.8);
        assert!((site.bottom_dz_m - dz).abs() < 1e-12 && (site.bottom_dr_m - dr).abs() < 1e-12);
    }

    #[test]
    fn attachment_below_the_reel_is_refused() {
        let c = SiteConfig {
            attachment_height_m: 0.1,
            ..SiteConfig::default()
        };
        assert!(matches!(
            Site::place(&test_mechanism(), &c),
            Err(PlantError::Setup(_))
        ));
    }
}
