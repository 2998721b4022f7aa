//! `rig plant`: the simulated plant as a real-time process.

use std::process::ExitCode;

/// Arguments of `rig plant`.
#[derive(Debug, clap::Args)]
pub struct PlantArgs {}

/// Runs the plant process.
pub fn run(_args: PlantArgs, _quiet: bool) -> anyhow::Result<ExitCode> {
    Err(super::not_yet("rig plant"))
}
