//! The hardware backend: the runner's [`Backend`] over the links of a devices file
//! (`rig run --backend hw --devices FILE`), run on the real-time clock
//! ([`crate::rt::RunClock`], absolute deadlines).
//!
//! Sensors come from the receiver threads of [`crate::devices::receive`], already in the rig's
//! vocabulary ([`crate::msg::Reading`]): every tick drains the channel, stamps each sample and
//! places it with [`Readings::push`] (the latest surrogate datagram, the latest MoCap frame with
//! both rigid bodies, every dGPS message, the latest IMU 1 and IMU 2 samples). Times are on the
//! run clock: seconds since the first [`Sensors::read`] (≈ tick 0), taken from each sample's
//! monotonic receive time ([`crate::msg::Reading::stamped`]; the origin lives here, the one
//! place that knows when the run started). Samples received before the run started are stamped 0.
//!
//! Each opened stream has a [`StreamWatchdog`] (limits from the devices file's `[watchdog]`).
//! A lost relative-position stream (MoCap, dGPS) simply stops yielding readings, so the
//! supervisor's stale-relative-position stop takes over (a controlled stop to neutral). A lost
//! surrogate, IMU 1 or IMU 2 stream ends the tick with a [`DeviceError::Lost`] naming the stream: the
//! runner stops with `StopReason::DeviceLost` (`device-lost`, exit 3).
//!
//! Actuators ([`can`]): with a `[can]` table the spool and the three slider drives are commanded
//! over CANopen (CiA 402) every tick and read back (reel length, line speed, motor current,
//! slider positions, drive faults); see the [`can`] module docs. [`Sensors::read`] only
//! receives (frames, feedback); the tick's final command goes out in [`Actuators::actuate`], which
//! the runner calls as soon as the controller and the supervisor have decided it, so the spool
//! command follows the datagrams of the same tick (the datagram-to-command latency). Without `[can]` the slider
//! setpoints and spool demand are recorded only (see [`HwBackend::commands_logged`]) and the run
//! starts with the warning note "actuators log-only: the devices file has no [can]"; the reel then
//! reports its initial length (the one the simulated plant would start with, from the shared
//! model assembly [`super::assembly::assemble`]: the hardware backend never builds the simulator) and
//! zero speed, and the sliders report the last setpoints sent (the initial pose's before the
//! first). There is no ground truth. The guide-arm departure
//! angle γ has no wire: the backend reports `None` (not measured; no report column reads it).
//! IMU 1 (Linux IIO, `[imu1]`) and IMU 2 (MIP, `[imu2]`): each sensor frame is taken as the
//! platform frame. A run whose feedback uses the Kalman filter (`mocap-derated-kf`, `dgps-kf`)
//! needs both accelerometers: [`HwBuilder::prepare`] refuses it (a setup error, exit 2) when the
//! devices file lacks `[imu1]` or `[imu2]`, rather than feeding the filter zero acceleration.
//! A catenary run on MoCap feedback (`mocap`, `mocap-derated-kf`) needs `[mocap]` (exit 2
//! naming `mocap`); every `[mocap]` states its stream's `up_axis` (the devices file is refused
//! without it), and the receivers hand over world-frame positions
//! ([`crate::devices::mocap_frame`]).
//!
//! Links open when the run starts ([`Lifecycle::start`], before tick 0: the CAN start-up first,
//! then the receivers) and close when the backend is dropped at the run's end (the drives are
//! left disabled first), so the runs of a campaign, all prepared before the first starts, each
//! bind the ports in turn.
//!
//! Frames and units: world z up, metres, radians, seconds; dGPS NED as received (north = world
//! +x, east = world −y, down = world −z, converted by the feedback stage).

pub mod can;

use std::path::PathBuf;

use self::can::{AnyBus, CanActuators, CanPlan, TickStamp};
use super::assembly::assemble;
use super::execute::{ExperimentError, PreparedRun, ResolvedRun, RigBuilder, RunFolder};
use super::seams::{
    Actuators, Backend, DeviceError, FaultInjection, Lifecycle, NoteKind, RealTimeReport, Sensors,
    SteppedPlant,
};
use super::spec::FeedbackKind;
use crate::devices::capture::CapturingBus;
use crate::devices::receive::{RECEIVED, Received, Receivers};
use crate::devices::{DevicesFile, Stream};
use crate::msg::{Actuation, GroundTruth, Readings, ReelReading, SensorStream};
use crate::rt::{
    Clock as _, MonotonicClock, NANOS_PER_S, Nanos, RealTimeSetup, RunClock, StreamHealth,
    StreamWatchdog,
};

/// The receive channel's capacity (samples): about one second of every stream.
const CHANNEL_CAPACITY: usize = 1024;

/// The warning note of a run without `[can]`.
pub const LOG_ONLY_WARNING: &str = "actuators log-only: the devices file has no [can]";

/// Builds a run's parts for the hardware backend: the models from the shared assembly
/// ([`super::assembly::assemble`]), the backend over the devices file's links, on the real-time
/// run clock ([`RunClock`], `[realtime]` applied).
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
        self.devices
            .require(Stream::Surrogate)
            .map_err(|e| setup(run, format!("{devices}: {e}")))?;
        require_accelerometers(&self.devices, run.experiment.feedback)
            .map_err(|e| setup(run, format!("{devices}: {e}")))?;
        let uses_relative_position = run.experiment.controller.uses_relative_position();
        if uses_relative_position {
            require_mocap(&self.devices, run.experiment.feedback)
                .map_err(|e| setup(run, format!("{devices}: {e}")))?;
        }
        let can = match &self.devices.can {
            Some(c) => Some(
                CanPlan::new(
                    c,
                    run.experiment.controller,
                    run.experiment.rates.tick_period_s(),
                )
                .map_err(|e| setup(run, format!("{devices}: {e}")))?,
            ),
            None => None,
        };
        // The models as the simulation builds them; the simulator itself is never built.
        let models = assemble(run)?;
        let initial_reel = ReelReading {
            length_m: models.initial_length_m,
            ..ReelReading::default()
        };
        let initial_sliders = models
            .plant_mechanism
            .inverse(&models.initial_target)
            .map(|ik| ik.sliders_m)
            .map_err(|e| setup(run, format!("the initial pose: {e}")))?;
        let streams: Vec<Stream> = RECEIVED
            .into_iter()
            .filter(|s| self.devices.require(*s).is_ok())
            .collect();
        let links = HwLinks {
            devices: self.devices.clone(),
            devices_path: self.devices_path.clone(),
            streams,
            can,
        };
        let folder = RunFolder::default();
        let backend = HwBackend::new(links, initial_reel)
            .with_realtime(&run.experiment.realtime)
            .holding_sliders(initial_sliders)
            .capturing_into(folder.clone());
        let mut prepared = models.into_prepared(Box::new(backend), folder);
        if let Ok(table) = toml::Table::try_from(&self.devices) {
            prepared
                .models
                .resolved
                .insert("devices".into(), toml::Value::Table(table));
        }
        Ok(prepared)
    }
}

/// A Kalman-filter feedback (`mocap-derated-kf`, `dgps-kf`) fuses both accelerometers: an
/// error naming the missing `[imu1]` or `[imu2]` section and why.
fn require_accelerometers(devices: &DevicesFile, feedback: FeedbackKind) -> Result<(), String> {
    if feedback == FeedbackKind::Mocap {
        return Ok(());
    }
    for stream in [Stream::Imu1, Stream::Imu2] {
        if devices.require(stream).is_err() {
            return Err(format!(
                "`{}`: feedback `{}` fuses both accelerometers (IMU 1 and IMU 2) in the Kalman \
                 filter, but the devices file has no [{}] section (without it the filter would \
                 be fed zero acceleration)",
                stream.key(),
                feedback.as_str(),
                stream.key()
            ));
        }
    }
    Ok(())
}

/// A controller on MoCap feedback (`mocap`, `mocap-derated-kf`; the catenary controller, the
/// one that uses the relative position) needs `[mocap]` with its frame: an error naming the
/// missing section, or the missing `mocap.up_axis` (for a devices file that was not loaded
/// through [`DevicesFile::load`], which already refuses it).
fn require_mocap(devices: &DevicesFile, feedback: FeedbackKind) -> Result<(), String> {
    if feedback == FeedbackKind::DgpsKf {
        return Ok(());
    }
    let Some(link) = &devices.mocap else {
        return Err(format!(
            "`mocap`: feedback `{}` uses the MoCap positions, but the devices file has no \
             [mocap] section",
            feedback.as_str()
        ));
    };
    link.stream_to_world()
        .map(|_| ())
        .map_err(|e| e.to_string())
}

/// What a hardware run opens when it starts.
#[derive(Debug, Clone)]
pub struct HwLinks {
    /// The devices file (validated).
    pub devices: DevicesFile,
    /// Where it was read from (messages).
    pub devices_path: PathBuf,
    /// The sensor streams to receive.
    pub streams: Vec<Stream>,
    /// The actuators' plan, when the file has `[can]`.
    pub can: Option<CanPlan>,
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
    links: HwLinks,
    bus: Option<AnyBus>,
    started: bool,
    receivers: Option<Receivers>,
    can: Option<CanActuators<CapturingBus<AnyBus>>>,
    clock: MonotonicClock,
    start_ns: Option<Nanos>,
    watched: Vec<Watched>,
    reel: ReelReading,
    commands_logged: u64,
    last_command: Actuation,
    newest_datagram_ns: Option<Nanos>,
    notes: Vec<(NoteKind, String)>,
    /// The surrogate's arrival stamp: made here, before the links open at the run's start, so
    /// that the run clock can follow it.
    surrogate_arrivals: crate::rt::ArrivalStamp,
    /// The run clock (absolute deadlines, phase-locked to the surrogate where it is received).
    run_clock: RunClock,
    /// The run folder the links write their raw wire captures into when they open
    /// ([`HwBackend::capturing_into`]).
    run_folder: RunFolder,
}

impl HwBackend {
    /// A backend that opens `links` when the run starts; the reel (without CAN) is held at
    /// `initial_reel`.
    pub fn new(links: HwLinks, initial_reel: ReelReading) -> Self {
        HwBackend {
            links,
            bus: None,
            started: false,
            receivers: None,
            can: None,
            clock: MonotonicClock::new(),
            start_ns: None,
            watched: Vec::new(),
            reel: initial_reel,
            commands_logged: 0,
            last_command: Actuation::default(),
            newest_datagram_ns: None,
            notes: Vec::with_capacity(8),
            surrogate_arrivals: crate::rt::ArrivalStamp::default(),
            run_clock: RunClock::real_time(RealTimeSetup::default()),
            run_folder: RunFolder::default(),
        }
        .with_realtime(&crate::rt::RealtimeOptions::default())
    }

    /// The run clock follows `options` (`[realtime]`: spin, phase lock).
    pub fn with_realtime(mut self, options: &crate::rt::RealtimeOptions) -> Self {
        let stamp = self
            .links
            .streams
            .contains(&Stream::Surrogate)
            .then(|| self.surrogate_arrivals.clone());
        self.run_clock = RunClock::real_time(RealTimeSetup::from_options(options, stamp));
        self
    }

    /// Without `[can]`, the sliders report `sliders_m` until the first command (the initial
    /// pose's setpoints), then the last command's setpoints.
    pub fn holding_sliders(mut self, sliders_m: [f64; 3]) -> Self {
        self.last_command.slider_setpoints_m = sliders_m;
        self
    }

    /// The latency from a surrogate datagram's arrival to the spool command sent after it, over
    /// the run so far (with CAN).
    pub fn datagram_to_command(&self) -> Option<crate::rt::LatencySummary> {
        self.can.as_ref().map(|c| c.latency().summary())
    }

    /// When the links open ([`Lifecycle::start`]), the receivers and the CAN bus write their raw
    /// wire captures (`dgps.ubx`, `mocap.pcap`, `can.log`, [`crate::devices::capture`]) into
    /// `folder`, the run folder once it exists; without one nothing is captured.
    pub fn capturing_into(mut self, folder: RunFolder) -> Self {
        self.run_folder = folder;
        self
    }

    /// Uses `bus` for the drives instead of opening the `[can]` table's (tests).
    pub fn with_bus(mut self, bus: AnyBus) -> Self {
        self.bus = Some(bus);
        self
    }

    /// Actuator commands recorded without a CAN bus (one per tick).
    pub fn commands_logged(&self) -> u64 {
        self.commands_logged
    }

    /// The last actuator command.
    pub fn last_command(&self) -> Actuation {
        self.last_command
    }

    /// The CAN actuators, once started.
    pub fn can(&mut self) -> Option<&mut CanActuators<CapturingBus<AnyBus>>> {
        self.can.as_mut()
    }

    fn open_can(&mut self) -> Result<(), DeviceError> {
        let devices = self.links.devices_path.display().to_string();
        let Some(plan) = &self.links.can else {
            self.notes
                .push((NoteKind::Warning, LOG_ONLY_WARNING.into()));
            return Ok(());
        };
        let bus = match self.bus.take() {
            Some(b) => b,
            None => AnyBus::open(&plan.config).map_err(|e| DeviceError::Start {
                stream: "can",
                reason: format!("{devices}: can: opening the bus: {e}"),
            })?,
        };
        let bus = self.capturing(bus, plan)?;
        let notes = &mut self.notes;
        let can = CanActuators::start(bus, plan, &mut |k, t| notes.push((k, t.to_owned())))
            .map_err(|e| DeviceError::Start {
                stream: "can",
                reason: format!("{devices}: {e}; nothing moved"),
            })?;
        self.can = Some(can);
        Ok(())
    }

    /// The bus, logging its frames to the run folder's `can.log` when there is a run folder
    /// ([`HwBackend::capturing_into`]).
    fn capturing(&self, bus: AnyBus, plan: &CanPlan) -> Result<CapturingBus<AnyBus>, DeviceError> {
        let interface = plan.config.socketcan.as_deref().unwrap_or("slcan0");
        let capture = match self.run_folder.get() {
            Some(dir) => {
                let path = dir.join(crate::devices::capture::CAN_FILE);
                let c = crate::devices::capture::Capture::create(&path).map_err(|e| {
                    DeviceError::Start {
                        stream: "can",
                        reason: format!("{}: {e}", path.display()),
                    }
                })?;
                Some(c)
            }
            None => None,
        };
        Ok(CapturingBus::new(bus, interface, capture))
    }

    fn open_receivers(&mut self) -> Result<(), DeviceError> {
        if self.links.streams.is_empty() {
            return Ok(());
        }
        let receivers = Receivers::open_capturing(
            &self.links.devices,
            &self.links.streams,
            CHANNEL_CAPACITY,
            self.surrogate_arrivals.clone(),
            self.run_folder.get(),
        )
        .map_err(|e| DeviceError::Start {
            stream: "receivers",
            reason: format!(
                "{}: opening the device links: {e}",
                self.links.devices_path.display()
            ),
        })?;
        self.receivers = Some(receivers);
        let now = self.clock.now();
        self.watched = self
            .links
            .streams
            .iter()
            .map(|&stream| Watched {
                stream,
                watchdog: self.links.devices.watchdog.watchdog(stream, now),
            })
            .collect();
        Ok(())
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

    /// Takes one received message: its watchdog sees it, its sample (if it is one) goes into
    /// the readings on the run clock.
    fn take(&mut self, item: Received, out: &mut Readings) {
        if let Some(w) = self.watchdog(item.stream) {
            w.good(item.t_ns);
        }
        if item.stream == Stream::Surrogate {
            self.newest_datagram_ns = Some(item.t_ns);
        }
        if let Some(reading) = item.reading {
            out.push(reading.stamped(self.run_time_s(item.t_ns)));
        }
    }

    /// Checks every watchdog: `Err` for a lost surrogate, IMU 1 or IMU 2 stream; a lost MoCap or dGPS
    /// stream drops its readings this tick (the supervisor's stale-position stop).
    fn check(&mut self, now_ns: Nanos, out: &mut Readings) -> Result<(), DeviceError> {
        let Some(receivers) = self.receivers.as_ref() else {
            return Ok(());
        };
        for w in &mut self.watched {
            w.watchdog
                .set_garbage_since_good(receivers.garbage_since_good(w.stream));
            let StreamHealth::Lost(reason) = w.watchdog.check(now_ns) else {
                continue;
            };
            match w.stream {
                Stream::Mocap => out.drop_stream(SensorStream::Mocap),
                Stream::Dgps => out.drop_stream(SensorStream::Dgps),
                stream => {
                    return Err(DeviceError::Lost {
                        stream: stream.key(),
                        reason: reason.to_string(),
                    });
                }
            }
        }
        Ok(())
    }
}

impl Lifecycle for HwBackend {
    fn start(&mut self) -> Result<(), DeviceError> {
        if self.started {
            return Ok(());
        }
        self.started = true;
        self.open_can()?;
        self.open_receivers()
    }

    fn stop(&mut self) {
        // The drives first (spool to zero, then disabled), then the sensor links.
        drop(self.can.take());
        if let Some(r) = self.receivers.take() {
            r.stop();
        }
    }
}

impl Sensors for HwBackend {
    fn read(&mut self, out: &mut Readings) -> Result<(), DeviceError> {
        if !self.started {
            self.start()?;
        }
        let now = self.clock.now();
        self.start_ns.get_or_insert(now);
        out.clear();
        self.newest_datagram_ns = None;
        while let Some(item) = self.receivers.as_ref().and_then(Receivers::try_next) {
            self.take(item, out);
        }
        match self.can.as_mut() {
            Some(can) => {
                let notes = &mut self.notes;
                can.receive(out, &mut |k, t| notes.push((k, t.to_owned())));
            }
            None => {
                out.reel = self.reel;
                out.sliders_m = self.last_command.slider_setpoints_m;
            }
        }
        self.check(now, out)
    }
}

impl Actuators for HwBackend {
    fn actuate(&mut self, command: &Actuation) -> Result<(), DeviceError> {
        self.last_command = *command;
        match self.can.as_mut() {
            Some(can) => {
                let notes = &mut self.notes;
                let stamp = TickStamp {
                    newest_datagram_ns: self.newest_datagram_ns.take(),
                    clock: &self.clock,
                };
                can.send(command, stamp, &mut |k, t| notes.push((k, t.to_owned())));
            }
            // Without CAN the command is recorded only (module docs).
            None => self.commands_logged += 1,
        }
        Ok(())
    }
}

impl Backend for HwBackend {
    fn clock(&mut self) -> &mut RunClock {
        &mut self.run_clock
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

    fn drain_notes(&mut self, sink: &mut dyn FnMut(NoteKind, &str)) {
        for (kind, text) in self.notes.drain(..) {
            sink(kind, &text);
        }
    }

    fn real_time_report(&self) -> Option<RealTimeReport> {
        Some(RealTimeReport {
            tick_lateness: self.run_clock.lateness().summary(),
            phase_lock: self.run_clock.phase_lock(),
            datagram_to_command: self.datagram_to_command(),
        })
    }
}

impl Drop for HwBackend {
    fn drop(&mut self) {
        self.stop();
    }
}

#[cfg(test)]
mod can_tests;

#[cfg(test)]
mod tests {
    use super::*;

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
                up_axis: Some(crate::devices::UpAxis::Z),
                rotation_deg: None,
                offset_m: None,
            }),
            ..DevicesFile::default()
        }
    }

    fn backend(streams: &[Stream]) -> HwBackend {
        let links = HwLinks {
            devices: loopback_devices(),
            devices_path: "devices.toml".into(),
            streams: streams.to_vec(),
            can: None,
        };
        let reel = ReelReading {
            length_m: 4.5,
            ..ReelReading::default()
        };
        let mut hw = HwBackend::new(links, reel);
        hw.start().expect("loopback sockets");
        hw
    }

    #[test]
    fn a_silent_surrogate_ends_the_run_once_its_watchdog_expires() {
        let mut hw = backend(&[Stream::Surrogate]);
        let command = Actuation {
            slider_setpoints_m: [2.0, 2.1, 2.2],
            ..Actuation::default()
        };
        let mut out = Readings::default();
        hw.read(&mut out).expect("waiting, not lost");
        assert_eq!(out.reel.length_m, 4.5);
        assert_eq!(out.sliders_m, [0.0; 3], "nothing commanded yet");
        assert_eq!(hw.commands_logged(), 0, "read receives; actuate sends");
        hw.actuate(&command).expect("logged");
        assert_eq!(hw.commands_logged(), 1);
        hw.read(&mut out).expect("waiting, not lost");
        assert_eq!(
            out.sliders_m,
            [2.0, 2.1, 2.2],
            "log-only: the last setpoints"
        );
        // The default surrogate limit is 0.1 s.
        std::thread::sleep(std::time::Duration::from_millis(150));
        let err = hw.read(&mut out).unwrap_err();
        assert_eq!(err.stream(), "surrogate");
        assert!(matches!(err, DeviceError::Lost { .. }), "{err}");
        assert!(
            err.to_string().starts_with("device `surrogate` lost: "),
            "{err}"
        );
        assert!(hw.truth().is_none());
        assert!(hw.stepped().is_none() && hw.fault_injection().is_none());
    }

    // The mapping moved into the receivers (devices::receive tests); what stays here is the
    // stamping on the run clock and the watchdog seeing every good message.
    #[test]
    fn taken_samples_are_stamped_on_the_run_clock_and_feed_their_watchdog() {
        use crate::devices::receive::mocap_reading;
        use crate::frame::Vector;
        use crate::msg::{ImuSample, Reading};
        let mut hw = backend(&[Stream::Mocap]);
        hw.start_ns = Some(1_000_000_000);
        let mut out = Readings::default();
        let imu = ImuSample {
            t_s: 0.0,
            specific_force_mps2: Vector::new([0.3, -0.2, 9.9]),
        };
        let at = |t_ns, stream, reading| Received {
            t_ns,
            stream,
            reading,
        };
        hw.take(
            at(1_500_000_000, Stream::Imu1, Some(Reading::Imu1(imu))),
            &mut out,
        );
        assert_eq!(
            out.imu1.map(|s| (s.t_s, s.specific_force_mps2.to_array())),
            Some((0.5, [0.3, -0.2, 9.9]))
        );
        assert_eq!(out.imu2, None);
        // Received before the run started: stamped 0.
        hw.take(at(10, Stream::Imu1, Some(Reading::Imu1(imu))), &mut out);
        assert_eq!(out.imu1.map(|s| s.t_s), Some(0.0));
        // A frame without both bodies: no reading, but the link is alive.
        let uav = Some(Vector::new([1.0, 0.0, 2.0]));
        let seen = hw.watched[0].watchdog.good_samples();
        hw.take(
            at(1_600_000_000, Stream::Mocap, mocap_reading(uav, None)),
            &mut out,
        );
        assert_eq!(out.mocap, None);
        assert_eq!(hw.watched[0].watchdog.good_samples(), seen + 1);
    }

    #[test]
    fn a_silent_mocap_only_drops_its_readings() {
        let mut hw = backend(&[Stream::Mocap]);
        let mut out = Readings::default();
        std::thread::sleep(std::time::Duration::from_millis(150));
        hw.read(&mut out)
            .expect("the supervisor stops on stale MoCap, not the backend");
        assert_eq!(out.mocap, None);
    }

    #[test]
    fn kalman_feedback_needs_both_accelerometers() {
        let imu1 = Some(crate::devices::IioLink {
            path: "/sys/bus/iio/devices/iio:device1".into(),
        });
        let imu2 = Some(crate::devices::SerialLink {
            port: "/dev/ttyACM0".into(),
            baud: 115_200,
        });
        let none = DevicesFile::default();
        assert_eq!(require_accelerometers(&none, FeedbackKind::Mocap), Ok(()));
        for kf in [FeedbackKind::MocapDeratedKf, FeedbackKind::DgpsKf] {
            let e = require_accelerometers(&none, kf).unwrap_err();
            assert!(e.starts_with("`imu1`") && e.contains(kf.as_str()), "{e}");
            let only1 = DevicesFile {
                imu1: imu1.clone(),
                ..DevicesFile::default()
            };
            let e = require_accelerometers(&only1, kf).unwrap_err();
            assert!(e.starts_with("`imu2`") && e.contains("[imu2]"), "{e}");
            let both = DevicesFile {
                imu1: imu1.clone(),
                imu2: imu2.clone(),
                ..DevicesFile::default()
            };
            assert_eq!(require_accelerometers(&both, kf), Ok(()));
        }
    }

    #[test]
    fn mocap_feedback_needs_mocap_with_its_up_axis() {
        let none = DevicesFile::default();
        assert_eq!(require_mocap(&none, FeedbackKind::DgpsKf), Ok(()));
        for fb in [FeedbackKind::Mocap, FeedbackKind::MocapDeratedKf] {
            let e = require_mocap(&none, fb).unwrap_err();
            assert!(e.starts_with("`mocap`") && e.contains(fb.as_str()), "{e}");
            let mut d = loopback_devices();
            assert_eq!(require_mocap(&d, fb), Ok(()));
            if let Some(m) = d.mocap.as_mut() {
                m.up_axis = None;
            }
            let e = require_mocap(&d, fb).unwrap_err();
            assert!(e.contains("`mocap.up_axis`") && e.contains("y-up"), "{e}");
        }
    }
}
