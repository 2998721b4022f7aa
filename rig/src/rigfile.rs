//! `profiles/rig.toml`: the description of the rig (geometry, limits, and the sections other
//! modules add).
//!
//! Each top-level table belongs to one module: `[mechanism]` is [`crate::psr::MechanismConfig`].
//! Unknown keys are errors, and every error names the file, the key and the reason.

use std::path::{Path, PathBuf};

use crate::config::{ConfigError, InvalidValue, Validate, load_toml, load_validated};

/// The whole of `profiles/rig.toml`.
#[derive(Debug, Clone, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigConfig {
    /// The 3-PSR wave mechanism: geometry, branch, mast, reel exit, limits.
    pub mechanism: crate::psr::MechanismConfig,
    /// The simulated plant's parameters (`[plant.*]`); every key optional.
    #[serde(default)]
    pub plant: crate::plant::PlantConfig,
}

impl RigConfig {
    /// Reads and validates a rig file.
    pub fn load(path: &Path) -> Result<RigConfig, ConfigError> {
        load_validated(path)
    }

    /// The mechanism built from the `[mechanism]` section; an error names the file and the key.
    pub fn mechanism(&self, path: &Path) -> Result<crate::psr::Mechanism, ConfigError> {
        crate::psr::Mechanism::new(&self.mechanism).map_err(|e| ConfigError::Invalid {
            path: path.to_owned(),
            key: "mechanism".into(),
            reason: e.to_string(),
        })
    }
}

/// A rig configuration as TOML, not yet typed, with where it came from: a rig file, or the
/// `[rig]` table of a run's `config.toml` (a replay). Errors about it name that file and the key
/// as it reads there ([`RigTable::key`]).
#[derive(Debug, Clone, PartialEq)]
pub struct RigTable {
    /// The configuration: a rig file's whole content.
    pub table: toml::Table,
    /// The file it came from.
    pub path: PathBuf,
    /// The table of that file that holds it (`rig` in a `config.toml`), `None` for a rig file.
    pub within: Option<String>,
}

impl RigTable {
    /// Reads a rig file as TOML (a syntax error names the file and the line).
    pub fn read(path: &Path) -> Result<RigTable, ConfigError> {
        Ok(RigTable {
            table: load_toml(path)?,
            path: path.to_owned(),
            within: None,
        })
    }

    /// The table `within` of the file at `path`, already read.
    pub fn within(table: toml::Table, path: &Path, within: &str) -> RigTable {
        RigTable {
            table,
            path: path.to_owned(),
            within: Some(within.to_owned()),
        }
    }

    /// A dotted key of the configuration as it reads in its file: `plant.reel.drum_radius_m`
    /// in a rig file, `rig.plant.reel.drum_radius_m` in a `config.toml`.
    pub fn key(&self, key: &str) -> String {
        match &self.within {
            Some(table) => format!("{table}.{key}"),
            None => key.to_owned(),
        }
    }

    /// An error message about the whole table, prefixed with its name inside the file
    /// (`[rig]: …`) where it is a table of a larger file.
    pub fn message(&self, message: impl std::fmt::Display) -> String {
        match &self.within {
            Some(table) => format!("[{table}]: {message}"),
            None => message.to_string(),
        }
    }

    /// The mechanism of `config` (this table, typed): an error names the file and the key.
    pub fn mechanism(&self, config: &RigConfig) -> Result<crate::psr::Mechanism, ConfigError> {
        crate::psr::Mechanism::new(&config.mechanism).map_err(|e| ConfigError::Invalid {
            path: self.path.clone(),
            key: self.key("mechanism"),
            reason: e.to_string(),
        })
    }
}

impl Validate for RigConfig {
    fn validate(&self) -> Result<(), InvalidValue> {
        self.mechanism.validate()?;
        self.plant.validate()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn repo_rig_toml() -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../profiles/rig.toml")
    }

    #[test]
    fn the_stored_rig_file_loads_and_builds() {
        let path = repo_rig_toml();
        let cfg = RigConfig::load(&path).unwrap();
        cfg.mechanism(&path).unwrap();
    }

    #[test]
    fn a_bad_value_names_file_and_key() {
        let text = std::fs::read_to_string(repo_rig_toml()).unwrap();
        let bad = text.replace("link_length_m = ", "link_length_m = -");
        assert_ne!(bad, text);
        let dir = std::env::temp_dir().join(format!("rig-rigfile-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("bad.toml");
        std::fs::write(&path, bad).unwrap();
        let msg = RigConfig::load(&path).unwrap_err().to_string();
        assert!(
            msg.contains("bad.toml") && msg.contains("mechanism.link_length_m"),
            "{msg}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn an_unknown_key_is_rejected() {
        let text = std::fs::read_to_string(repo_rig_toml()).unwrap();
        let bad = text.replace("[mechanism.limits]", "[mechanism.limits]\nwobble_m = 1.0");
        let msg = crate::config::parse_toml::<RigConfig>(&bad, Path::new("x.toml"))
            .unwrap_err()
            .to_string();
        assert!(msg.contains("wobble_m"), "{msg}");
    }
}
