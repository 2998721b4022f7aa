//! The adapter (device) side of SLCAN: what a Lawicel-style USB-CAN adapter does with the bytes
//! its host writes, so that a simulated bus (`rig plant`) can sit behind a pseudo-terminal and be
//! opened by any SLCAN host (our [`super::SlcanBus`], python-can's `slcan` interface).
//!
//! Pure over bytes: [`SlcanAdapter::feed`] takes what the host wrote and appends (a) the CAN
//! frames to deliver to the bus and (b) the adapter's answers; [`SlcanAdapter::encode`] turns a
//! frame from the bus into a `t…\r` / `T…\r` line for the host, only while the channel is open.
//!
//! Answers (Lawicel): `\r` ok and `\x07` (bell) error. `S0`–`S8` and `Z0`/`Z1` are accepted only
//! while the channel is closed; `O` / `L` open it (error when already open); `C` closes it (an
//! error when already closed, which hosts that send `C` first expect and ignore); `V`, `N`, `F`
//! answer [`super::slcan::adapter_reply`]'s identification; a frame line is forwarded and
//! acknowledged with `z\r` / `Z\r` when the channel is open (not listen-only), refused with a
//! bell otherwise; a malformed line or an adapter-style reply sent by the host gets a bell and is
//! counted. Timestamps are never added to frames sent to the host. Nothing here allocates in
//! steady state: the caller owns and reuses the output buffers.

use canopen::CanFrame;
use serde::Serialize;

use super::slcan::{SlcanDecoder, SlcanLine, adapter_reply, encode_frame};

const OK: &[u8] = b"\r";
const BELL: &[u8] = b"\x07";

/// What the adapter saw and did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct AdapterStats {
    /// Commands answered ok (`S`, `O`, `C`, `V`, …).
    pub commands: u64,
    /// Frames from the host delivered to the bus.
    pub frames_in: u64,
    /// Frames written to the host.
    pub frames_out: u64,
    /// Frames from the host refused because the channel was closed or listen-only.
    pub frames_refused: u64,
    /// Bells answered (refused commands and frames, malformed lines).
    pub errors: u64,
    /// Malformed lines from the host (dropped).
    pub malformed: u64,
    /// Over-long runs without `\r` skipped (resynchronisations).
    pub resyncs: u64,
}

/// The channel's state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ChannelState {
    /// Closed: commands only.
    Closed,
    /// Open: frames both ways.
    Open,
    /// Listen-only: frames to the host only.
    ListenOnly,
}

/// An SLCAN adapter's command interpreter (see the module docs).
#[derive(Debug, Clone)]
pub struct SlcanAdapter {
    decoder: SlcanDecoder,
    state: ChannelState,
    bitrate_code: Option<u8>,
    stats: AdapterStats,
}

impl Default for SlcanAdapter {
    fn default() -> Self {
        Self::new()
    }
}

impl SlcanAdapter {
    /// A closed adapter with no bitrate set.
    pub fn new() -> Self {
        SlcanAdapter {
            decoder: SlcanDecoder::new(),
            state: ChannelState::Closed,
            bitrate_code: None,
            stats: AdapterStats::default(),
        }
    }

    /// The channel's state.
    pub fn state(&self) -> ChannelState {
        self.state
    }

    /// Whether frames go to the host (open or listen-only).
    pub fn is_open(&self) -> bool {
        self.state != ChannelState::Closed
    }

    /// The last `S` code the host set.
    pub fn bitrate_code(&self) -> Option<u8> {
        self.bitrate_code
    }

    /// The counters so far.
    pub fn stats(&self) -> AdapterStats {
        AdapterStats {
            malformed: self.decoder.stats().malformed,
            resyncs: self.decoder.stats().resyncs,
            ..self.stats
        }
    }

    /// Interprets `bytes` from the host: frames for the bus go to `frames`, answers to `reply`.
    pub fn feed(&mut self, bytes: &[u8], frames: &mut Vec<CanFrame>, reply: &mut Vec<u8>) {
        for &b in bytes {
            let malformed_before = self.decoder.stats().malformed;
            match self.decoder.push(b) {
                Some(line) => self.answer(&line, frames, reply),
                None if self.decoder.stats().malformed > malformed_before => {
                    self.stats.errors += 1;
                    reply.extend_from_slice(BELL);
                }
                None => {}
            }
        }
    }

    fn answer(&mut self, line: &SlcanLine, frames: &mut Vec<CanFrame>, reply: &mut Vec<u8>) {
        let closed = self.state == ChannelState::Closed;
        let accepted = match line {
            SlcanLine::Frame(f, _) if self.state == ChannelState::Open => {
                frames.push(*f);
                self.stats.frames_in += 1;
                true
            }
            SlcanLine::Frame(..) => {
                self.stats.frames_refused += 1;
                false
            }
            SlcanLine::SetBitrate(code) if closed => {
                self.bitrate_code = Some(*code);
                true
            }
            SlcanLine::Timestamps(_) => closed,
            SlcanLine::SetBitrate(_) => false,
            SlcanLine::Open if closed => {
                self.state = ChannelState::Open;
                true
            }
            SlcanLine::ListenOnly if closed => {
                self.state = ChannelState::ListenOnly;
                true
            }
            SlcanLine::Open | SlcanLine::ListenOnly => false,
            SlcanLine::Close if !closed => {
                self.state = ChannelState::Closed;
                true
            }
            SlcanLine::Close => false,
            SlcanLine::Ok
            | SlcanLine::VersionRequest
            | SlcanLine::SerialRequest
            | SlcanLine::StatusRequest => true,
            SlcanLine::Bell | SlcanLine::TxAck | SlcanLine::Reply(_) => false,
        };
        if !accepted {
            self.stats.errors += 1;
            reply.extend_from_slice(BELL);
            return;
        }
        if !matches!(line, SlcanLine::Frame(..)) {
            self.stats.commands += 1;
        }
        match line {
            SlcanLine::Frame(..)
            | SlcanLine::VersionRequest
            | SlcanLine::SerialRequest
            | SlcanLine::StatusRequest => reply.extend_from_slice(adapter_reply(line)),
            _ => reply.extend_from_slice(OK),
        }
    }

    /// Appends `frame` as a line for the host when the channel is open; returns whether it did.
    pub fn encode(&mut self, frame: &CanFrame, out: &mut Vec<u8>) -> bool {
        if !self.is_open() {
            return false;
        }
        encode_frame(frame, out);
        self.stats.frames_out += 1;
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn feed(a: &mut SlcanAdapter, bytes: &[u8]) -> (Vec<CanFrame>, Vec<u8>) {
        let (mut frames, mut reply) = (Vec::new(), Vec::new());
        a.feed(bytes, &mut frames, &mut reply);
        (frames, reply)
    }

    #[test]
    fn opens_like_lawicel_for_our_bus_and_python_can() {
        let mut a = SlcanAdapter::new();
        // SlcanBus and python-can send C first: an error while closed, then S6 and O.
        assert_eq!(feed(&mut a, b"C\rS6\rO\r").1, b"\x07\r\r");
        assert_eq!(a.state(), ChannelState::Open);
        assert_eq!(a.bitrate_code(), Some(6));
        assert_eq!(feed(&mut a, b"V\rN\rF\r").1, b"V1013\rNRIG1\rF00\r");
        // While open: S and O are errors, C closes.
        assert_eq!(feed(&mut a, b"S4\rO\rC\r").1, b"\x07\x07\r");
        assert!(!a.is_open());
        assert_eq!(a.bitrate_code(), Some(6));
    }

    #[test]
    fn frames_pass_only_while_open() {
        let mut a = SlcanAdapter::new();
        let mut line = Vec::new();
        assert!(!a.encode(&CanFrame::standard(0x701, &[0x7F]), &mut line));
        assert!(line.is_empty());
        let (frames, reply) = feed(&mut a, b"t60180123456789ABCDEF\r");
        assert!(frames.is_empty());
        assert_eq!(reply, b"\x07");
        feed(&mut a, b"S6\rO\r");
        let (frames, reply) = feed(&mut a, b"t60180123456789ABCDEF\rT1234567820102\r");
        assert_eq!(reply, b"z\rZ\r");
        assert_eq!(frames.len(), 2);
        assert_eq!(
            frames[0],
            CanFrame::standard(0x601, &[1, 0x23, 0x45, 0x67, 0x89, 0xAB, 0xCD, 0xEF])
        );
        assert!(a.encode(&CanFrame::standard(0x701, &[0x7F]), &mut line));
        assert_eq!(line, b"t70117F\r");
        let s = a.stats();
        assert_eq!((s.frames_in, s.frames_out, s.frames_refused), (2, 1, 1));
    }

    #[test]
    fn listen_only_refuses_host_frames() {
        let mut a = SlcanAdapter::new();
        assert_eq!(feed(&mut a, b"L\rt0800\r").1, b"\r\x07");
        assert_eq!(a.state(), ChannelState::ListenOnly);
        let mut line = Vec::new();
        assert!(a.encode(&CanFrame::standard(0x80, &[]), &mut line));
    }

    #[test]
    fn garbage_gets_a_bell_and_is_counted() {
        let mut a = SlcanAdapter::new();
        let mut bytes = b"xyz\rt12\rV1013\r".to_vec();
        bytes.extend_from_slice(&[b'A'; 64]);
        bytes.extend_from_slice(b"\rS6\r");
        let (frames, reply) = feed(&mut a, &bytes);
        assert!(frames.is_empty());
        // xyz and t12 malformed, V1013 is an adapter's reply (error), the long run is skipped.
        assert_eq!(reply, b"\x07\x07\x07\r");
        let s = a.stats();
        assert_eq!((s.malformed, s.resyncs, s.errors, s.commands), (2, 1, 3, 1));
    }

    proptest! {
        #[test]
        fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
            let mut a = SlcanAdapter::new();
            let (frames, reply) = feed(&mut a, &bytes);
            prop_assert!(frames.len() <= bytes.len());
            prop_assert!(reply.len() <= 8 * bytes.len());
        }
    }
}
