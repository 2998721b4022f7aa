//! `rig summarize` and `rig::report` end to end, on synthetic results folders whose statistics are
//! known by construction (see `write_run`): every metric is checked against a value computed by
//! hand here.

mod common;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use common::{stderr, stdout};

use rig::report::targets::Verdict;
use rig::report::{self, Summary};

/// The samples.csv contract's columns, in order.
const COLUMNS: &str = "t_s,cmd_heave_m,cmd_pitch_deg,cmd_roll_deg,\
slider1_set_m,slider2_set_m,slider3_set_m,slider1_m,slider2_m,slider3_m,\
true_dz_m,true_dr_m,true_dz_dot_mps,\
length_m,spool_speed_mps,motor_voltage_v,motor_torque_nm,motor_current_a,\
load_n,arrival_angle_deg,tension_n,\
true_tension_top_n,true_tension_bottom_n,true_arrival_angle_deg,true_departure_angle_deg,\
mocap_dz_m,mocap_dr_m,dgps_raw_dz_m,dgps_gate,dgps_dz_m,acc1_mps2,acc2_mps2,\
est_dz_m,est_dz_dot_mps,est_dz_ddot_mps2,est_mu1_mps2,est_mu2_mps2,foh_dz_m,\
feedback_dz_m,feedback_dz_dot_mps,feedback_dr_m,\
ref_length_m,cmd_length_m,length_error_m,alpha,low_pass_active,kp,kd,\
model_length_m,theory_tension_n,theory_arrival_angle_deg,geometric_angle_deg,\
mode,tick_lateness_s";

/// Rows: 2000 ticks at 100 Hz (20 s). Rows 0..500 are the 5 s settling, rows 1900.. are
/// `stopping`: the window is rows 500..1900 (1400 rows, 14 s, 700 even and 700 odd).
const ROWS: usize = 2000;
const STOP_ROW: usize = 1900;

#[derive(Clone, Copy, PartialEq)]
enum Controller {
    Catenary,
    Taut,
}

/// One synthetic row. In the window, with even/odd rows alternating:
/// - length − model: +0.03 / −0.01 m (catenary), +0.5 m (taut); cmd − length: +0.005 m;
/// - tension: 2.5 / 2.3 N (catenary), 30 / 20 N (taut); theory 2.35 N; true top 2.4 N;
/// - arrival angle − theory: +2 / +1 deg (+10 deg more when taut); theory 60 deg, geometric 65 deg;
/// - Kalman − true: ±0.003 m, FOH − true: ±0.006 m (catenary only);
/// - low_pass_active: 1 on rows 500..850 (a quarter of the window);
///
/// and outside the window wild values (length error 0.5 m, tension 10 N) that must not count.
/// Whole run: dGPS accepted on every 25th row (80), stale on rows 13 and 1013, a jump on 513;
/// tick lateness 0 except 0.02 s (row 100), 0.015 s (row 200), 0.005 s (row 300).
fn row(i: usize, controller: Controller) -> Vec<String> {
    let t = i as f64 * 0.01;
    let even = i.is_multiple_of(2);
    let in_window = (500..STOP_ROW).contains(&i);
    let catenary = controller == Controller::Catenary;
    let pick = |a: f64, b: f64| if even { a } else { b };
    let model = 6.0 + 0.5 * (0.3 * t).sin();
    let true_dz = 5.0 + 0.4 * (0.3 * t).sin();
    let length_error = match (in_window, catenary) {
        (false, _) => 0.5,
        (true, true) => pick(0.03, -0.01),
        (true, false) => 0.5,
    };
    let length = model + length_error;
    let tension = match (in_window, catenary) {
        (false, _) => 10.0,
        (true, true) => pick(2.5, 2.3),
        (true, false) => pick(30.0, 20.0),
    };
    let theory_angle = 60.0;
    let taut_offset = if catenary { 0.0 } else { 10.0 };
    let angle = theory_angle + taut_offset + if in_window { pick(2.0, 1.0) } else { 20.0 };
    let gate = match i {
        13 | 1013 => "stale",
        513 => "jump",
        _ if i.is_multiple_of(25) => "accepted",
        _ => "",
    };
    let lateness = match i {
        100 => 0.02,
        200 => 0.015,
        300 => 0.005,
        _ => 0.0,
    };
    let mode = if i < STOP_ROW { "run" } else { "stopping" };
    let f = |v: f64| format!("{v}");
    let opt = |on: bool, v: f64| if on { f(v) } else { String::new() };
    let est_error = if in_window { pick(0.003, -0.003) } else { 0.3 };
    let foh_error = if in_window { pick(0.006, -0.006) } else { 0.3 };
    let cells = [
        format!("{}.{:02}", i / 100, i % 100),
        f(0.5 * (0.3 * t).sin()),
        f(0.0),
        f(0.0),
        f(1.0),
        f(1.0),
        f(1.0),
        f(1.0),
        f(1.0),
        f(1.0),
        f(true_dz),
        f(2.3),
        f(0.12 * (0.3 * t).cos()),
        f(length),
        f(0.1),
        f(1.0),
        f(0.2),
        f(0.5),
        f(2.0),
        f(angle),
        f(tension),
        f(2.4),
        f(2.6),
        f(61.0),
        f(-5.0),
        opt(i.is_multiple_of(3), true_dz),
        opt(i.is_multiple_of(3), 2.3),
        opt(!gate.is_empty(), true_dz),
        gate.to_string(),
        opt(gate == "accepted", true_dz),
        f(0.01),
        f(0.02),
        opt(catenary, true_dz + est_error),
        opt(catenary, 0.1),
        opt(catenary, 0.0),
        opt(catenary, 0.0),
        opt(catenary, 0.0),
        opt(catenary, true_dz + foh_error),
        f(true_dz),
        f(0.1),
        f(2.3),
        opt(catenary, model),
        opt(catenary, length + 0.005),
        opt(catenary, 0.005),
        opt(catenary, 1.0),
        opt(catenary, if (500..850).contains(&i) { 1.0 } else { 0.0 }),
        opt(catenary, 10.0),
        opt(catenary, 1.0),
        f(model),
        f(2.35),
        f(theory_angle),
        f(65.0),
        mode.to_string(),
        f(lateness),
    ];
    cells.to_vec()
}

fn samples_csv(controller: Controller) -> String {
    let mut text = format!("{COLUMNS}\n");
    for i in 0..ROWS {
        let _ = writeln!(text, "{}", row(i, controller).join(","));
    }
    text
}

/// Writes a run folder: samples.csv always; provenance.json and events.csv when `full`.
fn write_run(dir: &Path, controller: Controller, full: bool) {
    std::fs::create_dir_all(dir).unwrap();
    std::fs::write(dir.join("samples.csv"), samples_csv(controller)).unwrap();
    if full {
        let name = if controller == Controller::Catenary {
            "catenary"
        } else {
            "taut"
        };
        let feedback = if controller == Controller::Catenary {
            "mocap-derated-kf"
        } else {
            "mocap"
        };
        let provenance = format!(
            r#"{{"experiment": "heave-only-{name}", "profile": {{"path": "profiles/waves/heave-only.csv"}},
               "controller": "{name}", "feedback": "{feedback}", "seed": 7, "git_commit": null, "wall_time_s": 0.5}}"#
        );
        std::fs::write(dir.join("provenance.json"), provenance).unwrap();
        std::fs::write(
            dir.join("events.csv"),
            "t_s,kind,detail\n0,start,begin\n0,mode,run\n19,mode,stopping\n20,stop,completed\n",
        )
        .unwrap();
    }
}

fn approx(what: &str, got: f64, want: f64) {
    assert!((got - want).abs() < 1e-9, "{what}: {got} vs {want}");
}

#[test]
fn catenary_metrics_match_hand_computed_values() {
    let dir = common::scratch("summarize-metrics").join("run");
    write_run(&dir, Controller::Catenary, true);
    let s: Summary = report::summarize_dir(&dir).unwrap();
    assert_eq!(s.window.rows, 1400);
    approx("window duration", s.window.duration_s, 14.0);
    assert_eq!(
        (s.window.t_first_s, s.window.t_last_s),
        (Some(5.0), Some(18.99))
    );
    // Length − model: +0.03 / −0.01 alternating.
    let e = s.length.vs_model_m.unwrap();
    approx("length mean", e.mean, 0.01);
    approx("length mean |e|", e.mean_abs, 0.02);
    approx("length rmse", e.rmse, 0.0005f64.sqrt());
    approx("length sd", e.sd, 0.02);
    approx("length max", e.max_abs, 0.03);
    let c = s.length.cmd_minus_measured_m.unwrap();
    approx("cmd − measured", c.mean, 0.005);
    approx("cmd − measured rmse", c.rmse, 0.005);
    // Tension 2.5 / 2.3 against theory 2.35.
    let t = s.tension.measured_n.unwrap();
    approx("tension mean", t.mean, 2.4);
    approx("tension sd", t.sd, 0.1);
    approx("tension p-p", t.peak_to_peak(), 0.2);
    let te = s.tension.error_vs_theory_n.unwrap();
    approx("tension error mean", te.mean, 0.05);
    approx("tension error sd", te.sd, 0.1);
    approx("theory mean", s.tension.theory_n.unwrap().mean, 2.35);
    approx("true top", s.tension.true_top_n.unwrap().mean, 2.4);
    // Arrival angle: +2 / +1 over theory, theory 5 deg below geometric.
    let a = s.arrival_angle.error_vs_theory_deg.unwrap();
    approx("angle error mean", a.mean, 1.5);
    approx("angle error sd", a.sd, 0.5);
    approx(
        "angle vs geometric",
        s.arrival_angle.error_vs_geometric_deg.unwrap().mean,
        -3.5,
    );
    // Estimator ±0.003, FOH ±0.006.
    approx("kalman rmse", s.estimator.kalman_m.unwrap().rmse, 0.003);
    approx("foh rmse", s.estimator.foh_m.unwrap().rmse, 0.006);
    approx("kalman/foh", s.estimator.kalman_over_foh_rmse.unwrap(), 0.5);
    approx(
        "low-pass fraction",
        s.low_pass_active_fraction.unwrap(),
        0.25,
    );
    // Whole-run counts.
    let g = &s.dgps_gate;
    assert_eq!((g.accepted, g.stale, g.duplicate, g.jump), (80, 2, 0, 1));
    let tm = &s.timing;
    assert_eq!(tm.ticks, 2000);
    approx("period", tm.period_s, 0.01);
    assert_eq!(tm.deadline_misses, 2);
    assert_eq!(
        (tm.lateness_p50_s, tm.lateness_p99_s, tm.lateness_max_s),
        (Some(0.0), Some(0.0), Some(0.02))
    );
    approx("real-time factor", tm.real_time_factor.unwrap(), 20.0 / 0.5);
    // Who, and how it ended.
    assert_eq!(
        (
            s.run.profile.as_str(),
            s.run.controller.as_str(),
            s.run.feedback.as_str()
        ),
        ("heave-only", "catenary", "mocap-derated-kf")
    );
    assert_eq!(s.run.seed, Some(7));
    assert_eq!(s.end, report::run_info::EndStatus::Completed);
    assert_eq!(s.events.get("mode"), Some(&2));
    // Targets: length RMSE 0.0224 ≤ 0.03, bias 0.05 ≤ 0.2, ratio 0.5 < 1, no bad cells.
    assert!(
        s.targets.iter().all(|t| t.verdict == Verdict::Pass),
        "{:#?}",
        s.targets
    );
    // The files.
    let json: Summary =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    // (serde_json reads floats back to within an ulp, not bit for bit.)
    assert_eq!(
        (json.run, json.end, json.targets.len()),
        (s.run.clone(), s.end.clone(), 4)
    );
    approx("json rmse", json.length.vs_model_m.unwrap().rmse, e.rmse);
    let md = std::fs::read_to_string(dir.join("summary.md")).unwrap();
    assert!(md.contains("**Ended: completed**"), "{md}");
    assert!(
        md.contains("| **PASS** | catenary length RMSE ≤ 0.03 m | 0.0224 m |"),
        "{md}"
    );
}

#[test]
fn samples_csv_alone_suffices_and_plots_are_svg() {
    let dir = common::scratch("summarize-alone").join("20261213T120000Z-hpr-2-taut-r1");
    write_run(&dir, Controller::Taut, false);
    let out = common::rig(&["summarize", dir.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(
        stdout(&out).contains("unknown (no events.csv)"),
        "{}",
        stdout(&out)
    );
    let s = report::read_summary(&dir.join("summary.json")).unwrap();
    // From the folder name, and the controller also from the empty kp column.
    assert_eq!(
        (s.run.profile.as_str(), s.run.controller.as_str()),
        ("hpr-2", "taut")
    );
    approx("taut mean", s.tension.measured_n.unwrap().mean, 25.0);
    approx(
        "taut p-p",
        s.tension.measured_n.unwrap().peak_to_peak(),
        10.0,
    );
    assert!(s.timing.real_time_factor.is_none());
    let verdicts: Vec<Verdict> = s.targets.iter().map(|t| t.verdict).collect();
    assert_eq!(
        verdicts,
        [
            Verdict::NotApplicable,
            Verdict::NotApplicable,
            Verdict::NotApplicable,
            Verdict::Pass
        ]
    );
    for plot in ["length", "arrival_angle", "tension"] {
        let svg = std::fs::read_to_string(dir.join(format!("plots/{plot}.svg"))).unwrap();
        assert!(
            svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"),
            "{plot}"
        );
        assert!(svg.len() < 400_000, "{plot}: {} bytes", svg.len());
    }
    // No estimator logged in a taut run: no Fig. 14.
    assert!(!dir.join("plots/estimator.svg").exists());
}

#[test]
fn estimator_plot_is_written_for_a_filtered_run() {
    let dir = common::scratch("summarize-estimator").join("run");
    write_run(&dir, Controller::Catenary, false);
    report::summarize_dir(&dir).unwrap();
    let svg = std::fs::read_to_string(dir.join("plots/estimator.svg")).unwrap();
    assert!(svg.starts_with("<svg"));
    assert!(svg.contains("<rect"), "the low-pass region is shaded");
    assert!(svg.contains("<circle"), "the 4 Hz samples are dots");
}

fn campaign(name: &str) -> (PathBuf, Vec<PathBuf>) {
    let dir = common::scratch(name).join("20261213T120000Z-surrogate");
    let runs = vec![dir.join("heave-only-catenary"), dir.join("heave-only-taut")];
    write_run(&runs[0], Controller::Catenary, true);
    write_run(&runs[1], Controller::Taut, true);
    (dir, runs)
}

#[test]
fn campaign_comparison_ratios() {
    let (dir, _) = campaign("summarize-campaign");
    let paper_md = dir.join("paper.md");
    let out = common::rig(&[
        "summarize",
        "--quiet",
        dir.to_str().unwrap(),
        "--paper",
        paper_md.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(stdout(&out).is_empty(), "--quiet: {}", stdout(&out));
    assert!(
        std::fs::read_to_string(&paper_md)
            .unwrap()
            .contains("beside the paper")
    );
    // --paper on a run folder is a usage error.
    let run = dir.join("heave-only-taut");
    let out = common::rig(&[
        "summarize",
        run.to_str().unwrap(),
        "--paper",
        paper_md.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    let text = std::fs::read_to_string(dir.join("comparison.json")).unwrap();
    let c: report::Comparison = serde_json::from_str(&text).unwrap();
    assert_eq!(c.runs.len(), 2);
    let r = &c.taut_vs_catenary[0];
    assert_eq!(
        (r.profile.as_str(), r.catenary_feedback.as_str()),
        ("heave-only", "mocap-derated-kf")
    );
    approx("mean ratio", r.mean_ratio, 25.0 / 2.4);
    approx("sd ratio", r.sd_ratio, 5.0 / 0.1);
    approx("p-p ratio", r.peak_to_peak_ratio, 10.0 / 0.2);
    // Lengths: taut model + 0.5, catenary model + 0.01 on average; angles 10 deg apart.
    approx(
        "taut − catenary length",
        r.length_taut_minus_catenary_m.unwrap(),
        0.49,
    );
    approx(
        "taut − catenary angle",
        r.angle_taut_minus_catenary_deg.unwrap(),
        10.0,
    );
    // Table 3: the catenary run, and its total.
    assert_eq!(c.length_error.len(), 2);
    let l = &c.length_error[0];
    assert_eq!((l.profile.as_str(), l.runs), ("heave-only", 1));
    approx("table 3 time", l.test_time_s, 14.0);
    approx("table 3 mean |e|", l.error_m.mean_abs, 0.02);
    approx("table 3 rmse", l.error_m.rmse, 0.0005f64.sqrt());
    assert_eq!(c.length_error[1].profile, "Total");
    // Table 2.
    let e = &c.estimator[0];
    approx("table 2 ratio", e.kalman_over_foh_rmse, 0.5);
    assert!(
        c.targets.iter().all(|t| t.verdict == Verdict::Pass),
        "{:#?}",
        c.targets
    );
    let md = std::fs::read_to_string(dir.join("comparison.md")).unwrap();
    assert!(
        md.contains("| heave-only | mocap-derated-kf | 1 / 1 |"),
        "{md}"
    );
    // Beside the paper: taut/catenary p-p ours 50, paper 55.70 / 2.21 = 25.20 → ratio 1.98.
    let paper = report::paper_comparison(&c);
    assert!(
        paper.contains("| taut/catenary p-p | × | 50.00 | 25.20 | 1.98 | +24.80 |"),
        "{paper}"
    );
    assert!(
        paper.contains("| Heave-only: RMSE | m | 0.0224 | 0.0270 |"),
        "{paper}"
    );
    assert!(
        paper.contains("| Heave-only: Kalman/FOH RMSE | × | 0.500 | 0.534 |"),
        "{paper}"
    );
}

#[test]
fn compare_campaign_summarizes_runs_without_summary() {
    let (dir, runs) = campaign("summarize-compare-lib");
    let c = report::compare_campaign(&dir, &runs).unwrap();
    assert_eq!(c.campaign, "20261213T120000Z-surrogate");
    assert!(runs.iter().all(|r| r.join("summary.json").is_file()));
    assert!(dir.join("comparison.md").is_file());
    assert!(matches!(
        report::compare_campaign(&dir, &[]),
        Err(report::ReportError::NoRuns { .. })
    ));
}

#[test]
fn missing_samples_exits_2_naming_the_file() {
    let dir = common::scratch("summarize-missing");
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    for target in [empty.clone(), dir.join("does-not-exist")] {
        let out = common::rig(&["summarize", target.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
        assert!(stderr(&out).contains("samples.csv"), "{}", stderr(&out));
    }
}

#[test]
fn malformed_rows_exit_2_with_file_and_line() {
    let dir = common::scratch("summarize-malformed");
    let good = samples_csv(Controller::Catenary);
    let mut lines: Vec<String> = good.lines().map(str::to_string).collect();
    let cases = [
        (42, lines[41].replacen(",run,", ",sprint,", 1), "mode"),
        (
            7,
            format!("zero{}", &lines[6][lines[6].find(',').unwrap()..]),
            "not a number",
        ),
        (
            9,
            lines[8].split(',').take(10).collect::<Vec<_>>().join(","),
            "cells",
        ),
    ];
    for (k, (line, bad, what)) in cases.into_iter().enumerate() {
        let run = dir.join(format!("case{k}"));
        std::fs::create_dir_all(&run).unwrap();
        let saved = std::mem::replace(&mut lines[line - 1], bad);
        std::fs::write(run.join("samples.csv"), lines.join("\n") + "\n").unwrap();
        lines[line - 1] = saved;
        let out = common::rig(&["summarize", run.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
        let want = format!("samples.csv:{line}:");
        assert!(
            stderr(&out).contains(&want) && stderr(&out).contains(what),
            "{want}: {}",
            stderr(&out)
        );
    }
}

#[test]
fn nan_cells_fail_the_data_target() {
    let dir = common::scratch("summarize-nan").join("run");
    std::fs::create_dir_all(&dir).unwrap();
    let text = samples_csv(Controller::Catenary);
    let mut lines: Vec<&str> = text.lines().collect();
    let broken = lines[700].replacen(",2.35,", ",NaN,", 1);
    lines[700] = &broken;
    std::fs::write(dir.join("samples.csv"), lines.join("\n")).unwrap();
    let s = report::summarize_dir(&dir).unwrap();
    assert_eq!(s.data_quality.non_finite_cells, 1);
    assert_eq!(
        s.tension.error_vs_theory_n.unwrap().n,
        1399,
        "the NaN row is left out"
    );
    let quality = s.targets.last().unwrap();
    assert_eq!(quality.verdict, Verdict::Fail);
    assert!(quality.detail.contains("line 701"), "{}", quality.detail);
}

#[test]
fn a_fault_is_shown_prominently() {
    let dir = common::scratch("summarize-fault").join("run");
    write_run(&dir, Controller::Catenary, true);
    std::fs::write(dir.join("events.csv"), "t_s,kind,detail\n0,start,begin\n12.5,fault,tension limit 40 N exceeded\n12.5,mode,stopping\n16.5,stop,tension limit 40 N exceeded\n").unwrap();
    let s = report::summarize_dir(&dir).unwrap();
    assert!(
        matches!(&s.end, report::run_info::EndStatus::Fault { t_s, reason } if *t_s == 12.5 && reason.contains("tension limit"))
    );
    let md = std::fs::read_to_string(dir.join("summary.md")).unwrap();
    assert!(
        md.contains("**Ended: FAULT at 12.50 s: fault: tension limit 40 N exceeded**"),
        "{md}"
    );
    std::fs::write(dir.join("events.csv"), "t_s,kind,detail\nsoon,start,x\n").unwrap();
    let err = report::summarize_dir(&dir).unwrap_err().to_string();
    assert!(err.contains("events.csv:2:"), "{err}");
}

/// The target named `name` (panics when there is none).
fn target<'a>(targets: &'a [report::targets::Target], name: &str) -> &'a report::targets::Target {
    targets
        .iter()
        .find(|t| t.name.starts_with(name))
        .unwrap_or_else(|| panic!("no target `{name}` in {targets:#?}"))
}

/// Cuts a run folder written by `write_run(.., true)` as a SIGKILL would leave it: the samples
/// up to `rows`, the events without the final `stop` row, provenance with the planned
/// `duration_s` but no outcome.
fn kill_run(dir: &Path, rows: usize, duration_s: f64) {
    let text = std::fs::read_to_string(dir.join("samples.csv")).unwrap();
    let kept: Vec<&str> = text.lines().take(rows + 1).collect();
    std::fs::write(dir.join("samples.csv"), kept.join("\n") + "\n").unwrap();
    let events = std::fs::read_to_string(dir.join("events.csv")).unwrap();
    let events: Vec<&str> = events
        .lines()
        .filter(|l| !l.contains(",stop,") && !l.contains(",mode,stopping"))
        .collect();
    std::fs::write(dir.join("events.csv"), events.join("\n") + "\n").unwrap();
    let provenance = std::fs::read_to_string(dir.join("provenance.json")).unwrap();
    let provenance = provenance.replacen(
        "\"seed\"",
        &format!("\"duration_s\": {duration_s}, \"outcome\": null, \"seed\""),
        1,
    );
    std::fs::write(dir.join("provenance.json"), provenance).unwrap();
}

/// Regression (issue #8 C): a SIGKILLed run (samples stop early, no `stop` event, outcome null)
/// was summarized as "completed" and its targets passed as if the run were whole.
#[test]
fn a_killed_run_is_incomplete_and_passes_no_target() {
    let dir = common::scratch("summarize-killed").join("run");
    write_run(&dir, Controller::Catenary, true);
    kill_run(&dir, 1200, 1200.0);
    let out = common::rig(&["summarize", "--no-plots", dir.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let reason = "the run ended without a stop record (killed or still running): \
                  samples end at t = 11.99 s of 1200 s";
    assert!(
        stdout(&out).contains(&format!("INCOMPLETE: {reason}")),
        "{}",
        stdout(&out)
    );
    let s = report::read_summary(&dir.join("summary.json")).unwrap();
    assert!(!s.targets.is_empty());
    for t in &s.targets {
        assert_eq!(t.verdict, Verdict::Fail, "{t:#?}");
        assert!(t.detail.contains(reason), "{t:#?}");
    }
    let md = std::fs::read_to_string(dir.join("summary.md")).unwrap();
    assert!(
        md.contains(&format!("**Ended: INCOMPLETE: {reason}**")),
        "{md}"
    );
}

/// Regression (issue #8 C): the campaign comparison showed a killed run as completed, and the
/// campaign targets pooling it passed.
#[test]
fn a_campaign_shows_a_killed_run_as_incomplete() {
    let (dir, runs) = campaign("summarize-campaign-killed");
    kill_run(&runs[1], 1200, 20.0);
    let out = common::rig(&["summarize", "--no-plots", dir.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let text = std::fs::read_to_string(dir.join("comparison.json")).unwrap();
    let c: report::Comparison = serde_json::from_str(&text).unwrap();
    let taut = c
        .runs
        .iter()
        .find(|r| r.run.name == "heave-only-taut")
        .unwrap();
    assert!(taut.end.starts_with("INCOMPLETE"), "{}", taut.end);
    let ratio = target(&c.targets, "taut/catenary p-p tension");
    assert_eq!(ratio.verdict, Verdict::Fail, "{ratio:#?}");
    assert!(ratio.detail.contains("heave-only-taut"), "{ratio:#?}");
    let md = std::fs::read_to_string(dir.join("comparison.md")).unwrap();
    assert!(
        md.contains("INCOMPLETE: the run ended without a stop record"),
        "{md}"
    );
}

/// Regression (issue #8 F): with a settling time longer than the run, the Kalman target said
/// `n/a … no estimator or FOH logged` although the estimator is logged in nearly every row.
#[test]
fn an_empty_metric_window_fails_every_metric_target() {
    let dir = common::scratch("summarize-empty-window").join("run");
    write_run(&dir, Controller::Catenary, true);
    let out = common::rig(&[
        "summarize",
        "--no-plots",
        "--settling-s",
        "1e9",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let s = report::read_summary(&dir.join("summary.json")).unwrap();
    assert_eq!(s.window.rows, 0);
    let why = "settling window 1e9 s leaves no rows (the run's last `run` row is at t = 18.99 s)";
    for name in [
        "catenary length RMSE",
        "mean tension within",
        "Kalman RMSE < FOH RMSE",
    ] {
        let t = target(&s.targets, name);
        assert_eq!(t.verdict, Verdict::Fail, "{t:#?}");
        assert_eq!(t.detail, why, "{t:#?}");
    }
    // The data target does not depend on the window.
    assert_eq!(target(&s.targets, "no NaN").verdict, Verdict::Pass);
}

/// Regression (issue #8 F): a 4 s experiment (shorter than the 5 s settling) with the default
/// settling time: the same FAIL, naming the 5 s window.
#[test]
fn a_run_shorter_than_the_settling_time_fails_the_kalman_target() {
    let dir = common::scratch("summarize-short-run").join("run");
    write_run(&dir, Controller::Catenary, true);
    let text = std::fs::read_to_string(dir.join("samples.csv")).unwrap();
    let kept: Vec<&str> = text.lines().take(450).collect();
    std::fs::write(dir.join("samples.csv"), kept.join("\n") + "\n").unwrap();
    let s = report::summarize_dir(&dir).unwrap();
    let t = target(&s.targets, "Kalman RMSE < FOH RMSE");
    assert_eq!(t.verdict, Verdict::Fail, "{t:#?}");
    assert!(
        t.detail.starts_with(
            "settling window 5 s leaves no rows (the run's last `run` row is at t = 4.48 s)"
        ),
        "{t:#?}"
    );
}

/// Regression (issue #8 G): one NaN in one `length_m` cell (a required column) was reported as
/// "2 bad cells" (counted as non-finite and again as empty).
#[test]
fn one_nan_in_a_required_column_is_one_bad_cell() {
    let dir = common::scratch("summarize-nan-required").join("run");
    std::fs::create_dir_all(&dir).unwrap();
    let text = samples_csv(Controller::Catenary);
    let column = COLUMNS.split(',').position(|c| c == "length_m").unwrap();
    let lines: Vec<String> = text
        .lines()
        .enumerate()
        .map(|(i, line)| {
            if i != 700 {
                return line.to_string();
            }
            let mut cells: Vec<&str> = line.split(',').collect();
            cells[column] = "NaN";
            cells.join(",")
        })
        .collect();
    std::fs::write(dir.join("samples.csv"), lines.join("\n") + "\n").unwrap();
    let s = report::summarize_dir(&dir).unwrap();
    assert_eq!(s.data_quality.non_finite_cells, 1);
    assert_eq!(s.data_quality.empty_required_cells, 0);
    let t = target(&s.targets, "no NaN");
    assert_eq!(t.verdict, Verdict::Fail);
    assert_eq!(t.value, Some(1.0));
    assert!(
        t.detail.starts_with(
            "1 bad cell: 1 non-finite, 0 empty required (first: line 701: `length_m` is `NaN`)"
        ),
        "{t:#?}"
    );
}

/// Regression (issue #8 H): `rm -rf CAMPAIGN/heave-only-taut; rig summarize CAMPAIGN` reported
/// "0 campaign targets failed": the taut/catenary targets vanished with the run.
#[test]
fn a_missing_campaign_run_fails_naming_it() {
    let (dir, runs) = campaign("summarize-campaign-missing");
    let first = common::rig(&["summarize", "--no-plots", dir.to_str().unwrap()]);
    assert_eq!(first.status.code(), Some(0), "{}", stderr(&first));
    assert!(
        stdout(&first).contains("0 campaign targets failed"),
        "{}",
        stdout(&first)
    );
    std::fs::remove_dir_all(&runs[1]).unwrap();
    let out = common::rig(&["summarize", "--no-plots", dir.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(
        stdout(&out).contains("1 campaign targets failed"),
        "{}",
        stdout(&out)
    );
    let text = std::fs::read_to_string(dir.join("comparison.json")).unwrap();
    let c: report::Comparison = serde_json::from_str(&text).unwrap();
    let missing = target(&c.targets, "run `heave-only-taut`");
    assert_eq!(missing.verdict, Verdict::Fail);
    assert_eq!(missing.detail, "heave-only-taut: run folder missing");
    // Summarized again, the run is still missing (the comparison remembers it).
    let again = common::rig(&["summarize", "--no-plots", dir.to_str().unwrap()]);
    assert!(
        stdout(&again).contains("1 campaign targets failed"),
        "{}",
        stdout(&again)
    );
    // A folder without samples.csv is named as such.
    std::fs::create_dir_all(&runs[1]).unwrap();
    report::compare_campaign(&dir, &runs[..1]).unwrap();
    let text = std::fs::read_to_string(dir.join("comparison.json")).unwrap();
    assert!(
        text.contains("heave-only-taut: samples.csv missing"),
        "{text}"
    );
}

/// `rig run CAMPAIGN` records its planned runs in `campaign.json`, so a run folder removed later
/// is named as missing (issue #8 H, end to end on the simulated plant).
#[test]
fn a_campaign_records_its_runs_and_a_removed_one_is_missing() {
    let dir = common::scratch("summarize-campaign-manifest");
    let root = common::repo_root();
    for (name, controller) in [("cat", "catenary"), ("taut", "taut")] {
        let text = format!(
            "name = \"{name}\"\nprofile = \"{}\"\nrig = \"{}\"\ncontroller = \"{controller}\"\n\
             feedback = \"mocap\"\nseed = 3\n",
            root.join("profiles/waves/heave-only.csv").display(),
            root.join("profiles/rig.toml").display()
        );
        std::fs::write(dir.join(format!("{name}.toml")), text).unwrap();
    }
    let file = dir.join("c.toml");
    std::fs::write(
        &file,
        "[campaign]\nname = \"pair\"\nexperiments = [\"cat.toml\", \"taut.toml\"]\nduration_s = 2.0\n",
    )
    .unwrap();
    let out = dir.join("results");
    let run = common::rig(&[
        "run",
        file.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(run.status.code(), Some(0), "{}", stderr(&run));
    let campaign_dir = std::fs::read_dir(&out)
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(campaign_dir.join("campaign.json")).unwrap())
            .unwrap();
    assert_eq!(manifest["campaign"], "pair");
    assert_eq!(manifest["runs"], serde_json::json!(["cat", "taut"]));
    std::fs::remove_dir_all(campaign_dir.join("taut")).unwrap();
    std::fs::remove_file(campaign_dir.join("comparison.json")).unwrap();
    let out = common::rig(&["summarize", "--no-plots", campaign_dir.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let text = std::fs::read_to_string(campaign_dir.join("comparison.json")).unwrap();
    assert!(text.contains("taut: run folder missing"), "{text}");
}
