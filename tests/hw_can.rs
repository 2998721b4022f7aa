//! `rig run --backend hw` with a `[can]` table, end to end: four `SimDrive`s (spool node 1,
//! sliders 2–4 on rails 1–3) served by a test thread behind an SLCAN pseudo-terminal, and
//! surrogate datagrams sent to loopback at 100 Hz by another thread. A short taut run must bring
//! the drives up, command them (profile torque on the spool, positions on the sliders), read them
//! back and leave them disabled; a drive that falls silent mid-run must stop the run with exit 3
//! and an event naming it.

mod common;

use std::io::{Read, Write};
use std::net::UdpSocket;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use canopen::sim::SimDrive;
use canopen::{CanFrame, Cia402State, NodeId};
use rig::link::can::slcan::{SlcanDecoder, SlcanLine, encode_frame};
use rig::link::datagram::{SurrogateSample, encode};
use serialport::{SerialPort, TTYPort};

/// Profile velocity, profile torque, cyclic synchronous position.
const SUPPORTED: u32 = (1 << 2) | (1 << 3) | (1 << 7);

struct Peers {
    drives: Arc<Mutex<Vec<SimDrive>>>,
    heard: Arc<Mutex<Vec<CanFrame>>>,
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<()>>,
    pty_path: String,
    _host: TTYPort,
}

impl Drop for Peers {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

/// Serves the drives on an SLCAN pty and sends surrogate datagrams to `surrogate_port`.
/// `silence` = (node, after): that node's heartbeats stop `after` it reached operation enabled.
fn peers(surrogate_port: u16, silence: Option<(u8, Duration)>, drives: u8) -> Peers {
    let (mut adapter, host) = TTYPort::pair().expect("pty pair");
    let pty_path = host.name().expect("pty name");
    adapter.set_timeout(Duration::from_millis(1)).unwrap();
    let drives = Arc::new(Mutex::new(
        (1..=drives)
            .map(|id| SimDrive::new(NodeId::new(id).unwrap(), SUPPORTED))
            .collect::<Vec<_>>(),
    ));
    let heard = Arc::new(Mutex::new(Vec::new()));
    let stop = Arc::new(AtomicBool::new(false));
    let (d, h, s) = (drives.clone(), heard.clone(), stop.clone());
    let can = std::thread::spawn(move || {
        let epoch = Instant::now();
        let mut decoder = SlcanDecoder::new();
        let mut buf = [0u8; 512];
        let mut out = Vec::new();
        let mut line = Vec::new();
        let mut enabled_at: Option<Duration> = None;
        while !s.load(Ordering::Relaxed) {
            let mut frames = Vec::new();
            if let Ok(n) = adapter.read(&mut buf) {
                decoder.feed(&buf[..n], |l| {
                    if let SlcanLine::Frame(f, _) = l {
                        frames.push(f);
                    }
                });
            }
            let mut drives = d.lock().unwrap();
            for f in &frames {
                h.lock().unwrap().push(*f);
                for dr in drives.iter_mut() {
                    dr.handle(f, &mut out);
                }
            }
            let now = epoch.elapsed();
            for dr in drives.iter_mut() {
                if let Some((node, after)) = silence
                    && dr.id.get() == node
                {
                    if dr.state == Cia402State::OperationEnabled {
                        enabled_at.get_or_insert(now);
                    }
                    if enabled_at.is_some_and(|t| now > t + after) {
                        dr.heartbeats = false;
                    }
                }
                dr.tick(now.as_secs_f64(), &mut out);
            }
            drop(drives);
            for f in out.drain(..) {
                line.clear();
                encode_frame(&f, &mut line);
                let _ = adapter.write_all(&line);
            }
        }
    });
    let s = stop.clone();
    let surrogate = std::thread::spawn(move || {
        let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
        let mut sequence = 0;
        while !s.load(Ordering::Relaxed) {
            let sample = SurrogateSample {
                sequence,
                sender_time_ns: 0,
                load_n: 2.0,
                arrival_angle_rad: 0.9,
                status: 0,
            };
            let _ = socket.send_to(&encode(&sample), ("127.0.0.1", surrogate_port));
            sequence += 1;
            std::thread::sleep(Duration::from_millis(10));
        }
    });
    Peers {
        drives,
        heard,
        stop,
        threads: vec![can, surrogate],
        pty_path,
        _host: host,
    }
}

fn free_port() -> u16 {
    UdpSocket::bind("127.0.0.1:0")
        .and_then(|s| s.local_addr())
        .unwrap()
        .port()
}

fn write_files(dir: &Path, port: u16, pty: &str) -> (PathBuf, PathBuf) {
    let root = common::repo_root();
    let experiment = format!(
        "name = \"hwcan\"\nprofile = \"{}\"\nrig = \"{}\"\ncontroller = \"taut\"\n\
         feedback = \"mocap\"\nseed = 7\nduration_s = 1.0\n",
        root.join("profiles/waves/heave-only.csv").display(),
        root.join("profiles/rig.toml").display()
    );
    let mut devices = format!(
        "[surrogate]\nlisten = \"127.0.0.1:{port}\"\n\n[can]\nslcan = \"{pty}\"\n\
         startup_timeout_ms = 3000\n\n[[can.node]]\nnode_id = 1\nrole = \"spool\"\n\
         length_offset_m = 5.0\n"
    );
    for rail in 1..=3 {
        devices.push_str(&format!(
            "\n[[can.node]]\nnode_id = {}\nrole = \"slider\"\nrail = {rail}\n\
             counts_per_unit = 100000.0\nvelocity_units_per_unit_s = 100000.0\n",
            rail + 1
        ));
    }
    let e = dir.join("hwcan.toml");
    let d = dir.join("devices.toml");
    std::fs::write(&e, experiment).unwrap();
    std::fs::write(&d, devices).unwrap();
    (e, d)
}

fn run(dir: &Path, peers: &Peers, port: u16) -> (Option<i32>, String, PathBuf) {
    let (e, d) = write_files(dir, port, &peers.pty_path);
    let out_dir = dir.join("results");
    let out = common::rig(&[
        "run",
        e.to_str().unwrap(),
        "--backend",
        "hw",
        "--devices",
        d.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
        "--quiet",
    ]);
    let run_dir = std::fs::read_dir(&out_dir)
        .ok()
        .and_then(|mut r| r.next())
        .map(|e| e.unwrap().path())
        .unwrap_or_default();
    (out.status.code(), common::stderr(&out), run_dir)
}

#[test]
fn a_taut_hw_run_commands_the_drives_and_leaves_them_disabled() {
    let dir = common::scratch("hw_can_ok");
    let port = free_port();
    let peers = peers(port, None, 4);
    let (code, stderr, run_dir) = run(&dir, &peers, port);
    assert_eq!(code, Some(0), "{stderr}");
    let events = std::fs::read_to_string(run_dir.join("events.csv")).unwrap();
    assert!(events.contains("CAN: spool node 1"), "{events}");
    assert!(!events.contains("log-only"), "{events}");
    // The drives' torque target was written through RPDO1 (0x201: controlword + i16 torque).
    let heard = peers.heard.lock().unwrap().clone();
    assert!(
        heard.iter().any(|f| f.cob_id() == Some(0x201)
            && f.data().len() == 4
            && f.data()[..2] == [0x0F, 0]),
        "no enabled spool RPDO"
    );
    let drives = peers.drives.lock().unwrap();
    for d in drives.iter() {
        assert!(
            d.states_seen.contains(&Cia402State::OperationEnabled),
            "{}",
            d.id
        );
        assert_eq!(
            d.state,
            Cia402State::SwitchOnDisabled,
            "node {} left disabled",
            d.id
        );
    }
    assert_eq!(
        drives[0].od[&(0x6060, 0)],
        4,
        "profile torque for the taut run"
    );
    // The reel length came from the spool's 0x6064 (1234 counts of 8000 per rev on 0.1 m):
    // 5.0 + 0.1 · 1234 · 2π / 8000 = 5.09692 m.
    let samples = std::fs::read_to_string(run_dir.join("samples.csv")).unwrap();
    let mut lines = samples.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "length_m").unwrap();
    let row: Vec<&str> = lines.nth(5).unwrap().split(',').collect();
    let length: f64 = row[col].parse().unwrap();
    assert!((length - 5.096_92).abs() < 1e-4, "{length}");
}

#[test]
fn a_silent_drive_stops_the_run_with_exit_3() {
    let dir = common::scratch("hw_can_silent");
    let port = free_port();
    let peers = peers(port, Some((3, Duration::from_millis(300))), 4);
    let (code, stderr, run_dir) = run(&dir, &peers, port);
    assert_eq!(code, Some(3), "{stderr}");
    let events = std::fs::read_to_string(run_dir.join("events.csv")).unwrap();
    assert!(
        events.contains("drive node 3 (slider (rail 2))") && events.contains("heartbeat"),
        "{events}"
    );
    assert!(events.contains("drive-fault"), "{events}");
}

#[test]
fn a_drive_that_does_not_come_up_ends_the_run_before_anything_moves() {
    let dir = common::scratch("hw_can_missing");
    let port = free_port();
    let peers = peers(port, None, 3);
    let (code, stderr, run_dir) = run(&dir, &peers, port);
    assert_eq!(code, Some(3), "{stderr}");
    let events = std::fs::read_to_string(run_dir.join("events.csv")).unwrap();
    assert!(
        events.contains("CAN start-up failed") && events.contains("node 4 (slider (rail 3))"),
        "{events}"
    );
    assert!(events.contains("nothing moved"), "{events}");
    let samples = std::fs::read_to_string(run_dir.join("samples.csv")).unwrap();
    assert_eq!(samples.lines().count(), 1, "no tick ran: {samples}");
    for d in peers.drives.lock().unwrap().iter() {
        assert!(
            !d.states_seen.contains(&Cia402State::OperationEnabled),
            "{}",
            d.id
        );
    }
}
