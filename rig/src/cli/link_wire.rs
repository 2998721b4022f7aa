//! `rig link gnss`, `rig link surrogate`, `rig link mocap`.

use std::process::ExitCode;

/// Arguments of `rig link gnss`.
#[derive(Debug, clap::Args)]
pub struct GnssArgs {}

/// Arguments of `rig link surrogate`.
#[derive(Debug, clap::Args)]
pub struct SurrogateListenArgs {}

/// Arguments of `rig link mocap`.
#[derive(Debug, clap::Args)]
pub struct MocapListenArgs {}

/// Decodes GNSS messages.
pub fn run_gnss(_args: GnssArgs) -> anyhow::Result<ExitCode> {
    Err(super::not_yet("rig link gnss"))
}

/// Listens for surrogate datagrams.
pub fn run_surrogate(_args: SurrogateListenArgs) -> anyhow::Result<ExitCode> {
    Err(super::not_yet("rig link surrogate"))
}

/// Listens for motion-capture frames.
pub fn run_mocap(_args: MocapListenArgs) -> anyhow::Result<ExitCode> {
    Err(super::not_yet("rig link mocap"))
}
