//! `rig profile generate jonswap|hpr|still`.

use std::process::ExitCode;

use clap::Subcommand;

/// Profile generators.
#[derive(Debug, Subcommand)]
pub enum GenerateCommand {
    /// Heave only, from a JONSWAP spectrum.
    Jonswap,
    /// Heave, pitch and roll of a small boat.
    Hpr,
    /// Stationary or minimal motion.
    Still,
}

/// Runs a generator.
pub fn run(_cmd: GenerateCommand, _quiet: bool) -> anyhow::Result<ExitCode> {
    Err(super::not_yet("rig profile generate"))
}
