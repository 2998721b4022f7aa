//! [`CanopenDriver`]: runs the sans-I/O [`Master`] over a [`CanBus`] on a monotonic clock, plus
//! blocking helpers for diagnostics ([`sdo_read_blocking`], [`scan`]).

use std::time::{Duration, Instant};

use canopen::codec::{self, CobKind, NmtState, SdoMessage};
use canopen::master::{SdoError, SdoProgress, SdoTransfer, SdoValue};
use canopen::objects::DEVICE_TYPE;
use canopen::{Master, MasterEvent, NodeId};

use super::{CanBus, CanFrame};

/// The master bound to a bus and a clock.
#[derive(Debug)]
pub struct CanopenDriver<B: CanBus> {
    bus: B,
    master: Master,
    epoch: Instant,
    out: Vec<CanFrame>,
}

impl<B: CanBus> CanopenDriver<B> {
    /// Binds `master` to `bus`; time 0 is now.
    pub fn new(bus: B, master: Master) -> Self {
        CanopenDriver {
            bus,
            master,
            epoch: Instant::now(),
            out: Vec::new(),
        }
    }

    /// Seconds since the driver was created.
    pub fn now_s(&self) -> f64 {
        self.epoch.elapsed().as_secs_f64()
    }

    /// The master (setpoints, power targets, SDO requests, feedback).
    pub fn master(&mut self) -> &mut Master {
        &mut self.master
    }

    /// The bus.
    pub fn bus(&mut self) -> &mut B {
        &mut self.bus
    }

    fn flush(&mut self) -> Result<(), B::Error> {
        for f in self.out.drain(..) {
            self.bus.send(&f)?;
        }
        Ok(())
    }

    /// Starts every node (see [`Master::start`]).
    pub fn start(&mut self) -> Result<(), B::Error> {
        let now = self.now_s();
        self.master.start(now, &mut self.out);
        self.flush()
    }

    /// Feeds every frame already received, without waiting (at most `max` frames, so that a
    /// flooding bus cannot hold the caller). Returns how many were handled.
    pub fn receive_pending(&mut self, max: usize) -> Result<usize, B::Error> {
        let mut handled = 0;
        while handled < max {
            let Some(f) = self.bus.receive(Duration::ZERO)? else {
                break;
            };
            let now = self.now_s();
            self.master.handle_frame(now, &f);
            handled += 1;
        }
        Ok(handled)
    }

    /// Polls the master once now and sends what it asks, in order; `on_sent` sees every frame
    /// after it was written. Returns how many were sent. Allocation-free once warmed up.
    pub fn poll_and_send(&mut self, mut on_sent: impl FnMut(&CanFrame)) -> Result<usize, B::Error> {
        let now = self.now_s();
        self.master.poll(now, &mut self.out);
        let sent = self.out.len();
        for f in self.out.drain(..) {
            self.bus.send(&f)?;
            on_sent(&f);
        }
        Ok(sent)
    }

    /// Runs for `duration`: polls the master every millisecond at most, sends what it asks,
    /// feeds what arrives. Returns the events raised.
    pub fn run_for(&mut self, duration: Duration) -> Result<Vec<MasterEvent>, B::Error> {
        let end = Instant::now() + duration;
        let mut events = Vec::new();
        loop {
            let now = self.now_s();
            self.master.poll(now, &mut self.out);
            self.flush()?;
            events.extend(self.master.drain_events());
            let left = end.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Ok(events);
            }
            if let Some(f) = self.bus.receive(left.min(Duration::from_millis(1)))? {
                let now = self.now_s();
                self.master.handle_frame(now, &f);
            }
        }
    }

    /// Runs until `done` says so for an event, or `timeout`. Returns all events and whether
    /// `done` fired.
    pub fn run_until(
        &mut self,
        timeout: Duration,
        mut done: impl FnMut(&MasterEvent) -> bool,
    ) -> Result<(Vec<MasterEvent>, bool), B::Error> {
        let end = Instant::now() + timeout;
        let mut all = Vec::new();
        while Instant::now() < end {
            let ev = self.run_for(Duration::from_millis(2))?;
            let hit = ev.iter().any(&mut done);
            all.extend(ev);
            if hit {
                return Ok((all, true));
            }
        }
        Ok((all, false))
    }
}

/// One SDO read without a master (expedited or segmented, values up to
/// [`canopen::master::SDO_MAX_VALUE_LEN`] bytes): request, follow the transfer to its end
/// or until the node stays silent for `timeout` (then abort 0x05040000 is sent). The timeout
/// runs per answer. Frames of other nodes and services are skipped.
pub fn sdo_read_blocking<B: CanBus>(
    bus: &mut B,
    node: NodeId,
    index: u16,
    subindex: u8,
    timeout: Duration,
) -> Result<Result<SdoValue, SdoError>, B::Error> {
    sdo_transfer_blocking(bus, SdoTransfer::read(node, index, subindex), timeout)
}

/// One SDO write without a master: expedited for 1..=4 bytes, segmented above (see
/// [`sdo_read_blocking`]). A value that is empty or too long is refused as an
/// `SdoError::ClientAbort(0x05040005)` without touching the bus.
pub fn sdo_write_blocking<B: CanBus>(
    bus: &mut B,
    node: NodeId,
    index: u16,
    subindex: u8,
    value: &[u8],
    timeout: Duration,
) -> Result<Result<SdoValue, SdoError>, B::Error> {
    let Some(transfer) = SdoTransfer::write(node, index, subindex, value) else {
        return Ok(Err(SdoError::ClientAbort(codec::ABORT_OUT_OF_MEMORY)));
    };
    sdo_transfer_blocking(bus, transfer, timeout)
}

fn sdo_transfer_blocking<B: CanBus>(
    bus: &mut B,
    mut transfer: SdoTransfer,
    timeout: Duration,
) -> Result<Result<SdoValue, SdoError>, B::Error> {
    let node = transfer.node();
    bus.send(&transfer.initiate_frame())?;
    let mut out = Vec::new();
    let mut end = Instant::now() + timeout;
    loop {
        let left = end.saturating_duration_since(Instant::now());
        if left.is_zero() {
            bus.send(&transfer.timeout_frame())?;
            return Ok(Err(SdoError::Timeout));
        }
        let Some(f) = bus.receive(left)? else {
            continue;
        };
        if codec::classify(&f) != CobKind::SdoResponse(node.get()) {
            continue;
        }
        let progress = transfer.on_frame(&f, &mut out);
        for f in out.drain(..) {
            bus.send(&f)?;
        }
        match progress {
            SdoProgress::Done(result) => return Ok(result),
            SdoProgress::Continue => end = Instant::now() + timeout,
            SdoProgress::Unrelated | SdoProgress::Malformed => {}
        }
    }
}

/// A node found by [`scan`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FoundNode {
    /// Node id.
    pub node: NodeId,
    /// 0x1000 device type, when the node answered the SDO.
    pub device_type: Option<Result<u32, SdoError>>,
    /// The NMT state of its last heartbeat, when one was heard.
    pub heartbeat: Option<NmtState>,
}

enum ScanAnswer {
    DeviceType(Result<u32, SdoError>),
    Heartbeat(NmtState),
}

fn scan_answer(f: &CanFrame) -> Option<(NodeId, ScanAnswer)> {
    let answer = match codec::classify(f) {
        CobKind::SdoResponse(n) => match SdoMessage::decode_response(f).ok()? {
            SdoMessage::UploadResponse {
                index: DEVICE_TYPE,
                value,
                ..
            } => (n, ScanAnswer::DeviceType(Ok(u32::from_le_bytes(value)))),
            SdoMessage::Abort {
                index: DEVICE_TYPE,
                code,
                ..
            } => (n, ScanAnswer::DeviceType(Err(SdoError::Aborted(code)))),
            _ => return None,
        },
        CobKind::Heartbeat(n) => (n, ScanAnswer::Heartbeat(codec::decode_heartbeat(f).ok()?)),
        _ => return None,
    };
    Some((NodeId::new(answer.0).ok()?, answer.1))
}

/// The pause between two scan requests.
pub const SCAN_PACING: Duration = Duration::from_micros(300);

/// NMT-less discovery: an SDO read of 0x1000 to every id 1..=127 (paced by [`SCAN_PACING`]),
/// then listening for `listen` to answers and heartbeats. Ids appear in order.
pub fn scan<B: CanBus>(bus: &mut B, listen: Duration) -> Result<Vec<FoundNode>, B::Error> {
    for node in NodeId::all() {
        let request = SdoMessage::UploadRequest {
            index: DEVICE_TYPE,
            subindex: 0,
        };
        bus.send(&request.request_frame(node))?;
        // Pace the requests (~0.3 ms each, the bus time of two frames at 500 kbit/s) so that an
        // adapter's transmit queue does not overflow; answers wait in the receive buffer.
        std::thread::sleep(SCAN_PACING);
    }
    let mut found: Vec<FoundNode> = Vec::new();
    let end = Instant::now() + listen;
    loop {
        let left = end.saturating_duration_since(Instant::now());
        if left.is_zero() {
            break;
        }
        let Some(f) = bus.receive(left)? else {
            continue;
        };
        let Some((node, seen)) = scan_answer(&f) else {
            continue;
        };
        let entry = match found.iter_mut().position(|e| e.node == node) {
            Some(i) => &mut found[i],
            None => {
                found.push(FoundNode {
                    node,
                    device_type: None,
                    heartbeat: None,
                });
                found.last_mut().unwrap()
            }
        };
        match seen {
            ScanAnswer::DeviceType(r) => entry.device_type = Some(r),
            ScanAnswer::Heartbeat(s) => entry.heartbeat = Some(s),
        }
    }
    found.sort_by_key(|e| e.node);
    Ok(found)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::can::MemoryBus;
    use canopen::codec::heartbeat_frame;

    const N3: NodeId = NodeId::new_const(3);
    const N4: NodeId = NodeId::new_const(4);
    const N9: NodeId = NodeId::new_const(9);

    #[test]
    fn scan_and_sdo_read_over_memory_bus() {
        let (mut master_end, mut drive_end) = MemoryBus::pair();
        let drive = std::thread::spawn(move || {
            drive_end
                .send(&heartbeat_frame(N9, NmtState::PreOperational))
                .unwrap();
            while let Ok(Some(f)) = drive_end.receive(Duration::from_millis(300)) {
                if codec::classify(&f) == CobKind::SdoRequest(3) {
                    let Ok(SdoMessage::UploadRequest { index, subindex }) =
                        SdoMessage::decode_request(&f)
                    else {
                        continue;
                    };
                    let reply = if index == 0x1000 {
                        SdoMessage::UploadResponse {
                            index,
                            subindex,
                            value: 0x0002_0192u32.to_le_bytes(),
                            len: 4,
                        }
                    } else {
                        SdoMessage::Abort {
                            index,
                            subindex,
                            code: codec::ABORT_NO_OBJECT,
                        }
                    };
                    drive_end.send(&reply.response_frame(N3)).unwrap();
                }
            }
        });
        let found = scan(&mut master_end, Duration::from_millis(100)).unwrap();
        assert_eq!(
            found,
            vec![
                FoundNode {
                    node: N3,
                    device_type: Some(Ok(0x0002_0192)),
                    heartbeat: None
                },
                FoundNode {
                    node: N9,
                    device_type: None,
                    heartbeat: Some(NmtState::PreOperational)
                },
            ]
        );
        let r =
            sdo_read_blocking(&mut master_end, N3, 0x2000, 0, Duration::from_millis(100)).unwrap();
        assert_eq!(r, Err(SdoError::Aborted(codec::ABORT_NO_OBJECT)));
        let r =
            sdo_read_blocking(&mut master_end, N4, 0x1000, 0, Duration::from_millis(30)).unwrap();
        assert_eq!(r, Err(SdoError::Timeout));
        drop(master_end);
        drive.join().unwrap();
    }
}
