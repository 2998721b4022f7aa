//! Master tests against a small simulated CiA 402 drive written independently of the master: an
//! object dictionary, an SDO server, NMT, PDOs mapped from its own 0x1600/0x1A00 entries, and the
//! CiA 402 transitions on controlword writes.

use super::*;
use crate::cia402::controlword as cw;
use crate::setpoint::{Metres, NewtonMetres, RadPerS};
use crate::sim::SimDrive;

const N5: NodeId = NodeId::new_const(5);
const N9: NodeId = NodeId::new_const(9);

fn config(role: DriveRole) -> MasterConfig {
    MasterConfig {
        nodes: vec![NodeConfig {
            node_id: N5,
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
    let mut d = SimDrive::new(N5, 0b1101);
    let mut out = Vec::new();
    m.start(0.0, &mut out);
    for f in &out {
        d.handle(f, &mut Vec::new());
    }
    let mut ev = Vec::new();
    let t = run(&mut m, &mut d, 0.0, 0.5, &mut ev);
    assert!(ev.contains(&MasterEvent::Started { node: N5 }), "{ev:?}");
    assert_eq!(d.od[&(0x6060, 0)], 3);
    assert_eq!(d.od[&(0x1017, 0)], 50);
    assert_eq!(d.od[&(0x1600, 2)], 0x60FF_0020);
    assert_eq!(d.nmt, NmtState::Operational);
    assert_eq!(m.phase(N5), Some(NodePhase::Running));
    assert_eq!(m.state(N5), Some(Cia402State::SwitchOnDisabled));
    assert_eq!(m.feedback(N5).unwrap().position_counts, 1234);
    assert_eq!(m.feedback(N5).unwrap().velocity_units, -50);

    assert!(m.set_power_target(N5, PowerTarget::Enabled));
    assert_eq!(
        m.set_setpoint(N5, Setpoint::Velocity(RadPerS(std::f64::consts::TAU))),
        Ok(())
    );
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
    assert_eq!(m.state(N5), Some(Cia402State::OperationEnabled));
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
    let mut d = SimDrive::new(N5, 0b0101);
    let mut ev = Vec::new();
    m.start(0.0, &mut Vec::new());
    run(&mut m, &mut d, 0.0, 0.1, &mut ev);
    assert!(ev.iter().any(|e| matches!(
        e,
        MasterEvent::StartupFailed {
            node: N5,
            error: StartupError::ModeNotSupported { .. }
        }
    )));
    assert_eq!(m.phase(N5), Some(NodePhase::Failed));
    assert_eq!(d.od[&(0x6060, 0)], 0, "mode never written");
    assert_eq!(d.nmt, NmtState::PreOperational);
}

#[test]
fn a_setpoint_of_the_wrong_kind_is_refused_and_nothing_changes_on_the_wire() {
    let (mut m, mut d, t, mut ev) = running(DriveRole::SpoolVelocity);
    m.set_power_target(N5, PowerTarget::Enabled);
    let tau = std::f64::consts::TAU;
    m.set_setpoint(N5, Setpoint::Velocity(RadPerS(tau)))
        .unwrap();
    let t = run(&mut m, &mut d, t, 0.2, &mut ev);
    assert_eq!(m.state(N5), Some(Cia402State::OperationEnabled));
    assert_eq!(d.od[&(0x60FF, 0)], 65536, "1 rev/s in SmartMotor units");
    // A torque (1 N·m) offered to the velocity-mode spool: refused, not sent as 1 rad/s.
    assert_eq!(
        m.set_setpoint(N5, Setpoint::Torque(NewtonMetres(1.0))),
        Err(SetpointError::WrongKind {
            node: N5,
            role: DriveRole::SpoolVelocity,
            got: SetpointKind::Torque,
        })
    );
    assert!(m.set_setpoint(N5, Setpoint::Position(Metres(0.2))).is_err());
    assert_eq!(
        m.set_setpoint(N9, Setpoint::Velocity(RadPerS(1.0))),
        Err(SetpointError::UnknownNode(N9))
    );
    let mut out = Vec::new();
    m.poll(t + 0.02, &mut out);
    let rpdo = out.iter().find(|f| f.cob_id() == Some(0x205)).unwrap();
    assert_eq!(
        &rpdo.data()[2..6],
        &65536u32.to_le_bytes(),
        "the old setpoint"
    );
    run(&mut m, &mut d, t + 0.02, 0.05, &mut ev);
    assert_eq!(d.od[&(0x60FF, 0)], 65536);
    assert_eq!(
        SetpointError::WrongKind {
            node: N5,
            role: DriveRole::SpoolVelocity,
            got: SetpointKind::Torque,
        }
        .to_string(),
        "node 5 runs as SpoolVelocity and takes a velocity (rad/s), not a torque (N·m)"
    );
}

#[test]
fn heartbeat_loss_raises_drive_lost_once() {
    let mut m = Master::new(config(DriveRole::Slider)).unwrap();
    let mut d = SimDrive::new(N5, 0x80);
    let mut ev = Vec::new();
    m.start(0.0, &mut Vec::new());
    m.set_power_target(N5, PowerTarget::Enabled);
    m.set_setpoint(N5, Setpoint::Position(Metres(0.3))).unwrap();
    let t = run(&mut m, &mut d, 0.0, 0.5, &mut ev);
    assert!(!m.is_lost(N5));
    let counts = DriveScaling::smartmotor_spool().position_to_counts(0.3) as u32;
    assert_eq!(d.od[&(0x607A, 0)], counts);
    d.heartbeats = false;
    run(&mut m, &mut d, t, 0.5, &mut ev);
    let lost: Vec<_> = ev
        .iter()
        .filter(|e| matches!(e, MasterEvent::DriveLost { node: N5, .. }))
        .collect();
    assert_eq!(lost.len(), 1, "{ev:?}");
    assert!(m.is_lost(N5));
    // The lost drive is told to hold, and new set-points are refused.
    m.set_setpoint(N5, Setpoint::Position(Metres(0.7))).unwrap();
    run(&mut m, &mut d, t + 0.5, 0.05, &mut ev);
    assert_eq!(d.od[&(0x607A, 0)], 1234);
}

#[test]
fn fault_is_reset_and_slider_holds_position() {
    let mut m = Master::new(config(DriveRole::Slider)).unwrap();
    let mut d = SimDrive::new(N5, 0x80);
    let mut ev = Vec::new();
    m.start(0.0, &mut Vec::new());
    let t = run(&mut m, &mut d, 0.0, 0.4, &mut ev);
    d.state = Cia402State::Fault;
    m.set_power_target(N5, PowerTarget::Enabled);
    m.hold_all();
    let t = run(&mut m, &mut d, t, 0.2, &mut ev);
    assert_eq!(d.state, Cia402State::OperationEnabled);
    assert_eq!(d.od[&(0x607A, 0)], 1234, "held at the reported position");
    assert!(ev.contains(&MasterEvent::StateChanged {
        node: N5,
        from: Some(Cia402State::Fault),
        to: Cia402State::SwitchOnDisabled
    }));
    m.set_setpoint(N5, Setpoint::Position(Metres(0.5))).unwrap();
    run(&mut m, &mut d, t, 0.05, &mut ev);
    let counts = DriveScaling::smartmotor_spool().position_to_counts(0.5) as u32;
    assert_eq!(d.od[&(0x607A, 0)], counts);
    let _ = cw::FAULT_RESET;
}

#[test]
fn user_sdo_abort_and_timeout() {
    let mut m = Master::new(config(DriveRole::SpoolVelocity)).unwrap();
    let mut d = SimDrive::new(N5, 0b101);
    let mut ev = Vec::new();
    m.start(0.0, &mut Vec::new());
    let t = run(&mut m, &mut d, 0.0, 0.3, &mut ev);
    let missing = m.sdo_read(N5, 0x2345, 0).unwrap();
    let read = m.sdo_read(N5, 0x1000, 0).unwrap();
    let write = m.sdo_write(N5, 0x6071, 0, &[0x10, 0x00]).unwrap();
    assert!(m.sdo_read(N9, 0x1000, 0).is_none());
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
    let id = m2.sdo_read(N5, 0x1000, 0).unwrap();
    let mut out = Vec::new();
    m2.poll(t, &mut out);
    m2.poll(t + 0.06, &mut out);
    let ev2 = m2.drain_events();
    assert!(ev2.contains(&MasterEvent::SdoDone {
        id,
        node: N5,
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
    assert!(!m.is_lost(N5), "3 bad frames are within the limit");
    m.handle_frame(0.0, &CanFrame::standard(0x705, &[0x44]));
    assert!(m.is_lost(N5));
    let ev = m.drain_events();
    assert_eq!(
        ev,
        vec![MasterEvent::DriveGarbage {
            node: N5,
            malformed: 4
        }]
    );
}

#[test]
fn config_is_validated() {
    // A node id outside 1..=127 cannot be configured at all: `NodeId::new` refuses it.
    assert_eq!(NodeId::new(0), Err(crate::BadNodeId(0)));
    let mut c = config(DriveRole::Slider);
    c.nodes.push(c.nodes[0].clone());
    assert_eq!(
        Master::new(c.clone()).unwrap_err(),
        MasterConfigError::DuplicateNode(N5)
    );
    c.nodes.pop();
    c.sdo_timeout_s = f64::NAN;
    assert!(Master::new(c).is_err());
}

/// Runs to Running with operational heartbeats seen; returns the time.
fn running(role: DriveRole) -> (Master, SimDrive, f64, Vec<MasterEvent>) {
    let mut m = Master::new(config(role)).unwrap();
    let mut d = SimDrive::new(N5, 0xFF);
    let mut ev = Vec::new();
    m.start(0.0, &mut Vec::new());
    let t = run(&mut m, &mut d, 0.0, 0.4, &mut ev);
    assert_eq!(m.phase(N5), Some(NodePhase::Running));
    (m, d, t, ev)
}

#[test]
fn boot_up_of_a_running_drive_is_a_reboot() {
    let (mut m, _d, t, ev) = running(DriveRole::SpoolVelocity);
    assert!(!ev.iter().any(|e| matches!(
        e,
        MasterEvent::DriveRebooted { .. } | MasterEvent::DriveLeftOperational { .. }
    )));
    m.handle_frame(t, &codec::heartbeat_frame(N5, NmtState::BootUp));
    let ev = m.drain_events();
    assert!(
        ev.contains(&MasterEvent::DriveRebooted { node: N5 }),
        "{ev:?}"
    );
    assert!(m.is_lost(N5));
    // Lost: set-points are refused, the spool is held at 0.
    m.set_setpoint(N5, Setpoint::Velocity(RadPerS(3.0)))
        .unwrap();
    let mut out = Vec::new();
    m.poll(t + 0.02, &mut out);
    let rpdo = out.iter().find(|f| f.cob_id() == Some(0x205)).unwrap();
    assert_eq!(&rpdo.data()[2..6], &[0, 0, 0, 0]);
}

#[test]
fn boot_up_while_configuring_restarts_configuration() {
    let mut m = Master::new(config(DriveRole::SpoolVelocity)).unwrap();
    let mut d = SimDrive::new(N5, 0xFF);
    let mut out = Vec::new();
    m.start(0.0, &mut out);
    let mode_reads = |frames: &[CanFrame]| {
        frames
            .iter()
            .filter(|f| f.data().starts_with(&[0x40, 0x02, 0x65, 0]))
            .count()
    };
    let mut sent = Vec::new();
    let mut t = 0.0;
    let mut ev = Vec::new();
    for i in 0..400 {
        if i == 8 {
            // The drive resets half-way through its configuration.
            d = SimDrive::new(N5, 0xFF);
            m.handle_frame(t, &codec::heartbeat_frame(N5, NmtState::BootUp));
        }
        let mut to_drive = Vec::new();
        m.poll(t, &mut to_drive);
        let mut back = Vec::new();
        for f in &to_drive {
            d.handle(f, &mut back);
        }
        d.tick(t, &mut back);
        for f in &back {
            m.handle_frame(t, f);
        }
        sent.extend(to_drive);
        ev.extend(m.drain_events());
        t += 0.001;
    }
    assert_eq!(mode_reads(&sent), 2, "0x6502 read again after the boot-up");
    assert_eq!(m.phase(N5), Some(NodePhase::Running));
    assert!(!m.is_lost(N5));
    assert_eq!(
        d.od[&(0x1600, 2)],
        0x60FF_0020,
        "the new drive got the mapping"
    );
    assert_eq!(d.od[&(0x1017, 0)], 50);
    let started = ev
        .iter()
        .filter(|e| **e == MasterEvent::Started { node: N5 });
    assert_eq!(started.count(), 1);
    assert!(
        !ev.iter()
            .any(|e| matches!(e, MasterEvent::DriveRebooted { .. }))
    );
}

#[test]
fn falling_out_of_operational_marks_the_drive_lost() {
    let (mut m, mut d, t, _) = running(DriveRole::Slider);
    d.nmt = NmtState::PreOperational;
    let mut ev = Vec::new();
    run(&mut m, &mut d, t, 0.1, &mut ev);
    assert!(
        ev.contains(&MasterEvent::DriveLeftOperational {
            node: N5,
            state: NmtState::PreOperational
        }),
        "{ev:?}"
    );
    assert!(m.is_lost(N5));
    let left = ev
        .iter()
        .filter(|e| matches!(e, MasterEvent::DriveLeftOperational { .. }));
    assert_eq!(left.count(), 1, "raised once");
}

#[test]
fn a_stale_pre_operational_heartbeat_after_start_is_tolerated() {
    let mut m = Master::new(config(DriveRole::SpoolVelocity)).unwrap();
    // A server that acknowledges every SDO write and answers 0x6502 with every mode.
    let mut t = 0.0;
    m.start(t, &mut Vec::new());
    let mut started_at = None;
    while started_at.is_none() && t < 1.0 {
        let mut out = Vec::new();
        m.poll(t, &mut out);
        for f in &out {
            if f.cob_id() != Some(0x605) {
                continue;
            }
            let mut a = [0u8; 8];
            a[1..4].copy_from_slice(&f.data()[1..4]);
            a[0] = if f.data()[0] == 0x40 { 0x43 } else { 0x60 };
            a[4] = 0xFF;
            m.handle_frame(t, &CanFrame::standard(0x585, &a));
        }
        if m.drain_events()
            .contains(&MasterEvent::Started { node: N5 })
        {
            started_at = Some(t);
        }
        t += 0.001;
    }
    let t0 = started_at.expect("started");
    let pre_op = codec::heartbeat_frame(N5, NmtState::PreOperational);
    m.handle_frame(t0 + 0.01, &pre_op);
    assert!(!m.is_lost(N5), "sent before the node saw NMT start");
    // Still pre-operational longer than the heartbeat timeout (0.2 s) after NMT start: the node
    // never started.
    m.handle_frame(t0 + 0.25, &pre_op);
    assert!(m.is_lost(N5));
    assert!(
        m.drain_events()
            .contains(&MasterEvent::DriveLeftOperational {
                node: N5,
                state: NmtState::PreOperational
            })
    );
}

#[test]
fn segmented_user_sdos_through_the_master() {
    let mut m = Master::new(config(DriveRole::SpoolVelocity)).unwrap();
    let read = m.sdo_read(N5, 0x1008, 0).unwrap();
    let write = m.sdo_write(N5, 0x2100, 0, b"0123456789").unwrap();
    assert!(
        m.sdo_write(N5, 0x2100, 0, &[0; SDO_MAX_VALUE_LEN + 1])
            .is_none()
    );
    let answer = |m: &mut Master, t: f64, b: [u8; 8]| {
        m.handle_frame(t, &CanFrame::standard(0x585, &b));
        let mut out = Vec::new();
        m.poll(t, &mut out);
        out.into_iter()
            .map(|f| {
                assert_eq!(f.cob_id(), Some(0x605));
                f.data()[0]
            })
            .collect::<Vec<u8>>()
    };
    let mut out = Vec::new();
    m.poll(0.0, &mut out);
    assert_eq!(out[0].data(), &[0x40, 0x08, 0x10, 0, 0, 0, 0, 0]);
    assert_eq!(
        answer(&mut m, 0.04, [0x41, 0x08, 0x10, 0, 9, 0, 0, 0]),
        [0x60]
    );
    // The timeout runs per answer: still waiting 0.08 s after the start (0.04 s after the
    // last answer).
    assert_eq!(
        answer(
            &mut m,
            0.08,
            [0x00, b'S', b'M', b'2', b'3', b'1', b'6', b'5']
        ),
        [0x70]
    );
    assert_eq!(
        answer(&mut m, 0.09, [0x1B, b'M', b'T', 0, 0, 0, 0, 0]),
        [0x21]
    );
    let done = m.drain_events();
    let MasterEvent::SdoDone { id, result, .. } = &done[0] else {
        panic!("{done:?}")
    };
    assert_eq!(*id, read);
    assert_eq!(result.unwrap().to_text(), "SM23165MT");
    assert_eq!(
        answer(&mut m, 0.10, [0x60, 0x00, 0x21, 0, 0, 0, 0, 0]),
        [0x00]
    );
    assert_eq!(answer(&mut m, 0.11, [0x20, 0, 0, 0, 0, 0, 0, 0]), [0x19]);
    // No confirmation of the last segment: timeout 0.05 s after the last answer, abort sent.
    let mut out = Vec::new();
    m.poll(0.159, &mut out);
    assert!(out.is_empty());
    m.poll(0.161, &mut out);
    assert_eq!(
        out[0].data(),
        &[0x80, 0x00, 0x21, 0, 0x00, 0x00, 0x04, 0x05]
    );
    assert!(m.drain_events().contains(&MasterEvent::SdoDone {
        id: write,
        node: N5,
        index: 0x2100,
        subindex: 0,
        result: Err(SdoError::Timeout)
    }));
}

#[test]
fn a_toggle_error_counts_as_garbage() {
    let mut m = Master::new(config(DriveRole::SpoolVelocity)).unwrap();
    let id = m.sdo_read(N5, 0x1008, 0).unwrap();
    let mut out = Vec::new();
    m.poll(0.0, &mut out);
    m.handle_frame(
        0.0,
        &CanFrame::standard(0x585, &[0x41, 0x08, 0x10, 0, 20, 0, 0, 0]),
    );
    m.handle_frame(
        0.0,
        &CanFrame::standard(0x585, &[0x10, 1, 2, 3, 4, 5, 6, 7]),
    );
    out.clear();
    m.poll(0.001, &mut out);
    assert_eq!(out[1].data(), &[0x80, 0x08, 0x10, 0, 0, 0, 0x03, 0x05]);
    assert_eq!(m.stats().malformed, 1);
    assert!(m.drain_events().contains(&MasterEvent::SdoDone {
        id,
        node: N5,
        index: 0x1008,
        subindex: 0,
        result: Err(SdoError::ClientAbort(codec::ABORT_TOGGLE))
    }));
}

mod random_replies {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// Whatever the drive answers (SDO, heartbeat, PDO, EMCY frames with random bytes), the
        /// master neither panics nor loses count.
        #[test]
        fn random_server_replies_never_panic(
            replies in proptest::collection::vec(
                (prop_oneof![Just(0x585u16), Just(0x705), Just(0x185), Just(0x285), Just(0x085)],
                 proptest::collection::vec(any::<u8>(), 0..=8)),
                0..200),
            user_sdos in proptest::collection::vec((any::<bool>(), 1usize..=40), 0..4),
        ) {
            let mut m = Master::new(config(DriveRole::Slider)).unwrap();
            let mut out = Vec::new();
            m.start(0.0, &mut out);
            for (write, len) in user_sdos {
                if write {
                    m.sdo_write(N5, 0x2100, 0, &vec![7; len]).unwrap();
                } else {
                    m.sdo_read(N5, 0x1008, 0).unwrap();
                }
            }
            let mut t = 0.0;
            let n = replies.len() as u64;
            for (id, data) in replies {
                m.handle_frame(t, &CanFrame::standard(id, &data));
                m.poll(t, &mut out);
                m.drain_events();
                t += 0.003;
            }
            let s = m.stats();
            prop_assert_eq!(s.frames_in, n);
            prop_assert!(s.ignored + s.malformed <= n);
        }
    }
}

#[test]
fn boot_up_mid_segmented_transfer_drops_its_segment_requests() {
    let mut m = Master::new(config(DriveRole::SpoolVelocity)).unwrap();
    m.start(0.0, &mut Vec::new());
    let user = m.sdo_read(N5, 0x1008, 0).unwrap();
    // Acknowledge the start-up SDOs until the user read (behind them) goes out.
    let mut t = 0.0;
    loop {
        let mut out = Vec::new();
        m.poll(t, &mut out);
        let Some(f) = out.iter().find(|f| f.cob_id() == Some(0x605)) else {
            t += 0.001;
            continue;
        };
        if f.data()[..4] == [0x40, 0x08, 0x10, 0] {
            break;
        }
        let mut a = [0u8; 8];
        a[1..4].copy_from_slice(&f.data()[1..4]);
        a[0] = if f.data()[0] == 0x40 { 0x43 } else { 0x60 };
        a[4] = 0xFF;
        m.handle_frame(t, &CanFrame::standard(0x585, &a));
        t += 0.001;
        assert!(t < 1.0);
    }
    assert_eq!(m.phase(N5), Some(NodePhase::Configuring));
    // The segmented answer queues a segment request; the drive resets before it goes out.
    m.handle_frame(
        t,
        &CanFrame::standard(0x585, &[0x41, 0x08, 0x10, 0, 20, 0, 0, 0]),
    );
    m.handle_frame(t, &codec::heartbeat_frame(N5, NmtState::BootUp));
    let mut out = Vec::new();
    m.poll(t + 0.001, &mut out);
    let sdo: Vec<&[u8]> = out
        .iter()
        .filter(|f| f.cob_id() == Some(0x605))
        .map(|f| f.data())
        .collect();
    assert_eq!(
        sdo,
        [&[0x40, 0x02, 0x65, 0, 0, 0, 0, 0][..]],
        "start-up again"
    );
    assert!(!m.is_lost(N5));
    assert!(
        !m.drain_events()
            .iter()
            .any(|e| matches!(e, MasterEvent::SdoDone { id, .. } if *id == user)),
        "the user read is queued again, not failed"
    );
}
