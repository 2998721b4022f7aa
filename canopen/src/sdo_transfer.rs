//! One client-side SDO transfer (CiA 301 §7.2.4.3) as a sans-I/O state machine, used by the
//! [`crate::Master`] (one transfer in flight per node) and by the blocking diagnostic helpers in
//! the `rig` crate.
//!
//! [`SdoTransfer::read`] / [`SdoTransfer::write`] choose the protocol from the value: writes of
//! 1..=4 bytes and reads the server answers expedited use one request and one answer; longer
//! values go segmented — initiate (with the size indicated on downloads), then segments of up to
//! 7 bytes with the toggle bit alternating from 0 and the last-segment flag on the final one.
//! Values are held in an [`SdoValue`], a fixed buffer of [`SDO_MAX_VALUE_LEN`] bytes: no heap
//! allocation per transfer or per frame.
//!
//! The client aborts (sends an abort frame and finishes with [`SdoError::ClientAbort`]) on
//! * a toggle bit that did not alternate: 0x05030000;
//! * a command specifier that does not fit the transfer's stage, or an unknown/block one:
//!   0x05040001;
//! * a value longer than [`SDO_MAX_VALUE_LEN`]: 0x05040005 (out of memory);
//! * segment data that does not add up to the size the server indicated: 0x06070010;
//!
//! and the caller aborts with 0x05040000 on a timeout ([`SdoTransfer::timeout_frame`]). The
//! timeout runs per answer: each answer the server sends restarts it. A server abort at any
//! stage finishes with [`SdoError::Aborted`]. Block transfers are not spoken: the CiA 402
//! objects the rig uses are at most a few dozen bytes.

use thiserror::Error;

use crate::codec::{self, AbortCode, CodecError, SDO_SEGMENT_DATA_LEN, SdoMessage, SdoSegment};
use crate::frame::CanFrame;
use crate::node::NodeId;

/// The longest SDO value the client handles (bytes).
pub const SDO_MAX_VALUE_LEN: usize = 256;

/// An SDO value: up to [`SDO_MAX_VALUE_LEN`] bytes, little-endian for numbers. A write's answer
/// is the empty value.
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct SdoValue {
    /// The bytes; `bytes[len..]` are zero.
    pub bytes: [u8; SDO_MAX_VALUE_LEN],
    /// Number of valid bytes.
    pub len: u16,
}

impl Default for SdoValue {
    fn default() -> Self {
        SdoValue {
            bytes: [0; SDO_MAX_VALUE_LEN],
            len: 0,
        }
    }
}

impl std::fmt::Debug for SdoValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "SdoValue({:02X?})", self.as_bytes())
    }
}

impl SdoValue {
    /// The value holding `bytes`, None when longer than [`SDO_MAX_VALUE_LEN`].
    pub fn from_bytes(bytes: &[u8]) -> Option<Self> {
        let mut v = SdoValue::default();
        v.push(bytes).then_some(v)
    }

    /// The valid bytes.
    pub fn as_bytes(&self) -> &[u8] {
        &self.bytes[..usize::from(self.len).min(SDO_MAX_VALUE_LEN)]
    }

    /// Number of valid bytes.
    pub fn len(&self) -> usize {
        self.as_bytes().len()
    }

    /// True for the empty value (a write's answer).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The first four bytes zero-extended to u32 (numbers up to 32 bits).
    pub fn as_u32(&self) -> u32 {
        u32::from_le_bytes([self.bytes[0], self.bytes[1], self.bytes[2], self.bytes[3]])
    }

    /// The value sign-extended from its length (1..=4 bytes) to i32.
    pub fn as_i32(&self) -> i32 {
        let n = self.len.clamp(1, 4) as u32;
        let shift = 32 - 8 * n;
        let masked = if n == 4 {
            self.as_u32()
        } else {
            self.as_u32() & ((1u32 << (8 * n)) - 1)
        };
        ((masked << shift) as i32) >> shift
    }

    /// The value as text (VISIBLE_STRING): trailing NULs dropped, invalid UTF-8 replaced.
    pub fn to_text(&self) -> String {
        let b = self.as_bytes();
        let end = b.iter().rposition(|&c| c != 0).map_or(0, |i| i + 1);
        String::from_utf8_lossy(&b[..end]).into_owned()
    }

    /// Appends `more`; false (and nothing appended) when the value would exceed the buffer.
    fn push(&mut self, more: &[u8]) -> bool {
        let at = self.len();
        if at + more.len() > SDO_MAX_VALUE_LEN {
            return false;
        }
        self.bytes[at..at + more.len()].copy_from_slice(more);
        self.len = (at + more.len()) as u16;
        true
    }
}

/// Why an SDO transfer failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum SdoError {
    /// The drive aborted the transfer.
    #[error("aborted with {0}")]
    Aborted(AbortCode),
    /// No answer within the SDO timeout (the client sent abort 0x05040000).
    #[error("no answer (timeout)")]
    Timeout,
    /// The client aborted the transfer with this code: the drive broke the protocol (toggle,
    /// command specifier, size) or the value is longer than [`SDO_MAX_VALUE_LEN`].
    #[error("aborted by the master with {0}")]
    ClientAbort(AbortCode),
}

/// What an answer did to a transfer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[allow(
    clippy::large_enum_variant,
    reason = "the value stays inline: no allocation per transfer"
)]
pub enum SdoProgress {
    /// An answer about another object (a late answer, another client's): ignored.
    Unrelated,
    /// A frame that is not an SDO answer (wrong length): dropped, the transfer goes on.
    Malformed,
    /// Used; the transfer goes on (the next request may have been appended to `out`).
    Continue,
    /// Finished: the value (empty for a write) or the error (a client abort frame, if any, was
    /// appended to `out`).
    Done(Result<SdoValue, SdoError>),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Stage {
    /// Initiate request sent.
    Initiate,
    /// Segmented upload: the last segment request had `toggle`.
    Uploading { toggle: bool, size: Option<u32> },
    /// Segmented download: `sent` bytes sent, the last segment with `toggle`.
    Downloading { toggle: bool, sent: usize },
    /// Finished; further answers are unrelated.
    Done,
}

/// One client-side SDO transfer (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SdoTransfer {
    node: NodeId,
    index: u16,
    subindex: u8,
    write: bool,
    /// A write's value, or a read's bytes received so far.
    value: SdoValue,
    stage: Stage,
}

impl SdoTransfer {
    /// A read (upload) of `index:subindex` from `node`.
    pub fn read(node: NodeId, index: u16, subindex: u8) -> Self {
        SdoTransfer {
            node,
            index,
            subindex,
            write: false,
            value: SdoValue::default(),
            stage: Stage::Initiate,
        }
    }

    /// A write (download) of `value` (1..=[`SDO_MAX_VALUE_LEN`] bytes; None otherwise):
    /// expedited up to 4 bytes, segmented above.
    pub fn write(node: NodeId, index: u16, subindex: u8, value: &[u8]) -> Option<Self> {
        if value.is_empty() {
            return None;
        }
        Some(SdoTransfer {
            node,
            index,
            subindex,
            write: true,
            value: SdoValue::from_bytes(value)?,
            stage: Stage::Initiate,
        })
    }

    /// The same transfer, not started yet (a read's bytes received so far are dropped).
    pub fn restarted(&self) -> Self {
        let mut t = *self;
        t.stage = Stage::Initiate;
        if !t.write {
            t.value = SdoValue::default();
        }
        t
    }

    /// The node.
    pub fn node(&self) -> NodeId {
        self.node
    }

    /// The object (index, sub-index).
    pub fn object(&self) -> (u16, u8) {
        (self.index, self.subindex)
    }

    /// True for a write.
    pub fn is_write(&self) -> bool {
        self.write
    }

    /// The initiate request that starts the transfer.
    pub fn initiate_frame(&self) -> CanFrame {
        let (index, subindex) = self.object();
        let msg = match (self.write, self.value.len()) {
            (false, _) => SdoMessage::UploadRequest { index, subindex },
            (true, n) if n <= 4 => {
                let mut value = [0u8; 4];
                value.copy_from_slice(&self.value.bytes[..4]);
                SdoMessage::DownloadRequest {
                    index,
                    subindex,
                    value,
                    len: n as u8,
                }
            }
            (true, n) => SdoMessage::DownloadSegmented {
                index,
                subindex,
                size: Some(n as u32),
            },
        };
        msg.request_frame(self.node)
    }

    /// The abort the client sends when the server stays silent (0x05040000).
    pub fn timeout_frame(&self) -> CanFrame {
        self.abort_frame(codec::ABORT_TIMEOUT)
    }

    fn abort_frame(&self, code: AbortCode) -> CanFrame {
        let (index, subindex) = self.object();
        SdoMessage::Abort {
            index,
            subindex,
            code,
        }
        .request_frame(self.node)
    }

    /// Feeds one server → client frame of this node (0x580 + node); requests and client aborts
    /// go to `out`.
    pub fn on_frame(&mut self, frame: &CanFrame, out: &mut Vec<CanFrame>) -> SdoProgress {
        if self.stage == Stage::Done {
            return SdoProgress::Unrelated;
        }
        let progress = match SdoMessage::decode_response(frame) {
            Ok(msg) => self.on_message(&msg, out),
            Err(CodecError::BadLength { .. }) => SdoProgress::Malformed,
            Err(_) => self.client_abort(codec::ABORT_BAD_COMMAND, out),
        };
        if matches!(progress, SdoProgress::Done(_)) {
            self.stage = Stage::Done;
        }
        progress
    }

    fn client_abort(&self, code: AbortCode, out: &mut Vec<CanFrame>) -> SdoProgress {
        out.push(self.abort_frame(code));
        SdoProgress::Done(Err(SdoError::ClientAbort(code)))
    }

    fn on_message(&mut self, msg: &SdoMessage, out: &mut Vec<CanFrame>) -> SdoProgress {
        let ours = msg.object() == Some(self.object());
        match (*msg, self.stage) {
            (SdoMessage::Abort { code, .. }, Stage::Initiate) if ours => {
                SdoProgress::Done(Err(SdoError::Aborted(code)))
            }
            // One transfer per SDO channel: an abort during segments is ours whatever it names.
            (SdoMessage::Abort { code, .. }, _) if self.stage != Stage::Initiate => {
                SdoProgress::Done(Err(SdoError::Aborted(code)))
            }
            (_, Stage::Initiate) if msg.object().is_some() && !ours => SdoProgress::Unrelated,
            (m, Stage::Initiate) => self.on_initiate_answer(&m, out),
            (SdoMessage::UploadSegment(seg), Stage::Uploading { toggle, size }) => {
                self.on_upload_segment(&seg, toggle, size, out)
            }
            (
                SdoMessage::DownloadSegmentResponse { toggle: t },
                Stage::Downloading { toggle, sent },
            ) => {
                if t != toggle {
                    return self.client_abort(codec::ABORT_TOGGLE, out);
                }
                if sent >= self.value.len() {
                    return SdoProgress::Done(Ok(SdoValue::default()));
                }
                self.send_segment(!toggle, sent, out)
            }
            _ => self.client_abort(codec::ABORT_BAD_COMMAND, out),
        }
    }

    fn on_initiate_answer(&mut self, msg: &SdoMessage, out: &mut Vec<CanFrame>) -> SdoProgress {
        match (*msg, self.write) {
            (SdoMessage::UploadResponse { value, len, .. }, false) => {
                let n = usize::from(len.clamp(1, 4));
                SdoProgress::Done(Ok(SdoValue::from_bytes(&value[..n]).unwrap_or_default()))
            }
            (SdoMessage::UploadSegmented { size, .. }, false) => {
                if size.is_some_and(|s| s as usize > SDO_MAX_VALUE_LEN) {
                    return self.client_abort(codec::ABORT_OUT_OF_MEMORY, out);
                }
                self.value = SdoValue::default();
                self.stage = Stage::Uploading {
                    toggle: false,
                    size,
                };
                out.push(
                    SdoMessage::UploadSegmentRequest { toggle: false }.request_frame(self.node),
                );
                SdoProgress::Continue
            }
            (SdoMessage::DownloadResponse { .. }, true) if self.value.len() <= 4 => {
                SdoProgress::Done(Ok(SdoValue::default()))
            }
            (SdoMessage::DownloadResponse { .. }, true) => self.send_segment(false, 0, out),
            _ => self.client_abort(codec::ABORT_BAD_COMMAND, out),
        }
    }

    fn on_upload_segment(
        &mut self,
        seg: &SdoSegment,
        toggle: bool,
        size: Option<u32>,
        out: &mut Vec<CanFrame>,
    ) -> SdoProgress {
        if seg.toggle != toggle {
            return self.client_abort(codec::ABORT_TOGGLE, out);
        }
        if !self.value.push(seg.bytes()) {
            return self.client_abort(codec::ABORT_OUT_OF_MEMORY, out);
        }
        let got = self.value.len();
        let too_long = size.is_some_and(|s| got > s as usize);
        let short_at_end = seg.last && size.is_some_and(|s| got != s as usize);
        if too_long || short_at_end {
            return self.client_abort(codec::ABORT_LENGTH_MISMATCH, out);
        }
        if seg.last {
            return SdoProgress::Done(Ok(self.value));
        }
        self.stage = Stage::Uploading {
            toggle: !toggle,
            size,
        };
        out.push(SdoMessage::UploadSegmentRequest { toggle: !toggle }.request_frame(self.node));
        SdoProgress::Continue
    }

    fn send_segment(&mut self, toggle: bool, from: usize, out: &mut Vec<CanFrame>) -> SdoProgress {
        let data = self.value.as_bytes();
        let to = (from + SDO_SEGMENT_DATA_LEN).min(data.len());
        let seg = SdoSegment::new(toggle, &data[from..to], to == data.len());
        out.push(SdoMessage::DownloadSegment(seg).request_frame(self.node));
        self.stage = Stage::Downloading { toggle, sent: to };
        SdoProgress::Continue
    }
}

#[cfg(test)]
#[path = "sdo_transfer_tests.rs"]
mod tests;
