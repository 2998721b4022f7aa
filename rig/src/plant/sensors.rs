//! Sensor models: sample clocks, random streams, and the per-sensor measurement functions.
//!
//! Each sensor draws from its own ChaCha8 stream: the run's seed with a fixed stream number per
//! sensor ([`StreamId`]), so changing one sensor's parameters or rate never changes the numbers
//! another sensor sees. Noise is white Gaussian with the configured standard deviation.

use std::collections::VecDeque;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use super::config::{ImuConfig, ReelSensorConfig, SurrogateConfig};
use crate::frame::Vector;
use crate::msg::{ImuSample, ReelReading};

/// Standard gravity [m/s²].
pub const GRAVITY_MPS2: f64 = 9.80665;

/// The fixed stream number of each random source.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u64)]
pub enum StreamId {
    /// Load cell and arrival angle.
    Surrogate = 1,
    /// Motion capture.
    Mocap = 2,
    /// dGPS measurement noise.
    DgpsNoise = 3,
    /// dGPS fault process.
    DgpsFaults = 4,
    /// Accelerometer 1.
    Imu1 = 5,
    /// Accelerometer 2.
    Imu2 = 6,
    /// Reel sensors.
    Reel = 7,
}

/// The random stream `id` of the run `seed`.
pub fn stream(seed: u64, id: StreamId) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(id as u64);
    rng
}

/// A Gaussian noise source on its own stream.
#[derive(Debug, Clone)]
pub struct Noise(ChaCha8Rng);

impl Noise {
    /// Noise from the run's stream `id`.
    pub fn new(seed: u64, id: StreamId) -> Noise {
        Noise(stream(seed, id))
    }

    /// One draw of N(0, σ²).
    pub fn draw(&mut self, sigma: f64) -> f64 {
        let z: f64 = StandardNormal.sample(&mut self.0);
        sigma * z
    }

    /// Three independent draws of N(0, σ²).
    pub fn draw3(&mut self, sigma: f64) -> [f64; 3] {
        [self.draw(sigma), self.draw(sigma), self.draw(sigma)]
    }
}

/// A sample schedule: times phase + k/rate, k = 0, 1, 2, … (those after t = 0).
#[derive(Debug, Clone)]
pub struct SampleClock {
    rate_hz: f64,
    phase_s: f64,
    index: u64,
}

/// Slack for comparing a scheduled time with the sub-step clock (rounding of t = n·h).
const TIME_SLACK_S: f64 = 1e-9;

impl SampleClock {
    /// A schedule at `phase_s` + k/rate; times ≤ 0 are skipped (the plant starts at t = 0 and its
    /// first interval is (0, dt]), so a zero phase means the first sample at 1/rate.
    pub fn new(rate_hz: f64, phase_s: f64) -> SampleClock {
        SampleClock {
            rate_hz,
            phase_s,
            index: u64::from(phase_s <= 0.0),
        }
    }

    /// The next scheduled time.
    pub fn next_s(&self) -> f64 {
        self.phase_s + self.index as f64 / self.rate_hz
    }

    /// If a sample is due at or before `t_s`, its scheduled time (and the clock moves on).
    pub fn take_due(&mut self, t_s: f64) -> Option<f64> {
        let next = self.next_s();
        if next <= t_s + TIME_SLACK_S {
            self.index += 1;
            Some(next)
        } else {
            None
        }
    }
}

/// Samples waiting for their arrival time (latency), in capture order.
#[derive(Debug, Clone)]
pub struct InFlight<T> {
    queue: VecDeque<(f64, T)>,
}

impl<T> InFlight<T> {
    /// An empty queue with room for `capacity` samples.
    pub fn with_capacity(capacity: usize) -> InFlight<T> {
        InFlight {
            queue: VecDeque::with_capacity(capacity),
        }
    }

    /// Queues a sample that arrives at `arrival_s`.
    pub fn push(&mut self, arrival_s: f64, sample: T) {
        self.queue.push_back((arrival_s, sample));
    }

    /// Removes and returns the oldest sample if it has arrived by `t_s`.
    pub fn pop_arrived(&mut self, t_s: f64) -> Option<T> {
        if self
            .queue
            .front()
            .is_some_and(|(a, _)| *a <= t_s + TIME_SLACK_S)
        {
            self.queue.pop_front().map(|(_, s)| s)
        } else {
            None
        }
    }
}

/// The load cell and the arrival-angle potentiometer.
#[derive(Debug, Clone)]
pub struct SurrogateSensor {
    config: SurrogateConfig,
    noise: Noise,
}

impl SurrogateSensor {
    /// The sensor on its stream.
    pub fn new(config: &SurrogateConfig, seed: u64) -> SurrogateSensor {
        SurrogateSensor {
            config: config.clone(),
            noise: Noise::new(seed, StreamId::Surrogate),
        }
    }

    /// (load reading [N], angle reading [rad]) for the true vertical tension and arrival angle.
    pub fn measure(&mut self, v_top_n: f64, arrival_angle_rad: f64) -> (f64, f64) {
        let c = &self.config;
        let load = c.load_gain * v_top_n + c.load_offset_n + self.noise.draw(c.load_noise_n);
        let angle = arrival_angle_rad + c.angle_offset_rad + self.noise.draw(c.angle_noise_rad);
        (load, angle)
    }
}

/// One accelerometer: the specific force of its mounting point, averaged over its sample interval.
#[derive(Debug, Clone)]
pub struct Accelerometer {
    config: ImuConfig,
    noise: Noise,
    /// World velocity of the mounting point at the last sample [m/s].
    last_velocity_mps: [f64; 3],
    last_sample_s: f64,
}

impl Accelerometer {
    /// An accelerometer at rest at t = 0.
    pub fn new(config: &ImuConfig, seed: u64, id: StreamId) -> Accelerometer {
        Accelerometer {
            config: config.clone(),
            noise: Noise::new(seed, id),
            last_velocity_mps: [0.0; 3],
            last_sample_s: 0.0,
        }
    }

    /// Mounting point in the platform frame [m].
    pub fn position_m(&self) -> [f64; 3] {
        self.config.position_m
    }

    /// A sample at `t_s` given the mounting point's world velocity now and the platform rotation
    /// (platform → world): f = Rᵀ·(ā + g·ẑ) + bias + noise, ā the mean acceleration since the
    /// last sample (a boxcar anti-alias filter).
    pub fn sample(
        &mut self,
        t_s: f64,
        velocity_mps: [f64; 3],
        rotation: &nalgebra::Rotation3<f64>,
    ) -> ImuSample {
        let dt = t_s - self.last_sample_s;
        let mut accel = nalgebra::Vector3::zeros();
        if dt > 0.0 {
            for k in 0..3 {
                accel[k] = (velocity_mps[k] - self.last_velocity_mps[k]) / dt;
            }
        }
        accel.z += GRAVITY_MPS2;
        let body = rotation.inverse() * accel;
        self.last_velocity_mps = velocity_mps;
        self.last_sample_s = t_s;
        let c = &self.config;
        let mut f = [0.0; 3];
        for k in 0..3 {
            f[k] = body[k] + c.bias_mps2[k] + self.noise.draw(c.noise_mps2);
        }
        ImuSample {
            t_s,
            specific_force_mps2: Vector::new(f),
        }
    }
}

/// The reel's encoder, speed, current and guide-arm readings.
#[derive(Debug, Clone)]
pub struct ReelSensors {
    config: ReelSensorConfig,
    noise: Noise,
    /// Which side of the follower the tether bears on: +1 paying out, −1 reeling in.
    follower_side: f64,
}

/// Spool speed above which the follower contact changes side [m/s].
const FOLLOWER_SWITCH_MPS: f64 = 0.005;

/// The true reel state the readings come from.
#[derive(Debug, Clone, Copy)]
pub struct ReelState {
    /// Initial length [m].
    pub initial_length_m: f64,
    /// Drum radius [m].
    pub drum_radius_m: f64,
    /// Spool angle [rad].
    pub angle_rad: f64,
    /// Spool speed at the drum surface [m/s].
    pub speed_mps: f64,
    /// Motor current [A].
    pub current_a: f64,
    /// True departure angle [rad].
    pub departure_angle_rad: f64,
    /// The drive is faulted.
    pub drive_fault: bool,
}

impl ReelSensors {
    /// The readings on their stream.
    pub fn new(config: &ReelSensorConfig, seed: u64) -> ReelSensors {
        ReelSensors {
            config: config.clone(),
            noise: Noise::new(seed, StreamId::Reel),
            follower_side: 1.0,
        }
    }

    /// One reading of the reel.
    pub fn read(&mut self, s: &ReelState) -> ReelReading {
        let c = &self.config;
        let count_rad = std::f64::consts::TAU / c.encoder_counts_per_rev as f64;
        let counts = (s.angle_rad / count_rad).floor();
        if s.speed_mps > FOLLOWER_SWITCH_MPS {
            self.follower_side = 1.0;
        } else if s.speed_mps < -FOLLOWER_SWITCH_MPS {
            self.follower_side = -1.0;
        }
        let dead_band = 0.5 * c.departure_dead_band_rad * self.follower_side;
        ReelReading {
            length_m: s.initial_length_m + s.drum_radius_m * counts * count_rad,
            spool_speed_mps: s.speed_mps + self.noise.draw(c.speed_noise_mps),
            motor_current_a: s.current_a + self.noise.draw(c.current_noise_a),
            departure_angle_rad: Some(
                s.departure_angle_rad
                    + c.departure_offset_rad
                    + dead_band
                    + self.noise.draw(c.departure_noise_rad),
            ),
            drive_fault: s.drive_fault,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clocks_keep_their_rate_without_drift() {
        let mut c = SampleClock::new(120.0, 0.0);
        let h = 1e-3;
        let mut count = 0;
        let mut t = 0.0;
        for n in 0..=100_000 {
            t = n as f64 * h;
            while c.take_due(t).is_some() {
                count += 1;
            }
        }
        assert!((t - 100.0).abs() < 1e-9);
        assert_eq!(count, 12_000); // t = 1/120 s through t = 100 s inclusive
    }

    #[test]
    fn streams_are_independent_and_reproducible() {
        let mut a = Noise::new(42, StreamId::Imu1);
        let mut b = Noise::new(42, StreamId::Imu1);
        let mut c = Noise::new(42, StreamId::Imu2);
        let xa: Vec<f64> = (0..10).map(|_| a.draw(1.0)).collect();
        let xb: Vec<f64> = (0..10).map(|_| b.draw(1.0)).collect();
        let xc: Vec<f64> = (0..10).map(|_| c.draw(1.0)).collect();
        assert_eq!(xa, xb);
        assert_ne!(xa, xc);
    }

    #[test]
    fn noise_has_the_configured_deviation() {
        let mut n = Noise::new(5, StreamId::Mocap);
        let draws: Vec<f64> = (0..100_000).map(|_| n.draw(0.3)).collect();
        let mean = draws.iter().sum::<f64>() / draws.len() as f64;
        let sd =
            (draws.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / draws.len() as f64).sqrt();
        assert!(
            mean.abs() < 0.005 && (sd - 0.3).abs() < 0.005,
            "{mean} {sd}"
        );
    }

    #[test]
    fn accelerometer_reads_gravity_when_level_and_at_rest() {
        let mut c = ImuConfig::gx5_25();
        c.noise_mps2 = 0.0;
        let mut a = Accelerometer::new(&c, 1, StreamId::Imu2);
        let s = a.sample(0.01, [0.0; 3], &nalgebra::Rotation3::identity());
        let f = s.specific_force_mps2.to_array();
        assert!((f[2] - GRAVITY_MPS2 - c.bias_mps2[2]).abs() < 1e-12);
        assert!((f[0] - c.bias_mps2[0]).abs() < 1e-12 && (f[1] - c.bias_mps2[1]).abs() < 1e-12);
        // Pitched by 10°: gravity appears on the platform x axis.
        let pitch = 10_f64.to_radians();
        let r = nalgebra::Rotation3::from_euler_angles(0.0, pitch, 0.0);
        let f = a.sample(0.02, [0.0; 3], &r).specific_force_mps2.to_array();
        assert!(
            (f[0] - c.bias_mps2[0] + GRAVITY_MPS2 * pitch.sin()).abs() < 1e-12,
            "{f:?}"
        );
        assert!((f[2] - c.bias_mps2[2] - GRAVITY_MPS2 * pitch.cos()).abs() < 1e-12);
    }

    #[test]
    fn encoder_length_is_quantised() {
        let mut r = ReelSensors::new(&ReelSensorConfig::default(), 1);
        let state = ReelState {
            initial_length_m: 5.0,
            drum_radius_m: 0.1,
            angle_rad: 1.0,
            speed_mps: 0.0,
            current_a: 0.0,
            departure_angle_rad: 0.0,
            drive_fault: false,
        };
        let step = 0.1 * std::f64::consts::TAU / 4096.0;
        let reading = r.read(&state).length_m;
        assert!(reading <= 5.1 && 5.1 - reading < step, "{reading}");
        let counts = (reading - 5.0) / step;
        assert!((counts - counts.round()).abs() < 1e-6);
    }

    #[test]
    fn follower_dead_band_switches_with_reel_direction() {
        let c = ReelSensorConfig {
            departure_dead_band_rad: 20_f64.to_radians(),
            departure_noise_rad: 0.0,
            ..ReelSensorConfig::default()
        };
        let mut r = ReelSensors::new(&c, 1);
        let mut s = ReelState {
            initial_length_m: 5.0,
            drum_radius_m: 0.1,
            angle_rad: 0.0,
            speed_mps: 0.3,
            current_a: 0.0,
            departure_angle_rad: -0.2,
            drive_fault: false,
        };
        let out = r
            .read(&s)
            .departure_angle_rad
            .expect("the plant measures γ");
        s.speed_mps = -0.3;
        let back = r
            .read(&s)
            .departure_angle_rad
            .expect("the plant measures γ");
        assert!((out - back - 20_f64.to_radians()).abs() < 1e-12);
        s.speed_mps = 0.0; // at rest the contact stays where it was
        assert_eq!(r.read(&s).departure_angle_rad, Some(back));
    }
}
