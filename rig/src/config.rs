//! Reading TOML configuration files into typed structs.
//!
//! Every configuration file (`profiles/rig.toml`, experiment and campaign files, devices files) is
//! read with [`load_toml`]: unknown keys are rejected by the target types
//! (`#[serde(deny_unknown_fields)]`), and every error names the file, the key and the reason.

use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;

/// Why a configuration file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The TOML is malformed or does not match the expected structure (unknown key, wrong type).
    #[error("{path}: {message}")]
    Syntax {
        /// The file.
        path: PathBuf,
        /// toml's message, which names the key and the line.
        message: String,
    },
    /// A value is out of its allowed range.
    #[error("{path}: key `{key}`: {reason}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// The dotted key, e.g. `mechanism.link_length_m`.
        key: String,
        /// Why the value is not allowed.
        reason: String,
    },
}

/// A value's failure to validate: the dotted key and the reason, without the file (added by
/// [`load_validated`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("key `{key}`: {reason}")]
pub struct InvalidValue {
    /// The dotted key.
    pub key: String,
    /// Why the value is not allowed.
    pub reason: String,
}

impl InvalidValue {
    /// A new validation failure.
    pub fn new(key: impl Into<String>, reason: impl Into<String>) -> Self {
        InvalidValue {
            key: key.into(),
            reason: reason.into(),
        }
    }
}

/// Types that check their own values once, after parsing.
pub trait Validate {
    /// Checks every value; the first failure names its dotted key.
    fn validate(&self) -> Result<(), InvalidValue>;
}

/// Reads a TOML file into `T`.
pub fn load_toml<T: DeserializeOwned>(path: &Path) -> Result<T, ConfigError> {
    let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
        path: path.to_owned(),
        source,
    })?;
    parse_toml(&text, path)
}

/// Parses TOML text into `T`; `path` is used only in error messages.
pub fn parse_toml<T: DeserializeOwned>(text: &str, path: &Path) -> Result<T, ConfigError> {
    toml::from_str(crate::csv_columns::strip_bom(text)).map_err(|e| ConfigError::Syntax {
        path: path.to_owned(),
        message: e.to_string().trim_end().to_owned(),
    })
}

/// Reads a TOML file into `T` and validates it.
pub fn load_validated<T: DeserializeOwned + Validate>(path: &Path) -> Result<T, ConfigError> {
    let value: T = load_toml(path)?;
    value.validate().map_err(|e| ConfigError::Invalid {
        path: path.to_owned(),
        key: e.key,
        reason: e.reason,
    })?;
    Ok(value)
}

/// Checks that `value` is finite and strictly positive.
pub fn positive(key: &str, value: f64) -> Result<(), InvalidValue> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(InvalidValue::new(
            key,
            format!("must be a finite number > 0, got {value}"),
        ))
    }
}

/// Checks that `value` is finite and not negative.
pub fn non_negative(key: &str, value: f64) -> Result<(), InvalidValue> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(InvalidValue::new(
            key,
            format!("must be a finite number ≥ 0, got {value}"),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(serde::Deserialize, Debug)]
    #[serde(deny_unknown_fields)]
    struct Example {
        #[allow(dead_code)]
        rate_hz: f64,
    }

    impl Validate for Example {
        fn validate(&self) -> Result<(), InvalidValue> {
            positive("rate_hz", self.rate_hz)
        }
    }

    #[test]
    fn unknown_keys_are_named() {
        let e = parse_toml::<Example>("rate_hz = 1\nspeed = 2\n", Path::new("x.toml")).unwrap_err();
        let text = e.to_string();
        assert!(text.starts_with("x.toml:"), "{text}");
        assert!(text.contains("speed"), "{text}");
    }

    #[test]
    fn invalid_values_name_file_and_key() {
        let dir = std::env::temp_dir().join(format!("rig-config-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("e.toml");
        std::fs::write(&path, "rate_hz = 0\n").unwrap();
        let text = load_validated::<Example>(&path).unwrap_err().to_string();
        assert!(
            text.contains("e.toml") && text.contains("`rate_hz`") && text.contains("> 0"),
            "{text}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
