//! # canopen — a sans-I/O CANopen master for CiA 402 drives
//!
//! The CANopen (CiA 301) master and the CiA 402 drive profile that move the rig's spool motor and
//! its three slider drives, as pure functions and state machines over CAN frames: no I/O, no
//! threads, no sockets, no clocks (time comes in as seconds on the caller's monotonic clock), so
//! every exchange replays exactly. The transport (SLCAN, SocketCAN, an in-memory bus) and the wall
//! clock live in `rig::link::can`, which feeds received frames in and sends what comes out.
//!
//! What it implements:
//!
//! - **NMT**: commands (start, stop, enter pre-operational, resets) and the heartbeat consumer
//!   with NMT supervision (boot-up, a node leaving operational, silence → drive lost).
//! - **SDO**: a client for expedited and segmented transfers, upload and download, with abort
//!   codes and their CiA 301 names and a per-answer timeout ([`SdoTransfer`]); block transfers are
//!   not spoken. [`sim::SimDrive`] is the server side.
//! - **PDO mapping**: the mapping records and the CiA 301 SDO sequence that configures a PDO
//!   ([`codec::PdoConfig`]); the master maps RPDO1 (controlword + setpoint) and TPDO1/TPDO2
//!   (statusword, position, torque; velocity, current) and runs them on SYNC.
//! - **CiA 402**: the power state machine from the statusword, the controlword that walks towards
//!   a [`PowerTarget`], the modes of operation (profile velocity, profile torque, cyclic
//!   synchronous position) and the 0x6502 supported-modes check.
//! - **Types**: [`NodeId`] (1..=127 by construction), the object indices by name ([`objects`]),
//!   and typed set-points ([`Setpoint`]: [`RadPerS`], [`NewtonMetres`], [`Metres`]) that the
//!   master checks against the node's [`DriveRole`] ([`SetpointError`]).
//!
//! | module | what |
//! |---|---|
//! | [`frame`] | [`CanFrame`]: 11/29-bit id, data or RTR, 0–8 bytes |
//! | [`node`] | [`NodeId`]: a node id 1..=127 |
//! | [`objects`] | object dictionary indices by name (`CONTROLWORD: Index = 0x6040`, …) |
//! | [`codec`] | CiA 301 frames: NMT, SYNC, heartbeat, EMCY, expedited and segmented SDO + abort codes, PDO mapping |
//! | [`cia402`] | statusword → state, controlword commands, modes of operation, 0x6502 bits |
//! | [`scaling`] | SI ↔ drive units (counts, SmartMotor velocity units, per mille torque) |
//! | [`setpoint`] | [`Setpoint`] and its units |
//! | [`master`] | the sans-I/O CANopen master: start-up, PDOs, SYNC, heartbeat consumer |
//! | [`sim`] | a simulated CiA 402 drive over frames (tests, simulated plant) |
//!
//! Units: SI. Spool velocity in rad/s and torque in N·m at the spool shaft, slider positions in
//! metres along the rail, up positive, as in the kinematics; on the wire, encoder counts, drive
//! velocity units and per mille of the rated torque and current ([`DriveScaling`]). Signs: a
//! positive spool velocity or torque pays out (tether length grows).

pub mod cia402;
pub mod codec;
pub mod frame;
pub mod master;
pub mod node;
pub mod objects;
pub mod scaling;
pub mod setpoint;
pub mod sim;

pub use cia402::{Cia402State, OperationMode, PowerTarget};
pub use frame::{CanFrame, CanId, FrameError};
pub use master::{
    DriveFeedback, DriveRole, Master, MasterConfig, MasterEvent, NodeConfig, NodePhase,
    SdoTransfer, SetpointError,
};
pub use node::{BadNodeId, NodeId};
pub use scaling::DriveScaling;
pub use setpoint::{Metres, NewtonMetres, RadPerS, Setpoint, SetpointKind};
