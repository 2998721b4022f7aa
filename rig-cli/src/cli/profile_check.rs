//! `rig profile check FILE [--rig FILE]`: the whole profile against the rig's workspace and rate
//! limits, before anything moves.
//!
//! Exit 0 when feasible; exit 1 with one line per run of violations (consecutive setpoints over
//! the same limit on the same leg), first one first; exit 2 for a malformed profile (`file:line`
//! and the reason) or a bad rig file (file and key).

use std::path::PathBuf;
use std::process::ExitCode;

use rig::profile::Profile;
use rig::psr::{LimitKind, ProfileCheck, Violation, ViolationRun, check_profile};

use super::out::{Out, StdoutError};

/// The most setpoints a check walks (55 hours at 100 Hz, the generators' cap): a longer profile
/// is bad input (a time column in milliseconds, say), not a check that would run for hours.
const MAX_SETPOINTS: f64 = 2.0e7;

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
    let setpoints = profile.duration_s() * mech.setpoint_rate_hz();
    if setpoints > MAX_SETPOINTS {
        return Err(super::bad_input(format!(
            "{}: duration {} s gives more than {MAX_SETPOINTS:e} setpoints at {} Hz",
            args.file.display(),
            profile.duration_s(),
            mech.setpoint_rate_hz()
        )));
    }
    let check = check_profile(&mech, &profile);
    let file = args.file.display();
    let t0 = profile.samples.first().map_or(0.0, |s| s.t_s);
    let mut out = Out::new();
    writeln!(
        out,
        "{file}: {} setpoints at {} Hz over {:.2} s (t = {t0} … {} s)",
        check.setpoints,
        check.rate_hz,
        profile.duration_s(),
        t0 + profile.duration_s()
    )?;
    if !quiet {
        print_extremes(&mut out, &check)?;
    }
    if check.is_feasible() {
        writeln!(
            out,
            "feasible: every setpoint inside the workspace, speed and acceleration limits"
        )?;
        out.finish()?;
        return Ok(ExitCode::from(super::exit::OK));
    }
    let count: usize = check.runs.iter().map(|r| r.count).sum();
    writeln!(
        out,
        "INFEASIBLE: {} runs of violations ({count} setpoint violations), first one first:",
        check.runs.len()
    )?;
    for group in same_run_on_several_legs(&check.runs) {
        writeln!(out, "{}", describe(group))?;
    }
    print_per_limit_summary(&mut out, &check.runs)?;
    out.finish()?;
    Ok(ExitCode::from(super::exit::CHECK_FAILED))
}

/// Splits the (time-ordered) runs into groups of adjacent runs of the same limit over the same
/// setpoints on different legs (pure heave violates all three legs at once).
fn same_run_on_several_legs(runs: &[ViolationRun]) -> Vec<&[ViolationRun]> {
    let mut groups = Vec::new();
    let mut start = 0;
    for k in 1..=runs.len() {
        let same = k < runs.len()
            && runs[k].first.kind == runs[start].first.kind
            && runs[k].first_t_s == runs[start].first_t_s
            && runs[k].last_t_s == runs[start].last_t_s;
        if !same {
            groups.push(&runs[start..k]);
            start = k;
        }
    }
    groups
}

/// One line for runs of one limit over the same setpoints: when, which limit, which legs, by how
/// much at first and at worst.
fn describe(group: &[ViolationRun]) -> String {
    let run = &group[0];
    let legs: Vec<String> = group.iter().map(|r| r.first.leg.to_string()).collect();
    let worst = group
        .iter()
        .max_by(|a, b| a.worst.excess().total_cmp(&b.worst.excess()))
        .unwrap_or(run);
    let legs = format!(
        "{} {}",
        if legs.len() > 1 { "legs" } else { "leg" },
        legs.join(", ")
    );
    if run.count == 1 {
        return format!(
            "  t = {:.3} s: {legs}: {}",
            run.first_t_s,
            without_leg(&run.first)
        );
    }
    format!(
        "  t = {:.3} s … {:.3} s ({} setpoints): {legs}: at first {}; worst at t = {:.3} s: {}",
        run.first_t_s,
        run.last_t_s,
        run.count,
        without_leg(&run.first),
        worst.worst_t_s,
        without_leg(&worst.worst)
    )
}

/// A violation's text without its `leg N: ` prefix.
fn without_leg(v: &Violation) -> String {
    let text = v.to_string();
    match text.split_once(": ") {
        Some((_, rest)) => rest.to_owned(),
        None => text,
    }
}

/// Per limit: how many setpoints, first time, worst excess.
fn print_per_limit_summary(out: &mut Out, runs: &[ViolationRun]) -> Result<(), StdoutError> {
    let mut kinds: Vec<LimitKind> = Vec::new();
    for r in runs {
        if !kinds.contains(&r.first.kind) {
            kinds.push(r.first.kind);
        }
    }
    writeln!(out, "per limit:")?;
    for kind in kinds {
        let of_kind: Vec<&ViolationRun> = runs.iter().filter(|r| r.first.kind == kind).collect();
        let setpoints: usize = of_kind.iter().map(|r| r.count).sum();
        let worst = of_kind
            .iter()
            .max_by(|a, b| a.worst.excess().total_cmp(&b.worst.excess()))
            .map(|r| (r.worst, r.worst_t_s));
        if let Some((w, t)) = worst {
            writeln!(
                out,
                "  {}: {} runs, {setpoints} setpoint violations from t = {:.3} s; worst at t = {t:.3} s: {w}",
                kind.name(),
                of_kind.len(),
                of_kind[0].first_t_s
            )?;
        }
    }
    Ok(())
}

fn print_extremes(out: &mut Out, check: &ProfileCheck) -> Result<(), StdoutError> {
    let e = &check.extremes;
    for i in 0..3 {
        writeln!(
            out,
            "  slider {}: {:.4} … {:.4} m, |speed| ≤ {:.3} m/s, |accel| ≤ {:.3} m/s²",
            i + 1,
            e.slider_min_m[i],
            e.slider_max_m[i],
            e.speed_max_mps[i],
            e.accel_max_mps2[i]
        )?;
    }
    writeln!(
        out,
        "  parasitic: |x| ≤ {:.4} m, |y| ≤ {:.4} m, |yaw| ≤ {:.3}°",
        e.parasitic_max[0],
        e.parasitic_max[1],
        e.parasitic_max[2].to_degrees()
    )
}
