//! # The simulated plant
//!
//! Mechanism, reel and motor, tether and sensors of the hanging-tether rig, advanced in lock step
//! with the runner on a simulated clock, deterministic for a seed and much faster than real time.
//!
//! ```text
//! Actuation ───────► sliders (rate limits + lag) ──► forward kinematics ──► reel exit, mast
//!                 └─► spool drive + DC motor ──► J·ω̇ = τ_motor + r·T_bottom − friction ──► length
//!            reel exit, UAV attachment, length ──► elastic catenary ──► tensions, angles
//!                                  everything ──► sensors (own rates, phases, noise, latency, faults)
//! ```
//!
//! - Time: [`Plant::advance`] advances by the caller's `dt` (the runner's 10 ms tick) in fixed
//!   sub-steps of 1/`substep_rate_hz` (1 kHz by default); samples come out in the caller's
//!   [`SensorBatch`], which is cleared and reused (no allocation per tick after warm-up).
//! - Frames and signs: world z up, origin and axes those of [`crate::psr`]. Δ = UAV attachment −
//!   reel exit; Δz up, Δr horizontal. Tether angles above the horizontal: arrival β at the UAV,
//!   departure γ at the reel (negative when the tether leaves the reel downward). The spool's angle,
//!   speed, torque and voltage are positive paying out; the tether length grows paying out.
//! - dGPS NED: north = world +x, east = world −y, down = world −z; it measures UAV − mast antenna.
//! - The tension that turns the spool is the tether tension at the reel exit, T_bottom, applied at
//!   the drum radius along the pay-out direction (the guide arm and follower turn the tether onto
//!   the drum; their friction and the angle change are neglected).
//! - Failure: a non-finite state, a catenary without solution or failed forward kinematics →
//!   [`PlantError::Diverged`] with the time and the reason.
//!
//! Every parameter is in [`PlantConfig`] (the `[plant]` tables of `profiles/rig.toml`); defaults
//! and their reasons are in `docs/plant.md`.

mod config;
pub mod dgps;
mod model;
pub mod reel;
pub mod sensors;
mod site;
pub mod slider;
pub mod tether_step;
mod types;

pub use config::{
    DgpsConfig, ImuConfig, MocapConfig, MotorConfig, PlantConfig, ReelConfig, ReelSensorConfig,
    SiteConfig, SliderConfig, SurrogateConfig, TetherConfig,
};
pub use model::{Plant, PlantSetup};
pub use site::Site;
pub use types::{InjectedFault, PlantError, SensorId};

#[cfg(test)]
mod golden;
#[cfg(test)]
mod tests;
