//! The motion-capture stream's frame and its one conversion to the rig's world frame.
//!
//! Two frames, each with its own position type so that the two cannot be mixed up:
//!
//! - **stream** ([`StreamPosition`]): the coordinates as Motive puts them on the wire (NatNet),
//!   metres. Motive (1.7+) uses a right-handed, **y-up** frame by default: its ground plane is
//!   x–z, set by the calibration square (CS-100/200/400: long arm +z, short arm +x). Its
//!   streaming setting "Up Axis" can make the stream z-up instead.
//! - **world** ([`WorldPosition`]): the rig's world frame (the project's convention): right-handed,
//!   **z up**, metres; Δ = UAV attachment − reel exit, Δz up, Δr the horizontal norm.
//!
//! The conversion ([`StreamToWorld`], built once from the devices file's `[mocap]` keys
//! `up_axis`, `rotation_deg`, `offset_m` and applied once, in the receiver thread):
//!
//! ```text
//! p_world = R_z(ψ) · R_up · p_stream + offset_m
//! ```
//!
//! - `R_up` levels the stream: `up_axis = "z"`: the identity; `up_axis = "y"`: the rotation of
//!   +90° about x, i.e. world (x, y, z) = (x_m, −z_m, y_m). It is a proper rotation
//!   (determinant +1, as both frames are right-handed): Motive's +y (up) becomes world +z,
//!   Motive's +x (the square's short arm) stays world +x and Motive's +z (the long arm) becomes
//!   world −y. (The mapping (z_m, x_m, y_m) is the other common choice; it differs only by a yaw
//!   of 90°, which `rotation_deg` can express.)
//! - `R_z(ψ)`: ψ = `rotation_deg` (default 0), the yaw about world z, counter-clockwise seen
//!   from above, of the levelled stream axes: the stream's levelled +x points along world
//!   (cos ψ, sin ψ, 0).
//! - `offset_m` (default [0, 0, 0]): the stream's origin in world coordinates, m.
//!
//! Δz and Δr depend on `up_axis` only: the yaw and the offset cancel in the difference of two
//! bodies' positions and in the horizontal norm. They matter for absolute positions.
//!
//! Orientations (the NatNet quaternions) are not converted: no part of a run uses them (the
//! feedback uses the two positions). `rig link mocap` prints them raw, in the stream frame.
//!
//! The simulated plant (`rig plant --mocap-up-axis y`) uses the inverse,
//! [`StreamToWorld::to_stream`], to stream like Motive.

use nalgebra::{Matrix3, Rotation3, Vector3};
use serde::{Deserialize, Serialize};

use crate::frame::{Mocap, Vector, World};

/// Which stream axis points up (also `rig plant --mocap-up-axis`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum UpAxis {
    /// y up: Motive's default (right-handed x, y-up, z); stream (x, y, z) = world (x, z, −y).
    Y,
    /// z up: as the rig's world frame (Motive's "Up Axis" streaming setting = Z).
    Z,
}

/// A position in the MoCap stream's own frame (as Motive sends it), m.
pub type StreamPosition = Vector<Mocap>;

/// A position in the rig's world frame (z up), m.
pub type WorldPosition = Vector<World>;

/// Why a stream frame was refused (the caller adds the file and key).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FrameError {
    /// The yaw is not finite or beyond one turn.
    #[error("{0}°: must be a finite angle in [-360, 360] degrees")]
    Rotation(f64),
    /// An offset coordinate is not finite.
    #[error("{0:?}: every coordinate must be a finite number of metres")]
    Offset([f64; 3]),
}

/// The conversion from the stream frame to the world frame (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StreamToWorld {
    /// R = R_z(ψ) · R_up: world = R · stream + offset.
    rotation: Rotation3<f64>,
    offset_m: Vector3<f64>,
}

/// R_up: the rotation that levels a stream whose up axis is `up`.
fn levelling(up: UpAxis) -> Rotation3<f64> {
    match up {
        UpAxis::Z => Rotation3::identity(),
        // world (x, y, z) = (x_m, −z_m, y_m): +90° about x.
        UpAxis::Y => Rotation3::from_matrix_unchecked(Matrix3::new(
            1.0, 0.0, 0.0, //
            0.0, 0.0, -1.0, //
            0.0, 1.0, 0.0,
        )),
    }
}

impl StreamToWorld {
    /// The conversion for a stream whose up axis is `up`, yawed by `rotation_deg` about world z,
    /// with its origin at `offset_m` in the world frame.
    pub fn new(up: UpAxis, rotation_deg: f64, offset_m: [f64; 3]) -> Result<Self, FrameError> {
        if !(rotation_deg.is_finite() && rotation_deg.abs() <= 360.0) {
            return Err(FrameError::Rotation(rotation_deg));
        }
        if !offset_m.iter().all(|v| v.is_finite()) {
            return Err(FrameError::Offset(offset_m));
        }
        let (s, c) = rotation_deg.to_radians().sin_cos();
        // Built from its sine and cosine (not from_axis_angle) so that 90° is exact.
        let yaw = Rotation3::from_matrix_unchecked(Matrix3::new(
            c, -s, 0.0, //
            s, c, 0.0, //
            0.0, 0.0, 1.0,
        ));
        Ok(StreamToWorld {
            rotation: yaw * levelling(up),
            offset_m: Vector3::from(offset_m),
        })
    }

    /// A stream already in the world frame (z up, no yaw, no offset).
    pub fn identity() -> Self {
        StreamToWorld {
            rotation: levelling(UpAxis::Z),
            offset_m: Vector3::zeros(),
        }
    }

    /// The world position of a stream position.
    pub fn to_world(&self, p: StreamPosition) -> WorldPosition {
        Vector::from_nalgebra(self.rotation * p.as_nalgebra() + self.offset_m)
    }

    /// The stream position of a world position (the inverse of [`StreamToWorld::to_world`]).
    pub fn to_stream(&self, p: WorldPosition) -> StreamPosition {
        Vector::from_nalgebra(self.rotation.inverse() * (p.as_nalgebra() - self.offset_m))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: [f64; 3], b: [f64; 3]) -> bool {
        a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-12)
    }

    #[test]
    fn a_y_up_sample_maps_to_world_x_minus_z_y() {
        let t = StreamToWorld::new(UpAxis::Y, 0.0, [0.0; 3]).unwrap();
        // Motive's up (+y) is world up; its long arm (+z) is world −y.
        let w = t.to_world(StreamPosition::new([1.0, 2.0, 3.0])).to_array();
        assert!(close(w, [1.0, -3.0, 2.0]), "{w:?}");
        let up = t.to_world(StreamPosition::new([0.0, 1.0, 0.0])).to_array();
        assert!(close(up, [0.0, 0.0, 1.0]), "{up:?}");
    }

    #[test]
    fn the_y_up_levelling_is_a_proper_rotation() {
        assert_eq!(levelling(UpAxis::Y).matrix().determinant(), 1.0);
        // x × y = z holds after the mapping (right-handed to right-handed).
        let t = StreamToWorld::new(UpAxis::Y, 0.0, [0.0; 3]).unwrap();
        let [x, y, z] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
            .map(|v| t.to_world(StreamPosition::new(v)).to_array());
        let cross = [
            x[1] * y[2] - x[2] * y[1],
            x[2] * y[0] - x[0] * y[2],
            x[0] * y[1] - x[1] * y[0],
        ];
        assert!(close(cross, z));
    }

    #[test]
    fn z_up_without_yaw_or_offset_is_the_identity() {
        let t = StreamToWorld::new(UpAxis::Z, 0.0, [0.0; 3]).unwrap();
        assert_eq!(t, StreamToWorld::identity());
        let p = [0.5, -1.25, 4.0];
        assert_eq!(t.to_world(StreamPosition::new(p)).to_array(), p);
    }

    #[test]
    fn yaw_then_offset() {
        let t = StreamToWorld::new(UpAxis::Z, 90.0, [10.0, 20.0, 1.0]).unwrap();
        // Stream +x points along world +y after a 90° yaw; then the origin moves.
        let w = t.to_world(StreamPosition::new([1.0, 0.0, 0.5])).to_array();
        assert!(close(w, [10.0, 21.0, 1.5]), "{w:?}");
        // y up and a yaw: the levelling comes first.
        let t = StreamToWorld::new(UpAxis::Y, -90.0, [0.0; 3]).unwrap();
        let w = t.to_world(StreamPosition::new([0.0, 2.0, 1.0])).to_array();
        assert!(close(w, [-1.0, 0.0, 2.0]), "{w:?}");
    }

    #[test]
    fn to_stream_inverts_to_world() {
        for up in [UpAxis::Y, UpAxis::Z] {
            let t = StreamToWorld::new(up, 33.0, [0.3, -2.0, 0.7]).unwrap();
            let w = WorldPosition::new([1.5, -0.25, 6.0]);
            assert!(close(t.to_world(t.to_stream(w)).to_array(), w.to_array()));
        }
    }

    #[test]
    fn a_difference_keeps_its_height_and_horizontal_norm_under_yaw_and_offset() {
        let plain = StreamToWorld::new(UpAxis::Y, 0.0, [0.0; 3]).unwrap();
        let moved = StreamToWorld::new(UpAxis::Y, 127.0, [3.0, -4.0, 0.5]).unwrap();
        let (a, b) = (
            StreamPosition::new([1.0, 5.0, 2.0]),
            StreamPosition::new([-0.5, 0.2, 0.4]),
        );
        let delta = |t: &StreamToWorld| {
            let (a, b) = (t.to_world(a).to_array(), t.to_world(b).to_array());
            let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
            (d[2], d[0].hypot(d[1]))
        };
        let ((dz0, dr0), (dz1, dr1)) = (delta(&plain), delta(&moved));
        assert!((dz0 - 4.8).abs() < 1e-12 && (dz1 - dz0).abs() < 1e-12);
        assert!((dr1 - dr0).abs() < 1e-12);
    }

    #[test]
    fn bad_rotations_and_offsets_are_refused() {
        for deg in [f64::NAN, f64::INFINITY, 361.0, -400.0] {
            let e = StreamToWorld::new(UpAxis::Y, deg, [0.0; 3]).unwrap_err();
            assert!(matches!(e, FrameError::Rotation(_)), "{deg}: {e}");
        }
        let bad = [0.0, f64::NAN, 0.0];
        assert!(matches!(
            StreamToWorld::new(UpAxis::Z, 0.0, bad),
            Err(FrameError::Offset(_))
        ));
        assert!(StreamToWorld::new(UpAxis::Z, -360.0, [1.0; 3]).is_ok());
    }
}
