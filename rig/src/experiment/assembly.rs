//! The model assembly both backends share: the run's configuration read once into the models
//! the tick drives ([`Models`]: inverse kinematics, `reel::control`'s controllers,
//! `reel::estimate`'s filter, gate and first-order hold, `reel::tether` / `reel::reference` for
//! the theory columns) and what the plant starts from ([`Assembly`]). The simulated backend
//! ([`super::sim`]) adds the plant, the hardware backend ([`super::hw`]) the device links; the
//! hardware backend never builds the simulator.
//!
//! Setup: rig.toml is read as TOML, the experiment's `[plant]` table deep-merged over its
//! `[plant]`, then deserialised into `RigConfig` and validated. The whole profile is checked
//! against the mechanism (`psr::check_profile`): infeasible → nothing moves. The initial tether
//! length (at the relative position where the plant starts, `Plant::initial_relative_position`):
//! for catenary control the paper's reference length at the initial relative position; for taut
//! control the run's own equilibrium, the taut tether whose reel-exit tension is the reel-in
//! torque's static tension `−torque_nm / drum_radius_m` (docs/controller.md). If the profile
//! does not start at neutral the platform ramps there first (cosine, slow enough for half the
//! slider speed limit, at least 2 s).

use std::path::Path;

use serde::Deserialize;

use super::execute::{ExperimentError, PreparedRun, ResolvedRun, RunFolder};
use super::seams::{
    AltitudeFilter, AltitudeState, Backend, ControlReport, DgpsGateCheck, HoldEstimate, IkGeometry,
    Kinematics, SpoolController, TheoryModel,
};
use super::spec::{ControllerKind, FilterSection, deep_merge};
use crate::config::{ConfigError, Validate};
use crate::frame::{RelativePosition, Vector};
use crate::msg::{ControlInput, GateDecision, PlatformTarget};
use crate::plant::{Plant, PlantConfig, PlantError};
use crate::psr::{Mechanism, Pose, ProfileCheck, PsrError, check_profile};
use crate::rigfile::RigConfig;
use reel::control::{
    CatenaryController, CatenaryParams, TautController, TautParams, TautStart, taut_equilibrium,
};
use reel::estimate::{
    DgpsGate, EstimateError, FirstOrderHold, GateParams, KalmanSigmas, RelativeAltitudeFilter,
};
use reel::tether::{CatenarySolution, Span, TetherProperties};

fn typed<T: serde::de::DeserializeOwned>(
    path: &Path,
    table_name: &str,
    table: &toml::Table,
) -> Result<T, ExperimentError> {
    T::deserialize(toml::Value::Table(table.clone())).map_err(|e| {
        ConfigError::Syntax {
            path: path.to_owned(),
            message: format!("[{table_name}]: {e}"),
        }
        .into()
    })
}

fn setup_error(run: &ResolvedRun, what: impl std::fmt::Display) -> ExperimentError {
    ExperimentError::Setup {
        path: run.experiment_path.clone(),
        reason: what.to_string(),
    }
}

/// The run's rig table ([`ResolvedRun::rig`]) with the experiment's [plant] overrides, as TOML
/// and as a validated RigConfig. An error names the file the bad value came from: the
/// experiment file for a key its `[plant]` sets, else the rig table's file (and its key there).
pub(super) fn load_rig(run: &ResolvedRun) -> Result<(toml::Table, RigConfig), ExperimentError> {
    let mut table = run.rig.table.clone();
    let overrides = &run.experiment.plant;
    if !overrides.is_empty() {
        // Unknown keys and wrong types in the overrides are the experiment file's.
        PlantConfig::deserialize(toml::Value::Table(overrides.clone())).map_err(|e| {
            ConfigError::Syntax {
                path: run.experiment_path.clone(),
                message: format!("[plant]: {e}"),
            }
        })?;
        let mut plant = toml::Table::new();
        plant.insert("plant".into(), toml::Value::Table(overrides.clone()));
        deep_merge(&mut table, &plant);
    }
    let rig = RigConfig::deserialize(toml::Value::Table(table.clone())).map_err(|e| {
        ConfigError::Syntax {
            path: run.rig.path.clone(),
            message: run.rig.message(e),
        }
    })?;
    rig.validate().map_err(|e| {
        let (path, key) = if sets_key(overrides, &e.key) {
            (run.experiment_path.clone(), e.key)
        } else {
            (run.rig.path.clone(), run.rig.key(&e.key))
        };
        ConfigError::Invalid {
            path,
            key,
            reason: e.reason,
        }
    })?;
    Ok((table, rig))
}

/// Whether the experiment's `[plant]` table sets the dotted key `plant.a.b`.
fn sets_key(overrides: &toml::Table, key: &str) -> bool {
    let Some(rest) = key.strip_prefix("plant.") else {
        return false;
    };
    let mut table = overrides;
    let mut parts = rest.split('.').peekable();
    while let Some(part) = parts.next() {
        match (table.get(part), parts.peek()) {
            (Some(_), None) => return true,
            (Some(toml::Value::Table(t)), Some(_)) => table = t,
            _ => return false,
        }
    }
    false
}
/// Gravity used to turn specific force into Δz̈ until the plant's own constant is wired (m/s²).
pub const GRAVITY_MPS2: f64 = crate::plant::sensors::GRAVITY_MPS2;

/// The models a run drives, whichever the backend: inverse kinematics, the controller, the
/// filter, the gate, the hold, the theory, and what the tick needs to know of them.
pub struct Models {
    /// Inverse kinematics.
    pub kinematics: Box<dyn Kinematics>,
    /// The reel controller.
    pub controller: Box<dyn SpoolController>,
    /// The Kalman filter.
    pub filter: Box<dyn AltitudeFilter>,
    /// The dGPS gate.
    pub gate: Box<dyn DgpsGateCheck>,
    /// The first-order hold.
    pub hold: Box<dyn HoldEstimate>,
    /// The theory columns (solved on the logger thread).
    pub theory: Box<dyn TheoryModel + Send>,
    /// The ramp from neutral to the profile's first pose (s).
    pub ramp_in_s: f64,
    /// Gravity (m/s²).
    pub gravity_mps2: f64,
    /// The resolved configuration beyond the experiment file (rig, plant, controller, filter,
    /// gate with every default filled in), written into `config.toml`.
    pub resolved: toml::Table,
}

/// The models of a run, built once for either backend (the hardware backend never builds the
/// simulator), and what the plant (or the reel without CAN) starts from.
pub struct Assembly {
    /// The rig file with the experiment's `[plant]` overrides, validated.
    pub rig: RigConfig,
    /// The mechanism (a copy for the simulated plant).
    pub plant_mechanism: Mechanism,
    /// Where the platform starts.
    pub initial_target: PlatformTarget,
    /// The tether length the run starts with (m): the simulated plant's and, without `[can]`,
    /// the hardware backend's reel reading.
    pub initial_length_m: f64,
    /// The models the tick drives.
    pub models: Models,
}

impl Assembly {
    /// The prepared run with `backend`, built with `folder` (the run folder it is told of).
    pub fn into_prepared(self, backend: Box<dyn Backend>, folder: RunFolder) -> PreparedRun {
        PreparedRun {
            backend,
            models: self.models,
            folder,
        }
    }
}

/// Reads the run's configuration, checks the profile against the mechanism and builds every
/// model (see [`Assembly`]).
pub fn assemble(run: &ResolvedRun) -> Result<Assembly, ExperimentError> {
    let e = &run.experiment;
    let mut catenary: CatenaryParams = typed(&run.experiment_path, "catenary", &e.catenary)?;
    if e.catenary.contains_key("rate_hz") && catenary.rate_hz != e.rates.controller_rate_hz {
        return Err(ConfigError::Invalid {
            path: run.experiment_path.clone(),
            key: "catenary.rate_hz".into(),
            reason: format!(
                "must equal rates.controller_rate_hz ({} Hz), got {}",
                e.rates.controller_rate_hz, catenary.rate_hz
            ),
        }
        .into());
    }
    catenary.rate_hz = e.rates.controller_rate_hz;
    let taut: TautParams = typed(&run.experiment_path, "taut", &e.taut)?;
    let gate_params: GateParams = typed(&run.experiment_path, "gate", &e.gate)?;
    let sigmas = sigmas(&e.filter);
    let dt = e.rates.tick_period_s();
    let controller: Box<dyn SpoolController> = match e.controller {
        ControllerKind::Catenary => Box::new(CatenaryAdapter(
            CatenaryController::new(&catenary)
                .map_err(|err| invalid(&run.experiment_path, "catenary", err))?,
        )),
        ControllerKind::Taut => Box::new(TautAdapter(
            TautController::new(&taut).map_err(|err| invalid(&run.experiment_path, "taut", err))?,
        )),
    };
    // Checks the filter's parameters now (it starts at its first Δz sample).
    RelativeAltitudeFilter::new(&sigmas, dt, 1.0)
        .map_err(|err| invalid(&run.experiment_path, "filter", err))?;
    let (rig_table, rig) = load_rig(run)?;
    let mechanism = run.rig.mechanism(&rig)?;
    let check = check_profile(&mechanism, &run.profile);
    if !check.is_feasible() {
        return Err(ExperimentError::Infeasible {
            path: run.profile_path.clone(),
            report: describe_check(&check),
        });
    }
    let (initial_target, ramp_in_s) = initial_target(run, &mechanism)?;
    let tether = TetherProperties::new(rig.plant.tether.weight_n_per_m, rig.plant.tether.ea_n)
        .map_err(|err| setup_error(run, err))?;
    let initial_length_m = initial_length_for(run, &rig, &mechanism, initial_target)?;
    let mut resolved = toml::Table::new();
    resolved.insert("rig".into(), toml::Value::Table(rig_table));
    insert_serialised(&mut resolved, "catenary", &catenary);
    insert_serialised(&mut resolved, "taut", &taut);
    insert_serialised(&mut resolved, "gate", &gate_params);
    // The `rig estimate --filter` keys, so the table can be reused as a filter file.
    let filter = FilterSection {
        sigma_z: Some(sigmas.z),
        sigma_zdot: Some(sigmas.zdot),
        sigma_zddot: Some(sigmas.zddot),
        sigma_mu1: Some(sigmas.mu1),
        sigma_mu2: Some(sigmas.mu2),
        sigma_acc1: Some(sigmas.acc1),
        sigma_acc2: Some(sigmas.acc2),
        sigma_dgps: Some(sigmas.dgps),
    };
    insert_serialised(&mut resolved, "filter", &filter);
    Ok(Assembly {
        plant_mechanism: mechanism.clone(),
        rig,
        initial_target,
        initial_length_m,
        models: Models {
            kinematics: Box::new(IkAdapter {
                mechanism,
                previous: None,
            }),
            controller,
            filter: Box::new(FilterAdapter {
                sigmas,
                dt_s: dt,
                filter: None,
            }),
            gate: Box::new(GateAdapter(DgpsGate::new(gate_params))),
            hold: Box::new(HoldAdapter(FirstOrderHold::new())),
            theory: Box::new(Theory { tether, last: None }),
            ramp_in_s,
            gravity_mps2: GRAVITY_MPS2,
            resolved,
        },
    })
}

fn invalid(path: &Path, table: &str, err: impl std::fmt::Display) -> ExperimentError {
    ConfigError::Invalid {
        path: path.to_owned(),
        key: table.to_owned(),
        reason: err.to_string(),
    }
    .into()
}

/// Where the platform starts and how long the ramp to the profile's first sample takes: at the
/// first sample (no ramp) when it is within 1 mm of neutral slider travel, else at neutral.
pub(super) fn initial_target(
    run: &ResolvedRun,
    mechanism: &Mechanism,
) -> Result<(PlatformTarget, f64), ExperimentError> {
    let first = run.profile.samples[0];
    let first_target = PlatformTarget::from(&first);
    let neutral = PlatformTarget {
        heave_m: 0.0,
        pitch_rad: 0.0,
        roll_rad: 0.0,
    };
    let first_ik = mechanism
        .inverse(&first_target)
        .map_err(|err| setup_error(run, err))?;
    let neutral_sliders = mechanism.neutral_sliders_m();
    let travel = (0..3)
        .map(|i| (first_ik.sliders_m[i] - neutral_sliders[i]).abs())
        .fold(0.0, f64::max);
    let max_speed = mechanism.limits().max_speed_mps;
    let ramp_in_s = if travel < 1e-3 {
        0.0
    } else {
        (std::f64::consts::PI * travel / max_speed).max(2.0)
    };
    let initial_target = if ramp_in_s > 0.0 {
        neutral
    } else {
        first_target
    };
    Ok((initial_target, ramp_in_s))
}

/// The feasibility report: one line per run of violations, first one first.
pub fn describe_check(check: &ProfileCheck) -> String {
    let mut out = String::new();
    for r in check.runs.iter().take(50) {
        out.push_str(&format!(
            "  t = {:.2} … {:.2} s ({} setpoints): {}; worst {} at {:.2} s\n",
            r.first_t_s, r.last_t_s, r.count, r.first, r.worst, r.worst_t_s
        ));
    }
    if check.runs.len() > 50 {
        out.push_str(&format!(
            "  … and {} more runs of violations (rig profile check lists them all)\n",
            check.runs.len() - 50
        ));
    }
    out
}

pub(super) fn plant_error(run: &ResolvedRun) -> impl Fn(PlantError) -> ExperimentError + '_ {
    move |err| ExperimentError::Setup {
        path: run.rig.path.clone(),
        reason: format!(
            "{err} (with the [plant] overrides of {})",
            run.experiment_path.display()
        ),
    }
}

/// The run's initial tether length ([`initial_length_m`]) at the relative position where the
/// plant starts ([`Plant::initial_relative_position`], the plant's own calculation).
pub(super) fn initial_length_for(
    run: &ResolvedRun,
    rig: &RigConfig,
    mechanism: &Mechanism,
    initial_target: PlatformTarget,
) -> Result<f64, ExperimentError> {
    let d = Plant::initial_relative_position(mechanism, &rig.plant, &initial_target)
        .map_err(plant_error(run))?;
    initial_length_m(run, rig, d)
}

/// The tether length a run starts with, for the initial relative position (Δr, Δz): catenary
/// runs at the paper's reference length; taut runs at their own static equilibrium, the elastic
/// catenary whose reel-exit tension is the one the reel-in torque holds with the spool at rest
/// (`reel::control::taut_equilibrium`), so the torque does not snap a slack tether taut.
fn initial_length_m(
    run: &ResolvedRun,
    rig: &RigConfig,
    d: RelativePosition,
) -> Result<f64, ExperimentError> {
    let RelativePosition { dr_m, dz_m } = d;
    match run.experiment.controller {
        ControllerKind::Catenary => reel::reference::reference_length_m(dr_m, dz_m)
            .map_err(|err| setup_error(run, format!("initial reference length: {err}"))),
        ControllerKind::Taut => {
            let taut: TautParams = typed(&run.experiment_path, "taut", &run.experiment.taut)?;
            let tether =
                TetherProperties::new(rig.plant.tether.weight_n_per_m, rig.plant.tether.ea_n)
                    .map_err(|err| setup_error(run, err))?;
            let start = TautStart {
                dr_m,
                dz_m,
                drum_radius_m: rig.plant.reel.drum_radius_m,
                tether,
            };
            taut_equilibrium(&start, &taut)
                .map(|e| e.length_m)
                .map_err(|err| setup_error(run, format!("initial taut length: {err}")))
        }
    }
}

fn insert_serialised<T: serde::Serialize>(table: &mut toml::Table, key: &str, value: &T) {
    if let Ok(t) = toml::Table::try_from(value) {
        table.insert(key.into(), toml::Value::Table(t));
    }
}

fn sigmas(f: &FilterSection) -> KalmanSigmas {
    let d = KalmanSigmas::default();
    KalmanSigmas {
        z: f.sigma_z.unwrap_or(d.z),
        zdot: f.sigma_zdot.unwrap_or(d.zdot),
        zddot: f.sigma_zddot.unwrap_or(d.zddot),
        mu1: f.sigma_mu1.unwrap_or(d.mu1),
        mu2: f.sigma_mu2.unwrap_or(d.mu2),
        acc1: f.sigma_acc1.unwrap_or(d.acc1),
        acc2: f.sigma_acc2.unwrap_or(d.acc2),
        dgps: f.sigma_dgps.unwrap_or(d.dgps),
    }
}

struct IkAdapter {
    mechanism: Mechanism,
    previous: Option<Pose>,
}

impl Kinematics for IkAdapter {
    fn inverse(&mut self, target: &PlatformTarget) -> Result<IkGeometry, PsrError> {
        let ik = match &self.previous {
            Some(p) => self.mechanism.inverse_from(target, p),
            None => self.mechanism.inverse(target),
        }?;
        self.previous = Some(ik.pose);
        let reel = self.mechanism.reel_exit_world_m(&ik.pose);
        let mast = self.mechanism.mast_top_world_m(ik.sliders_m[0]);
        let m = ik.pose.rotation();
        let r = m.matrix();
        Ok(IkGeometry {
            sliders_m: ik.sliders_m,
            mast_minus_reel_exit_m: Vector::from_nalgebra(mast - reel),
            world_z_in_platform: Vector::new([r[(2, 0)], r[(2, 1)], r[(2, 2)]]),
        })
    }
}

struct CatenaryAdapter(CatenaryController);

impl SpoolController for CatenaryAdapter {
    fn step(&mut self, i: &ControlInput) -> ControlReport {
        let o = self.0.step(i);
        ControlReport {
            demand: o.command,
            reference_length_m: Some(o.reference_length_m),
            commanded_length_m: Some(o.commanded_length_m),
            length_error_m: Some(o.length_error_m),
            alpha: Some(o.alpha),
            low_pass_active: Some(o.low_pass_active),
            kp: Some(o.kp),
            kd: Some(o.kd),
        }
    }
}

struct TautAdapter(TautController);

impl SpoolController for TautAdapter {
    fn step(&mut self, i: &ControlInput) -> ControlReport {
        ControlReport::command_only(self.0.step(i))
    }
}

struct FilterAdapter {
    sigmas: KalmanSigmas,
    dt_s: f64,
    filter: Option<RelativeAltitudeFilter>,
}

impl AltitudeFilter for FilterAdapter {
    fn start(&mut self, initial_dz_m: f64) -> Result<(), EstimateError> {
        self.filter = Some(RelativeAltitudeFilter::new(
            &self.sigmas,
            self.dt_s,
            initial_dz_m,
        )?);
        Ok(())
    }
    fn step(&mut self, dz: Option<f64>, acc1: Option<f64>, acc2: Option<f64>) -> AltitudeState {
        match &mut self.filter {
            Some(f) => {
                // reel's filter skips the update of a non-finite measurement: that is how an
                // absent accelerometer sample is passed (never as 0 m/s²).
                let absent = f64::NAN;
                let e = f.step(dz, acc1.unwrap_or(absent), acc2.unwrap_or(absent));
                AltitudeState {
                    dz_m: e.dz_m,
                    dz_dot_mps: e.dz_dot_mps,
                    dz_ddot_mps2: e.dz_ddot_mps2,
                    mu1_mps2: e.mu1_mps2,
                    mu2_mps2: e.mu2_mps2,
                }
            }
            None => AltitudeState::default(),
        }
    }
}

struct GateAdapter(DgpsGate);

impl DgpsGateCheck for GateAdapter {
    fn check(&mut self, t: f64, itow: u32, dz: f64) -> GateDecision {
        self.0.check(t, itow, dz)
    }
}

struct HoldAdapter(FirstOrderHold);

impl HoldEstimate for HoldAdapter {
    fn update(&mut self, t: f64, dz: f64) {
        self.0.update(t, dz);
    }
    fn estimate(&self, t: f64) -> Option<f64> {
        self.0.estimate(t)
    }
}

struct Theory {
    tether: TetherProperties,
    last: Option<CatenarySolution>,
}

impl TheoryModel for Theory {
    fn reference_length_m(&self, d: RelativePosition) -> Option<f64> {
        reel::reference::reference_length_m(d.dr_m, d.dz_m).ok()
    }
    fn catenary_at_uav(&mut self, d: RelativePosition, length: f64) -> Option<(f64, f64)> {
        let span = Span {
            dr_m: d.dr_m,
            dz_m: d.dz_m,
            length_m: length,
        };
        let s = match &self.last {
            Some(guess) => reel::tether::solve_near(&span, &self.tether, guess),
            None => reel::tether::solve(&span, &self.tether),
        };
        match s {
            Ok(s) => {
                let out = (s.tension_top_n, s.arrival_angle_rad);
                self.last = Some(s);
                Some(out)
            }
            Err(_) => {
                self.last = None;
                None
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn started() -> FilterAdapter {
        let mut f = FilterAdapter {
            sigmas: KalmanSigmas::default(),
            dt_s: 0.01,
            filter: None,
        };
        f.start(5.0).expect("default sigmas");
        // Both accelerometers read 3 m/s²: Δz̈ moves away from 0.
        f.step(Some(5.0), Some(3.0), Some(3.0));
        f
    }

    #[test]
    fn an_absent_accelerometer_sample_is_no_update_not_zero() {
        let (mut absent, mut zero) = (started(), started());
        let a = absent.step(None, None, None);
        let z = zero.step(None, Some(0.0), Some(0.0));
        // A 0 m/s² reading pulls Δz̈ towards 0; no reading leaves the prediction.
        assert!(a.dz_ddot_mps2 > z.dz_ddot_mps2, "{a:?} vs {z:?}");
        let mut again = started();
        let predicted = again.step(None, None, None);
        assert_eq!(a, predicted, "deterministic");
    }
}
