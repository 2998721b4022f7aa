//! The plant process's wires: pseudo-terminals for the serial devices (dGPS UBX, IMU 2 MIP) and
//! loopback UDP for the datagram devices (surrogate, NatNet), with the `rig::link` encoders.
//!
//! - Each pseudo-terminal is a master (kept and written by the plant) and a raw-mode slave whose
//!   path goes into the devices file; the plant keeps one slave descriptor open so the terminal
//!   lives while readers come and go. Writes to the master are non-blocking: when no reader
//!   drains the slave and the terminal's buffer is full, bytes are dropped and counted (the
//!   real-time loop never blocks on a wire).
//! - UDP: unicast to a loopback port chosen here (or given), or to a multicast group on an
//!   interface (NatNet's usual mode). A send error is counted, never fatal.
//! - IMU 1 (Linux IIO): a device folder of its own in `/dev/shm` (else the system's temporary
//!   directory; [`crate::devices::iio::IioAccelFolder`], removed when the wires are dropped, i.e. when the
//!   process's loop ends): `in_accel_scale` fixed at the MPU-9250's ±2 g scale
//!   (9.80665/16384 m/s² per count) and, at each IMU 1 sample, the three `in_accel_*_raw` counts
//!   (rounded, saturated to i16), each file replaced atomically (temporary file, rename). A
//!   failed write is counted ([`WireCounters::imu1_errors`]), never fatal. These are file-system
//!   calls in the real-time tick (six per sample at 100 Hz: 16 µs per sample on tmpfs, about
//!   300 µs on an ext4 `/tmp`, criterion `benches/iio.rs`).
//! - NatNet positions: the source's world positions in the stream frame of
//!   [`WireSetup::mocap_up_axis`] (z up: as they are; y up: like Motive on its default), which
//!   the devices file's `[mocap] up_axis` names.
//! - Surrogate datagram `sender_time_ns` is the plant's CLOCK_REALTIME at the sample's time;
//!   NatNet `timestamp_s` is the sample's source time and the transmit stamp CLOCK_MONOTONIC ns.

use std::io;
use std::net::{Ipv4Addr, SocketAddr, SocketAddrV4, UdpSocket};
use std::os::fd::AsRawFd;
use std::time::{SystemTime, UNIX_EPOCH};

use serde::Serialize;
use serialport::{SerialPort, TTYPort};

use super::can_nodes::{CanCounters, CanNodes};
use crate::devices::iio::{IioAccelFolder, MPU9250_2G_SCALE_MPS2_PER_COUNT};
use crate::devices::mocap_frame::{StreamToWorld, UpAxis};
use crate::devices::{DevicesFile, IioLink, MocapLink, SerialLink, SurrogateLink};
use crate::link::{datagram, mip, natnet, ubx, udp};
use crate::msg::{DgpsSample, ImuSample, MocapSample, SensorBatch, SurrogateSample};
use crate::rt::{Clock, MonotonicClock};

/// Baud rates written into the devices file (a pseudo-terminal ignores them): the receivers'
/// usual settings.
pub const DGPS_BAUD: u32 = 38_400;
/// IMU 2's usual baud rate.
pub const IMU2_BAUD: u32 = 115_200;

/// Where the UDP streams go, and the NatNet stream's frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WireSetup {
    /// Surrogate datagrams to this address (None: a free loopback port).
    pub surrogate_to: Option<SocketAddr>,
    /// NatNet frames to this address (None: a free loopback port); ignored with multicast.
    pub mocap_to: Option<SocketAddr>,
    /// NatNet by multicast: (group, port, interface address).
    pub mocap_multicast: Option<(Ipv4Addr, u16, Ipv4Addr)>,
    /// NatNet rigid-body id of the UAV attachment.
    pub uav_body_id: i32,
    /// NatNet rigid-body id of the reel exit.
    pub reel_body_id: i32,
    /// The NatNet stream's up axis: `Z` streams world coordinates as they are; `Y` streams
    /// like Motive on its default (stream (x, y, z) = world (x, z, −y), the inverse of
    /// [`crate::devices::mocap_frame`]'s y-up levelling). The devices file says which.
    pub mocap_up_axis: UpAxis,
}

impl Default for WireSetup {
    /// Free loopback ports, bodies 1 (UAV) and 2 (reel exit), a z-up stream.
    fn default() -> Self {
        WireSetup {
            surrogate_to: None,
            mocap_to: None,
            mocap_multicast: None,
            uav_body_id: 1,
            reel_body_id: 2,
            mocap_up_axis: UpAxis::Z,
        }
    }
}

/// What went over the wires.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct WireCounters {
    /// Surrogate datagrams sent.
    pub surrogate_sent: u64,
    /// NatNet frames sent.
    pub mocap_sent: u64,
    /// UBX frames written.
    pub dgps_sent: u64,
    /// MIP packets written.
    pub imu2_sent: u64,
    /// IMU 1 samples written to the IIO folder.
    pub imu1_sent: u64,
    /// IMU 1 samples whose files could not be written (counted, then carried on).
    pub imu1_errors: u64,
    /// UDP sends that failed (counted, then carried on).
    pub udp_errors: u64,
    /// Bytes dropped because a pseudo-terminal was full (nobody reading).
    pub pty_dropped_bytes: u64,
    /// The CAN drives' pty (zero without CAN nodes).
    pub can: CanCounters,
}

/// One pseudo-terminal: the master the plant writes (and reads, for SLCAN), a slave kept open,
/// the slave's path.
pub(crate) struct Pty {
    master: TTYPort,
    _slave: TTYPort,
    pub(crate) path: String,
}

impl Pty {
    pub(crate) fn open() -> io::Result<Pty> {
        let (master, slave) = TTYPort::pair().map_err(io::Error::other)?;
        let path = slave
            .name()
            .ok_or_else(|| io::Error::other("the pseudo-terminal has no slave path"))?;
        set_nonblocking(master.as_raw_fd())?;
        Ok(Pty {
            master,
            _slave: slave,
            path,
        })
    }

    /// Reads what the slave's user wrote, without blocking: the bytes read (0 when none).
    pub(crate) fn read_available(&mut self, buf: &mut [u8]) -> usize {
        loop {
            // SAFETY: a valid descriptor and a pointer/length pair into a live buffer.
            let n =
                unsafe { libc::read(self.master.as_raw_fd(), buf.as_mut_ptr().cast(), buf.len()) };
            if n > 0 {
                return n as usize;
            }
            if n < 0 && io::Error::last_os_error().kind() == io::ErrorKind::Interrupted {
                continue;
            }
            return 0; // EAGAIN (nothing), EIO (no slave) or end of file
        }
    }

    /// Writes as much of `bytes` as fits; returns the number dropped.
    pub(crate) fn write_or_drop(&mut self, bytes: &[u8]) -> u64 {
        let mut done = 0;
        while done < bytes.len() {
            let rest = &bytes[done..];
            // SAFETY: a valid descriptor and a pointer/length pair into a live slice.
            let n =
                unsafe { libc::write(self.master.as_raw_fd(), rest.as_ptr().cast(), rest.len()) };
            if n > 0 {
                done += n as usize;
                continue;
            }
            let interrupted =
                n < 0 && io::Error::last_os_error().kind() == io::ErrorKind::Interrupted;
            if !interrupted {
                break; // EAGAIN (full) or an error: drop the rest
            }
        }
        (bytes.len() - done) as u64
    }
}

fn set_nonblocking(fd: i32) -> io::Result<()> {
    // SAFETY: fcntl on a descriptor we own, with integer arguments.
    let flags = unsafe { libc::fcntl(fd, libc::F_GETFL) };
    // SAFETY: as above.
    if flags < 0 || unsafe { libc::fcntl(fd, libc::F_SETFL, flags | libc::O_NONBLOCK) } < 0 {
        return Err(io::Error::last_os_error());
    }
    Ok(())
}

/// A free loopback UDP port, found by binding port 0 and letting it go. Another program could
/// take it before the receiver binds it; on loopback in a test that is unlikely.
fn free_loopback_addr() -> io::Result<SocketAddr> {
    UdpSocket::bind(SocketAddrV4::new(Ipv4Addr::LOCALHOST, 0))?.local_addr()
}

/// The open wires.
pub struct Wires {
    surrogate_tx: UdpSocket,
    surrogate_to: SocketAddr,
    mocap_tx: UdpSocket,
    mocap_to: SocketAddr,
    mocap_link: MocapLink,
    mocap_to_world: StreamToWorld,
    dgps: Pty,
    imu2: Pty,
    imu1: IioAccelFolder,
    sequence: u32,
    frame_number: i32,
    /// CLOCK_REALTIME ns at source time 0.
    realtime_epoch_ns: u64,
    mocap_frame: natnet::MocapFrame,
    buf: Vec<u8>,
    counters: WireCounters,
    can: Option<CanNodes>,
}

impl std::fmt::Debug for Wires {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Wires")
            .field("surrogate_to", &self.surrogate_to)
            .field("mocap_to", &self.mocap_to)
            .field("dgps", &self.dgps.path)
            .field("imu2", &self.imu2.path)
            .field("imu1", &self.imu1.path())
            .finish()
    }
}

fn body(id: i32) -> natnet::RigidBody {
    natnet::RigidBody {
        id,
        position_m: [0.0; 3],
        orientation_xyzw: [0.0, 0.0, 0.0, 1.0],
        mean_error_m: 0.0002,
        tracking_valid: true,
    }
}

impl Wires {
    /// Opens the pseudo-terminals and sockets.
    pub fn open(setup: &WireSetup) -> io::Result<Wires> {
        let loopback = SocketAddrV4::new(Ipv4Addr::LOCALHOST, 0);
        let surrogate_to = match setup.surrogate_to {
            Some(a) => a,
            None => free_loopback_addr()?,
        };
        let (mocap_tx, mocap_to, mocap_link) = match setup.mocap_multicast {
            Some((group, port, interface)) => (
                udp::multicast_sender(interface)?,
                SocketAddr::from(SocketAddrV4::new(group, port)),
                MocapLink {
                    listen: SocketAddrV4::new(Ipv4Addr::UNSPECIFIED, port).into(),
                    multicast_group: Some(group),
                    interface: Some(interface),
                    uav_body_id: setup.uav_body_id,
                    reel_body_id: setup.reel_body_id,
                    up_axis: Some(setup.mocap_up_axis),
                    rotation_deg: None,
                    offset_m: None,
                },
            ),
            None => {
                let to = match setup.mocap_to {
                    Some(a) => a,
                    None => free_loopback_addr()?,
                };
                let link = MocapLink {
                    listen: to,
                    multicast_group: None,
                    interface: None,
                    uav_body_id: setup.uav_body_id,
                    reel_body_id: setup.reel_body_id,
                    up_axis: Some(setup.mocap_up_axis),
                    rotation_deg: None,
                    offset_m: None,
                };
                (UdpSocket::bind(loopback)?, to, link)
            }
        };
        let realtime_epoch_ns = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as u64);
        Ok(Wires {
            surrogate_tx: UdpSocket::bind(loopback)?,
            surrogate_to,
            mocap_tx,
            mocap_to,
            mocap_frame: natnet::MocapFrame {
                frame_number: 0,
                rigid_bodies: vec![body(setup.uav_body_id), body(setup.reel_body_id)],
                timestamp_s: 0.0,
                transmit_ticks: 0,
            },
            mocap_to_world: mocap_link
                .stream_to_world()
                .map_err(|e| io::Error::new(io::ErrorKind::InvalidInput, e.to_string()))?,
            mocap_link,
            dgps: Pty::open()?,
            imu2: Pty::open()?,
            imu1: IioAccelFolder::create(MPU9250_2G_SCALE_MPS2_PER_COUNT)?,
            sequence: 0,
            frame_number: 0,
            realtime_epoch_ns,
            buf: Vec::with_capacity(256),
            counters: WireCounters::default(),
            can: None,
        })
    }

    /// Adds the CAN drives (their pty goes into the devices file's `[can]`).
    pub fn attach_can(&mut self, nodes: CanNodes) {
        self.can = Some(nodes);
    }

    /// The CAN drives, when attached.
    pub fn can_mut(&mut self) -> Option<&mut CanNodes> {
        self.can.as_mut()
    }

    /// The devices file that points at these wires (`[can]` when the drives are attached).
    pub fn devices(&self) -> DevicesFile {
        DevicesFile {
            surrogate: Some(SurrogateLink {
                listen: self.surrogate_to,
            }),
            mocap: Some(self.mocap_link.clone()),
            dgps: Some(SerialLink {
                port: self.dgps.path.clone(),
                baud: DGPS_BAUD,
            }),
            imu2: Some(SerialLink {
                port: self.imu2.path.clone(),
                baud: IMU2_BAUD,
            }),
            imu1: Some(IioLink {
                path: self.imu1.path().to_owned(),
            }),
            can: self.can.as_ref().map(CanNodes::devices_section),
            ..DevicesFile::default()
        }
    }

    /// The counters so far.
    pub fn counters(&self) -> WireCounters {
        WireCounters {
            can: self
                .can
                .as_ref()
                .map(CanNodes::counters)
                .unwrap_or_default(),
            ..self.counters
        }
    }

    /// Encodes and sends every sample of `batch`.
    pub fn send(&mut self, batch: &SensorBatch) {
        for s in &batch.surrogate {
            self.send_surrogate(s);
        }
        for m in &batch.mocap {
            self.send_mocap(m);
        }
        for d in &batch.dgps {
            self.send_dgps(d);
        }
        for i in &batch.imu2 {
            self.send_imu2(i);
        }
        for i in &batch.imu1 {
            self.send_imu1(i);
        }
    }

    fn send_imu1(&mut self, i: &ImuSample) {
        match self.imu1.write_mps2(i.specific_force_mps2.to_array()) {
            Ok(()) => self.counters.imu1_sent += 1,
            Err(_) => self.counters.imu1_errors += 1,
        }
    }

    fn send_surrogate(&mut self, s: &SurrogateSample) {
        let sample = datagram::SurrogateSample {
            sequence: self.sequence,
            sender_time_ns: self.realtime_epoch_ns + (s.sender_time_s * 1e9).round() as u64,
            load_n: s.load_n,
            arrival_angle_rad: s.arrival_angle_rad,
            status: datagram::status::LOAD_OK | datagram::status::ANGLE_OK,
        };
        self.sequence = self.sequence.wrapping_add(1);
        match self
            .surrogate_tx
            .send_to(&datagram::encode(&sample), self.surrogate_to)
        {
            Ok(_) => self.counters.surrogate_sent += 1,
            Err(_) => self.counters.udp_errors += 1,
        }
    }

    fn send_mocap(&mut self, m: &MocapSample) {
        self.frame_number = self.frame_number.wrapping_add(1);
        let frame = &mut self.mocap_frame;
        frame.frame_number = self.frame_number;
        frame.timestamp_s = m.capture_time_s;
        frame.transmit_ticks = MonotonicClock::new().now();
        let stream = |p| self.mocap_to_world.to_stream(p).to_array();
        frame.rigid_bodies[0].position_m = stream(m.uav_m);
        frame.rigid_bodies[1].position_m = stream(m.reel_exit_m);
        // natnet::encode returns a fresh Vec (one small allocation per frame, 120 Hz).
        match self.mocap_tx.send_to(&natnet::encode(frame), self.mocap_to) {
            Ok(_) => self.counters.mocap_sent += 1,
            Err(_) => self.counters.udp_errors += 1,
        }
    }

    fn send_dgps(&mut self, d: &DgpsSample) {
        let msg = ubx::RelPosNed {
            version: 0,
            ref_station_id: 0,
            itow_ms: d.itow_ms,
            rel_n_m: d.rel_ned_m.x(),
            rel_e_m: d.rel_ned_m.y(),
            rel_d_m: d.rel_ned_m.z(),
            acc_n_m: 0.014,
            acc_e_m: 0.014,
            acc_d_m: 0.02,
            gnss_fix_ok: d.valid,
            diff_soln: d.valid,
            rel_pos_valid: d.valid,
            carr_soln: if d.valid { 2 } else { 0 },
            is_moving: true,
            ref_pos_miss: false,
            ref_obs_miss: false,
            v1: None,
        };
        self.buf.clear();
        ubx::encode_relposned_into(&msg, &mut self.buf);
        let dropped = self.dgps.write_or_drop(&self.buf);
        self.counters.pty_dropped_bytes += dropped;
        self.counters.dgps_sent += 1;
    }

    fn send_imu2(&mut self, i: &ImuSample) {
        self.buf.clear();
        mip::encode_packet_into(
            mip::SET_IMU,
            &[mip::accel_field(i.specific_force_mps2.to_array())],
            &mut self.buf,
        );
        let dropped = self.imu2.write_or_drop(&self.buf);
        self.counters.pty_dropped_bytes += dropped;
        self.counters.imu2_sent += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::devices::mocap_frame::StreamPosition;
    use crate::plant_process::source::{FakeSource, SampleSource};
    use std::io::Read;
    use std::time::Duration;

    fn setup() -> WireSetup {
        WireSetup {
            uav_body_id: 1,
            reel_body_id: 2,
            ..WireSetup::default()
        }
    }

    #[test]
    fn a_full_pseudo_terminal_drops_bytes_instead_of_blocking() {
        let mut wires = Wires::open(&setup()).unwrap();
        let mut src = FakeSource::new(0);
        let mut batch = SensorBatch::default();
        // 2000 s of dGPS and IMU 2 (≈ 8 000 UBX frames, 200 000 MIP packets, MBs) with no reader.
        for _ in 0..2000 {
            batch.clear();
            src.advance(1.0, &mut batch).unwrap();
            batch.surrogate.clear();
            batch.mocap.clear();
            batch.imu1.clear();
            wires.send(&batch);
        }
        let c = wires.counters();
        assert_eq!(c.imu2_sent, 200_001);
        assert!(c.pty_dropped_bytes > 1_000_000, "{c:?}");
    }

    #[test]
    fn a_y_up_stream_is_streamed_like_motive_and_named_in_the_devices_file() {
        let mut wires = Wires::open(&WireSetup {
            mocap_up_axis: UpAxis::Y,
            ..setup()
        })
        .unwrap();
        let link = wires.devices().mocap.expect("[mocap]");
        assert_eq!(link.up_axis, Some(UpAxis::Y));
        let rx = UdpSocket::bind(link.listen).unwrap();
        rx.set_read_timeout(Some(Duration::from_secs(2))).unwrap();
        let (uav, reel) = ([1.0, 2.0, 5.5], [0.25, -0.5, 0.75]);
        wires.send(&SensorBatch {
            mocap: vec![MocapSample {
                capture_time_s: 0.0,
                arrival_time_s: 0.0,
                uav_m: crate::frame::Vector::new(uav),
                reel_exit_m: crate::frame::Vector::new(reel),
            }],
            ..SensorBatch::default()
        });
        let mut buf = [0u8; 512];
        let n = rx.recv(&mut buf).unwrap();
        let frame = natnet::decode(&buf[..n]).unwrap();
        let got = frame.rigid_bodies[0].position_m;
        // Motive's y-up: the height on y, world y on −z.
        let want = [1.0, 5.5, -2.0];
        assert!(
            got.iter().zip(want).all(|(g, w)| (g - w).abs() < 1e-6),
            "{got:?}"
        );
        // The devices file's frame brings both bodies back to the world frame.
        let to_world = link.stream_to_world().unwrap();
        for (body, world) in frame.rigid_bodies.iter().zip([uav, reel]) {
            let w = to_world
                .to_world(StreamPosition::new(body.position_m))
                .to_array();
            assert!(
                w.iter().zip(world).all(|(g, w)| (g - w).abs() < 1e-6),
                "{w:?}"
            );
        }
    }

    #[test]
    fn the_devices_file_points_at_readable_terminals() {
        let mut wires = Wires::open(&setup()).unwrap();
        let devices = wires.devices();
        let dgps = devices.dgps.unwrap();
        let mut port = serialport::new(&dgps.port, dgps.baud)
            .timeout(Duration::from_millis(500))
            .open()
            .unwrap();
        let mut batch = SensorBatch::default();
        FakeSource::new(0).advance(0.0, &mut batch).unwrap();
        assert_eq!(batch.dgps.len(), 1);
        wires.send(&batch);
        let mut buf = [0u8; 128];
        let n = port.read(&mut buf).unwrap();
        let (fixes, counters) = ubx::UbxDecoder::decode_all(&buf[..n]);
        assert_eq!(fixes.len(), 1, "{counters:?}");
        assert_eq!(
            fixes[0].rel_n_m,
            (batch.dgps[0].rel_ned_m[0] * 1e4).round() / 1e4
        );
    }

    #[test]
    fn imu1_is_an_iio_folder_that_tracks_the_samples_and_goes_at_drop() {
        let mut wires = Wires::open(&setup()).unwrap();
        let dir = wires.devices().imu1.expect("[imu1]").path;
        let accel = crate::devices::iio::IioAccel::open(&dir).unwrap();
        assert_eq!(
            accel.scale_mps2_per_count(),
            MPU9250_2G_SCALE_MPS2_PER_COUNT
        );
        let mut batch = SensorBatch::default();
        let mut src = FakeSource::new(5);
        src.advance(2.0, &mut batch).unwrap();
        assert_eq!(batch.imu1.len(), 201);
        for i in &batch.imu1 {
            let one = SensorBatch {
                imu1: vec![*i],
                ..SensorBatch::default()
            };
            wires.send(&one);
            let got = accel.read_mps2().unwrap();
            for (g, w) in got.iter().zip(i.specific_force_mps2.to_array()) {
                // Within half a count (the fake's values are well inside ±2 g).
                let half = MPU9250_2G_SCALE_MPS2_PER_COUNT / 2.0 + 1e-12;
                assert!(
                    (g - w).abs() <= half,
                    "{got:?} vs {:?}",
                    i.specific_force_mps2
                );
            }
        }
        assert_eq!(wires.counters().imu1_sent, 201);
        assert_eq!(wires.counters().imu1_errors, 0);
        drop(wires);
        assert!(!dir.exists(), "the IIO folder is removed with the wires");
    }
}
