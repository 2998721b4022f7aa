//! A campaign's comparison: every run side by side, and the paper's tables.
//!
//! Runs are grouped by profile, controller and feedback ([`RunInfo`]). Within a group, means,
//! standard deviations and RMSEs are pooled exactly over all window samples (equivalently, weighted
//! by test time); peak-to-peak is the mean of the runs' own peak-to-peak (the paper reports the
//! p-p of a typical run, and pooling extremes over repeats would only grow with their number).
//! "Test time" is the metric window's duration (rows × tick period).
//!
//! - taut against catenary, per profile and catenary feedback: tension mean, sd, p-p and the
//!   taut/catenary ratios (paper sec. 4.1.4);
//! - tether length error per profile, catenary runs, per feedback, with a total (paper Table 3);
//! - estimator RMSE against the first-order hold per profile, per feedback, with a total (Table 2).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::metrics::Summary;
use super::run_info::RunInfo;
use super::stats::{ErrorStats, Stats};
use super::targets::{TAUT_OVER_CATENARY_PP_MIN, Target, Verdict, is_still_profile};
use super::{ReportError, read_summary, summarize_dir, write_json, write_text};

/// Everything `comparison.json` holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// The campaign folder's name.
    pub campaign: String,
    /// One row per run.
    pub runs: Vec<RunRow>,
    /// Taut against catenary tension, per profile.
    pub taut_vs_catenary: Vec<TautCatenaryRow>,
    /// Tether length error per profile (Table 3), catenary runs.
    pub length_error: Vec<LengthRow>,
    /// Estimator against first-order hold per profile (Table 2).
    pub estimator: Vec<EstimatorRow>,
    /// Runs the campaign expected (its `campaign.json`) that have no run folder with a
    /// `samples.csv`.
    #[serde(default)]
    pub missing_runs: Vec<MissingRun>,
    /// The campaign's targets.
    pub targets: Vec<Target>,
}

/// A run the campaign expected but the folder lacks.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MissingRun {
    /// The run's name (its folder's name).
    pub name: String,
    /// What is missing: `run folder missing` or `samples.csv missing`.
    pub reason: String,
}

/// The campaign's manifest file in its folder, written by `rig run` before the first run.
pub const MANIFEST_FILE: &str = "campaign.json";

/// `campaign.json`: what a campaign folder is to hold.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CampaignManifest {
    /// The campaign's name (`[campaign] name`).
    pub campaign: String,
    /// The campaign file, as given on the command line.
    pub file: String,
    /// Every run of the expanded campaign, in order: each is a sub-folder of that name.
    pub runs: Vec<String>,
}

impl CampaignManifest {
    /// Writes `campaign_dir/campaign.json`.
    pub fn write(&self, campaign_dir: &Path) -> Result<(), ReportError> {
        write_json(&campaign_dir.join(MANIFEST_FILE), self)
    }

    /// Reads `campaign_dir/campaign.json`; `Ok(None)` when there is none.
    pub fn read(campaign_dir: &Path) -> Result<Option<CampaignManifest>, ReportError> {
        let path = campaign_dir.join(MANIFEST_FILE);
        let text = match std::fs::read_to_string(&path) {
            Ok(text) => text,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(source) => return Err(ReportError::Io { path, source }),
        };
        serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| ReportError::BadFile {
                path,
                reason: e.to_string(),
            })
    }
}

/// The runs a campaign folder is expected to hold: its `campaign.json`, else (a folder written
/// before manifests existed) the runs of its previous `comparison.json`, else none known.
pub fn expected_runs(campaign_dir: &Path) -> Result<Vec<String>, ReportError> {
    if let Some(manifest) = CampaignManifest::read(campaign_dir)? {
        return Ok(manifest.runs);
    }
    let previous = std::fs::read_to_string(campaign_dir.join("comparison.json"))
        .ok()
        .and_then(|text| serde_json::from_str::<serde_json::Value>(&text).ok());
    let Some(previous) = previous else {
        return Ok(Vec::new());
    };
    let names = |key: &str, pointer: &str| -> Vec<String> {
        previous[key]
            .as_array()
            .into_iter()
            .flatten()
            .filter_map(|v| v.pointer(pointer)?.as_str().map(str::to_string))
            .collect()
    };
    let mut runs = names("runs", "/run/name");
    runs.extend(names("missing_runs", "/name"));
    Ok(runs)
}

/// The expected runs of `campaign_dir` that `runs` lacks, each with what is missing.
fn missing_runs(campaign_dir: &Path, runs: &[PathBuf]) -> Result<Vec<MissingRun>, ReportError> {
    let present: Vec<&std::ffi::OsStr> = runs.iter().filter_map(|r| r.file_name()).collect();
    let mut missing = Vec::new();
    for name in expected_runs(campaign_dir)? {
        if present.contains(&std::ffi::OsStr::new(&name)) {
            continue;
        }
        let dir = campaign_dir.join(&name);
        let reason = if dir.is_dir() {
            "samples.csv missing"
        } else {
            "run folder missing"
        };
        missing.push(MissingRun {
            name,
            reason: reason.into(),
        });
    }
    Ok(missing)
}

/// One run's key metrics.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunRow {
    /// Who the run was.
    pub run: RunInfo,
    /// How it ended, in words.
    pub end: String,
    /// Metric window duration (s).
    pub test_time_s: f64,
    /// Length − model.
    pub length_vs_model_m: Option<ErrorStats>,
    /// Tension.
    pub tension_n: Option<Stats>,
    /// Arrival angle − theory (deg).
    pub arrival_angle_error_deg: Option<ErrorStats>,
    /// Kalman RMSE (m).
    pub kalman_rmse_m: Option<f64>,
    /// FOH RMSE (m).
    pub foh_rmse_m: Option<f64>,
    /// Targets passed.
    pub targets_passed: usize,
    /// Targets failed.
    pub targets_failed: usize,
    /// The run ended without a stop record (killed or still running).
    #[serde(default)]
    pub incomplete: bool,
}

/// The tension of a group of runs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TensionGroup {
    /// Runs in the group.
    pub runs: usize,
    /// Pooled tension statistics (N).
    pub tension_n: Stats,
    /// Mean of the runs' peak-to-peak tension (N).
    pub peak_to_peak_n: f64,
    /// Pooled tension − theory (N).
    pub error_vs_theory_n: Option<ErrorStats>,
}

/// Taut against catenary for one profile.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TautCatenaryRow {
    /// The profile.
    pub profile: String,
    /// The catenary runs' feedback.
    pub catenary_feedback: String,
    /// Catenary tension.
    pub catenary: TensionGroup,
    /// Taut tension (every taut run of the profile).
    pub taut: TensionGroup,
    /// Taut mean / catenary mean.
    pub mean_ratio: f64,
    /// Taut sd / catenary sd.
    pub sd_ratio: f64,
    /// Taut p-p / catenary p-p.
    pub peak_to_peak_ratio: f64,
    /// Mean taut tether length − mean catenary tether length (m; paper: −0.52 m, the catenary tether being the longer).
    pub length_taut_minus_catenary_m: Option<f64>,
    /// Mean taut arrival angle − mean catenary arrival angle (deg; paper: −12.6°, the catenary angle being the larger).
    pub angle_taut_minus_catenary_deg: Option<f64>,
}

/// Tether length error of one profile (or the total), as Table 3.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LengthRow {
    /// The catenary runs' feedback.
    pub feedback: String,
    /// The profile, or `Total`.
    pub profile: String,
    /// Runs.
    pub runs: usize,
    /// Summed test time (s).
    pub test_time_s: f64,
    /// Pooled length − model (m).
    pub error_m: ErrorStats,
}

/// Estimator against first-order hold for one profile (or the total), as Table 2.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EstimatorRow {
    /// The runs' feedback.
    pub feedback: String,
    /// The profile, or `Total`.
    pub profile: String,
    /// Runs.
    pub runs: usize,
    /// Summed test time (s).
    pub test_time_s: f64,
    /// Pooled Kalman − true (m).
    pub kalman_m: ErrorStats,
    /// Pooled FOH − true (m).
    pub foh_m: ErrorStats,
    /// Kalman RMSE / FOH RMSE.
    pub kalman_over_foh_rmse: f64,
}

/// The run folders of a campaign: sub-folders holding a `samples.csv`, sorted by name.
pub fn run_dirs(campaign_dir: &Path) -> Result<Vec<PathBuf>, ReportError> {
    let io = |source| ReportError::Io {
        path: campaign_dir.to_owned(),
        source,
    };
    let mut dirs = Vec::new();
    for entry in std::fs::read_dir(campaign_dir).map_err(io)? {
        let path = entry.map_err(io)?.path();
        if path.join("samples.csv").is_file() {
            dirs.push(path);
        }
    }
    dirs.sort();
    Ok(dirs)
}

/// Compares `runs` (run folders): uses each run's `summary.json` when it reads, else summarizes
/// the run; writes `comparison.json` and `comparison.md` into `campaign_dir`. Every run the
/// campaign expected ([`expected_runs`]) that `runs` lacks is listed and fails a target.
pub fn compare_campaign(campaign_dir: &Path, runs: &[PathBuf]) -> Result<Comparison, ReportError> {
    if runs.is_empty() {
        return Err(ReportError::NoRuns {
            path: campaign_dir.to_owned(),
        });
    }
    let mut summaries = Vec::with_capacity(runs.len());
    for dir in runs {
        let summary = match read_summary(&dir.join("summary.json")) {
            Ok(s) => s,
            Err(_) => summarize_dir(dir)?,
        };
        summaries.push(summary);
    }
    let name = std::path::absolute(campaign_dir)
        .ok()
        .and_then(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
        .unwrap_or_else(|| "campaign".into());
    let mut comparison = Comparison::from_summaries(&name, &summaries);
    comparison.missing_runs = missing_runs(campaign_dir, runs)?;
    comparison.targets = campaign_targets(&comparison);
    write_json(&campaign_dir.join("comparison.json"), &comparison)?;
    write_text(
        &campaign_dir.join("comparison.md"),
        &comparison.to_markdown(),
    )?;
    Ok(comparison)
}

impl Comparison {
    /// The comparison of already computed summaries.
    pub fn from_summaries(campaign: &str, summaries: &[Summary]) -> Comparison {
        let mut comparison = Comparison {
            campaign: campaign.to_string(),
            runs: summaries.iter().map(run_row).collect(),
            taut_vs_catenary: taut_vs_catenary(summaries),
            length_error: length_rows(summaries),
            estimator: estimator_rows(summaries),
            missing_runs: Vec::new(),
            targets: Vec::new(),
        };
        comparison.targets = campaign_targets(&comparison);
        comparison
    }
}

fn run_row(s: &Summary) -> RunRow {
    let count = |v: Verdict| s.targets.iter().filter(|t| t.verdict == v).count();
    RunRow {
        run: s.run.clone(),
        end: s.end.describe(),
        test_time_s: s.window.duration_s,
        length_vs_model_m: s.length.vs_model_m,
        tension_n: s.tension.measured_n,
        arrival_angle_error_deg: s.arrival_angle.error_vs_theory_deg,
        kalman_rmse_m: s.estimator.kalman_m.map(|e| e.rmse),
        foh_rmse_m: s.estimator.foh_m.map(|e| e.rmse),
        targets_passed: count(Verdict::Pass),
        targets_failed: count(Verdict::Fail),
        incomplete: s.end.is_incomplete(),
    }
}

/// Summaries grouped by a key, keys sorted.
fn group_by<K: Ord>(
    summaries: &[Summary],
    key: impl Fn(&Summary) -> Option<K>,
) -> BTreeMap<K, Vec<&Summary>> {
    let mut groups: BTreeMap<K, Vec<&Summary>> = BTreeMap::new();
    for s in summaries {
        if let Some(k) = key(s) {
            groups.entry(k).or_default().push(s);
        }
    }
    groups
}

fn tension_group(runs: &[&Summary]) -> Option<TensionGroup> {
    let stats: Vec<Stats> = runs.iter().filter_map(|s| s.tension.measured_n).collect();
    let errors: Vec<ErrorStats> = runs
        .iter()
        .filter_map(|s| s.tension.error_vs_theory_n)
        .collect();
    Some(TensionGroup {
        runs: stats.len(),
        tension_n: Stats::pool(&stats)?,
        peak_to_peak_n: stats.iter().map(Stats::peak_to_peak).sum::<f64>() / stats.len() as f64,
        error_vs_theory_n: ErrorStats::pool(&errors),
    })
}

fn taut_vs_catenary(summaries: &[Summary]) -> Vec<TautCatenaryRow> {
    let catenary = group_by(summaries, |s| {
        (s.run.controller == "catenary").then(|| (s.run.profile.clone(), s.run.feedback.clone()))
    });
    let taut = group_by(summaries, |s| {
        (s.run.controller == "taut").then(|| s.run.profile.clone())
    });
    let mut rows = Vec::new();
    for ((profile, feedback), cat_runs) in &catenary {
        let Some(taut_runs) = taut.get(profile) else {
            continue;
        };
        let (Some(c), Some(t)) = (tension_group(cat_runs), tension_group(taut_runs)) else {
            continue;
        };
        let ratio = |a: f64, b: f64| if b > 0.0 { a / b } else { f64::MAX };
        let length = |runs: &[&Summary]| {
            Stats::pool(runs.iter().filter_map(|s| s.length.measured_m.as_ref())).map(|s| s.mean)
        };
        let angle = |runs: &[&Summary]| {
            Stats::pool(
                runs.iter()
                    .filter_map(|s| s.arrival_angle.measured_deg.as_ref()),
            )
            .map(|s| s.mean)
        };
        let minus = |a: Option<f64>, b: Option<f64>| a.zip(b).map(|(a, b)| a - b);
        rows.push(TautCatenaryRow {
            length_taut_minus_catenary_m: minus(length(taut_runs), length(cat_runs)),
            angle_taut_minus_catenary_deg: minus(angle(taut_runs), angle(cat_runs)),
            profile: profile.clone(),
            catenary_feedback: feedback.clone(),
            mean_ratio: ratio(t.tension_n.mean, c.tension_n.mean),
            sd_ratio: ratio(t.tension_n.sd, c.tension_n.sd),
            peak_to_peak_ratio: ratio(t.peak_to_peak_n, c.peak_to_peak_n),
            catenary: c,
            taut: t,
        });
    }
    rows
}

fn length_rows(summaries: &[Summary]) -> Vec<LengthRow> {
    let groups = group_by(summaries, |s| {
        (s.run.controller == "catenary" && s.length.vs_model_m.is_some())
            .then(|| (s.run.feedback.clone(), s.run.profile.clone()))
    });
    let row = |feedback: &str, profile: &str, runs: &[&Summary]| {
        let errors: Vec<ErrorStats> = runs.iter().filter_map(|s| s.length.vs_model_m).collect();
        ErrorStats::pool(&errors).map(|error_m| LengthRow {
            feedback: feedback.into(),
            profile: profile.into(),
            runs: runs.len(),
            test_time_s: runs.iter().map(|s| s.window.duration_s).sum(),
            error_m,
        })
    };
    with_totals(&groups, row)
}

fn estimator_rows(summaries: &[Summary]) -> Vec<EstimatorRow> {
    let groups = group_by(summaries, |s| {
        (s.estimator.kalman_m.is_some() && s.estimator.foh_m.is_some())
            .then(|| (s.run.feedback.clone(), s.run.profile.clone()))
    });
    let row = |feedback: &str, profile: &str, runs: &[&Summary]| {
        let kalman: Vec<ErrorStats> = runs.iter().filter_map(|s| s.estimator.kalman_m).collect();
        let foh: Vec<ErrorStats> = runs.iter().filter_map(|s| s.estimator.foh_m).collect();
        let (kalman_m, foh_m) = (ErrorStats::pool(&kalman)?, ErrorStats::pool(&foh)?);
        Some(EstimatorRow {
            feedback: feedback.into(),
            profile: profile.into(),
            runs: runs.len(),
            test_time_s: runs.iter().map(|s| s.window.duration_s).sum(),
            kalman_over_foh_rmse: if foh_m.rmse > 0.0 {
                kalman_m.rmse / foh_m.rmse
            } else {
                f64::MAX
            },
            kalman_m,
            foh_m,
        })
    };
    with_totals(&groups, row)
}

/// Rows per (feedback, profile), each feedback followed by its `Total` over all its runs.
fn with_totals<R>(
    groups: &BTreeMap<(String, String), Vec<&Summary>>,
    row: impl Fn(&str, &str, &[&Summary]) -> Option<R>,
) -> Vec<R> {
    let mut rows = Vec::new();
    let feedbacks: Vec<&String> = groups
        .keys()
        .map(|(f, _)| f)
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect();
    for feedback in feedbacks {
        let mut all = Vec::new();
        for ((f, profile), runs) in groups.iter().filter(|((f, _), _)| f == feedback) {
            rows.extend(row(f, profile, runs));
            all.extend(runs.iter().copied());
        }
        rows.extend(row(feedback, "Total", &all));
    }
    rows
}

fn campaign_targets(c: &Comparison) -> Vec<Target> {
    let mut targets: Vec<Target> = c.missing_runs.iter().map(missing_target).collect();
    for r in &c.taut_vs_catenary {
        let name = format!(
            "taut/catenary p-p tension ≥ {TAUT_OVER_CATENARY_PP_MIN}× ({}, {})",
            r.profile, r.catenary_feedback
        );
        let target = if is_still_profile(&r.profile) {
            Target::not_applicable(&name, "still profile")
        } else {
            Target::check(
                &name,
                Some(r.peak_to_peak_ratio),
                |v| v >= TAUT_OVER_CATENARY_PP_MIN,
                "×",
            )
        };
        let pooled = |run: &RunRow| {
            run.run.profile == r.profile
                && (run.run.controller == "taut"
                    || (run.run.controller == "catenary"
                        && run.run.feedback == r.catenary_feedback))
        };
        targets.push(fail_on_incomplete(target, c, pooled));
    }
    for r in c.estimator.iter().filter(|r| r.profile != "Total") {
        let name = format!("Kalman RMSE < FOH RMSE ({}, {})", r.profile, r.feedback);
        let target = if is_still_profile(&r.profile) {
            Target::not_applicable(&name, "still profile")
        } else {
            Target::check(
                &name,
                Some(r.kalman_over_foh_rmse),
                |v| v < 1.0,
                "Kalman/FOH",
            )
        };
        let pooled = |run: &RunRow| {
            run.run.profile == r.profile
                && run.run.feedback == r.feedback
                && run.kalman_rmse_m.is_some()
                && run.foh_rmse_m.is_some()
        };
        targets.push(fail_on_incomplete(target, c, pooled));
    }
    let failing = c.runs.iter().filter(|r| r.targets_failed > 0).count();
    targets.push(Target::zero_count(
        "every run meets its own targets",
        failing,
        "runs failing",
    ));
    targets
}

/// The FAIL line of a run the campaign expected but does not hold.
fn missing_target(m: &MissingRun) -> Target {
    Target {
        name: format!("run `{}` present", m.name),
        value: None,
        verdict: Verdict::Fail,
        detail: format!("{}: {}", m.name, m.reason),
    }
}

/// `target` failed when any run it pools (`pooled`) is incomplete, naming them.
fn fail_on_incomplete(
    mut target: Target,
    c: &Comparison,
    pooled: impl Fn(&RunRow) -> bool,
) -> Target {
    let incomplete: Vec<String> = c
        .runs
        .iter()
        .filter(|r| r.incomplete && pooled(r))
        .map(|r| format!("`{}`", r.run.name))
        .collect();
    if target.verdict != Verdict::NotApplicable && !incomplete.is_empty() {
        target.verdict = Verdict::Fail;
        target.detail = format!(
            "{}; pools incomplete runs (no stop record): {}",
            target.detail,
            incomplete.join(", ")
        );
    }
    target
}

impl Comparison {
    /// `comparison.md` (see [`super::campaign_md`]).
    pub fn to_markdown(&self) -> String {
        super::campaign_md::comparison_md(self)
    }
}
