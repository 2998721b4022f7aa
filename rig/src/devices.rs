//! The devices file (`devices.toml`): where each hardware link of the rig is, and the watchdog
//! limits of every input stream. `rig run --backend hw --devices FILE` reads it; `rig plant`
//! writes one that points at its pseudo-terminals and loopback sockets.
//!
//! Every section is optional (a run needs only the devices its experiment uses, see
//! [`DevicesFile::require`]); unknown keys are rejected and every error names the key. Watchdog
//! ages are in seconds; the defaults ([`default_limits`]) allow about ten periods of each stream
//! (dGPS: four, i.e. one second at 4 Hz). `[mocap]` states the stream's frame (`up_axis`,
//! required; `rotation_deg`, `offset_m`): see [`MocapLink`] and [`mocap_frame`]. The format with
//! an example is in `docs/realtime.md`.

use std::net::{Ipv4Addr, SocketAddr};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

pub use self::mocap_frame::UpAxis;
use self::mocap_frame::{FrameError, StreamToWorld};
use crate::config::{self, ConfigError, InvalidValue, Validate};
use crate::link::can::config::CanConfig;
use crate::rt::WatchdogLimits;

/// The devices file.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DevicesFile {
    /// The UAV surrogate's datagrams (UDP, 100 Hz).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub surrogate: Option<SurrogateLink>,
    /// Motion capture, NatNet (UDP, 120 Hz).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mocap: Option<MocapLink>,
    /// The RTK dGPS, UBX-NAV-RELPOSNED (serial, 4 Hz).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dgps: Option<SerialLink>,
    /// IMU 2, the 3DM-GX5-25, MIP (serial, 100 Hz).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub imu2: Option<SerialLink>,
    /// IMU 1, the BeagleBone Blue's MPU-9250 (Linux IIO).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub imu1: Option<IioLink>,
    /// The CAN bus of the spool and slider drives: the `[can]` table of
    /// [`crate::link::can::config`] (bus, timing, `[[can.node]]` drives).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub can: Option<CanConfig>,
    /// Watchdog limits per stream (defaults where absent).
    #[serde(default, skip_serializing_if = "WatchdogTable::is_default")]
    pub watchdog: WatchdogTable,
}

/// The surrogate's UDP link.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurrogateLink {
    /// Where the controller listens, e.g. `0.0.0.0:9870`.
    pub listen: SocketAddr,
}

/// The motion-capture UDP link and the stream's frame.
///
/// `up_axis` is required (checked by [`Validate`], so that the error names the key and says
/// why): a hardware run always uses the MoCap positions when the section is there (the feedback,
/// the logged `mocap_dz_m`/`mocap_dr_m`, the theory columns), and Motive streams y-up by default,
/// where a wrong guess turns a horizontal axis into Δz without any error. `rotation_deg` and
/// `offset_m` place the levelled stream in the world frame ([`mocap_frame`] has the conversion).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MocapLink {
    /// Where the controller listens (unicast), or the port to bind with `multicast_group`.
    pub listen: SocketAddr,
    /// The multicast group to join (Motive's default is 239.255.42.99); absent: unicast.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub multicast_group: Option<Ipv4Addr>,
    /// The address of the interface that joins the group (required with `multicast_group`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub interface: Option<Ipv4Addr>,
    /// The rigid body that is the UAV attachment.
    #[serde(default = "default_uav_body")]
    pub uav_body_id: i32,
    /// The rigid body that is the reel's tether exit.
    #[serde(default = "default_reel_body")]
    pub reel_body_id: i32,
    /// The stream's up axis, `"y"` (Motive's default) or `"z"`: required (absent only so that
    /// validation can name it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub up_axis: Option<UpAxis>,
    /// Yaw of the levelled stream axes about world z, degrees, counter-clockwise from above
    /// (absent: 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotation_deg: Option<f64>,
    /// The stream's origin in the world frame, m (absent: the world origin).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub offset_m: Option<[f64; 3]>,
}

/// The reason of a devices file's `[mocap]` without `up_axis`.
pub const UP_AXIS_REQUIRED: &str = "required: the up axis of the MoCap stream, \"y\" or \"z\" \
     (Motive streams y-up by default; its streaming setting \"Up Axis\" can make it z-up). \
     A run uses the MoCap positions whenever [mocap] is present, and a wrong axis would turn a \
     horizontal distance into Δz without any error";

impl MocapLink {
    /// The conversion of this stream's positions into the world frame, validated: an error
    /// names the key (`mocap.up_axis`, `mocap.rotation_deg`, `mocap.offset_m`).
    pub fn stream_to_world(&self) -> Result<StreamToWorld, InvalidValue> {
        let up = self
            .up_axis
            .ok_or_else(|| invalid("mocap.up_axis".into(), UP_AXIS_REQUIRED))?;
        StreamToWorld::new(
            up,
            self.rotation_deg.unwrap_or(0.0),
            self.offset_m.unwrap_or([0.0; 3]),
        )
        .map_err(|e| {
            let key = match e {
                FrameError::Rotation(_) => "mocap.rotation_deg",
                FrameError::Offset(_) => "mocap.offset_m",
            };
            invalid(key.into(), e.to_string())
        })
    }
}

fn default_uav_body() -> i32 {
    1
}

fn default_reel_body() -> i32 {
    2
}

/// A serial port.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SerialLink {
    /// The device path, e.g. `/dev/ttyACM0` (or a pseudo-terminal's `/dev/pts/N`).
    pub port: String,
    /// Baud rate.
    pub baud: u32,
}

/// A Linux IIO device.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IioLink {
    /// The IIO device folder, e.g. `/sys/bus/iio/devices/iio:device1` (holds `in_accel_*_raw`).
    pub path: PathBuf,
}

/// The input streams that have a watchdog.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Stream {
    /// Surrogate datagrams.
    Surrogate,
    /// Motion capture.
    Mocap,
    /// dGPS relative position.
    Dgps,
    /// IMU 1.
    Imu1,
    /// IMU 2.
    Imu2,
    /// The drives' CAN messages (PDOs, heartbeats).
    Can,
}

impl Stream {
    /// Every stream.
    pub const ALL: [Stream; 6] = [
        Stream::Surrogate,
        Stream::Mocap,
        Stream::Dgps,
        Stream::Imu1,
        Stream::Imu2,
        Stream::Can,
    ];

    /// The stream's key in the devices file.
    pub fn key(self) -> &'static str {
        match self {
            Stream::Surrogate => "surrogate",
            Stream::Mocap => "mocap",
            Stream::Dgps => "dgps",
            Stream::Imu1 => "imu1",
            Stream::Imu2 => "imu2",
            Stream::Can => "can",
        }
    }
}

/// One stream's watchdog settings; absent values take the stream's default.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WatchdogEntry {
    /// Maximum age of the newest good sample, s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_age_s: Option<f64>,
    /// Garbage allowed since the newest good sample (bad datagrams for UDP links; bad frames plus
    /// garbage bytes for serial links; bad frames for CAN).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub garbage_limit: Option<u64>,
}

/// The `[watchdog]` table: one optional entry per stream.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WatchdogTable {
    /// Surrogate datagrams.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub surrogate: Option<WatchdogEntry>,
    /// Motion capture.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mocap: Option<WatchdogEntry>,
    /// dGPS.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dgps: Option<WatchdogEntry>,
    /// IMU 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub imu1: Option<WatchdogEntry>,
    /// IMU 2.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub imu2: Option<WatchdogEntry>,
    /// CAN.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub can: Option<WatchdogEntry>,
}

/// The default limits of a stream: (maximum age s, garbage limit).
///
/// About ten periods of silence (surrogate 100 Hz → 0.1 s; MoCap 120 Hz → 0.1 s; IMUs 100 Hz →
/// 0.1 s; CAN heartbeats and PDOs at ≥ 10 Hz → 0.1 s) except the dGPS, whose 4 Hz messages miss
/// 1.35 % of the time (paper sec. 4.4): 1 s = four periods. Garbage: twenty bad datagrams on the
/// UDP links; 1024 units (about ten UBX frames' bytes) on serial links; twenty bad CAN frames.
pub fn default_limits(stream: Stream) -> (f64, u64) {
    match stream {
        Stream::Surrogate | Stream::Mocap => (0.1, 20),
        Stream::Dgps => (1.0, 1024),
        Stream::Imu1 => (0.1, 20),
        Stream::Imu2 => (0.1, 1024),
        Stream::Can => (0.1, 20),
    }
}

impl WatchdogTable {
    /// Whether every stream takes its defaults.
    pub fn is_default(&self) -> bool {
        *self == WatchdogTable::default()
    }

    fn entry(&self, stream: Stream) -> Option<WatchdogEntry> {
        match stream {
            Stream::Surrogate => self.surrogate,
            Stream::Mocap => self.mocap,
            Stream::Dgps => self.dgps,
            Stream::Imu1 => self.imu1,
            Stream::Imu2 => self.imu2,
            Stream::Can => self.can,
        }
    }

    /// A watchdog for `stream` with the limits in force, started at `now_ns`.
    pub fn watchdog(&self, stream: Stream, now_ns: crate::rt::Nanos) -> crate::rt::StreamWatchdog {
        crate::rt::StreamWatchdog::new(self.limits(stream), now_ns)
    }

    /// The limits in force for `stream` (file values over defaults).
    pub fn limits(&self, stream: Stream) -> WatchdogLimits {
        let (age_s, garbage) = default_limits(stream);
        let entry = self.entry(stream).unwrap_or_default();
        WatchdogLimits::from_seconds(
            entry.max_age_s.unwrap_or(age_s),
            entry.garbage_limit.unwrap_or(garbage),
        )
    }
}

fn invalid(key: String, reason: impl Into<String>) -> InvalidValue {
    InvalidValue::new(key, reason)
}

fn check_serial(key: &str, link: &SerialLink) -> Result<(), InvalidValue> {
    if link.port.trim().is_empty() {
        return Err(invalid(format!("{key}.port"), "must name a serial port"));
    }
    if link.baud == 0 {
        return Err(invalid(format!("{key}.baud"), "must be > 0"));
    }
    Ok(())
}

fn check_mocap(m: &MocapLink) -> Result<(), InvalidValue> {
    if let Some(group) = m.multicast_group {
        if !group.is_multicast() {
            return Err(invalid(
                "mocap.multicast_group".into(),
                format!("{group} is not an IPv4 multicast group (224.0.0.0/4)"),
            ));
        }
        if m.interface.is_none() {
            return Err(invalid(
                "mocap.interface".into(),
                "required with mocap.multicast_group (the address of the interface to join on)",
            ));
        }
    }
    if m.uav_body_id == m.reel_body_id {
        return Err(invalid(
            "mocap.reel_body_id".into(),
            "must differ from mocap.uav_body_id",
        ));
    }
    m.stream_to_world().map(|_| ())
}

fn check_watchdog(w: &WatchdogTable) -> Result<(), InvalidValue> {
    for stream in Stream::ALL {
        if let Some(age) = w.entry(stream).and_then(|e| e.max_age_s) {
            config::positive(&format!("watchdog.{}.max_age_s", stream.key()), age)?;
            if age > 3600.0 {
                return Err(invalid(
                    format!("watchdog.{}.max_age_s", stream.key()),
                    format!("{age} s: at most 3600 s"),
                ));
            }
        }
    }
    Ok(())
}

impl Validate for DevicesFile {
    fn validate(&self) -> Result<(), InvalidValue> {
        if let Some(m) = &self.mocap {
            check_mocap(m)?;
        }
        if let Some(d) = &self.dgps {
            check_serial("dgps", d)?;
        }
        if let Some(i) = &self.imu2 {
            check_serial("imu2", i)?;
        }
        if let Some(i) = &self.imu1
            && i.path.as_os_str().is_empty()
        {
            return Err(invalid(
                "imu1.path".into(),
                "must name the IIO device folder",
            ));
        }
        if let Some(c) = &self.can {
            c.validate()?;
        }
        check_watchdog(&self.watchdog)
    }
}

impl DevicesFile {
    /// Reads and validates a devices file.
    pub fn load(path: &Path) -> Result<DevicesFile, ConfigError> {
        config::load_validated(path)
    }

    /// The TOML text of this file.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a devices file always serialises")
    }

    /// Writes the file atomically (a temporary beside it, then a rename), so that a reader never
    /// sees half of it.
    pub fn write(&self, path: &Path) -> std::io::Result<()> {
        let mut tmp = path.as_os_str().to_owned();
        tmp.push(".tmp");
        let tmp = PathBuf::from(tmp);
        let text = format!("# Devices file (docs/realtime.md).\n{}", self.to_toml());
        std::fs::write(&tmp, text)?;
        std::fs::rename(&tmp, path)
    }

    /// An error naming the missing section when a run needs `stream`'s device.
    pub fn require(&self, stream: Stream) -> Result<(), InvalidValue> {
        let present = match stream {
            Stream::Surrogate => self.surrogate.is_some(),
            Stream::Mocap => self.mocap.is_some(),
            Stream::Dgps => self.dgps.is_some(),
            Stream::Imu1 => self.imu1.is_some(),
            Stream::Imu2 => self.imu2.is_some(),
            Stream::Can => self.can.is_some(),
        };
        if present {
            Ok(())
        } else {
            Err(invalid(
                stream.key().into(),
                "this run needs the device, but the devices file has no such section",
            ))
        }
    }
}

pub mod capture;
pub mod iio;
pub mod mocap_frame;
pub mod receive;

#[cfg(test)]
mod tests;
