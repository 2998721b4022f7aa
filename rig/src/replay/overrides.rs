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

/// `KEY=VALUE`: VALUE is a TOML value (`2.5`, `true`, `"taut"`), or else a bare string (`taut`).
/// KEY is `controller`, `feedback` or `TABLE.KEY`, with `[i]` into arrays
/// (`catenary.gains[1].kp_v_per_m`). The table is the run's resolved one (every key filled in),
/// so the rest of it stays as the run had it.
fn set(
    experiment: &mut toml::Table,
    resolved: &toml::Table,
    text: &str,
) -> Result<String, OverrideError> {
    let origin = format!("--set {text}");
    let Some((key, value)) = text.split_once('=') else {
        return Err(refuse(
            origin,
            "expected KEY=VALUE, e.g. catenary.max_voltage_v=20",
        ));
    };
    let key = key.trim();
    let value = parse_value(value.trim());
    let (root, rest) = key.split_once('.').unwrap_or((key, ""));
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
                "unknown key `{root}`: a replay may set {}, or a key of {} (TABLE.KEY)",
                SCALARS.join(", "),
                TABLES.join(", ")
            ),
        ));
    }
    if rest.is_empty() {
        return Err(refuse(
            origin,
            format!("`{root}` is a table: give one of its keys, e.g. {root}.KEY=VALUE"),
        ));
    }
    let table = resolved
        .get(root)
        .or_else(|| experiment.get(root))
        .and_then(toml::Value::as_table)
        .cloned()
        .unwrap_or_default();
    let mut table = toml::Value::Table(table);
    set_path(&mut table, root, rest, value.clone()).map_err(|why| refuse(&origin, why))?;
    experiment.insert(root.to_owned(), table);
    Ok(format!("{key} = {value}"))
}

/// Sets the existing entry `path` (`a.b[1].c`) under `at` in `node`; the error says why.
fn set_path(
    node: &mut toml::Value,
    at: &str,
    path: &str,
    value: toml::Value,
) -> Result<(), String> {
    let (segment, rest) = path.split_once('.').unwrap_or((path, ""));
    let (name, index) = match segment.split_once('[') {
        Some((name, i)) => {
            let i = i
                .strip_suffix(']')
                .and_then(|i| i.parse::<usize>().ok())
                .ok_or_else(|| format!("`{segment}`: expected NAME[INDEX]"))?;
            (name, Some(i))
        }
        None => (segment, None),
    };
    let toml::Value::Table(table) = node else {
        return Err(format!("`{at}` is not a table"));
    };
    let keys = table.keys().cloned().collect::<Vec<_>>().join(", ");
    let Some(mut child) = table.get_mut(name) else {
        return Err(format!("unknown key `{name}` in [{at}]; it has {keys}"));
    };
    let mut here = format!("{at}.{name}");
    if let Some(i) = index {
        let toml::Value::Array(items) = child else {
            return Err(format!("`{here}` is not an array"));
        };
        let n = items.len();
        child = items
            .get_mut(i)
            .ok_or_else(|| format!("`{here}` has {n} entries: [{i}] is not one of them"))?;
        here = format!("{here}[{i}]");
    }
    if !rest.is_empty() {
        return set_path(child, &here, rest, value);
    }
    if child.is_table() || child.is_array() {
        return Err(format!(
            "`{here}` is a table or an array: set one of its keys"
        ));
    }
    *child = value;
    Ok(())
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
        .map_err(|e| refuse(&origin, e.to_string()))
}

/// `--filter FILE.toml`: every key replaces the run's `filter.KEY`.
fn filter_file(experiment: &mut toml::Table, path: &Path) -> Result<Vec<String>, OverrideError> {
    let table = read_table(path, "--filter")?;
    // The format's own check: known keys, numbers, > 0.
    let section: crate::experiment::spec::FilterSection = toml::Value::Table(table.clone())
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
        "[catenary]\nmax_voltage_v = 24.0\n[[catenary.gains]]\nkp_v_per_m = 240.0\n\
         [[catenary.gains]]\nkp_v_per_m = 400.0\n[gate]\nmax_jump_m = 1.0\n"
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
                Override::Set("catenary.gains[1].kp_v_per_m=2.5".into()),
                Override::Set("controller=taut".into()),
            ],
        )
        .unwrap();
        assert_eq!(
            said,
            [
                "catenary.gains[1].kp_v_per_m = 2.5",
                "controller = \"taut\""
            ]
        );
        let gains = e["catenary"]["gains"].as_array().unwrap();
        assert_eq!(gains[0]["kp_v_per_m"].as_float(), Some(240.0), "kept");
        assert_eq!(gains[1]["kp_v_per_m"].as_float(), Some(2.5));
        assert_eq!(
            e["catenary"]["max_voltage_v"].as_float(),
            Some(24.0),
            "kept"
        );
        assert_eq!(e["controller"].as_str(), Some("taut"));
    }

    #[test]
    fn unknown_and_fixed_keys_are_refused_with_why() {
        let mut e = toml::Table::new();
        let r = resolved();
        let err = apply(&mut e, &r, &[Override::Set("catenary.kp=1".into())]).unwrap_err();
        assert_eq!(err.origin, "--set catenary.kp=1");
        assert!(
            err.reason.contains("unknown key `kp` in [catenary]")
                && err.reason.contains("gains, max_voltage_v"),
            "{err}"
        );
        let err = apply(
            &mut e,
            &r,
            &[Override::Set("catenary.gains[2].kp_v_per_m=1".into())],
        )
        .unwrap_err();
        assert!(err.reason.contains("has 2 entries"), "{err}");
        let err = apply(&mut e, &r, &[Override::Set("catenary.gains=1".into())]).unwrap_err();
        assert!(err.reason.contains("is a table or an array"), "{err}");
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
