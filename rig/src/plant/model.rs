//! The plant itself: lock-step integration of sliders, platform, reel and tether, and sensor
//! sampling at each sensor's own rate and phase.
//!
//! One sub-step of h (1/`substep_rate_hz`): the sliders and the spool advance under the command
//! and the tether tension of the previous sub-step's solution, then the platform pose follows by
//! forward kinematics (warm-started from the previous pose), the catenary is solved for the new
//! geometry and length (exactly, warm-started, at the end of each tick; by one Newton step from
//! the previous sub-step in between, see [`super::tether_step`]), and every sensor whose sample
//! time has come takes its sample from that state.

use super::config::PlantConfig;
use super::dgps::{DgpsFaults, DgpsOutcome, itow_ms};
use super::reel::{DriveDemand, Reel};
use super::sensors::{
    Accelerometer, InFlight, Noise, ReelSensors, ReelState, SampleClock, StreamId, SurrogateSensor,
    stream,
};
use super::site::Site;
use super::slider::{RateLimits, SliderDrive};
use super::tether_step::newton_step;
use super::types::{InjectedFault, PlantError, SensorId};
use crate::config::Validate;
use crate::frame::{RelativePosition, Vector};
use crate::msg::{
    Actuation, DgpsSample, GroundTruth, MocapSample, ReelReading, SensorBatch, SurrogateSample,
};
use crate::psr::{Mechanism, PlatformTarget, Pose};
use nalgebra::{Rotation3, Vector3};
use reel::control::SpoolCommand;
use reel::tether::{CatenarySolution, Span, TetherProperties, solve, solve_near};

/// What the plant starts from.
#[derive(Debug, Clone, Copy)]
pub struct PlantSetup<'a> {
    /// The mechanism (geometry and limits).
    pub mechanism: &'a Mechanism,
    /// The plant's parameters.
    pub config: &'a PlantConfig,
    /// The platform's initial target (the sliders start at rest there).
    pub initial_target: PlatformTarget,
    /// Paid-out unstretched tether length at t = 0 [m].
    pub initial_length_m: f64,
}

const SENSOR_COUNT: usize = 6;

fn sensor_index(sensor: SensorId) -> usize {
    match sensor {
        SensorId::Surrogate => 0,
        SensorId::Mocap => 1,
        SensorId::Dgps => 2,
        SensorId::Imu1 => 3,
        SensorId::Imu2 => 4,
        SensorId::Reel => 5,
    }
}

/// End tensions with the axial dashpot (see [`Plant::damped`]).
struct Damped {
    tension_top_n: f64,
    tension_bottom_n: f64,
    v_top_n: f64,
}

/// The simulated plant. Deterministic for a seed; see the module docs of [`super`].
#[derive(Debug, Clone)]
pub struct Plant {
    config: PlantConfig,
    mechanism: Mechanism,
    substep_s: f64,
    time_s: f64,
    sliders: [SliderDrive; 3],
    reel: Reel,
    initial_length_m: f64,
    tether: TetherProperties,
    catenary: CatenarySolution,
    /// Elastic stretch (stretched − unstretched length) of the last sub-step [m], for the
    /// tether's axial dashpot.
    previous_stretch_m: f64,
    pose: Pose,
    /// The attitude of `pose` (computed once per sub-step for the reel exit and the IMUs).
    rotation: Rotation3<f64>,
    /// The poses one and two sub-steps earlier (for the forward-kinematics predictor).
    previous_poses: [Pose; 2],
    site: Site,
    truth: GroundTruth,
    previous_reel_exit_m: [f64; 3],
    previous_mast_top_m: [f64; 3],
    /// The reel's tether exit in the platform frame (m).
    reel_exit_platform_m: Vector3<f64>,
    /// The slider setpoints of the previous tick (the drives interpolate from them).
    previous_setpoints_m: [f64; 3],
    sensors: Sensors,
    faults: Faults,
}

#[derive(Debug, Clone)]
struct Sensors {
    surrogate: SurrogateSensor,
    surrogate_clock: SampleClock,
    surrogate_in_flight: InFlight<SurrogateSample>,
    mocap_noise: Noise,
    mocap_clock: SampleClock,
    mocap_in_flight: InFlight<MocapSample>,
    dgps_noise: Noise,
    dgps_faults: DgpsFaults,
    dgps_clock: SampleClock,
    dgps_in_flight: InFlight<DgpsSample>,
    dgps_last_good: Option<(u32, [f64; 3])>,
    imus: [Accelerometer; 2],
    imu_clocks: [SampleClock; 2],
    imu_world_m: [[f64; 3]; 2],
    imu_velocity_mps: [[f64; 3]; 2],
    reel: ReelSensors,
    reel_reading: ReelReading,
}

#[derive(Debug, Clone, Default)]
struct Faults {
    spool_drive: bool,
    dropout_until_s: [f64; SENSOR_COUNT],
    surrogate_corrupt_remaining: u32,
}

impl Faults {
    fn dropped(&self, sensor: SensorId, t_s: f64) -> bool {
        t_s < self.dropout_until_s[sensor_index(sensor)]
    }
}

fn array(v: &nalgebra::Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

fn lerp(a: [f64; 3], b: [f64; 3], fraction: f64) -> [f64; 3] {
    [
        a[0] + fraction * (b[0] - a[0]),
        a[1] + fraction * (b[1] - a[1]),
        a[2] + fraction * (b[2] - a[2]),
    ]
}

fn slider_limits(mechanism: &Mechanism) -> RateLimits {
    let l = mechanism.limits();
    RateLimits {
        min_m: l.travel_min_m,
        max_m: l.travel_max_m,
        max_speed_mps: l.max_speed_mps,
        max_accel_mps2: l.max_accel_mps2,
    }
}

fn check_command(command: &Actuation) -> Result<(), PlantError> {
    let spool = match command.spool {
        SpoolCommand::Voltage { volts } => volts,
        SpoolCommand::Torque { newton_metres } => newton_metres,
    };
    if command.slider_setpoints_m.iter().all(|v| v.is_finite()) && spool.is_finite() {
        Ok(())
    } else {
        Err(PlantError::BadCommand(format!("{command:?}")))
    }
}

fn drive_demand(command: SpoolCommand) -> DriveDemand {
    match command {
        SpoolCommand::Voltage { volts } => DriveDemand::Voltage(volts),
        SpoolCommand::Torque { newton_metres } => DriveDemand::Torque(newton_metres),
    }
}

impl Plant {
    /// A plant at rest at the initial target with the initial length paid out, for `seed`.
    pub fn new(setup: &PlantSetup, seed: u64) -> Result<Plant, PlantError> {
        let config = setup.config.clone();
        config
            .validate()
            .map_err(|e| PlantError::Setup(e.to_string()))?;
        if !(setup.initial_length_m > 0.0 && setup.initial_length_m <= config.reel.capacity_m) {
            return Err(PlantError::Setup(format!(
                "initial_length_m must be in (0, {}] m, got {}",
                config.reel.capacity_m, setup.initial_length_m
            )));
        }
        let mechanism = setup.mechanism.clone();
        let site = Site::place(&mechanism, &config.site)?;
        let ik = mechanism.inverse(&setup.initial_target).map_err(|e| {
            PlantError::Setup(format!(
                "initial target {:?} is unreachable: {e}",
                setup.initial_target
            ))
        })?;
        let limits = slider_limits(&mechanism);
        let lag = config.slider.lag_time_constant_s;
        let sliders = ik.sliders_m.map(|s| SliderDrive::new(limits, lag, s));
        let pose = mechanism
            .forward(ik.sliders_m, Some(&ik.pose))
            .map_err(|e| {
                PlantError::Setup(format!("forward kinematics at the initial target: {e}"))
            })?;
        let reel = Reel::new(&config.reel, &config.motor, setup.initial_length_m);
        let tether = TetherProperties {
            weight_n_per_m: config.tether.weight_n_per_m,
            ea_n: config.tether.ea_n,
        };
        let sensors = Sensors::new(&config, seed);
        let mut plant = Plant {
            substep_s: 1.0 / config.substep_rate_hz,
            time_s: 0.0,
            sliders,
            reel,
            initial_length_m: setup.initial_length_m,
            tether,
            catenary: placeholder_solution(),
            previous_stretch_m: 0.0,
            pose,
            rotation: pose.rotation(),
            previous_poses: [pose; 2],
            site,
            truth: placeholder_truth(pose),
            previous_reel_exit_m: [0.0; 3],
            previous_mast_top_m: [0.0; 3],
            previous_setpoints_m: ik.sliders_m,
            reel_exit_platform_m: mechanism.reel_exit_platform_m(),
            sensors,
            faults: Faults::default(),
            config,
            mechanism,
        };
        plant.catenary = plant.solve_cold()?;
        plant.update_geometry(None, true)?;
        plant.previous_reel_exit_m = plant.truth.reel_exit_m.to_array();
        plant.previous_mast_top_m = plant.truth.mast_top_m.to_array();
        plant.truth.dz_dot_mps = 0.0;
        plant.sensors.start(&plant.pose);
        Ok(plant)
    }

    /// The relative position Δ a plant for `config` starts with at `target` (its ground truth
    /// before the first step, by the same calculation as [`Plant::new`]), without building it.
    pub fn initial_relative_position(
        mechanism: &Mechanism,
        config: &PlantConfig,
        target: &PlatformTarget,
    ) -> Result<RelativePosition, PlantError> {
        config
            .validate()
            .map_err(|e| PlantError::Setup(e.to_string()))?;
        let site = Site::place(mechanism, &config.site)?;
        let ik = mechanism.inverse(target).map_err(|e| {
            PlantError::Setup(format!("initial target {target:?} is unreachable: {e}"))
        })?;
        let fk = |guess: &Pose| {
            mechanism.forward(ik.sliders_m, Some(guess)).map_err(|e| {
                PlantError::Setup(format!("forward kinematics at the initial target: {e}"))
            })
        };
        // Plant::new: the pose from the IK's guess, then update_geometry from its extrapolation.
        let first = fk(&ik.pose)?;
        let pose = fk(&extrapolate(&[first; 2], &first))?;
        let exit = array(&pose.to_world_with(&pose.rotation(), &mechanism.reel_exit_platform_m()));
        let uav = site.attachment_m;
        Ok(RelativePosition {
            dr_m: ((uav[0] - exit[0]).powi(2) + (uav[1] - exit[1]).powi(2)).sqrt(),
            dz_m: uav[2] - exit[2],
        })
    }

    /// Plant time [s].
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// The true state at the end of the last `advance`.
    pub fn truth(&self) -> &GroundTruth {
        &self.truth
    }

    /// The surrogate's placement.
    pub fn site(&self) -> &Site {
        &self.site
    }

    /// The plant's parameters.
    pub fn config(&self) -> &PlantConfig {
        &self.config
    }

    /// Injects a fault now. A slider index outside 0..3 is ignored.
    pub fn inject(&mut self, fault: InjectedFault) {
        let now = self.time_s;
        match fault {
            InjectedFault::SensorDropout { sensor, duration_s } => {
                let until = &mut self.faults.dropout_until_s[sensor_index(sensor)];
                *until = until.max(now + duration_s.max(0.0));
            }
            InjectedFault::DgpsBurst { duration_s } => {
                self.sensors.dgps_faults.burst(now + duration_s.max(0.0))
            }
            InjectedFault::SpoolDriveFault => self.faults.spool_drive = true,
            InjectedFault::SliderDriveFault { slider } => {
                if let Some(drive) = self.sliders.get_mut(slider) {
                    drive.trip();
                }
            }
            InjectedFault::SurrogateCorruption { count } => {
                self.faults.surrogate_corrupt_remaining = self
                    .faults
                    .surrogate_corrupt_remaining
                    .saturating_add(count)
            }
        }
    }

    /// Advances the plant by `dt_s` under `command`; `out` is cleared and receives every sample that
    /// arrived during the interval, and the reel reading at its end.
    pub fn advance(
        &mut self,
        dt_s: f64,
        command: &Actuation,
        out: &mut SensorBatch,
    ) -> Result<(), PlantError> {
        out.clear();
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(PlantError::BadStep(dt_s));
        }
        check_command(command)?;
        let steps = (dt_s / self.substep_s).round().max(1.0) as u64;
        let h = dt_s / steps as f64;
        let demand = (!self.faults.spool_drive).then(|| drive_demand(command.spool));
        let from = self.previous_setpoints_m;
        let to = command.slider_setpoints_m;
        let speeds = [0, 1, 2].map(|i| (to[i] - from[i]) / dt_s);
        for k in 1..=steps {
            // The drives interpolate linearly between successive setpoints (cyclic synchronous
            // position), feeding the setpoint speed forward.
            let fraction = k as f64 / steps as f64;
            let setpoints = [0, 1, 2].map(|i| from[i] + fraction * (to[i] - from[i]));
            self.substep(h, &setpoints, &speeds, demand, k == steps, out)?;
        }
        self.previous_setpoints_m = to;
        self.read_reel(out);
        Ok(())
    }

    fn substep(
        &mut self,
        h: f64,
        setpoints_m: &[f64; 3],
        speeds_mps: &[f64; 3],
        demand: Option<DriveDemand>,
        last: bool,
        out: &mut SensorBatch,
    ) -> Result<(), PlantError> {
        for (k, drive) in self.sliders.iter_mut().enumerate() {
            drive.step(h, setpoints_m[k], speeds_mps[k]);
        }
        // The tension at the reel exit, the axial dashpot included (truth holds the damped one).
        self.reel
            .step(h, demand, self.truth.tension_bottom_n.max(0.0));
        self.time_s += h;
        self.previous_reel_exit_m = self.truth.reel_exit_m.to_array();
        self.previous_mast_top_m = self.truth.mast_top_m.to_array();
        self.update_geometry(Some(h), last)?;
        self.sample(h, out);
        Ok(())
    }

    fn diverged(&self, reason: String) -> PlantError {
        PlantError::Diverged {
            t_s: self.time_s,
            reason,
        }
    }

    fn span(&self, exit: [f64; 3]) -> Span {
        let uav = self.site.attachment_m;
        Span {
            dr_m: ((uav[0] - exit[0]).powi(2) + (uav[1] - exit[1]).powi(2)).sqrt(),
            dz_m: uav[2] - exit[2],
            length_m: self.reel.length_m(),
        }
    }

    fn solve_cold(&self) -> Result<CatenarySolution, PlantError> {
        let exit = array(&self.mechanism.reel_exit_world_m(&self.pose));
        let span = self.span(exit);
        solve(&span, &self.tether)
            .map_err(|e| PlantError::Setup(format!("initial catenary {span:?}: {e}")))
    }

    /// Forward kinematics, the catenary and the ground truth for the present sliders and spool.
    fn update_geometry(&mut self, h: Option<f64>, exact: bool) -> Result<(), PlantError> {
        let sliders_m = self.sliders.each_ref().map(SliderDrive::position_m);
        let (pose, rotation) = self
            .mechanism
            .forward_with_rotation(
                sliders_m,
                Some(&extrapolate(&self.previous_poses, &self.pose)),
            )
            .map_err(|e| {
                self.diverged(format!("forward kinematics at sliders {sliders_m:?}: {e}"))
            })?;
        self.previous_poses = [self.previous_poses[1], self.pose];
        self.pose = pose;
        self.rotation = rotation;
        let exit = array(&pose.to_world_with(&self.rotation, &self.reel_exit_platform_m));
        let mast = array(&self.mechanism.mast_top_world_m(sliders_m[0]));
        let span = self.span(exit);
        let stepped = if exact {
            None
        } else {
            newton_step(&span, &self.tether, &self.catenary)
        };
        let solution =
            match stepped.map_or_else(|| solve_near(&span, &self.tether, &self.catenary), Ok) {
                Ok(s) => s,
                Err(_) => solve(&span, &self.tether)
                    .map_err(|e| self.diverged(format!("catenary {span:?}: {e}")))?,
            };
        self.catenary = solution;
        let damped = self.damped(&solution, span.length_m, h);
        let previous_dz = self.truth.dz_m;
        let out = self.reel.drive_output();
        self.truth = GroundTruth {
            t_s: self.time_s,
            pose,
            sliders_m,
            reel_exit_m: Vector::new(exit),
            uav_m: Vector::new(self.site.attachment_m),
            mast_top_m: Vector::new(mast),
            dz_m: span.dz_m,
            dr_m: span.dr_m,
            dz_dot_mps: h.map_or(0.0, |h| (span.dz_m - previous_dz) / h),
            length_m: span.length_m,
            stretched_length_m: solution.stretched_length_m,
            tension_top_n: damped.tension_top_n,
            tension_bottom_n: damped.tension_bottom_n,
            v_top_n: damped.v_top_n,
            arrival_angle_rad: solution.arrival_angle_rad,
            departure_angle_rad: solution.departure_angle_rad,
            spool_speed_mps: self.reel.speed_mps(),
            motor_torque_nm: out.torque_nm,
            motor_voltage_v: out.voltage_v,
            motor_current_a: out.current_a,
            spool_drive_fault: self.faults.spool_drive,
            slider_drive_fault: self.sliders.each_ref().map(SliderDrive::faulted),
        };
        self.check_finite()
    }

    /// The static solution with the tether's axial dashpot (Kelvin–Voigt, `docs/plant.md`):
    /// T_d = EA·τ·ε̇ with the mean strain rate ε̇ = d(stretched − unstretched length)/dt / L,
    /// added along the tether at both ends (the arrival and departure angles stay the static
    /// ones); a tether cannot push, so each end's tension stays ≥ 0. `h` is the sub-step (`None`
    /// at set-up: no rate yet, no damping).
    fn damped(&mut self, solution: &CatenarySolution, length_m: f64, h: Option<f64>) -> Damped {
        let stretch_m = solution.stretched_length_m - length_m;
        let rate_mps = h.map_or(0.0, |h| (stretch_m - self.previous_stretch_m) / h);
        self.previous_stretch_m = stretch_m;
        let tau_s = self.config.tether.axial_damping_s;
        let damping_n = self.tether.ea_n * tau_s * rate_mps / length_m;
        let top_n = (solution.tension_top_n + damping_n).max(0.0);
        let scale = if solution.tension_top_n > 0.0 {
            top_n / solution.tension_top_n
        } else {
            1.0
        };
        Damped {
            tension_top_n: top_n,
            tension_bottom_n: (solution.tension_bottom_n + damping_n).max(0.0),
            v_top_n: solution.v_top_n * scale,
        }
    }

    fn check_finite(&self) -> Result<(), PlantError> {
        let t = &self.truth;
        let p = &t.pose;
        let values = [
            p.x_m,
            p.y_m,
            p.z_m,
            p.roll_rad,
            p.pitch_rad,
            p.yaw_rad,
            t.length_m,
            t.tension_top_n,
            t.tension_bottom_n,
            t.v_top_n,
            t.arrival_angle_rad,
            t.departure_angle_rad,
            t.spool_speed_mps,
            t.stretched_length_m,
            t.dz_dot_mps,
        ];
        if values.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(self.diverged(format!("non-finite state: {t:?}")))
        }
    }

    /// Takes every sample due by now and delivers every sample that has arrived.
    fn sample(&mut self, h: f64, out: &mut SensorBatch) {
        let now = self.time_s;
        let start = now - h;
        let fraction = |t: f64| ((t - start) / h).clamp(0.0, 1.0);
        let s = &mut self.sensors;
        let truth = &self.truth;
        let faults = &mut self.faults;
        let c = &self.config;

        while let Some(t) = s.surrogate_clock.take_due(now) {
            let (load_n, arrival_angle_rad) =
                s.surrogate.measure(truth.v_top_n, truth.arrival_angle_rad);
            if !faults.dropped(SensorId::Surrogate, t) {
                let sample = SurrogateSample {
                    sender_time_s: t + c.surrogate.clock_offset_s,
                    load_n,
                    arrival_angle_rad,
                };
                s.surrogate_in_flight
                    .push(t + c.surrogate.latency_s, sample);
            }
        }
        while let Some(sample) = s.surrogate_in_flight.pop_arrived(now) {
            if faults.surrogate_corrupt_remaining > 0 {
                faults.surrogate_corrupt_remaining -= 1;
                out.surrogate_corrupted += 1;
            } else {
                out.surrogate.push(sample);
            }
        }

        while let Some(t) = s.mocap_clock.take_due(now) {
            let exit = lerp(
                self.previous_reel_exit_m,
                truth.reel_exit_m.to_array(),
                fraction(t),
            );
            let (nu, ne) = (
                s.mocap_noise.draw3(c.mocap.noise_m),
                s.mocap_noise.draw3(c.mocap.noise_m),
            );
            if !faults.dropped(SensorId::Mocap, t) {
                let arrival = t + c.mocap.latency_s;
                let uav = truth.uav_m.to_array();
                let sample = MocapSample {
                    capture_time_s: t,
                    arrival_time_s: arrival,
                    uav_m: Vector::new(uav) + Vector::new(nu),
                    reel_exit_m: Vector::new(exit) + Vector::new(ne),
                };
                s.mocap_in_flight.push(arrival, sample);
            }
        }
        while let Some(sample) = s.mocap_in_flight.pop_arrived(now) {
            out.mocap.push(sample);
        }

        while let Some(t) = s.dgps_clock.take_due(now) {
            let mast = lerp(
                self.previous_mast_top_m,
                truth.mast_top_m.to_array(),
                fraction(t),
            );
            let rel = truth.uav_m - Vector::new(mast);
            let noise = s.dgps_noise.draw3(c.dgps.noise_m);
            let ned = (rel.to_ned() + Vector::new(noise)).to_array();
            let itow = itow_ms(c.dgps.start_itow_ms, t);
            let outcome = s.dgps_faults.next(t);
            let message = match outcome {
                DgpsOutcome::Missed => None,
                DgpsOutcome::Good => {
                    s.dgps_last_good = Some((itow, ned));
                    Some((itow, ned))
                }
                DgpsOutcome::Stale => Some(s.dgps_last_good.unwrap_or((itow, ned))),
                DgpsOutcome::Erroneous(j) => {
                    Some((itow, [ned[0] + j[0], ned[1] + j[1], ned[2] + j[2]]))
                }
            };
            if let Some((itow_ms, rel_ned_m)) = message
                && !faults.dropped(SensorId::Dgps, t)
            {
                let arrival = t + c.dgps.latency_s;
                s.dgps_in_flight.push(
                    arrival,
                    DgpsSample {
                        arrival_time_s: arrival,
                        itow_ms,
                        rel_ned_m: Vector::new(rel_ned_m),
                        valid: true,
                    },
                );
            }
        }
        while let Some(sample) = s.dgps_in_flight.pop_arrived(now) {
            out.dgps.push(sample);
        }

        let rotation = &self.rotation;
        for k in 0..2 {
            let p = s.imus[k].position_m();
            let world = array(
                &self
                    .pose
                    .to_world_with(rotation, &nalgebra::Vector3::new(p[0], p[1], p[2])),
            );
            let previous = s.imu_world_m[k];
            s.imu_velocity_mps[k] = [0, 1, 2].map(|i| (world[i] - previous[i]) / h);
            s.imu_world_m[k] = world;
            let id = if k == 0 {
                SensorId::Imu1
            } else {
                SensorId::Imu2
            };
            while let Some(t) = s.imu_clocks[k].take_due(now) {
                let sample = s.imus[k].sample(t, s.imu_velocity_mps[k], rotation);
                if !faults.dropped(id, t) {
                    if k == 0 {
                        out.imu1.push(sample)
                    } else {
                        out.imu2.push(sample)
                    }
                }
            }
        }
    }

    fn read_reel(&mut self, out: &mut SensorBatch) {
        if !self.faults.dropped(SensorId::Reel, self.time_s) {
            let output = self.reel.drive_output();
            self.sensors.reel_reading = self.sensors.reel.read(&ReelState {
                initial_length_m: self.initial_length_m,
                drum_radius_m: self.config.reel.drum_radius_m,
                angle_rad: self.reel.angle_rad(),
                speed_mps: self.reel.speed_mps(),
                current_a: output.current_a,
                departure_angle_rad: self.catenary.departure_angle_rad,
                drive_fault: self.faults.spool_drive,
            });
        }
        out.reel = self.sensors.reel_reading;
        out.reel.drive_fault = self.faults.spool_drive;
    }
}

impl Sensors {
    fn new(c: &PlantConfig, seed: u64) -> Sensors {
        // Room for a few ticks' worth of samples in flight (latencies are milliseconds).
        let room = 64;
        Sensors {
            surrogate: SurrogateSensor::new(&c.surrogate, seed),
            surrogate_clock: SampleClock::new(c.surrogate.rate_hz, c.surrogate.phase_s),
            surrogate_in_flight: InFlight::with_capacity(room),
            mocap_noise: Noise::new(seed, StreamId::Mocap),
            mocap_clock: SampleClock::new(c.mocap.rate_hz, c.mocap.phase_s),
            mocap_in_flight: InFlight::with_capacity(room),
            dgps_noise: Noise::new(seed, StreamId::DgpsNoise),
            dgps_faults: DgpsFaults::new(&c.dgps, stream(seed, StreamId::DgpsFaults)),
            dgps_clock: SampleClock::new(c.dgps.rate_hz, c.dgps.phase_s),
            dgps_in_flight: InFlight::with_capacity(room),
            dgps_last_good: None,
            imus: [
                Accelerometer::new(&c.imu1, seed, StreamId::Imu1),
                Accelerometer::new(&c.imu2, seed, StreamId::Imu2),
            ],
            imu_clocks: [
                SampleClock::new(c.imu1.rate_hz, c.imu1.phase_s),
                SampleClock::new(c.imu2.rate_hz, c.imu2.phase_s),
            ],
            imu_world_m: [[0.0; 3]; 2],
            imu_velocity_mps: [[0.0; 3]; 2],
            reel: ReelSensors::new(&c.reel_sensors, seed),
            reel_reading: ReelReading::default(),
        }
    }

    /// Records the IMU mounting points at the initial pose (the platform starts at rest).
    fn start(&mut self, pose: &Pose) {
        for k in 0..2 {
            let p = self.imus[k].position_m();
            self.imu_world_m[k] = array(&pose.to_world(&nalgebra::Vector3::new(p[0], p[1], p[2])));
        }
    }
}

fn placeholder_solution() -> CatenarySolution {
    CatenarySolution {
        horizontal_tension_n: 0.0,
        v_top_n: 0.0,
        v_bottom_n: 0.0,
        tension_top_n: 0.0,
        tension_bottom_n: 0.0,
        arrival_angle_rad: 0.0,
        departure_angle_rad: 0.0,
        stretched_length_m: 0.0,
    }
}

/// The quadratic extrapolation 3·c − 3·b + a of three successive poses `[a, b]`, `c` one sub-step
/// apart: the forward-kinematics guess. Its error is of order h³ times the pose's third
/// derivative (about 1e-9 m for 1 ms sub-steps), so that one Newton iteration lands below the
/// solver's 1e-13 m tolerance; a linear guess (error of order h², 1e-6 m) needs two.
fn extrapolate([a, b]: &[Pose; 2], c: &Pose) -> Pose {
    let q = |a: f64, b: f64, c: f64| 3.0 * (c - b) + a;
    Pose {
        x_m: q(a.x_m, b.x_m, c.x_m),
        y_m: q(a.y_m, b.y_m, c.y_m),
        z_m: q(a.z_m, b.z_m, c.z_m),
        roll_rad: q(a.roll_rad, b.roll_rad, c.roll_rad),
        pitch_rad: q(a.pitch_rad, b.pitch_rad, c.pitch_rad),
        yaw_rad: q(a.yaw_rad, b.yaw_rad, c.yaw_rad),
    }
}

fn placeholder_truth(pose: Pose) -> GroundTruth {
    GroundTruth {
        t_s: 0.0,
        pose,
        sliders_m: [0.0; 3],
        reel_exit_m: Vector::new([0.0; 3]),
        uav_m: Vector::new([0.0; 3]),
        mast_top_m: Vector::new([0.0; 3]),
        dz_m: 0.0,
        dr_m: 0.0,
        dz_dot_mps: 0.0,
        length_m: 0.0,
        stretched_length_m: 0.0,
        tension_top_n: 0.0,
        tension_bottom_n: 0.0,
        v_top_n: 0.0,
        arrival_angle_rad: 0.0,
        departure_angle_rad: 0.0,
        spool_speed_mps: 0.0,
        motor_torque_nm: 0.0,
        motor_voltage_v: 0.0,
        motor_current_a: 0.0,
        spool_drive_fault: false,
        slider_drive_fault: [false; 3],
    }
}
