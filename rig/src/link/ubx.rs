//! UBX-NAV-RELPOSNED (class 0x01, id 0x3C): codec and streaming frame decoder.
//!
//! Frame: `B5 62 class id len_lo len_hi payload[len] ck_a ck_b`, little-endian, with the 8-bit
//! Fletcher checksum ([`super::fletcher::fletcher8`]) over class, id, length and payload.
//!
//! Payload versions accepted: version 0 (40 bytes, M8: NEO-M8P) and version 1 (64 bytes, M9/F9).
//! Frame: NED (north, east, down) vector from the reference (moving base) antenna to the rover
//! antenna, in metres. `rel_*_m = (relPos[cm] + relPosHP[0.1 mm] · 0.01) / 100`: this is the
//! arithmetic of pyubx2 1.4.0, which decoded the golden fixtures; keeping its exact order of
//! operations makes every decoded double bit-identical to the fixture CSV. Accuracies
//! `acc_*_m = acc[0.1 mm] / 10 000`. Headings (version 1) in radians (the wire carries 1e-5 deg).
//!
//! [`UbxDecoder`] accepts a byte stream in arbitrary chunks and resynchronises after damage: NMEA
//! sentences and other UBX messages are skipped whole (and counted), a frame with a bad checksum or
//! a truncated frame gives up only its first sync byte so that a good frame inside or right after it
//! is still found, and random bytes are counted as garbage. Nothing here panics on any input.

use super::fletcher::fletcher8;

/// UBX sync bytes.
pub const SYNC: [u8; 2] = [0xB5, 0x62];
/// UBX class NAV.
pub const CLASS_NAV: u8 = 0x01;
/// UBX id of NAV-RELPOSNED.
pub const ID_RELPOSNED: u8 = 0x3C;
/// Payload length of NAV-RELPOSNED version 0.
pub const LEN_V0: usize = 40;
/// Payload length of NAV-RELPOSNED version 1.
pub const LEN_V1: usize = 64;
/// Default largest payload the decoder waits for; a longer claimed length is a false sync.
pub const DEFAULT_MAX_PAYLOAD: usize = 1024;
/// Bytes of header (sync, class, id, length) and checksum around a payload.
const OVERHEAD: usize = 8;
/// Longest NMEA 0183 sentence, `$` to `\n` inclusive (82 characters by the standard).
const NMEA_MAX: usize = 82;

/// Extra fields only version 1 (M9/F9) carries.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RelPosNedV1 {
    /// Length of the relative position vector, m (relPosLength + relPosHPLength).
    pub rel_length_m: f64,
    /// Heading of the relative position vector, rad (from north, clockwise seen from above).
    pub rel_heading_rad: f64,
    /// Accuracy of the length, m.
    pub acc_length_m: f64,
    /// Accuracy of the heading, rad.
    pub acc_heading_rad: f64,
    /// flags bit 8: relPosHeadingValid.
    pub heading_valid: bool,
    /// flags bit 9: relPosNormalized.
    pub normalized: bool,
}

/// One decoded UBX-NAV-RELPOSNED message.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RelPosNed {
    /// Message version (0 or 1).
    pub version: u8,
    /// Reference station id.
    pub ref_station_id: u16,
    /// GPS time of week of the navigation epoch, ms.
    pub itow_ms: u32,
    /// North component of the relative position, m.
    pub rel_n_m: f64,
    /// East component, m.
    pub rel_e_m: f64,
    /// Down component, m (positive when the rover is below the reference).
    pub rel_d_m: f64,
    /// Accuracy of the north component, m.
    pub acc_n_m: f64,
    /// Accuracy of the east component, m.
    pub acc_e_m: f64,
    /// Accuracy of the down component, m.
    pub acc_d_m: f64,
    /// flags bit 0: gnssFixOK.
    pub gnss_fix_ok: bool,
    /// flags bit 1: diffSoln (differential corrections applied).
    pub diff_soln: bool,
    /// flags bit 2: relPosValid.
    pub rel_pos_valid: bool,
    /// flags bits 3–4: carrier-phase solution, 0 none, 1 float, 2 fixed.
    pub carr_soln: u8,
    /// flags bit 5: isMoving (moving-base mode).
    pub is_moving: bool,
    /// flags bit 6: refPosMiss.
    pub ref_pos_miss: bool,
    /// flags bit 7: refObsMiss.
    pub ref_obs_miss: bool,
    /// Version-1 fields, `None` for version 0.
    pub v1: Option<RelPosNedV1>,
}

/// Why a NAV-RELPOSNED payload was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum RelPosNedError {
    /// Length neither 40 (version 0) nor 64 (version 1), or not matching the version byte.
    #[error("NAV-RELPOSNED payload of {len} bytes with version byte {version}")]
    BadLength {
        /// Payload length.
        len: usize,
        /// Version byte (0 when the payload is empty).
        version: u8,
    },
}

fn i32_at(p: &[u8], at: usize) -> i32 {
    i32::from_le_bytes([p[at], p[at + 1], p[at + 2], p[at + 3]])
}

fn u32_at(p: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([p[at], p[at + 1], p[at + 2], p[at + 3]])
}

/// cm + 0.1 mm → m, in pyubx2's order of operations (see the module docs).
fn metres(cm: i32, hp_0p1mm: i8) -> f64 {
    (f64::from(cm) + f64::from(hp_0p1mm) * 0.01) / 100.0
}

fn acc_metres(acc_0p1mm: u32) -> f64 {
    f64::from(acc_0p1mm) / 10_000.0
}

fn heading_rad(deg_1e5: i64) -> f64 {
    (deg_1e5 as f64 * 1e-5).to_radians()
}

/// Decodes a NAV-RELPOSNED payload (the bytes between length and checksum).
pub fn decode_relposned(p: &[u8]) -> Result<RelPosNed, RelPosNedError> {
    let version = p.first().copied().unwrap_or(0);
    let (hp, acc, flags_at) = match (p.len(), version) {
        (LEN_V0, 0) => (20, 24, 36),
        (LEN_V1, 1) => (32, 36, 60),
        (len, version) => return Err(RelPosNedError::BadLength { len, version }),
    };
    let flags = u32_at(p, flags_at);
    let bit = |n: u32| flags & (1 << n) != 0;
    let v1 = (version == 1).then(|| RelPosNedV1 {
        rel_length_m: metres(i32_at(p, 20), p[35] as i8),
        rel_heading_rad: heading_rad(i64::from(i32_at(p, 24))),
        acc_length_m: acc_metres(u32_at(p, 48)),
        acc_heading_rad: heading_rad(i64::from(u32_at(p, 52))),
        heading_valid: bit(8),
        normalized: bit(9),
    });
    Ok(RelPosNed {
        version,
        ref_station_id: u16::from_le_bytes([p[2], p[3]]),
        itow_ms: u32_at(p, 4),
        rel_n_m: metres(i32_at(p, 8), p[hp] as i8),
        rel_e_m: metres(i32_at(p, 12), p[hp + 1] as i8),
        rel_d_m: metres(i32_at(p, 16), p[hp + 2] as i8),
        acc_n_m: acc_metres(u32_at(p, acc)),
        acc_e_m: acc_metres(u32_at(p, acc + 4)),
        acc_d_m: acc_metres(u32_at(p, acc + 8)),
        gnss_fix_ok: bit(0),
        diff_soln: bit(1),
        rel_pos_valid: bit(2),
        carr_soln: ((flags >> 3) & 0b11) as u8,
        is_moving: bit(5),
        ref_pos_miss: bit(6),
        ref_obs_miss: bit(7),
        v1,
    })
}

/// Metres → (cm, 0.1 mm) with both parts of the same sign, rounded to 0.1 mm and saturated at
/// the largest representable magnitude, cm = i32::MIN/MAX with the 0.1 mm part at ∓99/+99.
fn split_metres(m: f64) -> (i32, i8) {
    const HP_MAX: f64 = 99.0;
    let total = (m * 10_000.0).round();
    let lowest = f64::from(i32::MIN) * 100.0 - HP_MAX;
    let highest = f64::from(i32::MAX) * 100.0 + HP_MAX;
    let total = total.clamp(lowest, highest) as i64;
    let cm = total / 100;
    ((cm as i32), (total - cm * 100) as i8)
}

fn acc_units(m: f64) -> u32 {
    (m * 10_000.0).round().clamp(0.0, f64::from(u32::MAX)) as u32
}

fn heading_units(rad: f64) -> i64 {
    (rad.to_degrees() * 1e5).round() as i64
}

fn flags_of(msg: &RelPosNed) -> u32 {
    let mut f = u32::from(msg.gnss_fix_ok)
        | u32::from(msg.diff_soln) << 1
        | u32::from(msg.rel_pos_valid) << 2
        | u32::from(msg.carr_soln & 0b11) << 3
        | u32::from(msg.is_moving) << 5
        | u32::from(msg.ref_pos_miss) << 6
        | u32::from(msg.ref_obs_miss) << 7;
    if let Some(v1) = &msg.v1 {
        f |= u32::from(v1.heading_valid) << 8 | u32::from(v1.normalized) << 9;
    }
    f
}

/// Appends one whole UBX frame (sync, header, payload, checksum) to `out`.
pub fn encode_frame_into(class: u8, id: u8, payload: &[u8], out: &mut Vec<u8>) {
    let start = out.len();
    let len = u16::try_from(payload.len()).unwrap_or(u16::MAX);
    out.extend_from_slice(&SYNC);
    out.extend_from_slice(&[class, id]);
    out.extend_from_slice(&len.to_le_bytes());
    out.extend_from_slice(&payload[..usize::from(len)]);
    let ck = fletcher8(&out[start + 2..]);
    out.extend_from_slice(&ck);
}

/// The NAV-RELPOSNED payload of `msg` (version 1 when `msg.v1` is set, else version 0).
/// Values are rounded to the wire's resolution (0.1 mm, 1e-5 deg).
pub fn encode_relposned_payload(msg: &RelPosNed) -> Vec<u8> {
    let (n, e, d) = (
        split_metres(msg.rel_n_m),
        split_metres(msg.rel_e_m),
        split_metres(msg.rel_d_m),
    );
    let mut p = vec![0u8; if msg.v1.is_some() { LEN_V1 } else { LEN_V0 }];
    p[0] = u8::from(msg.v1.is_some());
    p[2..4].copy_from_slice(&msg.ref_station_id.to_le_bytes());
    p[4..8].copy_from_slice(&msg.itow_ms.to_le_bytes());
    p[8..12].copy_from_slice(&n.0.to_le_bytes());
    p[12..16].copy_from_slice(&e.0.to_le_bytes());
    p[16..20].copy_from_slice(&d.0.to_le_bytes());
    let (hp, acc, flags_at) = match &msg.v1 {
        None => (20, 24, 36),
        Some(v1) => {
            let (len_cm, len_hp) = split_metres(v1.rel_length_m);
            p[20..24].copy_from_slice(&len_cm.to_le_bytes());
            let heading = heading_units(v1.rel_heading_rad) as i32;
            p[24..28].copy_from_slice(&heading.to_le_bytes());
            p[35] = len_hp as u8;
            p[48..52].copy_from_slice(&acc_units(v1.acc_length_m).to_le_bytes());
            let acc_heading = heading_units(v1.acc_heading_rad).clamp(0, i64::from(u32::MAX));
            p[52..56].copy_from_slice(&(acc_heading as u32).to_le_bytes());
            (32, 36, 60)
        }
    };
    p[hp] = n.1 as u8;
    p[hp + 1] = e.1 as u8;
    p[hp + 2] = d.1 as u8;
    p[acc..acc + 4].copy_from_slice(&acc_units(msg.acc_n_m).to_le_bytes());
    p[acc + 4..acc + 8].copy_from_slice(&acc_units(msg.acc_e_m).to_le_bytes());
    p[acc + 8..acc + 12].copy_from_slice(&acc_units(msg.acc_d_m).to_le_bytes());
    p[flags_at..flags_at + 4].copy_from_slice(&flags_of(msg).to_le_bytes());
    p
}

/// Appends a whole NAV-RELPOSNED frame for `msg` to `out`.
pub fn encode_relposned_into(msg: &RelPosNed, out: &mut Vec<u8>) {
    encode_frame_into(CLASS_NAV, ID_RELPOSNED, &encode_relposned_payload(msg), out);
}

/// A whole NAV-RELPOSNED frame for `msg`.
pub fn encode_relposned(msg: &RelPosNed) -> Vec<u8> {
    let mut out = Vec::with_capacity(OVERHEAD + LEN_V1);
    encode_relposned_into(msg, &mut out);
    out
}

/// What the decoder has seen and dropped, by reason. All counts since creation unless named
/// `_since_good`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct UbxCounters {
    /// Bytes fed in.
    pub bytes: u64,
    /// NAV-RELPOSNED messages decoded and delivered.
    pub relposned: u64,
    /// Intact UBX frames of other messages, skipped.
    pub other_messages: u64,
    /// Intact NAV-RELPOSNED frames with a length or version this decoder does not know.
    pub bad_relposned: u64,
    /// NMEA sentences (`$` … `\r\n`), skipped.
    pub nmea_sentences: u64,
    /// Frames whose checksum did not match (each gives up one sync byte and the scan goes on).
    pub bad_checksums: u64,
    /// Headers claiming a payload longer than the decoder's limit (false syncs).
    pub oversize: u64,
    /// Frames cut short: another good frame started inside them, or the stream ended.
    pub truncated: u64,
    /// Bytes that were part of no frame or sentence.
    pub garbage_bytes: u64,
    /// Garbage bytes since the last intact UBX frame (a watchdog's "device babbling" measure).
    pub garbage_bytes_since_good: u64,
    /// Damaged frames (checksum, oversize, truncated) since the last intact UBX frame.
    pub bad_frames_since_good: u64,
}

impl std::fmt::Display for UbxCounters {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        super::write_counts(
            f,
            &[
                ("bytes", self.bytes),
                ("relposned", self.relposned),
                ("other_messages", self.other_messages),
                ("bad_relposned", self.bad_relposned),
                ("nmea_sentences", self.nmea_sentences),
                ("bad_checksums", self.bad_checksums),
                ("oversize", self.oversize),
                ("truncated", self.truncated),
                ("garbage_bytes", self.garbage_bytes),
                ("garbage_bytes_since_good", self.garbage_bytes_since_good),
                ("bad_frames_since_good", self.bad_frames_since_good),
            ],
        )
    }
}

/// What the decoder delivers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum UbxEvent {
    /// A NAV-RELPOSNED message.
    RelPosNed(RelPosNed),
    /// An intact frame of another message: class and id (already counted and skipped).
    Other {
        /// UBX class.
        class: u8,
        /// UBX id.
        id: u8,
    },
}

/// The streaming UBX decoder: feed bytes in any chunking with [`UbxDecoder::push`], call
/// [`UbxDecoder::finish`] at the end of a file.
#[derive(Debug, Clone)]
pub struct UbxDecoder {
    buf: Vec<u8>,
    max_payload: usize,
    counters: UbxCounters,
}

impl Default for UbxDecoder {
    fn default() -> Self {
        Self::new()
    }
}

/// What is at a position of the buffer.
enum Scan {
    /// Consumed `n` bytes.
    Consumed(usize),
    /// Cannot tell until more bytes arrive.
    NeedMore,
}

impl UbxDecoder {
    /// A decoder with [`DEFAULT_MAX_PAYLOAD`].
    pub fn new() -> Self {
        Self::with_max_payload(DEFAULT_MAX_PAYLOAD)
    }

    /// A decoder that treats a claimed payload length above `max_payload` as a false sync.
    pub fn with_max_payload(max_payload: usize) -> Self {
        Self {
            buf: Vec::with_capacity(4096),
            max_payload: max_payload.max(LEN_V1),
            counters: UbxCounters::default(),
        }
    }

    /// The counters so far.
    pub fn counters(&self) -> UbxCounters {
        self.counters
    }

    /// Bytes held back waiting for the rest of a frame.
    pub fn pending(&self) -> usize {
        self.buf.len()
    }

    /// Feeds bytes; calls `out` for every intact frame found, in stream order.
    pub fn push(&mut self, bytes: &[u8], out: &mut impl FnMut(UbxEvent)) {
        self.counters.bytes += bytes.len() as u64;
        self.buf.extend_from_slice(bytes);
        self.process(false, out);
    }

    /// End of stream: whatever is held back is decoded as far as possible and the rest counted.
    pub fn finish(&mut self, out: &mut impl FnMut(UbxEvent)) {
        self.process(true, out);
    }

    /// Decodes a whole byte slice (a file) and returns the NAV-RELPOSNED messages in order.
    pub fn decode_all(bytes: &[u8]) -> (Vec<RelPosNed>, UbxCounters) {
        let mut decoder = Self::new();
        let mut fixes = Vec::new();
        let mut sink = |e: UbxEvent| {
            if let UbxEvent::RelPosNed(m) = e {
                fixes.push(m);
            }
        };
        decoder.push(bytes, &mut sink);
        decoder.finish(&mut sink);
        (fixes, decoder.counters)
    }

    fn process(&mut self, eof: bool, out: &mut impl FnMut(UbxEvent)) {
        let buf = std::mem::take(&mut self.buf);
        let mut at = 0;
        while at < buf.len() {
            match self.scan(&buf[at..], eof, out) {
                Scan::Consumed(n) => at += n,
                Scan::NeedMore => break,
            }
        }
        self.buf = buf;
        self.buf.drain(..at);
    }

    fn garbage(&mut self, n: usize) -> Scan {
        self.counters.garbage_bytes += n as u64;
        self.counters.garbage_bytes_since_good += n as u64;
        Scan::Consumed(n)
    }

    fn damaged(&mut self) -> Scan {
        self.counters.bad_frames_since_good += 1;
        Scan::Consumed(1)
    }

    fn scan(&mut self, b: &[u8], eof: bool, out: &mut impl FnMut(UbxEvent)) -> Scan {
        match b[0] {
            0xB5 => self.scan_ubx(b, eof, out),
            b'$' => self.scan_nmea(b, eof),
            _ => {
                let n = b.iter().position(|&c| c == 0xB5 || c == b'$');
                self.garbage(n.unwrap_or(b.len()))
            }
        }
    }

    fn scan_ubx(&mut self, b: &[u8], eof: bool, out: &mut impl FnMut(UbxEvent)) -> Scan {
        if b.len() < 6 {
            return match (eof, b.get(1)) {
                (_, Some(&c)) if c != SYNC[1] => self.garbage(1),
                (false, _) => Scan::NeedMore,
                (true, _) => {
                    self.counters.truncated += 1;
                    self.damaged()
                }
            };
        }
        if b[1] != SYNC[1] {
            return self.garbage(1);
        }
        let len = usize::from(u16::from_le_bytes([b[4], b[5]]));
        if len > self.max_payload {
            self.counters.oversize += 1;
            return self.damaged();
        }
        let total = len + OVERHEAD;
        if b.len() < total {
            if eof || self.good_frame_inside(&b[2..]) {
                self.counters.truncated += 1;
                return self.damaged();
            }
            return Scan::NeedMore;
        }
        if fletcher8(&b[2..total - 2]) != [b[total - 2], b[total - 1]] {
            self.counters.bad_checksums += 1;
            return self.damaged();
        }
        self.deliver(b[2], b[3], &b[6..6 + len], out);
        Scan::Consumed(total)
    }

    /// Whether an intact UBX frame starts somewhere in `b` (proof that a pending frame is cut).
    fn good_frame_inside(&self, b: &[u8]) -> bool {
        (0..b.len().saturating_sub(OVERHEAD - 1)).any(|i| {
            if b[i] != SYNC[0] || b[i + 1] != SYNC[1] {
                return false;
            }
            let len = usize::from(u16::from_le_bytes([b[i + 4], b[i + 5]]));
            let end = i + len + OVERHEAD;
            len <= self.max_payload
                && end <= b.len()
                && fletcher8(&b[i + 2..end - 2]) == [b[end - 2], b[end - 1]]
        })
    }

    fn deliver(&mut self, class: u8, id: u8, payload: &[u8], out: &mut impl FnMut(UbxEvent)) {
        self.counters.garbage_bytes_since_good = 0;
        self.counters.bad_frames_since_good = 0;
        if (class, id) != (CLASS_NAV, ID_RELPOSNED) {
            self.counters.other_messages += 1;
            out(UbxEvent::Other { class, id });
            return;
        }
        match decode_relposned(payload) {
            Ok(msg) => {
                self.counters.relposned += 1;
                out(UbxEvent::RelPosNed(msg));
            }
            Err(_) => self.counters.bad_relposned += 1,
        }
    }

    fn scan_nmea(&mut self, b: &[u8], eof: bool) -> Scan {
        let window = &b[..b.len().min(NMEA_MAX)];
        let printable = |c: &u8| (0x20..0x7F).contains(c);
        match window.iter().position(|&c| c == b'\n') {
            Some(nl) if nl >= 2 && b[nl - 1] == b'\r' && b[1..nl - 1].iter().all(printable) => {
                self.counters.nmea_sentences += 1;
                Scan::Consumed(nl + 1)
            }
            None if !eof && b.len() < NMEA_MAX && b[1..].iter().all(printable) => Scan::NeedMore,
            _ => self.garbage(1),
        }
    }
}

#[cfg(test)]
#[path = "ubx_tests.rs"]
mod tests;
