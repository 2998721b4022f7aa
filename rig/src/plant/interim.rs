//! TEMPORARY stand-ins for APIs that other engineers are landing (`rig::psr`,
//! `reel::control::SpoolCommand`; `reel::tether` has landed and is re-exported), with the
//! signatures the plan gives them, so that the plant's API compiles and can be coded against now. Each item is replaced by a `pub use` of the real one as
//! soon as it is on main; nothing outside `plant` should name this module.

/// Stand-in for `reel::control::SpoolCommand` (positive pays out).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum InterimSpoolCommand {
    /// Motor voltage.
    Voltage {
        /// [V]
        volts: f64,
    },
    /// Spool torque.
    Torque {
        /// [N·m]
        newton_metres: f64,
    },
}

/// Stand-in for `rig::psr::PlatformTarget`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlatformTarget {
    /// Heave from neutral [m].
    pub heave_m: f64,
    /// Pitch [rad].
    pub pitch_rad: f64,
    /// Roll [rad].
    pub roll_rad: f64,
}

/// Stand-in for `rig::psr::Pose`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose {
    /// [m]
    pub x_m: f64,
    /// [m]
    pub y_m: f64,
    /// [m]
    pub z_m: f64,
    /// [rad]
    pub roll_rad: f64,
    /// [rad]
    pub pitch_rad: f64,
    /// [rad]
    pub yaw_rad: f64,
}

impl Pose {
    /// R = Rz(yaw)·Ry(pitch)·Rx(roll).
    pub fn rotation(&self) -> nalgebra::Rotation3<f64> {
        nalgebra::Rotation3::from_euler_angles(self.roll_rad, self.pitch_rad, self.yaw_rad)
    }

    /// A platform-frame point in the world.
    pub fn to_world(&self, p: &nalgebra::Vector3<f64>) -> nalgebra::Vector3<f64> {
        self.rotation() * p + nalgebra::Vector3::new(self.x_m, self.y_m, self.z_m)
    }
}

/// Stand-in IK result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkSolution {
    /// Slider positions [m].
    pub sliders_m: [f64; 3],
    /// The pose.
    pub pose: Pose,
}

/// Stand-in slider limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Travel [m].
    pub travel_m: f64,
    /// [m/s]
    pub max_speed_mps: f64,
    /// [m/s²]
    pub max_accel_mps2: f64,
}

/// Stand-in for `rig::psr::Mechanism`: a platform whose three rail points ride the sliders directly
/// (small-angle plane through three points at radius 0.5 m); enough to exercise the plant.
#[derive(Debug, Clone, Default)]
pub struct Mechanism;

const RADIUS_M: f64 = 0.5;
const NEUTRAL_M: f64 = 1.5;

fn rail_angles() -> [f64; 3] {
    [
        0.0,
        2.0 * std::f64::consts::FRAC_PI_3,
        4.0 * std::f64::consts::FRAC_PI_3,
    ]
}

impl Mechanism {
    /// Neutral platform height [m].
    pub fn neutral_height_m(&self) -> f64 {
        NEUTRAL_M
    }

    /// IK.
    pub fn inverse(&self, t: &PlatformTarget) -> Result<IkSolution, String> {
        let pose = Pose {
            z_m: NEUTRAL_M + t.heave_m,
            roll_rad: t.roll_rad,
            pitch_rad: t.pitch_rad,
            ..Pose::default()
        };
        let mut sliders_m = [0.0; 3];
        for (s, a) in sliders_m.iter_mut().zip(rail_angles()) {
            let p = pose.to_world(&nalgebra::Vector3::new(
                RADIUS_M * a.cos(),
                RADIUS_M * a.sin(),
                0.0,
            ));
            *s = p.z;
        }
        Ok(IkSolution { sliders_m, pose })
    }

    /// FK.
    pub fn forward(&self, s: [f64; 3], _guess: Option<&Pose>) -> Result<Pose, String> {
        let z = (s[0] + s[1] + s[2]) / 3.0;
        let gx = (2.0 * s[0] - s[1] - s[2]) / (3.0 * RADIUS_M);
        let gy = (s[1] - s[2]) / (3.0_f64.sqrt() * RADIUS_M);
        Ok(Pose {
            z_m: z,
            pitch_rad: -gx.atan(),
            roll_rad: gy.atan(),
            ..Pose::default()
        })
    }

    /// Reel exit on the platform.
    pub fn reel_exit_world_m(&self, pose: &Pose) -> nalgebra::Vector3<f64> {
        pose.to_world(&nalgebra::Vector3::new(0.0, 0.0, 0.3))
    }

    /// dGPS antenna on the mast of slider 1.
    pub fn mast_top_world_m(&self, slider1_m: f64) -> nalgebra::Vector3<f64> {
        nalgebra::Vector3::new(0.8, 0.0, slider1_m + 1.0)
    }

    /// Slider limits.
    pub fn limits(&self) -> Limits {
        Limits {
            travel_m: 3.0,
            max_speed_mps: 1.0,
            max_accel_mps2: 5.0,
        }
    }
}

pub use reel::tether::{CatenarySolution, Span, TetherProperties, solve, solve_near};
