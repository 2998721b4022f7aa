//! The SLCAN (Lawicel ASCII) line codec, pure over bytes.
//!
//! Lines end in `\r`; a bell `\x07` is the adapter's error answer. Frames: `tIIILDD..` (11-bit),
//! `TIIIIIIIILDD..` (29-bit), `rIIIL` / `RIIIIIIIIL` (RTR), ids and data in hex, `L` the data
//! length code 0–8, optionally followed by a 4-hex-digit timestamp (adapters with `Z1`).
//! Commands (host → adapter): `S0`–`S8` bitrate, `O` open, `L` listen-only, `C` close, `V`/`v`
//! version, `N` serial number, `F` status flags, `Z0`/`Z1` timestamps off/on. Adapter answers:
//! `\r` (ok), `\x07` (error), `z\r`/`Z\r` (frame queued), `Vhhhh\r`, `Nhhhh\r`, `Fhh\r`.
//!
//! [`SlcanDecoder`] is a streaming decoder: bytes in, [`SlcanLine`]s out. A malformed line is
//! counted and dropped; a line longer than any valid line is counted and the decoder discards
//! bytes until the next `\r` (resynchronisation). `\n` is ignored. It never panics.

use canopen::{CanFrame, CanId};
use thiserror::Error;

/// The longest valid line without its `\r`: `T` + 8 id + 1 dlc + 16 data + 4 timestamp.
pub const MAX_LINE_LEN: usize = 30;

/// SLCAN bitrate codes `S0`..`S8` in bit/s.
pub const BITRATES: [u32; 9] = [
    10_000, 20_000, 50_000, 100_000, 125_000, 250_000, 500_000, 800_000, 1_000_000,
];

/// The `S` code for a bitrate in bit/s, None when SLCAN has no code for it.
pub fn bitrate_code(bitrate: u32) -> Option<u8> {
    BITRATES.iter().position(|&b| b == bitrate).map(|i| i as u8)
}

/// One decoded line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SlcanLine {
    /// A CAN frame (`t`, `T`, `r`, `R`), with its timestamp (ms) when the adapter sent one.
    Frame(CanFrame, Option<u16>),
    /// An empty line: the adapter's "ok".
    Ok,
    /// A bell: the adapter's "error".
    Bell,
    /// `z` / `Z`: the adapter queued a transmitted frame.
    TxAck,
    /// `Sn`: set the bitrate to [`BITRATES`]`[n]`.
    SetBitrate(u8),
    /// `O`: open the channel.
    Open,
    /// `L`: open listen-only.
    ListenOnly,
    /// `C`: close the channel.
    Close,
    /// `V`/`v` alone: version request.
    VersionRequest,
    /// `N` alone: serial-number request.
    SerialRequest,
    /// `F` alone: status-flags request.
    StatusRequest,
    /// `Z0` / `Z1`: timestamps off / on.
    Timestamps(bool),
    /// An adapter's answer with text (`V1013`, `NA123`, `F00`, `sxxxx`, `M…`, `m…`, `vSTM32`…).
    Reply(String),
}

/// Why a line could not be decoded.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum SlcanError {
    /// The line does not follow the SLCAN grammar.
    #[error("malformed SLCAN line {0:?}")]
    Malformed(String),
}

fn hex_val(b: u8) -> Option<u32> {
    (b as char).to_digit(16)
}

fn hex(bytes: &[u8]) -> Option<u32> {
    bytes
        .iter()
        .try_fold(0u32, |acc, &b| Some((acc << 4) | hex_val(b)?))
}

/// Parses one line (without its `\r`).
pub fn parse_line(line: &[u8]) -> Result<SlcanLine, SlcanError> {
    let bad = || SlcanError::Malformed(String::from_utf8_lossy(line).into_owned());
    let Some((&first, rest)) = line.split_first() else {
        return Ok(SlcanLine::Ok);
    };
    match (first, rest) {
        (b't' | b'T' | b'r' | b'R', _) => parse_frame(first, rest).ok_or_else(bad),
        (b'z' | b'Z', []) => Ok(SlcanLine::TxAck),
        (b'Z', [b'0']) => Ok(SlcanLine::Timestamps(false)),
        (b'Z', [b'1']) => Ok(SlcanLine::Timestamps(true)),
        (b'S', [d @ b'0'..=b'8']) => Ok(SlcanLine::SetBitrate(d - b'0')),
        (b'O', []) => Ok(SlcanLine::Open),
        (b'L', []) => Ok(SlcanLine::ListenOnly),
        (b'C', []) => Ok(SlcanLine::Close),
        (b'V' | b'v', []) => Ok(SlcanLine::VersionRequest),
        (b'N', []) => Ok(SlcanLine::SerialRequest),
        (b'F', []) => Ok(SlcanLine::StatusRequest),
        (b'V' | b'v' | b'N' | b'F' | b's' | b'M' | b'm', _)
            if rest.iter().all(|b| b.is_ascii_alphanumeric()) =>
        {
            Ok(SlcanLine::Reply(String::from_utf8_lossy(line).into_owned()))
        }
        _ => Err(bad()),
    }
}

fn parse_frame(kind: u8, rest: &[u8]) -> Option<SlcanLine> {
    let extended = kind.is_ascii_uppercase();
    let remote = kind == b'r' || kind == b'R';
    let id_len = if extended { 8 } else { 3 };
    let raw_id = hex(rest.get(..id_len)?)?;
    let dlc = hex_val(*rest.get(id_len)?)?;
    if dlc > 8 {
        return None;
    }
    let body = &rest[id_len + 1..];
    let data_len = if remote { 0 } else { 2 * dlc as usize };
    let timestamp = match body.len().checked_sub(data_len)? {
        0 => None,
        4 => Some(hex(&body[data_len..])? as u16),
        _ => return None,
    };
    let id = if extended {
        CanId::extended(raw_id)
    } else {
        CanId::standard(raw_id)
    }
    .ok()?;
    let frame = if remote {
        CanFrame::remote(id, dlc as u8).ok()?
    } else {
        let mut data = [0u8; 8];
        for (i, pair) in body[..data_len].chunks_exact(2).enumerate() {
            data[i] = hex(pair)? as u8;
        }
        CanFrame::new(id, &data[..dlc as usize]).ok()?
    };
    Some(SlcanLine::Frame(frame, timestamp))
}

const HEX: &[u8; 16] = b"0123456789ABCDEF";

fn push_hex(out: &mut Vec<u8>, value: u32, digits: usize) {
    for i in (0..digits).rev() {
        out.push(HEX[((value >> (4 * i)) & 0xF) as usize]);
    }
}

/// Appends the SLCAN line for `frame` (with its `\r`) to `out`.
pub fn encode_frame(frame: &CanFrame, out: &mut Vec<u8>) {
    let (kind, digits) = match (frame.id().is_extended(), frame.is_remote()) {
        (false, false) => (b't', 3),
        (true, false) => (b'T', 8),
        (false, true) => (b'r', 3),
        (true, true) => (b'R', 8),
    };
    out.push(kind);
    push_hex(out, frame.id().raw(), digits);
    out.push(b'0' + frame.dlc());
    for &b in frame.data() {
        push_hex(out, u32::from(b), 2);
    }
    out.push(b'\r');
}

/// What an SLCAN adapter answers to a line from the host (Lawicel behaviour): `\r` to commands,
/// `z\r`/`Z\r` to a frame, an identification to `V`/`N`/`F`, a bell to anything else.
pub fn adapter_reply(line: &SlcanLine) -> &'static [u8] {
    match line {
        SlcanLine::Frame(f, _) if f.id().is_extended() => b"Z\r",
        SlcanLine::Frame(..) => b"z\r",
        SlcanLine::SetBitrate(_)
        | SlcanLine::Open
        | SlcanLine::ListenOnly
        | SlcanLine::Close
        | SlcanLine::Timestamps(_)
        | SlcanLine::Ok => b"\r",
        SlcanLine::VersionRequest => b"V1013\r",
        SlcanLine::SerialRequest => b"NRIG1\r",
        SlcanLine::StatusRequest => b"F00\r",
        SlcanLine::Bell | SlcanLine::TxAck | SlcanLine::Reply(_) => b"\x07",
    }
}

/// Decoder counters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SlcanStats {
    /// Lines decoded (frames, answers, commands).
    pub lines: u64,
    /// Frames among them.
    pub frames: u64,
    /// Bells (adapter errors).
    pub bells: u64,
    /// Malformed lines dropped.
    pub malformed: u64,
    /// Over-long runs without `\r` dropped (resynchronisations).
    pub resyncs: u64,
}

/// The streaming decoder (see the module docs).
#[derive(Debug, Clone)]
pub struct SlcanDecoder {
    buf: [u8; MAX_LINE_LEN],
    len: usize,
    discarding: bool,
    stats: SlcanStats,
}

impl Default for SlcanDecoder {
    fn default() -> Self {
        Self::new()
    }
}

impl SlcanDecoder {
    /// A decoder at the start of a line.
    pub fn new() -> Self {
        SlcanDecoder {
            buf: [0; MAX_LINE_LEN],
            len: 0,
            discarding: false,
            stats: SlcanStats::default(),
        }
    }

    /// The counters so far.
    pub fn stats(&self) -> SlcanStats {
        self.stats
    }

    /// Feeds one byte; returns a line when this byte completes one.
    pub fn push(&mut self, byte: u8) -> Option<SlcanLine> {
        match byte {
            b'\r' => {
                let was_discarding = std::mem::replace(&mut self.discarding, false);
                let len = std::mem::replace(&mut self.len, 0);
                if was_discarding {
                    return None;
                }
                self.finish(len)
            }
            0x07 => {
                if self.len > 0 && !self.discarding {
                    self.stats.malformed += 1;
                }
                self.len = 0;
                self.discarding = false;
                self.stats.bells += 1;
                self.stats.lines += 1;
                Some(SlcanLine::Bell)
            }
            b'\n' => None,
            _ if self.discarding => None,
            _ if self.len == MAX_LINE_LEN => {
                self.stats.resyncs += 1;
                self.discarding = true;
                self.len = 0;
                None
            }
            _ => {
                self.buf[self.len] = byte;
                self.len += 1;
                None
            }
        }
    }

    fn finish(&mut self, len: usize) -> Option<SlcanLine> {
        match parse_line(&self.buf[..len]) {
            Ok(line) => {
                self.stats.lines += 1;
                if matches!(line, SlcanLine::Frame(..)) {
                    self.stats.frames += 1;
                }
                Some(line)
            }
            Err(_) => {
                self.stats.malformed += 1;
                None
            }
        }
    }

    /// Feeds a slice, calling `sink` for every completed line.
    pub fn feed(&mut self, bytes: &[u8], mut sink: impl FnMut(SlcanLine)) {
        for &b in bytes {
            if let Some(line) = self.push(b) {
                sink(line);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn decode_all(bytes: &[u8]) -> (Vec<SlcanLine>, SlcanStats) {
        let mut d = SlcanDecoder::new();
        let mut v = Vec::new();
        d.feed(bytes, |l| v.push(l));
        (v, d.stats())
    }

    #[test]
    fn encodes_lawicel_lines() {
        let mut out = Vec::new();
        encode_frame(&CanFrame::standard(0x605, &[0x40, 0x41, 0x60, 0]), &mut out);
        encode_frame(
            &CanFrame::new(CanId::Extended(0x1ABC_DEF0), &[0xFF]).unwrap(),
            &mut out,
        );
        encode_frame(
            &CanFrame::remote(CanId::Standard(0x123), 2).unwrap(),
            &mut out,
        );
        encode_frame(
            &CanFrame::remote(CanId::Extended(0x42), 0).unwrap(),
            &mut out,
        );
        encode_frame(&CanFrame::standard(0x080, &[]), &mut out);
        assert_eq!(
            out,
            b"t605440416000\rT1ABCDEF01FF\rr1232\rR000000420\rt0800\r".to_vec()
        );
    }

    #[test]
    fn decodes_frames_answers_and_commands() {
        let (lines, stats) =
            decode_all(b"C\rS6\rO\rV\rN\rF\rZ0\r\r\x07z\rV1013\rt12320102\n\rt1230ABCD\rr7FF8\r");
        assert_eq!(
            lines,
            vec![
                SlcanLine::Close,
                SlcanLine::SetBitrate(6),
                SlcanLine::Open,
                SlcanLine::VersionRequest,
                SlcanLine::SerialRequest,
                SlcanLine::StatusRequest,
                SlcanLine::Timestamps(false),
                SlcanLine::Ok,
                SlcanLine::Bell,
                SlcanLine::TxAck,
                SlcanLine::Reply("V1013".into()),
                SlcanLine::Frame(CanFrame::standard(0x123, &[1, 2]), None),
                SlcanLine::Frame(CanFrame::standard(0x123, &[]), Some(0xABCD)),
                SlcanLine::Frame(CanFrame::remote(CanId::Standard(0x7FF), 8).unwrap(), None),
            ]
        );
        assert_eq!(stats.frames, 3);
        assert_eq!(stats.malformed, 0);
    }

    #[test]
    fn malformed_and_overlong_lines_are_counted_and_resynced() {
        let mut bytes = b"t8000\rt1239\rt12310\rxyz\rT2000000000\rtG000\r".to_vec();
        bytes.extend_from_slice(&[b'A'; 100]);
        bytes.extend_from_slice(b"\rt0011AA\r");
        let (lines, stats) = decode_all(&bytes);
        assert_eq!(
            lines,
            vec![SlcanLine::Frame(CanFrame::standard(1, &[0xAA]), None)]
        );
        assert_eq!(stats.malformed, 6);
        assert_eq!(stats.resyncs, 1);
    }

    #[test]
    fn adapter_answers_like_lawicel() {
        assert_eq!(adapter_reply(&SlcanLine::SetBitrate(6)), b"\r");
        assert_eq!(adapter_reply(&SlcanLine::VersionRequest), b"V1013\r");
        let f = SlcanLine::Frame(CanFrame::standard(1, &[]), None);
        assert_eq!(adapter_reply(&f), b"z\r");
        assert_eq!(adapter_reply(&SlcanLine::TxAck), b"\x07");
        assert_eq!(bitrate_code(500_000), Some(6));
        assert_eq!(bitrate_code(33_000), None);
    }

    fn arb_frame() -> impl Strategy<Value = CanFrame> {
        (
            any::<bool>(),
            any::<bool>(),
            any::<u32>(),
            proptest::collection::vec(any::<u8>(), 0..=8),
        )
            .prop_map(|(ext, rtr, id, data)| {
                let id = if ext {
                    CanId::Extended(id & 0x1FFF_FFFF)
                } else {
                    CanId::Standard((id & 0x7FF) as u16)
                };
                if rtr {
                    CanFrame::remote(id, data.len() as u8).unwrap()
                } else {
                    CanFrame::new(id, &data).unwrap()
                }
            })
    }

    proptest! {
        // 2000 cases by default; `PROPTEST_CASES=1000000` for the issue's million-case run.
        #![proptest_config(ProptestConfig::with_cases(
            std::env::var("PROPTEST_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(2000)
        ))]
        #[test]
        fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
            let (_, stats) = decode_all(&bytes);
            prop_assert!(stats.lines <= bytes.len() as u64);
        }

        #[test]
        fn frames_round_trip_even_after_garbage(
            garbage in proptest::collection::vec(any::<u8>(), 0..64),
            frames in proptest::collection::vec(arb_frame(), 1..8),
        ) {
            let mut bytes = garbage;
            bytes.push(b'\r');
            let mut expected = Vec::new();
            for f in &frames {
                encode_frame(f, &mut bytes);
                expected.push(SlcanLine::Frame(*f, None));
            }
            let (lines, _) = decode_all(&bytes);
            let got: Vec<_> = lines.into_iter().filter(|l| matches!(l, SlcanLine::Frame(..))).collect();
            // Garbage may itself decode as frames before the first `\r`; ours are the tail.
            prop_assert!(got.len() >= expected.len());
            prop_assert_eq!(&got[got.len() - expected.len()..], &expected[..]);
        }
    }
}
