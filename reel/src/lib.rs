//! # reel — the smart tether reel
//!
//! Everything the smart reel computes, as pure functions and plain state machines: no I/O, no
//! threads, no clocks of its own (time comes in as an argument), so every result replays exactly.
//!
//! | module | what |
//! |---|---|
//! | [`tether`] | elastic catenary statics between the reel exit and the UAV attachment |
//! | [`reference`] | the paper's reference tether length model (eqs. 4, 5 and the 1.1–1.3 blend) |
//! | [`control`] | the gain-scheduled PD reel controller with the Schmitt-trigger low-pass; the taut baseline |
//! | [`estimate`] | the 5-state relative-altitude Kalman filter, the dGPS gate, first-order hold, Twiddle |
//!
//! The CANopen master and the CiA 402 drive profile that moves the reel's spool and the sliders are
//! their own crate, `canopen` (a protocol, not reel physics: its SI ↔ drive-unit scaling is a
//! property of the drive, so it moved with it).
//!
//! ## Frames, signs and units
//!
//! SI units and radians throughout. World frame z up. The relative position is
//! Δ = UAV attachment − reel tether exit: `dz_m` is positive when the UAV is above the reel, `dr_m`
//! is the horizontal distance (≥ 0). Tether angles are measured above the horizontal: the arrival
//! angle β at the UAV, the departure angle γ at the reel (negative when the tether leaves the reel
//! downward). Tether length grows when the reel pays out.

pub mod control;
pub mod estimate;
pub mod reference;
pub mod tether;
