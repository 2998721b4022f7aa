//! MicroStrain MIP packets (3DM-GX5-25): the IMU data set's scaled accelerometer field.
//!
//! Packet: `75 65 descriptor_set payload_len payload[payload_len] ck1 ck2`. The payload is a run
//! of fields `field_len field_descriptor data[field_len − 2]` (field_len counts its own two header
//! bytes). The checksum is the 8-bit Fletcher pair over the whole packet from `75` to the last
//! payload byte ([`super::fletcher::fletcher8`]), sent `ck1` (running sum) then `ck2`.
//!
//! Decoded: descriptor set 0x80 (IMU data), field 0x04 (scaled accelerometer vector): 3 × f32
//! big-endian, in g, sensor frame x, y, z; delivered in m/s² with g = 9.80665 m/s² (standard
//! gravity, which the device's "g" denotes). Other fields and packets are skipped and counted.

use super::fletcher::fletcher8;

/// MIP sync bytes.
pub const SYNC: [u8; 2] = [0x75, 0x65];
/// Descriptor set of IMU data.
pub const SET_IMU: u8 = 0x80;
/// Field descriptor of the scaled accelerometer vector.
pub const FIELD_SCALED_ACCEL: u8 = 0x04;
/// Standard gravity, m/s² per g.
pub const STANDARD_GRAVITY_MPS2: f64 = 9.80665;

/// What the decoder delivers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MipEvent {
    /// A scaled accelerometer field, m/s² in the sensor frame.
    ScaledAccel {
        /// x, y, z, m/s².
        accel_mps2: [f64; 3],
    },
    /// An intact packet holding no accelerometer field (its descriptor set).
    Other {
        /// Descriptor set.
        descriptor_set: u8,
    },
}

/// Counters of the MIP decoder.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct MipCounters {
    /// Bytes fed in.
    pub bytes: u64,
    /// Intact packets.
    pub packets: u64,
    /// Scaled accelerometer fields delivered.
    pub accel_fields: u64,
    /// Intact packets without an accelerometer field.
    pub other_packets: u64,
    /// Intact packets whose field lengths do not add up (the good fields before are kept).
    pub malformed_fields: u64,
    /// Packets with a bad checksum.
    pub bad_checksums: u64,
    /// Packets cut by the end of the stream.
    pub truncated: u64,
    /// Bytes in no packet.
    pub garbage_bytes: u64,
    /// Garbage bytes since the last intact packet.
    pub garbage_bytes_since_good: u64,
    /// Damaged packets since the last intact packet.
    pub bad_frames_since_good: u64,
}

impl std::fmt::Display for MipCounters {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        super::write_counts(
            f,
            &[
                ("bytes", self.bytes),
                ("packets", self.packets),
                ("accel_fields", self.accel_fields),
                ("other_packets", self.other_packets),
                ("malformed_fields", self.malformed_fields),
                ("bad_checksums", self.bad_checksums),
                ("truncated", self.truncated),
                ("garbage_bytes", self.garbage_bytes),
                ("garbage_bytes_since_good", self.garbage_bytes_since_good),
                ("bad_frames_since_good", self.bad_frames_since_good),
            ],
        )
    }
}

/// One field to encode.
#[derive(Debug, Clone, PartialEq)]
pub struct MipField {
    /// Field descriptor.
    pub descriptor: u8,
    /// Field data (at most 253 bytes).
    pub data: Vec<u8>,
}

/// Appends one MIP packet to `out`. Fields beyond the 255-byte payload limit are left out.
pub fn encode_packet_into(descriptor_set: u8, fields: &[MipField], out: &mut Vec<u8>) {
    let start = out.len();
    out.extend_from_slice(&[SYNC[0], SYNC[1], descriptor_set, 0]);
    let mut payload_len = 0usize;
    for f in fields {
        let data = &f.data[..f.data.len().min(253)];
        if payload_len + data.len() + 2 > 255 {
            break;
        }
        out.push(data.len() as u8 + 2);
        out.push(f.descriptor);
        out.extend_from_slice(data);
        payload_len += data.len() + 2;
    }
    out[start + 3] = payload_len as u8;
    let ck = fletcher8(&out[start..]);
    out.extend_from_slice(&ck);
}

/// The scaled accelerometer field for `accel_mps2` (m/s² → g, f32 big-endian).
pub fn accel_field(accel_mps2: [f64; 3]) -> MipField {
    let data = accel_mps2
        .iter()
        .flat_map(|a| ((a / STANDARD_GRAVITY_MPS2) as f32).to_be_bytes())
        .collect();
    MipField {
        descriptor: FIELD_SCALED_ACCEL,
        data,
    }
}

/// A whole IMU-data packet with one scaled accelerometer field.
pub fn encode_accel(accel_mps2: [f64; 3]) -> Vec<u8> {
    let mut out = Vec::with_capacity(20);
    encode_packet_into(SET_IMU, &[accel_field(accel_mps2)], &mut out);
    out
}

/// The streaming MIP decoder.
#[derive(Debug, Clone, Default)]
pub struct MipDecoder {
    buf: Vec<u8>,
    counters: MipCounters,
}

impl MipDecoder {
    /// A decoder that has seen nothing.
    pub fn new() -> Self {
        Self::default()
    }

    /// The counters so far.
    pub fn counters(&self) -> MipCounters {
        self.counters
    }

    /// Bytes held back waiting for the rest of a packet.
    pub fn pending(&self) -> usize {
        self.buf.len()
    }

    /// Feeds bytes; calls `out` for every decoded field or intact other packet.
    pub fn push(&mut self, bytes: &[u8], out: &mut impl FnMut(MipEvent)) {
        self.counters.bytes += bytes.len() as u64;
        self.buf.extend_from_slice(bytes);
        self.process(false, out);
    }

    /// End of stream: counts whatever is held back.
    pub fn finish(&mut self, out: &mut impl FnMut(MipEvent)) {
        self.process(true, out);
    }

    fn process(&mut self, eof: bool, out: &mut impl FnMut(MipEvent)) {
        let buf = std::mem::take(&mut self.buf);
        let mut at = 0;
        while at < buf.len() {
            match self.scan(&buf[at..], eof, out) {
                Some(n) => at += n,
                None => break,
            }
        }
        self.buf = buf;
        self.buf.drain(..at);
    }

    fn garbage(&mut self, n: usize) -> Option<usize> {
        self.counters.garbage_bytes += n as u64;
        self.counters.garbage_bytes_since_good += n as u64;
        Some(n)
    }

    fn damaged(&mut self) -> Option<usize> {
        self.counters.bad_frames_since_good += 1;
        Some(1)
    }

    /// Bytes consumed at the start of `b`, or `None` to wait for more.
    fn scan(&mut self, b: &[u8], eof: bool, out: &mut impl FnMut(MipEvent)) -> Option<usize> {
        if b[0] != SYNC[0] {
            let n = b.iter().position(|&c| c == SYNC[0]).unwrap_or(b.len());
            return self.garbage(n);
        }
        match b.get(1) {
            Some(&c) if c != SYNC[1] => return self.garbage(1),
            _ => {}
        }
        let total = b.get(3).map(|&len| usize::from(len) + 6);
        match total {
            Some(total) if b.len() >= total => {
                if fletcher8(&b[..total - 2]) != [b[total - 2], b[total - 1]] {
                    self.counters.bad_checksums += 1;
                    return self.damaged();
                }
                self.deliver(b[2], &b[4..total - 2], out);
                Some(total)
            }
            _ if eof => {
                self.counters.truncated += 1;
                self.damaged()
            }
            _ => None,
        }
    }

    fn deliver(&mut self, set: u8, payload: &[u8], out: &mut impl FnMut(MipEvent)) {
        let c = &mut self.counters;
        c.packets += 1;
        c.garbage_bytes_since_good = 0;
        c.bad_frames_since_good = 0;
        let mut rest = payload;
        let mut found = false;
        while !rest.is_empty() {
            let len = usize::from(rest[0]);
            if len < 2 || len > rest.len() {
                c.malformed_fields += 1;
                break;
            }
            let (field, tail) = rest.split_at(len);
            if set == SET_IMU && field[1] == FIELD_SCALED_ACCEL && len == 14 {
                let g = |k: usize| {
                    let w = [
                        field[2 + 4 * k],
                        field[3 + 4 * k],
                        field[4 + 4 * k],
                        field[5 + 4 * k],
                    ];
                    f64::from(f32::from_be_bytes(w)) * STANDARD_GRAVITY_MPS2
                };
                c.accel_fields += 1;
                found = true;
                out(MipEvent::ScaledAccel {
                    accel_mps2: [g(0), g(1), g(2)],
                });
            }
            rest = tail;
        }
        if !found {
            c.other_packets += 1;
            out(MipEvent::Other {
                descriptor_set: set,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn decode_all(bytes: &[u8]) -> (Vec<MipEvent>, MipCounters) {
        let mut d = MipDecoder::new();
        let mut got = Vec::new();
        d.push(bytes, &mut |e| got.push(e));
        d.finish(&mut |e| got.push(e));
        (got, d.counters())
    }

    #[test]
    fn known_packet_bytes() {
        // Hand-packed from the MIP description: 1 g on z only (0x3F800000 big-endian),
        // payload 0E 04 00000000 00000000 3F800000, checksum computed by hand-rule.
        let bytes = encode_accel([0.0, 0.0, STANDARD_GRAVITY_MPS2]);
        let mut want = vec![0x75, 0x65, 0x80, 0x0E, 0x0E, 0x04];
        want.extend_from_slice(&[0, 0, 0, 0, 0, 0, 0, 0, 0x3F, 0x80, 0, 0]);
        let ck = fletcher8(&want);
        want.extend_from_slice(&ck);
        assert_eq!(bytes, want);
        let (events, _) = decode_all(&bytes);
        assert_eq!(
            events,
            vec![MipEvent::ScaledAccel {
                accel_mps2: [0.0, 0.0, STANDARD_GRAVITY_MPS2]
            }]
        );
    }

    #[test]
    fn ping_reply_checksum_matches_manual() {
        // The MIP "ping" command 75 65 01 02 02 01 has checksum E0 C6 (3DM-GX5 manual example).
        assert_eq!(
            fletcher8(&[0x75, 0x65, 0x01, 0x02, 0x02, 0x01]),
            [0xE0, 0xC6]
        );
    }

    #[test]
    fn resync_after_damage() {
        let good = encode_accel([1.0, -2.0, 9.0]);
        let mut bad = good.clone();
        bad[8] ^= 0xFF;
        let mut stream = vec![0x75, 0x00, 0x13];
        stream.extend(&bad);
        stream.extend(&good[..7]);
        stream.extend(&good);
        let (events, c) = decode_all(&stream);
        assert_eq!(events.len(), 1, "{events:?}");
        assert_eq!(c.bad_checksums, 2);
        assert_eq!(c.accel_fields, 1);
    }

    #[test]
    fn other_fields_are_skipped() {
        let mut out = Vec::new();
        let ts = MipField {
            descriptor: 0x12,
            data: vec![0; 10],
        };
        encode_packet_into(SET_IMU, &[ts, accel_field([0.5, 0.25, 1.0])], &mut out);
        encode_packet_into(0x82, &[], &mut out);
        let (events, c) = decode_all(&out);
        assert_eq!(events.len(), 2);
        assert_eq!((c.accel_fields, c.other_packets), (1, 1));
    }

    proptest! {
        #[test]
        fn round_trip_to_f32_precision(a in prop::array::uniform3(-150.0f64..150.0)) {
            let (events, _) = decode_all(&encode_accel(a));
            let [MipEvent::ScaledAccel { accel_mps2 }] = events[..] else {
                return Err(TestCaseError::fail("one accel event"));
            };
            for k in 0..3 {
                prop_assert!((accel_mps2[k] - a[k]).abs() <= 1e-6 * a[k].abs().max(1.0));
            }
        }

        #[test]
        fn arbitrary_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..600), cut in 0usize..600) {
            let mut d = MipDecoder::new();
            let cut = cut.min(bytes.len());
            d.push(&bytes[..cut], &mut |_| {});
            d.push(&bytes[cut..], &mut |_| {});
            d.finish(&mut |_| {});
            prop_assert_eq!(d.pending(), 0);
        }
    }

    /// The million-case run (`cargo test -p rig-core --lib mip -- --ignored`).
    #[test]
    #[ignore]
    fn million_random_streams() {
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x7565);
        let good = encode_accel([0.1, 0.2, 9.8]);
        for _ in 0..1_000_000 {
            let len = rng.random_range(0..120);
            let mut bytes: Vec<u8> = (0..len).map(|_| rng.random()).collect();
            let at = rng.random_range(0..=bytes.len());
            let mut frame = good.clone();
            let flip = rng.random_range(0..frame.len());
            frame[flip] = rng.random();
            bytes.splice(at..at, frame);
            let mut d = MipDecoder::new();
            d.push(&bytes, &mut |_| {});
            d.finish(&mut |_| {});
            assert_eq!(d.pending(), 0);
        }
    }
}
