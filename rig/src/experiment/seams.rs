//! The runner's seams: small traits between the tick and everything it drives.
//!
//! Data flows one way through a tick (copper-rs style): [`Sensors`] → [`Readings`] →
//! [`AltitudeFilter`] / [`DgpsGateCheck`] / [`HoldEstimate`] (estimation) → [`SpoolController`]
//! → the supervisor → one [`Actuation`] to the [`Actuators`]. The seam is cut along what
//! really differs between the backends: both have sensors, actuators, a lifecycle and a clock;
//! only the lock-step simulation ([`super::sim`]) has a [`SteppedPlant`], [`FaultInjection`]
//! and ground truth; only the hardware backend ([`super::hw`]) has the real-time clock
//! ([`RunClock::real_time`]) and a [`RealTimeReport`]. The message types are
//! [`crate::msg`]'s; the models both backends share are built once, by
//! [`super::assembly::assemble`].
//!
//! Frames and units: world frame z up, metres, radians, seconds; Δ = UAV attachment − reel
//! tether exit. Positive spool voltage/torque pays out.

use super::spec::FaultSpec;
use crate::frame::{Platform, RelativePosition, Vector, World};
pub use crate::msg::{
    Actuation, ControlInput, DgpsSample, GateDecision, GroundTruth, ImuSample, MocapSample,
    PlatformTarget, Readings, ReelReading, SpoolCommand, SurrogateSample,
};
use crate::plant::PlantError;
use crate::psr::PsrError;
use crate::rt::{LatencySummary, PhaseLockSummary, RunClock};
use reel::estimate::EstimateError;

/// Why a device (a link, a stream, a drive) failed: it names its stream.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DeviceError {
    /// The stream's watchdog expired during the run.
    #[error("device `{stream}` lost: {reason}")]
    Lost {
        /// The stream (`surrogate`, `imu1`, `imu2`, …).
        stream: &'static str,
        /// The watchdog's reason.
        reason: String,
    },
    /// A link could not be opened or a device did not come up (before tick 0: nothing moved).
    #[error("{reason}")]
    Start {
        /// The stream or link (`can`, `receivers`).
        stream: &'static str,
        /// What failed, with the devices file.
        reason: String,
    },
}

impl DeviceError {
    /// The stream the error is about.
    pub fn stream(&self) -> &'static str {
        match self {
            DeviceError::Lost { stream, .. } | DeviceError::Start { stream, .. } => stream,
        }
    }
}

/// Sensors in: the readings that arrived since the last call.
pub trait Sensors {
    /// Fills `out` (the caller cleared its per-tick streams) with what arrived; `Err` for a lost
    /// device (the run ends).
    fn read(&mut self, out: &mut Readings) -> Result<(), DeviceError>;
}

/// Actuators out: the tick's final command, once per tick.
pub trait Actuators {
    /// Sends (real time) or keeps for the next plant step (lock step) the tick's final command;
    /// `Err` ends the run as a device failure.
    fn actuate(&mut self, command: &Actuation) -> Result<(), DeviceError>;
}

/// Bringing the devices up and down.
pub trait Lifecycle {
    /// Opens the links and brings the devices up, once, before tick 0 (the run clock starts
    /// after it); `Err` says which device failed and why; nothing has moved.
    fn start(&mut self) -> Result<(), DeviceError>;
    /// Leaves the devices safe (drives disabled) and closes the links; also on drop.
    fn stop(&mut self);
}

/// A simulated plant stepped in lock step with the tick (lock step only).
pub trait SteppedPlant {
    /// Advances the plant by `dt_s` with this tick's slider setpoints (inverse kinematics of the
    /// tick's pose) and the spool command of the last [`Actuators::actuate`].
    fn step(&mut self, dt_s: f64, slider_setpoints_m: &[f64; 3]) -> Result<(), PlantError>;
    /// The plant's ground truth after the last step.
    fn truth(&self) -> GroundTruth;
}

/// Fault injection (simulation only).
pub trait FaultInjection {
    /// Starts `fault` now.
    fn inject(&mut self, fault: &FaultSpec);
}

/// What a real-time backend measured over the run.
#[derive(Debug, Clone, PartialEq)]
pub struct RealTimeReport {
    /// The run clock's tick lateness.
    pub tick_lateness: LatencySummary,
    /// The run clock's phase lock to the surrogate datagrams, where there is one.
    pub phase_lock: Option<PhaseLockSummary>,
    /// From a surrogate datagram's arrival to the spool command sent after it (with CAN).
    pub datagram_to_command: Option<LatencySummary>,
}

/// The rig, simulated or real: sensors in, actuators out, a lifecycle and its clock; a
/// lock-step plant ([`Backend::stepped`]), fault injection ([`Backend::fault_injection`]) and
/// ground truth only where the backend has them.
///
/// One tick: [`RunClock::wait_for_tick`] → faults due → inverse kinematics → [`SteppedPlant::step`]
/// (lock step) → [`Sensors::read`] → estimation → control → supervisor → stop sequencer →
/// [`Actuators::actuate`] (the final command, once) → the row.
pub trait Backend: Sensors + Actuators + Lifecycle {
    /// The run clock: lock step ([`RunClock::lock_step`]) or real time ([`RunClock::real_time`]).
    fn clock(&mut self) -> &mut RunClock;
    /// Whether the backend runs in real time (the `[realtime]` thread settings apply).
    fn is_real_time(&self) -> bool;
    /// The plant to step, in lock step.
    fn stepped(&mut self) -> Option<&mut dyn SteppedPlant>;
    /// The plant's fault injection, in simulation.
    fn fault_injection(&mut self) -> Option<&mut dyn FaultInjection>;
    /// Ground truth after the last step, where the backend knows it (simulation).
    fn truth(&self) -> Option<GroundTruth>;
    /// Hands the notes raised since the last call (device faults, warnings) to `sink`, oldest
    /// first; the runner logs them as events.
    fn drain_notes(&mut self, sink: &mut dyn FnMut(NoteKind, &str));
    /// Real time only: what the clock and the links measured over the run.
    fn real_time_report(&self) -> Option<RealTimeReport>;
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
    fn inverse(&mut self, pose: &PlatformTarget) -> Result<IkGeometry, PsrError>;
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
    fn start(&mut self, initial_dz_m: f64) -> Result<(), EstimateError>;
    /// One predict-update step with an optional Δz sample and the two Δz̈ measurements (an
    /// absent one is not an update: the filter only predicts for it).
    fn step(
        &mut self,
        dz_m: Option<f64>,
        acc1_mps2: Option<f64>,
        acc2_mps2: Option<f64>,
    ) -> AltitudeState;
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
