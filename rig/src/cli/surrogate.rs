//! `rig surrogate`: the UAV-surrogate program for the BeagleBone.

use std::process::ExitCode;

/// Arguments of `rig surrogate`.
#[derive(Debug, clap::Args)]
pub struct SurrogateArgs {}

/// Runs the surrogate program.
pub fn run(_args: SurrogateArgs) -> anyhow::Result<ExitCode> {
    Err(super::not_yet("rig surrogate"))
}
