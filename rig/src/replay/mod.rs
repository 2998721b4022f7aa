//! Recording and replay of runs (docs/replay.md).
//!
//! Every run records what its backend delivered each tick, and what the tick sent, in
//! `replay.mcap` in its run folder; `rig replay RUN_DIR` feeds the recorded readings through the
//! same tick again ([`rerun`]).
//!
//! | module | what |
//! |---|---|
//! | [`record`] | the per-tick record and the tap on the run's backend (the seam, recording side) |
//! | [`source`] | the replay backend and its scripted clock over a recording (the seam, replay side) |
//! | [`codec`] | the `rig.replay.v1` message layouts |
//! | [`file`] | the MCAP writer thread and the reader |
//! | [`overrides`] | `--set`, `--filter`, `--experiment` over a run's configuration |
//! | [`rerun`] | a replay run: configuration from the run folder, the tick, the comparison |

pub mod codec;
pub mod file;
pub mod overrides;
pub mod record;
pub mod rerun;
pub mod source;

use std::path::Path;
use std::time::{SystemTime, UNIX_EPOCH};

pub use file::{Recording, RecordingError, RecordingHeader, RecordingWriter, read_recording};
pub use record::{RecordingBackend, TickRecord};
pub use source::{ReplayBackend, ScriptedClock};

use crate::experiment::execute::ResolvedRun;
use crate::experiment::logger::{EventDetail, EventKind, Logger};
use crate::experiment::runner::LoopResult;

/// Opens `replay.mcap` in `dir` for `run` started at `start` (the profile's bytes from
/// `profile`, else from its file).
pub fn start_recording(
    dir: &Path,
    run: &ResolvedRun,
    start: SystemTime,
    profile: Option<Vec<u8>>,
) -> Result<RecordingWriter, RecordingError> {
    let profile = match profile {
        Some(p) => p,
        None => std::fs::read(&run.profile_path).map_err(|source| RecordingError::Io {
            path: run.profile_path.clone(),
            source,
        })?,
    };
    let start_utc_ns = start
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX));
    let header = RecordingHeader {
        run: run.run_name.clone(),
        start_utc_ns,
        tick_rate_hz: run.experiment.rates.tick_rate_hz,
        backend: run.experiment.backend.as_str().to_owned(),
        profile_path: run.profile_path.display().to_string(),
        profile,
    };
    RecordingWriter::create(&dir.join(file::FILE_NAME), header)
}

/// Finishes the recording; a failure becomes a `warning:` info event (the run itself stands).
/// Returns what provenance says about it.
pub fn finish_recording(
    recorder: Result<RecordingWriter, RecordingError>,
    logger: &mut Logger,
    result: &LoopResult,
) -> String {
    let outcome = recorder.and_then(RecordingWriter::finish);
    let text = match &outcome {
        Ok(s) if s.lost == 0 => format!("{}: {} messages", file::FILE_NAME, s.messages),
        Ok(s) => format!(
            "{}: {} messages, {} tick items lost (the writer failed)",
            file::FILE_NAME,
            s.messages,
            s.lost
        ),
        Err(e) => format!("not recorded: {e}"),
    };
    if !matches!(&outcome, Ok(s) if s.lost == 0) {
        tracing::warn!("recording: {text}");
        logger.event(
            result.run_time_s,
            EventKind::Info,
            EventDetail::Text(format!("warning: recording: {text}")),
        );
    }
    text
}
