//! `rig profile generate|check|show`.

use std::process::ExitCode;

use clap::Subcommand;

use super::{profile_check, profile_generate, profile_show};

/// Wave profile subcommands.
#[derive(Debug, Subcommand)]
pub enum ProfileCommand {
    /// Generate a wave profile.
    #[command(subcommand)]
    Generate(profile_generate::GenerateCommand),
    /// Check a whole profile against the rig's workspace and rate limits.
    Check(profile_check::CheckArgs),
    /// Ranges, peak period, significant height, and a plot.
    Show(profile_show::ShowArgs),
}

/// Runs a profile subcommand.
pub fn run(cmd: ProfileCommand, quiet: bool) -> anyhow::Result<ExitCode> {
    match cmd {
        ProfileCommand::Generate(c) => profile_generate::run(c, quiet),
        ProfileCommand::Check(a) => profile_check::run(a, quiet),
        ProfileCommand::Show(a) => profile_show::run(a),
    }
}
