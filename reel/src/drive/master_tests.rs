//! Master tests against a small simulated CiA 402 drive written independently of the master: an
//! object dictionary, an SDO server, NMT, PDOs mapped from its own 0x1600/0x1A00 entries, and the
//! CiA 402 transitions on controlword writes.

use std::collections::HashMap;

use super::*;
use crate::drive::cia402::controlword as cw;

struct SimDrive {
    id: u8,
    od: HashMap<(u16, u8), u32>,
    nmt: NmtState,
    state: Cia402State,
    prev_cw: u16,
    states_seen: Vec<Cia402State>,
    heartbeats: bool,
    next_hb_s: f64,
}

impl SimDrive {
    fn new(id: u8, supported: u32) -> Self {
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

    fn statusword(&self) -> u16 {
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

    fn mapping(&self, map_index: u16) -> Vec<PdoEntry> {
        let n = self.od[&(map_index, 0)];
        (1..=n as u8)
            .map(|s| PdoEntry::from_record(self.od[&(map_index, s)]))
            .collect()
    }

    fn handle(&mut self, f: &CanFrame, out: &mut Vec<CanFrame>) {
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
                let cob = self.od[&(0x1400, 1)];
                assert_eq!(cob & 0x8000_0000, 0, "RPDO used while disabled");
                let entries = self.mapping(0x1600);
                let mut at = 0;
                for e in entries {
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
                    let cob = self.od[&(0x1800 + n, 1)];
                    if cob & 0x8000_0000 != 0 {
                        continue;
                    }
                    let mut d = Vec::new();
                    for e in self.mapping(map) {
                        let v = if e.index == 0x6041 {
                            u32::from(self.statusword())
                        } else {
                            self.od[&(e.index, e.subindex)]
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

    fn tick(&mut self, now_s: f64, out: &mut Vec<CanFrame>) {
        let period = f64::from(self.od[&(0x1017, 0)] as u16) / 1000.0;
        if self.heartbeats && period > 0.0 && now_s >= self.next_hb_s {
            out.push(codec::heartbeat_frame(self.id, self.nmt));
            self.next_hb_s = now_s + period;
        }
    }
}

fn config(role: DriveRole) -> MasterConfig {
    MasterConfig {
        nodes: vec![NodeConfig {
            node_id: 5,
            role,
            scaling: DriveScaling::smartmotor_spool(),
            producer_heartbeat_ms: 50,
            heartbeat_timeout_s: 0.2,
        }],
        sdo_timeout_s: 0.05,
        sync_period_s: 0.01,
        malformed_limit: 3,
    }
}

/// Runs master and drive in lock step with 1 ms ticks for `duration_s`, collecting events.
fn run(
    master: &mut Master,
    drive: &mut SimDrive,
    t0: f64,
    duration_s: f64,
    events: &mut Vec<MasterEvent>,
) -> f64 {
    let mut t = t0;
    let mut to_drive = Vec::new();
    while t < t0 + duration_s {
        master.poll(t, &mut to_drive);
        let mut to_master = Vec::new();
        for f in to_drive.drain(..) {
            drive.handle(&f, &mut to_master);
        }
        drive.tick(t, &mut to_master);
        for f in &to_master {
            master.handle_frame(t, f);
        }
        events.extend(master.drain_events());
        t += 0.001;
    }
    t
}

#[test]
fn starts_maps_pdos_and_enables_a_velocity_spool() {
    let mut m = Master::new(config(DriveRole::SpoolVelocity)).unwrap();
    let mut d = SimDrive::new(5, 0b1101);
    let mut out = Vec::new();
    m.start(0.0, &mut out);
    for f in &out {
        d.handle(f, &mut Vec::new());
    }
    let mut ev = Vec::new();
    let t = run(&mut m, &mut d, 0.0, 0.5, &mut ev);
    assert!(ev.contains(&MasterEvent::Started { node: 5 }), "{ev:?}");
    assert_eq!(d.od[&(0x6060, 0)], 3);
    assert_eq!(d.od[&(0x1017, 0)], 50);
    assert_eq!(d.od[&(0x1600, 2)], 0x60FF_0020);
    assert_eq!(d.nmt, NmtState::Operational);
    assert_eq!(m.phase(5), Some(NodePhase::Running));
    assert_eq!(m.state(5), Some(Cia402State::SwitchOnDisabled));
    assert_eq!(m.feedback(5).unwrap().position_counts, 1234);
    assert_eq!(m.feedback(5).unwrap().velocity_units, -50);

    assert!(m.set_power_target(5, PowerTarget::Enabled));
    assert!(m.set_setpoint(5, std::f64::consts::TAU));
    run(&mut m, &mut d, t, 0.2, &mut ev);
    assert_eq!(
        d.states_seen,
        vec![
            Cia402State::SwitchOnDisabled,
            Cia402State::ReadyToSwitchOn,
            Cia402State::SwitchedOn,
            Cia402State::OperationEnabled
        ]
    );
    assert_eq!(m.state(5), Some(Cia402State::OperationEnabled));
    assert_eq!(d.od[&(0x60FF, 0)], 65536, "1 rev/s in SmartMotor units");
    assert!(
        !ev.iter()
            .any(|e| matches!(e, MasterEvent::DriveLost { .. }))
    );
    assert_eq!(m.stats().malformed, 0);
}

#[test]
fn refuses_a_mode_the_drive_does_not_support() {
    let mut m = Master::new(config(DriveRole::SpoolTorque)).unwrap();
    let mut d = SimDrive::new(5, 0b0101);
    let mut ev = Vec::new();
    m.start(0.0, &mut Vec::new());
    run(&mut m, &mut d, 0.0, 0.1, &mut ev);
    assert!(ev.iter().any(|e| matches!(
        e,
        MasterEvent::StartupFailed {
            node: 5,
            error: StartupError::ModeNotSupported { .. }
        }
    )));
    assert_eq!(m.phase(5), Some(NodePhase::Failed));
    assert_eq!(d.od[&(0x6060, 0)], 0, "mode never written");
    assert_eq!(d.nmt, NmtState::PreOperational);
}

#[test]
fn heartbeat_loss_raises_drive_lost_once() {
    let mut m = Master::new(config(DriveRole::Slider)).unwrap();
    let mut d = SimDrive::new(5, 0x80);
    let mut ev = Vec::new();
    m.start(0.0, &mut Vec::new());
    m.set_power_target(5, PowerTarget::Enabled);
    m.set_setpoint(5, 0.3);
    let t = run(&mut m, &mut d, 0.0, 0.5, &mut ev);
    assert!(!m.is_lost(5));
    let counts = DriveScaling::smartmotor_spool().position_to_counts(0.3) as u32;
    assert_eq!(d.od[&(0x607A, 0)], counts);
    d.heartbeats = false;
    run(&mut m, &mut d, t, 0.5, &mut ev);
    let lost: Vec<_> = ev
        .iter()
        .filter(|e| matches!(e, MasterEvent::DriveLost { node: 5, .. }))
        .collect();
    assert_eq!(lost.len(), 1, "{ev:?}");
    assert!(m.is_lost(5));
    // The lost drive is told to hold, and new set-points are refused.
    m.set_setpoint(5, 0.7);
    run(&mut m, &mut d, t + 0.5, 0.05, &mut ev);
    assert_eq!(d.od[&(0x607A, 0)], 1234);
}

#[test]
fn fault_is_reset_and_slider_holds_position() {
    let mut m = Master::new(config(DriveRole::Slider)).unwrap();
    let mut d = SimDrive::new(5, 0x80);
    let mut ev = Vec::new();
    m.start(0.0, &mut Vec::new());
    let t = run(&mut m, &mut d, 0.0, 0.4, &mut ev);
    d.state = Cia402State::Fault;
    m.set_power_target(5, PowerTarget::Enabled);
    m.hold_all();
    let t = run(&mut m, &mut d, t, 0.2, &mut ev);
    assert_eq!(d.state, Cia402State::OperationEnabled);
    assert_eq!(d.od[&(0x607A, 0)], 1234, "held at the reported position");
    assert!(ev.contains(&MasterEvent::StateChanged {
        node: 5,
        from: Some(Cia402State::Fault),
        to: Cia402State::SwitchOnDisabled
    }));
    m.set_setpoint(5, 0.5);
    run(&mut m, &mut d, t, 0.05, &mut ev);
    let counts = DriveScaling::smartmotor_spool().position_to_counts(0.5) as u32;
    assert_eq!(d.od[&(0x607A, 0)], counts);
    let _ = cw::FAULT_RESET;
}

#[test]
fn user_sdo_abort_and_timeout() {
    let mut m = Master::new(config(DriveRole::SpoolVelocity)).unwrap();
    let mut d = SimDrive::new(5, 0b101);
    let mut ev = Vec::new();
    m.start(0.0, &mut Vec::new());
    let t = run(&mut m, &mut d, 0.0, 0.3, &mut ev);
    let missing = m.sdo_read(5, 0x2345, 0).unwrap();
    let read = m.sdo_read(5, 0x1000, 0).unwrap();
    let write = m.sdo_write(5, 0x6071, 0, &[0x10, 0x00]).unwrap();
    assert!(m.sdo_read(9, 0x1000, 0).is_none());
    let t = run(&mut m, &mut d, t, 0.05, &mut ev);
    let result = |id| {
        ev.iter().find_map(|e| match e {
            MasterEvent::SdoDone { id: i, result, .. } if *i == id => Some(*result),
            _ => None,
        })
    };
    assert_eq!(
        result(missing),
        Some(Err(SdoError::Aborted(codec::ABORT_NO_OBJECT)))
    );
    assert_eq!(result(read).unwrap().unwrap().as_u32(), 0x0002_0192);
    assert_eq!(result(write).unwrap().unwrap().len, 0);
    assert_eq!(d.od[&(0x6071, 0)], 0x10);
    // A node that never answers: timeout after sdo_timeout_s.
    let mut m2 = Master::new(config(DriveRole::SpoolVelocity)).unwrap();
    let id = m2.sdo_read(5, 0x1000, 0).unwrap();
    let mut out = Vec::new();
    m2.poll(t, &mut out);
    m2.poll(t + 0.06, &mut out);
    let ev2 = m2.drain_events();
    assert!(ev2.contains(&MasterEvent::SdoDone {
        id,
        node: 5,
        index: 0x1000,
        subindex: 0,
        result: Err(SdoError::Timeout)
    }));
    assert_eq!(out.last().unwrap().data()[0], 0x80, "abort sent on timeout");
}

#[test]
fn bad_frames_are_counted_not_fatal() {
    let mut m = Master::new(config(DriveRole::SpoolVelocity)).unwrap();
    m.handle_frame(0.0, &CanFrame::standard(0x705, &[0x33]));
    m.handle_frame(0.0, &CanFrame::standard(0x585, &[0x60, 0, 0]));
    m.handle_frame(0.0, &CanFrame::standard(0x185, &[1]));
    m.handle_frame(0.0, &CanFrame::standard(0x123, &[1]));
    m.handle_frame(0.0, &CanFrame::standard(0x706, &[0x05]));
    let s = m.stats();
    assert_eq!(s.frames_in, 5);
    assert_eq!(s.malformed, 2, "bad heartbeat, short SDO answer");
    assert_eq!(
        s.ignored, 3,
        "TPDO before start-up, unknown COB-ID, unknown node"
    );
    m.handle_frame(0.0, &CanFrame::standard(0x705, &[0x44]));
    assert!(!m.is_lost(5), "3 bad frames are within the limit");
    m.handle_frame(0.0, &CanFrame::standard(0x705, &[0x44]));
    assert!(m.is_lost(5));
    let ev = m.drain_events();
    assert_eq!(
        ev,
        vec![MasterEvent::DriveGarbage {
            node: 5,
            malformed: 4
        }]
    );
}

#[test]
fn config_is_validated() {
    let mut c = config(DriveRole::Slider);
    c.nodes[0].node_id = 0;
    assert_eq!(
        Master::new(c.clone()).unwrap_err(),
        MasterConfigError::BadNodeId(0)
    );
    c.nodes[0].node_id = 5;
    c.nodes.push(c.nodes[0].clone());
    assert_eq!(
        Master::new(c.clone()).unwrap_err(),
        MasterConfigError::DuplicateNode(5)
    );
    c.nodes.pop();
    c.sdo_timeout_s = f64::NAN;
    assert!(Master::new(c).is_err());
}
