//! The hardware backend: the runner's [`Backend`] over the links of a devices file
//! (`rig run --backend hw --devices FILE`), run on the real-time clock
//! ([`super::clock::MonotonicClock`], absolute deadlines).
//!
//! Sensors come from the receiver threads of [`crate::devices::receive`]: every tick drains the
//! channel and keeps the latest surrogate datagram, the latest MoCap frame with both rigid bodies,
//! every dGPS message and the latest IMU 2 sample, mapped into the sample types the simulated
//! backend yields. Times are on the run clock: seconds since the first [`Backend::advance`]
//! (≈ tick 0), taken from each sample's monotonic receive time. Samples received before the run
//! started are stamped 0.
//!
//! Each opened stream has a [`StreamWatchdog`] (limits from the devices file's `[watchdog]`).
//! A lost relative-position stream (MoCap, dGPS) simply stops yielding readings, so the
//! supervisor's stale-relative-position stop takes over (a controlled stop to neutral). A lost
//! surrogate or IMU 2 stream ends the tick with an error: the runner stops with "plant diverged /
//! device failed" and names the stream and reason.
//!
//! Not yet (issue 4): the actuators. `rig plant` does not provide CAN nodes yet, so the devices
//! file's `[can]` section is optional and, when present, refused with a clear message (the
//! CANopen master is not wired into this backend yet). Without `[can]` the slider setpoints and
//! spool demand are recorded only (see [`HwBackend::commands_logged`]); the reel reports its
//! initial length (the rig file's, as the simulated backend starts) and zero speed, the sliders
//! report their setpoints, and there is no ground truth. IMU 1 (IIO) is not received yet; IMU 2's
//! sensor frame is taken as the platform frame (mounted aligned).
//!
//! Frames and units: world z up, metres, radians, seconds; dGPS NED as received (north = world
//! +x, east = world −y, down = world −z, converted by the feedback stage).

use std::path::PathBuf;

use super::execute::{ExperimentError, PreparedRun, ResolvedRun, RigBuilder};
use super::seams::{
    Actuation, Backend, DgpsReading, MocapReading, Readings, ReelState, SurrogateReading, Truth,
};
use super::sim::SimBuilder;
use super::spec::FaultSpec;
use crate::devices::receive::{Input, Received, Receivers};
use crate::devices::{DevicesFile, Stream};
use crate::rt::{Clock as _, MonotonicClock, NANOS_PER_S, Nanos, StreamHealth, StreamWatchdog};

/// The receive channel's capacity (samples): about one second of every stream.
const CHANNEL_CAPACITY: usize = 1024;

/// The streams the backend receives, in the order they are opened.
const RECEIVED: [Stream; 4] = [Stream::Surrogate, Stream::Mocap, Stream::Dgps, Stream::Imu2];

/// Builds a run's parts for the hardware backend: the models and controllers as
/// [`SimBuilder`] builds them, the backend over the devices file's links.
#[derive(Debug, Clone)]
pub struct HwBuilder {
    /// The devices file (validated).
    pub devices: DevicesFile,
    /// Where it was read from (for messages and `config.toml`).
    pub devices_path: PathBuf,
}

fn setup(run: &ResolvedRun, reason: String) -> ExperimentError {
    ExperimentError::Setup {
        path: run.experiment_path.clone(),
        reason,
    }
}

impl RigBuilder for HwBuilder {
    fn prepare(&self, run: &ResolvedRun) -> Result<PreparedRun, ExperimentError> {
        let devices = self.devices_path.display();
        if self.devices.can.is_some() {
            return Err(setup(
                run,
                format!(
                    "{devices}: [can]: the hw backend does not drive the CAN actuators yet; \
                     remove the section to run with the actuators logged only"
                ),
            ));
        }
        self.devices
            .require(Stream::Surrogate)
            .map_err(|e| setup(run, format!("{devices}: {e}")))?;
        let mut prepared = SimBuilder.prepare(run)?;
        let initial_reel = initial_reel(prepared.backend.as_mut(), run)?;
        let streams: Vec<Stream> = RECEIVED
            .into_iter()
            .filter(|s| self.devices.require(*s).is_ok())
            .collect();
        let receivers = Receivers::open(&self.devices, &streams, CHANNEL_CAPACITY)
            .map_err(|e| setup(run, format!("{devices}: opening the device links: {e}")))?;
        prepared.backend = Box::new(HwBackend::new(
            receivers,
            &self.devices,
            &streams,
            initial_reel,
        ));
        if let Ok(table) = toml::Table::try_from(&self.devices) {
            prepared
                .resolved
                .insert("devices".into(), toml::Value::Table(table));
        }
        Ok(prepared)
    }
}

/// The reel's state at the start, from one tick of the simulated backend the builder made.
fn initial_reel(sim: &mut dyn Backend, run: &ResolvedRun) -> Result<ReelState, ExperimentError> {
    let mut readings = Readings::default();
    let dt = run.experiment.rates.tick_period_s();
    sim.advance(dt, &Actuation::default(), &mut readings)
        .map_err(|e| setup(run, format!("the initial reel state: {e}")))?;
    Ok(ReelState {
        spool_speed_mps: 0.0,
        motor_current_a: 0.0,
        drive_fault: false,
        ..readings.reel
    })
}

/// One opened stream and its watchdog.
#[derive(Debug)]
struct Watched {
    stream: Stream,
    watchdog: StreamWatchdog,
}

/// The runner's backend over real device links (see the module docs).
#[derive(Debug)]
pub struct HwBackend {
    receivers: Option<Receivers>,
    clock: MonotonicClock,
    start_ns: Option<Nanos>,
    watched: Vec<Watched>,
    reel: ReelState,
    commands_logged: u64,
    last_command: Actuation,
}

impl HwBackend {
    /// A backend over running `receivers` of `streams`, the reel held at `initial_reel`.
    pub fn new(
        receivers: Receivers,
        devices: &DevicesFile,
        streams: &[Stream],
        initial_reel: ReelState,
    ) -> Self {
        let clock = MonotonicClock::new();
        let now = clock.now();
        let watched = streams
            .iter()
            .map(|&stream| Watched {
                stream,
                watchdog: devices.watchdog.watchdog(stream, now),
            })
            .collect();
        HwBackend {
            receivers: Some(receivers),
            clock,
            start_ns: None,
            watched,
            reel: initial_reel,
            commands_logged: 0,
            last_command: Actuation::default(),
        }
    }

    /// Actuator commands recorded without a CAN bus (one per tick).
    pub fn commands_logged(&self) -> u64 {
        self.commands_logged
    }

    /// The last actuator command.
    pub fn last_command(&self) -> Actuation {
        self.last_command
    }

    fn run_time_s(&self, t_ns: Nanos) -> f64 {
        let start = self.start_ns.unwrap_or(t_ns);
        t_ns.saturating_sub(start) as f64 / NANOS_PER_S as f64
    }

    fn watchdog(&mut self, stream: Stream) -> Option<&mut StreamWatchdog> {
        self.watched
            .iter_mut()
            .find(|w| w.stream == stream)
            .map(|w| &mut w.watchdog)
    }

    fn take(&mut self, item: Received, out: &mut Readings) {
        let t_s = self.run_time_s(item.t_ns);
        let stream = item.input.stream();
        if let Some(w) = self.watchdog(stream) {
            w.good(item.t_ns);
        }
        map_input(t_s, item.input, out);
    }

    /// Checks every watchdog: `Err` for a lost surrogate or IMU 2 stream; a lost MoCap or dGPS
    /// stream drops its readings this tick (the supervisor's stale-position stop).
    fn check(&mut self, now_ns: Nanos, out: &mut Readings) -> Result<(), String> {
        let Some(receivers) = self.receivers.as_ref() else {
            return Err("the device links are closed".into());
        };
        for w in &mut self.watched {
            w.watchdog
                .set_garbage_since_good(receivers.garbage_since_good(w.stream));
            let StreamHealth::Lost(reason) = w.watchdog.check(now_ns) else {
                continue;
            };
            match w.stream {
                Stream::Mocap => out.mocap = None,
                Stream::Dgps => out.dgps.clear(),
                stream => {
                    return Err(format!("device `{}` lost: {reason:?}", stream.key()));
                }
            }
        }
        Ok(())
    }
}

/// Maps one decoded sample into the tick's readings (latest wins; every dGPS message kept).
fn map_input(t_s: f64, input: Input, out: &mut Readings) {
    match input {
        Input::Surrogate(s) => {
            out.surrogate = Some(SurrogateReading {
                load_n: s.load_n,
                arrival_angle_rad: s.arrival_angle_rad,
            });
        }
        Input::Mocap(m) => {
            if let (Some(uav_m), Some(reel_exit_m)) = (m.uav_m, m.reel_exit_m) {
                out.mocap = Some(MocapReading {
                    capture_time_s: t_s,
                    uav_m,
                    reel_exit_m,
                });
            }
        }
        Input::Dgps(d) => out.dgps.push(DgpsReading {
            arrival_time_s: t_s,
            itow_ms: d.itow_ms,
            rel_ned_m: [d.rel_n_m, d.rel_e_m, d.rel_d_m],
            valid: d.rel_pos_valid && d.gnss_fix_ok,
        }),
        Input::Imu2(f) => out.imu2 = Some(f),
    }
}

impl Backend for HwBackend {
    fn advance(
        &mut self,
        _dt_s: f64,
        command: &Actuation,
        out: &mut Readings,
    ) -> Result<(), String> {
        let now = self.clock.now();
        self.start_ns.get_or_insert(now);
        // Without CAN the command is recorded only (module docs).
        self.last_command = *command;
        self.commands_logged += 1;
        out.clear();
        while let Some(item) = self.receivers.as_ref().and_then(Receivers::try_next) {
            self.take(item, out);
        }
        out.reel = self.reel;
        out.sliders_m = command.slider_setpoints_m;
        self.check(now, out)
    }

    fn truth(&self) -> Option<Truth> {
        None
    }

    fn inject(&mut self, _fault: &FaultSpec) -> Result<(), String> {
        Err("faults are injected only into the simulated backend".into())
    }

    fn surrogate_arrivals(&self) -> Option<crate::rt::ArrivalStamp> {
        self.receivers.as_ref().map(Receivers::surrogate_arrival)
    }
}

impl Drop for HwBackend {
    fn drop(&mut self) {
        if let Some(r) = self.receivers.take() {
            r.stop();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::datagram::SurrogateSample;

    #[test]
    fn maps_surrogate_and_imu2() {
        let mut out = Readings::default();
        let s = SurrogateSample {
            sequence: 1,
            sender_time_ns: 0,
            load_n: 3.5,
            arrival_angle_rad: 0.25,
            status: 0,
        };
        map_input(0.5, Input::Surrogate(s), &mut out);
        assert_eq!(
            out.surrogate,
            Some(SurrogateReading {
                load_n: 3.5,
                arrival_angle_rad: 0.25
            })
        );
        map_input(0.6, Input::Imu2([0.0, 0.0, 9.8]), &mut out);
        assert_eq!(out.imu2, Some([0.0, 0.0, 9.8]));
    }

    #[test]
    fn mocap_without_both_bodies_is_skipped() {
        let mut out = Readings::default();
        let m = crate::devices::receive::MocapInput {
            frame_number: 1,
            timestamp_s: 0.0,
            uav_m: Some([1.0, 0.0, 2.0]),
            reel_exit_m: None,
        };
        map_input(0.1, Input::Mocap(m), &mut out);
        assert_eq!(out.mocap, None);
        let m = crate::devices::receive::MocapInput {
            reel_exit_m: Some([0.0, 0.0, 0.5]),
            ..m
        };
        map_input(0.2, Input::Mocap(m), &mut out);
        let got = out.mocap.expect("both bodies");
        assert_eq!(got.capture_time_s, 0.2);
        assert_eq!(got.uav_m, [1.0, 0.0, 2.0]);
        assert_eq!(got.reel_exit_m, [0.0, 0.0, 0.5]);
    }

    fn loopback_devices() -> DevicesFile {
        let any = "127.0.0.1:0".parse().unwrap();
        DevicesFile {
            surrogate: Some(crate::devices::SurrogateLink { listen: any }),
            mocap: Some(crate::devices::MocapLink {
                listen: any,
                multicast_group: None,
                interface: None,
                uav_body_id: 1,
                reel_body_id: 2,
            }),
            ..DevicesFile::default()
        }
    }

    fn backend(streams: &[Stream]) -> HwBackend {
        let devices = loopback_devices();
        let receivers = Receivers::open(&devices, streams, 16).expect("loopback sockets");
        let reel = ReelState {
            length_m: 4.5,
            ..ReelState::default()
        };
        HwBackend::new(receivers, &devices, streams, reel)
    }

    #[test]
    fn a_silent_surrogate_ends_the_run_once_its_watchdog_expires() {
        let mut hw = backend(&[Stream::Surrogate]);
        let command = Actuation {
            slider_setpoints_m: [2.0, 2.1, 2.2],
            ..Actuation::default()
        };
        let mut out = Readings::default();
        hw.advance(0.01, &command, &mut out)
            .expect("waiting, not lost");
        assert_eq!(out.reel.length_m, 4.5);
        assert_eq!(out.sliders_m, [2.0, 2.1, 2.2]);
        assert_eq!(hw.commands_logged(), 1);
        // The default surrogate limit is 0.1 s.
        std::thread::sleep(std::time::Duration::from_millis(150));
        let err = hw.advance(0.01, &command, &mut out).unwrap_err();
        assert!(err.contains("surrogate"), "{err}");
        assert!(hw.truth().is_none());
    }

    #[test]
    fn a_silent_mocap_only_drops_its_readings() {
        let mut hw = backend(&[Stream::Mocap]);
        let mut out = Readings::default();
        std::thread::sleep(std::time::Duration::from_millis(150));
        hw.advance(0.01, &Actuation::default(), &mut out)
            .expect("the supervisor stops on stale MoCap, not the backend");
        assert_eq!(out.mocap, None);
    }
}
