//! The four CiA 402 drives of the rig on an SLCAN pseudo-terminal: node 1 the spool (profile
//! velocity or profile torque, 0x6502 = pv | tq), nodes 2, 3, 4 the sliders on rails 1, 2, 3
//! (cyclic synchronous position, 0x6502 = csp). Each is a [`SimDrive`]; the host (`rig run
//! --backend hw`, or any SLCAN host) opens the pty's slave as its adapter.
//!
//! Every plant tick ([`CanNodes::service`], before the simulation advances):
//! 1. the drives' actual values are set from the plant's present state ([`DriveState`]):
//!    spool 0x6064 = absolute counts of the paid-out length (length / drum radius · counts per
//!    rad, so `length_offset_m = 0`), 0x606C spool speed, 0x6077 torque, 0x6078 current; sliders
//!    0x6064 slider position counts, 0x606C slider speed; the statusword shows Fault while the
//!    plant's drive is faulted;
//! 2. the host's bytes are read without blocking and interpreted by the [`SlcanAdapter`]; every
//!    frame goes to every drive (SDO, NMT, RPDO, SYNC → TPDOs with the values of step 1);
//! 3. the drives' heartbeats are due on source time;
//! 4. their answers are written back as `t…\r` lines (while the host has the channel open;
//!    a full pty drops bytes and counts them, never blocks);
//! 5. at each SYNC the commands are latched ([`DriveCommands`]): a slider in operation enabled
//!    ramps linearly from its present set-point to its 0x607A target over one interpolation
//!    period (the SYNC period, 10 ms: what a CSP drive does between set-points, and what the
//!    lock-step plant does between ticks); the spool by 0x6060: profile velocity (3) → target
//!    speed 0x60FF, profile torque (4) → target torque 0x6071. A drive not in operation enabled
//!    (or not NMT operational) holds at once, without waiting for a SYNC.
//!
//! Scaling ([`DriveUnits::for_plant`], written into the devices file as is): units at the spool
//! shaft (the plant's gearbox is inside the "drive"). Spool counts per rad = the plant's encoder
//! counts per revolution / 2π (so the position is the plant's own encoder reading); velocity in
//! SmartMotor Class 5 units (counts/s × 65536/8000); torque and current per mille of a rated
//! 1 N·m and 1 A (per mille = mN·m and mA: ±32.8 N·m / A range, covers the plant's 10 N·m /
//! 10 A). Sliders 1 000 000 counts per metre (1 µm), velocity in counts/s.

use std::io;

use canopen::codec::{self, CobKind};
use canopen::sim::{SimDrive, SimFeedback};
use canopen::{CanFrame, DriveScaling, NodeId, OperationMode};
use serde::Serialize;

use super::source::{DriveCommands, DriveState, SliderTarget, SpoolTarget};
use super::wires::Pty;
use crate::link::can::config::{CanConfig, CanNodeConfig, RoleName};
use crate::link::can::slcan_adapter::{AdapterStats, SlcanAdapter};
use crate::plant::PlantConfig;

/// The spool drive's node id.
pub const SPOOL_NODE: NodeId = NodeId::new_const(1);
/// The slider drives' node ids, rails 1, 2, 3.
pub const SLIDER_NODES: [NodeId; 3] = [
    NodeId::new_const(2),
    NodeId::new_const(3),
    NodeId::new_const(4),
];
/// The bitrate written into the devices file (a pty has none; the host's `S` code is accepted).
pub const BITRATE: u32 = 500_000;
/// The SYNC period written into the devices file, and the CSP interpolation period (ms).
pub const SYNC_PERIOD_MS: f64 = 10.0;
/// The drives' producer heartbeat before a master writes 0x1017 (ms), and the devices file's.
pub const HEARTBEAT_MS: u16 = 50;
/// Slider encoder counts per metre.
pub const SLIDER_COUNTS_PER_M: f64 = 1.0e6;
/// The spool drive's rated torque at the spool shaft (N·m): 1000 per mille.
pub const SPOOL_RATED_TORQUE_NM: f64 = 1.0;
/// The spool drive's rated current (A): 1000 per mille.
pub const SPOOL_RATED_CURRENT_A: f64 = 1.0;

/// The drives' unit scaling and the spool's conversions, one set for drives and devices file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveUnits {
    /// Spool drive (per rad of the spool shaft).
    pub spool: DriveScaling,
    /// Slider drives (per m of slider travel).
    pub slider: DriveScaling,
    /// Back-EMF at the spool shaft, V per rad/s (the plant motor's K · gear ratio).
    pub volts_per_rad_s: f64,
    /// Drum radius (m).
    pub drum_radius_m: f64,
}

impl DriveUnits {
    /// The scaling for `plant` (see the module docs).
    pub fn for_plant(plant: &PlantConfig) -> Self {
        let counts_per_rad =
            f64::from(plant.reel_sensors.encoder_counts_per_rev) / std::f64::consts::TAU;
        DriveUnits {
            spool: DriveScaling {
                counts_per_unit: counts_per_rad,
                velocity_units_per_unit_s: counts_per_rad
                    * canopen::scaling::SMARTMOTOR_VELOCITY_UNITS_PER_COUNT_S,
                rated_torque_nm: SPOOL_RATED_TORQUE_NM,
                rated_current_a: SPOOL_RATED_CURRENT_A,
            },
            slider: DriveScaling::linear(SLIDER_COUNTS_PER_M),
            volts_per_rad_s: plant.motor.spool_torque_constant_nm_per_a(),
            drum_radius_m: plant.reel.drum_radius_m,
        }
    }
}

fn per_mille(value: f64, rated: f64) -> i16 {
    let v = (value / rated * 1000.0).round();
    if v.is_nan() {
        0
    } else {
        v.clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16
    }
}

/// What went over the CAN pty.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct CanCounters {
    /// The adapter's counters (commands, frames in/out, refused, errors, malformed).
    pub adapter: AdapterStats,
    /// SYNC frames received.
    pub syncs: u64,
    /// Bytes dropped because the pty was full (nobody reading).
    pub pty_dropped_bytes: u64,
}

/// The four drives behind an SLCAN adapter, pure over bytes (the pty is [`CanNodes`]).
#[derive(Debug, Clone)]
pub struct DriveBus {
    adapter: SlcanAdapter,
    drives: [SimDrive; 4],
    units: DriveUnits,
    interpolation_s: f64,
    rx: Vec<CanFrame>,
    tx: Vec<CanFrame>,
    commands: DriveCommands,
    syncs: u64,
}

impl DriveBus {
    /// The four drives, pre-operational, switch on disabled, heartbeat every [`HEARTBEAT_MS`].
    pub fn new(units: DriveUnits) -> Self {
        let supported_spool = OperationMode::ProfileVelocity.supported_bit()
            | OperationMode::ProfileTorque.supported_bit();
        let csp = OperationMode::CyclicSyncPosition.supported_bit();
        let mut drives = [
            SimDrive::new(SPOOL_NODE, supported_spool),
            SimDrive::new(SLIDER_NODES[0], csp),
            SimDrive::new(SLIDER_NODES[1], csp),
            SimDrive::new(SLIDER_NODES[2], csp),
        ];
        for d in &mut drives {
            d.od.insert((0x1017, 0), u32::from(HEARTBEAT_MS));
            d.set_feedback(&SimFeedback::default());
        }
        DriveBus {
            adapter: SlcanAdapter::new(),
            drives,
            units,
            interpolation_s: SYNC_PERIOD_MS / 1000.0,
            rx: Vec::with_capacity(64),
            tx: Vec::with_capacity(64),
            commands: DriveCommands::default(),
            syncs: 0,
        }
    }

    /// The drive with node id `node`.
    pub fn drive(&self, node: NodeId) -> Option<&SimDrive> {
        self.drives.iter().find(|d| d.id == node)
    }

    /// The scaling.
    pub fn units(&self) -> &DriveUnits {
        &self.units
    }

    /// The adapter's counters and the SYNC count.
    pub fn counters(&self) -> CanCounters {
        CanCounters {
            adapter: self.adapter.stats(),
            syncs: self.syncs,
            pty_dropped_bytes: 0,
        }
    }

    /// One tick at source time `now_s` (see the module docs): `input` is what the host wrote,
    /// answers and frames for the host are appended to `output`. Returns the commands.
    pub fn service(
        &mut self,
        now_s: f64,
        state: &DriveState,
        input: &[u8],
        output: &mut Vec<u8>,
    ) -> DriveCommands {
        self.set_feedback(state);
        self.rx.clear();
        self.adapter.feed(input, &mut self.rx, output);
        for i in 0..self.rx.len() {
            let frame = self.rx[i];
            for d in &mut self.drives {
                d.handle(&frame, &mut self.tx);
            }
            if codec::classify(&frame) == CobKind::Sync {
                self.syncs += 1;
                self.latch(now_s, state);
            }
        }
        for d in &mut self.drives {
            d.tick(now_s, &mut self.tx);
        }
        for f in self.tx.drain(..) {
            self.adapter.encode(&f, output);
        }
        self.brake_disabled();
        self.commands
    }

    fn set_feedback(&mut self, s: &DriveState) {
        let u = &self.units;
        let spool = SimFeedback {
            position_counts: u.spool.position_to_counts(s.spool_position_rad),
            velocity_units: u.spool.velocity_to_units(s.spool_speed_rad_s),
            torque_per_mille: u.spool.torque_to_per_mille(s.spool_torque_nm),
            current_per_mille: per_mille(s.spool_current_a, u.spool.rated_current_a),
        };
        self.drives[0].set_feedback(&spool);
        self.drives[0].set_fault(s.spool_fault);
        for i in 0..3 {
            let slider = SimFeedback {
                position_counts: u.slider.position_to_counts(s.sliders_m[i]),
                velocity_units: u.slider.velocity_to_units(s.slider_speeds_mps[i]),
                torque_per_mille: 0,
                current_per_mille: 0,
            };
            self.drives[i + 1].set_feedback(&slider);
            self.drives[i + 1].set_fault(s.slider_faults[i]);
        }
    }

    /// A SYNC: the drives act on their set-points from now on.
    fn latch(&mut self, now_s: f64, state: &DriveState) {
        let spool = &self.drives[0];
        let t = spool.targets();
        self.commands.spool = match t.mode {
            _ if !spool.is_enabled() => SpoolTarget::Hold,
            3 => SpoolTarget::Velocity(self.units.spool.units_to_velocity(t.velocity_units)),
            4 => SpoolTarget::Torque(self.units.spool.per_mille_to_torque(t.torque_per_mille)),
            _ => SpoolTarget::Hold,
        };
        for i in 0..3 {
            let d = &self.drives[i + 1];
            let previous = self.commands.sliders[i];
            self.commands.sliders[i] = if d.is_enabled() && d.targets().mode == 8 {
                SliderTarget::Ramp {
                    from_m: previous.at(now_s).unwrap_or(state.sliders_m[i]),
                    to_m: self
                        .units
                        .slider
                        .counts_to_position(d.targets().position_counts),
                    start_s: now_s,
                    duration_s: self.interpolation_s,
                }
            } else {
                SliderTarget::Hold
            };
        }
    }

    fn brake_disabled(&mut self) {
        if !self.drives[0].is_enabled() {
            self.commands.spool = SpoolTarget::Hold;
        }
        for i in 0..3 {
            if !self.drives[i + 1].is_enabled() {
                self.commands.sliders[i] = SliderTarget::Hold;
            }
        }
    }

    /// The `[can]` section of the devices file for an adapter at `slcan_path`.
    pub fn devices_section(&self, slcan_path: &str) -> CanConfig {
        let u = &self.units;
        let node = |id: NodeId, role, rail, s: &DriveScaling| CanNodeConfig {
            node_id: id.get(),
            role,
            rail,
            counts_per_unit: Some(s.counts_per_unit),
            velocity_units_per_unit_s: Some(s.velocity_units_per_unit_s),
            rated_torque_nm: Some(s.rated_torque_nm),
            rated_current_a: Some(s.rated_current_a),
            volts_per_rad_s: None,
            drum_radius_m: None,
            length_offset_m: None,
            heartbeat_ms: HEARTBEAT_MS,
            heartbeat_timeout_ms: 3.0 * f64::from(HEARTBEAT_MS),
        };
        let mut nodes = vec![CanNodeConfig {
            volts_per_rad_s: Some(u.volts_per_rad_s),
            drum_radius_m: Some(u.drum_radius_m),
            length_offset_m: Some(0.0),
            ..node(SPOOL_NODE, RoleName::Spool, None, &u.spool)
        }];
        for (rail, id) in (1u8..=3).zip(SLIDER_NODES) {
            nodes.push(node(id, RoleName::Slider, Some(rail), &u.slider));
        }
        CanConfig {
            slcan: Some(slcan_path.to_owned()),
            socketcan: None,
            bitrate: BITRATE,
            sync_period_ms: SYNC_PERIOD_MS,
            sdo_timeout_ms: 200.0,
            malformed_limit: 100,
            startup_timeout_ms: 3000.0,
            nodes,
        }
    }
}

/// The drives on their pseudo-terminal.
pub struct CanNodes {
    bus: DriveBus,
    pty: Pty,
    input: Box<[u8; 4096]>,
    output: Vec<u8>,
    dropped: u64,
}

impl std::fmt::Debug for CanNodes {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CanNodes")
            .field("slcan", &self.pty.path)
            .finish()
    }
}

impl CanNodes {
    /// Opens the pseudo-terminal.
    pub fn open(units: DriveUnits) -> io::Result<Self> {
        Ok(CanNodes {
            bus: DriveBus::new(units),
            pty: Pty::open()?,
            input: Box::new([0; 4096]),
            output: Vec::with_capacity(4096),
            dropped: 0,
        })
    }

    /// The slave's path (what the host opens).
    pub fn path(&self) -> &str {
        &self.pty.path
    }

    /// The drives.
    pub fn bus(&self) -> &DriveBus {
        &self.bus
    }

    /// Reads everything the host wrote, serves the drives, writes their answers.
    pub fn service(&mut self, now_s: f64, state: &DriveState) -> DriveCommands {
        self.output.clear();
        let commands = loop {
            let n = self.pty.read_available(&mut self.input[..]);
            let commands = self
                .bus
                .service(now_s, state, &self.input[..n], &mut self.output);
            if n < self.input.len() {
                break commands;
            }
        };
        if !self.output.is_empty() {
            self.dropped += self.pty.write_or_drop(&self.output);
        }
        commands
    }

    /// The counters so far.
    pub fn counters(&self) -> CanCounters {
        CanCounters {
            pty_dropped_bytes: self.dropped,
            ..self.bus.counters()
        }
    }

    /// The devices file's `[can]` section for this pty.
    pub fn devices_section(&self) -> CanConfig {
        self.bus.devices_section(&self.pty.path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::can::slcan::{SlcanDecoder, SlcanLine, encode_frame};
    use crate::plant_process::{PlantSource, SampleSource, SensorBatch};
    use crate::rigfile::RigConfig;
    use canopen::{
        Cia402State, DriveRole, Master, Metres, NewtonMetres, PowerTarget, RadPerS, Setpoint,
    };

    fn bus() -> DriveBus {
        DriveBus::new(DriveUnits::for_plant(&PlantConfig::default()))
    }

    #[test]
    fn scripted_bytes_in_exact_bytes_out() {
        let mut b = bus();
        let state = DriveState::default();
        let mut out = Vec::new();
        // Closed: a frame is refused; the heartbeats due at t = 0 are on the bus, not on the
        // host's line.
        b.service(0.0, &state, b"t60184000100000000000\r", &mut out);
        assert_eq!(out, b"\x07");
        out.clear();
        // Open, then an SDO read of 0x1000 from node 1: ok, ok, queued, the answer.
        b.service(0.001, &state, b"S6\rO\rt60184000100000000000\r", &mut out);
        let expected: &[u8] = b"\r\rz\rt58184300100092010200\r";
        assert_eq!(
            String::from_utf8_lossy(&out),
            String::from_utf8_lossy(expected)
        );
        out.clear();
        // Garbage: a bell each, counted; heartbeats not due yet.
        b.service(0.002, &state, b"xyz\rt12\r", &mut out);
        assert_eq!(out, b"\x07\x07");
        let c = b.counters();
        assert_eq!(c.adapter.malformed, 2);
        assert_eq!(c.adapter.frames_refused, 1);
        assert_eq!(c.adapter.frames_in, 1);
        assert_eq!(c.adapter.frames_out, 1);
        // 50 ms after the first: the next heartbeats (pre-operational), now on the line.
        out.clear();
        b.service(0.051, &state, b"", &mut out);
        assert_eq!(out, b"t70117F\rt70217F\rt70317F\rt70417F\r");
    }

    #[test]
    fn the_devices_section_validates_and_round_trips() {
        use crate::config::Validate;
        let b = bus();
        let c = b.devices_section("/dev/pts/99");
        c.validate().unwrap();
        let spool = c.spool().unwrap();
        assert_eq!(spool.drive_scaling(), b.units().spool);
        assert_eq!(spool.volts_per_rad_s(), 1.0, "K 0.1 V·s/rad × 10:1");
        assert_eq!(c.slider(2).unwrap().node_id, 3);
        let text = toml::to_string(&c).unwrap();
        let back: CanConfig = toml::from_str(&text).unwrap();
        assert_eq!(back, c);
    }

    fn plant() -> PlantSource {
        let path =
            std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../profiles/rig.toml"));
        let rig = RigConfig::load(path).unwrap();
        PlantSource::new(&rig.mechanism(path).unwrap(), &rig.plant, 5).unwrap()
    }

    /// Our master ↔ SLCAN bytes ↔ the drives ↔ the plant, on simulated time (1 ms steps).
    struct Loop {
        master: Master,
        bus: DriveBus,
        source: PlantSource,
        decoder: SlcanDecoder,
        t_s: f64,
    }

    impl Loop {
        fn new(spool: DriveRole) -> Self {
            let b = bus();
            let config = b
                .devices_section("pty")
                .master_config_with_spool(spool)
                .unwrap();
            let mut master = Master::new(config).unwrap();
            let mut frames = Vec::new();
            master.start(0.0, &mut frames);
            let mut l = Loop {
                master,
                bus: b,
                source: plant(),
                decoder: SlcanDecoder::new(),
                t_s: 0.0,
            };
            let mut out = Vec::new();
            l.bus
                .service(0.0, &DriveState::default(), b"S6\rO\r", &mut out);
            l.exchange(&frames);
            l
        }

        fn exchange(&mut self, frames: &[CanFrame]) {
            let mut bytes = Vec::new();
            for f in frames {
                encode_frame(f, &mut bytes);
            }
            let state = self.source.drive_state().unwrap();
            let mut out = Vec::new();
            let commands = self.bus.service(self.t_s, &state, &bytes, &mut out);
            self.source.command_drives(&commands);
            let mut received = Vec::new();
            self.decoder.feed(&out, |l| {
                if let SlcanLine::Frame(f, _) = l {
                    received.push(f)
                }
            });
            for f in received {
                self.master.handle_frame(self.t_s, &f);
            }
        }

        fn run(&mut self, seconds: f64) {
            let mut batch = SensorBatch::default();
            for _ in 0..(seconds * 1000.0).round() as u64 {
                let mut frames = Vec::new();
                self.master.poll(self.t_s, &mut frames);
                self.exchange(&frames);
                batch.clear();
                self.source.advance(0.001, &mut batch).unwrap();
                self.t_s += 0.001;
            }
        }

        fn enable_all(&mut self) {
            for n in [
                SPOOL_NODE,
                SLIDER_NODES[0],
                SLIDER_NODES[1],
                SLIDER_NODES[2],
            ] {
                self.master.set_power_target(n, PowerTarget::Enabled);
            }
            self.run(0.5);
            for n in [
                SPOOL_NODE,
                SLIDER_NODES[0],
                SLIDER_NODES[1],
                SLIDER_NODES[2],
            ] {
                assert_eq!(
                    self.master.state(n),
                    Some(Cia402State::OperationEnabled),
                    "node {n}"
                );
            }
        }

        fn length_m(&self) -> f64 {
            let f = self.master.feedback(SPOOL_NODE).unwrap();
            let u = self.bus.units();
            u.spool.counts_to_position(f.position_counts) * u.drum_radius_m
        }
    }

    #[test]
    fn the_master_drives_sliders_and_spool_speed_through_the_frames() {
        let mut l = Loop::new(DriveRole::SpoolVelocity);
        let start = l.source.plant().truth().sliders_m;
        let length0 = l.source.plant().truth().length_m;
        // Before enabling, the feedback is the plant's state.
        l.run(0.3);
        assert!((l.length_m() - length0).abs() < 1e-3);
        l.enable_all();
        let targets = [start[0] + 0.05, start[1] - 0.03, start[2] + 0.02];
        for (i, t) in targets.iter().enumerate() {
            l.master
                .set_setpoint(SLIDER_NODES[i], Setpoint::Position(Metres(*t)))
                .unwrap();
        }
        let omega = 0.5;
        l.master
            .set_setpoint(SPOOL_NODE, Setpoint::Velocity(RadPerS(omega)))
            .unwrap();
        l.run(1.0);
        let (len_a, t_a) = (l.length_m(), l.t_s);
        l.run(1.0);
        let (len_b, t_b) = (l.length_m(), l.t_s);
        let truth = l.source.plant().truth();
        for (got, want) in truth.sliders_m.iter().zip(targets) {
            assert!((got - want).abs() < 1e-4, "{got} vs {want}: {truth:?}");
        }
        // Voltage mode without a speed loop: ω = V/K − R·i/K, V = K·ω_target (K = 1 V·s/rad).
        let current_a = truth.motor_current_a;
        let expected = omega - 0.6 * current_a;
        let measured = (len_b - len_a) / (t_b - t_a) / 0.1;
        assert!(
            (measured - expected).abs() < 0.02 * omega + 0.01,
            "spool {measured} rad/s, expected {expected} (i = {current_a} A)"
        );
        assert!(
            (truth.motor_voltage_v - omega).abs() < 5e-3,
            "V = K·ω_target: {truth:?}"
        );
    }

    #[test]
    fn the_spool_in_profile_torque_gets_the_commanded_torque() {
        let mut l = Loop::new(DriveRole::SpoolTorque);
        l.enable_all();
        let length0 = l.length_m();
        l.master
            .set_setpoint(SPOOL_NODE, Setpoint::Torque(NewtonMetres(-0.5)))
            .unwrap();
        l.run(1.0);
        let truth = l.source.plant().truth();
        assert!((truth.motor_torque_nm + 0.5).abs() < 1e-9, "{truth:?}");
        let f = l.master.feedback(SPOOL_NODE).unwrap();
        assert_eq!(f.torque_per_mille, -500, "0x6077 in mN·m");
        assert!(l.length_m() < length0 - 0.01, "reels in");
        // Disabled: the spool holds (its balancing torque), the sliders brake where they are.
        l.master.set_power_target(SPOOL_NODE, PowerTarget::Disabled);
        l.run(0.2);
        let held = l.source.plant().truth().length_m;
        l.run(0.5);
        assert!((l.source.plant().truth().length_m - held).abs() < 2e-3);
    }
}
