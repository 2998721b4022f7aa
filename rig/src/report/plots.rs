//! SVG plots of one run, like the paper's figures: `length.svg` (Fig. 10: tether length, model and
//! command against time, and the error), `arrival_angle.svg` (Fig. 11: measured, theory and
//! geometric β, and the error), `tension.svg` (Fig. 13: measured, theory and true tension, and the
//! error) and `estimator.svg` (Fig. 14: Kalman Δz, true Δz, FOH and the 4 Hz samples, with the
//! low-pass-active time shaded, and the errors).
//!
//! plotters' SVG backend only (no system fonts or libraries). Long series are decimated to the
//! minimum and maximum of each pixel column ([`decimate_min_max`]), so a 240 s run at 100 Hz
//! gives a plot of a few hundred kilobytes at most, and every peak stays visible. The whole run is
//! plotted, settling and stop included. A plot whose signals are all empty is not written.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use super::ReportError;
use super::samples::Samples;

/// Plot width in pixels (also the number of decimation columns).
pub const WIDTH_PX: u32 = 960;
const PANEL_HEIGHTS_PX: [u32; 2] = [380, 220];
const COLORS: [RGBColor; 4] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(120, 120, 120),
];

/// One line of a panel.
pub struct Line {
    /// Legend text.
    pub label: String,
    /// (t_s, value) points, time ascending.
    pub points: Vec<(f64, f64)>,
}

/// One panel: lines, optional dots (sparse samples) and shaded time intervals.
#[derive(Default)]
pub struct Panel {
    /// Y axis title with unit.
    pub y_desc: String,
    /// The lines.
    pub lines: Vec<Line>,
    /// Sparse samples drawn as dots.
    pub dots: Option<Line>,
    /// Time intervals to shade (s).
    pub shade: Vec<(f64, f64)>,
}

impl Panel {
    fn is_empty(&self) -> bool {
        self.lines.iter().all(|l| l.points.is_empty())
    }
}

/// Min/max decimation of `(t, v)` (t ascending) into `columns` equal time buckets over
/// `[t0, t1]`: each non-empty bucket contributes its minimum and its maximum, in time order.
/// Series with no more than `2 × columns` points are returned unchanged.
pub fn decimate_min_max(
    points: &[(f64, f64)],
    t0: f64,
    t1: f64,
    columns: usize,
) -> Vec<(f64, f64)> {
    if points.len() <= 2 * columns || t1 <= t0 || columns == 0 {
        return points.to_vec();
    }
    let width = (t1 - t0) / columns as f64;
    let bucket = |t: f64| (((t - t0) / width) as usize).min(columns - 1);
    let mut out = Vec::with_capacity(2 * columns);
    let mut start = 0;
    while start < points.len() {
        let b = bucket(points[start].0);
        let mut end = start;
        let (mut lo, mut hi) = (start, start);
        while end < points.len() && bucket(points[end].0) == b {
            if points[end].1 < points[lo].1 {
                lo = end;
            }
            if points[end].1 > points[hi].1 {
                hi = end;
            }
            end += 1;
        }
        out.push(points[lo.min(hi)]);
        if lo != hi {
            out.push(points[lo.max(hi)]);
        }
        start = end;
    }
    out
}

/// The (t, value) points of a column, or of `a − b` for two columns.
fn series(samples: &Samples, column: &str, minus: Option<&str>) -> Vec<(f64, f64)> {
    let a = samples.col(column);
    let b = minus.map(|m| samples.col(m));
    samples
        .t_s
        .iter()
        .enumerate()
        .filter_map(|(i, &t)| {
            let v = a[i]?;
            match b {
                Some(b) => Some((t, v - b[i]?)),
                None => Some((t, v)),
            }
        })
        .collect()
}

fn line(samples: &Samples, label: &str, column: &str, minus: Option<&str>) -> Line {
    Line {
        label: label.into(),
        points: series(samples, column, minus),
    }
}

/// Contiguous intervals where `low_pass_active` is 1, merged across gaps shorter than `min_gap_s`.
pub fn active_intervals(samples: &Samples, min_gap_s: f64) -> Vec<(f64, f64)> {
    let active = samples.col("low_pass_active");
    let mut out: Vec<(f64, f64)> = Vec::new();
    for (i, &t) in samples.t_s.iter().enumerate() {
        if active[i].is_some_and(|v| v > 0.5) {
            match out.last_mut() {
                Some(last) if t - last.1 <= min_gap_s => last.1 = t,
                _ => out.push((t, t)),
            }
        }
    }
    out
}

/// Writes every plot of the run into `dir` (created); returns the files written.
pub fn write_run_plots(samples: &Samples, dir: &Path) -> Result<Vec<PathBuf>, ReportError> {
    std::fs::create_dir_all(dir).map_err(|source| ReportError::Io {
        path: dir.to_owned(),
        source,
    })?;
    let s = samples;
    let figures = [
        (
            "length.svg",
            "Tether length against the catenary model (cf. paper Fig. 10)",
            against_reference(
                s,
                &AgainstReference {
                    y_desc: "length (m)",
                    error_desc: "measured − model (m)",
                    measured: "length_m",
                    reference: ("model", "model_length_m"),
                    other: ("commanded", "cmd_length_m"),
                },
            ),
        ),
        (
            "arrival_angle.svg",
            "Arrival angle at the UAV (cf. paper Fig. 11)",
            against_reference(
                s,
                &AgainstReference {
                    y_desc: "β (deg)",
                    error_desc: "measured − theory (deg)",
                    measured: "arrival_angle_deg",
                    reference: ("theory", "theory_arrival_angle_deg"),
                    other: ("geometric", "geometric_angle_deg"),
                },
            ),
        ),
        (
            "tension.svg",
            "Tension at the UAV against catenary theory (cf. paper Fig. 13)",
            against_reference(
                s,
                &AgainstReference {
                    y_desc: "tension (N)",
                    error_desc: "measured − theory (N)",
                    measured: "tension_n",
                    reference: ("theory", "theory_tension_n"),
                    other: ("true", "true_tension_top_n"),
                },
            ),
        ),
        (
            "estimator.svg",
            "Relative altitude: estimator against truth (cf. paper Fig. 14; shaded: low-pass active)",
            estimator_panels(s),
        ),
    ];
    let range = time_range(&s.t_s);
    let mut written = Vec::new();
    for (file, title, panels) in figures {
        if panels.iter().all(Panel::is_empty) {
            continue;
        }
        let path = dir.join(file);
        let svg = render(title, &panels, range).map_err(|reason| ReportError::Plot {
            path: path.clone(),
            reason,
        })?;
        std::fs::write(&path, svg).map_err(|source| ReportError::Io {
            path: path.clone(),
            source,
        })?;
        written.push(path);
    }
    Ok(written)
}

/// A measured channel against its reference (model or theory), with a third line for context,
/// and the error panel below: measured − reference.
struct AgainstReference<'a> {
    /// Y axis title of the upper panel, with unit.
    y_desc: &'a str,
    /// Y axis title of the error panel, with unit.
    error_desc: &'a str,
    /// The measured column (legend `measured`).
    measured: &'a str,
    /// Legend and column of the reference.
    reference: (&'a str, &'a str),
    /// Legend and column of the context line.
    other: (&'a str, &'a str),
}

fn against_reference(s: &Samples, f: &AgainstReference<'_>) -> Vec<Panel> {
    vec![
        Panel {
            y_desc: f.y_desc.into(),
            lines: vec![
                line(s, "measured", f.measured, None),
                line(s, f.reference.0, f.reference.1, None),
                line(s, f.other.0, f.other.1, None),
            ],
            ..Panel::default()
        },
        Panel {
            y_desc: f.error_desc.into(),
            lines: vec![line(s, "error", f.measured, Some(f.reference.1))],
            ..Panel::default()
        },
    ]
}

fn estimator_panels(s: &Samples) -> Vec<Panel> {
    let (t0, t1) = time_range(&s.t_s);
    let shade = active_intervals(s, (t1 - t0) / WIDTH_PX as f64 + 0.011);
    let estimate = line(s, "Kalman", "est_dz_m", None);
    if estimate.points.is_empty() {
        return Vec::new();
    }
    vec![
        Panel {
            y_desc: "Δz (m)".into(),
            lines: vec![
                estimate,
                line(s, "true", "true_dz_m", None),
                line(s, "first-order hold", "foh_dz_m", None),
            ],
            dots: Some(line(s, "filter input samples", "dgps_dz_m", None)),
            shade: shade.clone(),
        },
        Panel {
            y_desc: "error vs true (m)".into(),
            lines: vec![
                line(s, "Kalman", "est_dz_m", Some("true_dz_m")),
                line(s, "FOH", "foh_dz_m", Some("true_dz_m")),
            ],
            dots: None,
            shade,
        },
    ]
}

fn time_range(t_s: &[f64]) -> (f64, f64) {
    match (t_s.first(), t_s.last()) {
        (Some(&a), Some(&b)) if b > a => (a, b),
        (Some(&a), _) => (a, a + 1.0),
        _ => (0.0, 1.0),
    }
}

fn value_range(panel: &Panel) -> (f64, f64) {
    let values = panel
        .lines
        .iter()
        .chain(&panel.dots)
        .flat_map(|l| l.points.iter().map(|p| p.1));
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = if hi > lo {
        0.05 * (hi - lo)
    } else {
        lo.abs().max(1.0) * 0.05
    };
    (lo - pad, hi + pad)
}

/// Renders panels stacked vertically into an SVG document.
pub fn render(title: &str, panels: &[Panel], range: (f64, f64)) -> Result<String, String> {
    let height: u32 = PANEL_HEIGHTS_PX.iter().take(panels.len()).sum::<u32>() + 40;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH_PX, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let root = root
            .titled(title, ("sans-serif", 22))
            .map_err(|e| e.to_string())?;
        let mut rest = root;
        for (k, panel) in panels.iter().enumerate() {
            let area = if k + 1 < panels.len() {
                let (top, bottom) = rest.split_vertically(PANEL_HEIGHTS_PX[k]);
                rest = bottom;
                top
            } else {
                rest.clone()
            };
            draw_panel(&area, panel, range, k + 1 == panels.len()).map_err(|e| e.to_string())?;
        }
        rest.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    (t0, t1): (f64, f64),
    last: bool,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let (y0, y1) = value_range(panel);
    let mut chart = ChartBuilder::on(area)
        .margin(8)
        .x_label_area_size(if last { 32 } else { 20 })
        .y_label_area_size(64)
        .build_cartesian_2d(t0..t1, y0..y1)?;
    let mut mesh = chart.configure_mesh();
    mesh.y_desc(panel.y_desc.as_str())
        .light_line_style(WHITE.mix(0.0))
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 15));
    if last {
        mesh.x_desc("t (s)");
    }
    mesh.draw()?;
    let shade = RGBColor(255, 190, 0).mix(0.25).filled();
    chart.draw_series(
        panel
            .shade
            .iter()
            .map(|&(a, b)| Rectangle::new([(a, y0), (b.max(a + 0.01), y1)], shade)),
    )?;
    for (k, l) in panel
        .lines
        .iter()
        .enumerate()
        .filter(|(_, l)| !l.points.is_empty())
    {
        let color = COLORS[k % COLORS.len()];
        let points = decimate_min_max(&l.points, t0, t1, WIDTH_PX as usize);
        chart
            .draw_series(LineSeries::new(points, color.stroke_width(1)))?
            .label(l.label.as_str())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
            });
    }
    if let Some(dots) = panel.dots.as_ref().filter(|d| !d.points.is_empty()) {
        let color = RGBColor(0, 0, 0);
        chart
            .draw_series(
                dots.points
                    .iter()
                    .map(|&p| Circle::new(p, 2, color.filled())),
            )?
            .label(dots.label.as_str())
            .legend(move |(x, y)| Circle::new((x + 9, y), 3, color.filled()));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimation_keeps_extremes_in_order() {
        let points: Vec<(f64, f64)> = (0..10_000)
            .map(|i| (i as f64 * 0.01, (i as f64 * 0.1).sin()))
            .collect();
        let out = decimate_min_max(&points, 0.0, 100.0, 100);
        assert!(out.len() <= 200 && out.len() >= 100, "{}", out.len());
        assert!(out.windows(2).all(|w| w[0].0 <= w[1].0));
        let max = out.iter().map(|p| p.1).fold(f64::MIN, f64::max);
        let true_max = points.iter().map(|p| p.1).fold(f64::MIN, f64::max);
        assert_eq!(max, true_max);
        let short = &points[..50];
        assert_eq!(decimate_min_max(short, 0.0, 100.0, 100), short.to_vec());
    }

    #[test]
    fn renders_svg() {
        let panel = Panel {
            y_desc: "x (m)".into(),
            lines: vec![Line {
                label: "a".into(),
                points: vec![(0.0, 1.0), (1.0, 2.0)],
            }],
            dots: Some(Line {
                label: "d".into(),
                points: vec![(0.5, 1.5)],
            }),
            shade: vec![(0.2, 0.4)],
        };
        let svg = render("t", &[panel], (0.0, 1.0)).unwrap();
        assert!(svg.starts_with("<svg"), "{}", &svg[..60]);
        assert!(svg.trim_end().ends_with("</svg>"));
    }

    mod properties {
        use super::*;
        use proptest::prelude::*;

        proptest! {
            /// Decimation keeps a subset of the points, in order, with the extremes of every
            /// bucket (so the global extremes), and at most two points per bucket.
            #[test]
            fn decimation_is_a_faithful_subset(
                values in proptest::collection::vec(-1e3f64..1e3, 1..3000),
                columns in 1usize..200,
            ) {
                let points: Vec<(f64, f64)> = values.iter().enumerate().map(|(i, &v)| (i as f64 * 0.01, v)).collect();
                let t1 = points.last().unwrap().0.max(0.01);
                let out = decimate_min_max(&points, 0.0, t1, columns);
                prop_assert!(out.len() <= points.len().max(2 * columns));
                prop_assert!(out.windows(2).all(|w| w[0].0 < w[1].0));
                prop_assert!(out.iter().all(|p| points.contains(p)));
                let max = |ps: &[(f64, f64)]| ps.iter().map(|p| p.1).fold(f64::MIN, f64::max);
                let min = |ps: &[(f64, f64)]| ps.iter().map(|p| p.1).fold(f64::MAX, f64::min);
                prop_assert_eq!(max(&out), max(&points));
                prop_assert_eq!(min(&out), min(&points));
            }
        }
    }
}
