//! [`SlcanBus`]: the host side of an SLCAN (Lawicel) adapter on a serial port (USB CDC adapters
//! such as CANable, or a pseudo-terminal in tests).
//!
//! Opening sends `C\r` (close, in case the channel was left open), `S<n>\r` (bitrate) and `O\r`
//! (open), then drains the adapter's answers for 50 ms; a bell answer to `C` is normal and only
//! counted. Dropping the bus sends `C\r`. Received lines other than frames (`\r`, `z`, bells,
//! identification replies) are counted in [`SlcanBus::stats`] and skipped; malformed lines are
//! counted and dropped by the [`SlcanDecoder`].

use std::collections::VecDeque;
use std::io::{self, Read, Write};
use std::time::{Duration, Instant};

use serialport::SerialPort;

use super::slcan::{SlcanDecoder, SlcanLine, SlcanStats, bitrate_code, encode_frame};
use super::{CanBus, CanFrame};

/// Default serial baud rate of USB SLCAN adapters (ignored by USB CDC and ptys).
pub const DEFAULT_TTY_BAUD: u32 = 115_200;

/// SLCAN failures.
#[derive(Debug, thiserror::Error)]
pub enum SlcanBusError {
    /// The serial port could not be opened or configured.
    #[error("SLCAN port {path}: {source}")]
    Open {
        /// The port path.
        path: String,
        /// Why.
        #[source]
        source: serialport::Error,
    },
    /// SLCAN has no `S` code for this bitrate.
    #[error(
        "SLCAN has no bitrate code for {0} bit/s (supported: 10k, 20k, 50k, 100k, 125k, 250k, 500k, 800k, 1M)"
    )]
    UnsupportedBitrate(u32),
    /// Reading or writing the port failed.
    #[error("SLCAN I/O: {0}")]
    Io(#[from] io::Error),
}

/// An SLCAN adapter as a [`CanBus`].
pub struct SlcanBus {
    port: Box<dyn SerialPort>,
    decoder: SlcanDecoder,
    pending: VecDeque<CanFrame>,
    line: Vec<u8>,
    answers: u64,
}

impl std::fmt::Debug for SlcanBus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SlcanBus")
            .field("port", &self.port.name())
            .finish()
    }
}

impl SlcanBus {
    /// Opens the serial port at `path` and the CAN channel at `bitrate` bit/s.
    pub fn open(path: &str, bitrate: u32) -> Result<Self, SlcanBusError> {
        bitrate_code(bitrate).ok_or(SlcanBusError::UnsupportedBitrate(bitrate))?;
        let port = serialport::new(path, DEFAULT_TTY_BAUD)
            .timeout(Duration::from_millis(10))
            .open()
            .map_err(|source| SlcanBusError::Open {
                path: path.to_owned(),
                source,
            })?;
        Self::from_port(port, bitrate)
    }

    /// Uses an already open port (e.g. one end of a pseudo-terminal pair).
    pub fn from_port(port: Box<dyn SerialPort>, bitrate: u32) -> Result<Self, SlcanBusError> {
        let code = bitrate_code(bitrate).ok_or(SlcanBusError::UnsupportedBitrate(bitrate))?;
        let mut bus = SlcanBus {
            port,
            decoder: SlcanDecoder::new(),
            pending: VecDeque::new(),
            line: Vec::with_capacity(32),
            answers: 0,
        };
        bus.port.write_all(b"C\r")?;
        bus.port.write_all(format!("S{code}\r").as_bytes())?;
        bus.port.write_all(b"O\r")?;
        bus.port.flush()?;
        let deadline = Instant::now() + Duration::from_millis(50);
        while Instant::now() < deadline {
            bus.read_some(deadline.saturating_duration_since(Instant::now()))?;
        }
        Ok(bus)
    }

    /// Decoder counters (bells, malformed lines, resyncs).
    pub fn stats(&self) -> SlcanStats {
        self.decoder.stats()
    }

    /// Non-frame lines received (adapter answers), skipped.
    pub fn answers(&self) -> u64 {
        self.answers
    }

    fn read_some(&mut self, timeout: Duration) -> Result<(), SlcanBusError> {
        self.port
            .set_timeout(timeout.max(Duration::from_millis(1)))
            .map_err(io::Error::from)?;
        let mut buf = [0u8; 256];
        match self.port.read(&mut buf) {
            Ok(n) => {
                let (pending, answers) = (&mut self.pending, &mut self.answers);
                self.decoder.feed(&buf[..n], |line| match line {
                    SlcanLine::Frame(f, _) => pending.push_back(f),
                    _ => *answers += 1,
                });
                Ok(())
            }
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock
                ) =>
            {
                Ok(())
            }
            Err(e) => Err(e.into()),
        }
    }
}

impl CanBus for SlcanBus {
    type Error = SlcanBusError;

    fn send(&mut self, frame: &CanFrame) -> Result<(), SlcanBusError> {
        self.line.clear();
        encode_frame(frame, &mut self.line);
        self.port.write_all(&self.line)?;
        Ok(())
    }

    fn receive(&mut self, timeout: Duration) -> Result<Option<CanFrame>, SlcanBusError> {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(f) = self.pending.pop_front() {
                return Ok(Some(f));
            }
            if timeout.is_zero() {
                // Non-blocking: read only what the port already holds.
                if self.port.bytes_to_read().map_err(io::Error::from)? == 0 {
                    return Ok(None);
                }
                self.read_some(Duration::ZERO)?;
                if self.pending.is_empty() {
                    return Ok(None);
                }
                continue;
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Ok(None);
            }
            self.read_some(left)?;
        }
    }
}

impl Drop for SlcanBus {
    fn drop(&mut self) {
        let _ = self.port.write_all(b"C\r");
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serialport::TTYPort;

    #[test]
    fn opens_sends_and_receives_over_a_pty() {
        let (mut adapter, host) = TTYPort::pair().expect("pty pair");
        adapter.set_timeout(Duration::from_millis(200)).unwrap();
        let reader = std::thread::spawn(move || {
            let mut got = Vec::new();
            let mut buf = [0u8; 64];
            while !got.ends_with(b"O\r") {
                let n = adapter.read(&mut buf).unwrap();
                got.extend_from_slice(&buf[..n]);
            }
            adapter.write_all(b"\x07\r\r").unwrap();
            adapter.write_all(b"garbage\rt1232BEEF\rz\r").unwrap();
            let mut frame = Vec::new();
            while !frame.ends_with(b"\r") {
                let n = adapter.read(&mut buf).unwrap();
                frame.extend_from_slice(&buf[..n]);
            }
            (got, frame, adapter)
        });
        let mut bus = SlcanBus::from_port(Box::new(host), 500_000).unwrap();
        let f = bus.receive(Duration::from_secs(2)).unwrap();
        assert_eq!(f, Some(CanFrame::standard(0x123, &[0xBE, 0xEF])));
        bus.send(&CanFrame::standard(0x080, &[])).unwrap();
        let (open, sent, _adapter) = reader.join().unwrap();
        assert_eq!(open, b"C\rS6\rO\r".to_vec());
        assert_eq!(sent, b"t0800\r".to_vec());
        assert_eq!(bus.receive(Duration::from_millis(20)).unwrap(), None);
        assert_eq!(bus.stats().malformed, 1);
        assert_eq!(bus.stats().bells, 1);
    }

    #[test]
    fn a_zero_timeout_receive_reads_what_is_there_without_waiting() {
        let (mut adapter, host) = TTYPort::pair().expect("pty pair");
        let mut bus = SlcanBus::from_port(Box::new(host), 500_000).unwrap();
        assert_eq!(bus.receive(Duration::ZERO).unwrap(), None, "nothing yet");
        adapter.write_all(b"t1232BEEF\rt08").unwrap();
        let t0 = Instant::now();
        let mut got = None;
        while got.is_none() && t0.elapsed() < Duration::from_secs(2) {
            got = bus.receive(Duration::ZERO).unwrap();
        }
        assert_eq!(got, Some(CanFrame::standard(0x123, &[0xBE, 0xEF])));
        // Half a line is not a frame: still nothing, and no waiting for the rest.
        std::thread::sleep(Duration::from_millis(20));
        assert_eq!(bus.receive(Duration::ZERO).unwrap(), None);
        adapter.write_all(b"00\r").unwrap();
        let t0 = Instant::now();
        let mut got = None;
        while got.is_none() && t0.elapsed() < Duration::from_secs(2) {
            got = bus.receive(Duration::ZERO).unwrap();
        }
        assert_eq!(got, Some(CanFrame::standard(0x080, &[])));
    }

    #[test]
    fn bad_bitrate_and_missing_port_are_clear_errors() {
        let e = SlcanBus::open("/dev/nonexistent-slcan", 500_000).unwrap_err();
        assert!(e.to_string().contains("/dev/nonexistent-slcan"), "{e}");
        let e = SlcanBus::open("/dev/null", 33_000).unwrap_err();
        assert!(e.to_string().contains("33000"), "{e}");
    }
}
