//! Raw wire captures of a hardware run, written by the receiver threads into the run folder so
//! that `rig link …` can decode them again (docs/replay.md "Wire captures"):
//!
//! - `dgps.ubx`: the dGPS receiver's bytes exactly as read from the serial port (UBX and
//!   whatever else the port carried): `rig link gnss --file dgps.ubx`.
//! - `mocap.pcap`: every NatNet datagram as received, one pcap record each (nanosecond pcap,
//!   link type 147 `USER0`: the record is the UDP payload, stamped with the UTC receive time):
//!   `rig link mocap --file mocap.pcap`.
//!
//! Each write is flushed at once (the streams are slow: tens of bytes at 4 Hz, a few hundred at
//! 120 Hz), so a run that dies keeps everything received. A capture that fails to write stops
//! capturing (its `failed` count says how often) and never disturbs the receiver.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::Path;
use std::time::{SystemTime, UNIX_EPOCH};

/// The dGPS capture's file name in a run folder.
pub const UBX_FILE: &str = "dgps.ubx";
/// The MoCap capture's file name in a run folder.
pub const NATNET_FILE: &str = "mocap.pcap";
/// pcap's magic for nanosecond time stamps.
pub const PCAP_MAGIC_NS: u32 = 0xa1b2_3c4d;
/// pcap's magic for microsecond time stamps (also read).
pub const PCAP_MAGIC_US: u32 = 0xa1b2_c3d4;
/// pcap link type `USER0`: the record is the datagram's payload.
pub const LINKTYPE_USER0: u32 = 147;
/// The largest record a capture reader accepts (bytes).
pub const MAX_RECORD: u32 = 65_535;

/// An append-only capture file; stops (and counts) on the first write error.
#[derive(Debug)]
pub struct Capture {
    out: Option<BufWriter<File>>,
    /// Writes that failed or were skipped after a failure.
    pub failed: u64,
}

impl Capture {
    /// Creates `path` (replacing it).
    pub fn create(path: &Path) -> io::Result<Capture> {
        Ok(Capture {
            out: Some(BufWriter::new(File::create(path)?)),
            failed: 0,
        })
    }

    /// A pcap capture: creates `path` with the pcap global header (nanoseconds, USER0).
    pub fn create_pcap(path: &Path) -> io::Result<Capture> {
        let mut c = Capture::create(path)?;
        let mut header = Vec::with_capacity(24);
        header.extend_from_slice(&PCAP_MAGIC_NS.to_le_bytes());
        header.extend_from_slice(&2u16.to_le_bytes());
        header.extend_from_slice(&4u16.to_le_bytes());
        header.extend_from_slice(&0i32.to_le_bytes());
        header.extend_from_slice(&0u32.to_le_bytes());
        header.extend_from_slice(&MAX_RECORD.to_le_bytes());
        header.extend_from_slice(&LINKTYPE_USER0.to_le_bytes());
        c.write(&header);
        if c.failed > 0 {
            return Err(io::Error::other("writing the pcap header failed"));
        }
        Ok(c)
    }

    /// Appends `bytes` and flushes.
    pub fn write(&mut self, bytes: &[u8]) {
        let Some(out) = self.out.as_mut() else {
            self.failed += 1;
            return;
        };
        if out.write_all(bytes).and_then(|()| out.flush()).is_err() {
            self.out = None;
            self.failed += 1;
        }
    }

    /// Appends one pcap record of `payload` stamped now (UTC).
    pub fn packet(&mut self, payload: &[u8]) {
        let now = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .unwrap_or_default();
        let len = u32::try_from(payload.len())
            .unwrap_or(MAX_RECORD)
            .min(MAX_RECORD);
        let mut record = Vec::with_capacity(16 + len as usize);
        record.extend_from_slice(&(now.as_secs() as u32).to_le_bytes());
        record.extend_from_slice(&now.subsec_nanos().to_le_bytes());
        record.extend_from_slice(&len.to_le_bytes());
        record.extend_from_slice(&(payload.len() as u32).to_le_bytes());
        record.extend_from_slice(&payload[..len as usize]);
        self.write(&record);
    }
}

/// One pcap record.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PcapRecord<'a> {
    /// The time stamp (ns since the Unix epoch).
    pub t_ns: u64,
    /// The captured bytes.
    pub data: &'a [u8],
}

/// Why a pcap file does not read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("byte {offset}: {reason}")]
pub struct PcapError {
    /// Where in the file.
    pub offset: usize,
    /// Why.
    pub reason: String,
}

fn word(bytes: &[u8], at: usize) -> Option<u32> {
    let b = bytes.get(at..at + 4)?;
    Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

/// The records of a little-endian pcap file (nanosecond or microsecond stamps). Refuses another
/// magic, a truncated record or one longer than [`MAX_RECORD`], naming the byte offset.
pub fn read_pcap(bytes: &[u8]) -> Result<Vec<PcapRecord<'_>>, PcapError> {
    let err = |offset: usize, reason: String| PcapError { offset, reason };
    let magic = word(bytes, 0).ok_or_else(|| err(0, "shorter than a pcap header".into()))?;
    let sub_ns = match magic {
        PCAP_MAGIC_NS => 1,
        PCAP_MAGIC_US => 1000,
        m => {
            return Err(err(
                0,
                format!("magic {m:#010x} is not a little-endian pcap file's"),
            ));
        }
    };
    if bytes.len() < 24 {
        return Err(err(0, "shorter than a pcap header".into()));
    }
    let mut at = 24;
    let mut out = Vec::new();
    while at < bytes.len() {
        let (Some(sec), Some(sub), Some(len)) =
            (word(bytes, at), word(bytes, at + 4), word(bytes, at + 8))
        else {
            return Err(err(at, "the file ends inside a record header".into()));
        };
        if len > MAX_RECORD {
            return Err(err(
                at,
                format!("a record of {len} bytes (at most {MAX_RECORD})"),
            ));
        }
        let start = at + 16;
        let data = bytes
            .get(start..start + len as usize)
            .ok_or_else(|| err(at, format!("the file ends inside a record of {len} bytes")))?;
        out.push(PcapRecord {
            t_ns: u64::from(sec) * 1_000_000_000 + u64::from(sub) * sub_ns,
            data,
        });
        at = start + len as usize;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pcap_records_round_trip_and_damage_is_located() {
        let dir = std::env::temp_dir().join(format!("rig-capture-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("x.pcap");
        let mut c = Capture::create_pcap(&path).unwrap();
        c.packet(b"first");
        c.packet(&[0u8; 300]);
        drop(c);
        let bytes = std::fs::read(&path).unwrap();
        let records = read_pcap(&bytes).unwrap();
        assert_eq!(records.len(), 2);
        assert_eq!(records[0].data, b"first");
        assert_eq!(records[1].data.len(), 300);
        assert!(records[0].t_ns > 1_600_000_000_000_000_000);
        let cut = &bytes[..bytes.len() - 10];
        let e = read_pcap(cut).unwrap_err();
        assert_eq!(e.offset, 24 + 16 + 5);
        assert!(e.reason.contains("ends inside a record"), "{e}");
        assert!(read_pcap(b"not a pcap file at all, no").is_err());
        for n in 0..bytes.len() {
            let _ = read_pcap(&bytes[..n]);
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}

/// The CAN capture's file name in a run folder.
pub const CAN_FILE: &str = "can.log";

/// A CAN bus that writes every frame sent and received to a `candump -l` log
/// (`(1700000000.123456) can0 123#DEADBEEF`; `123#R` for a remote frame; an extended id has 8
/// hex digits), stamped with the UTC time of the send or receive.
/// Without a capture it only passes the frames on.
pub struct CapturingBus<B> {
    inner: B,
    interface: String,
    capture: Option<Capture>,
    line: String,
}

impl<B> CapturingBus<B> {
    /// Wraps `inner`, logging to `capture` (if any) as interface `interface` (e.g. `can0`).
    pub fn new(inner: B, interface: &str, capture: Option<Capture>) -> Self {
        CapturingBus {
            inner,
            interface: interface.to_owned(),
            capture,
            line: String::with_capacity(64),
        }
    }

    fn log(&mut self, frame: &crate::link::can::CanFrame) {
        use std::fmt::Write as _;
        if self.capture.is_none() {
            return;
        }
        let now = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .unwrap_or_default();
        self.line.clear();
        let id = frame.id();
        let _ = write!(
            self.line,
            "({}.{:06}) {} ",
            now.as_secs(),
            now.subsec_micros(),
            self.interface
        );
        let _ = if id.is_extended() {
            write!(self.line, "{:08X}#", id.raw())
        } else {
            write!(self.line, "{:03X}#", id.raw())
        };
        if frame.is_remote() {
            self.line.push('R');
        } else {
            for b in frame.data() {
                let _ = write!(self.line, "{b:02X}");
            }
        }
        self.line.push('\n');
        if let Some(c) = self.capture.as_mut() {
            c.write(self.line.as_bytes());
        }
    }
}

impl<B: crate::link::can::CanBus> crate::link::can::CanBus for CapturingBus<B> {
    type Error = B::Error;

    fn send(&mut self, frame: &crate::link::can::CanFrame) -> Result<(), B::Error> {
        let sent = self.inner.send(frame);
        if sent.is_ok() {
            self.log(frame);
        }
        sent
    }

    fn receive(
        &mut self,
        timeout: std::time::Duration,
    ) -> Result<Option<crate::link::can::CanFrame>, B::Error> {
        let got = self.inner.receive(timeout)?;
        if let Some(f) = &got {
            self.log(f);
        }
        Ok(got)
    }
}

/// One line of a `candump -l` log.
#[derive(Debug, Clone, PartialEq)]
pub struct CandumpLine {
    /// The time stamp (s since the Unix epoch).
    pub t_s: f64,
    /// The interface.
    pub interface: String,
    /// The frame.
    pub frame: crate::link::can::CanFrame,
}

/// Parses one `candump -l` line; the error says why (the caller adds file and line).
pub fn parse_candump(line: &str) -> Result<CandumpLine, String> {
    use crate::link::can::{CanFrame, CanId};
    let mut parts = line.split_whitespace();
    let (Some(stamp), Some(interface), Some(frame), None) =
        (parts.next(), parts.next(), parts.next(), parts.next())
    else {
        return Err("expected `(SECONDS.MICROS) IFACE ID#DATA`".into());
    };
    let t_s = stamp
        .strip_prefix('(')
        .and_then(|s| s.strip_suffix(')'))
        .and_then(|s| s.parse::<f64>().ok())
        .filter(|t| t.is_finite())
        .ok_or_else(|| format!("time stamp `{stamp}` is not `(SECONDS.MICROS)`"))?;
    let (id_text, data_text) = frame
        .split_once('#')
        .ok_or_else(|| format!("frame `{frame}` has no `#`"))?;
    let raw = u32::from_str_radix(id_text, 16)
        .map_err(|_| format!("id `{id_text}` is not hexadecimal"))?;
    let id = if id_text.len() > 3 {
        CanId::extended(raw)
    } else {
        CanId::standard(raw)
    }
    .map_err(|e| format!("id `{id_text}`: {e}"))?;
    let frame = if let Some(dlc) = data_text.strip_prefix('R') {
        let dlc = if dlc.is_empty() {
            0
        } else {
            dlc.parse::<u8>()
                .map_err(|_| format!("remote frame length `{dlc}` is not a number"))?
        };
        CanFrame::remote(id, dlc).map_err(|e| e.to_string())?
    } else {
        if data_text.len() % 2 != 0 {
            return Err(format!(
                "data `{data_text}` has an odd number of hex digits"
            ));
        }
        let data: Result<Vec<u8>, String> = (0..data_text.len())
            .step_by(2)
            .map(|i| {
                let pair = data_text.get(i..i + 2).unwrap_or("");
                u8::from_str_radix(pair, 16).map_err(|_| format!("data `{data_text}` is not hex"))
            })
            .collect();
        CanFrame::new(id, &data?).map_err(|e| e.to_string())?
    };
    Ok(CandumpLine {
        t_s,
        interface: interface.to_owned(),
        frame,
    })
}

#[cfg(test)]
mod can_tests {
    use super::*;
    use crate::link::can::{CanBus, CanFrame, CanId};

    struct Loop(Vec<CanFrame>);
    impl CanBus for Loop {
        type Error = std::io::Error;
        fn send(&mut self, f: &CanFrame) -> Result<(), std::io::Error> {
            self.0.push(*f);
            Ok(())
        }
        fn receive(&mut self, _t: std::time::Duration) -> Result<Option<CanFrame>, std::io::Error> {
            Ok(self.0.pop())
        }
    }

    #[test]
    fn frames_are_logged_in_candump_format_and_parse_back() {
        let dir = std::env::temp_dir().join(format!("rig-can-capture-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(CAN_FILE);
        let mut bus = CapturingBus::new(Loop(Vec::new()), "can0", Capture::create(&path).ok());
        let a = CanFrame::new(CanId::standard(0x123).unwrap(), &[0xde, 0xad, 0xbe, 0xef]).unwrap();
        let b = CanFrame::new(CanId::extended(0x1abc_def0).unwrap(), &[]).unwrap();
        let r = CanFrame::remote(CanId::standard(0x701).unwrap(), 0).unwrap();
        bus.send(&a).unwrap();
        bus.send(&b).unwrap();
        bus.send(&r).unwrap();
        let got = bus.receive(std::time::Duration::ZERO).unwrap();
        assert_eq!(got, Some(r));
        drop(bus);
        let text = std::fs::read_to_string(&path).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 4, "{text}");
        assert!(lines[0].ends_with(") can0 123#DEADBEEF"), "{text}");
        assert!(lines[1].ends_with(") can0 1ABCDEF0#"), "{text}");
        assert!(lines[2].ends_with(") can0 701#R"), "{text}");
        let parsed: Vec<CanFrame> = lines
            .iter()
            .map(|l| parse_candump(l).unwrap().frame)
            .collect();
        assert_eq!(parsed, vec![a, b, r, r]);
        let p = parse_candump("(1700000000.123456) can0 123#DEADBEEF").unwrap();
        assert_eq!(p.t_s, 1_700_000_000.123456);
        assert_eq!(p.interface, "can0");
        for bad in [
            "",
            "(x) can0 1#00",
            "(1.0) can0 123",
            "(1.0) can0 XYZ#00",
            "(1.0) can0 1#0",
            "(1.0) can0 1#001122334455667788",
        ] {
            assert!(parse_candump(bad).is_err(), "{bad}");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}

/// The CANopen meaning of a standard COB-ID in the predefined connection set (CiA 301):
/// (function, node id). Extended ids have none (`"extended"`, None).
pub fn canopen_function(id: crate::link::can::CanId) -> (&'static str, Option<u8>) {
    if id.is_extended() {
        return ("extended", None);
    }
    let raw = id.raw();
    let node = (raw & 0x7F) as u8;
    let function = match (raw & 0x780, node) {
        (0x000, 0) => return ("nmt", None),
        (0x080, 0) => return ("sync", None),
        (0x080, _) => "emcy",
        (0x100, 0) => return ("time", None),
        (0x180, _) => "tpdo1",
        (0x200, _) => "rpdo1",
        (0x280, _) => "tpdo2",
        (0x300, _) => "rpdo2",
        (0x380, _) => "tpdo3",
        (0x400, _) => "rpdo3",
        (0x480, _) => "tpdo4",
        (0x500, _) => "rpdo4",
        (0x580, _) => "sdo-tx",
        (0x600, _) => "sdo-rx",
        (0x700, _) => "heartbeat",
        _ => return ("other", None),
    };
    (function, Some(node))
}
