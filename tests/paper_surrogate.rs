//! The paper's surrogate campaign on the simulated plant (issue 3, item 7): regenerates it with
//! 60 s runs (`profiles/experiments/test/paper-surrogate-short.toml`: the stored twelve
//! experiments, their seeds and defaults) and checks the claims `results/paper-surrogate/README.md`
//! makes, so that a regression in any model (plant, tether, controllers, estimator, report) fails
//! here:
//!
//! - every run completes, with no NaN and no empty required cell in `samples.csv`;
//! - catenary runs: tether length RMSE against the model ≤ 0.03 m, |mean tension − theory| ≤ 0.2 N;
//! - taut over catenary peak-to-peak tension ≥ 5× on every wave profile;
//! - Kalman RMSE below the first-order hold on every wave profile (Table 2);
//! - taut runs (sec. 4.1.4): mean tension within 3 % of the paper's 27.52 N (the reel-in torque
//!   is calibrated to it, docs/controller.md), peak-to-peak below the paper's 55.70 N (no slack
//!   snap), and no run trips a tension limit (the 120 N pay-out or the 200 N stop);
//! - every target of every summary and of the comparison passes (or does not apply);
//! - every run's stop (each 60 s run ends away from neutral) keeps the tension below the run's own
//!   maximum + 1 N (issue #8 item 2: holding length during the ramp once gave 80 N);
//! - `rig summarize --paper` writes the page beside the paper's numbers;
//! - the committed `results/paper-surrogate/comparison.json` (the full 240–300 s runs) meets the
//!   same targets, so the committed claims stay true of what is committed.

mod common;

use std::path::{Path, PathBuf};

use rig::report::paper;
use serde_json::Value;

const CAMPAIGN: &str = "profiles/experiments/test/paper-surrogate-short.toml";
const WAVE_PROFILES: [&str; 3] = ["heave-only", "hpr-1", "hpr-2"];

fn read_json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn number(value: &Value, pointer: &str) -> f64 {
    value
        .pointer(pointer)
        .and_then(Value::as_f64)
        .unwrap_or_else(|| panic!("{pointer} missing in {value:.200}"))
}

/// The one campaign folder `rig run` wrote under `out`.
fn campaign_dir(out: &Path) -> PathBuf {
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(out)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_dir())
        .collect();
    assert_eq!(dirs.len(), 1, "{dirs:?}");
    dirs.pop().unwrap()
}

/// The per-run claims, from a run's entry in comparison.json.
fn check_run(run: &Value) {
    let name = run.pointer("/run/name").and_then(Value::as_str).unwrap();
    assert_eq!(run["end"], "completed", "{name}");
    if run.pointer("/run/controller").and_then(Value::as_str) == Some("catenary") {
        let rmse = number(run, "/length_vs_model_m/rmse");
        assert!(rmse <= 0.03, "{name}: length RMSE {rmse} m");
    }
    assert_eq!(number(run, "/targets_failed"), 0.0, "{name}: {run:.400}");
    assert!(number(run, "/targets_passed") >= 1.0, "{name}");
}

/// The campaign's claims: every target, and the figures behind the headline ones.
fn check_comparison(comparison: &Value, runs_expected: usize) {
    let runs = comparison["runs"].as_array().unwrap();
    assert_eq!(runs.len(), runs_expected);
    runs.iter().for_each(check_run);
    let targets = comparison["targets"].as_array().unwrap();
    for target in targets {
        assert_ne!(target["verdict"], "fail", "{target}");
    }
    let passed = |prefix: &str, profile: &str| {
        targets.iter().any(|t| {
            let name = t["name"].as_str().unwrap();
            name.starts_with(prefix)
                && name.contains(&format!("({profile},"))
                && t["verdict"] == "pass"
        })
    };
    for profile in WAVE_PROFILES {
        assert!(passed("taut/catenary p-p", profile), "p-p ratio {profile}");
        assert!(
            passed("Kalman RMSE < FOH", profile),
            "Kalman vs FOH {profile}"
        );
    }
    assert!(passed("Kalman RMSE < FOH", "hpr-3"), "Kalman vs FOH hpr-3");
    for row in comparison["taut_vs_catenary"].as_array().unwrap() {
        if row["profile"] == "still" {
            continue;
        }
        let ratio = number(row, "/taut/peak_to_peak_n") / number(row, "/catenary/peak_to_peak_n");
        assert!(ratio >= 5.0, "{}: p-p ratio {ratio}", row["profile"]);
        check_taut_tension(row);
        // The catenary tether is the longer and steeper "buffer" (sec. 4.1.1, 4.1.2): the
        // taut − catenary offsets have the paper's sign (regression: it once had them positive).
        for (key, paper) in [
            (
                "/length_taut_minus_catenary_m",
                paper::TAUT_MINUS_CATENARY_LENGTH_M,
            ),
            (
                "/angle_taut_minus_catenary_deg",
                paper::TAUT_MINUS_CATENARY_ANGLE_DEG,
            ),
        ] {
            let ours = number(row, key);
            assert!(
                ours * paper > 0.0,
                "{}: {key} {ours} vs paper {paper}",
                row["profile"]
            );
        }
        let error = number(row, "/catenary/error_vs_theory_n/mean");
        assert!(
            error.abs() <= 0.2,
            "{}: tension − theory {error} N",
            row["profile"]
        );
    }
    for row in comparison["estimator"].as_array().unwrap() {
        if row["profile"] == "still" || row["profile"] == "Total" {
            continue;
        }
        let kf = number(row, "/kalman_m/rmse");
        let foh = number(row, "/foh_m/rmse");
        assert!(kf < foh, "{}: Kalman {kf} m vs FOH {foh} m", row["profile"]);
    }
}

/// The taut baseline's tension on a wave profile against the paper's (sec. 4.1.4).
fn check_taut_tension(row: &Value) {
    let profile = &row["profile"];
    let mean = number(row, "/taut/tension_n/mean");
    let relative = (mean - paper::TAUT_TENSION_MEAN_N).abs() / paper::TAUT_TENSION_MEAN_N;
    assert!(
        relative <= 0.03,
        "{profile}: taut mean {mean} N vs the paper's {} N",
        paper::TAUT_TENSION_MEAN_N
    );
    let pp = number(row, "/taut/peak_to_peak_n");
    assert!(
        pp < paper::TAUT_TENSION_PP_N,
        "{profile}: taut p-p {pp} N (a slack snap?)"
    );
}

/// No run tripped a tension limit or stopped on a fault (events.csv).
fn check_no_limits(run_dir: &Path) {
    let events = std::fs::read_to_string(run_dir.join("events.csv"))
        .unwrap_or_else(|e| panic!("{}: {e}", run_dir.display()));
    for line in events.lines() {
        let kind = line.split(',').nth(1).unwrap_or("");
        assert!(
            kind != "limit" && kind != "fault",
            "{}: {line}",
            run_dir.display()
        );
    }
}

/// Every run's own summary: no NaN and no empty required cell, and its targets.
fn check_summaries(campaign: &Path) -> usize {
    let mut runs = 0;
    for entry in std::fs::read_dir(campaign).unwrap() {
        let dir = entry.unwrap().path();
        if !dir.join("samples.csv").exists() {
            continue;
        }
        runs += 1;
        check_no_limits(&dir);
        // Each 60 s run ends away from neutral: the stop ramps the platform (issue #8 item 2).
        // The bound is the for catenary runs; the taut runs meet it too.
        common::assert_stop_within_run(&dir);
        let summary = read_json(&dir.join("summary.json"));
        let quality = summary["targets"]
            .as_array()
            .unwrap()
            .iter()
            .find(|t| t["name"].as_str().unwrap().starts_with("no NaN"))
            .unwrap_or_else(|| panic!("{}: no data-quality target", dir.display()));
        assert_eq!(quality["verdict"], "pass", "{}: {quality}", dir.display());
        let samples = std::fs::read_to_string(dir.join("samples.csv")).unwrap();
        assert!(
            !samples.contains("NaN") && !samples.contains("inf"),
            "{}",
            dir.display()
        );
    }
    runs
}

#[test]
fn the_short_campaign_meets_the_targets() {
    let out = common::scratch("paper_surrogate");
    let run = common::rig(&["run", CAMPAIGN, "--out", out.to_str().unwrap(), "--quiet"]);
    assert!(run.status.success(), "{}", common::stderr(&run));
    let campaign = campaign_dir(&out);
    assert_eq!(check_summaries(&campaign), 12);
    check_comparison(&read_json(&campaign.join("comparison.json")), 12);

    let paper = out.join("paper.md");
    let summarize = common::rig(&[
        "summarize",
        campaign.to_str().unwrap(),
        "--no-plots",
        "--quiet",
        "--paper",
        paper.to_str().unwrap(),
    ]);
    assert!(summarize.status.success(), "{}", common::stderr(&summarize));
    let page = std::fs::read_to_string(&paper).unwrap();
    // The paper's own figures beside ours: length RMSE 0.028 m, taut p-p 55.70 N, Table 2.
    for paper_figure in ["0.0280", "55.70", "0.00418"] {
        assert!(
            page.contains(paper_figure),
            "{paper_figure} missing:\n{page}"
        );
    }
    // Re-deriving from samples.csv alone keeps the claims.
    check_comparison(&read_json(&campaign.join("comparison.json")), 12);
}

#[test]
fn the_committed_reproduction_meets_the_targets() {
    let committed = common::repo_root().join("results/paper-surrogate");
    check_comparison(&read_json(&committed.join("comparison.json")), 12);
    let readme = std::fs::read_to_string(committed.join("README.md")).unwrap();
    assert!(
        readme.contains("beside the paper"),
        "README.md is the --paper page"
    );
    for run in read_json(&committed.join("comparison.json"))["runs"]
        .as_array()
        .unwrap()
    {
        let name = run.pointer("/run/name").and_then(Value::as_str).unwrap();
        let summary = read_json(&committed.join(name).join("summary.json"));
        assert_eq!(summary["end"]["kind"], "completed", "{name}");
        check_no_limits(&committed.join(name));
    }
}
