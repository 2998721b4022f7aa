//! `rig profile show FILE [--plot FILE.svg]`.
//!
//! Prints the samples, duration, rate, ranges of heave (m), pitch and roll (deg), the heave
//! spectrum's significant height Hs = 4·√m0 and peak period (Welch), and the maximum rates. With
//! `--plot` writes an SVG of the time series and the heave amplitude spectrum. A malformed file
//! exits 2 with `file:line` and the reason. Rows that are not uniformly spaced are resampled for
//! the spectrum (linear interpolation every median interval, as the rig plays them; a `sampling:`
//! line names the largest gap); a gap so large that the resampled profile would exceed
//! [`MAX_RESAMPLED`] samples exits 2 naming it.

use std::path::PathBuf;
use std::process::ExitCode;

use rig::profile::stats::{MAX_RESAMPLED, ProfileStats, to_us};
use rig::profile::{Profile, ProfileError, plot};

use super::out::Out;

/// Arguments of `rig profile show`.
#[derive(Debug, clap::Args)]
pub struct ShowArgs {
    /// The profile file.
    pub file: PathBuf,
    /// Write a plot of the time series and its spectrum (SVG).
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

/// Shows a profile.
pub fn run(args: ShowArgs) -> anyhow::Result<ExitCode> {
    if let Some(plot) = &args.plot {
        let svg = plot
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("svg"));
        if !svg {
            return Err(super::bad_input(format!(
                "--plot {}: only SVG plots are written (name the file .svg)",
                plot.display()
            )));
        }
    }
    let profile = Profile::read(&args.file).map_err(|e| match e {
        ProfileError::Parse { .. } => super::bad_input(e),
        ProfileError::Io { .. } => super::bad_input(e),
    })?;
    let stats = ProfileStats::of(&profile);
    let sampling = &stats.sampling;
    if let Some(gap) = sampling.largest_gap
        && sampling.grid_len(stats.samples) > MAX_RESAMPLED as f64
    {
        return Err(super::bad_input(format!(
            "{}: the rows are not uniformly spaced: the gap of {} s from t = {} s to {} s (after sample {}) is {:.0} median intervals ({} s), and the profile resampled every median interval would take more than {MAX_RESAMPLED} samples",
            args.file.display(),
            to_us(gap.length_s()),
            to_us(gap.from_s),
            to_us(gap.to_s),
            gap.index + 1,
            gap.length_s() / sampling.median_s,
            to_us(sampling.median_s)
        )));
    }
    if let Some(path) = &args.plot {
        // Written before anything is printed: a closed standard output must not lose the plot.
        plot::write_svg(&profile, &stats, path)?;
    }
    let mut out = Out::new();
    writeln!(out, "{}", args.file.display())?;
    for line in stats.lines() {
        writeln!(out, "  {line}")?;
    }
    if let Some(path) = &args.plot {
        writeln!(out, "  plot: {}", path.display())?;
    }
    out.finish()?;
    Ok(ExitCode::from(super::exit::OK))
}
