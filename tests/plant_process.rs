//! `rig plant` end to end: start the process, read the devices file it writes, open its UDP
//! streams and pseudo-terminals, decode with `rig::link`, and check rates (±20 %), plausibility
//! and a clean stop (by duration, and by SIGTERM). Bounded in time; the child is killed if a
//! check fails first.

mod common;

use std::io::Read;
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
            eprintln!("SKIPPED: cannot join {group} on loopback here: {e}");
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
