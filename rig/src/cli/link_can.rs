//! `rig link can`.

use std::process::ExitCode;

/// Arguments of `rig link can`.
#[derive(Debug, clap::Args)]
pub struct CanArgs {}

/// Runs a CAN diagnostic.
pub fn run(_args: CanArgs) -> anyhow::Result<ExitCode> {
    Err(super::not_yet("rig link can"))
}
