//! `summary.md`: one run as a page of tables for a lab engineer.

use std::fmt::Write as _;

use super::metrics::Summary;
use super::stats::{ErrorStats, Stats};
use super::targets::Target;

/// A number with `digits` decimals, or `—` when absent.
/// A value that rounds to zero is shown without a sign.
pub fn num(value: Option<f64>, digits: usize) -> String {
    value.map_or_else(|| "—".to_string(), |v| fixed(v, digits))
}

/// `v` with `digits` decimals, without the sign of a value that rounds to zero.
pub fn fixed(v: f64, digits: usize) -> String {
    let text = format!("{v:.digits$}");
    match text.strip_prefix('-') {
        Some(rest) if rest.bytes().all(|b| b == b'0' || b == b'.') => rest.to_string(),
        _ => text,
    }
}

/// Text safe inside a markdown table cell (`|` escaped).
pub fn cell(text: &str) -> String {
    text.replace('|', "\\|")
}

/// A markdown table from a header and rows.
pub fn table(header: &[&str], rows: &[Vec<String>]) -> String {
    let mut out = format!(
        "| {} |\n|{}\n",
        header.join(" | "),
        "---|".repeat(header.len())
    );
    for row in rows {
        let _ = writeln!(out, "| {} |", row.join(" | "));
    }
    out
}

/// The target lines as a table.
pub fn targets_table(targets: &[Target]) -> String {
    let rows: Vec<Vec<String>> = targets
        .iter()
        .map(|t| {
            vec![
                format!("**{}**", t.verdict.label()),
                t.name.clone(),
                t.detail.clone(),
            ]
        })
        .collect();
    table(&["verdict", "target", "value"], &rows)
}

fn level_row(name: &str, unit: &str, s: Option<Stats>, digits: usize) -> Vec<String> {
    vec![
        name.to_string(),
        unit.to_string(),
        num(s.map(|s| s.mean), digits),
        num(s.map(|s| s.sd), digits),
        num(s.map(|s| s.peak_to_peak()), digits),
        num(s.map(|s| s.min), digits),
        num(s.map(|s| s.max), digits),
    ]
}

fn error_row(name: &str, unit: &str, e: Option<ErrorStats>, digits: usize) -> Vec<String> {
    vec![
        name.to_string(),
        unit.to_string(),
        num(e.map(|e| e.mean), digits),
        num(e.map(|e| e.sd), digits),
        num(e.map(|e| e.mean_abs), digits),
        num(e.map(|e| e.rmse), digits),
        num(e.map(|e| e.max_abs), digits),
        e.map_or_else(|| "0".into(), |e| e.n.to_string()),
    ]
}

/// The first 12 characters of a commit id (characters, not bytes: the id comes from the run's
/// provenance file, which may hold anything).
fn short_commit(commit: &str) -> String {
    commit.chars().take(12).collect()
}

/// The whole page.
pub fn summary_md(s: &Summary) -> String {
    let mut out = run_header(s);
    out += "## Targets\n\n";
    out += &targets_table(&s.targets);
    out += &errors_section(s);
    out += &levels_section(s);
    out += &controller_and_timing(s);
    out
}

/// The title, how the run ended, what ran and the metric window.
fn run_header(s: &Summary) -> String {
    let mut out = String::new();
    let r = &s.run;
    let _ = writeln!(out, "# Run `{}`\n", r.name);
    let _ = writeln!(out, "**Ended: {}**\n", s.end.describe());
    if let Some(source) = &r.replay_of {
        let _ = writeln!(
            out,
            "**Open-loop replay** of {source}: the readings are the recorded run's, fed through \
             this tick again; the commands are this tick's own, and the plant never saw them (it \
             did not respond). With the run's own configuration the commands equal the recorded \
             ones and the run is reproduced exactly; with overrides, the figures say what the \
             tick would have decided on the same readings, not what the closed loop would have \
             done.\n"
        );
    }
    let field = |v: &str| {
        if v.is_empty() {
            "—".to_string()
        } else {
            format!("`{v}`")
        }
    };
    let _ = writeln!(
        out,
        "Experiment {}, profile {}, controller {}, feedback {}, seed {}, commit {}.\n",
        field(&r.experiment),
        field(&r.profile),
        field(&r.controller),
        field(&r.feedback),
        r.seed.map_or("—".into(), |v| v.to_string()),
        r.git_commit
            .as_deref()
            .map_or("—".into(), |c| format!("`{}`", short_commit(c))),
    );
    let w = &s.window;
    let _ = writeln!(
        out,
        "Metric window: {} rows with mode `run` from t = {} s to {} s ({:.2} s; the first {} s are left out as settling).\n",
        w.rows,
        num(w.t_first_s, 2),
        num(w.t_last_s, 2),
        w.duration_s,
        w.settling_s
    );
    out
}

/// Error statistics of every measured − reference pair, and the Kalman/FOH ratio.
fn errors_section(s: &Summary) -> String {
    let mut out = String::from("\n## Errors (measured − reference)\n\n");
    let rows = vec![
        error_row("tether length − model", "m", s.length.vs_model_m, 4),
        error_row(
            "commanded − measured length",
            "m",
            s.length.cmd_minus_measured_m,
            4,
        ),
        error_row("tension − theory", "N", s.tension.error_vs_theory_n, 3),
        error_row(
            "arrival angle − theory",
            "deg",
            s.arrival_angle.error_vs_theory_deg,
            2,
        ),
        error_row(
            "arrival angle − geometric",
            "deg",
            s.arrival_angle.error_vs_geometric_deg,
            2,
        ),
        error_row("Kalman Δz − true Δz", "m", s.estimator.kalman_m, 5),
        error_row("first-order hold Δz − true Δz", "m", s.estimator.foh_m, 5),
    ];
    out += &table(
        &[
            "error", "unit", "mean", "sd", "mean abs", "RMSE", "max abs", "n",
        ],
        &rows,
    );
    let _ = writeln!(
        out,
        "\nKalman RMSE / FOH RMSE: {}.\n",
        num(s.estimator.kalman_over_foh_rmse, 3)
    );
    out
}

/// Level statistics of tension, length and arrival angle.
fn levels_section(s: &Summary) -> String {
    let mut out = String::from("## Levels\n\n");
    let rows = vec![
        level_row("tension (load / sin β)", "N", s.tension.measured_n, 3),
        level_row("theory tension", "N", s.tension.theory_n, 3),
        level_row("true tension at the UAV", "N", s.tension.true_top_n, 3),
        level_row("tether length", "m", s.length.measured_m, 3),
        level_row("arrival angle", "deg", s.arrival_angle.measured_deg, 2),
    ];
    out += &table(
        &["signal", "unit", "mean", "sd", "peak-to-peak", "min", "max"],
        &rows,
    );
    out
}

/// Controller, dGPS gate and tick timing figures, events, data quality and the plots.
fn controller_and_timing(s: &Summary) -> String {
    let mut out = String::from("\n## Controller, dGPS and timing\n\n");
    let g = &s.dgps_gate;
    let t = &s.timing;
    let ms = |v: Option<f64>| num(v.map(|v| v * 1e3), 3);
    let rows = vec![
        vec![
            "low-pass active (fraction of window)".into(),
            num(s.low_pass_active_fraction, 3),
        ],
        vec![
            "dGPS gate accepted / stale / duplicate / jump".into(),
            format!(
                "{} / {} / {} / {}",
                g.accepted, g.stale, g.duplicate, g.jump
            ),
        ],
        vec!["ticks".into(), t.ticks.to_string()],
        vec!["tick period (s)".into(), format!("{:.4}", t.period_s)],
        vec![
            "tick lateness p50 / p99 / max (ms)".into(),
            format!(
                "{} / {} / {}",
                ms(t.lateness_p50_s),
                ms(t.lateness_p99_s),
                ms(t.lateness_max_s)
            ),
        ],
        vec![
            "deadline misses (lateness > period)".into(),
            t.deadline_misses.to_string(),
        ],
        vec!["run time (s)".into(), format!("{:.2}", t.run_time_s)],
        vec!["wall time (s)".into(), num(t.wall_time_s, 3)],
        vec!["real-time factor".into(), num(t.real_time_factor, 1)],
    ];
    let mut rows = rows;
    if let Some(recorded) = &t.recorded {
        rows.extend(super::timing::rows(recorded));
    }
    out += &table(&["quantity", "value"], &rows);
    if let Some(recorded) = &t.recorded {
        out += &super::timing::warnings(recorded);
    }
    if !s.events.is_empty() {
        let list: Vec<String> = s.events.iter().map(|(k, n)| format!("{k} × {n}")).collect();
        let _ = writeln!(out, "\nEvents: {}.", list.join(", "));
    }
    out += &data_line(s);
    if !s.plots.is_empty() {
        out += "\n## Plots\n\n";
        for plot in &s.plots {
            let _ = writeln!(out, "![{plot}]({plot})\n");
        }
    }
    out
}

/// `Data: N rows, …`: the data-quality counts, missing columns and late-starting streams.
fn data_line(s: &Summary) -> String {
    let q = &s.data_quality;
    let mut line = format!(
        "\nData: {} rows, {} non-finite cells, {} empty required cells",
        q.rows, q.non_finite_cells, q.empty_required_cells
    );
    if !q.missing_columns.is_empty() {
        let _ = write!(line, ", missing columns: {}", q.missing_columns.join(", "));
    }
    if !q.first_samples.is_empty() {
        let first: Vec<String> = q
            .first_samples
            .iter()
            .map(|f| format!("`{}` at t = {:.2} s", f.column, f.t_s))
            .collect();
        let _ = write!(
            line,
            ", stream columns first filled after row 0 (not counted): {}",
            first.join(", ")
        );
    }
    line + ".\n"
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_commit_cuts_at_characters_not_bytes() {
        assert_eq!(short_commit("0cc3edb1234567890abc"), "0cc3edb12345");
        assert_eq!(short_commit("0cc3"), "0cc3");
        // 13 bytes; byte 12 falls inside the last `é`, where a byte slice would panic.
        assert_eq!(short_commit("aéééééé"), "aéééééé");
        assert_eq!(short_commit("ééééééééééééé"), "éééééééééééé");
    }
}
