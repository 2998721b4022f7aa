//! The plant's own types: the faults it can be given and its errors. Its inputs and outputs
//! (the actuation, the sensor samples, the ground truth) are the rig's message vocabulary
//! [`crate::msg`].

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
    /// A recorded plant error, as the run reported it (replay: [`crate::replay`]).
    #[error("{0}")]
    Replayed(String),
}
