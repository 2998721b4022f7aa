//! The plant's inputs and outputs: actuator commands, sensor samples, ground truth, faults, errors.
//!
//! Positions are world frame (z up, metres) unless a name says otherwise; the dGPS reports NED with
//! north = world +x, east = world −y, down = world −z. Times are plant time (seconds since the plant
//! started) except `sender_time_s` (the surrogate's clock) and `itow_ms` (GPS time of week).

use crate::psr::Pose;
use reel::control::SpoolCommand;

/// What the runner commands on one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActuatorCommand {
    /// Slider setpoints [m] (slider coordinates, as `psr` inverse kinematics gives them).
    pub slider_setpoints_m: [f64; 3],
    /// The spool drive command (positive pays out).
    pub spool: SpoolCommand,
}

/// One surrogate datagram's content (100 Hz).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurrogateSample {
    /// The surrogate's own clock at sampling [s].
    pub sender_time_s: f64,
    /// Load-cell reading: vertical tension component at the UAV through the fulcrum [N].
    pub load_n: f64,
    /// Arrival-angle potentiometer reading, above the horizontal [rad].
    pub arrival_angle_rad: f64,
}

/// One motion-capture frame: two rigid bodies (120 Hz).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MocapSample {
    /// Plant time of the exposure [s].
    pub capture_time_s: f64,
    /// Plant time the frame reaches the runner [s].
    pub arrival_time_s: f64,
    /// UAV attachment position, world [m].
    pub uav_m: [f64; 3],
    /// Reel tether exit position, world [m].
    pub reel_exit_m: [f64; 3],
}

/// One dGPS relative-position message (4 Hz): UAV − mast antenna.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DgpsSample {
    /// Plant time the message reaches the runner [s].
    pub arrival_time_s: f64,
    /// GPS time of week of the solution [ms].
    pub itow_ms: u32,
    /// UAV − mast antenna, north/east/down [m].
    pub rel_ned_m: [f64; 3],
    /// The receiver's own validity flag (true unless the receiver knows it has no fix).
    pub valid: bool,
}

/// One accelerometer sample (100 Hz).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuSample {
    /// Plant time of the sample [s].
    pub t_s: f64,
    /// Specific force R^T·(a + g·ẑ) in the platform frame, bias and noise included [m/s²].
    pub specific_force_mps2: [f64; 3],
}

/// The reel's own readings, refreshed every tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ReelReading {
    /// Encoder length (quantised) [m].
    pub length_m: f64,
    /// Spool surface speed, positive paying out [m/s].
    pub spool_speed_mps: f64,
    /// Motor current [A].
    pub motor_current_a: f64,
    /// Guide-arm departure angle, above the horizontal [rad].
    pub departure_angle_rad: f64,
    /// The spool drive reports a fault.
    pub drive_fault: bool,
}

/// The samples that arrived during one `advance`, in arrival order per sensor. Caller-owned and
/// reused: `advance` clears it first and never shrinks its capacity.
#[derive(Debug, Clone, Default)]
pub struct SensorBatch {
    /// Surrogate datagrams.
    pub surrogate: Vec<SurrogateSample>,
    /// Motion-capture frames.
    pub mocap: Vec<MocapSample>,
    /// dGPS messages.
    pub dgps: Vec<DgpsSample>,
    /// Accelerometer 1.
    pub imu1: Vec<ImuSample>,
    /// Accelerometer 2.
    pub imu2: Vec<ImuSample>,
    /// Reel readings at the end of the interval.
    pub reel: ReelReading,
    /// Surrogate datagrams that arrived corrupted during the interval (counted, not delivered).
    pub surrogate_corrupted: u32,
}

impl SensorBatch {
    /// Empties every list, keeping the allocations.
    pub fn clear(&mut self) {
        self.surrogate.clear();
        self.mocap.clear();
        self.dgps.clear();
        self.imu1.clear();
        self.imu2.clear();
        self.reel = ReelReading::default();
        self.surrogate_corrupted = 0;
    }
}

/// The plant's true state at the end of the last `advance`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroundTruth {
    /// Plant time [s].
    pub t_s: f64,
    /// Platform pose.
    pub pose: Pose,
    /// Slider positions [m].
    pub sliders_m: [f64; 3],
    /// Reel tether exit, world [m].
    pub reel_exit_m: [f64; 3],
    /// UAV attachment, world [m].
    pub uav_m: [f64; 3],
    /// dGPS base antenna on the mast, world [m].
    pub mast_top_m: [f64; 3],
    /// Δz = UAV − reel exit, vertical [m].
    pub dz_m: f64,
    /// Δr = horizontal distance UAV − reel exit [m].
    pub dr_m: f64,
    /// Rate of Δz [m/s].
    pub dz_dot_mps: f64,
    /// Paid-out unstretched length [m].
    pub length_m: f64,
    /// Stretched length of the suspended tether [m].
    pub stretched_length_m: f64,
    /// Tension at the UAV [N].
    pub tension_top_n: f64,
    /// Tension at the reel exit [N].
    pub tension_bottom_n: f64,
    /// Vertical tension component at the UAV (pulls it down) [N].
    pub v_top_n: f64,
    /// Arrival angle β [rad].
    pub arrival_angle_rad: f64,
    /// Departure angle γ [rad].
    pub departure_angle_rad: f64,
    /// Spool surface speed, positive paying out [m/s].
    pub spool_speed_mps: f64,
    /// Motor torque on the spool shaft [N·m].
    pub motor_torque_nm: f64,
    /// Motor terminal voltage [V].
    pub motor_voltage_v: f64,
    /// Motor current [A].
    pub motor_current_a: f64,
    /// The spool drive is faulted.
    pub spool_drive_fault: bool,
    /// Each slider drive is faulted.
    pub slider_drive_fault: [bool; 3],
}

/// A sensor, for dropouts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SensorId {
    /// The surrogate datagrams.
    Surrogate,
    /// Motion capture.
    Mocap,
    /// dGPS.
    Dgps,
    /// Accelerometer 1.
    Imu1,
    /// Accelerometer 2.
    Imu2,
    /// The reel's readings (they freeze at their last value).
    Reel,
}

/// A fault the runner injects at a time of its choosing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum InjectedFault {
    /// The sensor delivers nothing for `duration_s` from now.
    SensorDropout {
        /// Which sensor.
        sensor: SensorId,
        /// How long [s].
        duration_s: f64,
    },
    /// Every dGPS message for `duration_s` from now is stale or erroneous (as in a recovery).
    DgpsBurst {
        /// How long [s].
        duration_s: f64,
    },
    /// The spool drive faults: motor torque 0 from now on, `drive_fault` set (latched).
    SpoolDriveFault,
    /// Slider `slider` (0, 1, 2) faults: it brakes to a stop and holds (latched).
    SliderDriveFault {
        /// Slider index 0..3.
        slider: usize,
    },
    /// The next `count` surrogate datagrams arrive corrupted: counted and not delivered.
    SurrogateCorruption {
        /// How many datagrams.
        count: u32,
    },
}

/// Why the plant cannot go on (or could not start).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlantError {
    /// The state became non-finite, the catenary had no solution or the kinematics failed.
    #[error("plant diverged at t = {t_s:.3} s: {reason}")]
    Diverged {
        /// Plant time [s].
        t_s: f64,
        /// What failed.
        reason: String,
    },
    /// The setup cannot be simulated (invalid configuration, unreachable initial pose, …).
    #[error("plant setup: {0}")]
    Setup(String),
    /// `advance` was called with a non-finite setpoint or spool command (nothing moved).
    #[error("plant advance: actuator command must be finite, got {0}")]
    BadCommand(String),
    /// `advance` was called with a step that is not finite and positive.
    #[error("plant advance: dt must be finite and > 0, got {0}")]
    BadStep(f64),
}
