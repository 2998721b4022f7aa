//! `rig ik` and `rig fk`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use nalgebra::Vector3;

use rig::psr::{IkSolution, Mechanism, PlatformTarget, Pose, PsrError};
use rig::rigfile::RigConfig;

use super::out::{Out, StdoutError, note};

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
    #[arg(
        long,
        value_delimiter = ',',
        required = true,
        allow_hyphen_values = true
    )]
    pub sliders: Vec<f64>,
    /// The rig description.
    #[arg(long, default_value = "profiles/rig.toml")]
    pub rig: PathBuf,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// Loads the rig file and builds the mechanism; any problem is bad input (exit 2) naming file and key.
pub(crate) fn load_mechanism(path: &Path) -> anyhow::Result<Mechanism> {
    let cfg = RigConfig::load(path).map_err(super::bad_input)?;
    cfg.mechanism(path).map_err(super::bad_input)
}

fn xyz(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// The `rig ik --json` document.
fn ik_json(mech: &Mechanism, sol: &IkSolution) -> serde_json::Value {
    serde_json::json!({
        "slider_m": sol.sliders_m,
        "pose": sol.pose,
        "rail_xy_m": mech.rail_xy_m(),
        "slider_joint_m": sol.slider_joint_m.each_ref().map(xyz),
        "platform_joint_m": sol.platform_joint_m.each_ref().map(xyz),
        "revolute_axis": sol.revolute_axis.each_ref().map(xyz),
        "link_length_m": mech.link_length_m(),
    })
}

fn print_pose(out: &mut Out, pose: &Pose) -> Result<(), StdoutError> {
    writeln!(
        out,
        "platform x {:+.4} m  y {:+.4} m  z {:.4} m",
        pose.x_m, pose.y_m, pose.z_m
    )?;
    writeln!(
        out,
        "attitude roll {:+.4}°  pitch {:+.4}°  yaw {:+.4}°",
        pose.roll_rad.to_degrees(),
        pose.pitch_rad.to_degrees(),
        pose.yaw_rad.to_degrees()
    )
}

fn print_ik_table(out: &mut Out, mech: &Mechanism, sol: &IkSolution) -> Result<(), StdoutError> {
    print_pose(out, &sol.pose)?;
    writeln!(
        out,
        "neutral height {:.4} m, link length {:.4} m",
        mech.neutral_height_m(),
        mech.link_length_m()
    )?;
    writeln!(
        out,
        "leg  slider_m  S_joint_deg  R_joint_deg  platform joint (x, y, z) m"
    )?;
    for i in 0..3 {
        let b = sol.platform_joint_m[i];
        writeln!(
            out,
            "{:>3}  {:>8.4}  {:>11.2}  {:>11.2}  ({:+.4}, {:+.4}, {:.4})",
            i + 1,
            sol.sliders_m[i],
            sol.s_joint_angle_rad[i].to_degrees(),
            sol.r_joint_angle_rad[i].to_degrees(),
            b.x,
            b.y,
            b.z
        )?;
    }
    Ok(())
}

/// Runs inverse kinematics.
pub fn run_ik(args: IkArgs) -> anyhow::Result<ExitCode> {
    let mech = load_mechanism(&args.rig)?;
    let target = PlatformTarget {
        heave_m: args.heave,
        pitch_rad: args.pitch.to_radians(),
        roll_rad: args.roll.to_radians(),
    };
    match mech.inverse(&target) {
        Ok(sol) => {
            let mut out = Out::new();
            if args.json {
                writeln!(out, "{}", ik_json(&mech, &sol))?;
            } else {
                print_ik_table(&mut out, &mech, &sol)?;
            }
            out.finish()?;
            Ok(ExitCode::from(super::exit::OK))
        }
        Err(PsrError::NonFinite { what, value }) => Err(super::bad_input(format!(
            "{what} must be finite, got {value}"
        ))),
        Err(e) => {
            note!(
                "heave {} m, pitch {}°, roll {}°: {e}",
                args.heave,
                args.pitch,
                args.roll
            );
            Ok(ExitCode::from(super::exit::CHECK_FAILED))
        }
    }
}

/// Runs forward kinematics.
pub fn run_fk(args: FkArgs) -> anyhow::Result<ExitCode> {
    let mech = load_mechanism(&args.rig)?;
    let [h1, h2, h3] = args.sliders[..] else {
        return Err(super::bad_input(format!(
            "--sliders needs three values H1,H2,H3, got {}",
            args.sliders.len()
        )));
    };
    match mech.forward([h1, h2, h3], None) {
        Ok(pose) => {
            let mut out = Out::new();
            if args.json {
                writeln!(out, "{}", serde_json::to_value(pose)?)?;
            } else {
                print_pose(&mut out, &pose)?;
                writeln!(
                    out,
                    "heave {:+.4} m about the neutral height {:.4} m",
                    pose.z_m - mech.neutral_height_m(),
                    mech.neutral_height_m()
                )?;
            }
            out.finish()?;
            Ok(ExitCode::from(super::exit::OK))
        }
        Err(PsrError::NonFinite { what, value }) => Err(super::bad_input(format!(
            "{what} must be finite, got {value}"
        ))),
        Err(e) => {
            note!("sliders {h1}, {h2}, {h3} m: {e}");
            Ok(ExitCode::from(super::exit::CHECK_FAILED))
        }
    }
}
