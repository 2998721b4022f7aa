//! # drive — CANopen and the CiA 402 drive profile, bus-agnostic
//!
//! Pure functions and state machines over CAN frames; no I/O, no clocks (time comes in as
//! seconds on the caller's monotonic clock). The `rig` crate runs them over a real bus.
//!
//! | module | what |
//! |---|---|
//! | [`frame`] | [`CanFrame`]: 11/29-bit id, data or RTR, 0–8 bytes |
//! | [`codec`] | CiA 301 frames: NMT, SYNC, heartbeat, EMCY, expedited and segmented SDO + abort codes, PDO mapping |
//! | [`cia402`] | statusword → state, controlword commands, modes of operation, 0x6502 bits |
//! | [`scaling`] | SI ↔ drive units (counts, SmartMotor velocity units, per mille torque) |
//! | [`master`] | the sans-I/O CANopen master: start-up, PDOs, SYNC, heartbeat consumer |
//! | [`sim`] | a simulated CiA 402 drive over frames (tests, simulated plant) |
//!
//! Signs: a positive spool velocity or torque pays out (tether length grows); slider positions
//! are metres along the rail, up positive, as in the kinematics.

pub mod cia402;
pub mod codec;
pub mod frame;
pub mod master;
pub mod scaling;
pub mod sim;

pub use cia402::{Cia402State, OperationMode, PowerTarget};
pub use frame::{CanFrame, CanId, FrameError};
pub use master::{
    DriveFeedback, DriveRole, Master, MasterConfig, MasterEvent, NodeConfig, NodePhase,
};
pub use scaling::DriveScaling;
