//! # `rig plant`: the simulated plant as a real-time process
//!
//! A [`SampleSource`] (the simulated plant, [`PlantSource`], or the deterministic [`FakeSource`]) is advanced on
//! a periodic loop ([`crate::rt`]: absolute deadlines, 1 kHz by default) on its own thread; each
//! tick advances the source by the periods elapsed since the previous tick and puts every sample
//! it produced on its wire ([`Wires`]): surrogate datagrams and NatNet frames over loopback UDP,
//! UBX-NAV-RELPOSNED and MIP on pseudo-terminals. Before the loop starts, the process writes a
//! devices file ([`crate::devices`]) that points at those wires, for `rig run --backend hw`.
//!
//! Overruns are skipped ([`crate::rt::Overrun::Skip`]): a late tick advances the source by the
//! whole elapsed time, so source time stays locked to the wall clock (samples due in the gap go
//! out together, late). The loop runs on [`crate::rt::Clock`]'s [`MonotonicClock`] and counts
//! misses by [`crate::rt::Lateness::is_miss`], as every other loop of the rig.
//!
//! ## CAN drives
//!
//! With [`CanNodes`] attached ([`Wires::attach_can`]), the spool and three slider drives are
//! CiA 402 nodes on an SLCAN pseudo-terminal ([`can_nodes`]); the devices file gains `[can]`.
//! Every tick, before [`SampleSource::advance`], the drives get the source's
//! [`SampleSource::drive_state`], handle the host's frames, and their commands go to
//! [`SampleSource::command_drives`]. A drive not enabled holds ([`PlantSource`]: sliders where
//! they are, the spool with its balancing torque; the fake source ignores commands).
//!
//! IMU 1 (Linux IIO) is a sysfs-like device folder in a temporary directory the wires own
//! (removed when the loop ends), see [`wires`].

pub mod can_nodes;
pub mod plant_source;
pub mod source;
pub mod wires;

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use serde::Serialize;

pub use crate::msg::SensorBatch;
pub use can_nodes::{CanNodes, DriveBus, DriveUnits};
pub use plant_source::PlantSource;
pub use source::{
    DriveCommands, DriveState, FakeSource, SampleSource, SliderTarget, SourceError, SpoolTarget,
};
pub use wires::{WireCounters, WireSetup, Wires};

use crate::rt::{
    self, LoopConfig, LoopEnd, LoopSummary, MonotonicClock, Overrun, RealtimeOptions,
    RealtimeOutcome, ShutdownFlag, TickControl,
};

/// How the plant process runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantProcessConfig {
    /// Loop rate, Hz (1000 or 100 in practice).
    pub rate_hz: f64,
    /// Stop after this long, s (None: until SIGINT/SIGTERM/SIGHUP).
    pub duration_s: Option<f64>,
    /// Real-time privileges to ask for.
    pub realtime: RealtimeOptions,
}

/// What the process did.
#[derive(Debug, Clone, Serialize)]
pub struct PlantProcessReport {
    /// The loop's timing.
    pub timing: LoopSummary,
    /// The privileges obtained.
    pub realtime: RealtimeOutcome,
    /// What went over the wires.
    pub wires: WireCounters,
    /// Source time at the end, s.
    pub source_time_s: f64,
    /// Why the source stopped, if it did.
    pub source_error: Option<String>,
}

impl PlantProcessReport {
    /// Why the process stopped.
    pub fn end(&self) -> LoopEnd {
        self.timing.end
    }
}

/// The loop's progress, readable from another thread (for progress display).
#[derive(Debug, Clone, Default)]
pub struct Progress(Arc<AtomicU64>);

impl Progress {
    /// The deadline index of the latest tick (periods since the start).
    pub fn periods(&self) -> u64 {
        self.0.load(Ordering::Relaxed)
    }
}

/// Starts the loop thread: it applies the real-time options, runs until the duration, a source
/// error or `shutdown`, and returns the report.
pub fn spawn<S: SampleSource + Send + 'static>(
    config: PlantProcessConfig,
    mut source: S,
    mut wires: Wires,
    shutdown: ShutdownFlag,
) -> std::io::Result<(std::thread::JoinHandle<PlantProcessReport>, Progress)> {
    let mut loop_config = LoopConfig::at_rate_hz(config.rate_hz);
    loop_config.overrun = Overrun::Skip;
    // The duration is wall time: stop at the first tick at or past it (skipped deadlines count).
    let end_ns = config
        .duration_s
        .map(|d| (d * rt::NANOS_PER_S as f64).round() as u64);
    let period_s = loop_config.period_ns as f64 / rt::NANOS_PER_S as f64;
    let progress = Progress::default();
    let ticks = progress.clone();
    let handle = std::thread::Builder::new()
        .name("rig-plant".into())
        .spawn(move || {
            let realtime = rt::sched::apply(&config.realtime);
            let mut batch = SensorBatch::default();
            let mut error = None;
            let report = rt::run_loop(&MonotonicClock::new(), loop_config, &shutdown, |tick| {
                ticks.0.store(tick.index, Ordering::Relaxed);
                batch.clear();
                if let Some(can) = wires.can_mut() {
                    let state = source.drive_state().unwrap_or_default();
                    let commands = can.service(source.time_s(), &state);
                    source.command_drives(&commands);
                }
                // Tick 0 emits the samples due at t = 0; later ticks advance by elapsed periods.
                let dt_s = if tick.index == 0 {
                    0.0
                } else {
                    tick.periods as f64 * period_s
                };
                if let Err(e) = source.advance(dt_s, &mut batch) {
                    error = Some(e.to_string());
                    return TickControl::Stop;
                }
                wires.send(&batch);
                if end_ns.is_some_and(|end| tick.since_start_ns >= end) {
                    TickControl::Stop
                } else {
                    TickControl::Continue
                }
            });
            PlantProcessReport {
                timing: report.summary(),
                realtime,
                wires: wires.counters(),
                source_time_s: source.time_s(),
                source_error: error,
            }
        })?;
    Ok((handle, progress))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::datagram;
    use std::time::Duration;

    #[test]
    fn the_process_sends_datagrams_to_its_devices_file_addresses() {
        let wires = Wires::open(&WireSetup {
            uav_body_id: 1,
            reel_body_id: 2,
            ..WireSetup::default()
        })
        .unwrap();
        let devices = wires.devices();
        let rx = std::net::UdpSocket::bind(devices.surrogate.as_ref().unwrap().listen).unwrap();
        rx.set_read_timeout(Some(Duration::from_secs(2))).unwrap();
        let config = PlantProcessConfig {
            rate_hz: 1000.0,
            duration_s: Some(0.2),
            realtime: RealtimeOptions::default(),
        };
        let (handle, _) = spawn(config, FakeSource::new(1), wires, ShutdownFlag::new()).unwrap();
        let mut buf = [0u8; 64];
        let n = rx.recv(&mut buf).unwrap();
        let first = datagram::decode(&buf[..n]).unwrap();
        assert_eq!(first.sequence, 0);
        let report = handle.join().unwrap();
        assert_eq!(report.end(), LoopEnd::Finished);
        assert!(report.timing.ticks + report.timing.skipped_periods >= 201);
        // The loop stops at the first tick at or past 0.2 s (later if the last deadlines were
        // skipped on a loaded machine); the source sent every 100 Hz sample up to its time.
        let t = report.source_time_s;
        assert!((0.2 - 1e-9..0.3).contains(&t), "{report:?}");
        let expected = (t * 100.0 + 1e-6).floor() as u64 + 1;
        assert!(
            report.wires.surrogate_sent.abs_diff(expected) <= 1,
            "{report:?}"
        );
        assert!(report.source_error.is_none());
    }
}
