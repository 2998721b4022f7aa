//! The classic CAN frame: an 11-bit or 29-bit identifier, a data frame of 0–8 bytes or a remote
//! transmission request (RTR) with a data length code of 0–8.

use thiserror::Error;

/// The largest 11-bit (standard) identifier.
pub const MAX_STANDARD_ID: u32 = 0x7FF;
/// The largest 29-bit (extended) identifier.
pub const MAX_EXTENDED_ID: u32 = 0x1FFF_FFFF;

/// A CAN identifier: standard (11-bit) or extended (29-bit).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CanId {
    /// An 11-bit identifier (0..=0x7FF).
    Standard(u16),
    /// A 29-bit identifier (0..=0x1FFF_FFFF).
    Extended(u32),
}

impl CanId {
    /// A standard identifier, or an error when `raw` does not fit in 11 bits.
    pub fn standard(raw: u32) -> Result<Self, FrameError> {
        if raw > MAX_STANDARD_ID {
            return Err(FrameError::IdOutOfRange {
                raw,
                extended: false,
            });
        }
        Ok(CanId::Standard(raw as u16))
    }

    /// An extended identifier, or an error when `raw` does not fit in 29 bits.
    pub fn extended(raw: u32) -> Result<Self, FrameError> {
        if raw > MAX_EXTENDED_ID {
            return Err(FrameError::IdOutOfRange {
                raw,
                extended: true,
            });
        }
        Ok(CanId::Extended(raw))
    }

    /// The numeric identifier.
    pub fn raw(self) -> u32 {
        match self {
            CanId::Standard(id) => u32::from(id),
            CanId::Extended(id) => id,
        }
    }

    /// True for a 29-bit identifier.
    pub fn is_extended(self) -> bool {
        matches!(self, CanId::Extended(_))
    }
}

/// Why a frame could not be built.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum FrameError {
    /// The identifier does not fit its format.
    #[error("CAN id 0x{raw:X} out of range for a {} identifier", if *extended { "29-bit" } else { "11-bit" })]
    IdOutOfRange {
        /// The identifier given.
        raw: u32,
        /// Whether a 29-bit identifier was asked for.
        extended: bool,
    },
    /// More than 8 data bytes or a data length code above 8.
    #[error("CAN data length {len} exceeds 8 bytes")]
    TooLong {
        /// The length given.
        len: usize,
    },
}

/// A classic CAN frame (no CAN FD).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct CanFrame {
    id: CanId,
    rtr: bool,
    len: u8,
    data: [u8; 8],
}

impl CanFrame {
    /// A data frame; fails when `data` is longer than 8 bytes.
    pub fn new(id: CanId, data: &[u8]) -> Result<Self, FrameError> {
        if data.len() > 8 {
            return Err(FrameError::TooLong { len: data.len() });
        }
        let mut buf = [0u8; 8];
        buf[..data.len()].copy_from_slice(data);
        Ok(CanFrame {
            id,
            rtr: false,
            len: data.len() as u8,
            data: buf,
        })
    }

    /// A remote transmission request with data length code `dlc` (0..=8).
    pub fn remote(id: CanId, dlc: u8) -> Result<Self, FrameError> {
        if dlc > 8 {
            return Err(FrameError::TooLong {
                len: usize::from(dlc),
            });
        }
        Ok(CanFrame {
            id,
            rtr: true,
            len: dlc,
            data: [0; 8],
        })
    }

    /// A standard-id data frame; for ids and data known to be valid (CANopen COB-IDs built
    /// from a node id ≤ 127). Panics never: out-of-range input is masked to 11 bits / 8 bytes.
    pub fn standard(cob_id: u16, data: &[u8]) -> Self {
        let n = data.len().min(8);
        let mut buf = [0u8; 8];
        buf[..n].copy_from_slice(&data[..n]);
        CanFrame {
            id: CanId::Standard(cob_id & 0x7FF),
            rtr: false,
            len: n as u8,
            data: buf,
        }
    }

    /// The identifier.
    pub fn id(&self) -> CanId {
        self.id
    }

    /// True for a remote transmission request.
    pub fn is_remote(&self) -> bool {
        self.rtr
    }

    /// The data length code (for an RTR: the requested length).
    pub fn dlc(&self) -> u8 {
        self.len
    }

    /// The data bytes (empty for an RTR).
    pub fn data(&self) -> &[u8] {
        if self.rtr {
            &[]
        } else {
            &self.data[..usize::from(self.len)]
        }
    }

    /// The 11-bit COB-ID when this is a standard data frame (what CANopen uses).
    pub fn cob_id(&self) -> Option<u16> {
        match self.id {
            CanId::Standard(id) if !self.rtr => Some(id),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_are_range_checked() {
        assert!(CanId::standard(0x7FF).is_ok());
        assert!(CanId::standard(0x800).is_err());
        assert!(CanId::extended(0x1FFF_FFFF).is_ok());
        assert!(CanId::extended(0x2000_0000).is_err());
    }

    #[test]
    fn data_and_remote_frames() {
        let f = CanFrame::new(CanId::Standard(0x601), &[1, 2, 3]).unwrap();
        assert_eq!(f.data(), &[1, 2, 3]);
        assert_eq!(f.cob_id(), Some(0x601));
        assert!(CanFrame::new(CanId::Standard(1), &[0; 9]).is_err());
        let r = CanFrame::remote(CanId::Extended(0x1234), 4).unwrap();
        assert!(r.is_remote());
        assert_eq!(r.dlc(), 4);
        assert!(r.data().is_empty());
        assert_eq!(r.cob_id(), None);
        assert!(CanFrame::remote(CanId::Standard(1), 9).is_err());
    }
}
