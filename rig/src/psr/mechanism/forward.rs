//! Forward kinematics: three slider positions → the pose, by Newton on all six pose unknowns
//! with an analytic Jacobian (see the module docs of [`crate::psr`]).

use nalgebra::{Matrix3, Rotation3, Vector3, Vector6};

use super::{ACCEPT_TOL_M, FK_MAX_ITER, Leg, Mechanism, RESIDUAL_TOL_M};
use crate::psr::{Pose, PsrError};

impl Mechanism {
    /// Forward kinematics: the pose for three slider positions (m). Newton on the six pose
    /// unknowns against the six constraints, from `guess` or else from the plane through the
    /// platform joints estimated from the sliders, with the parasitic motion of that plane's
    /// height and tilt. Pass the previous pose when there is one. Limits are not checked: the sliders are taken
    /// as measured.
    pub fn forward(&self, sliders_m: [f64; 3], guess: Option<&Pose>) -> Result<Pose, PsrError> {
        self.forward_with_rotation(sliders_m, guess)
            .map(|(pose, _)| pose)
    }

    /// [`Mechanism::forward`] with the pose's attitude, bit for bit [`Pose::rotation`] of the
    /// returned pose: the solve has it from its last evaluation, which saves the caller the
    /// three sines and cosines (the plant needs it at every sub-step).
    pub fn forward_with_rotation(
        &self,
        sliders_m: [f64; 3],
        guess: Option<&Pose>,
    ) -> Result<(Pose, Rotation3<f64>), PsrError> {
        for value in sliders_m {
            if !value.is_finite() {
                return Err(PsrError::NonFinite {
                    what: "slider position",
                    value,
                });
            }
        }
        let start = guess
            .copied()
            .unwrap_or_else(|| self.plane_guess(sliders_m));
        let mut q = Vector6::new(
            start.x_m,
            start.y_m,
            start.z_m,
            start.roll_rad,
            start.pitch_rad,
            start.yaw_rad,
        );
        let mut frame = FkFrame::at(&q);
        let mut j = [[0.0; 6]; 6];
        let mut r = self.fk_linearise(&sliders_m, &frame, &mut j);
        for iteration in 0..FK_MAX_ITER {
            let norm = r.amax();
            if norm <= RESIDUAL_TOL_M {
                return Ok((pose_of(&q), frame.rot));
            }
            if iteration > 0 {
                // The residual comes out as the accepted trial's, bit for bit.
                r = self.fk_linearise(&sliders_m, &frame, &mut j);
            }
            let Some(step) = solve6(&mut j, -r) else {
                break;
            };
            // Backtracking: halve the step until the residual decreases.
            let mut alpha = 1.0;
            let mut accepted = false;
            for _ in 0..30 {
                let trial = q + alpha * step;
                let trial_frame = FkFrame::at(&trial);
                let rt = self.fk_residual(&sliders_m, &trial_frame);
                if rt.amax() < norm {
                    q = trial;
                    r = rt;
                    frame = trial_frame;
                    accepted = true;
                    break;
                }
                alpha *= 0.5;
            }
            if !accepted {
                if norm <= ACCEPT_TOL_M {
                    return Ok((pose_of(&q), frame.rot));
                }
                break;
            }
        }
        let residual = r.amax();
        if residual <= ACCEPT_TOL_M {
            return Ok((pose_of(&q), frame.rot));
        }
        Err(PsrError::NoConvergence {
            what: "forward kinematics",
            residual,
            iterations: FK_MAX_ITER,
        })
    }

    /// The six constraints in `frame` (the pose q = (x, y, z, roll, pitch, yaw)): per leg, the
    /// length error (|d|² − L²)/(2L) and the plane residual d·u (both m), d = Sᵢ − Bᵢ the link
    /// vector.
    fn fk_residual(&self, sliders_m: &[f64; 3], frame: &FkFrame) -> Vector6<f64> {
        let mut r = Vector6::zeros();
        for (i, leg) in self.legs.iter().enumerate() {
            let lv = frame.leg(leg, sliders_m[i]);
            r[2 * i] = (lv.d.norm_squared() - self.link_m * self.link_m) / (2.0 * self.link_m);
            r[2 * i + 1] = lv.d.dot(&lv.u);
        }
        r
    }

    /// The constraints in `frame`, returned, and their analytic Jacobian, into `j` (one
    /// rotation, no differencing).
    ///
    /// With Rb = R·b and u = R·a, a small rotation by δθₖ about the world axis ωₖ moves them by
    /// ωₖ × Rb and ωₖ × u; the axes of roll, pitch and yaw in R = Rz(ψ)·Ry(θ)·Rx(φ) are
    /// ω_φ = Rz·Ry·x̂ (the first column of R), ω_θ = Rz·ŷ and ω_ψ = ẑ. Since d = S − p − Rb:
    /// ∂d/∂p = −I, ∂d/∂θₖ = −ωₖ × Rb, and so for the length row ∂/∂p = −d/L,
    /// ∂/∂θₖ = −d·(ωₖ × Rb)/L, and for the plane row ∂/∂p = −u,
    /// ∂/∂θₖ = −u·(ωₖ × Rb) + d·(ωₖ × u).
    fn fk_linearise(
        &self,
        sliders_m: &[f64; 3],
        frame: &FkFrame,
        j: &mut Jacobian6,
    ) -> Vector6<f64> {
        let axes = frame.angle_axes();
        let mut r = Vector6::zeros();
        for (i, leg) in self.legs.iter().enumerate() {
            let lv = frame.leg(leg, sliders_m[i]);
            let (row_len, row_plane) = (2 * i, 2 * i + 1);
            r[row_len] = (lv.d.norm_squared() - self.link_m * self.link_m) / (2.0 * self.link_m);
            r[row_plane] = lv.d.dot(&lv.u);
            for c in 0..3 {
                j[row_len][c] = -lv.d[c] / self.link_m;
                j[row_plane][c] = -lv.u[c];
                let w = &axes[c];
                let moved_joint = w.cross(&lv.rb);
                j[row_len][3 + c] = -lv.d.dot(&moved_joint) / self.link_m;
                j[row_plane][3 + c] = -lv.u.dot(&moved_joint) + lv.d.dot(&w.cross(&lv.u));
            }
        }
        r
    }

    /// A starting pose for FK: the platform joints sit about the link's neutral rise below (or
    /// above) their sliders; the plane through them gives z, roll and pitch; x, y, yaw neutral.
    fn plane_guess(&self, sliders_m: [f64; 3]) -> Pose {
        let gap = self.config.rail_radius_m - self.config.platform_radius_m;
        let rise = self.sign * (self.link_m * self.link_m - gap * gap).sqrt();
        let pts: [Vector3<f64>; 3] = std::array::from_fn(|i| {
            let j = self.legs[i].joint;
            Vector3::new(j.x, j.y, sliders_m[i] - rise)
        });
        let mut n = (pts[1] - pts[0]).cross(&(pts[2] - pts[0]));
        if n.z < 0.0 {
            n = -n;
        }
        let n = n.normalize();
        // Height of the plane over the platform-circle centre.
        let centre_z = pts[0].z - (n.x * (0.0 - pts[0].x) + n.y * (0.0 - pts[0].y)) / n.z;
        let roll = (-n.y).clamp(-1.0, 1.0).asin();
        let pitch = n.x.atan2(n.z);
        // The parasitic x, y, yaw that go with that height and tilt, so that the guess sits on the
        // same assembly branch as the inverse kinematics.
        let neutral = self.neutral.pose;
        let start = [neutral.x_m, neutral.y_m, neutral.yaw_rad];
        match self.solve(centre_z, roll, pitch, start) {
            Ok(sol) => sol.pose,
            Err(_) => Pose {
                z_m: centre_z,
                roll_rad: roll,
                pitch_rad: pitch,
                ..neutral
            },
        }
    }
}

/// The forward solve's Jacobian, row by row: rows are the constraints (length, plane) of legs
/// 1, 2, 3; columns x, y, z, roll, pitch, yaw.
type Jacobian6 = [[f64; 6]; 6];

/// Solves J·x = b by Gaussian elimination with partial pivoting (row-major, on the stack: about
/// a quarter of the time nalgebra's general LU takes for 6 × 6), overwriting `a`; `None` for a
/// singular or non-finite J.
fn solve6(a: &mut Jacobian6, b: Vector6<f64>) -> Option<Vector6<f64>> {
    let mut b: [f64; 6] = b.into();
    for k in 0..6 {
        let pivot = pivot_row(a, k);
        if !(a[pivot][k].is_finite() && a[pivot][k] != 0.0) {
            return None;
        }
        a.swap(k, pivot);
        b.swap(k, pivot);
        let (top, below) = a.split_at_mut(k + 1);
        let row_k = &top[k];
        for (i, row) in below.iter_mut().enumerate() {
            let f = row[k] / row_k[k];
            for c in k + 1..6 {
                row[c] -= f * row_k[c];
            }
            b[k + 1 + i] -= f * b[k];
        }
    }
    let mut x = [0.0; 6];
    for k in (0..6).rev() {
        let tail: f64 = (k + 1..6).map(|c| a[k][c] * x[c]).sum();
        x[k] = (b[k] - tail) / a[k][k];
    }
    x.iter().all(|v| v.is_finite()).then(|| Vector6::from(x))
}

/// The row from `k` on with the largest |a[row][k]|, the last of equals (as `Iterator::max_by`
/// picks it, which this replaces in the hot loop).
fn pivot_row(a: &Jacobian6, k: usize) -> usize {
    let mut pivot = k;
    for row in k + 1..6 {
        if a[pivot][k].abs().total_cmp(&a[row][k].abs()) != std::cmp::Ordering::Greater {
            pivot = row;
        }
    }
    pivot
}

/// The platform frame at a trial pose of the forward solve.
struct FkFrame {
    rot: Rotation3<f64>,
    p: Vector3<f64>,
    /// sin and cos of the yaw, for the pitch axis.
    yaw_sin_cos: (f64, f64),
}

/// One leg at a trial pose of the forward solve (world frame).
struct FkLeg {
    /// R·b: the platform joint relative to the platform origin (m).
    rb: Vector3<f64>,
    /// The link vector S − B (m).
    d: Vector3<f64>,
    /// The revolute axis R·a.
    u: Vector3<f64>,
}

impl FkFrame {
    /// The frame of `q` = (x, y, z, roll, pitch, yaw). The rotation is
    /// `Rotation3::from_euler_angles` term by term (so bit for bit [`Pose::rotation`]), with
    /// the yaw's sine and cosine kept for the pitch axis instead of computed twice.
    fn at(q: &Vector6<f64>) -> FkFrame {
        let (sr, cr) = q[3].sin_cos();
        let (sp, cp) = q[4].sin_cos();
        let (sy, cy) = q[5].sin_cos();
        let rot = Rotation3::from_matrix_unchecked(Matrix3::new(
            cy * cp,
            cy * sp * sr - sy * cr,
            cy * sp * cr + sy * sr,
            sy * cp,
            sy * sp * sr + cy * cr,
            sy * sp * cr - cy * sr,
            -sp,
            cp * sr,
            cp * cr,
        ));
        FkFrame {
            rot,
            p: Vector3::new(q[0], q[1], q[2]),
            yaw_sin_cos: (sy, cy),
        }
    }

    fn leg(&self, leg: &Leg, slider_m: f64) -> FkLeg {
        let s = Vector3::new(leg.rail[0], leg.rail[1], slider_m);
        let rb = self.rot * leg.joint;
        FkLeg {
            rb,
            d: s - (self.p + rb),
            u: self.rot * leg.axis,
        }
    }

    /// The world axes of roll, pitch and yaw: Rz·Ry·x̂ (R's first column), Rz·ŷ and ẑ.
    fn angle_axes(&self) -> [Vector3<f64>; 3] {
        let m = self.rot.matrix();
        let (sy, cy) = self.yaw_sin_cos;
        [
            Vector3::new(m[(0, 0)], m[(1, 0)], m[(2, 0)]),
            Vector3::new(-sy, cy, 0.0),
            Vector3::z(),
        ]
    }
}

fn pose_of(q: &Vector6<f64>) -> Pose {
    Pose {
        x_m: q[0],
        y_m: q[1],
        z_m: q[2],
        roll_rad: q[3],
        pitch_rad: q[4],
        yaw_rad: q[5],
    }
}

#[cfg(test)]
mod fk_jacobian_tests {
    use super::*;
    use proptest::prelude::*;

    /// Central differences of the residual: the reference for the analytic Jacobian.
    fn central_differences(
        m: &Mechanism,
        sliders_m: &[f64; 3],
        q: &Vector6<f64>,
    ) -> nalgebra::Matrix6<f64> {
        const H: f64 = 1e-6;
        let mut j = nalgebra::Matrix6::zeros();
        for c in 0..6 {
            let (mut plus, mut minus) = (*q, *q);
            plus[c] += H;
            minus[c] -= H;
            let col = (m.fk_residual(sliders_m, &FkFrame::at(&plus))
                - m.fk_residual(sliders_m, &FkFrame::at(&minus)))
                / (2.0 * H);
            j.set_column(c, &col);
        }
        j
    }

    proptest! {
        #[test]
        fn analytic_fk_jacobian_matches_central_differences(
            x in -0.3..0.3f64, y in -0.3..0.3f64, z in 1.5..3.5f64,
            roll in -0.6..0.6f64, pitch in -0.6..0.6f64, yaw in -0.3..0.3f64,
            s1 in 0.5..4.0f64, s2 in 0.5..4.0f64, s3 in 0.5..4.0f64,
        ) {
            let m = crate::psr::tests::default_mechanism();
            let q = Vector6::new(x, y, z, roll, pitch, yaw);
            let sliders = [s1, s2, s3];
            let frame = FkFrame::at(&q);
            let mut j = [[0.0; 6]; 6];
            let r = m.fk_linearise(&sliders, &frame, &mut j);
            prop_assert_eq!(r, m.fk_residual(&sliders, &frame));
            let fd = central_differences(&m, &sliders, &q);
            // The elimination solves the system it is given, backward stably: J·x − r is of the
            // order of rounding in J·x.
            let x = solve6(&mut j.clone(), r).unwrap();
            let jm = nalgebra::Matrix6::from_fn(|a, b| j[a][b]);
            let scale = jm.amax() * x.amax() + r.amax();
            prop_assert!((jm * x - r).amax() <= 1e-13 * scale, "J·x − r = {}", jm * x - r);
            for row in 0..6 {
                for col in 0..6 {
                    // Central differences are exact to O(H²·f''') ≈ 1e-12 plus rounding ≈ 1e-10.
                    prop_assert!((j[row][col] - fd[(row, col)]).abs() < 1e-8,
                        "({row}, {col}): analytic {} differences {}", j[row][col], fd[(row, col)]);
                }
            }
        }

        /// The frame's rotation is nalgebra's Euler rotation bit for bit (it is returned as
        /// the pose's attitude, and the plant's results must not move by a rounding).
        #[test]
        fn frame_rotation_is_the_euler_rotation_bit_for_bit(
            roll in -3.2..3.2f64, pitch in -1.6..1.6f64, yaw in -3.2..3.2f64,
        ) {
            let frame = FkFrame::at(&Vector6::new(0.1, -0.2, 2.0, roll, pitch, yaw));
            let euler = Rotation3::from_euler_angles(roll, pitch, yaw);
            for (a, b) in frame.rot.matrix().iter().zip(euler.matrix().iter()) {
                prop_assert_eq!(a.to_bits(), b.to_bits());
            }
            prop_assert_eq!(frame.yaw_sin_cos, yaw.sin_cos());
        }

        /// The pivot is the one `Iterator::max_by` on |a[row][k]| picks, the last of equal ones
        /// included (entries drawn from a few values so that ties are common).
        #[test]
        fn pivot_row_is_the_max_by_pivot(
            entries in proptest::collection::vec(-2i8..=2, 36), k in 0usize..6,
        ) {
            let mut a = [[0.0; 6]; 6];
            for (i, e) in entries.iter().enumerate() {
                a[i / 6][i % 6] = f64::from(*e) * 0.5;
            }
            let reference = (k..6)
                .max_by(|&r, &s| a[r][k].abs().total_cmp(&a[s][k].abs()))
                .unwrap();
            prop_assert_eq!(pivot_row(&a, k), reference);
        }
    }

    /// The returned attitude is `Pose::rotation` of the returned pose, bit for bit, from a
    /// guess and cold.
    #[test]
    fn forward_returns_the_poses_rotation() {
        let m = crate::psr::tests::default_mechanism();
        let target = crate::psr::PlatformTarget {
            heave_m: 0.4,
            pitch_rad: 0.2,
            roll_rad: -0.15,
        };
        let ik = m.inverse(&target).unwrap();
        for guess in [Some(&ik.pose), None] {
            let (pose, rotation) = m.forward_with_rotation(ik.sliders_m, guess).unwrap();
            assert_eq!(pose, m.forward(ik.sliders_m, guess).unwrap());
            let expected = pose.rotation();
            for (a, b) in rotation.matrix().iter().zip(expected.matrix().iter()) {
                assert_eq!(a.to_bits(), b.to_bits());
            }
        }
    }
}
