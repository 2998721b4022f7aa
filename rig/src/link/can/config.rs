//! The `[can]` table of a devices file: which bus, its timing, and the CiA 402 drives with their
//! unit scaling. Parsed with `deny_unknown_fields`; [`Validate`] names the dotted key of a bad
//! value; [`CanConfig::master_config`] gives the [`MasterConfig`].
//!
//! ```toml
//! [can]
//! slcan = "/dev/ttyACM0"      # or socketcan = "can0"
//! bitrate = 500000            # bit/s (SLCAN S-code; SocketCAN is set up with `ip link`)
//! sync_period_ms = 10         # SYNC + RPDO period
//! sdo_timeout_ms = 200
//! malformed_limit = 100       # undecodable frames from one drive → drive lost
//!
//! startup_timeout_ms = 3000   # NMT + SDO set-up + enable operation, all drives
//!
//! [[can.node]]
//! node_id = 1
//! role = "spool"              # spool | spool_velocity | spool_torque | slider
//! counts_per_unit = 1273.2395 # counts per rad of the spool shaft (spool) or per m (slider)
//! velocity_units_per_unit_s = 10430.378  # drive velocity units per rad/s or m/s
//! rated_torque_nm = 1.27      # at the spool shaft
//! rated_current_a = 8.0
//! volts_per_rad_s = 1.0       # spool: back-EMF per rad/s of the spool shaft (voltage → velocity)
//! drum_radius_m = 0.10        # spool: tether metres per rad of the spool shaft
//! length_offset_m = 0.0       # spool: paid-out length at position 0
//! heartbeat_ms = 50           # written to the drive's 0x1017
//! heartbeat_timeout_ms = 150  # silence → drive lost → controlled stop
//!
//! [[can.node]]
//! node_id = 2
//! role = "slider"
//! rail = 1                    # slider: which rail, 1..=3 (the mechanism's order)
//! counts_per_unit = 100000.0
//! velocity_units_per_unit_s = 100000.0
//! ```
//!
//! Spool units are at the spool shaft (after any gearbox). Role `spool` lets each run choose the
//! drive's mode from its controller: profile velocity (0x60FF) for a voltage demand (the catenary
//! controller; target speed = volts / `volts_per_rad_s`) and profile torque (0x6071) for a torque
//! demand (the taut baseline); `spool_velocity` / `spool_torque` pin the mode. Reel length =
//! `length_offset_m + drum_radius_m · position_rad`. Omitted scaling keys default to the SM23165MT
//! spool values ([`DriveScaling::smartmotor_spool`]); omitted spool keys to
//! [`DEFAULT_VOLTS_PER_RAD_S`], [`DEFAULT_DRUM_RADIUS_M`] and 0.

use std::collections::HashSet;

use canopen::{BadNodeId, DriveRole, DriveScaling, MasterConfig, NodeConfig, NodeId};
use serde::{Deserialize, Serialize};

use crate::config::{InvalidValue, Validate, positive};

/// Default back-EMF of the spool drive, V per rad/s of the spool shaft: the plant's default motor
/// (K = 0.1 V·s/rad through a 10:1 gearbox, `profiles/rig.toml`).
pub const DEFAULT_VOLTS_PER_RAD_S: f64 = 1.0;
/// Default drum radius (m), as the plant's default reel.
pub const DEFAULT_DRUM_RADIUS_M: f64 = 0.10;

/// The `[can]` table.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CanConfig {
    /// SLCAN adapter serial port.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slcan: Option<String>,
    /// SocketCAN interface.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub socketcan: Option<String>,
    /// Bitrate (bit/s).
    #[serde(default = "default_bitrate")]
    pub bitrate: u32,
    /// SYNC/RPDO period (ms).
    #[serde(default = "default_sync_ms")]
    pub sync_period_ms: f64,
    /// SDO timeout (ms).
    #[serde(default = "default_sdo_ms")]
    pub sdo_timeout_ms: f64,
    /// Undecodable frames from one drive past which it counts as lost (0 = no limit).
    #[serde(default = "default_malformed_limit")]
    pub malformed_limit: u64,
    /// Time allowed for every drive's start-up (NMT, SDO set-up, enable operation) (ms).
    #[serde(default = "default_startup_ms")]
    pub startup_timeout_ms: f64,
    /// The drives.
    #[serde(rename = "node")]
    pub nodes: Vec<CanNodeConfig>,
}

/// Role names in the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RoleName {
    /// Spool, mode chosen per run from the controller's demand (voltage → velocity, torque →
    /// torque).
    Spool,
    /// Spool, profile velocity.
    SpoolVelocity,
    /// Spool, profile torque.
    SpoolTorque,
    /// Slider, cyclic synchronous position.
    Slider,
}

/// One `[[can.node]]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CanNodeConfig {
    /// Node id 1..=127.
    pub node_id: u8,
    /// What the drive does.
    pub role: RoleName,
    /// Slider only: the rail it drives, 1..=3 in the mechanism's order.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rail: Option<u8>,
    /// Counts per rad (spool) or per m (slider).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub counts_per_unit: Option<f64>,
    /// Drive velocity units per rad/s or m/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity_units_per_unit_s: Option<f64>,
    /// Rated torque (N·m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rated_torque_nm: Option<f64>,
    /// Rated current (A).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rated_current_a: Option<f64>,
    /// Spool only: back-EMF, V per rad/s of the spool shaft (a voltage demand → a velocity target).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub volts_per_rad_s: Option<f64>,
    /// Spool only: tether metres per rad of the spool shaft.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drum_radius_m: Option<f64>,
    /// Spool only: paid-out length at position 0 (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub length_offset_m: Option<f64>,
    /// Producer heartbeat time (ms), written to 0x1017.
    #[serde(default = "default_heartbeat_ms")]
    pub heartbeat_ms: u16,
    /// Heartbeat consumer timeout (ms).
    #[serde(default = "default_heartbeat_timeout_ms")]
    pub heartbeat_timeout_ms: f64,
}

fn default_bitrate() -> u32 {
    500_000
}
fn default_sync_ms() -> f64 {
    10.0
}
fn default_sdo_ms() -> f64 {
    200.0
}
fn default_malformed_limit() -> u64 {
    100
}
fn default_startup_ms() -> f64 {
    3000.0
}
fn default_heartbeat_ms() -> u16 {
    50
}
fn default_heartbeat_timeout_ms() -> f64 {
    150.0
}

impl CanNodeConfig {
    fn scaling(&self) -> DriveScaling {
        let d = DriveScaling::smartmotor_spool();
        DriveScaling {
            counts_per_unit: self.counts_per_unit.unwrap_or(d.counts_per_unit),
            velocity_units_per_unit_s: self
                .velocity_units_per_unit_s
                .unwrap_or(d.velocity_units_per_unit_s),
            rated_torque_nm: self.rated_torque_nm.unwrap_or(d.rated_torque_nm),
            rated_current_a: self.rated_current_a.unwrap_or(d.rated_current_a),
        }
    }
}

impl Validate for CanConfig {
    fn validate(&self) -> Result<(), InvalidValue> {
        if self.slcan.is_some() == self.socketcan.is_some() {
            return Err(InvalidValue::new(
                "can",
                "give exactly one of slcan or socketcan",
            ));
        }
        if crate::link::can::slcan::bitrate_code(self.bitrate).is_none() && self.slcan.is_some() {
            return Err(InvalidValue::new(
                "can.bitrate",
                "not an SLCAN bitrate (10k..1M)",
            ));
        }
        positive("can.sync_period_ms", self.sync_period_ms)?;
        positive("can.sdo_timeout_ms", self.sdo_timeout_ms)?;
        positive("can.startup_timeout_ms", self.startup_timeout_ms)?;
        let mut seen = HashSet::new();
        let mut rails = HashSet::new();
        let mut spools = 0;
        for (i, n) in self.nodes.iter().enumerate() {
            let key = |k: &str| format!("can.node[{i}].{k}");
            n.id()
                .map_err(|_| InvalidValue::new(key("node_id"), "must be 1..=127"))?;
            if !seen.insert(n.node_id) {
                return Err(InvalidValue::new(key("node_id"), "appears twice"));
            }
            n.validate_role_keys(&key, &mut rails, &mut spools)?;
            positive(&key("heartbeat_timeout_ms"), n.heartbeat_timeout_ms)?;
            if f64::from(n.heartbeat_ms) >= n.heartbeat_timeout_ms || n.heartbeat_ms == 0 {
                return Err(InvalidValue::new(
                    key("heartbeat_ms"),
                    "must be > 0 and shorter than heartbeat_timeout_ms",
                ));
            }
            let s = n.scaling();
            positive(&key("counts_per_unit"), s.counts_per_unit)?;
            positive(
                &key("velocity_units_per_unit_s"),
                s.velocity_units_per_unit_s,
            )?;
            positive(&key("rated_torque_nm"), s.rated_torque_nm)?;
            positive(&key("rated_current_a"), s.rated_current_a)?;
        }
        Ok(())
    }
}

impl CanNodeConfig {
    /// The node id, checked (1..=127).
    pub fn id(&self) -> Result<NodeId, BadNodeId> {
        NodeId::new(self.node_id)
    }

    /// Whether this node drives the spool.
    pub fn is_spool(&self) -> bool {
        self.role != RoleName::Slider
    }

    /// Spool: back-EMF (V per rad/s of the spool shaft).
    pub fn volts_per_rad_s(&self) -> f64 {
        self.volts_per_rad_s.unwrap_or(DEFAULT_VOLTS_PER_RAD_S)
    }

    /// Spool: tether metres per rad.
    pub fn drum_radius_m(&self) -> f64 {
        self.drum_radius_m.unwrap_or(DEFAULT_DRUM_RADIUS_M)
    }

    /// Spool: paid-out length at position 0 (m).
    pub fn length_offset_m(&self) -> f64 {
        self.length_offset_m.unwrap_or(0.0)
    }

    /// The unit scaling (defaults filled in).
    pub fn drive_scaling(&self) -> DriveScaling {
        self.scaling()
    }

    fn validate_role_keys(
        &self,
        key: &dyn Fn(&str) -> String,
        rails: &mut HashSet<u8>,
        spools: &mut usize,
    ) -> Result<(), InvalidValue> {
        if self.is_spool() {
            *spools += 1;
            if *spools > 1 {
                return Err(InvalidValue::new(key("role"), "a second spool drive"));
            }
            if self.rail.is_some() {
                return Err(InvalidValue::new(
                    key("rail"),
                    "only slider drives have a rail",
                ));
            }
            positive(&key("volts_per_rad_s"), self.volts_per_rad_s())?;
            positive(&key("drum_radius_m"), self.drum_radius_m())?;
            if !self.length_offset_m().is_finite() {
                return Err(InvalidValue::new(key("length_offset_m"), "must be finite"));
            }
            return Ok(());
        }
        for (k, present) in [
            ("volts_per_rad_s", self.volts_per_rad_s.is_some()),
            ("drum_radius_m", self.drum_radius_m.is_some()),
            ("length_offset_m", self.length_offset_m.is_some()),
        ] {
            if present {
                return Err(InvalidValue::new(
                    key(k),
                    "only the spool drive has this key",
                ));
            }
        }
        match self.rail {
            Some(r @ 1..=3) if rails.insert(r) => Ok(()),
            Some(1..=3) => Err(InvalidValue::new(key("rail"), "two sliders on one rail")),
            Some(_) => Err(InvalidValue::new(key("rail"), "must be 1, 2 or 3")),
            None => Err(InvalidValue::new(
                key("rail"),
                "a slider needs its rail (1..=3)",
            )),
        }
    }
}

impl CanConfig {
    /// The spool drive, if the bus has one.
    pub fn spool(&self) -> Option<&CanNodeConfig> {
        self.nodes.iter().find(|n| n.is_spool())
    }

    /// The slider drive on `rail` (1..=3), if the bus has one.
    pub fn slider(&self, rail: u8) -> Option<&CanNodeConfig> {
        self.nodes
            .iter()
            .find(|n| n.role == RoleName::Slider && n.rail == Some(rail))
    }

    /// The master's configuration; a `spool` role runs in profile velocity. A node id outside
    /// 1..=127 is an error naming `can.node[i].node_id` (as [`Validate::validate`] says).
    pub fn master_config(&self) -> Result<MasterConfig, InvalidValue> {
        self.master_config_with_spool(DriveRole::SpoolVelocity)
    }

    /// The master's configuration with role `spool` run as `spool_mode` (a spool role; the pinned
    /// roles keep theirs); errors as [`CanConfig::master_config`].
    pub fn master_config_with_spool(
        &self,
        spool_mode: DriveRole,
    ) -> Result<MasterConfig, InvalidValue> {
        let mut nodes = Vec::with_capacity(self.nodes.len());
        for (i, n) in self.nodes.iter().enumerate() {
            let node_id = n.id().map_err(|_| {
                InvalidValue::new(format!("can.node[{i}].node_id"), "must be 1..=127")
            })?;
            nodes.push(NodeConfig {
                node_id,
                role: match n.role {
                    RoleName::Spool => spool_mode,
                    RoleName::SpoolVelocity => DriveRole::SpoolVelocity,
                    RoleName::SpoolTorque => DriveRole::SpoolTorque,
                    RoleName::Slider => DriveRole::Slider,
                },
                scaling: n.scaling(),
                producer_heartbeat_ms: n.heartbeat_ms,
                heartbeat_timeout_s: n.heartbeat_timeout_ms / 1000.0,
            });
        }
        Ok(MasterConfig {
            nodes,
            sdo_timeout_s: self.sdo_timeout_ms / 1000.0,
            sync_period_s: self.sync_period_ms / 1000.0,
            malformed_limit: self.malformed_limit,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{ConfigError, parse_toml};
    use std::path::Path;

    #[derive(Debug, Deserialize)]
    struct File {
        can: CanConfig,
    }

    const GOOD: &str = r#"
[can]
slcan = "/dev/ttyACM0"
[[can.node]]
node_id = 1
role = "spool_velocity"
[[can.node]]
node_id = 2
role = "slider"
rail = 1
counts_per_unit = 100000.0
velocity_units_per_unit_s = 100000.0
"#;

    #[test]
    fn parses_defaults_and_builds_a_master() {
        let f: File = parse_toml(GOOD, Path::new("devices.toml")).unwrap();
        f.can.validate().unwrap();
        let m = f.can.master_config().unwrap();
        assert_eq!(m.nodes.len(), 2);
        assert_eq!(m.nodes[0].scaling, DriveScaling::smartmotor_spool());
        assert_eq!(m.nodes[1].role, DriveRole::Slider);
        assert_eq!(m.sync_period_s, 0.01);
        assert_eq!(m.nodes[0].heartbeat_timeout_s, 0.15);
        canopen::Master::new(m).unwrap();
        assert_eq!(f.can.slider(1).map(|n| n.node_id), Some(2));
        assert_eq!(f.can.spool().map(|n| n.volts_per_rad_s()), Some(1.0));
    }

    #[test]
    fn the_spool_role_takes_the_runs_mode_and_the_table_round_trips() {
        let text = GOOD.replace("spool_velocity", "spool");
        let f: File = parse_toml(&text, Path::new("d.toml")).unwrap();
        f.can.validate().unwrap();
        let m = f
            .can
            .master_config_with_spool(DriveRole::SpoolTorque)
            .unwrap();
        assert_eq!(m.nodes[0].role, DriveRole::SpoolTorque);
        assert_eq!(m.nodes[1].role, DriveRole::Slider);
        #[derive(Debug, Serialize, Deserialize)]
        struct Out {
            can: CanConfig,
        }
        let again = toml::to_string(&Out { can: f.can.clone() }).unwrap();
        let back: Out = parse_toml(&again, Path::new("again.toml")).unwrap();
        assert_eq!(back.can, f.can);
    }

    #[test]
    fn node_ids_outside_1_to_127_name_their_key() {
        for id in ["0", "128", "255"] {
            let bad = GOOD.replace("node_id = 2", &format!("node_id = {id}"));
            let f: File = parse_toml(&bad, Path::new("d.toml")).unwrap();
            let e = f.can.validate().unwrap_err();
            assert_eq!(
                (e.key.as_str(), e.reason.as_str()),
                ("can.node[1].node_id", "must be 1..=127")
            );
            let e = f.can.master_config().unwrap_err();
            assert_eq!(e.key, "can.node[1].node_id");
        }
        let f: File = parse_toml(GOOD, Path::new("d.toml")).unwrap();
        assert_eq!(f.can.nodes[1].id().map(u8::from), Ok(2));
    }

    #[test]
    fn bad_values_name_their_key() {
        let bad = GOOD.replace("node_id = 2", "node_id = 1");
        let f: File = parse_toml(&bad, Path::new("d.toml")).unwrap();
        assert_eq!(f.can.validate().unwrap_err().key, "can.node[1].node_id");
        let bad = GOOD.replace("counts_per_unit = 100000.0", "counts_per_unit = -1.0");
        let f: File = parse_toml(&bad, Path::new("d.toml")).unwrap();
        assert_eq!(
            f.can.validate().unwrap_err().key,
            "can.node[1].counts_per_unit"
        );
        let bad = GOOD.replace("[can]\n", "[can]\nsocketcan = \"can0\"\n");
        let f: File = parse_toml(&bad, Path::new("d.toml")).unwrap();
        assert_eq!(f.can.validate().unwrap_err().key, "can");
        let bad = GOOD.replace("rail = 1", "rail = 4");
        let f: File = parse_toml(&bad, Path::new("d.toml")).unwrap();
        assert_eq!(f.can.validate().unwrap_err().key, "can.node[1].rail");
        let bad = GOOD.replace("rail = 1\n", "");
        let f: File = parse_toml(&bad, Path::new("d.toml")).unwrap();
        assert_eq!(f.can.validate().unwrap_err().key, "can.node[1].rail");
        let bad = GOOD.replace("rail = 1", "rail = 1\ndrum_radius_m = 0.1");
        let f: File = parse_toml(&bad, Path::new("d.toml")).unwrap();
        assert_eq!(
            f.can.validate().unwrap_err().key,
            "can.node[1].drum_radius_m"
        );
        let bad = GOOD.replace("role = \"slider\"", "role = \"spool_torque\"");
        let f: File = parse_toml(&bad, Path::new("d.toml")).unwrap();
        assert_eq!(f.can.validate().unwrap_err().key, "can.node[1].role");
        let bad = GOOD.replace("role = \"slider\"", "role = \"slider\"\nspeed = 3");
        let e = parse_toml::<File>(&bad, Path::new("d.toml")).unwrap_err();
        assert!(matches!(e, ConfigError::Syntax { .. }), "{e}");
        assert!(e.to_string().contains("speed"), "{e}");
    }
}
