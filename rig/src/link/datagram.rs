//! The UAV-surrogate datagram (the project's own wire format) and its receiver-side tracker.
//!
//! One UDP datagram of exactly [`SIZE`] = 40 bytes, little-endian:
//!
//! | offset | size | field | meaning |
//! |---|---|---|---|
//! | 0 | 4 | magic | `52 49 47 53` (ASCII `RIGS`) |
//! | 4 | 1 | version | [`VERSION`] = 1 |
//! | 5 | 1 | status | bit flags, [`status`] |
//! | 6 | 2 | reserved | 0 (ignored on receive) |
//! | 8 | 4 | sequence | u32, +1 per datagram, wraps |
//! | 12 | 8 | sender_time_ns | u64, sender's clock (CLOCK_REALTIME) in ns since the Unix epoch |
//! | 20 | 8 | load_n | f64, load cell reading, N: the tether tension's vertical component at the UAV, positive pulling down |
//! | 28 | 8 | arrival_angle_rad | f64, tether arrival angle β above the horizontal, rad |
//! | 36 | 4 | crc32 | CRC-32 (IEEE 802.3, as `crc32fast`) of bytes 0..36 |
//!
//! [`SequenceTracker`] counts gaps, duplicates, reordering and restarts on the receiving side.

/// Datagram size in bytes.
pub const SIZE: usize = 40;
/// The magic bytes.
pub const MAGIC: [u8; 4] = *b"RIGS";
/// The protocol version this build speaks.
pub const VERSION: u8 = 1;

/// Status bits (byte 5).
pub mod status {
    /// The load cell reading is fresh (a new line arrived since the previous datagram's period).
    pub const LOAD_OK: u8 = 1 << 0;
    /// The angle potentiometer was read successfully.
    pub const ANGLE_OK: u8 = 1 << 1;
    /// The load cell sent garbage since the previous datagram.
    pub const LOAD_GARBAGE: u8 = 1 << 2;
    /// The sender missed its deadline for this datagram (sent late).
    pub const LATE: u8 = 1 << 3;
}

/// One surrogate sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurrogateSample {
    /// Sequence number.
    pub sequence: u32,
    /// Sender time, ns since the Unix epoch.
    pub sender_time_ns: u64,
    /// Load cell reading, N.
    pub load_n: f64,
    /// Arrival angle β, rad above the horizontal.
    pub arrival_angle_rad: f64,
    /// Status bits, see [`status`].
    pub status: u8,
}

/// Why a datagram was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum DatagramError {
    /// Not [`SIZE`] bytes.
    #[error("datagram of {0} bytes, expected {SIZE}")]
    BadSize(usize),
    /// Wrong magic.
    #[error("bad magic {0:02x?}")]
    BadMagic([u8; 4]),
    /// Unknown version.
    #[error("unknown version {0}")]
    BadVersion(u8),
    /// CRC mismatch.
    #[error("CRC mismatch: sent {sent:08x}, computed {computed:08x}")]
    BadCrc {
        /// CRC in the datagram.
        sent: u32,
        /// CRC of the bytes.
        computed: u32,
    },
}

/// Encodes a sample.
pub fn encode(s: &SurrogateSample) -> [u8; SIZE] {
    let mut b = [0u8; SIZE];
    b[0..4].copy_from_slice(&MAGIC);
    b[4] = VERSION;
    b[5] = s.status;
    b[8..12].copy_from_slice(&s.sequence.to_le_bytes());
    b[12..20].copy_from_slice(&s.sender_time_ns.to_le_bytes());
    b[20..28].copy_from_slice(&s.load_n.to_le_bytes());
    b[28..36].copy_from_slice(&s.arrival_angle_rad.to_le_bytes());
    let crc = crc32fast::hash(&b[..36]);
    b[36..40].copy_from_slice(&crc.to_le_bytes());
    b
}

/// Decodes a datagram. Checks size, magic, version and CRC, in that order.
pub fn decode(b: &[u8]) -> Result<SurrogateSample, DatagramError> {
    let b: &[u8; SIZE] = b.try_into().map_err(|_| DatagramError::BadSize(b.len()))?;
    let magic = [b[0], b[1], b[2], b[3]];
    if magic != MAGIC {
        return Err(DatagramError::BadMagic(magic));
    }
    if b[4] != VERSION {
        return Err(DatagramError::BadVersion(b[4]));
    }
    let sent = u32::from_le_bytes([b[36], b[37], b[38], b[39]]);
    let computed = crc32fast::hash(&b[..36]);
    if sent != computed {
        return Err(DatagramError::BadCrc { sent, computed });
    }
    let u64_at = |at: usize| {
        let mut w = [0u8; 8];
        w.copy_from_slice(&b[at..at + 8]);
        u64::from_le_bytes(w)
    };
    Ok(SurrogateSample {
        sequence: u32::from_le_bytes([b[8], b[9], b[10], b[11]]),
        sender_time_ns: u64_at(12),
        load_n: f64::from_bits(u64_at(20)),
        arrival_angle_rad: f64::from_bits(u64_at(28)),
        status: b[5],
    })
}

/// What the receiver has counted.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LinkCounters {
    /// Datagrams received (good or bad).
    pub received: u64,
    /// Datagrams accepted and delivered (in order or late).
    pub accepted: u64,
    /// Sequence numbers skipped and not (yet) seen: lost datagrams.
    pub lost: u64,
    /// Gap events (one jump forward over one or more sequence numbers).
    pub gaps: u64,
    /// Datagrams whose sequence number was already seen.
    pub duplicates: u64,
    /// Datagrams that arrived after a later one (delivered, flagged late).
    pub reordered: u64,
    /// Sequence jumps backwards beyond the window: the sender restarted (tracker resynchronised).
    pub restarts: u64,
    /// Wrong size.
    pub bad_size: u64,
    /// Wrong magic.
    pub bad_magic: u64,
    /// Unknown version.
    pub bad_version: u64,
    /// CRC mismatch.
    pub bad_crc: u64,
    /// Bad datagrams since the last good one (a watchdog's "device babbling" measure).
    pub bad_since_good: u64,
}

impl std::fmt::Display for LinkCounters {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        super::write_counts(
            f,
            &[
                ("received", self.received),
                ("accepted", self.accepted),
                ("lost", self.lost),
                ("gaps", self.gaps),
                ("duplicates", self.duplicates),
                ("reordered", self.reordered),
                ("restarts", self.restarts),
                ("bad_size", self.bad_size),
                ("bad_magic", self.bad_magic),
                ("bad_version", self.bad_version),
                ("bad_crc", self.bad_crc),
                ("bad_since_good", self.bad_since_good),
            ],
        )
    }
}

/// What the tracker says of one accepted sequence number.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Arrival {
    /// The next one, or a later one after a gap (`skipped` numbers missing).
    InOrder {
        /// Sequence numbers skipped before this one.
        skipped: u32,
    },
    /// Older than the newest seen, not seen before: delivered late.
    Late,
    /// Seen before: drop.
    Duplicate,
    /// A backwards jump beyond the window: the sender restarted; the tracker starts over here.
    Restart,
}

impl std::fmt::Display for Arrival {
    /// One CSV-safe word: `in-order`, `after-gap-3` (3 numbers skipped), `late`, `duplicate`,
    /// `restart`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Arrival::InOrder { skipped: 0 } => f.write_str("in-order"),
            Arrival::InOrder { skipped } => write!(f, "after-gap-{skipped}"),
            Arrival::Late => f.write_str("late"),
            Arrival::Duplicate => f.write_str("duplicate"),
            Arrival::Restart => f.write_str("restart"),
        }
    }
}

/// How far back (in sequence numbers) duplicates and late arrivals are recognised.
pub const WINDOW: u32 = 64;

/// Receiver-side sequence tracking over a 64-number window.
#[derive(Debug, Clone, Default)]
pub struct SequenceTracker {
    newest: Option<u32>,
    /// Bit k set: `newest - k` was seen.
    seen: u64,
    counters: LinkCounters,
}

impl SequenceTracker {
    /// A tracker that has seen nothing.
    pub fn new() -> Self {
        Self::default()
    }

    /// The counters so far.
    pub fn counters(&self) -> LinkCounters {
        self.counters
    }

    /// Decodes and tracks one datagram; `Ok` with the sample and its arrival for an accepted one
    /// (duplicates are `Err`-free but come back as [`Arrival::Duplicate`] for the caller to drop).
    pub fn receive(&mut self, bytes: &[u8]) -> Result<(SurrogateSample, Arrival), DatagramError> {
        self.counters.received += 1;
        match decode(bytes) {
            Ok(sample) => Ok((sample, self.track(sample.sequence))),
            Err(e) => {
                self.count_bad(&e);
                Err(e)
            }
        }
    }

    /// Counts a refused datagram.
    pub fn count_bad(&mut self, e: &DatagramError) {
        let c = &mut self.counters;
        c.bad_since_good += 1;
        match e {
            DatagramError::BadSize(_) => c.bad_size += 1,
            DatagramError::BadMagic(_) => c.bad_magic += 1,
            DatagramError::BadVersion(_) => c.bad_version += 1,
            DatagramError::BadCrc { .. } => c.bad_crc += 1,
        }
    }

    /// Tracks one sequence number of a good datagram.
    pub fn track(&mut self, seq: u32) -> Arrival {
        let c = &mut self.counters;
        c.bad_since_good = 0;
        let Some(newest) = self.newest else {
            self.newest = Some(seq);
            self.seen = 1;
            c.accepted += 1;
            return Arrival::InOrder { skipped: 0 };
        };
        let ahead = seq.wrapping_sub(newest);
        let behind = newest.wrapping_sub(seq);
        if ahead != 0 && ahead < u32::MAX / 2 {
            let skipped = ahead - 1;
            if skipped > 0 {
                c.gaps += 1;
                c.lost += u64::from(skipped);
            }
            self.seen = if ahead >= 64 { 0 } else { self.seen << ahead };
            self.seen |= 1;
            self.newest = Some(seq);
            c.accepted += 1;
            return Arrival::InOrder { skipped };
        }
        if behind < WINDOW {
            let bit = 1u64 << behind;
            if self.seen & bit != 0 {
                c.duplicates += 1;
                return Arrival::Duplicate;
            }
            self.seen |= bit;
            c.reordered += 1;
            c.lost = c.lost.saturating_sub(1);
            c.accepted += 1;
            return Arrival::Late;
        }
        c.restarts += 1;
        c.accepted += 1;
        self.newest = Some(seq);
        self.seen = 1;
        Arrival::Restart
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn sample(sequence: u32) -> SurrogateSample {
        SurrogateSample {
            sequence,
            sender_time_ns: 1_765_000_000_123_456_789,
            load_n: 3.25,
            arrival_angle_rad: -0.61,
            status: status::LOAD_OK | status::ANGLE_OK,
        }
    }

    #[test]
    fn layout_is_as_documented() {
        let b = encode(&sample(0x0403_0201));
        assert_eq!(&b[0..4], b"RIGS");
        assert_eq!(b[4], 1);
        assert_eq!(b[5], 0b11);
        assert_eq!(&b[8..12], &[1, 2, 3, 4]);
        assert_eq!(&b[20..28], &3.25f64.to_le_bytes());
        // CRC-32/IEEE check value of "123456789" is CBF43926: the same function guards the bytes.
        assert_eq!(crc32fast::hash(b"123456789"), 0xCBF4_3926);
        assert_eq!(&b[36..40], &crc32fast::hash(&b[..36]).to_le_bytes());
    }

    #[test]
    fn each_kind_of_damage_is_named() {
        let good = encode(&sample(1));
        assert_eq!(decode(&good[..39]), Err(DatagramError::BadSize(39)));
        let mut b = good;
        b[0] = b'X';
        assert!(matches!(decode(&b), Err(DatagramError::BadMagic(_))));
        let mut b = good;
        b[4] = 2;
        assert_eq!(decode(&b), Err(DatagramError::BadVersion(2)));
        let mut b = good;
        b[25] ^= 1;
        assert!(matches!(decode(&b), Err(DatagramError::BadCrc { .. })));
    }

    #[test]
    fn tracker_counts_gap_duplicate_reorder_restart() {
        let mut t = SequenceTracker::new();
        let arrivals: Vec<Arrival> = [10, 11, 14, 12, 12, 15, 13]
            .iter()
            .map(|&s| t.track(s))
            .collect();
        assert_eq!(
            arrivals,
            vec![
                Arrival::InOrder { skipped: 0 },
                Arrival::InOrder { skipped: 0 },
                Arrival::InOrder { skipped: 2 },
                Arrival::Late,
                Arrival::Duplicate,
                Arrival::InOrder { skipped: 0 },
                Arrival::Late,
            ]
        );
        let c = t.counters();
        assert_eq!((c.gaps, c.lost, c.duplicates, c.reordered), (1, 0, 1, 2));
        assert_eq!(
            t.track(1_000_000 - 100),
            Arrival::InOrder { skipped: 999_884 }
        );
        assert_eq!(t.track(5), Arrival::Restart);
    }

    #[test]
    fn tracker_wraps_around() {
        let mut t = SequenceTracker::new();
        t.track(u32::MAX - 1);
        assert_eq!(t.track(u32::MAX), Arrival::InOrder { skipped: 0 });
        assert_eq!(t.track(0), Arrival::InOrder { skipped: 0 });
        assert_eq!(t.track(u32::MAX), Arrival::Duplicate);
    }

    #[test]
    fn bad_datagrams_counted_by_reason() {
        let mut t = SequenceTracker::new();
        assert!(t.receive(&[0u8; 12]).is_err());
        let mut b = encode(&sample(1));
        b[30] ^= 0x80;
        assert!(t.receive(&b).is_err());
        assert_eq!(t.counters().bad_since_good, 2);
        assert!(t.receive(&encode(&sample(2))).is_ok());
        let c = t.counters();
        assert_eq!(
            (c.bad_size, c.bad_crc, c.bad_since_good, c.received),
            (1, 1, 0, 3)
        );
    }

    proptest! {
        #[test]
        fn round_trip(seq in any::<u32>(), t in any::<u64>(), load in any::<f64>(), angle in any::<f64>(), st in any::<u8>()) {
            let s = SurrogateSample { sequence: seq, sender_time_ns: t, load_n: load, arrival_angle_rad: angle, status: st };
            let d = decode(&encode(&s)).unwrap();
            prop_assert_eq!(d.load_n.to_bits(), load.to_bits());
            prop_assert_eq!(d.arrival_angle_rad.to_bits(), angle.to_bits());
            prop_assert_eq!((d.sequence, d.sender_time_ns, d.status), (seq, t, st));
        }

        #[test]
        fn arbitrary_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..80)) {
            let mut t = SequenceTracker::new();
            let _ = t.receive(&bytes);
            prop_assert_eq!(t.counters().received, 1);
        }

        #[test]
        fn any_single_bit_flip_is_caught(bit in 0usize..(SIZE * 8)) {
            let mut b = encode(&sample(7));
            b[bit / 8] ^= 1 << (bit % 8);
            prop_assert!(decode(&b).is_err());
        }

        #[test]
        fn lost_plus_accepted_covers_the_span(order in prop::collection::vec(0u32..200, 1..300)) {
            let mut t = SequenceTracker::new();
            for &s in &order { t.track(s); }
            let c = t.counters();
            prop_assert!(c.accepted + c.duplicates == order.len() as u64);
        }
    }

    /// The million-case run (`cargo test -p rig-core --lib datagram -- --ignored`).
    #[test]
    #[ignore]
    fn million_random_datagrams() {
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(40);
        let mut t = SequenceTracker::new();
        for _ in 0..1_000_000 {
            let mut b = encode(&sample(rng.random()));
            let n = rng.random_range(0..3);
            for _ in 0..n {
                let at = rng.random_range(0..SIZE);
                b[at] = rng.random();
            }
            let len = rng.random_range(0..=SIZE);
            let _ = t.receive(if rng.random_bool(0.1) { &b[..len] } else { &b });
        }
        assert_eq!(t.counters().received, 1_000_000);
    }
}
