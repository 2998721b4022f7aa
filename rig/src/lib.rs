//! # rig — the hanging-tether test rig
//!
//! The library behind the `rig` binary. A run plays a stored wave profile through the 3-PSR
//! platform's inverse kinematics, reads every sensor, runs the reel controller from the [`reel`]
//! crate and logs everything on one clock, against the simulated plant or the real hardware.
//!
//! | module | what |
//! |---|---|
//! | [`config`] | `profiles/rig.toml`: geometry, limits, tether, spool, site, plant parameters |
//! | [`csv_columns`] | CSV headers: columns by name, byte-order mark stripped, duplicates refused |
//! | [`decimal`] | fast float text, byte-identical to `{x}` (Display) and to ryu |
//! | [`psr`] | 3-PSR geometry, inverse and forward kinematics, workspace and rate checks |
//! | [`profile`] | wave profile files, validation, generators and playback |
//! | [`link`] | device links and wire codecs: UDP, serial, CAN |
//! | [`plant`] | the simulated plant: mechanism, reel and motor, tether, sensors, faults |
//! | [`msg`] | the message vocabulary: sensor samples, readings, actuation, ground truth |
//! | [`frame`] | frame-tagged vectors (world, platform, NED, MoCap), the relative position Δ |
//! | [`experiment`] | experiment and campaign specs, the runner, logging, results folders |
//! | [`replay`] | run recordings (`replay.mcap`) and `rig replay` |
//! | [`report`] | summaries, tables and plots |
//! | [`rt`] | real-time loops: absolute deadlines, lateness, misses, watchdogs, shutdown |
//! | [`devices`] | the devices file (`devices.toml`): where every hardware link is |
//! | [`plant_process`] | `rig plant`: the simulated plant in real time over the real wires |
//!
//! ## Frames, signs and units
//!
//! SI units and radians inside; degrees only in human-facing files, with `_deg` in the name. World
//! frame: z up, origin on the floor at the centre of the mechanism's rail circle, x towards rail 1.
//! Platform attitude R = Rz(yaw)·Ry(pitch)·Rx(roll). Relative position Δ = UAV attachment − reel
//! tether exit.

pub mod config;
pub mod csv_columns;
pub mod decimal;
pub mod devices;
pub mod experiment;
pub mod frame;
pub mod link;
pub mod msg;
pub mod plant;
pub mod plant_process;
pub mod profile;
pub mod psr;
pub mod replay;
pub mod report;
pub mod rigfile;
pub mod rt;
