//! A `backend = "hw"` run through [`execute`] with a fake real-time backend: `[realtime]`
//! applied and recorded, the run clock's lateness percentiles, the backend's datagram → command
//! summary and the phase lock in provenance.json, summary.json and summary.md.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use super::*;
use crate::experiment::campaign::PlannedRun;
use crate::experiment::seams::*;
use crate::experiment::seams::{DeviceError, RealTimeReport};
use crate::frame::{RelativePosition, Vector};
use crate::profile::ProfileSample;
use crate::rt::{ArrivalStamp, LatencySummary};

/// Readings that never change, a datagram → command summary, and the stamp of a 100 Hz
/// "surrogate" published by a thread.
struct FakeRealTime {
    sliders_m: [f64; 3],
    clock: crate::rt::RunClock,
}

const D2C: LatencySummary = LatencySummary {
    count: 42,
    mean_s: 0.8e-3,
    p50_s: 0.7e-3,
    p99_s: 1.5e-3,
    max_s: 2.5e-3,
};

impl Sensors for FakeRealTime {
    fn read(&mut self, out: &mut Readings) -> Result<(), DeviceError> {
        out.surrogate = Some(SurrogateSample {
            sender_time_s: 0.0,
            load_n: 2.0,
            arrival_angle_rad: 1.1,
        });
        out.mocap = Some(MocapSample {
            capture_time_s: 0.0,
            arrival_time_s: 0.0,
            uav_m: Vector::new([2.3, 0.0, 6.0]),
            reel_exit_m: Vector::new([0.0, 0.0, 1.0]),
        });
        out.reel.length_m = 5.6;
        out.sliders_m = self.sliders_m;
        Ok(())
    }
}
impl Actuators for FakeRealTime {
    fn actuate(&mut self, c: &Actuation) -> Result<(), DeviceError> {
        self.sliders_m = c.slider_setpoints_m;
        Ok(())
    }
}
impl Lifecycle for FakeRealTime {
    fn start(&mut self) -> Result<(), DeviceError> {
        Ok(())
    }
    fn stop(&mut self) {}
}
impl Backend for FakeRealTime {
    fn clock(&mut self) -> &mut crate::rt::RunClock {
        &mut self.clock
    }
    fn is_real_time(&self) -> bool {
        true
    }
    fn stepped(&mut self) -> Option<&mut dyn SteppedPlant> {
        None
    }
    fn fault_injection(&mut self) -> Option<&mut dyn FaultInjection> {
        None
    }
    fn truth(&self) -> Option<GroundTruth> {
        None
    }
    fn drain_notes(&mut self, _sink: &mut dyn FnMut(NoteKind, &str)) {}
    fn real_time_report(&self) -> Option<RealTimeReport> {
        Some(RealTimeReport {
            tick_lateness: self.clock.lateness().summary(),
            phase_lock: self.clock.phase_lock(),
            datagram_to_command: Some(D2C),
        })
    }
}

struct Ik;
impl Kinematics for Ik {
    fn inverse(&mut self, p: &PlatformTarget) -> Result<IkGeometry, crate::psr::PsrError> {
        Ok(IkGeometry {
            sliders_m: [1.0 + p.heave_m; 3],
            mast_minus_reel_exit_m: Vector::new([0.5, 0.0, 1.0]),
            world_z_in_platform: Vector::new([0.0, 0.0, 1.0]),
        })
    }
}
struct Hold0;
impl SpoolController for Hold0 {
    fn step(&mut self, _i: &ControlInput) -> ControlReport {
        ControlReport::command_only(SpoolCommand::Voltage { volts: 0.0 })
    }
}
struct NoFilter;
impl AltitudeFilter for NoFilter {
    fn start(&mut self, _dz: f64) -> Result<(), reel::estimate::EstimateError> {
        Ok(())
    }
    fn step(&mut self, dz: Option<f64>, _a1: Option<f64>, _a2: Option<f64>) -> AltitudeState {
        AltitudeState {
            dz_m: dz.unwrap_or(5.0),
            ..AltitudeState::default()
        }
    }
}
struct Accept;
impl DgpsGateCheck for Accept {
    fn check(&mut self, _t: f64, _itow: u32, _dz: f64) -> GateDecision {
        GateDecision::Accepted
    }
}
struct NoHold;
impl HoldEstimate for NoHold {
    fn update(&mut self, _t: f64, _dz: f64) {}
    fn estimate(&self, _t: f64) -> Option<f64> {
        None
    }
}
struct NoTheory;
impl TheoryModel for NoTheory {
    fn reference_length_m(&self, _d: RelativePosition) -> Option<f64> {
        None
    }
    fn catenary_at_uav(&mut self, _d: RelativePosition, _l: f64) -> Option<(f64, f64)> {
        None
    }
}

#[test]
fn a_hw_run_records_its_timing_and_the_summary_shows_it() {
    let (dir, run) = resolved_flat_run(
        "rig-execute-rt",
        "rt",
        0.1,
        "controller = \"taut\"\nfeedback = \"mocap\"\nbackend = \"hw\"\nduration_s = 1.5\n\
         [safety]\nstopped_hold_s = 0.1\n\
         [realtime]\nspin_us = 100\nsched_fifo = true\npriority = 5\n",
    );
    // The "surrogate": 100 Hz arrivals from a thread, on the monotonic clock.
    let stamp = ArrivalStamp::new();
    let done = Arc::new(AtomicBool::new(false));
    let sender = {
        let (stamp, done) = (stamp.clone(), Arc::clone(&done));
        std::thread::spawn(move || {
            use crate::rt::Clock as _;
            let clock = crate::rt::MonotonicClock::new();
            let mut t = clock.now();
            while !done.load(Ordering::Relaxed) {
                t += 10_000_000;
                stamp.publish(clock.sleep_until(t));
            }
        })
    };
    let prepared = PreparedRun {
        backend: Box::new(FakeRealTime {
            sliders_m: [0.0; 3],
            clock: crate::rt::RunClock::real_time(crate::rt::RealTimeSetup::from_options(
                &run.experiment.realtime,
                Some(stamp),
            )),
        }),
        models: Models {
            kinematics: Box::new(Ik),
            controller: Box::new(Hold0),
            filter: Box::new(NoFilter),
            gate: Box::new(Accept),
            hold: Box::new(NoHold),
            theory: Box::new(NoTheory),
            ramp_in_s: 0.0,
            gravity_mps2: 9.81,
            resolved: toml::Table::new(),
        },
        folder: Default::default(),
    };
    let stop = AtomicBool::new(false);
    let options = ExecOptions {
        out_dir: &dir.join("results"),
        stamp: Some("20260101T000000Z"),
        command_line: &[],
        stop_flag: &stop,
    };
    let record = execute(&run, prepared, &options, &mut |_| {}).unwrap();
    done.store(true, Ordering::Relaxed);
    sender.join().unwrap();

    let timing = record.provenance.timing.clone().unwrap();
    let lateness = timing.tick_lateness.expect("the run clock's histogram");
    assert_eq!(lateness.count, timing.ticks);
    assert!(lateness.p50_s <= lateness.p99_s && lateness.p99_s <= lateness.max_s);
    assert!((lateness.max_s - timing.max_tick_lateness_s).abs() < 1e-6);
    assert_eq!(timing.datagram_to_command, Some(D2C));
    let realtime = timing.realtime.expect("[realtime] recorded");
    assert_eq!(realtime.requested.spin_us, 100);
    assert_eq!(realtime.requested.fifo_priority(), Some(5));
    assert_ne!(
        realtime.obtained.sched_fifo,
        crate::rt::Privilege::NotRequested
    );
    let phase = timing
        .phase_lock
        .expect("a phase lock with a surrogate stream");
    assert!(phase.arrivals > 50, "{phase:?}");
    // The thread is back to normal scheduling after the run.
    let mut policy = -1;
    let mut param = libc::sched_param { sched_priority: -1 };
    // SAFETY: own thread, live locals.
    unsafe { libc::pthread_getschedparam(libc::pthread_self(), &mut policy, &mut param) };
    assert_eq!(policy, libc::SCHED_OTHER);

    // provenance.json → summary.json and summary.md.
    let summary = crate::report::summarize_dir(&record.dir).unwrap();
    let recorded = summary.timing.recorded.expect("the recorded timing");
    // serde_json's default float parser may be 1 ulp off: compare to 1 ns.
    let close = |a: &LatencySummary, b: &LatencySummary| {
        a.count == b.count
            && [
                (a.p50_s, b.p50_s),
                (a.p99_s, b.p99_s),
                (a.max_s, b.max_s),
                (a.mean_s, b.mean_s),
            ]
            .iter()
            .all(|(x, y)| (x - y).abs() < 1e-9)
    };
    assert!(close(&recorded.datagram_to_command.unwrap(), &D2C));
    assert!(close(&recorded.tick_lateness.unwrap(), &lateness));
    let json = std::fs::read_to_string(record.dir.join("summary.json")).unwrap();
    assert!(json.contains("datagram_to_command"), "{json}");
    let md = std::fs::read_to_string(record.dir.join("summary.md")).unwrap();
    assert!(
        md.contains(
            "surrogate datagram → spool command p50 / p99 / max (ms) | 0.700 / 1.500 / 2.500"
        ),
        "{md}"
    );
    assert!(md.contains("tick lateness (run clock)"), "{md}");
    assert!(md.contains("phase lock"), "{md}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A backend that writes a file of its own into the run folder when it starts, from the
/// [`RunFolder`] it was built with (as the hardware backend's wire captures do).
struct WritesAtStart {
    inner: FakeRealTime,
    folder: RunFolder,
}
impl Sensors for WritesAtStart {
    fn read(&mut self, out: &mut Readings) -> Result<(), DeviceError> {
        self.inner.read(out)
    }
}
impl Actuators for WritesAtStart {
    fn actuate(&mut self, c: &Actuation) -> Result<(), DeviceError> {
        self.inner.actuate(c)
    }
}
impl Lifecycle for WritesAtStart {
    fn start(&mut self) -> Result<(), DeviceError> {
        let start = |reason: String| DeviceError::Start {
            stream: "capture",
            reason,
        };
        let dir = self
            .folder
            .get()
            .ok_or_else(|| start("no run folder".into()))?;
        std::fs::write(dir.join("wire.log"), "up\n").map_err(|e| start(e.to_string()))
    }
    fn stop(&mut self) {}
}
impl Backend for WritesAtStart {
    fn clock(&mut self) -> &mut crate::rt::RunClock {
        self.inner.clock()
    }
    fn is_real_time(&self) -> bool {
        false
    }
    fn stepped(&mut self) -> Option<&mut dyn SteppedPlant> {
        None
    }
    fn fault_injection(&mut self) -> Option<&mut dyn FaultInjection> {
        None
    }
    fn truth(&self) -> Option<GroundTruth> {
        None
    }
    fn drain_notes(&mut self, _sink: &mut dyn FnMut(NoteKind, &str)) {}
    fn real_time_report(&self) -> Option<RealTimeReport> {
        None
    }
}

/// The run folder reaches the backend through the [`RunFolder`] it was built with (no seam
/// method): it is named before the backend starts, and what the backend writes at its start
/// lands in the run's folder.
#[test]
fn a_backend_finds_the_run_folder_it_was_built_with_when_it_starts() {
    let (dir, run) = resolved_flat_run(
        "rig-execute-folder",
        "folder",
        0.01,
        "controller = \"taut\"\nfeedback = \"mocap\"\nduration_s = 0.2\n\
         [safety]\nstopped_hold_s = 0.05\n",
    );
    let folder = RunFolder::default();
    assert_eq!(folder.get(), None, "no folder while the run is prepared");
    let backend = WritesAtStart {
        inner: FakeRealTime {
            sliders_m: [0.0; 3],
            clock: crate::rt::RunClock::lock_step(),
        },
        folder: folder.clone(),
    };
    let prepared = PreparedRun {
        backend: Box::new(backend),
        models: Models {
            kinematics: Box::new(Ik),
            controller: Box::new(Hold0),
            filter: Box::new(NoFilter),
            gate: Box::new(Accept),
            hold: Box::new(NoHold),
            theory: Box::new(NoTheory),
            ramp_in_s: 0.0,
            gravity_mps2: 9.81,
            resolved: toml::Table::new(),
        },
        folder,
    };
    let stop = AtomicBool::new(false);
    let options = ExecOptions {
        out_dir: &dir.join("results"),
        stamp: Some("20260101T000000Z"),
        command_line: &[],
        stop_flag: &stop,
    };
    let record = execute(&run, prepared, &options, &mut |_| {}).unwrap();
    assert_eq!(
        std::fs::read_to_string(record.dir.join("wire.log")).unwrap(),
        "up\n"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A run resolved in a fresh temporary folder `<folder>-<pid>`: a flat profile of 21 samples
/// `period_s` apart (`wave.csv`), the repository's rig file beside it (`resolve` reads it) and
/// the experiment file `e.toml` (`name`, the profile and the rig, then `body`).
fn resolved_flat_run(
    folder: &str,
    name: &str,
    period_s: f64,
    body: &str,
) -> (std::path::PathBuf, ResolvedRun) {
    let dir = std::env::temp_dir().join(format!("{folder}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let rig_file = concat!(env!("CARGO_MANIFEST_DIR"), "/../profiles/rig.toml");
    std::fs::copy(rig_file, dir.join("rig.toml")).unwrap();
    let profile = Profile {
        metadata: vec![],
        samples: (0..=20)
            .map(|i| ProfileSample {
                t_s: f64::from(i) * period_s,
                heave_m: 0.0,
                pitch_rad: 0.0,
                roll_rad: 0.0,
            })
            .collect(),
    };
    std::fs::write(dir.join("wave.csv"), profile.to_csv()).unwrap();
    let source = dir.join("e.toml");
    let text = format!("rig = \"rig.toml\"\nname = \"{name}\"\nprofile = \"wave.csv\"\n{body}");
    std::fs::write(&source, text).unwrap();
    let experiment: ExperimentFile = crate::config::load_validated(&source).unwrap();
    let planned = PlannedRun {
        run_name: name.into(),
        source,
        experiment,
        repeat: 0,
    };
    let run = resolve(&planned, None).unwrap();
    (dir, run)
}
