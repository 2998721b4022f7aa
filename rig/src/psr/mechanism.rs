//! The [`Mechanism`]: inverse and forward kinematics (see the module docs of [`crate::psr`]).

use nalgebra::{Matrix3, Rotation3, Vector3};

use super::check::{LimitKind, Violation};
use super::config::{MechanismConfig, SliderLimits};
use super::{IkSolution, PlatformTarget, Pose, PsrError};
use crate::config::Validate;

mod forward;

/// The forward solve stops when every constraint residual is below this (m).
const RESIDUAL_TOL_M: f64 = 1e-13;
/// The inverse solve stops when every plane residual is below this (m). Newton converges
/// quadratically, so the last step typically lands at ~1e-16; the pose is then exact to well
/// below the 1e-9 round-trip tolerance.
const IK_RESIDUAL_TOL_M: f64 = 1e-12;
/// A solve whose steps have stalled is still accepted below this residual (m).
const ACCEPT_TOL_M: f64 = 1e-10;
/// Iteration cap of the inverse (3 × 3) solve.
const IK_MAX_ITER: usize = 40;
/// Iteration cap of the forward (6 × 6) solve.
const FK_MAX_ITER: usize = 60;
/// Largest parasitic step per Newton iteration (m or rad): keeps a cold solve on its branch.
const IK_MAX_STEP: f64 = 0.25;

/// One leg's fixed geometry.
#[derive(Debug, Clone, Copy)]
struct Leg {
    /// Rail position in the world xy plane (m).
    rail: [f64; 2],
    /// R joint centre in the platform frame (m).
    joint: Vector3<f64>,
    /// R joint axis in the platform frame (unit).
    axis: Vector3<f64>,
}

/// One leg evaluated at a trial pose of the inverse solve.
#[derive(Debug, Clone, Copy)]
struct LegEval {
    /// Plane residual (S − B)·u (m).
    residual: f64,
    /// ∂residual/∂(x, y, yaw).
    jacobian: [f64; 3],
    /// R joint centre, world (m).
    joint: Vector3<f64>,
    /// R joint axis, world.
    axis: Vector3<f64>,
    /// Slider height above the platform joint, ±√(L² − ρ²) (m).
    rise: f64,
}

/// A validated 3-PSR mechanism, ready for kinematics.
#[derive(Debug, Clone)]
pub struct Mechanism {
    config: MechanismConfig,
    limits: SliderLimits,
    legs: [Leg; 3],
    /// +1 slider above its platform joint, −1 below.
    sign: f64,
    link_m: f64,
    reel_exit_platform_m: Vector3<f64>,
    neutral: IkSolution,
}

impl Mechanism {
    /// Validates the configuration and finds the neutral pose.
    pub fn new(cfg: &MechanismConfig) -> Result<Mechanism, PsrError> {
        cfg.validate()?;
        let leg = |i: usize| {
            let (rs, rc) = cfg.rail_angle_deg[i].to_radians().sin_cos();
            let (ps, pc) = cfg.platform_joint_angle_deg[i].to_radians().sin_cos();
            Leg {
                rail: [cfg.rail_radius_m * rc, cfg.rail_radius_m * rs],
                joint: Vector3::new(cfg.platform_radius_m * pc, cfg.platform_radius_m * ps, 0.0),
                axis: Vector3::new(-ps, pc, 0.0),
            }
        };
        let [e0, e1, e2] = cfg.reel_exit_platform_m;
        let mut mech = Mechanism {
            config: cfg.clone(),
            limits: SliderLimits::from(&cfg.limits),
            legs: [leg(0), leg(1), leg(2)],
            sign: cfg.slider_branch.sign(),
            link_m: cfg.link_length_m,
            reel_exit_platform_m: Vector3::new(e0, e1, e2),
            neutral: empty_solution(),
        };
        mech.neutral = mech.find_neutral()?;
        Ok(mech)
    }

    /// The neutral pose: zero pitch and roll, at the height where the mean slider position is the
    /// middle of the travel (with symmetric geometry all three sliders are there).
    fn find_neutral(&self) -> Result<IkSolution, PsrError> {
        let mid = 0.5 * (self.limits.travel_min_m + self.limits.travel_max_m);
        let gap = self.config.rail_radius_m - self.config.platform_radius_m;
        let mut z = mid - self.sign * (self.link_m * self.link_m - gap * gap).sqrt();
        let mut start = [0.0; 3];
        for _ in 0..50 {
            let sol = self.solve(z, 0.0, 0.0, start)?;
            let mean = sol.sliders_m.iter().sum::<f64>() / 3.0;
            let dz = mid - mean;
            if dz.abs() < 1e-13 {
                return Ok(sol);
            }
            z += dz;
            start = [sol.pose.x_m, sol.pose.y_m, sol.pose.yaw_rad];
        }
        Err(PsrError::NoConvergence {
            what: "neutral pose",
            residual: f64::NAN,
            iterations: 50,
        })
    }

    /// The configuration the mechanism was built from.
    pub fn config(&self) -> &MechanismConfig {
        &self.config
    }

    /// The limits in SI units and radians.
    pub fn limits(&self) -> &SliderLimits {
        &self.limits
    }

    /// Link length L (m).
    pub fn link_length_m(&self) -> f64 {
        self.link_m
    }

    /// The rails' positions in the world xy plane (m).
    pub fn rail_xy_m(&self) -> [[f64; 2]; 3] {
        [self.legs[0].rail, self.legs[1].rail, self.legs[2].rail]
    }

    /// Platform z at heave 0 (m above the floor).
    pub fn neutral_height_m(&self) -> f64 {
        self.neutral.pose.z_m
    }

    /// The slider positions of the neutral pose (m).
    pub fn neutral_sliders_m(&self) -> [f64; 3] {
        self.neutral.sliders_m
    }

    /// The whole neutral pose (zero x, y, yaw for symmetric geometry).
    pub fn neutral_pose(&self) -> Pose {
        self.neutral.pose
    }

    /// The setpoint streaming rate the rate check assumes (Hz).
    pub fn setpoint_rate_hz(&self) -> f64 {
        self.config.setpoint_rate_hz
    }

    /// The reel's tether exit point in the world frame for a platform pose (m).
    pub fn reel_exit_world_m(&self, pose: &Pose) -> Vector3<f64> {
        pose.to_world(&self.reel_exit_platform_m)
    }

    /// The reel's tether exit point in the platform frame (m).
    pub fn reel_exit_platform_m(&self) -> Vector3<f64> {
        self.reel_exit_platform_m
    }

    /// The dGPS base antenna (mast top) in the world frame for slider 1 at `slider1_m` (m): the
    /// mast stands vertically on slider 1, `mast_height_m` above its S joint centre.
    pub fn mast_top_world_m(&self, slider1_m: f64) -> Vector3<f64> {
        let [x, y] = self.legs[0].rail;
        Vector3::new(x, y, slider1_m + self.config.mast_height_m)
    }

    /// Inverse kinematics, cold start from the neutral pose; any limit violated (travel, S or R
    /// joint angle) is an error naming the first one and by how much.
    pub fn inverse(&self, target: &PlatformTarget) -> Result<IkSolution, PsrError> {
        self.inverse_from(target, &self.neutral.pose)
    }

    /// Inverse kinematics warm-started from `previous` (e.g. the previous setpoint's pose), with
    /// the workspace limits checked as in [`Mechanism::inverse`].
    pub fn inverse_from(
        &self,
        target: &PlatformTarget,
        previous: &Pose,
    ) -> Result<IkSolution, PsrError> {
        let sol = self.inverse_unchecked(target, Some(previous))?;
        let mut first = None;
        self.for_each_workspace_violation(&sol, |v| {
            first.get_or_insert(v);
        });
        match first {
            Some(v) => Err(PsrError::Limit(v)),
            None => Ok(sol),
        }
    }

    /// Inverse kinematics without the workspace limits: fails only where the geometry has no
    /// solution. Starts from `previous` (parasitic x, y, yaw) or else from the neutral pose.
    pub fn inverse_unchecked(
        &self,
        target: &PlatformTarget,
        previous: Option<&Pose>,
    ) -> Result<IkSolution, PsrError> {
        for (what, value) in [
            ("heave_m", target.heave_m),
            ("pitch_rad", target.pitch_rad),
            ("roll_rad", target.roll_rad),
        ] {
            if !value.is_finite() {
                return Err(PsrError::NonFinite { what, value });
            }
        }
        let start = previous.unwrap_or(&self.neutral.pose);
        let start = [start.x_m, start.y_m, start.yaw_rad];
        let z = self.neutral_height_m() + target.heave_m;
        self.solve(z, target.roll_rad, target.pitch_rad, start)
    }

    /// Every workspace limit `sol` violates (travel, S joint, R joint), in leg order.
    pub fn workspace_violations(&self, sol: &IkSolution) -> Vec<Violation> {
        let mut out = Vec::new();
        self.for_each_workspace_violation(sol, |v| out.push(v));
        out
    }

    /// Calls `f` for every workspace limit `sol` violates, without allocating.
    pub(crate) fn for_each_workspace_violation(
        &self,
        sol: &IkSolution,
        mut f: impl FnMut(Violation),
    ) {
        let l = &self.limits;
        for leg in 0..3 {
            let h = sol.sliders_m[leg];
            let s = sol.s_joint_angle_rad[leg];
            let r = sol.r_joint_angle_rad[leg];
            let checks = [
                (LimitKind::TravelMin, h, l.travel_min_m, h < l.travel_min_m),
                (LimitKind::TravelMax, h, l.travel_max_m, h > l.travel_max_m),
                (
                    LimitKind::SJointMax,
                    s,
                    l.s_joint_max_rad,
                    s > l.s_joint_max_rad,
                ),
                (
                    LimitKind::RJointMin,
                    r,
                    l.r_joint_min_rad,
                    r < l.r_joint_min_rad,
                ),
                (
                    LimitKind::RJointMax,
                    r,
                    l.r_joint_max_rad,
                    r > l.r_joint_max_rad,
                ),
            ];
            for (kind, value, bound, violated) in checks {
                if violated {
                    f(Violation {
                        leg: leg + 1,
                        kind,
                        value,
                        bound,
                    });
                }
            }
        }
    }

    /// Evaluates leg `i` for platform origin (x, y, z) and yaw (cos, sin), with `rb`, `ra` the
    /// joint and axis already rotated by Ry(pitch)·Rx(roll).
    fn eval_leg(
        &self,
        i: usize,
        p: [f64; 3],
        (c, s): (f64, f64),
        rb: &Vector3<f64>,
        ra: &Vector3<f64>,
    ) -> Result<LegEval, PsrError> {
        let leg = &self.legs[i];
        let rot_b = Vector3::new(c * rb.x - s * rb.y, s * rb.x + c * rb.y, rb.z);
        let u = Vector3::new(c * ra.x - s * ra.y, s * ra.x + c * ra.y, ra.z);
        let b = Vector3::new(p[0] + rot_b.x, p[1] + rot_b.y, p[2] + rot_b.z);
        let dx = leg.rail[0] - b.x;
        let dy = leg.rail[1] - b.y;
        let rho2 = dx * dx + dy * dy;
        let l2 = self.link_m * self.link_m;
        if rho2 >= l2 {
            return Err(PsrError::LinkCannotReach {
                leg: i + 1,
                distance_m: rho2.sqrt(),
                link_length_m: self.link_m,
            });
        }
        let w = self.sign * (l2 - rho2).sqrt();
        let residual = dx * u.x + dy * u.y + w * u.z;
        // d = (dx, dy, w); moving B horizontally by δB changes d by (−δBx, −δBy, (dx δBx + dy δBy)/w).
        let jx = -u.x + u.z * dx / w;
        let jy = -u.y + u.z * dy / w;
        // Yaw: δB = e_z × (R b) δψ, δu = e_z × u δψ.
        let (qx, qy) = (-rot_b.y, rot_b.x);
        let jyaw = -qx * u.x - qy * u.y + u.z * (dx * qx + dy * qy) / w + (-dx * u.y + dy * u.x);
        Ok(LegEval {
            residual,
            jacobian: [jx, jy, jyaw],
            joint: b,
            axis: u,
            rise: w,
        })
    }

    /// Evaluates all three legs at parasitic `q` = (x, y, yaw).
    fn eval_legs(
        &self,
        q: [f64; 3],
        z: f64,
        rb: &[Vector3<f64>; 3],
        ra: &[Vector3<f64>; 3],
    ) -> Result<[LegEval; 3], PsrError> {
        let (s, c) = q[2].sin_cos();
        let p = [q[0], q[1], z];
        Ok([
            self.eval_leg(0, p, (c, s), &rb[0], &ra[0])?,
            self.eval_leg(1, p, (c, s), &rb[1], &ra[1])?,
            self.eval_leg(2, p, (c, s), &rb[2], &ra[2])?,
        ])
    }

    /// Solves the parasitic x, y, yaw for platform height z, roll and pitch. Newton from `start`;
    /// should that fail (a far start), a continuation from the neutral pose in steps of the tilt
    /// and the height.
    fn solve(
        &self,
        z: f64,
        roll: f64,
        pitch: f64,
        start: [f64; 3],
    ) -> Result<IkSolution, PsrError> {
        match self.newton(z, roll, pitch, start) {
            Ok(sol) => Ok(sol),
            Err(first_error) => {
                let n = &self.neutral.pose;
                if self.neutral.sliders_m == [0.0; 3] {
                    return Err(first_error);
                }
                let mut q = [n.x_m, n.y_m, n.yaw_rad];
                let mut last = None;
                for k in 1..=8 {
                    let f = k as f64 / 8.0;
                    let zk = n.z_m + f * (z - n.z_m);
                    let sol = self.newton(zk, f * roll, f * pitch, q)?;
                    q = [sol.pose.x_m, sol.pose.y_m, sol.pose.yaw_rad];
                    last = Some(sol);
                }
                last.ok_or(first_error)
            }
        }
    }

    /// Newton on the three plane constraints, with a backtracking step that stays where every
    /// link reaches its rail.
    fn newton(
        &self,
        z: f64,
        roll: f64,
        pitch: f64,
        start: [f64; 3],
    ) -> Result<IkSolution, PsrError> {
        let tilt = Rotation3::from_euler_angles(roll, pitch, 0.0);
        let rb = self.legs.map(|l| tilt * l.joint);
        let ra = self.legs.map(|l| tilt * l.axis);
        let mut q = start;
        let mut e = self.eval_legs(q, z, &rb, &ra)?;
        let pose = |q: [f64; 3]| Pose {
            x_m: q[0],
            y_m: q[1],
            z_m: z,
            roll_rad: roll,
            pitch_rad: pitch,
            yaw_rad: q[2],
        };
        let mut residual = f64::INFINITY;
        for _ in 0..IK_MAX_ITER {
            residual = e.iter().map(|l| l.residual.abs()).fold(0.0, f64::max);
            if residual <= IK_RESIDUAL_TOL_M {
                return Ok(self.assemble(pose(q), &tilt, &e));
            }
            let Some(step) = cramer_step(&e) else {
                break;
            };
            let size = step.amax();
            let mut scale = if size > IK_MAX_STEP {
                IK_MAX_STEP / size
            } else {
                1.0
            };
            let mut next = None;
            for _ in 0..20 {
                let trial = [
                    q[0] + scale * step.x,
                    q[1] + scale * step.y,
                    q[2] + scale * step.z,
                ];
                if let Ok(et) = self.eval_legs(trial, z, &rb, &ra) {
                    next = Some((trial, et));
                    break;
                }
                scale *= 0.5;
            }
            let Some((trial, et)) = next else { break };
            q = trial;
            e = et;
            if size < 1e-15 && residual <= ACCEPT_TOL_M {
                return Ok(self.assemble(pose(q), &tilt, &e));
            }
        }
        Err(PsrError::NoConvergence {
            what: "inverse kinematics",
            residual,
            iterations: IK_MAX_ITER,
        })
    }

    /// Builds the solution (sliders, joints, joint angles) from a converged evaluation.
    fn assemble(&self, pose: Pose, tilt: &Rotation3<f64>, e: &[LegEval; 3]) -> IkSolution {
        let n0 = tilt * Vector3::z();
        let (s, c) = pose.yaw_rad.sin_cos();
        let normal = Vector3::new(c * n0.x - s * n0.y, s * n0.x + c * n0.y, n0.z);
        let mut sol = empty_solution();
        sol.pose = pose;
        for (i, (leg, ev)) in self.legs.iter().zip(e).enumerate() {
            let [rx, ry] = leg.rail;
            let h = ev.joint.z + ev.rise;
            let s = Vector3::new(rx, ry, h);
            let d = s - ev.joint;
            let outward = ev.axis.cross(&normal);
            sol.sliders_m[i] = h;
            sol.slider_joint_m[i] = s;
            sol.platform_joint_m[i] = ev.joint;
            sol.revolute_axis[i] = ev.axis;
            sol.s_joint_angle_rad[i] = (self.sign * d.z / self.link_m).clamp(-1.0, 1.0).acos();
            sol.r_joint_angle_rad[i] = d.dot(&outward).atan2(self.sign * d.dot(&normal));
        }
        sol
    }
}

/// The Newton step −J⁻¹f of the inverse solve by Cramer's rule; `None` for a singular Jacobian.
fn cramer_step(e: &[LegEval; 3]) -> Option<Vector3<f64>> {
    let j = Matrix3::from_fn(|r, c| e[r].jacobian[c]);
    let f = Vector3::new(e[0].residual, e[1].residual, e[2].residual);
    let (c0, c1, c2) = (j.column(0), j.column(1), j.column(2));
    let det = c0.dot(&c1.cross(&c2));
    if !det.is_finite() || det.abs() <= 1e-300 {
        return None;
    }
    // x_k = det(J with column k replaced by −f) / det.
    let minus_f = -f;
    Some(Vector3::new(
        minus_f.dot(&c1.cross(&c2)) / det,
        c0.dot(&minus_f.cross(&c2)) / det,
        c0.dot(&c1.cross(&minus_f)) / det,
    ))
}

fn empty_solution() -> IkSolution {
    IkSolution {
        sliders_m: [0.0; 3],
        pose: Pose::default(),
        slider_joint_m: [Vector3::zeros(); 3],
        platform_joint_m: [Vector3::zeros(); 3],
        revolute_axis: [Vector3::zeros(); 3],
        s_joint_angle_rad: [0.0; 3],
        r_joint_angle_rad: [0.0; 3],
    }
}

#[cfg(test)]
mod jacobian_tests {
    use super::*;

    #[test]
    fn analytic_jacobian_matches_finite_differences() {
        let mut cfg = crate::psr::tests::default_mechanism().config().clone();
        cfg.limits.travel_min_m = -10.0;
        cfg.limits.travel_max_m = 10.0;
        let m = Mechanism::new(&cfg).unwrap();
        let tilt = Rotation3::from_euler_angles(0.3, 0.25, 0.0);
        let rb = m.legs.map(|l| tilt * l.joint);
        let ra = m.legs.map(|l| tilt * l.axis);
        let q = [0.05, -0.03, 0.04];
        let z = m.neutral_height_m();
        let e = m.eval_legs(q, z, &rb, &ra).unwrap();
        for c in 0..3 {
            let mut qp = q;
            let mut qm = q;
            qp[c] += 1e-6;
            qm[c] -= 1e-6;
            let ep = m.eval_legs(qp, z, &rb, &ra).unwrap();
            let em = m.eval_legs(qm, z, &rb, &ra).unwrap();
            for r in 0..3 {
                let fd = (ep[r].residual - em[r].residual) / 2e-6;
                assert!(
                    (fd - e[r].jacobian[c]).abs() < 1e-6,
                    "row {r} col {c}: fd {fd} analytic {}",
                    e[r].jacobian[c]
                );
            }
        }
    }
}
