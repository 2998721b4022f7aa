//! The receiving side the hw backend will use, against `rig plant`: receiver threads from the
//! devices file, a 100 Hz `rig::rt` loop draining them into one watchdog per stream. Every stream
//! must be good at its rate while the plant runs, and lost (stale) soon after it stops.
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

const STREAMS: [Stream; 4] = [Stream::Surrogate, Stream::Mocap, Stream::Dgps, Stream::Imu2];

/// Per stream: samples received, ticks lost, last health.
#[derive(Debug, Clone, Copy, Default)]
struct Tally {
    samples: u64,
    lost_ticks: u64,
    health: Option<StreamHealth>,
}

/// Drains `receivers` into `dogs` on a 100 Hz loop for `seconds`.
fn watch(receivers: &Receivers, dogs: &mut [StreamWatchdog; 4], seconds: f64) -> [Tally; 4] {
    let clock = MonotonicClock::new();
    let config = LoopConfig {
        max_ticks: Some((seconds * 100.0) as u64),
        ..LoopConfig::at_rate_hz(100.0)
    };
    let mut tally = [Tally::default(); 4];
    let report = run_loop(&clock, config, &ShutdownFlag::new(), |_| {
        let t = clock.now();
        while let Some(r) = receivers.try_next() {
            let i = STREAMS.iter().position(|s| *s == r.input.stream()).unwrap();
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
    let rates = [100.0, 120.0, 4.0, 100.0];
    for (i, s) in STREAMS.iter().enumerate() {
        let hz = running[i].samples as f64 / 2.0;
        assert!(
            (hz - rates[i]).abs() <= 0.2 * rates[i] + 0.5,
            "{s:?}: {hz} Hz, expected {}",
            rates[i]
        );
    }

    // Stop the plant: every stream goes stale (the dGPS after its 1 s maximum age).
    // SAFETY: signalling our own child.
    unsafe { libc::kill(child.0.id() as i32, libc::SIGTERM) };
    let _ = child.0.wait();
    let stopped = watch(&receivers, &mut dogs, 1.3);
    for (i, s) in STREAMS.iter().enumerate() {
        assert!(
            matches!(
                stopped[i].health,
                Some(StreamHealth::Lost(LostReason::Stale { .. }))
            ),
            "{s:?}: {:?}",
            stopped[i]
        );
        assert_eq!(dogs[i].losses(), 1, "{s:?}");
    }
    assert_eq!(receivers.dropped(), 0);
    receivers.stop();
}
