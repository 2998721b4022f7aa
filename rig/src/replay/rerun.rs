//! A replay run (`rig replay RUN_DIR`): the run's models rebuilt from its folder's `config.toml`
//! (with any [`super::overrides`]), the recorded readings fed through the same tick by a
//! [`ReplayBackend`] (its clock returns the recorded lateness), into a new run folder, and a comparison of the two
//! summaries beside it.
//!
//! Nothing outside the run folder is read: the experiment, the rig (with the plant overrides
//! merged) and the controller, filter and gate parameters come from `config.toml`, the profile
//! from the recording's `profile` attachment.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::SystemTime;

use serde::Deserialize;

use super::file::{FILE_NAME, Recording, RecordingError, read_recording};
use super::overrides::{self, Override, OverrideError};
use super::source::ReplayBackend;
use crate::config::{ConfigError, Validate, load_toml};
use crate::experiment::ExperimentFile;
use crate::experiment::execute::{
    ExecOptions, ExperimentError, ResolvedRun, RigBuilder, RunHooks, RunRecord, execute_with,
};
use crate::experiment::results::{ReplaySource, utc_stamp};
use crate::experiment::sim::SimBuilder;
use crate::profile::Profile;
use crate::report::{Comparison, ReportError, Summary};
use crate::rigfile::RigTable;

/// What replay is, for provenance.
pub const MODE: &str = "open loop: the recorded readings through this tick, new commands";

/// Why a replay could not be done.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// RUN_DIR is not a replayable run folder.
    #[error("{path}: {reason}")]
    BadRun {
        /// The folder or file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// The recording is missing, truncated or damaged.
    #[error(transparent)]
    Recording(#[from] RecordingError),
    /// An override was refused.
    #[error(transparent)]
    Override(#[from] OverrideError),
    /// The run's configuration (with the overrides) does not build, or the results could not
    /// be written.
    #[error(transparent)]
    Experiment(#[from] ExperimentError),
    /// Writing the comparison failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The summaries could not be compared.
    #[error(transparent)]
    Report(#[from] ReportError),
}

impl ReplayError {
    /// Bad input (exit 2): the folder, its recording or configuration, an override.
    pub fn is_bad_input(&self) -> bool {
        match self {
            ReplayError::BadRun { .. } | ReplayError::Override(_) => true,
            ReplayError::Recording(e) => !matches!(e, RecordingError::Io { .. }),
            ReplayError::Experiment(e) => e.is_bad_input(),
            ReplayError::Io { .. } | ReplayError::Report(_) => false,
        }
    }
}

fn bad(path: &Path, reason: impl Into<String>) -> ReplayError {
    ReplayError::BadRun {
        path: path.to_owned(),
        reason: reason.into(),
    }
}

/// What to replay.
pub struct ReplayRequest<'a> {
    /// The run folder.
    pub run_dir: &'a Path,
    /// Where the replay's folder goes (default: beside the run's).
    pub out: Option<&'a Path>,
    /// The overrides, applied in order.
    pub overrides: &'a [Override],
    /// The command line, for provenance.
    pub command_line: &'a [String],
    /// The process's stop flag (a replay is not interrupted by it: see docs/replay.md).
    pub stop_flag: &'a AtomicBool,
}

/// What a replay produced.
#[derive(Debug)]
pub struct ReplayOutcome {
    /// The replay's run.
    pub record: RunRecord,
    /// The replay's summary (or why it could not be written).
    pub summary: Result<Summary, ReportError>,
    /// The source run and the replay side by side (`comparison.json`/`.md` in the replay's
    /// folder).
    pub comparison: Result<Comparison, ReplayError>,
}

/// The run's configuration rebuilt for a replay.
struct Rebuilt {
    run: ResolvedRun,
    devices: Option<toml::Value>,
    overrides: Vec<String>,
}

/// Replays `request.run_dir` (module docs).
pub fn replay(
    request: &ReplayRequest<'_>,
    progress: &mut dyn FnMut(f64),
) -> Result<ReplayOutcome, ReplayError> {
    let dir = request.run_dir;
    if !dir.is_dir() {
        return Err(bad(dir, "not a run folder (no such directory)"));
    }
    let recording_path = dir.join(FILE_NAME);
    if !recording_path.is_file() {
        return Err(bad(
            &recording_path,
            "missing: the run has no recording (a run folder written before runs were \
             recorded cannot be replayed)",
        ));
    }
    let recording = Arc::new(read_recording(&recording_path)?);
    let rebuilt = rebuild(dir, &recording, request.overrides)?;
    let Rebuilt {
        mut run,
        devices,
        overrides,
    } = rebuilt;
    let mut prepared = SimBuilder.prepare(&run)?;
    let flag = Arc::new(AtomicBool::new(false));
    prepared.backend = Box::new(ReplayBackend::new(recording.clone(), flag.clone()));
    if let Some(d) = devices {
        prepared.models.resolved.insert("devices".into(), d);
    }
    let parent = match request.out {
        Some(out) => out.to_owned(),
        None => std::path::absolute(dir)
            .ok()
            .and_then(|d| d.parent().map(Path::to_owned))
            .unwrap_or_else(|| PathBuf::from(".")),
    };
    run.run_name = free_name(&parent, &folder_name(dir));
    let options = ExecOptions {
        out_dir: &parent,
        stamp: None,
        command_line: request.command_line,
        stop_flag: request.stop_flag,
    };
    let hooks = RunHooks {
        stop_flag: Some(flag),
        profile_bytes: Some(recording.header.profile.clone()),
        replay_of: Some(ReplaySource {
            run_dir: dir.display().to_string(),
            overrides,
            mode: MODE.to_owned(),
        }),
    };
    let record = execute_with(&run, prepared, &options, hooks, progress)?;
    let summary = crate::report::summarize_dir(&record.dir);
    let comparison = compare(dir, &record.dir);
    Ok(ReplayOutcome {
        record,
        summary,
        comparison,
    })
}

/// The run as `config.toml` and the recording describe it, with the overrides applied.
fn rebuild(dir: &Path, recording: &Recording, given: &[Override]) -> Result<Rebuilt, ReplayError> {
    let config_path = dir.join("config.toml");
    if !config_path.is_file() {
        return Err(bad(
            &config_path,
            "missing: a run folder holds its config.toml",
        ));
    }
    let config: toml::Table = load_toml(&config_path).map_err(ExperimentError::from)?;
    let table = |key: &str| {
        config
            .get(key)
            .and_then(toml::Value::as_table)
            .cloned()
            .ok_or_else(|| {
                bad(
                    &config_path,
                    format!("no [{key}] table: not a run's config.toml"),
                )
            })
    };
    let mut experiment = table("experiment")?;
    // The models are built from the run's own rig table (the plant overrides merged); errors
    // name config.toml and the key `rig.…`.
    let rig = RigTable::within(table("rig")?, &config_path, "rig");
    let overrides = overrides::apply(&mut experiment, &config, given)?;
    // The rig table has the experiment's [plant] overrides merged already.
    experiment.insert("plant".into(), toml::Value::Table(toml::Table::new()));
    let e = ExperimentFile::deserialize(toml::Value::Table(experiment)).map_err(|err| {
        ExperimentError::from(ConfigError::Syntax {
            path: config_path.clone(),
            message: format!("[experiment] (with the overrides): {err}"),
        })
    })?;
    e.validate().map_err(|err| {
        ExperimentError::from(ConfigError::Invalid {
            path: config_path.clone(),
            key: format!("experiment.{}", err.key),
            reason: format!("{} (with the overrides)", err.reason),
        })
    })?;
    let recording_path = dir.join(FILE_NAME);
    if recording.header.tick_rate_hz != e.rates.tick_rate_hz {
        return Err(bad(
            &recording_path,
            format!(
                "recorded at {} Hz but config.toml's rates.tick_rate_hz is {} Hz",
                recording.header.tick_rate_hz, e.rates.tick_rate_hz
            ),
        ));
    }
    let text = std::str::from_utf8(&recording.header.profile).map_err(|err| {
        bad(
            &recording_path,
            format!("the profile attachment is not UTF-8: {err}"),
        )
    })?;
    if text.is_empty() {
        return Err(bad(
            &recording_path,
            "the recording has no profile attachment",
        ));
    }
    let profile_path = e.profile.clone();
    let profile = Profile::parse(text, &profile_path).map_err(ExperimentError::from)?;
    let profile_s = e.duration_s.unwrap_or_else(|| profile.duration_s());
    // The original run's rig file, for provenance (nothing is read from it).
    let rig_path = e.rig.clone().unwrap_or_default();
    Ok(Rebuilt {
        run: ResolvedRun {
            run_name: String::new(),
            campaign: None,
            experiment_path: config_path,
            experiment: e,
            profile_path,
            rig_path,
            rig,
            profile,
            profile_s,
        },
        devices: config.get("devices").cloned(),
        overrides,
    })
}

fn folder_name(dir: &Path) -> String {
    std::path::absolute(dir)
        .ok()
        .and_then(|d| d.file_name().map(|n| n.to_string_lossy().into_owned()))
        .unwrap_or_else(|| "run".into())
}

/// `<run>-replay-<UTC stamp>`, with `-2`, `-3`, … when that exists in `parent`.
fn free_name(parent: &Path, run: &str) -> String {
    let base = format!("{run}-replay-{}", utc_stamp(SystemTime::now()));
    (1..)
        .map(|n| {
            if n == 1 {
                base.clone()
            } else {
                format!("{base}-{n}")
            }
        })
        .find(|name| !parent.join(name).exists())
        .unwrap_or(base)
}

/// The source run's summary (its `summary.json`, else summarized) beside the replay's, written
/// as `comparison.json` and `comparison.md` into the replay's folder.
fn compare(source: &Path, replay: &Path) -> Result<Comparison, ReplayError> {
    let summary = |dir: &Path| {
        crate::report::read_summary(&dir.join("summary.json"))
            .or_else(|_| crate::report::summarize_dir(dir))
    };
    let summaries = [summary(source)?, summary(replay)?];
    let name = format!("{} replayed", folder_name(source));
    let comparison = Comparison::from_summaries(&name, &summaries);
    let json_path = replay.join("comparison.json");
    let json = serde_json::to_string_pretty(&comparison).map_err(|e| ReplayError::Io {
        path: json_path.clone(),
        source: std::io::Error::other(e),
    })?;
    let io = |path: &Path| {
        let path = path.to_owned();
        move |source| ReplayError::Io { path, source }
    };
    std::fs::write(&json_path, json + "\n").map_err(io(&json_path))?;
    let md_path = replay.join("comparison.md");
    std::fs::write(&md_path, comparison.to_markdown()).map_err(io(&md_path))?;
    Ok(comparison)
}
