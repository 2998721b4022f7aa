//! The simulated backend: `rig::plant` in lock step behind the seam, with the models of the
//! shared assembly ([`super::assembly::assemble`]). The plant starts at the assembly's initial
//! platform target and tether length, seeded with the experiment's seed.

use super::assembly::{
    Assembly, assemble, initial_length_for, initial_target, load_rig, plant_error,
};
use super::execute::{ExperimentError, PreparedRun, ResolvedRun, RigBuilder, RunFolder};
use super::seams::{
    Actuators, Backend, DeviceError, FaultInjection, Lifecycle, NoteKind, RealTimeReport, Sensors,
    SpoolCommand, SteppedPlant,
};
use super::spec::{FaultKind, FaultSpec, SensorName};
use crate::msg::{Actuation, GroundTruth, Readings, SensorBatch};
use crate::plant::{InjectedFault, Plant, PlantError, PlantSetup, SensorId};
use crate::rt::RunClock;

/// Builds simulated runs.
#[derive(Debug, Clone, Copy, Default)]
pub struct SimBuilder;

impl RigBuilder for SimBuilder {
    fn prepare(&self, run: &ResolvedRun) -> Result<PreparedRun, ExperimentError> {
        let models = assemble(run)?;
        let plant = build_plant(run, &models)?;
        let backend = SimBackend {
            plant,
            batch: SensorBatch::default(),
            spool: Actuation::default().spool,
            clock: RunClock::lock_step(),
        };
        // The simulated plant writes nothing into the run folder.
        Ok(models.into_prepared(Box::new(backend), RunFolder::default()))
    }
}

/// The plant of a resolved run exactly as the lock-step run starts it (rig file with the
/// experiment's `[plant]` overrides, initial platform target, initial tether length, the
/// experiment's seed): `rig plant --config` serves this plant in real time.
pub fn initial_plant(run: &ResolvedRun) -> Result<Plant, ExperimentError> {
    let (_, rig) = load_rig(run)?;
    let mechanism = run.rig.mechanism(&rig)?;
    let (initial_target, _) = initial_target(run, &mechanism)?;
    let initial_length_m = initial_length_for(run, &rig, &mechanism, initial_target)?;
    let setup = PlantSetup {
        mechanism: &mechanism,
        config: &rig.plant,
        initial_target,
        initial_length_m,
    };
    Plant::new(&setup, run.experiment.seed).map_err(plant_error(run))
}

/// The run's simulated plant, at the assembly's initial target and length, seeded.
fn build_plant(run: &ResolvedRun, models: &Assembly) -> Result<Plant, ExperimentError> {
    let setup = PlantSetup {
        mechanism: &models.plant_mechanism,
        config: &models.rig.plant,
        initial_target: models.initial_target,
        initial_length_m: models.initial_length_m,
    };
    Plant::new(&setup, run.experiment.seed).map_err(plant_error(run))
}

/// The simulated plant behind the seam, in lock step ([`RunClock::lock_step`]).
struct SimBackend {
    plant: Plant,
    batch: SensorBatch,
    /// The spool command of the last actuation (applied over the next step).
    spool: SpoolCommand,
    clock: RunClock,
}

impl Sensors for SimBackend {
    fn read(&mut self, out: &mut Readings) -> Result<(), DeviceError> {
        out.take_latest(&self.batch);
        out.sliders_m = self.plant.truth().sliders_m;
        Ok(())
    }
}

impl Actuators for SimBackend {
    fn actuate(&mut self, command: &Actuation) -> Result<(), DeviceError> {
        self.spool = command.spool;
        Ok(())
    }
}

impl Lifecycle for SimBackend {
    fn start(&mut self) -> Result<(), DeviceError> {
        Ok(())
    }
    fn stop(&mut self) {}
}

impl SteppedPlant for SimBackend {
    fn step(&mut self, dt_s: f64, slider_setpoints_m: &[f64; 3]) -> Result<(), PlantError> {
        let command = Actuation {
            slider_setpoints_m: *slider_setpoints_m,
            spool: self.spool,
        };
        self.plant.advance(dt_s, &command, &mut self.batch)
    }
    fn truth(&self) -> GroundTruth {
        *self.plant.truth()
    }
}

impl FaultInjection for SimBackend {
    fn inject(&mut self, fault: &FaultSpec) {
        self.plant.inject(injected(fault));
    }
}

impl Backend for SimBackend {
    fn clock(&mut self) -> &mut RunClock {
        &mut self.clock
    }
    fn is_real_time(&self) -> bool {
        false
    }
    fn stepped(&mut self) -> Option<&mut dyn SteppedPlant> {
        Some(self)
    }
    fn fault_injection(&mut self) -> Option<&mut dyn FaultInjection> {
        Some(self)
    }
    fn truth(&self) -> Option<GroundTruth> {
        Some(*self.plant.truth())
    }
    fn drain_notes(&mut self, _sink: &mut dyn FnMut(NoteKind, &str)) {}
    fn real_time_report(&self) -> Option<RealTimeReport> {
        None
    }
}

/// The plant's fault for an experiment's `[[faults]]` entry.
fn injected(fault: &FaultSpec) -> InjectedFault {
    let duration_s = fault.duration_s.unwrap_or(0.0);
    match fault.kind {
        FaultKind::SpoolDrive => InjectedFault::SpoolDriveFault,
        FaultKind::SliderDrive => InjectedFault::SliderDriveFault {
            slider: usize::from(fault.slider.unwrap_or(1).clamp(1, 3) - 1),
        },
        FaultKind::SensorDropout => InjectedFault::SensorDropout {
            sensor: match fault.sensor {
                Some(SensorName::Surrogate) | None => SensorId::Surrogate,
                Some(SensorName::Mocap) => SensorId::Mocap,
                Some(SensorName::Dgps) => SensorId::Dgps,
                Some(SensorName::Imu1) => SensorId::Imu1,
                Some(SensorName::Imu2) => SensorId::Imu2,
            },
            duration_s,
        },
        FaultKind::DgpsBurst => InjectedFault::DgpsBurst { duration_s },
        // The surrogate sends at 100 Hz: a duration is that many datagrams.
        FaultKind::SurrogateCorruption => InjectedFault::SurrogateCorruption {
            count: (duration_s * 100.0).round().clamp(1.0, u32::MAX as f64) as u32,
        },
    }
}
