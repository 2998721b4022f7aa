//! `rig tether solve`.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Subcommand;

/// Tether subcommands.
#[derive(Debug, Subcommand)]
pub enum TetherCommand {
    /// Batch elastic catenary solve.
    Solve {
        /// Input CSV with `dr_m,dz_m,length_m,weight_n_per_m,ea_n`.
        #[arg(long)]
        input: PathBuf,
        /// Output CSV.
        #[arg(long)]
        output: PathBuf,
    },
}

/// Runs a tether subcommand.
pub fn run(_cmd: TetherCommand) -> anyhow::Result<ExitCode> {
    Err(super::not_yet("rig tether solve"))
}
