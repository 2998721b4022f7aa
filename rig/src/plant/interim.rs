//! TEMPORARY stand-ins for APIs that other engineers are landing (`reel::tether`, `rig::psr`,
//! `reel::control::SpoolCommand`), with the signatures the plan gives them, so that the plant's API
//! compiles and can be coded against now. Each item is replaced by a `pub use` of the real one as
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

/// Stand-in for `reel::tether::TetherProperties`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TetherProperties {
    /// [N/m]
    pub weight_n_per_m: f64,
    /// [N]
    pub ea_n: f64,
}

/// Stand-in for `reel::tether::Span`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Span {
    /// [m]
    pub dr_m: f64,
    /// [m]
    pub dz_m: f64,
    /// Unstretched [m].
    pub length_m: f64,
}

/// Stand-in for `reel::tether::CatenarySolution`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CatenarySolution {
    /// [N]
    pub horizontal_tension_n: f64,
    /// [N]
    pub v_top_n: f64,
    /// [N]
    pub v_bottom_n: f64,
    /// [N]
    pub tension_top_n: f64,
    /// [N]
    pub tension_bottom_n: f64,
    /// [rad]
    pub arrival_angle_rad: f64,
    /// [rad]
    pub departure_angle_rad: f64,
    /// [m]
    pub stretched_length_m: f64,
}

/// Stand-in elastic catenary (no seabed), Newton on (H, V_bottom).
pub fn solve(span: &Span, p: &TetherProperties) -> Result<CatenarySolution, String> {
    let (x, z, l, w) = (span.dr_m, span.dz_m, span.length_m, p.weight_n_per_m);
    let chord = x.hypot(z);
    let lambda = if chord >= l {
        0.2
    } else {
        (3.0 * ((l * l - z * z) / (x * x) - 1.0)).sqrt()
    };
    let h = (w * x / (2.0 * lambda)).abs().max(1e-6);
    let vt = 0.5 * w * (z / lambda.tanh() + l);
    let guess = CatenarySolution {
        horizontal_tension_n: h,
        v_top_n: vt,
        v_bottom_n: vt - w * l,
        tension_top_n: 0.0,
        tension_bottom_n: 0.0,
        arrival_angle_rad: 0.0,
        departure_angle_rad: 0.0,
        stretched_length_m: l,
    };
    solve_near(span, p, &guess)
}

fn residual(span: &Span, p: &TetherProperties, h: f64, vb: f64) -> ([f64; 2], [[f64; 2]; 2]) {
    let (l, w, ea) = (span.length_m, p.weight_n_per_m, p.ea_n);
    let (ab, at) = (vb / h, (vb + w * l) / h);
    let (sb, st) = ((1.0 + ab * ab).sqrt(), (1.0 + at * at).sqrt());
    let x = h / w * (at.asinh() - ab.asinh()) + h * l / ea;
    let z = h / w * (st - sb) + (vb * l + 0.5 * w * l * l) / ea;
    let dx_dh = (at.asinh() - ab.asinh()) / w - (at / st - ab / sb) / w + l / ea;
    let dx_dv = (1.0 / st - 1.0 / sb) / w;
    let dz_dh = dx_dv;
    let dz_dv = (at / st - ab / sb) / w + l / ea;
    (
        [x - span.dr_m, z - span.dz_m],
        [[dx_dh, dx_dv], [dz_dh, dz_dv]],
    )
}

/// Stand-in warm-started solve.
pub fn solve_near(
    span: &Span,
    p: &TetherProperties,
    guess: &CatenarySolution,
) -> Result<CatenarySolution, String> {
    let (mut h, mut vb) = (guess.horizontal_tension_n.max(1e-6), guess.v_bottom_n);
    let tol = 1e-12 * (1.0 + span.length_m);
    for _ in 0..100 {
        let (r, j) = residual(span, p, h, vb);
        if r[0].abs() < tol && r[1].abs() < tol {
            return Ok(finish(span, p, h, vb));
        }
        let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
        let dh = (r[0] * j[1][1] - r[1] * j[0][1]) / det;
        let dv = (j[0][0] * r[1] - j[1][0] * r[0]) / det;
        let mut step = 1.0;
        while h - step * dh <= 0.0 {
            step *= 0.5;
        }
        h -= step * dh;
        vb -= step * dv;
        if !(h.is_finite() && vb.is_finite()) {
            break;
        }
    }
    Err(format!("catenary did not converge for {span:?}"))
}

fn finish(span: &Span, p: &TetherProperties, h: f64, vb: f64) -> CatenarySolution {
    let (l, w) = (span.length_m, p.weight_n_per_m);
    let vt = vb + w * l;
    let prim = |v: f64| v * h.hypot(v) + h * h * (v / h).asinh();
    CatenarySolution {
        horizontal_tension_n: h,
        v_top_n: vt,
        v_bottom_n: vb,
        tension_top_n: h.hypot(vt),
        tension_bottom_n: h.hypot(vb),
        arrival_angle_rad: vt.atan2(h),
        departure_angle_rad: vb.atan2(h),
        stretched_length_m: l + (prim(vt) - prim(vb)) / (2.0 * w * p.ea_n),
    }
}
