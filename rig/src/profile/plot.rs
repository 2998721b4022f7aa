//! An SVG plot of a profile: heave over time, pitch and roll over time (degrees), and the heave
//! amplitude spectrum (m per bin, √(2·S·Δf) from the Welch estimate, over frequency in Hz).
//!
//! Drawn with plotters' SVG backend only: text is written as SVG `<text>`, no system fonts or
//! libraries are needed. Long series are reduced to the minimum and maximum of each of at most
//! 2000 buckets, so the peaks survive and the file stays small.

use std::path::Path;

use plotters::prelude::*;

use super::Profile;
use super::stats::ProfileStats;

/// Why the plot could not be written.
#[derive(Debug, thiserror::Error)]
#[error("{path}: cannot draw the plot: {reason}")]
pub struct PlotError {
    /// The output file.
    pub path: String,
    /// What went wrong.
    pub reason: String,
}

const BUCKETS: usize = 2000;

/// Writes the plot of `profile` to `path` (an `.svg` file).
pub fn write_svg(profile: &Profile, stats: &ProfileStats, path: &Path) -> Result<(), PlotError> {
    let fail = |reason: String| PlotError {
        path: path.display().to_string(),
        reason,
    };
    draw(profile, stats, path).map_err(fail)
}

fn draw(profile: &Profile, stats: &ProfileStats, path: &Path) -> Result<(), String> {
    let root = SVGBackend::new(path, (1000, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let panels = root.split_evenly((3, 1));
    let t_end = profile.samples.last().map_or(1.0, |s| s.t_s).max(1e-9);
    let t_start = profile.samples.first().map_or(0.0, |s| s.t_s);
    let over_time = |value: fn(&super::ProfileSample) -> f64| -> Vec<(f64, f64)> {
        let points: Vec<(f64, f64)> = profile.samples.iter().map(|s| (s.t_s, value(s))).collect();
        envelope(&points)
    };
    let heave_lim = padded(stats.heave.min, stats.heave.max);
    let angle_lim = padded(
        stats.pitch.min.min(stats.roll.min).to_degrees(),
        stats.pitch.max.max(stats.roll.max).to_degrees(),
    );
    line_chart(
        &panels[0],
        &Axes {
            caption: "heave",
            x_desc: "t (s)",
            y_desc: "heave (m)",
            x_range: (t_start, t_end),
            y_range: heave_lim,
        },
        vec![(over_time(|s| s.heave_m), BLUE)],
    )?;
    line_chart(
        &panels[1],
        &Axes {
            caption: "pitch (red), roll (green)",
            x_desc: "t (s)",
            y_desc: "angle (deg)",
            x_range: (t_start, t_end),
            y_range: angle_lim,
        },
        vec![
            (over_time(|s| s.pitch_rad.to_degrees()), RED),
            (over_time(|s| s.roll_rad.to_degrees()), GREEN),
        ],
    )?;
    let (shown, f_max, a_max) = amplitude_spectrum(stats);
    line_chart(
        &panels[2],
        &Axes {
            caption: "heave amplitude spectrum",
            x_desc: "f (Hz)",
            y_desc: "amplitude (m)",
            x_range: (0.0, f_max),
            y_range: (0.0, a_max),
        },
        vec![(shown, BLUE)],
    )?;
    root.present().map_err(|e| e.to_string())
}

/// The heave amplitude spectrum √(2·S·Δf) (m) up to 5/Tp (or the last bin): the points, the
/// highest frequency shown (Hz) and the amplitude axis' top (m, 10 % headroom).
fn amplitude_spectrum(stats: &ProfileStats) -> (Vec<(f64, f64)>, f64, f64) {
    let spectrum: Vec<(f64, f64)> = stats.heave_psd.as_ref().map_or(Vec::new(), |psd| {
        (0..psd.density.len())
            .map(|k| (psd.freq_hz(k), (2.0 * psd.density[k] * psd.df_hz).sqrt()))
            .collect()
    });
    let f_max = stats.heave_peak_period_s.map_or(1.0, |tp| {
        (5.0 / tp).min(spectrum.last().map_or(1.0, |p| p.0))
    });
    let shown: Vec<(f64, f64)> = spectrum.into_iter().filter(|p| p.0 <= f_max).collect();
    let a_max = shown.iter().fold(0.0f64, |m, p| m.max(p.1)).max(1e-9) * 1.1;
    (shown, f_max, a_max)
}

/// Caption, axis titles (with units) and axis ranges of one panel.
struct Axes<'a> {
    caption: &'a str,
    x_desc: &'a str,
    y_desc: &'a str,
    x_range: (f64, f64),
    y_range: (f64, f64),
}

/// Draws one panel: the mesh and each series as a line in its colour.
fn line_chart(
    area: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
    axes: &Axes<'_>,
    series: Vec<(Vec<(f64, f64)>, RGBColor)>,
) -> Result<(), String> {
    let mut chart = ChartBuilder::on(area)
        .caption(axes.caption, ("sans-serif", 18))
        .margin(8)
        .x_label_area_size(30)
        .y_label_area_size(60)
        .build_cartesian_2d(
            axes.x_range.0..axes.x_range.1,
            axes.y_range.0..axes.y_range.1,
        )
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc(axes.x_desc)
        .y_desc(axes.y_desc)
        .draw()
        .map_err(|e| e.to_string())?;
    for (points, colour) in series {
        chart
            .draw_series(LineSeries::new(points, &colour))
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// Axis limits with 5 % padding; a flat series gets ±1.
fn padded(min: f64, max: f64) -> (f64, f64) {
    if max.is_nan() || min.is_nan() || max <= min {
        return (min - 1.0, max + 1.0);
    }
    let pad = 0.05 * (max - min);
    (min - pad, max + pad)
}

/// The minimum and maximum of each bucket, in time order, for at most `BUCKETS` buckets.
fn envelope(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    if points.len() <= 2 * BUCKETS {
        return points.to_vec();
    }
    let size = points.len().div_ceil(BUCKETS);
    let mut out = Vec::with_capacity(2 * BUCKETS);
    for chunk in points.chunks(size) {
        let lo = chunk.iter().min_by(|a, b| a.1.total_cmp(&b.1));
        let hi = chunk.iter().max_by(|a, b| a.1.total_cmp(&b.1));
        if let (Some(&lo), Some(&hi)) = (lo, hi) {
            if lo.0 <= hi.0 {
                out.extend([lo, hi]);
            } else {
                out.extend([hi, lo]);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn envelope_keeps_the_extremes() {
        let points: Vec<(f64, f64)> = (0..100_000)
            .map(|k| (k as f64, if k == 54_321 { 9.0 } else { (k % 7) as f64 }))
            .collect();
        let e = envelope(&points);
        assert!(e.len() <= 2 * BUCKETS);
        assert!(e.iter().any(|p| p.1 == 9.0));
        assert!(e.windows(2).all(|w| w[0].0 <= w[1].0));
    }
}
