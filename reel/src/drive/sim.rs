//! A simulated CiA 402 drive, pure and frame-driven like the master: an object dictionary with
//! the objects the master uses, an expedited SDO server (abort 0x06020000 for unknown objects),
//! NMT, RPDO reception and TPDO-on-SYNC from its own mapping objects (0x1400/0x1600,
//! 0x1800/0x1A00), heartbeats at its 0x1017 period, and the CiA 402 transitions on controlword
//! writes. Written from CiA 301/402 independently of [`super::master`]; used by the master's
//! tests and available to a simulated plant that serves drives on a bus. Bad frames are ignored.

use std::collections::HashMap;

use super::cia402::Cia402State;
use super::codec::{self, CobKind, NmtState, PdoEntry, SdoMessage};
use super::frame::CanFrame;

/// A simulated CiA 402 drive (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct SimDrive {
    /// Node id.
    pub id: u8,
    /// The object dictionary: raw values zero-extended to u32.
    pub od: HashMap<(u16, u8), u32>,
    /// NMT state.
    pub nmt: NmtState,
    /// CiA 402 power state.
    pub state: Cia402State,
    prev_cw: u16,
    /// Every power state entered, in order.
    pub states_seen: Vec<Cia402State>,
    /// Whether the heartbeat producer runs (tests clear it to simulate a lost drive).
    pub heartbeats: bool,
    next_hb_s: f64,
}

impl SimDrive {
    /// A drive with node id `id` whose 0x6502 is `supported`, pre-operational, switch on
    /// disabled, position 1234 counts, velocity −50 units, torque 10 ‰, current 20 ‰.
    pub fn new(id: u8, supported: u32) -> Self {
        let mut od = HashMap::new();
        od.insert((0x1000, 0), 0x0002_0192);
        od.insert((0x6502, 0), supported);
        for k in [
            (0x6040, 0),
            (0x6060, 0),
            (0x60FF, 0),
            (0x6071, 0),
            (0x607A, 0),
            (0x1017, 0),
        ] {
            od.insert(k, 0);
        }
        od.insert((0x6064, 0), 1234);
        od.insert((0x606C, 0), (-50i32) as u32);
        od.insert((0x6077, 0), 10);
        od.insert((0x6078, 0), 20);
        for base in [0x1400u16, 0x1600, 0x1800, 0x1A00] {
            for n in 0..4 {
                for s in 0..=8 {
                    od.insert((base + n, s), 0);
                }
            }
        }
        SimDrive {
            id,
            od,
            nmt: NmtState::PreOperational,
            state: Cia402State::SwitchOnDisabled,
            prev_cw: 0,
            states_seen: vec![Cia402State::SwitchOnDisabled],
            heartbeats: true,
            next_hb_s: 0.0,
        }
    }

    /// The statusword of the current state.
    pub fn statusword(&self) -> u16 {
        match self.state {
            Cia402State::SwitchOnDisabled => 0x0250,
            Cia402State::ReadyToSwitchOn => 0x0231,
            Cia402State::SwitchedOn => 0x0233,
            Cia402State::OperationEnabled => 0x0237,
            Cia402State::Fault => 0x0218,
            _ => 0,
        }
    }

    fn on_controlword(&mut self, c: u16) {
        use Cia402State as S;
        let rising = c & 0x80 != 0 && self.prev_cw & 0x80 == 0;
        let next = match (self.state, c & 0x8F) {
            (S::Fault, _) if rising => S::SwitchOnDisabled,
            (S::Fault, _) => S::Fault,
            (_, x) if x & 0x02 == 0 => S::SwitchOnDisabled,
            (S::SwitchOnDisabled, 0x06) => S::ReadyToSwitchOn,
            (S::ReadyToSwitchOn, 0x07) => S::SwitchedOn,
            (S::SwitchedOn, 0x0F) => S::OperationEnabled,
            (S::OperationEnabled, 0x07) => S::SwitchedOn,
            (s, _) => s,
        };
        self.prev_cw = c;
        if next != self.state {
            self.state = next;
            self.states_seen.push(next);
        }
    }

    fn get(&self, index: u16, subindex: u8) -> u32 {
        self.od.get(&(index, subindex)).copied().unwrap_or(0)
    }

    fn mapping(&self, map_index: u16) -> Vec<PdoEntry> {
        let n = self.get(map_index, 0).min(8) as u8;
        (1..=n)
            .map(|s| PdoEntry::from_record(self.get(map_index, s)))
            .filter(|e| matches!(e.bits, 8 | 16 | 32))
            .collect()
    }

    /// Handles one frame from the bus; answers go to `out`.
    pub fn handle(&mut self, f: &CanFrame, out: &mut Vec<CanFrame>) {
        match codec::classify(f) {
            CobKind::Nmt if f.data().len() == 2 && (f.data()[1] == 0 || f.data()[1] == self.id) => {
                self.nmt = match f.data()[0] {
                    0x01 => NmtState::Operational,
                    0x02 => NmtState::Stopped,
                    _ => NmtState::PreOperational,
                }
            }
            CobKind::SdoRequest(id) if id == self.id => self.on_sdo(f, out),
            CobKind::Rpdo(1, id) if id == self.id && self.nmt == NmtState::Operational => {
                if self.get(0x1400, 1) & 0x8000_0000 != 0 {
                    return;
                }
                let entries = self.mapping(0x1600);
                let mut at = 0;
                for e in entries {
                    if at + e.bytes() > f.data().len() {
                        return;
                    }
                    let mut b = [0u8; 4];
                    b[..e.bytes()].copy_from_slice(&f.data()[at..at + e.bytes()]);
                    at += e.bytes();
                    let v = u32::from_le_bytes(b);
                    self.od.insert((e.index, e.subindex), v);
                    if e.index == 0x6040 {
                        self.on_controlword(v as u16);
                    }
                }
            }
            CobKind::Sync if self.nmt == NmtState::Operational => {
                for (n, map) in [(0u16, 0x1A00u16), (1, 0x1A01)] {
                    let cob = self.get(0x1800 + n, 1);
                    if cob & 0x8000_0000 != 0 {
                        continue;
                    }
                    let mut d = Vec::new();
                    for e in self.mapping(map) {
                        let v = if e.index == 0x6041 {
                            u32::from(self.statusword())
                        } else {
                            self.get(e.index, e.subindex)
                        };
                        d.extend_from_slice(&v.to_le_bytes()[..e.bytes()]);
                    }
                    out.push(CanFrame::standard(cob as u16, &d));
                }
            }
            _ => {}
        }
    }

    fn on_sdo(&mut self, f: &CanFrame, out: &mut Vec<CanFrame>) {
        let reply = match SdoMessage::decode_request(f) {
            Ok(SdoMessage::UploadRequest { index, subindex }) => {
                match self.od.get(&(index, subindex)) {
                    Some(v) => SdoMessage::UploadResponse {
                        index,
                        subindex,
                        value: v.to_le_bytes(),
                        len: 4,
                    },
                    None => SdoMessage::Abort {
                        index,
                        subindex,
                        code: codec::ABORT_NO_OBJECT,
                    },
                }
            }
            Ok(SdoMessage::DownloadRequest {
                index,
                subindex,
                value,
                ..
            }) => {
                if let Some(slot) = self.od.get_mut(&(index, subindex)) {
                    *slot = u32::from_le_bytes(value);
                    SdoMessage::DownloadResponse { index, subindex }
                } else {
                    SdoMessage::Abort {
                        index,
                        subindex,
                        code: codec::ABORT_NO_OBJECT,
                    }
                }
            }
            _ => return,
        };
        out.push(reply.response_frame(self.id));
    }

    /// Advances time: heartbeats at the 0x1017 period.
    pub fn tick(&mut self, now_s: f64, out: &mut Vec<CanFrame>) {
        let period = f64::from(self.get(0x1017, 0) as u16) / 1000.0;
        if self.heartbeats && period > 0.0 && now_s >= self.next_hb_s {
            out.push(codec::heartbeat_frame(self.id, self.nmt));
            self.next_hb_s = now_s + period;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn arbitrary_frames_never_panic(
            frames in proptest::collection::vec((0u16..0x800, proptest::collection::vec(any::<u8>(), 0..=8)), 0..64)
        ) {
            let mut d = SimDrive::new(5, 0xFF);
            d.nmt = NmtState::Operational;
            let mut out = Vec::new();
            for (id, data) in frames {
                d.handle(&CanFrame::standard(id, &data), &mut out);
                d.tick(0.0, &mut out);
            }
        }
    }
}
