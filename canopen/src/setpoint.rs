//! Typed set-points: [`Setpoint`] carries its unit, and [`Master::set_setpoint`] refuses one
//! whose kind is not the node's [`DriveRole`] (a torque in N·m sent to a velocity-mode drive
//! would otherwise be scaled as rad/s without a word).
//!
//! [`Master::set_setpoint`]: crate::Master::set_setpoint
//! [`DriveRole`]: crate::DriveRole

use std::fmt;

/// An angular velocity (rad/s) of the spool shaft; positive pays out.
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd, Default)]
pub struct RadPerS(pub f64);

/// A torque (N·m) at the spool shaft; positive pays out.
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd, Default)]
pub struct NewtonMetres(pub f64);

/// A slider position (m) along its rail, up positive.
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd, Default)]
pub struct Metres(pub f64);

/// A drive's set-point with its unit; its kind must match the node's role.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Setpoint {
    /// Profile velocity (0x60FF), for [`DriveRole::SpoolVelocity`](crate::DriveRole::SpoolVelocity).
    Velocity(RadPerS),
    /// Profile torque (0x6071), for [`DriveRole::SpoolTorque`](crate::DriveRole::SpoolTorque).
    Torque(NewtonMetres),
    /// Cyclic synchronous position (0x607A), for [`DriveRole::Slider`](crate::DriveRole::Slider).
    Position(Metres),
}

/// The kind of a [`Setpoint`] (for messages and matching).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SetpointKind {
    /// rad/s.
    Velocity,
    /// N·m.
    Torque,
    /// m.
    Position,
}

impl Setpoint {
    /// Its kind.
    pub fn kind(self) -> SetpointKind {
        match self {
            Setpoint::Velocity(_) => SetpointKind::Velocity,
            Setpoint::Torque(_) => SetpointKind::Torque,
            Setpoint::Position(_) => SetpointKind::Position,
        }
    }

    /// The value in its SI unit.
    pub fn si(self) -> f64 {
        match self {
            Setpoint::Velocity(RadPerS(v))
            | Setpoint::Torque(NewtonMetres(v))
            | Setpoint::Position(Metres(v)) => v,
        }
    }
}

impl fmt::Display for SetpointKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            SetpointKind::Velocity => "a velocity (rad/s)",
            SetpointKind::Torque => "a torque (N·m)",
            SetpointKind::Position => "a position (m)",
        })
    }
}
