//! `rig profile show FILE [--plot FILE.svg]`.

use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `rig profile show`.
#[derive(Debug, clap::Args)]
pub struct ShowArgs {
    /// The profile file.
    pub file: PathBuf,
    /// Write a plot of the time series and its spectrum.
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

/// Shows a profile.
pub fn run(_args: ShowArgs) -> anyhow::Result<ExitCode> {
    Err(super::not_yet("rig profile show"))
}
