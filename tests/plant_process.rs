//! `rig plant` end to end: start the process, read the devices file it writes, open its UDP
//! streams and pseudo-terminals, decode with `rig::link`, and check rates (±20 %), plausibility
//! and a clean stop (by duration, and by SIGTERM). Bounded in time; the child is killed if a
//! check fails first.

mod common;

use std::io::{Read, Write};
use std::net::UdpSocket;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::thread;
use std::time::{Duration, Instant};

use rig::devices::DevicesFile;
use rig::link::datagram::SequenceTracker;
use rig::link::mip::{MipDecoder, MipEvent};
use rig::link::natnet;
use rig::link::ubx::{UbxDecoder, UbxEvent};

/// Kills the child if the test ends early.
struct ChildGuard(Option<Child>);

impl Drop for ChildGuard {
    fn drop(&mut self) {
        if let Some(mut c) = self.0.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

impl ChildGuard {
    /// Waits up to `limit` for the child to exit; its exit code.
    fn wait(&mut self, limit: Duration) -> i32 {
        let start = Instant::now();
        let child = self.0.as_mut().unwrap();
        loop {
            if let Some(status) = child.try_wait().unwrap() {
                self.0 = None;
                return status.code().unwrap_or(-1);
            }
            assert!(
                start.elapsed() < limit,
                "rig plant did not stop within {limit:?}"
            );
            thread::sleep(Duration::from_millis(20));
        }
    }
}

fn start_plant(dir: &Path, source: &str, duration_s: &str) -> (ChildGuard, PathBuf) {
    let devices = dir.join("devices.toml");
    let child = Command::new(env!("CARGO_BIN_EXE_rig"))
        .args([
            "plant",
            "--quiet",
            "--source",
            source,
            "--duration",
            duration_s,
            "--devices-out",
        ])
        .arg(&devices)
        .arg("--report")
        .arg(dir.join("report.json"))
        .current_dir(common::repo_root())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("rig plant starts");
    (ChildGuard(Some(child)), devices)
}

fn wait_for_devices(path: &Path) -> DevicesFile {
    let start = Instant::now();
    while !path.exists() {
        assert!(start.elapsed() < Duration::from_secs(10), "no devices file");
        thread::sleep(Duration::from_millis(10));
    }
    DevicesFile::load(path).expect("the devices file loads")
}

/// Receives datagrams on `socket` from `start` until `end` (earlier ones are dropped), returning
/// each payload.
fn collect_udp(socket: UdpSocket, start: Instant, end: Instant) -> Vec<Vec<u8>> {
    socket
        .set_read_timeout(Some(Duration::from_millis(20)))
        .unwrap();
    let mut got = Vec::new();
    let mut buf = vec![0u8; 65_536];
    while Instant::now() < end {
        if let Ok(n) = socket.recv(&mut buf)
            && Instant::now() >= start
        {
            got.push(buf[..n].to_vec());
        }
    }
    got
}

/// Reads a serial port from `start` until `end`, returning the bytes. What was written before
/// `start` (the backlog since the plant started) is read and dropped, so the count covers the
/// window only; the first frame kept may therefore be cut.
fn collect_serial(port: &str, baud: u32, start: Instant, end: Instant) -> Vec<u8> {
    let mut p = serialport::new(port, baud)
        .timeout(Duration::from_millis(20))
        .open()
        .unwrap_or_else(|e| panic!("opening {port}: {e}"));
    let mut bytes = Vec::new();
    let mut buf = [0u8; 4096];
    while Instant::now() < end {
        match p.read(&mut buf) {
            Ok(n) if Instant::now() >= start => bytes.extend_from_slice(&buf[..n]),
            Ok(_) => {}
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
            Err(e) => panic!("reading {port}: {e}"),
        }
    }
    bytes
}

fn assert_rate(what: &str, count: usize, window_s: f64, rate_hz: f64) {
    let measured = count as f64 / window_s;
    assert!(
        (measured - rate_hz).abs() <= 0.2 * rate_hz,
        "{what}: {count} in {window_s} s = {measured:.1} Hz, expected {rate_hz} Hz ± 20 %"
    );
}

#[test]
fn plant_process_speaks_every_wire_at_its_rate() {
    let dir = common::scratch("plant_process_rates");
    let (mut child, devices_path) = start_plant(&dir, "fake", "6");
    let devices = wait_for_devices(&devices_path);
    let surrogate = UdpSocket::bind(devices.surrogate.as_ref().unwrap().listen).unwrap();
    let mocap_link = devices.mocap.clone().unwrap();
    let mocap = UdpSocket::bind(mocap_link.listen).unwrap();
    let dgps = devices.dgps.clone().unwrap();
    let imu2 = devices.imu2.clone().unwrap();

    // A 3 s window, starting 0.3 s after every receiver is ready.
    let window_s = 3.0;
    let start = Instant::now() + Duration::from_millis(300);
    let end = start + Duration::from_secs_f64(window_s);
    let s = thread::spawn(move || collect_udp(surrogate, start, end));
    let m = thread::spawn(move || collect_udp(mocap, start, end));
    let g = thread::spawn(move || collect_serial(&dgps.port, dgps.baud, start, end));
    let i = thread::spawn(move || collect_serial(&imu2.port, imu2.baud, start, end));
    let (s, m, g, i) = (
        s.join().unwrap(),
        m.join().unwrap(),
        g.join().unwrap(),
        i.join().unwrap(),
    );

    // Surrogate datagrams: all intact, no gaps on loopback, plausible values.
    let mut tracker = SequenceTracker::new();
    for d in &s {
        let (sample, _) = tracker.receive(d).expect("an intact datagram");
        assert!(sample.load_n.is_finite() && (0.5..10.0).contains(&sample.load_n));
        assert!(sample.arrival_angle_rad.is_finite());
        assert!((0.0..std::f64::consts::FRAC_PI_2).contains(&sample.arrival_angle_rad));
    }
    assert_eq!(tracker.counters().gaps, 0, "{:?}", tracker.counters());
    assert_rate("surrogate", s.len(), window_s, 100.0);

    // NatNet frames: two rigid bodies, the UAV about 5 m above the reel exit.
    for d in &m {
        let frame = natnet::decode(d).expect("an intact NatNet frame");
        let body = |id| {
            frame
                .rigid_bodies
                .iter()
                .find(|b| b.id == id)
                .expect("the rigid body")
        };
        let (uav, reel) = (body(mocap_link.uav_body_id), body(mocap_link.reel_body_id));
        let dz = uav.position_m[2] - reel.position_m[2];
        assert!(dz.is_finite() && (3.0..7.0).contains(&dz), "Δz {dz}");
        assert!(uav.tracking_valid && reel.tracking_valid);
    }
    assert_rate("mocap", m.len(), window_s, 120.0);

    // UBX: intact NAV-RELPOSNED frames (the first may be cut where the window starts, and its
    // tail could hold a false sync: at most one bad checksum).
    let mut fixes = Vec::new();
    let mut ubx = UbxDecoder::new();
    ubx.push(&g, &mut |e| {
        if let UbxEvent::RelPosNed(r) = e {
            fixes.push(r)
        }
    });
    assert!(ubx.counters().bad_checksums <= 1, "{:?}", ubx.counters());
    for f in &fixes {
        assert!(f.rel_pos_valid && f.gnss_fix_ok);
        assert!(f.rel_d_m < 0.0 && f.rel_d_m > -7.0, "down {}", f.rel_d_m);
        assert!(f.rel_n_m.is_finite() && f.rel_n_m.abs() < 10.0);
    }
    assert!(
        fixes.windows(2).all(|w| w[1].itow_ms == w[0].itow_ms + 250),
        "4 Hz iTOW steps"
    );
    assert_rate("dgps", fixes.len(), window_s, 4.0);

    // MIP: accelerometer near 1 g on z.
    let mut accels = Vec::new();
    let mut mip = MipDecoder::new();
    mip.push(&i, &mut |e| {
        if let MipEvent::ScaledAccel { accel_mps2 } = e {
            accels.push(accel_mps2)
        }
    });
    assert!(mip.counters().bad_checksums <= 1, "{:?}", mip.counters());
    for a in &accels {
        assert!(a.iter().all(|v| v.is_finite()));
        assert!((8.0..11.5).contains(&a[2]), "z {}", a[2]);
    }
    assert_rate("imu2", accels.len(), window_s, 100.0);

    // The process ends by itself and reports its timing and counters.
    let code = child.wait(Duration::from_secs(15));
    assert_eq!(code, 0);
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["timing"]["end"], "finished");
    assert_eq!(report["timing"]["rate_hz"], 1000.0);
    assert!(report["timing"]["ticks"].as_u64().unwrap() > 1000);
    assert_eq!(report["wires"]["udp_errors"], 0);
}

#[test]
fn sigterm_stops_the_plant_with_the_interrupted_code() {
    let dir = common::scratch("plant_process_sigterm");
    let (mut child, devices_path) = start_plant(&dir, "fake", "60");
    wait_for_devices(&devices_path);
    thread::sleep(Duration::from_millis(300));
    let pid = child.0.as_ref().unwrap().id() as i32;
    // SAFETY: signalling our own child process by its id.
    assert_eq!(unsafe { libc::kill(pid, libc::SIGTERM) }, 0);
    let code = child.wait(Duration::from_secs(5));
    assert_eq!(code, 4, "exit code INTERRUPTED");
    let report = std::fs::read_to_string(dir.join("report.json")).unwrap();
    assert!(report.contains("\"shutdown\""), "{report}");
}

#[test]
fn bad_arguments_exit_2() {
    for args in [
        vec!["plant", "--devices-out", "x.toml", "--rate", "0"],
        vec!["plant", "--devices-out", "x.toml", "--duration", "-1"],
        vec!["plant", "--devices-out", "x.toml", "--sched-fifo", "0"],
        vec![
            "plant",
            "--devices-out",
            "x.toml",
            "--rig",
            "no/such/rig.toml",
        ],
        vec![
            "plant",
            "--devices-out",
            "x.toml",
            "--mocap-multicast",
            "10.0.0.1:1511",
        ],
    ] {
        let out = common::rig(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {:?}", out);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains("error:"), "{stderr}");
    }
}

#[test]
fn natnet_by_multicast_on_loopback() {
    use rig::link::udp;
    use std::net::Ipv4Addr;
    let group = Ipv4Addr::new(239, 255, 42, 99);
    let port = UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let rx = match udp::bind_multicast(group, port, Ipv4Addr::LOCALHOST) {
        Ok(rx) => rx,
        Err(e) => {
            common::skip(&format!("cannot join {group} on loopback here: {e}"));
            return;
        }
    };
    let dir = common::scratch("plant_process_multicast");
    let devices = dir.join("devices.toml");
    let child = Command::new(env!("CARGO_BIN_EXE_rig"))
        .args(["plant", "--quiet", "--source", "fake", "--duration", "1.5"])
        .arg("--mocap-multicast")
        .arg(format!("{group}:{port}"))
        .args(["--interface", "127.0.0.1", "--devices-out"])
        .arg(&devices)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut child = ChildGuard(Some(child));
    let d = wait_for_devices(&devices);
    let mocap = d.mocap.unwrap();
    assert_eq!(mocap.multicast_group, Some(group));
    assert_eq!(mocap.interface, Some(Ipv4Addr::LOCALHOST));
    assert_eq!(mocap.listen.port(), port);
    let frames = collect_udp(rx, Instant::now(), Instant::now() + Duration::from_secs(1));
    assert!(frames.len() >= 80, "{} frames in 1 s", frames.len());
    assert!(frames.iter().all(|f| natnet::decode(f).is_ok()));
    assert_eq!(child.wait(Duration::from_secs(10)), 0);
}

#[test]
fn the_simulated_plant_on_the_wires() {
    let dir = common::scratch("plant_process_plant");
    let (mut child, devices_path) = start_plant(&dir, "plant", "5");
    let devices = wait_for_devices(&devices_path);
    let surrogate = UdpSocket::bind(devices.surrogate.as_ref().unwrap().listen).unwrap();
    let mocap = UdpSocket::bind(devices.mocap.as_ref().unwrap().listen).unwrap();
    let dgps = devices.dgps.clone().unwrap();
    let window_s = 3.0;
    let start = Instant::now() + Duration::from_millis(300);
    let end = start + Duration::from_secs_f64(window_s);
    let s = thread::spawn(move || collect_udp(surrogate, start, end));
    let m = thread::spawn(move || collect_udp(mocap, start, end));
    let g = thread::spawn(move || collect_serial(&dgps.port, dgps.baud, start, end));
    let (s, m, g) = (s.join().unwrap(), m.join().unwrap(), g.join().unwrap());

    let mut tracker = SequenceTracker::new();
    let mut loads = Vec::new();
    for d in &s {
        let (sample, _) = tracker.receive(d).expect("an intact datagram");
        loads.push(sample.load_n);
        assert!(sample.arrival_angle_rad.is_finite());
    }
    assert_rate("surrogate", s.len(), window_s, 100.0);
    // The tether hangs at the reference length: a few newtons at the UAV (paper: ≈ 2.4 N).
    let mean = loads.iter().sum::<f64>() / loads.len() as f64;
    assert!((0.5..10.0).contains(&mean), "mean load {mean} N");
    for d in &m {
        let f = natnet::decode(d).unwrap();
        let dz = f.rigid_bodies[0].position_m[2] - f.rigid_bodies[1].position_m[2];
        assert!((2.0..8.0).contains(&dz), "Δz {dz}");
    }
    assert_rate("mocap", m.len(), window_s, 120.0);
    let (fixes, _) = UbxDecoder::decode_all(&g);
    // 4 Hz, some missed, stale or erroneous on purpose (paper sec. 4.4): loosely.
    assert!((8..=15).contains(&fixes.len()), "{} fixes", fixes.len());
    assert!(fixes.iter().all(|f| f.rel_d_m.is_finite()));
    assert_eq!(child.wait(Duration::from_secs(15)), 0);
}

// ---- The CAN drives (node 1 spool, nodes 2–4 sliders) on the SLCAN pseudo-terminal ----

use canopen::cia402::{Cia402State, PowerTarget};
use canopen::{DriveRole, Master, MasterEvent, Metres, NewtonMetres, NodeId, RadPerS, Setpoint};
use rig::link::can::config::CanConfig;
use rig::link::can::{CanopenDriver, SlcanBus};

/// The experiment-free plant with its CAN drives, and its devices file's `[can]`.
fn start_can_plant(dir: &Path, source: &str, duration_s: &str) -> (ChildGuard, CanConfig) {
    let (child, devices_path) = start_plant(dir, source, duration_s);
    let devices = wait_for_devices(&devices_path);
    let can = devices.can.expect("the devices file has [can]");
    (child, can)
}

/// Reads `port` until `pred` holds for the bytes so far, or `limit` passes.
fn read_until(
    port: &mut Box<dyn serialport::SerialPort>,
    limit: Duration,
    pred: impl Fn(&[u8]) -> bool,
) -> Vec<u8> {
    let end = Instant::now() + limit;
    let mut got = Vec::new();
    let mut buf = [0u8; 1024];
    while Instant::now() < end && !pred(&got) {
        match port.read(&mut buf) {
            Ok(n) => got.extend_from_slice(&buf[..n]),
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
            Err(e) => panic!("reading the CAN pty: {e}"),
        }
    }
    got
}

fn contains(hay: &[u8], needle: &[u8]) -> bool {
    hay.windows(needle.len()).any(|w| w == needle)
}

#[test]
fn the_can_pty_answers_as_an_slcan_adapter() {
    let dir = common::scratch("plant_process_can_adapter");
    let (mut child, can) = start_can_plant(&dir, "fake", "4");
    let mut port = serialport::new(can.slcan.as_deref().unwrap(), 115_200)
        .timeout(Duration::from_millis(20))
        .open()
        .unwrap();
    // Closed: C is an error, S6 and O are ok (nothing else: no frames while closed).
    port.write_all(b"C\rS6\rO\r").unwrap();
    let got = read_until(&mut port, Duration::from_secs(2), |b| b.len() >= 3);
    assert_eq!(
        &got[..3],
        b"\x07\r\r",
        "{:?}",
        String::from_utf8_lossy(&got)
    );
    // An SDO read of 0x1000 from node 1: queued (z) and answered 0x00020192 (CiA 402).
    port.write_all(b"t60184000100000000000\r").unwrap();
    let answer = b"t58184300100092010200\r";
    let got = read_until(&mut port, Duration::from_secs(2), |b| contains(b, answer));
    assert!(
        contains(&got, answer),
        "{:?}",
        String::from_utf8_lossy(&got)
    );
    assert!(contains(&got, b"z\r"));
    // Heartbeats of the four nodes (pre-operational, 0x7F) every 50 ms.
    let got = read_until(&mut port, Duration::from_secs(2), |b| {
        (1..=4).all(|n| contains(b, format!("t70{n}17F\r").as_bytes()))
    });
    for n in 1..=4 {
        assert!(
            contains(&got, format!("t70{n}17F\r").as_bytes()),
            "node {n}"
        );
    }
    // Garbage: a bell, counted in the report.
    port.write_all(b"garbage\rt12\r").unwrap();
    let got = read_until(&mut port, Duration::from_secs(2), |b| {
        b.iter().filter(|&&c| c == 7).count() >= 2
    });
    assert!(got.iter().filter(|&&c| c == 7).count() >= 2);
    assert_eq!(child.wait(Duration::from_secs(15)), 0);
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    let adapter = &report["wires"]["can"]["adapter"];
    assert_eq!(adapter["malformed"], 2, "{report}");
    assert_eq!(adapter["frames_in"], 1, "{report}");
}

/// Starts our master over `SlcanBus` on the plant's `[can]` and enables every drive.
fn enabled_driver(can: &CanConfig, spool: DriveRole) -> CanopenDriver<SlcanBus> {
    let bus = SlcanBus::open(can.slcan.as_deref().unwrap(), can.bitrate).unwrap();
    let master = Master::new(can.master_config_with_spool(spool).unwrap()).unwrap();
    let mut driver = CanopenDriver::new(bus, master);
    driver.start().unwrap();
    let nodes: Vec<NodeId> = can.nodes.iter().map(|n| n.id().unwrap()).collect();
    for &n in &nodes {
        driver.master().set_power_target(n, PowerTarget::Enabled);
    }
    let mut enabled = std::collections::HashSet::new();
    let (events, done) = driver
        .run_until(Duration::from_secs(5), |e| {
            if let MasterEvent::StateChanged {
                node,
                to: Cia402State::OperationEnabled,
                ..
            } = e
            {
                enabled.insert(*node);
            }
            enabled.len() == 4
        })
        .unwrap();
    assert!(done, "not all drives enabled: {events:?}");
    driver
}

/// Paid-out length from the spool's 0x6064 with the devices file's scaling (m).
fn spool_length_m(driver: &mut CanopenDriver<SlcanBus>, can: &CanConfig) -> f64 {
    let spool = can.spool().unwrap();
    let f = driver.master().feedback(spool.id().unwrap()).unwrap();
    spool.length_offset_m()
        + spool.drum_radius_m() * spool.drive_scaling().counts_to_position(f.position_counts)
}

#[test]
fn rig_plant_is_driven_by_our_master_in_profile_velocity() {
    let dir = common::scratch("plant_process_can_velocity");
    let (mut child, can) = start_can_plant(&dir, "plant", "20");
    let mut driver = enabled_driver(&can, DriveRole::SpoolVelocity);
    // Slider set-points 2–5 cm from where each slider is, a spool speed of 0.5 rad/s (5 cm/s).
    let offsets = [0.05, -0.03, 0.02];
    let mut targets = [0.0; 3];
    for rail in 1..=3u8 {
        let node = can.slider(rail).unwrap();
        let f = driver.master().feedback(node.id().unwrap()).unwrap();
        let now = node.drive_scaling().counts_to_position(f.position_counts);
        targets[usize::from(rail - 1)] = now + offsets[usize::from(rail - 1)];
        driver
            .master()
            .set_setpoint(
                node.id().unwrap(),
                Setpoint::Position(Metres(now + offsets[usize::from(rail - 1)])),
            )
            .unwrap();
    }
    let omega = 0.5;
    let spool = can.spool().unwrap().clone();
    driver
        .master()
        .set_setpoint(spool.id().unwrap(), Setpoint::Velocity(RadPerS(omega)))
        .unwrap();
    driver.run_for(Duration::from_millis(1500)).unwrap();
    let (length_a, t_a) = (spool_length_m(&mut driver, &can), driver.now_s());
    let mut current_sum = 0.0;
    let mut samples = 0.0;
    for _ in 0..20 {
        driver.run_for(Duration::from_millis(50)).unwrap();
        let f = driver.master().feedback(spool.id().unwrap()).unwrap();
        current_sum += spool
            .drive_scaling()
            .per_mille_to_current(f.current_per_mille);
        samples += 1.0;
    }
    let (length_b, t_b) = (spool_length_m(&mut driver, &can), driver.now_s());
    // Sliders: within 0.2 mm of the set-point after 1.5 s (the plant's 20 ms lag settles in
    // well under that; the drives report 1 µm counts).
    for rail in 1..=3u8 {
        let node = can.slider(rail).unwrap();
        let f = driver.master().feedback(node.id().unwrap()).unwrap();
        let got = node.drive_scaling().counts_to_position(f.position_counts);
        let want = targets[usize::from(rail - 1)];
        assert!(
            (got - want).abs() < 2e-4,
            "rail {rail}: {got} m, set-point {want} m"
        );
    }
    // Spool: the drive applies V = K·ω_target without a speed loop, so the speed is
    // ω_target − R·i/K (R = 0.6 Ω, K = 1 V·s/rad in profiles/rig.toml) with the reported
    // current; within 10 % of the target speed (the 0.02 A current noise, timing jitter).
    let current_a = current_sum / samples;
    let expected = omega - 0.6 * current_a;
    let measured = (length_b - length_a) / (t_b - t_a) / spool.drum_radius_m();
    assert!(
        (measured - expected).abs() < 0.1 * omega,
        "spool {measured:.4} rad/s, expected {expected:.4} (i = {current_a:.3} A)"
    );
    assert!(
        length_b > length_a + 0.04,
        "pays out: {length_a} → {length_b}"
    );
    drop(driver);
    assert_eq!(child.wait(Duration::from_secs(30)), 0);
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    let can_report = &report["wires"]["can"];
    assert!(can_report["syncs"].as_u64().unwrap() > 200, "{can_report}");
    assert_eq!(can_report["adapter"]["malformed"], 0, "{can_report}");
    println!("CAN counters: {can_report}");
}

#[test]
fn rig_plant_is_driven_by_our_master_in_profile_torque() {
    let dir = common::scratch("plant_process_can_torque");
    let (mut child, can) = start_can_plant(&dir, "plant", "10");
    let mut driver = enabled_driver(&can, DriveRole::SpoolTorque);
    let spool = can.spool().unwrap().clone();
    let length0 = spool_length_m(&mut driver, &can);
    driver
        .master()
        .set_setpoint(spool.id().unwrap(), Setpoint::Torque(NewtonMetres(-0.5)))
        .unwrap();
    driver.run_for(Duration::from_millis(1000)).unwrap();
    let f = driver.master().feedback(spool.id().unwrap()).unwrap();
    // The plant's torque mode: exactly the commanded −0.5 N·m (−500 ‰ of the 1 N·m rating),
    // and the current i = τ/K = −0.5 A (±0.1 A of noise).
    assert_eq!(f.torque_per_mille, -500, "{f:?}");
    let current = spool
        .drive_scaling()
        .per_mille_to_current(f.current_per_mille);
    assert!((current + 0.5).abs() < 0.1, "{current} A");
    let length1 = spool_length_m(&mut driver, &can);
    assert!(length1 < length0 - 0.02, "reels in: {length0} → {length1}");
    drop(driver);
    assert_eq!(child.wait(Duration::from_secs(20)), 0);
}

#[test]
fn no_can_leaves_the_drives_out() {
    let dir = common::scratch("plant_process_no_can");
    let devices = dir.join("devices.toml");
    let out = common::rig(&[
        "plant",
        "--quiet",
        "--source",
        "fake",
        "--duration",
        "0.3",
        "--no-can",
        "--devices-out",
        devices.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{out:?}");
    let d = DevicesFile::load(&devices).unwrap();
    assert!(d.can.is_none() && d.surrogate.is_some());
}

#[test]
fn python_can_and_canopen_read_the_plants_drives() {
    if !common::require_peer("can, canopen, serial", "python-can/canopen") {
        return;
    }
    let dir = common::scratch("plant_process_can_peer");
    let (mut child, can) = start_can_plant(&dir, "fake", "8");
    let script = common::repo_root().join("tests/peers/plant_can_peer.py");
    let out = Command::new("python3")
        .arg(&script)
        .arg(can.slcan.as_deref().unwrap())
        .output()
        .expect("python3 runs");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for n in 1..=4 {
        assert!(text.contains(&format!("heartbeat {n} 127")), "{text}");
    }
    assert!(text.contains("device_type 00020192"), "{text}");
    assert!(text.contains("done"));
    assert_eq!(child.wait(Duration::from_secs(20)), 0);
}

fn write_experiment(dir: &Path, extra: &str) -> PathBuf {
    let root = common::repo_root();
    let text = format!(
        "name = \"plant-config\"\nprofile = \"{}\"\nrig = \"{}\"\ncontroller = \"catenary\"\n\
         feedback = \"mocap\"\nseed = 77\n{extra}",
        root.join("profiles/waves/hpr-1.csv").display(),
        root.join("profiles/rig.toml").display()
    );
    let path = dir.join("experiment.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// The plant the lock-step run of `experiment` starts with (the library's own set-up code).
fn lock_step_plant(experiment: &Path) -> rig::plant::Plant {
    use rig::experiment::campaign::PlannedRun;
    let e: rig::experiment::ExperimentFile = rig::config::load_validated(experiment).unwrap();
    let planned = PlannedRun {
        run_name: e.name.clone(),
        source: experiment.to_owned(),
        experiment: e,
        repeat: 0,
    };
    let run = rig::experiment::execute::resolve(&planned, None).unwrap();
    rig::experiment::sim::initial_plant(&run).unwrap()
}

#[test]
fn plant_config_serves_the_experiments_plant_in_its_initial_state() {
    use rig::link::can::driver::sdo_read_blocking;
    let dir = common::scratch("plant_process_config");
    let experiment = write_experiment(&dir, "[plant.reel]\ndrum_radius_m = 0.12\n");
    let devices = dir.join("devices.toml");
    let child = Command::new(env!("CARGO_BIN_EXE_rig"))
        .args(["plant", "--quiet", "--duration", "4", "--config"])
        .arg(&experiment)
        .arg("--devices-out")
        .arg(&devices)
        .current_dir(common::repo_root())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut child = ChildGuard(Some(child));
    let can = wait_for_devices(&devices).can.unwrap();
    let spool = can.spool().unwrap().clone();
    // The experiment's [plant] override reaches the devices file's scaling.
    assert_eq!(spool.drum_radius_m(), 0.12);
    let expected = lock_step_plant(&experiment);
    let truth = expected.truth();
    let mut bus = SlcanBus::open(can.slcan.as_deref().unwrap(), can.bitrate).unwrap();
    let mut read_i32 = |node: NodeId| {
        let v = sdo_read_blocking(&mut bus, node, 0x6064, 0, Duration::from_millis(500))
            .unwrap()
            .unwrap();
        v.as_i32()
    };
    // Nothing commands the plant: it is still where the lock-step run starts (the hpr-1
    // profile's first sample is not neutral: the platform starts at neutral and the tether at
    // the reference length there). Spool length within one encoder count (0.15 mm on the
    // 0.12 m drum), sliders within 1 µm.
    let counts = read_i32(spool.id().unwrap());
    let length = spool.drum_radius_m() * spool.drive_scaling().counts_to_position(counts);
    assert!(
        (length - truth.length_m).abs() < 2e-4,
        "{length} m vs the lock-step start {} m",
        truth.length_m
    );
    for rail in 1..=3u8 {
        let node = can.slider(rail).unwrap();
        let got = node
            .drive_scaling()
            .counts_to_position(read_i32(node.id().unwrap()));
        let want = truth.sliders_m[usize::from(rail - 1)];
        assert!((got - want).abs() < 2e-6, "rail {rail}: {got} vs {want}");
    }
    drop(bus);
    assert_eq!(child.wait(Duration::from_secs(20)), 0);
}

#[test]
fn plant_config_errors_name_the_file_and_key() {
    let dir = common::scratch("plant_process_config_bad");
    let experiment = write_experiment(&dir, "[plant.reel]\ndrum_radius_mm = 0.12\n");
    let out = common::rig(&[
        "plant",
        "--devices-out",
        dir.join("d.toml").to_str().unwrap(),
        "--config",
        experiment.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    let stderr = common::stderr(&out);
    assert!(stderr.contains("drum_radius_mm"), "{stderr}");
    assert!(stderr.contains("experiment.toml"), "{stderr}");
    let out = common::rig(&[
        "plant",
        "--devices-out",
        "x.toml",
        "--source",
        "fake",
        "--config",
        experiment.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let missing = common::rig(&[
        "plant",
        "--devices-out",
        "x.toml",
        "--config",
        "no/such.toml",
    ]);
    assert_eq!(missing.status.code(), Some(2));
    assert!(common::stderr(&missing).contains("no/such.toml"));
}

// ---- IMU 1: the plant's Linux IIO folder ----

#[test]
fn imu1_is_an_iio_folder_that_reads_gravity_plus_bias_at_rest() {
    use rig::devices::iio::{IioAccel, MPU9250_2G_SCALE_MPS2_PER_COUNT};
    let dir = common::scratch("plant_process_imu1");
    let (mut child, devices_path) = start_plant(&dir, "plant", "3");
    let devices = wait_for_devices(&devices_path);
    let folder = devices
        .imu1
        .clone()
        .expect("[imu1] in the devices file")
        .path;
    let accel = IioAccel::open(&folder).expect("the plant's IIO folder");
    assert_eq!(
        accel.scale_mps2_per_count(),
        MPU9250_2G_SCALE_MPS2_PER_COUNT,
        "±2 g: 9.80665/16384 m/s² per count"
    );
    // The plant's own IMU 1 model: the rig file's MPU-9250 bias and noise.
    let rig_path = common::repo_root().join("profiles/rig.toml");
    let imu1 = rig::rigfile::RigConfig::load(&rig_path).unwrap().plant.imu1;
    let g = 9.80665;
    let expected = [imu1.bias_mps2[0], imu1.bias_mps2[1], g + imu1.bias_mps2[2]];
    // Poll 1 s at about 200 Hz (twice the sample rate) from 0.3 s on.
    thread::sleep(Duration::from_millis(300));
    let mut reads = Vec::new();
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(1) {
        reads.push(accel.read_mps2().expect("never half a number"));
        thread::sleep(Duration::from_millis(5));
    }
    let n = reads.len() as f64;
    let mut distinct_z: Vec<i64> = reads
        .iter()
        .map(|f| (f[2] / MPU9250_2G_SCALE_MPS2_PER_COUNT).round() as i64)
        .collect();
    distinct_z.dedup();
    // The folder is live: the MPU-9250's 0.02 m/s² noise is ~33 counts, so values change.
    assert!(
        distinct_z.len() > 20,
        "{} distinct z values",
        distinct_z.len()
    );
    for (axis, want) in expected.iter().enumerate() {
        let mean = reads.iter().map(|f| f[axis]).sum::<f64>() / n;
        // At rest on the held neutral pose: the bias within a few noise σ of the mean (plus the
        // platform's small residual motion under the tether).
        assert!(
            (mean - want).abs() < 0.05,
            "axis {axis}: mean {mean} m/s², expected {want} (bias {:?})",
            imu1.bias_mps2
        );
        for f in &reads {
            assert!((f[axis] - want).abs() < 0.3, "axis {axis}: {f:?}");
        }
    }
    assert_eq!(child.wait(Duration::from_secs(15)), 0);
    assert!(!folder.exists(), "{} left behind", folder.display());
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    let sent = report["wires"]["imu1_sent"].as_u64().unwrap();
    assert!((250..=320).contains(&sent), "imu1_sent {sent} in 3 s");
    assert_eq!(report["wires"]["imu1_errors"].as_u64(), Some(0));
}
