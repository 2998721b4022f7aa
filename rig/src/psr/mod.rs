//! # 3-PSR wave mechanism: geometry, inverse and forward kinematics, workspace and rate checks
//!
//! ## Geometry and frames
//!
//! World frame: z up, origin on the floor (z = 0) at the centre of the rail circle, x towards
//! rail 1. Three vertical rails stand at azimuths θᵢ (nominally 0°, 120°, 240°) on a circle of
//! radius `rail_radius_m`: rail i is the vertical line through Cᵢ = R_rail·(cos θᵢ, sin θᵢ). Each
//! rail carries an actuated slider (P) whose position hᵢ is the height of the centre of its
//! spherical joint (S) above the floor: Sᵢ = (Cᵢ, hᵢ). A rigid link of length L joins Sᵢ to a
//! revolute joint (R) on the platform at bᵢ = r_p·(cos φᵢ, sin φᵢ, 0) in the platform frame, whose
//! axis aᵢ = (−sin φᵢ, cos φᵢ, 0) is tangent to the platform circle.
//!
//! The platform pose is its frame origin p = (x, y, z) and attitude R = Rz(yaw)·Ry(pitch)·Rx(roll);
//! world points are Bᵢ = p + R·bᵢ and axes uᵢ = R·aᵢ. Each leg imposes two constraints: the link
//! has length L, |Sᵢ − Bᵢ| = L, and it lies in the plane of its revolute joint, (Sᵢ − Bᵢ)·uᵢ = 0.
//!
//! ## Branch
//!
//! For a given platform joint the length constraint has two solutions on the rail; the
//! configuration's [`SliderBranch`] picks one for every leg and every pose: the slider below its
//! platform joint (`below`, the default: the links rise from the sliders to the platform) or
//! above it.
//!
//! ## Inverse kinematics
//!
//! Commanded: heave (z about [`Mechanism::neutral_height_m`]), pitch and roll. The parasitic x, y
//! and yaw follow from the three plane constraints, with each hᵢ eliminated through the length
//! constraint: a 3 × 3 Newton solve with an analytic Jacobian, warm-started from a previous pose
//! when one is given ([`Mechanism::inverse_from`]). Then hᵢ = B_z,ᵢ ± √(L² − ρᵢ²), ρᵢ the
//! horizontal distance from Bᵢ to rail i.
//!
//! ## Forward kinematics
//!
//! Three slider positions → the pose: Newton on all six unknowns (x, y, z, roll, pitch, yaw) and
//! the six constraints with an analytic Jacobian, independent of the inverse solve, started from
//! a guess (given, or the plane through the three platform joints estimated from the sliders).
//!
//! ## Checks
//!
//! Workspace: slider travel [min, max], the S joint angle (link against the rail, i.e. the
//! vertical) and the signed R joint angle (link against the platform normal in the joint's plane,
//! positive leaning outwards). Rates: a profile is interpolated to the setpoint rate (100 Hz by
//! default), every setpoint is solved, and slider speed and acceleration are the first and second
//! finite differences of the slider trajectory; see [`check_profile`].
//!
//! Units: metres, radians, seconds inside; the configuration file uses degrees (`_deg`).

mod check;
mod config;
mod mechanism;

#[cfg(test)]
mod tests;

pub use check::{Extremes, LimitKind, ProfileCheck, Violation, ViolationRun, check_profile};
pub use config::{LimitsConfig, MechanismConfig, SliderBranch, SliderLimits};
pub use mechanism::Mechanism;

use nalgebra::{Rotation3, Vector3};

use crate::config::InvalidValue;

/// The commanded platform state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlatformTarget {
    /// Platform height about the neutral height (m, z up).
    pub heave_m: f64,
    /// Pitch (rad): rotation about y, R = Rz(yaw)·Ry(pitch)·Rx(roll).
    pub pitch_rad: f64,
    /// Roll (rad): rotation about x.
    pub roll_rad: f64,
}

impl From<&crate::profile::ProfileSample> for PlatformTarget {
    fn from(s: &crate::profile::ProfileSample) -> Self {
        PlatformTarget {
            heave_m: s.heave_m,
            pitch_rad: s.pitch_rad,
            roll_rad: s.roll_rad,
        }
    }
}

/// The platform pose in the world frame.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Pose {
    /// Platform frame origin, x (m).
    pub x_m: f64,
    /// Platform frame origin, y (m).
    pub y_m: f64,
    /// Platform frame origin, z above the floor (m).
    pub z_m: f64,
    /// Roll (rad).
    pub roll_rad: f64,
    /// Pitch (rad).
    pub pitch_rad: f64,
    /// Yaw (rad).
    pub yaw_rad: f64,
}

impl Pose {
    /// The attitude R = Rz(yaw)·Ry(pitch)·Rx(roll) (platform → world).
    pub fn rotation(&self) -> Rotation3<f64> {
        Rotation3::from_euler_angles(self.roll_rad, self.pitch_rad, self.yaw_rad)
    }

    /// The platform origin in the world frame (m).
    pub fn position(&self) -> Vector3<f64> {
        Vector3::new(self.x_m, self.y_m, self.z_m)
    }

    /// A point given in the platform frame, in the world frame (m).
    pub fn to_world(&self, p_platform: &Vector3<f64>) -> Vector3<f64> {
        self.to_world_with(&self.rotation(), p_platform)
    }

    /// [`Pose::to_world`] with the attitude already computed (`rotation` must be
    /// [`Pose::rotation`] of this pose): saves the three sines and cosines when several points
    /// of one pose are needed.
    pub fn to_world_with(
        &self,
        rotation: &Rotation3<f64>,
        p_platform: &Vector3<f64>,
    ) -> Vector3<f64> {
        self.position() + rotation * p_platform
    }
}

/// The inverse kinematics of one pose, everything in the world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkSolution {
    /// Slider positions: S joint centre heights above the floor (m), rails 1, 2, 3.
    pub sliders_m: [f64; 3],
    /// The full pose, including the parasitic x, y and yaw.
    pub pose: Pose,
    /// S joint centres (m).
    pub slider_joint_m: [Vector3<f64>; 3],
    /// R joint centres (m).
    pub platform_joint_m: [Vector3<f64>; 3],
    /// Unit axes of the R joints.
    pub revolute_axis: [Vector3<f64>; 3],
    /// Link angle from the vertical at each S joint (rad, ≥ 0).
    pub s_joint_angle_rad: [f64; 3],
    /// Signed link angle from the platform normal at each R joint (rad, positive outwards).
    pub r_joint_angle_rad: [f64; 3],
}

/// Why a kinematics request failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PsrError {
    /// The configuration is not usable.
    #[error("mechanism configuration: {0}")]
    Config(#[from] InvalidValue),
    /// An input is NaN or infinite.
    #[error("{what} must be finite, got {value}")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// Its value.
        value: f64,
    },
    /// The pose is geometrically possible but outside a limit.
    #[error("unreachable: {0}")]
    Limit(Violation),
    /// A link cannot reach its rail: the platform joint is farther from the rail than the link is long.
    #[error(
        "unreachable: link {leg} cannot reach its rail: platform joint {distance_m:.4} m from the rail, link {link_length_m:.4} m (short by {:.4} m)",
        distance_m - link_length_m
    )]
    LinkCannotReach {
        /// Leg number 1..=3.
        leg: usize,
        /// Horizontal distance from the platform joint to the rail (m).
        distance_m: f64,
        /// Link length (m).
        link_length_m: f64,
    },
    /// Newton did not converge (a pose outside the solvable region, or a bad guess for FK).
    #[error("{what} did not converge: residual {residual:.3e} after {iterations} iterations")]
    NoConvergence {
        /// `inverse kinematics` or `forward kinematics`.
        what: &'static str,
        /// Largest constraint residual at the end (m).
        residual: f64,
        /// Iterations spent.
        iterations: usize,
    },
}
