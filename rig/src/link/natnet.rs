//! OptiTrack NatNet 3.1 frames of data (message id 7, `NAT_FRAMEOFDATA`): rigid bodies.
//!
//! One UDP datagram = header `message_id: u16, payload_len: u16` + payload, all little-endian.
//! The NatNet 3.1 bitstream (Motive 2.1+; Motive 3.x can stream it too) frame-of-data payload, in
//! order — `i32` counts, `f32` coordinates unless noted:
//!
//! 1. `frame_number: i32`
//! 2. marker sets: `count`, each `name\0, n_markers, n × (x, y, z)` — skipped
//! 3. unlabeled ("other") markers: `count, count × (x, y, z)` — skipped
//! 4. rigid bodies: `count`, each `id: i32, x, y, z, qx, qy, qz, qw, mean_error, params: i16`
//!    (params bit 0 = tracking valid) — **decoded**
//! 5. skeletons: `count`, each `id, n_bodies, n × rigid body as in 4` — skipped
//! 6. labeled markers: `count`, each `id, x, y, z, size, params: i16, residual` — skipped
//! 7. force plates, then 8. devices: `count`, each `id, n_channels, per channel (n_frames,
//!    n_frames × f32)` — skipped
//! 9. `timecode: u32, timecode_sub: u32, timestamp: f64` (s), `camera_mid_exposure: u64,
//!    camera_data_received: u64, transmit: u64` (high-resolution clock ticks), `params: i16`
//!    (bit 0 recording, bit 1 tracked models changed), `end_of_data: i32 = 0` (optional on receive)
//!
//! Units and frame: as Motive streams them — positions in metres (Motive's streaming unit must
//! be metres), the **stream frame** (Motive's right-handed frame, y up by default, z up when its
//! "Up Axis" streaming setting is Z), quaternion `(x, y, z, w)`. This module never changes frames:
//! the receiver (`crate::devices::receive`) converts positions to the rig's z-up world frame
//! with the devices file's `[mocap] up_axis` (`crate::devices::mocap_frame`). Mean marker error
//! in metres.
//! Every read is bounds-checked and every count checked against the bytes left, so hostile
//! datagrams give [`NatNetError`] and never panic or allocate without bound.

/// Message id of a frame of data.
pub const NAT_FRAMEOFDATA: u16 = 7;
/// The default multicast group Motive streams to.
pub const DEFAULT_MULTICAST_GROUP: std::net::Ipv4Addr = std::net::Ipv4Addr::new(239, 255, 42, 99);
/// The default data port.
pub const DEFAULT_DATA_PORT: u16 = 1511;

/// One rigid body of a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidBody {
    /// Rigid body id (Motive's streaming id).
    pub id: i32,
    /// Position x, y, z in the stream frame (as Motive sends it, not converted), m.
    pub position_m: [f64; 3],
    /// Orientation quaternion (x, y, z, w), stream frame.
    pub orientation_xyzw: [f64; 4],
    /// Mean marker error, m.
    pub mean_error_m: f64,
    /// Whether Motive tracked the body in this frame.
    pub tracking_valid: bool,
}

/// The decoded subset of one frame of data.
#[derive(Debug, Clone, PartialEq)]
pub struct MocapFrame {
    /// Frame number.
    pub frame_number: i32,
    /// Rigid bodies (top level; skeleton bones are not included).
    pub rigid_bodies: Vec<RigidBody>,
    /// Motive's timestamp of the frame, s.
    pub timestamp_s: f64,
    /// Transmit time on Motive's high-resolution clock, ticks.
    pub transmit_ticks: u64,
}

/// Sections the encoder can add so that a decoder's skipping is exercised (counts of items).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FrameExtras {
    /// Marker sets of 3 markers each.
    pub marker_sets: u8,
    /// Unlabeled markers.
    pub unlabeled_markers: u8,
    /// Skeletons of 2 bones each.
    pub skeletons: u8,
    /// Labeled markers.
    pub labeled_markers: u8,
    /// Force plates of 2 channels × 1 frame.
    pub force_plates: u8,
}

/// Why a datagram was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum NatNetError {
    /// Shorter than its header, or its length field disagrees with its size.
    #[error("datagram of {got} bytes, header says {want}")]
    BadLength {
        /// Bytes received.
        got: usize,
        /// 4 + payload length from the header.
        want: usize,
    },
    /// Not a frame of data (another NatNet message: counted, not an error of the link).
    #[error("message id {0} is not a frame of data")]
    NotFrame(u16),
    /// The payload ended inside a section.
    #[error("frame ends inside {section} at byte {offset}")]
    Truncated {
        /// Section being read.
        section: &'static str,
        /// Payload offset.
        offset: usize,
    },
    /// A count is negative or larger than the bytes left could hold.
    #[error("impossible {section} count {count} at byte {offset}")]
    BadCount {
        /// Section being read.
        section: &'static str,
        /// The count.
        count: i32,
        /// Payload offset.
        offset: usize,
    },
}

struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize, section: &'static str) -> Result<&'a [u8], NatNetError> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.b.len());
        let end = end.ok_or(NatNetError::Truncated {
            section,
            offset: self.at,
        })?;
        let s = &self.b[self.at..end];
        self.at = end;
        Ok(s)
    }

    fn array<const N: usize>(&mut self, section: &'static str) -> Result<[u8; N], NatNetError> {
        let mut a = [0u8; N];
        a.copy_from_slice(self.take(N, section)?);
        Ok(a)
    }

    fn i32(&mut self, s: &'static str) -> Result<i32, NatNetError> {
        self.array(s).map(i32::from_le_bytes)
    }

    fn f32(&mut self, s: &'static str) -> Result<f64, NatNetError> {
        self.array(s).map(|a| f64::from(f32::from_le_bytes(a)))
    }

    fn i16(&mut self, s: &'static str) -> Result<i16, NatNetError> {
        self.array(s).map(i16::from_le_bytes)
    }

    /// A count of items each at least `min_size` bytes long.
    fn count(&mut self, section: &'static str, min_size: usize) -> Result<usize, NatNetError> {
        let offset = self.at;
        let count = self.i32(section)?;
        let left = self.b.len() - self.at;
        match usize::try_from(count) {
            Ok(n) if n.saturating_mul(min_size) <= left => Ok(n),
            _ => Err(NatNetError::BadCount {
                section,
                count,
                offset,
            }),
        }
    }

    fn skip(&mut self, n: usize, section: &'static str) -> Result<(), NatNetError> {
        self.take(n, section).map(|_| ())
    }

    fn skip_name(&mut self, section: &'static str) -> Result<(), NatNetError> {
        let rest = &self.b[self.at..];
        let nul = rest
            .iter()
            .position(|&c| c == 0)
            .ok_or(NatNetError::Truncated {
                section,
                offset: self.at,
            })?;
        self.skip(nul + 1, section)
    }
}

const RIGID_BODY_SIZE: usize = 4 + 7 * 4 + 4 + 2;

fn read_rigid_body(r: &mut Reader<'_>) -> Result<RigidBody, NatNetError> {
    const S: &str = "rigid body";
    let id = r.i32(S)?;
    let mut v = [0.0; 7];
    for x in &mut v {
        *x = r.f32(S)?;
    }
    let mean_error_m = r.f32(S)?;
    let params = r.i16(S)?;
    Ok(RigidBody {
        id,
        position_m: [v[0], v[1], v[2]],
        orientation_xyzw: [v[3], v[4], v[5], v[6]],
        mean_error_m,
        tracking_valid: params & 1 != 0,
    })
}

fn skip_channels(r: &mut Reader<'_>, section: &'static str) -> Result<(), NatNetError> {
    for _ in 0..r.count(section, 8)? {
        r.i32(section)?;
        for _ in 0..r.count(section, 4)? {
            let frames = r.count(section, 4)?;
            r.skip(frames * 4, section)?;
        }
    }
    Ok(())
}

fn skip_before_rigid_bodies(r: &mut Reader<'_>) -> Result<(), NatNetError> {
    for _ in 0..r.count("marker set", 5)? {
        r.skip_name("marker set")?;
        let n = r.count("marker set", 12)?;
        r.skip(n * 12, "marker set")?;
    }
    let n = r.count("unlabeled markers", 12)?;
    r.skip(n * 12, "unlabeled markers")
}

fn skip_after_rigid_bodies(r: &mut Reader<'_>) -> Result<(), NatNetError> {
    for _ in 0..r.count("skeleton", 8)? {
        r.i32("skeleton")?;
        for _ in 0..r.count("skeleton", RIGID_BODY_SIZE)? {
            read_rigid_body(r)?;
        }
    }
    let n = r.count("labeled markers", 26)?;
    r.skip(n * 26, "labeled markers")?;
    skip_channels(r, "force plate")?;
    skip_channels(r, "device")
}

/// Decodes one datagram (header included).
pub fn decode(datagram: &[u8]) -> Result<MocapFrame, NatNetError> {
    if datagram.len() < 4 {
        return Err(NatNetError::BadLength {
            got: datagram.len(),
            want: 4,
        });
    }
    let id = u16::from_le_bytes([datagram[0], datagram[1]]);
    let want = 4 + usize::from(u16::from_le_bytes([datagram[2], datagram[3]]));
    if datagram.len() != want {
        return Err(NatNetError::BadLength {
            got: datagram.len(),
            want,
        });
    }
    if id != NAT_FRAMEOFDATA {
        return Err(NatNetError::NotFrame(id));
    }
    let r = &mut Reader {
        b: &datagram[4..],
        at: 0,
    };
    let frame_number = r.i32("frame number")?;
    skip_before_rigid_bodies(r)?;
    let n = r.count("rigid bodies", RIGID_BODY_SIZE)?;
    let rigid_bodies = (0..n)
        .map(|_| read_rigid_body(r))
        .collect::<Result<_, _>>()?;
    skip_after_rigid_bodies(r)?;
    r.skip(8, "timecode")?;
    let timestamp_s = f64::from_le_bytes(r.array("timestamp")?);
    r.skip(16, "camera timestamps")?;
    let transmit_ticks = u64::from_le_bytes(r.array("transmit timestamp")?);
    r.i16("frame params")?;
    Ok(MocapFrame {
        frame_number,
        rigid_bodies,
        timestamp_s,
        transmit_ticks,
    })
}

fn put_f32s(out: &mut Vec<u8>, values: &[f64]) {
    for &v in values {
        out.extend_from_slice(&(v as f32).to_le_bytes());
    }
}

fn put_i32(out: &mut Vec<u8>, v: i32) {
    out.extend_from_slice(&v.to_le_bytes());
}

fn put_rigid_body(out: &mut Vec<u8>, rb: &RigidBody) {
    put_i32(out, rb.id);
    put_f32s(out, &rb.position_m);
    put_f32s(out, &rb.orientation_xyzw);
    put_f32s(out, &[rb.mean_error_m]);
    out.extend_from_slice(&i16::from(rb.tracking_valid).to_le_bytes());
}

fn put_extras_before(out: &mut Vec<u8>, x: &FrameExtras) {
    put_i32(out, i32::from(x.marker_sets));
    for k in 0..x.marker_sets {
        out.extend_from_slice(format!("set{k}\0").as_bytes());
        put_i32(out, 3);
        put_f32s(out, &[0.5; 9]);
    }
    put_i32(out, i32::from(x.unlabeled_markers));
    put_f32s(out, &vec![0.25; 3 * usize::from(x.unlabeled_markers)]);
}

fn put_extras_after(out: &mut Vec<u8>, x: &FrameExtras, bone: &RigidBody) {
    put_i32(out, i32::from(x.skeletons));
    for k in 0..x.skeletons {
        put_i32(out, i32::from(k));
        put_i32(out, 2);
        put_rigid_body(out, bone);
        put_rigid_body(out, bone);
    }
    put_i32(out, i32::from(x.labeled_markers));
    for k in 0..x.labeled_markers {
        put_i32(out, i32::from(k));
        put_f32s(out, &[0.1, 0.2, 0.3, 0.014]);
        out.extend_from_slice(&0i16.to_le_bytes());
        put_f32s(out, &[0.0002]);
    }
    put_i32(out, i32::from(x.force_plates));
    for k in 0..x.force_plates {
        put_i32(out, i32::from(k));
        put_i32(out, 2);
        for _ in 0..2 {
            put_i32(out, 1);
            put_f32s(out, &[1.5]);
        }
    }
    put_i32(out, 0); // devices
}

/// Encodes a frame (with optional extra sections) as one NatNet 3.1 datagram.
pub fn encode_with(frame: &MocapFrame, extras: &FrameExtras) -> Vec<u8> {
    let mut out = vec![0u8; 4];
    out[..2].copy_from_slice(&NAT_FRAMEOFDATA.to_le_bytes());
    put_i32(&mut out, frame.frame_number);
    put_extras_before(&mut out, extras);
    put_i32(&mut out, frame.rigid_bodies.len() as i32);
    for rb in &frame.rigid_bodies {
        put_rigid_body(&mut out, rb);
    }
    let bone = frame.rigid_bodies.first().copied().unwrap_or(RigidBody {
        id: 0,
        position_m: [0.0; 3],
        orientation_xyzw: [0.0, 0.0, 0.0, 1.0],
        mean_error_m: 0.0,
        tracking_valid: false,
    });
    put_extras_after(&mut out, extras, &bone);
    out.extend_from_slice(&[0u8; 8]); // timecode, sub
    out.extend_from_slice(&frame.timestamp_s.to_le_bytes());
    out.extend_from_slice(&[0u8; 16]); // mid-exposure, data received
    out.extend_from_slice(&frame.transmit_ticks.to_le_bytes());
    out.extend_from_slice(&0i16.to_le_bytes());
    put_i32(&mut out, 0); // end of data
    let len = u16::try_from(out.len() - 4).unwrap_or(u16::MAX);
    out[2..4].copy_from_slice(&len.to_le_bytes());
    out
}

/// Encodes a frame as one NatNet 3.1 datagram (no marker sets or other sections).
pub fn encode(frame: &MocapFrame) -> Vec<u8> {
    encode_with(frame, &FrameExtras::default())
}

#[cfg(test)]
#[path = "natnet_tests.rs"]
mod tests;
