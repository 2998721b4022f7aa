//! The `[mechanism]` section of `profiles/rig.toml`: the 3-PSR geometry and its limits.
//!
//! Lengths in metres, angles in degrees (`_deg`, this is a human-edited file), speeds in m/s,
//! accelerations in m/s². [`MechanismConfig::validate`] checks every number; the [`Mechanism`]
//! built from it works in radians.
//!
//! [`Mechanism`]: super::Mechanism

use serde::Deserialize;

use crate::config::{InvalidValue, Validate, non_negative, positive};

/// Which of the two assembly branches of each leg the mechanism uses: the slider (S joint) below
/// or above the platform's revolute joint. The branch never changes while the rig runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SliderBranch {
    /// The slider sits below the platform joint: the links rise from the rails to the platform.
    Below,
    /// The slider sits above the platform joint: the platform hangs from the links.
    Above,
}

impl SliderBranch {
    /// +1 for [`SliderBranch::Above`], −1 for [`SliderBranch::Below`]: the sign of the slider's
    /// height above its platform joint.
    pub fn sign(self) -> f64 {
        match self {
            SliderBranch::Above => 1.0,
            SliderBranch::Below => -1.0,
        }
    }
}

/// The `[mechanism]` table: geometry, branch, mast, reel exit and the `[mechanism.limits]` table.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MechanismConfig {
    /// Radius of the circle of the three vertical rails about the world origin (m).
    pub rail_radius_m: f64,
    /// Azimuth of each rail about world z from +x (deg); nominally `[0, 120, 240]`.
    pub rail_angle_deg: [f64; 3],
    /// Radius of the circle of the platform's revolute joints in the platform frame (m).
    pub platform_radius_m: f64,
    /// Azimuth of each platform revolute joint in the platform frame (deg); nominally
    /// `[0, 120, 240]`. Each joint's axis is tangent to the platform circle.
    pub platform_joint_angle_deg: [f64; 3],
    /// Distance between the centres of the S joint and the R joint of each link (m).
    pub link_length_m: f64,
    /// Assembly branch: `"below"` (slider below the platform joint) or `"above"`.
    pub slider_branch: SliderBranch,
    /// Height of the dGPS base antenna (mast top) above the centre of slider 1's S joint (m).
    pub mast_height_m: f64,
    /// The reel's tether exit point in the platform frame (m): `[x, y, z]`, z along the platform
    /// normal.
    pub reel_exit_platform_m: [f64; 3],
    /// The rate at which the controller streams slider setpoints (Hz); profiles are interpolated
    /// to it, and the rate check uses its finite differences.
    pub setpoint_rate_hz: f64,
    /// Travel, speed, acceleration and joint-angle limits.
    pub limits: LimitsConfig,
}

/// The `[mechanism.limits]` table.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimitsConfig {
    /// Lowest allowed slider position: height of the S joint centre above the floor (m).
    pub travel_min_m: f64,
    /// Highest allowed slider position (m).
    pub travel_max_m: f64,
    /// Largest allowed slider speed (m/s).
    pub max_speed_mps: f64,
    /// Largest allowed slider acceleration (m/s²).
    pub max_accel_mps2: f64,
    /// Largest angle between a link and its rail (the vertical) at the S joint (deg).
    pub s_joint_max_deg: f64,
    /// Smallest signed angle of a link from the platform normal in its R joint's plane (deg;
    /// positive when the link leans outwards, towards its rail).
    pub r_joint_min_deg: f64,
    /// Largest signed R joint angle (deg).
    pub r_joint_max_deg: f64,
}

fn finite(key: &str, value: f64) -> Result<(), InvalidValue> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(InvalidValue::new(
            key,
            format!("must be a finite number, got {value}"),
        ))
    }
}

fn angles(key: &str, values: &[f64; 3]) -> Result<(), InvalidValue> {
    for (i, v) in values.iter().enumerate() {
        finite(&format!("{key}[{i}]"), *v)?;
    }
    Ok(())
}

impl Validate for MechanismConfig {
    fn validate(&self) -> Result<(), InvalidValue> {
        let k = |name: &str| format!("mechanism.{name}");
        positive(&k("rail_radius_m"), self.rail_radius_m)?;
        positive(&k("platform_radius_m"), self.platform_radius_m)?;
        positive(&k("link_length_m"), self.link_length_m)?;
        angles(&k("rail_angle_deg"), &self.rail_angle_deg)?;
        angles(
            &k("platform_joint_angle_deg"),
            &self.platform_joint_angle_deg,
        )?;
        non_negative(&k("mast_height_m"), self.mast_height_m)?;
        for (i, v) in self.reel_exit_platform_m.iter().enumerate() {
            finite(&k(&format!("reel_exit_platform_m[{i}]")), *v)?;
        }
        positive(&k("setpoint_rate_hz"), self.setpoint_rate_hz)?;
        let gap = (self.rail_radius_m - self.platform_radius_m).abs();
        if gap >= self.link_length_m {
            return Err(InvalidValue::new(
                k("link_length_m"),
                format!(
                    "must exceed |rail_radius_m − platform_radius_m| = {gap} m, or the links cannot reach the rails"
                ),
            ));
        }
        self.limits.validate()
    }
}

impl Validate for LimitsConfig {
    fn validate(&self) -> Result<(), InvalidValue> {
        let k = |name: &str| format!("mechanism.limits.{name}");
        finite(&k("travel_min_m"), self.travel_min_m)?;
        finite(&k("travel_max_m"), self.travel_max_m)?;
        if self.travel_max_m <= self.travel_min_m {
            return Err(InvalidValue::new(
                k("travel_max_m"),
                format!(
                    "must exceed travel_min_m = {} m, got {}",
                    self.travel_min_m, self.travel_max_m
                ),
            ));
        }
        positive(&k("max_speed_mps"), self.max_speed_mps)?;
        positive(&k("max_accel_mps2"), self.max_accel_mps2)?;
        if !(self.s_joint_max_deg > 0.0 && self.s_joint_max_deg <= 90.0) {
            return Err(InvalidValue::new(
                k("s_joint_max_deg"),
                format!("must be in (0, 90], got {}", self.s_joint_max_deg),
            ));
        }
        finite(&k("r_joint_min_deg"), self.r_joint_min_deg)?;
        finite(&k("r_joint_max_deg"), self.r_joint_max_deg)?;
        if !(self.r_joint_min_deg > -180.0 && self.r_joint_max_deg < 180.0) {
            return Err(InvalidValue::new(
                k("r_joint_min_deg"),
                "R joint limits must lie in (−180, 180)",
            ));
        }
        if self.r_joint_max_deg <= self.r_joint_min_deg {
            return Err(InvalidValue::new(
                k("r_joint_max_deg"),
                format!(
                    "must exceed r_joint_min_deg = {}, got {}",
                    self.r_joint_min_deg, self.r_joint_max_deg
                ),
            ));
        }
        Ok(())
    }
}

/// The limits in SI units and radians, as the checks use them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SliderLimits {
    /// Lowest allowed slider position (m).
    pub travel_min_m: f64,
    /// Highest allowed slider position (m).
    pub travel_max_m: f64,
    /// Largest allowed slider speed (m/s).
    pub max_speed_mps: f64,
    /// Largest allowed slider acceleration (m/s²).
    pub max_accel_mps2: f64,
    /// Largest link angle from the vertical at the S joint (rad).
    pub s_joint_max_rad: f64,
    /// Smallest signed R joint angle (rad).
    pub r_joint_min_rad: f64,
    /// Largest signed R joint angle (rad).
    pub r_joint_max_rad: f64,
}

impl From<&LimitsConfig> for SliderLimits {
    fn from(c: &LimitsConfig) -> Self {
        SliderLimits {
            travel_min_m: c.travel_min_m,
            travel_max_m: c.travel_max_m,
            max_speed_mps: c.max_speed_mps,
            max_accel_mps2: c.max_accel_mps2,
            s_joint_max_rad: c.s_joint_max_deg.to_radians(),
            r_joint_min_rad: c.r_joint_min_deg.to_radians(),
            r_joint_max_rad: c.r_joint_max_deg.to_radians(),
        }
    }
}
