//! The targets as pass/fail lines.
//!
//! Per run: catenary tether-length RMSE against the model ≤ [`LENGTH_RMSE_MAX_M`]; catenary mean
//! tension within [`TENSION_BIAS_MAX_N`] of theory; Kalman RMSE below the first-order hold's
//! (wave profiles only: on the still profile the paper's own filter loses to the hold, Table 2);
//! every value finite and no required cell empty. Per campaign: taut over catenary peak-to-peak
//! tension ≥ [`TAUT_OVER_CATENARY_PP_MIN`] on every wave profile, and the Kalman target per profile.
//! A target that does not apply (a taut run, no estimator logged) is `n/a`, never a pass; one
//! without data (an empty metric window, an incomplete run) is a FAIL that says why.

use serde::{Deserialize, Serialize};

use super::metrics::Summary;
use super::samples::LATE_FIRST_SAMPLE_S;

/// Catenary control: tether length RMSE against the model (m).
pub const LENGTH_RMSE_MAX_M: f64 = 0.03;
/// Catenary control: |mean(tension − theory)| (N).
pub const TENSION_BIAS_MAX_N: f64 = 0.2;
/// Campaign: taut p-p tension over catenary p-p tension.
pub const TAUT_OVER_CATENARY_PP_MIN: f64 = 5.0;

/// A target's verdict.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Met.
    Pass,
    /// Not met (or no data to show it is met).
    Fail,
    /// Does not apply to this run.
    NotApplicable,
}

impl Verdict {
    /// `PASS`, `FAIL` or `n/a`.
    pub fn label(self) -> &'static str {
        match self {
            Verdict::Pass => "PASS",
            Verdict::Fail => "FAIL",
            Verdict::NotApplicable => "n/a",
        }
    }
}

/// One target line.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Target {
    /// What is asked, e.g. `catenary length RMSE ≤ 0.03 m`.
    pub name: String,
    /// The measured value, when there is one.
    pub value: Option<f64>,
    /// The verdict.
    pub verdict: Verdict,
    /// A short explanation (the value with its unit, or why n/a).
    pub detail: String,
}

impl Target {
    /// A target decided by `ok(value)`; no value is a failure.
    pub fn check(name: &str, value: Option<f64>, ok: impl Fn(f64) -> bool, unit: &str) -> Target {
        let (verdict, detail) = match value {
            Some(v) if ok(v) => (Verdict::Pass, format!("{v:.4} {unit}")),
            Some(v) => (Verdict::Fail, format!("{v:.4} {unit}")),
            None => (Verdict::Fail, "no data".to_string()),
        };
        Target {
            name: name.into(),
            value,
            verdict,
            detail,
        }
    }

    /// A target on a count that must be zero.
    pub fn zero_count(name: &str, count: usize, unit: &str) -> Target {
        let verdict = if count == 0 {
            Verdict::Pass
        } else {
            Verdict::Fail
        };
        Target {
            name: name.into(),
            value: Some(count as f64),
            verdict,
            detail: format!("{count} {unit}"),
        }
    }

    /// A target that does not apply, and why.
    pub fn not_applicable(name: &str, why: &str) -> Target {
        Target {
            name: name.into(),
            value: None,
            verdict: Verdict::NotApplicable,
            detail: why.into(),
        }
    }
}

/// True for the stationary / minimal-motion profile (by name: `still`, `stationary`, `minimal`,
/// `no-motion`).
pub fn is_still_profile(profile: &str) -> bool {
    let p = profile.to_ascii_lowercase();
    ["still", "stationary", "minimal", "no-motion", "nomotion"]
        .iter()
        .any(|k| p.contains(k))
}

/// The per-run targets.
///
/// A run that ended without a stop record ([`super::run_info::EndStatus::Incomplete`]) fails
/// every target that applies, with the reason: its samples do not cover the run. An empty metric
/// window (a settling time as long as the run) fails every metric target, naming the settling
/// time.
pub fn run_targets(s: &Summary) -> Vec<Target> {
    let mut targets = metric_targets(s);
    targets.push(quality_target(s));
    if s.end.is_incomplete() {
        let reason = s.end.incomplete_reason();
        for t in targets
            .iter_mut()
            .filter(|t| t.verdict != Verdict::NotApplicable)
        {
            t.verdict = Verdict::Fail;
            t.detail = format!("{}; {reason}", t.detail);
        }
    }
    targets
}

/// Why an empty metric window has no rows, e.g. `settling window 1e9 s leaves no rows (the
/// run's last `run` row is at t = 4.48 s)`.
pub fn empty_window_reason(s: &Summary) -> String {
    let w = &s.window;
    let settling = short_number(w.settling_s);
    match w.t_last_run_s {
        Some(t) => format!(
            "settling window {settling} s leaves no rows (the run's last `run` row is at t = {t:.2} s)"
        ),
        None => format!("settling window {settling} s leaves no rows (no row has mode `run`)"),
    }
}

/// `5`, `0.5`, `1e9`: a number as typed, in exponent form when large.
fn short_number(v: f64) -> String {
    if v.abs() >= 1e5 {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// The length, tension and Kalman targets.
fn metric_targets(s: &Summary) -> Vec<Target> {
    let length_name = format!("catenary length RMSE ≤ {LENGTH_RMSE_MAX_M} m");
    let tension_name = format!("mean tension within {TENSION_BIAS_MAX_N} N of theory");
    let empty = (s.window.rows == 0).then(|| empty_window_reason(s));
    let on_window = |t: Target| match &empty {
        Some(reason) => Target {
            verdict: Verdict::Fail,
            detail: reason.clone(),
            ..t
        },
        None => t,
    };
    let mut targets = Vec::new();
    if s.run.controller == "catenary" {
        let rmse = s.length.vs_model_m.map(|e| e.rmse);
        targets.push(on_window(Target::check(
            &length_name,
            rmse,
            |v| v <= LENGTH_RMSE_MAX_M,
            "m",
        )));
        let bias = s.tension.error_vs_theory_n.map(|e| e.mean.abs());
        targets.push(on_window(Target::check(
            &tension_name,
            bias,
            |v| v <= TENSION_BIAS_MAX_N,
            "N (mean error)",
        )));
    } else {
        let why = format!("controller `{}`", s.run.controller);
        targets.push(Target::not_applicable(&length_name, &why));
        targets.push(Target::not_applicable(&tension_name, &why));
    }
    targets.push(match kalman_target(s) {
        t if t.verdict == Verdict::NotApplicable => t,
        t => on_window(t),
    });
    targets
}

/// Kalman RMSE < FOH RMSE: n/a without ground truth, without both estimates logged anywhere in
/// the run, or on the still profile.
fn kalman_target(s: &Summary) -> Target {
    let name = "Kalman RMSE < FOH RMSE";
    let est = &s.estimator;
    if !s.data_quality.ground_truth {
        return Target::not_applicable(name, "no ground truth (`true_dz_m`) logged");
    }
    if est.rows_logged == 0 {
        return Target::not_applicable(name, "no estimator or FOH logged");
    }
    if is_still_profile(&s.run.profile) {
        return Target::not_applicable(name, "still profile");
    }
    let mut t = Target::check(name, est.kalman_over_foh_rmse, |r| r < 1.0, "Kalman/FOH");
    if let (Some(k), Some(f)) = (est.kalman_m, est.foh_m) {
        t.detail = format!("{:.5} m vs {:.5} m ({})", k.rmse, f.rmse, t.detail);
    }
    t
}

/// No NaN, no empty required cell, no late first sample of a stream (hardware runs).
fn quality_target(s: &Summary) -> Target {
    let q = &s.data_quality;
    let bad = q.non_finite_cells + q.empty_required_cells;
    let mut quality = Target::zero_count("no NaN, no empty required cell", bad, "bad cells");
    quality.detail = format!(
        "{bad} bad {}: {} non-finite, {} empty required",
        if bad == 1 { "cell" } else { "cells" },
        q.non_finite_cells,
        q.empty_required_cells
    );
    if let Some(problem) = &q.first_problem {
        quality.detail = format!("{} (first: {problem})", quality.detail);
    }
    let late: Vec<String> = q
        .first_samples
        .iter()
        .filter(|f| f.t_s > LATE_FIRST_SAMPLE_S)
        .map(|f| format!("`{}` at t = {:.2} s", f.column, f.t_s))
        .collect();
    if !late.is_empty() {
        quality.verdict = Verdict::Fail;
        quality.detail = format!(
            "{}; late first sample (> {LATE_FIRST_SAMPLE_S} s): {}",
            quality.detail,
            late.join(", ")
        );
    }
    if q.rows == 0 {
        quality.verdict = Verdict::Fail;
        quality.detail = "samples.csv has no rows".into();
    }
    quality
}
