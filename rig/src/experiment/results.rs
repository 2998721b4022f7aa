//! Results folders and provenance.
//!
//! A run writes `results/<UTC YYYYMMDDTHHMMSSZ>-<name>/`; a campaign writes
//! `results/<UTC>-<campaign>/<run name>/`. If a folder of that name exists (two runs within the
//! same second) `-2`, `-3`, … is appended. `provenance.json` records where a run came from.

use std::io;
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use serde::Serialize;

use crate::rt::{LatencySummary, PhaseLockSummary, RealtimeOptions, RealtimeOutcome};

/// A UTC time in the folder-name form `YYYYMMDDTHHMMSSZ`.
pub fn utc_stamp(time: SystemTime) -> String {
    let (y, mo, d, h, mi, s) = civil_utc(time);
    format!("{y:04}{mo:02}{d:02}T{h:02}{mi:02}{s:02}Z")
}

/// A UTC time in RFC 3339 form `YYYY-MM-DDTHH:MM:SSZ`.
pub fn utc_rfc3339(time: SystemTime) -> String {
    let (y, mo, d, h, mi, s) = civil_utc(time);
    format!("{y:04}-{mo:02}-{d:02}T{h:02}:{mi:02}:{s:02}Z")
}

/// (year, month, day, hour, minute, second) in UTC (the proleptic Gregorian calendar).
fn civil_utc(time: SystemTime) -> (i64, u32, u32, u32, u32, u32) {
    let secs = match time.duration_since(UNIX_EPOCH) {
        Ok(d) => d.as_secs() as i64,
        Err(e) => -(e.duration().as_secs() as i64),
    };
    let days = secs.div_euclid(86_400);
    let rem = secs.rem_euclid(86_400) as u32;
    // Howard Hinnant's days-from-civil inverse.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let y = yoe + era * 400 + i64::from(m <= 2);
    (y, m, d, rem / 3600, rem % 3600 / 60, rem % 60)
}

/// Creates `<root>/<stamp>-<name>` (or with `-2`, `-3`, … if it exists) and returns it.
pub fn create_run_folder(root: &Path, stamp: &str, name: &str) -> io::Result<PathBuf> {
    std::fs::create_dir_all(root)?;
    let base = format!("{stamp}-{name}");
    for n in 1..1000 {
        let candidate = if n == 1 {
            root.join(&base)
        } else {
            root.join(format!("{base}-{n}"))
        };
        match std::fs::create_dir(&candidate) {
            Ok(()) => return Ok(candidate),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e),
        }
    }
    Err(io::Error::other(format!(
        "{}: could not find a free folder name",
        root.join(base).display()
    )))
}

/// `provenance.json`.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Provenance {
    /// The `rig` crate version.
    pub version: String,
    /// The commit the `rig` binary was built from, when it was built from a git checkout.
    pub git_commit: Option<String>,
    /// Whether that build's source tree had uncommitted changes (`None`: unknown).
    pub git_dirty: Option<bool>,
    /// The experiment's name.
    pub experiment: String,
    /// The run's folder name (the experiment name, with `-r<repeat>` in campaigns).
    pub run: String,
    /// The campaign's name, in a campaign.
    pub campaign: Option<String>,
    /// The plant's seed.
    pub seed: u64,
    /// The command line.
    pub command_line: Vec<String>,
    /// Start time (UTC, RFC 3339).
    pub start_time_utc: String,
    /// `sim` or `hw`.
    pub backend: String,
    /// `catenary` or `taut`.
    pub controller: String,
    /// `mocap`, `mocap-derated-kf` or `dgps-kf`.
    pub feedback: String,
    /// The profile's name (its file stem), used to group runs in comparisons.
    pub profile: String,
    /// The profile file as given (resolved against the experiment file).
    pub profile_path: String,
    /// The profile's `#` metadata lines.
    pub profile_metadata: Vec<String>,
    /// The experiment file.
    pub experiment_file: String,
    /// The rig file.
    pub rig_file: String,
    /// Requested run length (s).
    pub duration_s: f64,
    /// Filled in at the end of the run.
    pub timing: Option<RunTiming>,
    /// Wall time of the tick loop (s), filled in at the end (also in `timing`).
    pub wall_time_s: Option<f64>,
    /// Run time / wall time, filled in at the end (also in `timing`).
    pub real_time_factor: Option<f64>,
    /// How the run ended: `completed`, `fault`, `interrupted` (filled in at the end).
    pub outcome: Option<String>,
    /// Why it ended (filled in at the end).
    pub stop_reason: Option<String>,
    /// Rows written to samples.csv (filled in at the end).
    pub logged_rows: Option<u64>,
    /// Non-finite values written as empty cells (filled in at the end; should be 0).
    pub non_finite_values: Option<u64>,
    /// The run's recording (`replay.mcap`, docs/replay.md): messages written, or why not.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub recording: Option<String>,
    /// `true` for a `rig replay` run (absent otherwise).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub replay: bool,
    /// A replay's source run and overrides.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub replay_of: Option<ReplaySource>,
}

/// What a replay replayed (`provenance.json` `replay_of`).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ReplaySource {
    /// The source run folder.
    pub run_dir: String,
    /// The overrides applied (`key = value`, in order), empty for a replay of the run as it was.
    pub overrides: Vec<String>,
    /// What replay is: recorded readings, new commands (open loop).
    pub mode: String,
}

/// The run's own timing.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct RunTiming {
    /// Ticks run.
    pub ticks: u64,
    /// Simulated (or real) time covered (s).
    pub run_time_s: f64,
    /// Wall time of the tick loop, logging included (s).
    pub wall_time_s: f64,
    /// run_time_s / wall_time_s.
    pub real_time_factor: f64,
    /// Ticks later than one period (real time only; 0 in lock step).
    pub deadline_misses: u64,
    /// The largest tick lateness (s).
    pub max_tick_lateness_s: f64,
    /// Tick lateness (wake-up − deadline) over the run: count, mean, p50, p99, max (s), from the
    /// run clock's histogram (1 µs bins, quantiles ≤ 1 µs above the truth). Real time only.
    pub tick_lateness: Option<LatencySummary>,
    /// The backend's surrogate datagram → spool command latency, where it measures it.
    pub datagram_to_command: Option<LatencySummary>,
    /// `[realtime]` as asked for and as obtained on the tick thread (real time only).
    pub realtime: Option<RealtimeRecord>,
    /// What the phase lock to the surrogate stream did (real time with a surrogate and
    /// `phase_lock = true`).
    pub phase_lock: Option<PhaseLockSummary>,
}

/// The `[realtime]` options of a run and what the system granted.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct RealtimeRecord {
    /// As in the experiment file (defaults filled in).
    pub requested: RealtimeOptions,
    /// SCHED_FIFO, memory locking and the timer slack on the tick thread.
    pub obtained: RealtimeOutcome,
}

impl Provenance {
    /// Writes `provenance.json` into `dir`.
    pub fn write(&self, dir: &Path) -> io::Result<()> {
        let text = serde_json::to_string_pretty(self).map_err(io::Error::other)?;
        std::fs::write(dir.join("provenance.json"), text + "\n")
    }
}

/// The commit this binary was built from (`git rev-parse HEAD` of its source tree at build time,
/// recorded by `rig/build.rs`, which the binary's package shares), or `None` for a build outside a
/// git checkout. Never the commit of whatever repository the current directory is in.
pub fn git_commit() -> Option<String> {
    let hash = env!("RIG_GIT_COMMIT");
    (hash.len() >= 7 && hash.chars().all(|c| c.is_ascii_hexdigit())).then(|| hash.to_owned())
}

/// Whether the source tree differed from [`git_commit`] when this binary was built (uncommitted or
/// untracked files), or `None` when that is unknown.
pub fn git_dirty() -> Option<bool> {
    match env!("RIG_GIT_DIRTY") {
        "true" => Some(true),
        "false" => Some(false),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn stamps_are_utc_calendar_times() {
        assert_eq!(utc_stamp(UNIX_EPOCH), "19700101T000000Z");
        // 2026-12-13T14:29:42Z = 1797172182 s.
        let t = UNIX_EPOCH + Duration::from_secs(1_797_172_182);
        assert_eq!(utc_stamp(t), "20261213T142942Z");
        assert_eq!(utc_rfc3339(t), "2026-12-13T14:29:42Z");
        // A leap day: 2024-02-29T23:59:59Z = 1709251199 s.
        let t = UNIX_EPOCH + Duration::from_secs(1_709_251_199);
        assert_eq!(utc_stamp(t), "20240229T235959Z");
    }

    #[test]
    fn folders_never_collide() {
        let root = std::env::temp_dir().join(format!("rig-results-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let a = create_run_folder(&root, "20260101T000000Z", "x").unwrap();
        let b = create_run_folder(&root, "20260101T000000Z", "x").unwrap();
        assert_ne!(a, b);
        assert!(b.ends_with("20260101T000000Z-x-2"));
        std::fs::remove_dir_all(&root).unwrap();
    }
}
