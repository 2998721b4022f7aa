//! The metrics of one run ([`Summary`]) computed from its [`Samples`].
//!
//! The metric window is the rows with `mode == run` and `t_s ≥ settling_s` (default
//! [`DEFAULT_SETTLING_S`]): the first seconds, while the reel pays out from its initial length to
//! the reference, and the controlled stop are left out. Loop timing and the dGPS gate counts use
//! every row. Errors are "measured − reference": length error e = `length_m − model_length_m` (m),
//! tension error `tension_n − theory_tension_n` (N), arrival-angle error
//! `arrival_angle_deg − theory_arrival_angle_deg` (degrees, as in the file), estimator error
//! `est_dz_m − true_dz_m` (m). Each statistic uses the window rows where all its inputs hold a value.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::run_info::{EndStatus, RunInfo};
use super::samples::{FirstSample, Gate, Mode, Samples};
use super::stats::{ErrorStats, Moments, Stats, percentile_sorted};
use super::targets::{Target, run_targets};

/// The default settling time (s): long enough for the reel to pay out from its start length to the
/// catenary reference (a few seconds on the simulated plant), short against a 240 s run.
pub const DEFAULT_SETTLING_S: f64 = 5.0;

/// The tick period assumed when a file has fewer than two rows (s): the 100 Hz loop.
pub const DEFAULT_PERIOD_S: f64 = 0.01;

/// Everything `summary.json` holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// The run: name, profile, controller, feedback.
    pub run: RunInfo,
    /// How the run ended.
    pub end: EndStatus,
    /// The metric window.
    pub window: Window,
    /// Tether length errors (m).
    pub length: LengthMetrics,
    /// Tension (N).
    pub tension: TensionMetrics,
    /// Arrival-angle errors (degrees).
    pub arrival_angle: AngleMetrics,
    /// Relative-altitude estimator errors (m).
    pub estimator: EstimatorMetrics,
    /// Fraction of the window rows with `low_pass_active == 1` (rows where it is logged).
    pub low_pass_active_fraction: Option<f64>,
    /// dGPS gate decisions over the whole run.
    pub dgps_gate: GateCounts,
    /// Loop timing over the whole run.
    pub timing: Timing,
    /// Contract violations found in `samples.csv`.
    pub data_quality: DataQuality,
    /// `events.csv` rows per kind.
    pub events: BTreeMap<String, usize>,
    /// The targets, pass/fail.
    pub targets: Vec<Target>,
    /// The plots written, relative to the run folder (e.g. `plots/length.svg`).
    #[serde(default)]
    pub plots: Vec<String>,
}

/// The rows the metrics use.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Window {
    /// Settling time left out at the start (s).
    pub settling_s: f64,
    /// Rows in the window.
    pub rows: usize,
    /// First and last `t_s` in the window (s); `None` when empty.
    pub t_first_s: Option<f64>,
    /// Last `t_s` in the window (s).
    pub t_last_s: Option<f64>,
    /// Rows × tick period (s): the "test time" of the paper's tables.
    pub duration_s: f64,
    /// `t_s` of the run's last row with mode `run` (s), whatever the settling time; `None` when
    /// no row has mode `run`.
    #[serde(default)]
    pub t_last_run_s: Option<f64>,
}

/// Tether length against the model and against the command.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LengthMetrics {
    /// `length_m − model_length_m` (Table 3, Fig. 10b).
    pub vs_model_m: Option<ErrorStats>,
    /// `cmd_length_m − length_m` (the controller's tracking error; catenary only).
    pub cmd_minus_measured_m: Option<ErrorStats>,
    /// `length_m` itself.
    pub measured_m: Option<Stats>,
}

/// Tension at the UAV.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TensionMetrics {
    /// `tension_n` (load / sin β).
    pub measured_n: Option<Stats>,
    /// `theory_tension_n` (elastic catenary for the measured length and the true Δ; on hw runs the MoCap-measured Δ).
    pub theory_n: Option<Stats>,
    /// `tension_n − theory_tension_n`.
    pub error_vs_theory_n: Option<ErrorStats>,
    /// `true_tension_top_n` (the plant's tension at the UAV).
    pub true_top_n: Option<Stats>,
}

/// Arrival angle β and its errors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AngleMetrics {
    /// `arrival_angle_deg` itself (the potentiometer).
    pub measured_deg: Option<Stats>,
    /// `arrival_angle_deg − theory_arrival_angle_deg` (Fig. 11b).
    pub error_vs_theory_deg: Option<ErrorStats>,
    /// `arrival_angle_deg − geometric_angle_deg`.
    pub error_vs_geometric_deg: Option<ErrorStats>,
}

/// The Kalman estimate and the first-order hold against the true Δz.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EstimatorMetrics {
    /// `est_dz_m − true_dz_m` (Table 2, Δẑ).
    pub kalman_m: Option<ErrorStats>,
    /// `foh_dz_m − true_dz_m` (Table 2, FOH).
    pub foh_m: Option<ErrorStats>,
    /// Kalman RMSE / FOH RMSE (< 1: the filter wins).
    pub kalman_over_foh_rmse: Option<f64>,
    /// Rows of the whole run (window or not) holding `est_dz_m`, `foh_dz_m` and `true_dz_m`.
    #[serde(default)]
    pub rows_logged: usize,
}

/// dGPS gate decisions.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GateCounts {
    /// Accepted samples.
    pub accepted: usize,
    /// Dropped: stale.
    pub stale: usize,
    /// Dropped: duplicate.
    pub duplicate: usize,
    /// Dropped: jump.
    pub jump: usize,
}

/// Loop timing.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Timing {
    /// Rows (ticks) in the file.
    pub ticks: usize,
    /// The tick period: the median step of `t_s` (s).
    pub period_s: f64,
    /// Simulated (or lab) time covered: ticks × period (s).
    pub run_time_s: f64,
    /// Median tick lateness (s), nearest rank.
    pub lateness_p50_s: Option<f64>,
    /// 99th percentile tick lateness (s), nearest rank.
    pub lateness_p99_s: Option<f64>,
    /// Largest tick lateness (s).
    pub lateness_max_s: Option<f64>,
    /// Ticks later than one period.
    pub deadline_misses: usize,
    /// Wall-clock time of the run (s), from provenance.
    pub wall_time_s: Option<f64>,
    /// run_time_s / wall_time_s.
    pub real_time_factor: Option<f64>,
    /// The real-time runner's own record (provenance `timing`: lateness histogram, datagram →
    /// command latency, `[realtime]` outcome, phase lock); None for lock-step runs.
    #[serde(default)]
    pub recorded: Option<super::timing::RecordedTiming>,
}

/// Violations of the samples.csv contract.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DataQuality {
    /// Rows.
    pub rows: usize,
    /// NaN or infinite cells.
    pub non_finite_cells: usize,
    /// Empty cells in required columns (a non-finite cell counts only as non-finite).
    pub empty_required_cells: usize,
    /// Hardware runs: stream columns whose first value came after row 0 (those leading empty
    /// cells are not counted; one later than `samples::LATE_FIRST_SAMPLE_S` fails the target).
    #[serde(default)]
    pub first_samples: Vec<FirstSample>,
    /// Whether the run recorded ground truth (false on the hw backend: the plant-truth columns
    /// are then not required, and theory uses the MoCap-measured relative position).
    #[serde(default = "yes")]
    pub ground_truth: bool,
    /// Contract columns missing from the header.
    pub missing_columns: Vec<String>,
    /// The first problem found.
    pub first_problem: Option<String>,
}

fn yes() -> bool {
    true
}

impl Summary {
    /// Computes the summary of `samples` for the run `info` that ended as `end`.
    pub fn compute(
        samples: &Samples,
        mut info: RunInfo,
        end: EndStatus,
        settling_s: f64,
    ) -> Summary {
        let window: Vec<usize> = (0..samples.len())
            .filter(|&i| samples.mode[i] == Mode::Run && samples.t_s[i] >= settling_s)
            .collect();
        if info.controller.is_empty() {
            info.controller = infer_controller(samples, &window).to_string();
        }
        let timing = timing(samples, info.wall_time_s);
        let w = Rows {
            samples,
            window: &window,
        };
        let mut summary = Summary {
            window: Window {
                settling_s,
                rows: window.len(),
                t_first_s: window.first().map(|&i| samples.t_s[i]),
                t_last_s: window.last().map(|&i| samples.t_s[i]),
                duration_s: window.len() as f64 * timing.period_s,
                t_last_run_s: (0..samples.len())
                    .rev()
                    .find(|&i| samples.mode[i] == Mode::Run)
                    .map(|i| samples.t_s[i]),
            },
            length: LengthMetrics {
                vs_model_m: w.error("length_m", "model_length_m"),
                cmd_minus_measured_m: w.error("cmd_length_m", "length_m"),
                measured_m: w.level("length_m"),
            },
            tension: TensionMetrics {
                measured_n: w.level("tension_n"),
                theory_n: w.level("theory_tension_n"),
                error_vs_theory_n: w.error("tension_n", "theory_tension_n"),
                true_top_n: w.level("true_tension_top_n"),
            },
            arrival_angle: AngleMetrics {
                measured_deg: w.level("arrival_angle_deg"),
                error_vs_theory_deg: w.error("arrival_angle_deg", "theory_arrival_angle_deg"),
                error_vs_geometric_deg: w.error("arrival_angle_deg", "geometric_angle_deg"),
            },
            estimator: estimator(&w, samples),
            low_pass_active_fraction: w.level("low_pass_active").map(|s| s.mean),
            dgps_gate: gate_counts(samples),
            timing,
            data_quality: DataQuality {
                rows: samples.len(),
                non_finite_cells: samples.non_finite_cells,
                empty_required_cells: samples.empty_required_cells,
                first_samples: samples.first_samples.clone(),
                ground_truth: samples.ground_truth,
                missing_columns: samples.missing_columns.clone(),
                first_problem: samples.first_problem.clone(),
            },
            events: BTreeMap::new(),
            targets: Vec::new(),
            plots: Vec::new(),
            run: info,
            end,
        };
        summary.targets = run_targets(&summary);
        summary
    }
}

/// The window rows of one file.
struct Rows<'a> {
    samples: &'a Samples,
    window: &'a [usize],
}

impl Rows<'_> {
    fn level(&self, column: &str) -> Option<Stats> {
        let values = self.samples.col(column);
        let mut acc = Moments::default();
        self.window
            .iter()
            .filter_map(|&i| values[i])
            .for_each(|v| acc.push(v));
        acc.stats()
    }

    fn error(&self, measured: &str, reference: &str) -> Option<ErrorStats> {
        let (a, b) = (self.samples.col(measured), self.samples.col(reference));
        let mut acc = Moments::default();
        for &i in self.window {
            if let (Some(x), Some(y)) = (a[i], b[i]) {
                acc.push(x - y);
            }
        }
        acc.errors()
    }
}

fn estimator(w: &Rows, samples: &Samples) -> EstimatorMetrics {
    let kalman_m = w.error("est_dz_m", "true_dz_m");
    let foh_m = w.error("foh_dz_m", "true_dz_m");
    let ratio = match (&kalman_m, &foh_m) {
        (Some(k), Some(f)) if f.rmse > 0.0 => Some(k.rmse / f.rmse),
        _ => None,
    };
    let (est, foh, truth) = (
        samples.col("est_dz_m"),
        samples.col("foh_dz_m"),
        samples.col("true_dz_m"),
    );
    let rows_logged = (0..samples.len())
        .filter(|&i| est[i].is_some() && foh[i].is_some() && truth[i].is_some())
        .count();
    EstimatorMetrics {
        kalman_m,
        foh_m,
        kalman_over_foh_rmse: ratio,
        rows_logged,
    }
}

fn infer_controller(samples: &Samples, window: &[usize]) -> &'static str {
    let kp = samples.col("kp");
    let logged = if window.is_empty() {
        kp.iter().any(Option::is_some)
    } else {
        window.iter().any(|&i| kp[i].is_some())
    };
    if logged { "catenary" } else { "taut" }
}

fn gate_counts(samples: &Samples) -> GateCounts {
    let mut counts = GateCounts::default();
    for gate in samples.dgps_gate.iter().flatten() {
        match gate {
            Gate::Accepted => counts.accepted += 1,
            Gate::Stale => counts.stale += 1,
            Gate::Duplicate => counts.duplicate += 1,
            Gate::Jump => counts.jump += 1,
        }
    }
    counts
}

/// The median of the positive steps of `t_s`, or [`DEFAULT_PERIOD_S`].
pub fn tick_period_s(t_s: &[f64]) -> f64 {
    let mut steps: Vec<f64> = t_s
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| *d > 0.0)
        .collect();
    steps.sort_by(f64::total_cmp);
    percentile_sorted(&steps, 0.5).unwrap_or(DEFAULT_PERIOD_S)
}

fn timing(samples: &Samples, wall_time_s: Option<f64>) -> Timing {
    let period_s = tick_period_s(&samples.t_s);
    let mut lateness: Vec<f64> = samples
        .col("tick_lateness_s")
        .iter()
        .flatten()
        .copied()
        .collect();
    lateness.sort_by(f64::total_cmp);
    let run_time_s = samples.len() as f64 * period_s;
    Timing {
        ticks: samples.len(),
        period_s,
        run_time_s,
        lateness_p50_s: percentile_sorted(&lateness, 0.5),
        lateness_p99_s: percentile_sorted(&lateness, 0.99),
        lateness_max_s: lateness.last().copied(),
        deadline_misses: lateness.iter().filter(|l| **l > period_s).count(),
        wall_time_s,
        real_time_factor: wall_time_s.map(|w| run_time_s / w),
        recorded: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn approx(a: f64, b: f64) {
        assert!((a - b).abs() < 1e-9, "{a} vs {b}");
    }

    /// 20 rows at 1 Hz; rows 0..5 are settling, rows 18..20 are stopping.
    fn synthetic() -> Samples {
        let n = 20;
        let t: Vec<Option<f64>> = (0..n).map(|i| Some(i as f64)).collect();
        let mode = (0..n)
            .map(|i| if i >= 18 { Mode::Stopping } else { Mode::Run })
            .collect();
        let alt = |a: f64, b: f64| -> Vec<Option<f64>> {
            (0..n)
                .map(|i| {
                    Some(if !(5..18).contains(&i) {
                        100.0
                    } else if i % 2 == 0 {
                        a
                    } else {
                        b
                    })
                })
                .collect()
        };
        Samples::from_columns(
            mode,
            &[
                ("t_s", t),
                ("length_m", alt(5.03, 4.99)),
                ("model_length_m", alt(5.0, 5.0)),
                ("tension_n", alt(2.5, 2.3)),
                ("theory_tension_n", alt(2.4, 2.4)),
                ("kp", alt(1.0, 1.0)),
                (
                    "tick_lateness_s",
                    (0..n)
                        .map(|i| Some(if i == 3 { 2.0 } else { 0.0 }))
                        .collect(),
                ),
            ],
        )
    }

    #[test]
    fn window_metrics_by_hand() {
        let s = Summary::compute(&synthetic(), RunInfo::default(), EndStatus::Completed, 5.0);
        // Window rows 5..18: 13 rows, 6 even (e = +0.03) and 7 odd (e = −0.01).
        assert_eq!(s.window.rows, 13);
        let e = s.length.vs_model_m.unwrap();
        approx(e.mean, (6.0 * 0.03 - 7.0 * 0.01) / 13.0);
        approx(e.mean_abs, (6.0 * 0.03 + 7.0 * 0.01) / 13.0);
        approx(e.rmse, ((6.0 * 0.0009 + 7.0 * 0.0001) / 13.0f64).sqrt());
        approx(e.max_abs, 0.03);
        let t = s.tension.measured_n.unwrap();
        approx(t.peak_to_peak(), 0.2);
        approx(
            s.tension.error_vs_theory_n.unwrap().mean,
            (6.0 * 0.1 - 7.0 * 0.1) / 13.0,
        );
        assert_eq!(s.run.controller, "catenary");
        assert_eq!(s.timing.ticks, 20);
        approx(s.timing.period_s, 1.0);
        assert_eq!(s.timing.deadline_misses, 1);
        assert_eq!(s.timing.lateness_max_s, Some(2.0));
        assert!(s.estimator.kalman_m.is_none());
    }

    #[test]
    fn a_file_without_rows_fails_the_data_target() {
        let s =
            Samples::from_reader("t_s,mode\n".as_bytes(), std::path::Path::new("s.csv")).unwrap();
        let summary = Summary::compute(&s, RunInfo::default(), EndStatus::Unknown, 5.0);
        let quality = summary.targets.last().unwrap();
        assert_eq!(quality.verdict, super::super::targets::Verdict::Fail);
        assert_eq!(summary.timing.ticks, 0);
    }

    #[test]
    fn empty_window_gives_no_metrics() {
        let s = Summary::compute(&synthetic(), RunInfo::default(), EndStatus::Unknown, 1000.0);
        assert_eq!(s.window.rows, 0);
        assert!(s.length.vs_model_m.is_none() && s.tension.measured_n.is_none());
    }
}
