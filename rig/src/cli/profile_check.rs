//! `rig profile check FILE [--rig FILE]`: the whole profile against the rig's workspace and rate
//! limits, before anything moves.
//!
//! Exit 0 when feasible; exit 1 with one line per run of violations (consecutive setpoints over
//! the same limit on the same leg), first one first; exit 2 for a malformed profile (`file:line`
//! and the reason) or a bad rig file (file and key).

use std::path::PathBuf;
use std::process::ExitCode;

use rig::profile::Profile;
use rig::psr::{ProfileCheck, ViolationRun, check_profile};

/// Arguments of `rig profile check`.
#[derive(Debug, clap::Args)]
pub struct CheckArgs {
    /// The profile file.
    pub file: PathBuf,
    /// The rig description.
    #[arg(long, default_value = "profiles/rig.toml")]
    pub rig: PathBuf,
}

/// Runs the check.
pub fn run(args: CheckArgs, quiet: bool) -> anyhow::Result<ExitCode> {
    let mech = super::kinematics::load_mechanism(&args.rig)?;
    let profile = Profile::read(&args.file).map_err(super::bad_input)?;
    let check = check_profile(&mech, &profile);
    let file = args.file.display();
    let t0 = profile.samples.first().map_or(0.0, |s| s.t_s);
    println!(
        "{file}: {} setpoints at {} Hz over {:.2} s (t = {t0} … {} s)",
        check.setpoints,
        check.rate_hz,
        profile.duration_s(),
        t0 + profile.duration_s()
    );
    if !quiet {
        print_extremes(&check);
    }
    if check.is_feasible() {
        println!("feasible: every setpoint inside the workspace, speed and acceleration limits");
        return Ok(ExitCode::from(super::exit::OK));
    }
    let count: usize = check.runs.iter().map(|r| r.count).sum();
    println!(
        "INFEASIBLE: {} runs of violations ({count} setpoint violations):",
        check.runs.len()
    );
    for run in &check.runs {
        println!("{}", describe(run));
    }
    Ok(ExitCode::from(super::exit::CHECK_FAILED))
}

/// One line for one run: first time, what, by how much; the extent and the worst for long runs.
fn describe(run: &ViolationRun) -> String {
    let mut line = format!("  t = {:.3} s: {}", run.first_t_s, run.first);
    if run.count > 1 {
        line.push_str(&format!(
            "; {} setpoints until t = {:.3} s, worst at t = {:.3} s: {}",
            run.count, run.last_t_s, run.worst_t_s, run.worst
        ));
    }
    line
}

fn print_extremes(check: &ProfileCheck) {
    let e = &check.extremes;
    for i in 0..3 {
        println!(
            "  slider {}: {:.4} … {:.4} m, |speed| ≤ {:.3} m/s, |accel| ≤ {:.3} m/s²",
            i + 1,
            e.slider_min_m[i],
            e.slider_max_m[i],
            e.speed_max_mps[i],
            e.accel_max_mps2[i]
        );
    }
    println!(
        "  parasitic: |x| ≤ {:.4} m, |y| ≤ {:.4} m, |yaw| ≤ {:.3}°",
        e.parasitic_max[0],
        e.parasitic_max[1],
        e.parasitic_max[2].to_degrees()
    );
}
