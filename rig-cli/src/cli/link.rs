//! `rig link gnss|surrogate|mocap|can`: lab diagnostics for device links.

use std::process::ExitCode;

use clap::Subcommand;

use super::{link_can, link_wire};

/// Link diagnostics.
#[derive(Debug, Subcommand)]
pub enum LinkCommand {
    /// Decode UBX-NAV-RELPOSNED from a serial port or a file.
    Gnss(link_wire::GnssArgs),
    /// Listen for surrogate datagrams.
    Surrogate(link_wire::SurrogateListenArgs),
    /// Listen for motion-capture frames.
    Mocap(link_wire::MocapListenArgs),
    /// CANopen bus diagnostics.
    Can(link_can::CanArgs),
}

/// Runs a link diagnostic.
pub fn run(cmd: LinkCommand) -> anyhow::Result<ExitCode> {
    match cmd {
        LinkCommand::Gnss(a) => link_wire::run_gnss(a),
        LinkCommand::Surrogate(a) => link_wire::run_surrogate(a),
        LinkCommand::Mocap(a) => link_wire::run_mocap(a),
        LinkCommand::Can(a) => link_can::run(a),
    }
}
