//! `rig estimate` and `rig tune`.

use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `rig estimate`.
#[derive(Debug, clap::Args)]
pub struct EstimateArgs {
    /// Input trace CSV.
    #[arg(long)]
    pub input: PathBuf,
    /// Output CSV.
    #[arg(long)]
    pub output: PathBuf,
}

/// Arguments of `rig tune`.
#[derive(Debug, clap::Args)]
pub struct TuneArgs {
    /// A result folder with ground truth.
    pub dir: PathBuf,
}

/// Runs the filter offline.
pub fn run_estimate(_args: EstimateArgs) -> anyhow::Result<ExitCode> {
    Err(super::not_yet("rig estimate"))
}

/// Runs Twiddle.
pub fn run_tune(_args: TuneArgs, _quiet: bool) -> anyhow::Result<ExitCode> {
    Err(super::not_yet("rig tune"))
}
