//! `rig ik` and `rig fk`.

use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `rig ik`.
#[derive(Debug, clap::Args)]
pub struct IkArgs {
    /// Heave about the neutral height (m).
    #[arg(long, allow_hyphen_values = true)]
    pub heave: f64,
    /// Pitch (degrees).
    #[arg(long, allow_hyphen_values = true)]
    pub pitch: f64,
    /// Roll (degrees).
    #[arg(long, allow_hyphen_values = true)]
    pub roll: f64,
    /// The rig description.
    #[arg(long, default_value = "profiles/rig.toml")]
    pub rig: PathBuf,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `rig fk`.
#[derive(Debug, clap::Args)]
pub struct FkArgs {
    /// Slider positions H1,H2,H3 (m).
    #[arg(long, value_delimiter = ',', num_args = 3, allow_hyphen_values = true)]
    pub sliders: Vec<f64>,
    /// The rig description.
    #[arg(long, default_value = "profiles/rig.toml")]
    pub rig: PathBuf,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs inverse kinematics.
pub fn run_ik(_args: IkArgs) -> anyhow::Result<ExitCode> {
    Err(super::not_yet("rig ik"))
}

/// Runs forward kinematics.
pub fn run_fk(_args: FkArgs) -> anyhow::Result<ExitCode> {
    Err(super::not_yet("rig fk"))
}
