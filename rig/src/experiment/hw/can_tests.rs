//! The hardware backend's CAN actuators against four `SimDrive`s (spool node 1, sliders 2–4 on
//! rails 1–3) served on a `MemoryBus` by a test thread.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use canopen::codec::{self, CobKind};
use canopen::sim::SimDrive;
use canopen::{CanFrame, Cia402State, NodeId};

use super::can::{AnyBus, CanActuators, CanPlan, TickStamp};
use super::*;
use crate::experiment::seams::SpoolCommand;
use crate::experiment::spec::{ControllerKind, SafetyConfig};
use crate::experiment::supervisor::{SafetyInputs, StopReason, Supervisor};
use crate::link::can::config::CanConfig;
use crate::link::can::{CanBus, MemoryBus};

/// 0x6502 of every simulated drive: profile velocity, profile torque, cyclic sync position.
const SUPPORTED: u32 = (1 << 2) | (1 << 3) | (1 << 7);

const CAN_TOML: &str = r#"
[can]
slcan = "/dev/null"
startup_timeout_ms = 2000
[[can.node]]
node_id = 1
role = "spool"
volts_per_rad_s = 2.0
drum_radius_m = 0.1
length_offset_m = 5.0
heartbeat_ms = 20
heartbeat_timeout_ms = 100
[[can.node]]
node_id = 2
role = "slider"
rail = 1
counts_per_unit = 100000.0
velocity_units_per_unit_s = 100000.0
heartbeat_ms = 20
heartbeat_timeout_ms = 100
[[can.node]]
node_id = 3
role = "slider"
rail = 2
counts_per_unit = 100000.0
velocity_units_per_unit_s = 100000.0
heartbeat_ms = 20
heartbeat_timeout_ms = 100
[[can.node]]
node_id = 4
role = "slider"
rail = 3
counts_per_unit = 100000.0
velocity_units_per_unit_s = 100000.0
heartbeat_ms = 20
heartbeat_timeout_ms = 100
"#;

#[derive(serde::Deserialize)]
struct File {
    can: CanConfig,
}

fn can_config(text: &str) -> CanConfig {
    let f: File = crate::config::parse_toml(text, Path::new("devices.toml")).expect("toml");
    crate::config::Validate::validate(&f.can).expect("valid");
    f.can
}

fn plan(controller: ControllerKind) -> CanPlan {
    CanPlan::new(&can_config(CAN_TOML), controller, 0.01).expect("plan")
}

/// Simulated drives on the far end of a memory bus, stepped by a thread.
struct Drives {
    drives: Arc<Mutex<Vec<SimDrive>>>,
    /// Every frame the drives received, in order.
    heard: Arc<Mutex<Vec<CanFrame>>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Drives {
    fn serve(drives: Vec<SimDrive>) -> (AnyBus, Drives) {
        let (master_end, mut drive_end) = MemoryBus::pair();
        let drives = Arc::new(Mutex::new(drives));
        let heard = Arc::new(Mutex::new(Vec::new()));
        let stop = Arc::new(AtomicBool::new(false));
        let (d, h, s) = (drives.clone(), heard.clone(), stop.clone());
        let thread = std::thread::spawn(move || {
            let epoch = Instant::now();
            let mut out = Vec::new();
            while !s.load(Ordering::Relaxed) {
                let got = drive_end.receive(Duration::from_millis(1));
                let mut drives = d.lock().unwrap();
                match got {
                    Ok(Some(f)) => {
                        h.lock().unwrap().push(f);
                        for dr in drives.iter_mut() {
                            dr.handle(&f, &mut out);
                        }
                    }
                    Ok(None) => {}
                    Err(_) => break,
                }
                let now = epoch.elapsed().as_secs_f64();
                for dr in drives.iter_mut() {
                    dr.tick(now, &mut out);
                }
                drop(drives);
                for f in out.drain(..) {
                    let _ = drive_end.send(&f);
                }
            }
        });
        let me = Drives {
            drives,
            heard,
            stop,
            thread: Some(thread),
        };
        (AnyBus::Memory(master_end), me)
    }

    fn four() -> (AnyBus, Drives) {
        Drives::serve(
            (1..=4)
                .map(|id| SimDrive::new(NodeId::new(id).unwrap(), SUPPORTED))
                .collect(),
        )
    }

    fn with<R>(&self, node: u8, f: impl FnOnce(&mut SimDrive) -> R) -> R {
        let mut d = self.drives.lock().unwrap();
        f(d.iter_mut().find(|d| d.id.get() == node).expect("node"))
    }

    fn od(&self, node: u8, index: u16) -> u32 {
        self.with(node, |d| d.od.get(&(index, 0)).copied().unwrap_or(0))
    }
}

impl Drop for Drives {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

type Notes = Vec<(NoteKind, String)>;

fn start(bus: AnyBus, plan: &CanPlan) -> (Result<CanActuators<AnyBus>, String>, Notes) {
    let mut notes = Vec::new();
    let r = CanActuators::start(bus, plan, &mut |k, t| notes.push((k, t.to_owned())));
    (r.map_err(|e| e.to_string()), notes)
}

/// Ticks every 10 ms until `done` or 100 ticks; returns the last readings.
fn tick_until(
    can: &mut CanActuators<AnyBus>,
    command: &Actuation,
    notes: &mut Notes,
    mut done: impl FnMut(&Readings, &Notes) -> bool,
) -> Readings {
    let clock = MonotonicClock::new();
    let mut out = Readings::default();
    for _ in 0..100 {
        let stamp = TickStamp {
            newest_datagram_ns: Some(clock.now()),
            clock: &clock,
        };
        can.tick(command, stamp, &mut out, &mut |k, t| {
            notes.push((k, t.to_owned()))
        });
        if done(&out, notes) {
            return out;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    panic!("condition not reached; notes {notes:?}, readings {out:?}");
}

#[test]
fn start_up_enables_all_four_drives_in_their_modes() {
    let (bus, drives) = Drives::four();
    let (can, notes) = start(bus, &plan(ControllerKind::Catenary));
    let can = can.expect("start-up");
    use Cia402State as S;
    for node in 1..=4 {
        drives.with(node, |d| {
            assert_eq!(d.state, S::OperationEnabled, "node {node}");
            assert_eq!(
                d.states_seen,
                [
                    S::SwitchOnDisabled,
                    S::ReadyToSwitchOn,
                    S::SwitchedOn,
                    S::OperationEnabled
                ]
            );
        });
        assert_eq!(drives.od(node, 0x1017), 20, "heartbeat written");
    }
    // Catenary → profile velocity (3) on the spool; cyclic sync position (8) on the sliders.
    assert_eq!(drives.od(1, 0x6060), 3);
    assert_eq!(drives.od(2, 0x6060), 8);
    assert!(
        notes.iter().any(|(_, t)| t.contains("SYNC once per")),
        "{notes:?}"
    );
    drop(can);
    // The end of the run: every drive disabled (controlword 0x0000), the spool at zero.
    for node in 1..=4 {
        assert_eq!(drives.with(node, |d| d.state), S::SwitchOnDisabled);
    }
    assert_eq!(drives.od(1, 0x60FF), 0);
}

#[test]
fn setpoints_reach_the_drives_in_counts_and_velocity_units() {
    let (bus, drives) = Drives::four();
    let (can, mut notes) = start(bus, &plan(ControllerKind::Catenary));
    let mut can = can.expect("start-up");
    let command = Actuation {
        slider_setpoints_m: [0.5, 0.25, -0.125],
        spool: SpoolCommand::Voltage { volts: 4.0 },
    };
    tick_until(&mut can, &command, &mut notes, |_, _| {
        drives.od(4, 0x607A) as i32 == -12_500
    });
    // 100 000 counts per metre.
    assert_eq!(drives.od(2, 0x607A) as i32, 50_000);
    assert_eq!(drives.od(3, 0x607A) as i32, 25_000);
    // 4 V / 2 V per rad/s = 2 rad/s; SmartMotor units 65536 per rev/s: 2 · 65536 / 2π =
    // 20860.76 → 20861.
    assert_eq!(drives.od(1, 0x60FF) as i32, 20_861);
    // The spool's RPDO1 on the wire: 0x201, controlword 0x000F, then the i32 target.
    let heard = drives.heard.lock().unwrap().clone();
    let want = CanFrame::standard(0x201, &[0x0F, 0x00, 0x7D, 0x51, 0x00, 0x00]);
    assert!(heard.contains(&want), "no {want:?} among the frames sent");
    // Every RPDO set is followed by one SYNC.
    let last_sync = heard
        .iter()
        .rposition(|f| codec::classify(f) == CobKind::Sync)
        .expect("a SYNC");
    assert!(
        heard[..last_sync]
            .iter()
            .rev()
            .take(4)
            .all(|f| matches!(codec::classify(f), CobKind::Rpdo(1, _)))
    );
    assert!(can.latency().count() > 0, "latency recorded per spool RPDO");
}

#[test]
fn the_taut_controller_commands_torque_in_per_mille() {
    let (bus, drives) = Drives::four();
    let (can, mut notes) = start(bus, &plan(ControllerKind::Taut));
    let mut can = can.expect("start-up");
    assert_eq!(drives.od(1, 0x6060), 4, "profile torque");
    let command = Actuation {
        slider_setpoints_m: [0.0; 3],
        spool: SpoolCommand::Torque {
            newton_metres: 0.635,
        },
    };
    // Rated torque 1.27 N·m: 0.635 N·m = 500 ‰.
    tick_until(&mut can, &command, &mut notes, |_, _| {
        drives.od(1, 0x6071) == 500
    });
    // A voltage demand (the stop's hold) keeps the last torque, with one note.
    let hold = Actuation {
        spool: SpoolCommand::Voltage { volts: 3.0 },
        ..command
    };
    tick_until(&mut can, &hold, &mut notes, |_, n| {
        n.iter().any(|(_, t)| t.contains("last torque is kept"))
    });
    std::thread::sleep(Duration::from_millis(30));
    assert_eq!(drives.od(1, 0x6071), 500);
}

#[test]
fn feedback_maps_to_length_speed_current_and_sliders() {
    let (bus, drives) = Drives::four();
    let (can, mut notes) = start(bus, &plan(ControllerKind::Catenary));
    let mut can = can.expect("start-up");
    drives.with(1, |d| {
        d.od.insert((0x6064, 0), 8000); // one revolution = 2π rad
        d.od.insert((0x606C, 0), 65_536); // 1 rev/s = 2π rad/s
        d.od.insert((0x6078, 0), 250); // 250 ‰ of 8 A
    });
    drives.with(3, |d| {
        d.od.insert((0x6064, 0), 123_456);
    });
    let tau = std::f64::consts::TAU;
    let out = tick_until(&mut can, &Actuation::default(), &mut notes, |r, _| {
        (r.sliders_m[1] - 1.23456).abs() < 1e-12 && (r.reel.motor_current_a - 2.0).abs() < 1e-12
    });
    assert!(
        (out.reel.length_m - (5.0 + 0.1 * tau)).abs() < 1e-12,
        "{out:?}"
    );
    assert!((out.reel.spool_speed_mps - 0.1 * tau).abs() < 1e-12);
    assert!(
        out.reel.departure_angle_rad.is_none(),
        "no wire: not measured"
    );
    assert!(!out.reel.drive_fault);
    assert!(
        (out.sliders_m[0] - 0.01234).abs() < 1e-12,
        "SimDrive's 1234 counts"
    );
}

#[test]
fn heartbeat_silence_faults_the_run_and_the_others_keep_obeying() {
    let (bus, drives) = Drives::four();
    let (can, mut notes) = start(bus, &plan(ControllerKind::Catenary));
    let mut can = can.expect("start-up");
    drives.with(3, |d| d.heartbeats = false);
    let command = Actuation {
        slider_setpoints_m: [0.1, 0.2, 0.3],
        spool: SpoolCommand::Voltage { volts: 0.0 },
    };
    let out = tick_until(&mut can, &command, &mut notes, |r, _| r.reel.drive_fault);
    let fault: Vec<_> = notes
        .iter()
        .filter(|(k, _)| *k == NoteKind::Fault)
        .collect();
    assert_eq!(fault.len(), 1, "{notes:?}");
    let text = &fault[0].1;
    assert!(
        text.contains("node 3 (slider (rail 2))") && text.contains("heartbeat"),
        "{text}"
    );
    // The supervisor turns the flag into a controlled stop.
    let mut supervisor = Supervisor::new(&SafetyConfig::default());
    let verdict = supervisor.check(&SafetyInputs {
        tension_n: None,
        length_m: 5.0,
        spool_speed_mps: 0.0,
        relative_position_age_s: None,
        drive_fault: out.reel.drive_fault,
    });
    assert_eq!(verdict.stop, Some(StopReason::DriveFault));
    // The live drives still follow the stop's setpoints.
    let stop = Actuation {
        slider_setpoints_m: [0.05, 0.2, 0.3],
        ..command
    };
    tick_until(&mut can, &stop, &mut notes, |_, _| {
        drives.od(2, 0x607A) as i32 == 5_000
    });
    assert!(can.faulted());
}

#[test]
fn a_faulted_drive_is_reported_and_not_reset() {
    let (bus, drives) = Drives::four();
    let (can, mut notes) = start(bus, &plan(ControllerKind::Catenary));
    let mut can = can.expect("start-up");
    drives.with(1, |d| d.state = Cia402State::Fault);
    tick_until(&mut can, &Actuation::default(), &mut notes, |r, _| {
        r.reel.drive_fault
    });
    assert!(
        notes
            .iter()
            .any(|(k, t)| *k == NoteKind::Fault && t.contains("node 1 (spool)"))
    );
    for _ in 0..5 {
        tick_until(&mut can, &Actuation::default(), &mut notes, |_, _| true);
        std::thread::sleep(Duration::from_millis(10));
    }
    assert_eq!(
        drives.with(1, |d| d.state),
        Cia402State::Fault,
        "no fault reset"
    );
}

#[test]
fn a_drive_that_cannot_start_is_a_clear_error() {
    // Node 1 lacks 0x1017: the drive aborts the heartbeat write.
    let mut four: Vec<SimDrive> = (1..=4)
        .map(|id| SimDrive::new(NodeId::new(id).unwrap(), SUPPORTED))
        .collect();
    four[0].od.remove(&(0x1017, 0));
    let (bus, drives) = Drives::serve(four);
    let (r, _) = start(bus, &plan(ControllerKind::Catenary));
    let e = r.unwrap_err();
    assert!(e.contains("node 1 (spool)") && e.contains("0x1017"), "{e}");
    assert!(e.contains("SDO abort code 0x06020000"), "{e}");
    // Nothing was enabled.
    for node in 1..=4 {
        assert_ne!(
            drives.with(node, |d| d.state),
            Cia402State::OperationEnabled
        );
    }
    drop(drives);

    // Node 4 absent: the start-up times out naming it, its phase and state.
    let three: Vec<SimDrive> = (1..=3)
        .map(|id| SimDrive::new(NodeId::new(id).unwrap(), SUPPORTED))
        .collect();
    let (bus, _drives) = Drives::serve(three);
    let mut p = plan(ControllerKind::Catenary);
    p.startup_timeout = Duration::from_millis(300);
    let (r, _) = start(bus, &p);
    let e = r.unwrap_err();
    assert!(e.contains("node 4 (slider (rail 3))"), "{e}");
    assert!(
        e.contains("startup_timeout_ms = 300") || e.contains("heartbeat"),
        "{e}"
    );
}

#[test]
fn a_start_up_failure_is_typed_and_names_the_node() {
    use super::can::{DriveStartupFault, StartupFailure};
    use canopen::master::StartupError;
    let mut four: Vec<SimDrive> = (1..=4)
        .map(|id| SimDrive::new(NodeId::new(id).unwrap(), SUPPORTED))
        .collect();
    four[2].od.remove(&(0x1017, 0));
    let (bus, _drives) = Drives::serve(four);
    let e = CanActuators::start(bus, &plan(ControllerKind::Catenary), &mut |_, _| {})
        .map(|_| ())
        .unwrap_err();
    let text = e.to_string();
    let StartupFailure::Drive {
        node,
        role,
        fault:
            DriveStartupFault::Startup {
                error: StartupError::Sdo { index, .. },
            },
    } = e
    else {
        panic!("not a drive's SDO failure: {text}");
    };
    assert_eq!(
        (node.get(), role.as_str(), index),
        (3, "slider (rail 2)", 0x1017)
    );
    assert!(
        text.starts_with(
            "CAN start-up failed: node 3 (slider (rail 2)): start-up failed: SDO 0x1017:00"
        ),
        "{text}"
    );
}

#[test]
fn a_drive_without_the_mode_fails_start_up() {
    let mut four: Vec<SimDrive> = (1..=4)
        .map(|id| SimDrive::new(NodeId::new(id).unwrap(), SUPPORTED))
        .collect();
    four[0].od.insert((0x6502, 0), 1 << 7);
    let (bus, _drives) = Drives::serve(four);
    let (r, _) = start(bus, &plan(ControllerKind::Taut));
    let e = r.unwrap_err();
    assert!(
        e.contains("node 1 (spool)") && e.contains("ProfileTorque"),
        "{e}"
    );
}

#[test]
fn pinned_roles_and_missing_rails_name_their_key() {
    let pinned = CAN_TOML.replacen("role = \"spool\"", "role = \"spool_torque\"", 1);
    let e = CanPlan::new(&can_config(&pinned), ControllerKind::Catenary, 0.01).unwrap_err();
    assert_eq!(e.key, "can.node[0].role");
    assert!(e.reason.contains("role = \"spool\""), "{e}");
    let pinned = CAN_TOML.replacen("role = \"spool\"", "role = \"spool_velocity\"", 1);
    let e = CanPlan::new(&can_config(&pinned), ControllerKind::Taut, 0.01).unwrap_err();
    assert_eq!(e.key, "can.node[0].role");
    CanPlan::new(&can_config(&pinned), ControllerKind::Catenary, 0.01).expect("fits");

    let no_rail_3 = &CAN_TOML[..CAN_TOML.rfind("[[can.node]]").unwrap()];
    let e = CanPlan::new(&can_config(no_rail_3), ControllerKind::Catenary, 0.01).unwrap_err();
    assert_eq!(e.key, "can.node");
    assert!(e.reason.contains("rail 3"), "{e}");
}

fn links(can: Option<CanPlan>, devices: DevicesFile, streams: Vec<Stream>) -> HwLinks {
    HwLinks {
        devices,
        devices_path: "devices.toml".into(),
        streams,
        can,
    }
}

#[test]
fn without_can_the_run_starts_with_the_log_only_warning() {
    let mut hw = HwBackend::new(
        links(None, DevicesFile::default(), vec![]),
        ReelReading::default(),
    );
    hw.start().expect("nothing to open");
    let mut notes = Vec::new();
    hw.drain_notes(&mut |k, t| notes.push((k, t.to_owned())));
    assert_eq!(notes, [(NoteKind::Warning, LOG_ONLY_WARNING.to_owned())]);
    assert!(hw.datagram_to_command().is_none());
}

#[test]
fn the_backend_commands_the_drives_and_reports_latency() {
    let (bus, drives) = Drives::four();
    let p = plan(ControllerKind::Catenary);
    let mut hw = HwBackend::new(
        links(Some(p), DevicesFile::default(), vec![]),
        ReelReading::default(),
    )
    .with_bus(bus);
    hw.start().expect("start-up");
    let command = Actuation {
        slider_setpoints_m: [0.3, 0.3, 0.3],
        spool: SpoolCommand::Voltage { volts: 0.0 },
    };
    let mut out = Readings::default();
    for _ in 0..10 {
        hw.read(&mut out).expect("tick");
        hw.actuate(&command).expect("sent");
        std::thread::sleep(Duration::from_millis(10));
    }
    assert_eq!(drives.od(2, 0x607A) as i32, 30_000);
    assert_eq!(hw.commands_logged(), 0, "commanded, not logged");
    // No surrogate stream here: nothing to measure, but the seam answers.
    assert_eq!(hw.datagram_to_command().map(|s| s.count), Some(0));
    drop(hw);
    assert_eq!(drives.with(2, |d| d.state), Cia402State::SwitchOnDisabled);
}

#[test]
fn campaign_runs_bind_the_receiver_ports_in_turn() {
    let port = std::net::UdpSocket::bind("127.0.0.1:0")
        .and_then(|s| s.local_addr())
        .expect("a free port");
    let devices = DevicesFile {
        surrogate: Some(crate::devices::SurrogateLink { listen: port }),
        ..DevicesFile::default()
    };
    let streams = vec![Stream::Surrogate];
    // Both prepared before either starts, as `rig run` does for a campaign.
    let mut first = HwBackend::new(
        links(None, devices.clone(), streams.clone()),
        ReelReading::default(),
    );
    let mut second = HwBackend::new(links(None, devices, streams), ReelReading::default());
    first.start().expect("first run binds");
    let mut out = Readings::default();
    first.read(&mut out).expect("tick");
    drop(first);
    second
        .start()
        .expect("second run binds the same port after the first ended");
}

#[test]
fn a_rebooted_drive_faults_the_run() {
    let (bus, drives) = Drives::four();
    let (can, mut notes) = start(bus, &plan(ControllerKind::Catenary));
    let mut can = can.expect("start-up");
    // A reset drive sends the boot-up heartbeat (NMT state 0x00).
    drives.with(2, |d| d.nmt = canopen::codec::NmtState::BootUp);
    tick_until(&mut can, &Actuation::default(), &mut notes, |r, _| {
        r.reel.drive_fault
    });
    assert!(
        notes
            .iter()
            .any(|(k, t)| *k == NoteKind::Fault && t.contains("node 2 (slider (rail 1))")),
        "{notes:?}"
    );
}
