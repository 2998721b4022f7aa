//! `comparison.md`: a campaign's runs and the paper's tables as markdown.

use std::fmt::Write as _;

use super::campaign::Comparison;
use super::markdown::{num, table, targets_table};

/// The whole page.
pub fn comparison_md(c: &Comparison) -> String {
    let mut out = format!("# Campaign `{}`\n\n## Targets\n\n", c.campaign);
    out += &targets_table(&c.targets);
    out += &runs_section(c);
    out += &taut_vs_catenary_section(c);
    out += &length_error_section(c);
    out += &estimator_section(c);
    let _ = writeln!(
        out,
        "\nMeans, sds and RMSEs are pooled over the runs' metric windows; p-p is the mean of the runs' p-p."
    );
    out
}

/// A `## title` section holding one table.
fn section(title: &str, headers: &[&str], rows: &[Vec<String>]) -> String {
    format!("\n## {title}\n\n{}", table(headers, rows))
}

/// One row per run: what ran, how it ended, its length, tension and estimator figures; then one
/// row per missing run.
fn runs_section(c: &Comparison) -> String {
    let rows: Vec<Vec<String>> = c
        .runs
        .iter()
        .map(|r| {
            vec![
                format!("`{}`", r.run.name),
                r.run.profile.clone(),
                r.run.controller.clone(),
                r.run.feedback.clone(),
                r.end.clone(),
                format!("{:.1}", r.test_time_s),
                num(r.length_vs_model_m.map(|e| e.mean_abs), 4),
                num(r.length_vs_model_m.map(|e| e.rmse), 4),
                num(r.tension_n.map(|s| s.mean), 3),
                num(r.tension_n.map(|s| s.sd), 3),
                num(r.tension_n.map(|s| s.peak_to_peak()), 3),
                num(r.kalman_rmse_m, 5),
                num(r.foh_rmse_m, 5),
                format!("{} pass, {} fail", r.targets_passed, r.targets_failed),
            ]
        })
        .chain(c.missing_runs.iter().map(|m| {
            let mut row = vec!["—".to_string(); 14];
            row[0] = format!("`{}`", m.name);
            row[4] = format!("**MISSING: {}**", m.reason);
            row
        }))
        .collect();
    section(
        "Runs",
        &[
            "run",
            "profile",
            "controller",
            "feedback",
            "ended",
            "test time (s)",
            "L mean abs e (m)",
            "L RMSE (m)",
            "T mean (N)",
            "T sd (N)",
            "T p-p (N)",
            "Kalman RMSE (m)",
            "FOH RMSE (m)",
            "targets",
        ],
        &rows,
    )
}

/// Taut against catenary tension per profile (paper sec. 4.1.4).
fn taut_vs_catenary_section(c: &Comparison) -> String {
    let rows: Vec<Vec<String>> = c
        .taut_vs_catenary
        .iter()
        .map(|r| {
            vec![
                r.profile.clone(),
                r.catenary_feedback.clone(),
                format!("{} / {}", r.catenary.runs, r.taut.runs),
                format!("{:.3}", r.catenary.tension_n.mean),
                format!("{:.3}", r.catenary.tension_n.sd),
                format!("{:.3}", r.catenary.peak_to_peak_n),
                format!("{:.3}", r.taut.tension_n.mean),
                format!("{:.3}", r.taut.tension_n.sd),
                format!("{:.3}", r.taut.peak_to_peak_n),
                format!("{:.2}", r.mean_ratio),
                format!("{:.2}", r.sd_ratio),
                format!("{:.2}", r.peak_to_peak_ratio),
            ]
        })
        .collect();
    section(
        "Taut against catenary tension (cf. paper sec. 4.1.4)",
        &[
            "profile",
            "catenary feedback",
            "runs cat / taut",
            "cat mean (N)",
            "cat sd (N)",
            "cat p-p (N)",
            "taut mean (N)",
            "taut sd (N)",
            "taut p-p (N)",
            "mean ratio",
            "sd ratio",
            "p-p ratio",
        ],
        &rows,
    )
}

/// Tether length error of the catenary runs per feedback and profile (paper Table 3).
fn length_error_section(c: &Comparison) -> String {
    let rows: Vec<Vec<String>> = c
        .length_error
        .iter()
        .map(|r| {
            vec![
                r.feedback.clone(),
                r.profile.clone(),
                r.runs.to_string(),
                format!("{:.2}", r.test_time_s),
                format!("{:.4}", r.error_m.mean_abs),
                format!("{:.4}", r.error_m.rmse),
                format!("{:.4}", r.error_m.max_abs),
            ]
        })
        .collect();
    section(
        "Tether length error, catenary runs (cf. paper Table 3)",
        &[
            "feedback",
            "profile",
            "runs",
            "test time (s)",
            "mean abs e (m)",
            "RMSE (m)",
            "max abs e (m)",
        ],
        &rows,
    )
}

/// The Kalman filter against the first-order hold per feedback and profile (paper Table 2).
fn estimator_section(c: &Comparison) -> String {
    let rows: Vec<Vec<String>> = c
        .estimator
        .iter()
        .map(|r| {
            vec![
                r.feedback.clone(),
                r.profile.clone(),
                r.runs.to_string(),
                format!("{:.2}", r.test_time_s),
                format!("{:.5}", r.kalman_m.mean_abs),
                format!("{:.5}", r.kalman_m.rmse),
                format!("{:.5}", r.foh_m.mean_abs),
                format!("{:.5}", r.foh_m.rmse),
                format!("{:.3}", r.kalman_over_foh_rmse),
            ]
        })
        .collect();
    section(
        "Estimator against first-order hold (cf. paper Table 2)",
        &[
            "feedback",
            "profile",
            "runs",
            "test time (s)",
            "Kalman mean abs e (m)",
            "Kalman RMSE (m)",
            "FOH mean abs e (m)",
            "FOH RMSE (m)",
            "Kalman/FOH",
        ],
        &rows,
    )
}
