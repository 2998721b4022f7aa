//! Interop: our CANopen master over our SLCAN backend against an independent CiA 402 drive —
//! python-can (`interface='slcan'`) + canopen's `LocalNode` in `tests/peers/cia402_peer.py`.
//!
//! Both programs are SLCAN *hosts*, so the test plays the adapter between them: two
//! pseudo-terminal pairs bridged by a relay that answers the adapter commands each host sends
//! when it opens (`C`, `S6`, `O`, `V`, `N`, `F`, `Z0`…: `\r`, or `V1013\r` / `NA123\r` / `F00\r`)
//! and forwards every frame line (`t`/`T`/`r`/`R`) verbatim to the other side, acknowledging it to
//! the sender with `z\r` / `Z\r` as an adapter does. The relay is written here by hand, not with
//! our SLCAN codec.
//!
//! Skips (prints "SKIPPED: python-can/canopen not available" and passes) when python3 or the
//! packages are missing, unless RIG_REQUIRE_PEERS=1. Every wait has a timeout.

use std::io::{BufRead, BufReader, Read, Write};
use std::path::PathBuf;
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

use canopen::cia402::{Cia402State, PowerTarget};
use canopen::codec::{ABORT_NO_OBJECT, AbortCode, NmtCommand, nmt_frame};
use canopen::master::{SDO_MAX_VALUE_LEN, SdoError, SdoRequestId, SdoValue};
use canopen::{
    DriveRole, DriveScaling, Master, MasterConfig, MasterEvent, NodeConfig, NodeId, RadPerS,
    Setpoint,
};
use rig::link::can::{CanBus, CanopenDriver, SlcanBus};
use serialport::{SerialPort, TTYPort};

const NODE: NodeId = NodeId::new_const(5);

mod common;

/// python3 with python-can, canopen and pyserial, or a skip message (a panic with
/// RIG_REQUIRE_PEERS=1).
fn peers_available() -> bool {
    common::require_peer("can, canopen, serial", "python-can/canopen")
}

/// One direction of the relay: lines from `from` are answered (commands) or forwarded to `to`
/// and acknowledged (frames).
fn relay(mut from: TTYPort, mut to: TTYPort, stop: Arc<AtomicBool>) {
    let mut ack = from.try_clone_native().expect("clone pty");
    from.set_timeout(Duration::from_millis(20)).unwrap();
    let mut line = Vec::new();
    let mut buf = [0u8; 256];
    while !stop.load(Ordering::Relaxed) {
        let n = match from.read(&mut buf) {
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => continue,
            Err(_) => {
                std::thread::sleep(Duration::from_millis(5));
                continue;
            }
        };
        for &b in &buf[..n] {
            if b != b'\r' {
                line.push(b);
                continue;
            }
            let reply: &[u8] = match line.first() {
                Some(b't' | b'r') => {
                    line.push(b'\r');
                    let _ = to.write_all(&line);
                    b"z\r"
                }
                Some(b'T' | b'R') => {
                    line.push(b'\r');
                    let _ = to.write_all(&line);
                    b"Z\r"
                }
                Some(b'V') if line.len() == 1 => b"V1013\r",
                Some(b'N') if line.len() == 1 => b"NA123\r",
                Some(b'F') if line.len() == 1 => b"F00\r",
                _ => b"\r",
            };
            let _ = ack.write_all(reply);
            line.clear();
        }
    }
}

struct Peer {
    child: Child,
    stdin: ChildStdin,
    lines: Receiver<String>,
    report: PathBuf,
}

impl Peer {
    fn spawn(pty: &str, supported: u32, report: PathBuf) -> Peer {
        let script = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/peers/cia402_peer.py");
        let mut child = Command::new("python3")
            .arg(script)
            .args(["--channel", pty, "--node", &NODE.to_string()])
            .args(["--supported", &format!("0x{supported:X}")])
            .arg("--report")
            .arg(&report)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .expect("python3 runs");
        let stdin = child.stdin.take().unwrap();
        let stdout = child.stdout.take().unwrap();
        let (tx, lines) = channel();
        std::thread::spawn(move || {
            for l in BufReader::new(stdout).lines().map_while(Result::ok) {
                let _ = tx.send(l);
            }
        });
        Peer {
            child,
            stdin,
            lines,
            report,
        }
    }

    fn expect_line(&self, want: &str, timeout: Duration) {
        let end = Instant::now() + timeout;
        while let Some(left) = end.checked_duration_since(Instant::now()) {
            match self.lines.recv_timeout(left) {
                Ok(l) if l.trim() == want => return,
                Ok(_) => {}
                Err(_) => break,
            }
        }
        panic!("peer did not print {want:?} within {timeout:?}");
    }

    fn command(&mut self, cmd: &str) {
        writeln!(self.stdin, "{cmd}").unwrap();
        self.stdin.flush().unwrap();
        self.expect_line(&format!("OK {cmd}"), Duration::from_secs(5));
    }

    fn quit(mut self) -> serde_json::Value {
        let _ = writeln!(self.stdin, "quit");
        let _ = self.stdin.flush();
        let end = Instant::now() + Duration::from_secs(10);
        while self.child.try_wait().unwrap().is_none() {
            assert!(Instant::now() < end, "peer did not exit");
            std::thread::sleep(Duration::from_millis(20));
        }
        let text = std::fs::read_to_string(&self.report).expect("peer report");
        serde_json::from_str(&text).expect("peer report is JSON")
    }
}

impl Drop for Peer {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The two pty pairs and the relay; returns our host end, the peer's pty path and the stop flag.
fn bridge() -> (TTYPort, String, Arc<AtomicBool>, TTYPort) {
    let (ours_adapter, ours_host) = TTYPort::pair().expect("pty pair");
    let (peer_adapter, peer_host) = TTYPort::pair().expect("pty pair");
    let path = peer_host.name().expect("pty name");
    let stop = Arc::new(AtomicBool::new(false));
    let (a2, b2) = (
        ours_adapter.try_clone_native().unwrap(),
        peer_adapter.try_clone_native().unwrap(),
    );
    let s = stop.clone();
    std::thread::spawn(move || relay(ours_adapter, b2, s));
    let s = stop.clone();
    std::thread::spawn(move || relay(peer_adapter, a2, s));
    (ours_host, path, stop, peer_host)
}

fn master(role: DriveRole) -> Master {
    Master::new(MasterConfig {
        nodes: vec![NodeConfig {
            node_id: NODE,
            role,
            scaling: DriveScaling::smartmotor_spool(),
            producer_heartbeat_ms: 50,
            heartbeat_timeout_s: 1.0,
        }],
        sdo_timeout_s: 1.0,
        sync_period_s: 0.02,
        malformed_limit: 100,
    })
    .unwrap()
}

fn sdo_result(events: &[MasterEvent], id: SdoRequestId) -> Option<Result<u32, SdoError>> {
    events.iter().find_map(|e| match e {
        MasterEvent::SdoDone { id: i, result, .. } if *i == id => Some(result.map(|v| v.as_u32())),
        _ => None,
    })
}

fn state_is(to: Cia402State) -> impl FnMut(&MasterEvent) -> bool {
    move |e| matches!(e, MasterEvent::StateChanged { to: t, .. } if *t == to)
}

#[test]
fn master_drives_python_canopen_peer() {
    if !peers_available() {
        return;
    }
    let t0 = Instant::now();
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("interop_canopen");
    std::fs::create_dir_all(&dir).unwrap();
    let (host, path, stop, _peer_host) = bridge();
    let mut peer = Peer::spawn(&path, 0x0D, dir.join("report.json"));
    peer.expect_line("READY", Duration::from_secs(15));

    let bus = SlcanBus::from_port(Box::new(host), 500_000).unwrap();
    let mut drv = CanopenDriver::new(bus, master(DriveRole::SpoolVelocity));
    drv.start().unwrap();
    let (ev, ok) = drv
        .run_until(Duration::from_secs(10), |e| {
            matches!(
                e,
                MasterEvent::Started { .. } | MasterEvent::StartupFailed { .. }
            )
        })
        .unwrap();
    assert!(
        ok && ev.contains(&MasterEvent::Started { node: NODE }),
        "start-up: {ev:?}"
    );

    // Power up and command 1 rev/s (65536 SmartMotor velocity units).
    drv.master().set_power_target(NODE, PowerTarget::Enabled);
    drv.master()
        .set_setpoint(NODE, Setpoint::Velocity(RadPerS(std::f64::consts::TAU)))
        .unwrap();
    let (ev, ok) = drv
        .run_until(
            Duration::from_secs(5),
            state_is(Cia402State::OperationEnabled),
        )
        .unwrap();
    assert!(ok, "never reached operation enabled: {ev:?}");
    drv.run_for(Duration::from_millis(200)).unwrap();
    let fb = drv.master().feedback(NODE).unwrap();
    assert_eq!(
        (
            fb.position_counts,
            fb.velocity_units,
            fb.torque_per_mille,
            fb.current_per_mille
        ),
        (1234, -50, 10, 20),
        "TPDO feedback"
    );

    // Expedited SDO: write, read, and a missing object.
    let w = drv
        .master()
        .sdo_write(NODE, 0x6071, 0, &123i16.to_le_bytes())
        .unwrap();
    let r = drv.master().sdo_read(NODE, 0x1000, 0).unwrap();
    let missing = drv.master().sdo_read(NODE, 0x2345, 0).unwrap();
    let mut seen = Vec::new();
    let (ev, ok) = drv
        .run_until(Duration::from_secs(5), |e| {
            if let MasterEvent::SdoDone { id, .. } = e {
                seen.push(*id);
            }
            seen.contains(&missing)
        })
        .unwrap();
    assert!(ok, "SDOs did not finish: {ev:?}");
    assert_eq!(sdo_result(&ev, w), Some(Ok(0)));
    assert_eq!(sdo_result(&ev, r), Some(Ok(0x0002_0192)));
    assert_eq!(
        sdo_result(&ev, missing),
        Some(Err(SdoError::Aborted(ABORT_NO_OBJECT)))
    );

    // A fault: EMCY seen, fault reset by the master, enabled again.
    peer.command("fault");
    let (ev, ok) = drv
        .run_until(Duration::from_secs(5), state_is(Cia402State::Fault))
        .unwrap();
    assert!(ok, "fault not seen: {ev:?}");
    let (ev2, ok) = drv
        .run_until(
            Duration::from_secs(5),
            state_is(Cia402State::OperationEnabled),
        )
        .unwrap();
    assert!(ok, "not re-enabled after fault: {ev2:?}");
    let emcy = ev.iter().chain(&ev2).any(
        |e| matches!(e, MasterEvent::Emergency { node: NODE, emcy } if emcy.error_code == 0x2310),
    );
    assert!(emcy, "EMCY 0x2310 not received: {ev:?}");
    assert!(!drv.master().is_lost(NODE));

    // Heartbeat loss.
    peer.command("stop_heartbeat");
    let (ev, ok) = drv
        .run_until(Duration::from_secs(5), |e| {
            matches!(e, MasterEvent::DriveLost { .. })
        })
        .unwrap();
    assert!(ok, "heartbeat loss not detected: {ev:?}");

    let report = peer.quit();
    stop.store(true, Ordering::Relaxed);
    println!("peer report: {report}");
    let cmds: Vec<u64> = report["nmt_commands"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    assert!(
        cmds.contains(&0x80) && cmds.contains(&0x01),
        "NMT commands {cmds:?}"
    );
    assert_eq!(report["final_nmt_state"], "OPERATIONAL");
    let states: Vec<&str> = report["cia402_states"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(
        states,
        [
            "switch_on_disabled",
            "ready_to_switch_on",
            "switched_on",
            "operation_enabled",
            "fault",
            "switch_on_disabled",
            "ready_to_switch_on",
            "switched_on",
            "operation_enabled"
        ]
    );
    let finals = &report["final_sdo_values"];
    assert_eq!(finals["0x1017"], 50);
    assert_eq!(finals["0x6060"], 3);
    assert_eq!(finals["0x6071"], 123);
    assert_eq!(finals["0x60FF"], 65536);
    let pv = report["rpdo_values"]["0x60FF"].as_array().unwrap();
    assert!(pv.iter().any(|v| v == 65536), "RPDO target velocity {pv:?}");
    let writes = report["sdo_writes"].as_array().unwrap();
    let wrote = |i: u64, s: u64, v: u64| writes.iter().any(|w| w[0] == i && w[1] == s && w[2] == v);
    assert!(wrote(0x1600, 2, 0x60FF_0020), "RPDO1 mapping");
    assert!(wrote(0x1A00, 1, 0x6041_0010), "TPDO1 mapping");
    assert!(wrote(0x1400, 1, 0x205), "RPDO1 enabled");
    assert!(report["tpdos_sent"].as_u64().unwrap() > 10);
    assert!(report["errors"].as_array().unwrap().is_empty());
    assert!(t0.elapsed() < Duration::from_secs(60));
}

/// Runs until every request in `ids` is done; returns their results in order.
fn sdo_results(
    drv: &mut CanopenDriver<SlcanBus>,
    ids: &[SdoRequestId],
) -> Vec<Result<SdoValue, SdoError>> {
    let mut done = Vec::new();
    let (ev, ok) = drv
        .run_until(Duration::from_secs(10), |e| {
            if let MasterEvent::SdoDone { id, .. } = e {
                done.push(*id);
            }
            ids.iter().all(|i| done.contains(i))
        })
        .unwrap();
    assert!(ok, "SDOs did not finish: {ev:?}");
    ids.iter()
        .map(|id| {
            ev.iter()
                .find_map(|e| match e {
                    MasterEvent::SdoDone { id: i, result, .. } if i == id => Some(*result),
                    _ => None,
                })
                .unwrap()
        })
        .collect()
}

#[test]
fn segmented_sdo_and_reboot_against_peer() {
    if !peers_available() {
        return;
    }
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("interop_canopen_segmented");
    std::fs::create_dir_all(&dir).unwrap();
    let (host, path, stop, _peer_host) = bridge();
    let peer = Peer::spawn(&path, 0x0D, dir.join("report.json"));
    peer.expect_line("READY", Duration::from_secs(15));
    let bus = SlcanBus::from_port(Box::new(host), 500_000).unwrap();
    let mut drv = CanopenDriver::new(bus, master(DriveRole::SpoolVelocity));
    drv.start().unwrap();
    let (ev, ok) = drv
        .run_until(Duration::from_secs(10), |e| {
            matches!(
                e,
                MasterEvent::Started { .. } | MasterEvent::StartupFailed { .. }
            )
        })
        .unwrap();
    assert!(
        ok && ev.contains(&MasterEvent::Started { node: NODE }),
        "{ev:?}"
    );

    // Segmented upload (39 bytes: 6 segments), a 5-byte one (1 segment), a DOMAIN written
    // segmented (43 bytes: 7 segments) and read back, an empty DOMAIN before it.
    let blob: Vec<u8> = (0u8..43).map(|i| i.wrapping_mul(37) ^ 0x5A).collect();
    let m = drv.master();
    let ids = [
        m.sdo_read(NODE, 0x1008, 0).unwrap(),
        m.sdo_read(NODE, 0x1009, 0).unwrap(),
        m.sdo_read(NODE, 0x2100, 0).unwrap(),
        m.sdo_write(NODE, 0x2100, 0, &blob).unwrap(),
        m.sdo_read(NODE, 0x2100, 0).unwrap(),
        m.sdo_write(NODE, 0x1008, 0, b"renamed drive").unwrap(),
        m.sdo_read(NODE, 0x1018, 2).unwrap(),
    ];
    assert!(
        m.sdo_write(NODE, 0x2100, 0, &[0; SDO_MAX_VALUE_LEN + 1])
            .is_none()
    );
    let r = sdo_results(&mut drv, &ids);
    assert_eq!(
        r[0].unwrap().to_text(),
        "SM23165MT CiA 402 peer (python-canopen)"
    );
    assert_eq!(r[1].unwrap().as_bytes(), b"rev B");
    assert_eq!(
        r[2],
        Err(SdoError::Aborted(AbortCode(0x0800_0024))),
        "no data"
    );
    assert_eq!(r[3].map(|v| v.len()), Ok(0));
    assert_eq!(r[4].unwrap().as_bytes(), &blob[..]);
    assert_eq!(
        r[5],
        Err(SdoError::Aborted(AbortCode(0x0601_0002))),
        "read-only, aborted at the last segment"
    );
    assert_eq!(r[6].unwrap().as_u32(), 0x0002_3165);
    assert_eq!(drv.master().stats().malformed, 0);

    // Reboot: NMT reset node → boot-up → DriveRebooted, and the node counts as lost.
    assert!(!drv.master().is_lost(NODE));
    drv.bus()
        .send(&nmt_frame(NmtCommand::ResetNode, Some(NODE)))
        .unwrap();
    let (ev, ok) = drv
        .run_until(Duration::from_secs(5), |e| {
            matches!(e, MasterEvent::DriveRebooted { .. })
        })
        .unwrap();
    assert!(ok, "reboot not detected: {ev:?}");
    assert!(ev.contains(&MasterEvent::DriveRebooted { node: NODE }));
    assert!(drv.master().is_lost(NODE));

    let report = peer.quit();
    stop.store(true, Ordering::Relaxed);
    println!("peer report: {report}");
    let hex: String = blob.iter().map(|b| format!("{b:02x}")).collect();
    let domain = report["domain_writes"].as_array().unwrap();
    assert_eq!(domain.len(), 1, "{domain:?}");
    assert_eq!(domain[0][0], 0x2100);
    assert_eq!(domain[0][2], hex.as_str());
    assert_eq!(report["reboots"], serde_json::json!([0x81]));
    assert_eq!(report["final_nmt_state"], "PRE-OPERATIONAL");
    assert!(report["errors"].as_array().unwrap().is_empty());
}

#[test]
fn master_refuses_a_mode_the_peer_does_not_support() {
    if !peers_available() {
        return;
    }
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("interop_canopen_mode");
    std::fs::create_dir_all(&dir).unwrap();
    let (host, path, stop, _peer_host) = bridge();
    // Profile position and profile velocity only: no torque mode.
    let peer = Peer::spawn(&path, 0x05, dir.join("report.json"));
    peer.expect_line("READY", Duration::from_secs(15));
    let bus = SlcanBus::from_port(Box::new(host), 500_000).unwrap();
    let mut drv = CanopenDriver::new(bus, master(DriveRole::SpoolTorque));
    drv.start().unwrap();
    let (ev, ok) = drv
        .run_until(Duration::from_secs(10), |e| {
            matches!(e, MasterEvent::StartupFailed { .. })
        })
        .unwrap();
    assert!(ok, "{ev:?}");
    let report = peer.quit();
    stop.store(true, Ordering::Relaxed);
    assert_eq!(
        report["final_sdo_values"]["0x6060"], 0,
        "mode never written"
    );
    assert_eq!(report["final_nmt_state"], "PRE-OPERATIONAL");
}

fn rig_cmd(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_rig"))
        .args(args)
        .output()
        .expect("rig runs")
}

#[test]
fn rig_link_can_scan_and_status_against_peer() {
    if !peers_available() {
        return;
    }
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("interop_canopen_cli");
    std::fs::create_dir_all(&dir).unwrap();
    let (host, path, stop, _peer_host) = bridge();
    let host_path = host.name().expect("pty name");
    let peer = Peer::spawn(&path, 0x0D, dir.join("report.json"));
    peer.expect_line("READY", Duration::from_secs(15));

    let out = rig_cmd(&[
        "link",
        "can",
        "--slcan",
        &host_path,
        "--listen-ms",
        "800",
        "scan",
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "scan: {text} {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("node   5  device_type=0x00020192"), "{text}");
    assert_eq!(text.lines().count(), 1, "{text}");

    let out = rig_cmd(&["link", "can", "--slcan", &host_path, "status", "5"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "status: {text} {}",
        String::from_utf8_lossy(&out.stderr)
    );
    println!("{text}");
    assert!(text.contains("0x0240 switch_on_disabled"), "{text}");
    assert!(
        text.contains("mode display 0x6061    0 (no mode)"),
        "{text}"
    );
    assert!(
        text.contains("0x0000000D (profile position, profile velocity, profile torque)"),
        "{text}"
    );
    assert!(text.contains("heartbeat time 0x1017  0 ms"), "{text}");
    // Strings over 4 bytes come segmented; the missing identity sub-index shows its abort.
    assert!(
        text.contains(r#"device name 0x1008     "SM23165MT CiA 402 peer (python-canopen)""#),
        "{text}"
    );
    assert!(text.contains(r#"hw version 0x1009      "rev B""#), "{text}");
    assert!(
        text.contains(r#"sw version 0x100A      "cia402_peer.py / canopen 2.4.1""#),
        "{text}"
    );
    assert!(text.contains("vendor 0x1018:01       0x000002A5"), "{text}");
    assert!(text.contains("revision 0x1018:03     0x00010002"), "{text}");
    assert!(
        text.contains("serial 0x1018:04       aborted with 0x06090011 (sub-index does not exist)"),
        "{text}"
    );

    let out = rig_cmd(&[
        "link",
        "can",
        "--slcan",
        &host_path,
        "--timeout-ms",
        "100",
        "status",
        "9",
    ]);
    assert_eq!(out.status.code(), Some(1), "absent node");
    drop(peer.quit());
    stop.store(true, Ordering::Relaxed);
}

#[test]
fn rig_link_can_bad_arguments() {
    let out = rig_cmd(&["link", "can", "--slcan", "/dev/null", "status", "0"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("node id 0"));
    let out = rig_cmd(&[
        "link",
        "can",
        "--slcan",
        "/dev/null",
        "--bitrate",
        "33000",
        "scan",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let out = rig_cmd(&["link", "can", "--socketcan", "nosuchcan0", "scan"]);
    assert_eq!(out.status.code(), Some(5));
    assert!(String::from_utf8_lossy(&out.stderr).contains("nosuchcan0"));
    let out = rig_cmd(&["link", "can", "scan"]);
    assert_eq!(
        out.status.code(),
        Some(2),
        "one of --slcan/--socketcan is required"
    );
}

/// The blocking diagnostic helpers over an in-memory bus against a scripted server thread that
/// answers byte by byte: a 3-segment upload, a 2-segment download, and a silent server (abort
/// 0x05040000 sent on the timeout).
#[test]
fn blocking_sdo_helpers_segmented_over_memory_bus() {
    use rig::link::can::MemoryBus;
    use rig::link::can::driver::{sdo_read_blocking, sdo_write_blocking};
    let (mut ours, mut server) = MemoryBus::pair();
    let script: Vec<([u8; 8], Option<[u8; 8]>)> = vec![
        // Upload of 0x1008: 17 bytes in segments of 7, 7, 3.
        (
            [0x40, 0x08, 0x10, 0, 0, 0, 0, 0],
            Some([0x41, 0x08, 0x10, 0, 17, 0, 0, 0]),
        ),
        ([0x60, 0, 0, 0, 0, 0, 0, 0], Some(*b"\x00SM23165")),
        ([0x70, 0, 0, 0, 0, 0, 0, 0], Some(*b"\x10MT CANo")),
        ([0x60, 0, 0, 0, 0, 0, 0, 0], Some(*b"\x09pen\0\0\0\0")),
        // Download of 10 bytes to 0x2100.
        (
            [0x21, 0x00, 0x21, 0, 10, 0, 0, 0],
            Some([0x60, 0x00, 0x21, 0, 0, 0, 0, 0]),
        ),
        (*b"\x000123456", Some([0x20, 0, 0, 0, 0, 0, 0, 0])),
        (*b"\x19789\0\0\0\0", Some([0x30, 0, 0, 0, 0, 0, 0, 0])),
        // A read nobody answers, then the client's timeout abort.
        ([0x40, 0x09, 0x10, 0, 0, 0, 0, 0], None),
        ([0x80, 0x09, 0x10, 0, 0x00, 0x00, 0x04, 0x05], None),
    ];
    let peer = std::thread::spawn(move || {
        for (expect, answer) in script {
            let f = server
                .receive(Duration::from_secs(5))
                .unwrap()
                .expect("a request");
            assert_eq!(f.cob_id(), Some(0x605));
            assert_eq!(f.data(), &expect);
            // Unrelated traffic in between is skipped by the helper.
            server
                .send(&nmt_frame(NmtCommand::Start, Some(NodeId::new_const(9))))
                .unwrap();
            if let Some(a) = answer {
                server
                    .send(&rig::link::can::CanFrame::standard(0x585, &a))
                    .unwrap();
            }
        }
    });
    let t = Duration::from_millis(500);
    let name = sdo_read_blocking(&mut ours, NODE, 0x1008, 0, t)
        .unwrap()
        .unwrap();
    assert_eq!(name.to_text(), "SM23165MT CANopen");
    let w = sdo_write_blocking(&mut ours, NODE, 0x2100, 0, b"0123456789", t).unwrap();
    assert_eq!(w.map(|v| v.len()), Ok(0));
    let r = sdo_read_blocking(&mut ours, NODE, 0x1009, 0, Duration::from_millis(50)).unwrap();
    assert_eq!(r, Err(SdoError::Timeout));
    peer.join().unwrap();
}
