//! What the plant process puts on the wires: a [`SampleSource`] advanced by the real-time loop
//! emits sensor samples into a reused [`SensorBatch`] (the rig's message vocabulary,
//! [`crate::msg`]: the same batch the lock-step plant fills).
//!
//! The seam between the simulation and the wires: [`FakeSource`] is a small deterministic source
//! (smooth motion, exact rates) that tests the process end to end; `PlantSource` (when the
//! simulated plant `rig::plant` is available) wraps the real plant. Times are source time, s
//! since the source started; positions world frame (z up, m); dGPS in NED (north = world +x,
//! east = world −y, down = world −z), UAV − mast antenna. On the wires: the surrogate's
//! `sender_time_s`, the MoCap `capture_time_s`, the dGPS `arrival_time_s` (the time the message
//! leaves the receiver), the IMUs' `t_s`.

use crate::frame::{Vector, World};
use crate::msg::{DgpsSample, ImuSample, MocapSample, SensorBatch, SurrogateSample};

/// Why a source cannot go on.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("the simulated plant stopped at t = {t_s:.3} s: {reason}")]
pub struct SourceError {
    /// Source time, s.
    pub t_s: f64,
    /// Why.
    pub reason: String,
}

/// The actuators' present state, for the drives' feedback objects. Spool values at the spool
/// shaft (rad, rad/s, N·m; positive pays out); slider positions in slider coordinates (m).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DriveState {
    /// Spool angle of the paid-out length: length / drum radius (rad).
    pub spool_position_rad: f64,
    /// Spool speed (rad/s).
    pub spool_speed_rad_s: f64,
    /// Motor torque at the spool shaft (N·m).
    pub spool_torque_nm: f64,
    /// Motor current (A).
    pub spool_current_a: f64,
    /// The spool drive is faulted.
    pub spool_fault: bool,
    /// Slider positions (m).
    pub sliders_m: [f64; 3],
    /// Slider speeds (m/s).
    pub slider_speeds_mps: [f64; 3],
    /// Each slider drive is faulted.
    pub slider_faults: [bool; 3],
}

/// What the spool drive does.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum SpoolTarget {
    /// Not in operation enabled: the reel holds (brake).
    #[default]
    Hold,
    /// Profile velocity: this spool speed (rad/s).
    Velocity(f64),
    /// Profile torque: this spool-shaft torque (N·m).
    Torque(f64),
}

/// What one slider drive does.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum SliderTarget {
    /// Not in operation enabled: the slider holds where it is (brake).
    #[default]
    Hold,
    /// Cyclic synchronous position: the set-point moves linearly from `from_m` at `start_s`
    /// (source time) to `to_m` over `duration_s` (one interpolation period), then stays.
    Ramp {
        /// Set-point at `start_s` (m).
        from_m: f64,
        /// The commanded position (m).
        to_m: f64,
        /// Source time of the SYNC that latched it (s).
        start_s: f64,
        /// Interpolation period (s).
        duration_s: f64,
    },
}

impl SliderTarget {
    /// The set-point at source time `t_s` (None: hold).
    pub fn at(&self, t_s: f64) -> Option<f64> {
        match *self {
            SliderTarget::Hold => None,
            SliderTarget::Ramp {
                from_m,
                to_m,
                start_s,
                duration_s,
            } => {
                let f = if duration_s > 0.0 {
                    ((t_s - start_s) / duration_s).clamp(0.0, 1.0)
                } else {
                    1.0
                };
                Some(from_m + f * (to_m - from_m))
            }
        }
    }
}

/// The drives' commands to the simulation.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DriveCommands {
    /// The spool drive.
    pub spool: SpoolTarget,
    /// The slider drives on rails 1, 2, 3.
    pub sliders: [SliderTarget; 3],
}

/// A simulation that the plant process advances in real time.
pub trait SampleSource {
    /// Advances by `dt_s` and appends the samples taken in that interval to `out` (which the
    /// caller has cleared). Must not allocate once `out` has grown to its working size.
    fn advance(&mut self, dt_s: f64, out: &mut SensorBatch) -> Result<(), SourceError>;
    /// Source time, s.
    fn time_s(&self) -> f64;
    /// The actuators' state for the CAN drives (default: none, the drives report zeros).
    fn drive_state(&self) -> Option<DriveState> {
        None
    }
    /// Takes the CAN drives' commands for the next advance (default: ignored).
    fn command_drives(&mut self, _commands: &DriveCommands) {}
}

/// Sample rates of the fake source (and of the real sensors), Hz.
pub mod rates {
    /// Surrogate datagrams.
    pub const SURROGATE_HZ: f64 = 100.0;
    /// Motion capture.
    pub const MOCAP_HZ: f64 = 120.0;
    /// dGPS.
    pub const DGPS_HZ: f64 = 4.0;
    /// IMU 2.
    pub const IMU2_HZ: f64 = 100.0;
    /// IMU 1.
    pub const IMU1_HZ: f64 = 100.0;
}

/// A deterministic stand-in for the plant: the platform heaves sinusoidally (amplitude 0.8 m,
/// period 10 s, phase from the seed) under a UAV attachment fixed 5 m above the platform's mean
/// height at Δr/Δz = 0.46; load 2.4 N ± 0.3 N, arrival angle 0.9 rad ± 0.05 rad; each sensor at
/// its exact rate ([`rates`]); both IMUs read gravity plus the heave acceleration on z. For tests of the process and its wires, not physics.
#[derive(Debug, Clone)]
pub struct FakeSource {
    t_s: f64,
    phase_rad: f64,
    next_k: [u64; 5],
}

/// Mean height of the reel exit, m.
const REEL_Z_M: f64 = 1.2;
/// Δz at mean heave, m.
const DZ_M: f64 = 5.0;
/// Δr/Δz.
const DR_OVER_DZ: f64 = 0.46;
/// Heave amplitude, m.
const HEAVE_M: f64 = 0.8;
/// Heave period, s.
const HEAVE_PERIOD_S: f64 = 10.0;
/// The dGPS mast top above the reel exit, m.
const MAST_ABOVE_REEL_M: f64 = 0.5;

impl FakeSource {
    /// A fake source whose phase follows from `seed`.
    pub fn new(seed: u64) -> Self {
        // A fixed odd multiplier spreads seeds over the circle; any seed is fine.
        let frac = (seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 11) as f64 / (1u64 << 53) as f64;
        Self {
            t_s: 0.0,
            phase_rad: frac * std::f64::consts::TAU,
            next_k: [0; 5],
        }
    }

    fn heave_m(&self, t_s: f64) -> f64 {
        HEAVE_M * (std::f64::consts::TAU * t_s / HEAVE_PERIOD_S + self.phase_rad).sin()
    }

    fn reel_exit_m(&self, t_s: f64) -> Vector<World> {
        Vector::new([0.0, 0.0, REEL_Z_M + self.heave_m(t_s)])
    }

    fn uav_m() -> Vector<World> {
        Vector::new([DZ_M * DR_OVER_DZ, 0.0, REEL_Z_M + DZ_M])
    }

    fn emit(&self, sensor: usize, t_s: f64, out: &mut SensorBatch) {
        let reel = self.reel_exit_m(t_s);
        let uav = Self::uav_m();
        let swing = self.heave_m(t_s) / HEAVE_M;
        match sensor {
            0 => out.surrogate.push(SurrogateSample {
                sender_time_s: t_s,
                load_n: 2.4 + 0.3 * swing,
                arrival_angle_rad: 0.9 - 0.05 * swing,
            }),
            1 => out.mocap.push(MocapSample {
                capture_time_s: t_s,
                arrival_time_s: t_s,
                uav_m: uav,
                reel_exit_m: reel,
            }),
            2 => {
                let mast = reel + Vector::new([0.0, 0.0, MAST_ABOVE_REEL_M]);
                out.dgps.push(DgpsSample {
                    arrival_time_s: t_s,
                    itow_ms: 345_600_000 + (t_s * 1000.0).round() as u32,
                    rel_ned_m: (uav - mast).to_ned(),
                    valid: true,
                });
            }
            _ => {
                let w = std::f64::consts::TAU / HEAVE_PERIOD_S;
                let accel_z = -HEAVE_M * w * w * (w * t_s + self.phase_rad).sin();
                let sample = ImuSample {
                    t_s,
                    specific_force_mps2: Vector::new([
                        0.0,
                        0.0,
                        crate::link::mip::STANDARD_GRAVITY_MPS2 + accel_z,
                    ]),
                };
                if sensor == 3 {
                    out.imu2.push(sample);
                } else {
                    out.imu1.push(sample);
                }
            }
        }
    }
}

impl SampleSource for FakeSource {
    fn advance(&mut self, dt_s: f64, out: &mut SensorBatch) -> Result<(), SourceError> {
        if !(dt_s.is_finite() && dt_s >= 0.0) {
            return Err(SourceError {
                t_s: self.t_s,
                reason: format!("time step {dt_s} s"),
            });
        }
        let end_s = self.t_s + dt_s;
        let rate_hz = [
            rates::SURROGATE_HZ,
            rates::MOCAP_HZ,
            rates::DGPS_HZ,
            rates::IMU2_HZ,
            rates::IMU1_HZ,
        ];
        for (sensor, rate) in rate_hz.iter().enumerate() {
            // Sample k is due at k / rate; emit those in (t, end].
            loop {
                let k = self.next_k[sensor];
                let due_s = k as f64 / rate;
                if due_s > end_s {
                    break;
                }
                self.emit(sensor, due_s, out);
                self.next_k[sensor] = k + 1;
            }
        }
        self.t_s = end_s;
        Ok(())
    }

    fn time_s(&self) -> f64 {
        self.t_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fake_source_emits_each_sensor_at_its_rate() {
        let mut src = FakeSource::new(7);
        let mut batch = SensorBatch::default();
        let mut counts = [0usize; 5];
        // 10 s in 1 ms steps; samples at t = 0 included.
        for _ in 0..10_000 {
            batch.clear();
            src.advance(0.001, &mut batch).unwrap();
            counts[0] += batch.surrogate.len();
            counts[1] += batch.mocap.len();
            counts[2] += batch.dgps.len();
            counts[3] += batch.imu2.len();
            counts[4] += batch.imu1.len();
        }
        assert!((src.time_s() - 10.0).abs() < 1e-9);
        // k/rate ≤ 10 s, with float rounding at the end allowed either way.
        assert!((1000..=1001).contains(&counts[0]), "{counts:?}");
        assert!((1200..=1201).contains(&counts[1]), "{counts:?}");
        assert!((40..=41).contains(&counts[2]), "{counts:?}");
        assert!((1000..=1001).contains(&counts[3]), "{counts:?}");
        assert_eq!(counts[4], counts[3], "IMU 1 at IMU 2's rate");
    }

    #[test]
    fn same_seed_same_samples_other_seed_other_phase() {
        let run = |seed| {
            let mut src = FakeSource::new(seed);
            let mut batch = SensorBatch::default();
            src.advance(1.0, &mut batch).unwrap();
            batch.mocap
        };
        assert_eq!(run(3), run(3));
        assert_ne!(run(3), run(4));
    }

    #[test]
    fn fake_geometry_is_the_papers() {
        let mut src = FakeSource::new(0);
        let mut batch = SensorBatch::default();
        src.advance(0.5, &mut batch).unwrap();
        for m in &batch.mocap {
            let dz = m.uav_m.z() - m.reel_exit_m.z();
            assert!((dz - 5.0).abs() <= 0.8 + 1e-12);
        }
        for d in &batch.dgps {
            assert!(d.rel_ned_m[2] < 0.0, "the UAV is above the mast: down < 0");
        }
        for s in &batch.surrogate {
            assert!(s.load_n > 2.0 && s.load_n < 2.8);
        }
    }

    #[test]
    fn a_bad_step_is_an_error() {
        let mut src = FakeSource::new(0);
        let mut batch = SensorBatch::default();
        assert!(src.advance(f64::NAN, &mut batch).is_err());
        assert!(src.advance(-1.0, &mut batch).is_err());
    }
}
