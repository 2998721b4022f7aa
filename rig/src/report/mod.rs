//! Summaries, tables and plots of runs and campaigns (`docs/results.md`).
//!
//! [`summarize_dir`] reads a results folder — `samples.csv` (required), `events.csv`,
//! `provenance.json` and `config.toml` (each optional) — and writes `summary.json`, `summary.md`
//! and `plots/*.svg` (the paper's Figs. 10, 11, 13 and 14). [`compare_campaign`] puts several runs
//! side by side as the paper's tables (taut against catenary tension, Table 3 length error, Table 2
//! estimator error) in `comparison.json` and `comparison.md`; [`paper::paper_comparison`] sets a
//! campaign beside the paper's own numbers.
//!
//! Units are those of `samples.csv`: SI, with degrees only where a name says `_deg`. Errors are
//! measured − reference (see [`metrics`]). The metric window leaves out the first
//! [`SummaryOptions::settling_s`] seconds and every row whose `mode` is not `run`.

pub mod campaign;
pub mod campaign_md;
pub mod markdown;
pub mod metrics;
pub mod paper;
pub mod plots;
pub mod run_info;
pub mod samples;
pub mod stats;
pub mod targets;
pub mod timing;

use std::path::{Path, PathBuf};

pub use campaign::{Comparison, compare_campaign};
pub use metrics::{DEFAULT_SETTLING_S, Summary};
pub use paper::paper_comparison;
pub use samples::Samples;

/// Why a report could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// The run folder has no `samples.csv`.
    #[error("{path}: missing (a run folder must hold samples.csv)")]
    MissingSamples {
        /// The expected file.
        path: PathBuf,
    },
    /// A row of a CSV file is malformed.
    #[error("{path}:{line}: {reason}")]
    Malformed {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: u64,
        /// What is wrong.
        reason: String,
    },
    /// A side file (`provenance.json`, `config.toml`, `summary.json`) does not parse.
    #[error("{path}: {reason}")]
    BadFile {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A campaign folder without runs.
    #[error("{path}: no run folders (sub-folders with a samples.csv)")]
    NoRuns {
        /// The campaign folder.
        path: PathBuf,
    },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A plot could not be drawn.
    #[error("{path}: plot: {reason}")]
    Plot {
        /// The SVG file.
        path: PathBuf,
        /// plotters' message.
        reason: String,
    },
}

impl ReportError {
    /// True when the error is the input's fault (missing or malformed files), not the machine's.
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            ReportError::MissingSamples { .. }
                | ReportError::Malformed { .. }
                | ReportError::BadFile { .. }
                | ReportError::NoRuns { .. }
        )
    }
}

/// Options of [`summarize_dir_with`].
#[derive(Clone, Debug, PartialEq)]
pub struct SummaryOptions {
    /// Seconds left out at the start of the run (default [`DEFAULT_SETTLING_S`]).
    pub settling_s: f64,
    /// Write `plots/*.svg` (default true).
    pub plots: bool,
}

impl Default for SummaryOptions {
    fn default() -> Self {
        SummaryOptions {
            settling_s: DEFAULT_SETTLING_S,
            plots: true,
        }
    }
}

/// Summarizes the run folder `dir` with the default options; see [`summarize_dir_with`].
pub fn summarize_dir(dir: &Path) -> Result<Summary, ReportError> {
    summarize_dir_with(dir, &SummaryOptions::default())
}

/// Reads `dir/samples.csv` (+ `events.csv`, `provenance.json`, `config.toml` when present),
/// computes the [`Summary`], and writes `summary.json`, `summary.md` and (unless disabled)
/// `plots/*.svg` into `dir`.
pub fn summarize_dir_with(dir: &Path, options: &SummaryOptions) -> Result<Summary, ReportError> {
    let samples = Samples::read(&dir.join("samples.csv"))?;
    let events = run_info::read_events(&dir.join("events.csv"))?;
    let info = run_info::read_run_info(dir)?;
    let end = run_info::end_status(
        events.as_deref(),
        samples.t_s.last().copied(),
        info.duration_s,
    );
    let mut summary = Summary::compute(&samples, info, end, options.settling_s);
    summary.timing.recorded = timing::read_recorded(dir);
    if let Some(events) = &events {
        summary.events = run_info::event_counts(events);
    }
    if options.plots {
        let written = plots::write_run_plots(&samples, &dir.join("plots"))?;
        summary.plots = written
            .iter()
            .filter_map(|p| p.file_name())
            .map(|name| format!("plots/{}", name.to_string_lossy()))
            .collect();
    }
    write_json(&dir.join("summary.json"), &summary)?;
    write_text(&dir.join("summary.md"), &markdown::summary_md(&summary))?;
    Ok(summary)
}

/// Reads a `summary.json` written by [`summarize_dir`].
pub fn read_summary(path: &Path) -> Result<Summary, ReportError> {
    let text = std::fs::read_to_string(path).map_err(|source| ReportError::Io {
        path: path.to_owned(),
        source,
    })?;
    serde_json::from_str(&text).map_err(|e| ReportError::BadFile {
        path: path.to_owned(),
        reason: e.to_string(),
    })
}

fn write_json(path: &Path, value: &impl serde::Serialize) -> Result<(), ReportError> {
    let text = serde_json::to_string_pretty(value).map_err(|e| ReportError::BadFile {
        path: path.to_owned(),
        reason: e.to_string(),
    })?;
    write_text(path, &(text + "\n"))
}

fn write_text(path: &Path, text: &str) -> Result<(), ReportError> {
    std::fs::write(path, text).map_err(|source| ReportError::Io {
        path: path.to_owned(),
        source,
    })
}
