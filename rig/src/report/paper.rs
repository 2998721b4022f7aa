//! The paper's own numbers (Talke, Birchmore & Bewley 2022, sec. 4.1 and 4.2, Tables 2 and 3, the
//! abstract) and [`paper_comparison`], which sets a campaign beside them.
//!
//! Table 2's rows are labelled "Δż" in the text we have, but they are in metres and compare the
//! estimated relative altitude Δẑ with MoCap truth (sec. 4.2.1): they are Δz errors. Our profile
//! names map to the paper's columns by [`paper_profile`].

use std::fmt::Write as _;

use super::campaign::{Comparison, TautCatenaryRow};
use super::markdown::table;
use super::stats::Stats;
use super::targets::is_still_profile;

/// Sec. 4.1.1: catenary control with MoCap feedback, tether length − model, mean |e| (m).
pub const LENGTH_MEAN_ABS_M: f64 = 0.022;
/// Sec. 4.1.1: the same, RMSE (m).
pub const LENGTH_RMSE_M: f64 = 0.028;
/// Sec. 4.1.1: taut − catenary tether length, mean difference (m). The paper gives the magnitude,
/// 0.52 m, with the catenary tether the longer one ("a tether length buffer for taut control"),
/// so taut − catenary is negative.
pub const TAUT_MINUS_CATENARY_LENGTH_M: f64 = -0.52;
/// Sec. 4.1.2: catenary arrival angle − theory, mean (deg).
pub const ARRIVAL_ANGLE_ERROR_MEAN_DEG: f64 = 2.1;
/// Sec. 4.1.2: taut − catenary arrival angle, mean (deg). The paper gives the magnitude, 12.6°,
/// with the catenary angle the larger (the sagging tether arrives steeper; the taut one is near
/// the geometric angle), so taut − catenary is negative.
pub const TAUT_MINUS_CATENARY_ANGLE_DEG: f64 = -12.6;
/// Sec. 4.1.4: catenary tension mean (N).
pub const CATENARY_TENSION_MEAN_N: f64 = 2.38;
/// Sec. 4.1.4: catenary tension standard deviation (N).
pub const CATENARY_TENSION_SD_N: f64 = 0.27;
/// Sec. 4.1.4: catenary tension peak-to-peak (N).
pub const CATENARY_TENSION_PP_N: f64 = 2.21;
/// Sec. 4.1.4: catenary tension − theory, mean (N).
pub const TENSION_ERROR_MEAN_N: f64 = 0.08;
/// Sec. 4.1.4: catenary tension − theory, standard deviation (N).
pub const TENSION_ERROR_SD_N: f64 = 0.20;
/// Sec. 4.1.4: taut tension mean (N).
pub const TAUT_TENSION_MEAN_N: f64 = 27.52;
/// Sec. 4.1.4: taut tension standard deviation (N).
pub const TAUT_TENSION_SD_N: f64 = 7.30;
/// Sec. 4.1.4: taut tension peak-to-peak (N).
pub const TAUT_TENSION_PP_N: f64 = 55.70;
/// Abstract and sec. 5: "12 times more tether tension" (27.52 / 2.38 = 11.6).
pub const TAUT_OVER_CATENARY_MEAN_CLAIM: f64 = 12.0;

/// The paper's wave profiles (the columns of Tables 2 and 3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum PaperProfile {
    /// JONSWAP heave only.
    HeaveOnly,
    /// Heave-pitch-roll #1.
    Hpr1,
    /// Heave-pitch-roll #2.
    Hpr2,
    /// Heave-pitch-roll #3 (not used to tune the filter).
    Hpr3,
    /// Stationary / minimal motion.
    MinimalMotion,
}

impl PaperProfile {
    /// The paper's column heading.
    pub fn label(self) -> &'static str {
        match self {
            PaperProfile::HeaveOnly => "Heave-only",
            PaperProfile::Hpr1 => "HPR #1",
            PaperProfile::Hpr2 => "HPR #2",
            PaperProfile::Hpr3 => "HPR #3",
            PaperProfile::MinimalMotion => "Minimal motion",
        }
    }
}

/// Maps a profile name to the paper's: `heave…` → heave-only, `hpr…N` → HPR #N, still /
/// stationary / minimal → minimal motion.
pub fn paper_profile(name: &str) -> Option<PaperProfile> {
    let n = name.to_ascii_lowercase();
    if is_still_profile(&n) {
        return Some(PaperProfile::MinimalMotion);
    }
    if n.contains("hpr") || n.contains("pitch") {
        return match n.chars().rev().find(char::is_ascii_digit) {
            Some('1') => Some(PaperProfile::Hpr1),
            Some('2') => Some(PaperProfile::Hpr2),
            Some('3') => Some(PaperProfile::Hpr3),
            _ => None,
        };
    }
    n.contains("heave").then_some(PaperProfile::HeaveOnly)
}

/// One column of Table 2 (estimation filter error, m; test time s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Table2Row {
    /// The profile.
    pub profile: PaperProfile,
    /// Test time (s).
    pub test_time_s: f64,
    /// Kalman mean |e| (m).
    pub kalman_mean_abs_m: f64,
    /// Kalman RMSE (m).
    pub kalman_rmse_m: f64,
    /// FOH mean |e| (m).
    pub foh_mean_abs_m: f64,
    /// FOH RMSE (m).
    pub foh_rmse_m: f64,
}

/// Table 2: estimation filter error.
pub const TABLE_2: [Table2Row; 4] = [
    Table2Row {
        profile: PaperProfile::HeaveOnly,
        test_time_s: 883.5,
        kalman_mean_abs_m: 0.00256,
        kalman_rmse_m: 0.00418,
        foh_mean_abs_m: 0.00488,
        foh_rmse_m: 0.00783,
    },
    Table2Row {
        profile: PaperProfile::Hpr1,
        test_time_s: 1027.8,
        kalman_mean_abs_m: 0.00135,
        kalman_rmse_m: 0.00239,
        foh_mean_abs_m: 0.00280,
        foh_rmse_m: 0.00439,
    },
    Table2Row {
        profile: PaperProfile::Hpr2,
        test_time_s: 1032.8,
        kalman_mean_abs_m: 0.00144,
        kalman_rmse_m: 0.00228,
        foh_mean_abs_m: 0.00291,
        foh_rmse_m: 0.00443,
    },
    Table2Row {
        profile: PaperProfile::MinimalMotion,
        test_time_s: 837.4,
        kalman_mean_abs_m: 0.00111,
        kalman_rmse_m: 0.00298,
        foh_mean_abs_m: 0.0007,
        foh_rmse_m: 0.0018,
    },
];

/// One column of Table 3 (tether length error with Kalman feedback, m; test time s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Table3Row {
    /// The profile; `None` for the total.
    pub profile: Option<PaperProfile>,
    /// Test time (s).
    pub test_time_s: f64,
    /// Mean |e| (m).
    pub mean_abs_m: f64,
    /// RMSE (m).
    pub rmse_m: f64,
}

/// Table 3: tether length error, catenary control with the Kalman filter on de-rated MoCap.
pub const TABLE_3: [Table3Row; 5] = [
    Table3Row {
        profile: Some(PaperProfile::HeaveOnly),
        test_time_s: 514.76,
        mean_abs_m: 0.022,
        rmse_m: 0.027,
    },
    Table3Row {
        profile: Some(PaperProfile::Hpr1),
        test_time_s: 648.04,
        mean_abs_m: 0.019,
        rmse_m: 0.024,
    },
    Table3Row {
        profile: Some(PaperProfile::Hpr2),
        test_time_s: 657.11,
        mean_abs_m: 0.023,
        rmse_m: 0.028,
    },
    Table3Row {
        profile: Some(PaperProfile::Hpr3),
        test_time_s: 645.52,
        mean_abs_m: 0.024,
        rmse_m: 0.029,
    },
    Table3Row {
        profile: None,
        test_time_s: 2465.43,
        mean_abs_m: 0.022,
        rmse_m: 0.027,
    },
];

/// `ours` beside `paper`: the ratio ours/paper and the difference.
fn beside(what: &str, unit: &str, ours: Option<f64>, paper: f64, digits: usize) -> Vec<String> {
    let (o, ratio, diff) = match ours {
        Some(o) => (
            format!("{o:.digits$}"),
            if paper != 0.0 {
                format!("{:.2}", o / paper)
            } else {
                "—".into()
            },
            format!("{:+.digits$}", o - paper),
        ),
        None => ("—".into(), "—".into(), "—".into()),
    };
    vec![
        what.into(),
        unit.into(),
        o,
        format!("{paper:.digits$}"),
        ratio,
        diff,
    ]
}

const HEADER: [&str; 6] = [
    "quantity",
    "unit",
    "ours",
    "paper",
    "ours/paper",
    "ours − paper",
];

/// The catenary-feedback rows of the taut/catenary comparison on wave profiles: MoCap feedback
/// when there is any (the paper's sec. 4.1), else all.
fn wave_tension_rows(c: &Comparison) -> Vec<&TautCatenaryRow> {
    let wave: Vec<&TautCatenaryRow> = c
        .taut_vs_catenary
        .iter()
        .filter(|r| !is_still_profile(&r.profile))
        .collect();
    let mocap: Vec<&TautCatenaryRow> = wave
        .iter()
        .copied()
        .filter(|r| r.catenary_feedback == "mocap")
        .collect();
    if mocap.is_empty() { wave } else { mocap }
}

/// A markdown page: our campaign beside the paper's numbers, row by row, with ratio and difference.
pub fn paper_comparison(c: &Comparison) -> String {
    let mut out = format!("# `{}` beside the paper\n\n", c.campaign);
    out += "Paper: Talke, Birchmore & Bewley (J. Field Robotics 2022), UAV-surrogate results (sec. 4.1, 4.2).\n";
    out += "Ours: the campaign's pooled metric windows (see `comparison.md`).\n\n";
    out += &tension_section(c);
    out += &angle_section(c);
    out += &length_section(c);
    out += &estimator_section(c);
    out
}

fn tension_section(c: &Comparison) -> String {
    let rows = wave_tension_rows(c);
    let pool = |f: fn(&TautCatenaryRow) -> &Stats| Stats::pool(rows.iter().map(|r| f(r)));
    let cat = pool(|r| &r.catenary.tension_n);
    let taut = pool(|r| &r.taut.tension_n);
    let weighted_pp = |f: fn(&TautCatenaryRow) -> (usize, f64)| {
        let (n, sum) = rows
            .iter()
            .map(|r| f(r))
            .fold((0usize, 0.0), |(n, s), (k, pp)| (n + k, s + k as f64 * pp));
        (n > 0).then(|| sum / n as f64)
    };
    let cat_pp = weighted_pp(|r| (r.catenary.runs, r.catenary.peak_to_peak_n));
    let taut_pp = weighted_pp(|r| (r.taut.runs, r.taut.peak_to_peak_n));
    let err = super::stats::ErrorStats::pool(
        rows.iter()
            .filter_map(|r| r.catenary.error_vs_theory_n.as_ref()),
    );
    let ratio =
        |a: Option<f64>, b: Option<f64>| a.zip(b).filter(|(_, b)| *b > 0.0).map(|(a, b)| a / b);
    let table_rows = vec![
        beside(
            "catenary tension mean",
            "N",
            cat.map(|s| s.mean),
            CATENARY_TENSION_MEAN_N,
            2,
        ),
        beside(
            "catenary tension sd",
            "N",
            cat.map(|s| s.sd),
            CATENARY_TENSION_SD_N,
            2,
        ),
        beside(
            "catenary tension p-p",
            "N",
            cat_pp,
            CATENARY_TENSION_PP_N,
            2,
        ),
        beside(
            "catenary tension − theory, mean",
            "N",
            err.map(|e| e.mean),
            TENSION_ERROR_MEAN_N,
            2,
        ),
        beside(
            "catenary tension − theory, sd",
            "N",
            err.map(|e| e.sd),
            TENSION_ERROR_SD_N,
            2,
        ),
        beside(
            "taut tension mean",
            "N",
            taut.map(|s| s.mean),
            TAUT_TENSION_MEAN_N,
            2,
        ),
        beside(
            "taut tension sd",
            "N",
            taut.map(|s| s.sd),
            TAUT_TENSION_SD_N,
            2,
        ),
        beside("taut tension p-p", "N", taut_pp, TAUT_TENSION_PP_N, 2),
        beside(
            "taut/catenary mean (\"12 times\")",
            "×",
            ratio(taut.map(|s| s.mean), cat.map(|s| s.mean)),
            CATENARY_TENSION_MEAN_N.recip() * TAUT_TENSION_MEAN_N,
            2,
        ),
        beside(
            "taut/catenary p-p",
            "×",
            ratio(taut_pp, cat_pp),
            TAUT_TENSION_PP_N / CATENARY_TENSION_PP_N,
            2,
        ),
    ];
    let profiles: Vec<String> = rows
        .iter()
        .map(|r| format!("{} ({})", r.profile, r.catenary_feedback))
        .collect();
    let mut out = String::from("## Tether tension (sec. 4.1.4)\n\n");
    let _ = writeln!(
        out,
        "Ours pooled over the wave profiles {}.\n",
        if profiles.is_empty() {
            "— none in this campaign".into()
        } else {
            profiles.join(", ")
        }
    );
    out += &table(&HEADER, &table_rows);
    out + "\n"
}

fn angle_section(c: &Comparison) -> String {
    let rows = wave_tension_rows(c);
    let catenary: Vec<_> = c
        .runs
        .iter()
        .filter(|r| r.run.controller == "catenary" && !is_still_profile(&r.run.profile))
        .collect();
    let mocap: Vec<_> = catenary
        .iter()
        .copied()
        .filter(|r| r.run.feedback == "mocap")
        .collect();
    let chosen = if mocap.is_empty() { catenary } else { mocap };
    let err = super::stats::ErrorStats::pool(
        chosen
            .iter()
            .filter_map(|r| r.arrival_angle_error_deg.as_ref()),
    );
    let mean_of = |f: fn(&TautCatenaryRow) -> Option<f64>| {
        let values: Vec<f64> = rows.iter().filter_map(|r| f(r)).collect();
        (!values.is_empty()).then(|| values.iter().sum::<f64>() / values.len() as f64)
    };
    let table_rows = vec![
        beside(
            "catenary arrival angle − theory, mean",
            "deg",
            err.map(|e| e.mean),
            ARRIVAL_ANGLE_ERROR_MEAN_DEG,
            2,
        ),
        beside(
            "taut − catenary arrival angle, mean",
            "deg",
            mean_of(|r| r.angle_taut_minus_catenary_deg),
            TAUT_MINUS_CATENARY_ANGLE_DEG,
            2,
        ),
        beside(
            "taut − catenary tether length, mean",
            "m",
            mean_of(|r| r.length_taut_minus_catenary_m),
            TAUT_MINUS_CATENARY_LENGTH_M,
            3,
        ),
    ];
    let mut out =
        String::from("## Arrival angle and taut/catenary offsets (sec. 4.1.1, 4.1.2)\n\n");
    out += "Ours: catenary runs on wave profiles; the taut − catenary offsets are differences of the runs' means, averaged over the profiles above.\n\n";
    out += &table(&HEADER, &table_rows);
    out + "\n"
}

fn length_section(c: &Comparison) -> String {
    let mut out = String::from("## Tether length error (sec. 4.1.1 and Table 3)\n\n");
    let mocap_total = c
        .length_error
        .iter()
        .find(|r| r.feedback == "mocap" && r.profile == "Total");
    let rows = vec![
        beside(
            "MoCap feedback, mean |e|",
            "m",
            mocap_total.map(|r| r.error_m.mean_abs),
            LENGTH_MEAN_ABS_M,
            4,
        ),
        beside(
            "MoCap feedback, RMSE",
            "m",
            mocap_total.map(|r| r.error_m.rmse),
            LENGTH_RMSE_M,
            4,
        ),
    ];
    out += &table(&HEADER, &rows);
    let kf: Vec<_> = c
        .length_error
        .iter()
        .filter(|r| r.feedback.ends_with("-kf"))
        .collect();
    let feedback = kf
        .first()
        .map_or("mocap-derated-kf".to_string(), |r| r.feedback.clone());
    let _ = writeln!(out, "\nTable 3 (Kalman feedback; ours: `{feedback}`):\n");
    let mut rows = Vec::new();
    for paper in TABLE_3 {
        let ours = kf.iter().find(|r| {
            r.feedback == feedback
                && match paper.profile {
                    Some(p) => paper_profile(&r.profile) == Some(p),
                    None => r.profile == "Total",
                }
        });
        let label = paper.profile.map_or("Total", PaperProfile::label);
        rows.push(beside(
            &format!("{label}: test time"),
            "s",
            ours.map(|r| r.test_time_s),
            paper.test_time_s,
            2,
        ));
        rows.push(beside(
            &format!("{label}: mean |e|"),
            "m",
            ours.map(|r| r.error_m.mean_abs),
            paper.mean_abs_m,
            4,
        ));
        rows.push(beside(
            &format!("{label}: RMSE"),
            "m",
            ours.map(|r| r.error_m.rmse),
            paper.rmse_m,
            4,
        ));
    }
    out += &table(&HEADER, &rows);
    out + "\n"
}

fn estimator_section(c: &Comparison) -> String {
    let mut out = String::from("## Estimation filter error (Table 2)\n\n");
    let mut rows = Vec::new();
    for paper in TABLE_2 {
        let candidates: Vec<_> = c
            .estimator
            .iter()
            .filter(|r| paper_profile(&r.profile) == Some(paper.profile))
            .collect();
        let ours = candidates
            .iter()
            .find(|r| r.feedback == "mocap-derated-kf")
            .or(candidates.first());
        let label = paper.profile.label();
        rows.push(beside(
            &format!("{label}: Kalman mean |e|"),
            "m",
            ours.map(|r| r.kalman_m.mean_abs),
            paper.kalman_mean_abs_m,
            5,
        ));
        rows.push(beside(
            &format!("{label}: Kalman RMSE"),
            "m",
            ours.map(|r| r.kalman_m.rmse),
            paper.kalman_rmse_m,
            5,
        ));
        rows.push(beside(
            &format!("{label}: FOH mean |e|"),
            "m",
            ours.map(|r| r.foh_m.mean_abs),
            paper.foh_mean_abs_m,
            5,
        ));
        rows.push(beside(
            &format!("{label}: FOH RMSE"),
            "m",
            ours.map(|r| r.foh_m.rmse),
            paper.foh_rmse_m,
            5,
        ));
        rows.push(beside(
            &format!("{label}: Kalman/FOH RMSE"),
            "×",
            ours.map(|r| r.kalman_over_foh_rmse),
            paper.kalman_rmse_m / paper.foh_rmse_m,
            3,
        ));
    }
    out += &table(&HEADER, &rows);
    out + "\n"
}

#[cfg(test)]
mod tests {

    use super::*;

    #[test]
    fn profile_names_map_to_the_paper() {
        assert_eq!(paper_profile("heave-only"), Some(PaperProfile::HeaveOnly));
        assert_eq!(paper_profile("hpr-2"), Some(PaperProfile::Hpr2));
        assert_eq!(paper_profile("HPR3"), Some(PaperProfile::Hpr3));
        assert_eq!(paper_profile("still"), Some(PaperProfile::MinimalMotion));
        assert_eq!(paper_profile("jonswap-x"), None);
    }

    #[test]
    fn paper_numbers_are_consistent() {
        // The abstract's "12 times" is the ratio of the means; the p-p ratio is about 25.
        assert!(
            (TAUT_TENSION_MEAN_N / CATENARY_TENSION_MEAN_N - TAUT_OVER_CATENARY_MEAN_CLAIM).abs()
                < 0.5
        );
        assert!((TAUT_TENSION_PP_N / CATENARY_TENSION_PP_N - 25.2).abs() < 0.1);
        // Table 3's total test time is the sum of its columns.
        let sum: f64 = TABLE_3[..4].iter().map(|r| r.test_time_s).sum();
        assert!((sum - TABLE_3[4].test_time_s).abs() < 0.01);
        // The filter beats the hold on every wave profile, not on the minimal-motion one.
        for r in TABLE_2 {
            assert_eq!(
                r.kalman_rmse_m < r.foh_rmse_m,
                r.profile != PaperProfile::MinimalMotion
            );
        }
    }
}
