//! The runner's seams: small traits between the tick and everything it drives.
//!
//! Data flows one way through a tick (copper-rs style): [`Backend`] readings (sensors) →
//! [`AltitudeFilter`] / [`DgpsGateCheck`] / [`HoldEstimate`] (tasks) → [`SpoolController`] →
//! [`Actuation`] back to the [`Backend`] (actuators). The lock-step simulation plugs the simulated
//! plant in as its backend ([`super::sim`]); the hardware backend ([`super::hw`]) plugs in the
//! device links with the same tick code and a [`super::clock::MonotonicClock`].
//!
//! Frames and units: world frame z up, metres, radians, seconds; Δ = UAV attachment − reel
//! tether exit. Positive spool voltage/torque pays out.

use super::spec::FaultSpec;
use crate::frame::{Platform, RelativePosition, Vector, World};
pub use crate::msg::{
    Actuation, ControlInput, DgpsSample, GateDecision, GroundTruth, ImuSample, MocapSample,
    PlatformTarget, Readings, ReelReading, SpoolCommand, SurrogateSample,
};

/// The rig, simulated or real: takes the tick's actuation, returns what the sensors saw.
pub trait Backend {
    /// Advances by one tick of `dt_s` with `command`; fills `out` (cleared first).
    fn advance(&mut self, dt_s: f64, command: &Actuation, out: &mut Readings)
    -> Result<(), String>;
    /// Ground truth after the last advance, if the backend knows it.
    fn truth(&self) -> Option<GroundTruth>;
    /// Injects a fault (simulation); `Err` says why it cannot.
    fn inject(&mut self, fault: &FaultSpec) -> Result<(), String>;
    /// Real time only: the latency from a surrogate datagram's arrival to the spool command sent
    /// after it, over the run so far (None where it is not measured, e.g. lock step).
    fn datagram_to_command(&self) -> Option<crate::rt::LatencySummary> {
        None
    }
    /// Called by the runner at the end of every tick with the tick's final command (after the
    /// controller and the safety supervisor), so that a real-time backend sends it at once
    /// rather than at the next tick's [`Backend::advance`] (which gets the same command again).
    /// Lock-step backends apply the command in `advance` and ignore this. `Err` ends the run as
    /// a device failure.
    fn actuate(&mut self, _command: &Actuation) -> Result<(), String> {
        Ok(())
    }
    /// Real time only: opens the links and brings the devices up, once, before tick 0 (the run
    /// clock starts after it). `Err` says which device failed and why; nothing has moved.
    fn start(&mut self) -> Result<(), String> {
        Ok(())
    }
    /// Hands the notes raised since the last call (device faults, warnings) to `sink`, oldest
    /// first; the runner logs them as events. Notes are rare: formatting them is not on the
    /// per-tick path.
    fn drain_notes(&mut self, _sink: &mut dyn FnMut(NoteKind, &str)) {}
    /// Real time only: the surrogate datagrams' arrival stamp (published by the receiver
    /// thread), which the run clock's phase lock follows; None where there is no such stream.
    fn surrogate_arrivals(&self) -> Option<crate::rt::ArrivalStamp> {
        None
    }
}

/// What kind of note a backend raises (see [`Backend::drain_notes`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NoteKind {
    /// Worth knowing (set-up, teardown): an `info` event.
    Info,
    /// The run is not what it seems (e.g. actuators log-only): an `info` event marked `warning:`.
    Warning,
    /// A device failed (a drive lost or faulted): a `fault` event.
    Fault,
}

/// What the tick needs from inverse kinematics.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct IkGeometry {
    /// Slider setpoints (m).
    pub sliders_m: [f64; 3],
    /// Mast top (dGPS base antenna) − reel tether exit (m).
    pub mast_minus_reel_exit_m: Vector<World>,
    /// The world z axis in platform coordinates (the platform rotation's third row), to turn a
    /// platform-frame specific force into its world-vertical component.
    pub world_z_in_platform: Vector<Platform>,
}

/// The mechanism's inverse kinematics.
pub trait Kinematics {
    /// The geometry for a commanded pose; `Err` names the violated limit.
    fn inverse(&mut self, pose: &PlatformTarget) -> Result<IkGeometry, String>;
}

/// The relative-altitude estimator's output.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AltitudeState {
    /// Δz (m).
    pub dz_m: f64,
    /// Δż (m/s).
    pub dz_dot_mps: f64,
    /// Δz̈ (m/s²).
    pub dz_ddot_mps2: f64,
    /// Accelerometer 1 bias (m/s²).
    pub mu1_mps2: f64,
    /// Accelerometer 2 bias (m/s²).
    pub mu2_mps2: f64,
}

/// The relative-altitude Kalman filter (one step per tick).
pub trait AltitudeFilter {
    /// (Re)starts the filter at Δz = `initial_dz_m`.
    fn start(&mut self, initial_dz_m: f64) -> Result<(), String>;
    /// One predict-update step with an optional Δz sample and the two Δz̈ measurements.
    fn step(&mut self, dz_m: Option<f64>, acc1_mps2: f64, acc2_mps2: f64) -> AltitudeState;
}

/// The dGPS message gate.
pub trait DgpsGateCheck {
    /// The decision on one message (local arrival time, GNSS time, Δz).
    fn check(&mut self, local_time_s: f64, itow_ms: u32, dz_m: f64) -> GateDecision;
}

/// The first-order-hold baseline estimate.
pub trait HoldEstimate {
    /// A new Δz sample at `t_s`.
    fn update(&mut self, t_s: f64, dz_m: f64);
    /// The estimate at `t_s`, once there is one.
    fn estimate(&self, t_s: f64) -> Option<f64>;
}

/// What a controller did (the catenary controller fills every field; the taut only `demand`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlReport {
    /// The spool command.
    pub demand: SpoolCommand,
    /// L_ref (m).
    pub reference_length_m: Option<f64>,
    /// The low-pass commanded length (m).
    pub commanded_length_m: Option<f64>,
    /// Commanded − measured (m).
    pub length_error_m: Option<f64>,
    /// The low-pass coefficient.
    pub alpha: Option<f64>,
    /// Whether the low pass is active.
    pub low_pass_active: Option<bool>,
    /// Proportional gain in use.
    pub kp: Option<f64>,
    /// Derivative gain in use.
    pub kd: Option<f64>,
}

impl ControlReport {
    /// A report of the command alone (the taut controller's).
    pub fn command_only(demand: SpoolCommand) -> Self {
        ControlReport {
            demand,
            reference_length_m: None,
            commanded_length_m: None,
            length_error_m: None,
            alpha: None,
            low_pass_active: None,
            kp: None,
            kd: None,
        }
    }
}

/// A reel controller.
pub trait SpoolController {
    /// One controller step.
    fn step(&mut self, input: &ControlInput) -> ControlReport;
}

/// The theory the run is compared with.
pub trait TheoryModel {
    /// The paper's reference length L_ref for Δ (m).
    fn reference_length_m(&self, d: RelativePosition) -> Option<f64>;
    /// The elastic catenary at the UAV for an unstretched length: (tension N, arrival angle rad).
    fn catenary_at_uav(&mut self, d: RelativePosition, length_m: f64) -> Option<(f64, f64)>;
}
