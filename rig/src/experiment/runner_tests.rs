//! The tick loop against a small fake rig (the real plant is tested end to end in
//! tests/cli_run.rs): mode sequence, stop reasons, faults, signals, the row count and no NaN.

use std::sync::atomic::AtomicBool;

use super::logger::Logger;
use super::runner::{LoopParts, LoopPlan, LoopResult, run_loop};
use super::seams::*;
use super::spec::{FaultKind, FaultSpec, FeedbackKind, RatesConfig, SafetyConfig};
use crate::frame::{RelativePosition, Vector};
use crate::profile::{Profile, ProfileSample};
use crate::rt::RunClock;

const G: f64 = 9.81;

/// Reel exit at z = 1 + heave, UAV fixed at (2.3, 0, 6); length follows voltage.
struct FakeRig {
    t_s: f64,
    heave_m: f64,
    length_m: f64,
    speed_mps: f64,
    fault: bool,
    tick: u64,
    /// From this time on no MoCap frame and no dGPS message arrives (s).
    mocap_lost_at_s: Option<f64>,
    /// From this time on reading the sensors fails: the surrogate is lost (s).
    device_lost_at_s: Option<f64>,
    /// The spool command of the last actuation.
    spool: SpoolCommand,
    /// What the sensors saw at the end of the last step.
    seen: Readings,
    clock: RunClock,
}

impl FakeRig {
    fn new() -> Self {
        FakeRig {
            t_s: 0.0,
            heave_m: 0.0,
            length_m: 1.05 * 5.0_f64.hypot(2.3),
            speed_mps: 0.0,
            fault: false,
            tick: 0,
            mocap_lost_at_s: None,
            device_lost_at_s: None,
            spool: SpoolCommand::Voltage { volts: 0.0 },
            seen: Readings::default(),
            clock: RunClock::lock_step(),
        }
    }
    fn delta(&self) -> (f64, f64) {
        (6.0 - (1.0 + self.heave_m), 2.3)
    }
    fn tension(&self) -> f64 {
        let (dz, dr) = self.delta();
        let straight = dz.hypot(dr);
        2.4 + 200.0 * (straight - self.length_m).max(0.0)
    }
}

impl Sensors for FakeRig {
    fn read(&mut self, out: &mut Readings) -> Result<(), DeviceError> {
        if self.device_lost_at_s.is_some_and(|t| self.t_s >= t) {
            return Err(DeviceError::Lost {
                stream: "surrogate",
                reason: "no datagram for 0.1 s".into(),
            });
        }
        out.clone_from(&self.seen);
        Ok(())
    }
}

impl Actuators for FakeRig {
    fn actuate(&mut self, c: &Actuation) -> Result<(), DeviceError> {
        self.spool = c.spool;
        Ok(())
    }
}

impl Lifecycle for FakeRig {
    fn start(&mut self) -> Result<(), DeviceError> {
        Ok(())
    }
    fn stop(&mut self) {}
}

impl FaultInjection for FakeRig {
    fn inject(&mut self, fault: &FaultSpec) {
        // The fake simulates the spool drive fault only.
        if fault.kind == FaultKind::SpoolDrive {
            self.fault = true;
        }
    }
}

impl Backend for FakeRig {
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
        Some(SteppedPlant::truth(self))
    }
    fn drain_notes(&mut self, _sink: &mut dyn FnMut(NoteKind, &str)) {}
    fn real_time_report(&self) -> Option<RealTimeReport> {
        None
    }
}

impl SteppedPlant for FakeRig {
    fn step(&mut self, dt_s: f64, sliders_m: &[f64; 3]) -> Result<(), crate::plant::PlantError> {
        let mut seen = std::mem::take(&mut self.seen);
        let out = &mut seen;
        out.clear();
        self.heave_m = sliders_m[0] - 1.0;
        self.speed_mps = if self.fault {
            0.0
        } else {
            match self.spool {
                SpoolCommand::Voltage { volts } => 0.2 * volts,
                SpoolCommand::Torque { newton_metres } => 0.5 * newton_metres,
            }
        };
        self.length_m += self.speed_mps * dt_s;
        self.t_s += dt_s;
        self.tick += 1;
        let (dz, dr) = self.delta();
        let beta = dz.atan2(dr);
        out.surrogate = Some(SurrogateSample {
            sender_time_s: self.t_s,
            load_n: self.tension() * beta.sin(),
            arrival_angle_rad: beta,
        });
        let lost = self.mocap_lost_at_s.is_some_and(|t| self.t_s >= t);
        out.mocap = (!lost).then_some(MocapSample {
            capture_time_s: self.t_s - 0.005,
            arrival_time_s: self.t_s,
            uav_m: Vector::new([2.3, 0.0, 6.0]),
            reel_exit_m: Vector::new([0.0, 0.0, 1.0 + self.heave_m]),
        });
        if self.tick.is_multiple_of(25) && !lost {
            // UAV − mast, with the mast 0.5 m along x and 1 m above the reel exit.
            out.dgps.push(DgpsSample {
                arrival_time_s: self.t_s,
                itow_ms: (self.tick * 10) as u32,
                rel_ned_m: Vector::new([2.3 - 0.5, 0.0, -(dz - 1.0)]),
                valid: true,
            });
        }
        let imu = ImuSample {
            t_s: self.t_s,
            specific_force_mps2: Vector::new([0.0, 0.0, G]),
        };
        out.imu1 = Some(imu);
        out.imu2 = Some(imu);
        out.reel = ReelReading {
            length_m: self.length_m,
            spool_speed_mps: self.speed_mps,
            motor_current_a: 0.0,
            departure_angle_rad: Some(0.0),
            drive_fault: self.fault,
        };
        out.sliders_m = *sliders_m;
        self.seen = seen;
        if !self.length_m.is_finite() {
            return Err(crate::plant::PlantError::Diverged {
                t_s: self.t_s,
                reason: "length is not finite".into(),
            });
        }
        Ok(())
    }
    fn truth(&self) -> GroundTruth {
        let (dz, dr) = self.delta();
        GroundTruth {
            dz_m: dz,
            dr_m: dr,
            tension_top_n: self.tension(),
            tension_bottom_n: self.tension(),
            arrival_angle_rad: dz.atan2(dr),
            ..zero_truth()
        }
    }
}

/// A ground truth with every value zero.
pub(crate) fn zero_truth() -> GroundTruth {
    GroundTruth {
        t_s: 0.0,
        pose: crate::psr::Pose::default(),
        sliders_m: [0.0; 3],
        reel_exit_m: Vector::default(),
        uav_m: Vector::default(),
        mast_top_m: Vector::default(),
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

/// The fake mechanism's one limit: slider 1 above 2.5 m (heave above 1.5 m).
fn heave_limit(heave_m: f64) -> crate::psr::PsrError {
    crate::psr::PsrError::Limit(crate::psr::Violation {
        leg: 1,
        kind: crate::psr::LimitKind::TravelMax,
        value: 1.0 + heave_m,
        bound: 2.5,
    })
}

struct FakeIk;
impl Kinematics for FakeIk {
    fn inverse(&mut self, p: &PlatformTarget) -> Result<IkGeometry, crate::psr::PsrError> {
        if p.heave_m > 1.5 {
            return Err(heave_limit(p.heave_m));
        }
        Ok(IkGeometry {
            sliders_m: [1.0 + p.heave_m; 3],
            mast_minus_reel_exit_m: Vector::new([0.5, 0.0, 1.0]),
            world_z_in_platform: Vector::new([0.0, 0.0, 1.0]),
        })
    }
}

/// L_ref = 1.05 × straight distance; P on the length error.
struct FakeController;
impl SpoolController for FakeController {
    fn step(&mut self, i: &ControlInput) -> ControlReport {
        let reference = 1.05 * i.dz_m.hypot(i.dr_m);
        let e = reference - i.length_m;
        ControlReport {
            demand: SpoolCommand::Voltage {
                volts: (100.0 * e).clamp(-6.0, 6.0),
            },
            reference_length_m: Some(reference),
            commanded_length_m: Some(reference),
            length_error_m: Some(e),
            alpha: Some(1.0),
            low_pass_active: Some(false),
            kp: Some(100.0),
            kd: Some(0.0),
        }
    }
}

#[derive(Default)]
struct FakeFilter(f64);
impl AltitudeFilter for FakeFilter {
    fn start(&mut self, dz: f64) -> Result<(), reel::estimate::EstimateError> {
        self.0 = dz;
        Ok(())
    }
    fn step(&mut self, dz: Option<f64>, _a1: Option<f64>, _a2: Option<f64>) -> AltitudeState {
        if let Some(dz) = dz {
            self.0 = dz;
        }
        AltitudeState {
            dz_m: self.0,
            ..AltitudeState::default()
        }
    }
}

struct AcceptAll;
impl DgpsGateCheck for AcceptAll {
    fn check(&mut self, _t: f64, _itow: u32, _dz: f64) -> GateDecision {
        GateDecision::Accepted
    }
}

#[derive(Default)]
struct LastSample(Option<f64>);
impl HoldEstimate for LastSample {
    fn update(&mut self, _t: f64, dz: f64) {
        self.0 = Some(dz);
    }
    fn estimate(&self, _t: f64) -> Option<f64> {
        self.0
    }
}

struct StraightTheory;
impl TheoryModel for StraightTheory {
    fn reference_length_m(&self, d: RelativePosition) -> Option<f64> {
        Some(1.05 * d.dz_m.hypot(d.dr_m))
    }
    fn catenary_at_uav(&mut self, d: RelativePosition, _l: f64) -> Option<(f64, f64)> {
        Some((2.4, d.dz_m.atan2(d.dr_m)))
    }
}

fn heave_profile(amplitude_m: f64) -> Profile {
    let samples = (0..=1000)
        .map(|i| {
            let t = i as f64 * 0.01;
            ProfileSample {
                t_s: t,
                heave_m: amplitude_m * (std::f64::consts::TAU * t / 5.0).sin(),
                pitch_rad: 0.0,
                roll_rad: 0.0,
            }
        })
        .collect();
    Profile {
        metadata: vec![],
        samples,
    }
}

struct Outcome {
    result: LoopResult,
    samples: String,
    events: String,
}

/// What a [`run_case`] varies beyond [`run`]'s arguments.
#[derive(Default)]
struct Case {
    /// Play this much of the profile (s; default: all of it).
    profile_s: Option<f64>,
    /// MoCap and dGPS lost from this time on (s).
    mocap_lost_at_s: Option<f64>,
    /// The surrogate device is lost (its watchdog expires) from this time on (s).
    device_lost_at_s: Option<f64>,
}

fn run(
    name: &str,
    profile: &Profile,
    safety: SafetyConfig,
    faults: &[FaultSpec],
    feedback: FeedbackKind,
    stop: bool,
) -> Outcome {
    let setup = (safety, faults, feedback, stop);
    run_case(name, profile, setup, &Case::default())
}

fn run_case(
    name: &str,
    profile: &Profile,
    (safety, faults, feedback, stop): (SafetyConfig, &[FaultSpec], FeedbackKind, bool),
    case: &Case,
) -> Outcome {
    let dir = std::env::temp_dir().join(format!("rig-runner-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut logger = Logger::create(&dir, 64).unwrap();
    let mut rig = FakeRig {
        mocap_lost_at_s: case.mocap_lost_at_s,
        device_lost_at_s: case.device_lost_at_s,
        ..FakeRig::new()
    };
    let (mut ik, mut ctl) = (FakeIk, FakeController);
    let (mut filter, mut gate, mut hold) =
        (FakeFilter::default(), AcceptAll, LastSample::default());
    let plan = LoopPlan {
        profile,
        ramp_in_s: 0.0,
        profile_s: case.profile_s.unwrap_or(profile.duration_s()),
        rates: RatesConfig::default(),
        safety,
        faults,
        feedback,
        uses_relative_position: true,
        gravity_mps2: G,
    };
    let flag = AtomicBool::new(stop);
    let parts = LoopParts {
        backend: &mut rig,
        kinematics: &mut ik,
        controller: &mut ctl,
        filter: &mut filter,
        gate: &mut gate,
        hold: &mut hold,
    };
    let mut fractions = Vec::new();
    let result = run_loop(parts, &plan, &mut logger, &flag, &mut |f| fractions.push(f));
    logger.finish().unwrap();
    assert_eq!(fractions.last(), Some(&1.0));
    let samples = std::fs::read_to_string(dir.join("samples.csv")).unwrap();
    let events = std::fs::read_to_string(dir.join("events.csv")).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    Outcome {
        result,
        samples,
        events,
    }
}

fn column<'a>(samples: &'a str, name: &str) -> Vec<&'a str> {
    let mut lines = samples.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let i = header.iter().position(|h| *h == name).unwrap();
    lines.map(|l| l.split(',').nth(i).unwrap()).collect()
}

#[test]
fn a_completed_run_logs_every_tick_and_ends_at_rest() {
    let profile = heave_profile(0.3);
    let o = run(
        "complete",
        &profile,
        SafetyConfig::default(),
        &[],
        FeedbackKind::Mocap,
        false,
    );
    assert_eq!(o.result.stop.code(), "completed", "{:?}", o.result);
    // 10 s of profile: the tick starting at 9.99 s ends it, at heave 0 but rising at 0.38 m/s:
    // 0.5 s of deceleration, the 4 s ramp back to neutral, 0.5 s held at rest.
    assert_eq!(o.result.ticks, 1000 + 50 + 400 + 49);
    // Regression: the stop stepped the commanded velocity to zero in one tick (0.38 m/s).
    let heave: Vec<f64> = column(&o.samples, "cmd_heave_m")
        .iter()
        .map(|c| c.parse().unwrap())
        .collect();
    let v: Vec<f64> = heave.windows(2).map(|w| (w[1] - w[0]) / 0.01).collect();
    let jump = v
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .fold(0.0, f64::max);
    assert!(jump < 0.02, "velocity step {jump} m/s in one tick");
    assert_eq!(o.samples.lines().count() as u64, 1 + o.result.ticks);
    assert!(!o.samples.to_lowercase().contains("nan"));
    let modes = column(&o.samples, "mode");
    assert_eq!(modes[0], "run");
    assert_eq!(*modes.last().unwrap(), "stopped");
    let length_error: Vec<f64> = column(&o.samples, "length_error_m")
        .iter()
        .filter_map(|c| c.parse().ok())
        .collect();
    assert!(length_error.len() > 900);
    assert!(
        length_error.iter().skip(100).all(|e| e.abs() < 0.05),
        "the fake loop tracks"
    );
    let dgps = column(&o.samples, "dgps_raw_dz_m");
    let dz = column(&o.samples, "true_dz_m");
    for (i, cell) in dgps.iter().enumerate().filter(|(_, c)| !c.is_empty()) {
        let (a, b): (f64, f64) = (cell.parse().unwrap(), dz[i].parse().unwrap());
        assert!((a - b).abs() < 1e-9, "mast correction: row {i}: {a} vs {b}");
    }
    let acc: Vec<f64> = column(&o.samples, "acc1_mps2")
        .iter()
        .map(|c| c.parse().unwrap())
        .collect();
    assert!(
        acc.iter().all(|a| a.abs() < 1e-12),
        "level and at rest: Δz̈ = 0"
    );
    assert!(o.events.contains(",stop,completed"), "{}", o.events);
}

#[test]
fn derated_feedback_feeds_the_filter_at_4_hz() {
    let profile = heave_profile(0.5);
    let o = run(
        "derated",
        &profile,
        SafetyConfig::default(),
        &[],
        FeedbackKind::MocapDeratedKf,
        false,
    );
    assert_eq!(o.result.stop.code(), "completed");
    let samples = column(&o.samples, "dgps_dz_m");
    let n = samples[..1000].iter().filter(|c| !c.is_empty()).count();
    assert_eq!(n, 41, "the first frame, then every 0.25 s to 10 s");
    assert!(
        column(&o.samples, "est_dz_m")[1..]
            .iter()
            .all(|c| !c.is_empty())
    );
}

#[test]
fn a_drive_fault_stops_with_a_ramp_to_neutral() {
    let profile = heave_profile(0.5);
    let fault = FaultSpec {
        at_s: 1.2,
        kind: FaultKind::SpoolDrive,
        duration_s: None,
        sensor: None,
        slider: None,
    };
    let safety = SafetyConfig {
        stop_ramp_s: 2.0,
        ..SafetyConfig::default()
    };
    let o = run(
        "fault",
        &profile,
        safety,
        &[fault],
        FeedbackKind::Mocap,
        false,
    );
    assert_eq!(o.result.stop.code(), "drive-fault");
    assert!(
        o.events.contains(",inject,spool-drive injected")
            && o.events.contains(",fault,drive-fault")
            && o.events.contains(",mode,stopping"),
        "{}",
        o.events
    );
    let heave: Vec<f64> = column(&o.samples, "cmd_heave_m")
        .iter()
        .map(|c| c.parse().unwrap())
        .collect();
    assert!(heave.last().unwrap().abs() < 1e-12, "ended at neutral");
    // Fault at 1.2 s, stop noticed in that tick, the deceleration (heave 0.499 m of the 0.5 m
    // the profile spans, rising at 0.039 m/s: 2 × 0.001 / 0.039 = 0.05 s), 2 s ramp, 0.5 s at rest.
    assert_eq!(o.result.ticks, 121 + 5 + 200 + 50 - 1);
    assert!(column(&o.samples, "mode").contains(&"stopping"));
    // A drive fault: the reel holds (no controller while stopping).
    let reference = column(&o.samples, "ref_length_m");
    assert!(
        rows_in(&o.samples, "stopping")
            .iter()
            .all(|&i| reference[i].is_empty())
    );
}

#[test]
fn a_tiny_tension_limit_stops_the_run() {
    let profile = heave_profile(0.5);
    let safety = SafetyConfig {
        tension_limit_n: 0.5,
        tension_stop_n: 1.0,
        ..SafetyConfig::default()
    };
    let o = run("tension", &profile, safety, &[], FeedbackKind::Mocap, false);
    assert_eq!(o.result.stop.code(), "tension-limit");
    assert!(o.events.contains(",fault,tension-limit"), "{}", o.events);
    assert!(o.events.contains("tension-pay-out active"), "{}", o.events);
}

#[test]
fn the_stop_flag_interrupts() {
    let profile = heave_profile(0.5);
    let o = run(
        "signal",
        &profile,
        SafetyConfig::default(),
        &[],
        FeedbackKind::Mocap,
        true,
    );
    assert_eq!(o.result.stop, super::StopReason::Interrupted);
    assert!(o.events.contains(",signal,"), "{}", o.events);
    assert!(o.result.ticks < 100);
}

#[test]
fn an_unreachable_pose_mid_run_stops() {
    let profile = heave_profile(2.0);
    let o = run(
        "unreachable",
        &profile,
        SafetyConfig::default(),
        &[],
        FeedbackKind::DgpsKf,
        false,
    );
    assert_eq!(o.result.stop.code(), "unreachable");
    // The kinematics' error stays typed up to the stop reason.
    let super::supervisor::StopReason::Unreachable { error } = &o.result.stop else {
        panic!("{:?}", o.result.stop);
    };
    assert!(
        matches!(error, crate::psr::PsrError::Limit(v) if v.leg == 1),
        "{error}"
    );
    assert!(!o.samples.to_lowercase().contains("nan"));
    // Regression: the unreachable stop held a length of 0 m, reeling in at full voltage.
    let (before, during) = stop_tension(&o.samples);
    assert!(
        during < before + 1.0,
        "stop tension {during} N vs the run's {before} N"
    );
}

/// The whole results folder from `execute` on the fake rig, read back by the report.
#[test]
fn execute_writes_a_results_folder_the_report_reads() {
    use super::assembly::Models;
    use super::campaign::PlannedRun;
    use super::execute::{ExecOptions, PreparedRun, execute, resolve};
    use super::spec::ExperimentFile;

    let dir = std::env::temp_dir().join(format!("rig-execute-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    // resolve() reads the rig file: the repository's.
    let rig_file = concat!(env!("CARGO_MANIFEST_DIR"), "/../profiles/rig.toml");
    std::fs::copy(rig_file, dir.join("rig.toml")).unwrap();
    let profile = heave_profile(0.3);
    std::fs::write(dir.join("wave.csv"), profile.to_csv()).unwrap();
    let source = dir.join("e.toml");
    let text = "rig = \"rig.toml\"\nname = \"fake\"\nprofile = \"wave.csv\"\ncontroller = \"catenary\"\nfeedback = \"mocap\"\nseed = 3\n\
                [[faults]]\nat_s = 6.0\nkind = \"spool-drive\"\n";
    std::fs::write(&source, text).unwrap();
    let experiment: ExperimentFile = crate::config::load_validated(&source).unwrap();
    let planned = PlannedRun {
        run_name: "fake".into(),
        source,
        experiment,
        repeat: 0,
    };
    let run = resolve(&planned, Some("camp")).unwrap();
    let prepared = PreparedRun {
        backend: Box::new(FakeRig::new()),
        models: Models {
            kinematics: Box::new(FakeIk),
            controller: Box::new(FakeController),
            filter: Box::new(FakeFilter::default()),
            gate: Box::new(AcceptAll),
            hold: Box::new(LastSample::default()),
            theory: Box::new(StraightTheory),
            ramp_in_s: 0.0,
            gravity_mps2: G,
            resolved: toml::Table::new(),
        },
        folder: Default::default(),
    };
    let stop = AtomicBool::new(false);
    let out = dir.join("results");
    let options = ExecOptions {
        out_dir: &out,
        stamp: Some("20260101T000000Z"),
        command_line: &["rig".to_owned(), "run".to_owned()],
        stop_flag: &stop,
    };
    let record = execute(&run, prepared, &options, &mut |_| {}).unwrap();
    assert!(record.dir.ends_with("20260101T000000Z-fake"));
    assert_eq!(record.result.stop.code(), "drive-fault");
    let provenance: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(record.dir.join("provenance.json")).unwrap())
            .unwrap();
    assert_eq!(provenance["outcome"], "fault");
    assert_eq!(provenance["campaign"], "camp");
    assert_eq!(provenance["profile"], "wave");
    assert_eq!(provenance["seed"], 3);
    assert!(provenance["wall_time_s"].as_f64().unwrap() > 0.0);
    let config: toml::Table =
        toml::from_str(&std::fs::read_to_string(record.dir.join("config.toml")).unwrap()).unwrap();
    let e = config["experiment"].as_table().unwrap();
    assert_eq!(e["duration_s"].as_float(), Some(10.0));
    assert!(
        e["safety"]
            .as_table()
            .unwrap()
            .contains_key("tension_stop_n"),
        "defaults filled in"
    );
    let summary = crate::report::summarize_dir(&record.dir).unwrap();
    let end = summary.end.describe();
    assert!(end.contains("drive-fault"), "the summary says why: {end}");
    assert!(record.dir.join("summary.md").is_file());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `column` parsed as numbers (empty cells are None).
fn numbers(samples: &str, name: &str) -> Vec<Option<f64>> {
    column(samples, name)
        .iter()
        .map(|c| c.parse().ok())
        .collect()
}

/// (max tension in `run` rows, max tension in `stopping`/`stopped` rows) (N).
fn stop_tension(samples: &str) -> (f64, f64) {
    let modes = column(samples, "mode");
    let tension = numbers(samples, "tension_n");
    let max = |stop: bool| {
        tension
            .iter()
            .zip(&modes)
            .filter(|(_, m)| (**m != "run") == stop)
            .filter_map(|(t, _)| *t)
            .fold(f64::NEG_INFINITY, f64::max)
    };
    (max(false), max(true))
}

/// Row indices with this mode.
fn rows_in(samples: &str, mode: &str) -> Vec<usize> {
    let modes = column(samples, "mode");
    (0..modes.len()).filter(|&i| modes[i] == mode).collect()
}

/// The stop reason decides what the reel does: the controller when the relative position is
/// still valid and the platform has a ramp to go, else the hold at the given length.
#[test]
fn stop_reasons_map_to_the_reel() {
    use super::StopReason as R;
    use super::runner::stop_reel;
    use super::supervisor::StopReel;
    let controller = [
        R::Completed,
        R::Interrupted,
        R::TensionLimit {
            tension_n: 210.0,
            limit_n: 200.0,
        },
        R::LengthOutOfRange {
            length_m: 0.1,
            min_m: 0.5,
            max_m: 95.0,
        },
        R::SpoolOverSpeed {
            speed_mps: 2.0,
            limit_mps: 1.25,
        },
        R::Unreachable {
            error: heave_limit(2.0),
        },
    ];
    let hold = [
        R::StaleRelativePosition {
            age_s: 2.5,
            max_age_s: 2.0,
        },
        R::DriveFault,
        R::PlantDiverged {
            reason: "diverged".into(),
        },
    ];
    for r in &controller {
        assert!(r.relative_position_valid(), "{r}");
        assert_eq!(stop_reel(r, 4.0, 5.5), StopReel::Controller, "{r}");
        // Already at neutral: nothing moves, the reel holds at once.
        assert_eq!(
            stop_reel(r, 0.0, 5.5),
            StopReel::Hold { length_m: 5.5 },
            "{r}"
        );
    }
    for r in &hold {
        assert!(!r.relative_position_valid(), "{r}");
        assert_eq!(
            stop_reel(r, 4.0, 5.5),
            StopReel::Hold { length_m: 5.5 },
            "{r}"
        );
    }
}

/// Regression (issue #8 item 2): a run that ends away from neutral kept holding its length while
/// the platform ramped 0.5 m down, which pulled the fake tether from 2.4 N to ~42 N. The
/// controller now keeps the reel during the ramp (paying out to the live Δ's reference) and the
/// reel holds only at rest.
#[test]
fn a_stop_away_from_neutral_keeps_the_controller_until_at_rest() {
    let profile = heave_profile(0.5);
    let case = Case {
        profile_s: Some(1.25),
        ..Case::default()
    };
    let setup = (SafetyConfig::default(), &[][..], FeedbackKind::Mocap, false);
    let o = run_case("stop-controller", &profile, setup, &case);
    assert_eq!(o.result.stop.code(), "completed");
    let (before, during) = stop_tension(&o.samples);
    assert!(
        during < before + 1.0,
        "stop tension {during} N vs the run's {before} N"
    );
    let reference = column(&o.samples, "ref_length_m");
    let stopping = rows_in(&o.samples, "stopping");
    let stopped = rows_in(&o.samples, "stopped");
    assert!(
        stopping.len() > 390 && stopped.len() >= 49,
        "{o:?}",
        o = o.result
    );
    assert!(
        stopping.iter().all(|&i| !reference[i].is_empty()),
        "the controller runs while stopping"
    );
    assert!(
        stopped.iter().all(|&i| reference[i].is_empty()),
        "the reel holds at rest"
    );
    let length = numbers(&o.samples, "length_m");
    let at = |i: usize| length[i].unwrap();
    assert!(
        at(*stopped.first().unwrap()) - at(stopping[0]) > 0.2,
        "paid out during the ramp"
    );
    let held = stopped.iter().map(|&i| (at(i) - at(stopped[0])).abs());
    assert!(held.fold(0.0, f64::max) < 0.002, "held at rest");
    assert!(
        o.events.contains("stop: the controller keeps the reel"),
        "{}",
        o.events
    );
}

/// A lost relative position (the watchdog) stops with the reel holding its length from the first
/// stop tick, while the platform ramps to neutral.
#[test]
fn a_stale_relative_position_holds_the_length_while_ramping() {
    let profile = heave_profile(0.5);
    let case = Case {
        mocap_lost_at_s: Some(4.25),
        ..Case::default()
    };
    let setup = (SafetyConfig::default(), &[][..], FeedbackKind::Mocap, false);
    let o = run_case("stop-stale", &profile, setup, &case);
    assert_eq!(o.result.stop.code(), "stale-relative-position");
    assert!(o.events.contains(",watchdog,"), "{}", o.events);
    let stopping = rows_in(&o.samples, "stopping");
    assert!(stopping.len() > 390, "a 4 s ramp from heave ≈ 0.5 m");
    let heave = numbers(&o.samples, "cmd_heave_m");
    assert!(heave[stopping[0]].unwrap() > 0.45);
    let length = numbers(&o.samples, "length_m");
    let start = length[stopping[0] - 1].unwrap();
    for &i in &stopping {
        let l = length[i].unwrap();
        assert!((l - start).abs() < 0.002, "row {i}: {l} m vs {start} m");
    }
    let reference = column(&o.samples, "ref_length_m");
    assert!(stopping.iter().all(|&i| reference[i].is_empty()));
    assert!(
        o.events.contains("stop: the reel holds its length"),
        "{}",
        o.events
    );
}

/// The watchdog during a stop the controller keeps: the reel switches to the hold at once.
#[test]
fn losing_the_relative_position_while_stopping_switches_to_the_hold() {
    let profile = heave_profile(0.5);
    let case = Case {
        profile_s: Some(1.25),
        mocap_lost_at_s: Some(1.5),
        ..Case::default()
    };
    let setup = (SafetyConfig::default(), &[][..], FeedbackKind::Mocap, false);
    let o = run_case("stop-lost", &profile, setup, &case);
    assert_eq!(o.result.stop.code(), "completed", "the first reason stays");
    assert!(
        o.events.contains("stop: stale-relative-position"),
        "{}",
        o.events
    );
    let t = numbers(&o.samples, "t_s");
    let reference = column(&o.samples, "ref_length_m");
    let length = numbers(&o.samples, "length_m");
    let stopping = rows_in(&o.samples, "stopping");
    let (early, late): (Vec<usize>, Vec<usize>) =
        stopping.iter().partition(|&&i| t[i].unwrap() < 3.4);
    assert!(early.iter().all(|&i| !reference[i].is_empty()));
    let late: Vec<usize> = late.into_iter().filter(|&i| t[i].unwrap() > 3.6).collect();
    assert!(late.len() > 150);
    assert!(late.iter().all(|&i| reference[i].is_empty()));
    let held = length[late[0]].unwrap();
    assert!(
        late.iter()
            .all(|&i| (length[i].unwrap() - held).abs() < 0.002)
    );
}

#[test]
fn a_lost_device_is_its_own_stop_reason_not_a_divergence() {
    let profile = heave_profile(0.5);
    let case = Case {
        device_lost_at_s: Some(2.0),
        ..Case::default()
    };
    let setup = (SafetyConfig::default(), &[][..], FeedbackKind::Mocap, false);
    let o = run_case("device-lost", &profile, setup, &case);
    let super::supervisor::StopReason::DeviceLost { stream, reason } = &o.result.stop else {
        panic!("{:?}", o.result.stop);
    };
    assert_eq!(stream, "surrogate");
    assert_eq!(reason, "device `surrogate` lost: no datagram for 0.1 s");
    assert_eq!(o.result.stop.code(), "device-lost");
    assert_eq!(o.result.stop.outcome(), "fault", "exit 3");
    assert!(!o.result.stop.relative_position_valid());
    // The run ends at once: no row for the tick the device was lost in, no ramp.
    assert!((198..=201).contains(&o.result.ticks), "{}", o.result.ticks);
    assert_eq!(o.samples.lines().count() as u64, o.result.ticks + 1);
    assert!(rows_in(&o.samples, "stopping").is_empty());
    assert!(
        o.events
            .contains(",fault,device-lost: device `surrogate` lost"),
        "{}",
        o.events
    );
}

#[test]
fn a_diverged_plant_stays_plant_diverged() {
    let profile = heave_profile(0.5);
    // A spool command that is not finite makes the fake's length NaN: its step fails.
    let safety = SafetyConfig {
        payout_voltage_v: f64::NAN,
        tension_limit_n: 0.0,
        ..SafetyConfig::default()
    };
    let setup = (safety, &[][..], FeedbackKind::Mocap, false);
    let o = run_case("diverged", &profile, setup, &Case::default());
    assert_eq!(
        o.result.stop.code(),
        "plant-diverged",
        "{:?}",
        o.result.stop
    );
    assert!(o.result.stop.to_string().contains("length is not finite"));
}
