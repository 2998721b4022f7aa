//! A simulated CiA 402 drive, pure and frame-driven like the master: an object dictionary with
//! the objects the master uses, an expedited SDO server (abort 0x06020000 for unknown objects),
//! NMT, RPDO reception and TPDO-on-SYNC from its own mapping objects (0x1400/0x1600,
//! 0x1800/0x1A00), heartbeats at its 0x1017 period, and the CiA 402 transitions on controlword
//! writes. Written from CiA 301/402 independently of [`super::master`]; used by the master's
//! tests and by `rig plant`, which serves four of them on an SLCAN pseudo-terminal. Bad frames are
//! ignored.
//!
//! For a simulated plant behind the drive: [`SimDrive::set_feedback`] writes the actual values
//! (0x6064 position, 0x606C velocity, 0x6077 torque, 0x6078 current, in drive units) before the
//! frames of a tick are handled, so a SYNC answers with the plant's present state;
//! [`SimDrive::set_fault`] puts the drive in Fault while the plant's drive is faulted; and
//! [`SimDrive::targets`] reads what the master commanded (mode, 0x60FF, 0x6071, 0x607A) and
//! whether the drive may act on it ([`SimDrive::is_enabled`]: NMT operational and operation
//! enabled). Objects the master reads for diagnostics are present too: 0x6061 (mode display,
//! follows 0x6060), 0x603F (error code: 0x5441 "drive fault" while faulted), 0x1001 (error
//! register). Steady-state operation (RPDO, SYNC → TPDOs, heartbeats) does not allocate: an RPDO
//! writes only objects that exist, and PDO mappings are read into fixed arrays.

use std::collections::HashMap;

use crate::cia402::Cia402State;
use crate::codec::{self, CobKind, NmtState, PdoEntry, SdoMessage};
use crate::frame::CanFrame;
use crate::node::NodeId;
use crate::objects::{
    CONTROLWORD, CURRENT_ACTUAL, DEVICE_TYPE, ERROR_CODE, ERROR_REGISTER, MODES_OF_OPERATION,
    MODES_OF_OPERATION_DISPLAY, POSITION_ACTUAL, PRODUCER_HEARTBEAT_TIME, RPDO_COMMUNICATION,
    RPDO_MAPPING, STATUSWORD, SUPPORTED_DRIVE_MODES, TARGET_POSITION, TARGET_TORQUE,
    TARGET_VELOCITY, TORQUE_ACTUAL, TPDO_COMMUNICATION, TPDO_MAPPING, VELOCITY_ACTUAL,
};

/// The actual values a plant writes into the drive (drive units, see
/// [`super::scaling::DriveScaling`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SimFeedback {
    /// 0x6064 position actual value (counts).
    pub position_counts: i32,
    /// 0x606C velocity actual value (drive velocity units).
    pub velocity_units: i32,
    /// 0x6077 torque actual value (per mille of rated torque).
    pub torque_per_mille: i16,
    /// 0x6078 current actual value (per mille of rated current).
    pub current_per_mille: i16,
}

/// What the master has commanded, as the drive holds it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SimTargets {
    /// 0x6060 modes of operation (3 profile velocity, 4 profile torque, 8 cyclic sync position).
    pub mode: i8,
    /// 0x60FF target velocity (drive velocity units).
    pub velocity_units: i32,
    /// 0x6071 target torque (per mille of rated torque).
    pub torque_per_mille: i16,
    /// 0x607A target position (counts).
    pub position_counts: i32,
}

/// 0x603F error code while the plant's drive is faulted (CiA 402: 0x5441 "drive fault").
pub const ERROR_CODE_DRIVE_FAULT: u16 = 0x5441;

/// A simulated CiA 402 drive (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct SimDrive {
    /// Node id.
    pub id: NodeId,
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
    pub fn new(id: NodeId, supported: u32) -> Self {
        let mut od = HashMap::new();
        od.insert((DEVICE_TYPE, 0), 0x0002_0192);
        od.insert((SUPPORTED_DRIVE_MODES, 0), supported);
        for k in [
            (CONTROLWORD, 0),
            (MODES_OF_OPERATION, 0),
            (TARGET_VELOCITY, 0),
            (TARGET_TORQUE, 0),
            (TARGET_POSITION, 0),
            (PRODUCER_HEARTBEAT_TIME, 0),
            (MODES_OF_OPERATION_DISPLAY, 0),
            (ERROR_CODE, 0),
            (ERROR_REGISTER, 0),
        ] {
            od.insert(k, 0);
        }
        od.insert((POSITION_ACTUAL, 0), 1234);
        od.insert((VELOCITY_ACTUAL, 0), (-50i32) as u32);
        od.insert((TORQUE_ACTUAL, 0), 10);
        od.insert((CURRENT_ACTUAL, 0), 20);
        for base in [
            RPDO_COMMUNICATION,
            RPDO_MAPPING,
            TPDO_COMMUNICATION,
            TPDO_MAPPING,
        ] {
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

    /// Writes the actual values (0x6064, 0x606C, 0x6077, 0x6078) a SYNC will report.
    pub fn set_feedback(&mut self, f: &SimFeedback) {
        self.put(POSITION_ACTUAL, f.position_counts as u32);
        self.put(VELOCITY_ACTUAL, f.velocity_units as u32);
        self.put(TORQUE_ACTUAL, u32::from(f.torque_per_mille as u16));
        self.put(CURRENT_ACTUAL, u32::from(f.current_per_mille as u16));
    }

    /// While `faulted`, the drive is in Fault (entered at once; 0x603F = drive fault, 0x1001
    /// bit 0). A fault reset (controlword bit 7 rising) leaves Fault only once the plant's fault
    /// has cleared; until then the drive falls back into Fault at the next call.
    pub fn set_fault(&mut self, faulted: bool) {
        if faulted {
            self.put(ERROR_CODE, u32::from(ERROR_CODE_DRIVE_FAULT));
            self.put(ERROR_REGISTER, 1);
            self.enter(Cia402State::Fault);
        } else if self.state != Cia402State::Fault {
            self.put(ERROR_CODE, 0);
            self.put(ERROR_REGISTER, 0);
        }
    }

    /// The commanded mode and set-points.
    pub fn targets(&self) -> SimTargets {
        SimTargets {
            mode: self.get(MODES_OF_OPERATION, 0) as u8 as i8,
            velocity_units: self.get(TARGET_VELOCITY, 0) as i32,
            torque_per_mille: self.get(TARGET_TORQUE, 0) as u16 as i16,
            position_counts: self.get(TARGET_POSITION, 0) as i32,
        }
    }

    /// Whether the drive acts on its set-points: NMT operational and operation enabled.
    pub fn is_enabled(&self) -> bool {
        self.nmt == NmtState::Operational && self.state == Cia402State::OperationEnabled
    }

    /// Writes an existing sub-index-0 object (no new entries: the dictionary never grows).
    fn put(&mut self, index: u16, value: u32) {
        if let Some(slot) = self.od.get_mut(&(index, 0)) {
            *slot = value;
        }
    }

    fn enter(&mut self, next: Cia402State) {
        if next != self.state {
            self.state = next;
            self.states_seen.push(next);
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
        self.enter(next);
    }

    fn get(&self, index: u16, subindex: u8) -> u32 {
        self.od.get(&(index, subindex)).copied().unwrap_or(0)
    }

    /// The valid entries of a mapping object, in a fixed array (no allocation), and their count.
    fn mapping(&self, map_index: u16) -> ([PdoEntry; 8], usize) {
        let mut entries = [PdoEntry {
            index: 0,
            subindex: 0,
            bits: 0,
        }; 8];
        let mut count = 0;
        let n = self.get(map_index, 0).min(8) as u8;
        for s in 1..=n {
            let e = PdoEntry::from_record(self.get(map_index, s));
            if matches!(e.bits, 8 | 16 | 32) {
                entries[count] = e;
                count += 1;
            }
        }
        (entries, count)
    }

    /// Handles one frame from the bus; answers go to `out`.
    pub fn handle(&mut self, f: &CanFrame, out: &mut Vec<CanFrame>) {
        match codec::classify(f) {
            CobKind::Nmt
                if f.data().len() == 2 && (f.data()[1] == 0 || f.data()[1] == self.id.get()) =>
            {
                self.nmt = match f.data()[0] {
                    0x01 => NmtState::Operational,
                    0x02 => NmtState::Stopped,
                    _ => NmtState::PreOperational,
                }
            }
            CobKind::SdoRequest(id) if id == self.id.get() => self.on_sdo(f, out),
            CobKind::Rpdo(1, id) if id == self.id.get() && self.nmt == NmtState::Operational => {
                if self.get(RPDO_COMMUNICATION, 1) & 0x8000_0000 != 0 {
                    return;
                }
                let (entries, count) = self.mapping(RPDO_MAPPING);
                let mut at = 0;
                for e in &entries[..count] {
                    if at + e.bytes() > f.data().len() {
                        return;
                    }
                    let mut b = [0u8; 4];
                    b[..e.bytes()].copy_from_slice(&f.data()[at..at + e.bytes()]);
                    at += e.bytes();
                    let v = u32::from_le_bytes(b);
                    // Only existing objects: a mapping to an unknown object writes nothing.
                    match self.od.get_mut(&(e.index, e.subindex)) {
                        Some(slot) => *slot = v,
                        None => continue,
                    }
                    if e.index == CONTROLWORD {
                        self.on_controlword(v as u16);
                    }
                }
            }
            CobKind::Sync if self.nmt == NmtState::Operational => {
                for (n, map) in [(0u16, TPDO_MAPPING), (1, TPDO_MAPPING + 1)] {
                    let cob = self.get(TPDO_COMMUNICATION + n, 1);
                    if cob & 0x8000_0000 != 0 {
                        continue;
                    }
                    let (entries, count) = self.mapping(map);
                    let mut d = [0u8; 8];
                    let mut len = 0;
                    for e in &entries[..count] {
                        let v = if e.index == STATUSWORD {
                            u32::from(self.statusword())
                        } else {
                            self.get(e.index, e.subindex)
                        };
                        if len + e.bytes() > 8 {
                            break;
                        }
                        d[len..len + e.bytes()].copy_from_slice(&v.to_le_bytes()[..e.bytes()]);
                        len += e.bytes();
                    }
                    out.push(CanFrame::standard(cob as u16, &d[..len]));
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
                    if (index, subindex) == (MODES_OF_OPERATION, 0) {
                        let mode = u32::from_le_bytes(value);
                        self.put(MODES_OF_OPERATION_DISPLAY, mode);
                    }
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
        let period = f64::from(self.get(PRODUCER_HEARTBEAT_TIME, 0) as u16) / 1000.0;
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

    /// Configures TPDO1 (statusword, position, torque) and TPDO2 (velocity, current) by SDO, as
    /// the master does, and makes the drive operational.
    fn configured() -> SimDrive {
        let mut d = SimDrive::new(NodeId::new_const(1), 0b1100);
        let mut out = Vec::new();
        let writes = [
            (0x1800, 1, 0x181),
            (0x1A00, 1, 0x6041_0010),
            (0x1A00, 2, 0x6064_0020),
            (0x1A00, 3, 0x6077_0010),
            (0x1A00, 0, 3),
            (0x1801, 1, 0x281),
            (0x1A01, 1, 0x606C_0020),
            (0x1A01, 2, 0x6078_0010),
            (0x1A01, 0, 2),
            (0x6060, 0, 3),
        ];
        for (index, subindex, v) in writes {
            let req = SdoMessage::DownloadRequest {
                index,
                subindex,
                value: u32::to_le_bytes(v),
                len: 4,
            };
            d.handle(&req.request_frame(NodeId::new_const(1)), &mut out);
        }
        d.handle(&CanFrame::standard(0, &[0x01, 1]), &mut out);
        d
    }

    #[test]
    fn feedback_goes_out_on_sync_and_targets_read_back() {
        let mut d = configured();
        assert_eq!(d.get(0x6061, 0), 3, "mode display follows 0x6060");
        d.set_feedback(&SimFeedback {
            position_counts: -70_000,
            velocity_units: 5340,
            torque_per_mille: -500,
            current_per_mille: 250,
        });
        let mut out = Vec::new();
        d.handle(&CanFrame::standard(0x80, &[]), &mut out);
        assert_eq!(out.len(), 2);
        let mut tpdo1 = vec![0x50, 0x02];
        tpdo1.extend_from_slice(&(-70_000i32).to_le_bytes());
        tpdo1.extend_from_slice(&(-500i16).to_le_bytes());
        assert_eq!(out[0], CanFrame::standard(0x181, &tpdo1));
        let mut tpdo2 = 5340i32.to_le_bytes().to_vec();
        tpdo2.extend_from_slice(&250i16.to_le_bytes());
        assert_eq!(out[1], CanFrame::standard(0x281, &tpdo2));
        let t = d.targets();
        assert_eq!(t.mode, 3);
        assert!(!d.is_enabled(), "switch on disabled");
    }

    #[test]
    fn a_plant_fault_holds_the_drive_in_fault_until_it_clears() {
        let mut d = configured();
        let mut out = Vec::new();
        // Map RPDO1 = controlword, and enable.
        for (index, subindex, v) in [(0x1400, 1, 0x201), (0x1600, 1, 0x6040_0010), (0x1600, 0, 1)] {
            let req = SdoMessage::DownloadRequest {
                index,
                subindex,
                value: u32::to_le_bytes(v),
                len: 4,
            };
            d.handle(&req.request_frame(NodeId::new_const(1)), &mut out);
        }
        for cw in [0x06u16, 0x07, 0x0F] {
            d.handle(&CanFrame::standard(0x201, &cw.to_le_bytes()), &mut out);
        }
        assert!(d.is_enabled());
        d.set_fault(true);
        assert_eq!(d.state, Cia402State::Fault);
        assert_eq!(d.statusword() & 0x08, 0x08, "fault bit");
        assert_eq!(d.get(0x603F, 0), u32::from(ERROR_CODE_DRIVE_FAULT));
        assert!(!d.is_enabled());
        // A reset while the plant is still faulted: back into Fault at the next update.
        d.handle(&CanFrame::standard(0x201, &0x80u16.to_le_bytes()), &mut out);
        assert_eq!(d.state, Cia402State::SwitchOnDisabled);
        d.set_fault(true);
        assert_eq!(d.state, Cia402State::Fault);
        // Cleared: the next rising edge resets for good.
        d.set_fault(false);
        d.handle(&CanFrame::standard(0x201, &0x00u16.to_le_bytes()), &mut out);
        d.handle(&CanFrame::standard(0x201, &0x80u16.to_le_bytes()), &mut out);
        d.set_fault(false);
        assert_eq!(d.state, Cia402State::SwitchOnDisabled);
        assert_eq!(d.get(0x603F, 0), 0);
    }

    proptest! {
        #[test]
        fn arbitrary_frames_never_grow_the_dictionary(
            frames in proptest::collection::vec((0u16..0x800, proptest::collection::vec(any::<u8>(), 0..=8)), 0..64)
        ) {
            let mut d = configured();
            let size = d.od.len();
            let mut out = Vec::new();
            for (id, data) in frames {
                d.handle(&CanFrame::standard(id, &data), &mut out);
            }
            prop_assert_eq!(d.od.len(), size);
        }

        #[test]
        fn arbitrary_frames_never_panic(
            frames in proptest::collection::vec((0u16..0x800, proptest::collection::vec(any::<u8>(), 0..=8)), 0..64)
        ) {
            let mut d = SimDrive::new(NodeId::new_const(5), 0xFF);
            d.nmt = NmtState::Operational;
            let mut out = Vec::new();
            for (id, data) in frames {
                d.handle(&CanFrame::standard(id, &data), &mut out);
                d.tick(0.0, &mut out);
            }
        }
    }
}
