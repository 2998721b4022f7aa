//! The CANopen master for CiA 402 drives, as a sans-I/O state machine: the caller feeds received
//! frames with [`Master::handle_frame`], calls [`Master::poll`] regularly (every millisecond or
//! so) with the current time, sends the frames it returns and acts on the events.
//!
//! Start-up per node ([`Master::start`]): NMT enter pre-operational; SDO read of 0x6502 (a node
//! that does not support the configured mode fails with [`StartupError::ModeNotSupported`]);
//! SDO writes of the producer heartbeat time 0x1017, the mode 0x6060 and the PDO mappings:
//!
//! | PDO | COB-ID | transmission | mapped |
//! |---|---|---|---|
//! | RPDO1 | 0x200 + node | 1 (on SYNC) | 0x6040 controlword u16, setpoint (0x60FF i32, 0x6071 i16 or 0x607A i32) |
//! | TPDO1 | 0x180 + node | 1 (every SYNC) | 0x6041 statusword u16, 0x6064 position i32, 0x6077 torque i16 |
//! | TPDO2 | 0x280 + node | 1 (every SYNC) | 0x606C velocity i32, 0x6078 current i16 |
//!
//! then NMT start. Every SYNC period the master sends each operational node its RPDO1
//! (controlword from [`next_controlword`] towards the node's [`PowerTarget`], and the setpoint)
//! and then SYNC. Heartbeats are consumed per node: silence longer than the node's
//! `heartbeat_timeout_s` (counted from [`Master::start`]) raises [`MasterEvent::DriveLost`] once;
//! from then on the node is sent hold set-points (spool 0, slider at its last reported position)
//! in case it still listens, and [`Master::set_setpoint`] no longer moves it.
//!
//! NMT supervision from the heartbeats (boot-up included):
//! * a boot-up (0x700 + node, `[0x00]`) from a node that had started ([`NodePhase::Running`]):
//!   the drive has reset, lost its PDO mapping and is back in switch on disabled →
//!   [`MasterEvent::DriveRebooted`] and the node is lost ([`Master::is_lost`]; the runner stops in
//!   a controlled way). It is not reconfigured behind the runner's back.
//! * a boot-up while the node is still configuring: its start-up SDOs start again from the
//!   0x6502 read (a user SDO in flight is queued again); no event beyond `NmtChanged`.
//! * a heartbeat saying pre-operational or stopped from a running node, after it had reported
//!   operational or more than its `heartbeat_timeout_s` after NMT start (a heartbeat sent just
//!   before the node saw NMT start is tolerated) → [`MasterEvent::DriveLeftOperational`] and the
//!   node is lost: its PDOs no longer flow. This includes an NMT stop/pre-operational sent with
//!   [`Master::nmt`] to a running node.
//!
//! SDO transfers ([`SdoTransfer`]) are expedited or segmented, chosen from the value (writes)
//! or the drive's answer (reads), up to [`SDO_MAX_VALUE_LEN`] bytes held inline; segment
//! requests and client aborts produced while handling a frame are sent at the next
//! [`Master::poll`]. The SDO timeout runs per answer.
//!
//! Times are seconds on the caller's monotonic clock. Frames the master does not expect are
//! counted ([`MasterStats`]) and dropped; an SDO protocol violation (toggle, command specifier,
//! size) counts as a malformed frame of that node.

use std::collections::VecDeque;

use thiserror::Error;

use crate::cia402::{Cia402State, OperationMode, PowerTarget, next_controlword};
use crate::codec::{
    self, CobKind, Emergency, NmtCommand, NmtState, PdoConfig, PdoDirection, PdoEntry, SdoMessage,
    SdoWrite,
};
use crate::frame::CanFrame;
use crate::node::NodeId;
use crate::objects::{
    CONTROLWORD, CURRENT_ACTUAL, MODES_OF_OPERATION, POSITION_ACTUAL, PRODUCER_HEARTBEAT_TIME,
    STATUSWORD, SUPPORTED_DRIVE_MODES, TARGET_POSITION, TARGET_TORQUE, TARGET_VELOCITY,
    TORQUE_ACTUAL, VELOCITY_ACTUAL,
};
use crate::scaling::DriveScaling;
use crate::setpoint::{Setpoint, SetpointKind};

#[path = "sdo_transfer.rs"]
mod transfer;
pub use transfer::{SDO_MAX_VALUE_LEN, SdoError, SdoProgress, SdoTransfer, SdoValue};

/// What a drive does on the rig.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DriveRole {
    /// The spool motor in profile velocity (0x60FF) mode.
    SpoolVelocity,
    /// The spool motor in profile torque (0x6071) mode.
    SpoolTorque,
    /// A slider drive in cyclic synchronous position (0x607A) mode.
    Slider,
}

impl DriveRole {
    /// The mode of operation written to 0x6060.
    pub fn mode(self) -> OperationMode {
        match self {
            DriveRole::SpoolVelocity => OperationMode::ProfileVelocity,
            DriveRole::SpoolTorque => OperationMode::ProfileTorque,
            DriveRole::Slider => OperationMode::CyclicSyncPosition,
        }
    }

    /// The kind of [`Setpoint`] the role takes: velocity, torque or position.
    pub fn setpoint_kind(self) -> SetpointKind {
        match self {
            DriveRole::SpoolVelocity => SetpointKind::Velocity,
            DriveRole::SpoolTorque => SetpointKind::Torque,
            DriveRole::Slider => SetpointKind::Position,
        }
    }

    fn setpoint_entry(self) -> PdoEntry {
        match self {
            DriveRole::SpoolVelocity => PdoEntry {
                index: TARGET_VELOCITY,
                subindex: 0,
                bits: 32,
            },
            DriveRole::SpoolTorque => PdoEntry {
                index: TARGET_TORQUE,
                subindex: 0,
                bits: 16,
            },
            DriveRole::Slider => PdoEntry {
                index: TARGET_POSITION,
                subindex: 0,
                bits: 32,
            },
        }
    }
}

/// One drive on the bus.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeConfig {
    /// CANopen node id.
    pub node_id: NodeId,
    /// What the drive does.
    pub role: DriveRole,
    /// SI ↔ drive unit scaling.
    pub scaling: DriveScaling,
    /// Producer heartbeat time written to the drive's 0x1017 (ms).
    pub producer_heartbeat_ms: u16,
    /// Silence after which the drive counts as lost (s); typically 3× the heartbeat period.
    pub heartbeat_timeout_s: f64,
}

/// The master's configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct MasterConfig {
    /// The drives.
    pub nodes: Vec<NodeConfig>,
    /// SDO response timeout (s).
    pub sdo_timeout_s: f64,
    /// SYNC and RPDO period (s); 0 disables the SYNC producer.
    pub sync_period_s: f64,
    /// Undecodable frames from one node past which it counts as lost (0 = no limit).
    pub malformed_limit: u64,
}

/// Why a configuration was refused.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum MasterConfigError {
    /// The same node id twice.
    #[error("node id {0} appears twice")]
    DuplicateNode(NodeId),
    /// A time that must be positive and finite is not.
    #[error("{what} must be positive and finite, got {value}")]
    BadTime {
        /// Which setting.
        what: &'static str,
        /// The value.
        value: f64,
    },
}

/// Why a node's start-up failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum StartupError {
    /// 0x6502 says the drive does not support the configured mode.
    #[error("drive does not support {mode:?} (0x6502 = 0x{supported:08X})")]
    ModeNotSupported {
        /// The configured mode.
        mode: OperationMode,
        /// The 0x6502 value read.
        supported: u32,
    },
    /// A start-up SDO failed.
    #[error("SDO 0x{index:04X}:{subindex:02X} {error}")]
    Sdo {
        /// Object index.
        index: u16,
        /// Sub-index.
        subindex: u8,
        /// What went wrong.
        error: SdoError,
    },
}

/// Why [`Master::set_setpoint`] refused a setpoint (nothing changed).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum SetpointError {
    /// No such node on this master.
    #[error("node {0} is not on this master")]
    UnknownNode(NodeId),
    /// The setpoint's kind is not the one the node's role takes.
    #[error("node {node} runs as {role:?} and takes {}, not {got}", role.setpoint_kind())]
    WrongKind {
        /// The node.
        node: NodeId,
        /// Its configured role.
        role: DriveRole,
        /// The kind that was offered.
        got: SetpointKind,
    },
}

/// A handle for a user SDO request.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct SdoRequestId(pub u64);

/// Something the caller should know about.
#[derive(Debug, Clone, PartialEq)]
#[allow(
    clippy::large_enum_variant,
    reason = "SdoDone carries its value inline (no allocation per transfer); events are rare"
)]
pub enum MasterEvent {
    /// The node's PDOs are mapped and NMT start was sent.
    Started {
        /// Node id.
        node: NodeId,
    },
    /// Start-up failed; the node stays pre-operational and gets no PDOs.
    StartupFailed {
        /// Node id.
        node: NodeId,
        /// Why.
        error: StartupError,
    },
    /// The CiA 402 state decoded from the statusword changed.
    StateChanged {
        /// Node id.
        node: NodeId,
        /// Previous state (None before the first statusword).
        from: Option<Cia402State>,
        /// New state.
        to: Cia402State,
    },
    /// The NMT state in the node's heartbeat changed (boot-up included).
    NmtChanged {
        /// Node id.
        node: NodeId,
        /// The state reported.
        state: NmtState,
    },
    /// No heartbeat for longer than the node's timeout: the runner must stop in a controlled way.
    DriveLost {
        /// Node id.
        node: NodeId,
        /// Seconds since the last heartbeat (or since start).
        silent_s: f64,
    },
    /// A node that had started (NMT start sent) sent a boot-up message: it has reset, lost its
    /// PDO mapping and is back in switch on disabled. It is marked lost (controlled stop).
    DriveRebooted {
        /// Node id.
        node: NodeId,
    },
    /// A running node's heartbeat says pre-operational or stopped after it had reported
    /// operational (or longer than its heartbeat timeout after NMT start): its PDOs no longer
    /// flow, so it is marked lost (controlled stop).
    DriveLeftOperational {
        /// Node id.
        node: NodeId,
        /// The NMT state reported.
        state: NmtState,
    },
    /// The node sent more than `malformed_limit` undecodable frames: treated as lost.
    DriveGarbage {
        /// Node id.
        node: NodeId,
        /// Undecodable frames counted from it.
        malformed: u64,
    },
    /// An emergency message.
    Emergency {
        /// Node id.
        node: NodeId,
        /// Its content.
        emcy: Emergency,
    },
    /// A user SDO request finished.
    SdoDone {
        /// The request.
        id: SdoRequestId,
        /// Node id.
        node: NodeId,
        /// Object index.
        index: u16,
        /// Sub-index.
        subindex: u8,
        /// The value read (writes give a zero-length value) or the error.
        result: Result<SdoValue, SdoError>,
    },
}

/// The latest TPDO feedback of a drive, in drive units.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DriveFeedback {
    /// 0x6041.
    pub statusword: u16,
    /// 0x6064 (counts).
    pub position_counts: i32,
    /// 0x606C (velocity units).
    pub velocity_units: i32,
    /// 0x6077 (per mille of rated torque).
    pub torque_per_mille: i16,
    /// 0x6078 (per mille of rated current).
    pub current_per_mille: i16,
    /// When TPDO1 last arrived (s), None before.
    pub updated_s: Option<f64>,
}

/// Frame counters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct MasterStats {
    /// Frames handed to the master.
    pub frames_in: u64,
    /// Frames for other nodes or services (normal bus traffic), dropped.
    pub ignored: u64,
    /// Frames for our nodes that could not be decoded or were unexpected, dropped.
    pub malformed: u64,
}

/// The start-up and run phase of a node.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NodePhase {
    /// Before [`Master::start`].
    Idle,
    /// Start-up SDOs in progress.
    Configuring,
    /// NMT start sent; PDOs flow.
    Running,
    /// Start-up failed.
    Failed,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum JobPurpose {
    CheckModes,
    Startup,
    User(SdoRequestId),
}

#[derive(Debug, Clone, Copy)]
struct SdoJob {
    purpose: JobPurpose,
    transfer: SdoTransfer,
}

#[derive(Debug)]
struct Node {
    cfg: NodeConfig,
    phase: NodePhase,
    jobs: VecDeque<SdoJob>,
    in_flight: Option<(SdoJob, f64)>,
    rpdo: PdoConfig,
    tpdo1: PdoConfig,
    tpdo2: PdoConfig,
    target: PowerTarget,
    setpoint_si: f64,
    hold_position: bool,
    last_controlword: u16,
    state: Option<Cia402State>,
    nmt: Option<NmtState>,
    last_heartbeat_s: Option<f64>,
    running_since_s: Option<f64>,
    seen_operational: bool,
    lost: bool,
    malformed: u64,
    feedback: DriveFeedback,
}

/// The CANopen master (see the module docs).
#[derive(Debug)]
pub struct Master {
    nodes: Vec<Node>,
    sdo_timeout_s: f64,
    sync_period_s: f64,
    malformed_limit: u64,
    next_sync_s: Option<f64>,
    next_request: u64,
    stats: MasterStats,
    events: Vec<MasterEvent>,
    /// Frames produced while handling received frames (SDO segments, client aborts), sent at the
    /// next [`Master::poll`].
    outbox: Vec<CanFrame>,
}

fn check_time(what: &'static str, value: f64) -> Result<(), MasterConfigError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(MasterConfigError::BadTime { what, value })
    }
}

impl Node {
    fn new(cfg: NodeConfig) -> Self {
        let id = cfg.node_id;
        let rpdo = PdoConfig {
            direction: PdoDirection::Receive,
            number: 1,
            cob_id: codec::rpdo_cob_id(1, id),
            transmission_type: 1,
            entries: vec![
                PdoEntry {
                    index: CONTROLWORD,
                    subindex: 0,
                    bits: 16,
                },
                cfg.role.setpoint_entry(),
            ],
        };
        let tpdo1 = PdoConfig {
            direction: PdoDirection::Transmit,
            number: 1,
            cob_id: codec::tpdo_cob_id(1, id),
            transmission_type: 1,
            entries: vec![
                PdoEntry {
                    index: STATUSWORD,
                    subindex: 0,
                    bits: 16,
                },
                PdoEntry {
                    index: POSITION_ACTUAL,
                    subindex: 0,
                    bits: 32,
                },
                PdoEntry {
                    index: TORQUE_ACTUAL,
                    subindex: 0,
                    bits: 16,
                },
            ],
        };
        let tpdo2 = PdoConfig {
            direction: PdoDirection::Transmit,
            number: 2,
            cob_id: codec::tpdo_cob_id(2, id),
            transmission_type: 1,
            entries: vec![
                PdoEntry {
                    index: VELOCITY_ACTUAL,
                    subindex: 0,
                    bits: 32,
                },
                PdoEntry {
                    index: CURRENT_ACTUAL,
                    subindex: 0,
                    bits: 16,
                },
            ],
        };
        Node {
            cfg,
            phase: NodePhase::Idle,
            jobs: VecDeque::new(),
            in_flight: None,
            rpdo,
            tpdo1,
            tpdo2,
            target: PowerTarget::Disabled,
            setpoint_si: 0.0,
            hold_position: true,
            last_controlword: 0,
            state: None,
            nmt: None,
            last_heartbeat_s: None,
            running_since_s: None,
            seen_operational: false,
            lost: false,
            malformed: 0,
            feedback: DriveFeedback::default(),
        }
    }

    fn startup_jobs(&self) -> Vec<SdoJob> {
        let id = self.cfg.node_id;
        let job = |w: SdoWrite| {
            let n = usize::from(w.len).min(4);
            SdoTransfer::write(id, w.index, w.subindex, &w.value[..n]).map(|transfer| SdoJob {
                purpose: JobPurpose::Startup,
                transfer,
            })
        };
        let mut writes = vec![
            SdoWrite::u16(PRODUCER_HEARTBEAT_TIME, 0, self.cfg.producer_heartbeat_ms),
            SdoWrite::u8(MODES_OF_OPERATION, 0, self.cfg.role.mode().code() as u8),
        ];
        for pdo in [&self.rpdo, &self.tpdo1, &self.tpdo2] {
            writes.extend(pdo.sdo_writes());
        }
        let mut jobs = vec![SdoJob {
            purpose: JobPurpose::CheckModes,
            transfer: SdoTransfer::read(id, SUPPORTED_DRIVE_MODES, 0),
        }];
        jobs.extend(writes.into_iter().filter_map(job));
        jobs
    }

    /// Drops the start-up SDOs queued or in flight and queues them again from the start (a
    /// boot-up while configuring). A user SDO in flight is queued again as well.
    fn restart_configuration(&mut self) {
        if let Some((job, _)) = self.in_flight.take()
            && matches!(job.purpose, JobPurpose::User(_))
        {
            self.jobs.push_front(SdoJob {
                purpose: job.purpose,
                transfer: job.transfer.restarted(),
            });
        }
        self.jobs
            .retain(|j| matches!(j.purpose, JobPurpose::User(_)));
        for j in self.startup_jobs().into_iter().rev() {
            self.jobs.push_front(j);
        }
    }

    /// NMT supervision of one heartbeat (see [`MasterEvent::DriveRebooted`] and
    /// [`MasterEvent::DriveLeftOperational`]): returns the event to raise, if any.
    fn supervise_nmt(&mut self, now_s: f64, state: NmtState) -> Option<MasterEvent> {
        let node = self.cfg.node_id;
        match (self.phase, state) {
            (NodePhase::Configuring, NmtState::BootUp) => {
                self.restart_configuration();
                None
            }
            (NodePhase::Running, NmtState::BootUp) => {
                self.lost = true;
                Some(MasterEvent::DriveRebooted { node })
            }
            (NodePhase::Running, NmtState::Operational) => {
                self.seen_operational = true;
                None
            }
            (NodePhase::Running, NmtState::PreOperational | NmtState::Stopped) if !self.lost => {
                let since = self.running_since_s.unwrap_or(now_s);
                let late = now_s - since > self.cfg.heartbeat_timeout_s;
                (self.seen_operational || late).then(|| {
                    self.lost = true;
                    MasterEvent::DriveLeftOperational { node, state }
                })
            }
            _ => None,
        }
    }

    /// The raw setpoint for RPDO1, in drive units.
    fn setpoint_raw(&self) -> u32 {
        let enabled = self.state == Some(Cia402State::OperationEnabled);
        let s = &self.cfg.scaling;
        match self.cfg.role {
            DriveRole::SpoolVelocity if enabled => s.velocity_to_units(self.setpoint_si) as u32,
            DriveRole::SpoolTorque if enabled => s.torque_to_per_mille(self.setpoint_si) as u32,
            DriveRole::SpoolVelocity | DriveRole::SpoolTorque => 0,
            DriveRole::Slider if enabled && !self.hold_position => {
                s.position_to_counts(self.setpoint_si) as u32
            }
            DriveRole::Slider => self.feedback.position_counts as u32,
        }
    }
}

impl Master {
    /// A master for the configured nodes; nothing is sent until [`Master::start`].
    pub fn new(config: MasterConfig) -> Result<Self, MasterConfigError> {
        check_time("sdo_timeout_s", config.sdo_timeout_s)?;
        if !(config.sync_period_s == 0.0
            || config.sync_period_s.is_finite() && config.sync_period_s > 0.0)
        {
            return Err(MasterConfigError::BadTime {
                what: "sync_period_s",
                value: config.sync_period_s,
            });
        }
        let mut nodes: Vec<Node> = Vec::new();
        for n in config.nodes {
            if nodes.iter().any(|m| m.cfg.node_id == n.node_id) {
                return Err(MasterConfigError::DuplicateNode(n.node_id));
            }
            check_time("heartbeat_timeout_s", n.heartbeat_timeout_s)?;
            nodes.push(Node::new(n));
        }
        Ok(Master {
            nodes,
            sdo_timeout_s: config.sdo_timeout_s,
            sync_period_s: config.sync_period_s,
            malformed_limit: config.malformed_limit,
            next_sync_s: None,
            next_request: 0,
            stats: MasterStats::default(),
            events: Vec::new(),
            outbox: Vec::new(),
        })
    }

    fn node_mut(&mut self, node: NodeId) -> Option<&mut Node> {
        self.nodes.iter_mut().find(|n| n.cfg.node_id == node)
    }

    fn node(&self, node: NodeId) -> Option<&Node> {
        self.nodes.iter().find(|n| n.cfg.node_id == node)
    }

    /// Begins start-up of every node at time `now_s`: NMT pre-operational frames go to `out`, the
    /// SDO sequence follows from [`Master::poll`]. Heartbeat supervision starts now.
    pub fn start(&mut self, now_s: f64, out: &mut Vec<CanFrame>) {
        for n in &mut self.nodes {
            out.push(codec::nmt_frame(
                NmtCommand::EnterPreOperational,
                Some(n.cfg.node_id),
            ));
            n.phase = NodePhase::Configuring;
            let jobs = n.startup_jobs();
            for j in jobs.into_iter().rev() {
                n.jobs.push_front(j);
            }
            n.last_heartbeat_s.get_or_insert(now_s);
            n.lost = false;
        }
        if self.sync_period_s > 0.0 {
            self.next_sync_s = Some(now_s + self.sync_period_s);
        }
    }

    /// Sends an NMT command to one node (or `None` = all nodes) directly.
    pub fn nmt(&self, command: NmtCommand, node: Option<NodeId>, out: &mut Vec<CanFrame>) {
        out.push(codec::nmt_frame(command, node));
    }

    /// Queues an SDO read (expedited or segmented, whichever the drive answers; values up to
    /// [`SDO_MAX_VALUE_LEN`] bytes); the answer comes as [`MasterEvent::SdoDone`]. Returns None
    /// for an unknown node.
    pub fn sdo_read(&mut self, node: NodeId, index: u16, subindex: u8) -> Option<SdoRequestId> {
        self.queue_user(node, SdoTransfer::read(node, index, subindex))
    }

    /// Queues an SDO write of 1..=[`SDO_MAX_VALUE_LEN`] bytes: expedited up to 4 bytes,
    /// segmented above. Returns None for an unknown node or a bad length.
    pub fn sdo_write(
        &mut self,
        node: NodeId,
        index: u16,
        subindex: u8,
        value: &[u8],
    ) -> Option<SdoRequestId> {
        let transfer = SdoTransfer::write(node, index, subindex, value)?;
        self.queue_user(node, transfer)
    }

    fn queue_user(&mut self, node: NodeId, transfer: SdoTransfer) -> Option<SdoRequestId> {
        let id = SdoRequestId(self.next_request);
        let n = self.node_mut(node)?;
        n.jobs.push_back(SdoJob {
            purpose: JobPurpose::User(id),
            transfer,
        });
        self.next_request += 1;
        Some(id)
    }

    /// Sets where a node's power state should go. Returns false for an unknown node.
    pub fn set_power_target(&mut self, node: NodeId, target: PowerTarget) -> bool {
        self.node_mut(node).map(|n| n.target = target).is_some()
    }

    /// Sets a node's setpoint: [`Setpoint::Velocity`] for a spool in profile velocity,
    /// [`Setpoint::Torque`] in profile torque, [`Setpoint::Position`] for a slider (also ends a
    /// hold). A lost node keeps its hold (`Ok`, nothing changes). A setpoint of another kind than
    /// the node's role, or an unknown node, is refused and changes nothing.
    pub fn set_setpoint(&mut self, node: NodeId, setpoint: Setpoint) -> Result<(), SetpointError> {
        let n = self
            .node_mut(node)
            .ok_or(SetpointError::UnknownNode(node))?;
        let role = n.cfg.role;
        if setpoint.kind() != role.setpoint_kind() {
            return Err(SetpointError::WrongKind {
                node,
                role,
                got: setpoint.kind(),
            });
        }
        if !n.lost {
            n.setpoint_si = setpoint.si();
            n.hold_position = false;
        }
        Ok(())
    }

    /// Controlled stop: spool setpoints to zero, sliders hold their last reported position.
    pub fn hold_all(&mut self) {
        for n in &mut self.nodes {
            n.setpoint_si = 0.0;
            n.hold_position = true;
        }
    }

    /// The node's phase, None for an unknown node.
    pub fn phase(&self, node: NodeId) -> Option<NodePhase> {
        self.node(node).map(|n| n.phase)
    }

    /// The node's last decoded CiA 402 state.
    pub fn state(&self, node: NodeId) -> Option<Cia402State> {
        self.node(node).and_then(|n| n.state)
    }

    /// The node's last TPDO feedback.
    pub fn feedback(&self, node: NodeId) -> Option<DriveFeedback> {
        self.node(node).map(|n| n.feedback)
    }

    /// The node's scaling.
    pub fn scaling(&self, node: NodeId) -> Option<DriveScaling> {
        self.node(node).map(|n| n.cfg.scaling)
    }

    /// True when the node has been declared lost.
    pub fn is_lost(&self, node: NodeId) -> bool {
        self.node(node).is_some_and(|n| n.lost)
    }

    /// Frame counters.
    pub fn stats(&self) -> MasterStats {
        self.stats
    }

    /// Takes the events raised since the last call.
    pub fn drain_events(&mut self) -> Vec<MasterEvent> {
        std::mem::take(&mut self.events)
    }

    /// Feeds one received frame. Unknown or malformed frames are counted and dropped.
    pub fn handle_frame(&mut self, now_s: f64, frame: &CanFrame) {
        self.stats.frames_in += 1;
        let kind = codec::classify(frame);
        let id = match kind {
            CobKind::Heartbeat(id)
            | CobKind::SdoResponse(id)
            | CobKind::Tpdo(1..=2, id)
            | CobKind::Emcy(id) => NodeId::new(id).ok(),
            _ => None,
        };
        let ok = id.and_then(|id| match kind {
            CobKind::Heartbeat(_) => self.on_heartbeat(now_s, id, frame),
            CobKind::SdoResponse(_) => self.on_sdo(now_s, id, frame),
            CobKind::Tpdo(n, _) => self.on_tpdo(now_s, n, id, frame),
            _ => self.on_emcy(id, frame),
        });
        match (ok, id) {
            (Some(true), _) => {}
            (Some(false), Some(id)) => {
                self.stats.malformed += 1;
                self.count_garbage(id);
            }
            _ => self.stats.ignored += 1,
        }
    }

    fn count_garbage(&mut self, id: NodeId) {
        let limit = self.malformed_limit;
        let Some(n) = self.node_mut(id) else { return };
        n.malformed += 1;
        if limit > 0 && n.malformed > limit && !n.lost {
            n.lost = true;
            let malformed = n.malformed;
            self.events.push(MasterEvent::DriveGarbage {
                node: id,
                malformed,
            });
        }
    }

    fn on_heartbeat(&mut self, now_s: f64, id: NodeId, frame: &CanFrame) -> Option<bool> {
        let n = self.nodes.iter_mut().find(|n| n.cfg.node_id == id)?;
        let Ok(state) = codec::decode_heartbeat(frame) else {
            return Some(false);
        };
        n.last_heartbeat_s = Some(now_s);
        if n.nmt != Some(state) {
            n.nmt = Some(state);
            self.events
                .push(MasterEvent::NmtChanged { node: id, state });
        }
        if state == NmtState::BootUp && n.phase == NodePhase::Configuring {
            // Segment requests of the transfer the reset cut short must not reach the new drive.
            let sdo_cob = 0x600 + u16::from(id);
            self.outbox.retain(|f| f.cob_id() != Some(sdo_cob));
        }
        let event = n.supervise_nmt(now_s, state);
        self.events.extend(event);
        Some(true)
    }

    fn on_emcy(&mut self, id: NodeId, frame: &CanFrame) -> Option<bool> {
        self.node(id)?;
        match codec::decode_emcy(frame) {
            Ok(emcy) => {
                self.events.push(MasterEvent::Emergency { node: id, emcy });
                Some(true)
            }
            Err(_) => Some(false),
        }
    }

    fn on_tpdo(&mut self, now_s: f64, number: u8, id: NodeId, frame: &CanFrame) -> Option<bool> {
        let n = self.nodes.iter_mut().find(|n| n.cfg.node_id == id)?;
        if n.phase != NodePhase::Running {
            // PDOs still in flight from before start-up: normal traffic, not garbage.
            return None;
        }
        let cfg = if number == 1 { &n.tpdo1 } else { &n.tpdo2 };
        let Ok(v) = cfg.unpack(frame) else {
            return Some(false);
        };
        if number == 1 {
            n.feedback.statusword = v[0] as u16;
            n.feedback.position_counts = v[1] as i32;
            n.feedback.torque_per_mille = v[2] as u16 as i16;
            n.feedback.updated_s = Some(now_s);
            let to = Cia402State::from_statusword(n.feedback.statusword);
            if n.state != Some(to) {
                self.events.push(MasterEvent::StateChanged {
                    node: id,
                    from: n.state,
                    to,
                });
                n.state = Some(to);
            }
        } else {
            n.feedback.velocity_units = v[0] as i32;
            n.feedback.current_per_mille = v[1] as u16 as i16;
        }
        Some(true)
    }

    fn on_sdo(&mut self, now_s: f64, id: NodeId, frame: &CanFrame) -> Option<bool> {
        let idx = self.nodes.iter().position(|n| n.cfg.node_id == id)?;
        let timeout = self.sdo_timeout_s;
        let Some((job, deadline)) = self.nodes[idx].in_flight.as_mut() else {
            // A late answer (after a timeout) or another client's: ignored unless undecodable.
            return SdoMessage::decode_response(frame).is_err().then_some(false);
        };
        match job.transfer.on_frame(frame, &mut self.outbox) {
            SdoProgress::Unrelated => None,
            SdoProgress::Malformed => Some(false),
            SdoProgress::Continue => {
                *deadline = now_s + timeout;
                Some(true)
            }
            SdoProgress::Done(result) => {
                let job = *job;
                self.nodes[idx].in_flight = None;
                // A protocol violation by the drive counts towards its garbage limit.
                let violation = matches!(result, Err(SdoError::ClientAbort(c))
                    if c != codec::ABORT_OUT_OF_MEMORY);
                self.finish_job(idx, job, result);
                Some(!violation)
            }
        }
    }

    fn finish_job(&mut self, idx: usize, job: SdoJob, result: Result<SdoValue, SdoError>) {
        let n = &mut self.nodes[idx];
        let node = n.cfg.node_id;
        let (index, subindex) = job.transfer.object();
        let fail = |n: &mut Node, error| {
            n.phase = NodePhase::Failed;
            n.jobs.retain(|j| matches!(j.purpose, JobPurpose::User(_)));
            MasterEvent::StartupFailed { node, error }
        };
        match (job.purpose, result) {
            (JobPurpose::User(id), result) => {
                self.events.push(MasterEvent::SdoDone {
                    id,
                    node,
                    index,
                    subindex,
                    result,
                });
            }
            (_, Err(error)) => {
                let e = fail(
                    n,
                    StartupError::Sdo {
                        index,
                        subindex,
                        error,
                    },
                );
                self.events.push(e);
            }
            (JobPurpose::CheckModes, Ok(v)) => {
                let mode = n.cfg.role.mode();
                if !mode.is_supported_by(v.as_u32()) {
                    let e = fail(
                        n,
                        StartupError::ModeNotSupported {
                            mode,
                            supported: v.as_u32(),
                        },
                    );
                    self.events.push(e);
                }
            }
            (JobPurpose::Startup, Ok(_)) => {}
        }
    }

    /// Advances timers at `now_s`: SDO timeouts and the next SDO request, start-up completion
    /// (NMT start), heartbeat supervision, and the SYNC cycle (RPDO1 per running node, then SYNC).
    /// Frames to send are appended to `out`.
    pub fn poll(&mut self, now_s: f64, out: &mut Vec<CanFrame>) {
        out.append(&mut self.outbox);
        for idx in 0..self.nodes.len() {
            self.poll_sdo(idx, now_s, out);
            self.poll_heartbeat(idx, now_s);
        }
        let Some(next) = self.next_sync_s else {
            return;
        };
        if now_s < next {
            return;
        }
        for n in &mut self.nodes {
            if n.phase != NodePhase::Running {
                continue;
            }
            if n.lost {
                // A lost drive may still listen: command it to hold.
                n.setpoint_si = 0.0;
                n.hold_position = true;
            }
            let state = n.state.unwrap_or(Cia402State::Unknown);
            let cw = next_controlword(state, n.target, n.last_controlword);
            n.last_controlword = cw;
            out.push(n.rpdo.pack(&[u32::from(cw), n.setpoint_raw()]));
        }
        out.push(codec::sync_frame());
        let after = next + self.sync_period_s;
        self.next_sync_s = Some(if after <= now_s {
            now_s + self.sync_period_s
        } else {
            after
        });
    }

    fn poll_sdo(&mut self, idx: usize, now_s: f64, out: &mut Vec<CanFrame>) {
        let timeout = self.sdo_timeout_s;
        let node = self.nodes[idx].cfg.node_id;
        if let Some((_, deadline)) = &self.nodes[idx].in_flight {
            if now_s < *deadline {
                return;
            }
            let Some((job, _)) = self.nodes[idx].in_flight.take() else {
                return;
            };
            out.push(job.transfer.timeout_frame());
            self.finish_job(idx, job, Err(SdoError::Timeout));
        }
        let n = &mut self.nodes[idx];
        if let Some(job) = n.jobs.pop_front() {
            out.push(job.transfer.initiate_frame());
            n.in_flight = Some((job, now_s + timeout));
            return;
        }
        if n.phase == NodePhase::Configuring {
            n.phase = NodePhase::Running;
            n.running_since_s = Some(now_s);
            n.seen_operational = false;
            out.push(codec::nmt_frame(NmtCommand::Start, Some(node)));
            self.events.push(MasterEvent::Started { node });
        }
    }

    fn poll_heartbeat(&mut self, idx: usize, now_s: f64) {
        let n = &mut self.nodes[idx];
        let Some(last) = n.last_heartbeat_s else {
            return;
        };
        let silent_s = now_s - last;
        if !n.lost && silent_s > n.cfg.heartbeat_timeout_s {
            n.lost = true;
            self.events.push(MasterEvent::DriveLost {
                node: n.cfg.node_id,
                silent_s,
            });
        }
    }
}

#[cfg(test)]
#[path = "master_tests.rs"]
mod tests;
