//! The rig's one message vocabulary: what each sensor delivers, what the tick sends to the
//! actuators, and the simulated plant's ground truth. The simulated plant ([`crate::plant`])
//! fills a [`SensorBatch`]; the plant process (`rig plant`, [`crate::plant_process`]) puts the
//! same batch on the wires; the hardware backend maps the device receivers' samples into the
//! same types; the tick ([`crate::experiment`]) reads one [`Readings`] per tick and sends one
//! [`Actuation`]. Where `reel` has the type, it is `reel`'s: [`SpoolCommand`],
//! [`ControlInput`], [`GateDecision`]; the platform's commanded pose is
//! [`crate::psr::PlatformTarget`].
//!
//! Frames ([`crate::frame`]): positions are [`World`] vectors (z up, m); the dGPS relative
//! position is [`Ned`] (north = world +x, east = world −y, down = world −z); specific force is
//! [`Platform`] (m/s², ≈ +9.81 on z at rest). Times are f64 seconds: plant time in the simulated
//! plant, the run clock in the tick, except `sender_time_s` (the surrogate's own clock) and
//! `itow_ms` (GNSS time of week). Absent is `None`, never NaN.
//!
//! A new sensor is a change in three files: its sample type and its field in [`SensorBatch`]
//! and [`Readings`] here, its source (the plant's `sample` in `plant/model.rs`, or its receiver
//! and the hw mapping), and the stage that uses it (`experiment/feedback.rs`).

use crate::frame::{Ned, Platform, RelativePosition, Vector, World};
pub use crate::psr::PlatformTarget;
use crate::psr::Pose;
pub use reel::control::{ControlInput, SpoolCommand};
pub use reel::estimate::GateDecision;

/// One surrogate datagram's content (100 Hz).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurrogateSample {
    /// The surrogate's own clock at sampling (s).
    pub sender_time_s: f64,
    /// Load-cell reading: vertical tension component at the UAV through the fulcrum (N).
    pub load_n: f64,
    /// Arrival-angle potentiometer reading β, above the horizontal (rad).
    pub arrival_angle_rad: f64,
}

/// One motion-capture frame: the two rigid bodies (120 Hz), world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MocapSample {
    /// Time of the exposure (s).
    pub capture_time_s: f64,
    /// Time the frame reaches the runner (s).
    pub arrival_time_s: f64,
    /// UAV attachment (m).
    pub uav_m: Vector<World>,
    /// Reel tether exit (m).
    pub reel_exit_m: Vector<World>,
}

impl MocapSample {
    /// Δ = UAV − reel exit.
    pub fn relative_position(&self) -> RelativePosition {
        RelativePosition::between(self.uav_m, self.reel_exit_m)
    }
}

/// One dGPS relative-position message (4 Hz): UAV − mast antenna.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DgpsSample {
    /// Time the message reaches the runner (s).
    pub arrival_time_s: f64,
    /// GNSS time of week of the solution (ms).
    pub itow_ms: u32,
    /// UAV − mast antenna (m).
    pub rel_ned_m: Vector<Ned>,
    /// The receiver's own validity flag (fix OK and relative position valid).
    pub valid: bool,
}

/// One accelerometer sample (100 Hz).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuSample {
    /// Time of the sample (s).
    pub t_s: f64,
    /// Specific force R^T·(a + g·ẑ), platform frame, bias and noise included (m/s²).
    pub specific_force_mps2: Vector<Platform>,
}

/// The reel's own readings.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ReelReading {
    /// Encoder: paid-out (unstretched) length (m).
    pub length_m: f64,
    /// Spool surface speed, positive paying out (m/s).
    pub spool_speed_mps: f64,
    /// Motor current (A).
    pub motor_current_a: f64,
    /// Guide-arm departure angle γ above the horizontal (rad); `None` where it has no wire
    /// (the hardware backend).
    pub departure_angle_rad: Option<f64>,
    /// The spool drive reports a fault.
    pub drive_fault: bool,
}

/// Every sample that arrived during one plant step, in arrival order per sensor. Caller-owned
/// and reused: cleared, never shrunk.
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

    /// The number of sensor samples in the batch (the reel's reading not counted).
    pub fn len(&self) -> usize {
        self.surrogate.len()
            + self.mocap.len()
            + self.dgps.len()
            + self.imu1.len()
            + self.imu2.len()
    }

    /// Whether the batch has no sensor sample.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// What the tick reads: the latest sample of each stream that arrived during the tick, every
/// dGPS message, the reel and the sliders.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Readings {
    /// The surrogate's latest datagram this tick.
    pub surrogate: Option<SurrogateSample>,
    /// The latest MoCap frame this tick.
    pub mocap: Option<MocapSample>,
    /// dGPS messages this tick, in arrival order (the Vec is reused: no allocation per tick).
    pub dgps: Vec<DgpsSample>,
    /// Accelerometer 1's latest sample.
    pub imu1: Option<ImuSample>,
    /// Accelerometer 2's latest sample.
    pub imu2: Option<ImuSample>,
    /// The reel.
    pub reel: ReelReading,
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

    /// The tick's readings from one plant step's batch: the latest of each stream (MoCap: the
    /// latest capture), every dGPS message, the reel; `sliders_m` is left to the caller.
    pub fn take_latest(&mut self, b: &SensorBatch) {
        self.surrogate = b.surrogate.last().copied();
        self.mocap = b
            .mocap
            .iter()
            .max_by(|x, y| x.capture_time_s.total_cmp(&y.capture_time_s))
            .copied();
        self.dgps.extend_from_slice(&b.dgps);
        self.imu1 = b.imu1.last().copied();
        self.imu2 = b.imu2.last().copied();
        self.reel = b.reel;
    }
}

/// What the tick commands: the slider setpoints and the spool (positive pays out).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Actuation {
    /// Slider setpoints (m, slider coordinates, as `psr` inverse kinematics gives them).
    pub slider_setpoints_m: [f64; 3],
    /// The spool drive command.
    pub spool: SpoolCommand,
}

impl Default for Actuation {
    /// Sliders at 0, the spool at 0 V.
    fn default() -> Self {
        Actuation {
            slider_setpoints_m: [0.0; 3],
            spool: SpoolCommand::Voltage { volts: 0.0 },
        }
    }
}

/// The simulated plant's true state at the end of the last step (the default: everything 0,
/// no fault).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GroundTruth {
    /// Plant time (s).
    pub t_s: f64,
    /// Platform pose.
    pub pose: Pose,
    /// Slider positions (m).
    pub sliders_m: [f64; 3],
    /// Reel tether exit (m).
    pub reel_exit_m: Vector<World>,
    /// UAV attachment (m).
    pub uav_m: Vector<World>,
    /// dGPS base antenna on the mast (m).
    pub mast_top_m: Vector<World>,
    /// Δz = UAV − reel exit, vertical (m).
    pub dz_m: f64,
    /// Δr = horizontal distance UAV − reel exit (m).
    pub dr_m: f64,
    /// Rate of Δz (m/s).
    pub dz_dot_mps: f64,
    /// Paid-out unstretched length (m).
    pub length_m: f64,
    /// Stretched length of the suspended tether (m).
    pub stretched_length_m: f64,
    /// Tension at the UAV (N).
    pub tension_top_n: f64,
    /// Tension at the reel exit (N).
    pub tension_bottom_n: f64,
    /// Vertical tension component at the UAV (pulls it down) (N).
    pub v_top_n: f64,
    /// Arrival angle β (rad).
    pub arrival_angle_rad: f64,
    /// Departure angle γ (rad).
    pub departure_angle_rad: f64,
    /// Spool surface speed, positive paying out (m/s).
    pub spool_speed_mps: f64,
    /// Motor torque on the spool shaft (N·m).
    pub motor_torque_nm: f64,
    /// Motor terminal voltage (V).
    pub motor_voltage_v: f64,
    /// Motor current (A).
    pub motor_current_a: f64,
    /// The spool drive is faulted.
    pub spool_drive_fault: bool,
    /// Each slider drive is faulted.
    pub slider_drive_fault: [bool; 3],
}

impl GroundTruth {
    /// The true Δ.
    pub fn relative_position(&self) -> RelativePosition {
        RelativePosition {
            dr_m: self.dr_m,
            dz_m: self.dz_m,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn imu(t_s: f64) -> ImuSample {
        ImuSample {
            t_s,
            specific_force_mps2: Vector::new([0.0, 0.0, 9.8 + t_s]),
        }
    }

    #[test]
    fn readings_take_the_latest_of_each_stream_and_every_dgps() {
        let mocap = |capture_time_s: f64| MocapSample {
            capture_time_s,
            arrival_time_s: 0.5,
            uav_m: Vector::new([capture_time_s, 0.0, 5.0]),
            reel_exit_m: Vector::new([0.0; 3]),
        };
        let dgps = DgpsSample {
            arrival_time_s: 0.1,
            itow_ms: 7,
            rel_ned_m: Vector::new([1.0, 0.0, -2.0]),
            valid: true,
        };
        let batch = SensorBatch {
            mocap: vec![mocap(0.2), mocap(0.3), mocap(0.1)],
            dgps: vec![dgps, dgps],
            imu1: vec![imu(0.1), imu(0.2)],
            ..SensorBatch::default()
        };
        let mut r = Readings::default();
        r.take_latest(&batch);
        assert_eq!(r.mocap.map(|m| m.capture_time_s), Some(0.3));
        assert_eq!(r.dgps.len(), 2);
        assert_eq!(r.imu1, Some(imu(0.2)));
        assert_eq!(r.imu2, None);
        assert_eq!(r.surrogate, None);
        assert_eq!(batch.len(), 7);
        r.clear();
        assert!(r.dgps.is_empty() && r.imu1.is_none() && r.mocap.is_none());
    }

    #[test]
    fn the_default_actuation_is_at_rest() {
        let a = Actuation::default();
        assert_eq!(a.spool, SpoolCommand::Voltage { volts: 0.0 });
        assert_eq!(a.slider_setpoints_m, [0.0; 3]);
    }
}
