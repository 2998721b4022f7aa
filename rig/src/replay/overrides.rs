//! What a replay may change: `--set KEY=VALUE`, `--filter FILE.toml`, `--experiment FILE.toml`,
//! applied in order to the run's resolved `[experiment]` table (its `config.toml`).
//!
//! Replay feeds the recorded readings through the tick again, so only what the tick decides
//! may change: the controller and its feedback (`controller`, `feedback`, `catenary.*`,
//! `taut.*`), the estimator (`filter.*`), the dGPS gate (`gate.*`) and the safety limits
//! (`safety.*`). What made the readings may not (the profile, the plant, the seed, the rates, the
//! faults, the backend): such a key is refused with why. An unknown key is refused naming the
//! keys its table has.

use std::path::{Path, PathBuf};

/// Tables whose keys may be overridden.
pub const TABLES: [&str; 5] = ["catenary", "taut", "filter", "gate", "safety"];
/// Top-level keys that may be overridden.
pub const SCALARS: [&str; 2] = ["controller", "feedback"];
/// The tables an experiment file given with `--experiment` brings (replacing the run's).
pub const EXPERIMENT_TABLES: [&str; 4] = ["catenary", "taut", "filter", "gate"];

/// One override.
#[derive(Debug, Clone, PartialEq)]
pub enum Override {
    /// `--set KEY=VALUE`.
    Set(String),
    /// `--filter FILE.toml` (the `rig estimate --filter` format).
    Filter(PathBuf),
    /// `--experiment FILE.toml`: its `controller`, `feedback` and controller, filter and gate
    /// tables replace the run's.
    Experiment(PathBuf),
}

/// Why an override is refused (bad input).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{origin}: {reason}")]
pub struct OverrideError {
    /// The option or file and key.
    pub origin: String,
    /// Why.
    pub reason: String,
}

fn refuse(origin: impl Into<String>, reason: impl Into<String>) -> OverrideError {
    OverrideError {
        origin: origin.into(),
        reason: reason.into(),
    }
}

/// Why a top-level key may not change in a replay (None: it may, or it is unknown).
pub fn fixed_reason(root: &str) -> Option<&'static str> {
    Some(match root {
        "profile" | "duration_s" => {
            "the recording holds the ticks of the run's own profile and duration"
        }
        "rates" => "the recording holds one reading per tick at the run's own rates",
        "plant" | "rig" => "the readings come from the recording: a replay simulates no plant",
        "seed" => "the seed drives the plant's noise, which is in the recorded readings",
        "faults" => "the faults acted on the plant; their effect is in the recorded readings",
        "backend" | "devices" | "realtime" => {
            "the backend's readings are recorded; a replay runs on no backend and no clock"
        }
        "name" => "the replay's name is its folder's",
        _ => return None,
    })
}

/// Applies `overrides` in order to `experiment` (the run's `[experiment]` table); `resolved` is
/// the whole `config.toml` (its `[catenary]`, `[taut]`, `[gate]`, `[filter]` list every key).
/// Returns each override in words (`catenary.kp = 2.5`) for provenance.
pub fn apply(
    experiment: &mut toml::Table,
    resolved: &toml::Table,
    overrides: &[Override],
) -> Result<Vec<String>, OverrideError> {
    let mut said = Vec::new();
    for o in overrides {
        match o {
            Override::Set(text) => said.push(set(experiment, resolved, text)?),
            Override::Filter(path) => said.extend(filter_file(experiment, path)?),
            Override::Experiment(path) => said.extend(experiment_file(experiment, path)?),
        }
    }
    Ok(said)
}

/// The keys a table may hold: the resolved `config.toml` table (every key filled in), else the
/// experiment's own (safety: serialised with every key).
fn known_keys(experiment: &toml::Table, resolved: &toml::Table, table: &str) -> Vec<String> {
    let from = |t: Option<&toml::Value>| {
        t.and_then(toml::Value::as_table)
            .map(|t| t.keys().cloned().collect::<Vec<_>>())
    };
    let mut keys = from(resolved.get(table))
        .or_else(|| from(experiment.get(table)))
        .unwrap_or_default();
    if table == "filter" {
        keys = [
            "sigma_z",
            "sigma_zdot",
            "sigma_zddot",
            "sigma_mu1",
            "sigma_mu2",
            "sigma_acc1",
            "sigma_acc2",
            "sigma_dgps",
        ]
        .map(str::to_owned)
        .to_vec();
    }
    keys
}

/// `KEY=VALUE`: VALUE is a TOML value (`2.5`, `true`, `"taut"`), or else a bare string (`taut`).
fn set(
    experiment: &mut toml::Table,
    resolved: &toml::Table,
    text: &str,
) -> Result<String, OverrideError> {
    let origin = format!("--set {text}");
    let Some((key, value)) = text.split_once('=') else {
        return Err(refuse(origin, "expected KEY=VALUE, e.g. catenary.kp=2.5"));
    };
    let key = key.trim();
    let value = parse_value(value.trim());
    let mut parts = key.split('.');
    let root = parts.next().unwrap_or_default();
    let rest: Vec<&str> = parts.collect();
    if let Some(why) = fixed_reason(root) {
        return Err(refuse(
            origin,
            format!("`{root}` cannot change in a replay: {why}"),
        ));
    }
    if SCALARS.contains(&root) {
        if !rest.is_empty() {
            return Err(refuse(origin, format!("`{root}` is a value, not a table")));
        }
        experiment.insert(root.to_owned(), value.clone());
        return Ok(format!("{root} = {value}"));
    }
    if !TABLES.contains(&root) {
        return Err(refuse(
            origin,
            format!(
                "unknown key `{root}`: a replay may set {}, {} (tables: KEY.sub)",
                SCALARS.join(", "),
                TABLES.join(", ")
            ),
        ));
    }
    let [sub] = rest.as_slice() else {
        return Err(refuse(
            origin,
            format!("`{root}` is a table: give one of its keys, e.g. {root}.KEY=VALUE"),
        ));
    };
    let known = known_keys(experiment, resolved, root);
    if !known.iter().any(|k| k == sub) {
        return Err(refuse(
            origin,
            format!("unknown key `{sub}` in [{root}]; it has {}", known.join(", ")),
        ));
    }
    let table = experiment
        .entry(root.to_owned())
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    let Some(table) = table.as_table_mut() else {
        return Err(refuse(origin, format!("the run's `{root}` is not a table")));
    };
    table.insert((*sub).to_owned(), value.clone());
    Ok(format!("{root}.{sub} = {value}"))
}

fn parse_value(text: &str) -> toml::Value {
    format!("v = {text}")
        .parse::<toml::Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(text.to_owned()))
}

fn read_table(path: &Path, option: &str) -> Result<toml::Table, OverrideError> {
    let origin = format!("{option} {}", path.display());
    let text = std::fs::read_to_string(path).map_err(|e| refuse(&origin, e.to_string()))?;
    text.parse::<toml::Table>()
        .map_err(|e| refuse(format!("{origin}"), e.to_string()))
}

/// `--filter FILE.toml`: every key replaces the run's `filter.KEY`.
fn filter_file(experiment: &mut toml::Table, path: &Path) -> Result<Vec<String>, OverrideError> {
    let table = read_table(path, "--filter")?;
    // The format's own check: known keys, numbers, > 0.
    let section: crate::experiment::spec::FilterSection =
        toml::Value::Table(table.clone())
            .try_into()
            .map_err(|e: toml::de::Error| refuse(path.display().to_string(), e.to_string()))?;
    crate::config::Validate::validate(&section).map_err(|e| {
        refuse(
            format!("{}: {}", path.display(), e.key),
            e.reason.to_string(),
        )
    })?;
    let filter = experiment
        .entry("filter".to_owned())
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    let mut said = Vec::new();
    if let Some(filter) = filter.as_table_mut() {
        for (k, v) in table {
            said.push(format!("filter.{k} = {v} ({})", path.display()));
            filter.insert(k, v);
        }
    }
    Ok(said)
}

/// `--experiment FILE.toml`: its controller, feedback and `[catenary]`, `[taut]`, `[filter]`,
/// `[gate]` replace the run's (a table it lacks takes the defaults); its other keys are ignored.
fn experiment_file(
    experiment: &mut toml::Table,
    path: &Path,
) -> Result<Vec<String>, OverrideError> {
    let table = read_table(path, "--experiment")?;
    let mut said = Vec::new();
    for key in SCALARS {
        if let Some(v) = table.get(key) {
            experiment.insert(key.to_owned(), v.clone());
            said.push(format!("{key} = {v} ({})", path.display()));
        }
    }
    for key in EXPERIMENT_TABLES {
        let value = table
            .get(key)
            .cloned()
            .unwrap_or_else(|| toml::Value::Table(toml::Table::new()));
        if !value.is_table() {
            return Err(refuse(
                format!("{}: {key}", path.display()),
                "must be a table",
            ));
        }
        experiment.insert(key.to_owned(), value);
        said.push(format!("[{key}] from {}", path.display()));
    }
    Ok(said)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn resolved() -> toml::Table {
        "[catenary]\nkp = 1.0\nkd = 0.5\n[gate]\nmax_age_s = 0.5\n"
            .parse()
            .unwrap()
    }

    #[test]
    fn set_changes_a_known_key_and_parses_the_value() {
        let mut e: toml::Table = "controller = \"catenary\"\n".parse().unwrap();
        let said = apply(
            &mut e,
            &resolved(),
            &[
                Override::Set("catenary.kp=2.5".into()),
                Override::Set("controller=taut".into()),
            ],
        )
        .unwrap();
        assert_eq!(said, ["catenary.kp = 2.5", "controller = \"taut\""]);
        assert_eq!(e["catenary"]["kp"].as_float(), Some(2.5));
        assert_eq!(e["controller"].as_str(), Some("taut"));
    }

    #[test]
    fn unknown_and_fixed_keys_are_refused_with_why() {
        let mut e = toml::Table::new();
        let r = resolved();
        let err = apply(&mut e, &r, &[Override::Set("catenary.kpp=1".into())]).unwrap_err();
        assert_eq!(err.origin, "--set catenary.kpp=1");
        assert!(err.reason.contains("unknown key `kpp`") && err.reason.contains("kp, kd") || err.reason.contains("kd, kp"), "{err}");
        let err = apply(&mut e, &r, &[Override::Set("plant.tether.ea_n=1".into())]).unwrap_err();
        assert!(err.reason.contains("simulates no plant"), "{err}");
        let err = apply(&mut e, &r, &[Override::Set("rates.tick_rate_hz=50".into())]).unwrap_err();
        assert!(err.reason.contains("rates"), "{err}");
        let err = apply(&mut e, &r, &[Override::Set("wibble=1".into())]).unwrap_err();
        assert!(err.reason.contains("unknown key `wibble`"), "{err}");
        let err = apply(&mut e, &r, &[Override::Set("catenary".into())]).unwrap_err();
        assert!(err.reason.contains("KEY=VALUE"), "{err}");
        assert!(e.is_empty(), "nothing applied");
    }
}
