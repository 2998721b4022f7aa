//! CANopen (CiA 301) frame codecs: NMT, SYNC, heartbeat, EMCY, SDO (expedited and segmented,
//! §7.2.4.3; block transfers are not spoken) and PDO mapping records. Pure functions over [`CanFrame`]s; every decoder returns a typed error for a frame it
//! cannot read and never panics.
//!
//! COB-IDs use the CiA 301 predefined connection set: NMT 0x000, SYNC 0x080, EMCY 0x080 + node,
//! TPDO1..4 0x180/0x280/0x380/0x480 + node, RPDO1..4 0x200/0x300/0x400/0x500 + node, SDO server →
//! client 0x580 + node, client → server 0x600 + node, heartbeat 0x700 + node. Multi-byte values
//! are little-endian on the wire.

use thiserror::Error;

use crate::frame::CanFrame;
use crate::node::NodeId;
use crate::objects::{RPDO_COMMUNICATION, RPDO_MAPPING, TPDO_COMMUNICATION, TPDO_MAPPING};

/// Why a CANopen frame could not be decoded.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum CodecError {
    /// The frame has the wrong length for its service.
    #[error("{service} frame 0x{cob_id:03X} has {len} data bytes, expected {expected}")]
    BadLength {
        /// The service (e.g. "SDO").
        service: &'static str,
        /// The COB-ID.
        cob_id: u16,
        /// The length received.
        len: usize,
        /// What was expected.
        expected: &'static str,
    },
    /// A byte that must be one of a few values was not.
    #[error("{service} frame has an invalid {field} 0x{value:02X}")]
    BadField {
        /// The service.
        service: &'static str,
        /// The field.
        field: &'static str,
        /// The value received.
        value: u8,
    },
    /// A block SDO transfer (command specifier 5 or 6): not spoken here (the CiA 402 objects the
    /// rig uses need at most segmented transfers).
    #[error("SDO block transfer (command byte 0x{command:02X}) not supported")]
    BlockNotSupported {
        /// The command byte.
        command: u8,
    },
    /// An expedited value must have 1 to 4 bytes.
    #[error("expedited SDO value must be 1..=4 bytes, got {len}")]
    BadValueLength {
        /// The length given.
        len: usize,
    },
}

// ---------------------------------------------------------------------------------------------
// Classification

/// What a standard frame is, by COB-ID (predefined connection set). The node numbers are the
/// COB-ID's 7-bit field as received (0 included: any frame can arrive); [`NodeId::new`] checks
/// one before it addresses anything.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CobKind {
    /// NMT command (0x000).
    Nmt,
    /// SYNC (0x080).
    Sync,
    /// Emergency from a node.
    Emcy(u8),
    /// Transmit PDO `n` (1..=4) from a node.
    Tpdo(u8, u8),
    /// Receive PDO `n` (1..=4) to a node.
    Rpdo(u8, u8),
    /// SDO response, server → client, from a node.
    SdoResponse(u8),
    /// SDO request, client → server, to a node.
    SdoRequest(u8),
    /// Heartbeat / boot-up from a node.
    Heartbeat(u8),
    /// Anything else (extended ids, RTRs, unassigned COB-IDs).
    Other,
}

/// Classifies a frame by its COB-ID. RTR and 29-bit frames are [`CobKind::Other`].
pub fn classify(frame: &CanFrame) -> CobKind {
    let Some(cob) = frame.cob_id() else {
        return CobKind::Other;
    };
    let function = cob & 0x780;
    let node = (cob & 0x7F) as u8;
    match (function, node) {
        (0x000, 0) => CobKind::Nmt,
        (0x080, 0) => CobKind::Sync,
        (_, 0) => CobKind::Other,
        (0x080, n) => CobKind::Emcy(n),
        (0x180, n) => CobKind::Tpdo(1, n),
        (0x280, n) => CobKind::Tpdo(2, n),
        (0x380, n) => CobKind::Tpdo(3, n),
        (0x480, n) => CobKind::Tpdo(4, n),
        (0x200, n) => CobKind::Rpdo(1, n),
        (0x300, n) => CobKind::Rpdo(2, n),
        (0x400, n) => CobKind::Rpdo(3, n),
        (0x500, n) => CobKind::Rpdo(4, n),
        (0x580, n) => CobKind::SdoResponse(n),
        (0x600, n) => CobKind::SdoRequest(n),
        (0x700, n) => CobKind::Heartbeat(n),
        _ => CobKind::Other,
    }
}

/// The default COB-ID of RPDO `n` (1..=4) of `node`.
pub fn rpdo_cob_id(n: u8, node: NodeId) -> u16 {
    0x200 + 0x100 * u16::from(n.clamp(1, 4) - 1) + u16::from(node)
}

/// The default COB-ID of TPDO `n` (1..=4) of `node`.
pub fn tpdo_cob_id(n: u8, node: NodeId) -> u16 {
    0x180 + 0x100 * u16::from(n.clamp(1, 4) - 1) + u16::from(node)
}

// ---------------------------------------------------------------------------------------------
// NMT, SYNC, heartbeat, EMCY

/// NMT commands (CiA 301 §7.2.8.3.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NmtCommand {
    /// Start remote node → operational (0x01).
    Start,
    /// Stop remote node → stopped (0x02).
    Stop,
    /// Enter pre-operational (0x80).
    EnterPreOperational,
    /// Reset node (0x81).
    ResetNode,
    /// Reset communication (0x82).
    ResetCommunication,
}

impl NmtCommand {
    /// The command specifier byte.
    pub fn code(self) -> u8 {
        match self {
            NmtCommand::Start => 0x01,
            NmtCommand::Stop => 0x02,
            NmtCommand::EnterPreOperational => 0x80,
            NmtCommand::ResetNode => 0x81,
            NmtCommand::ResetCommunication => 0x82,
        }
    }
}

/// The NMT frame commanding `node` (`None` = all nodes: node byte 0).
pub fn nmt_frame(command: NmtCommand, node: Option<NodeId>) -> CanFrame {
    CanFrame::standard(0x000, &[command.code(), node.map_or(0, NodeId::get)])
}

/// The SYNC frame (no counter).
pub fn sync_frame() -> CanFrame {
    CanFrame::standard(0x080, &[])
}

/// The NMT state a node reports in its heartbeat.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NmtState {
    /// Boot-up message (0x00).
    BootUp,
    /// Stopped (0x04).
    Stopped,
    /// Operational (0x05).
    Operational,
    /// Pre-operational (0x7F).
    PreOperational,
}

impl NmtState {
    /// The heartbeat byte.
    pub fn code(self) -> u8 {
        match self {
            NmtState::BootUp => 0x00,
            NmtState::Stopped => 0x04,
            NmtState::Operational => 0x05,
            NmtState::PreOperational => 0x7F,
        }
    }
}

/// A heartbeat frame from `node` in `state`.
pub fn heartbeat_frame(node: NodeId, state: NmtState) -> CanFrame {
    CanFrame::standard(0x700 + u16::from(node), &[state.code()])
}

/// Decodes a heartbeat payload (the node comes from the COB-ID). The node-guarding toggle bit
/// (0x80) is ignored.
pub fn decode_heartbeat(frame: &CanFrame) -> Result<NmtState, CodecError> {
    let data = frame.data();
    if data.len() != 1 {
        return Err(bad_len("heartbeat", frame, "1"));
    }
    match data[0] & 0x7F {
        0x00 => Ok(NmtState::BootUp),
        0x04 => Ok(NmtState::Stopped),
        0x05 => Ok(NmtState::Operational),
        0x7F => Ok(NmtState::PreOperational),
        v => Err(CodecError::BadField {
            service: "heartbeat",
            field: "NMT state",
            value: v,
        }),
    }
}

/// An emergency message (CiA 301 §7.2.7).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Emergency {
    /// The emergency error code (0x0000 = error reset / no error).
    pub error_code: u16,
    /// The error register (object 0x1001).
    pub error_register: u8,
    /// Manufacturer-specific bytes.
    pub manufacturer: [u8; 5],
}

impl std::fmt::Display for Emergency {
    /// `error code 0x8110, error register 0x11, manufacturer 00 00 00 00 00`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let m = self.manufacturer;
        write!(
            f,
            "error code 0x{:04X}, error register 0x{:02X}, manufacturer {:02X} {:02X} {:02X} {:02X} {:02X}",
            self.error_code, self.error_register, m[0], m[1], m[2], m[3], m[4]
        )
    }
}

/// Decodes an EMCY payload (8 bytes).
pub fn decode_emcy(frame: &CanFrame) -> Result<Emergency, CodecError> {
    let d = frame.data();
    if d.len() != 8 {
        return Err(bad_len("EMCY", frame, "8"));
    }
    let mut manufacturer = [0u8; 5];
    manufacturer.copy_from_slice(&d[3..8]);
    Ok(Emergency {
        error_code: u16::from_le_bytes([d[0], d[1]]),
        error_register: d[2],
        manufacturer,
    })
}

/// Encodes an EMCY frame from `node`.
pub fn emcy_frame(node: NodeId, emcy: &Emergency) -> CanFrame {
    let mut d = [0u8; 8];
    d[..2].copy_from_slice(&emcy.error_code.to_le_bytes());
    d[2] = emcy.error_register;
    d[3..].copy_from_slice(&emcy.manufacturer);
    CanFrame::standard(0x080 + u16::from(node), &d)
}

fn bad_len(service: &'static str, frame: &CanFrame, expected: &'static str) -> CodecError {
    CodecError::BadLength {
        service,
        cob_id: frame.cob_id().unwrap_or(0),
        len: frame.data().len(),
        expected,
    }
}

// ---------------------------------------------------------------------------------------------
// SDO (expedited and segmented)

/// An SDO abort code (CiA 301 §7.2.4.3.17) with its standard name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AbortCode(pub u32);

/// Object does not exist in the object dictionary.
pub const ABORT_NO_OBJECT: AbortCode = AbortCode(0x0602_0000);
/// Client/server command specifier not valid or unknown.
pub const ABORT_BAD_COMMAND: AbortCode = AbortCode(0x0504_0001);
/// SDO protocol timed out.
pub const ABORT_TIMEOUT: AbortCode = AbortCode(0x0504_0000);
/// Toggle bit not alternated (segmented transfers).
pub const ABORT_TOGGLE: AbortCode = AbortCode(0x0503_0000);
/// Out of memory: here, a value longer than the client's buffer.
pub const ABORT_OUT_OF_MEMORY: AbortCode = AbortCode(0x0504_0005);
/// Data type does not match, length of service parameter does not match: here, a segmented
/// upload whose data does not add up to the size the server indicated.
pub const ABORT_LENGTH_MISMATCH: AbortCode = AbortCode(0x0607_0010);

/// Data bytes in one SDO segment.
pub const SDO_SEGMENT_DATA_LEN: usize = 7;

const ABORT_NAMES: &[(u32, &str)] = &[
    (0x0503_0000, "toggle bit not alternated"),
    (0x0504_0000, "SDO protocol timed out"),
    (
        0x0504_0001,
        "client/server command specifier not valid or unknown",
    ),
    (0x0504_0002, "invalid block size"),
    (0x0504_0003, "invalid sequence number"),
    (0x0504_0004, "CRC error"),
    (0x0504_0005, "out of memory"),
    (0x0601_0000, "unsupported access to an object"),
    (0x0601_0001, "attempt to read a write-only object"),
    (0x0601_0002, "attempt to write a read-only object"),
    (
        0x0602_0000,
        "object does not exist in the object dictionary",
    ),
    (0x0604_0041, "object cannot be mapped to the PDO"),
    (0x0604_0042, "mapped objects would exceed the PDO length"),
    (0x0604_0043, "general parameter incompatibility"),
    (
        0x0604_0047,
        "general internal incompatibility in the device",
    ),
    (0x0606_0000, "access failed due to a hardware error"),
    (
        0x0607_0010,
        "data type does not match, length of service parameter does not match",
    ),
    (
        0x0607_0012,
        "data type does not match, length of service parameter too high",
    ),
    (
        0x0607_0013,
        "data type does not match, length of service parameter too low",
    ),
    (0x0609_0011, "sub-index does not exist"),
    (0x0609_0030, "invalid value for parameter"),
    (0x0609_0031, "value of parameter written too high"),
    (0x0609_0032, "value of parameter written too low"),
    (0x0609_0036, "maximum value is less than minimum value"),
    (0x060A_0023, "resource not available: SDO connection"),
    (0x0800_0000, "general error"),
    (
        0x0800_0020,
        "data cannot be transferred or stored to the application",
    ),
    (
        0x0800_0021,
        "data cannot be transferred or stored because of local control",
    ),
    (
        0x0800_0022,
        "data cannot be transferred or stored because of the present device state",
    ),
    (
        0x0800_0023,
        "object dictionary dynamic generation failed or no object dictionary",
    ),
    (0x0800_0024, "no data available"),
];

impl AbortCode {
    /// The CiA 301 name, or "unknown abort code".
    pub fn name(self) -> &'static str {
        ABORT_NAMES
            .iter()
            .find(|(c, _)| *c == self.0)
            .map_or("unknown abort code", |(_, n)| n)
    }
}

impl std::fmt::Display for AbortCode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "0x{:08X} ({})", self.0, self.name())
    }
}

/// One SDO segment's payload: 0..=7 data bytes, the toggle bit and the last-segment flag.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SdoSegment {
    /// The toggle bit (false for the first segment, alternating after).
    pub toggle: bool,
    /// Data bytes, `data[..len]` valid.
    pub data: [u8; SDO_SEGMENT_DATA_LEN],
    /// Number of valid bytes (0..=7).
    pub len: u8,
    /// The last segment of the transfer (bit `c`).
    pub last: bool,
}

impl SdoSegment {
    /// The segment carrying `chunk` (at most 7 bytes; longer input is cut).
    pub fn new(toggle: bool, chunk: &[u8], last: bool) -> Self {
        let n = chunk.len().min(SDO_SEGMENT_DATA_LEN);
        let mut data = [0u8; SDO_SEGMENT_DATA_LEN];
        data[..n].copy_from_slice(&chunk[..n]);
        SdoSegment {
            toggle,
            data,
            len: n as u8,
            last,
        }
    }

    /// The valid data bytes.
    pub fn bytes(&self) -> &[u8] {
        &self.data[..usize::from(self.len).min(SDO_SEGMENT_DATA_LEN)]
    }

    /// Command byte with specifier `cs`: `cs t nnn c`.
    fn command(&self, cs: u8) -> u8 {
        let unused = (SDO_SEGMENT_DATA_LEN as u8).saturating_sub(self.len) & 0x07;
        (cs << 5) | (u8::from(self.toggle) << 4) | (unused << 1) | u8::from(self.last)
    }

    fn decode(d: &[u8; 8]) -> Self {
        let len = SDO_SEGMENT_DATA_LEN as u8 - ((d[0] >> 1) & 0x07);
        let mut data = [0u8; SDO_SEGMENT_DATA_LEN];
        data.copy_from_slice(&d[1..8]);
        for b in &mut data[usize::from(len)..] {
            *b = 0;
        }
        SdoSegment {
            toggle: d[0] & 0x10 != 0,
            data,
            len,
            last: d[0] & 0x01 != 0,
        }
    }
}

/// An SDO frame between client (master) and server (drive): expedited and segmented transfers
/// (CiA 301 §7.2.4.3) and aborts. Segment frames carry no object index.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SdoMessage {
    /// Client asks to read `index:subindex` (initiate upload, 0x40).
    UploadRequest {
        /// Object index.
        index: u16,
        /// Sub-index.
        subindex: u8,
    },
    /// Server answers an upload with an expedited value (1..=4 bytes in `value[..len]`).
    UploadResponse {
        /// Object index.
        index: u16,
        /// Sub-index.
        subindex: u8,
        /// Value bytes, little-endian.
        value: [u8; 4],
        /// Number of valid bytes.
        len: u8,
    },
    /// Server answers an upload by starting a segmented transfer (0x41 with the size, 0x40
    /// without).
    UploadSegmented {
        /// Object index.
        index: u16,
        /// Sub-index.
        subindex: u8,
        /// The value's size in bytes, when the server indicates it.
        size: Option<u32>,
    },
    /// Client asks for the next upload segment (0x60 | toggle << 4).
    UploadSegmentRequest {
        /// The toggle bit.
        toggle: bool,
    },
    /// Server sends one upload segment (0x00 | t n c).
    UploadSegment(SdoSegment),
    /// Client writes an expedited value.
    DownloadRequest {
        /// Object index.
        index: u16,
        /// Sub-index.
        subindex: u8,
        /// Value bytes, little-endian.
        value: [u8; 4],
        /// Number of valid bytes.
        len: u8,
    },
    /// Client starts a segmented download (0x21 with the size, 0x20 without).
    DownloadSegmented {
        /// Object index.
        index: u16,
        /// Sub-index.
        subindex: u8,
        /// The value's size in bytes, when indicated.
        size: Option<u32>,
    },
    /// Client sends one download segment (0x00 | t n c).
    DownloadSegment(SdoSegment),
    /// Server confirms a download (expedited, or the start of a segmented one; 0x60).
    DownloadResponse {
        /// Object index.
        index: u16,
        /// Sub-index.
        subindex: u8,
    },
    /// Server confirms one download segment (0x20 | toggle << 4).
    DownloadSegmentResponse {
        /// The toggle bit of the segment confirmed.
        toggle: bool,
    },
    /// Either side aborts the transfer.
    Abort {
        /// Object index.
        index: u16,
        /// Sub-index.
        subindex: u8,
        /// The abort code.
        code: AbortCode,
    },
}

impl SdoMessage {
    /// The object this message is about; None for segment frames, which carry no index.
    pub fn object(&self) -> Option<(u16, u8)> {
        match *self {
            SdoMessage::UploadRequest { index, subindex }
            | SdoMessage::UploadResponse {
                index, subindex, ..
            }
            | SdoMessage::UploadSegmented {
                index, subindex, ..
            }
            | SdoMessage::DownloadRequest {
                index, subindex, ..
            }
            | SdoMessage::DownloadSegmented {
                index, subindex, ..
            }
            | SdoMessage::DownloadResponse { index, subindex }
            | SdoMessage::Abort {
                index, subindex, ..
            } => Some((index, subindex)),
            SdoMessage::UploadSegmentRequest { .. }
            | SdoMessage::UploadSegment(_)
            | SdoMessage::DownloadSegment(_)
            | SdoMessage::DownloadSegmentResponse { .. } => None,
        }
    }

    /// A download request for `value` (1..=4 bytes).
    pub fn download(index: u16, subindex: u8, value: &[u8]) -> Result<Self, CodecError> {
        if value.is_empty() || value.len() > 4 {
            return Err(CodecError::BadValueLength { len: value.len() });
        }
        let mut v = [0u8; 4];
        v[..value.len()].copy_from_slice(value);
        Ok(SdoMessage::DownloadRequest {
            index,
            subindex,
            value: v,
            len: value.len() as u8,
        })
    }

    /// The 8 data bytes.
    pub fn encode(&self) -> [u8; 8] {
        let mut d = [0u8; 8];
        if let Some((index, subindex)) = self.object() {
            d[1..3].copy_from_slice(&index.to_le_bytes());
            d[3] = subindex;
        }
        let sized = |d: &mut [u8; 8], base: u8, size: Option<u32>| {
            d[0] = base | u8::from(size.is_some());
            d[4..].copy_from_slice(&size.unwrap_or(0).to_le_bytes());
        };
        match *self {
            SdoMessage::UploadRequest { .. } => d[0] = 0x40,
            SdoMessage::DownloadResponse { .. } => d[0] = 0x60,
            SdoMessage::UploadResponse { value, len, .. } => {
                d[0] = 0x43 | ((4 - len.clamp(1, 4)) << 2);
                d[4..].copy_from_slice(&value);
            }
            SdoMessage::DownloadRequest { value, len, .. } => {
                d[0] = 0x23 | ((4 - len.clamp(1, 4)) << 2);
                d[4..].copy_from_slice(&value);
            }
            SdoMessage::UploadSegmented { size, .. } => sized(&mut d, 0x40, size),
            SdoMessage::DownloadSegmented { size, .. } => sized(&mut d, 0x20, size),
            SdoMessage::UploadSegmentRequest { toggle } => d[0] = 0x60 | (u8::from(toggle) << 4),
            SdoMessage::DownloadSegmentResponse { toggle } => {
                d[0] = 0x20 | (u8::from(toggle) << 4);
            }
            SdoMessage::UploadSegment(seg) | SdoMessage::DownloadSegment(seg) => {
                d[0] = seg.command(0);
                d[1..].copy_from_slice(&seg.data);
            }
            SdoMessage::Abort { code, .. } => {
                d[0] = 0x80;
                d[4..].copy_from_slice(&code.0.to_le_bytes());
            }
        }
        d
    }

    /// The request frame (client → server) to `node`.
    pub fn request_frame(&self, node: NodeId) -> CanFrame {
        CanFrame::standard(0x600 + u16::from(node), &self.encode())
    }

    /// The response frame (server → client) from `node`.
    pub fn response_frame(&self, node: NodeId) -> CanFrame {
        CanFrame::standard(0x580 + u16::from(node), &self.encode())
    }

    /// Decodes a server → client frame (0x580 + node).
    pub fn decode_response(frame: &CanFrame) -> Result<Self, CodecError> {
        let d = sdo_bytes(frame)?;
        let (index, subindex) = (u16::from_le_bytes([d[1], d[2]]), d[3]);
        match d[0] >> 5 {
            0 => Ok(SdoMessage::UploadSegment(SdoSegment::decode(&d))),
            1 => Ok(SdoMessage::DownloadSegmentResponse {
                toggle: d[0] & 0x10 != 0,
            }),
            2 if d[0] & 0x02 == 0 => Ok(SdoMessage::UploadSegmented {
                index,
                subindex,
                size: indicated_size(&d),
            }),
            2 => {
                let sized = d[0] & 0x01 != 0;
                let len = if sized { 4 - ((d[0] >> 2) & 0x03) } else { 4 };
                Ok(SdoMessage::UploadResponse {
                    index,
                    subindex,
                    value: [d[4], d[5], d[6], d[7]],
                    len,
                })
            }
            3 => Ok(SdoMessage::DownloadResponse { index, subindex }),
            4 => Ok(abort_message(&d)),
            5 | 6 => Err(CodecError::BlockNotSupported { command: d[0] }),
            _ => Err(CodecError::BadField {
                service: "SDO response",
                field: "command specifier",
                value: d[0],
            }),
        }
    }

    /// Decodes a client → server frame (0x600 + node): used by simulated drives.
    pub fn decode_request(frame: &CanFrame) -> Result<Self, CodecError> {
        let d = sdo_bytes(frame)?;
        let (index, subindex) = (u16::from_le_bytes([d[1], d[2]]), d[3]);
        match d[0] >> 5 {
            0 => Ok(SdoMessage::DownloadSegment(SdoSegment::decode(&d))),
            1 if d[0] & 0x02 == 0 => Ok(SdoMessage::DownloadSegmented {
                index,
                subindex,
                size: indicated_size(&d),
            }),
            1 => {
                let len = if d[0] & 0x01 != 0 {
                    4 - ((d[0] >> 2) & 0x03)
                } else {
                    4
                };
                Ok(SdoMessage::DownloadRequest {
                    index,
                    subindex,
                    value: [d[4], d[5], d[6], d[7]],
                    len,
                })
            }
            2 => Ok(SdoMessage::UploadRequest { index, subindex }),
            3 => Ok(SdoMessage::UploadSegmentRequest {
                toggle: d[0] & 0x10 != 0,
            }),
            4 => Ok(abort_message(&d)),
            5 | 6 => Err(CodecError::BlockNotSupported { command: d[0] }),
            _ => Err(CodecError::BadField {
                service: "SDO request",
                field: "command specifier",
                value: d[0],
            }),
        }
    }
}

fn indicated_size(d: &[u8; 8]) -> Option<u32> {
    (d[0] & 0x01 != 0).then(|| u32::from_le_bytes([d[4], d[5], d[6], d[7]]))
}

fn abort_message(d: &[u8; 8]) -> SdoMessage {
    SdoMessage::Abort {
        index: u16::from_le_bytes([d[1], d[2]]),
        subindex: d[3],
        code: AbortCode(u32::from_le_bytes([d[4], d[5], d[6], d[7]])),
    }
}

fn sdo_bytes(frame: &CanFrame) -> Result<[u8; 8], CodecError> {
    let d = frame.data();
    if d.len() != 8 {
        return Err(bad_len("SDO", frame, "8"));
    }
    let mut out = [0u8; 8];
    out.copy_from_slice(d);
    Ok(out)
}

// ---------------------------------------------------------------------------------------------
// PDO mapping

/// One mapped object in a PDO: index, sub-index and length in bits (8, 16 or 32 here).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PdoEntry {
    /// Object index.
    pub index: u16,
    /// Sub-index.
    pub subindex: u8,
    /// Length in bits.
    pub bits: u8,
}

impl PdoEntry {
    /// The 32-bit mapping record value (index << 16 | sub-index << 8 | bits).
    pub fn record(self) -> u32 {
        (u32::from(self.index) << 16) | (u32::from(self.subindex) << 8) | u32::from(self.bits)
    }

    /// The entry from a mapping record value.
    pub fn from_record(raw: u32) -> Self {
        PdoEntry {
            index: (raw >> 16) as u16,
            subindex: (raw >> 8) as u8,
            bits: raw as u8,
        }
    }

    /// Length in bytes (bits rounded up).
    pub fn bytes(self) -> usize {
        usize::from(self.bits).div_ceil(8)
    }
}

/// Whether a PDO is a receive PDO (master → drive) or a transmit PDO (drive → master).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PdoDirection {
    /// RPDO: communication 0x1400 + n − 1, mapping 0x1600 + n − 1.
    Receive,
    /// TPDO: communication 0x1800 + n − 1, mapping 0x1A00 + n − 1.
    Transmit,
}

/// A PDO's configuration: which PDO, its COB-ID, transmission type and mapped objects.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PdoConfig {
    /// RPDO or TPDO.
    pub direction: PdoDirection,
    /// PDO number 1..=4.
    pub number: u8,
    /// The COB-ID (11-bit).
    pub cob_id: u16,
    /// Transmission type: 1..=240 synchronous (every n-th SYNC), 254/255 asynchronous.
    pub transmission_type: u8,
    /// Mapped objects in order; at most 8 bytes in total.
    pub entries: Vec<PdoEntry>,
}

/// One SDO write of an expedited value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SdoWrite {
    /// Object index.
    pub index: u16,
    /// Sub-index.
    pub subindex: u8,
    /// The value, little-endian, `value[..len]`.
    pub value: [u8; 4],
    /// Number of bytes (1, 2 or 4).
    pub len: u8,
}

impl SdoWrite {
    /// An unsigned 8-bit write.
    pub fn u8(index: u16, subindex: u8, v: u8) -> Self {
        SdoWrite {
            index,
            subindex,
            value: [v, 0, 0, 0],
            len: 1,
        }
    }
    /// An unsigned 16-bit write.
    pub fn u16(index: u16, subindex: u8, v: u16) -> Self {
        let b = v.to_le_bytes();
        SdoWrite {
            index,
            subindex,
            value: [b[0], b[1], 0, 0],
            len: 2,
        }
    }
    /// An unsigned 32-bit write.
    pub fn u32(index: u16, subindex: u8, v: u32) -> Self {
        SdoWrite {
            index,
            subindex,
            value: v.to_le_bytes(),
            len: 4,
        }
    }
    /// The SDO download request.
    pub fn message(&self) -> SdoMessage {
        SdoMessage::DownloadRequest {
            index: self.index,
            subindex: self.subindex,
            value: self.value,
            len: self.len,
        }
    }
}

impl PdoConfig {
    /// The total mapped length in bytes.
    pub fn data_len(&self) -> usize {
        self.entries.iter().map(|e| e.bytes()).sum()
    }

    /// The SDO writes that configure this PDO, in the CiA 301 order: disable the PDO (COB-ID bit
    /// 31), set the transmission type, clear the mapping (sub 0 = 0), write each entry, set the
    /// entry count, enable the PDO with its COB-ID.
    pub fn sdo_writes(&self) -> Vec<SdoWrite> {
        let n = u16::from(self.number.clamp(1, 4) - 1);
        let (comm, map) = match self.direction {
            PdoDirection::Receive => (RPDO_COMMUNICATION + n, RPDO_MAPPING + n),
            PdoDirection::Transmit => (TPDO_COMMUNICATION + n, TPDO_MAPPING + n),
        };
        let cob = u32::from(self.cob_id);
        let mut w = vec![
            SdoWrite::u32(comm, 1, cob | 0x8000_0000),
            SdoWrite::u8(comm, 2, self.transmission_type),
            SdoWrite::u8(map, 0, 0),
        ];
        for (i, e) in self.entries.iter().enumerate() {
            w.push(SdoWrite::u32(map, i as u8 + 1, e.record()));
        }
        w.push(SdoWrite::u8(map, 0, self.entries.len() as u8));
        w.push(SdoWrite::u32(comm, 1, cob));
        w
    }

    /// Packs raw little-endian values (one per entry, low bytes used) into the PDO payload.
    pub fn pack(&self, values: &[u32]) -> CanFrame {
        let mut d = Vec::with_capacity(8);
        for (e, v) in self.entries.iter().zip(values) {
            d.extend_from_slice(&v.to_le_bytes()[..e.bytes().min(4)]);
        }
        CanFrame::standard(self.cob_id, &d)
    }

    /// Unpacks a received PDO payload into one raw value per entry (zero-extended), or an error
    /// when the payload is shorter than the mapping.
    pub fn unpack(&self, frame: &CanFrame) -> Result<Vec<u32>, CodecError> {
        let d = frame.data();
        if d.len() < self.data_len() {
            return Err(bad_len("PDO", frame, "the mapped length"));
        }
        let mut at = 0;
        let mut out = Vec::with_capacity(self.entries.len());
        for e in &self.entries {
            let n = e.bytes().min(4);
            let mut b = [0u8; 4];
            b[..n].copy_from_slice(&d[at..at + n]);
            out.push(u32::from_le_bytes(b));
            at += n;
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn nid(n: u8) -> NodeId {
        NodeId::new(n).unwrap()
    }
    use proptest::prelude::*;

    #[test]
    fn an_emergency_reads_as_text() {
        let e = Emergency {
            error_code: 0x8110,
            error_register: 0x11,
            manufacturer: [0, 1, 2, 0xAB, 0],
        };
        assert_eq!(
            e.to_string(),
            "error code 0x8110, error register 0x11, manufacturer 00 01 02 AB 00"
        );
    }

    #[test]
    fn nmt_and_heartbeat_bytes() {
        let f = nmt_frame(NmtCommand::Start, Some(nid(5)));
        assert_eq!(f.cob_id(), Some(0));
        assert_eq!(f.data(), &[0x01, 5]);
        assert_eq!(
            nmt_frame(NmtCommand::ResetCommunication, None).data(),
            &[0x82, 0]
        );
        let hb = heartbeat_frame(nid(3), NmtState::PreOperational);
        assert_eq!(hb.cob_id(), Some(0x703));
        assert_eq!(classify(&hb), CobKind::Heartbeat(3));
        assert_eq!(decode_heartbeat(&hb), Ok(NmtState::PreOperational));
        let toggled = CanFrame::standard(0x703, &[0x85]);
        assert_eq!(decode_heartbeat(&toggled), Ok(NmtState::Operational));
        assert!(decode_heartbeat(&CanFrame::standard(0x703, &[0x10])).is_err());
        assert!(decode_heartbeat(&CanFrame::standard(0x703, &[])).is_err());
    }

    #[test]
    fn classify_predefined_set() {
        let k = |id: u16| classify(&CanFrame::standard(id, &[0]));
        assert_eq!(k(0x000), CobKind::Nmt);
        assert_eq!(k(0x080), CobKind::Sync);
        assert_eq!(k(0x081), CobKind::Emcy(1));
        assert_eq!(k(0x185), CobKind::Tpdo(1, 5));
        assert_eq!(k(0x4FF), CobKind::Tpdo(4, 127));
        assert_eq!(k(0x205), CobKind::Rpdo(1, 5));
        assert_eq!(k(0x585), CobKind::SdoResponse(5));
        assert_eq!(k(0x605), CobKind::SdoRequest(5));
        assert_eq!(k(0x77F), CobKind::Heartbeat(127));
        assert_eq!(k(0x780), CobKind::Other);
        assert_eq!(k(0x100), CobKind::Other);
    }

    #[test]
    fn sdo_bytes_match_cia301() {
        // Read 0x6041:00 → 40 41 60 00 00 00 00 00.
        let r = SdoMessage::UploadRequest {
            index: 0x6041,
            subindex: 0,
        };
        assert_eq!(r.encode(), [0x40, 0x41, 0x60, 0, 0, 0, 0, 0]);
        // Write u16 0x000F to 0x6040 → 2B 40 60 00 0F 00 00 00.
        let w = SdoMessage::download(0x6040, 0, &[0x0F, 0]).unwrap();
        assert_eq!(w.encode(), [0x2B, 0x40, 0x60, 0, 0x0F, 0, 0, 0]);
        assert_eq!(SdoWrite::u32(0x1017, 0, 100).message().encode()[0], 0x23);
        assert_eq!(SdoWrite::u8(0x6060, 0, 3).message().encode()[0], 0x2F);
        // Expedited 2-byte upload response → 4B.
        let resp = CanFrame::standard(0x585, &[0x4B, 0x41, 0x60, 0, 0x37, 0x02, 0, 0]);
        assert_eq!(
            SdoMessage::decode_response(&resp),
            Ok(SdoMessage::UploadResponse {
                index: 0x6041,
                subindex: 0,
                value: [0x37, 0x02, 0, 0],
                len: 2
            })
        );
        let abort = CanFrame::standard(0x585, &[0x80, 0x34, 0x12, 0, 0, 0, 2, 6]);
        let m = SdoMessage::decode_response(&abort).unwrap();
        assert_eq!(
            m,
            SdoMessage::Abort {
                index: 0x1234,
                subindex: 0,
                code: ABORT_NO_OBJECT
            }
        );
        assert_eq!(
            ABORT_NO_OBJECT.name(),
            "object does not exist in the object dictionary"
        );
        assert_eq!(AbortCode(0x1234_5678).name(), "unknown abort code");
        let seg = CanFrame::standard(0x585, &[0x41, 0x08, 0x10, 0, 20, 0, 0, 0]);
        assert_eq!(
            SdoMessage::decode_response(&seg),
            Ok(SdoMessage::UploadSegmented {
                index: 0x1008,
                subindex: 0,
                size: Some(20)
            })
        );
        let block = CanFrame::standard(0x585, &[0xC4, 0x08, 0x10, 0, 0, 0, 0, 0]);
        assert_eq!(
            SdoMessage::decode_response(&block),
            Err(CodecError::BlockNotSupported { command: 0xC4 })
        );
        assert!(SdoMessage::decode_response(&CanFrame::standard(0x585, &[0x60])).is_err());
        assert!(SdoMessage::download(1, 0, &[]).is_err());
        assert!(SdoMessage::download(1, 0, &[0; 5]).is_err());
    }

    #[test]
    fn pdo_mapping_records_and_packing() {
        let e = PdoEntry {
            index: 0x60FF,
            subindex: 0,
            bits: 32,
        };
        assert_eq!(e.record(), 0x60FF_0020);
        assert_eq!(PdoEntry::from_record(0x6040_0010).index, 0x6040);
        let cfg = PdoConfig {
            direction: PdoDirection::Receive,
            number: 1,
            cob_id: rpdo_cob_id(1, nid(5)),
            transmission_type: 1,
            entries: vec![
                PdoEntry {
                    index: 0x6040,
                    subindex: 0,
                    bits: 16,
                },
                e,
            ],
        };
        let w = cfg.sdo_writes();
        assert_eq!(w[0], SdoWrite::u32(0x1400, 1, 0x8000_0205));
        assert_eq!(w[3], SdoWrite::u32(0x1600, 1, 0x6040_0010));
        assert_eq!(w[5], SdoWrite::u8(0x1600, 0, 2));
        assert_eq!(*w.last().unwrap(), SdoWrite::u32(0x1400, 1, 0x205));
        let f = cfg.pack(&[0x000F, (-1000i32) as u32]);
        assert_eq!(f.data(), &[0x0F, 0, 0x18, 0xFC, 0xFF, 0xFF]);
        assert_eq!(cfg.unpack(&f).unwrap(), vec![0x000F, (-1000i32) as u32]);
        assert!(cfg.unpack(&CanFrame::standard(0x205, &[1, 2])).is_err());
        assert_eq!(tpdo_cob_id(2, nid(5)), 0x285);
    }

    proptest! {
        #[test]
        fn decoders_never_panic(id in 0u16..0x800, data in proptest::collection::vec(any::<u8>(), 0..=8)) {
            let f = CanFrame::standard(id, &data);
            let _ = classify(&f);
            let _ = decode_heartbeat(&f);
            let _ = decode_emcy(&f);
            let _ = SdoMessage::decode_response(&f);
            let _ = SdoMessage::decode_request(&f);
        }

        #[test]
        fn segmented_sdo_messages_round_trip(
            index in any::<u16>(), sub in any::<u8>(), toggle in any::<bool>(), last in any::<bool>(),
            size in proptest::option::of(any::<u32>()),
            chunk in proptest::collection::vec(any::<u8>(), 0..=7),
        ) {
            let seg = SdoSegment::new(toggle, &chunk, last);
            prop_assert_eq!(seg.bytes(), &chunk[..]);
            for m in [
                SdoMessage::DownloadSegmented { index, subindex: sub, size },
                SdoMessage::DownloadSegment(seg),
                SdoMessage::UploadSegmentRequest { toggle },
            ] {
                prop_assert_eq!(SdoMessage::decode_request(&m.request_frame(nid(3))), Ok(m));
            }
            for m in [
                SdoMessage::UploadSegmented { index, subindex: sub, size },
                SdoMessage::UploadSegment(seg),
                SdoMessage::DownloadSegmentResponse { toggle },
            ] {
                prop_assert_eq!(SdoMessage::decode_response(&m.response_frame(nid(3))), Ok(m));
            }
        }

        #[test]
        fn sdo_round_trip(index in any::<u16>(), sub in any::<u8>(), v in proptest::collection::vec(any::<u8>(), 1..=4)) {
            let w = SdoMessage::download(index, sub, &v).unwrap();
            let back = SdoMessage::decode_request(&w.request_frame(nid(9))).unwrap();
            prop_assert_eq!(back, w);
            let SdoMessage::DownloadRequest { value, len, .. } = w else { unreachable!() };
            let up = SdoMessage::UploadResponse { index, subindex: sub, value, len };
            prop_assert_eq!(SdoMessage::decode_response(&up.response_frame(nid(9))).unwrap(), up);
        }
    }
}
