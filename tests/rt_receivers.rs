//! The receiving side the hw backend will use, against `rig plant`: receiver threads from the
//! devices file, a 100 Hz `rig::rt` loop draining them into one watchdog per stream. Every stream
//! (IMU 1 over the plant's IIO folder included) must be good at its rate while the plant runs,
//! and lost (stale) soon after it stops; the plant removes its IIO folder when it stops.
//! Bounded: about 4 s; the plant child is killed if a check fails first.

mod common;

use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use rig::devices::receive::Receivers;
use rig::devices::{DevicesFile, Stream};
use rig::rt::{
    Clock, LoopConfig, LostReason, MonotonicClock, ShutdownFlag, StreamHealth, StreamWatchdog,
    TickControl, run_loop,
};

struct ChildGuard(Child);

impl Drop for ChildGuard {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

const STREAMS: [Stream; 5] = [
    Stream::Surrogate,
    Stream::Mocap,
    Stream::Dgps,
    Stream::Imu2,
    Stream::Imu1,
];

/// Per stream: samples received, ticks lost, last health.
#[derive(Debug, Clone, Copy, Default)]
struct Tally {
    samples: u64,
    lost_ticks: u64,
    health: Option<StreamHealth>,
}

/// Drains `receivers` into `dogs` on a 100 Hz loop for `seconds`.
fn watch(receivers: &Receivers, dogs: &mut [StreamWatchdog; 5], seconds: f64) -> [Tally; 5] {
    let clock = MonotonicClock::new();
    let config = LoopConfig {
        max_ticks: Some((seconds * 100.0) as u64),
        ..LoopConfig::at_rate_hz(100.0)
    };
    let mut tally = [Tally::default(); 5];
    let report = run_loop(&clock, config, &ShutdownFlag::new(), |_| {
        let t = clock.now();
        while let Some(r) = receivers.try_next() {
            let i = STREAMS.iter().position(|s| *s == r.stream).unwrap();
            dogs[i].good(r.t_ns);
            tally[i].samples += 1;
        }
        for (i, s) in STREAMS.iter().enumerate() {
            dogs[i].set_garbage_since_good(receivers.garbage_since_good(*s));
            let h = dogs[i].check(t);
            if matches!(h, StreamHealth::Lost(_)) {
                tally[i].lost_ticks += 1;
            }
            tally[i].health = Some(h);
        }
        TickControl::Continue
    });
    eprintln!("watchdog loop: {}", report.summary());
    tally
}

#[test]
fn watchdogs_see_every_plant_stream_good_then_stale() {
    let dir = common::scratch("rt_receivers");
    let devices_path = dir.join("devices.toml");
    let child = Command::new(env!("CARGO_BIN_EXE_rig"))
        .args(["plant", "--quiet", "--source", "fake", "--duration", "30"])
        .arg("--devices-out")
        .arg(&devices_path)
        .current_dir(common::repo_root())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut child = ChildGuard(child);
    let start = Instant::now();
    while !devices_path.exists() {
        assert!(start.elapsed() < Duration::from_secs(10), "no devices file");
        std::thread::sleep(Duration::from_millis(10));
    }
    let devices = DevicesFile::load(&devices_path).unwrap();
    let receivers = Receivers::open(&devices, &STREAMS, 4096).unwrap();
    // Warm up past the dGPS's first period, then watch 2 s.
    std::thread::sleep(Duration::from_millis(600));
    while receivers.try_next().is_some() {}
    let mut dogs = STREAMS.map(|s| devices.watchdog.watchdog(s, MonotonicClock::new().now()));
    let running = watch(&receivers, &mut dogs, 2.0);
    for (i, s) in STREAMS.iter().enumerate() {
        assert_eq!(running[i].lost_ticks, 0, "{s:?} lost: {:?}", running[i]);
        assert_eq!(running[i].health, Some(StreamHealth::Good), "{s:?}");
    }
    let rates = [100.0, 120.0, 4.0, 100.0, 100.0];
    for (i, s) in STREAMS.iter().enumerate() {
        let hz = running[i].samples as f64 / 2.0;
        assert!(
            (hz - rates[i]).abs() <= 0.2 * rates[i] + 0.5,
            "{s:?}: {hz} Hz, expected {}",
            rates[i]
        );
    }

    // Stop the plant: every stream goes stale (the dGPS after its 1 s maximum age). IMU 1's
    // folder goes with the plant, so its polls fail: stale after 0.1 s, then past its garbage
    // limit (20 failed polls) after 0.2 s; either way lost once.
    // SAFETY: signalling our own child.
    unsafe { libc::kill(child.0.id() as i32, libc::SIGTERM) };
    let _ = child.0.wait();
    let stopped = watch(&receivers, &mut dogs, 1.3);
    for (i, s) in STREAMS.iter().enumerate() {
        let lost_as_expected = match stopped[i].health {
            Some(StreamHealth::Lost(LostReason::Stale { .. })) => true,
            Some(StreamHealth::Lost(LostReason::Garbage { .. })) => *s == Stream::Imu1,
            _ => false,
        };
        assert!(lost_as_expected, "{s:?}: {:?}", stopped[i]);
        assert_eq!(dogs[i].losses(), 1, "{s:?}");
    }
    assert_eq!(receivers.dropped(), 0);
    let imu1_dir = devices.imu1.as_ref().expect("[imu1]").path.clone();
    assert!(!imu1_dir.exists(), "{} left behind", imu1_dir.display());
    receivers.stop();
}

/// A Kalman-feedback hw run needs both accelerometers: without `[imu1]` (or `[imu2]`) in the
/// devices file `rig run` refuses before opening anything (exit 2), naming the missing key.
#[test]
fn kalman_feedback_on_hw_refuses_a_devices_file_without_both_imus() {
    let dir = common::scratch("rt_receivers_kf_refusal");
    let root = common::repo_root();
    let experiment = dir.join("kf.toml");
    let text = format!(
        "name = \"kf\"\nprofile = \"{}\"\nrig = \"{}\"\ncontroller = \"catenary\"\n\
         feedback = \"dgps-kf\"\nseed = 1\nduration_s = 2.0\n",
        root.join("profiles/waves/heave-only.csv").display(),
        root.join("profiles/rig.toml").display()
    );
    std::fs::write(&experiment, text).unwrap();
    let cases = [
        ("[surrogate]\nlisten = \"127.0.0.1:9\"\n", "imu1"),
        (
            "[surrogate]\nlisten = \"127.0.0.1:9\"\n[imu1]\npath = \"/nonexistent/iio\"\n",
            "imu2",
        ),
        (
            "[surrogate]\nlisten = \"127.0.0.1:9\"\n[imu2]\nport = \"/dev/null\"\nbaud = 115200\n",
            "imu1",
        ),
    ];
    for (i, (devices_text, missing)) in cases.iter().enumerate() {
        let devices = dir.join(format!("devices{i}.toml"));
        std::fs::write(&devices, devices_text).unwrap();
        let out = dir.join(format!("results{i}"));
        let run = common::run_hw(&experiment, &devices, &out, &["--quiet"]);
        let stderr = common::stderr(&run);
        assert_eq!(run.status.code(), Some(2), "{stderr}");
        assert!(stderr.contains(&format!("`{missing}`")), "{stderr}");
        assert!(stderr.contains("dgps-kf"), "{stderr}");
        assert!(stderr.contains("Kalman"), "{stderr}");
    }
}

/// End to end: `rig plant` plus a `mocap-derated-kf` hw run. Both accelerometers arrive, so the
/// Kalman filter is fed IMU 1 (no longer the `unwrap_or(0.0)` zero): `acc1_mps2` is a finite,
/// small vertical acceleration on nearly every tick, as `acc2_mps2` is.
#[test]
fn a_kalman_hw_run_against_rig_plant_receives_imu1() {
    let dir = common::scratch("rt_receivers_kf_hw");
    let devices = dir.join("devices.toml");
    let child = Command::new(env!("CARGO_BIN_EXE_rig"))
        .args(["plant", "--quiet", "--duration", "30", "--devices-out"])
        .arg(&devices)
        .current_dir(common::repo_root())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let _plant = ChildGuard(child);
    let start = Instant::now();
    while !devices.exists() {
        assert!(start.elapsed() < Duration::from_secs(15), "no devices file");
        std::thread::sleep(Duration::from_millis(20));
    }
    let root = common::repo_root();
    let experiment = dir.join("kf.toml");
    let text = format!(
        "name = \"kf-hw\"\nprofile = \"{}\"\nrig = \"{}\"\ncontroller = \"catenary\"\n\
         feedback = \"mocap-derated-kf\"\nseed = 5\nduration_s = 3.0\n",
        root.join("profiles/waves/heave-only.csv").display(),
        root.join("profiles/rig.toml").display()
    );
    std::fs::write(&experiment, text).unwrap();
    let out = dir.join("results");
    let run = common::run_hw(&experiment, &devices, &out, &["--quiet"]);
    let stdout = common::stdout(&run);
    assert_eq!(
        run.status.code(),
        Some(0),
        "{stdout}\n{}",
        common::stderr(&run)
    );
    let samples = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().path().join("samples.csv"))
        .find(|p| p.is_file())
        .expect("a run folder with samples.csv");
    let text = std::fs::read_to_string(samples).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let column = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (acc1, acc2) = (column("acc1_mps2"), column("acc2_mps2"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let values = |i: usize| -> Vec<f64> {
        rows.iter()
            .filter_map(|r| r.get(i).and_then(|c| c.parse::<f64>().ok()))
            .filter(|v| v.is_finite())
            .collect()
    };
    let (a1, a2) = (values(acc1), values(acc2));
    assert!(rows.len() >= 300, "{} ticks", rows.len());
    assert!(
        a1.len() >= rows.len() * 95 / 100,
        "acc1 on {} of {} ticks",
        a1.len(),
        rows.len()
    );
    assert!(
        a2.len() >= rows.len() * 95 / 100,
        "acc2 on {} of {} ticks",
        a2.len(),
        rows.len()
    );
    // Vertical acceleration of the heaving platform (heave-only profile): well under 1 g, and
    // IMU 1 is not a constant (its noise alone is 0.02 m/s²).
    assert!(a1.iter().all(|v| v.abs() < 5.0), "acc1 out of range");
    let mean = a1.iter().sum::<f64>() / a1.len() as f64;
    let var = a1.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / a1.len() as f64;
    assert!(var.sqrt() > 0.005, "acc1 σ {} m/s²: not live", var.sqrt());
}
