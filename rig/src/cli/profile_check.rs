//! `rig profile check FILE [--rig FILE]`.

use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `rig profile check`.
#[derive(Debug, clap::Args)]
pub struct CheckArgs {
    /// The profile file.
    pub file: PathBuf,
    /// The rig description.
    #[arg(long, default_value = "profiles/rig.toml")]
    pub rig: PathBuf,
}

/// Runs the check.
pub fn run(_args: CheckArgs, _quiet: bool) -> anyhow::Result<ExitCode> {
    Err(super::not_yet("rig profile check"))
}
