//! The simulated plant ([`crate::plant::Plant`]) as a [`SampleSource`] for `rig plant`.
//!
//! Commanded by the CAN drives ([`SampleSource::command_drives`], see
//! [`super::can_nodes`]): a slider drive in operation enabled → its interpolated CSP set-point;
//! the spool in profile velocity → the plant's **voltage** mode with `V = K·ω_target`
//! (K = torque constant · gear ratio = the back-EMF constant at the spool shaft): a drive
//! without a closed speed loop, so that `rig plant` driven by `rig run --backend hw` behaves as
//! the lock-step run, whose controller voltage goes straight to the motor; the spool in profile
//! torque → the plant's torque mode. A drive not enabled holds (brake): a slider at the position
//! it had when it stopped being commanded, the spool with the hold torque below.
//!
//! Without drive commands (no CAN, or [`PlantSource::set_command`] for tests) the source runs
//! open loop: the sliders hold the initial pose and the spool holds its length with a torque
//! that balances the tether's pull at the drum, `τ = −r·T_bottom` from the previous tick's
//! state (positive torque pays out; the plant's stiction holds the rest).
//!
//! [`PlantSource::new`] starts at the neutral pose with the paper's reference length
//! (`reel::reference::reference_length_m`); [`PlantSource::from_plant`] takes a plant built
//! elsewhere (`rig plant --config`: the experiment's plant as the lock-step run starts it).
//!
//! Drive feedback ([`SampleSource::drive_state`]): the reel's own readings of the last advance
//! (encoder length, speed and current, with their noise, as the lock-step runner reads them;
//! the truth before the first advance), the true motor torque, slider positions and their
//! speed over the last advance, and the drive faults.

use reel::control::SpoolCommand;

use super::source::{
    DriveCommands, DriveState, SampleSource, SliderTarget, SourceError, SpoolTarget,
};
use crate::msg::{Actuation, ReelReading, SensorBatch};
use crate::plant::{Plant, PlantConfig, PlantError, PlantSetup, Site};
use crate::psr::{Mechanism, PlatformTarget};

/// The plant and its open-loop hold command.
#[derive(Debug)]
pub struct PlantSource {
    plant: Plant,
    command: Option<Actuation>,
    drives: Option<DriveCommands>,
    hold_sliders_m: [f64; 3],
    slider_speeds_mps: [f64; 3],
    reel: Option<ReelReading>,
}

fn reference_length_m(mechanism: &Mechanism, config: &PlantConfig) -> Result<f64, PlantError> {
    let site = Site::place(mechanism, &config.site)?;
    let ik = mechanism
        .inverse(&PlatformTarget::default())
        .map_err(|e| PlantError::Setup(format!("neutral pose unreachable: {e}")))?;
    let exit = mechanism.reel_exit_world_m(&ik.pose);
    let a = site.attachment_m;
    let dz = a[2] - exit.z;
    let dr = ((a[0] - exit.x).powi(2) + (a[1] - exit.y).powi(2)).sqrt();
    reel::reference::reference_length_m(dr, dz)
        .map_err(|e| PlantError::Setup(format!("reference length at the neutral pose: {e}")))
}

impl PlantSource {
    /// A plant for `mechanism` and `config`, seeded, at the neutral pose.
    pub fn new(mechanism: &Mechanism, config: &PlantConfig, seed: u64) -> Result<Self, PlantError> {
        let setup = PlantSetup {
            mechanism,
            config,
            initial_target: PlatformTarget::default(),
            initial_length_m: reference_length_m(mechanism, config)?,
        };
        Ok(Self::from_plant(Plant::new(&setup, seed)?))
    }

    /// Serves `plant` as it is (its sliders hold where they are until commanded).
    pub fn from_plant(plant: Plant) -> Self {
        Self {
            hold_sliders_m: plant.truth().sliders_m,
            plant,
            command: None,
            drives: None,
            slider_speeds_mps: [0.0; 3],
            reel: None,
        }
    }

    /// Commands the plant from now on (None: back to the open-loop hold). Drive commands
    /// ([`SampleSource::command_drives`]) take precedence.
    pub fn set_command(&mut self, command: Option<Actuation>) {
        self.command = command;
    }

    /// The command for an advance to source time `t_end_s` under the drives' commands.
    fn drive_command(&self, d: &DriveCommands, t_end_s: f64) -> Actuation {
        let hold = self.hold();
        let sliders = [0, 1, 2].map(|i| d.sliders[i].at(t_end_s).unwrap_or(self.hold_sliders_m[i]));
        let k = self.plant.config().motor.spool_torque_constant_nm_per_a();
        let spool = match d.spool {
            SpoolTarget::Hold => hold.spool,
            SpoolTarget::Velocity(rad_s) => SpoolCommand::Voltage { volts: k * rad_s },
            SpoolTarget::Torque(newton_metres) => SpoolCommand::Torque { newton_metres },
        };
        Actuation {
            slider_setpoints_m: sliders,
            spool,
        }
    }

    /// After an advance under drive commands: commanded sliders hold where they are when they
    /// stop being commanded.
    fn update_holds(&mut self) {
        let Some(d) = self.drives else {
            return;
        };
        let now = self.plant.truth().sliders_m;
        for (i, target) in d.sliders.iter().enumerate() {
            if matches!(target, SliderTarget::Ramp { .. }) {
                self.hold_sliders_m[i] = now[i];
            }
        }
    }

    /// The plant (ground truth, configuration).
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    fn hold(&self) -> Actuation {
        let truth = self.plant.truth();
        Actuation {
            slider_setpoints_m: self.hold_sliders_m,
            spool: SpoolCommand::Torque {
                newton_metres: -self.plant.config().reel.drum_radius_m * truth.tension_bottom_n,
            },
        }
    }
}

impl SampleSource for PlantSource {
    fn advance(&mut self, dt_s: f64, out: &mut SensorBatch) -> Result<(), SourceError> {
        if dt_s == 0.0 {
            return Ok(());
        }
        let before = self.plant.truth().sliders_m;
        let command = match &self.drives {
            Some(d) => self.drive_command(d, self.plant.time_s() + dt_s),
            None => self.command.unwrap_or_else(|| self.hold()),
        };
        // The plant fills the caller's batch directly: the wires send the plant's own samples.
        self.plant
            .advance(dt_s, &command, out)
            .map_err(|e| SourceError {
                t_s: self.plant.time_s(),
                reason: e.to_string(),
            })?;
        let after = self.plant.truth().sliders_m;
        self.slider_speeds_mps = [0, 1, 2].map(|i| (after[i] - before[i]) / dt_s);
        self.reel = Some(out.reel);
        self.update_holds();
        Ok(())
    }

    fn time_s(&self) -> f64 {
        self.plant.time_s()
    }

    fn drive_state(&self) -> Option<DriveState> {
        let t = self.plant.truth();
        let r = self.plant.config().reel.drum_radius_m;
        let (length_m, speed_mps, current_a) = match self.reel {
            Some(reading) => (
                reading.length_m,
                reading.spool_speed_mps,
                reading.motor_current_a,
            ),
            None => (t.length_m, t.spool_speed_mps, t.motor_current_a),
        };
        Some(DriveState {
            spool_position_rad: length_m / r,
            spool_speed_rad_s: speed_mps / r,
            spool_torque_nm: t.motor_torque_nm,
            spool_current_a: current_a,
            spool_fault: t.spool_drive_fault,
            sliders_m: t.sliders_m,
            slider_speeds_mps: self.slider_speeds_mps,
            slider_faults: t.slider_drive_fault,
        })
    }

    fn command_drives(&mut self, commands: &DriveCommands) {
        self.drives = Some(*commands);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rigfile::RigConfig;

    fn source(seed: u64) -> PlantSource {
        let path =
            std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../profiles/rig.toml"));
        let rig = RigConfig::load(path).unwrap();
        PlantSource::new(&rig.mechanism(path).unwrap(), &rig.plant, seed).unwrap()
    }

    #[test]
    fn the_plant_source_emits_plausible_samples_at_the_sensor_rates() {
        let mut src = source(3);
        let mut batch = SensorBatch::default();
        let mut n = [0usize; 5];
        let length0 = src.plant().truth().length_m;
        // 5 s in 1 ms steps, as `rig plant` at 1 kHz.
        for _ in 0..5000 {
            batch.clear();
            src.advance(0.001, &mut batch).unwrap();
            n[0] += batch.surrogate.len();
            n[1] += batch.mocap.len();
            n[2] += batch.dgps.len();
            n[3] += batch.imu2.len();
            n[4] += batch.imu1.len();
            for i in &batch.imu1 {
                // At rest on the neutral pose: gravity on z plus the MPU-9250's bias and noise.
                let f = i.specific_force_mps2;
                assert!((f[2] - 9.81).abs() < 1.0, "IMU 1 {f:?}");
            }
            for s in &batch.surrogate {
                assert!(s.load_n.is_finite() && s.arrival_angle_rad.is_finite());
            }
            for m in &batch.mocap {
                let dz = m.uav_m[2] - m.reel_exit_m[2];
                assert!((2.0..8.0).contains(&dz), "Δz {dz}");
            }
        }
        assert!((5.0 - src.time_s()).abs() < 1e-6);
        let near = |got: usize, want: f64| (got as f64 - want).abs() <= 0.1 * want + 2.0;
        assert!(
            near(n[0], 500.0) && near(n[1], 600.0) && near(n[3], 500.0) && near(n[4], 500.0),
            "{n:?}"
        );
        // 4 Hz with the plant's 1.35 % missed messages.
        assert!((17..=21).contains(&n[2]), "{n:?}");
        // The hold command holds the length (stiction and the balancing torque): within 5 cm.
        let drift = (src.plant().truth().length_m - length0).abs();
        assert!(drift < 0.05, "length drifted {drift} m");
    }

    #[test]
    fn a_zero_step_is_a_no_op() {
        let mut src = source(1);
        let mut batch = SensorBatch::default();
        src.advance(0.0, &mut batch).unwrap();
        assert!(batch.is_empty());
        assert_eq!(src.time_s(), 0.0);
    }
}
