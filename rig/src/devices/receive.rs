//! Receiving the devices of a devices file: one thread per input link decodes its wire with
//! `rig::link` and hands each good sample, stamped with its monotonic receive time, to the control
//! loop through one bounded channel; garbage counts go to shared counters for the watchdogs.
//!
//! Each good message becomes the rig's own sample ([`crate::msg::Reading`]: the receivers speak
//! `rig::msg`, there is no mapping in the backend): the surrogate's sender clock in seconds, the
//! MoCap frame's two rigid bodies in the world frame (a frame without both tracked is delivered
//! as a good message without a reading, so its watchdog still sees the link alive), the dGPS
//! validity from the fix and relative-position flags, the IMUs' specific force. The run-clock
//! times of a sample are left 0: the backend sets them from [`Received::t_ns`] when it takes the
//! sample ([`crate::msg::Reading::stamped`]), as only it knows when the run started.
//!
//! The control loop drains [`Receivers::try_next`] every tick (never blocks) and feeds one
//! [`crate::rt::StreamWatchdog`] per stream with [`Received::stream`], the receive time and
//! [`Receivers::garbage_since_good`]. Samples are small `Copy` values (no heap in the channel), so
//! draining does not allocate or free. A full channel (the loop stalled) drops the newest sample
//! and counts it ([`Receivers::dropped`]).
//!
//! Times: [`Received::t_ns`] is `CLOCK_MONOTONIC` ns ([`crate::rt::MonotonicClock`]) taken right
//! after the read returned. The surrogate thread also publishes each new datagram's receive time
//! in a lock-free [`ArrivalStamp`] ([`Receivers::surrogate_arrival`]) for the run clock's phase
//! lock. NatNet frames are reduced here to the two rigid bodies the devices file
//! names, and their positions converted from the stream frame to the world frame (z up) with
//! the `[mocap]` frame keys ([`super::mocap_frame::StreamToWorld`], built once when the link
//! opens; a `[mocap]` without `up_axis` is refused there too). IMU 1 (Linux IIO, [`super::iio`]) has no stream to block on: its thread polls the
//! sysfs raw files at 100 Hz on absolute deadlines ([`crate::rt::run_loop`]) and stamps each
//! reading after the third file was read; a failed read or an unparsable value counts as one
//! garbage unit (and one [`Receivers::read_errors`]), a good reading resets the since-good count.
//! The scale is read when the receivers open (an error naming the file). CAN is not received
//! here (the drives' master, `experiment::hw::can`, owns the bus).

use std::io::{self, Read};
use std::net::UdpSocket;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::thread::JoinHandle;
use std::time::Duration;

use super::capture::Capture;
use super::iio::IioAccel;
use super::mocap_frame::{StreamPosition, StreamToWorld, WorldPosition};
use super::{DevicesFile, MocapLink, SerialLink, Stream};
use crate::frame::{Platform, Vector};
use crate::link::datagram::{self, Arrival, SequenceTracker};
use crate::link::mip::{MipDecoder, MipEvent};
use crate::link::ubx::{RelPosNed, UbxDecoder, UbxEvent};
use crate::link::{natnet, udp};
use crate::msg::{DgpsSample, ImuSample, MocapSample, Reading, SurrogateSample};
use crate::rt::{
    ArrivalStamp, Clock, LoopConfig, MonotonicClock, NANOS_PER_S, Nanos, Overrun, ShutdownFlag,
    TickControl,
};

/// The streams that have a receiver here, in the order a run opens them (CAN is the drives'
/// master's, `experiment::hw::can`).
pub const RECEIVED: [Stream; 5] = [
    Stream::Surrogate,
    Stream::Mocap,
    Stream::Dgps,
    Stream::Imu1,
    Stream::Imu2,
];

/// A good message of one stream and its receive time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Received {
    /// Monotonic receive time, ns.
    pub t_ns: Nanos,
    /// The stream it came on.
    pub stream: Stream,
    /// The sample in the rig's vocabulary, its run-clock times 0 (the backend stamps them,
    /// [`Reading::stamped`]). `None` for a good message that is not a sample: a MoCap frame
    /// without both rigid bodies tracked (it still shows the link is alive).
    pub reading: Option<Reading>,
}

/// A surrogate datagram as the rig's sample (its sender clock in seconds).
pub fn surrogate_reading(s: &datagram::SurrogateSample) -> Reading {
    Reading::Surrogate(SurrogateSample {
        sender_time_s: s.sender_time_ns as f64 / NANOS_PER_S as f64,
        load_n: s.load_n,
        arrival_angle_rad: s.arrival_angle_rad,
    })
}

/// A MoCap frame as the rig's sample: both rigid bodies, world frame, or `None` when either is
/// missing, not tracked or not finite.
pub fn mocap_reading(
    uav: Option<WorldPosition>,
    reel_exit: Option<WorldPosition>,
) -> Option<Reading> {
    let (uav_m, reel_exit_m) = (uav?, reel_exit?);
    Some(Reading::Mocap(MocapSample {
        capture_time_s: 0.0,
        arrival_time_s: 0.0,
        uav_m,
        reel_exit_m,
    }))
}

/// A UBX-NAV-RELPOSNED as the rig's sample: valid when the fix is OK and the relative position
/// valid. UBX carries the position as integers (cm + 0.1 mm): always finite.
pub fn dgps_reading(d: &RelPosNed) -> Reading {
    Reading::Dgps(DgpsSample {
        arrival_time_s: 0.0,
        itow_ms: d.itow_ms,
        rel_ned_m: Vector::new([d.rel_n_m, d.rel_e_m, d.rel_d_m]),
        valid: d.rel_pos_valid && d.gnss_fix_ok,
    })
}

/// An accelerometer's specific force as the rig's sample (the sensor frame taken as the
/// platform frame).
fn imu(specific_force_mps2: Vector<Platform>) -> ImuSample {
    ImuSample {
        t_s: 0.0,
        specific_force_mps2,
    }
}

/// Counters shared between a receiver thread and the loop.
#[derive(Debug, Default)]
struct Shared {
    stop: AtomicBool,
    garbage_since_good: [AtomicU64; Stream::ALL.len()],
    dropped: AtomicU64,
    errors: AtomicU64,
    surrogate_arrival: ArrivalStamp,
}

fn index(stream: Stream) -> usize {
    Stream::ALL.iter().position(|s| *s == stream).unwrap_or(0)
}

/// The running receivers.
#[derive(Debug)]
pub struct Receivers {
    rx: Receiver<Received>,
    shared: Arc<Shared>,
    threads: Vec<JoinHandle<()>>,
}

/// How often a blocked read wakes up to notice a stop.
const POLL: Duration = Duration::from_millis(20);

struct Sink {
    tx: SyncSender<Received>,
    shared: Arc<Shared>,
    clock: MonotonicClock,
}

impl Sink {
    fn send(&self, stream: Stream, reading: Option<Reading>) {
        self.send_at(self.clock.now(), stream, reading);
    }

    fn send_at(&self, t_ns: Nanos, stream: Stream, reading: Option<Reading>) {
        let item = Received {
            t_ns,
            stream,
            reading,
        };
        if let Err(TrySendError::Full(_)) = self.tx.try_send(item) {
            self.shared.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }

    fn garbage(&self, stream: Stream, since_good: u64) {
        self.shared.garbage_since_good[index(stream)].store(since_good, Ordering::Relaxed);
    }

    fn stopped(&self) -> bool {
        self.shared.stop.load(Ordering::Relaxed)
    }
}

fn mocap_socket(link: &MocapLink) -> io::Result<UdpSocket> {
    match (link.multicast_group, link.interface) {
        (Some(group), Some(interface)) => udp::bind_multicast(group, link.listen.port(), interface),
        _ => udp::bind_unicast(link.listen),
    }
}

fn receive_surrogate(socket: UdpSocket, sink: Sink) {
    let mut tracker = SequenceTracker::new();
    let mut buf = vec![0u8; udp::MAX_DATAGRAM];
    while !sink.stopped() {
        let Ok(n) = socket.recv(&mut buf) else {
            continue;
        };
        if let Ok((sample, arrival)) = tracker.receive(&buf[..n])
            && arrival != Arrival::Duplicate
        {
            // The stamp first (the phase lock reads it), then the sample, with the same time.
            let t_ns = sink.clock.now();
            sink.shared.surrogate_arrival.publish(t_ns);
            sink.send_at(t_ns, Stream::Surrogate, Some(surrogate_reading(&sample)));
        }
        sink.garbage(Stream::Surrogate, tracker.counters().bad_since_good);
    }
}

/// A tracked body's position, converted from the stream frame (as decoded) to the world frame:
/// the one place where MoCap positions change frame.
fn body_position(
    frame: &natnet::MocapFrame,
    id: i32,
    to_world: &StreamToWorld,
) -> Option<WorldPosition> {
    frame
        .rigid_bodies
        .iter()
        .find(|b| b.id == id && b.tracking_valid)
        .and_then(|b| StreamPosition::try_new(b.position_m).ok())
        .map(|p| to_world.to_world(p))
}

fn receive_mocap(
    socket: UdpSocket,
    link: MocapLink,
    to_world: StreamToWorld,
    sink: Sink,
    mut capture: Option<Capture>,
) {
    let mut buf = vec![0u8; udp::MAX_DATAGRAM];
    let mut bad_since_good = 0u64;
    while !sink.stopped() {
        let Ok(n) = socket.recv(&mut buf) else {
            continue;
        };
        if let Some(c) = capture.as_mut() {
            c.packet(&buf[..n]);
        }
        match natnet::decode(&buf[..n]) {
            Ok(frame) => {
                bad_since_good = 0;
                let reading = mocap_reading(
                    body_position(&frame, link.uav_body_id, &to_world),
                    body_position(&frame, link.reel_body_id, &to_world),
                );
                sink.send(Stream::Mocap, reading);
            }
            Err(_) => bad_since_good += 1,
        }
        sink.garbage(Stream::Mocap, bad_since_good);
    }
}

fn open_serial(link: &SerialLink) -> io::Result<Box<dyn serialport::SerialPort>> {
    serialport::new(&link.port, link.baud)
        .timeout(POLL)
        .open()
        .map_err(|e| io::Error::other(format!("{}: {e}", link.port)))
}

fn read_serial(
    mut port: Box<dyn serialport::SerialPort>,
    sink: &Sink,
    mut push: impl FnMut(&[u8], &Sink),
) {
    let mut buf = [0u8; 4096];
    while !sink.stopped() {
        match port.read(&mut buf) {
            Ok(n) => push(&buf[..n], sink),
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::TimedOut | io::ErrorKind::Interrupted
                ) => {}
            Err(_) => {
                sink.shared.errors.fetch_add(1, Ordering::Relaxed);
                std::thread::sleep(POLL);
            }
        }
    }
}

fn receive_dgps(port: Box<dyn serialport::SerialPort>, sink: Sink, mut capture: Option<Capture>) {
    let mut decoder = UbxDecoder::new();
    read_serial(port, &sink, |bytes, sink| {
        if let Some(c) = capture.as_mut() {
            c.write(bytes);
        }
        decoder.push(bytes, &mut |e| {
            if let UbxEvent::RelPosNed(r) = e {
                sink.send(Stream::Dgps, Some(dgps_reading(&r)));
            }
        });
        let c = decoder.counters();
        sink.garbage(
            Stream::Dgps,
            c.garbage_bytes_since_good + c.bad_frames_since_good,
        );
    });
}

fn receive_imu2(port: Box<dyn serialport::SerialPort>, sink: Sink) {
    let mut decoder = MipDecoder::new();
    read_serial(port, &sink, |bytes, sink| {
        decoder.push(bytes, &mut |e| {
            // A non-finite acceleration is not a sample (the frame decoded, the value is bad).
            if let MipEvent::ScaledAccel { accel_mps2 } = e
                && let Ok(f) = Vector::try_new(accel_mps2)
            {
                sink.send(Stream::Imu2, Some(Reading::Imu2(imu(f))));
            }
        });
        let c = decoder.counters();
        sink.garbage(
            Stream::Imu2,
            c.garbage_bytes_since_good + c.bad_frames_since_good,
        );
    });
}

/// IMU 1's poll rate, Hz (the plant's and the MPU-9250's configured output rate).
pub const IMU1_POLL_HZ: f64 = 100.0;

fn receive_imu1(accel: IioAccel, sink: Sink) {
    let mut config = LoopConfig::at_rate_hz(IMU1_POLL_HZ);
    config.overrun = Overrun::Skip;
    let mut bad_since_good = 0u64;
    // The receivers' own stop flag ends the loop (checked every tick), not this one.
    let never = ShutdownFlag::new();
    let clock = sink.clock;
    crate::rt::run_loop(&clock, config, &never, |_| {
        if sink.stopped() {
            return TickControl::Stop;
        }
        // A non-finite reading counts as a failed read.
        match accel.read_mps2().ok().and_then(|f| Vector::try_new(f).ok()) {
            Some(f) => {
                bad_since_good = 0;
                sink.send(Stream::Imu1, Some(Reading::Imu1(imu(f))));
            }
            None => {
                bad_since_good += 1;
                sink.shared.errors.fetch_add(1, Ordering::Relaxed);
            }
        }
        sink.garbage(Stream::Imu1, bad_since_good);
        TickControl::Continue
    });
}

fn open_imu1(devices: &DevicesFile) -> io::Result<IioAccel> {
    let Some(link) = devices.imu1.as_ref() else {
        return Err(io::Error::new(
            io::ErrorKind::NotFound,
            devices
                .require(Stream::Imu1)
                .err()
                .map_or(String::new(), |e| e.to_string()),
        ));
    };
    IioAccel::open(&link.path).map_err(|e| {
        let kind = match &e {
            super::iio::IioError::Read { source, .. } => source.kind(),
            super::iio::IioError::Parse { .. } => io::ErrorKind::InvalidData,
        };
        io::Error::new(kind, format!("imu1: {e}"))
    })
}

impl Receivers {
    /// Opens every link of `streams` (each must be in `devices`: the error names the missing
    /// section) and starts its thread; `capacity` bounds the channel (samples).
    pub fn open(devices: &DevicesFile, streams: &[Stream], capacity: usize) -> io::Result<Self> {
        Self::open_with_stamp(devices, streams, capacity, ArrivalStamp::default())
    }

    /// As [`Receivers::open`], publishing the surrogate's arrivals into `stamp` (one the caller
    /// made before the links opened, e.g. for a run clock built before the run starts).
    pub fn open_with_stamp(
        devices: &DevicesFile,
        streams: &[Stream],
        capacity: usize,
        stamp: ArrivalStamp,
    ) -> io::Result<Self> {
        Self::open_capturing(devices, streams, capacity, stamp, None)
    }

    /// As [`Receivers::open_with_stamp`], and with `capture_dir` the dGPS bytes and the NatNet
    /// datagrams are also written there as received ([`super::capture`]).
    pub fn open_capturing(
        devices: &DevicesFile,
        streams: &[Stream],
        capacity: usize,
        stamp: ArrivalStamp,
        capture_dir: Option<&std::path::Path>,
    ) -> io::Result<Self> {
        let capture = |file: &str, pcap: bool| -> io::Result<Option<Capture>> {
            let Some(dir) = capture_dir else {
                return Ok(None);
            };
            let path = dir.join(file);
            let c = if pcap {
                Capture::create_pcap(&path)
            } else {
                Capture::create(&path)
            };
            c.map(Some)
                .map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", path.display())))
        };
        let (tx, rx) = sync_channel(capacity.max(1));
        let shared = Arc::new(Shared {
            surrogate_arrival: stamp,
            ..Shared::default()
        });
        let mut receivers = Receivers {
            rx,
            shared: Arc::clone(&shared),
            threads: Vec::new(),
        };
        let missing = |s: Stream| {
            io::Error::new(
                io::ErrorKind::NotFound,
                devices
                    .require(s)
                    .err()
                    .map_or(String::new(), |e| e.to_string()),
            )
        };
        for &stream in streams {
            let sink = Sink {
                tx: tx.clone(),
                shared: Arc::clone(&shared),
                clock: MonotonicClock::new(),
            };
            let name = format!("rx-{}", stream.key());
            let builder = std::thread::Builder::new().name(name);
            let handle = match stream {
                Stream::Surrogate => {
                    let link = devices.surrogate.as_ref().ok_or_else(|| missing(stream))?;
                    let socket = udp::bind_unicast(link.listen)?;
                    socket.set_read_timeout(Some(POLL))?;
                    builder.spawn(move || receive_surrogate(socket, sink))?
                }
                Stream::Mocap => {
                    let link = devices.mocap.clone().ok_or_else(|| missing(stream))?;
                    let to_world = link
                        .stream_to_world()
                        .map_err(|e| io::Error::new(io::ErrorKind::InvalidInput, e.to_string()))?;
                    let socket = mocap_socket(&link)?;
                    socket.set_read_timeout(Some(POLL))?;
                    let capture = capture(super::capture::NATNET_FILE, true)?;
                    builder.spawn(move || receive_mocap(socket, link, to_world, sink, capture))?
                }
                Stream::Dgps => {
                    let port = open_serial(devices.dgps.as_ref().ok_or_else(|| missing(stream))?)?;
                    let capture = capture(super::capture::UBX_FILE, false)?;
                    builder.spawn(move || receive_dgps(port, sink, capture))?
                }
                Stream::Imu2 => {
                    let port = open_serial(devices.imu2.as_ref().ok_or_else(|| missing(stream))?)?;
                    builder.spawn(move || receive_imu2(port, sink))?
                }
                Stream::Imu1 => {
                    let accel = open_imu1(devices)?;
                    builder.spawn(move || receive_imu1(accel, sink))?
                }
                Stream::Can => {
                    return Err(io::Error::new(
                        io::ErrorKind::Unsupported,
                        format!("receiving `{}` is not implemented yet", stream.key()),
                    ));
                }
            };
            receivers.threads.push(handle);
        }
        Ok(receivers)
    }

    /// The next received sample, if any (never blocks).
    pub fn try_next(&self) -> Option<Received> {
        self.rx.try_recv().ok()
    }

    /// The decoder's garbage count since the last good sample of `stream`.
    pub fn garbage_since_good(&self, stream: Stream) -> u64 {
        self.shared.garbage_since_good[index(stream)].load(Ordering::Relaxed)
    }

    /// The newest surrogate datagram's receive time (monotonic ns, the same as its
    /// [`Received::t_ns`]) and the count of datagrams, published lock-free by the receiver thread
    /// for the run clock's phase lock (duplicates and bad datagrams are not published).
    pub fn surrogate_arrival(&self) -> ArrivalStamp {
        self.shared.surrogate_arrival.clone()
    }

    /// Samples dropped because the channel was full.
    pub fn dropped(&self) -> u64 {
        self.shared.dropped.load(Ordering::Relaxed)
    }

    /// Read errors on serial links and failed IMU 1 (IIO) polls (the threads retry).
    pub fn read_errors(&self) -> u64 {
        self.shared.errors.load(Ordering::Relaxed)
    }

    /// Stops and joins every thread (within about one poll interval, 20 ms).
    pub fn stop(mut self) {
        self.shutdown();
    }

    fn shutdown(&mut self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}

impl Drop for Receivers {
    fn drop(&mut self) {
        self.shutdown();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::devices::SurrogateLink;

    #[test]
    fn surrogate_datagrams_arrive_and_garbage_is_counted() {
        let port = UdpSocket::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap();
        let devices = DevicesFile {
            surrogate: Some(SurrogateLink { listen: port }),
            ..DevicesFile::default()
        };
        let rx = Receivers::open(&devices, &[Stream::Surrogate], 64).unwrap();
        let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
        let sample = datagram::SurrogateSample {
            sequence: 5,
            sender_time_ns: 1,
            load_n: 2.5,
            arrival_angle_rad: 0.9,
            status: 3,
        };
        tx.send_to(b"garbage", port).unwrap();
        tx.send_to(b"more garbage", port).unwrap();
        let deadline = std::time::Instant::now() + Duration::from_secs(2);
        while rx.garbage_since_good(Stream::Surrogate) < 2 {
            assert!(std::time::Instant::now() < deadline, "garbage not counted");
            std::thread::sleep(Duration::from_millis(5));
        }
        tx.send_to(&datagram::encode(&sample), port).unwrap();
        let got = loop {
            if let Some(r) = rx.try_next() {
                break r;
            }
            assert!(std::time::Instant::now() < deadline, "nothing received");
            std::thread::sleep(Duration::from_millis(5));
        };
        assert_eq!(got.reading, Some(surrogate_reading(&sample)));
        assert_eq!(got.stream, Stream::Surrogate);
        assert!(got.t_ns > 0);
        // The arrival stamp: the good datagram only, at the sample's receive time.
        let stamp = rx.surrogate_arrival().read().expect("published");
        assert_eq!(stamp.newest_ns, got.t_ns);
        assert_eq!(stamp.count, 1);
        // A duplicate is neither sent nor published.
        tx.send_to(&datagram::encode(&sample), port).unwrap();
        std::thread::sleep(Duration::from_millis(50));
        assert_eq!(rx.surrogate_arrival().read().unwrap().count, 1);
        assert!(rx.try_next().is_none());
        // The decoder's since-good count was reset by the good datagram.
        while rx.garbage_since_good(Stream::Surrogate) != 0 {
            assert!(std::time::Instant::now() < deadline);
            std::thread::sleep(Duration::from_millis(5));
        }
        rx.stop();
    }

    // Moved from `experiment::hw` (its `map_input` is gone: the receivers deliver `rig::msg`).
    #[test]
    fn maps_surrogate_and_imu2() {
        let s = datagram::SurrogateSample {
            sequence: 1,
            sender_time_ns: 2_500_000_000,
            load_n: 3.5,
            arrival_angle_rad: 0.25,
            status: 0,
        };
        assert_eq!(
            surrogate_reading(&s),
            Reading::Surrogate(SurrogateSample {
                sender_time_s: 2.5,
                load_n: 3.5,
                arrival_angle_rad: 0.25
            })
        );
        let r = Reading::Imu2(imu(Vector::new([0.0, 0.0, 9.8]))).stamped(0.6);
        let Reading::Imu2(got) = r else {
            panic!("{r:?}")
        };
        assert_eq!(
            (got.t_s, got.specific_force_mps2.to_array()),
            (0.6, [0.0, 0.0, 9.8])
        );
    }

    #[test]
    fn mocap_without_both_bodies_is_skipped() {
        let uav = Some(WorldPosition::new([1.0, 0.0, 2.0]));
        let reel = Some(WorldPosition::new([0.0, 0.0, 0.5]));
        assert_eq!(mocap_reading(uav, None), None);
        assert_eq!(mocap_reading(None, reel), None);
        let Some(Reading::Mocap(got)) = mocap_reading(uav, reel).map(|r| r.stamped(0.2)) else {
            panic!("both bodies")
        };
        assert_eq!((got.capture_time_s, got.arrival_time_s), (0.2, 0.2));
        assert_eq!(got.uav_m.to_array(), [1.0, 0.0, 2.0]);
        assert_eq!(got.reel_exit_m.to_array(), [0.0, 0.0, 0.5]);
    }

    #[test]
    fn dgps_is_valid_with_a_fix_and_a_valid_relative_position() {
        let d = RelPosNed {
            version: 1,
            ref_station_id: 0,
            itow_ms: 42,
            rel_n_m: 1.0,
            rel_e_m: -2.0,
            rel_d_m: -3.5,
            acc_n_m: 0.01,
            acc_e_m: 0.01,
            acc_d_m: 0.02,
            gnss_fix_ok: true,
            diff_soln: true,
            rel_pos_valid: true,
            carr_soln: 2,
            is_moving: false,
            ref_pos_miss: false,
            ref_obs_miss: false,
            v1: None,
        };
        let valid = |d: RelPosNed| match dgps_reading(&d) {
            Reading::Dgps(g) => (g.itow_ms, g.rel_ned_m.to_array(), g.valid),
            r => panic!("{r:?}"),
        };
        assert_eq!(valid(d), (42, [1.0, -2.0, -3.5], true));
        for d in [
            RelPosNed {
                gnss_fix_ok: false,
                ..d
            },
            RelPosNed {
                rel_pos_valid: false,
                ..d
            },
        ] {
            assert!(!valid(d).2);
        }
    }

    #[test]
    fn a_missing_section_is_named() {
        let e = Receivers::open(&DevicesFile::default(), &[Stream::Dgps], 8).unwrap_err();
        assert!(e.to_string().contains("`dgps`"), "{e}");
    }

    fn imu1_devices(dir: &std::path::Path) -> DevicesFile {
        DevicesFile {
            imu1: Some(crate::devices::IioLink {
                path: dir.to_owned(),
            }),
            ..DevicesFile::default()
        }
    }

    fn scratch(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("rig-rx-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn write_accel(dir: &std::path::Path, raw: [&str; 3]) {
        for (file, text) in crate::devices::iio::RAW_FILES.iter().zip(raw) {
            let tmp = dir.join(format!(".{file}.tmp"));
            std::fs::write(&tmp, text).unwrap();
            std::fs::rename(&tmp, dir.join(file)).unwrap();
        }
    }

    fn next_imu1(rx: &Receivers, deadline: std::time::Instant) -> Received {
        loop {
            if let Some(r) = rx.try_next() {
                return r;
            }
            assert!(std::time::Instant::now() < deadline, "no IMU 1 sample");
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    #[test]
    fn imu1_is_polled_at_100_hz_scaled_and_garbage_is_counted() {
        let dir = scratch("imu1");
        std::fs::write(dir.join("in_accel_scale"), "0.002\n").unwrap();
        write_accel(&dir, ["10\n", "-20\n", "4903\n"]);
        let rx = Receivers::open(&imu1_devices(&dir), &[Stream::Imu1], 256).unwrap();
        let deadline = std::time::Instant::now() + Duration::from_secs(3);
        let first = next_imu1(&rx, deadline);
        assert_eq!(
            first.reading,
            Some(Reading::Imu1(imu(Vector::new([
                0.02,
                -0.04,
                4903.0 * 0.002
            ]))))
        );
        assert_eq!(first.stream, Stream::Imu1);
        // 0.5 s of polling: about 50 samples, monotonic stamps about 10 ms apart.
        std::thread::sleep(Duration::from_millis(500));
        let mut stamps = vec![first.t_ns];
        while let Some(r) = rx.try_next() {
            stamps.push(r.t_ns);
        }
        assert!(
            (40..=62).contains(&stamps.len()),
            "{} samples",
            stamps.len()
        );
        assert!(stamps.windows(2).all(|w| w[1] > w[0]));
        // A garbage value: counted per poll, nothing sent, no panic.
        write_accel(&dir, ["10\n", "twelve\n", "4903\n"]);
        let wait_garbage = |n: u64| {
            while rx.garbage_since_good(Stream::Imu1) < n {
                assert!(std::time::Instant::now() < deadline, "garbage not counted");
                std::thread::sleep(Duration::from_millis(2));
            }
        };
        wait_garbage(2);
        // Samples polled before the garbage was written are old values; after, nothing.
        while let Some(r) = rx.try_next() {
            assert_eq!(r.reading, first.reading);
        }
        wait_garbage(6);
        assert!(rx.try_next().is_none(), "nothing sent from a garbage read");
        assert!(rx.read_errors() >= 5);
        // Good again: the since-good count resets and samples flow.
        write_accel(&dir, ["0\n", "0\n", "-1\n"]);
        let r = next_imu1(&rx, deadline);
        assert_eq!(
            r.reading,
            Some(Reading::Imu1(imu(Vector::new([0.0, 0.0, -0.002]))))
        );
        while rx.garbage_since_good(Stream::Imu1) != 0 {
            assert!(std::time::Instant::now() < deadline);
            std::thread::sleep(Duration::from_millis(5));
        }
        rx.stop();
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn imu1_without_a_scale_is_an_error_naming_the_file() {
        let dir = scratch("imu1-noscale");
        write_accel(&dir, ["1\n", "2\n", "3\n"]);
        let e = Receivers::open(&imu1_devices(&dir), &[Stream::Imu1], 8).unwrap_err();
        let text = e.to_string();
        assert!(
            text.contains("imu1") && text.contains("in_accel_scale"),
            "{text}"
        );
        std::fs::write(dir.join("in_accel_scale"), "1e-3 m/s2\n").unwrap();
        let e = Receivers::open(&imu1_devices(&dir), &[Stream::Imu1], 8).unwrap_err();
        assert!(e.to_string().contains("not a number"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
        let e = Receivers::open(&DevicesFile::default(), &[Stream::Imu1], 8).unwrap_err();
        assert!(e.to_string().contains("`imu1`"), "{e}");
    }
}
