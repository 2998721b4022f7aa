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
//! [[can.node]]
//! node_id = 1
//! role = "spool_velocity"     # spool_velocity | spool_torque | slider
//! counts_per_unit = 1273.2395 # counts per rad (spool) or per m (slider)
//! velocity_units_per_unit_s = 10430.378  # drive velocity units per rad/s or m/s
//! rated_torque_nm = 1.27
//! rated_current_a = 8.0
//! heartbeat_ms = 50           # written to the drive's 0x1017
//! heartbeat_timeout_ms = 150  # silence → drive lost → controlled stop
//! ```
//!
//! Omitted scaling keys default to the SM23165MT spool values
//! ([`DriveScaling::smartmotor_spool`]).

use std::collections::HashSet;

use reel::drive::codec::is_valid_node;
use reel::drive::{DriveRole, DriveScaling, MasterConfig, NodeConfig};
use serde::Deserialize;

use crate::config::{InvalidValue, Validate, positive};

/// The `[can]` table.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CanConfig {
    /// SLCAN adapter serial port.
    pub slcan: Option<String>,
    /// SocketCAN interface.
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
    /// The drives.
    #[serde(rename = "node")]
    pub nodes: Vec<CanNodeConfig>,
}

/// Role names in the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RoleName {
    /// Spool, profile velocity.
    SpoolVelocity,
    /// Spool, profile torque.
    SpoolTorque,
    /// Slider, cyclic synchronous position.
    Slider,
}

/// One `[[can.node]]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CanNodeConfig {
    /// Node id 1..=127.
    pub node_id: u8,
    /// What the drive does.
    pub role: RoleName,
    /// Counts per rad (spool) or per m (slider).
    pub counts_per_unit: Option<f64>,
    /// Drive velocity units per rad/s or m/s.
    pub velocity_units_per_unit_s: Option<f64>,
    /// Rated torque (N·m).
    pub rated_torque_nm: Option<f64>,
    /// Rated current (A).
    pub rated_current_a: Option<f64>,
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
        let mut seen = HashSet::new();
        for (i, n) in self.nodes.iter().enumerate() {
            let key = |k: &str| format!("can.node[{i}].{k}");
            if !is_valid_node(n.node_id) {
                return Err(InvalidValue::new(key("node_id"), "must be 1..=127"));
            }
            if !seen.insert(n.node_id) {
                return Err(InvalidValue::new(key("node_id"), "appears twice"));
            }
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

impl CanConfig {
    /// The master's configuration (call after [`Validate::validate`]).
    pub fn master_config(&self) -> MasterConfig {
        MasterConfig {
            nodes: self
                .nodes
                .iter()
                .map(|n| NodeConfig {
                    node_id: n.node_id,
                    role: match n.role {
                        RoleName::SpoolVelocity => DriveRole::SpoolVelocity,
                        RoleName::SpoolTorque => DriveRole::SpoolTorque,
                        RoleName::Slider => DriveRole::Slider,
                    },
                    scaling: n.scaling(),
                    producer_heartbeat_ms: n.heartbeat_ms,
                    heartbeat_timeout_s: n.heartbeat_timeout_ms / 1000.0,
                })
                .collect(),
            sdo_timeout_s: self.sdo_timeout_ms / 1000.0,
            sync_period_s: self.sync_period_ms / 1000.0,
            malformed_limit: self.malformed_limit,
        }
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
counts_per_unit = 100000.0
velocity_units_per_unit_s = 100000.0
"#;

    #[test]
    fn parses_defaults_and_builds_a_master() {
        let f: File = parse_toml(GOOD, Path::new("devices.toml")).unwrap();
        f.can.validate().unwrap();
        let m = f.can.master_config();
        assert_eq!(m.nodes.len(), 2);
        assert_eq!(m.nodes[0].scaling, DriveScaling::smartmotor_spool());
        assert_eq!(m.nodes[1].role, DriveRole::Slider);
        assert_eq!(m.sync_period_s, 0.01);
        assert_eq!(m.nodes[0].heartbeat_timeout_s, 0.15);
        reel::drive::Master::new(m).unwrap();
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
        let bad = GOOD.replace("role = \"slider\"", "role = \"slider\"\nspeed = 3");
        let e = parse_toml::<File>(&bad, Path::new("d.toml")).unwrap_err();
        assert!(matches!(e, ConfigError::Syntax { .. }), "{e}");
        assert!(e.to_string().contains("speed"), "{e}");
    }
}
