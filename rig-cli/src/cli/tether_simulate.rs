//! `rig tether simulate --line LINE.toml --motion MOTION.csv --out OUT.csv [--segments N]
//! [--nodes]`: the lumped-mass tether (`reel::tether::dynamics`) driven by prescribed ends.
//!
//! - `LINE.toml`: `mass_kg_per_m`, `diameter_m`, `ea_n`, `damping_ns`, `cd_normal`, `cd_axial`,
//!   `ca_normal`, `ca_axial`, `segments` (required), `air_density_kg_m3` (1.225),
//!   `gravity_mps2` (9.80665), `wind_mps = [x, y, z]` (still air); unknown keys are refused.
//! - `MOTION.csv`: `t_s,bottom_x_m,bottom_y_m,bottom_z_m,top_x_m,top_y_m,top_z_m,length_m`
//!   found by name (other columns ignored, `#` comment lines allowed), rows at a fixed step.
//! - `OUT.csv`: one row per motion row, `t_s,tension_top_n,tension_bottom_n,arrival_angle_deg,
//!   departure_angle_deg`, with `--nodes` also `node{i}_{x,y,z}_m` for every node.
//!
//! Bad input (a file that cannot be read or parsed, a bad value, no static equilibrium for the
//! first row) exits 2 naming the file and the line or key; a diverged state or a write error 5.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;
use reel::tether::dynamics::{EndPoints, LineProperties, LumpedMassTether};

use super::{bad_input, exit};

/// The internal step of the integrator, s (see docs/tether.md, "Dynamics": the agreement with
/// MoorDyn at this step and the cost).
pub const DEFAULT_STEP_S: f64 = 2e-4;

/// Arguments of `rig tether simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// The line's properties (TOML).
    #[arg(long)]
    pub line: PathBuf,
    /// The ends' motion and the unstretched length (CSV, fixed step).
    #[arg(long)]
    pub motion: PathBuf,
    /// Output CSV, one row per motion row.
    #[arg(long)]
    pub out: PathBuf,
    /// Segment count, overriding LINE.toml's `segments`.
    #[arg(long)]
    pub segments: Option<usize>,
    /// Also write every node's position.
    #[arg(long)]
    pub nodes: bool,
    /// Largest internal integrator step, s.
    #[arg(long, default_value_t = DEFAULT_STEP_S)]
    pub max_step_s: f64,
}

/// LINE.toml as written.
#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct LineFile {
    mass_kg_per_m: f64,
    diameter_m: f64,
    ea_n: f64,
    damping_ns: f64,
    cd_normal: f64,
    cd_axial: f64,
    ca_normal: f64,
    ca_axial: f64,
    #[serde(default = "default_density")]
    air_density_kg_m3: f64,
    #[serde(default = "default_gravity")]
    gravity_mps2: f64,
    segments: usize,
    #[serde(default)]
    wind_mps: [f64; 3],
}

fn default_density() -> f64 {
    1.225
}

fn default_gravity() -> f64 {
    9.80665
}

/// The motion file's columns, in [`EndPoints`] order: time, bottom xyz, top xyz, length.
pub const MOTION_COLUMNS: [&str; 8] = [
    "t_s",
    "bottom_x_m",
    "bottom_y_m",
    "bottom_z_m",
    "top_x_m",
    "top_y_m",
    "top_z_m",
    "length_m",
];

/// The output columns before the optional node columns.
pub const OUT_COLUMNS: [&str; 5] = [
    "t_s",
    "tension_top_n",
    "tension_bottom_n",
    "arrival_angle_deg",
    "departure_angle_deg",
];

/// One motion row: its time and the ends.
struct MotionRow {
    t_s: f64,
    ends: EndPoints,
}

/// Runs `rig tether simulate`.
pub fn run(args: &SimulateArgs) -> anyhow::Result<ExitCode> {
    let (props, file_segments) = read_line(&args.line).map_err(bad_input)?;
    let segments = args.segments.unwrap_or(file_segments);
    if segments == 0 {
        return Err(bad_input(
            "--segments (or LINE.toml `segments`) must be >= 1",
        ));
    }
    if !(args.max_step_s.is_finite() && args.max_step_s > 0.0) {
        return Err(bad_input("--max-step-s must be > 0"));
    }
    let text = std::fs::read_to_string(&args.motion)
        .with_context(|| format!("cannot read {}", args.motion.display()))
        .map_err(|e| bad_input(format!("{e:#}")))?;
    let (rows, dt_s) = parse_motion(&text, &args.motion).map_err(bad_input)?;
    let mut tether =
        LumpedMassTether::in_equilibrium(props, segments, &rows[0].ends, args.max_step_s)
            .map_err(|e| bad_input(format!("{}: first row: {e}", args.motion.display())))?;
    let file = std::fs::File::create(&args.out)
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    let mut out = std::io::BufWriter::new(file);
    write_header(&mut out, segments, args.nodes)?;
    let bar = progress(rows.len() as u64);
    write_row(&mut out, rows[0].t_s, &tether, args.nodes)?;
    for row in &rows[1..] {
        tether
            .advance(&row.ends, dt_s)
            .with_context(|| format!("at t_s = {}", row.t_s))?;
        write_row(&mut out, row.t_s, &tether, args.nodes)?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    out.flush()
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    tracing::info!(
        "{} rows, {segments} segments, written to {}",
        rows.len(),
        args.out.display()
    );
    Ok(ExitCode::from(exit::OK))
}

fn progress(total: u64) -> indicatif::ProgressBar {
    if !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(total);
    let style =
        indicatif::ProgressStyle::with_template("tether [{bar:40}] {percent:>3}% {elapsed}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> ");
    bar.set_style(style);
    bar
}

/// Reads LINE.toml; errors name the file (and the key, from the TOML parser).
fn read_line(path: &Path) -> Result<(LineProperties, usize), String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let file: LineFile = toml::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    let props = LineProperties {
        mass_kg_per_m: file.mass_kg_per_m,
        diameter_m: file.diameter_m,
        ea_n: file.ea_n,
        damping_ns: file.damping_ns,
        cd_normal: file.cd_normal,
        cd_axial: file.cd_axial,
        ca_normal: file.ca_normal,
        ca_axial: file.ca_axial,
        air_density_kg_m3: file.air_density_kg_m3,
        gravity_mps2: file.gravity_mps2,
        wind_mps: file.wind_mps,
    };
    props
        .validate()
        .map_err(|e| format!("{}: {e}", path.display()))?;
    Ok((props, file.segments))
}

/// Parses MOTION.csv into rows and the fixed step; errors name `file:line`.
fn parse_motion(text: &str, path: &Path) -> Result<(Vec<MotionRow>, f64), String> {
    let at = |line: usize, reason: String| format!("{}:{line}: {reason}", path.display());
    let mut rows: Vec<MotionRow> = Vec::new();
    let mut dt_s = None;
    for row in super::tether::read_rows(text, path, MOTION_COLUMNS)? {
        let (line_no, fields) = row?;
        let row = motion_row(&fields).map_err(|e| at(line_no, e))?;
        if let Some(last) = rows.last() {
            let step = row.t_s - last.t_s;
            let first = *dt_s.get_or_insert(step);
            check_step(step, first, row.t_s).map_err(|e| at(line_no, e))?;
        }
        rows.push(row);
    }
    match dt_s {
        Some(dt) => Ok((rows, dt)),
        None => Err(format!("{}: needs at least two data rows", path.display())),
    }
}

fn check_step(step: f64, first: f64, t_s: f64) -> Result<(), String> {
    if step.is_nan() || step <= 0.0 {
        return Err(format!("t_s = {t_s} does not increase"));
    }
    if (step - first).abs() > 1e-6 * first + 1e-12 * t_s.abs() {
        return Err(format!(
            "the rows are not at a fixed step: {step} s here, {first} s between the first two"
        ));
    }
    Ok(())
}

fn motion_row(fields: &[&str; 8]) -> Result<MotionRow, String> {
    let mut v = [0.0_f64; 8];
    for ((value, &field), name) in v.iter_mut().zip(fields).zip(MOTION_COLUMNS) {
        *value = field
            .parse()
            .map_err(|_| format!("{name} is not a number: `{field}`"))?;
        if !value.is_finite() {
            return Err(format!("{name} is not finite: `{field}`"));
        }
    }
    if v[7] <= 0.0 {
        return Err(format!("length_m must be > 0, got {}", v[7]));
    }
    Ok(MotionRow {
        t_s: v[0],
        ends: EndPoints {
            bottom_m: [v[1], v[2], v[3]],
            top_m: [v[4], v[5], v[6]],
            length_m: v[7],
        },
    })
}

fn write_header(out: &mut impl Write, segments: usize, nodes: bool) -> std::io::Result<()> {
    write!(out, "{}", OUT_COLUMNS.join(","))?;
    if nodes {
        for i in 0..=segments {
            write!(out, ",node{i}_x_m,node{i}_y_m,node{i}_z_m")?;
        }
    }
    writeln!(out)
}

fn write_row(
    out: &mut impl Write,
    t_s: f64,
    tether: &LumpedMassTether,
    nodes: bool,
) -> std::io::Result<()> {
    write!(
        out,
        "{t_s},{},{},{},{}",
        tether.tension_top_n(),
        tether.tension_bottom_n(),
        tether.arrival_angle_rad().to_degrees(),
        tether.departure_angle_rad().to_degrees()
    )?;
    if nodes {
        for i in 0..=tether.segments() {
            let [x, y, z] = tether.node_position_m(i);
            write!(out, ",{x},{y},{z}")?;
        }
    }
    writeln!(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = "t_s,bottom_x_m,bottom_y_m,bottom_z_m,top_x_m,top_y_m,top_z_m,length_m";

    #[test]
    fn motion_errors_name_the_line() {
        let path = Path::new("m.csv");
        let text = format!("# c\n{HEADER}\n0,0,0,0,2,0,5,6\n0.01,0,0,0,2,0,5,x\n");
        let err = parse_motion(&text, path).err().unwrap();
        assert!(
            err.starts_with("m.csv:4: length_m is not a number"),
            "{err}"
        );
        let text = format!("{HEADER}\n0,0,0,0,2,0,5,6\n0.01,0,0,0,2,0,5,6\n0.03,0,0,0,2,0,5,6\n");
        let err = parse_motion(&text, path).err().unwrap();
        assert!(
            err.starts_with("m.csv:4: the rows are not at a fixed step"),
            "{err}"
        );
        let text = "t_s,bottom_x_m\n0,0\n";
        let err = parse_motion(text, path).err().unwrap();
        assert!(
            err.starts_with("m.csv:1: missing column `bottom_y_m`"),
            "{err}"
        );
        let text = format!("{HEADER}\n0,0,0,0,2,0,5,6\n");
        let err = parse_motion(&text, path).err().unwrap();
        assert!(err.contains("at least two data rows"), "{err}");
        let text = format!("{HEADER}\n0,0,0,0,2,0,5,6\n0,0,0,0,2,0,5,6\n");
        let err = parse_motion(&text, path).err().unwrap();
        assert!(
            err.starts_with("m.csv:3: t_s = 0 does not increase"),
            "{err}"
        );
    }

    #[test]
    fn motion_columns_are_found_by_name() {
        let text = "length_m,t_s,x,top_z_m,top_y_m,top_x_m,bottom_z_m,bottom_y_m,bottom_x_m\n\
                    6,0,9,5,0,2,0,0,1\n6,0.5,9,5,0,2,0,0,1\n";
        let (rows, dt) = parse_motion(text, Path::new("m.csv")).unwrap();
        assert_eq!(dt, 0.5);
        assert_eq!(rows[1].ends.bottom_m, [1.0, 0.0, 0.0]);
        assert_eq!(rows[1].ends.top_m, [2.0, 0.0, 5.0]);
    }
}
