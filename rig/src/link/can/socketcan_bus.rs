//! Linux SocketCAN backend (`socketcan` crate, default features off). Always compiled; opening
//! fails with a clear error where the kernel has no CAN support or the interface does not exist.
//! Error frames from the kernel are counted and skipped.

use std::io;
use std::time::{Duration, Instant};

use socketcan::{EmbeddedFrame, ExtendedId, Id, Socket, StandardId};

use super::{CanBus, CanFrame, CanId};

/// A SocketCAN interface (`can0`, `vcan0`).
pub struct SocketCanBus {
    socket: socketcan::CanSocket,
    iface: String,
    error_frames: u64,
}

impl std::fmt::Debug for SocketCanBus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SocketCanBus")
            .field("iface", &self.iface)
            .finish()
    }
}

/// A SocketCAN failure, naming the interface.
#[derive(Debug, thiserror::Error)]
#[error("SocketCAN {iface}: {source}")]
pub struct SocketCanError {
    /// The interface.
    pub iface: String,
    /// The I/O error.
    #[source]
    pub source: io::Error,
}

impl SocketCanBus {
    /// Opens `iface`.
    pub fn open(iface: &str) -> Result<Self, SocketCanError> {
        let socket = socketcan::CanSocket::open(iface).map_err(|source| SocketCanError {
            iface: iface.to_owned(),
            source,
        })?;
        Ok(SocketCanBus {
            socket,
            iface: iface.to_owned(),
            error_frames: 0,
        })
    }

    /// Error frames received and skipped.
    pub fn error_frames(&self) -> u64 {
        self.error_frames
    }

    fn err(&self, source: io::Error) -> SocketCanError {
        SocketCanError {
            iface: self.iface.clone(),
            source,
        }
    }
}

fn to_socketcan(frame: &CanFrame) -> Option<socketcan::CanFrame> {
    let id: Id = match frame.id() {
        CanId::Standard(raw) => Id::Standard(StandardId::new(raw)?),
        CanId::Extended(raw) => Id::Extended(ExtendedId::new(raw)?),
    };
    if frame.is_remote() {
        socketcan::CanFrame::new_remote(id, usize::from(frame.dlc()))
    } else {
        socketcan::CanFrame::new(id, frame.data())
    }
}

fn from_socketcan(frame: &socketcan::CanFrame) -> Option<CanFrame> {
    let id = match frame.id() {
        Id::Standard(s) => CanId::Standard(s.as_raw()),
        Id::Extended(e) => CanId::Extended(e.as_raw()),
    };
    match frame {
        socketcan::CanFrame::Data(d) => CanFrame::new(id, d.data()).ok(),
        socketcan::CanFrame::Remote(r) => CanFrame::remote(id, r.dlc() as u8).ok(),
        socketcan::CanFrame::Error(_) => None,
    }
}

impl CanBus for SocketCanBus {
    type Error = SocketCanError;

    fn send(&mut self, frame: &CanFrame) -> Result<(), SocketCanError> {
        let f = to_socketcan(frame)
            .ok_or_else(|| self.err(io::Error::new(io::ErrorKind::InvalidInput, "bad frame")))?;
        self.socket.write_frame(&f).map_err(|e| self.err(e))
    }

    fn receive(&mut self, timeout: Duration) -> Result<Option<CanFrame>, SocketCanError> {
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self
                .socket
                .read_frame_timeout(left.max(Duration::from_micros(1)))
            {
                Ok(f) => match from_socketcan(&f) {
                    Some(frame) => return Ok(Some(frame)),
                    None => self.error_frames += 1,
                },
                Err(e)
                    if matches!(
                        e.kind(),
                        io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock
                    ) =>
                {
                    return Ok(None);
                }
                Err(e) => return Err(self.err(e)),
            }
            if Instant::now() >= deadline {
                return Ok(None);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_conversion_round_trips() {
        for f in [
            CanFrame::standard(0x605, &[1, 2, 3]),
            CanFrame::new(CanId::Extended(0x1234_5678), &[9; 8]).unwrap(),
            CanFrame::remote(CanId::Standard(0x700), 1).unwrap(),
        ] {
            assert_eq!(from_socketcan(&to_socketcan(&f).unwrap()), Some(f));
        }
    }

    #[test]
    fn vcan0_loopback_or_skip() {
        let Ok(mut bus) = SocketCanBus::open("vcan0") else {
            println!("SKIPPED: no SocketCAN interface vcan0 on this machine (kernel without CAN)");
            return;
        };
        let Ok(mut other) = SocketCanBus::open("vcan0") else {
            println!("SKIPPED: vcan0 opened once but not twice");
            return;
        };
        let f = CanFrame::standard(0x123, &[0xAB]);
        bus.send(&f).unwrap();
        assert_eq!(other.receive(Duration::from_millis(200)).unwrap(), Some(f));
    }

    #[test]
    fn missing_interface_is_a_clear_error() {
        let e = SocketCanBus::open("nosuchcan7").unwrap_err();
        assert!(e.to_string().contains("nosuchcan7"), "{e}");
    }
}
