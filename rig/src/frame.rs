//! Frame-tagged 3-vectors: a position or a force says which frame it is in, so that a NED
//! vector cannot be added to a world vector by mistake (it does not compile).
//!
//! | frame | axes | where |
//! |---|---|---|
//! | [`World`] | z up; origin on the floor at the centre of the rail circle, x towards rail 1 | positions, Δ |
//! | [`Platform`] | the moving platform's body frame (R = Rz·Ry·Rx maps it to world) | IMU specific force |
//! | [`Ned`] | north = world +x, east = world −y, down = world −z | dGPS relative position |
//! | [`Mocap`] | the MoCap stream's own axes (Motive: y up by default) | NatNet positions |
//!
//! One conversion per pair that exists: [`Vector::<Ned>::to_world`] and
//! [`Vector::<World>::to_ned`] (exact: sign flips only); MoCap → world goes through the
//! `[mocap]` frame keys ([`crate::devices::mocap_frame::StreamToWorld`]); platform → world is
//! the platform's attitude (the tick uses its third row, [`Vector::<Platform>::dot`] with the
//! world z axis in platform coordinates).
//!
//! Values are metres (positions) or m/s² (specific force), as the field name says. Values
//! from outside (a wire) are built with [`Vector::try_new`], which refuses non-finite
//! coordinates; values computed inside the rig use [`Vector::new`].

use std::fmt::Debug;
use std::marker::PhantomData;
use std::ops::{Add, Index, Sub};

use nalgebra::Vector3;

/// A coordinate frame (a marker type).
pub trait Frame: Copy + Debug + PartialEq + Default + 'static {
    /// The frame's name, for messages.
    const NAME: &'static str;
}

/// The rig's world frame: z up.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct World;
/// The moving platform's body frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Platform;
/// North, east, down: north = world +x, east = world −y, down = world −z.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Ned;
/// The MoCap stream's own axes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Mocap;

impl Frame for World {
    const NAME: &'static str = "world";
}
impl Frame for Platform {
    const NAME: &'static str = "platform";
}
impl Frame for Ned {
    const NAME: &'static str = "NED";
}
impl Frame for Mocap {
    const NAME: &'static str = "MoCap";
}

/// A 3-vector in frame `F`.
#[derive(Clone, Copy, PartialEq, Default)]
pub struct Vector<F: Frame> {
    v: Vector3<f64>,
    frame: PhantomData<F>,
}

impl<F: Frame> Debug for Vector<F> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}{:?}", F::NAME, self.to_array())
    }
}

/// A vector from outside with a non-finite coordinate.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("{frame} vector {xyz:?}: every coordinate must be finite")]
pub struct NonFinite {
    /// The frame's name.
    pub frame: &'static str,
    /// The coordinates received.
    pub xyz: [f64; 3],
}

impl<F: Frame> Vector<F> {
    /// A vector computed inside the rig (no check).
    pub const fn new(xyz: [f64; 3]) -> Self {
        Vector {
            v: Vector3::new(xyz[0], xyz[1], xyz[2]),
            frame: PhantomData,
        }
    }

    /// A vector from outside (a wire, a file): refused unless every coordinate is finite.
    pub fn try_new(xyz: [f64; 3]) -> Result<Self, NonFinite> {
        if xyz.iter().all(|c| c.is_finite()) {
            Ok(Self::new(xyz))
        } else {
            Err(NonFinite {
                frame: F::NAME,
                xyz,
            })
        }
    }

    /// The same coordinates in nalgebra's type.
    pub fn from_nalgebra(v: Vector3<f64>) -> Self {
        Vector {
            v,
            frame: PhantomData,
        }
    }

    /// The coordinates.
    pub fn to_array(self) -> [f64; 3] {
        [self.v.x, self.v.y, self.v.z]
    }

    /// The coordinates in nalgebra's type (for rotations).
    pub fn as_nalgebra(&self) -> &Vector3<f64> {
        &self.v
    }

    /// x.
    pub fn x(self) -> f64 {
        self.v.x
    }
    /// y.
    pub fn y(self) -> f64 {
        self.v.y
    }
    /// z.
    pub fn z(self) -> f64 {
        self.v.z
    }

    /// The scalar product with another vector of the same frame.
    pub fn dot(self, other: Self) -> f64 {
        self.v.x * other.v.x + self.v.y * other.v.y + self.v.z * other.v.z
    }
}

impl<F: Frame> Add for Vector<F> {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Self::from_nalgebra(self.v + o.v)
    }
}

impl<F: Frame> Sub for Vector<F> {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        Self::from_nalgebra(self.v - o.v)
    }
}

impl<F: Frame> Index<usize> for Vector<F> {
    type Output = f64;
    /// Coordinate 0, 1 or 2 (x, y, z).
    fn index(&self, i: usize) -> &f64 {
        &self.v[i]
    }
}

impl Vector<Ned> {
    /// The world vector: (north, −east, −down).
    pub fn to_world(self) -> Vector<World> {
        Vector::new([self.v.x, -self.v.y, -self.v.z])
    }
}

impl Vector<World> {
    /// The NED vector: (x, −y, −z).
    pub fn to_ned(self) -> Vector<Ned> {
        Vector::new([self.v.x, -self.v.y, -self.v.z])
    }

    /// The horizontal norm √(x² + y²).
    pub fn horizontal_norm(self) -> f64 {
        self.v.x.hypot(self.v.y)
    }
}

/// A world position (m).
pub type WorldPosition = Vector<World>;

/// The relative position Δ = UAV attachment − reel tether exit: Δr the horizontal distance
/// (≥ 0), Δz the height of the UAV above the reel exit (m).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RelativePosition {
    /// Δr, horizontal (m, ≥ 0).
    pub dr_m: f64,
    /// Δz, up (m).
    pub dz_m: f64,
}

impl RelativePosition {
    /// Δ of a world vector UAV − reel exit.
    pub fn from_world(d: Vector<World>) -> Self {
        RelativePosition {
            dr_m: d.horizontal_norm(),
            dz_m: d.z(),
        }
    }

    /// Δ between the UAV attachment and the reel exit.
    pub fn between(uav: Vector<World>, reel_exit: Vector<World>) -> Self {
        Self::from_world(uav - reel_exit)
    }

    /// Whether both components are finite.
    pub fn is_finite(self) -> bool {
        self.dr_m.is_finite() && self.dz_m.is_finite()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ned_to_world_flips_east_and_down() {
        let ned = Vector::<Ned>::new([1.0, 2.0, -3.0]);
        assert_eq!(ned.to_world().to_array(), [1.0, -2.0, 3.0]);
        assert_eq!(ned.to_world().to_ned(), ned);
    }

    #[test]
    fn outside_values_must_be_finite() {
        assert!(Vector::<Mocap>::try_new([0.0, f64::NAN, 1.0]).is_err());
        let e = Vector::<Ned>::try_new([f64::INFINITY, 0.0, 0.0]).unwrap_err();
        assert!(e.to_string().starts_with("NED vector"), "{e}");
        assert_eq!(
            Vector::<World>::try_new([1.0, 2.0, 3.0]).map(Vector::to_array),
            Ok([1.0, 2.0, 3.0])
        );
    }

    #[test]
    fn relative_position_is_horizontal_norm_and_height() {
        let uav = Vector::<World>::new([3.0, 4.0, 7.0]);
        let exit = Vector::<World>::new([0.0, 0.0, 2.0]);
        let d = RelativePosition::between(uav, exit);
        assert_eq!(
            d,
            RelativePosition {
                dr_m: 5.0,
                dz_m: 5.0
            }
        );
        assert!(d.is_finite());
        assert!(
            !RelativePosition {
                dr_m: f64::NAN,
                dz_m: 1.0
            }
            .is_finite()
        );
    }

    #[test]
    fn arithmetic_stays_in_frame() {
        let a = Vector::<Platform>::new([1.0, 2.0, 3.0]);
        let b = Vector::<Platform>::new([0.5, 0.5, 0.5]);
        assert_eq!((a - b).to_array(), [0.5, 1.5, 2.5]);
        assert_eq!((a + b).to_array(), [1.5, 2.5, 3.5]);
        assert_eq!(a.dot(b), 3.0);
    }
}
