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

use super::sample::GateLabel;
use super::spec::FaultSpec;

/// The spool command (positive pays out).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SpoolDemand {
    /// Motor voltage (V).
    Voltage(f64),
    /// Motor torque (N·m), the drive's torque mode.
    Torque(f64),
}

impl Default for SpoolDemand {
    fn default() -> Self {
        SpoolDemand::Voltage(0.0)
    }
}

/// What the runner commands each tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Actuation {
    /// Slider setpoints from inverse kinematics (m).
    pub slider_setpoints_m: [f64; 3],
    /// The spool command.
    pub spool: SpoolDemand,
}

/// The surrogate's latest reading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurrogateReading {
    /// Load cell: the vertical tension component through the fulcrum (N).
    pub load_n: f64,
    /// Potentiometer arrival angle β above the horizontal (rad).
    pub arrival_angle_rad: f64,
}

/// The latest motion-capture frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MocapReading {
    /// Capture time (s, run clock).
    pub capture_time_s: f64,
    /// UAV attachment, world (m).
    pub uav_m: [f64; 3],
    /// Reel tether exit, world (m).
    pub reel_exit_m: [f64; 3],
}

/// One dGPS message.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DgpsReading {
    /// Arrival time (s, run clock).
    pub arrival_time_s: f64,
    /// GNSS time of week (ms).
    pub itow_ms: u32,
    /// UAV − mast antenna, NED (m): north = world +x, east = world −y, down = world −z.
    pub rel_ned_m: [f64; 3],
    /// The receiver's validity flag.
    pub valid: bool,
}

/// The reel's own sensors.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ReelState {
    /// Encoder: paid-out (unstretched) length (m).
    pub length_m: f64,
    /// Line speed (m/s, > 0 paying out).
    pub spool_speed_mps: f64,
    /// Motor current (A).
    pub motor_current_a: f64,
    /// Guide-arm departure angle γ (rad).
    pub departure_angle_rad: f64,
    /// The spool drive's fault flag.
    pub drive_fault: bool,
}

/// Everything that arrived during one tick (the latest sample of each stream; every dGPS message).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Readings {
    /// The surrogate's latest datagram this tick.
    pub surrogate: Option<SurrogateReading>,
    /// The latest MoCap frame this tick.
    pub mocap: Option<MocapReading>,
    /// dGPS messages this tick, in arrival order (the Vec is reused: no allocation per tick).
    pub dgps: Vec<DgpsReading>,
    /// Accelerometer 1's latest specific force, platform frame (m/s²).
    pub imu1: Option<[f64; 3]>,
    /// Accelerometer 2's latest specific force, platform frame (m/s²).
    pub imu2: Option<[f64; 3]>,
    /// The reel.
    pub reel: ReelState,
    /// Slider positions reported by the drives (m).
    pub sliders_m: [f64; 3],
}

impl Readings {
    /// Empties the per-tick streams (keeps the dGPS Vec's capacity).
    pub fn clear(&mut self) {
        self.surrogate = None;
        self.mocap = None;
        self.dgps.clear();
        self.imu1 = None;
        self.imu2 = None;
    }
}

/// Ground truth, where the backend knows it (simulation).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Truth {
    /// Δz (m).
    pub dz_m: f64,
    /// Δr (m).
    pub dr_m: f64,
    /// dΔz/dt (m/s).
    pub dz_dot_mps: f64,
    /// Tether tension at the UAV (N).
    pub tension_top_n: f64,
    /// Tether tension at the reel exit (N).
    pub tension_bottom_n: f64,
    /// Arrival angle β (rad).
    pub arrival_angle_rad: f64,
    /// Departure angle γ (rad).
    pub departure_angle_rad: f64,
    /// Motor torque (N·m).
    pub motor_torque_nm: f64,
    /// Motor voltage (V).
    pub motor_voltage_v: f64,
}

/// The rig, simulated or real: takes the tick's actuation, returns what the sensors saw.
pub trait Backend {
    /// Advances by one tick of `dt_s` with `command`; fills `out` (cleared first).
    fn advance(&mut self, dt_s: f64, command: &Actuation, out: &mut Readings)
    -> Result<(), String>;
    /// Ground truth after the last advance, if the backend knows it.
    fn truth(&self) -> Option<Truth>;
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
    /// Real time only: write the raw wire captures (dGPS bytes, NatNet datagrams, CAN frames)
    /// into `dir` (the run folder) once the links open ([`crate::devices::capture`]).
    fn capture_wire(&mut self, _dir: &std::path::Path) {}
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

/// The commanded platform state (heave about neutral, radians).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PoseCommand {
    /// Heave about the neutral height (m).
    pub heave_m: f64,
    /// Pitch (rad).
    pub pitch_rad: f64,
    /// Roll (rad).
    pub roll_rad: f64,
}

/// What the tick needs from inverse kinematics.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct IkGeometry {
    /// Slider setpoints (m).
    pub sliders_m: [f64; 3],
    /// Mast top (dGPS base antenna) − reel tether exit, world (m).
    pub mast_minus_reel_exit_m: [f64; 3],
    /// The world z axis in platform coordinates (the platform rotation's third row), to turn a
    /// platform-frame specific force into its world-vertical component.
    pub world_z_in_platform: [f64; 3],
}

/// The mechanism's inverse kinematics.
pub trait Kinematics {
    /// The geometry for a commanded pose; `Err` names the violated limit.
    fn inverse(&mut self, pose: &PoseCommand) -> Result<IkGeometry, String>;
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
    fn check(&mut self, local_time_s: f64, itow_ms: u32, dz_m: f64) -> GateLabel;
}

/// The first-order-hold baseline estimate.
pub trait HoldEstimate {
    /// A new Δz sample at `t_s`.
    fn update(&mut self, t_s: f64, dz_m: f64);
    /// The estimate at `t_s`, once there is one.
    fn estimate(&self, t_s: f64) -> Option<f64>;
}

/// What a controller sees.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControlInputs {
    /// Δz (m).
    pub dz_m: f64,
    /// Δż (m/s).
    pub dz_dot_mps: f64,
    /// Δr (m).
    pub dr_m: f64,
    /// Measured paid-out length (m).
    pub length_m: f64,
    /// Spool line speed (m/s).
    pub spool_speed_mps: f64,
}

/// What a controller did (the catenary controller fills every field; the taut only `demand`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControlReport {
    /// The spool command.
    pub demand: SpoolDemand,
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

/// A reel controller.
pub trait SpoolController {
    /// One controller step.
    fn step(&mut self, input: &ControlInputs) -> ControlReport;
}

/// The theory the run is compared with.
pub trait TheoryModel {
    /// The paper's reference length L_ref for Δ (m).
    fn reference_length_m(&self, dr_m: f64, dz_m: f64) -> Option<f64>;
    /// The elastic catenary at the UAV for an unstretched length: (tension N, arrival angle rad).
    fn catenary_at_uav(&mut self, dr_m: f64, dz_m: f64, length_m: f64) -> Option<(f64, f64)>;
}
