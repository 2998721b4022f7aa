//! What a run was and how it ended: `provenance.json`, `config.toml`, `events.csv` and the folder
//! name, each optional.
//!
//! The run's profile, controller, feedback and experiment name come from `provenance.json` (keys
//! `profile`, `controller`, `feedback`, `experiment`; `profile` may be a name, a path, or an object
//! with `name` or `path`), then from `config.toml` (the same keys at the top level or in any
//! table), then from the folder name `[<UTC>-]<name>[-r<repeat>]`: the controller is the token
//! `catenary` or `taut`, the feedback the tokens `mocap-derated-kf`, `dgps-kf` or `mocap`, and the
//! profile what is left. Without any of those the controller is inferred from `samples.csv` (the
//! catenary controller logs `kp`, the taut one leaves it empty).

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::ReportError;

/// Who the run was.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RunInfo {
    /// The run folder's name.
    pub name: String,
    /// The experiment name.
    pub experiment: String,
    /// The wave profile's name.
    pub profile: String,
    /// `catenary`, `taut`, or empty when unknown.
    pub controller: String,
    /// `mocap`, `mocap-derated-kf`, `dgps-kf`, or empty when unknown.
    pub feedback: String,
    /// The seed, when provenance has one.
    pub seed: Option<u64>,
    /// The git commit, when provenance has one.
    pub git_commit: Option<String>,
    /// Wall-clock duration of the run (s), from provenance `wall_time_s`.
    pub wall_time_s: Option<f64>,
    /// The profile time the run was to play (s), from provenance `duration_s` (else a
    /// `duration_s` number in `config.toml`).
    #[serde(default)]
    pub duration_s: Option<f64>,
    /// For a `rig replay` run: what it replayed, in words (from provenance `replay_of`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub replay_of: Option<String>,
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum EndStatus {
    /// The experiment ran its duration.
    Completed,
    /// A fault stopped it (events `fault` or `watchdog`).
    Fault {
        /// When (s).
        t_s: f64,
        /// The event's detail.
        reason: String,
    },
    /// SIGINT or SIGTERM stopped it (event `signal`).
    Interrupted {
        /// When (s).
        t_s: f64,
        /// The event's detail.
        reason: String,
    },
    /// `events.csv` has no `stop` row: the run was killed (SIGKILL, power, a crash) or is still
    /// running. Its samples do not cover the run, so no target may pass on them.
    Incomplete {
        /// `t_s` of the last row of `samples.csv` (s), when it has rows.
        t_last_s: Option<f64>,
        /// The profile time the run was to play (s), when provenance says.
        duration_s: Option<f64>,
    },
    /// No `events.csv`: not known.
    Unknown,
}

impl EndStatus {
    /// A one-line description, e.g. `FAULT at 12.30 s: tension limit`.
    pub fn describe(&self) -> String {
        match self {
            EndStatus::Completed => "completed".into(),
            EndStatus::Fault { t_s, reason } => format!("FAULT at {t_s:.2} s: {reason}"),
            EndStatus::Interrupted { t_s, reason } => {
                format!("INTERRUPTED at {t_s:.2} s: {reason}")
            }
            EndStatus::Incomplete { .. } => format!("INCOMPLETE: {}", self.incomplete_reason()),
            EndStatus::Unknown => "unknown (no events.csv)".into(),
        }
    }

    /// The outcome word: `completed`, `fault`, `interrupted`, `incomplete` or `unknown`.
    pub fn outcome(&self) -> &'static str {
        match self {
            EndStatus::Completed => "completed",
            EndStatus::Fault { .. } => "fault",
            EndStatus::Interrupted { .. } => "interrupted",
            EndStatus::Incomplete { .. } => "incomplete",
            EndStatus::Unknown => "unknown",
        }
    }

    /// True for [`EndStatus::Incomplete`].
    pub fn is_incomplete(&self) -> bool {
        matches!(self, EndStatus::Incomplete { .. })
    }

    /// Why an incomplete run's figures do not stand, e.g. `the run ended without a stop record
    /// (killed or still running): samples end at t = 501.20 s of 1200 s`; empty for the others.
    pub fn incomplete_reason(&self) -> String {
        let EndStatus::Incomplete {
            t_last_s,
            duration_s,
        } = self
        else {
            return String::new();
        };
        let head = "the run ended without a stop record (killed or still running)";
        match (t_last_s, duration_s) {
            (None, _) => format!("{head}: samples.csv has no rows"),
            (Some(t), None) => format!("{head}: samples end at t = {t:.2} s"),
            (Some(t), Some(d)) => format!("{head}: samples end at t = {t:.2} s of {d} s"),
        }
    }
}

/// One row of `events.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct Event {
    /// When (s).
    pub t_s: f64,
    /// The kind (`start`, `fault`, `signal`, ...).
    pub kind: String,
    /// Free text.
    pub detail: String,
}

/// Reads `events.csv`; `Ok(None)` when the file does not exist.
pub fn read_events(path: &Path) -> Result<Option<Vec<Event>>, ReportError> {
    let text = match std::fs::read_to_string(path) {
        Ok(text) => text,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(source) => {
            return Err(ReportError::Io {
                path: path.to_owned(),
                source,
            });
        }
    };
    let mut events = Vec::new();
    for (index, line) in text.lines().enumerate().skip(1) {
        if line.trim().is_empty() {
            continue;
        }
        let mut cells = line.splitn(3, ',');
        let t = cells.next().unwrap_or("").trim();
        let t_s = t
            .parse::<f64>()
            .ok()
            .filter(|t| t.is_finite())
            .ok_or_else(|| ReportError::Malformed {
                path: path.to_owned(),
                line: index as u64 + 1,
                reason: format!("`t_s` is `{t}`, not a number"),
            })?;
        let kind = cells.next().unwrap_or("").trim().to_string();
        let detail = cells.next().unwrap_or("").trim().to_string();
        events.push(Event { t_s, kind, detail });
    }
    Ok(Some(events))
}

/// How the run ended according to its events: [`EndStatus::Incomplete`] without a `stop` row
/// (the runner writes one at the very end of every run it finishes, whatever the reason); else
/// the first `fault`/`watchdog`, else the first `signal`, else completed; [`EndStatus::Unknown`]
/// without events. `t_last_s` is the last sample's time and `duration_s` the planned profile
/// time, for the incomplete case's message.
pub fn end_status(
    events: Option<&[Event]>,
    t_last_s: Option<f64>,
    duration_s: Option<f64>,
) -> EndStatus {
    let Some(events) = events else {
        return EndStatus::Unknown;
    };
    if !events.iter().any(|e| e.kind == "stop") {
        return EndStatus::Incomplete {
            t_last_s,
            duration_s,
        };
    }
    let first = |kinds: &[&str]| events.iter().find(|e| kinds.contains(&e.kind.as_str()));
    if let Some(e) = first(&["fault", "watchdog"]) {
        return EndStatus::Fault {
            t_s: e.t_s,
            reason: format!("{}: {}", e.kind, e.detail),
        };
    }
    if let Some(e) = first(&["signal"]) {
        return EndStatus::Interrupted {
            t_s: e.t_s,
            reason: e.detail.clone(),
        };
    }
    EndStatus::Completed
}

/// How many events of each kind.
pub fn event_counts(events: &[Event]) -> BTreeMap<String, usize> {
    let mut counts = BTreeMap::new();
    for e in events {
        *counts.entry(e.kind.clone()).or_insert(0) += 1;
    }
    counts
}

/// Reads `provenance.json` and `config.toml` (each optional) and the folder name into a
/// [`RunInfo`]. A file that exists but does not parse is an error naming it.
pub fn read_run_info(dir: &Path) -> Result<RunInfo, ReportError> {
    let name = folder_name(dir);
    let provenance = read_json(&dir.join("provenance.json"))?;
    let config = read_config(&dir.join("config.toml"))?;
    let lookup = |key: &str| {
        provenance
            .as_ref()
            .and_then(|p| text_of(p.get(key)?))
            .or_else(|| config.as_ref().and_then(|c| find_key(c, key)))
    };
    let from_name = NameParts::parse(&name);
    let pick = |key: &str, fallback: &str| lookup(key).unwrap_or_else(|| fallback.to_string());
    let get = |key: &str| provenance.as_ref().and_then(|p| p.get(key));
    Ok(RunInfo {
        experiment: pick("experiment", &from_name.experiment),
        profile: pick("profile", &from_name.profile),
        controller: pick("controller", &from_name.controller),
        feedback: pick("feedback", &from_name.feedback),
        seed: get("seed").and_then(Value::as_u64),
        git_commit: get("git_commit")
            .and_then(Value::as_str)
            .map(str::to_string),
        wall_time_s: get("wall_time_s")
            .and_then(Value::as_f64)
            .filter(|w| w.is_finite() && *w > 0.0),
        duration_s: get("duration_s")
            .and_then(Value::as_f64)
            .or_else(|| config.as_ref().and_then(|c| find_number(c, "duration_s")))
            .filter(|d| d.is_finite() && *d > 0.0),
        replay_of: get("replay_of").and_then(replay_words),
        name,
    })
}

/// A replay's provenance `replay_of` (`run_dir`, `overrides`) in words.
fn replay_words(replay: &Value) -> Option<String> {
    let dir = replay.get("run_dir")?.as_str()?;
    let overrides: Vec<&str> = replay
        .get("overrides")
        .and_then(Value::as_array)
        .map(|a| a.iter().filter_map(Value::as_str).collect())
        .unwrap_or_default();
    let with = if overrides.is_empty() {
        "with the run's own configuration".to_owned()
    } else {
        format!("with {}", overrides.join(", "))
    };
    Some(format!("`{dir}` {with}"))
}

fn folder_name(dir: &Path) -> String {
    let absolute = std::path::absolute(dir).unwrap_or_else(|_| dir.to_owned());
    absolute
        .file_name()
        .map_or_else(|| "run".into(), |n| n.to_string_lossy().into_owned())
}

fn read_json(path: &Path) -> Result<Option<Value>, ReportError> {
    match std::fs::read_to_string(path) {
        Ok(text) => serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| ReportError::BadFile {
                path: path.to_owned(),
                reason: e.to_string(),
            }),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(source) => Err(ReportError::Io {
            path: path.to_owned(),
            source,
        }),
    }
}

fn read_config(path: &Path) -> Result<Option<toml::Table>, ReportError> {
    match std::fs::read_to_string(path) {
        Ok(text) => text
            .parse::<toml::Table>()
            .map(Some)
            .map_err(|e| ReportError::BadFile {
                path: path.to_owned(),
                reason: e.to_string(),
            }),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(source) => Err(ReportError::Io {
            path: path.to_owned(),
            source,
        }),
    }
}

/// A provenance value as a name: a string (a path gives its file stem) or an object's
/// `name`/`path`.
fn text_of(value: &Value) -> Option<String> {
    match value {
        Value::String(s) if !s.is_empty() => Some(name_of(s)),
        Value::Object(map) => map
            .get("name")
            .or_else(|| map.get("path"))
            .and_then(text_of),
        _ => None,
    }
}

/// A file stem for a path-like string, else the string itself.
fn name_of(text: &str) -> String {
    if text.contains('/') || text.ends_with(".csv") || text.ends_with(".toml") {
        Path::new(text)
            .file_stem()
            .map_or_else(|| text.to_string(), |s| s.to_string_lossy().into_owned())
    } else {
        text.to_string()
    }
}

/// `key` at the top level of a TOML table or in any table below it (depth first).
fn find_key(table: &toml::Table, key: &str) -> Option<String> {
    if let Some(toml::Value::String(s)) = table.get(key) {
        return Some(name_of(s));
    }
    table.values().find_map(|v| match v {
        toml::Value::Table(t) => find_key(t, key),
        _ => None,
    })
}

/// A number `key` at the top level of a TOML table or in any table below it (depth first).
fn find_number(table: &toml::Table, key: &str) -> Option<f64> {
    match table.get(key) {
        Some(toml::Value::Float(v)) => return Some(*v),
        Some(toml::Value::Integer(v)) => return Some(*v as f64),
        _ => {}
    }
    table.values().find_map(|v| match v {
        toml::Value::Table(t) => find_number(t, key),
        _ => None,
    })
}

/// What a folder name says about its run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NameParts {
    /// The name without the UTC prefix and the repeat suffix.
    pub experiment: String,
    /// What is left after removing the controller and feedback tokens.
    pub profile: String,
    /// `catenary` or `taut` when the name says so.
    pub controller: String,
    /// `mocap-derated-kf`, `dgps-kf` or `mocap` when the name says so.
    pub feedback: String,
}

impl NameParts {
    /// Parses `[<YYYYMMDDTHHMMSSZ>-]<name>[-r<repeat>]`.
    pub fn parse(folder: &str) -> NameParts {
        let mut tokens: Vec<&str> = folder.split(['-', '_']).filter(|t| !t.is_empty()).collect();
        if tokens.first().is_some_and(|t| is_utc_stamp(t)) {
            tokens.remove(0);
        }
        if tokens.len() > 1 && tokens.last().is_some_and(|t| is_repeat(t)) {
            tokens.pop();
        }
        let experiment = tokens.join("-");
        let take = |tokens: &mut Vec<&str>, seq: &[&str]| -> bool {
            let at = tokens.windows(seq.len()).position(|w| w == seq);
            at.map(|i| tokens.drain(i..i + seq.len())).is_some()
        };
        let controller = ["catenary", "taut"]
            .into_iter()
            .find(|c| take(&mut tokens, &[c]))
            .unwrap_or("");
        let feedback = [
            ("mocap-derated-kf", &["mocap", "derated", "kf"][..]),
            ("dgps-kf", &["dgps", "kf"]),
            ("mocap", &["mocap"]),
        ]
        .into_iter()
        .find(|(_, seq)| take(&mut tokens, seq))
        .map_or("", |(name, _)| name);
        NameParts {
            profile: if tokens.is_empty() {
                experiment.clone()
            } else {
                tokens.join("-")
            },
            experiment,
            controller: controller.to_string(),
            feedback: feedback.to_string(),
        }
    }
}

fn is_utc_stamp(token: &str) -> bool {
    let b = token.as_bytes();
    b.len() == 16
        && b[8] == b'T'
        && b[15] == b'Z'
        && b[..8].iter().chain(&b[9..15]).all(u8::is_ascii_digit)
}

fn is_repeat(token: &str) -> bool {
    token.len() > 1 && token.starts_with('r') && token[1..].bytes().all(|b| b.is_ascii_digit())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn folder_names() {
        let p = NameParts::parse("20261213T142941Z-hpr-2-taut-r3");
        assert_eq!(
            (
                p.experiment.as_str(),
                p.profile.as_str(),
                p.controller.as_str()
            ),
            ("hpr-2-taut", "hpr-2", "taut")
        );
        let p = NameParts::parse("heave-only-catenary-mocap-derated-kf");
        assert_eq!(
            (
                p.profile.as_str(),
                p.controller.as_str(),
                p.feedback.as_str()
            ),
            ("heave-only", "catenary", "mocap-derated-kf")
        );
        let p = NameParts::parse("still");
        assert_eq!(
            (
                p.profile.as_str(),
                p.controller.as_str(),
                p.feedback.as_str()
            ),
            ("still", "", "")
        );
        let p = NameParts::parse("catenary");
        assert_eq!(
            (p.profile.as_str(), p.controller.as_str()),
            ("catenary", "catenary")
        );
    }

    #[test]
    fn end_status_rules() {
        let ev = |kind: &str, t_s: f64| Event {
            t_s,
            kind: kind.into(),
            detail: "why".into(),
        };
        assert_eq!(end_status(None, None, None), EndStatus::Unknown);
        assert_eq!(
            end_status(Some(&[ev("start", 0.0), ev("stop", 9.0)]), None, None),
            EndStatus::Completed
        );
        let fault = end_status(
            Some(&[ev("signal", 1.0), ev("fault", 2.0), ev("stop", 3.0)]),
            None,
            None,
        );
        assert_eq!(
            fault,
            EndStatus::Fault {
                t_s: 2.0,
                reason: "fault: why".into()
            }
        );
        let sig = end_status(
            Some(&[ev("start", 0.0), ev("signal", 3.0), ev("stop", 4.0)]),
            None,
            None,
        );
        assert_eq!(
            sig,
            EndStatus::Interrupted {
                t_s: 3.0,
                reason: "why".into()
            }
        );
        assert!(sig.describe().starts_with("INTERRUPTED"));
    }

    /// Regression (issue #8 C): a SIGKILLed run (no `stop` row) was reported "completed".
    #[test]
    fn a_run_without_a_stop_row_is_incomplete() {
        let ev = |kind: &str, t_s: f64| Event {
            t_s,
            kind: kind.into(),
            detail: String::new(),
        };
        let end = end_status(
            Some(&[ev("start", 0.0), ev("mode", 0.0)]),
            Some(501.2),
            Some(1200.0),
        );
        assert_eq!(end.outcome(), "incomplete");
        assert_eq!(
            end.describe(),
            "INCOMPLETE: the run ended without a stop record (killed or still running): \
             samples end at t = 501.20 s of 1200 s"
        );
        // A fault without the final stop row: the run did not finish its controlled stop.
        let faulted = end_status(Some(&[ev("start", 0.0), ev("fault", 3.0)]), None, None);
        assert!(faulted.is_incomplete());
    }

    #[test]
    fn provenance_values() {
        let v: Value = serde_json::json!({"profile": {"path": "profiles/waves/hpr-1.csv"}, "controller": "taut"});
        assert_eq!(text_of(&v["profile"]).as_deref(), Some("hpr-1"));
        assert_eq!(text_of(&v["controller"]).as_deref(), Some("taut"));
        let t: toml::Table = "[experiment]\nfeedback = \"mocap\"\n".parse().unwrap();
        assert_eq!(find_key(&t, "feedback").as_deref(), Some("mocap"));
    }
}
