//! `rig run` and `rig summarize`.

use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `rig run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// An experiment or campaign file.
    pub file: PathBuf,
}

/// Arguments of `rig summarize`.
#[derive(Debug, clap::Args)]
pub struct SummarizeArgs {
    /// Result folders.
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
}

/// Runs an experiment or campaign.
pub fn run(_args: RunArgs, _quiet: bool) -> anyhow::Result<ExitCode> {
    Err(super::not_yet("rig run"))
}

/// Re-derives summaries.
pub fn summarize(_args: SummarizeArgs, _quiet: bool) -> anyhow::Result<ExitCode> {
    Err(super::not_yet("rig summarize"))
}
