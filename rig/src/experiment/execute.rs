//! One run from start to end: resolve the experiment, prepare the parts, create the results
//! folder, write `config.toml` and `provenance.json`, run the tick loop with the logger, and
//! record the outcome and timing in `provenance.json`.
//!
//! The parts come from a [`RigBuilder`]: [`super::sim::SimBuilder`] for the simulated plant,
//! [`super::hw::HwBuilder`] for real devices (or `rig plant`) in real time.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, OnceLock};
use std::time::SystemTime;

use super::assembly::Models;
use super::campaign::PlannedRun;
use super::logger::{EventDetail, EventKind, Logger};
use super::results::{
    Provenance, RealtimeRecord, ReplaySource, RunTiming, create_run_folder, git_commit, git_dirty,
    utc_rfc3339,
};
use super::runner::{LoopParts, LoopPlan, LoopResult, run_loop};
use super::seams::Backend;
use super::spec::ExperimentFile;
use crate::config::ConfigError;
use crate::profile::{Profile, ProfileError};
use crate::rigfile::RigTable;
use crate::rt::{PhaseLockState, ThreadRealtime};

/// Why a run could not be done (a run that starts and then faults is not an error: see
/// [`RunRecord::result`]).
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    /// A configuration file is unreadable or invalid (names file, key and reason).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The profile is unreadable or malformed.
    #[error(transparent)]
    Profile(#[from] ProfileError),
    /// The profile does not fit the mechanism: nothing moved.
    #[error("{path}: the profile is not feasible on this rig:\n{report}")]
    Infeasible {
        /// The profile.
        path: PathBuf,
        /// Every violation.
        report: String,
    },
    /// The run could not be set up (the plant or a model refused its configuration).
    #[error("{path}: {reason}")]
    Setup {
        /// The experiment file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// The results could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
}

impl ExperimentError {
    /// Whether the error is bad input (exit 2): configuration, profile, setup.
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            ExperimentError::Config(_)
                | ExperimentError::Profile(_)
                | ExperimentError::Setup { .. }
        )
    }
}

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> ExperimentError + '_ {
    move |source| ExperimentError::Io {
        path: path.to_owned(),
        source,
    }
}

/// An experiment ready to prepare: files read, paths resolved.
#[derive(Debug, Clone)]
pub struct ResolvedRun {
    /// The run's name (folder name).
    pub run_name: String,
    /// The campaign's name, in a campaign.
    pub campaign: Option<String>,
    /// The experiment file.
    pub experiment_path: PathBuf,
    /// The experiment (seed and duration overrides applied).
    pub experiment: ExperimentFile,
    /// The profile file.
    pub profile_path: PathBuf,
    /// The rig file (provenance, `config.toml`).
    pub rig_path: PathBuf,
    /// The rig configuration the models are built from, with where it came from: the rig
    /// file's content, or in a replay the run's `config.toml` `[rig]` (errors name that file
    /// and the key there).
    pub rig: RigTable,
    /// The profile.
    pub profile: Profile,
    /// How much of the profile to play (s).
    pub profile_s: f64,
}

/// Reads the profile and the rig file and resolves paths.
pub fn resolve(
    planned: &PlannedRun,
    campaign: Option<&str>,
) -> Result<ResolvedRun, ExperimentError> {
    let e = &planned.experiment;
    let profile_path = e.profile_path(&planned.source);
    let rig_path = e.rig_path(&planned.source);
    let profile = Profile::read(&profile_path)?;
    let profile_s = e.duration_s.unwrap_or_else(|| profile.duration_s());
    if profile_s.is_nan() || profile_s <= 0.0 {
        return Err(ConfigError::Invalid {
            path: planned.source.clone(),
            key: "duration_s".into(),
            reason: format!(
                "the profile {} lasts {} s: give a duration_s > 0",
                profile_path.display(),
                profile.duration_s()
            ),
        }
        .into());
    }
    let rig = RigTable::read(&rig_path)?;
    Ok(ResolvedRun {
        run_name: planned.run_name.clone(),
        campaign: campaign.map(str::to_owned),
        experiment_path: planned.source.clone(),
        experiment: e.clone(),
        profile_path,
        rig_path,
        rig,
        profile,
        profile_s,
    })
}

/// Checks that every `[[faults]]` entry starts before the run ends (`ramp_in_s` + the run's
/// `duration_s`): a fault after the end would never be injected, and the run would pass without
/// the test it was written for. The error names the experiment file and the key.
pub fn check_fault_times(run: &ResolvedRun, ramp_in_s: f64) -> Result<(), ExperimentError> {
    let end_s = ramp_in_s + run.profile_s;
    let Some((index, fault)) = run
        .experiment
        .faults
        .iter()
        .enumerate()
        .find(|(_, f)| f.at_s >= end_s)
    else {
        return Ok(());
    };
    let ramp = if ramp_in_s > 0.0 {
        format!(" after a {ramp_in_s} s ramp in from neutral")
    } else {
        String::new()
    };
    Err(ConfigError::Invalid {
        path: run.experiment_path.clone(),
        key: format!("faults[{index}].at_s"),
        reason: format!(
            "{} s is not before the end of run `{}` at {end_s} s (duration_s = {} s{ramp}): the \
             fault would never be injected",
            fault.at_s, run.run_name, run.profile_s
        ),
    }
    .into())
}

/// Everything a run drives, owned: the backend and the shared models
/// ([`super::assembly::assemble`]).
pub struct PreparedRun {
    /// The rig.
    pub backend: Box<dyn Backend>,
    /// The models the tick drives.
    pub models: Models,
    /// The run's folder as the backend sees it: [`execute`] names it once it exists.
    pub folder: RunFolder,
}

/// A run's results folder as the parts see it: unknown while the run is prepared (every run of
/// a campaign is prepared before the first folder is made, so a refused run leaves none), then
/// named by [`execute`] once the folder exists, before the backend starts. A backend that
/// writes files of its own into the folder (the hardware backend's raw wire captures) is built
/// with a clone and reads it when it starts ([`super::seams::Lifecycle::start`]).
#[derive(Debug, Clone, Default)]
pub struct RunFolder(Arc<OnceLock<PathBuf>>);

impl RunFolder {
    /// The folder, once [`execute`] created it.
    pub fn get(&self) -> Option<&Path> {
        self.0.get().map(PathBuf::as_path)
    }

    /// Names the folder; only the first call counts (one run, one folder).
    pub fn set(&self, dir: &Path) {
        let _ = self.0.set(dir.to_owned());
    }
}

/// Builds the parts of a run.
pub trait RigBuilder {
    /// Checks the profile against the mechanism and builds every part.
    fn prepare(&self, run: &ResolvedRun) -> Result<PreparedRun, ExperimentError>;
}

/// How to execute.
pub struct ExecOptions<'a> {
    /// The folder the run folder goes into (`results/`, or the campaign folder).
    pub out_dir: &'a Path,
    /// Folder-name time stamp (`YYYYMMDDTHHMMSSZ`), or `None` inside a campaign folder.
    pub stamp: Option<&'a str>,
    /// The command line, for provenance.
    pub command_line: &'a [String],
    /// Set by SIGINT/SIGTERM/SIGHUP.
    pub stop_flag: &'a AtomicBool,
}

/// What a run produced.
#[derive(Debug, Clone)]
pub struct RunRecord {
    /// The run folder.
    pub dir: PathBuf,
    /// How the loop ended.
    pub result: LoopResult,
    /// The provenance as written.
    pub provenance: Provenance,
}

/// What a replay ([`crate::replay`]) changes in [`execute_with`]; the default is a plain run.
#[derive(Default)]
pub struct RunHooks {
    /// The stop flag the backend sets itself (replay: at the recorded tick), instead of
    /// [`ExecOptions::stop_flag`].
    pub stop_flag: Option<Arc<AtomicBool>>,
    /// The profile file's bytes for the recording (else read from the profile's path).
    pub profile_bytes: Option<Vec<u8>>,
    /// A replay's source, for provenance.
    pub replay_of: Option<ReplaySource>,
}

/// Runs one prepared experiment into a new results folder.
pub fn execute(
    run: &ResolvedRun,
    prepared: PreparedRun,
    options: &ExecOptions<'_>,
    progress: &mut dyn FnMut(f64),
) -> Result<RunRecord, ExperimentError> {
    execute_with(run, prepared, options, RunHooks::default(), progress)
}

/// [`execute`] with a replay's [`RunHooks`]. Every run records what its backend delivered into
/// `replay.mcap` ([`crate::replay`]).
pub fn execute_with(
    run: &ResolvedRun,
    mut prepared: PreparedRun,
    options: &ExecOptions<'_>,
    hooks: RunHooks,
    progress: &mut dyn FnMut(f64),
) -> Result<RunRecord, ExperimentError> {
    let start = SystemTime::now();
    // Everything that can fail on the run's own values fails before the folder exists.
    check_fault_times(run, prepared.models.ramp_in_s)?;
    let config = config_text(run, &prepared)?;
    let dir = match options.stamp {
        Some(stamp) => create_run_folder(options.out_dir, stamp, &run.run_name),
        None => std::fs::create_dir_all(options.out_dir)
            .and_then(|_| create_run_folder_plain(options.out_dir, &run.run_name)),
    }
    .map_err(io_error(options.out_dir))?;
    prepared.folder.set(&dir);
    let config_path = dir.join("config.toml");
    std::fs::write(&config_path, config).map_err(io_error(&config_path))?;
    let mut provenance = provenance(run, options, start);
    provenance.replay = hooks.replay_of.is_some();
    provenance.replay_of = hooks.replay_of;
    provenance.write(&dir).map_err(io_error(&dir))?;

    let mut logger =
        Logger::with_theory(&dir, 1024, prepared.models.theory).map_err(io_error(&dir))?;
    logger.event(
        0.0,
        EventKind::Start,
        EventDetail::Text(format!(
            "{} controller={} feedback={} seed={} profile={}",
            run.run_name,
            run.experiment.controller.as_str(),
            run.experiment.feedback.as_str(),
            run.experiment.seed,
            run.profile_path.display()
        )),
    );
    let e = &run.experiment;
    let plan = LoopPlan {
        profile: &run.profile,
        ramp_in_s: prepared.models.ramp_in_s,
        profile_s: run.profile_s,
        rates: e.rates,
        safety: e.safety,
        faults: &e.faults,
        feedback: e.feedback,
        uses_relative_position: e.controller.uses_relative_position(),
        gravity_mps2: prepared.models.gravity_mps2,
    };
    // A real-time backend (its own clock: absolute deadlines) gets `[realtime]` applied to this
    // thread for the loop; the simulation runs in lock step.
    let real_time = prepared.backend.is_real_time();
    let realtime_guard = real_time.then(|| apply_realtime(&e.realtime, &mut logger));
    let mut recorder = crate::replay::start_recording(&dir, run, start, hooks.profile_bytes);
    let tick_flag = AtomicBool::new(false);
    let signal = hooks.stop_flag.as_deref().unwrap_or(options.stop_flag);
    let mut backend = crate::replay::RecordingBackend::new(
        prepared.backend.as_mut(),
        recorder.as_mut().ok(),
        signal,
        &tick_flag,
    );
    let parts = LoopParts {
        backend: &mut backend,
        kinematics: prepared.models.kinematics.as_mut(),
        controller: prepared.models.controller.as_mut(),
        filter: prepared.models.filter.as_mut(),
        gate: prepared.models.gate.as_mut(),
        hold: prepared.models.hold.as_mut(),
    };
    let result = run_loop(parts, &plan, &mut logger, &tick_flag, progress);
    drop(backend);
    provenance.recording = Some(crate::replay::finish_recording(
        recorder,
        &mut logger,
        &result,
    ));
    // Back to normal scheduling and timer slack before the teardown.
    let obtained = realtime_guard.map(|g| g.outcome().clone());
    let report = prepared.backend.real_time_report();
    let phase_lock = report.as_ref().and_then(|r| r.phase_lock.clone());
    if let Some(p) = &phase_lock {
        if p.state != PhaseLockState::Locked {
            tracing::warn!("phase lock: {}", p.message);
        }
        logger.event(
            result.run_time_s,
            EventKind::Info,
            EventDetail::Text(format!("phase lock: {}", p.message)),
        );
    }
    let timing = RunTiming {
        ticks: result.ticks,
        run_time_s: result.run_time_s,
        wall_time_s: result.wall_time_s,
        real_time_factor: if result.wall_time_s > 0.0 {
            result.run_time_s / result.wall_time_s
        } else {
            0.0
        },
        deadline_misses: result.deadline_misses,
        max_tick_lateness_s: result.max_tick_lateness_s,
        tick_lateness: report.as_ref().map(|r| r.tick_lateness),
        datagram_to_command: report.as_ref().and_then(|r| r.datagram_to_command),
        realtime: obtained.map(|obtained| RealtimeRecord {
            requested: e.realtime,
            obtained,
        }),
        phase_lock,
    };
    let stats = logger.finish().map_err(io_error(&dir))?;
    provenance.wall_time_s = Some(timing.wall_time_s);
    provenance.real_time_factor = Some(timing.real_time_factor);
    provenance.timing = Some(timing);
    provenance.outcome = Some(result.stop.outcome().to_owned());
    provenance.stop_reason = Some(result.stop.to_string());
    provenance.logged_rows = Some(stats.rows);
    provenance.non_finite_values = Some(stats.non_finite);
    provenance.write(&dir).map_err(io_error(&dir))?;
    Ok(RunRecord {
        dir,
        result,
        provenance,
    })
}

/// Applies `[realtime]` to the calling thread (the tick loop's) and logs what was refused as an
/// `info` event (the warning itself also goes to the log output); the guard restores the thread.
fn apply_realtime(options: &crate::rt::RealtimeOptions, logger: &mut Logger) -> ThreadRealtime {
    let guard = ThreadRealtime::apply(options);
    let o = guard.outcome();
    for warning in o.warnings() {
        logger.event(
            0.0,
            EventKind::Info,
            EventDetail::Text(format!("realtime: {warning}")),
        );
    }
    logger.event(
        0.0,
        EventKind::Info,
        EventDetail::Text(format!(
            "realtime: sched_fifo {}, lock_memory {}, timer slack {} ns, spin {} µs",
            o.sched_fifo.label(),
            o.lock_memory.label(),
            o.timer_slack_ns,
            options.spin_us
        )),
    );
    guard
}

fn create_run_folder_plain(parent: &Path, name: &str) -> std::io::Result<PathBuf> {
    let dir = parent.join(name);
    std::fs::create_dir(&dir)?;
    Ok(dir)
}

fn provenance(run: &ResolvedRun, options: &ExecOptions<'_>, start: SystemTime) -> Provenance {
    let e = &run.experiment;
    Provenance {
        version: env!("CARGO_PKG_VERSION").to_owned(),
        git_commit: git_commit(),
        git_dirty: git_dirty(),
        experiment: e.name.clone(),
        run: run.run_name.clone(),
        campaign: run.campaign.clone(),
        seed: e.seed,
        command_line: options.command_line.to_vec(),
        start_time_utc: utc_rfc3339(start),
        backend: e.backend.as_str().to_owned(),
        controller: e.controller.as_str().to_owned(),
        feedback: e.feedback.as_str().to_owned(),
        profile: run
            .profile_path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
        profile_path: run.profile_path.display().to_string(),
        profile_metadata: run.profile.metadata.clone(),
        experiment_file: run.experiment_path.display().to_string(),
        rig_file: run.rig_path.display().to_string(),
        duration_s: run.profile_s,
        timing: None,
        wall_time_s: None,
        real_time_factor: None,
        outcome: None,
        stop_reason: None,
        logged_rows: None,
        non_finite_values: None,
        recording: None,
        replay: false,
        replay_of: None,
    }
}

/// The text of `config.toml`: `[experiment]` as resolved (paths, duration, seed) plus the
/// builder's tables.
fn config_text(run: &ResolvedRun, prepared: &PreparedRun) -> Result<String, ExperimentError> {
    let mut e = run.experiment.clone();
    e.profile = run.profile_path.clone();
    e.rig = Some(run.rig_path.clone());
    e.duration_s = Some(run.profile_s);
    let mut table = toml::Table::new();
    let experiment = toml::Table::try_from(&e).map_err(|err| ExperimentError::Setup {
        path: run.experiment_path.clone(),
        reason: format!("cannot write the resolved configuration: {err}"),
    })?;
    table.insert("experiment".into(), toml::Value::Table(experiment));
    for (k, v) in &prepared.models.resolved {
        table.insert(k.clone(), v.clone());
    }
    let header = format!(
        "# The resolved configuration of run `{}`: the experiment file {} with every default\n\
         # filled in, and the rig file {} with the experiment's [plant] overrides merged.\n",
        run.run_name,
        run.experiment_path.display(),
        run.rig_path.display()
    );
    let body = toml::to_string(&table).map_err(|err| ExperimentError::Setup {
        path: run.experiment_path.clone(),
        reason: format!("cannot write the resolved configuration: {err}"),
    })?;
    Ok(header + &body)
}

#[cfg(test)]
#[path = "execute_tests.rs"]
mod tests;
