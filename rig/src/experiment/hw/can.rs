//! The hardware backend's actuators: the spool and the three slider drives over CAN (CiA 402),
//! through the sans-I/O [`canopen::Master`] bound to a bus by [`CanopenDriver`].
//!
//! - **Plan** ([`CanPlan::new`], while the run is prepared): the `[can]` table must have a spool
//!   and a slider on each of rails 1, 2, 3 (else an error naming `can.node`). The spool's mode
//!   follows the experiment's controller: catenary → voltage demand → profile velocity (0x60FF);
//!   taut → torque demand → profile torque (0x6071). Role `spool` takes the run's mode; a pinned
//!   `spool_velocity` / `spool_torque` that cannot take the demand is an error naming
//!   `can.node[i].role`. The SYNC/RPDO cycle runs once per control tick (see [`sync_period_s`]).
//! - **Start-up** ([`CanActuators::start`], before tick 0): NMT, SDO set-up (0x6502, 0x1017,
//!   0x6060, PDO mappings), NMT start; once every drive is configured, enable operation on all,
//!   everything within `startup_timeout_ms`. Sliders hold their reported position and the spool gets 0 until the
//!   first tick, so nothing moves on enabling. A drive that does not come up fails the start
//!   ([`StartupFailure`]: node, role, phase, CiA 402 state, the SDO abort code if any), and the
//!   drives are left disabled.
//! - **Every tick** ([`CanActuators::tick`]): every frame received since the last tick is fed to
//!   the master (non-blocking, at most [`MAX_FRAMES_PER_TICK`]); setpoints are set — slider `r`
//!   from `slider_setpoints_m[r-1]` (m), the spool from the demand: `Voltage(v)` → velocity
//!   `v / volts_per_rad_s` (rad/s of the spool shaft), `Torque(t)` → torque `t` (N·m); the
//!   master is polled and its frames (RPDO1 per drive, then SYNC) are sent. Feedback: reel
//!   length = `length_offset_m + drum_radius_m · position_rad` (0x6064), line speed =
//!   `drum_radius_m · ω` (0x606C), motor current from 0x6078, sliders from their 0x6064.
//!   A demand of the other kind (the controlled stop's voltage hold on a torque-mode spool, or
//!   a torque demand on a velocity-mode spool) keeps the last torque, or commands 0 rad/s; a
//!   note says so once.
//! - **Faults**: a drive lost ([`Master::is_lost`]: heartbeat silence, garbage past the limit),
//!   in CiA 402 Fault, or whose heartbeat reports an NMT state other than operational (a reboot)
//!   raises one fault note naming the drive and why and sets `drive_fault`, which the
//!   supervisor turns into a controlled stop. A faulted drive is not reset (its power target
//!   becomes disabled); the drives still alive keep obeying the stop's setpoints.
//! - **End** ([`CanActuators::shut_down`], also on drop): the spool gets 0 and the sliders hold,
//!   then every drive is disabled (power target disabled: controlword 0x0000, disable voltage,
//!   towards switch on disabled) before the bus closes.
//!
//! Units: m, rad, s, N·m, A; positive spool velocity or torque pays out.

use std::time::{Duration, Instant};

use canopen::codec::{self, NmtState};
use canopen::master::{MasterConfigError, SdoError, StartupError};
use canopen::{
    Cia402State, DriveRole, DriveScaling, Master, MasterConfig, MasterEvent, Metres, NewtonMetres,
    NodeId, NodePhase, PowerTarget, RadPerS, Setpoint,
};

use super::super::seams::{Actuation, NoteKind, Readings, SpoolCommand};
use super::super::spec::ControllerKind;
use crate::link::can::config::{CanConfig, CanNodeConfig, RoleName};
use crate::link::can::memory::Disconnected;
use crate::link::can::slcan_bus::SlcanBusError;
use crate::link::can::socketcan_bus::SocketCanError;
use crate::link::can::{CanBus, CanFrame, CanopenDriver, MemoryBus, SlcanBus, SocketCanBus};
use crate::rt::{LatenessHistogram, Nanos};

/// Frames handled per tick at most (a flooding bus cannot hold the tick; the rest wait).
pub const MAX_FRAMES_PER_TICK: usize = 256;

/// How long the end-of-run sequence waits for the drives to report disabled.
pub const SHUTDOWN_TIMEOUT: Duration = Duration::from_millis(300);

/// The master's SYNC period for a control tick of `tick_period_s`: half the tick, so that every
/// tick's single poll finds the SYNC due and sends one RPDO set and one SYNC (the master
/// re-anchors its SYNC timer on the poll when it is late). The devices file's `sync_period_ms`
/// paces start-up only.
pub fn sync_period_s(tick_period_s: f64) -> f64 {
    0.5 * tick_period_s
}

/// The spool drive's mapping.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpoolMap {
    /// Node id.
    pub node: NodeId,
    /// Velocity (voltage demand) or torque mode.
    pub role: DriveRole,
    /// Back-EMF, V per rad/s of the spool shaft.
    pub volts_per_rad_s: f64,
    /// Tether metres per rad.
    pub drum_radius_m: f64,
    /// Paid-out length at position 0 (m).
    pub length_offset_m: f64,
    /// Unit scaling.
    pub scaling: DriveScaling,
}

/// One slider drive's mapping.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SliderMap {
    /// Node id.
    pub node: NodeId,
    /// Unit scaling (counts per m).
    pub scaling: DriveScaling,
}

/// The actuators' plan: which node does what, and the master's configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct CanPlan {
    /// The `[can]` table (the bus to open).
    pub config: CanConfig,
    /// The master's configuration (spool mode chosen, SYNC once per tick).
    pub master: MasterConfig,
    /// The spool.
    pub spool: SpoolMap,
    /// The sliders on rails 1, 2, 3.
    pub sliders: [SliderMap; 3],
    /// Time allowed for every drive to reach operation enabled.
    pub startup_timeout: Duration,
}

/// Why the plan was refused: the dotted key and the reason (the caller adds the file).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{key}: {reason}")]
pub struct PlanError {
    /// The key, e.g. `can.node[0].role`.
    pub key: String,
    /// Why.
    pub reason: String,
}

fn plan_error(key: impl Into<String>, reason: impl Into<String>) -> PlanError {
    PlanError {
        key: key.into(),
        reason: reason.into(),
    }
}

impl CanPlan {
    /// The plan for a run of `controller` at a control tick of `tick_period_s` (see the module
    /// docs). `config` has been validated.
    pub fn new(
        config: &CanConfig,
        controller: ControllerKind,
        tick_period_s: f64,
    ) -> Result<Self, PlanError> {
        let (index, spool) = config
            .nodes
            .iter()
            .enumerate()
            .find(|(_, n)| n.is_spool())
            .ok_or_else(|| {
                plan_error(
                    "can.node",
                    "no spool drive: add a [[can.node]] with role = \"spool\"",
                )
            })?;
        let mode = match controller {
            ControllerKind::Catenary => DriveRole::SpoolVelocity,
            ControllerKind::Taut => DriveRole::SpoolTorque,
        };
        check_pinned_role(index, spool.role, controller)?;
        let mut master = config
            .master_config_with_spool(mode)
            .map_err(|e| plan_error(e.key, e.reason))?;
        let sliders = [
            slider_map(config, 1)?,
            slider_map(config, 2)?,
            slider_map(config, 3)?,
        ];
        master.sync_period_s = sync_period_s(tick_period_s);
        Master::new(master.clone()).map_err(|e| plan_error("can", e.to_string()))?;
        Ok(CanPlan {
            config: config.clone(),
            master,
            spool: SpoolMap {
                node: node_id(index, spool)?,
                role: mode,
                volts_per_rad_s: spool.volts_per_rad_s(),
                drum_radius_m: spool.drum_radius_m(),
                length_offset_m: spool.length_offset_m(),
                scaling: spool.drive_scaling(),
            },
            sliders,
            startup_timeout: Duration::from_secs_f64(config.startup_timeout_ms / 1000.0),
        })
    }

    /// The role of `node` for messages: `spool` or `slider (rail r)`.
    pub fn describe(&self, node: NodeId) -> String {
        if node == self.spool.node {
            return "spool".into();
        }
        match self.sliders.iter().position(|s| s.node == node) {
            Some(i) => format!("slider (rail {})", i + 1),
            None => "drive".into(),
        }
    }

    fn nodes(&self) -> impl Iterator<Item = NodeId> + '_ {
        std::iter::once(self.spool.node).chain(self.sliders.iter().map(|s| s.node))
    }
}

/// The checked node id of `config.nodes[index]`.
fn node_id(index: usize, node: &CanNodeConfig) -> Result<NodeId, PlanError> {
    node.id()
        .map_err(|e| plan_error(format!("can.node[{index}].node_id"), e.to_string()))
}

/// The slider drive on `rail`, or an error naming `can.node`.
fn slider_map(config: &CanConfig, rail: u8) -> Result<SliderMap, PlanError> {
    let (index, node) = config
        .nodes
        .iter()
        .enumerate()
        .find(|(_, n)| n.role == RoleName::Slider && n.rail == Some(rail))
        .ok_or_else(|| {
            plan_error(
                "can.node",
                format!("no slider drive on rail {rail}: add a [[can.node]] with role = \"slider\", rail = {rail}"),
            )
        })?;
    Ok(SliderMap {
        node: node_id(index, node)?,
        scaling: node.drive_scaling(),
    })
}

fn check_pinned_role(
    index: usize,
    role: RoleName,
    controller: ControllerKind,
) -> Result<(), PlanError> {
    let key = format!("can.node[{index}].role");
    match (role, controller) {
        (RoleName::SpoolTorque, ControllerKind::Catenary) => Err(plan_error(
            key,
            "the catenary controller demands a voltage (profile velocity) but the spool is pinned \
             to \"spool_torque\": set role = \"spool\" (mode per run) or \"spool_velocity\"",
        )),
        (RoleName::SpoolVelocity, ControllerKind::Taut) => Err(plan_error(
            key,
            "the taut controller demands a torque (profile torque) but the spool is pinned to \
             \"spool_velocity\": set role = \"spool\" (mode per run) or \"spool_torque\"",
        )),
        _ => Ok(()),
    }
}

/// The start-up failure an event means, if any: the node and what went wrong.
fn startup_event_failure(e: &MasterEvent) -> Option<(NodeId, DriveStartupFault)> {
    match *e {
        MasterEvent::StartupFailed { node, error } => {
            Some((node, DriveStartupFault::Startup { error }))
        }
        MasterEvent::DriveLost { node, silent_s } => {
            Some((node, DriveStartupFault::Silent { silent_s }))
        }
        MasterEvent::DriveGarbage { node, malformed } => {
            Some((node, DriveStartupFault::Garbage { malformed }))
        }
        MasterEvent::StateChanged {
            node,
            to: Cia402State::Fault,
            ..
        } => Some((node, DriveStartupFault::Fault)),
        _ => None,
    }
}

/// A bus of any backend, so that the backend is one type.
pub enum AnyBus {
    /// An SLCAN adapter.
    Slcan(SlcanBus),
    /// A SocketCAN interface.
    SocketCan(SocketCanBus),
    /// An in-process bus (tests).
    Memory(MemoryBus),
}

/// A bus error of any backend: the backend's own error, which names its port or interface.
#[derive(Debug, thiserror::Error)]
pub enum AnyBusError {
    /// The SLCAN adapter (names its port).
    #[error(transparent)]
    Slcan(#[from] SlcanBusError),
    /// The SocketCAN interface (names it).
    #[error(transparent)]
    SocketCan(#[from] SocketCanError),
    /// The in-process bus.
    #[error(transparent)]
    Memory(#[from] Disconnected),
    /// The `[can]` table names neither `slcan` nor `socketcan`.
    #[error("[can] names no bus")]
    NoBus,
}

impl AnyBus {
    /// Opens the bus the `[can]` table names (`slcan` port at `bitrate`, or `socketcan`).
    pub fn open(config: &CanConfig) -> Result<Self, AnyBusError> {
        match (&config.slcan, &config.socketcan) {
            (Some(port), _) => Ok(AnyBus::Slcan(SlcanBus::open(port, config.bitrate)?)),
            (None, Some(iface)) => Ok(AnyBus::SocketCan(SocketCanBus::open(iface)?)),
            (None, None) => Err(AnyBusError::NoBus),
        }
    }
}

impl CanBus for AnyBus {
    type Error = AnyBusError;

    fn send(&mut self, frame: &CanFrame) -> Result<(), AnyBusError> {
        match self {
            AnyBus::Slcan(b) => Ok(b.send(frame)?),
            AnyBus::SocketCan(b) => Ok(b.send(frame)?),
            AnyBus::Memory(b) => Ok(b.send(frame)?),
        }
    }

    fn receive(&mut self, timeout: Duration) -> Result<Option<CanFrame>, AnyBusError> {
        match self {
            AnyBus::Slcan(b) => Ok(b.receive(timeout)?),
            AnyBus::SocketCan(b) => Ok(b.receive(timeout)?),
            AnyBus::Memory(b) => Ok(b.receive(timeout)?),
        }
    }
}

impl std::fmt::Debug for AnyBus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            AnyBus::Slcan(_) => "AnyBus::Slcan",
            AnyBus::SocketCan(_) => "AnyBus::SocketCan",
            AnyBus::Memory(_) => "AnyBus::Memory",
        })
    }
}

/// Why the drives did not come up; `E` is the bus's error.
#[derive(Debug, thiserror::Error)]
pub enum StartupFailure<E: std::error::Error + 'static = AnyBusError> {
    /// The master refused the plan's configuration.
    #[error("CAN start-up failed: {0}")]
    Config(#[from] MasterConfigError),
    /// The bus failed.
    #[error("CAN start-up failed: CAN bus: {0}")]
    Bus(#[source] E),
    /// One drive failed during start-up.
    #[error("CAN start-up failed: node {node} ({role}): {fault}")]
    Drive {
        /// The node.
        node: NodeId,
        /// What it does on the rig: `spool` or `slider (rail r)`.
        role: String,
        /// What went wrong.
        fault: DriveStartupFault,
    },
    /// Not every drive reached operation enabled in time.
    #[error(
        "CAN start-up failed: not every drive reached operation enabled within \
         startup_timeout_ms = {timeout_ms}: {}",
        list(.nodes)
    )]
    NotUp {
        /// The time allowed (ms).
        timeout_ms: u128,
        /// The drives that did not make it.
        nodes: Vec<NotUp>,
    },
}

/// What went wrong with one drive during start-up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DriveStartupFault {
    /// Its start-up SDOs failed or 0x6502 lacks the mode.
    #[error("start-up failed: {error}{}", abort_note(.error))]
    Startup {
        /// The master's reason.
        error: StartupError,
    },
    /// Its heartbeat stopped.
    #[error("no heartbeat for {silent_s:.3} s during start-up")]
    Silent {
        /// Seconds of silence.
        silent_s: f64,
    },
    /// It sent garbage past the limit.
    #[error("{malformed} undecodable frames during start-up")]
    Garbage {
        /// Undecodable frames counted.
        malformed: u64,
    },
    /// Its statusword says fault.
    #[error("CiA 402 fault during start-up")]
    Fault,
}

/// A drive that did not reach operation enabled in time.
#[derive(Debug, Clone, PartialEq)]
pub struct NotUp {
    /// The node.
    pub node: NodeId,
    /// `spool` or `slider (rail r)`.
    pub role: String,
    /// Its start-up phase.
    pub phase: NodePhase,
    /// Its last CiA 402 state (None before the first statusword).
    pub state: Option<Cia402State>,
}

impl std::fmt::Display for NotUp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let state = self.state.map_or("no statusword yet", Cia402State::name);
        write!(
            f,
            "node {} ({}): phase {:?}, CiA 402 state {state}",
            self.node, self.role, self.phase
        )
    }
}

fn list(nodes: &[NotUp]) -> String {
    let parts: Vec<String> = nodes.iter().map(NotUp::to_string).collect();
    parts.join("; ")
}

fn abort_note(error: &StartupError) -> String {
    match error {
        StartupError::Sdo {
            error: SdoError::Aborted(code),
            ..
        } => format!(" (SDO abort code 0x{:08X})", code.0),
        _ => String::new(),
    }
}

/// The spool and slider drives, started (see the module docs).
pub struct CanActuators<B: CanBus> {
    driver: CanopenDriver<B>,
    plan: CanPlan,
    /// Per node (spool, rails 1..3): a fault was reported.
    faulted: [bool; 4],
    last_torque_nm: Option<f64>,
    mismatch_noted: bool,
    latency: LatenessHistogram,
    shut: bool,
    /// The first bus error (the bus has failed; later ones are not noted).
    bus_error: Option<B::Error>,
}

impl<B: CanBus> std::fmt::Debug for CanActuators<B> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CanActuators")
            .field("plan", &self.plan)
            .field("faulted", &self.faulted)
            .finish_non_exhaustive()
    }
}

/// What a tick needs besides the command: the clock for the latency figure.
#[derive(Debug, Clone, Copy)]
pub struct TickStamp<'a> {
    /// The monotonic receive time of the newest surrogate datagram taken this tick.
    pub newest_datagram_ns: Option<Nanos>,
    /// The run's monotonic clock (the receivers' clock).
    pub clock: &'a crate::rt::MonotonicClock,
}

impl<B: CanBus> CanActuators<B> {
    /// Starts every drive on `bus` (see the module docs). Notes (e.g. the SYNC period) go to
    /// `note`. On failure the drives are disabled and the bus is closed.
    pub fn start(
        bus: B,
        plan: &CanPlan,
        note: &mut dyn FnMut(NoteKind, &str),
    ) -> Result<Self, StartupFailure<B::Error>> {
        let master = Master::new(plan.master.clone())?;
        let mut me = CanActuators {
            driver: CanopenDriver::new(bus, master),
            plan: plan.clone(),
            faulted: [false; 4],
            last_torque_nm: None,
            mismatch_noted: false,
            latency: LatenessHistogram::new(),
            shut: false,
            bus_error: None,
        };
        note(
            NoteKind::Info,
            &format!(
                "CAN: spool node {} in {:?}, sliders nodes {}/{}/{} on rails 1/2/3; SYNC once per \
                 control tick",
                plan.spool.node,
                plan.spool.role,
                plan.sliders[0].node,
                plan.sliders[1].node,
                plan.sliders[2].node
            ),
        );
        match me.bring_up() {
            Ok(()) => Ok(me),
            Err(e) => {
                me.shut_down();
                Err(e)
            }
        }
    }

    fn bring_up(&mut self) -> Result<(), StartupFailure<B::Error>> {
        self.driver.start().map_err(StartupFailure::Bus)?;
        let nodes: Vec<NodeId> = self.plan.nodes().collect();
        let end = Instant::now() + self.plan.startup_timeout;
        // Enable only once every drive is configured: a drive that fails leaves all disabled.
        let mut enabling = false;
        while Instant::now() < end {
            let events = self
                .driver
                .run_for(Duration::from_millis(2))
                .map_err(StartupFailure::Bus)?;
            for e in &events {
                if let Some((node, fault)) = startup_event_failure(e) {
                    return Err(StartupFailure::Drive {
                        node,
                        role: self.plan.describe(node),
                        fault,
                    });
                }
            }
            let m = self.driver.master();
            if !enabling
                && nodes
                    .iter()
                    .all(|&n| m.phase(n) == Some(NodePhase::Running))
            {
                enabling = true;
                for &n in &nodes {
                    m.set_power_target(n, PowerTarget::Enabled);
                }
            }
            if nodes
                .iter()
                .all(|&n| m.state(n) == Some(Cia402State::OperationEnabled))
            {
                return Ok(());
            }
        }
        Err(self.not_up(&nodes))
    }

    fn not_up(&mut self, nodes: &[NodeId]) -> StartupFailure<B::Error> {
        let m = self.driver.master();
        let nodes = nodes
            .iter()
            .filter(|&&n| m.state(n) != Some(Cia402State::OperationEnabled))
            .map(|&node| NotUp {
                node,
                role: self.plan.describe(node),
                phase: m.phase(node).unwrap_or(NodePhase::Idle),
                state: m.state(node),
            })
            .collect();
        StartupFailure::NotUp {
            timeout_ms: self.plan.startup_timeout.as_millis(),
            nodes,
        }
    }

    /// One whole tick (see the module docs): [`CanActuators::receive`] then
    /// [`CanActuators::send`], then the readings again. The hw backend calls the halves apart
    /// (receive in `advance`, send in `actuate`); tests and benches use this. Fault notes go to
    /// `note`. Allocation-free unless a note is raised.
    pub fn tick(
        &mut self,
        command: &Actuation,
        stamp: TickStamp<'_>,
        out: &mut Readings,
        note: &mut dyn FnMut(NoteKind, &str),
    ) {
        self.receive(out, note);
        self.send(command, stamp, note);
        self.fill_readings(out);
    }

    /// The receiving half of a tick: feeds received frames to the master, raises fault notes,
    /// fills the reel and slider readings. Allocation-free unless a note is raised.
    pub fn receive(&mut self, out: &mut Readings, note: &mut dyn FnMut(NoteKind, &str)) {
        if let Err(e) = self.driver.receive_pending(MAX_FRAMES_PER_TICK) {
            self.bus_failed(e, note);
        }
        self.check_events(note);
        self.check_nodes(note);
        self.fill_readings(out);
    }

    /// The sending half of a tick: sets the setpoints, sends the RPDOs and SYNC, and records the
    /// datagram-to-command latency when the spool's RPDO went out.
    pub fn send(
        &mut self,
        command: &Actuation,
        stamp: TickStamp<'_>,
        note: &mut dyn FnMut(NoteKind, &str),
    ) {
        self.set_setpoints(command, note);
        let spool_rpdo = codec::rpdo_cob_id(1, self.plan.spool.node);
        let mut spool_sent = false;
        if let Err(e) = self.driver.poll_and_send(|f| {
            spool_sent |= f.cob_id() == Some(spool_rpdo);
        }) {
            self.bus_failed(e, note);
        }
        if spool_sent && let Some(t) = stamp.newest_datagram_ns {
            use crate::rt::Clock as _;
            self.latency.record(stamp.clock.now().saturating_sub(t));
        }
    }

    fn bus_failed(&mut self, why: B::Error, note: &mut dyn FnMut(NoteKind, &str)) {
        if self.bus_error.is_none() {
            note(NoteKind::Fault, &format!("CAN bus failed: {why}"));
            self.bus_error = Some(why);
        }
    }

    fn slot(&self, node: NodeId) -> Option<usize> {
        self.plan.nodes().position(|n| n == node)
    }

    fn fault(&mut self, node: NodeId, why: &str, note: &mut dyn FnMut(NoteKind, &str)) {
        let Some(i) = self.slot(node) else { return };
        if self.faulted[i] {
            return;
        }
        self.faulted[i] = true;
        // Never reset a fault mid-run: the drive stays where it is; the run stops.
        self.driver
            .master()
            .set_power_target(node, PowerTarget::Disabled);
        note(
            NoteKind::Fault,
            &format!("drive node {node} ({}): {why}", self.plan.describe(node)),
        );
    }

    fn check_events(&mut self, note: &mut dyn FnMut(NoteKind, &str)) {
        let events = self.driver.master().drain_events();
        for e in events {
            match e {
                MasterEvent::DriveLost { node, silent_s } => self.fault(
                    node,
                    &format!("lost: no heartbeat for {silent_s:.3} s"),
                    note,
                ),
                MasterEvent::DriveGarbage { node, malformed } => self.fault(
                    node,
                    &format!("lost: {malformed} undecodable frames (past malformed_limit)"),
                    note,
                ),
                MasterEvent::DriveRebooted { node } => {
                    self.fault(node, "rebooted (a boot-up heartbeat while running)", note)
                }
                MasterEvent::StateChanged {
                    node,
                    to: Cia402State::Fault | Cia402State::FaultReactionActive,
                    ..
                } => self.fault(node, "CiA 402 fault (statusword)", note),
                MasterEvent::NmtChanged { node, state } if state != NmtState::Operational => self
                    .fault(
                        node,
                        &format!("NMT state {state:?} in its heartbeat (rebooted or stopped)"),
                        note,
                    ),
                MasterEvent::Emergency { node, emcy } => {
                    note(
                        NoteKind::Info,
                        &format!(
                            "drive node {node} ({}): emergency {emcy}",
                            self.plan.describe(node)
                        ),
                    );
                }
                _ => {}
            }
        }
    }

    fn check_nodes(&mut self, note: &mut dyn FnMut(NoteKind, &str)) {
        for i in 0..4 {
            let node = if i == 0 {
                self.plan.spool.node
            } else {
                self.plan.sliders[i - 1].node
            };
            if !self.faulted[i] && self.driver.master().is_lost(node) {
                self.fault(node, "lost (the master declared it lost)", note);
            }
        }
    }

    fn set_setpoints(&mut self, command: &Actuation, note: &mut dyn FnMut(NoteKind, &str)) {
        let spool = self.plan.spool;
        let setpoint = match (spool.role, command.spool) {
            (DriveRole::SpoolTorque, SpoolCommand::Torque { newton_metres: t }) => {
                self.last_torque_nm = Some(t);
                Setpoint::Torque(NewtonMetres(t))
            }
            // The runner's demand before the controller's first step is Voltage(0): 0 N·m.
            (DriveRole::SpoolTorque, SpoolCommand::Voltage { .. })
                if self.last_torque_nm.is_none() =>
            {
                Setpoint::Torque(NewtonMetres(0.0))
            }
            (DriveRole::SpoolTorque, SpoolCommand::Voltage { .. }) => {
                self.note_mismatch(
                    "a voltage demand (controlled-stop hold or tension pay-out) on the torque-mode \
                     spool: the last torque is kept",
                    note,
                );
                Setpoint::Torque(NewtonMetres(self.last_torque_nm.unwrap_or(0.0)))
            }
            (_, SpoolCommand::Voltage { volts: v }) => {
                Setpoint::Velocity(RadPerS(v / spool.volts_per_rad_s))
            }
            (_, SpoolCommand::Torque { .. }) => {
                self.note_mismatch(
                    "a torque demand on the velocity-mode spool: 0 rad/s is commanded",
                    note,
                );
                Setpoint::Velocity(RadPerS(0.0))
            }
        };
        let sliders = self.plan.sliders;
        let targets = std::iter::once((spool.node, setpoint)).chain(
            sliders
                .iter()
                .zip(command.slider_setpoints_m)
                .map(|(s, x)| (s.node, Setpoint::Position(Metres(x)))),
        );
        for (node, setpoint) in targets {
            // The plan maps every node to its role, so a refusal is a bug: stop the run.
            if let Err(e) = self.driver.master().set_setpoint(node, setpoint) {
                self.fault(node, &format!("setpoint refused: {e}"), note);
            }
        }
    }

    fn note_mismatch(&mut self, what: &str, note: &mut dyn FnMut(NoteKind, &str)) {
        if !self.mismatch_noted {
            self.mismatch_noted = true;
            note(NoteKind::Info, what);
        }
    }

    fn fill_readings(&mut self, out: &mut Readings) {
        let spool = self.plan.spool;
        let sliders = self.plan.sliders;
        let any_fault = self.faulted.iter().any(|&f| f) || self.bus_error.is_some();
        let m = self.driver.master();
        if let Some(fb) = m.feedback(spool.node) {
            let s = spool.scaling;
            out.reel.length_m = spool.length_offset_m
                + spool.drum_radius_m * s.counts_to_position(fb.position_counts);
            out.reel.spool_speed_mps = spool.drum_radius_m * s.units_to_velocity(fb.velocity_units);
            out.reel.motor_current_a = s.per_mille_to_current(fb.current_per_mille);
        }
        // No wire carries the guide-arm angle (DESIGN.md's device table): not measured.
        // The guide-arm angle γ has no wire: absent.
        out.reel.departure_angle_rad = None;
        out.reel.drive_fault = any_fault || m.state(spool.node) == Some(Cia402State::Fault);
        for (x, s) in out.sliders_m.iter_mut().zip(sliders) {
            if let Some(fb) = m.feedback(s.node) {
                *x = s.scaling.counts_to_position(fb.position_counts);
            }
        }
    }

    /// The latency from the newest surrogate datagram taken in a tick to the spool RPDO sent in
    /// it, over the run so far.
    pub fn latency(&self) -> &LatenessHistogram {
        &self.latency
    }

    /// Whether a fault was raised (a drive lost or faulted, or the bus failed).
    pub fn faulted(&self) -> bool {
        self.faulted.iter().any(|&f| f) || self.bus_error.is_some()
    }

    /// The master (tests, diagnostics).
    pub fn master(&mut self) -> &mut Master {
        self.driver.master()
    }

    /// The end-of-run sequence (see the module docs); idempotent, ignores bus errors.
    pub fn shut_down(&mut self) {
        if self.shut {
            return;
        }
        self.shut = true;
        let nodes: Vec<NodeId> = self.plan.nodes().collect();
        let m = self.driver.master();
        m.hold_all();
        for &n in &nodes {
            m.set_power_target(n, PowerTarget::Disabled);
        }
        let end = Instant::now() + SHUTDOWN_TIMEOUT;
        while Instant::now() < end {
            if self.driver.run_for(Duration::from_millis(2)).is_err() {
                return;
            }
            let m = self.driver.master();
            let settled = nodes.iter().all(|&n| {
                m.is_lost(n)
                    || !matches!(
                        m.state(n),
                        Some(
                            Cia402State::OperationEnabled
                                | Cia402State::SwitchedOn
                                | Cia402State::ReadyToSwitchOn
                                | Cia402State::QuickStopActive
                        )
                    )
            });
            if settled {
                // One more cycle so that the last disable is also on the wire after the answer.
                let _ = self.driver.run_for(Duration::from_millis(2));
                return;
            }
        }
    }
}

impl<B: CanBus> Drop for CanActuators<B> {
    fn drop(&mut self) {
        self.shut_down();
    }
}
